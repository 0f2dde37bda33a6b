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

/// The data directory for tests that need the crowd data (each `#[ignore]`d by default, so that `cargo test` counts it as ignored in every summary instead of passing it unseen): `RPL_DATA_DIR`, a
/// relative value taken from the workspace's root ([`resolve_for_tests`]). Run without it (`--include-ignored`
/// and no data), such a test fails saying so.
pub fn data_dir_for_tests() -> std::path::PathBuf {
    let Some(d) = std::env::var_os(DATA_DIR_VAR) else {
        panic!("this test needs the crowd data: set {DATA_DIR_VAR} to its directory (e.g. ../shared/datasets)")
    };
    let d = resolve_for_tests(std::path::Path::new(&d));
    assert!(d.is_dir(), "{DATA_DIR_VAR}={} is not a directory", d.display());
    d
}

/// `RPL_DATA_DIR` as the shell that ran `cargo test` from the workspace's root meant it: cargo runs each test
/// binary in its own package's folder, so a relative value is joined to the workspace's root (the folder above
/// this package's), an absolute one kept.
pub fn resolve_for_tests(value: &Path) -> std::path::PathBuf {
    if value.is_absolute() {
        return value.to_path_buf();
    }
    let package = Path::new(env!("CARGO_MANIFEST_DIR"));
    package.parent().unwrap_or(package).join(value)
}

pub(crate) fn read_text(path: &Path) -> Result<String, DataError> {
    std::fs::read_to_string(path).map_err(|source| DataError::Io {
        path: path.into(),
        source,
    })
}

/// The simulator's period as the f64 the user meant: the shortest decimal that reads back as the f32 `dt`
/// (0.1f32 is 0.100000001490116; widened with `as f64` its error grows over a long recording's 7,700 steps
/// to 1.1e-5 s, and an annotation at exactly k·0.1 s then falls just outside the grid and loses its sample).
pub fn clock_step(dt: f32) -> f64 {
    dt.to_string().parse().unwrap_or(dt as f64)
}

/// Annotation times within this many steps of a grid point are on it (1e-6 steps: 0.1 µs at 0.1 s, far below
/// any file's time resolution and far above f64 rounding over hours of recording).
const ON_GRID: f64 = 1e-6;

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
    let first = (clean[0].t / dt - ON_GRID).ceil() as i64;
    let last = (clean[clean.len() - 1].t / dt + ON_GRID).floor() as i64;
    if last <= first {
        return None;
    }
    let mut points = Vec::with_capacity((last - first + 1) as usize);
    let mut seg = 0usize;
    for k in first..=last {
        // Clamped so that a first or last annotation a hair off the grid still gives that very sample.
        let t = (k as f64 * dt).clamp(clean[0].t, clean[clean.len() - 1].t);
        while seg + 2 < clean.len() && clean[seg + 1].t < t {
            seg += 1;
        }
        let (a, b) = (clean[seg], clean[seg + 1]);
        let f = ((t - a.t) / (b.t - a.t)).clamp(0.0, 1.0) as f32;
        // At an annotation the sample is that annotation's position, bit for bit.
        points.push(if f >= 1.0 {
            b.p
        } else {
            Point::new(a.p.x + f * (b.p.x - a.p.x), a.p.y + f * (b.p.y - a.p.y))
        });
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
    fn a_relative_data_directory_is_taken_from_the_workspace_root() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
        assert_eq!(
            resolve_for_tests(Path::new("../shared/datasets")),
            root.join("../shared/datasets")
        );
        assert!(root.join("Cargo.toml").is_file() && root.join("host-train").is_dir());
        assert_eq!(resolve_for_tests(Path::new("/data/crowds")), Path::new("/data/crowds"));
    }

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

    #[test]
    fn the_clock_step_is_the_decimal_of_the_f32() {
        assert_eq!(clock_step(0.1), 0.1f64);
        assert_eq!(clock_step(0.25), 0.25f64);
        // ETH-like times, frame · 0.4/6 s, over a long recording: first and last annotations are kept.
        let frame = 0.4 / 6.0;
        for (f0, f1) in [(780.0, 12_000.0), (6.0, 11_574.0), (0.0, 99_990.0)] {
            let s = [
                Sample {
                    t: f0 * frame,
                    p: Point::new(1.0, 2.0),
                },
                Sample {
                    t: f1 * frame,
                    p: Point::new(3.0, 4.0),
                },
            ];
            let t = resample(1, &s, clock_step(0.1f32)).unwrap();
            assert_eq!(t.start, (f0 * 4.0 / 6.0).round() as i64, "{f0}");
            assert_eq!(t.end(), (f1 * 4.0 / 6.0).round() as i64, "{f1}");
            assert_eq!(t.points[0], Point::new(1.0, 2.0));
            assert_eq!(*t.points.last().unwrap(), Point::new(3.0, 4.0));
        }
    }
}
