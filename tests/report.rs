//! The typed report through the library alone: provenance, honest
//! compensation and parameter status, the configuration's words, and the
//! example program that prints the report.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

mod support;
use std::path::{Path, PathBuf};
use support::{repo, run_config, run_file, within_4_sigma};

use robocal_pipeline::common::Problem;
use robocal_pipeline::saved::records::SourceReport;
use robocal_pipeline::Report;
use robocal_solver::compensate::TargetFrame;
use robocal_solver::Status;

/// sha256 of a file by the system's own tool (an independent implementation).
fn sha256sum(path: &Path) -> String {
    let out = std::process::Command::new("sha256sum")
        .arg(path)
        .output()
        .expect("sha256sum (coreutils)");
    String::from_utf8_lossy(&out.stdout)
        .split_whitespace()
        .next()
        .unwrap()
        .to_string()
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// Every shipped simulated configuration: each estimated parameter within
/// 4σ of its equivalent truth, and no parameter that absorbs another is
/// called identifiable (those are `combined`, and name what they carry).
#[test]
fn simulated_configs_report_equivalent_truth_and_combined_groups() {
    for config in [
        "puma.yaml",
        "puma-tool.yaml",
        "ur5e-sim.yaml",
        "panda-sim.yaml",
        "iiwa14-sim.yaml",
    ] {
        let run = run_config(config);
        within_4_sigma(&run);
        let r = &run.report;
        for p in &r.parameters {
            assert!(
                p.truth.is_some() && p.raw_truth.is_some(),
                "{config}: {} has no truth",
                p.id
            );
            if p.status == Status::Unidentifiable {
                assert_eq!(p.truth, p.raw_truth, "{config}: {}", p.id);
            }
            if !p.absorbs.is_empty() {
                assert_eq!(p.status, Status::Combined, "{config}: {}", p.id);
            }
            if p.status == Status::Combined {
                assert!(!p.absorbs.is_empty(), "{config}: {}", p.id);
                for a in &p.absorbs {
                    let other = r.parameter(&a.id).unwrap();
                    assert_eq!(
                        other.status,
                        Status::Unidentifiable,
                        "{config}: {} absorbs {}",
                        p.id,
                        a.id
                    );
                }
            }
        }
        assert_eq!(
            r.identifiability.combined.len(),
            r.parameters
                .iter()
                .filter(|p| p.status == Status::Combined)
                .count()
        );
        match &r.measurement.source {
            SourceReport::Simulate { seed, .. } => assert!(*seed > 0, "{config}"),
            s => panic!("{config}: {s:?}"),
        }
    }
    // The redundant frames of the simulated arms are what makes groups:
    // base.y of the UR5e carries the unobservable frame.x/frame.y.
    let ur5e = run_config("ur5e-sim.yaml");
    let base_y = ur5e.report.parameter("base.y").unwrap();
    assert_eq!(base_y.status, Status::Combined);
    assert!(base_y.absorbs.iter().any(|a| a.id == "frame.y"));
    // Its raw truth is far from the estimate; the equivalent truth is not.
    let z_raw = (base_y.estimate - base_y.raw_truth.unwrap()) / base_y.std.unwrap();
    assert!(z_raw.abs() > 10.0, "{z_raw}");
    let z = (base_y.estimate - base_y.truth.unwrap()) / base_y.std.unwrap();
    assert!(z.abs() < 4.0, "{z}");
}

/// A measurement file: provenance of the file, no truth anywhere, and a
/// compensation that reports only what the identified model knows.
#[test]
fn file_runs_say_what_they_read_and_claim_no_truth() {
    let dir = tempfile::tempdir().unwrap();
    let original = std::fs::read_to_string(repo().join("configs/ur10-mocap.yaml")).unwrap();
    let data = repo().join("tests/data/mocap/ur10_measurements.csv");
    let urdf = repo().join("tests/data/mocap/ur10_robot.urdf");
    let text = original
        .replace(
            "../tests/data/mocap/ur10_robot.urdf",
            urdf.to_str().unwrap(),
        )
        .replace(
            "../tests/data/mocap/ur10_measurements.csv",
            data.to_str().unwrap(),
        )
        .replace("validation:\n  loo: true\n", "")
        + "\ncompensation:\n  targets:\n    - position: 300 -900 400 mm\n";
    let config = write(dir.path(), "ur10-comp.yaml", &text);
    let run = run_file(&config);
    let r = &run.report;
    match &r.measurement.source {
        SourceReport::File {
            path,
            sha256,
            rows,
            markers,
        } => {
            assert_eq!(*sha256, sha256sum(&data));
            assert_eq!(*rows, 23);
            assert_eq!(markers, &[1]);
            assert!(path.ends_with("ur10_measurements.csv"), "{path}");
        }
        s => panic!("{s:?}"),
    }
    assert_eq!(r.inputs.config.sha256, sha256sum(&config));
    assert_eq!(r.inputs.urdf.sha256, sha256sum(&urdf));
    assert_eq!(r.robocal_version, env!("CARGO_PKG_VERSION"));
    assert!(r
        .parameters
        .iter()
        .all(|p| p.truth.is_none() && p.raw_truth.is_none()));
    assert_eq!(
        serde_json::to_value(r.model_selection.method).unwrap(),
        "evidence"
    );
    let c = r.compensation.as_ref().unwrap();
    assert_eq!(c.frame, TargetFrame::Measurement, "frames estimated");
    let t = &c.targets[0];
    assert!(t.true_error_before_m.is_none() && t.true_error_after_m.is_none());
    assert!(t.predicted_error_m < 1e-6, "{}", t.predicted_error_m);
    // Millimetre motion capture: the corrected point is uncertain by
    // millimetres, not the 0 mm the identified model claims of itself.
    assert!(
        (0.2e-3..10e-3).contains(&t.uncertainty_m.unwrap()),
        "{:?}",
        t.uncertainty_m
    );
    let summary = robocal_pipeline::report::summary::render(r);
    assert!(
        summary.contains("measured: 23 poses read from"),
        "{summary}"
    );
    assert!(!summary.contains("simulated"), "{summary}");
    assert!(summary.contains("no true robot"), "{summary}");
    // The JSON says it in the same words.
    let json: serde_json::Value = serde_json::from_str(&r.to_json()).unwrap();
    assert_eq!(json["measurement"]["source"]["kind"], "file");
    assert!(json["compensation"]["targets"][0]["true_error_after_m"].is_null());
    assert!(json["compensation"]["targets"][0]["uncertainty_m"].is_number());
    assert!(json["residual_dof"].is_number() && json.get("dof").is_none());
}

/// The uncertainty of a compensated point is the spread its error on the
/// true robot actually has: over noise draws, the RMS true error after
/// compensation matches the RMS of the reported 1σ (a second estimate of
/// the same quantity, by simulation).
#[test]
fn compensation_uncertainty_matches_the_true_spread() {
    let mut plan = support::setup_of(&repo().join("configs/puma-tool.yaml"));
    let (mut true_sq, mut predicted_sq) = (0.0, 0.0);
    let draws = 40;
    for k in 0..draws {
        plan.simulation_mut().unwrap().spec.noise_seed = Some(500 + k);
        let run = robocal_pipeline::run_setup(plan.clone(), &robocal_pipeline::Silent).unwrap();
        let c = &run.outcome.compensation[0];
        true_sq += c.true_after.unwrap().position_m.powi(2) / draws as f64;
        predicted_sq += c.uncertainty_m.unwrap().powi(2) / draws as f64;
    }
    let ratio = (true_sq / predicted_sq).sqrt();
    eprintln!(
        "compensated point: true RMS {:.5} mm, reported 1σ RMS {:.5} mm, ratio {ratio:.3}",
        true_sq.sqrt() * 1e3,
        predicted_sq.sqrt() * 1e3
    );
    assert!((0.75..1.3).contains(&ratio), "true / predicted = {ratio}");
}

/// With estimated frames the targets live in the measurement frame, and the
/// true robot is judged there: compensation brings it onto the target.
#[test]
fn estimated_frames_compensate_in_the_measurement_frame() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo().join("configs/ur5e-sim.yaml"))
        .unwrap()
        .replace(
            "../robots/",
            &format!("{}/", repo().join("robots").display()),
        )
        + "\ncompensation:\n  targets:\n    - position: 1900 -500 700 mm\n";
    let run = run_file(&write(dir.path(), "ur5e-comp.yaml", &text));
    let c = &run.outcome.compensation[0];
    assert_eq!(
        run.setup.compensation.as_ref().unwrap().frame,
        TargetFrame::Measurement
    );
    let (before, after) = (
        c.true_before.unwrap().position_m,
        c.true_after.unwrap().position_m,
    );
    assert!(before > 0.2e-3, "before {before}");
    assert!(
        after < 0.05e-3 && after < 4.0 * c.uncertainty_m.unwrap(),
        "after {after}, ±{:?}",
        c.uncertainty_m
    );
    assert!(run.problems.is_empty(), "{:?}", run.problems);
}

/// A robot that already matches its nominal model: compensation can only
/// add estimation noise, and a run that leaves the true robot worse says so.
#[test]
fn a_compensation_that_worsens_the_true_robot_is_a_problem() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        "robot: {{urdf: {}}}\nparameters: {{identify: [joints.theta, joints.a]}}\nmeasurements:\n  type: position\n  point: 50 0 100 mm\n  noise: {{position: 0.05 mm}}\n  source: {{simulate: {{seed: 2, poses: 30}}}}\ncompensation:\n  targets:\n    - position: 700 200 -100 mm\n",
        repo().join("robots/puma560.urdf").display()
    );
    let run = run_file(&write(dir.path(), "perfect.yaml", &text));
    let c = &run.outcome.compensation[0];
    let (before, after) = (
        c.true_before.unwrap().position_m,
        c.true_after.unwrap().position_m,
    );
    assert!(before < 1e-9, "the nominal robot is the true one: {before}");
    assert!(after > before);
    let worse: Vec<&Problem> = run
        .problems
        .iter()
        .filter(|p| matches!(p, Problem::CompensationWorse { .. }))
        .collect();
    assert_eq!(worse.len(), 1, "{:?}", run.problems);
    let message = worse[0].to_string();
    assert!(
        message.contains("worse") && message.contains("700.000"),
        "{message}"
    );
    assert!(run.report.quality.poor);
}

/// The report reads back into the same typed value (a loopback test).
#[test]
fn report_json_reads_back_unchanged() {
    for config in ["puma.yaml", "ur10-mocap.yaml"] {
        let run = run_config(config);
        let text = run.report.to_json();
        let back: Report = serde_json::from_str(&text).unwrap();
        assert_eq!(back.to_json(), text, "{config}");
        assert!(back == run.report, "{config}: the values differ");
        // The summary of the report read back is the same too.
        assert_eq!(
            robocal_pipeline::report::summary::render(&back),
            robocal_pipeline::report::summary::render(&run.report)
        );
    }
}

/// Model selection in the configuration's words, each step with what it added.
#[test]
fn model_selection_speaks_the_configuration_words() {
    let run = run_config("ur10-mocap.yaml");
    let m = &run.report.model_selection;
    assert_eq!(serde_json::to_value(m.method).unwrap(), "evidence");
    assert_eq!(serde_json::to_value(m.criterion).unwrap(), "bic");
    // Evidence: four candidates, the highest score chosen (on the UR10,
    // each kind with its own noise level, narrowly the prior: −161.92
    // against the sparse model's −161.99); the sparse model's log evidence
    // is −BIC/2 − (m/2)(1 + ln 2π) of its forward path's last kept step,
    // and its model prior is −ln C(22, k) (k of the 22 joint parameters);
    // the two variants of the complete model share their size's: −ln 2.
    let words: Vec<String> = m
        .evidence
        .iter()
        .map(|e| {
            serde_json::to_value(e.candidate)
                .unwrap()
                .as_str()
                .unwrap()
                .to_string()
        })
        .collect();
    assert_eq!(words, ["frames_only", "sparse", "prior", "least_squares"]);
    let best = m
        .evidence
        .iter()
        .max_by(|a, b| a.score.unwrap().total_cmp(&b.score.unwrap()))
        .unwrap();
    assert!(best.chosen && m.evidence.iter().filter(|e| e.chosen).count() == 1);
    assert_eq!(best.parameters, m.chosen_parameters);
    let sparse = &m.evidence[1];
    let k = sparse.parameters;
    assert!((1..22).contains(&k), "{:?}", m.evidence);
    assert!((sparse.log_model_prior + robocal_solver::calibrate::ln_choose(22, k)).abs() < 1e-12);
    for e in &m.evidence[2..] {
        assert_eq!(e.parameters, 22);
        assert!((e.log_model_prior + std::f64::consts::LN_2).abs() < 1e-12);
    }
    for e in &m.evidence {
        assert!((e.score.unwrap() - e.log_evidence.unwrap() - e.log_model_prior).abs() < 1e-9);
    }
    let bic = m.steps.iter().rfind(|s| s.in_model).unwrap().score.unwrap();
    let equations = 23.0 * 6.0;
    let expected = -bic / 2.0 - equations / 2.0 * (1.0 + (2.0 * std::f64::consts::PI).ln());
    assert!(
        (sparse.log_evidence.unwrap() - expected).abs() < 1e-6,
        "{:?} against {expected}",
        sparse.log_evidence
    );
    let prior = &m.evidence[2];
    let gamma = prior.effective_parameters.unwrap();
    assert!(gamma > 12.0 && gamma < 12.0 + 22.0, "γ {gamma}");
    // Least squares: every identifiable parameter, its rank as its size.
    let ls = &m.evidence[3];
    assert!(ls.effective_parameters.unwrap() > gamma);
    assert!(m.steps[0].added.is_empty() && m.steps[0].in_model);
    let kept: Vec<&str> = m
        .steps
        .iter()
        .filter(|s| s.in_model)
        .flat_map(|s| s.added.iter().map(String::as_str))
        .collect();
    assert_eq!(kept.len(), k);
    // What was estimated, besides the frames and marker: every joint
    // parameter the chosen candidate holds.
    let robot = run
        .report
        .parameters
        .iter()
        .filter(|p| !p.id.starts_with("frame.") && !p.id.starts_with("marker"))
        .count();
    assert_eq!(robot, m.chosen_parameters);
    // Each kept step lowered the BIC; a rejected last step did not.
    for w in m.steps.windows(2) {
        match (w[0].score, w[1].score, w[1].in_model) {
            (Some(a), Some(b), true) => assert!(b < a, "{a} → {b}"),
            (Some(a), Some(b), false) => assert!(b >= a, "{a} → {b}"),
            _ => {}
        }
    }
    let r = run_config("puma.yaml").report;
    assert_eq!(
        serde_json::to_value(r.model_selection.method).unwrap(),
        "none"
    );
    assert!(r.model_selection.steps.is_empty());
    // Nested candidates (`bic`): frames only, + θ, + θ d a β, all; each
    // step names what it adds, and the chosen one and all before it are in.
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        "robot: {{urdf: {}}}\nparameters: {{identify: [joints], select_model: bic}}\nmeasurements:\n  type: position\n  point: 50 0 100 mm\n  noise: {{position: 0.01 mm}}\n  source: {{simulate: {{seed: 4, poses: 40, deviations: {{joint_2.theta: 2 mrad, joint_3.theta: -1 mrad}}}}}}\n",
        repo().join("robots/puma560.urdf").display()
    );
    let m = run_file(&write(dir.path(), "bic.yaml", &text))
        .report
        .model_selection;
    assert_eq!(serde_json::to_value(m.method).unwrap(), "bic");
    assert_eq!(m.steps.len(), 4);
    assert!(m.steps[0].added.is_empty());
    assert_eq!(m.steps[1].added.len(), 6);
    assert!(m.steps[1].added.iter().all(|id| id.ends_with(".theta")));
    assert!(m.steps[3].added.iter().all(|id| id.ends_with(".alpha")));
    // Only θ deviates: the θ model wins, and the larger ones are not kept.
    let in_model: Vec<bool> = m.steps.iter().map(|s| s.in_model).collect();
    assert_eq!(in_model, [true, true, false, false]);
    assert_eq!(m.chosen_parameters, 6);
}

/// An angle over a full turn written without a unit is read as rad, and said so.
#[test]
fn unitless_angles_above_a_turn_are_noted() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        "robot: {{urdf: {}}}\nparameters: {{identify: [joints.theta]}}\nmeasurements:\n  type: position\n  noise: {{position: 0.01 mm}}\n  frames: estimate\n  source: {{simulate: {{seed: 1, poses: 30, frame: {{xyz: 1 0 0, rpy: 0 0 90}}}}}}\n",
        repo().join("robots/puma560.urdf").display()
    );
    let plan = support::setup_of(&write(dir.path(), "deg.yaml", &text));
    let note = plan
        .findings
        .iter()
        .find_map(|n| match &n.kind {
            robocal_pipeline::common::FindingKind::UnitlessAngle { key, values } => {
                Some((key, values, &n.message))
            }
            _ => None,
        })
        .unwrap_or_else(|| panic!("{:?}", plan.findings));
    assert_eq!(note.0, "measurements.source.simulate.frame.rpy");
    assert_eq!(note.1, &[90.0]);
    let message = note.2.clone();
    assert!(
        message.contains("90") && message.contains("rad") && message.contains("90 deg"),
        "{message}"
    );
    // With the unit, or below a turn, no note.
    let fine = support::setup_of(&write(
        dir.path(),
        "ok.yaml",
        &text.replace("rpy: 0 0 90", "rpy: 0 0 90 deg"),
    ));
    assert!(fine.findings.is_empty(), "{:?}", fine.findings);
}

/// The example program prints, through the library alone, the report
/// robocal writes (tests/run_outputs.rs compares that with the executable's).
#[test]
fn the_example_prints_the_library_report() {
    let exe = std::env::current_exe().unwrap();
    let examples = exe.parent().unwrap().parent().unwrap().join("examples");
    let example = examples.join(format!("calibrate{}", std::env::consts::EXE_SUFFIX));
    assert!(example.exists(), "{} not built", example.display());
    for config in ["configs/puma.yaml", "configs/ur10-mocap.yaml"] {
        let out = std::process::Command::new(&example)
            .arg(config)
            .current_dir(repo())
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let printed = String::from_utf8(out.stdout).unwrap();
        let here = robocal_pipeline::calibrate(&repo().join(config), &robocal_pipeline::Silent)
            .unwrap()
            .report;
        let mut printed: Report = serde_json::from_str(&printed).unwrap();
        // Paths: the example ran from the root, this test elsewhere.
        printed.inputs.config.path = here.inputs.config.path.clone();
        printed.inputs.urdf.path = here.inputs.urdf.path.clone();
        if let (SourceReport::File { path: a, .. }, SourceReport::File { path: b, .. }) =
            (&mut printed.measurement.source, &here.measurement.source)
        {
            *a = b.clone();
        }
        assert_eq!(printed.outputs, None);
        assert_eq!(printed.to_json(), here.to_json(), "{config}");
    }
}
