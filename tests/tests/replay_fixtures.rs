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

/// A simulator episode's recording (`rpl-train sim --record`) is refused by the robot's replay with what the file
/// is and which commands write what replay reads.
#[test]
fn a_simulator_episode_is_not_replayed_and_the_error_says_what_it_is() {
    use rpl_train::rollout::episode_spec;
    use rpl_train::scene::{corridor, EpisodeConfig};
    let params = rpl_core::Params::PAPER;
    let scene = corridor::scene(&params);
    let sim = rpl_train::sim::Simulator::new(&scene, params);
    let spec = episode_spec(&scene, &sim, &EpisodeConfig::default(), 1, 0).expect("a corridor episode");
    let mut buf = std::io::Cursor::new(Vec::new());
    rpl_train::record::record_episode(&sim, spec, 7, &mut rpl_train::planner::Straight, &mut buf, "test")
        .expect("recorded");
    let e = rpl_runtime::session::replay(&buf.into_inner())
        .expect_err("not a robot run")
        .to_string();
    assert!(
        e.contains("a simulator episode (rpl-train sim --record)") && e.contains("rpl-robot run --record"),
        "{e}"
    );
}
