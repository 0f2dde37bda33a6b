//! Loaders for the original crowd data formats and their maps, with each file's time base and metric
//! conversion (facts in `../shared/datasets/README.md`).
//!
//! All trajectories are resampled to the simulator's 0.1 s clock by **linear interpolation** between the
//! annotated positions: scene step k is the time 0.1·k s on the file's own clock, and a person has a
//! position at every step between their first and last annotation (inclusive, rounded inwards). Linear
//! interpolation keeps every annotated position on the path and adds no overshoot between the UCY splines'
//! irregular key frames (up to a few seconds apart) or across the EWAP files' 0.4 s annotations.

pub mod ewap;
pub mod maps;
pub mod ucy;

use crate::track::Track;
use rpl_core::Point;
use std::path::{Path, PathBuf};

/// A file that could not be read or does not parse, with where.
#[derive(Debug, thiserror::Error)]
pub enum DataError {
    #[error("cannot read {path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}:{line}: {message}")]
    Parse {
        path: PathBuf,
        line: usize,
        message: String,
    },
    #[error("{path}: {message}")]
    Invalid { path: PathBuf, message: String },
}

impl DataError {
    pub fn parse(path: &Path, line: usize, message: impl Into<String>) -> Self {
        DataError::Parse {
            path: path.into(),
            line,
            message: message.into(),
        }
    }
}

/// The environment variable that gives the crowd data directory (the CLIs' `--data` default, and the tests').
pub const DATA_DIR_VAR: &str = "RPL_DATA_DIR";

/// The data directory for tests that need the crowd data: `RPL_DATA_DIR`, or None (the test is skipped, with
/// a message) when it is unset, except under CI (`CI` set), where a missing directory fails the test.
pub fn data_dir_for_tests() -> Option<std::path::PathBuf> {
    match std::env::var_os(DATA_DIR_VAR) {
        Some(d) => {
            let d = std::path::PathBuf::from(d);
            assert!(d.is_dir(), "{DATA_DIR_VAR}={} is not a directory", d.display());
            Some(d)
        }
        None if std::env::var_os("CI").is_some() => {
            panic!("CI is set but {DATA_DIR_VAR} is not: the data tests cannot run")
        }
        None => {
            eprintln!("skipped: set {DATA_DIR_VAR} to the crowd data directory to run this test");
            None
        }
    }
}

pub(crate) fn read_text(path: &Path) -> Result<String, DataError> {
    std::fs::read_to_string(path).map_err(|source| DataError::Io {
        path: path.into(),
        source,
    })
}

/// One annotated position at time `t` (s) on the file's clock.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    pub t: f64,
    pub p: Point,
}

/// Resamples time-ordered annotations to the 0.1 s clock by linear interpolation (see the module docs).
/// Annotations whose time does not increase are dropped (the first of equal times is kept). Returns `None`
/// when fewer than two steps remain.
pub fn resample(id: u32, samples: &[Sample], dt: f64) -> Option<Track> {
    let mut clean: Vec<Sample> = Vec::with_capacity(samples.len());
    for s in samples {
        if clean.last().is_none_or(|last| s.t > last.t) {
            clean.push(*s);
        }
    }
    if clean.len() < 2 {
        return None;
    }
    // Steps are computed in f64 so long recordings (ETH runs for minutes) keep their 0.1 s grid exact.
    let first = (clean[0].t / dt - 1e-9).ceil() as i64;
    let last = (clean[clean.len() - 1].t / dt + 1e-9).floor() as i64;
    if last <= first {
        return None;
    }
    let mut points = Vec::with_capacity((last - first + 1) as usize);
    let mut seg = 0usize;
    for k in first..=last {
        let t = k as f64 * dt;
        while seg + 2 < clean.len() && clean[seg + 1].t < t {
            seg += 1;
        }
        let (a, b) = (clean[seg], clean[seg + 1]);
        let f = ((t - a.t) / (b.t - a.t)).clamp(0.0, 1.0) as f32;
        points.push(Point::new(a.p.x + f * (b.p.x - a.p.x), a.p.y + f * (b.p.y - a.p.y)));
    }
    Some(Track {
        id,
        start: first,
        points,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resampling_is_linear_between_annotations() {
        let s = [
            Sample {
                t: 0.4,
                p: Point::new(0.0, 0.0),
            },
            Sample {
                t: 0.8,
                p: Point::new(0.4, 0.0),
            },
            Sample {
                t: 0.8,
                p: Point::new(9.0, 9.0),
            }, // repeated time: dropped
            Sample {
                t: 1.6,
                p: Point::new(0.4, 1.6),
            },
        ];
        let t = resample(3, &s, 0.1).unwrap();
        assert_eq!(t.start, 4);
        assert_eq!(t.end(), 16);
        assert!((t.at(6).unwrap().x - 0.2).abs() < 1e-6);
        assert!((t.at(8).unwrap().x - 0.4).abs() < 1e-6);
        assert!((t.at(12).unwrap().y - 0.8).abs() < 1e-6);
        assert!(resample(1, &s[..1], 0.1).is_none());
    }
}
