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
//!
//! The controller is composed of its parts: `inputs` (what the devices last said, and the stale-input
//! stops), `people` (the leg tracker and the age of the scan behind it), `filters` (the safety filters and
//! what they are told of the people), and the policy with its LSTM state.

mod filters;
mod inputs;
mod people;
#[cfg(test)]
mod tests;

#[cfg(feature = "emulators")]
pub use filters::Truth;

use crate::hokuyo::Request;
use crate::kobuki::{base_control, limit_acceleration, Command};
use crate::odometry::FrameAligner;
use crate::perception;
use filters::Filters;
use inputs::Inputs;
use people::People;
use rpl_core::observation::{nearest_pedestrians, Layout, Observation, ObstacleFeatures, PedestrianSlots};
use rpl_core::policy::{self, LstmState};
use rpl_core::{Action, Point, Polar};
use std::time::Instant;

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

impl Timeouts {
    /// The timeout of `port`'s input (s).
    pub fn of(&self, port: Port) -> f64 {
        match port {
            Port::Laser => self.laser,
            Port::Base => self.base,
            Port::Uwb => self.uwb,
        }
    }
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
    /// The policy's own command this period (before the filters), when it ran.
    pub proposed: Option<Action>,
    /// Who set this period's command.
    pub in_charge: InCharge,
    pub command: Command,
    /// Set once the robot has stopped.
    pub stopped: Option<StopReason>,
    /// How long the tick's phases took (wall clock; never part of a replay's comparison).
    pub phases: crate::timing::Phases,
}

/// Who set a control period's command: the policy, a safety filter that overrode it (the last that changed
/// it), the alignment creep, or nobody (stopped or waiting for the inputs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InCharge {
    Stopped,
    Aligning,
    Policy,
    Orca,
    Search,
}

impl InCharge {
    pub fn name(self) -> &'static str {
        match self {
            InCharge::Stopped => "stopped",
            InCharge::Aligning => "aligning",
            InCharge::Policy => "policy",
            InCharge::Orca => "orca",
            InCharge::Search => "search",
        }
    }

    /// A number to plot (0 stopped, 1 aligning, 2 policy, 3 orca, 4 search).
    pub fn level(self) -> u8 {
        self as u8
    }
}

/// The control loop's state.
pub struct Controller {
    setup: Setup,
    inputs: Inputs,
    people: People,
    /// The policy (its weights, observation layout and Params: the robot's only source of them).
    policy: Policy,
    /// The motion layout's slot per tracked person.
    slots: PedestrianSlots,
    lstm: LstmState,
    filters: Filters,
    action: Action,
    stopped: Option<StopReason>,
}

impl Controller {
    pub fn new(setup: Setup, policy: Policy) -> Self {
        let aligner = setup
            .initial_heading
            .map_or_else(FrameAligner::default, FrameAligner::starting_at);
        Controller {
            inputs: Inputs::new(aligner),
            people: People::default(),
            slots: PedestrianSlots::default(),
            lstm: LstmState::ZERO,
            filters: Filters::new(&policy.params),
            action: Action::STOP,
            stopped: None,
            setup,
            policy,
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

    /// Bytes received on `port` at time `t` (s). A bumper, cliff or wheel drop in the base's feedback stops the
    /// robot.
    pub fn receive(&mut self, port: Port, t: f64, bytes: &[u8]) {
        let event = self.inputs.receive(port, t, bytes, &self.setup.robot_tag);
        if self.stopped.is_none() {
            self.stopped = event;
        }
    }

    /// The newest scan: its first step and raw values.
    pub fn latest_scan(&self) -> Option<(u16, &[u32])> {
        self.inputs.raw_scan.as_ref().map(|(s, v)| (*s, v.as_slice()))
    }

    /// When the newest complete scan arrived (s on the loop's clock), for the scan-to-command latency.
    pub fn latest_scan_arrival(&self) -> Option<f64> {
        self.inputs.scan.as_ref().map(|s| s.0)
    }

    /// The odometry pose (odometry frame: the robot's pose at start is the origin).
    pub fn odometry_pose(&self) -> rpl_core::Pose {
        self.inputs.odometry.pose()
    }

    /// The companion's and the goal's positions in the odometry frame, once the UWB frame is aligned.
    pub fn companion_and_goal(&self) -> (Option<Point>, Option<Point>) {
        let odom = self.inputs.odometry.pose();
        let Some(robot) = self
            .inputs
            .tag(&self.setup.robot_tag)
            .and_then(|p| self.inputs.aligner.pose_in_uwb(p, odom.phi))
        else {
            return (None, None);
        };
        let to_odom = |p: Point| odom.to_world(robot.to_local(p));
        let companion = self.setup.companion_tag.as_ref().and_then(|id| self.inputs.tag(id));
        (companion.map(to_odom), self.inputs.goal(&self.setup.goal).map(to_odom))
    }

    /// The tracked people (odometry frame).
    pub fn people(&self) -> &[crate::perception::PersonTrack] {
        self.people.tracker.tracks()
    }

    /// The observation layout of the policy it runs.
    pub fn layout(&self) -> Layout {
        self.policy.layout
    }

    /// The action of the last tick (what the base was told to do).
    pub fn action(&self) -> Action {
        self.action
    }

    /// Stops the robot for a reason the caller knows (Ctrl-C, a lost port).
    pub fn stop(&mut self, why: String) {
        if self.stopped.is_none() {
            self.stopped = Some(StopReason::External(why));
        }
    }

    /// Research on emulated devices, never on a robot: from now on the safety filters are told `truth` (odometry
    /// frame, as of this tick) in place of, or on top of, what the leg tracker and the UWB report, until told
    /// again. The policy's observation still comes from the tracker but for [`Truth::Everything`]. `rpl-tools sim
    /// --filters-see` sets the emulated world's truth here every period, to tell the filters' perception from the
    /// rest. With the `emulators` feature only.
    #[cfg(feature = "emulators")]
    pub fn filters_see(&mut self, truth: Truth) {
        self.filters.truth = Some(truth);
    }

    /// One control period at time `t` (s).
    pub fn tick(&mut self, t: f64) -> Tick {
        let params = self.policy.params;
        let mut observation = None;
        // When perception ended and the policy's step did (the filters run after it).
        let started = Instant::now();
        let (mut perceived, mut decided) = (None, None);
        // What the policy asked for, and who set the command (stopped until one of them does).
        let (mut proposed, mut in_charge) = (None, InCharge::Stopped);
        let target = if self.stopped.is_some() {
            Action::STOP
        } else if let Some(why) = self.inputs.stale(t, &self.setup) {
            // Never started, or an input went stale: waiting is not stopping until every input has been seen.
            if self.inputs.all_seen(&self.setup.robot_tag) {
                self.stopped = Some(why);
            }
            Action::STOP
        } else {
            self.people.update(&self.inputs);
            self.people.age_at(t);
            let odom = self.inputs.odometry.pose();
            let scan: &[Polar] = self.inputs.scan.as_ref().map_or(&[], |s| &s.1);
            // The scan's frame: where the robot stood when it arrived.
            let people_robot: Vec<Point> = self
                .people
                .tracker
                .tracks()
                .iter()
                .map(|tr| self.inputs.scan_pose.to_local(tr.position()))
                .collect();
            // The scan's obstacle points as the robot sees them now (the policy's Eq. 15 features, and the filters'
            // walls, are of the robot's pose at the tick).
            let now_from_scan = |q: Polar| odom.polar_of(self.inputs.scan_pose.point_at(q));
            let obstacles = ObstacleFeatures::from_points(
                &params,
                perception::obstacle_points(scan, &people_robot, 0.35)
                    .into_iter()
                    .map(now_from_scan),
            );
            let robot_tag = self.inputs.tag(&self.setup.robot_tag);
            match (
                robot_tag.and_then(|p| self.inputs.aligner.pose_in_uwb(p, odom.phi)),
                robot_tag,
            ) {
                (Some(pose), _) => {
                    match self.inputs.goal(&self.setup.goal) {
                        None => Action::STOP,
                        Some(g) => {
                            let goal = pose.polar_of(g);
                            if goal.d <= params.goal_radius {
                                self.stopped = Some(StopReason::GoalReached);
                                Action::STOP
                            } else {
                                // Companion: its tag, or the synthesized companion (0.8 m at φ_g).
                                let companion = match &self.setup.companion_tag {
                                    Some(id) => self.inputs.tag(id).map(|p| pose.polar_of(p)),
                                    None => Some(Polar::new(params.synthetic_companion_distance, goal.phi)),
                                };
                                let companion_odom = self
                                    .setup
                                    .companion_tag
                                    .as_ref()
                                    .and_then(|id| self.inputs.tag(id))
                                    .map(|p| odom.to_world(pose.to_local(p)));
                                let peds = match self.filters.truth_for_the_policy() {
                                    Some(people) => people
                                        .iter()
                                        .enumerate()
                                        .map(|(i, p)| rpl_core::observation::TrackedPedestrian {
                                            id: i as u32,
                                            at: odom.polar_of(p.position),
                                            velocity: odom.to_own_frame(p.velocity),
                                        })
                                        .collect(),
                                    None => perception::pedestrians(
                                        &self.people.tracker,
                                        odom,
                                        companion_odom,
                                        COMPANION_GATE,
                                        self.people.track_age,
                                    ),
                                };
                                let companion =
                                    companion.unwrap_or(Polar::new(params.stray_distance, core::f32::consts::PI));
                                let o = match self.policy.layout {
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
                                perceived = Some(Instant::now());
                                let wanted = policy::step(&self.policy.weights, &mut self.lstm, &o).clamped(&params);
                                decided = Some(Instant::now());
                                let goal_odom = || odom.to_world(pose.to_local(g));
                                let at = filters::Situation {
                                    params: &params,
                                    last: self.action,
                                    people: &self.people,
                                    odom,
                                    companion: companion_odom,
                                    obstacles: &obstacles,
                                };
                                let shielded = |a| self.filters.shielded(&at, a);
                                let searched = |a| self.filters.searched(&at, goal_odom(), a);
                                proposed = Some(wanted);
                                // Who set the command: the last stage that changed it.
                                let by = |before: Action, after: Action, filter: InCharge, earlier: InCharge| {
                                    if after != before {
                                        filter
                                    } else {
                                        earlier
                                    }
                                };
                                let (target, who) = match self.setup.filter {
                                    Filter::None => (wanted, InCharge::Policy),
                                    Filter::Orca => {
                                        let a = shielded(wanted);
                                        (a, by(wanted, a, InCharge::Orca, InCharge::Policy))
                                    }
                                    Filter::Search => {
                                        let a = searched(wanted);
                                        (a, by(wanted, a, InCharge::Search, InCharge::Policy))
                                    }
                                    Filter::OrcaSearch => {
                                        let a = shielded(wanted).clamped(&params);
                                        let b = searched(a);
                                        let after_orca = by(wanted, a, InCharge::Orca, InCharge::Policy);
                                        (b, by(a, b, InCharge::Search, after_orca))
                                    }
                                };
                                in_charge = who;
                                target
                            }
                        }
                    }
                }
                // Not aligned yet: creep straight ahead while the way is clear.
                (None, Some(_)) if obstacles.front > 0.6 => {
                    in_charge = InCharge::Aligning;
                    Action::new(0.15, 0.0)
                }
                _ => Action::STOP,
            }
        };
        let done = Instant::now();
        let perceived = perceived.unwrap_or(done);
        let decided = decided.unwrap_or(perceived);
        let phases = crate::timing::Phases {
            perception: perceived - started,
            policy: decided - perceived,
            filters: done - decided,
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
            proposed,
            in_charge,
            command,
            stopped: self.stopped.clone(),
            phases,
        }
    }
}

/// One period of the base's acceleration limits from `from` towards `to`.
fn accelerate(from: Action, to: Action) -> Action {
    let (v, w) = limit_acceleration((from.v_t, from.v_r), (to.v_t, to.v_r), PERIOD);
    Action::new(v, w)
}
