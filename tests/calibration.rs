//! The calibration pipeline against independent expectations: the paper's
//! injected deviations (table 3), the noise level, the Cramér–Rao bound
//! (Monte Carlo), the theoretical parameter counts, and the URDF's own FK.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

mod support;
use std::path::{Path, PathBuf};
use support::{repo, run_config, run_file, setup_of, within_4_sigma};

use rand::{Rng, SeedableRng};
use robocal_model::{chain_fk, tip_pose, urdf, SerialChain, Workspace};
use robocal_pipeline::common::ValidationKind;
use robocal_solver::calibrate::rms;
use robocal_solver::simulate::simulate;
use robocal_solver::{identify, Scheme, Status, Termination};

#[test]
fn puma_yaml_reproduces_the_paper_honestly() {
    let run = run_config("puma.yaml");
    let (cal, report) = (&run.outcome.fit.calibration, &run.report);
    assert_eq!(cal.parameters.len(), 12);
    // The injected truth is the paper's table 3 (mrad, mm).
    let table3 = [
        ("joint_1.theta", 3.1480),
        ("joint_1.a", 1.4684),
        ("joint_2.theta", -0.1414),
        ("joint_2.a", 2.5186),
        ("joint_3.theta", -3.109),
        ("joint_3.a", 1.7107),
        ("joint_4.theta", 0.7147),
        ("joint_4.a", -0.1888),
        ("joint_5.theta", 1.7409),
        ("joint_5.a", 3.4735),
        ("joint_6.theta", 1.8491),
        ("joint_6.a", 1.5489),
    ];
    for (id, dev) in table3 {
        let p = report.parameter(id).unwrap();
        assert!(
            (p.raw_truth.unwrap() - p.nominal - dev * 1e-3).abs() < 1e-15,
            "{id}"
        );
    }
    // The flange origin lies on the wrist axes: θ4..θ6 act only through the
    // small a4..a6 deviations and cannot come out as confident estimates.
    for id in ["joint_4.theta", "joint_5.theta", "joint_6.theta"] {
        let p = cal.parameter(id).unwrap();
        assert_ne!(
            p.status,
            Status::Identifiable,
            "{id} should be weak or unidentifiable"
        );
        if let Some(std) = p.std {
            assert!(std > 0.2e-3, "{id}: std {std} rad");
        }
    }
    // The strongly seen ones are identifiable: θ1, θ2 and every a.
    for id in [
        "joint_1.theta",
        "joint_2.theta",
        "joint_1.a",
        "joint_2.a",
        "joint_4.a",
        "joint_5.a",
        "joint_6.a",
    ] {
        assert_eq!(
            cal.parameter(id).unwrap().status,
            Status::Identifiable,
            "{id}"
        );
    }
    within_4_sigma(&run);
    assert_eq!(cal.termination, Termination::Converged);
    // σ̂ near 1: the residuals are at the declared noise level.
    let sigma = cal.sigma_hat.unwrap();
    assert!((0.8..1.25).contains(&sigma), "σ̂ = {sigma}");
    let v = run.outcome.validation.as_ref().unwrap();
    assert_eq!(v.kind, ValidationKind::Simulated);
    let before = rms(&v.held_out.before_errors());
    let after = rms(&v.held_out.after_errors());
    assert!(
        (2e-3..10e-3).contains(&before),
        "validation before {before} m"
    );
    assert!(after <= 0.02e-3, "validation after {after} m");
    // Compensation of P through joints 1-3, measured on the true robot.
    assert_eq!(run.setup.compensation.as_ref().unwrap().joints, [0, 1, 2]);
    let c = &run.outcome.compensation[0];
    assert!((c.solved.target.position() - nalgebra::Vector3::new(0.8, 0.3, -0.3)).norm() < 1e-15);
    let (before, after) = (
        c.true_before.unwrap().position_m,
        c.true_after.unwrap().position_m,
    );
    assert!(before > 1e-3, "before {before}");
    assert!(after < 0.05e-3, "after {after}");
    // The identified model reaches the target; its uncertainty there is
    // what the true robot's remaining error should be of the size of.
    assert!(c.predicted.position_m < 1e-9);
    assert!(
        after < 4.0 * c.uncertainty_m.unwrap(),
        "{after} vs ±{:?}",
        c.uncertainty_m
    );
    assert!(
        c.solved.correction()[3..].iter().all(|&v| v == 0.0),
        "only joints 1-3 move"
    );
    // History: every iteration records all 40 poses' errors (figs. 5-6).
    assert!(cal
        .iterations
        .iter()
        .all(|it| it.reading_errors_m.len() == 40));
    assert_eq!(
        cal.iterations
            .iter()
            .filter(|it| it.batch.is_some())
            .count(),
        4
    );
}

#[test]
fn puma_tool_yaml_identifies_all_twelve() {
    let run = run_config("puma-tool.yaml");
    let cal = &run.outcome.fit.calibration;
    assert!(
        cal.parameters
            .iter()
            .all(|p| p.status == Status::Identifiable),
        "{:?}",
        cal.parameters.iter().map(|p| p.status).collect::<Vec<_>>()
    );
    within_4_sigma(&run);
    let z2: f64 = run
        .report
        .parameters
        .iter()
        .map(|p| ((p.estimate - p.raw_truth.unwrap()) / p.std.unwrap()).powi(2))
        .sum::<f64>()
        / 12.0;
    assert!((0.5..1.5).contains(&z2.sqrt()), "RMS z = {}", z2.sqrt());
    assert!(run.outcome.compensation[0].true_after.unwrap().position_m < 0.05e-3);
}

/// Over 200 noise draws on the same configurations, each estimate's
/// empirical standard deviation is within ±15 % of the reported σ: the
/// estimator reaches the Cramér–Rao bound the covariance describes.
#[test]
fn monte_carlo_spread_matches_reported_sigma() {
    let mut plan = setup_of(&repo().join("configs/puma-tool.yaml"));
    let draws = 200;
    let frames = plan.calibrator.known_frames.clone().unwrap();
    let problem = plan.calibrator.problem(plan.parameters(), &frames);
    let p = problem.unknowns.len();
    let mut estimates = vec![Vec::with_capacity(draws); p];
    let mut reported = vec![0.0; p];
    for k in 0..draws {
        let sim = plan.simulation_mut().unwrap();
        sim.spec.noise_seed = Some(1000 + k as u64);
        let sim = plan.simulation().unwrap();
        let data = simulate(plan.nominal(), &sim.frames, plan.setup(), &sim.spec);
        let cal = identify(&problem, &data.batches, &plan.calibrator.options).unwrap();
        for (j, q) in cal.parameters.iter().enumerate() {
            estimates[j].push(q.estimate);
            reported[j] += q.std.unwrap() / draws as f64;
        }
    }
    for j in 0..p {
        let id = problem.unknowns[j].id(plan.nominal());
        let mean = estimates[j].iter().sum::<f64>() / draws as f64;
        let var = estimates[j].iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (draws - 1) as f64;
        let ratio = var.sqrt() / reported[j];
        eprintln!("{id}: empirical σ / reported σ = {ratio:.3}");
        assert!(
            (0.85..1.15).contains(&ratio),
            "{id}: empirical/reported σ = {ratio:.3}"
        );
    }
}

#[test]
fn newest_batch_variant_is_noisier_and_needs_the_cap() {
    let run = run_config("puma-newest.yaml");
    assert_eq!(run.setup.calibrator.options.scheme, Scheme::Newest);
    let cal = &run.outcome.fit.calibration;
    assert_eq!(cal.iterations.len(), 8, "the batches cap the iterations");
    assert_eq!(cal.termination, Termination::MaxIterations);
    // A fresh 10-pose fit each time: the step of the parameters never settles.
    assert!(
        cal.iterations.iter().all(|it| it.step_norm > 0.01),
        "{:?}",
        cal.iterations
            .iter()
            .map(|i| i.step_norm)
            .collect::<Vec<_>>()
    );
    let cumulative = run_config("puma.yaml");
    let mean_std = |c: &robocal_solver::Calibration| {
        c.parameters
            .iter()
            .take(4)
            .map(|p| p.std.unwrap())
            .sum::<f64>()
    };
    assert!(mean_std(cal) > 1.5 * mean_std(&cumulative.outcome.fit.calibration));
}

#[test]
fn levenberg_marquardt_finds_the_gauss_newton_estimate() {
    let plan = setup_of(&repo().join("configs/puma-tool.yaml"));
    let sim = plan.simulation().unwrap();
    let data = simulate(plan.nominal(), &sim.frames, plan.setup(), &sim.spec);
    let problem = plan.calibrator.problem(plan.parameters(), &sim.frames);
    let gn = identify(&problem, &data.batches, &plan.calibrator.options).unwrap();
    let mut opts = plan.calibrator.options.clone();
    opts.method = robocal_solver::Method::LevenbergMarquardt;
    let lm = identify(&problem, &data.batches, &opts).unwrap();
    assert_eq!(lm.termination, Termination::Converged);
    for (g, l) in gn.parameters.iter().zip(&lm.parameters) {
        assert!(
            (g.estimate - l.estimate).abs() < 1e-3 * g.std.unwrap(),
            "{}",
            g.id
        );
    }
}

fn write_config(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// The complete model of the 6R PUMA, base estimated: rank 4R + 2P + 6 = 30
/// with pose data, 4R + 2P + 3 = 27 with position data.
#[test]
fn complete_puma_model_has_the_theoretical_rank() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = repo().join("robots/puma560.urdf");
    for (kind, expected) in [("position", 27), ("pose", 30)] {
        let text = format!(
            "robot: {{urdf: {}}}\nparameters: {{identify: [all]}}\nmeasurements:\n  type: {kind}\n  noise: {{position: 0.01 mm, orientation: 0.01 mrad}}\n  source:\n    simulate: {{seed: 5, poses: 60, random: {{length: 1 mm, angle: 1 mrad}}}}\n",
            urdf.display()
        );
        let path = write_config(dir.path(), &format!("{kind}.yaml"), &text);
        let run = run_file(&path);
        assert_eq!(run.setup.parameters().len(), 36);
        let cal = &run.outcome.fit.calibration;
        assert_eq!(cal.identifiability.rank, expected, "{kind}");
        let sigma = cal.sigma_hat.unwrap();
        assert!((0.8..1.25).contains(&sigma), "{kind}: σ̂ {sigma}");
        let va = run
            .outcome
            .validation
            .as_ref()
            .unwrap()
            .held_out
            .after_errors();
        assert!(rms(&va) < 0.02e-3, "{kind}: validation {}", rms(&va));
        // The frames' redundancies are named: joint 1's offset trades with
        // the base yaw, and whichever is estimated carries both.
        let pair = |a: &str, b: &str| {
            cal.parameters.iter().any(|p| {
                let other = p.trades_with.first().map(|d| d.id.as_str());
                p.status == Status::Unidentifiable
                    && ((p.id == a && other == Some(b)) || (p.id == b && other == Some(a)))
            })
        };
        assert!(pair("joint_1.theta", "base.rz"), "{kind}");
        assert!(pair("joint_1.d", "base.z"), "{kind}");
        for id in ["joint_1.theta", "base.rz", "joint_1.d", "base.z"] {
            let p = cal.parameter(id).unwrap();
            assert!(
                matches!(p.status, Status::Unidentifiable | Status::Combined),
                "{kind}: {id} is {:?}",
                p.status
            );
        }
        within_4_sigma(&run);
    }
}

/// The calibrated URDF, parsed again, has the identified model's FK, and
/// nothing but the rewritten origins changed.
#[test]
fn calibrated_urdf_reproduces_the_identified_model() {
    for config in ["puma.yaml", "puma-tool.yaml"] {
        let run = run_config(config);
        let calibrated = &run.calibrated_urdf;
        let tree = urdf::parse_str(calibrated).unwrap();
        let chain = &run.setup.robot.chain;
        let chain =
            SerialChain::from_tree(&tree, Some(&chain.base_link), Some(&chain.tip_link)).unwrap();
        let model = &run.outcome.fit.calibration.estimate.model;
        let mut ws = Workspace::new(model);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        for _ in 0..200 {
            let q: Vec<f64> = (0..6).map(|_| rng.random_range(-3.0..3.0)).collect();
            let (dp, dr) = robocal_model::frame::pose_distance(
                &chain_fk(&chain, &q),
                &tip_pose(model, &q, &mut ws),
            );
            assert!(dp < 1e-9 && dr < 1e-9, "{config}: {dp:e} m {dr:e} rad");
        }
        // Outside the <origin .../> elements of the joints, byte for byte the input.
        let strip = |text: &str| {
            let t = urdf::parse_str(text).unwrap();
            let mut spans: Vec<_> = t
                .joints
                .iter()
                .filter_map(|j| j.origin_span.clone())
                .collect();
            spans.sort_by_key(|s| s.start);
            let mut rest = String::new();
            let mut at = 0;
            for s in spans {
                rest.push_str(&text[at..s.start]);
                at = s.end;
            }
            rest.push_str(&text[at..]);
            rest
        };
        let original = &run.setup.robot.urdf.text;
        assert_eq!(strip(original), strip(calibrated), "{config}");
        assert_ne!(original, calibrated);
    }
}

/// Pose measurements and a pose target: orientation is compensated too.
#[test]
fn pose_data_and_pose_target_compensate_orientation() {
    let dir = tempfile::tempdir().unwrap();
    // A target the nominal robot reaches by construction: its FK at a known q.
    let nominal = robocal_model::reference::puma560();
    let mut ws = Workspace::new(&nominal);
    let q = [0.3, 0.5, -1.0, 0.4, 0.8, -0.3];
    let target =
        tip_pose(&nominal, &q, &mut ws) * nalgebra::Isometry3::translation(0.02, 0.0, 0.06);
    let t = target.translation.vector;
    let rpy = robocal_model::frame::rotation_rpy(&target.rotation);
    let text = format!(
        "robot: {{urdf: {}}}\nparameters: {{identify: [joints]}}\nmeasurements:\n  type: pose\n  point: 20 0 60 mm\n  noise: {{position: 0.01 mm, orientation: 0.05 mrad}}\n  source:\n    simulate: {{seed: 3, poses: 50, random: {{length: 1 mm, angle: 1 mrad}}}}\ncompensation:\n  targets:\n    - {{position: [{:e}, {:e}, {:e}], rpy: [{:e}, {:e}, {:e}]}}\n",
        repo().join("robots/puma560.urdf").display(),
        t.x, t.y, t.z, rpy[0], rpy[1], rpy[2]
    );
    let path = write_config(dir.path(), "pose.yaml", &text);
    let run = run_file(&path);
    let cal = &run.outcome.fit.calibration;
    assert_eq!(cal.termination, Termination::Converged);
    assert!((0.8..1.25).contains(&cal.sigma_hat.unwrap()));
    within_4_sigma(&run);
    let c = &run.outcome.compensation[0];
    let (before, after) = (c.true_before.unwrap(), c.true_after.unwrap());
    assert!(
        before.position_m > 1e-3 && before.orientation_rad > 1e-4,
        "{before:?}"
    );
    assert!(
        after.position_m < 0.05e-3 && after.orientation_rad < 0.05e-3,
        "{after:?}"
    );
    assert!(c.predicted.position_m < 1e-9 && c.predicted.orientation_rad < 1e-9);
}

/// 5 % gross outliers (5 mm): with a Huber loss the validation RMS stays
/// within 1.2× of the same campaign without outliers, and the outliers are
/// the poses it down-weights.
#[test]
fn huber_loss_resists_gross_outliers() {
    let dir = tempfile::tempdir().unwrap();
    let text = |outliers: &str, robust: &str| {
        format!(
            "robot: {{urdf: {}}}\nparameters: {{identify: [joints.theta, joints.a]}}\nmeasurements:\n  type: position\n  point: 50 0 100 mm\n  noise: {{position: 0.01 mm}}\n  source:\n    simulate: {{seed: 4, poses: 80, random: {{length: 1 mm, angle: 1 mrad}}{outliers}}}\n{robust}",
            repo().join("robots/puma560.urdf").display()
        )
    };
    let run_text = |name: &str, t: String| run_file(&write_config(dir.path(), name, &t));
    let val = |run: &robocal_pipeline::Run| {
        rms(&run
            .outcome
            .validation
            .as_ref()
            .unwrap()
            .held_out
            .after_errors())
    };
    let clean = run_text("clean.yaml", text("", ""));
    let outliers = ", outliers: {fraction: 0.05, size: 5 mm}";
    let plain = run_text("plain.yaml", text(outliers, ""));
    let robust = run_text(
        "robust.yaml",
        text(outliers, "solver: {robust: {loss: huber, scale: 3}}"),
    );
    let (c, p, r) = (val(&clean), val(&plain), val(&robust));
    eprintln!("validation RMS: clean {c:e} m, outliers plain {p:e} m, outliers huber {r:e} m");
    assert!(
        p > 2.0 * c,
        "the outliers do hurt plain least squares: {p} vs {c}"
    );
    assert!(r < 1.2 * c, "robust {r} vs clean {c}");
    let down = robust
        .outcome
        .fit
        .calibration
        .weights
        .iter()
        .filter(|&&w| w < 0.5)
        .count();
    assert!((2..=8).contains(&down), "{down} poses down-weighted");
    assert!(robust.report.robust.down_weighted.len() >= down);
}

/// Model selection with `fit: newest` scores each candidate on the batch
/// its fit uses, and with the frames known the empty candidate is the
/// nominal model itself (nothing to fit): both run, and the steps say so.
#[test]
fn model_selection_with_newest_batches_and_known_frames() {
    let dir = tempfile::tempdir().unwrap();
    let base = std::fs::read_to_string(repo().join("configs/puma-newest.yaml"))
        .unwrap()
        .replace(
            "../robots/",
            &format!("{}/", repo().join("robots").display()),
        );
    for select in ["bic", "bic-forward"] {
        let text = base.replace(
            "identify: [joints.theta, joints.a]",
            &format!("identify: [joints.theta, joints.a]\n  select_model: {select}"),
        );
        assert_ne!(text, base);
        let run = run_file(&write_config(dir.path(), &format!("{select}.yaml"), &text));
        let steps = &run.outcome.fit.steps;
        assert!(
            steps[0].added.is_empty() && steps[0].score.is_some(),
            "{select}"
        );
        assert!(run.outcome.fit.model_size > 0, "{select}");
    }
    // A robot that is its nominal model: the nominal model explains the
    // data best, and a calibration that keeps nothing is refused.
    let perfect = format!(
        "robot: {{urdf: {}}}\nparameters: {{identify: [joints.theta, joints.a], select_model: bic-forward}}\nmeasurements:\n  type: position\n  point: 50 0 100 mm\n  noise: {{position: 0.01 mm}}\n  source: {{simulate: {{seed: 3, poses: 60}}}}\n",
        repo().join("robots/puma560.urdf").display()
    );
    let path = write_config(dir.path(), "perfect.yaml", &perfect);
    let e = robocal_pipeline::calibrate(&path, &robocal_pipeline::Silent).unwrap_err();
    assert!(!e.is_bad_input());
    assert!(e.to_string().contains("kept none of the parameters"), "{e}");
}
