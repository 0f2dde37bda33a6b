//! The control loop's tests: its filters' view of the people, its frames, its start-up and its stops.

use super::*;
use crate::emulate;
use rpl_core::laser::N_BEAMS;
use rpl_core::policy::PolicyWeights;
use rpl_core::tracking::Tracked;
use rpl_core::{Params, Pose};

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
        c.people
            .tracker
            .update(&[Point::new(x, 0.5), Point::new(3.0, -1.0)], 0.1);
    }
    let track = c
        .people
        .tracker
        .confirmed()
        .find(|t| t.position().y > 0.0)
        .map(|t| (t.position(), t.velocity()));
    let (at, velocity) = track.expect("a confirmed track");
    // UWB 0.2 m off: the companion is its laser track, and the track is not also a pedestrian.
    let (people, companion) = c.people.and_companion(Some(Point::new(at.x + 0.2, at.y)));
    assert_eq!(companion, Some(Tracked { position: at, velocity }));
    assert_eq!(people.len(), 1);
    assert!(people[0].position.y < 0.0, "{people:?}");
    // No track within the gate: the UWB position, standing; both tracks are pedestrians.
    let uwb = Point::new(at.x, at.y + 1.5);
    let (people, companion) = c.people.and_companion(Some(uwb));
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
        .people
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
