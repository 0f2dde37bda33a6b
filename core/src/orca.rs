//! The paper's baseline (Sec. V): ORCA, the RVO2 algorithm (van den Berg et al. 2011), written for this
//! project from the published algorithm. It lives in rpl-core because the robot runs it too, as the safety
//! filter of [`crate::shield`]; without alloc, its half-planes go to a [`LineStore`]: a fixed array
//! ([`FixedLines`]) on the robot, a vector in the simulator (whose maps may put any number of walls in reach).
//!
//! The robot is an ORCA agent among the companion and the pedestrians, whose (noisy) positions and
//! velocities it is given, with the map's segments as static obstacles. Each other agent adds the half-plane
//! of velocities that avoid it for `time_horizon` seconds, taking half the responsibility (RVO2's reciprocal
//! rule, as the paper's planner; the replayed people do not in fact react). Each obstacle segment near the
//! robot adds the half-plane "speed towards its nearest point at most (d - r) / time_horizon_obstacles": the
//! velocity obstacle of a wall seen from its nearest point, a conservative linearisation of RVO2's exact
//! obstacle cones that never lets the robot enter an obstacle. The new velocity is the one closest to the
//! preferred velocity (straight at the goal at full speed) that satisfies every half-plane and the speed
//! limit: RVO2's incremental 2-D linear program, and its 3-D program (least total violation) when they
//! cannot all hold.
//!
//! The crate dodgy_2d ports RVO2 too, but its `Simulator` was seen to skip near agents and drop all
//! obstacles, and it draws an unseeded random number when two agents overlap exactly; this implementation
//! resolves the exact-overlap case deterministically (see [`Orca::new_velocity`]).
//!
//! Holonomic to unicycle, as RVO2's users steer a differential-drive robot: it turns towards the new
//! velocity's direction as fast as the limit allows (v_R = err / Δt, clamped to ±v̄_R) and drives at the
//! new velocity's projection on its heading, v_T = |v| cos(err), never backwards. (Until 2026-12 this turned
//! at 2·err rad/s, a handicap measured in `docs/orca-sweep.md`.)

use crate::{Point, Pose};

/// A line {p : (p - point) × direction ≤ 0 is allowed to its left}: RVO2's half-plane.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Line {
    point: Point,
    direction: Point,
}

/// Where ORCA keeps its half-planes while it solves.
pub trait LineStore {
    fn clear(&mut self);
    /// Appends `line`; false (and the line dropped) when the store is full.
    fn push(&mut self, line: Line) -> bool;
    fn lines(&self) -> &[Line];
}

/// At most `N` half-planes, on the stack.
#[derive(Clone, Copy, Debug)]
pub struct FixedLines<const N: usize> {
    buf: [Line; N],
    len: usize,
}

impl<const N: usize> Default for FixedLines<N> {
    fn default() -> Self {
        FixedLines {
            buf: [Line::default(); N],
            len: 0,
        }
    }
}

impl<const N: usize> LineStore for FixedLines<N> {
    fn clear(&mut self) {
        self.len = 0;
    }
    fn push(&mut self, line: Line) -> bool {
        match self.buf.get_mut(self.len) {
            Some(slot) => {
                *slot = line;
                self.len += 1;
                true
            }
            None => false,
        }
    }
    fn lines(&self) -> &[Line] {
        &self.buf[..self.len]
    }
}

/// The ORCA baseline's settings, chosen by the sweep on the training scenes (`docs/orca-sweep.md`): rpl-train's
/// `planner::OrcaConfig::DEFAULT` and the policy's shield ([`crate::shield::Shield::new`]) both take them.
pub mod baseline {
    /// The robot's radius (m).
    pub const RADIUS: f32 = 0.2;
    /// Every person's radius (m).
    pub const PERSON_RADIUS: f32 = 0.3;
    /// Margin added to the radii (m).
    pub const MARGIN: f32 = 0.0;
    /// Time horizons for people and for walls (s).
    pub const TIME_HORIZON: f32 = 2.0;
    pub const TIME_HORIZON_OBSTACLES: f32 = 0.5;
    /// People farther than this are ignored (m).
    pub const NEIGHBOUR_DISTANCE: f32 = 4.0;
}

/// The capacity of [`Orca::new_velocity`]'s half-plane store: walls, neighbours and a tether.
pub const FIXED_LINES: usize = 48;

/// The most neighbours ORCA considers ([`Orca::max_neighbours`] is capped at it).
pub const MAX_NEIGHBOURS: usize = 16;

pub fn sub(a: Point, b: Point) -> Point {
    Point::new(a.x - b.x, a.y - b.y)
}
fn add(a: Point, b: Point) -> Point {
    Point::new(a.x + b.x, a.y + b.y)
}
fn mul(a: Point, s: f32) -> Point {
    Point::new(a.x * s, a.y * s)
}
fn dot(a: Point, b: Point) -> f32 {
    a.x * b.x + a.y * b.y
}
fn det(a: Point, b: Point) -> f32 {
    a.x * b.y - a.y * b.x
}
fn abs_sq(a: Point) -> f32 {
    dot(a, a)
}
pub fn norm(a: Point) -> f32 {
    libm::sqrtf(abs_sq(a))
}
fn normalize(a: Point) -> Point {
    let n = norm(a);
    if n > 0.0 {
        mul(a, 1.0 / n)
    } else {
        Point::default()
    }
}

const EPS: f32 = 1e-5;

/// Another agent as the planner sees it.
#[derive(Clone, Copy, Debug)]
pub struct Neighbour {
    pub position: Point,
    pub velocity: Point,
    pub radius: f32,
}

/// A companion the robot must stay within `reach` of (not part of RVO2; the shielded policy's, see
/// [`crate::shield`]): the half-plane of velocities whose approach to the companion,
/// along the line between them, is at least the companion's own speed away along it minus what the
/// remaining slack `reach - d` allows within `horizon`: v·n ≥ v_c·n − (reach − d)/horizon, n the unit vector
/// from the robot to the companion at distance d.
#[derive(Clone, Copy, Debug)]
pub struct Tether {
    pub companion: Point,
    pub companion_velocity: Point,
    pub reach: f32,
    pub horizon: f32,
}

impl Tether {
    fn line(&self, position: Point) -> Line {
        let rel = sub(self.companion, position);
        let d = norm(rel);
        let n = if d > EPS {
            mul(rel, 1.0 / d)
        } else {
            Point::new(1.0, 0.0)
        };
        let bound = dot(self.companion_velocity, n) - (self.reach - d) / self.horizon;
        // v·n ≥ bound is (-n)·v ≤ -bound: the boundary through n·bound, allowed to the left of (n.y, -n.x).
        Line {
            point: mul(n, bound),
            direction: Point::new(n.y, -n.x),
        }
    }
}

/// ORCA's parameters (documented defaults).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Orca {
    /// The robot's radius for ORCA (m).
    pub radius: f32,
    pub max_speed: f32,
    /// Agents considered: those within this distance (m), at most `max_neighbours` of them (and at most
    /// [`MAX_NEIGHBOURS`]), nearest first.
    pub neighbour_distance: f32,
    pub max_neighbours: usize,
    /// Time horizon for agents (s).
    pub time_horizon: f32,
    /// Time horizon for obstacles (s).
    pub time_horizon_obstacles: f32,
    /// Safety margin added to the sum of the radii against agents and to the radius against walls (m).
    pub margin: f32,
    /// The share of avoiding each agent this one takes: RVO2's reciprocal rule is 0.5 (the default); 1 takes
    /// all of it (the other is expected not to move aside).
    pub responsibility: f32,
    pub dt: f32,
}

impl Orca {
    /// RVO2's example settings for the robot: radius 0.3 m, no margin, horizons 2 s and 1 s, 10 neighbours
    /// within 4 m. The baseline planner's defaults are rpl-train's `planner::OrcaConfig`'s.
    pub fn new(max_speed: f32, dt: f32) -> Self {
        Orca {
            radius: 0.3,
            max_speed,
            neighbour_distance: 4.0,
            max_neighbours: 10,
            time_horizon: 2.0,
            time_horizon_obstacles: 1.0,
            margin: 0.0,
            responsibility: 0.5,
            dt,
        }
    }

    /// The new velocity for an agent at `position` moving at `velocity` that prefers `preferred`, among
    /// `neighbours` and obstacle points (the nearest point of each nearby wall segment). Two agents at
    /// exactly the same place push apart along the line to the goal's perpendicular (RVO2 divides by zero
    /// there; dodgy_2d draws a random direction). Its half-planes go to a [`FixedLines`] of
    /// [`FIXED_LINES`]: more walls than fit are left out (the robot's shield has at most 5);
    /// [`Orca::new_velocity_in`] takes any store.
    pub fn new_velocity(
        &self,
        position: Point,
        velocity: Point,
        preferred: Point,
        neighbours: &[Neighbour],
        walls: &[Point],
    ) -> Point {
        self.new_velocity_tethered(position, velocity, preferred, neighbours, walls, None)
    }

    /// [`Orca::new_velocity`] with one more half-plane that keeps the robot within reach of its companion
    /// (a soft constraint, as the agents'; see [`Tether`]).
    pub fn new_velocity_tethered(
        &self,
        position: Point,
        velocity: Point,
        preferred: Point,
        neighbours: &[Neighbour],
        walls: &[Point],
        tether: Option<Tether>,
    ) -> Point {
        let (mut lines, mut scratch) = (
            FixedLines::<FIXED_LINES>::default(),
            FixedLines::<FIXED_LINES>::default(),
        );
        self.new_velocity_in(
            &mut lines,
            &mut scratch,
            position,
            velocity,
            preferred,
            neighbours,
            walls,
            tether,
        )
    }

    /// [`Orca::new_velocity_tethered`] with its half-planes in `lines` and the 3-D program's in `scratch`.
    #[allow(clippy::too_many_arguments)]
    pub fn new_velocity_in<S: LineStore>(
        &self,
        lines: &mut S,
        scratch: &mut S,
        position: Point,
        velocity: Point,
        preferred: Point,
        neighbours: &[Neighbour],
        walls: &[Point],
        tether: Option<Tether>,
    ) -> Point {
        lines.clear();
        // Obstacles first: their lines are hard constraints in the 3-D fallback.
        for &w in walls {
            let rel = sub(w, position);
            let d = norm(rel);
            let r = self.radius + self.margin;
            if d > self.neighbour_distance || d <= 0.0 {
                continue;
            }
            let n = mul(rel, 1.0 / d);
            // Allowed: v · n ≤ (d - r) / τ_obs, a half-plane with its boundary perpendicular to n.
            let limit = (d - r) / self.time_horizon_obstacles;
            lines.push(Line {
                point: mul(n, limit),
                direction: Point::new(-n.y, n.x),
            });
        }
        let n_obstacle_lines = lines.lines().len();
        let (near, n_near) = nearest(
            neighbours.iter().map(|o| o.position),
            position,
            self.neighbour_distance,
            self.max_neighbours,
        );
        if let Some(t) = tether {
            lines.push(t.line(position));
        }
        let inv_tau = 1.0 / self.time_horizon;
        for o in near[..n_near].iter().map(|&k| &neighbours[k]) {
            let rel_pos = sub(o.position, position);
            let rel_vel = sub(velocity, o.velocity);
            let dist_sq = abs_sq(rel_pos);
            let r = self.radius + o.radius + self.margin;
            let r_sq = r * r;
            let (direction, u);
            if dist_sq > r_sq {
                // No collision: project on the cut-off circle or on a leg of the truncated cone.
                let w = sub(rel_vel, mul(rel_pos, inv_tau));
                let w_len_sq = abs_sq(w);
                let dot1 = dot(w, rel_pos);
                if dot1 < 0.0 && dot1 * dot1 > r_sq * w_len_sq {
                    let w_len = libm::sqrtf(w_len_sq);
                    let unit_w = mul(w, 1.0 / w_len);
                    direction = Point::new(unit_w.y, -unit_w.x);
                    u = mul(unit_w, r * inv_tau - w_len);
                } else {
                    let leg = libm::sqrtf(dist_sq - r_sq);
                    direction = if det(rel_pos, w) > 0.0 {
                        mul(
                            Point::new(rel_pos.x * leg - rel_pos.y * r, rel_pos.x * r + rel_pos.y * leg),
                            1.0 / dist_sq,
                        )
                    } else {
                        mul(
                            Point::new(rel_pos.x * leg + rel_pos.y * r, -rel_pos.x * r + rel_pos.y * leg),
                            -1.0 / dist_sq,
                        )
                    };
                    u = sub(mul(direction, dot(rel_vel, direction)), rel_vel);
                }
            } else {
                // Already overlapping: resolve within one time step.
                let inv_dt = 1.0 / self.dt;
                let mut w = sub(rel_vel, mul(rel_pos, inv_dt));
                if abs_sq(w) < EPS * EPS {
                    // Exactly on top of each other and at the same velocity: push sideways of the goal.
                    let side = normalize(preferred);
                    w = if abs_sq(side) > 0.0 {
                        Point::new(-side.y, side.x)
                    } else {
                        Point::new(0.0, 1.0)
                    };
                }
                let w_len = norm(w);
                let unit_w = mul(w, 1.0 / w_len);
                direction = Point::new(unit_w.y, -unit_w.x);
                u = mul(unit_w, r * inv_dt - w_len);
            }
            lines.push(Line {
                point: add(velocity, mul(u, self.responsibility)),
                direction,
            });
        }
        let lines = lines.lines();
        let (fail, mut result) = linear_program2(lines, self.max_speed, preferred, false);
        if fail < lines.len() {
            result = linear_program3(lines, n_obstacle_lines, fail, self.max_speed, result, scratch);
        }
        result
    }
}

/// The indices of the `keep` (at most [`MAX_NEIGHBOURS`]) `positions` nearest `from` and closer than `reach`,
/// nearest first, ties in the given order (what a stable sort and a truncation give), and their count.
pub fn nearest(
    positions: impl Iterator<Item = Point>,
    from: Point,
    reach: f32,
    keep: usize,
) -> ([usize; MAX_NEIGHBOURS], usize) {
    let keep = keep.min(MAX_NEIGHBOURS);
    let mut near = [(0.0f32, 0usize); MAX_NEIGHBOURS];
    let mut n = 0;
    for (k, p) in positions.enumerate() {
        if norm(sub(p, from)) >= reach {
            continue;
        }
        let key = abs_sq(sub(p, from));
        let at = near[..n]
            .iter()
            .position(|&(d, _)| key.total_cmp(&d).is_lt())
            .unwrap_or(n);
        if at < keep {
            let last = n.min(keep - 1);
            near.copy_within(at..last, at + 1);
            near[at] = (key, k);
            n = (n + 1).min(keep);
        }
    }
    let mut out = [0usize; MAX_NEIGHBOURS];
    for (o, &(_, k)) in out.iter_mut().zip(&near[..n]) {
        *o = k;
    }
    (out, n)
}

/// RVO2's linearProgram1: optimise along line `i` subject to lines 0..i. None when infeasible.
fn linear_program1(lines: &[Line], i: usize, radius: f32, opt: Point, direction_opt: bool) -> Option<Point> {
    let l = lines[i];
    let dot_p = dot(l.point, l.direction);
    let disc = dot_p * dot_p + radius * radius - abs_sq(l.point);
    if disc < 0.0 {
        return None;
    }
    let sq = libm::sqrtf(disc);
    let (mut t_left, mut t_right) = (-dot_p - sq, -dot_p + sq);
    for j in 0..i {
        let lj = lines[j];
        let denom = det(l.direction, lj.direction);
        let numer = det(lj.direction, sub(l.point, lj.point));
        if denom.abs() <= EPS {
            if numer < 0.0 {
                return None;
            }
            continue;
        }
        let t = numer / denom;
        if denom >= 0.0 {
            t_right = t_right.min(t);
        } else {
            t_left = t_left.max(t);
        }
        if t_left > t_right {
            return None;
        }
    }
    let t = if direction_opt {
        if dot(opt, l.direction) > 0.0 {
            t_right
        } else {
            t_left
        }
    } else {
        dot(l.direction, sub(opt, l.point)).clamp(t_left, t_right)
    };
    Some(add(l.point, mul(l.direction, t)))
}

/// RVO2's linearProgram2: the point in the disc of `radius` nearest `opt` (or farthest along it when
/// `direction_opt`) satisfying all lines; returns the index of the first line that could not be satisfied
/// (lines.len() on success) and the best point so far.
fn linear_program2(lines: &[Line], radius: f32, opt: Point, direction_opt: bool) -> (usize, Point) {
    let mut result = if direction_opt {
        mul(opt, radius)
    } else if abs_sq(opt) > radius * radius {
        mul(normalize(opt), radius)
    } else {
        opt
    };
    for i in 0..lines.len() {
        if det(lines[i].direction, sub(lines[i].point, result)) > 0.0 {
            match linear_program1(lines, i, radius, opt, direction_opt) {
                Some(r) => result = r,
                None => return (i, result),
            }
        }
    }
    (lines.len(), result)
}

/// RVO2's linearProgram3: minimise the largest violation of the agent lines, keeping the obstacle lines.
fn linear_program3<S: LineStore>(
    lines: &[Line],
    n_obstacle: usize,
    begin: usize,
    radius: f32,
    mut result: Point,
    proj: &mut S,
) -> Point {
    let mut distance = 0.0f32;
    for i in begin..lines.len() {
        if det(lines[i].direction, sub(lines[i].point, result)) > distance {
            proj.clear();
            for &l in &lines[..n_obstacle] {
                proj.push(l);
            }
            for j in n_obstacle..i {
                let (li, lj) = (lines[i], lines[j]);
                let d = det(li.direction, lj.direction);
                let point = if d.abs() <= EPS {
                    if dot(li.direction, lj.direction) > 0.0 {
                        continue;
                    }
                    mul(add(li.point, lj.point), 0.5)
                } else {
                    add(
                        li.point,
                        mul(li.direction, det(lj.direction, sub(li.point, lj.point)) / d),
                    )
                };
                proj.push(Line {
                    point,
                    direction: normalize(sub(lj.direction, li.direction)),
                });
            }
            let temp = result;
            let proj = proj.lines();
            let (fail, r) = linear_program2(
                proj,
                radius,
                Point::new(-lines[i].direction.y, lines[i].direction.x),
                true,
            );
            result = if fail < proj.len() { temp } else { r };
            distance = det(lines[i].direction, sub(lines[i].point, result));
        }
    }
    result
}

/// The preferred velocity: straight at the goal at `max_speed`, slowing within one second of it.
pub fn preferred_velocity(position: Point, goal: Point, max_speed: f32) -> Point {
    let to_goal = sub(goal, position);
    let d = norm(to_goal);
    if d < EPS {
        Point::default()
    } else {
        mul(to_goal, max_speed.min(d) / d)
    }
}

/// A holonomic velocity as unicycle commands (see the module docs): v_R = err / Δt within ±`v_r_max`,
/// v_T = |v| cos(err) when positive.
pub fn to_unicycle(pose: Pose, v: Point, dt: f32, v_r_max: f32) -> (f32, f32) {
    let speed = norm(v);
    if speed < EPS {
        return (0.0, 0.0);
    }
    let err = crate::wrap_angle(libm::atan2f(v.y, v.x) - pose.phi);
    (speed * libm::cosf(err).max(0.0), (err / dt).clamp(-v_r_max, v_r_max))
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::vec;
    use std::vec::Vec;

    proptest::proptest! {
        /// `nearest` picks what a stable sort by distance and a truncation pick (ties included: positions on a
        /// coarse grid repeat distances often).
        #[test]
        fn nearest_is_a_stable_sort_and_a_truncation(
            grid in proptest::collection::vec((-6i8..6, -6i8..6), 0..40),
            keep in 0usize..20,
        ) {
            let points: Vec<Point> = grid.iter().map(|&(x, y)| Point::new(x as f32 * 0.5, y as f32 * 0.5)).collect();
            let from = Point::new(0.25, 0.0);
            let mut expected: Vec<usize> = (0..points.len()).filter(|&k| norm(sub(points[k], from)) < 2.5).collect();
            expected.sort_by(|&a, &b| abs_sq(sub(points[a], from)).total_cmp(&abs_sq(sub(points[b], from))));
            expected.truncate(keep.min(MAX_NEIGHBOURS));
            let (got, n) = nearest(points.iter().copied(), from, 2.5, keep);
            proptest::prop_assert_eq!(&got[..n], &expected[..]);
        }
    }

    #[test]
    fn a_tether_turns_a_robot_back_only_when_its_companion_is_about_to_be_lost() {
        let orca = Orca::new(0.7, 0.1);
        let away = Point::new(-0.5, 0.0);
        let tether = |x: f32| Tether {
            companion: Point::new(x, 0.0),
            companion_velocity: Point::new(0.5, 0.0),
            reach: 1.8,
            horizon: 1.0,
        };
        // Nobody near and the companion 1 m away: separating at 0.5 + 0.2 m/s leaves 0.1 m of the 0.8 m slack
        // after the 1 s horizon, so the preferred velocity itself, bit for bit.
        let slow = Point::new(-0.2, 0.0);
        assert_eq!(
            orca.new_velocity_tethered(Point::default(), slow, slow, &[], &[], Some(tether(1.0))),
            slow
        );
        // Separating at 0.5 + 0.5 m/s would lose it within the horizon: held to 0.3 m/s away.
        let held = orca.new_velocity_tethered(Point::default(), away, away, &[], &[], Some(tether(1.0)));
        assert!((held.x + 0.3).abs() < 1e-5 && held.y.abs() < 1e-5, "{held:?}");
        // At 1.9 m, beyond the reach, walking off at 0.5 m/s: the robot must close at 0.5 + 0.1 m/s.
        let pulled = orca.new_velocity_tethered(Point::default(), away, away, &[], &[], Some(tether(1.9)));
        assert!((pulled.x - 0.6).abs() < 1e-5 && pulled.y.abs() < 1e-5, "{pulled:?}");
        // Without the tether, ORCA has nothing against walking away.
        assert_eq!(orca.new_velocity(Point::default(), away, away, &[], &[]), away);
    }

    /// Holonomic agents at 10 Hz, all running ORCA with the same parameters.
    fn simulate(starts: &[Point], goals: &[Point], walls: &[(Point, Point)], steps: usize) -> Vec<Vec<Point>> {
        let orca = Orca::new(1.0, 0.1);
        let mut pos = starts.to_vec();
        let mut vel = vec![Point::default(); starts.len()];
        let mut history = vec![pos.clone()];
        for _ in 0..steps {
            let mut new_vel = vel.clone();
            for i in 0..pos.len() {
                let others: Vec<Neighbour> = (0..pos.len())
                    .filter(|&j| j != i)
                    .map(|j| Neighbour {
                        position: pos[j],
                        velocity: vel[j],
                        radius: orca.radius,
                    })
                    .collect();
                let wall_points: Vec<Point> = walls
                    .iter()
                    .map(|&(a, b)| {
                        let e = sub(b, a);
                        let s = (dot(sub(pos[i], a), e) / abs_sq(e)).clamp(0.0, 1.0);
                        add(a, mul(e, s))
                    })
                    .collect();
                new_vel[i] = orca.new_velocity(
                    pos[i],
                    vel[i],
                    preferred_velocity(pos[i], goals[i], 1.0),
                    &others,
                    &wall_points,
                );
            }
            vel = new_vel;
            for i in 0..pos.len() {
                pos[i] = add(pos[i], mul(vel[i], 0.1));
            }
            history.push(pos.clone());
        }
        history
    }

    #[test]
    fn an_agent_alone_goes_straight_to_its_goal_at_full_speed() {
        let h = simulate(&[Point::new(0.0, 0.0)], &[Point::new(5.0, 0.0)], &[], 30);
        for (k, p) in h.iter().enumerate().skip(1) {
            assert!(
                (p[0].x - 0.1 * k as f32).abs() < 1e-4 && p[0].y.abs() < 1e-6,
                "step {k}: {:?}",
                p[0]
            );
        }
    }

    #[test]
    fn two_agents_head_on_keep_the_sum_of_their_radii() {
        // Slightly offset so that they pass each other, as RVO2's agents do.
        let h = simulate(
            &[Point::new(0.0, 0.0), Point::new(6.0, 0.01)],
            &[Point::new(6.0, 0.0), Point::new(0.0, 0.01)],
            &[],
            120,
        );
        let min = h.iter().map(|p| norm(sub(p[0], p[1]))).fold(f32::INFINITY, f32::min);
        assert!(min >= 0.4 - 1e-3, "closest approach {min}");
        let last = &h[h.len() - 1];
        assert!(norm(sub(last[0], Point::new(6.0, 0.0))) < 0.1 && norm(sub(last[1], Point::new(0.0, 0.01))) < 0.1);
    }

    #[test]
    fn a_mirror_symmetric_scene_stays_symmetric() {
        // Two agents side by side (0.7 m apart, too narrow to pass between) meet one coming down the axis of
        // symmetry y = 0: mirrored in y, the scene is itself, and so must be every step of it.
        let starts = [Point::new(0.0, 0.35), Point::new(0.0, -0.35), Point::new(6.0, 0.0)];
        let goals = [Point::new(6.0, 0.35), Point::new(6.0, -0.35), Point::new(0.0, 0.0)];
        let h = simulate(&starts, &goals, &[], 90);
        for p in &h {
            assert!(
                (p[0].x - p[1].x).abs() < 1e-3 && (p[0].y + p[1].y).abs() < 1e-3,
                "{p:?}"
            );
            assert!(p[2].y.abs() < 1e-3, "{p:?}");
        }
        // ... and the two made room: they spread apart.
        assert!(h.iter().map(|p| p[0].y - p[1].y).fold(0.0f32, f32::max) > 0.8);
    }

    #[test]
    fn point_symmetric_swaps_stay_point_symmetric() {
        // Four agents swapping places through the centre: the scene is its own 180-degree rotation.
        let starts = [
            Point::new(-3.0, 0.5),
            Point::new(3.0, 0.5),
            Point::new(-3.0, -0.5),
            Point::new(3.0, -0.5),
        ];
        let goals = [
            Point::new(3.0, 0.5),
            Point::new(-3.0, 0.5),
            Point::new(3.0, -0.5),
            Point::new(-3.0, -0.5),
        ];
        let h = simulate(&starts, &goals, &[], 80);
        for p in &h {
            assert!(
                (p[0].x + p[3].x).abs() < 1e-3 && (p[0].y + p[3].y).abs() < 1e-3,
                "{p:?}"
            );
            assert!(
                (p[1].x + p[2].x).abs() < 1e-3 && (p[1].y + p[2].y).abs() < 1e-3,
                "{p:?}"
            );
        }
    }

    #[test]
    fn obstacles_are_never_entered() {
        // A wall across the way: ORCA is local, so the agent stops in front of it, never within 0.2 m.
        let wall = (Point::new(2.0, -3.0), Point::new(2.0, 3.0));
        let h = simulate(&[Point::new(0.0, 0.0)], &[Point::new(4.0, 0.0)], &[wall], 100);
        for p in &h {
            assert!(
                crate::geometry::segment_distance(wall.0, wall.1, p[0]) >= 0.2,
                "{:?} at {}",
                p[0],
                crate::geometry::segment_distance(wall.0, wall.1, p[0])
            );
        }
        assert!(
            h[h.len() - 1][0].x > 1.6,
            "it approached the wall: {:?}",
            h[h.len() - 1][0]
        );
        // A wall whose end is 0.4 m from the straight path: passed without touching.
        let wall = (Point::new(2.0, -3.0), Point::new(2.0, 0.1));
        let h = simulate(&[Point::new(0.0, 0.5)], &[Point::new(4.0, 0.5)], &[wall], 60);
        for p in &h {
            assert!(
                crate::geometry::segment_distance(wall.0, wall.1, p[0]) >= 0.2,
                "{:?}",
                p[0]
            );
        }
        assert!(h[h.len() - 1][0].x > 3.9, "{:?}", h[h.len() - 1][0]);
    }

    #[test]
    fn exact_overlap_is_deterministic() {
        let orca = Orca::new(1.0, 0.1);
        let n = [Neighbour {
            position: Point::new(1.0, 1.0),
            velocity: Point::default(),
            radius: 0.2,
        }];
        let a = orca.new_velocity(Point::new(1.0, 1.0), Point::default(), Point::new(1.0, 0.0), &n, &[]);
        let b = orca.new_velocity(Point::new(1.0, 1.0), Point::default(), Point::new(1.0, 0.0), &n, &[]);
        assert_eq!(a, b);
        assert!(a.x.is_finite() && a.y.is_finite() && norm(a) > 0.0);
    }
}
