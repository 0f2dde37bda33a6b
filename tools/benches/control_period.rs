//! The control period's compute on this machine: `rpl-robot`'s runtime (perception, the shipped policy, both
//! safety filters, the recording into memory) against the emulated devices in the embedded corridor, SCN,
//! episodes 0-19 of seed 1, every tick timed on the wall clock (rpl_runtime::timing). Prints p50 / p99 / max per
//! phase and the CPU. Not criterion: the issue is the tail, which a mean hides.
//!
//! cargo bench -p rpl-tools --bench control_period [-- EPISODES]

use rpl_runtime::timing::Timing;
use rpl_tools::robot_sim::{run_timed, Scenario};

fn cpu() -> String {
    let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let model = info
        .lines()
        .find(|l| l.starts_with("model name"))
        .and_then(|l| l.split(':').nth(1))
        .map_or("unknown CPU".into(), |m| m.trim().to_owned());
    let flags = info.lines().find(|l| l.starts_with("flags")).unwrap_or_default();
    let avx = if flags.contains(" avx512f") {
        "AVX-512"
    } else if flags.contains(" avx2") {
        "AVX2"
    } else {
        "no AVX2"
    };
    format!(
        "{model}, {} logical CPUs, {avx}",
        std::thread::available_parallelism().map_or(0, |n| n.get())
    )
}

fn main() {
    // `cargo bench` passes --bench; an optional number is the episode count.
    let episodes: u64 = std::env::args().skip(1).find_map(|a| a.parse().ok()).unwrap_or(20);
    let mut all = Timing::default();
    for episode in 0..episodes {
        let scenario = Scenario::shipped("corridor", 1, episode);
        let recording = std::io::Cursor::new(Vec::new());
        match run_timed(&scenario, Some(recording)) {
            Ok((_, timing)) => all.merge(&timing),
            Err(e) => {
                eprintln!("episode {episode}: {e}");
                std::process::exit(1);
            }
        }
    }
    println!("control period, rpl-robot's runtime behind both filters (orca-search), recording to memory");
    println!("corridor SCN, seed 1, episodes 0-{}, on {}", episodes - 1, cpu());
    println!("{}", all.summary());
}
