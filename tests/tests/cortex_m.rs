//! The same policy and inputs give the same bits on x86_64 and on a Cortex-M3 (soft-float): the firmware of
//! `tools/firmware` runs on qemu's lm3s6965evb and prints its actions, which must equal the host's exactly.
//!
//! Needs `qemu-system-arm` (Debian package) and the `thumbv7m-none-eabi` target; without them the test is
//! skipped with a message, except under CI (CI set), where their absence is a failure.
use rpl_core::observation::Observation;
use rpl_core::policy::{step, LstmState};
use rpl_tests::baked;
use std::path::PathBuf;
use std::process::Command;

/// The firmware's test sequence (the same formula as `tools/firmware/src/main.rs`).
fn observation(t: usize) -> Observation {
    Observation(core::array::from_fn(|k| {
        ((t * 31 + k * 17) % 29) as f32 / 7.0 - 2.0 + (k % 3) as f32 * 0.125
    }))
}

fn missing(what: &str) {
    if std::env::var_os("CI").is_some() {
        panic!("CI is set but {what}");
    }
    eprintln!("skipped: {what}");
}

#[test]
fn cortex_m3_actions_equal_the_hosts_bit_for_bit() {
    if Command::new("qemu-system-arm").arg("--version").output().is_err() {
        return missing("qemu-system-arm is not installed (apt-get install qemu-system-arm)");
    }
    let firmware = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tools/firmware");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    // From the firmware's directory, so its .cargo/config.toml (target, linker script) applies.
    let build = Command::new(cargo)
        .args(["build", "--release", "--target", "thumbv7m-none-eabi"])
        .current_dir(&firmware)
        .env_remove("CARGO_TARGET_DIR")
        .env_remove("RUSTFLAGS")
        .output()
        .expect("cargo runs");
    if !build.status.success() {
        let err = String::from_utf8_lossy(&build.stderr);
        if err.contains("thumbv7m-none-eabi") && err.contains("target may not be installed") {
            return missing("the thumbv7m-none-eabi target is not installed (rustup target add thumbv7m-none-eabi)");
        }
        panic!("the firmware does not build:\n{err}");
    }
    let elf = firmware.join("target/thumbv7m-none-eabi/release/rpl-firmware");
    let run = Command::new("timeout")
        .args([
            "120",
            "qemu-system-arm",
            "-cpu",
            "cortex-m3",
            "-machine",
            "lm3s6965evb",
            "-nographic",
        ])
        .args(["-semihosting-config", "enable=on,target=native", "-kernel"])
        .arg(&elf)
        .output()
        .expect("qemu runs");
    assert!(
        run.status.success(),
        "qemu failed: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    let out = String::from_utf8_lossy(&run.stdout);
    let mut lines = out
        .lines()
        .filter(|l| l.starts_with("rpl-firmware") || l.starts_with("step"));
    assert_eq!(
        lines.next(),
        Some(format!("rpl-firmware checksum {:08x}", baked::CHECKSUM).as_str())
    );
    let mut state = LstmState::ZERO;
    let mut compared = 0;
    for (t, line) in lines.enumerate() {
        let a = step(&baked::POLICY, &mut state, &observation(t));
        assert_eq!(
            line,
            format!("step {t} {:08x} {:08x}", a.v_t.to_bits(), a.v_r.to_bits()),
            "step {t} differs"
        );
        compared += 1;
    }
    assert_eq!(compared, 40, "the firmware printed {compared} steps:\n{out}");
}
