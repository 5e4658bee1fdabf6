//! The output folder as a transaction (robocal-outputs), through the real
//! binary: SIGKILL at every step of the write phase, concurrent runs,
//! names that try to leave the folder, things in the way, stale files.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

#[path = "support/binary.rs"]
mod binary;
mod support;
use binary::{robocal, stderr};
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};
use support::repo;

/// Every file of a folder and its bytes.
fn contents(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .map(|rd| {
            rd.map(|e| {
                let e = e.unwrap();
                let name = e.file_name().to_string_lossy().into_owned();
                let bytes = std::fs::read(e.path()).unwrap_or_default();
                (name, bytes)
            })
            .collect()
        })
        .unwrap_or_default()
}

/// sha256 in lower-case hex, as the manifest records.
fn sha256(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The manifest lists exactly the outputs present, with their hashes.
fn assert_manifest_matches(dir: &Path) {
    let files = contents(dir);
    let manifest: serde_json::Value =
        serde_json::from_slice(&files[".robocal-manifest.json"]).unwrap();
    let written = manifest["written"].as_object().unwrap();
    let outputs: Vec<&String> = files
        .keys()
        .filter(|n| !n.starts_with(".robocal"))
        .collect();
    assert_eq!(written.len(), outputs.len(), "{written:?} vs {outputs:?}");
    for name in outputs {
        assert_eq!(written[name], sha256(&files[name]), "{name}");
    }
}

fn run(config: &str, out: &Path, env: &[(&str, &str)]) -> std::process::Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_robocal"));
    cmd.args(["run", config, "--out", out.to_str().unwrap(), "--quiet"])
        .current_dir(repo());
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.output().unwrap()
}

/// Starts a run that stops at write step `step` (for `pause_ms`, or until
/// killed) and returns once it says so, with the rest of its stderr.
fn paused_for(
    config: &str,
    out: &Path,
    step: usize,
    pause_ms: Option<u64>,
) -> (std::process::Child, BufReader<std::process::ChildStderr>) {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_robocal"));
    cmd.args(["run", config, "--out", out.to_str().unwrap(), "--quiet"])
        .current_dir(repo())
        .env("ROBOCAL_TEST_PAUSE_AT", step.to_string())
        .stderr(Stdio::piped())
        .stdout(Stdio::null());
    if let Some(ms) = pause_ms {
        cmd.env("ROBOCAL_TEST_PAUSE_MS", ms.to_string());
    }
    let mut child = cmd.spawn().unwrap();
    let mut err = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    loop {
        line.clear();
        assert!(
            err.read_line(&mut line).unwrap() > 0,
            "the run ended before step {step}"
        );
        if line.contains(&format!("paused at write step {step}")) {
            break;
        }
    }
    (child, err)
}

/// A run stopped at write step `step` until killed.
fn paused(config: &str, out: &Path, step: usize) -> std::process::Child {
    paused_for(config, out, step, None).0
}

/// Sends `signal` (`-KILL`, `-INT`) to a child.
fn send(child: &std::process::Child, signal: &str) {
    let s = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(s.success());
}

fn kill9(child: &mut std::process::Child) {
    send(child, "-KILL");
    child.wait().unwrap();
}

/// The outputs of puma-tool.yaml (the run the tests interrupt), for
/// comparison; timing.json aside, they are the same on every run.
fn new_outputs(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let reference = dir.join("reference");
    assert!(run("configs/puma-tool.yaml", &reference, &[])
        .status
        .success());
    contents(&reference)
}

/// SIGKILL at each of the 26 steps of the write phase (6 outputs and the
/// manifest: lock, clean-up, 7 temporaries created, 7 written, journal,
/// 7 renames, withdrawals, journal removed), each followed by a rerun.
#[test]
fn sigkill_at_every_step_of_the_write_phase_loses_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let new = new_outputs(dir.path());
    for step in 1..=26 {
        let out = dir.path().join(format!("o{step}"));
        assert!(run("configs/puma.yaml", &out, &[]).status.success());
        let old = contents(&out);
        let mut child = paused("configs/puma-tool.yaml", &out, step);
        kill9(&mut child);
        let now = contents(&out);
        let journal = now.contains_key(".robocal-journal.json");
        let mut from_new = 0;
        let mut from_old = 0;
        for (name, bytes) in &now {
            if name.starts_with(".robocal") {
                continue;
            }
            if name == "timing.json" {
                let t: serde_json::Value = serde_json::from_slice(bytes).unwrap();
                assert!(
                    t["total_s"].is_number(),
                    "step {step}: timing.json is whole"
                );
                continue;
            }
            if Some(bytes) == old.get(name) {
                from_old += 1;
            } else if Some(bytes) == new.get(name) {
                from_new += 1;
            } else {
                panic!("step {step}: {name} is neither its old nor its new version");
            }
        }
        assert!(
            journal || from_new == 0 || from_old == 0,
            "step {step}: a mixed set ({from_old} old, {from_new} new) without a journal"
        );
        // The rerun: no --force, its own complete set, nothing left over.
        let again = run("configs/puma-tool.yaml", &out, &[]);
        assert!(again.status.success(), "step {step}: {}", stderr(&again));
        let after = contents(&out);
        let mut names: Vec<&str> = after.keys().map(String::as_str).collect();
        names.sort_unstable();
        assert_eq!(
            names,
            [
                ".robocal-lock",
                ".robocal-manifest.json",
                "calibration.json",
                "puma560_calibrated.urdf",
                "report.html",
                "report.json",
                "residuals.csv",
                "timing.json"
            ],
            "step {step}"
        );
        for name in [
            "puma560_calibrated.urdf",
            "report.json",
            "calibration.json",
            "residuals.csv",
        ] {
            assert_eq!(after[name], new[name], "step {step}: {name}");
        }
        assert_manifest_matches(&out);
    }
}

/// Ctrl-C (SIGINT) before the commit point abandons the write (exit 130,
/// the folder as it was, no temporary left); after it, the run finishes
/// with its complete set (exit 0), since its outputs are already decided.
#[test]
fn ctrl_c_before_the_commit_abandons_after_it_finishes() {
    let dir = tempfile::tempdir().unwrap();
    let new = new_outputs(dir.path());
    // 6 outputs and the manifest: step 3 is the first temporary created,
    // 12 the third written, 17 the journal written (the commit), 20 the
    // third rename.
    for (step, committed) in [(3, false), (12, false), (17, true), (20, true)] {
        let out = dir.path().join(format!("o{step}"));
        assert!(run("configs/puma.yaml", &out, &[]).status.success());
        let old = contents(&out);
        let (mut child, mut err) = paused_for("configs/puma-tool.yaml", &out, step, Some(1500));
        send(&child, "-INT");
        let mut rest = String::new();
        std::io::Read::read_to_string(&mut err, &mut rest).unwrap();
        let code = child.wait().unwrap().code();
        let now = contents(&out);
        assert!(
            now.keys().all(|k| !k.starts_with(".robocal-tmp.")),
            "step {step}: a temporary is left: {:?}",
            now.keys()
        );
        assert!(!now.contains_key(".robocal-journal.json"), "step {step}");
        if committed {
            assert_eq!(code, Some(0), "step {step}: {rest}");
            assert!(
                rest.contains("after the outputs were committed"),
                "step {step}: {rest}"
            );
            for name in [
                "puma560_calibrated.urdf",
                "report.json",
                "calibration.json",
                "residuals.csv",
            ] {
                assert_eq!(now[name], new[name], "step {step}: {name}");
            }
            assert_manifest_matches(&out);
        } else {
            assert_eq!(code, Some(130), "step {step}: {rest}");
            assert!(
                rest.contains("no output was written"),
                "step {step}: {rest}"
            );
            assert_eq!(now, old, "step {step}: the folder changed");
        }
    }
}

/// Runs into one folder at once: each ends as a complete run or a clean
/// refusal, and the folder holds one run's set, matching its manifest.
#[test]
fn concurrent_runs_into_one_folder_never_mix() {
    let dir = tempfile::tempdir().unwrap();
    let mut reference = BTreeMap::new();
    for config in ["configs/puma.yaml", "configs/puma-tool.yaml"] {
        let r = dir.path().join(config.replace('/', "_"));
        assert!(run(config, &r, &[]).status.success());
        reference.insert(config, contents(&r));
    }
    for n in [2, 6] {
        let out = dir.path().join(format!("shared{n}"));
        let children: Vec<std::process::Child> = (0..n)
            .map(|k| {
                let config = if k % 2 == 0 {
                    "configs/puma.yaml"
                } else {
                    "configs/puma-tool.yaml"
                };
                Command::new(env!("CARGO_BIN_EXE_robocal"))
                    .args(["run", config, "--out", out.to_str().unwrap(), "--quiet"])
                    .current_dir(repo())
                    .stderr(Stdio::piped())
                    .spawn()
                    .unwrap()
            })
            .collect();
        for c in children {
            let o = c.wait_with_output().unwrap();
            match o.status.code() {
                Some(0) => {}
                Some(2) => assert!(stderr(&o).contains("another robocal run"), "{}", stderr(&o)),
                other => panic!("{n} runs: exit {other:?}: {}", stderr(&o)),
            }
        }
        let files = contents(&out);
        let from = reference
            .values()
            .find(|r| r["report.json"] == files["report.json"])
            .expect("report.json is one of the runs'");
        for name in ["puma560_calibrated.urdf", "residuals.csv"] {
            assert_eq!(files[name], from[name], "{n} runs: {name} from another run");
        }
        assert!(files
            .keys()
            .all(|k| !k.starts_with(".robocal-tmp.") && k != ".robocal-journal.json"));
        assert_manifest_matches(&out);
    }
}

/// Two configurations with their own report names share a folder: the
/// second run's calibration supersedes the first's, so the first's report
/// and URDF (derived from a calibration no longer there) are withdrawn, and
/// every file left is recorded as derived from the calibration beside it.
#[test]
fn a_second_calibration_in_one_folder_withdraws_the_firsts_files() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let mut stdout = String::new();
    for (k, config) in ["puma.yaml", "puma-tool.yaml"].iter().enumerate() {
        let text = std::fs::read_to_string(repo().join("configs").join(config))
            .unwrap()
            .replace(
                "../robots/",
                &format!("{}/", repo().join("robots").display()),
            )
            + &format!("\noutput: {{report: r{k}.json, urdf: u{k}.urdf}}\n");
        let path = dir.path().join(config);
        std::fs::write(&path, text).unwrap();
        let o = robocal(&[
            "run",
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    }
    assert_manifest_matches(&out);
    binary::assert_one_calibration(&out);
    let files = contents(&out);
    for name in ["r1.json", "u1.urdf"] {
        assert!(files.contains_key(name), "{name}");
    }
    for name in ["r0.json", "u0.urdf"] {
        assert!(!files.contains_key(name), "{name} stayed");
        assert!(
            stdout.contains(&format!("removed {}", out.join(name).display())),
            "{stdout}"
        );
    }
}

/// A second run waits for the first's lock, then refuses, naming the folder.
#[test]
fn a_held_folder_is_refused_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let mut holder = paused("configs/puma.yaml", &out, 1);
    let second = run("configs/puma-tool.yaml", &out, &[]);
    assert_eq!(second.status.code(), Some(2), "{}", stderr(&second));
    let e = stderr(&second);
    assert!(
        e.contains("another robocal run") && e.contains(out.to_str().unwrap()),
        "{e}"
    );
    // Another folder is not blocked meanwhile.
    assert!(
        run("configs/puma-tool.yaml", &dir.path().join("other"), &[])
            .status
            .success()
    );
    kill9(&mut holder);
    assert!(run("configs/puma-tool.yaml", &out, &[]).status.success());
    assert_manifest_matches(&out);
}

/// Output names that leave the folder are configuration errors: nothing is
/// written, inside or outside.
#[test]
fn output_names_cannot_leave_the_folder() {
    let dir = tempfile::tempdir().unwrap();
    let base = std::fs::read_to_string(repo().join("configs/puma.yaml"))
        .unwrap()
        .replace(
            "../robots/",
            &format!("{}/", repo().join("robots").display()),
        );
    let victim = dir.path().join("notes.txt");
    std::fs::write(&victim, "mine\n").unwrap();
    for (key, name) in [
        ("report", "../notes.txt"),
        ("report", "../escaped.json"),
        ("report", "\"\""),
        ("report", "sub/"),
        ("urdf", "/tmp/robocal-escaped.urdf"),
        ("urdf", "sub/u.urdf"),
        ("report", ".robocal-journal.json"),
        ("urdf", "residuals.csv"),
    ] {
        let cfg = dir.path().join("c.yaml");
        std::fs::write(&cfg, format!("{base}\noutput: {{{key}: {name}}}\n")).unwrap();
        let out = dir.path().join("out");
        let o = robocal(&["run", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", stderr(&o));
        assert!(
            stderr(&o).contains(&format!("output.{key}")),
            "{name}: {}",
            stderr(&o)
        );
        assert!(!out.exists(), "{name}: wrote the output folder");
        let mut left: Vec<String> = contents(dir.path()).into_keys().collect();
        left.sort();
        assert_eq!(left, ["c.yaml", "notes.txt"], "{name}");
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "mine\n");
        assert!(!Path::new("/tmp/robocal-escaped.urdf").exists());
    }
}

/// Things in the way of robocal's own files refuse the run before any
/// computation, and change nothing; stale temporaries of killed runs go.
#[test]
fn things_in_the_way_and_stale_temporaries() {
    let dir = tempfile::tempdir().unwrap();
    for own in [
        ".robocal-manifest.json",
        ".robocal-lock",
        ".robocal-journal.json",
    ] {
        let out = dir.path().join(own.trim_start_matches('.'));
        std::fs::create_dir_all(out.join(own)).unwrap();
        let o = run("configs/puma.yaml", &out, &[]);
        assert_eq!(o.status.code(), Some(2), "{own}: {}", stderr(&o));
        assert!(stderr(&o).contains("is a folder"), "{own}: {}", stderr(&o));
        let left: Vec<String> = contents(&out).into_keys().collect();
        assert_eq!(left, [own], "{own}: wrote something");
    }
    let out = dir.path().join("stale");
    assert!(run("configs/puma.yaml", &out, &[]).status.success());
    for stale in [".robocal-tmp.4242.report.json", ".report.json.tmp-4242"] {
        std::fs::write(out.join(stale), "half a file").unwrap();
    }
    assert!(run("configs/puma.yaml", &out, &[]).status.success());
    assert!(
        contents(&out).keys().all(|k| !k.contains("tmp")),
        "{:?}",
        contents(&out).keys()
    );
    assert_manifest_matches(&out);
}

/// The same configuration gives the same report from any working folder
/// and with a relative or an absolute --out.
#[test]
fn the_report_does_not_depend_on_the_working_folder() {
    let dir = tempfile::tempdir().unwrap();
    let abs = dir.path().join("abs");
    let a = Command::new(env!("CARGO_BIN_EXE_robocal"))
        .args([
            "run",
            repo().join("configs/ur10-mocap.yaml").to_str().unwrap(),
            "--out",
            abs.to_str().unwrap(),
            "-q",
        ])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(a.status.success(), "{}", stderr(&a));
    let rel_dir = dir.path().join("rel");
    std::fs::create_dir(&rel_dir).unwrap();
    let b = Command::new(env!("CARGO_BIN_EXE_robocal"))
        .args([
            "run",
            "ur10-mocap.yaml",
            "--out",
            rel_dir.to_str().unwrap(),
            "-q",
        ])
        .current_dir(repo().join("configs"))
        .output()
        .unwrap();
    assert!(b.status.success(), "{}", stderr(&b));
    let ra = std::fs::read(abs.join("report.json")).unwrap();
    let rb = std::fs::read(rel_dir.join("report.json")).unwrap();
    assert!(ra == rb, "report.json differs with the working folder");
    let text = String::from_utf8(ra).unwrap();
    assert!(
        !text.contains(dir.path().to_str().unwrap()) && !text.contains(repo().to_str().unwrap())
    );
}
