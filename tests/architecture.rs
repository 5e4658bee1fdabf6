//! The shape of the code, checked on every test run (STYLE.md, issue 22):
//! layers that point one way, no import circle among a crate's modules,
//! rooms of at most 800 lines, "plan" for pose planning only, no test
//! that picks findings out of rendered text by their prefix, and one build
//! of each dependency for the command line, the Python crate and the tests.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The repository root.
fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The layers, bottom up: each crate and the robocal crates it may use.
/// A crate uses only crates below it; the configuration and the run never
/// reach the report, the saved calibration's writer or the tools.
const LAYERS: &[(&str, &[&str])] = &[
    ("features", &[]),
    ("model", &["features"]),
    ("solver", &["model"]),
    ("outputs", &[]),
    ("common", &["model", "solver"]),
    ("saved", &["common", "model", "solver", "outputs"]),
    ("config", &["common", "saved", "model", "solver", "outputs"]),
    ("run", &["common", "saved", "config", "model", "solver"]),
    // report reads a run's folder (its lock and manifest) to draw the
    // page again.
    (
        "report",
        &[
            "common", "saved", "config", "run", "model", "solver", "outputs",
        ],
    ),
    ("tools", &["common", "saved", "config", "model", "solver"]),
    (
        "pipeline",
        &[
            "common", "saved", "config", "run", "report", "tools", "model", "solver",
        ],
    ),
    ("cli", &["pipeline", "outputs", "model", "solver"]),
    ("python", &["pipeline", "model", "solver"]),
];

/// The robocal crates a crate's Cargo.toml depends on (its
/// `[dependencies]` section only: tests may use anything).
fn dependencies(krate: &str) -> BTreeSet<String> {
    let text =
        std::fs::read_to_string(repo().join("crates").join(krate).join("Cargo.toml")).unwrap();
    let mut out = BTreeSet::new();
    let mut section = String::new();
    for line in text.lines() {
        let line = line.trim();
        if line.starts_with('[') {
            section = line.to_string();
            continue;
        }
        if section == "[dependencies]" {
            if let Some(name) = line.strip_prefix("robocal-") {
                let name = name.split(['.', ' ', '=']).next().unwrap();
                out.insert(name.to_string());
            }
        }
    }
    out
}

#[test]
fn every_crate_uses_only_the_layers_below_it() {
    let crates: BTreeSet<String> = std::fs::read_dir(repo().join("crates"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| repo().join("crates").join(n).join("Cargo.toml").is_file())
        .collect();
    let layered: BTreeSet<String> = LAYERS.iter().map(|(c, _)| c.to_string()).collect();
    assert_eq!(crates, layered, "every crate has its place in LAYERS");
    for (k, (name, allowed)) in LAYERS.iter().enumerate() {
        let below: BTreeSet<&str> = LAYERS[..k].iter().map(|(c, _)| *c).collect();
        for a in *allowed {
            assert!(
                below.contains(a),
                "{name} may only use layers below it, not {a}"
            );
        }
        for d in dependencies(name) {
            assert!(
                allowed.contains(&d.as_str()),
                "crates/{name} depends on robocal-{d}, which its layer may not use"
            );
        }
    }
}

/// A crate's modules: module path (a::b) → file.
fn modules(src: &Path) -> BTreeMap<String, PathBuf> {
    let mut out = BTreeMap::new();
    let mut stack = vec![src.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            if p.extension().is_none_or(|x| x != "rs") {
                continue;
            }
            let rel = p.strip_prefix(src).unwrap().with_extension("");
            let mut parts: Vec<String> = rel
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect();
            if matches!(
                parts.last().map(String::as_str),
                Some("lib" | "main" | "mod")
            ) {
                parts.pop();
            }
            out.insert(parts.join("::"), p);
        }
    }
    out
}

/// A file's text before its `#[cfg(test)]` module, without `//` comments.
fn code(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let text = match text.find("#[cfg(test)]") {
        Some(i) => &text[..i],
        None => &text[..],
    };
    text.lines()
        .map(|l| match l.find("//") {
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The modules `m` names through `crate::` and `super::` paths.
fn edges(m: &str, text: &str, mods: &BTreeMap<String, PathBuf>) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let bytes = text.as_bytes();
    for head in ["crate::", "super::"] {
        let mut from = 0;
        while let Some(i) = text[from..].find(head) {
            let at = from + i;
            from = at + head.len();
            if at > 0 && (bytes[at - 1].is_ascii_alphanumeric() || bytes[at - 1] == b'_') {
                continue;
            }
            let rest: String = text[from..]
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_' || *c == ':')
                .collect();
            let mut parts: Vec<String> = if head == "crate::" {
                Vec::new()
            } else {
                let mut p: Vec<String> = m.split("::").map(String::from).collect();
                p.pop();
                p
            };
            parts.extend(rest.split("::").filter(|s| !s.is_empty()).map(String::from));
            for k in (1..=parts.len()).rev() {
                let t = parts[..k].join("::");
                let nested = m.starts_with(&format!("{t}::")) || t.starts_with(&format!("{m}::"));
                if mods.contains_key(&t) && t != m && !nested {
                    out.insert(t);
                    break;
                }
            }
        }
    }
    out
}

/// The strongly connected components of more than one module (Tarjan).
fn circles(graph: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    struct State<'a> {
        graph: &'a BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on: BTreeSet<&'a str>,
        out: Vec<Vec<String>>,
    }
    fn visit<'a>(s: &mut State<'a>, v: &'a str) {
        let n = s.index.len();
        s.index.insert(v, n);
        s.low.insert(v, n);
        s.stack.push(v);
        s.on.insert(v);
        for w in &s.graph[v] {
            let w = w.as_str();
            if !s.index.contains_key(w) {
                visit(s, w);
                let l = s.low[w].min(s.low[v]);
                s.low.insert(v, l);
            } else if s.on.contains(w) {
                let l = s.index[w].min(s.low[v]);
                s.low.insert(v, l);
            }
        }
        if s.low[v] == s.index[v] {
            let mut comp = Vec::new();
            while let Some(w) = s.stack.pop() {
                s.on.remove(w);
                comp.push(w.to_string());
                if w == v {
                    break;
                }
            }
            if comp.len() > 1 {
                comp.sort();
                s.out.push(comp);
            }
        }
    }
    let mut s = State {
        graph,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on: BTreeSet::new(),
        out: Vec::new(),
    };
    for v in graph.keys() {
        if !s.index.contains_key(v.as_str()) {
            visit(&mut s, v);
        }
    }
    s.out
}

#[test]
fn no_crate_has_an_import_circle_and_no_file_is_over_800_lines() {
    let mut bad = Vec::new();
    for (name, _) in LAYERS {
        let src = repo().join("crates").join(name).join("src");
        let mods = modules(&src);
        let graph: BTreeMap<String, BTreeSet<String>> = mods
            .iter()
            .map(|(m, p)| (m.clone(), edges(m, &code(p), &mods)))
            .collect();
        for c in circles(&graph) {
            bad.push(format!("crates/{name}: import circle {}", c.join(" → ")));
        }
        for p in mods.values() {
            let lines = code(p).lines().count();
            if lines > 800 {
                bad.push(format!("{}: {lines} lines outside tests", p.display()));
            }
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
    // The check sees a circle where there is one.
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    g.insert("a".into(), ["b".to_string()].into());
    g.insert("b".into(), ["c".to_string()].into());
    g.insert("c".into(), ["a".to_string()].into());
    g.insert("d".into(), ["a".to_string()].into());
    assert_eq!(circles(&g), vec![vec!["a", "b", "c"]]);
}

/// Every Rust source of the workspace's crates (tests and benchmarks too).
fn sources() -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![repo().join("crates"), repo().join("tests")];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                if !p.ends_with("target") {
                    stack.push(p);
                }
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// The words of an identifier (snake_case or CamelCase), lower case.
fn words(name: &str) -> Vec<String> {
    let mut out = Vec::new();
    for part in name.split('_') {
        let mut word = String::new();
        for c in part.chars() {
            if c.is_ascii_uppercase() && !word.is_empty() {
                out.push(std::mem::take(&mut word));
            }
            word.push(c.to_ascii_lowercase());
        }
        if !word.is_empty() {
            out.push(word);
        }
    }
    out
}

#[test]
fn plan_names_pose_planning_only() {
    assert_eq!(words("RunPlan"), ["run", "plan"]);
    assert_eq!(words("explanation_text"), ["explanation", "text"]);
    // Where pose planning lives: its module, its settings and schema, the
    // `robocal plan` command, the Python `plan`, its tests and benchmarks.
    let planning = [
        "crates/tools/src/planning",
        "crates/config/src/pose_planning.rs",
        "crates/config/src/schema.rs",
        "crates/cli/src/plan_cmd.rs",
        "crates/cli/src/main.rs",
        "crates/python/src/lib.rs",
        "crates/pipeline/benches/plan.rs",
        "crates/pipeline/examples/plan_study.rs",
        "tests/planning.rs",
        "tests/plan_cli.rs",
        "crates/tools/src/error.rs",
    ];
    // Names of pose planning used where its module is declared or tested.
    let names = [
        "planning",
        "pose_planning",
        "plans_are_the_same_on_one_and_two_threads",
    ];
    let mut bad = Vec::new();
    for p in sources() {
        if p.ends_with("architecture.rs") {
            continue;
        }
        let rel = p
            .strip_prefix(repo())
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        let rel = rel.trim_start_matches("../").to_string();
        if planning.iter().any(|a| rel.contains(a)) {
            continue;
        }
        if p.file_stem()
            .is_some_and(|s| s.to_string_lossy().contains("plan"))
        {
            bad.push(format!("{rel}: a module named plan"));
        }
        let text = std::fs::read_to_string(&p).unwrap();
        for (k, line) in text.lines().enumerate() {
            let t = line.trim_start();
            let t = t
                .strip_prefix("pub(crate) ")
                .or(t.strip_prefix("pub "))
                .unwrap_or(t);
            for kw in [
                "struct ", "enum ", "fn ", "mod ", "type ", "trait ", "const ",
            ] {
                if let Some(rest) = t.strip_prefix(kw) {
                    let name: String = rest
                        .chars()
                        .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                        .collect();
                    if words(&name).iter().any(|w| w.starts_with("plan"))
                        && !names.contains(&name.as_str())
                    {
                        bad.push(format!("{rel} line {}: {kw}{name}", k + 1));
                    }
                }
            }
        }
    }
    assert!(
        bad.is_empty(),
        "\"plan\" outside pose planning:\n{}",
        bad.join("\n")
    );
}

#[test]
fn no_test_picks_findings_out_of_rendered_text() {
    // The prefixes a summary marks findings with; tests read the findings'
    // severity and kind instead.
    let prefixes: Vec<String> = ["warning", "note", "combined"]
        .iter()
        .map(|w| format!("\"{w}:"))
        .collect();
    let mut files = sources();
    files.push(repo().join("tests/python/test_robocal.py"));
    let mut bad = Vec::new();
    for p in files {
        if p.ends_with("architecture.rs") {
            continue;
        }
        let text = std::fs::read_to_string(&p).unwrap();
        let tests = match text.find("#[cfg(test)]") {
            _ if p.to_string_lossy().contains("/tests/") => &text[..],
            Some(i) => &text[i..],
            None => continue,
        };
        for (k, line) in tests.lines().enumerate() {
            let starts = line.contains("starts_with(")
                || line.contains("assert")
                || line.contains("contains(");
            if starts
                && prefixes
                    .iter()
                    .any(|q| line.contains(q.as_str()) || line.contains(&q.replace('"', "'")))
            {
                bad.push(format!("{} line {}: {}", p.display(), k + 1, line.trim()));
            }
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// Each crate of a `cargo tree` graph (name and version) with the features
/// it is built with (proc macros and build dependencies included: a host
/// crate built with other features rebuilds every proc macro on it, and
/// every crate that derives with them).
fn feature_sets(args: &[&str]) -> BTreeMap<String, BTreeSet<String>> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = std::process::Command::new(cargo)
        .args(["tree", "--locked", "--offline", "--prefix", "none"])
        .args(["-f", "{p}|{f}"])
        .args(args)
        .current_dir(repo())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut sets: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        // A crate seen before is marked " (*)".
        let line = line.trim_end_matches(" (*)");
        let Some((package, features)) = line.split_once('|') else {
            continue;
        };
        let mut words = package.split_whitespace();
        let (Some(name), Some(version)) = (words.next(), words.next()) else {
            continue;
        };
        sets.entry(format!("{name} {version}")).or_default().extend(
            features
                .split(',')
                .filter(|f| !f.is_empty())
                .map(String::from),
        );
    }
    sets
}

/// The README's run command builds the command line's graph, scripts/test.sh
/// the whole workspace's (with the tests' dev-dependencies) and the Python
/// crate's (maturin): a crate built with other features in one of them is
/// built twice, and with it every crate above it. crates/features asks for
/// the union.
#[test]
fn the_run_command_the_python_crate_and_the_tests_share_one_build() {
    let workspace = feature_sets(&["--workspace", "-e", "normal,build,dev"]);
    for package in ["robocal", "robocal-python"] {
        let graph = feature_sets(&["-p", package, "-e", "normal,build"]);
        let differ: Vec<String> = graph
            .iter()
            .filter_map(|(krate, features)| {
                let all = workspace.get(krate)?;
                (all != features).then(|| {
                    let extra: Vec<&String> = all.difference(features).collect();
                    format!("{krate}: the tests add {extra:?}")
                })
            })
            .collect();
        assert!(
            differ.is_empty(),
            "{package} builds these crates with other features than the tests do; \
             ask for them in crates/features/Cargo.toml:\n{}",
            differ.join("\n")
        );
    }
}
