//! `robocal plan` through the real binary: a plan that feeds a run, and
//! the bad inputs of planning, each with a clear message, exit code 2 and
//! nothing written.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

mod support;
use std::path::Path;
use std::process::Command;
#[path = "support/binary.rs"]
mod binary;
use binary::{robocal, stderr, stdout};
use support::repo;

/// configs/ur5e-sim.yaml planned (20 poses), then simulated at the planned
/// configurations by `poses_file`: the run succeeds, the report names the
/// file, and the covariance predicts at the declared noise what the plan did.
#[test]
fn a_planned_poses_file_feeds_a_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("plan");
    let o = robocal(&[
        "plan",
        repo().join("configs/ur5e-sim.yaml").to_str().unwrap(),
        "--poses",
        "20",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = stdout(&o);
    for w in [
        "predicted validation RMS, mm",
        "O3 (min singular value)",
        "no model of the robot's body",
        "random poses needed",
    ] {
        assert!(s.contains(w), "{w}: {s}");
    }
    let csv = std::fs::read_to_string(out.join("poses.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "joint_1,joint_2,joint_3,joint_4,joint_5,joint_6"
    );
    assert_eq!(lines.count(), 20);
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("plan.json")).unwrap()).unwrap();
    let planned = plan["planned"]["predicted_validation_rms_m"]
        .as_f64()
        .unwrap();
    let random = plan["random_median"]["predicted_validation_rms_m"]
        .as_f64()
        .unwrap();
    assert!(planned < random, "{planned} vs {random}");
    assert_eq!(plan["poses"], 20);
    assert!(plan["caution"].as_str().unwrap().contains("own planner"));
    // The run, at the planned configurations.
    let config = std::fs::read_to_string(repo().join("configs/ur5e-sim.yaml"))
        .unwrap()
        .replace("../robots", &repo().join("robots").display().to_string())
        .replace("poses: 60", "poses_file: plan/poses.csv");
    std::fs::write(dir.path().join("run.yaml"), config).unwrap();
    let run_out = dir.path().join("run");
    let o = robocal(&[
        "run",
        dir.path().join("run.yaml").to_str().unwrap(),
        "--out",
        run_out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run_out.join("report.json")).unwrap())
            .unwrap();
    let source = &report["measurement"]["source"];
    assert_eq!(source["poses_per_batch"], 20);
    assert!(source["poses_file"]
        .as_str()
        .unwrap()
        .ends_with("plan/poses.csv"));
    let declared = report["uncertainty"]["predicted_validation_rms_declared_m"]
        .as_f64()
        .unwrap();
    assert!(
        (declared / planned - 1.0).abs() < 0.1,
        "{declared} vs {planned}"
    );
}

use support::TWO_JOINT_URDF as URDF;

fn config(identify: &str, plan: &str) -> String {
    format!(
        "robot: {{urdf: robot.urdf}}\nparameters: {{identify: [{identify}]}}\nmeasurements:\n  type: position\n  noise: {{position: 0.01 mm}}\n  source: {{simulate: {{seed: 1, poses: 10}}}}\n{plan}"
    )
}

/// Runs `robocal plan c.yaml ARGS --out out` in a folder holding the robot,
/// the configuration and `p.csv`.
fn plan_in(dir: &Path, config: &str, csv: &str, args: &[&str]) -> std::process::Output {
    std::fs::write(dir.join("robot.urdf"), URDF).unwrap();
    std::fs::write(dir.join("c.yaml"), config).unwrap();
    std::fs::write(dir.join("p.csv"), csv).unwrap();
    let mut all = vec!["plan", "c.yaml", "--out", "out"];
    all.extend_from_slice(args);
    Command::new(env!("CARGO_BIN_EXE_robocal"))
        .args(&all)
        .current_dir(dir)
        .output()
        .unwrap()
}

/// A bad input: its name, configuration, p.csv, arguments and the words of its message.
type Case<'a> = (&'a str, String, &'a str, Vec<&'a str>, Vec<&'a str>);

#[test]
fn bad_plan_inputs_fail_clearly_and_leave_nothing() {
    let theta = "joints.theta";
    let cases: Vec<Case> = vec![
        ("no --poses nor --target-rms", config(theta, ""), "", vec![], vec!["--poses"]),
        ("both --poses and --target-rms", config(theta, ""), "", vec!["--poses", "5", "--target-rms", "1mm"], vec!["cannot be used with"]),
        ("--poses 0", config(theta, ""), "", vec!["--poses", "0"], vec!["--poses must be at least 1"]),
        ("--target-rms without a unit", config(theta, ""), "", vec!["--target-rms", "0.02"], vec!["--target-rms 0.02", "give the unit"]),
        ("--target-rms not a length", config(theta, ""), "", vec!["--target-rms", "2deg"], vec!["--target-rms 2deg", "expected a length"]),
        ("--target-rms of words", config(theta, ""), "", vec!["--target-rms", "fast"], vec!["--target-rms fast"]),
        ("--target-rms negative", config(theta, ""), "", vec!["--target-rms", "-1mm"], vec!["positive length"]),
        ("--candidates 0", config(theta, ""), "", vec!["--poses", "3", "--candidates", "0"], vec!["--candidates must be between 1 and 100000"]),
        ("unknown plan key", config(theta, "plan: {colour: red}\n"), "", vec!["--poses", "3"], vec!["c.yaml", "unknown field `colour`"]),
        ("volume box and sphere", config(theta, "plan: {volume: {box: {min: 0 0 0, max: 1 1 1}, sphere: {center: 0 0 0, radius: 1}}}\n"), "", vec!["--poses", "3"], vec!["c.yaml", "plan.volume", "exactly one of"]),
        ("box corners swapped", config(theta, "plan: {volume: {box: {min: 1 0 0, max: 0 1 1}}}\n"), "", vec!["--poses", "3"], vec!["c.yaml", "plan.volume.box", "must be below"]),
        ("sphere of radius 0", config(theta, "plan: {volume: {sphere: {center: 0 0 0, radius: 0 mm}}}\n"), "", vec!["--poses", "3"], vec!["plan.volume.sphere.radius", "positive"]),
        ("negative joint margin", config(theta, "plan: {joint_margin: -5 deg}\n"), "", vec!["--poses", "3"], vec!["c.yaml", "plan.joint_margin", "negative"]),
        ("a margin that eats the range", config(theta, "plan: {joint_margin: 3.1 rad}\n"), "", vec!["--poses", "3"], vec!["plan.joint_margin", "leaves no range of joint 'j1'"]),
        ("a margin in metres", config(theta, "plan: {joint_margin: 5 mm}\n"), "", vec!["--poses", "3"], vec!["plan.joint_margin", "expected an angle"]),
        ("min singular value of -1", config(theta, "plan: {min_singular_value: -1}\n"), "", vec!["--poses", "3"], vec!["plan.min_singular_value", "positive"]),
        ("every candidate out of the volume", config(theta, "plan: {volume: {sphere: {center: 10 10 10, radius: 1 mm}}}\n"), "", vec!["--poses", "3"], vec!["c.yaml", "no candidate satisfies", "working volume 1000"]),
        ("a floor above the robot", config(theta, "plan: {floor: 2 m}\n"), "", vec!["--poses", "3"], vec!["no candidate satisfies", "floor"]),
        ("too few poses for the unknowns", config("joints", ""), "", vec!["--poses", "1"], vec!["c.yaml", "plan at least"]),
        ("candidates file missing", config(theta, "plan: {candidates: nowhere.csv}\n"), "", vec!["--poses", "3"], vec!["nowhere.csv", "plan.candidates"]),
        ("candidate outside the limits", config(theta, "plan: {candidates: p.csv}\n"), "j1,j2\n0,0\n3.5,0\n", vec!["--poses", "1"], vec!["p.csv", "line 3", "joint 'j1' = 3.5 rad", "outside its URDF limits"]),
        ("candidate file with a stray column", config(theta, "plan: {candidates: p.csv}\n"), "j1,j2,j3\n0,0,0\n", vec!["--poses", "1"], vec!["p.csv", "column 'j3'"]),
        ("candidate file without a joint", config(theta, "plan: {candidates: p.csv}\n"), "j1\n0\n", vec!["--poses", "1"], vec!["p.csv", "no column for joint 'j2'"]),
        ("candidate NaN", config(theta, "plan: {candidates: p.csv}\n"), "j1,j2\n0,NaN\n", vec!["--poses", "1"], vec!["p.csv", "line 2", "'j2'"]),
        ("more poses than candidates", config(theta, "plan: {candidates: p.csv}\n"), "j1,j2\n0,0\n1,1\n-1,0.5\n", vec!["--poses", "5"], vec!["5 poses asked for", "only 3 candidate"]),
        ("more poses than feasible candidates", config(theta, "plan: {candidates: p.csv, volume: {box: {min: 0 0 -1, max: 1 1 1}}}\n"), "j1,j2\n0,0\n3,0\n-1,0.5\n", vec!["--poses", "2"], vec!["2 poses asked for, but only 1 of the 3 candidates satisfy the constraints", "working volume 2"]),
        ("2 000 poses", config(theta, ""), "", vec!["--poses", "2000", "--candidates", "3000"], vec!["2000 poses asked for", "at most 1000"]),
        ("--candidates with a candidates file", config(theta, "plan: {candidates: p.csv}\n"), "j1,j2\n0,0\n1,1\n-1,0.5\n", vec!["--poses", "2", "--candidates", "50"], vec!["--candidates", "c.yaml", "plan.candidates lists the candidates"]),
    ];
    let mut missing = Vec::new();
    for (name, config, csv, args, words) in cases {
        let dir = tempfile::tempdir().unwrap();
        let o = plan_in(dir.path(), &config, csv, &args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(!err.contains("panicked"), "{name}: {err}");
        for w in words {
            if !err.contains(w) {
                missing.push(format!("{name}: expected '{w}' in: {err}"));
            }
        }
        assert!(
            !dir.path().join("out").exists(),
            "{name}: output left behind"
        );
        assert_eq!(
            std::fs::read_to_string(dir.path().join("c.yaml")).unwrap(),
            config
        );
    }
    assert!(missing.is_empty(), "{}", missing.join("\n"));
}

/// A target the candidates cannot reach is reported as not met, with the
/// plan written and exit 3 (quickly: K stops at the candidates); a run does
/// not read `plan:`.
#[test]
fn an_unreachable_target_is_reported_and_runs_ignore_plan() {
    let dir = tempfile::tempdir().unwrap();
    let o = plan_in(
        dir.path(),
        &config("joints.theta", ""),
        "",
        &["--target-rms", "1e-9mm", "--candidates", "40"],
    );
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("not met even with 40 poses"),
        "{}",
        stderr(&o)
    );
    let s = stdout(&o);
    assert!(
        s.contains("target 0.0000 mm: not met even with 40 poses"),
        "{s}"
    );
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("out/plan.json")).unwrap())
            .unwrap();
    assert_eq!(plan["target"]["met"], false);
    let with_plan = config(
        "joints.theta",
        "plan: {candidates: nowhere.csv, joint_margin: 3.1 rad}\n",
    );
    std::fs::write(dir.path().join("r.yaml"), with_plan).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_robocal"))
        .args(["run", "r.yaml", "--out", "run", "-q"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
}

/// Candidates all alike identify less than random poses of the working
/// range: the plan says which unknowns they miss.
#[test]
fn degenerate_candidates_are_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    let csv = format!("j1,j2\n{}", "0.3,0.7\n".repeat(20));
    let o = plan_in(
        dir.path(),
        &config("joints", "plan: {candidates: p.csv, clearance: 5 mm}\n"),
        &csv,
        &["--poses", "10"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("out/plan.json")).unwrap())
            .unwrap();
    let findings = plan["findings"].as_array().unwrap();
    assert_eq!(findings.len(), 2, "{findings:?}");
    let kinds: Vec<(&str, &str)> = findings
        .iter()
        .map(|f| (f["kind"].as_str().unwrap(), f["severity"].as_str().unwrap()))
        .collect();
    assert_eq!(
        kinds,
        [("no_effect", "note"), ("candidates_miss", "warning")]
    );
    assert_eq!(findings[0]["key"], "plan.clearance");
    assert!(findings[1]["missing"]
        .as_array()
        .is_some_and(|m| !m.is_empty()));
    // The summary shows every finding's message.
    let s = stdout(&o);
    for f in findings {
        assert!(s.contains(f["message"].as_str().unwrap()), "{s}");
    }
}
