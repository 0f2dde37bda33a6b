//! The receding-horizon search of rpl-train's ceiling ladder (`rpl_train::search`, whose docs describe it), and
//! the same search as the policy's predictive safety filter ([`plan`] with a wanted action; a departure from the
//! paper). What the search knows of the people, the companion, the walls and the way to the goal is a [`World`]:
//! rpl-train's rungs give it the exact map, the true future or constant-velocity predictions; [`RobotWorld`] gives
//! it only what the robot has, on the robot and in the simulator alike.

use crate::geometry::segment_distance;
use crate::kinematics::{self, Acceleration};
use crate::termination::{self, Outcome, TrueDistances};
use crate::tracking::Tracked;
use crate::{wrap_angle, Action, ObstacleFeatures, Params, Point, Pose};

/// Steps of the three segments.
pub const SEGMENTS: [u32; 3] = [5, 10, 15];
/// The horizon (steps): the segments' sum.
pub const HORIZON: usize = (SEGMENTS[0] + SEGMENTS[1] + SEGMENTS[2]) as usize;
/// The discount of the score (the trainer's γ).
pub const GAMMA: f32 = 0.995;

/// The 15 actions of a segment, in the order ties are broken.
pub fn actions(params: &Params) -> [Action; 15] {
    let mut a = [Action::STOP; 15];
    for (i, vt) in [1.0f32, 0.5, 0.0].iter().enumerate() {
        for (j, vr) in [0.0f32, -0.5, 0.5, -1.0, 1.0].iter().enumerate() {
            a[5 * i + j] = Action::new(vt * params.v_t_max, vr * params.v_r_max);
        }
    }
    a
}

/// What the search knows beside the robot's own kinematics.
pub trait World {
    /// What a rollout carries from node to node besides the pose (rpl-train's simulated reacting crowd).
    type State: Clone;
    fn params(&self) -> &Params;
    fn goal(&self) -> Point;
    /// Steps left before the episode's cap.
    fn steps_left(&self) -> i64;
    /// The distance from `here` to the nearest pedestrian after the horizon's step `h` (0: the first step), the
    /// robot having moved there from `before` at `velocity`.
    fn nearest_pedestrian(&self, state: &mut Self::State, h: usize, before: Point, here: Point, velocity: Point)
        -> f32;
    /// The companion's position after step `h`; None in solo.
    fn companion(&self, h: usize) -> Option<Point>;
    /// The distance from `here` to the companion after step `h`, as the termination judges it.
    fn companion_distance(&self, h: usize, here: Point) -> Option<f32> {
        self.companion(h).map(|c| here.distance(c))
    }
    fn nearest_obstacle(&self, here: Point) -> f32;
    /// The distance left to the goal's edge from `pose`, and the heading of the way there.
    fn way_to_goal(&self, pose: Pose) -> (f32, f32);
    /// The base's acceleration limits, if the rollouts are to respect them (the robot: a Kobuki needs 1.2 s to
    /// stop from 0.7 m/s); None: velocities change at once, as in the simulator's kinematics.
    fn acceleration(&self) -> Option<Acceleration> {
        None
    }
}

/// A node of the search tree.
#[derive(Clone)]
pub struct Node<S> {
    pub pose: Pose,
    /// The velocities the robot moves at (under [`World::acceleration`] they lag the commanded ones).
    pub velocity: Action,
    /// Steps into the horizon.
    pub h: usize,
    /// Discounted reward so far, and the discount of the next step.
    pub value: f32,
    pub discount: f32,
    pub state: S,
}

impl<S> Node<S> {
    pub fn root(pose: Pose, state: S) -> Self {
        Node::moving(pose, Action::STOP, state)
    }

    /// A root at `pose` moving at `velocity` (what matters under [`World::acceleration`]).
    pub fn moving(pose: Pose, velocity: Action, state: S) -> Self {
        Node {
            pose,
            velocity,
            h: 0,
            value: 0.0,
            discount: 1.0,
            state,
        }
    }
}

/// The optimistic value of a pose at the end of the horizon: reaching the goal after turning towards the way and
/// walking it at full speed, 0 when that is past the episode cap.
pub fn value_to_go<W: World>(world: &W, pose: Pose, h: usize) -> f32 {
    let p = world.params();
    let (d, heading) = world.way_to_goal(pose);
    let turn = wrap_angle(heading - pose.phi).abs();
    let steps = libm::ceilf((d / p.v_t_max + turn / p.v_r_max) / p.dt);
    if h as i64 + steps as i64 > world.steps_left() {
        return 0.0;
    }
    p.reward_goal * libm::powf(GAMMA, steps)
}

/// Runs `steps` steps of `action` from `node`: the node after them, or the final value if the episode ended on
/// the way (judged by the paper's termination on what `world` predicts).
pub fn rollout<W: World>(
    world: &W,
    mut node: Node<W::State>,
    action: Action,
    steps: u32,
) -> Result<Node<W::State>, f32> {
    let p = world.params();
    let limits = world.acceleration();
    for _ in 0..steps {
        let before = node.pose.position();
        let moving = match limits {
            Some(a) => a.limit(node.velocity, action, p.dt),
            None => action,
        };
        node.velocity = moving;
        let velocity = moving.velocity(node.pose.phi);
        node.pose = kinematics::step(node.pose, moving, p.dt);
        let here = node.pose.position();
        let nearest_pedestrian = world.nearest_pedestrian(&mut node.state, node.h, before, here, velocity);
        let distances = TrueDistances {
            goal: here.distance(world.goal()),
            nearest_pedestrian,
            companion: world.companion_distance(node.h, here),
            nearest_obstacle: world.nearest_obstacle(here),
        };
        node.h += 1;
        let outcome = termination::check(p, &distances, false);
        node.value += node.discount * termination::reward(p, outcome, action);
        node.discount *= GAMMA;
        if outcome.is_some_and(Outcome::is_terminal) {
            return Err(node.value);
        }
    }
    Ok(node)
}

/// The best value reachable from `node` with segments `depth..`.
pub fn best<W: World>(world: &W, actions: &[Action; 15], node: Node<W::State>, depth: usize) -> f32 {
    if depth == SEGMENTS.len() {
        return node.value + node.discount * value_to_go(world, node.pose, node.h);
    }
    let mut best_value = f32::NEG_INFINITY;
    for &a in actions {
        let v = match rollout(world, node.clone(), a, SEGMENTS[depth]) {
            Ok(next) => best(world, actions, next, depth + 1),
            Err(v) => v,
        };
        best_value = best_value.max(v);
    }
    best_value
}

/// The first action of the best sequence from `root`; with `wanted`, that action itself whenever some
/// continuation of it (segments 2-3) is predicted to end in no collision or lost companion.
pub fn plan<W: World>(world: &W, root: Node<W::State>, wanted: Option<Action>) -> Action {
    let p = world.params();
    let actions = actions(p);
    if let Some(w) = wanted {
        let v = match rollout(world, root.clone(), w, SEGMENTS[0]) {
            Ok(next) => best(world, &actions, next, 1),
            Err(v) => v,
        };
        // A failure costs reward_failure (−10000) discounted by at most γ^HORIZON (0.86); anything else scores
        // above −(turning penalties): half the failure's reward separates the two.
        if v > 0.5 * p.reward_failure {
            return w;
        }
    }
    let mut best_action = (f32::NEG_INFINITY, Action::STOP);
    for &a in &actions {
        let v = match rollout(world, root.clone(), a, SEGMENTS[0]) {
            Ok(next) => best(world, &actions, next, 1),
            Err(v) => v,
        };
        if v > best_action.0 {
            best_action = (v, a);
        }
    }
    best_action.1
}

/// The room (m) the robot's search filter keeps beyond the collision distance from the companion: on the emulated
/// runtime, behind a companion whose laser track lags and scatters by a few cm, the search without it drove into
/// them in 6.7% of the corridor's SCN episodes, with it 0.7% (300 episodes; `docs/ablations.md`, "The robot's perception on the emulated devices, and both filters
/// behind each other", 2026-12-16).
pub const COMPANION_MARGIN: f32 = 0.1;

/// The most people [`RobotWorld`] predicts (the nearest).
pub const MAX_PEOPLE: usize = 16;

/// What the robot has: its tracked people and companion predicted at constant velocity, the obstacle points of its
/// laser features (Eq. 15) each taken as a straight wall square to the line of sight, the straight line to the goal
/// and no episode cap.
#[derive(Clone, Debug)]
pub struct RobotWorld {
    pub params: Params,
    pub goal: Point,
    /// Room (m) kept beyond the collision distance from predicted people.
    pub margin: f32,
    /// Room (m) kept beyond the collision distance from the companion ([`RobotWorld::with_companion_margin`]).
    pub companion_margin: f32,
    people: [[Point; HORIZON]; MAX_PEOPLE],
    n_people: usize,
    companion: Option<[Point; HORIZON]>,
    walls: [(Point, Point); 5],
    n_walls: usize,
    acceleration: Option<Acceleration>,
}

/// A person's positions over the horizon (index 0: one step ahead) at constant velocity.
pub fn constant_velocity(position: Point, velocity: Point, dt: f32) -> [Point; HORIZON] {
    core::array::from_fn(|h| {
        let s = (h + 1) as f32 * dt;
        Point::new(position.x + velocity.x * s, position.y + velocity.y * s)
    })
}

/// How far (m) from where it stands the robot can come to anything within `limit` of it by the horizon's step
/// `h` (0: the first): what the search need not look beyond.
pub fn reach(params: &Params, h: usize, limit: f32) -> f32 {
    params.v_t_max * (h + 1) as f32 * params.dt + limit + 1e-3
}

impl RobotWorld {
    /// The world of one step at `pose`: the people who could come within reach of the robot in the horizon (the
    /// first [`MAX_PEOPLE`] of them), the companion in SCN, the walls of `obstacles` (robot frame).
    pub fn new(
        params: &Params,
        pose: Pose,
        goal: Point,
        people: &[Tracked],
        companion: Option<Tracked>,
        obstacles: &ObstacleFeatures,
        margin: f32,
    ) -> Self {
        let p = params;
        let here = pose.position();
        let mut world = RobotWorld {
            params: *params,
            goal,
            margin,
            people: [[Point::default(); HORIZON]; MAX_PEOPLE],
            n_people: 0,
            companion: companion.map(|c| constant_velocity(c.position, c.velocity, p.dt)),
            walls: [(Point::default(), Point::default()); 5],
            n_walls: 0,
            acceleration: None,
            companion_margin: 0.0,
        };
        for t in people {
            let row = constant_velocity(t.position, t.velocity, p.dt);
            if world.n_people < MAX_PEOPLE
                && (0..HORIZON).any(|h| row[h].distance(here) <= reach(p, h, p.ped_collision + margin))
            {
                world.people[world.n_people] = row;
                world.n_people += 1;
            }
        }
        for q in obstacles.points(p) {
            let at = pose.point_at(q);
            let a = pose.phi + q.phi;
            let along = Point::new(-50.0 * libm::sinf(a), 50.0 * libm::cosf(a));
            world.walls[world.n_walls] = (
                Point::new(at.x - along.x, at.y - along.y),
                Point::new(at.x + along.x, at.y + along.y),
            );
            world.n_walls += 1;
        }
        world
    }

    /// The same world, keeping `margin` (m) beyond the collision distance from the companion.
    pub fn with_companion_margin(self, margin: f32) -> Self {
        RobotWorld {
            companion_margin: margin,
            ..self
        }
    }

    /// The same world, its rollouts within the base's acceleration limits (root them with [`Node::moving`]).
    pub fn with_acceleration(self, acceleration: Acceleration) -> Self {
        RobotWorld {
            acceleration: Some(acceleration),
            ..self
        }
    }
}

impl World for RobotWorld {
    fn acceleration(&self) -> Option<Acceleration> {
        self.acceleration
    }
    type State = ();
    fn params(&self) -> &Params {
        &self.params
    }
    fn goal(&self) -> Point {
        self.goal
    }
    fn steps_left(&self) -> i64 {
        i64::MAX / 2
    }
    fn nearest_pedestrian(&self, _: &mut (), h: usize, _: Point, here: Point, _: Point) -> f32 {
        self.people[..self.n_people]
            .iter()
            .map(|row| here.distance(row[h]))
            .fold(f32::INFINITY, f32::min)
            - self.margin
    }
    fn companion(&self, h: usize) -> Option<Point> {
        self.companion.as_ref().map(|c| c[h])
    }
    /// Less the companion's margin.
    fn companion_distance(&self, h: usize, here: Point) -> Option<f32> {
        self.companion(h).map(|c| here.distance(c) - self.companion_margin)
    }
    fn nearest_obstacle(&self, here: Point) -> f32 {
        self.walls[..self.n_walls]
            .iter()
            .map(|&(a, b)| segment_distance(a, b, here))
            .fold(f32::INFINITY, f32::min)
    }
    fn way_to_goal(&self, pose: Pose) -> (f32, f32) {
        let here = pose.position();
        let to = Point::new(self.goal.x - pose.x, self.goal.y - pose.y);
        (
            (here.distance(self.goal) - self.params.goal_radius).max(0.0),
            libm::atan2f(to.y, to.x),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn under_acceleration_limits_a_stop_takes_room_the_rollout_counts() {
        // The robot drives at 0.7 m/s towards a person standing 0.7 m ahead. Stopping at once leaves 0.7 m;
        // braking at a Kobuki's 0.6 m/s² takes 0.37 m and ends within the 0.4 m collision distance.
        let p = Params::PAPER;
        let person = Tracked {
            position: Point::new(0.7, 0.0),
            velocity: Point::default(),
        };
        let pose = Pose::new(0.0, 0.0, 0.0);
        let world = RobotWorld::new(
            &p,
            pose,
            Point::new(0.0, 10.0),
            &[person],
            None,
            &ObstacleFeatures::empty(&p),
            0.0,
        );
        let moving = Action::new(0.7, 0.0);
        assert!(rollout(&world, Node::moving(pose, moving, ()), Action::STOP, 15).is_ok());
        let limited = world.clone().with_acceleration(kinematics::KOBUKI_ACCELERATION);
        assert!(rollout(&limited, Node::moving(pose, moving, ()), Action::STOP, 15).is_err());
        // From rest, the node carries the velocity that lags the command: 2 steps at 0.5 m/s² make 0.1 m/s.
        let after = rollout(&limited, Node::moving(pose, Action::STOP, ()), Action::new(0.7, 0.0), 2);
        let v = after.map(|n| n.velocity.v_t).unwrap_or(f32::NAN);
        assert!((v - 0.1).abs() < 1e-6, "{v}");
    }
}
