//! The policy on a Cortex-M3 (qemu's lm3s6965evb, soft-float): the firmware of `tools/firmware`, baked in
//! f32 and in fixed point (Q15), answers observation frames on its serial line (`rpl_core::link`) with
//! actions that equal the host's bit for bit; the Q15 step stays within 1 million instructions.
//!
//! Needs `qemu-system-arm` (Debian package) and the `thumbv7m-none-eabi` target; without them the test is
//! skipped with a message, except under CI (CI set), where their absence is a failure.
use rpl_core::link::Message;
use rpl_core::policy::Inference;
use rpl_tests::{baked, baked_q15};
use rpl_tools::firmware::{run_on_qemu, test_observation};
use std::path::PathBuf;
use std::process::Command;
use std::sync::Mutex;

const STEPS: usize = 40;

fn missing(what: &str) {
    if std::env::var_os("CI").is_some() {
        panic!("CI is set but {what}");
    }
    eprintln!("skipped: {what}");
}

/// One firmware build at a time: on a clean checkout two builds at once race to create the nested target
/// directories (cargo makes a target directory by renaming a fresh one into place, which replaces the empty
/// `target` the other build has just made, and the other build's `target/q15…` vanishes under it).
static BUILD: Mutex<()> = Mutex::new(());

/// Builds the firmware (with `features`, into its own target directory) and returns its ELF, or None when
/// the tools are missing (after saying so).
fn firmware(features: &[&str], target_dir: &str) -> Option<PathBuf> {
    let _one_build = BUILD.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    if Command::new("qemu-system-arm").arg("--version").output().is_err() {
        missing("qemu-system-arm is not installed (apt-get install qemu-system-arm)");
        return None;
    }
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tools/firmware");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    // From the firmware's directory, so its .cargo/config.toml (target, linker script) applies.
    let mut cmd = Command::new(cargo);
    cmd.args([
        "build",
        "--release",
        "--target",
        "thumbv7m-none-eabi",
        "--target-dir",
        target_dir,
    ]);
    if !features.is_empty() {
        cmd.args(["--features", &features.join(",")]);
    }
    let build = cmd
        .current_dir(&dir)
        .env_remove("CARGO_TARGET_DIR")
        .env_remove("RUSTFLAGS")
        .output()
        .expect("cargo runs");
    if !build.status.success() {
        let err = String::from_utf8_lossy(&build.stderr);
        if err.contains("thumbv7m-none-eabi") && err.contains("target may not be installed") {
            missing("the thumbv7m-none-eabi target is not installed (rustup target add thumbv7m-none-eabi)");
            return None;
        }
        panic!("the firmware does not build:\n{err}");
    }
    Some(dir.join(target_dir).join("thumbv7m-none-eabi/release/rpl-firmware"))
}

/// Info, reset, the test observations, a second reset and the first observation again, the stack's depth.
fn requests() -> Vec<Message> {
    let mut r = vec![Message::Info, Message::Reset];
    r.extend((0..STEPS).map(|t| Message::Observation(test_observation(t))));
    r.extend([
        Message::Reset,
        Message::Observation(test_observation(0)),
        Message::Stack,
    ]);
    r
}

/// The host's answers to [`requests`] with `policy`.
fn host_replies<P: Inference>(policy: &P, format: u8) -> Vec<Message> {
    let mut state = P::State::default();
    let mut out = vec![
        Message::InfoReply {
            checksum: baked::CHECKSUM,
            format,
        },
        Message::Done,
    ];
    for t in 0..STEPS {
        out.push(Message::Action(policy.step(&mut state, &test_observation(t))));
    }
    state = P::State::default();
    out.push(Message::Done);
    out.push(Message::Action(policy.step(&mut state, &test_observation(0))));
    out
}

fn bits(m: &[Message]) -> Vec<(u32, u32)> {
    m.iter()
        .filter_map(|m| match m {
            Message::Action(a) => Some((a.v_t.to_bits(), a.v_r.to_bits())),
            _ => None,
        })
        .collect()
}

/// Compares the actions with the host's; returns the firmware's deepest stack use (bytes).
fn same_as_host(run: &[Message], host: &[Message]) -> u32 {
    assert_eq!(run.len(), host.len() + 1, "{run:?}");
    assert_eq!(bits(run), bits(host), "the actions differ in their bits");
    assert_eq!(&run[..host.len()], host);
    let Some(Message::StackReply { bytes }) = run.last() else {
        panic!("no stack reply: {run:?}")
    };
    // The firmware has no static RAM (rpl-tools firmware-size): RAM is the stack, 64 KiB on the target.
    assert!(*bytes > 1000 && *bytes < 32 * 1024, "{bytes} bytes of stack");
    *bytes
}

#[test]
fn f32_firmware_actions_equal_the_hosts_bit_for_bit() {
    let Some(elf) = firmware(&[], "target") else { return };
    let run = run_on_qemu(&elf, &requests(), false).expect("the firmware runs on qemu");
    let stack = same_as_host(&run.replies, &host_replies(&baked::POLICY, 0));
    eprintln!("f32 firmware: deepest stack {stack} bytes");
}

#[test]
fn q15_firmware_actions_equal_the_hosts_and_a_step_takes_under_a_million_instructions() {
    let Some(elf) = firmware(&["q15"], "target/q15") else {
        return;
    };
    let run = run_on_qemu(&elf, &requests(), true).expect("the firmware runs on qemu");
    let stack = same_as_host(&run.replies, &host_replies(&baked_q15::POLICY, 1));
    eprintln!("Q15 firmware: deepest stack {stack} bytes");
    assert_eq!(run.step_instructions.len(), STEPS + 1);
    let max = run.step_instructions.iter().copied().max().unwrap_or(u64::MAX);
    let min = run.step_instructions.iter().copied().min().unwrap_or(0);
    eprintln!("Q15 policy step on the Cortex-M3: {min} to {max} instructions");
    assert!(max <= 1_000_000, "{max} instructions per step");
}

#[test]
fn the_firmware_refuses_damaged_frames_and_goes_on() {
    let Some(elf) = firmware(&["q15"], "target/q15") else {
        return;
    };
    // An action frame is not a request: refused as an unknown kind; the observation after it is answered.
    let run = run_on_qemu(
        &elf,
        &[
            Message::Action(rpl_core::Action::new(1.0, 1.0)),
            Message::Observation(test_observation(3)),
        ],
        false,
    )
    .expect("the firmware runs on qemu");
    assert_eq!(run.replies.len(), 2, "{:?}", run.replies);
    assert_eq!(
        run.replies[0],
        Message::Error(rpl_core::link::LinkError::UnknownKind as u8)
    );
    assert!(matches!(run.replies[1], Message::Action(_)));
}
