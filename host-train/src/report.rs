//! The comparison report of `rpl-train compare`: planners × worlds × modes over the same trials, as a results
//! table in Markdown (the README's), a table per world, a chart per metric with the spread over trials, and
//! trajectory drawings of chosen trials, in one HTML file that opens in a browser without a server (the
//! charts inline as SVG, the drawings beside it as SVG files).

use crate::eval::{EvalReport, FIELD_METRICS};
use crate::metrics::Spread;
use crate::rollout::EpisodeLog;
use rpl_core::termination::Outcome;
use std::fmt::Write;

/// One cell of the comparison: a planner in a world and a mode.
pub struct Cell {
    /// The row's label (the planner as the report names it).
    pub row: String,
    /// `replay`, `human` or `reactive`.
    pub world: String,
    /// `scn` or `solo`.
    pub mode: String,
    pub report: EvalReport,
}

/// A drawn trial.
pub struct Drawing {
    pub row: String,
    pub world: String,
    pub mode: String,
    pub trial: usize,
    /// `worst` or `typical`.
    pub kind: &'static str,
    pub outcome: Outcome,
    /// The SVG file, relative to the report.
    pub file: String,
}

/// The worst and a typical trial of a cell: the worst is the failure that came nearest a person (a failure
/// of any kind before none; without failures the slowest to the goal), the typical one the success of median
/// time to the goal (without successes the failure of median length).
pub fn chosen_trials(logs: &[EpisodeLog]) -> Option<(usize, usize)> {
    if logs.is_empty() {
        return None;
    }
    let reached = |l: &EpisodeLog| l.outcome == Outcome::ReachedGoal;
    let worst = (0..logs.len())
        .filter(|&k| !reached(&logs[k]))
        .min_by(|&a, &b| {
            logs[a]
                .min_pedestrian_distance
                .total_cmp(&logs[b].min_pedestrian_distance)
                .then(a.cmp(&b))
        })
        .or_else(|| (0..logs.len()).max_by_key(|&k| (logs[k].steps, std::cmp::Reverse(k))))?;
    let mut typical: Vec<usize> = (0..logs.len()).filter(|&k| reached(&logs[k])).collect();
    if typical.is_empty() {
        typical = (0..logs.len()).collect();
    }
    typical.sort_by_key(|&k| (logs[k].steps, k));
    Some((worst, typical[typical.len() / 2]))
}

/// The results table (RG, % of trials, SCN / solo) with a column per world, rows in the order given.
pub fn results_markdown(cells: &[Cell], rows: &[String], worlds: &[String]) -> String {
    let mut s = String::from("| planner |");
    for w in worlds {
        let _ = write!(s, " {} |", world_name(w));
    }
    s += "\n|---|";
    s += &"---|".repeat(worlds.len());
    s += "\n";
    for r in rows {
        let _ = write!(s, "| {r} |");
        for w in worlds {
            let rg = |m: &str| find(cells, r, w, m).map_or("-".to_owned(), |c| format!("{:.1}", c.report.rg));
            let _ = write!(s, " {} / {} |", rg("scn"), rg("solo"));
        }
        s += "\n";
    }
    s
}

/// A table per world: every row and mode with the paper's rates and the field's main metrics.
pub fn world_markdown(cells: &[Cell], rows: &[String], world: &str) -> String {
    let mut s = format!(
        "### {}\n\n| planner | mode | RG | HP | HC | HO | LC | TO | time to goal (s) | SPL | min distance (m) | within 0.45 m (% time) | min TTC (s) | jerk (m/s³) | D_com (m) | in company (% time) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
        world_name(world)
    );
    for r in rows {
        for m in ["scn", "solo"] {
            let Some(c) = find(cells, r, world, m) else { continue };
            let e = &c.report;
            let f = |v: &Option<Spread>, d: usize| {
                v.map_or("-".to_owned(), |x| format!("{:.*} ± {:.*}", d, x.mean, d, x.sd))
            };
            let x = &e.metrics;
            let _ = writeln!(
                s,
                "| {r} | {m} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {} | {} | {} | {} | {} | {} | {} | {} |",
                e.rg,
                e.hp,
                e.hc,
                e.ho,
                e.lc,
                e.timeout,
                f(&x.time_to_goal_s, 1),
                f(&x.spl, 2),
                f(&x.min_person_distance_m, 2),
                f(&x.intimate_pct, 1),
                f(&x.min_ttc_s, 2),
                f(&x.mean_jerk, 1),
                f(&x.d_com_m, 2),
                f(&x.company_pct, 1),
            );
        }
    }
    s
}

fn find<'c>(cells: &'c [Cell], row: &str, world: &str, mode: &str) -> Option<&'c Cell> {
    cells
        .iter()
        .find(|c| c.row == row && c.world == world && c.mode == mode)
}

/// How the report names a world.
pub fn world_name(w: &str) -> &str {
    match w {
        "replay" => "replayed people (the paper's)",
        "human" => "human-like people",
        "reactive" => "people who react",
        other => other,
    }
}

fn rate(v: f64) -> Option<Spread> {
    Some(Spread {
        mean: v,
        sd: 0.0,
        min: v,
        max: v,
        n: 0,
    })
}

/// The paper's rates and the failure to progress, charted before the field's per-trial metrics.
type Rate = (&'static str, fn(&EvalReport) -> f64);

const RATES: [Rate; 7] = [
    ("goal reached (RG)", |r| r.rg),
    ("hit by a person (HP)", |r| r.hp),
    ("hit the companion (HC)", |r| r.hc),
    ("hit an obstacle (HO)", |r| r.ho),
    ("lost the companion (LC)", |r| r.lc),
    ("timed out (TO)", |r| r.timeout),
    ("failed to progress", |r| r.metrics.failed_to_progress_pct),
];

const COLOURS: [&str; 6] = ["#1f77b4", "#aec7e8", "#d62728", "#ff9896", "#2ca02c", "#98df8a"];

/// A grouped bar chart: a group per row, a bar per (world, mode), the mean with a ±sd whisker.
pub fn bar_chart_svg(
    title: &str,
    unit: &str,
    cells: &[Cell],
    rows: &[String],
    series: &[(String, String)],
    value: &dyn Fn(&EvalReport) -> Option<Spread>,
) -> String {
    let (bar, gap, left, top, bottom) = (14.0f32, 18.0f32, 60.0f32, 36.0f32, 110.0f32);
    let group = bar * series.len() as f32 + gap;
    let (w, h) = (left + group * rows.len() as f32 + 200.0, 340.0f32);
    let vals: Vec<Vec<Option<Spread>>> = rows
        .iter()
        .map(|r| {
            series
                .iter()
                .map(|(wd, m)| find(cells, r, wd, m).and_then(|c| value(&c.report)))
                .collect()
        })
        .collect();
    let hi = vals
        .iter()
        .flatten()
        .flatten()
        .map(|s| (s.mean + s.sd) as f32)
        .fold(0.0f32, f32::max)
        .max(1e-6)
        * 1.05;
    let py = |v: f32| h - bottom - (v / hi).clamp(0.0, 1.0) * (h - top - bottom);
    let mut s = format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" class="chart" width="{w:.0}" height="{h:.0}" font-family="sans-serif" font-size="11"><rect width="{w:.0}" height="{h:.0}" fill="white"/><text x="{left}" y="20" font-size="14">{}{}</text>"#,
        escape(title),
        if unit.is_empty() {
            String::new()
        } else {
            format!(" ({})", escape(unit))
        }
    );
    let _ = write!(
        s,
        r##"<line x1="{left}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#444"/><text x="{:.1}" y="{:.1}" text-anchor="end">0</text><text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"##,
        h - bottom,
        left + group * rows.len() as f32,
        h - bottom,
        left - 4.0,
        h - bottom + 4.0,
        left - 4.0,
        top + 4.0,
        short(hi)
    );
    for (i, r) in rows.iter().enumerate() {
        let x0 = left + gap / 2.0 + group * i as f32;
        for (j, v) in vals[i].iter().enumerate() {
            let x = x0 + bar * j as f32;
            let Some(v) = v else { continue };
            let (m, sd) = (v.mean as f32, v.sd as f32);
            let _ = write!(
                s,
                r#"<rect x="{x:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="{}"><title>{} {}: {}</title></rect>"#,
                py(m),
                bar - 1.0,
                (h - bottom - py(m)).max(0.0),
                COLOURS[j % COLOURS.len()],
                escape(r),
                escape(&format!("{} {}", series[j].0, series[j].1)),
                short(m)
            );
            if sd > 0.0 {
                let xc = x + (bar - 1.0) / 2.0;
                let _ = write!(
                    s,
                    r##"<line x1="{xc:.1}" y1="{:.1}" x2="{xc:.1}" y2="{:.1}" stroke="#222"/>"##,
                    py(m + sd),
                    py((m - sd).max(0.0))
                );
            }
        }
        let _ = write!(
            s,
            r#"<text transform="translate({:.1},{:.1}) rotate(30)" font-size="10">{}</text>"#,
            x0,
            h - bottom + 14.0,
            escape(&clip(short_label(r), 28))
        );
    }
    let lx = left + group * rows.len() as f32 + 16.0;
    for (j, (wd, m)) in series.iter().enumerate() {
        let y = top + 16.0 * j as f32;
        let _ = write!(
            s,
            r#"<rect x="{lx:.1}" y="{:.1}" width="10" height="10" fill="{}"/><text x="{:.1}" y="{:.1}">{} {}</text>"#,
            y,
            COLOURS[j % COLOURS.len()],
            lx + 14.0,
            y + 9.0,
            escape(wd),
            escape(m)
        );
    }
    s += "</svg>";
    s
}

fn short(v: f32) -> String {
    if v.abs() >= 10.0 {
        format!("{v:.0}")
    } else {
        format!("{v:.2}")
    }
}

/// A row's label in a chart: the planner's name in its last parentheses, if any.
fn short_label(label: &str) -> &str {
    label
        .rsplit_once('(')
        .and_then(|(_, rest)| rest.strip_suffix(')'))
        .unwrap_or(label)
}

fn clip(t: &str, n: usize) -> String {
    if t.chars().count() <= n {
        t.to_owned()
    } else {
        t.chars().take(n - 1).collect::<String>() + "…"
    }
}

fn escape(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The whole report as one HTML page: `heading` (what was run: command, date, commit, CPU), the results table,
/// a table per world, a chart per metric, the drawings.
pub fn html(heading: &str, cells: &[Cell], rows: &[String], worlds: &[String], drawings: &[Drawing]) -> String {
    let mut s = String::from(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>rpl: planners compared</title>\n<style>body{font-family:sans-serif;margin:2em;max-width:1400px}table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}td:first-child,th:first-child{text-align:left}.charts svg,.drawings img{margin:6px;border:1px solid #eee}.drawings figure{display:inline-block;margin:6px}pre{background:#f6f6f6;padding:8px;white-space:pre-wrap}</style>\n",
    );
    s += CHECK_SCRIPT;
    s += "</head><body>\n<h1>Planners compared</h1>\n";
    let _ = writeln!(s, "<pre>{}</pre>", escape(heading));
    s += "<h2>Goal reached (RG, % of trials, SCN / solo)</h2>\n";
    s += &markdown_table_html(&results_markdown(cells, rows, worlds));
    s += "<h2>Each world</h2>\n";
    for w in worlds {
        let md = world_markdown(cells, rows, w);
        let (title, table) = md.split_once("\n\n").unwrap_or(("", &md));
        let _ = writeln!(s, "<h3>{}</h3>", escape(title.trim_start_matches("### ")));
        s += &markdown_table_html(table);
    }
    s += "<h2>Metrics (mean, whiskers ± one standard deviation over trials; docs/metrics.md)</h2>\n<div class=\"charts\">\n";
    let series: Vec<(String, String)> = worlds
        .iter()
        .flat_map(|w| ["scn", "solo"].map(|m| (w.clone(), m.to_owned())))
        .filter(|(w, m)| cells.iter().any(|c| &c.world == w && &c.mode == m))
        .collect();
    // Every rate and metric of a report: the rates, each of the field's per-trial metrics (`docs/metrics.md`), and
    // where the robot walks beside its companion.
    let mut chart = |title: &str, unit: &str, value: &dyn Fn(&EvalReport) -> Option<Spread>| {
        s += &bar_chart_svg(title, unit, cells, rows, &series, value);
        s += "\n";
    };
    for (title, of) in RATES {
        chart(title, "% of trials", &|r| rate(of(r)));
    }
    for m in &FIELD_METRICS {
        chart(m.name, m.unit, &|r| (m.of)(&r.metrics));
    }
    chart("behind the companion", "% of SCN time, pooled", &|r| {
        r.behind_pct.and_then(rate)
    });
    s += "</div>\n<h2>Trajectories: the worst and a typical trial of each planner</h2>\n<div class=\"drawings\">\n";
    for d in drawings {
        let _ = writeln!(
            s,
            "<figure><img src=\"{}\" alt=\"{} {} {} trial {}\" width=\"420\"><figcaption>{}: {} {}, trial {} ({}, {})</figcaption></figure>",
            escape(&d.file),
            escape(&d.row),
            escape(&d.world),
            escape(&d.mode),
            d.trial,
            escape(&d.row),
            escape(world_name(&d.world)),
            escape(&d.mode),
            d.trial,
            d.kind,
            d.outcome.code()
        );
    }
    s += "</div>\n<p id=\"check\"></p>\n</body></html>\n";
    s
}

/// What the page checks of itself once loaded, for a person (a line at the bottom) and for the headless-browser
/// test (`body[data-check]`, `body[data-errors]`): every drawing loaded, every chart drawn, no script error and
/// nothing written to the console's errors. In the head, so that it hears every error from the start.
const CHECK_SCRIPT: &str = r#"<script>
const errors = [];
const consoleError = console.error;
console.error = (...args) => { errors.push('console: ' + args.join(' ')); consoleError(...args); };
window.addEventListener('error', e => errors.push(e.target && e.target.src ? 'cannot load ' + e.target.src : String(e.message)), true);
window.addEventListener('load', () => {
  const missing = [...document.images].filter(i => !i.complete || i.naturalWidth === 0).map(i => i.getAttribute('src'));
  const charts = document.querySelectorAll('svg.chart').length;
  const empty = [...document.querySelectorAll('svg.chart')].filter(c => c.querySelectorAll('rect').length < 2).length;
  const problems = errors.concat(missing.map(m => 'missing ' + m), empty ? [empty + ' empty charts'] : []);
  document.body.dataset.errors = problems.join('; ');
  document.body.dataset.check = problems.length ? 'failed' : 'ok: ' + charts + ' charts, ' + document.images.length + ' drawings';
  document.getElementById('check').textContent = 'page check: ' + document.body.dataset.check + (problems.length ? ' (' + problems.join('; ') + ')' : '');
});
</script>
"#;

/// A Markdown table (as [`results_markdown`] writes) as an HTML table.
fn markdown_table_html(md: &str) -> String {
    let mut s = String::from("<table>\n");
    for (i, line) in md.lines().filter(|l| l.starts_with('|')).enumerate() {
        if i == 1 {
            continue; // the |---| line
        }
        let tag = if i == 0 { "th" } else { "td" };
        s += "<tr>";
        for cell in line.trim_matches('|').split('|') {
            let _ = write!(s, "<{tag}>{}</{tag}>", escape(cell.trim()));
        }
        s += "</tr>\n";
    }
    s + "</table>\n"
}
