//! The machine a figure was measured on: the CPU's name, its vector features and the trainer's measured matrix
//! product rate, so that every speed docs/performance.md quotes says where it came from (the CPU class changes between
//! machines, and with it the speed of the same code).

use crate::nn::gemm::{gemm, Mat};
use std::time::Instant;

/// What `rpl-train bench` prints beside its figures.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Machine {
    /// The CPU's model name (`/proc/cpuinfo`; the architecture's name where that is not readable).
    pub cpu: String,
    pub logical_cpus: usize,
    /// The vector features the CPU reports that the kernels can use (x86_64: sse2 … avx512f).
    pub vector_features: Vec<&'static str>,
}

impl Machine {
    pub fn this() -> Machine {
        let cpu = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|text| {
                text.lines()
                    .find(|l| l.starts_with("model name"))
                    .and_then(|l| l.split_once(':'))
                    .map(|(_, name)| name.trim().to_owned())
            })
            .unwrap_or_else(|| std::env::consts::ARCH.to_owned());
        Machine {
            cpu,
            logical_cpus: std::thread::available_parallelism().map_or(1, |n| n.get()),
            vector_features: vector_features(),
        }
    }

    /// One line: name, CPUs, features.
    pub fn summary(&self) -> String {
        format!(
            "{}, {} logical CPUs, {}",
            self.cpu,
            self.logical_cpus,
            self.vector_features.join(" ")
        )
    }
}

#[cfg(target_arch = "x86_64")]
fn vector_features() -> Vec<&'static str> {
    let mut f = vec!["sse2"];
    macro_rules! detect {
        ($($name:tt),*) => {$(
            if std::arch::is_x86_feature_detected!($name) {
                f.push($name);
            }
        )*};
    }
    detect!("avx", "fma", "avx2", "avx512f", "avx512bw", "avx512vl");
    f
}

#[cfg(target_arch = "aarch64")]
fn vector_features() -> Vec<&'static str> {
    vec!["neon"]
}

#[cfg(not(any(target_arch = "x86_64", target_arch = "aarch64")))]
fn vector_features() -> Vec<&'static str> {
    Vec::new()
}

/// The trainer's own matrix product ([`gemm`], on the current rayon pool) on an n × n × n f32 product: the
/// best of three, in GFLOP/s (2n³ operations).
pub fn gemm_gflops(n: usize) -> f64 {
    let a: Vec<f32> = (0..n * n).map(|i| ((i * 7919) % 1000) as f32 / 1000.0 - 0.5).collect();
    let b: Vec<f32> = (0..n * n)
        .map(|i| ((i * 104_729) % 1000) as f32 / 1000.0 - 0.5)
        .collect();
    let mut c = vec![0.0f32; n * n];
    let best = (0..3)
        .map(|_| {
            let t = Instant::now();
            gemm(1.0, Mat::new(&a, n, n), Mat::new(&b, n, n), 0.0, &mut c, n);
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min);
    2.0 * (n as f64).powi(3) / best / 1e9
}

/// Keeps freed memory in the process for the next allocation (glibc only; elsewhere nothing changes). glibc
/// serves every allocation over 32 MB (its largest mmap threshold) with a fresh mmap and returns it on free,
/// so each training iteration's batch-sized buffers (51 MB per 256 floats a row over 50,000 rows) came back as
/// new pages to fault in and zero: about 7% of an iteration's samples were page faults and page clearing
/// (`perf record` of `rpl-train train --batch-steps 50000`, AMD EPYC, 2026-12-22). With mmap off and the
/// heap never trimmed, `rpl-train bench` ran (c) in 1.41-1.53 s against 1.54-1.58 s, three rounds interleaved
/// (the same bits: where memory lies changes no arithmetic). The cost: the process keeps its peak heap until
/// it ends.
pub fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets allocator parameters; it is called before any thread is started.
    unsafe {
        libc::mallopt(libc::M_MMAP_MAX, 0);
        libc::mallopt(libc::M_TRIM_THRESHOLD, libc::c_int::MAX);
    }
}
