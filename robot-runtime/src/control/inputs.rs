//! What the three devices last said: their decoders, the odometry and the UWB frame's alignment, the newest scan
//! with the pose it was seen from, the base's last feedback and every tag's last position; and the stale-input
//! stops.

use super::{Goal, Port, Setup, StopReason};
use crate::codec::Decoder;
use crate::hokuyo::{ReplyBody, ReplyParser, Request};
use crate::kobuki::FeedbackDecoder;
use crate::odometry::{uwb_point, FrameAligner, Odometry};
use crate::perception;
use crate::uwb::{ListenerDecoder, ShellLine};
use rpl_core::{Point, Polar, Pose};

pub(super) struct Inputs {
    hokuyo: ReplyParser,
    kobuki: FeedbackDecoder,
    uwb: ListenerDecoder,
    pub(super) odometry: Odometry,
    pub(super) aligner: FrameAligner,
    /// The newest scan's arrival time and points.
    pub(super) scan: Option<(f64, Vec<Polar>)>,
    /// The odometry pose when the newest scan arrived: its points are seen from there, not from where the robot
    /// is at the tick (on the emulated devices 50 ms on: at the policy's π/3 rad/s and 0.7 m/s, 0.05 rad and 3.5
    /// cm away, 0.2 m at 4 m's range). The URG sweeps for 100 ms before it sends, so a beam is still up to that
    /// much older than its arrival; the scan is taken as one instant.
    pub(super) scan_pose: Pose,
    /// The newest scan's raw values (mm; below 20: error codes) and its first step, for recordings.
    pub(super) raw_scan: Option<(u16, Vec<u32>)>,
    last_feedback: Option<f64>,
    /// Each UWB tag's last report: its time and position (UWB frame).
    tags: std::collections::HashMap<String, (f64, Point)>,
}

impl Inputs {
    pub(super) fn new(aligner: FrameAligner) -> Self {
        Inputs {
            hokuyo: ReplyParser::new(),
            kobuki: FeedbackDecoder::new(),
            uwb: ListenerDecoder::new(),
            odometry: Odometry::default(),
            aligner,
            scan: None,
            scan_pose: Pose::default(),
            raw_scan: None,
            last_feedback: None,
            tags: Default::default(),
        }
    }

    /// Bytes received on `port` at time `t` (s); the first safety event in the base's feedback (a bumper, a cliff,
    /// a wheel drop), if any.
    pub(super) fn receive(&mut self, port: Port, t: f64, bytes: &[u8], robot_tag: &str) -> Option<StopReason> {
        let mut event = None;
        match port {
            Port::Laser => {
                self.hokuyo.push(bytes);
                // Damaged replies are skipped: the stale-laser stop covers a laser that only sends damage.
                while let Some(reply) = self.hokuyo.next() {
                    let Ok(r) = reply else { continue };
                    if let (Some(Request::Measure { start, .. }), ReplyBody::Scan { values, .. }) = (r.request, &r.body)
                    {
                        self.scan = Some((t, perception::scan_points(values, start, crate::hokuyo::MAX_RANGE_MM)));
                        self.scan_pose = self.odometry.pose();
                        self.raw_scan = Some((start, values.to_vec()));
                    }
                }
            }
            Port::Base => {
                self.kobuki.push(bytes);
                // Damaged frames are skipped: the stale-base stop covers a base that only sends damage.
                while let Some(feedback) = self.kobuki.next() {
                    let Ok(fb) = feedback else { continue };
                    if let Some(b) = fb.basic() {
                        self.odometry
                            .update(b.left_encoder, b.right_encoder, fb.inertial().map(|(a, _)| a));
                        self.last_feedback = Some(t);
                        event = event.or(if b.bumper != 0 {
                            Some(StopReason::Bumper(b.bumper))
                        } else if b.cliff != 0 {
                            Some(StopReason::Cliff(b.cliff))
                        } else if b.wheel_drop != 0 {
                            Some(StopReason::WheelDrop(b.wheel_drop))
                        } else {
                            None
                        });
                    }
                }
            }
            Port::Uwb => {
                self.uwb.push(bytes);
                // Damaged lines are skipped: the stale-UWB stop covers a tag that only sends damage.
                while let Some(line) = self.uwb.next() {
                    if let Ok(ShellLine::Tag { id, position, .. }) = line {
                        let p = uwb_point(&position);
                        if id.as_str() == robot_tag {
                            let o = self.odometry.pose().position();
                            self.aligner.observe(o, p);
                        }
                        self.tags.insert(id.as_str().to_owned(), (t, p));
                    }
                }
            }
        }
        event
    }

    /// The first input gone stale at `t`: no scan, feedback or robot tag within its timeout.
    pub(super) fn stale(&self, t: f64, setup: &Setup) -> Option<StopReason> {
        let old = |last: Option<f64>, limit: f64| last.is_none_or(|l| t - l > limit);
        let to = setup.timeouts;
        if old(self.scan.as_ref().map(|s| s.0), to.laser) {
            Some(StopReason::StaleLaser)
        } else if old(self.last_feedback, to.base) {
            Some(StopReason::StaleBase)
        } else if old(self.tags.get(&setup.robot_tag).map(|x| x.0), to.uwb) {
            Some(StopReason::StaleUwb)
        } else {
            None
        }
    }

    /// Where the tag `id` last was (UWB frame).
    pub(super) fn tag(&self, id: &str) -> Option<Point> {
        self.tags.get(id).map(|x| x.1)
    }

    /// Where the goal is (UWB frame): fixed, or where its tag last was.
    pub(super) fn goal(&self, goal: &Goal) -> Option<Point> {
        match goal {
            Goal::Fixed(p) => Some(*p),
            Goal::Tag(id) => self.tag(id),
        }
    }

    /// Whether every input has been seen once (before that, a stale input is waiting, not a stop).
    pub(super) fn all_seen(&self, robot_tag: &str) -> bool {
        self.scan.is_some() && self.last_feedback.is_some() && self.tags.contains_key(robot_tag)
    }
}
