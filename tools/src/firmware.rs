//! The firmware of `tools/firmware` on qemu's Cortex-M3 (`lm3s6965evb`): frames of `rpl_core::link` to its
//! UART and its answers back, and, from qemu's instruction trace, how many instructions each policy step
//! took (`rpl-tools firmware-instructions`).
//!
//! Counting: qemu runs one instruction per translation block (`-singlestep`) and logs every block it
//! executes (`-d exec,nochain`), so each trace line is one executed instruction, named by its function. The
//! firmware calls `rpl_step_begin` and `rpl_step_end` around each step; the lines between them are the step.
//! The count is the Cortex-M3's instructions, a lower bound on its cycles (most take one, loads two, SMLAL
//! three to five).

use rpl_core::link::{Decoder, Message, MAX_FRAME};
use rpl_core::Observation;
use std::io::{BufRead, BufReader, Read, Write};
use std::path::Path;
use std::process::{Command, Stdio};

/// The observation sequence of the firmware tests: deterministic and spread over the inputs' range.
pub fn test_observation(t: usize) -> Observation {
    Observation(core::array::from_fn(|k| {
        ((t * 31 + k * 17) % 29) as f32 / 7.0 - 2.0 + (k % 3) as f32 * 0.125
    }))
}

/// What one run of the firmware gave.
#[derive(Clone, Debug, Default)]
pub struct Run {
    /// The device's messages, in order.
    pub replies: Vec<Message>,
    /// Instructions of each policy step (when traced).
    pub step_instructions: Vec<u64>,
}

/// Runs `elf` on qemu, sends `requests` (then `Q`, which ends it) and decodes the answers; with `trace`,
/// counts each step's instructions. Needs `qemu-system-arm`.
pub fn run_on_qemu(elf: &Path, requests: &[Message], trace: bool) -> Result<Run, String> {
    let mut cmd = Command::new("qemu-system-arm");
    cmd.args([
        "-cpu",
        "cortex-m3",
        "-machine",
        "lm3s6965evb",
        "-display",
        "none",
        "-monitor",
        "none",
    ])
    .args(["-serial", "stdio", "-semihosting-config", "enable=on,target=native"]);
    if trace {
        cmd.args(["-singlestep", "-d", "exec,nochain"]);
    }
    let mut child = cmd
        .arg("-kernel")
        .arg(elf)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot run qemu-system-arm ({e}): apt-get install qemu-system-arm"))?;
    let mut stdin = child.stdin.take().ok_or("no stdin")?;
    let mut stdout = child.stdout.take().ok_or("no stdout")?;
    let stderr = child.stderr.take().ok_or("no stderr")?;
    // The trace (qemu's log goes to stderr) is counted as it streams: a float step is millions of lines.
    let counter = std::thread::spawn(move || count_steps(BufReader::new(stderr)));
    let mut bytes = Vec::new();
    let mut frame = [0u8; MAX_FRAME];
    for m in requests.iter().chain([&Message::Quit]) {
        let n = m.encode(&mut frame);
        bytes.extend_from_slice(&frame[..n]);
    }
    let writer = std::thread::spawn(move || {
        let r = stdin.write_all(&bytes);
        drop(stdin);
        r
    });
    let mut out = Vec::new();
    stdout
        .read_to_end(&mut out)
        .map_err(|e| format!("reading qemu's serial output: {e}"))?;
    let status = child.wait().map_err(|e| e.to_string())?;
    writer
        .join()
        .map_err(|_| "the writer thread failed")?
        .map_err(|e| format!("writing to qemu: {e}"))?;
    let (steps, stderr_text) = counter.join().map_err(|_| "the trace counter failed")?;
    if !status.success() {
        return Err(format!("qemu ended with {status}: {stderr_text}"));
    }
    let mut decoder = Decoder::new(false);
    let mut replies = Vec::new();
    for b in out {
        decoder.push(b);
        while let Some(r) = decoder.next_frame() {
            replies.push(r.map_err(|e| format!("a damaged frame from the firmware: {e:?}"))?);
        }
    }
    Ok(Run {
        replies,
        step_instructions: if trace { steps } else { Vec::new() },
    })
}

/// What `rpl-tools firmware-instructions` reports.
#[derive(Clone, Debug)]
pub struct Profile {
    /// The baked format, as the firmware says: "f32" or "q15".
    pub format: &'static str,
    pub step_instructions: Vec<u64>,
    /// The deepest stack use since start (bytes).
    pub stack_bytes: u32,
}

/// Runs `steps` policy steps of [`test_observation`]s on the firmware `elf` under qemu, traced.
pub fn profile(elf: &Path, steps: usize) -> Result<Profile, String> {
    let mut requests = vec![Message::Info, Message::Reset];
    requests.extend((0..steps).map(|t| Message::Observation(test_observation(t))));
    requests.push(Message::Stack);
    let run = run_on_qemu(elf, &requests, true)?;
    let not_rpl = || format!("{} does not answer like the rpl firmware", elf.display());
    if run.step_instructions.len() != steps {
        return Err(format!(
            "{}: {} traced steps of {steps}",
            not_rpl(),
            run.step_instructions.len()
        ));
    }
    let format = run
        .replies
        .iter()
        .find_map(|m| match m {
            Message::InfoReply { format, .. } => Some(if *format == 1 { "q15" } else { "f32" }),
            _ => None,
        })
        .ok_or_else(not_rpl)?;
    let stack_bytes = run
        .replies
        .iter()
        .find_map(|m| match m {
            Message::StackReply { bytes } => Some(*bytes),
            _ => None,
        })
        .ok_or_else(not_rpl)?;
    Ok(Profile {
        format,
        step_instructions: run.step_instructions,
        stack_bytes,
    })
}

/// Counts the trace lines between each `rpl_step_begin` and the next `rpl_step_end`; also returns the
/// lines that are not trace lines (qemu's messages).
fn count_steps<R: BufRead>(r: R) -> (Vec<u64>, String) {
    let mut steps = Vec::new();
    let mut other = String::new();
    let mut current: Option<u64> = None;
    for line in r.lines() {
        let Ok(line) = line else { break };
        if !line.starts_with("Trace ") {
            other.push_str(&line);
            other.push('\n');
            continue;
        }
        let function = line.rsplit(' ').next().unwrap_or("");
        match function {
            "rpl_step_begin" => current = Some(0),
            "rpl_step_end" => {
                if let Some(n) = current.take() {
                    steps.push(n);
                }
            }
            _ => {
                if let Some(n) = current.as_mut() {
                    *n += 1;
                }
            }
        }
    }
    (steps, other)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_are_the_lines_between_the_markers() {
        let trace = "Trace 0: 0x1 [0/100/0/0] main\nTrace 0: 0x2 [0/200/0/0] rpl_step_begin\n\
            Trace 0: 0x2 [0/202/0/0] rpl_step_begin\nTrace 0: 0x3 [0/300/0/0] step\nTrace 0: 0x3 [0/302/0/0] dense\n\
            Timer with period zero, disabling\nTrace 0: 0x4 [0/400/0/0] rpl_step_end\nTrace 0: 0x1 [0/100/0/0] main\n\
            Trace 0: 0x2 [0/200/0/0] rpl_step_begin\nTrace 0: 0x3 [0/300/0/0] step\nTrace 0: 0x4 [0/400/0/0] rpl_step_end\n";
        let (steps, other) = count_steps(trace.as_bytes());
        assert_eq!(steps, [2, 1]);
        assert_eq!(other, "Timer with period zero, disabling\n");
    }
}
