//! Throwaway diagnostic: the companion distance over time, network behind both filters vs straight behind both.
use rpl_core::Params;
use rpl_train::planner::{self, OrcaConfig, OrcaSensing, Planner, PolicyPlanner, ShieldedPolicy, Straight};
use rpl_train::rollout::{episode_spec, run_episode, NOISE};
use rpl_train::scene::{registry, EpisodeConfig, Mode};
use rpl_train::search::GuardedPolicy;
use rpl_train::seed::derive;
use rpl_train::sim::crowd::Pedestrians;
use rpl_train::sim::Simulator;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let data = std::path::PathBuf::from(&args[1]);
    let policy = planner::load_policy(std::path::Path::new(&args[2])).unwrap();
    let peds = if args.get(3).map(String::as_str) == Some("replay") {
        Pedestrians::Replay
    } else {
        Pedestrians::Human
    };
    let params: Params = policy.params;
    let scene = registry::load_scene("eth", &params, Some(&data)).unwrap();
    let sim = Simulator::new(&scene, params);
    let config = EpisodeConfig {
        mode: Mode::Scn,
        pedestrians: peds,
        ..Default::default()
    };
    let orca = OrcaConfig {
        sensing: OrcaSensing::Robot,
        ..OrcaConfig::DEFAULT
    };
    let marks = [0usize, 5, 10, 20, 30, 50, 100, 150, 200];
    for name in ["network", "network-alone", "straight"] {
        let mut sums = vec![(0.0f64, 0usize); marks.len()];
        let mut speed = vec![(0.0f64, 0usize); marks.len()];
        let mut first_over = (0.0f64, 0usize);
        for k in 0..300u64 {
            let Some(spec) = episode_spec(&scene, &sim, &config, 0, k) else {
                continue;
            };
            let mut p: Box<dyn Planner> = if name == "network-alone" {
                Box::new(PolicyPlanner::new(policy.weights.clone(), policy.layout))
            } else if name == "network" {
                Box::new(GuardedPolicy::as_on_the_robot(ShieldedPolicy::new(
                    PolicyPlanner::new(policy.weights.clone(), policy.layout),
                    &params,
                    orca,
                )))
            } else {
                Box::new(GuardedPolicy::as_on_the_robot(ShieldedPolicy::new(
                    Straight, &params, orca,
                )))
            };
            let log = run_episode(&sim, spec, derive(0, k, NOISE), p.as_mut());
            let d: Vec<f32> = log
                .poses
                .iter()
                .zip(&log.companion)
                .map(|(a, c)| a.position().distance(*c))
                .collect();
            for (i, &m) in marks.iter().enumerate() {
                if m < d.len() {
                    sums[i].0 += d[m] as f64;
                    sums[i].1 += 1;
                }
                if m + 1 < log.poses.len() {
                    speed[i].0 += (log.poses[m + 1].position().distance(log.poses[m].position()) / 0.1) as f64;
                    speed[i].1 += 1;
                }
            }
            if let Some(t) = d.iter().position(|&x| x > 1.5) {
                first_over.0 += t as f64 * 0.1;
                first_over.1 += 1;
            }
        }
        println!("{name}: mean companion distance at step {:?}", marks);
        println!(
            "  {:?}",
            sums.iter()
                .map(|(s, n)| format!("{:.2} (n{n})", s / *n as f64))
                .collect::<Vec<_>>()
        );
        println!(
            "  robot speed {:?}",
            speed
                .iter()
                .map(|(s, n)| format!("{:.2}", s / *n as f64))
                .collect::<Vec<_>>()
        );
        println!(
            "  trials passing 1.5 m: {}, mean first time {:.1} s",
            first_over.1,
            first_over.0 / first_over.1.max(1) as f64
        );
    }
}
