//! `rpl-robot run` itself, in real time, against the emulated URG-04LX, Kobuki and DWM1001 on
//! pseudo-terminals (rpl_runtime::emulate::realtime) in a small world: an empty 8 m × 6 m room with the goal
//! 3 m ahead. The robot's binary drives to the goal through its own serial threads and clock, stops when the
//! world ends the episode (its ports close), and its recording replays bit for bit. A run that has already
//! stopped for its own reason (its goal) still ends when its ports close.
use rpl_core::laser::{beam_angle, N_BEAMS};
use rpl_core::{Point, Pose};
use rpl_runtime::emulate::lockstep::setup;
use rpl_runtime::emulate::realtime::serve;
use rpl_runtime::emulate::{Walker, World};
use std::io::BufRead;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

struct Room {
    walls: [(Point, Point); 4],
    steps: u32,
    goal: Point,
    /// Whether the world ends the episode at its goal (otherwise only the rig's stop ends the run).
    ends_at_goal: bool,
}

impl Room {
    /// The room with the goal 3 m ahead, ending the episode there.
    fn new() -> Self {
        Room::with_goal(Point::new(3.0, 0.0), true)
    }

    fn with_goal(goal: Point, ends_at_goal: bool) -> Self {
        let (a, b, c, d) = (
            Point::new(-2.0, -3.0),
            Point::new(6.0, -3.0),
            Point::new(6.0, 3.0),
            Point::new(-2.0, 3.0),
        );
        Room {
            walls: [(a, b), (b, c), (c, d), (d, a)],
            steps: 0,
            goal,
            ends_at_goal,
        }
    }
}

impl World for Room {
    fn start(&self) -> Pose {
        Pose::new(0.0, 0.0, 0.0)
    }

    fn advance(&mut self, robot: Pose) -> Option<String> {
        self.steps += 1;
        if self.ends_at_goal && robot.position().distance(self.goal()) < 0.9 {
            Some("reached the goal".into())
        } else if self.steps > 400 {
            Some("time out".into())
        } else {
            None
        }
    }

    fn wall_ranges(&self, laser: Pose, ranges: &mut [f32; N_BEAMS]) {
        for (i, r) in ranges.iter_mut().enumerate() {
            let a = laser.phi + beam_angle(i);
            let d = (a.cos(), a.sin());
            *r = f32::INFINITY;
            for (p, q) in self.walls {
                // origin + t d = p + s (q - p)
                let e = (q.x - p.x, q.y - p.y);
                let den = d.0 * e.1 - d.1 * e.0;
                if den.abs() < 1e-9 {
                    continue;
                }
                let w = (p.x - laser.x, p.y - laser.y);
                let t = (w.0 * e.1 - w.1 * e.0) / den;
                let s = (w.0 * d.1 - w.1 * d.0) / den;
                if t > 0.0 && (0.0..=1.0).contains(&s) && t < 5.6 {
                    *r = r.min(t);
                }
            }
        }
    }

    fn people(&self) -> Vec<Walker> {
        Vec::new()
    }

    fn companion(&self) -> Option<Walker> {
        None
    }

    fn goal(&self) -> Point {
        self.goal
    }
}

/// `rpl-robot run` on the rig's three terminals, driving to the goal tag from heading 0, its stderr piped;
/// `extra` options after those.
fn rpl_robot(paths: &[String; 3], robot_tag: &str, extra: &[&std::ffi::OsStr]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_rpl-robot"))
        .args(["run", "--laser", &paths[0], "--base", &paths[1], "--uwb", &paths[2]])
        .args(["--robot-tag", robot_tag, "--goal-tag", "3C03", "--initial-heading", "0"])
        .args(extra)
        .stderr(Stdio::piped())
        .spawn()
        .expect("rpl-robot runs")
}

/// Whether `child` exits within 10 s (killed if not): the rig has closed its terminals, and the runtime must
/// notice and end within a few periods.
fn ends_after_its_ports_close(child: &mut Child) -> bool {
    let deadline = Instant::now() + Duration::from_secs(10);
    while child.try_wait().expect("wait").is_none() {
        if Instant::now() > deadline {
            let _ = child.kill();
            return false;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    true
}

#[test]
fn rpl_robot_drives_the_emulated_devices_to_the_goal_in_real_time() {
    let dir = std::env::temp_dir().join(format!("rpl-emulated-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let recording = dir.join("run.mcap");
    let mut room = Room::new();
    let s = setup(&room, rpl_runtime::control::Filter::OrcaSearch);
    let (tx, rx) = mpsc::channel();
    let stop = AtomicBool::new(false);
    let served = std::thread::scope(|scope| {
        let server = scope.spawn(|| {
            serve(&mut room, 7, 0.05, 60.0, &stop, None, |paths| {
                tx.send(paths.clone()).unwrap()
            })
        });
        let paths = rx.recv().expect("the rig opens its terminals");
        let mut child = rpl_robot(&paths, &s.robot_tag, &["--record".as_ref(), recording.as_os_str()]);
        let served = server.join().expect("the rig thread").expect("the rig runs");
        assert!(
            ends_after_its_ports_close(&mut child),
            "rpl-robot did not stop after its ports closed"
        );
        (served, child.wait_with_output().expect("rpl-robot's output"))
    });
    let (served, out) = served;
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("lost the"), "{stderr}");
    assert_eq!(
        served.world_end.as_deref(),
        Some("reached the goal"),
        "{served:?}\n{stderr}"
    );
    assert!(served.world_started.is_some_and(|t| t < 5.0), "{served:?}");
    let bytes = std::fs::read(&recording).expect("the recording exists");
    let r = rpl_runtime::session::replay(&bytes).expect("a complete recording");
    assert!(r.ticks > 20, "{} periods", r.ticks);
    assert_eq!(r.first_mismatch, None);
}

/// A run already stopped for a safety reason of its own (here its goal, 0.3 m from the start, within the
/// runtime's goal radius) keeps its zero command until told otherwise, but its ports closing must still end it:
/// the controller keeps the first stop's reason, and the loop once waited for a lost port's stop to become the
/// controller's reason, which never came (the likely cause of a rare hang of the test above: the runtime
/// seeing its goal before the world does).
#[test]
fn a_run_stopped_at_its_goal_still_ends_when_its_ports_close() {
    let mut room = Room::with_goal(Point::new(0.3, 0.0), false);
    let s = setup(&room, rpl_runtime::control::Filter::OrcaSearch);
    let (tx, rx) = mpsc::channel();
    let stop = AtomicBool::new(false);
    std::thread::scope(|scope| {
        let server = scope.spawn(|| {
            serve(&mut room, 7, 0.05, 60.0, &stop, None, |paths| {
                tx.send(paths.clone()).unwrap()
            })
        });
        let paths = rx.recv().expect("the rig opens its terminals");
        let mut child = rpl_robot(&paths, &s.robot_tag, &[]);
        // Its stderr line by line, as it comes: the goal's stop first.
        let stderr = child.stderr.take().expect("piped");
        let (lines_tx, lines) = mpsc::channel();
        scope.spawn(move || {
            for line in std::io::BufReader::new(stderr).lines().map_while(Result::ok) {
                let _ = lines_tx.send(line);
            }
        });
        let mut said = Vec::new();
        let deadline = Instant::now() + Duration::from_secs(20);
        while !said.iter().any(|l: &String| l.contains("GoalReached")) {
            match lines.recv_timeout(Duration::from_millis(100)) {
                Ok(line) => said.push(line),
                Err(_) if Instant::now() > deadline => {
                    stop.store(true, Ordering::SeqCst);
                    let _ = child.kill();
                    panic!("rpl-robot did not stop at its goal: {said:?}");
                }
                Err(_) => {}
            }
        }
        // The rig closes its terminals.
        stop.store(true, Ordering::SeqCst);
        server.join().expect("the rig thread").expect("the rig runs");
        assert!(
            ends_after_its_ports_close(&mut child),
            "rpl-robot, stopped at its goal, did not end after its ports closed: {said:?}"
        );
        let status = child.wait().expect("rpl-robot's status");
        said.extend(lines.try_iter());
        assert!(status.success(), "{said:?}");
        assert!(said.iter().any(|l| l.contains("lost the")), "{said:?}");
    });
}
