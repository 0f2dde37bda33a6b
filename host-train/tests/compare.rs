//! `rpl-train compare`'s report: a drawn trial is the trajectory `rpl-train sim --plot` draws for that trial, and
//! the page opens in a real headless browser (Debian's `chromium`) with every chart drawn, every drawing loaded
//! and no error.

mod common;

use common::rpl_train;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A small comparison in the embedded corridor (no data needed) into a fresh directory.
fn small_report(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rpl-compare-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = dir.to_str().expect("a UTF-8 temporary path");
    let md = rpl_train(&[
        "compare",
        "--scene",
        "corridor",
        "--trials",
        "6",
        "--planners",
        "policy-orca-search,straight",
        "--worlds",
        "replay,human",
        "--out",
        out,
    ]);
    assert!(md.contains("| the shipped robot"), "{md}");
    dir
}

fn drawings(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir.join("trajectories"))
        .expect("the trajectories")
        .map(|e| e.expect("an entry").file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn a_drawn_trial_is_what_sim_plot_draws_for_it() {
    let dir = small_report("sim");
    let files = drawings(&dir);
    // straight-human-scn-trialK.svg and one of the shipped robot's.
    for prefix in ["straight-human-scn-trial", "policy-orca-search-replay-solo-trial"] {
        let file = files
            .iter()
            .find(|f| f.starts_with(prefix))
            .unwrap_or_else(|| panic!("no {prefix} drawing among {files:?}"));
        let trial = file.trim_start_matches(prefix).trim_end_matches(".svg").to_owned();
        let parts: Vec<&str> = prefix.trim_end_matches("-trial").rsplitn(3, '-').collect();
        let (mode, world, planner) = (parts[0], parts[1], parts[2]);
        let plot = dir.join(format!("sim-{file}"));
        rpl_train(&[
            "sim",
            "--scene",
            "corridor",
            "--planner",
            planner,
            "--mode",
            mode,
            "--pedestrians",
            world,
            "--seed",
            "0",
            "--first-episode",
            &trial,
            "--plot",
            plot.to_str().expect("UTF-8"),
        ]);
        let ours = std::fs::read(dir.join("trajectories").join(file)).expect("the report's drawing");
        let sims = std::fs::read(&plot).expect("sim's drawing");
        assert!(ours == sims, "{file}: the report's drawing differs from sim --plot's");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// What the page says of itself in a headless browser: (`data-check`, `data-errors`).
fn browser_check(page: &Path) -> (String, String) {
    let url = format!("file://{}", page.display());
    let out = Command::new("chromium")
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--virtual-time-budget=5000",
            "--dump-dom",
            &url,
        ])
        .output()
        .expect("chromium runs (Debian: apt-get install chromium)");
    assert!(
        out.status.success(),
        "chromium: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let dom = String::from_utf8_lossy(&out.stdout).into_owned();
    let attribute = |name: &str| {
        let key = format!("{name}=\"");
        dom.split_once(&key)
            .and_then(|(_, rest)| rest.split_once('"'))
            .map(|(v, _)| v.to_owned())
            .unwrap_or_else(|| panic!("the page ran no check (no {name}): {dom:.400}"))
    };
    (attribute("data-check"), attribute("data-errors"))
}

#[test]
#[ignore = "needs a headless browser: Debian's chromium (.ci/run installs it)"]
fn the_report_opens_in_a_headless_browser_with_every_chart_and_drawing() {
    let dir = small_report("browser");
    let page = dir.join("report.html");
    let (check, errors) = browser_check(&page);
    let n = std::fs::read_to_string(&page)
        .expect("the page")
        .matches("<figure>")
        .count();
    assert_eq!(errors, "", "{check}");
    assert_eq!(check, format!("ok: 28 charts, {n} drawings"));
    // The check fails on an error written to the console ...
    let html = std::fs::read_to_string(&page).expect("the page");
    let noisy = dir.join("noisy.html");
    std::fs::write(
        &noisy,
        html.replace("</body>", "<script>console.error('boom')</script></body>"),
    )
    .expect("written");
    let (check, errors) = browser_check(&noisy);
    assert_eq!((check.as_str(), errors.as_str()), ("failed", "console: boom"));
    // ... and when a drawing is missing.
    let first = dir.join("trajectories").join(&drawings(&dir)[0]);
    std::fs::remove_file(first).expect("a drawing removed");
    let (check, errors) = browser_check(&page);
    assert_eq!(check, "failed");
    assert!(errors.contains("missing trajectories/"), "{errors}");
    let _ = std::fs::remove_dir_all(&dir);
}
