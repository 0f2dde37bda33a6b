//! EWAP `obsmat.txt` (ETH and Hotel, Pellegrini et al. 2009).
//!
//! Columns `frame ped_id pos_x pos_z pos_y v_x v_z v_y`, metres in the ground plane (pos_z is always 0):
//! (x, y) = columns 3 and 5. The time base differs per sequence and is passed in: ETH annotates every 6
//! frames at 0.4 s (t = frame · 0.4/6), Hotel every 10 frames at 25 fps (t = frame / 25).

use super::{read_text, resample, DataError, Sample};
use crate::track::Track;
use rpl_core::Point;
use std::collections::BTreeMap;
use std::path::Path;

/// Seconds per frame of ETH's `obsmat.txt`.
pub const ETH_FRAME_SECONDS: f64 = 0.4 / 6.0;
/// Seconds per frame of Hotel's `obsmat.txt`.
pub const HOTEL_FRAME_SECONDS: f64 = 1.0 / 25.0;

/// Parses an `obsmat.txt` into tracks on the 0.1 s clock, ordered by id; also returns the number of
/// distinct ids in the file.
pub fn load(path: &Path, frame_seconds: f64, dt: f64) -> Result<(Vec<Track>, usize), DataError> {
    let text = read_text(path)?;
    let mut by_id: BTreeMap<u32, Vec<Sample>> = BTreeMap::new();
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        let cols: Vec<&str> = line.split_whitespace().collect();
        if cols.is_empty() {
            continue;
        }
        if cols.len() != 8 {
            return Err(DataError::parse(
                path,
                line_no,
                format!("expected 8 columns, found {}", cols.len()),
            ));
        }
        let num = |k: usize| -> Result<f64, DataError> {
            let v: f64 = cols[k].parse().map_err(|_| {
                DataError::parse(
                    path,
                    line_no,
                    format!("column {} is not a number: '{}'", k + 1, cols[k]),
                )
            })?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(DataError::parse(
                    path,
                    line_no,
                    format!("column {} is not finite", k + 1),
                ))
            }
        };
        let (frame, id, x, y) = (num(0)?, num(1)?, num(2)?, num(4)?);
        if id < 0.0 || id.fract() != 0.0 || id > u32::MAX as f64 {
            return Err(DataError::parse(
                path,
                line_no,
                format!("person id {id} is not a whole number"),
            ));
        }
        by_id.entry(id as u32).or_default().push(Sample {
            t: frame * frame_seconds,
            p: Point::new(x as f32, y as f32),
        });
    }
    let ids = by_id.len();
    let tracks = by_id
        .into_iter()
        .filter_map(|(id, mut samples)| {
            samples.sort_by(|a, b| a.t.total_cmp(&b.t));
            resample(id, &samples, dt)
        })
        .collect();
    Ok((tracks, ids))
}

/// Parses `groups.txt`: one group of person ids per line.
pub fn load_groups(path: &Path) -> Result<Vec<Vec<u32>>, DataError> {
    let text = read_text(path)?;
    let mut groups = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let ids: Result<Vec<u32>, _> = line.split_whitespace().map(str::parse::<u32>).collect();
        let ids = ids.map_err(|_| DataError::parse(path, i + 1, "expected whole person ids"))?;
        if ids.len() > 1 {
            groups.push(ids);
        }
    }
    Ok(groups)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(name: &str, text: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("rpl-ewap-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("obsmat.txt");
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn parses_and_converts_time() {
        let p = write(
            "ok",
            "   7.8000000e+02   1.0000000e+00   8.4568443e+00   0.0000000e+00   3.5880664e+00   1.67 0 0.17\n\
             786 1 9.1255301 0 3.6585832 1.66 0 0.32\n792 1 9.7871460 0 3.8494445 1.68 0 0.37\n\
             786 2 1 0 1 0 0 0\n792 2 1 0 1.4 0 0 0\n",
        );
        let (tracks, ids) = load(&p, ETH_FRAME_SECONDS, 0.1).unwrap();
        assert_eq!(ids, 2);
        assert_eq!(tracks.len(), 2);
        let t = &tracks[0];
        // Frame 780 is t = 52 s, step 520; frame 792 is 52.8 s.
        assert_eq!((t.id, t.start, t.end()), (1, 520, 528));
        assert!((t.at(520).unwrap().x - 8.456844).abs() < 1e-5 && (t.at(520).unwrap().y - 3.588066).abs() < 1e-5);
        assert!((t.at(524).unwrap().x - 9.12553).abs() < 1e-5);
    }

    #[test]
    fn malformed_lines_name_the_file_and_line() {
        let p = write("bad", "780 1 8.4 0 3.5 0 0 0\n786 1 x 0 3.5 0 0 0\n");
        let e = load(&p, ETH_FRAME_SECONDS, 0.1).unwrap_err().to_string();
        assert!(e.contains("obsmat.txt:2") && e.contains("column 3"), "{e}");
        let p = write("short", "780 1 8.4 0 3.5\n");
        let e = load(&p, ETH_FRAME_SECONDS, 0.1).unwrap_err().to_string();
        assert!(e.contains("obsmat.txt:1") && e.contains("8 columns"), "{e}");
        let p = write("nan", "780 1 NaN 0 3.5 0 0 0\n");
        assert!(load(&p, ETH_FRAME_SECONDS, 0.1)
            .unwrap_err()
            .to_string()
            .contains("not finite"));
        let missing = std::env::temp_dir().join("rpl-no-such-dir/obsmat.txt");
        assert!(load(&missing, ETH_FRAME_SECONDS, 0.1)
            .unwrap_err()
            .to_string()
            .contains("cannot read"));
    }
}
