//! docs/ARCHITECTURE.md's rule inside each crate: the files' `crate::...` and `super::...` references form no circle, so
//! every module builds on the ones below it and can be read after them. (The crate graph's arrows are checked by
//! `.ci/run` with `cargo tree`.) Doc comments may point anywhere; code may not.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

const CRATES: [&str; 6] = [
    "core/src",
    "core/record/src",
    "host-train/src",
    "host-train/src/cli",
    "robot-runtime/src",
    "tools/src",
];

/// The module path of a source file: `sim/mod.rs` is `sim`, `sim/crowd.rs` is `sim::crowd`, `lib.rs` is ``.
fn module_of(root: &Path, file: &Path) -> String {
    let rel = file
        .strip_prefix(root)
        .expect("under the crate root")
        .with_extension("");
    let mut parts: Vec<String> = rel.iter().map(|p| p.to_string_lossy().into_owned()).collect();
    if matches!(parts.last().map(String::as_str), Some("mod" | "lib" | "main")) {
        parts.pop();
    }
    parts.join("::")
}

/// The crate's source files; a folder below with a `main.rs` is a binary crate of its own (`host-train/src/cli`).
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in fs::read_dir(dir).expect("a source directory").flatten() {
        let path = entry.path();
        if path.is_dir() {
            if !path.join("main.rs").exists() {
                rust_files(&path, out);
            }
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The modules each file's code (comments and `#[cfg(test)]` modules left out) names through `crate::` or
/// `super::`.
fn module_graph(root: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mut files = Vec::new();
    rust_files(root, &mut files);
    let sources: BTreeMap<String, String> = files
        .iter()
        .map(|f| {
            (
                module_of(root, f),
                fs::read_to_string(f).expect("a readable source file"),
            )
        })
        .collect();
    let mut graph = BTreeMap::new();
    for (module, source) in &sources {
        let code = source.split("#[cfg(test)]").next().unwrap_or("");
        let mut uses = BTreeSet::new();
        // `super::` in a file's module names a sibling: from `trpo::train`, `super::select` is `trpo::select`;
        // `self::` a child (related, so never an arrow, but read alike).
        let own: Vec<&str> = module.split("::").filter(|s| !s.is_empty()).collect();
        let parent: Vec<&str> = own[..own.len().saturating_sub(1)].to_vec();
        for line in code.lines().filter(|l| !l.trim_start().starts_with("//")) {
            // A path that starts here, not inside a longer one (`super::super::x` is read from its first `super`).
            let alone =
                |at: &usize| *at == 0 || !line[..*at].ends_with(|c: char| c.is_alphanumeric() || c == '_' || c == ':');
            let named = line
                .match_indices("crate::")
                .map(|(at, _)| (Vec::new(), at + 7))
                .chain(
                    line.match_indices("super::")
                        .filter(|(at, _)| alone(at))
                        .map(|(at, _)| (parent.clone(), at + 7)),
                )
                .chain(
                    line.match_indices("self::")
                        .filter(|(at, _)| alone(at))
                        .map(|(at, _)| (own.clone(), at + 6)),
                );
            for (base, from) in named {
                let rest = line[from..]
                    .split(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == ':'))
                    .next()
                    .unwrap_or("");
                let path: Vec<&str> = base.iter().copied().chain(rest.split("::")).collect();
                // The longest prefix that is a module of this crate.
                if let Some(target) = (1..=path.len())
                    .rev()
                    .map(|k| path[..k].join("::"))
                    .find(|m| sources.contains_key(m))
                {
                    let related = target == *module
                        || target.starts_with(&format!("{module}::"))
                        || module.starts_with(&format!("{target}::"));
                    if !related {
                        uses.insert(target);
                    }
                }
            }
        }
        graph.insert(module.clone(), uses);
    }
    graph
}

/// A circle through `start`, if its references lead back to it.
fn circle_through(graph: &BTreeMap<String, BTreeSet<String>>, start: &str) -> Option<Vec<String>> {
    let mut stack = vec![vec![start.to_string()]];
    let mut seen = BTreeSet::new();
    while let Some(path) = stack.pop() {
        let last = path.last().expect("a non-empty path");
        for next in graph.get(last).into_iter().flatten() {
            if next == start {
                return Some(path.clone());
            }
            if seen.insert(next.clone()) {
                let mut longer = path.clone();
                longer.push(next.clone());
                stack.push(longer);
            }
        }
    }
    None
}

#[test]
fn no_module_imports_in_a_circle() {
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut circles = Vec::new();
    for krate in CRATES {
        let graph = module_graph(&workspace.join(krate));
        assert!(!graph.is_empty(), "{krate}: no source files found");
        for module in graph.keys() {
            if let Some(circle) = circle_through(&graph, module) {
                circles.push(format!("{krate}: {} -> {module}", circle.join(" -> ")));
            }
        }
    }
    assert!(
        circles.is_empty(),
        "modules that import each other:\n{}",
        circles.join("\n")
    );
}

#[test]
fn the_check_finds_a_circle() {
    let graph: BTreeMap<String, BTreeSet<String>> =
        [("a", vec!["b"]), ("b", vec!["c"]), ("c", vec!["a"]), ("d", vec!["a"])]
            .into_iter()
            .map(|(m, uses)| (m.to_string(), uses.into_iter().map(String::from).collect()))
            .collect();
    assert_eq!(
        circle_through(&graph, "a"),
        Some(vec!["a".into(), "b".into(), "c".into()])
    );
    assert_eq!(circle_through(&graph, "d"), None);
}
