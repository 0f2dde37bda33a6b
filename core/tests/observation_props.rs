//! Property tests of the observation: field of view, order of the three nearest, angle wrap, and invariance
//! under translating and rotating the whole world.
use core::f32::consts::PI;
use proptest::prelude::*;
use rpl_core::observation::{nearest_pedestrians, Observation, ObstacleFeatures, OBS_DIM};
use rpl_core::{Action, Params, Point, Polar, Pose};

fn polar() -> impl Strategy<Value = Polar> {
    (0.0f32..6.0, -PI..=PI).prop_map(|(d, phi)| Polar::new(d, rpl_core::wrap_angle(phi)))
}

fn point() -> impl Strategy<Value = Point> {
    (-8.0f32..8.0, -8.0f32..8.0).prop_map(|(x, y)| Point::new(x, y))
}

fn in_ped_fov(p: &Params, q: &Polar) -> bool {
    q.d <= p.ped_range && q.phi >= p.ped_fov_min && q.phi <= p.ped_fov_max
}

proptest! {
    #[test]
    fn pedestrians_are_the_nearest_visible_in_order(peds in prop::collection::vec(polar(), 0..12)) {
        let p = Params::PAPER;
        let slots = nearest_pedestrians(&p, peds.iter().copied());
        let visible: Vec<Polar> = peds.iter().copied().filter(|q| in_ped_fov(&p, q)).collect();
        let shown = visible.len().min(3);
        for j in 0..3 {
            if j < shown {
                prop_assert!(in_ped_fov(&p, &slots[j]));
                prop_assert!(visible.contains(&slots[j]));
            } else {
                prop_assert_eq!(slots[j], Polar::new(p.ped_range, PI));
            }
        }
        for j in 1..shown {
            prop_assert!(slots[j - 1].d <= slots[j].d);
        }
        // Nobody visible and left out is nearer than the farthest shown.
        if shown == 3 {
            let left_out = visible.iter().filter(|q| !slots.contains(q));
            for q in left_out {
                prop_assert!(q.d >= slots[2].d);
            }
        }
    }

    #[test]
    fn obstacle_features_match_brute_force(points in prop::collection::vec(polar(), 0..60)) {
        let p = Params::PAPER;
        let f = ObstacleFeatures::from_points(&p, points.iter().copied());
        let seen: Vec<Polar> = points.iter().copied()
            .filter(|q| q.d <= p.obs_range && q.phi >= p.obs_fov_min && q.phi <= p.obs_fov_max).collect();
        let front = seen.iter().filter(|q| q.phi.abs() <= p.eps_rho).map(|q| q.d).fold(p.obs_range, f32::min);
        prop_assert_eq!(f.front, front);
        let left: Vec<&Polar> = seen.iter().filter(|q| q.phi > p.eps_rho).collect();
        let right: Vec<&Polar> = seen.iter().filter(|q| q.phi < -p.eps_rho).collect();
        match left.iter().map(|q| q.d).reduce(f32::min) {
            Some(d) => { prop_assert_eq!(f.left_near.d, d); prop_assert!(f.left_near.phi > p.eps_rho); }
            None => prop_assert_eq!(f.left_near, Polar::new(p.obs_range, p.obs_fov_max)),
        }
        match left.iter().map(|q| q.d).reduce(f32::max) {
            Some(d) => prop_assert_eq!(f.left_far.d, d),
            None => prop_assert_eq!(f.left_far, Polar::new(p.obs_range, p.obs_fov_max)),
        }
        match right.iter().map(|q| q.d).reduce(f32::min) {
            Some(d) => { prop_assert_eq!(f.right_near.d, d); prop_assert!(f.right_near.phi < -p.eps_rho); }
            None => prop_assert_eq!(f.right_near, Polar::new(p.obs_range, p.obs_fov_min)),
        }
        match right.iter().map(|q| q.d).reduce(f32::max) {
            Some(d) => prop_assert_eq!(f.right_far.d, d),
            None => prop_assert_eq!(f.right_far, Polar::new(p.obs_range, p.obs_fov_min)),
        }
    }

    #[test]
    fn every_angle_is_wrapped(goal_phi in -20.0f32..20.0, com_phi in -20.0f32..20.0,
                              peds in prop::collection::vec((0.0f32..5.0, -20.0f32..20.0), 0..6),
                              obs in prop::collection::vec(polar(), 0..30)) {
        let p = Params::PAPER;
        let o = Observation::build(&p, Polar::new(3.0, goal_phi), Action::new(0.2, 0.1),
            peds.iter().map(|&(d, a)| Polar::new(d, a)), Polar::new(1.0, com_phi), obs);
        for at in [1usize, 5, 7, 9, 11, 14, 16, 18, 20] {
            prop_assert!(o.0[at] > -PI && o.0[at] <= PI, "slot {} = {}", at, o.0[at]);
        }
    }

    #[test]
    fn invariant_under_moving_the_whole_world(robot in point(), heading in -PI..PI, goal in point(), com in point(),
                                              peds in prop::collection::vec(point(), 0..8),
                                              walls in prop::collection::vec(point(), 0..40),
                                              shift in point(), turn in -PI..PI) {
        let p = Params::PAPER;
        let build = |pose: Pose, f: &dyn Fn(Point) -> Point| {
            Observation::build(&p, pose.polar_of(f(goal)), Action::new(0.3, -0.2),
                peds.iter().map(|&q| pose.polar_of(f(q))), pose.polar_of(f(com)),
                walls.iter().map(|&q| pose.polar_of(f(q))))
        };
        let base = build(Pose::new(robot.x, robot.y, heading), &|q| q);
        let (s, c) = (turn.sin(), turn.cos());
        let move_pt = |q: Point| Point::new(c * q.x - s * q.y + shift.x, s * q.x + c * q.y + shift.y);
        let r = move_pt(robot);
        let moved = build(Pose::new(r.x, r.y, rpl_core::wrap_angle(heading + turn)), &move_pt);
        // Points on a boundary (field of view, range, ε_ρ) may fall either side after rounding; compare only
        // when no input is within rounding of a boundary.
        let near_edge = |q: Polar| {
            let a = q.phi.abs();
            (a - p.ped_fov_max).abs() < 1e-3 || (a - p.eps_rho).abs() < 1e-3 || (q.d - p.ped_range).abs() < 1e-3
                || (a - PI).abs() < 1e-3
        };
        let pose = Pose::new(robot.x, robot.y, heading);
        let all: Vec<Point> = peds.iter().chain(walls.iter()).chain([goal, com].iter()).copied().collect();
        prop_assume!(all.iter().all(|&q| !near_edge(pose.polar_of(q))));
        // Distinct distances among pedestrians and walls, so the nearest/farthest choice cannot flip.
        let mut ds: Vec<f32> = all.iter().map(|&q| pose.polar_of(q).d).collect();
        ds.sort_by(f32::total_cmp);
        prop_assume!(ds.windows(2).all(|w| w[1] - w[0] > 1e-3));
        for k in 0..OBS_DIM {
            let tol = if matches!(k, 1 | 5 | 7 | 9 | 11 | 14 | 16 | 18 | 20) { 1e-3 } else { 1e-4 * (1.0 + base.0[k].abs()) };
            prop_assert!((base.0[k] - moved.0[k]).abs() <= tol, "slot {}: {} vs {}", k, base.0[k], moved.0[k]);
        }
    }
}
