//! `robocal run`'s outputs as a user and a script see them: report.json is
//! the library's report, residuals.csv has a row per reading, `--quiet` and
//! `--json` for scripts, progress bars only on a terminal, and a poor
//! compensation exits 3.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

#[path = "support/binary.rs"]
mod binary;
mod support;
use binary::{robocal, stderr, stdout};
use std::path::Path;
use support::repo;

fn run_into(config: &str, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["run", config, "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    robocal(&args)
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// report.json is the library's report (what the `calibrate` example
/// prints), with only the files it names added.
#[test]
fn report_json_is_the_library_report() {
    let dir = tempfile::tempdir().unwrap();
    for config in ["configs/puma.yaml", "configs/ur10-mocap.yaml"] {
        let out = dir.path().join(config.replace('/', "_"));
        let o = run_into(config, &out, &[]);
        assert!(o.status.success(), "{}", stderr(&o));
        let mut written = json(&out.join("report.json"));
        let outputs = written.as_object_mut().unwrap().remove("outputs").unwrap();
        assert!(outputs["report"].as_str().unwrap().ends_with("report.json"));
        let library = robocal_pipeline::calibrate(&repo().join(config), &robocal_pipeline::Silent)
            .unwrap()
            .report;
        let mut library: serde_json::Value = serde_json::to_value(&library).unwrap();
        library.as_object_mut().unwrap().remove("outputs");
        // Paths aside: the binary ran from the root with a relative path.
        for key in [
            "/inputs/config/path",
            "/inputs/urdf/path",
            "/measurement/source/path",
        ] {
            if let (Some(w), Some(l)) = (written.pointer(key), library.pointer_mut(key)) {
                assert!(
                    l.as_str().unwrap().ends_with(w.as_str().unwrap()),
                    "{key}: {l} vs {w}"
                );
                *l = w.clone();
            }
        }
        assert_eq!(written, library, "{config}");
    }
}

/// One row per reading of the fit and validation sets, each row's errors
/// the distances between its own columns.
#[test]
fn residuals_csv_has_a_row_per_reading() {
    let dir = tempfile::tempdir().unwrap();
    for (config, fit, validation) in [
        ("configs/puma.yaml", 40, 100),
        ("configs/ur10-mocap.yaml", 23, 23),
        ("configs/tiago-mocap-3markers.yaml", 34 * 3, 34 * 3),
    ] {
        let out = dir.path().join(config.replace('/', "_"));
        let o = run_into(config, &out, &["--allow-poor"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let text = std::fs::read_to_string(out.join("residuals.csv")).unwrap();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        assert_eq!(header[0], "set");
        let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
        let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
        let count = |set: &str| rows.iter().filter(|r| r[0] == set).count();
        assert_eq!(count("fit"), fit, "{config}");
        assert_eq!(count("validation"), validation, "{config}");
        let num = |r: &Vec<&str>, name: &str| r[col(name)].parse::<f64>().unwrap();
        for r in &rows {
            assert_eq!(r.len(), header.len());
            for (what, err) in [("before", "error_before_m"), ("after", "error_after_m")] {
                let d: f64 = ["x", "y", "z"]
                    .iter()
                    .map(|c| {
                        (num(r, &format!("measured_{c}_m")) - num(r, &format!("{what}_{c}_m")))
                            .powi(2)
                    })
                    .sum::<f64>()
                    .sqrt();
                assert!(
                    (d - num(r, err)).abs() <= 1e-12 * (1.0 + d),
                    "{config}: {r:?}"
                );
            }
            if r[0] == "fit" {
                assert!((0.0..=1.0).contains(&num(r, "weight")));
            }
        }
        // The validation rows' RMS is the report's validation RMS.
        let report = json(&out.join("report.json"));
        let held: Vec<f64> = rows
            .iter()
            .filter(|r| r[0] == "validation")
            .map(|r| num(r, "error_after_m"))
            .collect();
        let rms = (held.iter().map(|e| e * e).sum::<f64>() / held.len() as f64).sqrt();
        let reported = report["validation"]["rms_after_m"].as_f64().unwrap();
        assert!(
            (rms - reported).abs() < 1e-12,
            "{config}: {rms} vs {reported}"
        );
    }
}

#[test]
fn quiet_and_json_serve_scripts() {
    let dir = tempfile::tempdir().unwrap();
    let quiet = run_into("configs/puma.yaml", &dir.path().join("q"), &["--quiet"]);
    assert!(quiet.status.success(), "{}", stderr(&quiet));
    assert!(quiet.stdout.is_empty(), "{}", stdout(&quiet));
    assert!(dir.path().join("q/report.json").exists());
    let out = dir.path().join("j");
    let j = run_into("configs/puma.yaml", &out, &["--json"]);
    assert!(j.status.success(), "{}", stderr(&j));
    let printed: serde_json::Value = serde_json::from_slice(&j.stdout).unwrap();
    assert_eq!(printed, json(&out.join("report.json")));
    // The summary's findings still reach the user, on stderr: one line a
    // finding, each with its message, and nothing else.
    let findings_on_stderr = |err: &str, report: &serde_json::Value| {
        let findings = report["findings"].as_array().unwrap();
        assert!(!findings.is_empty());
        assert_eq!(err.lines().count(), findings.len(), "{err}");
        for (line, f) in err.lines().zip(findings) {
            let severity = f["severity"].as_str().unwrap();
            assert!(["note", "warning"].contains(&severity));
            assert!(line.contains(f["message"].as_str().unwrap()), "{line}");
        }
        findings.clone()
    };
    let findings = findings_on_stderr(&stderr(&j), &printed);
    assert!(findings.iter().any(|f| f["kind"] == "weak"));
    // Without the summary, its notes go to stderr too.
    let noted = run_into(
        "configs/tiago-mocap.yaml",
        &dir.path().join("t"),
        &["--quiet"],
    );
    assert!(noted.status.success(), "{}", stderr(&noted));
    assert!(noted.stdout.is_empty());
    let findings = findings_on_stderr(&stderr(&noted), &json(&dir.path().join("t/report.json")));
    let limits = findings
        .iter()
        .find(|f| f["kind"] == "outside_limits")
        .unwrap();
    assert_eq!(limits["severity"], "note");
    assert_eq!(limits["joint"], "torso_lift_joint");
    assert_eq!(limits["line"], 4);
    assert_eq!(limits["file"], "../tests/data/mocap/tiago_measurements.csv");
}

/// Runs `robocal ARGS` under a pseudo-terminal (util-linux `script`, as
/// Debian ships it); returns what the terminal showed.
fn on_a_terminal(args: &str) -> String {
    let bin = env!("CARGO_BIN_EXE_robocal");
    let out = std::process::Command::new("script")
        .args(["-q", "-e", "-c", &format!("{bin} {args}"), "/dev/null"])
        .current_dir(repo())
        .output()
        .expect("script (util-linux)");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Cross-validation folds show a bar on a terminal, and nothing when
/// stderr is a file or a pipe.
#[test]
fn progress_bars_show_on_terminals_only() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a");
    let shown = on_a_terminal(&format!(
        "run configs/tiago-mocap.yaml --out {}",
        a.display()
    ));
    assert!(shown.contains("leave-one-out folds"), "{shown}");
    assert!(shown.contains("/34"), "{shown}");
    let piped = run_into("configs/tiago-mocap.yaml", &dir.path().join("b"), &[]);
    assert!(piped.status.success());
    assert!(!stderr(&piped).contains("folds"), "{}", stderr(&piped));
    assert!(!stdout(&piped).contains("/34"), "{}", stdout(&piped));
    // --quiet on a terminal: no bars either.
    let c = dir.path().join("c");
    let quiet = on_a_terminal(&format!(
        "run configs/tiago-mocap.yaml --quiet --out {}",
        c.display()
    ));
    assert!(!quiet.contains("folds"), "{quiet}");
}

/// A simulated robot that already is its nominal model: the compensation can
/// only make it worse, and the run says so with exit code 3.
#[test]
fn a_compensation_that_worsens_the_true_robot_exits_3() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("perfect.yaml");
    std::fs::write(
        &config,
        format!(
            "robot: {{urdf: {}}}\nparameters: {{identify: [joints.theta, joints.a]}}\nmeasurements:\n  type: position\n  point: 50 0 100 mm\n  noise: {{position: 0.05 mm}}\n  source: {{simulate: {{seed: 2, poses: 30}}}}\ncompensation:\n  targets:\n    - position: 700 200 -100 mm\n",
            repo().join("robots/puma560.urdf").display()
        ),
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = run_into(config.to_str().unwrap(), &out, &[]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("compensation makes the true robot worse"),
        "{err}"
    );
    assert!(err.contains("700.000, 200.000, -100.000"), "{err}");
    let report = json(&out.join("report.json"));
    assert_eq!(
        report["quality"]["problems"][0]["kind"],
        "compensation_worse"
    );
    assert!(!out.join("puma560_calibrated.urdf").exists());
}

#[test]
fn simulate_writes_a_measurement_file_and_its_truth() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("c.csv");
    let o = robocal(&[
        "simulate",
        "configs/panda-sim.yaml",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), 1 + 60);
    assert!(text.starts_with("joint_1,joint_2,joint_3,joint_4,joint_5,joint_6,joint_7,x1,y1,z1\n"));
    let truth = json(&dir.path().join("c.truth.json"));
    assert_eq!(truth["seed"], 7);
    assert!(truth["parameters"]["joint_2.a"].is_number());
}

/// Pose data are validated in orientation too: report.json, the summary,
/// the page and residuals.csv (whose orientation columns reproduce the
/// report's RMS, the fit's from a second formula).
#[test]
fn pose_data_are_validated_in_orientation_everywhere() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ur10");
    let o = run_into("configs/ur10-mocap.yaml", &out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let report = json(&out.join("report.json"));
    let v = &report["validation"];
    let f = |k: &str| v[k].as_f64().unwrap_or_else(|| panic!("{k}: {v}"));
    let (before, after) = (
        f("orientation_rms_before_rad"),
        f("orientation_rms_after_rad"),
    );
    // A few mrad (the capture's orientation noise), max above RMS.
    assert!(before > 1e-3 && before < 0.05 && after > 1e-3 && after < 0.05);
    assert!(f("orientation_max_before_rad") >= before && f("orientation_max_after_rad") >= after);
    let predicted = report["uncertainty"]["predicted_validation_orientation_rms_rad"]
        .as_f64()
        .unwrap();
    assert!(
        predicted > 0.5 * after && predicted < 3.0 * after,
        "{predicted} vs {after}"
    );

    let text = std::fs::read_to_string(out.join("residuals.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (set, ob, oa) = (
        col("set"),
        col("orientation_error_before_rad"),
        col("orientation_error_after_rad"),
    );
    let rms_of = |which: &str, c: usize| {
        let v: Vec<f64> = text
            .lines()
            .skip(1)
            .map(|l| l.split(',').collect::<Vec<_>>())
            .filter(|r| r[set] == which)
            .map(|r| r[c].parse::<f64>().unwrap())
            .collect();
        assert!(!v.is_empty());
        (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
    };
    assert!(lines.count() > 0);
    assert!((rms_of("validation", ob) / before - 1.0).abs() < 1e-12);
    assert!((rms_of("validation", oa) / after - 1.0).abs() < 1e-12);
    let fit = &report["fit"];
    let fit_after = fit["orientation_rms_after_rad"].as_f64().unwrap();
    assert!((rms_of("fit", oa) / fit_after - 1.0).abs() < 1e-9);
    // Held out, the orientation is predicted worse than fitted.
    assert!(after > fit_after, "{after} vs {fit_after}");

    let summary = stdout(&o);
    let line = format!(
        "validation orientation: RMS {:.4} mrad → {:.4} mrad",
        before * 1e3,
        after * 1e3
    );
    assert!(summary.contains(&line), "{summary}");
    assert!(
        summary.contains(&format!(
            "validation orientation RMS the covariance predicts: {:.4} mrad",
            predicted * 1e3
        )),
        "{summary}"
    );
    let page = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        page.contains(&format!(
            "RMS {:.4} → {:.4} mrad (predicted {:.4} mrad)",
            before * 1e3,
            after * 1e3,
            predicted * 1e3
        )),
        "page lacks the validation orientation"
    );

    // Position data have empty orientation cells and no orientation validation.
    let out = dir.path().join("puma");
    let o = run_into("configs/puma.yaml", &out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(json(&out.join("report.json"))["validation"]["orientation_rms_after_rad"].is_null());
    let text = std::fs::read_to_string(out.join("residuals.csv")).unwrap();
    assert!(text.lines().nth(1).unwrap().ends_with(",,"));
}
