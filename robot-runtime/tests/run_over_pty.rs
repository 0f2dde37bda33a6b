//! `rpl-robot run` end to end through real serial I/O: three pseudo-terminals play a URG-04LX, a Kobuki and
//! a DWM1001 listener; the run drives, stops on Ctrl-C, and its recording replays bit for bit.
mod common;
use rpl_runtime::codec::Decoder;
use rpl_runtime::emulate;
use rpl_runtime::hokuyo::Request;
use rpl_runtime::kobuki::FrameFinder;
use serialport::{SerialPort, TTYPort};
use std::io::{Read, Write};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rpl-robot"))
}

#[test]
fn missing_ports_are_clear_errors() {
    let dir = std::env::temp_dir().join(format!("rpl-robot-missing-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let policy = dir.join("p.rplw");
    std::fs::write(&policy, common::policy_file(8)).unwrap();
    let out = bin()
        .args([
            "run",
            "--laser",
            "/dev/rpl-no-such-port",
            "--base",
            "/dev/null",
            "--uwb",
            "/dev/null",
            "--robot-tag",
            "0001",
            "--goal",
            "5,0",
            "--policy",
        ])
        .arg(&policy)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("/dev/rpl-no-such-port") && err.contains("no such"),
        "{err}"
    );
}

#[test]
fn a_run_over_pseudo_terminals_drives_stops_on_ctrl_c_and_replays() {
    let dir = std::env::temp_dir().join(format!("rpl-robot-pty-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (policy, recording) = (dir.join("p.rplw"), dir.join("run.mcap"));
    std::fs::write(&policy, common::policy_file(8)).unwrap();
    let (mut laser, laser_dev) = TTYPort::pair().expect("pseudo-terminal");
    let (mut base, base_dev) = TTYPort::pair().expect("pseudo-terminal");
    let (mut uwb, uwb_dev) = TTYPort::pair().expect("pseudo-terminal");
    for p in [&mut laser, &mut base, &mut uwb] {
        p.set_timeout(Duration::from_millis(5)).unwrap();
    }
    let name = |p: &TTYPort| p.name().expect("pty name");
    let mut child = bin()
        .args([
            "run",
            "--laser",
            &name(&laser_dev),
            "--base",
            &name(&base_dev),
            "--uwb",
            &name(&uwb_dev),
        ])
        .args(["--robot-tag", "0001", "--goal", "6,0", "--policy"])
        .arg(&policy)
        .arg("--record")
        .arg(&recording)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Play the devices for three seconds: feedback at 50 Hz, scans and tag positions at 10 Hz.
    let start = Instant::now();
    let mut finder = FrameFinder::new();
    let (mut commands, mut moving) = (0, 0);
    let mut buf = [0u8; 4096];
    let mut k = 0u32;
    while start.elapsed() < Duration::from_secs(3) {
        k += 1;
        // The base rolls at 0.4 m/s of wall-clock time (whatever the load on the machine), so the robot is past
        // the 0.5 m UWB alignment baseline well within the three seconds.
        let enc = (start.elapsed().as_secs_f32() * 0.4 * 11724.4) as u16;
        base.write_all(&emulate::kobuki_feedback((k * 20) as u16, enc, enc, 0, Some(0)))
            .unwrap();
        if k % 5 == 0 {
            laser
                .write_all(&emulate::hokuyo_scan(&Request::FULL_SCAN, k * 20, &[2500; 682]))
                .unwrap();
            let x = enc as f32 / 11724.0;
            uwb.write_all(&emulate::uwb_listener_line(0, "0001", x, 0.0, 90))
                .unwrap();
        }
        if let Ok(n) = base.read(&mut buf) {
            finder.push(&buf[..n]);
            while let Some(e) = finder.next() {
                if let Ok(p) = e {
                    if p[0] == 1 && p.len() == 6 {
                        commands += 1;
                        moving += (p[2] != 0 || p[3] != 0) as u32;
                    }
                }
            }
        }
        let _ = laser.read(&mut buf);
        let _ = uwb.read(&mut buf);
        std::thread::sleep(Duration::from_millis(20));
    }
    Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    let status = child.wait().unwrap();
    let mut err = String::new();
    child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
    assert!(status.success(), "{err}");
    assert!(err.contains("Ctrl-C"), "{err}");
    assert!(commands >= 20, "{commands} base commands in 3 s");
    assert!(moving > 0, "the robot never moved");
    let out = bin().arg("replay").arg(&recording).arg("--check").output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stdout));
    assert!(String::from_utf8_lossy(&out.stdout).contains("every command identical"));
    // The UWB frame got aligned and the policy drove (its observations are recorded).
    let rec = std::fs::read(&recording).unwrap();
    let observations = mcap::MessageStream::new(&rec)
        .unwrap()
        .filter_map(Result::ok)
        .filter(|m| m.channel.topic == "/observation")
        .count();
    assert!(observations > 0, "the policy never ran");
    // Every period's timing: its compute and, once a scan has come, the scan-to-command latency; the run's
    // summary on stderr and in the recording's metadata.
    let timing: Vec<serde_json::Value> = mcap::MessageStream::new(&rec)
        .unwrap()
        .filter_map(Result::ok)
        .filter(|m| m.channel.topic == "/timing")
        .map(|m| serde_json::from_slice(&m.data).unwrap())
        .collect();
    assert!(timing.len() >= 20, "{} /timing messages", timing.len());
    assert!(timing.iter().all(|t| t["compute_us"].as_f64().is_some_and(|c| c > 0.0)));
    let latencies: Vec<f64> = timing.iter().filter_map(|t| t["scan_to_command_ms"].as_f64()).collect();
    assert!(
        latencies.len() >= 10 && latencies.iter().all(|&l| (0.0..1000.0).contains(&l)),
        "{latencies:?}"
    );
    assert!(
        err.contains("control period compute over") && err.contains("scan to command over"),
        "{err}"
    );
    let summary = mcap::Summary::read(&rec).unwrap().unwrap();
    assert!(summary.metadata_indexes.iter().any(|m| m.name == "rpl.timing"));
    // `RPL_WRITE_FIXTURE=PATH` keeps the recording (this is how tests/fixtures/pty_run.mcap was made).
    if let Some(path) = std::env::var_os("RPL_WRITE_FIXTURE") {
        std::fs::copy(&recording, path).unwrap();
    }
    let _ = std::fs::remove_dir_all(&dir);
}
