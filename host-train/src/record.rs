//! Episodes as MCAP files that Foxglove opens: the topics of [`rpl_record`] on the simulated clock
//! (step k at k · 100 ms), in the world frame, with the map drawn once (on `/map`, latched for a live view).

use crate::planner::Planner;
use crate::rollout::{run_episode_observed, EpisodeLog};
use crate::scene::EpisodeSpec;
use crate::sim::Simulator;
use rpl_core::laser::{beam_angle, N_BEAMS};
use rpl_record::{self as topics, Recorder};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::io::{Seek, Write};

/// Runs an episode and writes it to `out` as MCAP; returns its log.
pub fn record_episode<W: Write + Seek>(
    sim: &Simulator<'_>,
    spec: EpisodeSpec,
    noise_seed: u64,
    planner: &mut dyn Planner,
    out: W,
    description: &str,
) -> Result<EpisodeLog, String> {
    let err = |e: mcap::McapError| format!("MCAP: {e}");
    let mut rec = Recorder::new(out).map_err(err)?;
    let mut meta = BTreeMap::new();
    meta.insert("source".to_owned(), "rpl-train sim".to_owned());
    meta.insert("description".to_owned(), description.to_owned());
    meta.insert("scene".to_owned(), sim.scene.name.clone());
    rec.metadata("rpl.episode", meta).map_err(err)?;
    // The map once, as one LINE_LIST of its wall segments.
    let points: Vec<Value> = sim
        .scene
        .map
        .segments()
        .iter()
        .flat_map(|s| {
            [
                json!({"x": s.a.x, "y": s.a.y, "z": 0.0}),
                json!({"x": s.b.x, "y": s.b.y, "z": 0.0}),
            ]
        })
        .collect();
    let map_line = json!({ "type": 2, "pose": topics::pose(0.0, 0.0, 0.0), "thickness": 0.03, "scale_invariant": false, "points": points, "color": topics::color(0.4, 0.4, 0.4, 1.0), "colors": [], "indices": [] });
    rec.write(
        "/map",
        &topics::SCENE_UPDATE,
        0,
        &json!({ "deletions": [], "entities": [topics::entity(0, "world", "map", vec![], vec![], vec![map_line])] }),
    )
    .map_err(err)?;
    let goal = spec.goal;
    let layout = planner.observation();
    let mut failure: Option<String> = None;
    let log = run_episode_observed(sim, spec, noise_seed, planner, &mut |r| {
        if failure.is_some() {
            return;
        }
        let ns = r.step as u64 * 100_000_000;
        let p = r.pose;
        let mut people: Vec<Value> = r
            .pedestrians
            .iter()
            .map(|&(_, q)| topics::cylinder(q.x, q.y, 0.2, topics::color(0.23, 0.44, 0.83, 0.8)))
            .collect();
        if let Some(c) = r.companion {
            people.push(topics::cylinder(c.x, c.y, 0.2, topics::color(0.94, 0.63, 0.0, 0.9)));
        }
        let goal_sphere = json!({ "pose": topics::pose(goal.x, goal.y, 0.0), "size": { "x": 0.3, "y": 0.3, "z": 0.3 }, "color": topics::color(0.9, 0.2, 0.2, 1.0) });
        let ranges: Vec<f32> = r.ranges.iter().map(|&d| if d.is_finite() { d } else { 0.0 }).collect();
        let writes: [(&str, &topics::Schema, Value); 6] = [
            (
                "/tf",
                &topics::FRAME_TRANSFORM,
                json!({ "timestamp": topics::time(ns), "parent_frame_id": "world", "child_frame_id": "robot",
                "translation": { "x": p.x, "y": p.y, "z": 0.0 }, "rotation": topics::pose(p.x, p.y, p.phi)["orientation"].clone() }),
            ),
            (
                "/robot/pose",
                &topics::POSE_IN_FRAME,
                json!({ "timestamp": topics::time(ns), "frame_id": "world", "pose": topics::pose(p.x, p.y, p.phi) }),
            ),
            (
                "/laser",
                &topics::LASER_SCAN,
                json!({ "timestamp": topics::time(ns), "frame_id": "robot", "pose": topics::pose(0.0, 0.0, 0.0),
                "start_angle": beam_angle(0), "end_angle": beam_angle(N_BEAMS - 1), "ranges": ranges, "intensities": [] }),
            ),
            (
                "/scene",
                &topics::SCENE_UPDATE,
                json!({ "deletions": [], "entities": [topics::entity(ns, "world", "people", people, vec![goal_sphere], vec![])] }),
            ),
            (
                "/observation",
                &topics::OBSERVATION,
                topics::observation(ns, r.sensed.observation(layout), layout),
            ),
            (
                "/action",
                &topics::ACTION,
                json!({ "timestamp": topics::time(ns), "v_t": r.action.v_t, "v_r": r.action.v_r }),
            ),
        ];
        for (topic, schema, v) in writes {
            if let Err(e) = rec.write(topic, schema, ns, &v) {
                failure = Some(format!("MCAP: {e}"));
                return;
            }
        }
    });
    if let Some(f) = failure {
        return Err(f);
    }
    rec.finish().map_err(err)?;
    Ok(log)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::Straight;
    use crate::rollout::{episode_spec, NOISE};
    use crate::scene::{corridor, EpisodeConfig};
    use crate::seed::derive;
    use rpl_core::Params;

    #[test]
    fn a_recorded_corridor_episode_has_every_topic_each_step() {
        let params = Params::PAPER;
        let scene = corridor::scene(&params);
        let sim = Simulator::new(&scene, params);
        let spec = episode_spec(&scene, &sim, &EpisodeConfig::default(), 1, 0).unwrap();
        let mut buf = std::io::Cursor::new(Vec::new());
        let log = record_episode(&sim, spec, derive(1, 0, NOISE), &mut Straight, &mut buf, "test").unwrap();
        let bytes = buf.into_inner();
        let msgs: Vec<_> = mcap::MessageStream::new(&bytes)
            .unwrap()
            .collect::<Result<_, _>>()
            .unwrap();
        let count = |t: &str| msgs.iter().filter(|m| m.channel.topic == t).count();
        assert_eq!(count("/laser"), log.steps as usize);
        assert_eq!(count("/action"), log.steps as usize);
        assert_eq!(count("/scene"), log.steps as usize);
        assert_eq!(count("/map"), 1);
        // A live view advertises these before the first message: every topic written is among them.
        for m in &msgs {
            let schema = m.channel.schema.as_ref().map(|s| s.name.as_str());
            assert!(
                topics::SIMULATOR_TOPICS
                    .iter()
                    .any(|(t, s)| *t == m.channel.topic && s.map(|s| s.name) == schema),
                "{} is not in SIMULATOR_TOPICS",
                m.channel.topic
            );
        }
        let laser = msgs.iter().find(|m| m.channel.topic == "/laser").unwrap();
        assert_eq!(laser.channel.schema.as_ref().unwrap().name, "foxglove.LaserScan");
        let v: Value = serde_json::from_slice(&laser.data).unwrap();
        assert_eq!(v["ranges"].as_array().unwrap().len(), N_BEAMS);
    }
}
