//! The 10 Hz control loop, sans-IO: received bytes go in with their receive times, and every period
//! [`Controller::tick`] gives the Kobuki command to send. The same code runs on the robot (fed by the serial
//! ports) and in replay (fed by a recording), so a replay reproduces the commands exactly.
//!
//! Each tick: newest inputs → rpl-core observation → policy step → clamped action → the base's acceleration
//! limits → Kobuki Base Control by the official (v, ω) conversion.
//!
//! Safety, checked every tick (so the robot is stopped within one period, with the reason):
//! - a stale input: no laser scan for [`Timeouts::laser`], no base feedback for [`Timeouts::base`], no
//!   position of the robot's own UWB tag for [`Timeouts::uwb`] (defaults 0.3 s, 0.2 s, 1.0 s: three scan
//!   periods, ten feedback periods, ten tag updates);
//! - a bumper, cliff or wheel-drop event in the base's feedback;
//! - the goal reached (the paper's 0.8 m).
//!
//! A stop is commanded at once, bypassing the acceleration limits (the base brakes as hard as it can), and is
//! final for the run: the loop then sends zero velocity every tick.
//!
//! Start-up (as the official drivers do it): SCIP2.0 then MD streaming (which turns the laser on) to the
//! Hokuyo; the version request (id 9, 0x000B) to the Kobuki; two carriage returns, then `lec` to the DWM1001
//! listener. Until the UWB frame is aligned with odometry (the robot must have moved 0.5 m,
//! [`crate::odometry::FrameAligner`]) the robot drives straight ahead at 0.15 m/s, unless an obstacle is
//! within 0.6 m ahead; then the policy takes over.

use crate::codec::Decoder;
use crate::hokuyo::{ReplyBody, ReplyParser, Request};
use crate::kobuki::{base_control, limit_acceleration, Command, FeedbackDecoder};
use crate::odometry::{uwb_point, FrameAligner, Odometry};
use crate::perception::{self, Tracker};
use crate::uwb::{ListenerDecoder, ShellLine};
use rpl_core::observation::{nearest_pedestrians, Layout, Observation, ObstacleFeatures, PedestrianSlots};
use rpl_core::policy::{self, LstmState, PolicyWeights};
use rpl_core::search;
use rpl_core::shield::{self, Shield};
use rpl_core::tracking::Tracked;
use rpl_core::{Action, Params, Point, Polar, Pose};

/// The three serial devices.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Port {
    Laser,
    Base,
    Uwb,
}

/// Input timeouts (s).
#[derive(Clone, Copy, Debug)]
pub struct Timeouts {
    pub laser: f64,
    pub base: f64,
    pub uwb: f64,
}

impl Default for Timeouts {
    fn default() -> Self {
        Timeouts {
            laser: 0.3,
            base: 0.2,
            uwb: 1.0,
        }
    }
}

/// Why the robot stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum StopReason {
    StaleLaser,
    StaleBase,
    StaleUwb,
    Bumper(u8),
    Cliff(u8),
    WheelDrop(u8),
    GoalReached,
    /// The operator (Ctrl-C) or a lost port, said by the caller.
    External(String),
}

/// Where the goal is.
#[derive(Clone, Debug, PartialEq)]
pub enum Goal {
    /// A UWB tag placed at the goal (its 4-hex-digit id).
    Tag(String),
    /// Fixed UWB-frame coordinates (m).
    Fixed(Point),
}

/// What the loop needs to know about the installation. (The Params are not here: they come with the policy,
/// [`Policy::params`], the one source of them on the robot.)
#[derive(Clone, Debug)]
pub struct Setup {
    /// The robot's own UWB tag.
    pub robot_tag: String,
    /// The companion's UWB tag (None: the synthesized companion of the paper's non-SCN mode).
    pub companion_tag: Option<String>,
    pub goal: Goal,
    /// The robot's heading in the UWB frame at start (rad, counter-clockwise from the anchors' x axis), when
    /// the operator knows it: the UWB alignment starts from it, so the policy drives from the first period
    /// instead of after the 0.5 m creep; moving on refines it.
    pub initial_heading: Option<f32>,
    /// What stands between the policy's command and the motors ([`Filter`]). Recordings made before it existed
    /// replay with [`Filter::None`].
    pub filter: Filter,
    pub timeouts: Timeouts,
}

/// What stands between the policy's command and the motors (a departure from the paper; docs/results.md, "The shipped
/// policy").
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Filter {
    /// The policy alone (the paper's).
    None,
    /// ORCA as a safety filter ([`rpl_core::shield`]): among the tracked people, the companion and the laser's
    /// obstacle points.
    Orca,
    /// The receding-horizon search as a predictive filter ([`rpl_core::search::plan`] over a
    /// [`rpl_core::search::RobotWorld`]): the policy's command unless no continuation of it within 3 s avoids
    /// a predicted collision or a lost companion.
    Search,
    /// Both, ORCA's first: the policy's command through the shield, the shield's command through the search
    /// (in the simulator, `rpl-train eval --planner policy-orca-search`, the best or level with the best of the
    /// two alone in every cell but replayed ETH SCN; `docs/ablations.md`, "The robot's perception on the emulated devices").
    OrcaSearch,
}

impl Filter {
    pub const ALL: [Filter; 4] = [Filter::None, Filter::Orca, Filter::Search, Filter::OrcaSearch];

    /// The name recordings use (`rpl.setup`'s `filter`) and the command line takes.
    pub fn name(self) -> &'static str {
        match self {
            Filter::None => "none",
            Filter::Orca => "orca",
            Filter::Search => "search",
            Filter::OrcaSearch => "orca-search",
        }
    }
}

const PERIOD: f32 = 0.1;

/// The laser track within this distance (m) of the companion's UWB position is the companion's own.
const COMPANION_GATE: f32 = 0.6;

/// A policy as its `.rplw` file gives it (the one type of rpl-core, shared with the trainer).
pub use rpl_core::rplw::Policy;

/// What one tick decided.
#[derive(Clone, Debug)]
pub struct Tick {
    /// Bytes to send, per port.
    pub send: Vec<(Port, Vec<u8>)>,
    pub observation: Option<Observation>,
    /// The action sent (after clamping and acceleration limits).
    pub action: Action,
    pub command: Command,
    /// Set once the robot has stopped.
    pub stopped: Option<StopReason>,
}

/// What an emulated world tells the safety filters of the people ([`Controller::filters_see`]; research).
#[derive(Clone, Debug, PartialEq)]
pub enum Truth {
    /// These people and companion instead of the tracker's and the UWB's.
    People(Vec<Tracked>, Option<Tracked>),
    /// As `People`, and the policy's observation takes these people too (in place of the tracker's).
    Everything(Vec<Tracked>, Option<Tracked>),
    /// The tracker's people and companion, each with the velocity of the nearest of these within
    /// [`Truth::MATCH`] (a ghost keeps its own).
    Velocities(Vec<Tracked>),
}

impl Truth {
    /// How near (m) a true person must be to a track to lend it their velocity.
    pub const MATCH: f32 = 0.5;
}

/// The control loop's state.
pub struct Controller {
    setup: Setup,
    weights: Box<PolicyWeights>,
    /// The observation the policy takes (its file's).
    layout: Layout,
    /// The policy's Params (its file's).
    params: Params,
    /// The motion layout's slot per tracked person.
    slots: PedestrianSlots,
    lstm: LstmState,
    hokuyo: ReplyParser,
    kobuki: FeedbackDecoder,
    uwb: ListenerDecoder,
    odometry: Odometry,
    aligner: FrameAligner,
    tracker: Tracker,
    scan: Option<(f64, Vec<Polar>)>,
    /// The odometry pose when the newest scan arrived: its points are seen from there, not from where the robot
    /// is at the tick (on the emulated devices 50 ms on: at the policy's π/3 rad/s and 0.7 m/s, 0.05 rad and 3.5
    /// cm away, 0.2 m at 4 m's range). The URG sweeps for 100 ms before it sends, so a beam is still up to that
    /// much older than its arrival; the scan is taken as one instant.
    scan_pose: Pose,
    /// The newest scan's raw values (mm; below 20: error codes) and its first step, for recordings.
    raw_scan: Option<(u16, Vec<u32>)>,
    scan_used: Option<f64>,
    /// At this tick, how long ago (s) the scan behind the tracks arrived: the filters see people moved on by it.
    track_age: f32,
    last_feedback: Option<f64>,
    tags: std::collections::HashMap<String, (f64, Point)>,
    action: Action,
    stopped: Option<StopReason>,
    /// The ORCA filter (used with [`Filter::Orca`] and [`Filter::OrcaSearch`]).
    shield: Shield,
    /// Research on emulated devices only ([`Controller::filters_see`]).
    truth: Option<Truth>,
}

impl Controller {
    pub fn new(setup: Setup, policy: Policy) -> Self {
        let aligner = setup
            .initial_heading
            .map_or_else(FrameAligner::default, FrameAligner::starting_at);
        Controller {
            setup,
            weights: policy.weights,
            layout: policy.layout,
            params: policy.params,
            slots: PedestrianSlots::default(),
            lstm: LstmState::ZERO,
            hokuyo: ReplyParser::new(),
            kobuki: FeedbackDecoder::new(),
            uwb: ListenerDecoder::new(),
            odometry: Odometry::default(),
            aligner,
            tracker: Tracker::default(),
            scan: None,
            scan_pose: Pose::default(),
            raw_scan: None,
            scan_used: None,
            track_age: 0.0,
            last_feedback: None,
            tags: Default::default(),
            action: Action::STOP,
            stopped: None,
            shield: Shield::new(&policy.params),
            truth: None,
        }
    }

    /// The bytes that start the devices.
    pub fn startup() -> Vec<(Port, Vec<u8>)> {
        vec![
            (Port::Laser, Request::Scip2.to_bytes()),
            (Port::Laser, Request::FULL_SCAN.to_bytes()),
            (Port::Base, Command::GET_VERSION_INFO.to_bytes()),
            (Port::Uwb, b"\r\r".to_vec()),
            (Port::Uwb, b"lec\r".to_vec()),
        ]
    }

    /// Bytes received on `port` at time `t` (s).
    pub fn receive(&mut self, port: Port, t: f64, bytes: &[u8]) {
        match port {
            Port::Laser => {
                self.hokuyo.push(bytes);
                // Damaged replies are skipped: the stale-laser stop covers a laser that only sends damage.
                while let Some(reply) = self.hokuyo.next() {
                    let Ok(r) = reply else { continue };
                    if let (Some(Request::Measure { start, .. }), ReplyBody::Scan { values, .. }) = (r.request, &r.body)
                    {
                        self.scan = Some((t, perception::scan_points(values, start, crate::hokuyo::MAX_RANGE_MM)));
                        self.scan_pose = self.odometry.pose();
                        self.raw_scan = Some((start, values.to_vec()));
                    }
                }
            }
            Port::Base => {
                self.kobuki.push(bytes);
                // Damaged frames are skipped: the stale-base stop covers a base that only sends damage.
                while let Some(feedback) = self.kobuki.next() {
                    let Ok(fb) = feedback else { continue };
                    if let Some(b) = fb.basic() {
                        self.odometry
                            .update(b.left_encoder, b.right_encoder, fb.inertial().map(|(a, _)| a));
                        self.last_feedback = Some(t);
                        if self.stopped.is_none() {
                            self.stopped = if b.bumper != 0 {
                                Some(StopReason::Bumper(b.bumper))
                            } else if b.cliff != 0 {
                                Some(StopReason::Cliff(b.cliff))
                            } else if b.wheel_drop != 0 {
                                Some(StopReason::WheelDrop(b.wheel_drop))
                            } else {
                                None
                            };
                        }
                    }
                }
            }
            Port::Uwb => {
                self.uwb.push(bytes);
                // Damaged lines are skipped: the stale-UWB stop covers a tag that only sends damage.
                while let Some(line) = self.uwb.next() {
                    if let Ok(ShellLine::Tag { id, position, .. }) = line {
                        let p = uwb_point(&position);
                        if id.as_str() == self.setup.robot_tag {
                            let o = self.odometry.pose().position();
                            self.aligner.observe(o, p);
                        }
                        self.tags.insert(id.as_str().to_owned(), (t, p));
                    }
                }
            }
        }
    }

    /// The newest scan: its first step and raw values.
    pub fn latest_scan(&self) -> Option<(u16, &[u32])> {
        self.raw_scan.as_ref().map(|(s, v)| (*s, v.as_slice()))
    }

    /// The odometry pose (odometry frame: the robot's pose at start is the origin).
    pub fn odometry_pose(&self) -> rpl_core::Pose {
        self.odometry.pose()
    }

    /// The companion's and the goal's positions in the odometry frame, once the UWB frame is aligned.
    pub fn companion_and_goal(&self) -> (Option<Point>, Option<Point>) {
        let odom = self.odometry.pose();
        let Some(robot) = self
            .tags
            .get(&self.setup.robot_tag)
            .and_then(|x| self.aligner.pose_in_uwb(x.1, odom.phi))
        else {
            return (None, None);
        };
        let to_odom = |p: Point| odom.to_world(robot.to_local(p));
        let companion = self
            .setup
            .companion_tag
            .as_ref()
            .and_then(|id| self.tags.get(id))
            .map(|x| to_odom(x.1));
        let goal = match &self.setup.goal {
            Goal::Fixed(p) => Some(*p),
            Goal::Tag(id) => self.tags.get(id).map(|x| x.1),
        };
        (companion, goal.map(to_odom))
    }

    /// The tracked people (odometry frame).
    pub fn people(&self) -> &[crate::perception::PersonTrack] {
        self.tracker.tracks()
    }

    /// The action of the last tick (what the base was told to do).
    /// The observation layout of the policy it runs.
    pub fn layout(&self) -> Layout {
        self.layout
    }

    pub fn action(&self) -> Action {
        self.action
    }

    /// Stops the robot for a reason the caller knows (Ctrl-C, a lost port).
    pub fn stop(&mut self, why: String) {
        if self.stopped.is_none() {
            self.stopped = Some(StopReason::External(why));
        }
    }

    fn stale(&self, t: f64) -> Option<StopReason> {
        let old = |last: Option<f64>, limit: f64| last.is_none_or(|l| t - l > limit);
        let to = self.setup.timeouts;
        if old(self.scan.as_ref().map(|s| s.0), to.laser) {
            Some(StopReason::StaleLaser)
        } else if old(self.last_feedback, to.base) {
            Some(StopReason::StaleBase)
        } else if old(self.tags.get(&self.setup.robot_tag).map(|x| x.0), to.uwb) {
            Some(StopReason::StaleUwb)
        } else {
            None
        }
    }

    /// `wanted` behind the shield, everything in the odometry frame: the tracked pedestrians with their filtered
    /// velocities, the companion ([`Controller::people_and_companion`]), the laser's obstacle features, the robot
    /// moving at its last command.
    fn shielded(&self, wanted: Action, odom: Pose, companion: Option<Point>, obstacles: &ObstacleFeatures) -> Action {
        let (people, companion) = self.people_and_companion(companion);
        let around = shield::Surroundings {
            pose: odom,
            velocity: self.action.velocity(odom.phi),
            people: &people,
            companion,
            obstacles,
        };
        self.shield.filter(&self.params, wanted, &around)
    }

    /// `wanted` behind the search filter, in the odometry frame as [`Controller::shielded`].
    fn searched(
        &self,
        wanted: Action,
        odom: Pose,
        goal: Point,
        companion: Option<Point>,
        obstacles: &ObstacleFeatures,
    ) -> Action {
        let (people, companion) = self.people_and_companion(companion);
        // The rollouts move within the Kobuki's acceleration limits from the velocity last commanded: without
        // them the search counted on stopping or swerving at once (`docs/ablations.md`, "The robot's perception on the emulated devices").
        let world = search::RobotWorld::new(&self.params, odom, goal, &people, companion, obstacles, 0.0)
            .with_companion_margin(search::COMPANION_MARGIN)
            .with_acceleration(crate::kobuki::ACCELERATION);
        search::plan(&world, search::Node::moving(odom, self.action, ()), Some(wanted))
    }

    /// The tracked pedestrians (the companion's own laser track left out) and the companion: its laser track
    /// when the tracker has one within [`COMPANION_GATE`] of its UWB position, else the UWB position, standing;
    /// every track moved on at its velocity by its scan's age. UWB names the companion; the laser places it:
    /// the DWM1001's fixes scatter by 0.1-0.2 m between periods (two tags' noise and the frame alignment) where
    /// the leg tracker's filtered position is within a few cm, and behind its companion the search filter took
    /// the UWB scatter for room and ran into them (`docs/ablations.md`, "The robot's perception on the emulated devices").
    fn people_and_companion(&self, companion: Option<Point>) -> (Vec<Tracked>, Option<Tracked>) {
        if let Some(Truth::People(people, companion) | Truth::Everything(people, companion)) = &self.truth {
            return (people.clone(), *companion);
        }
        let (mut people, mut companion) = self.tracked_people_and_companion(companion);
        if let Some(Truth::Velocities(truth)) = &self.truth {
            for t in people.iter_mut().chain(companion.as_mut()) {
                let nearest = truth
                    .iter()
                    .map(|p| (p.position.distance(t.position), p.velocity))
                    .min_by(|a, b| a.0.total_cmp(&b.0));
                if let Some((d, v)) = nearest {
                    if d <= Truth::MATCH {
                        t.velocity = v;
                    }
                }
            }
        }
        (people, companion)
    }

    fn tracked_people_and_companion(&self, companion: Option<Point>) -> (Vec<Tracked>, Option<Tracked>) {
        let own = perception::companion_track(&self.tracker, companion, COMPANION_GATE);
        // Tracks are as of their scan; the filters decide now: each moved on at its velocity by the scan's age.
        let now = |t: &perception::PersonTrack| Tracked {
            position: t.position_after(self.track_age),
            velocity: t.velocity(),
        };
        let people = self
            .tracker
            .confirmed()
            .filter(|t| Some(t.id) != own.map(|o| o.id))
            .map(now)
            .collect();
        let companion = match own {
            Some(t) => Some(now(t)),
            None => companion.map(|position| Tracked {
                position,
                velocity: Point::default(),
            }),
        };
        (people, companion)
    }

    /// Research on emulated devices, never on a robot: from now on the safety filters are told `truth` (odometry
    /// frame, as of this tick) in place of, or on top of, what the leg tracker and the UWB report, until told
    /// again. The policy's observation still comes from the tracker but for [`Truth::Everything`]. `rpl-tools sim
    /// --filters-see` sets the emulated world's truth here every period, to tell the filters' perception from the
    /// rest.
    pub fn filters_see(&mut self, truth: Truth) {
        self.truth = Some(truth);
    }

    /// One control period at time `t` (s).
    pub fn tick(&mut self, t: f64) -> Tick {
        let params = self.params;
        let mut observation = None;
        let target = if self.stopped.is_some() {
            Action::STOP
        } else if let Some(why) = self.stale(t) {
            // Never started, or an input went stale: waiting is not stopping until every input has been seen.
            if self.scan.is_some() && self.last_feedback.is_some() && self.tags.contains_key(&self.setup.robot_tag) {
                self.stopped = Some(why);
            }
            Action::STOP
        } else {
            self.update_people();
            self.track_age = self.scan_used.map_or(0.0, |s| (t - s) as f32).clamp(0.0, 0.2);
            let odom = self.odometry.pose();
            let scan = self.scan.as_ref().map(|s| s.1.clone()).unwrap_or_default();
            // The scan's frame: where the robot stood when it arrived.
            let people_robot: Vec<Point> = self
                .tracker
                .tracks()
                .iter()
                .map(|tr| self.scan_pose.to_local(tr.position()))
                .collect();
            // The scan's obstacle points as the robot sees them now (the policy's Eq. 15 features, and the filters'
            // walls, are of the robot's pose at the tick).
            let now_from_scan = |q: Polar| odom.polar_of(self.scan_pose.point_at(q));
            let obstacles = ObstacleFeatures::from_points(
                &params,
                perception::obstacle_points(&scan, &people_robot, 0.35)
                    .into_iter()
                    .map(now_from_scan),
            );
            let robot_tag = self.tags.get(&self.setup.robot_tag).map(|x| x.1);
            match (robot_tag.and_then(|p| self.aligner.pose_in_uwb(p, odom.phi)), robot_tag) {
                (Some(pose), _) => {
                    let goal_pt = match &self.setup.goal {
                        Goal::Fixed(p) => Some(*p),
                        Goal::Tag(id) => self.tags.get(id).map(|x| x.1),
                    };
                    match goal_pt {
                        None => Action::STOP,
                        Some(g) => {
                            let goal = pose.polar_of(g);
                            if goal.d <= params.goal_radius {
                                self.stopped = Some(StopReason::GoalReached);
                                Action::STOP
                            } else {
                                // Companion: its tag, or the synthesized companion (0.8 m at φ_g).
                                let companion = match &self.setup.companion_tag {
                                    Some(id) => self.tags.get(id).map(|x| pose.polar_of(x.1)),
                                    None => Some(Polar::new(params.synthetic_companion_distance, goal.phi)),
                                };
                                let companion_odom = self
                                    .setup
                                    .companion_tag
                                    .as_ref()
                                    .and_then(|id| self.tags.get(id))
                                    .map(|x| odom.to_world(pose.to_local(x.1)));
                                let peds = match &self.truth {
                                    Some(Truth::Everything(people, _)) => people
                                        .iter()
                                        .enumerate()
                                        .map(|(i, p)| rpl_core::observation::TrackedPedestrian {
                                            id: i as u32,
                                            at: odom.polar_of(p.position),
                                            velocity: odom.to_own_frame(p.velocity),
                                        })
                                        .collect(),
                                    _ => perception::pedestrians(
                                        &self.tracker,
                                        odom,
                                        companion_odom,
                                        COMPANION_GATE,
                                        self.track_age,
                                    ),
                                };
                                let companion =
                                    companion.unwrap_or(Polar::new(params.stray_distance, core::f32::consts::PI));
                                let o = match self.layout {
                                    Layout::Paper => Observation::from_parts(
                                        goal,
                                        self.action,
                                        &nearest_pedestrians(&params, peds.iter().map(|p| p.at)),
                                        companion,
                                        &obstacles,
                                    ),
                                    Layout::Motion => Observation::from_slots(
                                        goal,
                                        self.action,
                                        &self.slots.assign(&params, peds),
                                        companion,
                                        &obstacles,
                                    ),
                                };
                                observation = Some(o);
                                let wanted = policy::step(&self.weights, &mut self.lstm, &o).clamped(&params);
                                let goal_odom = || odom.to_world(pose.to_local(g));
                                let shielded = |a| self.shielded(a, odom, companion_odom, &obstacles);
                                let searched = |a| self.searched(a, odom, goal_odom(), companion_odom, &obstacles);
                                match self.setup.filter {
                                    Filter::None => wanted,
                                    Filter::Orca => shielded(wanted),
                                    Filter::Search => searched(wanted),
                                    Filter::OrcaSearch => searched(shielded(wanted).clamped(&params)),
                                }
                            }
                        }
                    }
                }
                // Not aligned yet: creep straight ahead while the way is clear.
                (None, Some(_)) if obstacles.front > 0.6 => Action::new(0.15, 0.0),
                _ => Action::STOP,
            }
        };
        // A stop is commanded at once (the base brakes as hard as it can); driving obeys the base's limits.
        self.action = if self.stopped.is_some() {
            Action::STOP
        } else {
            accelerate(self.action, target)
        };
        let (speed, radius) = base_control(self.action.v_t as f64, self.action.v_r as f64);
        let command = Command::BaseControl { speed, radius };
        Tick {
            send: vec![(Port::Base, command.to_bytes())],
            observation,
            action: self.action,
            command,
            stopped: self.stopped.clone(),
        }
    }

    /// The scan not yet given to the tracker, as people in the odometry frame.
    fn update_people(&mut self) {
        let Some((t, pts)) = &self.scan else { return };
        if self.scan_used == Some(*t) {
            return;
        }
        let dt = self.scan_used.map_or(0.1, |u| (*t - u) as f32).clamp(0.01, 1.0);
        self.scan_used = Some(*t);
        let seen_from = self.scan_pose;
        let people: Vec<Point> = perception::detect_people(pts)
            .into_iter()
            .map(|p| seen_from.to_world(p))
            .collect();
        self.tracker.update(&people, dt);
    }
}

/// One period of the base's acceleration limits from `from` towards `to`.
fn accelerate(from: Action, to: Action) -> Action {
    let (v, w) = limit_acceleration((from.v_t, from.v_r), (to.v_t, to.v_r), PERIOD);
    Action::new(v, w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::emulate;
    use rpl_core::laser::N_BEAMS;

    fn feedback(ts: u16, left: u16, right: u16, bumper: u8) -> Vec<u8> {
        emulate::kobuki_feedback(ts, left, right, bumper, None)
    }

    fn feedback_heading(ts: u16, centidegrees: i16) -> Vec<u8> {
        emulate::kobuki_feedback(ts, 0, 0, 0, Some(centidegrees))
    }

    /// One period of a robot turning in place at 1 rad/s (gyro headings from 0 at t = 0): the base's feedback at
    /// `t`, the scan `mm` (taken at `t`'s heading) at `t`, the feedback 40 ms later with the UWB, the tick 50 ms
    /// after the scan.
    /// A controller told its initial heading (+x) and given the base's first feedback.
    fn facing_x_from_the_start() -> Controller {
        let mut c = Controller::new(
            Setup {
                initial_heading: Some(0.0),
                ..setup()
            },
            pseudorandom_policy(),
        );
        c.receive(Port::Base, 0.0, &feedback_heading(0, 0));
        c
    }

    /// The URG-04LX ranges (mm, 0 = no return) of `people`'s legs seen from `laser`.
    fn scan_of_legs(laser: Pose, people: &[emulate::Walker]) -> Vec<u32> {
        let mut ranges = [f32::INFINITY; N_BEAMS];
        emulate::cast_legs(laser, people, &mut ranges);
        ranges
            .iter()
            .map(|r| if r.is_finite() { (r * 1000.0) as u32 } else { 0 })
            .collect()
    }

    fn turning_period(c: &mut Controller, t: f64, mm: &[u32]) -> Tick {
        period(c, t, mm, 1.0)
    }

    /// One control period with the base turning in place at `rate` rad/s (gyro headings): a scan arrives at
    /// `t`, the base's feedback 40 ms later, the tick at `t` + 50 ms.
    fn period(c: &mut Controller, t: f64, mm: &[u32], rate: f64) -> Tick {
        let centidegrees = |t: f64| ((rate * t).to_degrees() * 100.0).round() as i16;
        c.receive(Port::Base, t, &feedback_heading((1000.0 * t) as u16, centidegrees(t)));
        c.receive(Port::Laser, t, &emulate::hokuyo_scan(&Request::FULL_SCAN, 1000, mm));
        let later = t + 0.04;
        c.receive(
            Port::Base,
            later,
            &feedback_heading((1000.0 * later) as u16, centidegrees(later)),
        );
        c.receive(Port::Uwb, later, b"POS,0,0001,0.00,0.00,0.00,90,1\r\n");
        c.tick(t + 0.05)
    }

    fn scan_reply(ranges_mm: u32) -> Vec<u8> {
        emulate::hokuyo_scan(&Request::FULL_SCAN, 1000, &[ranges_mm; 682])
    }

    fn setup() -> Setup {
        Setup {
            filter: Filter::None,
            robot_tag: "0001".into(),
            companion_tag: None,
            goal: Goal::Fixed(Point::new(5.0, 0.0)),
            initial_heading: None,
            timeouts: Timeouts::default(),
        }
    }

    fn pseudorandom_policy() -> Policy {
        Policy {
            weights: Box::new(PolicyWeights::pseudorandom(1, 0.1)),
            layout: Layout::Paper,
            params: Params::PAPER,
            seed: 1,
            iteration: 0,
            sigma: 0.0,
            datasets: String::new(),
            note: String::new(),
            checksum: 0,
        }
    }

    #[test]
    fn the_filters_place_the_companion_by_its_laser_track_named_by_uwb() {
        let mut c = Controller::new(setup(), pseudorandom_policy());
        for k in 0..5 {
            let x = 1.0 + 0.05 * k as f32;
            c.tracker.update(&[Point::new(x, 0.5), Point::new(3.0, -1.0)], 0.1);
        }
        let track = c
            .tracker
            .confirmed()
            .find(|t| t.position().y > 0.0)
            .map(|t| (t.position(), t.velocity()));
        let (at, velocity) = track.expect("a confirmed track");
        // UWB 0.2 m off: the companion is its laser track, and the track is not also a pedestrian.
        let (people, companion) = c.people_and_companion(Some(Point::new(at.x + 0.2, at.y)));
        assert_eq!(companion, Some(Tracked { position: at, velocity }));
        assert_eq!(people.len(), 1);
        assert!(people[0].position.y < 0.0, "{people:?}");
        // No track within the gate: the UWB position, standing; both tracks are pedestrians.
        let uwb = Point::new(at.x, at.y + 1.5);
        let (people, companion) = c.people_and_companion(Some(uwb));
        assert_eq!(
            companion,
            Some(Tracked {
                position: uwb,
                velocity: Point::default()
            })
        );
        assert_eq!(people.len(), 2);
    }

    #[test]
    fn people_are_placed_from_where_the_robot_stood_when_the_scan_came() {
        // The robot turns in place at 1 rad/s (gyro headings); a person stands 3 m ahead. Each scan arrives
        // 50 ms before the tick, the base's feedback 40 ms after the scan: taken from the tick's pose, the
        // person was 0.12 m off to the side (3 m × 0.04 rad).
        let mut c = Controller::new(setup(), pseudorandom_policy());
        c.receive(Port::Base, 0.0, &feedback_heading(0, 0));
        let person = [emulate::Walker {
            position: Point::new(3.0, 0.0),
            velocity: Point::default(),
        }];
        for k in 0..8 {
            let t = 0.05 + 0.1 * k as f64;
            turning_period(&mut c, t, &scan_of_legs(Pose::new(0.0, 0.0, t as f32), &person));
        }
        let at = c
            .tracker
            .confirmed()
            .map(|t| t.position())
            .next()
            .expect("a confirmed track");
        assert!(at.distance(Point::new(3.0, 0.0)) < 0.03, "{at:?}");
    }

    #[test]
    fn the_policy_sees_people_where_they_are_at_the_tick() {
        // The robot stands still; a person crosses 2 m ahead at 1.5 m/s. Each scan is 50 ms old at the tick:
        // taken as of the scan, the person in the policy's observation was 0.075 m behind where they are.
        let mut c = facing_x_from_the_start();
        let walker = |t: f64| Point::new(2.0, -1.0 + 1.5 * t as f32);
        let mut seen = None;
        for k in 0..10 {
            let t = 0.05 + 0.1 * k as f64;
            let person = [emulate::Walker {
                position: walker(t),
                velocity: Point::new(0.0, 1.5),
            }];
            let tick = period(&mut c, t, &scan_of_legs(Pose::new(0.0, 0.0, 0.0), &person), 0.0);
            seen = tick.observation.map(|o| (o.pedestrian(0).to_point(), walker(t + 0.05)));
        }
        let (seen, there) = seen.expect("an observation");
        assert!(seen.distance(there) < 0.03, "seen at {seen:?}, the person at {there:?}");
    }

    #[test]
    fn the_obstacle_features_are_of_the_robots_pose_at_the_tick() {
        // A straight wall 3 m ahead across x = 3; the robot turns in place at 1 rad/s. The scan comes 40 ms
        // before the last feedback of the period: the feature straight ahead is the wall at the tick's heading.
        let mut c = facing_x_from_the_start();
        let mut front = None;
        for k in 0..6 {
            let t = 0.05 + 0.1 * k as f64;
            let mm: Vec<u32> = (0..N_BEAMS)
                .map(|i| {
                    let a = libm::cosf(t as f32 + rpl_core::laser::beam_angle(i));
                    if a > 0.5 {
                        (3000.0 / a) as u32
                    } else {
                        0
                    }
                })
                .collect();
            let tick = turning_period(&mut c, t, &mm);
            front = tick.observation.map(|o| (o.obstacles().front, c.odometry_pose().phi));
        }
        let (front, heading) = front.expect("an observation");
        // The feature is the nearest return within ±ε_ρ of straight ahead: the wall at heading − ε_ρ. Seen from the
        // scan's pose instead, 0.04 rad behind, it was 3 / cos(heading − 0.04 − ε_ρ), 0.08 m nearer here.
        let wall = 3.0 / libm::cosf(heading - Params::PAPER.eps_rho);
        assert!((front - wall).abs() < 0.02, "front {front}, the wall at {wall} m");
    }

    #[test]
    fn waits_then_creeps_to_align_then_stops_on_a_bumper() {
        let mut c = Controller::new(setup(), pseudorandom_policy());
        let t0 = c.tick(0.0);
        assert_eq!(t0.action, Action::STOP);
        assert_eq!(t0.stopped, None, "waiting for inputs is not a stop");
        c.receive(Port::Laser, 0.05, &scan_reply(3000));
        c.receive(Port::Base, 0.06, &feedback(0, 1000, 1000, 0));
        c.receive(Port::Uwb, 0.07, b"POS,0,0001,0.00,0.00,0.00,90,1\r\n");
        let t1 = c.tick(0.1);
        assert!(t1.action.v_t > 0.0 && t1.stopped.is_none(), "{t1:?}");
        assert_eq!(t1.send[0].0, Port::Base);
        c.receive(Port::Base, 0.12, &feedback(20, 1000, 1000, 0x02));
        let t2 = c.tick(0.2);
        assert_eq!(t2.stopped, Some(StopReason::Bumper(0x02)));
        // Zero velocity in the same period, and for good.
        assert_eq!(t2.command, Command::BaseControl { speed: 0, radius: 0 });
        for k in 3..10 {
            assert_eq!(c.tick(k as f64 * 0.1).action, Action::STOP);
        }
    }

    #[test]
    fn a_stale_laser_stops_the_robot_within_one_period() {
        let mut c = Controller::new(setup(), pseudorandom_policy());
        c.receive(Port::Laser, 0.0, &scan_reply(3000));
        c.receive(Port::Base, 0.0, &feedback(0, 0, 0, 0));
        c.receive(Port::Uwb, 0.0, b"POS,0,0001,0.00,0.00,0.00,90,1\n");
        assert!(c.tick(0.1).stopped.is_none());
        c.receive(Port::Base, 0.25, &feedback(20, 0, 0, 0));
        c.receive(Port::Uwb, 0.25, b"POS,0,0001,0.00,0.00,0.00,90,1\n");
        assert!(c.tick(0.3).stopped.is_none());
        assert_eq!(c.tick(0.4).stopped, Some(StopReason::StaleLaser));
    }

    #[test]
    fn accelerations_stay_within_the_base_limits() {
        let a = accelerate(Action::STOP, Action::new(0.7, 1.0));
        assert!((a.v_t - 0.05).abs() < 1e-6 && (a.v_r - 0.35).abs() < 1e-6);
        let b = accelerate(Action::new(0.7, 1.0), Action::STOP);
        assert!((b.v_t - 0.64).abs() < 1e-6 && (b.v_r - 0.58).abs() < 1e-6);
        assert_eq!(Controller::startup()[1].1, b"MD0044072501000\n");
    }
}
