//! The maps of the recorded scenes, rasterised into [`OccupancyGrid`]s.
//!
//! - ETH and Hotel: `map.png` (any value > 0 is an obstacle; ETH has 25 anti-aliased pixels) with the
//!   homography `H.txt`: [X, Y, W] = H [row, col, 1], world = (X/W, Y/W), row 0 at the image top. Each grid
//!   cell is sampled at 2 × 2 points (0.025 m apart, finer than the map's 0.034 m finest pixel) mapped into
//!   the image with H⁻¹; the cell is occupied when any sample lands on an obstacle pixel.
//! - Zara: the line and circle primitives of `crowds_zara.txt` (metres, the Social-GAN frame). Lines after
//!   a lone `-` are the recorded area's bounds, not obstacles inside it, and are not read. The thickness
//!   column is 1 for every line, which is a drawing width and not metres (a 1 m thick fence would cover the
//!   building front the people walk along): lines are rasterised one cell wide.
//! - students003: the line obstacles at the end of its `.vsp` (one of the seven has zero length and marks
//!   nothing), one cell wide.

use super::{read_text, DataError};
use crate::world::grid::OccupancyGrid;
use rpl_core::Point;
use std::path::Path;

/// A 3 × 3 homography, row-major.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Homography(pub [[f64; 3]; 3]);

impl Homography {
    pub fn load(path: &Path) -> Result<Self, DataError> {
        let text = read_text(path)?;
        let mut rows = Vec::new();
        for (i, line) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
            let v: Result<Vec<f64>, _> = line.split_whitespace().map(str::parse::<f64>).collect();
            match v {
                Ok(v) if v.len() == 3 && v.iter().all(|x| x.is_finite()) => rows.push([v[0], v[1], v[2]]),
                _ => return Err(DataError::parse(path, i + 1, "expected three numbers")),
            }
        }
        if rows.len() != 3 {
            return Err(DataError::Invalid {
                path: path.into(),
                message: format!("expected 3 rows, found {}", rows.len()),
            });
        }
        let h = Homography([rows[0], rows[1], rows[2]]);
        h.inverse().ok_or_else(|| DataError::Invalid {
            path: path.into(),
            message: "the homography is singular".into(),
        })?;
        Ok(h)
    }

    /// H applied to (a, b, 1), dehomogenised.
    pub fn apply(&self, a: f64, b: f64) -> (f64, f64) {
        let m = &self.0;
        let x = m[0][0] * a + m[0][1] * b + m[0][2];
        let y = m[1][0] * a + m[1][1] * b + m[1][2];
        let w = m[2][0] * a + m[2][1] * b + m[2][2];
        (x / w, y / w)
    }

    pub fn inverse(&self) -> Option<Homography> {
        let m = &self.0;
        let cof = |r0: usize, r1: usize, c0: usize, c1: usize| m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0];
        let det = m[0][0] * cof(1, 2, 1, 2) - m[0][1] * cof(1, 2, 0, 2) + m[0][2] * cof(1, 2, 0, 1);
        if det.abs() < 1e-15 {
            return None;
        }
        let adj = [
            [cof(1, 2, 1, 2), -cof(0, 2, 1, 2), cof(0, 1, 1, 2)],
            [-cof(1, 2, 0, 2), cof(0, 2, 0, 2), -cof(0, 1, 0, 2)],
            [cof(1, 2, 0, 1), -cof(0, 2, 0, 1), cof(0, 1, 0, 1)],
        ];
        Some(Homography(adj.map(|r| r.map(|v| v / det))))
    }
}

/// A binary image: `true` where the map shows an obstacle.
#[derive(Debug)]
pub struct BinaryImage {
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<bool>,
}

impl BinaryImage {
    pub fn get(&self, row: usize, col: usize) -> bool {
        self.pixels[row * self.width + col]
    }
}

/// Reads a PNG map; any non-zero value of the first channel is an obstacle.
pub fn load_png(path: &Path) -> Result<BinaryImage, DataError> {
    let bad = |message: String| DataError::Invalid {
        path: path.into(),
        message,
    };
    let file = std::fs::File::open(path).map_err(|source| DataError::Io {
        path: path.into(),
        source,
    })?;
    let mut decoder = png::Decoder::new(std::io::BufReader::new(file));
    decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = decoder
        .read_info()
        .map_err(|e| bad(format!("not a readable PNG: {e}")))?;
    let size = reader.output_buffer_size().ok_or_else(|| bad("PNG too large".into()))?;
    let mut buf = vec![0u8; size];
    let info = reader
        .next_frame(&mut buf)
        .map_err(|e| bad(format!("PNG data is damaged: {e}")))?;
    let channels = info.color_type.samples();
    let (width, height) = (info.width as usize, info.height as usize);
    let mut pixels = Vec::with_capacity(width * height);
    for row in 0..height {
        let line = &buf[row * info.line_size..row * info.line_size + width * channels];
        pixels.extend(line.chunks_exact(channels).map(|px| px[0] > 0));
    }
    Ok(BinaryImage { width, height, pixels })
}

/// Rasterises an image map through its pixel-to-world homography into a world grid covering the image.
pub fn grid_from_image(image: &BinaryImage, h: &Homography, resolution: f32) -> OccupancyGrid {
    let corners = [
        (0.0, 0.0),
        (image.height as f64, 0.0),
        (0.0, image.width as f64),
        (image.height as f64, image.width as f64),
    ];
    let (mut lo, mut hi) = ((f64::INFINITY, f64::INFINITY), (f64::NEG_INFINITY, f64::NEG_INFINITY));
    for (r, c) in corners {
        let (x, y) = h.apply(r, c);
        lo = (lo.0.min(x), lo.1.min(y));
        hi = (hi.0.max(x), hi.1.max(y));
    }
    let mut grid = OccupancyGrid::new(
        Point::new(lo.0 as f32, lo.1 as f32),
        Point::new(hi.0 as f32, hi.1 as f32),
        resolution,
    );
    let inv = h.inverse().expect("checked when loaded");
    let occupied_at = |x: f64, y: f64| {
        let (r, c) = inv.apply(x, y);
        r >= 0.0
            && c >= 0.0
            && (r as usize) < image.height
            && (c as usize) < image.width
            && image.get(r as usize, c as usize)
    };
    let res = resolution as f64;
    for j in 0..grid.height {
        for i in 0..grid.width {
            let (x0, y0) = (
                grid.origin.x as f64 + i as f64 * res,
                grid.origin.y as f64 + j as f64 * res,
            );
            let hit = [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)]
                .iter()
                .any(|&(fx, fy)| occupied_at(x0 + fx * res, y0 + fy * res));
            if hit {
                grid.set(i, j, true);
            }
        }
    }
    grid
}

/// Obstacle primitives in metres.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Primitives {
    pub lines: Vec<(Point, Point)>,
    pub circles: Vec<(Point, f32)>,
}

impl Primitives {
    /// Reads an `environment/*.txt` file (see the module docs); stops at the lone `-` before the bounds.
    pub fn load(path: &Path) -> Result<Self, DataError> {
        let text = read_text(path)?;
        let mut out = Primitives::default();
        for (i, line) in text.lines().enumerate() {
            let mut tok = line.split_whitespace();
            let Some(kind) = tok.next() else { continue };
            if kind.starts_with('-') {
                break;
            }
            let v: Result<Vec<f32>, _> = tok.map(str::parse::<f32>).collect();
            let v = v.map_err(|_| DataError::parse(path, i + 1, "expected numbers after the primitive's letter"))?;
            match (kind, v.len()) {
                ("l", 5) => out.lines.push((Point::new(v[0], v[1]), Point::new(v[2], v[3]))),
                ("c", 3) => out.circles.push((Point::new(v[0], v[1]), v[2])),
                _ => {
                    return Err(DataError::parse(
                        path,
                        i + 1,
                        format!(
                            "expected 'l x1 y1 x2 y2 w' or 'c x y r', found '{kind}' with {} numbers",
                            v.len()
                        ),
                    ))
                }
            }
        }
        Ok(out)
    }

    /// Rasterises the primitives (lines one cell wide) into `grid`.
    pub fn draw(&self, grid: &mut OccupancyGrid) {
        for &(a, b) in &self.lines {
            if a.distance(b) > 0.0 {
                grid.fill_segment(a, b, 0.0);
            }
        }
        for &(c, r) in &self.circles {
            grid.fill_circle(c, r);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn homography_inverse_round_trips() {
        let h = Homography([
            [2.8128700e-02, 2.0091900e-03, -4.6693600e+00],
            [8.0625700e-04, 2.5195500e-02, -5.0608800e+00],
            [3.4555400e-04, 9.2512200e-05, 4.6255300e-01],
        ]);
        let inv = h.inverse().unwrap();
        let (x, y) = h.apply(327.0, 276.0);
        let (r, c) = inv.apply(x, y);
        assert!((r - 327.0).abs() < 1e-6 && (c - 276.0).abs() < 1e-6);
        assert!(Homography([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 0.0, 1.0]])
            .inverse()
            .is_none());
    }

    #[test]
    fn primitives_stop_at_the_bounds() {
        let dir = std::env::temp_dir().join(format!("rpl-prim-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("env.txt");
        std::fs::write(&p, "l\t1\t2\t3\t4\t1\nc\t5 6 0.5\n-\nl 0 0 9 9 1\n").unwrap();
        let prim = Primitives::load(&p).unwrap();
        assert_eq!(prim.lines, vec![(Point::new(1.0, 2.0), Point::new(3.0, 4.0))]);
        assert_eq!(prim.circles, vec![(Point::new(5.0, 6.0), 0.5)]);
        std::fs::write(&p, "l 1 2 3\n").unwrap();
        assert!(Primitives::load(&p).unwrap_err().to_string().contains("env.txt:1"));
        std::fs::write(&p, "not a png").unwrap();
        assert!(load_png(&p).unwrap_err().to_string().contains("not a readable PNG"));
    }
}
