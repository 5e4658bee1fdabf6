//! `robocal plan` against independent expectations, over 20 seeds: the
//! planned poses' predicted and simulated validation error against random
//! poses' (the same truth, noise stream and validation poses), the
//! D-criterion against greedy selection and the best of 100 random sets,
//! the paper's 12 PUMA parameters, and `--target-rms` against the simulated
//! validation error it promises.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

mod support;
use std::path::Path;

use robocal_pipeline::tools::planning::{self, PlanRequest, PlanSize};
use robocal_pipeline::{run_setup, ConfigFile, Run, Setup, Silent};
use support::repo;

const SEEDS: u64 = 20;

/// The UR5e complete model, unknown frames and marker, position data
/// (configs/ur5e-sim.yaml with seed `seed` and `poses`, a line such as
/// `poses: 20` or `poses_file: FILE`).
fn ur5e(seed: u64, poses: &str) -> String {
    format!(
        "robot:\n  urdf: {}\nparameters:\n  identify: [all]\nmeasurements:\n  type: position\n  noise:\n    position: 0.02 mm\n  frames: estimate\n  source:\n    simulate:\n      seed: {seed}\n      {poses}\n      validation_poses: 200\n      random: {{length: 0.5 mm, angle: 0.5 mrad, parameters: [joints]}}\n      frame: {{xyz: 2100 -500 300 mm, rpy: 0 0 150 deg}}\n      markers: [30 -20 80 mm]\n",
        repo().join("robots/ur5e.urdf").display()
    )
}

fn plan_text(text: &str, dir: &Path) -> Setup {
    Setup::new(ConfigFile::parse(text, &dir.join("config.yaml"), dir).unwrap()).unwrap()
}

fn run_text(text: &str, dir: &Path) -> Run {
    run_setup(plan_text(text, dir), &Silent).unwrap()
}

fn request(poses: usize, seed: u64) -> PlanRequest {
    PlanRequest {
        size: PlanSize::Poses(poses),
        candidates: None,
        seed,
    }
}

/// Plans `request` for `text` and writes poses.csv into `dir`.
fn plan_into(text: &str, dir: &Path, request: &PlanRequest) -> planning::PosePlan {
    let planned = planning::plan(&plan_text(text, dir), request).unwrap();
    std::fs::write(dir.join("poses.csv"), planned.poses_csv()).unwrap();
    planned
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// 20 planned UR5e poses against 20 random ones, seed by seed: the
/// validation RMS predicted at the declared noise (a function of the poses
/// alone) and the one simulated on 200 fresh poses.
#[test]
fn planned_ur5e_poses_beat_random_ones() {
    let dir = tempfile::tempdir().unwrap();
    let (mut predicted, mut simulated) = (Vec::new(), (Vec::new(), Vec::new()));
    let mut matching = Vec::new();
    for seed in 0..SEEDS {
        let planned = plan_into(&ur5e(seed, "poses: 20"), dir.path(), &request(20, seed));
        assert_eq!(planned.configurations.len(), 20);
        matching.push(planned.report.random_poses_matching.unwrap() as f64);
        let with_plan = run_text(&ur5e(seed, "poses_file: poses.csv"), dir.path());
        let random = run_text(&ur5e(seed, "poses: 20"), dir.path());
        let declared = |r: &Run| {
            r.report
                .uncertainty
                .predicted_validation_rms_declared_m
                .unwrap()
        };
        let validation = |r: &Run| r.report.validation.as_ref().unwrap().rms_after_m;
        // The planner's own prediction is the run's, up to the validation
        // poses averaged over (1 000 random ones against these 200).
        let ratio =
            planned.report.planned.predicted_validation_rms_m.unwrap() / declared(&with_plan);
        assert!((ratio - 1.0).abs() < 0.1, "seed {seed}: plan/run {ratio}");
        predicted.push(declared(&with_plan) / declared(&random));
        simulated.0.push(validation(&with_plan));
        simulated.1.push(validation(&random));
    }
    let worst = predicted.iter().copied().fold(0.0, f64::max);
    let sim = mean(&simulated.0) / mean(&simulated.1);
    println!(
        "UR5e, K = 20, {SEEDS} seeds: predicted RMS ratio mean {:.3}, max {worst:.3}; simulated RMS {:.4} mm / {:.4} mm = {sim:.3}; random poses matching {:.1} (mean)",
        mean(&predicted),
        mean(&simulated.0) * 1e3,
        mean(&simulated.1) * 1e3,
        mean(&matching)
    );
    assert!(mean(&predicted) <= 0.85, "{predicted:?}");
    assert!(worst <= 0.95, "{predicted:?}");
    assert!(sim <= 0.9, "{simulated:?}");
}

/// Planning under the prior (issue 25): with `prior: empirical`, 20
/// planned UR5e poses (planned for the posterior) against 20 random ones,
/// both identified under the prior, seed by seed: the simulated
/// true-robot validation RMS of the planned poses is at most 0.80× the
/// random ones' on average (least-squares plans against random poses:
/// `planned_ur5e_poses_beat_random_ones`).
#[test]
fn planned_poses_beat_random_ones_under_the_prior() {
    let dir = tempfile::tempdir().unwrap();
    let with_prior = |text: String| {
        text.replace(
            "  identify: [all]\n",
            "  identify: [all]\n  prior: empirical\n",
        )
    };
    let (mut planned_rms, mut random_rms) = (Vec::new(), Vec::new());
    for seed in 0..SEEDS {
        let planned = plan_into(
            &with_prior(ur5e(seed, "poses: 20")),
            dir.path(),
            &request(20, seed),
        );
        assert!(planned.report.prior.as_ref().is_some_and(|p| p.empirical));
        let with_plan = run_text(&with_prior(ur5e(seed, "poses_file: poses.csv")), dir.path());
        let random = run_text(&with_prior(ur5e(seed, "poses: 20")), dir.path());
        let validation = |r: &Run| r.report.validation.as_ref().unwrap().rms_after_m;
        planned_rms.push(validation(&with_plan));
        random_rms.push(validation(&random));
    }
    let ratio = mean(&planned_rms) / mean(&random_rms);
    println!(
        "UR5e under the empirical prior, K = 20, {SEEDS} seeds: simulated RMS planned {:.4} mm / random {:.4} mm = {ratio:.3}",
        mean(&planned_rms) * 1e3,
        mean(&random_rms) * 1e3
    );
    assert!(ratio <= 0.80, "{planned_rms:?} against {random_rms:?}");
}

/// And on the other arms of robots/ (5 seeds each, the UR5e's campaign
/// otherwise): planned poses under the prior never lose to random ones on
/// average.
#[test]
fn planned_poses_never_lose_under_the_prior_on_any_shipped_arm() {
    let dir = tempfile::tempdir().unwrap();
    for (urdf, k) in [
        ("panda.urdf", 25),
        ("iiwa14.urdf", 25),
        ("puma560.urdf", 20),
    ] {
        let arm = |seed: u64, poses: &str| {
            ur5e(seed, poses)
                .replace("robots/ur5e.urdf", &format!("robots/{urdf}"))
                .replace(
                    "  identify: [all]\n",
                    "  identify: [all]\n  prior: empirical\n",
                )
        };
        let (mut planned_rms, mut random_rms) = (Vec::new(), Vec::new());
        for seed in 0..5 {
            plan_into(
                &arm(seed, &format!("poses: {k}")),
                dir.path(),
                &request(k, seed),
            );
            let with_plan = run_text(&arm(seed, "poses_file: poses.csv"), dir.path());
            let random = run_text(&arm(seed, &format!("poses: {k}")), dir.path());
            let validation = |r: &Run| r.report.validation.as_ref().unwrap().rms_after_m;
            planned_rms.push(validation(&with_plan));
            random_rms.push(validation(&random));
        }
        let ratio = mean(&planned_rms) / mean(&random_rms);
        println!("{urdf} under the empirical prior, K = {k}, 5 seeds: planned / random simulated RMS {ratio:.3}");
        assert!(
            ratio <= 1.0,
            "{urdf}: {planned_rms:?} against {random_rms:?}"
        );
    }
}

/// The planned set's D-criterion is at least greedy selection's and the
/// best of 100 random sets' (each evaluated from scratch).
#[test]
fn the_d_criterion_beats_greedy_and_the_best_random_set() {
    let dir = tempfile::tempdir().unwrap();
    for seed in 0..SEEDS {
        let run = plan_text(&ur5e(seed, "poses: 20"), dir.path());
        let prepared = planning::prepare(&run, &request(20, seed)).unwrap();
        let design = prepared.candidates.design(20, 1e-6).unwrap();
        let planned = design.evaluate(&design.select().chosen).log_det;
        let greedy = design.evaluate(&design.greedy()).log_det;
        let best = design
            .random_sets(20, 100, seed + 1000)
            .iter()
            .map(|s| design.evaluate(s).log_det)
            .fold(f64::NEG_INFINITY, f64::max);
        assert!(
            planned >= greedy,
            "seed {seed}: {planned} < greedy {greedy}"
        );
        assert!(planned >= best, "seed {seed}: {planned} < random {best}");
    }
}

/// configs/puma-tool.yaml: 15 planned poses identify all 12 of the
/// paper's parameters, end to end, and predict at most 0.85 × the
/// validation RMS of 15 random poses.
#[test]
fn fifteen_planned_puma_poses_identify_the_paper_parameters() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo().join("configs/puma-tool.yaml"))
        .unwrap()
        .replace("../robots", &repo().join("robots").display().to_string());
    let mut ratios = Vec::new();
    for seed in 0..SEEDS {
        let planned = plan_into(&text, dir.path(), &request(15, seed));
        let r = &planned.report;
        assert_eq!(
            r.identifiable.len(),
            12,
            "seed {seed}: {:?}",
            r.unidentifiable
        );
        assert_eq!(r.planned.rank, 12);
        ratios.push(
            r.planned.predicted_validation_rms_m.unwrap()
                / r.random_median.predicted_validation_rms_m.unwrap(),
        );
    }
    println!(
        "PUMA tool, K = 15: predicted RMS planned / random median: mean {:.3}, max {:.3}",
        mean(&ratios),
        ratios.iter().copied().fold(0.0, f64::max)
    );
    assert!(mean(&ratios) <= 0.85, "{ratios:?}");
    assert!(ratios.iter().all(|&r| r <= 0.85), "every seed: {ratios:?}");
    // The last plan, run: every one of the 12 parameters identifiable.
    let run = run_text(
        &text.replace("poses: 10\n      batches: 4", "poses_file: poses.csv"),
        dir.path(),
    );
    let cal = &run.outcome.fit.calibration;
    assert_eq!(cal.parameters.len(), 12);
    assert!(
        cal.parameters
            .iter()
            .all(|p| p.status == robocal_solver::Status::Identifiable),
        "{:?}",
        cal.ids_with(robocal_solver::Status::Unidentifiable)
    );
}

/// `--target-rms`: the K found meets the target in prediction, K − 1 does
/// not, and the simulated validation RMS of the planned poses, averaged over
/// 20 truths and noise draws, is within 20 % of the target.
#[test]
fn target_rms_finds_the_poses_that_meet_it() {
    let dir = tempfile::tempdir().unwrap();
    let target = 0.02e-3;
    let text = ur5e(0, "poses: 20");
    let planned = planning::plan(
        &plan_text(&text, dir.path()),
        &PlanRequest {
            size: PlanSize::TargetRms(target),
            candidates: None,
            seed: 3,
        },
    )
    .unwrap();
    let r = &planned.report;
    let t = r.target.as_ref().unwrap();
    assert!(t.met);
    let k = r.poses;
    assert!(r.planned.predicted_validation_rms_m.unwrap() <= target);
    let below = t.tried.iter().find(|(n, _)| *n == k - 1);
    assert!(
        below.is_some_and(|(_, rms)| rms.is_none_or(|v| v > target)),
        "K − 1 = {} was tried and missed: {:?}",
        k - 1,
        t.tried
    );
    std::fs::write(dir.path().join("poses.csv"), planned.poses_csv()).unwrap();
    let simulated: Vec<f64> = (0..SEEDS)
        .map(|seed| {
            run_text(&ur5e(seed, "poses_file: poses.csv"), dir.path())
                .report
                .validation
                .unwrap()
                .rms_after_m
        })
        .collect();
    let m = mean(&simulated);
    println!(
        "target {:.4} mm: K = {k}, simulated validation RMS {:.4} mm (mean of {SEEDS})",
        target * 1e3,
        m * 1e3
    );
    assert!((m / target - 1.0).abs() <= 0.2, "{m} vs {target}");
}

/// Every constraint of `plan:`, checked on the planned poses with the
/// URDF's own kinematics (not the DH model the planner uses): the joint
/// margin, the marker inside the tracker's sphere, link origins and marker
/// above the floor and out of a keep-out box by the clearance, and the
/// smallest singular value of a finite-difference joint Jacobian.
#[test]
fn planned_poses_keep_every_constraint() {
    use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
    let dir = tempfile::tempdir().unwrap();
    let text = ur5e(1, "poses: 20")
        + "plan:\n  joint_margin: 10 deg\n  volume: {sphere: {center: 2100 -500 300 mm, radius: 800 mm}}\n  min_singular_value: 0.05\n  floor: -300 mm\n  clearance: 50 mm\n  keep_out: [{min: 300 -300 -100 mm, max: 800 300 200 mm}]\n";
    let planned = planning::plan(&plan_text(&text, dir.path()), &request(20, 4)).unwrap();
    let rejected = &planned.report.candidates.rejected;
    assert!(
        rejected.volume > 0 && rejected.floor > 0 && rejected.keep_out > 0 && rejected.singular > 0,
        "every constraint is active: {rejected:?}"
    );
    let chain = robocal_model::load_chain(&repo().join("robots/ur5e.urdf"), None, None).unwrap();
    let tracker = Isometry3::from_parts(
        Translation3::new(2.1, -0.5, 0.3),
        UnitQuaternion::from_euler_angles(0.0, 0.0, 150f64.to_radians()),
    );
    let marker = Vector3::new(0.03, -0.02, 0.08);
    let point = |q: &[f64]| robocal_model::chain_fk(&chain, q) * Point3::from(marker);
    let margin = 10f64.to_radians();
    let reach = chain.reach();
    for q in &planned.configurations {
        for (j, v) in chain.joints.iter().zip(q) {
            assert!(
                j.lower.is_none_or(|lo| *v >= lo + margin)
                    && j.upper.is_none_or(|hi| *v <= hi - margin)
            );
        }
        let p = point(q);
        assert!(((tracker * p).coords - Vector3::new(2.1, -0.5, 0.3)).norm() <= 0.8);
        let mut points: Vec<Vector3<f64>> = chain
            .joint_frames(q)
            .iter()
            .map(|f| f.translation.vector)
            .collect();
        points.push(robocal_model::chain_fk(&chain, q).translation.vector);
        points.push(p.coords);
        for x in &points {
            assert!(x.z >= -0.25, "{x:?} is within 50 mm of the floor");
            let inside =
                x.x > 0.25 && x.x < 0.85 && x.y > -0.35 && x.y < 0.35 && x.z > -0.15 && x.z < 0.25;
            assert!(!inside, "{x:?} in the keep-out box");
        }
        // Central differences of the URDF FK: linear rows / reach, angular rows.
        let h = 1e-6;
        let mut jac = nalgebra::DMatrix::zeros(6, q.len());
        for k in 0..q.len() {
            let (mut a, mut b) = (q.clone(), q.clone());
            a[k] += h;
            b[k] -= h;
            let dp = (point(&a) - point(&b)) / (2.0 * h * reach);
            let ra = robocal_model::chain_fk(&chain, &a).rotation;
            let rb = robocal_model::chain_fk(&chain, &b).rotation;
            let dr = (ra * rb.inverse()).scaled_axis() / (2.0 * h);
            for r in 0..3 {
                jac[(r, k)] = dp[r];
                jac[(r + 3, k)] = dr[r];
            }
        }
        let smallest = jac
            .singular_values()
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        assert!(smallest >= 0.05 - 1e-6, "σ_min {smallest}");
    }
}
