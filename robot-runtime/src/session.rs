//! A run of the control loop with its recording, and the replay of a recording.
//!
//! Times are integer nanoseconds since the start of the run, converted to seconds in one place
//! ([`seconds`]), so a replay computes exactly the times the run computed. A recording holds the setup and
//! the policy file (metadata `rpl.setup`, attachment `policy.rplw`), every byte of every port in both
//! directions, and per control period the tick, the observation, the action and the Kobuki command: a replay
//! needs nothing else.

use crate::control::{Controller, Filter, Goal, Policy, Port, Setup, Tick, Timeouts};
use crate::kobuki::Command;
use crate::timing::{Phases, Timing};
use rpl_core::{rplw, Point};
use rpl_record::{self as topics, Recorder};
use serde_json::json;
use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::time::{Duration, Instant};

/// Nanoseconds to the controller's seconds.
pub fn seconds(ns: u64) -> f64 {
    ns as f64 / 1e9
}

pub fn port_name(p: Port) -> &'static str {
    match p {
        Port::Laser => "laser",
        Port::Base => "base",
        Port::Uwb => "uwb",
    }
}

fn port_of(name: &str) -> Option<Port> {
    match name {
        "laser" => Some(Port::Laser),
        "base" => Some(Port::Base),
        "uwb" => Some(Port::Uwb),
        _ => None,
    }
}

/// Errors of a session or a replay.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    #[error("recording: {0}")]
    Mcap(#[from] mcap::McapError),
    #[error("policy file: {0}")]
    Policy(rplw::RplwError),
    #[error("not a run recording: {0}")]
    NotARun(String),
}

/// The setup as recording metadata.
fn setup_metadata(setup: &Setup, policy_checksum: u32) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    m.insert("robot_tag".into(), setup.robot_tag.clone());
    m.insert("companion_tag".into(), setup.companion_tag.clone().unwrap_or_default());
    m.insert(
        "goal".into(),
        match &setup.goal {
            Goal::Tag(id) => format!("tag:{id}"),
            Goal::Fixed(p) => format!("fixed:{:08x},{:08x}", p.x.to_bits(), p.y.to_bits()),
        },
    );
    let t = setup.timeouts;
    m.insert(
        "timeouts".into(),
        format!(
            "{:016x},{:016x},{:016x}",
            t.laser.to_bits(),
            t.base.to_bits(),
            t.uwb.to_bits()
        ),
    );
    if let Some(h) = setup.initial_heading {
        m.insert("initial_heading".into(), format!("{:08x}", h.to_bits()));
    }
    m.insert("filter".into(), setup.filter.name().into());
    m.insert("policy_checksum".into(), format!("{policy_checksum:08x}"));
    m
}

fn setup_from_metadata(m: &BTreeMap<String, String>) -> Result<Setup, SessionError> {
    let bad = |what: &str| SessionError::NotARun(format!("bad or missing '{what}' in rpl.setup"));
    let get = |k: &str| m.get(k).ok_or_else(|| bad(k));
    let goal = get("goal")?;
    let goal = if let Some(id) = goal.strip_prefix("tag:") {
        Goal::Tag(id.to_owned())
    } else {
        let xy = goal.strip_prefix("fixed:").ok_or_else(|| bad("goal"))?;
        let (x, y) = xy.split_once(',').ok_or_else(|| bad("goal"))?;
        let f = |s: &str| u32::from_str_radix(s, 16).map(f32::from_bits).map_err(|_| bad("goal"));
        Goal::Fixed(Point::new(f(x)?, f(y)?))
    };
    let t: Vec<f64> = get("timeouts")?
        .split(',')
        .map(|s| {
            u64::from_str_radix(s, 16)
                .map(f64::from_bits)
                .map_err(|_| bad("timeouts"))
        })
        .collect::<Result<_, _>>()?;
    if t.len() != 3 {
        return Err(bad("timeouts"));
    }
    let companion = get("companion_tag")?;
    // Absent from recordings made before the option existed.
    let initial_heading = match m.get("initial_heading") {
        None => None,
        Some(h) => Some(
            u32::from_str_radix(h, 16)
                .map(f32::from_bits)
                .map_err(|_| bad("initial_heading"))?,
        ),
    };
    // Absent from recordings made before the filters existed: they drove the policy alone.
    let filter = match m.get("filter").map(String::as_str) {
        None => Filter::None,
        Some(name) => Filter::ALL
            .into_iter()
            .find(|f| f.name() == name)
            .ok_or_else(|| bad("filter"))?,
    };
    Ok(Setup {
        filter,
        robot_tag: get("robot_tag")?.clone(),
        companion_tag: (!companion.is_empty()).then(|| companion.clone()),
        goal,
        initial_heading,
        timeouts: Timeouts {
            laser: t[0],
            base: t[1],
            uwb: t[2],
        },
    })
}

/// The control loop with an optional recording.
pub struct Session<W: Write + Seek> {
    pub controller: Controller,
    recorder: Option<Recorder<W>>,
    ticks: u64,
    timing: Timing,
    /// The last tick's compute, until its command's write time comes ([`Session::command_written`]).
    last_compute: Option<(u64, Phases, Duration)>,
}

impl<W: Write + Seek> Session<W> {
    /// Starts a session with the policy file `policy` (its Params are the ones it was trained with).
    pub fn new(setup: Setup, policy: &[u8], record: Option<W>) -> Result<Self, SessionError> {
        Self::with_live(setup, policy, record, None)
    }

    /// [`Session::new`], and every message of the recording also handed to a live view through `live`.
    pub fn with_live(
        setup: Setup,
        policy: &[u8],
        record: Option<W>,
        live: Option<rpl_record::live::Tap>,
    ) -> Result<Self, SessionError> {
        let decoded = Policy::decode(policy).map_err(SessionError::Policy)?;
        let mut recorder = Recorder::open(record, live)?;
        if let Some(r) = recorder.as_mut() {
            r.metadata("rpl.setup", setup_metadata(&setup, decoded.checksum))?;
            r.attach("policy.rplw", policy)?;
        }
        Ok(Session {
            controller: Controller::new(setup, decoded),
            recorder,
            ticks: 0,
            timing: Timing::default(),
            last_compute: None,
        })
    }

    /// Bytes received on `port` at `t_ns`.
    pub fn received(&mut self, port: Port, t_ns: u64, bytes: &[u8]) -> Result<(), SessionError> {
        if let Some(r) = self.recorder.as_mut() {
            r.write_bytes(&topics::raw_topic(port_name(port), true), t_ns, bytes)?;
        }
        self.controller.receive(port, seconds(t_ns), bytes);
        Ok(())
    }

    /// Bytes sent on `port` at `t_ns` (start-up requests; the ticks record their own).
    pub fn sent(&mut self, port: Port, t_ns: u64, bytes: &[u8]) -> Result<(), SessionError> {
        if let Some(r) = self.recorder.as_mut() {
            r.write_bytes(&topics::raw_topic(port_name(port), false), t_ns, bytes)?;
        }
        Ok(())
    }

    /// Stops the robot for a reason from outside the loop (Ctrl-C, a lost port), recorded so that a replay
    /// stops at the same period.
    pub fn stop(&mut self, t_ns: u64, why: String) -> Result<(), SessionError> {
        if let Some(r) = self.recorder.as_mut() {
            r.write(
                "/stop",
                &topics::STOP,
                t_ns,
                &json!({ "timestamp": topics::time(t_ns), "reason": why }),
            )?;
        }
        self.controller.stop(why);
        Ok(())
    }

    /// One control period at `t_ns`: the bytes to send.
    pub fn tick(&mut self, t_ns: u64) -> Result<Tick, SessionError> {
        let tick = self.controller.tick(seconds(t_ns));
        self.ticks += 1;
        let recording = Instant::now();
        self.record_tick(t_ns, &tick)?;
        let record = recording.elapsed();
        self.timing.add(tick.phases, record);
        self.last_compute = Some((t_ns, tick.phases, record));
        Ok(tick)
    }

    /// The run's timing so far ([`crate::timing`]).
    pub fn timing(&self) -> &Timing {
        &self.timing
    }

    /// On the robot: the last tick's command was written to the base at `written_ns` (the loop's clock). Adds
    /// the scan-to-command latency and records the tick's `/timing` (only real runs call this: the emulators'
    /// lockstep recordings stay the same bytes for the same seed).
    pub fn command_written(&mut self, written_ns: u64) -> Result<(), SessionError> {
        let Some((t_ns, phases, record)) = self.last_compute.take() else {
            return Ok(());
        };
        let latency = self
            .controller
            .latest_scan_arrival()
            .map(|arrived| Duration::from_secs_f64((seconds(written_ns) - arrived).max(0.0)));
        if let Some(l) = latency {
            self.timing.scan_to_command.add(l);
        }
        if let Some(r) = self.recorder.as_mut() {
            let us = |d: Duration| d.as_secs_f64() * 1e6;
            r.write(
                "/timing",
                &topics::TIMING,
                t_ns,
                &json!({ "timestamp": topics::time(t_ns), "perception_us": us(phases.perception),
                    "policy_us": us(phases.policy), "filters_us": us(phases.filters), "record_us": us(record),
                    "compute_us": us(phases.total() + record),
                    "written_after_tick_us": (written_ns.saturating_sub(t_ns)) as f64 / 1e3,
                    "scan_to_command_ms": latency.map(|l| l.as_secs_f64() * 1e3) }),
            )?;
        }
        Ok(())
    }

    fn record_tick(&mut self, t_ns: u64, tick: &Tick) -> Result<(), SessionError> {
        if let Some(r) = self.recorder.as_mut() {
            let ts = topics::time(t_ns);
            let stopped = tick.stopped.as_ref().map(|s| format!("{s:?}"));
            r.write(
                "/tick",
                &topics::TICK,
                t_ns,
                &json!({ "timestamp": ts, "t": seconds(t_ns), "stopped": stopped }),
            )?;
            if let Some(o) = &tick.observation {
                r.write(
                    "/observation",
                    &topics::OBSERVATION,
                    t_ns,
                    &topics::observation(t_ns, o, self.controller.layout()),
                )?;
            }
            r.write(
                "/action",
                &topics::ACTION,
                t_ns,
                &json!({ "timestamp": ts, "v_t": tick.action.v_t, "v_r": tick.action.v_r,
                    "policy": tick.proposed.map(|a| json!({ "v_t": a.v_t, "v_r": a.v_r })),
                    "in_charge": tick.in_charge.name(), "in_charge_level": tick.in_charge.level() }),
            )?;
            if let Command::BaseControl { speed, radius } = tick.command {
                r.write(
                    "/command",
                    &topics::KOBUKI_COMMAND,
                    t_ns,
                    &json!({ "timestamp": ts, "speed": speed, "radius": radius }),
                )?;
            }
            for (port, bytes) in &tick.send {
                r.write_bytes(&topics::raw_topic(port_name(*port), false), t_ns, bytes)?;
            }
            // What the robot perceived, for Foxglove (odometry frame "odom", robot frame "robot").
            let pose = self.controller.odometry_pose();
            r.write("/tf", &topics::FRAME_TRANSFORM, t_ns, &json!({ "timestamp": ts, "parent_frame_id": "odom", "child_frame_id": "robot",
                "translation": { "x": pose.x, "y": pose.y, "z": 0.0 }, "rotation": topics::pose(0.0, 0.0, pose.phi)["orientation"].clone() }))?;
            r.write(
                "/robot/pose",
                &topics::POSE_IN_FRAME,
                t_ns,
                &json!({ "timestamp": ts, "frame_id": "odom", "pose": topics::pose(pose.x, pose.y, pose.phi) }),
            )?;
            if let Some((first, values)) = self.controller.latest_scan() {
                // In f64, so that JSON writes millimetres as "1.234" (an f32 widened would print 17 digits).
                let ranges: Vec<f64> = values
                    .iter()
                    .map(|&v| if v >= 20 { v as f64 / 1000.0 } else { 0.0 })
                    .collect();
                let end = first.saturating_add(values.len().saturating_sub(1) as u16);
                r.write("/laser", &topics::LASER_SCAN, t_ns, &json!({ "timestamp": ts, "frame_id": "robot", "pose": topics::pose(0.0, 0.0, 0.0),
                    "start_angle": rpl_core::laser::step_angle(first), "end_angle": rpl_core::laser::step_angle(end), "ranges": ranges, "intensities": [] }))?;
            }
            let (companion, goal) = self.controller.companion_and_goal();
            let spheres: Vec<serde_json::Value> = goal
                .map(|g| topics::sphere(g.x, g.y, 0.3, topics::color(0.9, 0.2, 0.2, 1.0)))
                .into_iter()
                .collect();
            let people: Vec<serde_json::Value> = self
                .controller
                .people()
                .iter()
                .filter(|p| p.confirmed())
                .map(|p| {
                    topics::cylinder(
                        p.position().x,
                        p.position().y,
                        0.2,
                        topics::color(0.23, 0.44, 0.83, 0.8),
                    )
                })
                .chain(companion.map(|c| topics::cylinder(c.x, c.y, 0.2, topics::color(0.94, 0.63, 0.0, 0.9))))
                .collect();
            let scene = topics::scene_update(vec![
                topics::entity(t_ns, "odom", "people", people, vec![], vec![]),
                topics::entity(t_ns, "odom", "goal", vec![], spheres, vec![]),
            ]);
            r.write("/people", &topics::SCENE_UPDATE, t_ns, &scene)?;
            if self.ticks % 10 == 0 {
                r.flush()?;
            }
        }
        Ok(())
    }

    /// Writes `value` on `topic` when recording (a simulator's ground truth beside the run's own topics; replay
    /// ignores topics it does not know).
    pub fn annotate(
        &mut self,
        topic: &str,
        schema: &topics::Schema,
        t_ns: u64,
        value: &serde_json::Value,
    ) -> Result<(), SessionError> {
        if let Some(r) = self.recorder.as_mut() {
            r.write(topic, schema, t_ns, value)?;
        }
        Ok(())
    }

    /// Adds a metadata record to the recording (and the live view).
    pub fn metadata(&mut self, name: &str, entries: BTreeMap<String, String>) -> Result<(), SessionError> {
        if let Some(r) = self.recorder.as_mut() {
            r.metadata(name, entries)?;
        }
        Ok(())
    }

    /// Completes the recording.
    /// On a real run (when commands' write times were given), the timing's summary goes in as `rpl.timing`.
    pub fn finish(self) -> Result<(), SessionError> {
        if let Some(mut r) = self.recorder {
            if self.timing.scan_to_command.count() > 0 {
                r.metadata("rpl.timing", self.timing.metadata())?;
            }
            r.finish()?;
        }
        Ok(())
    }
}

/// The result of a replay.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplayReport {
    pub ticks: u64,
    /// The first tick whose produced bytes differ from the recorded ones: (time ns, recorded, produced).
    pub first_mismatch: Option<(u64, Vec<u8>, Vec<u8>)>,
}

/// Feeds a recording's received bytes at their times through a fresh controller and compares each tick's
/// Kobuki bytes with the recorded ones.
pub fn replay(recording: &[u8]) -> Result<ReplayReport, SessionError> {
    let summary = mcap::Summary::read(recording)?
        .ok_or_else(|| SessionError::NotARun("no summary (an unfinished file?)".into()))?;
    let named = |name: &str| summary.metadata_indexes.iter().any(|m| m.name == name);
    let setup_meta = summary
        .metadata_indexes
        .iter()
        .find(|m| m.name == "rpl.setup")
        .ok_or_else(|| {
            SessionError::NotARun(if named("rpl.episode") {
                "a simulator episode (rpl-train sim --record), not a robot run: open it in Foxglove, or inspect it \
                 with `rpl-tools mcap info`; `rpl-robot replay` reads what `rpl-robot run --record` and \
                 `rpl-tools sim --record` write"
                    .into()
            } else {
                "no rpl.setup metadata: `rpl-robot replay` reads what `rpl-robot run --record` and `rpl-tools sim \
                 --record` write"
                    .into()
            })
        })?;
    // rpl_record's, not mcap's: an index pointing outside a damaged file must be an error, not a panic.
    let meta = rpl_record::metadata_at(recording, setup_meta)?;
    let policy_index = summary
        .attachment_indexes
        .iter()
        .find(|a| a.name == "policy.rplw")
        .ok_or_else(|| SessionError::NotARun("no policy.rplw attachment".into()))?;
    let policy = rpl_record::attachment_at(recording, policy_index)?;
    let decoded = Policy::decode(&policy.data).map_err(SessionError::Policy)?;
    let setup = setup_from_metadata(&meta.metadata)?;
    let mut controller = Controller::new(setup, decoded);
    let mut report = ReplayReport {
        ticks: 0,
        first_mismatch: None,
    };
    let mut pending: Option<(u64, Vec<u8>)> = None;
    // rpl_record::messages, not mcap's MessageStream: a damaged file must not abort the process.
    for msg in rpl_record::messages(recording) {
        let msg = msg?;
        let topic = msg.channel.topic.as_str();
        let t = msg.log_time;
        if let Some(rest) = topic.strip_prefix("/raw/") {
            let (port, dir) = rest
                .split_once('/')
                .ok_or_else(|| SessionError::NotARun(format!("topic {topic}")))?;
            let port = port_of(port).ok_or_else(|| SessionError::NotARun(format!("topic {topic}")))?;
            if dir == "rx" {
                controller.receive(port, seconds(t), &msg.data);
            } else if port == Port::Base {
                if let Some((pt, produced)) = pending.take() {
                    if pt == t && produced != msg.data && report.first_mismatch.is_none() {
                        report.first_mismatch = Some((t, msg.data.clone(), produced));
                    }
                }
            }
        } else if topic == "/stop" {
            let v: serde_json::Value =
                serde_json::from_slice(&msg.data).map_err(|e| SessionError::NotARun(format!("/stop: {e}")))?;
            controller.stop(v["reason"].as_str().unwrap_or("external").to_owned());
        } else if topic == "/tick" {
            let tick = controller.tick(seconds(t));
            report.ticks += 1;
            pending = tick
                .send
                .into_iter()
                .find(|(p, _)| *p == Port::Base)
                .map(|(_, b)| (t, b));
        }
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_filter_round_trips_and_older_recordings_ran_without_one() {
        let setup = |filter| Setup {
            robot_tag: "0001".into(),
            companion_tag: None,
            goal: Goal::Fixed(Point::new(6.0, 0.5)),
            initial_heading: None,
            filter,
            timeouts: Timeouts::default(),
        };
        for filter in Filter::ALL {
            let m = setup_metadata(&setup(filter), 7);
            assert_eq!(setup_from_metadata(&m).unwrap().filter, filter);
        }
        let mut m = setup_metadata(&setup(Filter::Orca), 7);
        m.remove("filter");
        assert_eq!(setup_from_metadata(&m).unwrap().filter, Filter::None);
        m.insert("filter".into(), "maybe".into());
        let e = setup_from_metadata(&m).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(e.contains("'filter'"), "{e}");
    }
}
