//! The robot's runtime against emulated devices over pseudo-terminals in the simulator's world
//! (`rpl-tools sim`): a scenario is deterministic, its recording replays bit for bit, and the committed
//! recordings made this way still replay.
use rpl_runtime::control::Filter;
use rpl_runtime::emulate::lockstep::Report;
use rpl_runtime::session::replay;
use rpl_tools::robot_sim::{run, Scenario};
use rpl_train::scene::{EpisodeConfig, Mode};
use std::io::Cursor;
use std::path::Path;

fn scenario<'a>(scene: &str, data: Option<&'a Path>, mode: Mode, seed: u64, episode: u64) -> Scenario<'a> {
    Scenario {
        data,
        config: EpisodeConfig {
            mode,
            ..EpisodeConfig::default()
        },
        ..Scenario::shipped(scene, seed, episode)
    }
}

fn recorded(s: &Scenario<'_>) -> (Report, Vec<u8>) {
    let mut out = Cursor::new(Vec::new());
    let (report, svg) = run(s, Some(&mut out)).expect("the emulated run completes");
    assert!(svg.starts_with("<svg") && svg.contains("</svg>"));
    (report, out.into_inner())
}

/// Every message: topic, log time and bytes, in file order.
fn messages(mcap_bytes: &[u8]) -> Vec<(String, u64, Vec<u8>)> {
    mcap::MessageStream::new(mcap_bytes)
        .expect("an MCAP file")
        .map(|m| {
            let m = m.expect("a complete message");
            (m.channel.topic.clone(), m.log_time, m.data.to_vec())
        })
        .collect()
}

#[test]
fn the_same_scenario_twice_gives_identical_topics_and_replays_bit_for_bit() {
    let s = scenario("corridor", None, Mode::Scn, 1, 0);
    let (r1, a) = recorded(&s);
    let (r2, b) = recorded(&s);
    assert_eq!(r1, r2);
    let (ma, mb) = (messages(&a), messages(&b));
    let decoded = |m: &[(String, u64, Vec<u8>)]| m.iter().filter(|x| !x.0.starts_with("/raw/")).count();
    assert!(decoded(&ma) > 200, "{} decoded messages", decoded(&ma));
    assert_eq!(ma.len(), mb.len());
    for (x, y) in ma.iter().zip(&mb) {
        assert_eq!(x, y, "first difference on {} at {} ns", x.0, x.1);
    }
    // The runtime ran the policy on what the emulated devices told it: observations, moving commands, the
    // world's people seen by the laser and tracked.
    let topic = |name: &str| ma.iter().filter(|m| m.0 == name).count();
    assert!(topic("/observation") > 30, "{}", topic("/observation"));
    assert!(ma
        .iter()
        .any(|m| m.0 == "/command" && !String::from_utf8_lossy(&m.2).contains(r#""speed":0,"#)));
    assert!(ma
        .iter()
        .any(|m| m.0 == "/people" && String::from_utf8_lossy(&m.2).matches("bottom_scale").count() >= 2));
    assert!(r1.world_end.is_some() || r1.stop.is_some());
    let check = replay(&a).expect("a complete recording");
    assert_eq!(check.first_mismatch, None);
    assert_eq!(check.ticks, r1.ticks);
}

#[test]
fn the_runtimes_filters_collide_less_often_in_the_corridor_and_are_recorded() {
    // The same 40 SCN episodes (seed 7) behind each filter and without one: the episodes that end in a hit
    // (`FILTERS="none orca search orca-search" SEED=7 docs/ablations/safety-filter/rig.sh corridor scn 40` counts
    // the same: none 13, orca 1, search 2, orca-search 1).
    let hits = |filter: Filter| -> usize {
        (0..40)
            .filter(|&k| {
                let s = Scenario {
                    filter,
                    ..scenario("corridor", None, Mode::Scn, 7, k)
                };
                let (report, _) = run(&s, None::<Cursor<Vec<u8>>>).expect("the emulated run completes");
                report.world_end.unwrap_or_default().starts_with('H')
            })
            .count()
    };
    let [none, orca, search, both] = Filter::ALL.map(hits);
    assert!(
        orca < none && search < none && both < none,
        "episodes ending in a hit: none {none}, orca {orca}, search {search}, orca-search {both}"
    );
    // The filter goes into the recording, and the replay runs with it.
    let runs: Vec<Vec<u8>> = Filter::ALL
        .into_iter()
        .map(|filter| {
            recorded(&Scenario {
                filter,
                ..scenario("corridor", None, Mode::Solo, 7, 2)
            })
            .1
        })
        .collect();
    assert_ne!(messages(&runs[0]), messages(&runs[1]));
    assert_ne!(messages(&runs[1]), messages(&runs[2]));
    for bytes in &runs {
        assert_eq!(replay(bytes).expect("a complete recording").first_mismatch, None);
    }
}

#[test]
fn another_seed_is_another_run() {
    let (_, a) = recorded(&scenario("corridor", None, Mode::Solo, 1, 0));
    let (_, b) = recorded(&scenario("corridor", None, Mode::Solo, 2, 0));
    assert_ne!(messages(&a), messages(&b));
}

#[test]
#[ignore = "needs the crowd data: RPL_DATA_DIR=DIR cargo test ... -- --include-ignored"]
fn an_emulated_eth_run_follows_the_recorded_crowd() {
    let dir = rpl_train::data::data_dir_for_tests();
    let s = scenario("eth", Some(&dir), Mode::Scn, 1, 2);
    let (report, bytes) = recorded(&s);
    assert!(report.ticks > 20, "{report:?}");
    let m = messages(&bytes);
    // The world's truth has the crowd in it, and the runtime tracked some of it.
    assert!(m
        .iter()
        .any(|x| x.0 == "/sim/truth" && String::from_utf8_lossy(&x.2).matches("bottom_scale").count() >= 4));
    assert_eq!(replay(&bytes).expect("a complete recording").first_mismatch, None);
}

#[test]
fn the_committed_emulated_runs_replay_bit_for_bit() {
    for (name, bytes) in [
        (
            "sim_corridor_scn.mcap",
            &include_bytes!("../fixtures/sim_corridor_scn.mcap")[..],
        ),
        (
            "sim_corridor_solo.mcap",
            &include_bytes!("../fixtures/sim_corridor_solo.mcap")[..],
        ),
    ] {
        assert!(bytes.len() < 1 << 20, "{name} is {} bytes", bytes.len());
        let r = replay(bytes).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(r.ticks > 20, "{name}: {} periods", r.ticks);
        assert_eq!(
            r.first_mismatch, None,
            "{name}: the pipeline no longer reproduces its commands"
        );
        for cut in [100, bytes.len() / 3, bytes.len() - 10] {
            assert!(replay(&bytes[..cut]).is_err(), "{name} cut to {cut} bytes");
        }
    }
}

#[test]
fn the_runtimes_tracks_follow_the_emulated_people_velocities() {
    // Six corridor solo episodes (seed 3): every confirmed track near a true person, past its first 5 scans.
    // Median velocity error 0.025 m/s (p75 0.066); 0.126 (p75 0.222) while the tracker placed a scan's people
    // from the tick's pose instead of the pose at the scan (2026-12-16).
    let mut errors: Vec<f32> = (0..6)
        .flat_map(|k| {
            let s = Scenario {
                measure_tracks: true,
                ..scenario("corridor", None, Mode::Solo, 3, k)
            };
            let (report, _) = run(&s, None::<Cursor<Vec<u8>>>).expect("the emulated run completes");
            report
                .track_errors
                .into_iter()
                .filter(|e| e.hits >= 5)
                .map(|e| e.velocity_error)
        })
        .collect();
    assert!(errors.len() > 100, "{} track periods", errors.len());
    errors.sort_by(f32::total_cmp);
    let (median, p75) = (errors[errors.len() / 2], errors[errors.len() * 3 / 4]);
    assert!(median < 0.06 && p75 < 0.12, "median {median}, p75 {p75} m/s");
}
