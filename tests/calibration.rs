//! The calibration pipeline against independent expectations: the paper's
//! injected deviations (table 3), the noise level, the Cramér–Rao bound
//! (Monte Carlo), the theoretical parameter counts, and the URDF's own FK.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

mod support;
use std::path::{Path, PathBuf};
use support::repo;

use rand::{Rng, SeedableRng};
use robocal_cli::run_cmd::{execute, prepare, stats, Outcome, Run};
use robocal_model::{chain_fk, tip_pose, urdf, SerialChain, Workspace};
use robocal_solver::simulate::simulate;
use robocal_solver::{identify, Scheme, Status, Termination};

fn run_config(name: &str) -> (Run, Outcome) {
    let path = repo().join("configs").join(name);
    let run = prepare(&path).unwrap();
    let outcome = execute(&run, name).map_err(|f| f.error).unwrap();
    (run, outcome)
}

fn id(run: &Run, j: usize) -> String {
    run.params[j].id(&run.nominal)
}

/// Every parameter the data identify lies within 4σ of its injected truth.
fn assert_within_4_sigma(run: &Run, out: &Outcome) {
    let cal = &out.calibration;
    for (j, &p) in cal.params.iter().enumerate() {
        if cal.status[j] == Status::Identifiable {
            let truth = robocal_cli::report::truth_of(run, out, p).unwrap();
            let std = cal.std[j].unwrap();
            assert!(
                (cal.estimate()[j] - truth).abs() < 4.0 * std,
                "{}: estimate {} truth {} std {}",
                id(run, j),
                cal.estimate()[j],
                truth,
                std
            );
        }
    }
}

#[test]
fn puma_yaml_reproduces_the_paper_honestly() {
    let (run, out) = run_config("puma.yaml");
    let cal = &out.calibration;
    assert_eq!(cal.params.len(), 12);
    // The injected truth is the paper's table 3 (mrad, mm).
    let table3 = [
        3.1480, 1.4684, -0.1414, 2.5186, -3.109, 1.7107, 0.7147, -0.1888, 1.7409, 3.4735, 1.8491,
        1.5489,
    ];
    for (j, &p) in cal.params.iter().enumerate() {
        let dev = robocal_cli::report::truth_of(&run, &out, p).unwrap() - cal.nominal[j];
        assert!((dev - table3[j] * 1e-3).abs() < 1e-15, "{}", id(&run, j));
    }
    // The flange origin lies on the wrist axes: θ4..θ6 act only through the
    // small a4..a6 deviations and cannot come out as confident estimates.
    for j in [6, 8, 10] {
        assert_ne!(
            cal.status[j],
            Status::Identifiable,
            "{} should be weak or unidentifiable",
            id(&run, j)
        );
        if let Some(std) = cal.std[j] {
            assert!(std > 0.2e-3, "{}: std {std} rad", id(&run, j));
        }
    }
    // The strongly seen ones are identifiable: θ1, θ2 and every a except a3.
    for j in [0, 1, 2, 3, 7, 9, 11] {
        assert_eq!(cal.status[j], Status::Identifiable, "{}", id(&run, j));
    }
    assert_within_4_sigma(&run, &out);
    assert_eq!(cal.termination, Termination::Converged);
    // σ̂ near 1: the residuals are at the declared noise level.
    assert!(
        (0.8..1.25).contains(&cal.sigma_hat),
        "σ̂ = {}",
        cal.sigma_hat
    );
    let v = out.validation.as_ref().unwrap();
    assert_eq!(v.kind, "simulated");
    let (before, _) = stats(&v.before_m);
    let (after, _) = stats(&v.after_m);
    assert!(
        (2e-3..10e-3).contains(&before),
        "validation before {before} m"
    );
    assert!(after <= 0.02e-3, "validation after {after} m");
    // Compensation of P through joints 1-3, measured on the true robot.
    assert_eq!(out.compensation_joints, [0, 1, 2]);
    let c = &out.compensation[0];
    assert!((c.target.position() - nalgebra::Vector3::new(0.8, 0.3, -0.3)).norm() < 1e-15);
    assert!(c.before.0 > 1e-3, "before {}", c.before.0);
    assert!(c.after.0 < 0.05e-3, "after {}", c.after.0);
    assert!(
        c.correction[3..].iter().all(|&v| v == 0.0),
        "only joints 1-3 move"
    );
    // History: every iteration records all 40 poses' errors (figs. 5-6).
    assert!(cal.iterations.iter().all(|it| it.pose_errors_m.len() == 40));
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
    let (run, out) = run_config("puma-tool.yaml");
    let cal = &out.calibration;
    assert!(
        cal.status.iter().all(|&s| s == Status::Identifiable),
        "{:?}",
        cal.status
    );
    assert_within_4_sigma(&run, &out);
    let z2: f64 = cal
        .params
        .iter()
        .enumerate()
        .map(|(j, &p)| {
            ((cal.estimate()[j] - robocal_cli::report::truth_of(&run, &out, p).unwrap())
                / cal.std[j].unwrap())
            .powi(2)
        })
        .sum::<f64>()
        / 12.0;
    assert!((0.5..1.5).contains(&z2.sqrt()), "RMS z = {}", z2.sqrt());
    assert!(out.compensation[0].after.0 < 0.05e-3);
}

/// Over 200 noise draws on the same configurations, each estimate's
/// empirical standard deviation is within ±15 % of the reported σ: the
/// estimator reaches the Cramér–Rao bound the covariance describes.
#[test]
fn monte_carlo_spread_matches_reported_sigma() {
    let path = repo().join("configs/puma-tool.yaml");
    let mut run = prepare(&path).unwrap();
    let draws = 200;
    let p = run.params.len();
    let mut estimates = vec![Vec::with_capacity(draws); p];
    let mut reported = vec![0.0; p];
    for k in 0..draws {
        run.spec.noise_seed = Some(1000 + k as u64);
        let sim = simulate(&run.nominal, &run.frames, &run.setup, &run.spec);
        let cal = identify(&run.problem(), &sim.batches, &run.options).unwrap();
        for j in 0..p {
            estimates[j].push(cal.estimate()[j]);
            reported[j] += cal.std[j].unwrap() / draws as f64;
        }
    }
    for j in 0..p {
        let mean = estimates[j].iter().sum::<f64>() / draws as f64;
        let var = estimates[j].iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (draws - 1) as f64;
        let ratio = var.sqrt() / reported[j];
        eprintln!("{}: empirical σ / reported σ = {ratio:.3}", id(&run, j));
        assert!(
            (0.85..1.15).contains(&ratio),
            "{}: empirical/reported σ = {ratio:.3}",
            id(&run, j)
        );
    }
}

#[test]
fn newest_batch_variant_is_noisier_and_needs_the_cap() {
    let (run, out) = run_config("puma-newest.yaml");
    assert_eq!(run.options.scheme, Scheme::Newest);
    let cal = &out.calibration;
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
    let (_, cumulative) = run_config("puma.yaml");
    let mean_std =
        |c: &robocal_solver::Calibration| c.std.iter().take(4).map(|s| s.unwrap()).sum::<f64>();
    assert!(mean_std(cal) > 1.5 * mean_std(&cumulative.calibration));
}

#[test]
fn levenberg_marquardt_finds_the_gauss_newton_estimate() {
    let path = repo().join("configs/puma-tool.yaml");
    let run = prepare(&path).unwrap();
    let sim = simulate(&run.nominal, &run.frames, &run.setup, &run.spec);
    let gn = identify(&run.problem(), &sim.batches, &run.options).unwrap();
    let mut opts = run.options.clone();
    opts.method = robocal_solver::Method::LevenbergMarquardt;
    let lm = identify(&run.problem(), &sim.batches, &opts).unwrap();
    assert_eq!(lm.termination, Termination::Converged);
    for j in 0..run.params.len() {
        let std = gn.std[j].unwrap();
        assert!(
            (gn.estimate()[j] - lm.estimate()[j]).abs() < 1e-3 * std,
            "{}",
            id(&run, j)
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
        let run = prepare(&path).unwrap();
        assert_eq!(run.params.len(), 36);
        let out = execute(&run, kind).map_err(|f| f.error).unwrap();
        let cal = &out.calibration;
        assert_eq!(cal.identifiability.rank, expected, "{kind}");
        assert!(
            (0.8..1.25).contains(&cal.sigma_hat),
            "{kind}: σ̂ {}",
            cal.sigma_hat
        );
        let va = &out.validation.as_ref().unwrap().after_m;
        assert!(stats(va).0 < 0.02e-3, "{kind}: validation {}", stats(va).0);
        // The frames' redundancies are named: joint 1's offset trades with the base yaw.
        let pair = |a: &str, b: &str| {
            cal.identifiability.unidentified.iter().any(|u| {
                let me = cal.params[u.index].id(&run.nominal);
                let other = u
                    .trades_with
                    .first()
                    .map(|&(i, _)| cal.params[i].id(&run.nominal));
                (me == a && other.as_deref() == Some(b)) || (me == b && other.as_deref() == Some(a))
            })
        };
        assert!(pair("joint_1.theta", "base.rz"), "{kind}");
        assert!(pair("joint_1.d", "base.z"), "{kind}");
    }
}

/// The calibrated URDF, parsed again, has the identified model's FK, and
/// nothing but the rewritten origins changed.
#[test]
fn calibrated_urdf_reproduces_the_identified_model() {
    for config in ["puma.yaml", "puma-tool.yaml"] {
        let (run, out) = run_config(config);
        let tree = urdf::parse_str(&out.calibrated_urdf).unwrap();
        let chain =
            SerialChain::from_tree(&tree, Some(&run.chain.base_link), Some(&run.chain.tip_link))
                .unwrap();
        let model = &out.calibration.estimate.model;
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
        assert_eq!(
            strip(&run.urdf_text),
            strip(&out.calibrated_urdf),
            "{config}"
        );
        assert_ne!(run.urdf_text, out.calibrated_urdf);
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
    let (run, out) = {
        let run = prepare(&path).unwrap();
        let out = execute(&run, "pose.yaml").map_err(|f| f.error).unwrap();
        (run, out)
    };
    assert_eq!(out.calibration.termination, Termination::Converged);
    assert!((0.8..1.25).contains(&out.calibration.sigma_hat));
    assert_within_4_sigma(&run, &out);
    let c = &out.compensation[0];
    assert!(c.before.0 > 1e-3 && c.before.1 > 1e-4, "{:?}", c.before);
    assert!(c.after.0 < 0.05e-3 && c.after.1 < 0.05e-3, "{:?}", c.after);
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
    let run_text = |name: &str, t: String| {
        let path = write_config(dir.path(), name, &t);
        let run = prepare(&path).unwrap();
        let out = execute(&run, name).map_err(|f| f.error).unwrap();
        (run, out)
    };
    let val = |out: &Outcome| stats(&out.validation.as_ref().unwrap().after_m).0;
    let (_, clean) = run_text("clean.yaml", text("", ""));
    let outliers = ", outliers: {fraction: 0.05, size: 5 mm}";
    let (_, plain) = run_text("plain.yaml", text(outliers, ""));
    let (_, robust) = run_text(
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
        .calibration
        .weights
        .iter()
        .filter(|&&w| w < 0.5)
        .count();
    assert!((2..=8).contains(&down), "{down} poses down-weighted");
}
