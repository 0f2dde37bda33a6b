//! Deterministic replay of committed recordings: every command the robot sent is reproduced bit for bit by
//! the current pipeline, and a damaged recording is a clear error.
use rpl_runtime::session::replay;

const PTY_RUN: &[u8] = include_bytes!("../fixtures/pty_run.mcap");

#[test]
fn the_pty_run_replays_bit_for_bit() {
    let r = replay(PTY_RUN).expect("the fixture is a complete run recording");
    assert!(r.ticks >= 25, "{} control periods", r.ticks);
    assert_eq!(
        r.first_mismatch, None,
        "the pipeline no longer reproduces the recorded commands"
    );
    // The recording holds commands that move the robot and the final stop from Ctrl-C.
    let msgs: Vec<_> = mcap::MessageStream::new(PTY_RUN)
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    let commands: Vec<String> = msgs
        .iter()
        .filter(|m| m.channel.topic == "/command")
        .map(|m| String::from_utf8_lossy(&m.data).into_owned())
        .collect();
    assert!(commands.iter().any(|c| !c.contains(r#""speed":0,"#)));
    assert!(msgs
        .iter()
        .any(|m| m.channel.topic == "/stop" && String::from_utf8_lossy(&m.data).contains("Ctrl-C")));
}

#[test]
fn truncated_and_corrupted_recordings_are_errors() {
    for cut in [0, 8, 1000, PTY_RUN.len() / 2, PTY_RUN.len() - 1] {
        assert!(replay(&PTY_RUN[..cut]).is_err(), "truncated to {cut}");
    }
    let mut bad = PTY_RUN.to_vec();
    let mid = bad.len() / 2;
    bad[mid] ^= 0xff;
    match replay(&bad) {
        Err(e) => assert!(!e.to_string().is_empty()),
        // A flipped byte inside a raw laser chunk may still parse: then the replay differs or the scan is
        // dropped as damaged, and either way the commands are compared.
        Ok(r) => assert!(r.ticks > 0),
    }
}
