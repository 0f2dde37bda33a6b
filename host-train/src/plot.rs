//! Episodes drawn like the paper's Fig. 4, as SVG: the map's obstacles (grey), the robot's trajectory
//! (black), its companion (orange), the pedestrians during the episode (blue), the goal (red) with its
//! 0.8 m radius, and where each ended; a legend and a 1 m scale bar below.
//!
//! Written directly as SVG rather than through a plotting crate: the picture has no axes to lay out, and
//! SVG text is rendered by the viewer, so no font files are needed on the machine that draws it.

use crate::rollout::EpisodeLog;
use crate::scene::Scene;
use rpl_core::Point;
use std::fmt::Write;

/// Pixels per metre.
const SCALE: f32 = 60.0;

/// A map no larger than this (m, each side) is drawn whole (the corridor); a larger one around the episode.
const WHOLE_MAP: f32 = 20.0;

/// The strip below the map for the legend and the scale bar (px).
const LEGEND: f32 = 30.0;

struct Frame {
    lo: Point,
    hi: Point,
}

impl Frame {
    fn x(&self, p: Point) -> f32 {
        (p.x - self.lo.x) * SCALE
    }
    // SVG's y points down; the world's up.
    fn y(&self, p: Point) -> f32 {
        (self.hi.y - p.y) * SCALE
    }
    fn path(&self, pts: &[Point]) -> String {
        let mut s = String::new();
        for p in pts {
            let _ = write!(s, "{:.1},{:.1} ", self.x(*p), self.y(*p));
        }
        s
    }
}

/// The title of episode `k` of `seed` in a drawing: the same for `rpl-train sim --plot` and `compare`'s drawings,
/// so that a trial drawn by both is the same picture.
pub fn episode_title(scene: &str, planner: &str, seed: u64, k: u64, log: &EpisodeLog, dt: f32) -> String {
    format!(
        "{scene} / {planner} / seed {seed} episode {k}: {} in {:.1} s",
        log.outcome.code(),
        log.steps as f32 * dt
    )
}

/// An SVG picture of one episode.
pub fn episode_svg(scene: &Scene, log: &EpisodeLog, title: &str) -> String {
    // Frame: the trajectories plus 2 m, within the map's extent.
    let mut lo = Point::new(f32::INFINITY, f32::INFINITY);
    let mut hi = Point::new(f32::NEG_INFINITY, f32::NEG_INFINITY);
    let mut grow = |p: Point| {
        lo = Point::new(lo.x.min(p.x), lo.y.min(p.y));
        hi = Point::new(hi.x.max(p.x), hi.y.max(p.y));
    };
    log.poses.iter().for_each(|p| grow(p.position()));
    log.companion.iter().for_each(|&p| grow(p));
    grow(log.spec.goal);
    let margin = 2.0;
    let g_lo = scene.grid.origin;
    let g_hi = scene.grid.max_corner();
    let whole = g_hi.x - g_lo.x <= WHOLE_MAP && g_hi.y - g_lo.y <= WHOLE_MAP;
    let f = if whole {
        Frame {
            lo: Point::new(g_lo.x.min(lo.x), g_lo.y.min(lo.y)),
            hi: Point::new(g_hi.x.max(hi.x), g_hi.y.max(hi.y)),
        }
    } else {
        Frame {
            lo: Point::new(
                (lo.x - margin).max(g_lo.x.min(lo.x)),
                (lo.y - margin).max(g_lo.y.min(lo.y)),
            ),
            hi: Point::new(
                (hi.x + margin).min(g_hi.x.max(hi.x)),
                (hi.y + margin).min(g_hi.y.max(hi.y)),
            ),
        }
    };
    let map_h = (f.hi.y - f.lo.y) * SCALE;
    // At least wide enough for the legend.
    let (w, h) = (((f.hi.x - f.lo.x) * SCALE).max(560.0), map_h + 30.0 + LEGEND);
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{h:.0}" viewBox="0 -30 {w:.0} {h:.0}">"#
    );
    let _ = writeln!(
        s,
        r#"<rect x="0" y="-30" width="{w:.0}" height="{h:.0}" fill="white"/>"#
    );
    let _ = writeln!(
        s,
        r#"<text x="6" y="-10" font-family="sans-serif" font-size="14">{}</text>"#,
        escape(title)
    );
    // Obstacles: occupied cells in the frame, one rectangle per run of a row.
    let grid = &scene.grid;
    let _ = writeln!(s, r##"<g fill="#888">"##);
    for j in 0..grid.height {
        let mut i = 0;
        while i < grid.width {
            if !grid.get(i, j) {
                i += 1;
                continue;
            }
            let start = i;
            while i < grid.width && grid.get(i, j) {
                i += 1;
            }
            let a = Point::new(
                grid.origin.x + start as f32 * grid.resolution,
                grid.origin.y + (j + 1) as f32 * grid.resolution,
            );
            let b = Point::new(
                grid.origin.x + i as f32 * grid.resolution,
                grid.origin.y + j as f32 * grid.resolution,
            );
            if b.x < f.lo.x || a.x > f.hi.x || a.y < f.lo.y || b.y > f.hi.y {
                continue;
            }
            let _ = writeln!(
                s,
                r#"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}"/>"#,
                f.x(a),
                f.y(a),
                (b.x - a.x) * SCALE,
                (a.y - b.y) * SCALE + 0.5
            );
        }
    }
    let _ = writeln!(s, "</g>");
    // Pedestrians during the episode.
    for t in &log.spec.pedestrians {
        let pts: Vec<Point> = (0..=log.steps as i64).filter_map(|k| t.at(k)).collect();
        if pts.is_empty() {
            continue;
        }
        let _ = writeln!(
            s,
            r##"<polyline points="{}" fill="none" stroke="#3b6fd4" stroke-width="1.5" opacity="0.7"/>"##,
            f.path(&pts)
        );
        let last = pts[pts.len() - 1];
        let _ = writeln!(
            s,
            r##"<circle cx="{:.1}" cy="{:.1}" r="{:.1}" fill="none" stroke="#3b6fd4"/>"##,
            f.x(last),
            f.y(last),
            0.2 * SCALE
        );
    }
    // Goal.
    let g = log.spec.goal;
    let _ = writeln!(
        s,
        r##"<circle cx="{:.1}" cy="{:.1}" r="{:.1}" fill="#e33" opacity="0.15"/>"##,
        f.x(g),
        f.y(g),
        0.8 * SCALE
    );
    let _ = writeln!(
        s,
        r##"<circle cx="{:.1}" cy="{:.1}" r="5" fill="#e33"/>"##,
        f.x(g),
        f.y(g)
    );
    // Companion and robot.
    if !log.companion.is_empty() {
        let _ = writeln!(
            s,
            r##"<polyline points="{}" fill="none" stroke="#f0a000" stroke-width="2.5"/>"##,
            f.path(&log.companion)
        );
        let c = log.companion[log.companion.len() - 1];
        let _ = writeln!(
            s,
            r##"<circle cx="{:.1}" cy="{:.1}" r="{:.1}" fill="none" stroke="#f0a000" stroke-width="2"/>"##,
            f.x(c),
            f.y(c),
            0.2 * SCALE
        );
    }
    let robot: Vec<Point> = log.poses.iter().map(|p| p.position()).collect();
    let _ = writeln!(
        s,
        r##"<polyline points="{}" fill="none" stroke="black" stroke-width="2.5"/>"##,
        f.path(&robot)
    );
    let end = log.poses[log.poses.len() - 1];
    let tip = Point::new(end.x + 0.35 * end.phi.cos(), end.y + 0.35 * end.phi.sin());
    let _ = writeln!(
        s,
        r#"<circle cx="{:.1}" cy="{:.1}" r="{:.1}" fill="none" stroke="black" stroke-width="2"/>"#,
        f.x(end.position()),
        f.y(end.position()),
        0.177 * SCALE
    );
    let _ = writeln!(
        s,
        r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="black" stroke-width="2"/>"#,
        f.x(end.position()),
        f.y(end.position()),
        f.x(tip),
        f.y(tip)
    );
    legend(&mut s, map_h, w);
    let _ = writeln!(s, "</svg>");
    s
}

/// The legend and a 1 m scale bar in the strip below the map (over what was drawn beyond the frame).
fn legend(s: &mut String, map_h: f32, w: f32) {
    let _ = writeln!(
        s,
        r#"<rect x="0" y="{map_h:.0}" width="{w:.0}" height="{LEGEND:.0}" fill="white"/>"#
    );
    let y = map_h + LEGEND / 2.0 + 2.0;
    let mut x = 8.0;
    let items = [
        ("#000000", "robot"),
        ("#f0a000", "companion"),
        ("#3b6fd4", "pedestrians"),
        ("#e33333", "goal (0.8 m)"),
        ("#888888", "obstacles"),
    ];
    for (colour, label) in items {
        let _ = writeln!(
            s,
            r#"<line x1="{x:.0}" y1="{y:.0}" x2="{:.0}" y2="{y:.0}" stroke="{colour}" stroke-width="4"/>"#,
            x + 18.0
        );
        let _ = writeln!(
            s,
            r#"<text x="{:.0}" y="{:.0}" font-family="sans-serif" font-size="12">{label}</text>"#,
            x + 22.0,
            y + 4.0
        );
        x += 30.0 + 7.0 * label.len() as f32;
    }
    let _ = writeln!(
        s,
        r#"<line x1="{x:.0}" y1="{y:.0}" x2="{:.0}" y2="{y:.0}" stroke="black" stroke-width="2"/>"#,
        x + SCALE
    );
    for end in [x, x + SCALE] {
        let _ = writeln!(
            s,
            r#"<line x1="{end:.0}" y1="{:.0}" x2="{end:.0}" y2="{:.0}" stroke="black" stroke-width="2"/>"#,
            y - 4.0,
            y + 4.0
        );
    }
    let _ = writeln!(
        s,
        r#"<text x="{:.0}" y="{:.0}" font-family="sans-serif" font-size="12">1 m</text>"#,
        x + SCALE + 6.0,
        y + 4.0
    );
}

fn escape(t: &str) -> String {
    t.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// A line chart of (x, y) points with axes and tick labels, as SVG.
pub fn line_chart_svg(points: &[(f32, f32)], title: &str, xlabel: &str, ylabel: &str) -> String {
    let (w, h) = (720.0f32, 420.0f32);
    let (left, right, top, bottom) = (80.0f32, 20.0f32, 40.0f32, 50.0f32);
    let finite: Vec<(f32, f32)> = points
        .iter()
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    let (mut x0, mut x1) = (0.0f32, 1.0f32);
    let (mut y0, mut y1) = (0.0f32, 1.0f32);
    if let Some(&(fx, fy)) = finite.first() {
        (x0, x1, y0, y1) = (fx, fx, fy, fy);
        for &(x, y) in &finite {
            (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
        }
    }
    if x1 - x0 < 1e-6 {
        x1 = x0 + 1.0;
    }
    if y1 - y0 < 1e-6 {
        (y0, y1) = (y0 - 1.0, y1 + 1.0);
    }
    let px = |x: f32| left + (x - x0) / (x1 - x0) * (w - left - right);
    let py = |y: f32| h - bottom - (y - y0) / (y1 - y0) * (h - top - bottom);
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(s, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="{}" y="22" font-size="15" text-anchor="middle">{}</text>"#,
        w / 2.0,
        escape(title)
    );
    let _ = writeln!(
        s,
        r##"<g stroke="#444"><line x1="{left}" y1="{}" x2="{}" y2="{}"/><line x1="{left}" y1="{top}" x2="{left}" y2="{}"/></g>"##,
        h - bottom,
        w - right,
        h - bottom,
        h - bottom
    );
    for xv in nice_ticks(x0, x1) {
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
            px(xv),
            h - bottom + 18.0,
            tick(xv)
        );
    }
    for yv in nice_ticks(y0, y1) {
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"#,
            left - 6.0,
            py(yv) + 4.0,
            tick(yv)
        );
        let _ = writeln!(
            s,
            r##"<line x1="{left}" y1="{:.1}" x2="{}" y2="{:.1}" stroke="#ddd"/>"##,
            py(yv),
            w - right,
            py(yv)
        );
    }
    let _ = writeln!(
        s,
        r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
        (left + w - right) / 2.0,
        h - 12.0,
        escape(xlabel)
    );
    let _ = writeln!(
        s,
        r#"<text x="16" y="{}" text-anchor="middle" transform="rotate(-90 16 {})">{}</text>"#,
        (top + h - bottom) / 2.0,
        (top + h - bottom) / 2.0,
        escape(ylabel)
    );
    let pts: String = finite
        .iter()
        .map(|&(x, y)| format!("{:.1},{:.1} ", px(x), py(y)))
        .collect();
    let _ = writeln!(
        s,
        r##"<polyline points="{pts}" fill="none" stroke="#1f5fbf" stroke-width="2"/>"##
    );
    let _ = writeln!(s, "</svg>");
    s
}

/// Round tick values (1, 2 or 5 times a power of ten apart, about five of them) within [lo, hi].
fn nice_ticks(lo: f32, hi: f32) -> Vec<f32> {
    let raw = (hi - lo) / 5.0;
    let mag = 10f32.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|&s| s >= raw)
        .unwrap_or(10.0 * mag);
    let first = (lo / step).ceil() * step;
    (0..12)
        .map(|k| first + k as f32 * step)
        .take_while(|&v| v <= hi + step * 1e-3)
        .collect()
}

fn tick(v: f32) -> String {
    if v.abs() >= 1000.0 || v.fract().abs() < 1e-6 {
        format!("{v:.0}")
    } else {
        format!("{v:.2}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_inside_the_range() {
        assert_eq!(nice_ticks(0.0, 983.0), vec![0.0, 200.0, 400.0, 600.0, 800.0]);
        let t = nice_ticks(-7255.0, -2652.0);
        assert_eq!(t, vec![-7000.0, -6000.0, -5000.0, -4000.0, -3000.0]);
        let svg = line_chart_svg(&[(0.0, 1.0), (1.0, 2.0), (2.0, f32::NAN)], "t", "x", "y");
        assert!(svg.starts_with("<svg") && svg.contains("polyline"));
    }
}
