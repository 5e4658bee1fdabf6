//! Files derived from a saved calibration (`robocal export`, `robocal
//! report`, `robocal compensate` writing into a run's folder) are written
//! as transactions like a run's: SIGKILL at every step of their write,
//! then the next command; the same commands beside a `robocal run` that is
//! paused or killed on the same folder; another calibration's folder. After
//! each, every file the folder's manifest records as derived is there, as
//! robocal wrote it, and derived from the calibration.json beside it.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

#[path = "support/binary.rs"]
mod binary;
mod support;
use binary::{assert_one_calibration, robocal, stderr};
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use support::repo;

/// The plain files of a folder (robocal's own files and the run's timings
/// aside) and their bytes.
fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap())
        .filter(|e| {
            let n = e.file_name().to_string_lossy().into_owned();
            // timing.json differs on every run.
            !n.starts_with(".robocal") && n != "timing.json"
        })
        .map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            (name, std::fs::read(e.path()).unwrap())
        })
        .collect()
}

/// Two folders' files are the same, or the names that differ are shown.
fn assert_same(a: &BTreeMap<String, Vec<u8>>, b: &BTreeMap<String, Vec<u8>>, what: &str) {
    let differ: Vec<&String> = a
        .keys()
        .chain(b.keys())
        .filter(|k| a.get(*k) != b.get(*k))
        .collect();
    assert!(differ.is_empty(), "{what}: {differ:?} differ");
}

fn text(p: &Path) -> String {
    p.to_str().unwrap().to_string()
}

/// A target file for compensate, in the PUMA's base frame (m).
fn targets(dir: &Path) -> PathBuf {
    let t = dir.join("targets.csv");
    std::fs::write(&t, "x,y,z\n0.5,0.1,0.2\n0.55,-0.1,0.1\n0.45,0.2,0.3\n").unwrap();
    t
}

/// The three derived commands on the run folder `out`, as arguments.
fn commands(out: &Path, targets: &Path) -> Vec<(&'static str, Vec<String>)> {
    vec![
        (
            "export",
            vec!["export".into(), text(out), "--format".into(), "dh".into()],
        ),
        ("report", vec!["report".into(), text(out)]),
        (
            "compensate",
            vec![
                "compensate".into(),
                "--calibration".into(),
                text(out),
                "--targets".into(),
                text(targets),
                "-o".into(),
                text(&out.join("program.csv")),
            ],
        ),
    ]
}

fn run(config: &str, out: &Path) -> std::process::Output {
    robocal(&["run", config, "--out", &text(out), "--quiet"])
}

/// Starts `robocal ARGS` stopped at write step `step` (for `pause_ms`, or
/// until killed); returns once it says so.
fn paused(args: &[String], step: usize, pause_ms: Option<u64>) -> Child {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_robocal"));
    cmd.args(args)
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
            "{args:?} ended before step {step}"
        );
        if line.contains(&format!("paused at write step {step}")) {
            break;
        }
    }
    // Keep draining stderr, so the child never blocks on a full pipe.
    std::thread::spawn(move || std::io::copy(&mut err, &mut std::io::sink()));
    child
}

fn kill9(child: &mut Child) {
    let s = Command::new("kill")
        .args(["-KILL", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(s.success());
    child.wait().unwrap();
}

/// Each derived command killed at every step of its write (1 locked,
/// 2 recovered, then n temporaries created, n written, the journal, n
/// renames, withdrawals, done; n counts the manifest): every file is then
/// its old or its new version, and after the same command again the
/// folder holds one calibration's files, the command's among them.
#[test]
fn sigkill_at_every_step_of_a_derived_write_loses_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    assert!(run("configs/puma.yaml", &out).status.success());
    let t = targets(dir.path());
    for (name, args) in commands(&out, &t) {
        // The command's complete result, for comparison.
        let reset = || {
            // A new calibration first: the command's earlier files go.
            assert!(run("configs/puma-tool.yaml", &out).status.success());
            assert!(run("configs/puma.yaml", &out).status.success());
        };
        reset();
        let done = robocal(&args.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(done.status.success(), "{name}: {}", stderr(&done));
        let new = files(&out);
        let n = match name {
            "export" => 4,
            _ => 2,
        };
        for step in 1..=3 * n + 5 {
            reset();
            let old = files(&out);
            let mut child = paused(&args, step, None);
            kill9(&mut child);
            for (file, bytes) in files(&out) {
                assert!(
                    old.get(&file) == Some(&bytes) || new.get(&file) == Some(&bytes),
                    "{name}, step {step}: {file} is neither its old nor its new version"
                );
            }
            let again = robocal(&args.iter().map(String::as_str).collect::<Vec<_>>());
            assert!(
                again.status.success(),
                "{name}, step {step}: {}",
                stderr(&again)
            );
            assert_same(&files(&out), &new, &format!("{name}, step {step}"));
            assert!(assert_one_calibration(&out) >= 6, "{name}, step {step}");
        }
    }
}

/// The derived commands beside a run of another calibration into the same
/// folder, paused (then going on) or killed at its lock, its commit and
/// its last rename: each command ends with its files written or a clear
/// refusal, and the folder holds one calibration's files.
#[test]
fn derived_commands_beside_a_paused_or_killed_run_never_mix() {
    let dir = tempfile::tempdir().unwrap();
    let t = targets(dir.path());
    // puma-tool.yaml writes 6 outputs and the manifest: step 1 holds the
    // lock, 17 is the commit, 23 the last rename.
    for (k, (step, kill)) in [(1, false), (17, false), (23, false), (3, true), (17, true)]
        .into_iter()
        .enumerate()
    {
        for (name, args) in commands(&dir.path().join(format!("o{k}")), &t) {
            let out = dir.path().join(format!("o{k}"));
            assert!(run("configs/puma.yaml", &out).status.success());
            let run_args: Vec<String> = ["run", "configs/puma-tool.yaml", "--out", &text(&out)]
                .map(String::from)
                .to_vec();
            let mut runner = paused(&run_args, step, (!kill).then_some(1500));
            if kill {
                kill9(&mut runner);
            }
            let o = robocal(&args.iter().map(String::as_str).collect::<Vec<_>>());
            match o.status.code() {
                Some(0) => {}
                Some(2) => {
                    let e = stderr(&o);
                    assert!(
                        e.contains("another robocal run") || e.contains("changed while"),
                        "{name} beside step {step}: {e}"
                    );
                }
                c => panic!("{name} beside step {step}: exit {c:?}: {}", stderr(&o)),
            }
            // (A killed run was waited for already: wait returns its status.)
            let status = runner.wait().unwrap();
            assert!(kill || status.success(), "{name}: the run failed");
            // A killed run's commit is completed by the next command here.
            let settle = robocal(&["report", &text(&out)]);
            assert!(settle.status.success(), "{}", stderr(&settle));
            assert!(
                assert_one_calibration(&out) >= 6,
                "{name} beside step {step}"
            );
        }
    }
}

/// `robocal report` renders only the report of the calibration beside it:
/// another run's report.json and residuals.csv copied in are refused
/// (exit 2), and the run's page is left as it was.
#[test]
fn a_report_of_another_run_beside_a_calibration_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    assert!(run("configs/puma.yaml", &a).status.success());
    assert!(run("configs/puma-tool.yaml", &b).status.success());
    let page = std::fs::read(a.join("report.html")).unwrap();
    for name in ["report.json", "residuals.csv"] {
        std::fs::copy(b.join(name), a.join(name)).unwrap();
    }
    for args in [
        vec!["report".to_string(), text(&a)],
        vec![
            "report".to_string(),
            text(&a),
            "-o".into(),
            text(&a.join("page.html")),
        ],
    ] {
        let o = robocal(&args.iter().map(String::as_str).collect::<Vec<_>>());
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("disagrees"), "{}", stderr(&o));
    }
    assert_eq!(std::fs::read(a.join("report.html")).unwrap(), page);
    assert!(!a.join("page.html").exists());
    // The residuals alone of another run (same counts): refused too.
    std::fs::copy(b.join("calibration.json"), a.join("calibration.json")).unwrap();
    std::fs::copy(b.join("report.json"), a.join("report.json")).unwrap();
    let c = dir.path().join("c");
    assert!(run("configs/puma.yaml", &c).status.success());
    std::fs::copy(c.join("residuals.csv"), a.join("residuals.csv")).unwrap();
    let o = robocal(&["report", &text(&a), "-o", &text(&a.join("page.html"))]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("not from the same run"),
        "{}",
        stderr(&o)
    );
}

/// A derived file is never put beside a calibration it did not come from:
/// an export or a compensated program aimed at another run's folder is
/// refused (exit 2, naming both), and that folder is unchanged.
#[test]
fn derived_files_are_refused_beside_another_calibration() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    assert!(run("configs/puma.yaml", &a).status.success());
    assert!(run("configs/puma-tool.yaml", &b).status.success());
    let before = files(&b);
    let t = targets(dir.path());
    for args in [
        vec![
            "export",
            a.to_str().unwrap(),
            "-f",
            "dh",
            "--out",
            b.to_str().unwrap(),
        ],
        vec![
            "compensate",
            "--calibration",
            a.to_str().unwrap(),
            "--targets",
            t.to_str().unwrap(),
            "-o",
            &text(&b.join("program.csv")),
        ],
        vec![
            "report",
            a.to_str().unwrap(),
            "-o",
            &text(&b.join("a.html")),
        ],
    ] {
        let o = robocal(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains("holds another calibration") && e.contains(&text(&b)),
            "{args:?}: {e}"
        );
        assert_eq!(files(&b), before, "{args:?} changed the other folder");
    }
    // Into a folder without a calibration, or its own: written, recorded.
    let c = dir.path().join("c");
    let o = robocal(&[
        "export",
        a.to_str().unwrap(),
        "-f",
        "dh",
        "--out",
        &text(&c),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(c.join(".robocal-manifest.json")).unwrap()).unwrap();
    let sha = binary::sha256_hex(&std::fs::read(a.join("calibration.json")).unwrap());
    assert_eq!(
        manifest["from"]["calibrated_dh.yaml"]["calibration_sha256"],
        sha.as_str()
    );
    assert_eq!(manifest["from"]["calibrated_dh.yaml"]["command"], "export");
}

/// A saved calibration tampered with is refused by the commands that use
/// it (exit 2, naming the key), before anything is written: a covariance
/// no covariance can be, contradictory limits, an array of the wrong
/// length, a newer schema version, an unknown key. A byte-order mark is
/// accepted.
#[test]
fn tampered_saved_calibrations_are_refused_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let run_dir = dir.path().join("run");
    assert!(run("configs/puma-tool.yaml", &run_dir).status.success());
    let good = std::fs::read_to_string(run_dir.join("calibration.json")).unwrap();
    let t = targets(dir.path());
    type Edit = fn(&mut serde_json::Value);
    let cases: [(&str, Edit, &[&str]); 7] = [
        (
            "a link length of 1e300 m",
            |v| v["models"]["calibrated"]["rows"][0]["a"] = 1e300.into(),
            &["models.calibrated", "larger than any URDF number"],
        ),
        (
            "a revolute row made prismatic",
            |v| v["models"]["calibrated"]["rows"][1]["kind"] = "prismatic".into(),
            &["models.calibrated", "joint 'joint_2'", "kind"],
        ),
        (
            "a correlation of 10",
            |v| {
                let m = &mut v["covariance"]["matrix"];
                let c = 10.0 * (m[0][0].as_f64().unwrap() * m[1][1].as_f64().unwrap()).sqrt();
                m[0][1] = c.into();
                m[1][0] = c.into();
            },
            &["covariance", "not positive semi-definite"],
        ),
        (
            "limits swapped",
            |v| {
                let j = &mut v["chain"]["urdf_joints"][1];
                let (lo, hi) = (j["lower"].clone(), j["upper"].clone());
                j["lower"] = hi;
                j["upper"] = lo;
            },
            &["chain.urdf_joints", "lower limit"],
        ),
        (
            "an id short",
            |v| {
                v["covariance"]["ids"].as_array_mut().unwrap().pop();
            },
            &["covariance"],
        ),
        (
            "a newer version",
            |v| v["schema_version"] = 99.into(),
            &["schema_version 99"],
        ),
        (
            "an unknown key",
            |v| v["surprise"] = 1.into(),
            &["unknown key(s) surprise"],
        ),
    ];
    // Without the report beside it, each check is the calibration's own.
    std::fs::remove_file(run_dir.join("report.json")).unwrap();
    for (what, edit, words) in cases {
        let mut v: serde_json::Value = serde_json::from_str(&good).unwrap();
        edit(&mut v);
        std::fs::write(run_dir.join("calibration.json"), v.to_string()).unwrap();
        for args in [
            vec![
                "export".to_string(),
                text(&run_dir),
                "-f".into(),
                "dh".into(),
                "--out".into(),
                text(&dir.path().join("x")),
            ],
            vec![
                "compensate".to_string(),
                "--calibration".into(),
                text(&run_dir),
                "--targets".into(),
                text(&t),
                "-o".into(),
                text(&dir.path().join("x/p.csv")),
            ],
        ] {
            let o = robocal(&args.iter().map(String::as_str).collect::<Vec<_>>());
            assert_eq!(o.status.code(), Some(2), "{what}: {args:?}: {}", stderr(&o));
            let e = stderr(&o);
            assert!(e.contains("calibration.json"), "{what}: {e}");
            for w in words {
                assert!(e.contains(w), "{what}: '{w}' not in {e}");
            }
            assert!(!dir.path().join("x").exists(), "{what}: wrote output");
        }
    }
    std::fs::write(run_dir.join("calibration.json"), format!("\u{feff}{good}")).unwrap();
    let o = robocal(&[
        "export",
        &text(&run_dir),
        "-f",
        "dh",
        "--out",
        &text(&dir.path().join("x")),
    ]);
    assert!(o.status.success(), "a byte-order mark: {}", stderr(&o));
}
