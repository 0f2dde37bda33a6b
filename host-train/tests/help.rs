//! The command line's help: `--help` shows the product's options (at most 12 for eval and train, 13 for sim
//! with its live view: what an operator or a researcher reproducing the paper needs), `--help-all` every option, the research ones under
//! their own heading; no help text shows rustdoc's link syntax.

mod common;

fn help(args: &[&str]) -> String {
    common::rpl_train(args)
}

/// The option lines of a help text.
fn options(text: &str) -> usize {
    text.lines()
        .filter(|l| {
            let t = l.trim_start();
            l.starts_with("  ") && (t.starts_with("--") || (t.starts_with('-') && t.get(2..4) == Some(", ")))
        })
        .count()
}

const COMMANDS: [&[&str]; 9] = [
    &["sim"],
    &["compare"],
    &["eval"],
    &["train"],
    &["imitate"],
    &["fit-crowd"],
    &["sweep-orca"],
    &["bench"],
    &["dataset", "info"],
];

#[test]
fn the_default_help_is_short_and_the_research_options_are_one_flag_away() {
    for cmd in [&["sim"][..], &["eval"], &["train"], &["compare"]] {
        let short = help(&[cmd, &["--help"]].concat());
        let all = help(&[cmd, &["--help-all"]].concat());
        let most = if cmd == ["sim"] { 13 } else { 12 };
        assert!(
            options(&short) <= most,
            "{cmd:?} --help lists {} options:\n{short}",
            options(&short)
        );
        assert!(
            options(&all) > options(&short) + 5,
            "{cmd:?}: --help-all adds the research options"
        );
        assert!(all.contains(rpl_train::RESEARCH_HELP) && !short.contains(rpl_train::RESEARCH_HELP));
    }
    // A research option is still there, under its heading.
    assert!(help(&["train", "--help-all"]).contains("--filters"));
    assert!(!help(&["train", "--help"]).contains("--filters"));
}

#[test]
fn no_help_text_shows_rustdoc_links() {
    for cmd in COMMANDS {
        let text = help(&[cmd, &["--help-all"]].concat());
        assert!(!text.contains("[`"), "{cmd:?} --help-all shows a rustdoc link:\n{text}");
    }
}

#[test]
fn sim_names_its_scenes() {
    let text = help(&["sim", "--help"]);
    for name in ["corridor", "eth", "hotel", "students003"] {
        assert!(text.contains(name), "sim --help does not name {name}");
    }
}
