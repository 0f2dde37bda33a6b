//! The control period's compute on this machine: `rpl-robot`'s runtime (perception, the shipped policy, both
//! safety filters, the recording into memory) against the emulated devices in the embedded corridor, SCN,
//! episodes 0-19 of seed 1, every tick timed on the wall clock (rpl_runtime::timing). Prints p50 / p99 / max per
//! phase and the CPU. Not criterion: the issue is the tail, which a mean hides.
//!
//! With `live`, each episode runs twice, one after the other: as above, and with a live view (rpl-live) that a
//! headless viewer subscribed to every topic reads as fast as it can; both summaries are printed.
//!
//! cargo bench -p rpl-tools --bench control_period [-- EPISODES] [live]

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

/// A live view with a viewer subscribed to every topic, reading and discarding in its own thread.
fn live_view() -> (rpl_live::Live, std::thread::JoinHandle<u64>) {
    let topics = [rpl_record::ROBOT_TOPICS, rpl_record::EMULATED_TOPICS].concat();
    let live = rpl_live::Live::serve("127.0.0.1:0", rpl_live::Options::new("bench", &topics)).expect("a free port");
    let mut v = rpl_live::viewer::Viewer::connect(live.port(), std::time::Duration::from_millis(200)).expect("connect");
    v.read_until(50, |v, _| v.channels.len() >= topics.len())
        .expect("advertised");
    v.subscribe_all().expect("subscribe");
    assert!(live.wait_for_subscriptions(topics.len(), std::time::Duration::from_secs(20)));
    let reader = std::thread::spawn(move || {
        let mut n = 0;
        let _ = v.read_until(usize::MAX, |_, e| {
            n += matches!(e, rpl_live::viewer::Event::Message { .. }) as u64;
            matches!(e, rpl_live::viewer::Event::Closed)
        });
        n
    });
    (live, reader)
}

fn timed(scenario: &Scenario<'_>) -> Timing {
    match run_timed(scenario, Some(std::io::Cursor::new(Vec::new()))) {
        Ok((_, timing)) => timing,
        Err(e) => {
            eprintln!("episode {}: {e}", scenario.episode);
            std::process::exit(1);
        }
    }
}

fn main() {
    // `cargo bench` passes --bench; an optional number is the episode count.
    let episodes: u64 = std::env::args().skip(1).find_map(|a| a.parse().ok()).unwrap_or(20);
    let with_live = std::env::args().any(|a| a == "live");
    let (mut all, mut all_live) = (Timing::default(), Timing::default());
    let view = with_live.then(live_view);
    for episode in 0..episodes {
        let scenario = Scenario::shipped("corridor", 1, episode);
        all.merge(&timed(&scenario));
        if let Some((live, _)) = &view {
            all_live.merge(&timed(&Scenario {
                live: Some(live.tap()),
                ..scenario
            }));
        }
    }
    println!("control period, rpl-robot's runtime behind both filters (orca-search), recording to memory");
    println!("corridor SCN, seed 1, episodes 0-{}, on {}", episodes - 1, cpu());
    println!("{}", all.summary());
    if let Some((live, reader)) = view {
        let counts = live.finish();
        let received = reader.join().unwrap_or(0);
        println!(
            "with a live view and a viewer reading every topic (each episode run right after the one above; {} messages queued, {} dropped, {received} received):",
            counts.pushed, counts.dropped
        );
        println!("{}", all_live.summary());
    }
}
