//! The observation o of Eq. 11, built with Eqs. 12-18: 21 values in a fixed order, and the motion layout's 6
//! more (a departure from the paper, selected by [`Layout`]).
//!
//! | index | value | equation |
//! |---|---|---|
//! | 0, 1 | d_g, φ_g (goal, exact) | 5-6 |
//! | 2, 3 | v_T, v_R (the current, clamped action) | 11 |
//! | 4..10 | (d̂_ped, φ̂_ped) of the 3 nearest pedestrians in the field of view, nearest first | 12-14 |
//! | 10, 11 | d̂_com, φ_com (always observed) | 18 |
//! | 12 | d̂^F_obs, the nearest obstacle within ±ε_ρ of straight ahead | 16 |
//! | 13, 14 | d̂^L⁻, φ̂^L⁻: nearest obstacle on the left (φ > ε_ρ) | 17 |
//! | 15, 16 | d̂^R⁻, φ̂^R⁻: nearest on the right (φ < -ε_ρ) | 17 |
//! | 17, 18 | d̂^L⁺, φ̂^L⁺: farthest on the left | 17 |
//! | 19, 20 | d̂^R⁺, φ̂^R⁺: farthest on the right | 17 |
//! | 21..27 | [`Layout::Motion`] only: (v_x, v_y) of pedestrian slot j at 21 + 2j, in the robot frame (x ahead, y left), m/s; 0 in [`Layout::Paper`] | — |
//!
//! # The two layouts
//! [`Layout::Paper`] is Eq. 11: the three nearest pedestrians in view, re-sorted by distance every step, and no
//! velocities (indices 21..27 are 0, and a paper-layout network gives them no weight). [`Layout::Motion`] adds each
//! slot's velocity and keeps a person in their slot while the robot's tracker keeps them ([`PedestrianSlots`]):
//! the slots hold the three nearest tracked people (ties: input order), those already slotted keep their slot
//! and newcomers take the free ones, so a slot's values follow one person instead of swapping between people
//! as their distances cross. The candidates are the tracker's confirmed tracks within d⁺_ped, including those
//! coasting on their prediction for a few steps after leaving the view (the tracker's memory). Positions and
//! velocities are the tracker's estimates: on the robot from its leg tracker, in the simulator from its model of
//! it, with the paper's measurement noise.
//!
//! Inputs are *measured* polar coordinates: on the robot, the sensors' readings; in the simulator, the true
//! ones with the paper's noise added. For pedestrians and the companion that is σ = 0.01 d on each distance
//! (Eqs. 13, 18); for obstacles, Eqs. 16-17 add the noise d̃_obs to the result of the min and max, so the
//! simulator computes [`ObstacleFeatures::from_points`] on the true scan and then perturbs the five distances
//! (and [`Observation::from_parts`] assembles the result). Angles are expected in (-π, π], as
//! [`crate::geometry::Pose::polar_of`] and a laser's beam angles give them; points with a NaN or negative
//! distance are ignored.
//!
//! When nothing qualifies:
//! - a pedestrian slot is (d⁺_ped, π) (Eqs. 13-14);
//! - d^F_obs is d⁺_obs (free as far as the detector reaches);
//! - a left feature is (d⁺_obs, φ⁺_obs) and a right feature (d⁺_obs, φ⁻_obs): a point at the range limit on the
//!   edge of the field of view, which keeps every value inside the range the detector can report.

use crate::geometry::{wrap_angle, Point, Polar};
use crate::kinematics::Action;
use crate::params::{Params, N_PED};
use core::f32::consts::PI;

/// The length of Eq. 11's observation.
pub const PAPER_DIM: usize = 21;
/// The policy network's input width: the longest layout's ([`Layout::Motion`]).
pub const OBS_DIM: usize = PAPER_DIM + 2 * N_PED;

/// Which observation a policy was trained on (named in its `.rplw` file).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum Layout {
    /// Eq. 11's 21 values (the paper's).
    #[default]
    Paper,
    /// Eq. 11 and each pedestrian slot's velocity, slots kept per person (27 values).
    Motion,
}

impl Layout {
    /// The number of values the layout uses (the first `dim()` of [`OBS_DIM`]).
    pub const fn dim(self) -> usize {
        match self {
            Layout::Paper => PAPER_DIM,
            Layout::Motion => OBS_DIM,
        }
    }

    pub const fn name(self) -> &'static str {
        match self {
            Layout::Paper => "paper",
            Layout::Motion => "motion",
        }
    }

    /// The layout of a [`Layout::name`].
    pub fn from_name(name: &str) -> Option<Layout> {
        [Layout::Paper, Layout::Motion].into_iter().find(|l| l.name() == name)
    }
}

/// Indices of the observation's slots.
pub mod index {
    pub const GOAL_D: usize = 0;
    pub const GOAL_PHI: usize = 1;
    pub const V_T: usize = 2;
    pub const V_R: usize = 3;
    /// Pedestrian j (0-based) is at `PED + 2j` (distance) and `PED + 2j + 1` (angle).
    pub const PED: usize = 4;
    pub const COM_D: usize = 10;
    pub const COM_PHI: usize = 11;
    pub const OBS_FRONT: usize = 12;
    pub const OBS_LEFT_NEAR: usize = 13;
    pub const OBS_RIGHT_NEAR: usize = 15;
    pub const OBS_LEFT_FAR: usize = 17;
    pub const OBS_RIGHT_FAR: usize = 19;
    /// [`super::Layout::Motion`]: pedestrian j's velocity is at `PED_VEL + 2j` (v_x) and `PED_VEL + 2j + 1` (v_y).
    pub const PED_VEL: usize = 21;
}

/// The nine obstacle features p̂_obs (Eq. 15).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObstacleFeatures {
    pub front: f32,
    pub left_near: Polar,
    pub right_near: Polar,
    pub left_far: Polar,
    pub right_far: Polar,
}

impl ObstacleFeatures {
    /// The obstacle points the features name (robot frame): the nearest straight ahead, at angle 0, then the
    /// near and far points on the left and on the right; a feature at the laser's range `d⁺_obs` is no point.
    pub fn points(&self, params: &Params) -> impl Iterator<Item = Polar> {
        let range = params.obs_range;
        [
            Polar::new(self.front, 0.0),
            self.left_near,
            self.right_near,
            self.left_far,
            self.right_far,
        ]
        .into_iter()
        .filter(move |q| q.d < range)
    }

    /// The features when no point qualifies (see the module docs).
    pub fn empty(params: &Params) -> Self {
        let left = Polar::new(params.obs_range, params.obs_fov_max);
        let right = Polar::new(params.obs_range, params.obs_fov_min);
        ObstacleFeatures {
            front: params.obs_range,
            left_near: left,
            right_near: right,
            left_far: left,
            right_far: right,
        }
    }

    /// Eqs. 16-17 over any set of measured obstacle points: those in the field of view [φ⁻_obs, φ⁺_obs] and
    /// within d⁺_obs count. Ties keep the first point given.
    pub fn from_points<I: IntoIterator<Item = Polar>>(params: &Params, points: I) -> Self {
        let mut f = ObstacleFeatures::empty(params);
        let (mut any_left, mut any_right) = (false, false);
        for p in points {
            if !(p.d >= 0.0 && p.d <= params.obs_range && p.phi >= params.obs_fov_min && p.phi <= params.obs_fov_max) {
                continue;
            }
            if p.phi > params.eps_rho {
                if !any_left || p.d < f.left_near.d {
                    f.left_near = p;
                }
                if !any_left || p.d > f.left_far.d {
                    f.left_far = p;
                }
                any_left = true;
            } else if p.phi < -params.eps_rho {
                if !any_right || p.d < f.right_near.d {
                    f.right_near = p;
                }
                if !any_right || p.d > f.right_far.d {
                    f.right_far = p;
                }
                any_right = true;
            }
            // |φ| ≤ ε_ρ: straight ahead (Eq. 16). The sets of Eqs. 16 and 17 do not overlap.
            if p.phi.abs() <= params.eps_rho && p.d < f.front {
                f.front = p.d;
            }
        }
        f
    }

    /// min(d^F, d^L⁻, d^R⁻), the quantity of the obstacle-collision condition (Eq. 22).
    pub fn nearest(&self) -> f32 {
        self.front.min(self.left_near.d).min(self.right_near.d)
    }
}

/// The `N_PED` nearest measured pedestrians inside the field of view [φ⁻_ped, φ⁺_ped] and within d⁺_ped,
/// nearest first (ties keep input order); the remaining slots are (d⁺_ped, π) (Eqs. 12-14).
pub fn nearest_pedestrians<I: IntoIterator<Item = Polar>>(params: &Params, pedestrians: I) -> [Polar; N_PED] {
    let unobserved = Polar::new(params.ped_range, PI);
    let mut slots = [unobserved; N_PED];
    let mut filled = 0usize;
    for p in pedestrians {
        if !params.sees_pedestrian(p) {
            continue;
        }
        let p = Polar::new(p.d, wrap_angle(p.phi));
        // Insertion into the sorted slots: find the first slot farther than p.
        let mut at = filled;
        while at > 0 && slots[at - 1].d > p.d {
            at -= 1;
        }
        if at >= N_PED {
            continue;
        }
        let end = filled.min(N_PED - 1);
        let mut k = end;
        while k > at {
            slots[k] = slots[k - 1];
            k -= 1;
        }
        slots[at] = p;
        filled = (filled + 1).min(N_PED);
    }
    slots
}

/// A tracked pedestrian as [`PedestrianSlots`] takes them: the tracker's identity, the measured polar
/// position in the robot frame and the estimated velocity in the robot frame (m/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackedPedestrian {
    pub id: u32,
    pub at: Polar,
    pub velocity: Point,
}

/// One pedestrian slot of the motion layout.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Slot {
    pub at: Polar,
    pub velocity: Point,
}

/// The motion layout's slot assignment (see the module docs): which tracked person each slot holds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PedestrianSlots {
    ids: [Option<u32>; N_PED],
}

impl PedestrianSlots {
    /// The slots for this step's tracked people; people the tracker reports more than once count once.
    /// An empty slot is (d⁺_ped, π) with no velocity, as in Eqs. 13-14.
    pub fn assign<I: IntoIterator<Item = TrackedPedestrian>>(&mut self, params: &Params, people: I) -> [Slot; N_PED] {
        let empty = Slot {
            at: Polar::new(params.ped_range, PI),
            velocity: Point::default(),
        };
        // The N_PED nearest within range, nearest first (ties keep input order).
        let mut nearest: [Option<TrackedPedestrian>; N_PED] = [None; N_PED];
        for p in people {
            if !(p.at.d >= 0.0 && p.at.d <= params.ped_range) || nearest.iter().flatten().any(|q| q.id == p.id) {
                continue;
            }
            let mut at = nearest
                .iter()
                .position(|q| q.is_none_or(|q| q.at.d > p.at.d))
                .unwrap_or(N_PED);
            if at == N_PED {
                continue;
            }
            let mut carry = Some(p);
            while at < N_PED {
                core::mem::swap(&mut nearest[at], &mut carry);
                if carry.is_none() {
                    break;
                }
                at += 1;
            }
        }
        // Those already slotted keep their slot; newcomers, nearest first, take the free ones in order.
        let mut ids: [Option<u32>; N_PED] = [None; N_PED];
        let mut placed = [false; N_PED];
        for (slot, id) in self.ids.iter().enumerate() {
            if let Some(k) = nearest.iter().position(|q| q.is_some_and(|q| Some(q.id) == *id)) {
                ids[slot] = *id;
                placed[k] = true;
            }
        }
        for (k, q) in nearest.iter().enumerate() {
            if let (Some(q), false) = (q, placed[k]) {
                if let Some(free) = ids.iter().position(Option::is_none) {
                    ids[free] = Some(q.id);
                }
            }
        }
        self.ids = ids;
        core::array::from_fn(|slot| {
            ids[slot]
                .and_then(|id| nearest.iter().flatten().find(|q| q.id == id))
                .map_or(empty, |q| Slot {
                    at: Polar::new(q.at.d, wrap_angle(q.at.phi)),
                    velocity: q.velocity,
                })
        })
    }

    /// The identities the slots hold (None: empty).
    pub fn ids(&self) -> [Option<u32>; N_PED] {
        self.ids
    }
}

/// The observation vector o (Eq. 11).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observation(pub [f32; OBS_DIM]);

impl Observation {
    /// Builds o from the goal (exact), the current action, the measured pedestrians, the measured companion
    /// and the measured obstacle points.
    pub fn build<P, Z>(
        params: &Params,
        goal: Polar,
        action: Action,
        pedestrians: P,
        companion: Polar,
        obstacles: Z,
    ) -> Self
    where
        P: IntoIterator<Item = Polar>,
        Z: IntoIterator<Item = Polar>,
    {
        Self::from_parts(
            goal,
            action,
            &nearest_pedestrians(params, pedestrians),
            companion,
            &ObstacleFeatures::from_points(params, obstacles),
        )
    }

    /// Assembles o from parts computed elsewhere.
    pub fn from_parts(
        goal: Polar,
        action: Action,
        peds: &[Polar; N_PED],
        companion: Polar,
        obs: &ObstacleFeatures,
    ) -> Self {
        use index::*;
        let mut o = [0.0f32; OBS_DIM];
        o[GOAL_D] = goal.d;
        o[GOAL_PHI] = wrap_angle(goal.phi);
        o[V_T] = action.v_t;
        o[V_R] = action.v_r;
        for (j, p) in peds.iter().enumerate() {
            o[PED + 2 * j] = p.d;
            o[PED + 2 * j + 1] = p.phi;
        }
        o[COM_D] = companion.d;
        o[COM_PHI] = wrap_angle(companion.phi);
        o[OBS_FRONT] = obs.front;
        for (at, p) in [
            (OBS_LEFT_NEAR, obs.left_near),
            (OBS_RIGHT_NEAR, obs.right_near),
            (OBS_LEFT_FAR, obs.left_far),
            (OBS_RIGHT_FAR, obs.right_far),
        ] {
            o[at] = p.d;
            o[at + 1] = p.phi;
        }
        Observation(o)
    }

    /// The motion layout's observation: [`Observation::from_parts`] with each slot's velocity.
    pub fn from_slots(
        goal: Polar,
        action: Action,
        slots: &[Slot; N_PED],
        companion: Polar,
        obs: &ObstacleFeatures,
    ) -> Self {
        let mut o = Self::from_parts(goal, action, &slots.map(|s| s.at), companion, obs);
        for (j, s) in slots.iter().enumerate() {
            o.0[index::PED_VEL + 2 * j] = s.velocity.x;
            o.0[index::PED_VEL + 2 * j + 1] = s.velocity.y;
        }
        o
    }

    /// An observation of Eq. 11's 21 values (the paper layout; the motion values 0), as recordings made before
    /// the motion layout hold them.
    pub fn from_paper(values: &[f32; PAPER_DIM]) -> Self {
        let mut o = [0.0f32; OBS_DIM];
        o[..PAPER_DIM].copy_from_slice(values);
        Observation(o)
    }

    /// The values `layout` uses.
    pub fn values(&self, layout: Layout) -> &[f32] {
        &self.0[..layout.dim()]
    }

    /// Pedestrian slot `j`'s velocity in the robot frame (0 in the paper layout).
    pub fn pedestrian_velocity(&self, j: usize) -> Point {
        let at = index::PED_VEL + 2 * j.min(N_PED - 1);
        Point::new(self.0[at], self.0[at + 1])
    }

    fn polar(&self, at: usize) -> Polar {
        Polar::new(self.0[at], self.0[at + 1])
    }

    pub fn goal(&self) -> Polar {
        self.polar(index::GOAL_D)
    }

    pub fn action(&self) -> Action {
        Action::new(self.0[index::V_T], self.0[index::V_R])
    }

    /// Pedestrian slot `j` in 0..N_PED, nearest first.
    pub fn pedestrian(&self, j: usize) -> Polar {
        self.polar(index::PED + 2 * j.min(N_PED - 1))
    }

    pub fn companion(&self) -> Polar {
        self.polar(index::COM_D)
    }

    pub fn obstacles(&self) -> ObstacleFeatures {
        use index::*;
        ObstacleFeatures {
            front: self.0[OBS_FRONT],
            left_near: self.polar(OBS_LEFT_NEAR),
            right_near: self.polar(OBS_RIGHT_NEAR),
            left_far: self.polar(OBS_LEFT_FAR),
            right_far: self.polar(OBS_RIGHT_FAR),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_features_are_the_documented_ones() {
        let params = Params::PAPER;
        let f = ObstacleFeatures::from_points(&params, core::iter::empty());
        assert_eq!(f.front, 4.0);
        assert_eq!(f.left_near, Polar::new(4.0, 2.0 * PI / 3.0));
        assert_eq!(f.left_far, Polar::new(4.0, 2.0 * PI / 3.0));
        assert_eq!(f.right_near, Polar::new(4.0, -2.0 * PI / 3.0));
        assert_eq!(f.right_far, Polar::new(4.0, -2.0 * PI / 3.0));
        // Points outside the range or the field of view, or not finite, do not qualify either.
        let out = [
            Polar::new(4.5, 0.0),
            Polar::new(1.0, 2.5),
            Polar::new(1.0, -2.5),
            Polar::new(f32::NAN, 0.3),
        ];
        assert_eq!(ObstacleFeatures::from_points(&params, out), f);
        let peds = nearest_pedestrians(&params, out);
        assert_eq!(peds, [Polar::new(4.0, PI); 3]);
    }

    #[test]
    fn features_of_a_corridor() {
        // Walls at y = ±0.78 (a 1.56 m corridor), the robot on the axis facing along it, a wall ahead at 3 m.
        let params = Params::PAPER;
        let mut pts = [Polar::default(); 683];
        for (i, p) in pts.iter_mut().enumerate() {
            let a = -2.0943951 + (i as f32) * 0.0061359233;
            let (s, c) = (libm::sinf(a), libm::cosf(a));
            let to_side = if s.abs() > 1e-6 { 0.78 / s.abs() } else { f32::INFINITY };
            let to_front = if c > 1e-6 { 3.0 / c } else { f32::INFINITY };
            *p = Polar::new(to_side.min(to_front).min(5.6), a);
        }
        let f = ObstacleFeatures::from_points(&params, pts);
        assert!((f.front - 3.0).abs() < 1e-3, "{f:?}");
        assert!((f.left_near.d - 0.78).abs() < 1e-3 && (f.left_near.phi - PI / 2.0).abs() < 0.01);
        assert!((f.right_near.d - 0.78).abs() < 1e-3 && (f.right_near.phi + PI / 2.0).abs() < 0.01);
        assert!(f.left_far.d <= 4.0 && f.left_far.d > 3.0 && f.left_far.phi > 0.0);
        assert!((f.nearest() - 0.78).abs() < 1e-3);
    }

    fn person(id: u32, d: f32, phi: f32) -> TrackedPedestrian {
        TrackedPedestrian {
            id,
            at: Polar::new(d, phi),
            velocity: Point::new(id as f32, -(id as f32)),
        }
    }

    #[test]
    fn motion_slots_keep_their_person() {
        let params = Params::PAPER;
        let mut slots = PedestrianSlots::default();
        let s = slots.assign(&params, [person(7, 2.0, 0.1), person(3, 1.0, 0.2), person(9, 4.5, 0.0)]);
        // Nearest first into empty slots; 9 is out of range; the third slot is empty.
        assert_eq!(slots.ids(), [Some(3), Some(7), None]);
        assert_eq!(s[0].velocity, Point::new(3.0, -3.0));
        assert_eq!(
            s[2],
            Slot {
                at: Polar::new(4.0, PI),
                velocity: Point::default()
            }
        );
        // 7 passes 3: they keep their slots; a newcomer takes the free one.
        slots.assign(
            &params,
            [person(7, 0.9, 0.1), person(3, 1.1, 0.2), person(5, 3.0, -0.3)],
        );
        assert_eq!(slots.ids(), [Some(3), Some(7), Some(5)]);
        // A fourth, nearer person displaces the farthest (5), and takes its slot.
        let s = slots.assign(
            &params,
            [
                person(7, 0.9, 0.1),
                person(3, 1.1, 0.2),
                person(5, 3.0, -0.3),
                person(8, 0.5, 1.0),
            ],
        );
        assert_eq!(slots.ids(), [Some(3), Some(7), Some(8)]);
        assert_eq!(s[2].at, Polar::new(0.5, 1.0));
        // Someone the tracker lost frees their slot; the others stay where they are.
        slots.assign(&params, [person(8, 0.5, 1.0), person(3, 1.1, 0.2)]);
        assert_eq!(slots.ids(), [Some(3), None, Some(8)]);
        // Duplicates count once.
        slots.assign(&params, [person(3, 1.1, 0.2), person(3, 1.2, 0.2)]);
        assert_eq!(slots.ids(), [Some(3), None, None]);
        let o = Observation::from_slots(
            Polar::new(5.0, 0.0),
            Action::new(0.3, 0.0),
            &s,
            Polar::new(0.8, 0.2),
            &ObstacleFeatures::empty(&params),
        );
        assert_eq!(o.pedestrian(2), Polar::new(0.5, 1.0));
        assert_eq!(o.pedestrian_velocity(2), Point::new(8.0, -8.0));
        assert_eq!(o.values(Layout::Paper).len(), 21);
        assert_eq!(
            Observation::from_paper(&[1.0; PAPER_DIM]).pedestrian_velocity(0),
            Point::default()
        );
    }

    #[test]
    fn the_three_nearest_in_order() {
        let params = Params::PAPER;
        let peds = [
            Polar::new(3.0, 0.1),
            Polar::new(1.0, -0.5),
            Polar::new(0.5, 2.5), // behind: outside the field of view
            Polar::new(2.0, 1.0),
            Polar::new(1.5, -1.0),
        ];
        let s = nearest_pedestrians(&params, peds);
        assert_eq!(s, [Polar::new(1.0, -0.5), Polar::new(1.5, -1.0), Polar::new(2.0, 1.0)]);
        let o = Observation::build(
            &params,
            Polar::new(5.0, 0.2),
            Action::new(0.3, -0.1),
            peds,
            Polar::new(0.8, 0.2),
            [],
        );
        assert_eq!(o.pedestrian(0), Polar::new(1.0, -0.5));
        assert_eq!(o.pedestrian(2), Polar::new(2.0, 1.0));
        assert_eq!(o.goal(), Polar::new(5.0, 0.2));
        assert_eq!(o.action(), Action::new(0.3, -0.1));
        assert_eq!(o.companion(), Polar::new(0.8, 0.2));
        assert_eq!(o.obstacles(), ObstacleFeatures::empty(&params));
        assert_eq!(o.0[index::PED + 1], -0.5);
    }
}
