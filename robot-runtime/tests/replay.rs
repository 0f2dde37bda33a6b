//! A recorded session replays bit for bit; a changed recording is caught; a damaged one is a clear error.
mod common;
use rpl_core::Point;
use rpl_runtime::control::{Controller, Filter, Goal, Port, Setup, Timeouts};
use rpl_runtime::emulate;
use rpl_runtime::hokuyo::Request;
use rpl_runtime::session::{replay, Session};
use std::io::Cursor;

/// Six seconds of a robot driving down a corridor: laser at 10 Hz, base at 50 Hz, UWB at 10 Hz, the
/// controller ticking at 10 Hz; the simulated base moves as commanded (roughly: the test needs inputs that
/// change, not physics).
fn record() -> Vec<u8> {
    record_with(&common::policy_file(5))
}

fn record_with(policy: &[u8]) -> Vec<u8> {
    let setup = Setup {
        robot_tag: "0001".into(),
        companion_tag: Some("0002".into()),
        goal: Goal::Fixed(Point::new(6.0, 0.0)),
        initial_heading: None,
        filter: Filter::OrcaSearch,
        timeouts: Timeouts::default(),
    };
    let mut buf = Cursor::new(Vec::new());
    let mut s = Session::new(setup, policy, Some(&mut buf)).unwrap();
    for (port, bytes) in Controller::startup() {
        s.sent(port, 0, &bytes).unwrap();
    }
    let (mut x, mut enc) = (0.0f32, 0u16);
    for ms in (0..6000u64).step_by(20) {
        let ns = ms * 1_000_000 + 137; // not on the tick grid
        let v = s.controller.action().v_t;
        x += v * 0.02;
        enc = enc.wrapping_add((v * 0.02 * 11724.4) as u16);
        s.received(
            Port::Base,
            ns,
            &emulate::kobuki_feedback(ms as u16, enc, enc, 0, Some(0)),
        )
        .unwrap();
        if ms % 100 == 40 {
            let wall = (3000.0 - 300.0 * (x / 6.0)) as u32;
            let values: Vec<u32> = (0..682)
                .map(|i| if (300..380).contains(&i) { wall } else { 780 + i as u32 })
                .collect();
            s.received(
                Port::Laser,
                ns,
                &emulate::hokuyo_scan(&Request::FULL_SCAN, ms as u32, &values),
            )
            .unwrap();
            s.received(Port::Uwb, ns + 5, &emulate::uwb_listener_line(0, "0001", x, 0.0, 90))
                .unwrap();
            s.received(
                Port::Uwb,
                ns + 9,
                &emulate::uwb_listener_line(1, "0002", x + 0.7, 0.3, 90),
            )
            .unwrap();
        }
        if ms % 100 == 0 {
            s.tick(ms * 1_000_000).unwrap();
        }
    }
    s.finish().unwrap();
    buf.into_inner()
}

#[test]
fn a_recording_replays_bit_for_bit() {
    let rec = record();
    let report = replay(&rec).unwrap();
    assert_eq!(report.ticks, 60);
    assert_eq!(report.first_mismatch, None);
    // The policy really drove (not a run of zero commands).
    let commands: Vec<_> = mcap::MessageStream::new(&rec)
        .unwrap()
        .filter_map(Result::ok)
        .filter(|m| m.channel.topic == "/command")
        .collect();
    assert!(
        commands
            .iter()
            .any(|m| !String::from_utf8_lossy(&m.data).contains(r#""speed":0,"#)),
        "all commands were zero"
    );
}

#[test]
fn a_motion_layout_policy_records_its_27_values_and_replays_bit_for_bit() {
    let rec = record_with(&common::policy_file_as(5, rpl_core::observation::Layout::Motion));
    let report = replay(&rec).unwrap();
    assert_eq!((report.ticks, report.first_mismatch), (60, None));
    let observations: Vec<serde_json::Value> = mcap::MessageStream::new(&rec)
        .unwrap()
        .filter_map(Result::ok)
        .filter(|m| m.channel.topic == "/observation")
        .map(|m| serde_json::from_slice(&m.data).unwrap())
        .collect();
    assert!(!observations.is_empty());
    for o in &observations {
        assert_eq!(
            (o["layout"].as_str(), o["values"].as_array().map(Vec::len)),
            (Some("motion"), Some(27))
        );
    }
    // The paper layout's messages keep Eq. 11's 21 values and no layout field.
    let paper: serde_json::Value = mcap::MessageStream::new(&record())
        .unwrap()
        .filter_map(Result::ok)
        .find(|m| m.channel.topic == "/observation")
        .map(|m| serde_json::from_slice(&m.data).unwrap())
        .unwrap();
    assert_eq!(
        (paper["values"].as_array().map(Vec::len), paper.get("layout")),
        (Some(21), None)
    );
}

/// The recording with the data of the `n`-th message on `topic` replaced.
fn tampered(rec: &[u8], topic: &str, n: usize, data: &[u8]) -> Vec<u8> {
    let summary = mcap::Summary::read(rec).unwrap().unwrap();
    let mut out = Cursor::new(Vec::new());
    let mut w = mcap::Writer::new(&mut out).unwrap();
    for m in &summary.metadata_indexes {
        w.write_metadata(&mcap::read::metadata(rec, m).unwrap()).unwrap();
    }
    for a in &summary.attachment_indexes {
        w.attach(&mcap::read::attachment(rec, a).unwrap()).unwrap();
    }
    let mut seen = 0;
    for msg in mcap::MessageStream::new(rec).unwrap() {
        let mut msg = msg.unwrap();
        if msg.channel.topic == topic {
            if seen == n {
                msg.data = std::borrow::Cow::Owned(data.to_vec());
            }
            seen += 1;
        }
        w.write(&msg).unwrap();
    }
    w.finish().unwrap();
    drop(w);
    out.into_inner()
}

#[test]
fn a_changed_command_is_named_and_a_damaged_file_is_an_error() {
    let rec = record();
    // A copy of the file reads the same.
    assert_eq!(replay(&tampered(&rec, "/none", 0, b"")).unwrap().first_mismatch, None);
    // The 20th command sent to the base, changed: the replay names it and its time.
    let other = rpl_runtime::kobuki::Command::BaseControl { speed: 123, radius: 0 }.to_bytes();
    let report = replay(&tampered(&rec, "/raw/base/tx", 20, &other)).unwrap();
    let (t, recorded, produced) = report.first_mismatch.expect("the change is found");
    assert_eq!(recorded, other);
    assert_ne!(produced, other);
    assert!(t > 0);
    // Truncated and foreign files are errors, not panics.
    assert!(replay(&rec[..rec.len() / 2]).is_err());
    assert!(replay(b"not an mcap file").is_err());
}
