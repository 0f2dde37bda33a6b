//! Writes the seed inputs the project's own encoders make into `corpus/<target>/` (the captured device bytes,
//! policy files, a checkpoint and a recording are copied by `seed.sh`). A stream decoder's seed starts with a
//! 0 byte: no piece sizes (`rpl_fuzz::split`).
//!
//! cargo +nightly run --manifest-path tests/fuzz/Cargo.toml --example seeds -- tests/fuzz/corpus

use rpl_core::link::{Message, MAX_FRAME};
use rpl_core::{Action, Observation, Outcome, OBS_DIM};
use rpl_runtime::codec::Decoder;
use rpl_runtime::hokuyo::{emit_scan, emit_status, Request};
use rpl_runtime::kobuki::{emit_feedback, BasicSensorData, Command, FrameFinder};
use rpl_runtime::uwb::emit_listener_line;
use rpl_train::trpo::batch::{encode, Trajectory};
use std::path::Path;

fn write(dir: &Path, target: &str, name: &str, bytes: &[u8]) {
    let d = dir.join(target);
    std::fs::create_dir_all(&d).expect("corpus directory");
    std::fs::write(d.join(name), bytes).expect("seed written");
}

fn stream(bytes: &[u8]) -> Vec<u8> {
    let mut v = vec![0u8];
    v.extend_from_slice(bytes);
    v
}

fn main() {
    let dir = std::env::args().nth(1).expect("usage: seeds CORPUS_DIR");
    let dir = Path::new(&dir);

    // Hokuyo: the requests the runtime sends (the terminator written here for reading), and the emulator's replies.
    let lines: &[&[u8]] = &[
        b"GD0044072501\n",
        b"GS0044072501\n",
        b"MD0044072501000\n",
        b"MS0044072501100\n",
        b"BM\n",
        b"QT\n",
        b"VV\n",
        b"PP\n",
        b"II\n",
        b"SCIP2.0\n",
        b"RS\n",
        b"GD0000076801;tag\n",
    ];
    for (k, line) in lines.iter().enumerate() {
        let line = &line[..line.len() - 1];
        write(dir, "hokuyo_request", &format!("line-{k}"), line);
        if let Ok(request) = Request::parse(line) {
            let mut reply = Vec::new();
            if request.scan_shape().is_some() {
                let values: Vec<u32> = (0..683).map(|i| 20 + 7 * i as u32).collect();
                emit_scan(&request, 11_149_560, &values, &mut reply);
            } else {
                emit_status(line, b"00", &mut reply);
            }
            write(dir, "hokuyo_reply", &format!("reply-{k}"), &stream(&reply));
        }
    }

    // Kobuki: feedback with and without the inertial sub-payload; every command.
    let basic = BasicSensorData {
        timestamp: 1234,
        left_encoder: 100,
        right_encoder: 200,
        battery: 157,
        ..Default::default()
    };
    for (k, heading) in [None, Some(-9000i16)].into_iter().enumerate() {
        let mut fb = Vec::new();
        emit_feedback(&basic, heading, &mut fb);
        write(dir, "kobuki_feedback", &format!("feedback-{k}"), &stream(&fb));
    }
    let commands = [
        Command::BaseControl { speed: 300, radius: 0 },
        Command::BaseControl { speed: -100, radius: 1 },
        Command::Sound {
            note: 1000,
            duration_ms: 20,
        },
        Command::SoundSequence(3),
        Command::GET_VERSION_INFO,
        Command::GeneralPurposeOutput(0x00F0),
        Command::SetControllerGain {
            kind: 1,
            p: 100_000,
            i: 100,
            d: 2_000,
        },
        Command::GetControllerGain,
    ];
    for (k, c) in commands.iter().enumerate() {
        let mut frames = FrameFinder::new();
        frames.push(&c.to_bytes());
        if let Some(Ok(payload)) = frames.next() {
            write(dir, "kobuki_command", &format!("command-{k}"), &payload);
        }
    }

    // DWM1001 listener lines.
    let mut listener = Vec::new();
    emit_listener_line(0, "0C81", 1.25, -0.5, 77, &mut listener);
    emit_listener_line(1, "1A2B", 10.0, 3.5, 100, &mut listener);
    write(dir, "uwb", "listener", &stream(&listener));

    // The robot link: one frame of every message, both ways.
    let messages = [
        Message::Observation(Observation([0.5; OBS_DIM])),
        Message::Action(Action { v_t: 0.3, v_r: -0.2 }),
        Message::Reset,
        Message::Done,
        Message::Info,
        Message::InfoReply {
            checksum: 0xDEAD_BEEF,
            format: 1,
        },
        Message::Stack,
        Message::StackReply { bytes: 4096 },
        Message::Error(2),
        Message::Quit,
    ];
    let mut all = Vec::new();
    for (k, m) in messages.iter().enumerate() {
        let mut buf = [0u8; MAX_FRAME];
        let n = m.encode(&mut buf);
        write(dir, "link", &format!("message-{k}"), &buf[..n]);
        all.extend_from_slice(&buf[..n]);
    }
    write(dir, "link", "all", &all);

    // MPI: two ranks' worth of trajectories, one episode without a setup.
    let trajectory = |len: usize, scene: usize, outcome: Outcome| Trajectory {
        obs: vec![[0.25; OBS_DIM]; len],
        states: vec![[-0.5; OBS_DIM]; len + 1],
        actions: vec![[0.1, -0.1]; len],
        rewards: vec![0.01; len],
        outcome,
        scene,
        overrides: 1,
    };
    write(
        dir,
        "mpi_wire",
        "three",
        &encode(&[
            Some(trajectory(3, 1, Outcome::ReachedGoal)),
            None,
            Some(trajectory(1, 0, Outcome::HitPedestrian)),
        ]),
    );
    write(dir, "mpi_wire", "empty", &encode(&[]));
}
