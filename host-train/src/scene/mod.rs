//! Scenes: a map and the people in it, and how an episode is drawn from them (Algorithm 1).

pub mod corridor;
pub mod registry;

/// The scene itself is the static world's ([`crate::world::Scene`]: the simulator takes it without this module),
/// as the episode it draws is the simulator's input ([`crate::sim::EpisodeSpec`]).
pub use crate::sim::EpisodeSpec;
pub use crate::world::{Scene, SceneKind};

use crate::sim::base::BaseModel;
use crate::sim::companion::CompanionPace;
use crate::sim::crowd::{Motion, Pedestrians};
use crate::sim::human::HumanModel;
use crate::sim::tracker::TrackerModel;
use crate::track::Track;
use rand::{Rng, RngExt};
use rpl_core::{Params, Pose};

impl Scene {
    /// The scene with every recorded person walking `factor` times as fast along their path
    /// ([`Track::time_scaled`]); the corridor's scripted people are unchanged. A training-data augmentation and a
    /// departure from the paper (`--crowd-speed`): the training scenes' people walk slower than ETH's (median
    /// 0.52-1.27 m/s against 1.47, `rpl-train dataset info`).
    pub fn with_crowd_speed(mut self, factor: f32, dt: f32) -> Scene {
        if let SceneKind::Recorded {
            tracks,
            companion_eligible: eligible,
            ..
        } = &mut self.kind
        {
            *tracks = tracks.iter().map(|t| t.time_scaled(factor)).collect();
            *eligible = tracks.iter().map(|t| companion_eligible(t, dt)).collect();
        }
        self
    }
}

/// How episodes choose the companion mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum, serde::Serialize, serde::Deserialize)]
pub enum Mode {
    /// SCN with probability 0.5, as in training (Algorithm 1).
    #[default]
    Mixed,
    /// Always SCN (a walking companion).
    Scn,
    /// Never: the synthesized companion (traditional social navigation).
    Solo,
}

/// What happens to the replayed person's group mates (ETH's and Hotel's `groups.txt`).
///
/// Measured (`cargo test --release -p rpl-train --test datasets group_mates -- --nocapture`, with the data):
/// at the replayed person's first step the mates present are a median 1.17 m away on ETH (311 mate starts;
/// none within the 0.4 m collision distance, 38% within 1 m). Kept as pedestrians they add 2-3 points of
/// pedestrian hits to ORCA on ETH (300 trials, seed 0: SCN 52.3% → 54.3%, solo 49.3% → 52.7%;
/// `rpl-train eval ... --planner orca --group-mates leave|stay`): they walk with the person the robot
/// replaces, at about twice its speed, and run into it. The default lets them leave with that person, since
/// they were that person's company, not strangers to avoid; [`GroupMates::Stay`] keeps them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum, serde::Serialize, serde::Deserialize)]
pub enum GroupMates {
    /// They leave the scene with the person the robot replaces.
    #[default]
    Leave,
    /// They stay as pedestrians.
    Stay,
}

/// Options of episode generation.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct EpisodeConfig {
    pub mode: Mode,
    pub pace: CompanionPace,
    pub group_mates: GroupMates,
    pub pedestrians: Pedestrians,
    /// The model of human-like people (`--pedestrians human`; `--human-model FILE`).
    pub human: HumanModel,
    /// The simulator's model of the robot's tracker (`--tracker-model`).
    pub tracker: TrackerModel,
    /// The simulator's model of the robot's base (`--base`).
    pub base: BaseModel,
}

/// The episode cap: twice the time the robot needs for the recorded path at full speed, and at least 10 s.
pub fn episode_cap(params: &Params, path_length: f32) -> u32 {
    let full_speed_steps = path_length / params.v_t_max / params.dt;
    ((2.0 * full_speed_steps).ceil() as u32).max(100)
}

impl Scene {
    /// The scene's recorded tracks (empty for the corridor).
    pub fn tracks(&self) -> &[Track] {
        match &self.kind {
            SceneKind::Recorded { tracks, .. } => tracks,
            SceneKind::Corridor => &[],
        }
    }

    /// Draws an episode (Algorithm 1's initialisation). Returns `None` when the scene has no person who can
    /// stand in for the robot.
    pub fn sample_episode<R: Rng>(&self, params: &Params, config: &EpisodeConfig, rng: &mut R) -> Option<EpisodeSpec> {
        let scn = match config.mode {
            Mode::Mixed => rng.random_bool(0.5),
            Mode::Scn => true,
            Mode::Solo => false,
        };
        let spec = match &self.kind {
            SceneKind::Corridor => Some(corridor::sample_episode(params, scn, config.pace, rng)),
            SceneKind::Recorded {
                tracks,
                companion_eligible,
                groups,
            } => {
                let groups: &[Vec<u32>] = if config.group_mates == GroupMates::Leave {
                    groups
                } else {
                    &[]
                };
                recorded_episode(params, tracks, companion_eligible, groups, scn, config.pace, rng)
            }
        };
        let crowd = config.pedestrians.draw(rng);
        spec.map(|s| EpisodeSpec {
            crowd,
            human: config.human,
            tracker: config.tracker,
            base: config.base,
            ..s
        })
    }
}

/// Wanderers and near-stationary people are never companions (Sec. V). The rule: a recorded person may be
/// the companion when they are in the scene for at least 4 s, their first and last positions are at least
/// 3 m apart (somewhere to walk to together), their path is at most 1.5 times that distance (not wandering),
/// and their median speed is at least 0.3 m/s (not standing).
pub fn companion_eligible(track: &Track, dt: f32) -> bool {
    let n = track.points.len();
    if (n as f32) * dt < 4.0 {
        return false;
    }
    let displacement = track.points[0].distance(track.points[n - 1]);
    if displacement < 3.0 || track.length() > 1.5 * displacement {
        return false;
    }
    let mut speeds: Vec<f32> = track.points.windows(2).map(|w| w[0].distance(w[1]) / dt).collect();
    speeds.sort_by(f32::total_cmp);
    speeds[speeds.len() / 2] >= 0.3
}

/// Algorithm 1 on recorded tracks: a random person's first point is the start, the last the goal, the heading
/// faces the goal (φ_g = 0). In SCN mode the person is drawn among the companion-eligible ones and the
/// companion walks the same recording from the first point at least 0.6 m from the start (the paper writes
/// the distance to ρ_{T_k}, the goal, which would start the companion at the goal's edge: a typo). Every
/// other person whose time overlaps the episode is a pedestrian, except the replayed person's group mates in
/// `groups` (see [`GroupMates`] and the measurement documented on it). People whose start and goal are within
/// the goal radius never stand in for the robot (the episode would end at once).
fn recorded_episode<R: Rng>(
    params: &Params,
    tracks: &[Track],
    eligible: &[bool],
    groups: &[Vec<u32>],
    scn: bool,
    pace: CompanionPace,
    rng: &mut R,
) -> Option<EpisodeSpec> {
    let can_be_robot =
        |t: &Track| t.points.len() >= 2 && t.points[0].distance(t.points[t.points.len() - 1]) > params.goal_radius;
    let candidates: Vec<usize> = (0..tracks.len())
        .filter(|&i| can_be_robot(&tracks[i]) && (!scn || eligible[i]))
        .collect();
    if candidates.is_empty() {
        return None;
    }
    let k = candidates[rng.random_range(0..candidates.len())];
    let me = &tracks[k];
    let start_pt = me.points[0];
    let goal = me.points[me.points.len() - 1];
    let heading = libm::atan2f(goal.y - start_pt.y, goal.x - start_pt.x);
    let companion = scn.then(|| {
        let t0 = me
            .points
            .iter()
            .position(|p| p.distance(start_pt) >= 0.6)
            .unwrap_or(me.points.len() - 1);
        me.points[t0..].to_vec()
    });
    let max_steps = episode_cap(params, me.length());
    let (from, to) = (me.start, me.start + max_steps as i64);
    let mates: Vec<u32> = groups
        .iter()
        .filter(|g| g.contains(&me.id))
        .flatten()
        .copied()
        .collect();
    let pedestrians = tracks
        .iter()
        .enumerate()
        .filter(|&(i, t)| i != k && !mates.contains(&t.id) && t.end() >= from && t.start <= to)
        .map(|(_, t)| t.shifted(from))
        .collect();
    Some(EpisodeSpec {
        start: Pose::new(start_pt.x, start_pt.y, heading),
        goal,
        companion,
        pace,
        pedestrians,
        max_steps,
        person: Some(me.id),
        crowd: Motion::Replay,
        human: HumanModel::FITTED,
        tracker: TrackerModel::Ideal,
        base: BaseModel::Ideal,
    })
}
