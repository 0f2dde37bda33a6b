//! Perception on the robot: laser returns to rpl-core's obstacle features, and a laser leg detector with a
//! multi-person tracker for the pedestrians (the paper uses the ROS leg tracker of Leigh et al. 2015; this
//! is a compact detector and tracker of the same kind).
//!
//! - [`scan_points`]: raw URG-04LX values to polar points (error codes below 20 mm and maximum-range returns
//!   dropped; the laser is taken to sit at the robot's centre).
//! - [`detect_people`]: split the scan where neighbouring returns jump by more than 0.1 m or beams without a
//!   return lie between them, keep segments 0.05-0.25 m wide of at least 3 returns within 4.5 m (leg-sized)
//!   that stand in front of their background on at least one side (not pieces of a wall), pair legs less than
//!   0.55 m apart into people (an unpaired leg is a person whose other leg is hidden).
//! - [`Tracker`]: constant-velocity Kalman filters in the odometry frame, greedy nearest-neighbour
//!   association inside a 0.6 m gate, tracks confirmed after 3 detections and deleted after 5 missed scans.
//! - [`obstacle_points`]: the returns that are not people (within 0.35 m of a tracked person's centre), so
//!   people are not obstacles; [`pedestrians`]: the confirmed tracks except the one that is the companion.

use rpl_core::laser::{step_angle, STEP_ANGLE};
use rpl_core::observation::TrackedPedestrian;
use rpl_core::tracking::ConstantVelocity;
use rpl_core::{Point, Polar, Pose};

/// Valid returns of a scan as polar points (m, rad) in the robot frame; `first_step` is the scan's first step.
pub fn scan_points(values_mm: &[u32], first_step: u16, max_range_mm: u32) -> Vec<Polar> {
    values_mm
        .iter()
        .enumerate()
        .filter(|(_, &v)| v >= crate::hokuyo::MIN_VALID_MM && v < max_range_mm)
        .map(|(i, &v)| Polar::new(v as f32 / 1000.0, step_angle(first_step.saturating_add(i as u16))))
        .collect()
}

const JUMP: f32 = 0.1;
const LEG_MIN: f32 = 0.05;
const LEG_MAX: f32 = 0.25;
const LEG_RANGE: f32 = 4.5;
const PAIR: f32 = 0.55;
/// How far (m) behind a lone leg, along the line of sight, its person's centre is taken to be: half the 0.2 m
/// between a walker's legs.
const HIDDEN_LEG: f32 = 0.1;
/// How much farther than a leg the return beside it must be (or no return at all) on at least one side: a leg
/// stands in front of its background. Without this test, a wall seen at a grazing angle, where neighbouring
/// returns lie about [`JUMP`] apart, breaks into leg-sized pieces; on the emulated runtime 37-70% of the tracks
/// were such ghosts (`docs/ablations.md`, "The robot's perception on the emulated devices"). A wall's pieces are at most a little over `JUMP` from
/// their neighbours; a leg in front of a wall 0.3 m behind it is lost (a person with their back to a wall).
const BACKGROUND: f32 = 0.3;

/// Whether two returns, neighbours in beam order, belong to one surface (no jump, no empty beams between).
fn same_surface(a: &Polar, b: &Polar) -> bool {
    a.to_point().distance(b.to_point()) <= JUMP && (b.phi - a.phi).abs() <= 1.5 * STEP_ANGLE
}

/// `p` (robot frame) moved `by` metres farther from the laser along its bearing.
fn farther(p: Point, by: f32) -> Point {
    let k = 1.0 + by / libm::hypotf(p.x, p.y).max(1e-3);
    Point::new(p.x * k, p.y * k)
}

/// People in the robot frame from polar points in beam order.
pub fn detect_people(points: &[Polar]) -> Vec<Point> {
    // Segments as index ranges of `points`: split where the range jumps or beams without a return lie between.
    let mut segments: Vec<(usize, usize)> = Vec::new();
    let mut start = 0;
    for i in 1..=points.len() {
        if i == points.len() || !same_surface(&points[i - 1], &points[i]) {
            segments.push((start, i));
            start = i;
        }
    }
    // Whether the return beside a segment's end (at `beside`, next to `end`) is background: none in the
    // neighbouring beam, or farther than the end's return by more than BACKGROUND. (Compared with the end,
    // not the segment's nearest return: along a grazing wall the range falls by ~0.1 m a beam, so the wall
    // beyond a 4-return piece lies 0.3 m behind the piece's nearest return.)
    let background = |end: usize, beside: Option<usize>| match beside.and_then(|k| points.get(k)) {
        Some(q) if (q.phi - points[end].phi).abs() <= 1.5 * STEP_ANGLE => q.d > points[end].d + BACKGROUND,
        _ => true,
    };
    let mut legs: Vec<Point> = Vec::new();
    for &(a, b) in &segments {
        if b - a < 3 {
            continue;
        }
        let seg = &points[a..b];
        let (first, last) = (seg[0].to_point(), seg[seg.len() - 1].to_point());
        let n = seg.len() as f32;
        let surface = Point::new(
            seg.iter().map(|q| q.to_point().x).sum::<f32>() / n,
            seg.iter().map(|q| q.to_point().y).sum::<f32>() / n,
        );
        // The returns lie on the leg's near side: for a circle of radius r = width / 2 whose front half is
        // seen, their mean lies r·π/4 nearer than its centre along the bearing (mean of r·cos θ over returns
        // evenly spaced across it). Without this a person is placed ~5 cm too near and, seen from one side
        // with one leg hidden, ~10 cm off (the companion error in `docs/ablations.md`, "The robot's perception on the emulated devices").
        let width = first.distance(last);
        let c = farther(surface, core::f32::consts::FRAC_PI_8 * width);
        let in_front = background(a, a.checked_sub(1)) || background(b - 1, Some(b));
        if (LEG_MIN..=LEG_MAX).contains(&width) && libm::hypotf(c.x, c.y) <= LEG_RANGE && in_front {
            legs.push(c);
        }
    }
    // Pair legs, closest pairs first.
    let mut pairs: Vec<(f32, usize, usize)> = Vec::new();
    for i in 0..legs.len() {
        for j in i + 1..legs.len() {
            let d = legs[i].distance(legs[j]);
            if d < PAIR {
                pairs.push((d, i, j));
            }
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut used = vec![false; legs.len()];
    let mut people = Vec::new();
    for (_, i, j) in pairs {
        if !used[i] && !used[j] {
            used[i] = true;
            used[j] = true;
            people.push(Point::new((legs[i].x + legs[j].x) / 2.0, (legs[i].y + legs[j].y) / 2.0));
        }
    }
    // A leg without a partner: the other is hidden, most often behind it on the line of sight (a person seen
    // from the side as they pass). Their centre lies between the two: half a stride's width farther along
    // the bearing. Taken at the leg, a passing person seemed to step 0.1 m towards the robot and the
    // tracker gave them a velocity towards it (`docs/ablations.md`, "The robot's perception on the emulated devices").
    people.extend(
        legs.iter()
            .zip(&used)
            .filter(|(_, &u)| !u)
            .map(|(l, _)| farther(*l, HIDDEN_LEG)),
    );
    people
}

/// A tracked person.
#[derive(Clone, Copy, Debug)]
pub struct PersonTrack {
    pub id: u32,
    filter: ConstantVelocity,
    hits: u32,
    misses: u32,
}

impl PersonTrack {
    pub fn position(&self) -> Point {
        self.filter.position()
    }
    pub fn velocity(&self) -> Point {
        self.filter.velocity()
    }
    /// Where the track will be `dt` s after its last scan, at its velocity.
    pub fn position_after(&self, dt: f32) -> Point {
        let (p, v) = (self.position(), self.velocity());
        Point::new(p.x + v.x * dt, p.y + v.y * dt)
    }
    pub fn confirmed(&self) -> bool {
        self.hits >= Tracker::CONFIRM
    }
    /// Scans the track has been detected in.
    pub fn hits(&self) -> u32 {
        self.hits
    }
}

/// Multi-person tracking in the odometry frame.
#[derive(Clone, Debug, Default)]
pub struct Tracker {
    tracks: Vec<PersonTrack>,
    next_id: u32,
}

impl Tracker {
    pub const GATE: f32 = 0.6;
    pub const CONFIRM: u32 = 3;
    pub const DELETE_AFTER: u32 = 5;

    /// One scan's detections (odometry frame), `dt` seconds after the previous scan.
    pub fn update(&mut self, detections: &[Point], dt: f32) {
        for t in &mut self.tracks {
            t.filter.predict(dt);
        }
        let mut pairs: Vec<(f32, usize, usize)> = Vec::new();
        for (i, t) in self.tracks.iter().enumerate() {
            for (j, d) in detections.iter().enumerate() {
                let dist = t.position().distance(*d);
                if dist <= Self::GATE {
                    pairs.push((dist, i, j));
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (mut t_used, mut d_used) = (vec![false; self.tracks.len()], vec![false; detections.len()]);
        for (_, i, j) in pairs {
            if !t_used[i] && !d_used[j] {
                t_used[i] = true;
                d_used[j] = true;
                let t = &mut self.tracks[i];
                t.filter.update(detections[j]);
                t.hits += 1;
                t.misses = 0;
            }
        }
        for (t, used) in self.tracks.iter_mut().zip(&t_used) {
            if !used {
                t.misses += 1;
            }
        }
        self.tracks.retain(|t| t.misses < Self::DELETE_AFTER);
        for (d, used) in detections.iter().zip(&d_used) {
            if !used {
                self.tracks.push(PersonTrack {
                    id: self.next_id,
                    filter: ConstantVelocity::new(*d),
                    hits: 1,
                    misses: 0,
                });
                self.next_id = self.next_id.wrapping_add(1);
            }
        }
    }

    pub fn tracks(&self) -> &[PersonTrack] {
        &self.tracks
    }

    pub fn confirmed(&self) -> impl Iterator<Item = &PersonTrack> {
        self.tracks.iter().filter(|t| t.confirmed())
    }
}

/// The returns that do not belong to a tracked person (people are not obstacles), in the robot frame.
pub fn obstacle_points(points: &[Polar], people_robot_frame: &[Point], radius: f32) -> Vec<Polar> {
    points
        .iter()
        .copied()
        .filter(|q| !people_robot_frame.iter().any(|p| q.to_point().distance(*p) <= radius))
        .collect()
}

/// The companion's own laser track: the confirmed track nearest its position (odometry frame), if within
/// `companion_gate` m.
pub fn companion_track(tracker: &Tracker, companion: Option<Point>, companion_gate: f32) -> Option<&PersonTrack> {
    let c = companion?;
    tracker
        .confirmed()
        .map(|t| (t, t.position().distance(c)))
        .filter(|&(_, d)| d <= companion_gate)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(t, _)| t)
}

/// The confirmed tracks in the robot frame (position as polar point, velocity), without the companion: the
/// track nearest the companion's position (odometry frame), if within `companion_gate` m, is the companion.
/// Tracks are as of their scan: each is moved on at its velocity by `age` (s), the scan's age, to where it
/// is now.
pub fn pedestrians(
    tracker: &Tracker,
    robot: Pose,
    companion: Option<Point>,
    companion_gate: f32,
    age: f32,
) -> Vec<TrackedPedestrian> {
    let companion_track = companion_track(tracker, companion, companion_gate).map(|t| t.id);
    tracker
        .confirmed()
        .filter(|t| Some(t.id) != companion_track)
        .map(|t| TrackedPedestrian {
            id: t.id,
            at: robot.polar_of(t.position_after(age)),
            velocity: robot.to_own_frame(t.velocity()),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rpl_core::laser::{beam_angle, FIRST_STEP, N_BEAMS};

    /// A synthetic URG-04LX scan (mm) of leg circles and a wall, from the origin facing +x.
    fn scan(legs: &[(Point, f32)], wall_x: f32) -> Vec<u32> {
        (0..N_BEAMS)
            .map(|i| {
                let a = beam_angle(i);
                let u = Point::new(a.cos(), a.sin());
                let mut best = if u.x > 1e-3 { wall_x / u.x } else { f32::INFINITY };
                for &(c, r) in legs {
                    let b = u.x * c.x + u.y * c.y;
                    let disc = b * b - (c.x * c.x + c.y * c.y - r * r);
                    if disc >= 0.0 && b - disc.sqrt() > 0.0 {
                        best = best.min(b - disc.sqrt());
                    }
                }
                if best.is_finite() && best < 5.6 {
                    (best * 1000.0) as u32
                } else {
                    5600
                }
            })
            .collect()
    }

    fn person(at: Point) -> [(Point, f32); 2] {
        [
            (Point::new(at.x, at.y - 0.13), 0.055),
            (Point::new(at.x, at.y + 0.13), 0.055),
        ]
    }

    #[test]
    fn a_person_is_detected_between_their_legs_and_is_not_an_obstacle() {
        let who = Point::new(2.0, 0.5);
        let raw = scan(&person(who), 4.0);
        let pts = scan_points(&raw, FIRST_STEP, 5600);
        let people = detect_people(&pts);
        assert_eq!(people.len(), 1, "{people:?}");
        assert!(people[0].distance(who) < 0.08, "{:?}", people[0]);
        // The wall is not a leg; removing the person's returns leaves only wall points.
        let obstacles = obstacle_points(&pts, &people, 0.35);
        assert!(obstacles.len() < pts.len());
        assert!(
            obstacles
                .iter()
                .all(|q| (q.to_point().x - 4.0).abs() < 0.01 || q.to_point().x > 3.9),
            "{obstacles:?}"
        );
        // Error codes and maximum-range returns are not points.
        assert_eq!(scan_points(&[6, 19, 5600, 1000], FIRST_STEP, 5600).len(), 1);
    }

    #[test]
    fn a_wall_seen_at_a_grazing_angle_is_not_people_however_noisy() {
        // A corridor's walls at y = ±0.78 m, as the emulated URG-04LX sees them (range noise σ = 0.5% of the
        // range beyond 1 m): where neighbouring returns lie about 0.1 m apart the noise breaks the walls
        // into leg-sized pieces (the emulated runtime tracked 1.6 such ghosts a period in the corridor).
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut pieces = 0;
        for _ in 0..50 {
            let raw: Vec<u32> = (0..N_BEAMS)
                .map(|i| {
                    let a = beam_angle(i);
                    let r = if a.sin().abs() > 1e-3 {
                        0.78 / a.sin().abs()
                    } else {
                        f32::INFINITY
                    };
                    let n: f32 = StandardNormal.sample(&mut rng);
                    if r < 5.6 {
                        ((r + 0.005 * r.max(1.0) * n) * 1000.0) as u32
                    } else {
                        5600
                    }
                })
                .collect();
            let pts = scan_points(&raw, FIRST_STEP, 5600);
            pieces += detect_people(&pts).len();
            // A person in the corridor is still seen beside the walls.
            let mut with = raw.clone();
            let legs = scan(&person(Point::new(3.0, 0.35)), f32::INFINITY);
            for (w, l) in with.iter_mut().zip(&legs) {
                *w = (*w).min(*l);
            }
            let people = detect_people(&scan_points(&with, FIRST_STEP, 5600));
            assert_eq!(people.len(), 1, "{people:?}");
            assert!(people[0].distance(Point::new(3.0, 0.35)) < 0.05, "{people:?}");
        }
        assert_eq!(pieces, 0, "wall pieces taken for people");
    }

    #[test]
    fn a_person_is_placed_at_the_centre_of_their_legs_not_on_their_near_side() {
        for at in [Point::new(1.0, 0.0), Point::new(2.5, -1.0), Point::new(3.5, 1.5)] {
            let people = detect_people(&scan_points(&scan(&person(at), f32::INFINITY), FIRST_STEP, 5600));
            assert_eq!(people.len(), 1, "{people:?}");
            // The returns' mean alone lies ~4 cm nearer (r·π/4 for legs of radius 5.5 cm).
            assert!(people[0].distance(at) < 0.015, "{at:?}: {:?}", people[0]);
        }
    }

    #[test]
    fn two_people_and_a_lone_leg() {
        let mut legs = person(Point::new(1.5, -0.8)).to_vec();
        legs.extend(person(Point::new(3.0, 0.9)));
        legs.push((Point::new(2.5, -2.0), 0.055));
        let people = detect_people(&scan_points(&scan(&legs, 4.5), FIRST_STEP, 5600));
        assert_eq!(people.len(), 3, "{people:?}");
        // The lone leg's person is taken to stand 0.1 m behind it on the line of sight (the other leg hidden).
        let lone = Point::new(2.5, -2.0);
        let behind = lone.distance(Point::default());
        let lone_person = Point::new(lone.x * (1.0 + 0.1 / behind), lone.y * (1.0 + 0.1 / behind));
        for want in [Point::new(1.5, -0.8), Point::new(3.0, 0.9), lone_person] {
            assert!(
                people.iter().any(|p| p.distance(want) < 0.03),
                "{want:?} not in {people:?}"
            );
        }
    }

    #[test]
    fn tracks_are_confirmed_follow_velocity_and_are_deleted() {
        let mut t = Tracker::default();
        for k in 0..20 {
            let p = Point::new(1.0 + 0.1 * k as f32, 2.0);
            t.update(&[p], 0.1);
            if k == 1 {
                assert_eq!(t.confirmed().count(), 0);
            }
        }
        let c: Vec<_> = t.confirmed().collect();
        assert_eq!(c.len(), 1);
        assert!(
            (c[0].velocity().x - 1.0).abs() < 0.1 && c[0].velocity().y.abs() < 0.05,
            "{:?}",
            c[0].velocity()
        );
        let id = c[0].id;
        for _ in 0..4 {
            t.update(&[], 0.1);
        }
        assert_eq!(t.tracks().len(), 1);
        t.update(&[], 0.1);
        assert!(t.tracks().iter().all(|tr| tr.id != id));
    }

    #[test]
    fn the_companion_is_not_a_pedestrian() {
        let mut t = Tracker::default();
        for _ in 0..4 {
            t.update(&[Point::new(1.0, 0.0), Point::new(0.0, 1.0)], 0.1);
        }
        let robot = Pose::new(0.0, 0.0, 0.0);
        assert_eq!(pedestrians(&t, robot, None, 0.6, 0.0).len(), 2);
        let peds = pedestrians(&t, robot, Some(Point::new(0.1, 1.1)), 0.6, 0.0);
        assert_eq!(peds.len(), 1);
        assert!((peds[0].at.d - 1.0).abs() < 1e-3 && peds[0].at.phi.abs() < 1e-3);
    }
}
