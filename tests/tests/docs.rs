//! The README's figures follow the reports they quote: its table of where the project stands is the summary table
//! of `docs/compare/results.md` (the output of `rpl-train compare`), row for row, so that a re-run of the
//! comparison that changes a rate cannot leave the README behind.

use std::fs;
use std::path::Path;

/// The markdown table whose header row starts with `header`: that row and the rows after it, up to the first line
/// that is not a table row.
fn table<'a>(text: &'a str, header: &str) -> Vec<&'a str> {
    let mut rows = Vec::new();
    for line in text.lines().skip_while(|l| !l.starts_with(header)) {
        if !line.starts_with('|') {
            break;
        }
        rows.push(line.trim_end());
    }
    rows
}

#[test]
fn the_readme_results_table_is_the_comparison_report_s() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let readme = fs::read_to_string(root.join("README.md")).expect("README.md");
    let report = fs::read_to_string(root.join("docs/compare/results.md")).expect("docs/compare/results.md");
    let header = "| planner | replayed people (the paper's) |";
    let (a, b) = (table(&readme, header), table(&report, header));
    assert!(a.len() > 2, "README.md has no results table starting with {header:?}");
    assert_eq!(
        a, b,
        "README.md's results table differs from docs/compare/results.md's: copy the report's table into the README"
    );
}

#[test]
fn a_table_ends_at_the_first_line_that_is_not_a_row() {
    let text = "intro\n| planner | x |\n|---|---|\n| a | 1 |\n\n| b | 2 |\n";
    assert_eq!(
        table(text, "| planner |"),
        vec!["| planner | x |", "|---|---|", "| a | 1 |"]
    );
    assert!(table(text, "| missing |").is_empty());
}
