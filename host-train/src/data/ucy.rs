//! UCY `.vsp` spline files (Zara01-03, students001/003, uni_examples, arxiepiskopi; Lerner et al. 2007).
//!
//! Format (`ucy/crowd_file_format.txt`): `<N> - the number of splines`, then per spline
//! `<K> - Num of control points` and K lines `x y frame gaze`; a standalone `-` starts a comment.
//! `frame` is a video frame at 25 fps. Positions are pixels of the 720x576 frame with (0, 0) at the centre and
//! y up, converted to metres with the scale of Social-GAN, Trajectron++ and TrajNet++ (and of the obstacle
//! primitives): x_m = 0.02104651 (x + 360), y_m = 0.02386598 (y + 288). `students003.vsp` continues with
//! `7 - number of line obstacles` (`x1 y1 x2 y2 type`, the same pixels) and cylinders; the cylinders mark
//! where groups stood for a while and are not static obstacles, so they are not read.
//!
//! `arxiepiskopi1.vsp` is written in metres already (its people move about 1.2 units per second at 25 fps
//! and its coordinates span about 25 units, far from the ±360 of pixels), so it loads with [`Units::Metres`].

use super::{read_text, resample, DataError, Sample};
use crate::track::Track;
use rpl_core::Point;
use std::path::Path;

pub const FPS: f64 = 25.0;

/// The coordinate units of a `.vsp` file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Units {
    /// Centred pixels of the 720x576 video, y up (Zara, students, uni_examples).
    Pixels,
    /// Metres (arxiepiskopi).
    Metres,
}

impl Units {
    pub fn to_metres(self, x: f64, y: f64) -> Point {
        match self {
            Units::Pixels => Point::new((0.02104651 * (x + 360.0)) as f32, (0.02386598 * (y + 288.0)) as f32),
            Units::Metres => Point::new(x as f32, y as f32),
        }
    }
}

/// A parsed file: the splines' control points (time in s, position in m) and any line obstacles (m).
#[derive(Clone, Debug, Default)]
pub struct VspFile {
    pub splines: Vec<Vec<Sample>>,
    pub lines: Vec<(Point, Point)>,
}

impl VspFile {
    /// The splines with at least `min_control_points` control points as tracks on the 0.1 s clock; the id of
    /// a track is its spline's 1-based position in the file.
    pub fn tracks(&self, min_control_points: usize, dt: f64) -> Vec<Track> {
        self.splines
            .iter()
            .enumerate()
            .filter(|(_, s)| s.len() >= min_control_points)
            .filter_map(|(i, s)| resample(i as u32 + 1, s, dt))
            .collect()
    }
}

/// The numbers of a line up to its comment (a standalone `-`).
fn numbers(path: &Path, line_no: usize, line: &str) -> Result<Vec<f64>, DataError> {
    line.split_whitespace()
        .take_while(|t| *t != "-")
        .map(|t| match t.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(DataError::parse(path, line_no, format!("'{t}' is not a number"))),
        })
        .collect()
}

fn count(path: &Path, line_no: usize, line: &str, what: &str) -> Result<usize, DataError> {
    let v = numbers(path, line_no, line)?;
    match v.first() {
        Some(&n) if n >= 0.0 && n.fract() == 0.0 && n < 1e7 => Ok(n as usize),
        _ => Err(DataError::parse(
            path,
            line_no,
            format!("expected the number of {what}"),
        )),
    }
}

pub fn load(path: &Path, units: Units) -> Result<VspFile, DataError> {
    let text = read_text(path)?;
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l))
        .filter(|(_, l)| !l.trim().is_empty());
    let mut next = |what: &str| {
        lines.next().ok_or_else(|| DataError::Invalid {
            path: path.into(),
            message: format!("file ends before {what}"),
        })
    };
    let (n0, l0) = next("the number of splines")?;
    let n = count(path, n0, l0, "splines")?;
    let mut file = VspFile::default();
    for s in 0..n {
        let (kn, kl) = next(&format!("spline {}", s + 1))?;
        let k = count(path, kn, kl, "control points")?;
        let mut spline = Vec::with_capacity(k);
        for _ in 0..k {
            let (ln, l) = next(&format!("the control points of spline {}", s + 1))?;
            let v = numbers(path, ln, l)?;
            if v.len() < 3 {
                return Err(DataError::parse(path, ln, "expected 'x y frame [gaze]'"));
            }
            spline.push(Sample {
                t: v[2] / FPS,
                p: units.to_metres(v[0], v[1]),
            });
        }
        file.splines.push(spline);
    }
    if let Some((ln, l)) = lines.next() {
        if l.contains("line obstacles") {
            let m = count(path, ln, l, "line obstacles")?;
            for _ in 0..m {
                let (on, ol) = lines
                    .next()
                    .ok_or_else(|| DataError::parse(path, ln, "file ends inside the line obstacles"))?;
                let v = numbers(path, on, ol)?;
                if v.len() < 4 {
                    return Err(DataError::parse(path, on, "expected 'x1 y1 x2 y2 type'"));
                }
                file.lines
                    .push((units.to_metres(v[0], v[1]), units.to_metres(v[2], v[3])));
            }
        }
    }
    Ok(file)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(name: &str, text: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("rpl-ucy-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("test.vsp");
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn splines_and_line_obstacles() {
        let p = write(
            "ok",
            "2 - the number of splines\n3 - Num of control points\n0 0 0 90 - (2D point, m_id)\n\
             -10.5 20 25 90 - (2D point, m_id)\n-20 30 50 90 - (2D point, m_id)\n\
             2 - Num of control points\n1 1 10 0\n2 2 20 0\n\
             1 - number of line obstacles\n-360 -288 360 -288 1 - left(x,y) right(x,y), type\n\
             1 - number of cylinder obstacles\n0 0 (center)\n",
        );
        let f = load(&p, Units::Pixels).unwrap();
        assert_eq!(f.splines.len(), 2);
        assert_eq!(f.splines[0][1].t, 1.0);
        let c = f.splines[0][0].p;
        assert!((c.x - 0.02104651 * 360.0).abs() < 1e-5 && (c.y - 0.02386598 * 288.0).abs() < 1e-5);
        assert_eq!(f.lines.len(), 1);
        assert_eq!(f.lines[0].0, Point::new(0.0, 0.0));
        // Only the first spline has three control points.
        let tracks = f.tracks(3, 0.1);
        assert_eq!(tracks.len(), 1);
        assert_eq!((tracks[0].id, tracks[0].start, tracks[0].end()), (1, 0, 20));
        assert_eq!(f.tracks(2, 0.1).len(), 2);
    }

    #[test]
    fn malformed_files_name_the_line() {
        let p = write(
            "bad",
            "1 - the number of splines\n2 - Num of control points\n0 0 0 90\n1 x 25 90\n",
        );
        let e = load(&p, Units::Pixels).unwrap_err().to_string();
        assert!(e.contains("test.vsp:4") && e.contains("'x'"), "{e}");
        let p = write(
            "short",
            "2 - the number of splines\n1 - Num of control points\n0 0 0 90\n",
        );
        let e = load(&p, Units::Pixels).unwrap_err().to_string();
        assert!(e.contains("file ends before spline 2"), "{e}");
        let p = write("count", "two - the number of splines\n");
        assert!(load(&p, Units::Pixels).unwrap_err().to_string().contains("test.vsp:1"));
    }
}
