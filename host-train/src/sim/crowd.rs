//! The pedestrians of an episode: replayed (the paper's), reacting to the robot (a named departure, the
//! optimistic bound: everyone notices it all around and gives way), or reacting as recorded people do
//! ([`Pedestrians::Human`], [`super::human`]: noticing it only in view, late, and not everyone).
//!
//! [`Pedestrians::Replay`] moves everyone along their recording whatever the robot does (Algorithm 1).
//! [`Pedestrians::Reactive`] lets each person give way as people in the street do, then rejoin the
//! recording: a person is at their recorded position plus an offset. Each step the person prefers the
//! velocity that takes them to the next recorded position plus the offset decayed with time constant
//! [`REJOIN_S`] (so a displaced person drifts back onto their recorded path); when the robot is within
//! [`REACT_WITHIN`], that preferred velocity goes through ORCA with the robot as the one neighbour (RVO2's
//! reciprocal rule: the person takes half the responsibility of avoiding the robot, expecting the robot to
//! take the other half), with a combined radius of [`CLEARANCE`] and a 2 s horizon. A person whose velocity
//! ORCA leaves unchanged moves exactly by their preferred step, so with no robot near and no offset left they
//! follow their recording bit for bit. People do not avoid each other (their recordings already do) nor the
//! walls (offsets are small and decay); the companion is unchanged.
//!
//! [`Pedestrians::Human`] moves people the same way (their recording plus an offset that decays), but each
//! person notices the robot as [`super::human`] says (in their field of view and range, after a delay, by
//! profile) and responds with the model fitted to the recordings ([`HumanModel`]). With no robot noticed and
//! no offset left they too follow their recording bit for bit.

use super::human::{keep_right, Awareness, HumanModel, Profile, CROWDED_WITHIN};
use crate::orca::{Neighbour, Orca};
use crate::track::Track;
use rpl_core::Point;

/// How the recorded people move, as a run or an evaluation asks for it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum, serde::Serialize, serde::Deserialize)]
pub enum Pedestrians {
    /// Along their recordings, whatever the robot does (the paper's Algorithm 1; the default).
    #[default]
    Replay,
    /// Giving way to the robot by reciprocal avoidance, then rejoining their recorded paths.
    Reactive,
    /// Each episode draws one of the two with equal odds (a training curriculum: a policy that meets only
    /// people who react learns that everyone gives way).
    Mixed,
    /// Reacting as recorded people do (`rpl_train::sim::human`): in view, late, by profile, then rejoining their paths.
    Human,
    /// Each episode draws replayed or human-like people with equal odds.
    MixedHuman,
}

/// How the people of one episode move.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Motion {
    #[default]
    Replay,
    Reactive,
    Human,
}

impl Pedestrians {
    /// The motion of one episode; draws from `rng` only for [`Pedestrians::Mixed`], so episodes of the other
    /// kinds are the same as before the mixed kind existed.
    pub fn draw<R: rand::Rng + ?Sized>(self, rng: &mut R) -> Motion {
        use rand::RngExt as _;
        match self {
            Pedestrians::Replay => Motion::Replay,
            Pedestrians::Reactive => Motion::Reactive,
            Pedestrians::Mixed if rng.random_bool(0.5) => Motion::Reactive,
            Pedestrians::Mixed => Motion::Replay,
            Pedestrians::Human => Motion::Human,
            Pedestrians::MixedHuman if rng.random_bool(0.5) => Motion::Human,
            Pedestrians::MixedHuman => Motion::Replay,
        }
    }
}

/// Time constant with which a displaced person returns to their recorded path (s).
pub const REJOIN_S: f32 = 1.0;
/// People react to a robot closer than this (m).
pub const REACT_WITHIN: f32 = 3.0;
/// The distance a person keeps from the robot's centre (m): the 0.4 m collision distance and 0.1 m of room.
pub const CLEARANCE: f32 = 0.5;
/// Offsets below this (m) are gone: the person is back on their recording.
const ON_PATH: f32 = 1e-3;

/// Every pedestrian's displacement from their recording (index-aligned with the episode's tracks).
#[derive(Clone, Debug)]
pub struct Crowd {
    pub kind: Motion,
    offsets: Vec<Point>,
    /// Offsets one step earlier (for velocities).
    previous: Vec<Point>,
    /// Human-like people only: the model, each person's profile and their awareness of the robot.
    model: HumanModel,
    profiles: Vec<Profile>,
    aware: Vec<Awareness>,
}

impl Crowd {
    /// The crowd of `tracks`; human-like people draw their profiles from `seed` (the episode's) and their ids.
    pub fn new(kind: Motion, tracks: &[Track], model: &HumanModel, seed: u64) -> Self {
        let people = tracks.len();
        let human = kind == Motion::Human;
        Crowd {
            kind,
            offsets: vec![Point::default(); people],
            previous: vec![Point::default(); people],
            model: *model,
            profiles: match human {
                true => tracks.iter().map(|t| model.world_profile_of(seed, t.id)).collect(),
                false => Vec::new(),
            },
            aware: vec![Awareness::default(); if human { people } else { 0 }],
        }
    }

    /// Person `i`'s behaviour profile (human-like people only).
    pub fn profile(&self, i: usize) -> Option<Profile> {
        self.profiles.get(i).copied()
    }

    /// Person `i`'s position at `step`, if present.
    pub fn position(&self, tracks: &[Track], i: usize, step: i64) -> Option<Point> {
        let p = tracks[i].at(step)?;
        let o = self.offsets[i];
        Some(if o == Point::default() {
            p
        } else {
            Point::new(p.x + o.x, p.y + o.y)
        })
    }

    /// Person `i`'s velocity at `step` (m/s): their recording's, plus the change of their offset.
    pub fn velocity(&self, tracks: &[Track], i: usize, step: i64, dt: f32) -> Option<Point> {
        let v = tracks[i].velocity_at(step, dt)?;
        let (o, q) = (self.offsets[i], self.previous[i]);
        Some(Point::new(v.x + (o.x - q.x) / dt, v.y + (o.y - q.y) / dt))
    }

    /// Moves everyone from `step` to `step + 1`, the robot being at `robot` with velocity `robot_velocity`
    /// at `step`.
    pub fn advance(&mut self, tracks: &[Track], step: i64, robot: Point, robot_velocity: Point, dt: f32) {
        if self.kind == Motion::Replay {
            return;
        }
        for i in 0..tracks.len() {
            self.advance_person(tracks, i, step, robot, robot_velocity, dt);
        }
    }

    /// [`Crowd::advance`] for person `i` alone (people do not avoid each other, so each moves by itself).
    pub fn advance_person(
        &mut self,
        tracks: &[Track],
        i: usize,
        step: i64,
        robot: Point,
        robot_velocity: Point,
        dt: f32,
    ) {
        if self.kind == Motion::Replay {
            return;
        }
        let decay = 1.0 - dt / REJOIN_S;
        let t = &tracks[i];
        // The person's own velocity at `step` (recording plus offset change), read before `previous` moves on.
        let current = self.velocity(tracks, i, step, dt).unwrap_or_default();
        self.previous[i] = self.offsets[i];
        let (Some(now), Some(next)) = (t.at(step), t.at(step + 1)) else {
            // Not yet in the scene, or leaving it: no offset.
            self.offsets[i] = Point::default();
            return;
        };
        let o = self.offsets[i];
        let mut rejoin = Point::new(o.x * decay, o.y * decay);
        if rejoin.x.hypot(rejoin.y) < ON_PATH {
            rejoin = Point::default();
        }
        let here = Point::new(now.x + o.x, now.y + o.y);
        if self.kind == Motion::Human {
            let Some(p) = self.model.params(self.profiles[i]) else {
                // Impassive: never gives way (and never has an offset).
                self.offsets[i] = rejoin;
                return;
            };
            if !self.aware[i].update(p, here, current, robot, robot_velocity, dt) {
                self.offsets[i] = rejoin;
                return;
            }
            let target = Point::new(next.x + rejoin.x, next.y + rejoin.y);
            let preferred = Point::new((target.x - here.x) / dt, (target.y - here.y) / dt);
            // How crowded it is around them: the others near by their recordings (not the robot).
            let p = match p.free_clearance {
                0.0 => *p,
                _ => p.among(
                    (0..tracks.len())
                        .filter(|&j| j != i)
                        .filter_map(|j| tracks[j].at(step))
                        .filter(|q| q.distance(here) <= CROWDED_WITHIN)
                        .count(),
                ),
            };
            let v = p.next_velocity(here, current, preferred, &[p.neighbour(robot, robot_velocity)], dt);
            self.offsets[i] = Point::new(here.x + v.x * dt - next.x, here.y + v.y * dt - next.y);
            return;
        }
        if here.distance(robot) >= REACT_WITHIN {
            self.offsets[i] = rejoin;
            return;
        }
        let target = Point::new(next.x + rejoin.x, next.y + rejoin.y);
        let preferred = Point::new((target.x - here.x) / dt, (target.y - here.y) / dt);
        let speed = preferred.x.hypot(preferred.y);
        let agent = Orca {
            radius: CLEARANCE / 2.0,
            time_horizon: 2.0,
            neighbour_distance: REACT_WITHIN,
            margin: 0.0,
            // Room to step aside: up to half as fast again as the preferred velocity, at least 0.5 m/s.
            max_speed: (1.5 * speed).max(0.5),
            ..Orca::new(0.0, dt)
        };
        let robot_agent = Neighbour {
            position: robot,
            velocity: robot_velocity,
            radius: CLEARANCE / 2.0,
        };
        let mut v = agent.new_velocity(here, current, preferred, &[robot_agent], &[]);
        if v != preferred {
            // Head-on, ORCA's reciprocal rule only slows a person down (the half-plane's normal lies along their
            // path) and they stop in front of a standing robot for good. People keep right: re-solve with the
            // preferred velocity turned a little to the right, which breaks the tie to that side.
            v = agent.new_velocity(here, current, keep_right(preferred), &[robot_agent], &[]);
        }
        self.offsets[i] = if v == preferred {
            rejoin
        } else {
            Point::new(here.x + v.x * dt - next.x, here.y + v.y * dt - next.y)
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A person walking +x at 1.2 m/s along y = 0 for 10 s.
    fn walker() -> Vec<Track> {
        vec![Track {
            id: 1,
            start: 0,
            points: (0..=100).map(|k| Point::new(-6.0 + 0.12 * k as f32, 0.0)).collect(),
        }]
    }

    #[test]
    fn with_no_robot_near_they_follow_their_recording_exactly() {
        let tracks = walker();
        let mut c = Crowd::new(Motion::Reactive, &tracks, &HumanModel::FITTED, 0);
        for k in 0..100 {
            c.advance(&tracks, k, Point::new(0.0, 5.0), Point::default(), 0.1);
            assert_eq!(c.position(&tracks, 0, k + 1), tracks[0].at(k + 1));
        }
    }

    #[test]
    fn they_give_way_to_a_robot_standing_on_their_path_and_rejoin_it() {
        let tracks = walker();
        let robot = Point::new(0.0, 0.0);
        let mut c = Crowd::new(Motion::Reactive, &tracks, &HumanModel::FITTED, 0);
        let mut closest = f32::INFINITY;
        let mut max_offset = 0.0f32;
        let mut leftmost = f32::NEG_INFINITY;
        for k in 0..100 {
            c.advance(&tracks, k, robot, Point::default(), 0.1);
            let p = c.position(&tracks, 0, k + 1).unwrap();
            leftmost = leftmost.max(p.y);
            closest = closest.min(p.distance(robot));
            max_offset = max_offset.max(p.distance(tracks[0].at(k + 1).unwrap()));
        }
        // The recording walks straight through the robot; the person keeps clear of the 0.4 m collision distance
        // (taking all of the avoidance, since the robot does not move)...
        assert!(closest > 0.4, "closest approach {closest}");
        assert!(max_offset > 0.3, "{max_offset}");
        // Walking +x, they pass on their right (y < 0), never stepping left.
        assert!(leftmost <= 0.0, "{leftmost}");
        // ... and is back on the recording by the end.
        let end = c.position(&tracks, 0, 100).unwrap();
        assert!(end.distance(tracks[0].at(100).unwrap()) < 0.05, "{end:?}");
        // Replayed people walk through.
        let mut r = Crowd::new(Motion::Replay, &tracks, &HumanModel::FITTED, 0);
        r.advance(&tracks, 49, robot, Point::default(), 0.1);
        assert_eq!(r.position(&tracks, 0, 50), Some(robot));
    }

    /// People who notice within 4 m after 0.4 s (the fit's starting guesses): the mechanism, not the fit.
    fn noticing(shares: [f32; 3]) -> HumanModel {
        HumanModel {
            shares,
            ..HumanModel::START
        }
    }

    #[test]
    fn human_like_people_give_way_to_a_robot_they_see_and_rejoin_their_path() {
        let tracks = walker();
        let robot = Point::new(0.0, 0.0);
        let mut c = Crowd::new(Motion::Human, &tracks, &noticing([1.0, 0.0, 0.0]), 0);
        assert_eq!(c.profile(0), Some(Profile::Regular));
        let mut closest = f32::INFINITY;
        let mut first_off = None;
        for k in 0..100 {
            c.advance(&tracks, k, robot, Point::default(), 0.1);
            let p = c.position(&tracks, 0, k + 1).unwrap();
            closest = closest.min(p.distance(robot));
            if first_off.is_none() && p != tracks[0].at(k + 1).unwrap() {
                first_off = Some(k);
            }
        }
        assert!(closest > 0.4, "closest approach {closest}");
        // Seen within 4 m at step 17 (x = -3.96), responding from 0.4 s later (step 21), when ORCA's 2 s
        // horizon does not bind yet: the first step off the recording comes after that, and not much later.
        let first_off = first_off.expect("gave way");
        assert!((21..=30).contains(&first_off), "{first_off}");
        let end = c.position(&tracks, 0, 100).unwrap();
        assert!(end.distance(tracks[0].at(100).unwrap()) < 0.05, "{end:?}");
    }

    #[test]
    fn human_like_people_do_not_see_a_robot_behind_them_and_impassive_people_never_give_way() {
        let tracks = walker();
        // The robot follows 1 m behind the walker, at their speed: never in their view.
        let mut c = Crowd::new(Motion::Human, &tracks, &noticing([1.0, 0.0, 0.0]), 0);
        for k in 0..99 {
            let p = tracks[0].at(k).unwrap();
            c.advance(&tracks, k, Point::new(p.x - 1.0, 0.0), Point::new(1.2, 0.0), 0.1);
            assert_eq!(c.position(&tracks, 0, k + 1), tracks[0].at(k + 1));
        }
        // Impassive people walk through a robot standing on their path.
        let mut c = Crowd::new(Motion::Human, &tracks, &noticing([0.0, 1.0, 0.0]), 0);
        assert_eq!(c.profile(0), Some(Profile::Impassive));
        for k in 0..99 {
            c.advance(&tracks, k, Point::default(), Point::default(), 0.1);
            assert_eq!(c.position(&tracks, 0, k + 1), tracks[0].at(k + 1));
        }
    }

    #[test]
    fn scared_people_keep_a_wider_berth_than_regular_people() {
        let tracks = walker();
        let closest = |shares| {
            let mut c = Crowd::new(Motion::Human, &tracks, &noticing(shares), 0);
            (0..100)
                .map(|k| {
                    c.advance(&tracks, k, Point::default(), Point::default(), 0.1);
                    c.position(&tracks, 0, k + 1).unwrap().distance(Point::default())
                })
                .fold(f32::INFINITY, f32::min)
        };
        let (regular, scared) = (closest([1.0, 0.0, 0.0]), closest([0.0, 0.0, 1.0]));
        assert!(scared > regular + 0.2, "{scared} against {regular}");
    }
}
