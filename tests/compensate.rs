//! Compensation of whole programs from a saved calibration, against the
//! simulation's truth (an independent robot the calibration never sees):
//! PUMA targets reached by the true robot, the uncertainty against the
//! true errors' spread over several calibrations, and a UR5e trajectory
//! that stays on its branch and on its Cartesian path.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

mod support;
use std::path::Path;

use nalgebra::{Isometry3, Point3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use robocal_model::{tip_pose, Workspace};
use robocal_pipeline::tools::program::{self, Input, Program, Settings};
use robocal_pipeline::Saved;
use robocal_pipeline::{run_setup, ConfigFile, Run, Setup, Silent};
use robocal_solver::compensate::{Controlled, Flag};
use robocal_solver::simulate::random_configuration;
use robocal_solver::Estimate;
use support::repo;

/// A run of `config` with simulation seed `seed`.
fn run_seeded(config: &str, seed: u64) -> Run {
    let mut plan = Setup::new(ConfigFile::read(&repo().join(config)).unwrap()).unwrap();
    plan.simulation_mut().unwrap().spec.seed = seed;
    run_setup(plan, &Silent).unwrap()
}

/// The run's calibration as `robocal compensate` reads it: through
/// calibration.json's text.
fn saved(run: &Run) -> Saved {
    let json = run.calibration.to_json();
    let file: robocal_pipeline::CalibrationFile = serde_json::from_str(&json).unwrap();
    Saved::from_file(file, Path::new("calibration.json"), String::new()).unwrap()
}

/// The simulation's true robot.
fn truth(run: &Run) -> Estimate {
    let t = run.outcome.measured.truth.as_ref().unwrap();
    Estimate {
        model: t.model.clone(),
        frames: t.frames.clone(),
    }
}

/// Marker 1's position at `q` in the measurement frame (`in_measurement`)
/// or the base link frame.
fn marker_at(e: &Estimate, q: &[f64], in_measurement: bool) -> nalgebra::Vector3<f64> {
    let mut ws = Workspace::new(&e.model);
    let base = if in_measurement {
        e.frames.measurement_from_base
    } else {
        Isometry3::identity()
    };
    (base * tip_pose(&e.model, q, &mut ws) * e.frames.markers[0] * Point3::origin()).coords
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

/// 200 PUMA targets a program would hold: where the nominal model puts
/// the tool point at random joints 0.05 rad or more inside the limits (so
/// that the true robot reaches them), with those joints (the branch).
fn puma_program(saved: &Saved, seed: u64) -> (String, Vec<Vec<f64>>) {
    let model = &saved.nominal.model;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut text = format!("point,x,y,z,{}\n", model.joint_names().join(","));
    let mut qs = Vec::new();
    for k in 0..200 {
        let q: Vec<f64> = random_configuration(model, &mut rng)
            .iter()
            .zip(&model.rows)
            .map(|(v, r)| {
                let (lo, hi) = (r.lower.unwrap() + 0.05, r.upper.unwrap() - 0.05);
                lo + (v - r.lower.unwrap()) / (r.upper.unwrap() - r.lower.unwrap()) * (hi - lo)
            })
            .collect();
        let p = marker_at(&saved.nominal, &q, false);
        let joints: Vec<String> = q.iter().map(|v| v.to_string()).collect();
        text += &format!("{k},{},{},{},{}\n", p.x, p.y, p.z, joints.join(","));
        qs.push(q);
    }
    (text, qs)
}

/// configs/puma-tool.yaml, 200 random targets: the true robot reaches
/// every unflagged one within 0.05 mm after compensation and misses by
/// millimetres with the nominal commands; over 8 calibrations (noise and
/// pose draws) the true errors' RMS is 0.7–1.4 × the reported 1σ.
#[test]
fn puma_targets_are_reached_by_the_true_robot() {
    let (mut errors, mut sigmas, mut before) = (Vec::new(), Vec::new(), Vec::new());
    for seed in 1..=8 {
        let run = run_seeded("configs/puma-tool.yaml", seed);
        let saved = saved(&run);
        let truth = truth(&run);
        let (text, qs) = puma_program(&saved, 100 + seed);
        let program: Program = program::compensate(
            &saved,
            &text,
            Path::new("t.csv"),
            &Settings::new(Input::Targets),
        )
        .unwrap();
        assert_eq!(program.rows.len(), 200);
        let mut used = 0;
        for (row, q) in program.rows.iter().zip(&qs) {
            let target = marker_at(&saved.nominal, q, false);
            let s = row.solution.as_ref().unwrap();
            before.push((marker_at(&truth, q, false) - target).norm());
            assert!(
                !matches!(
                    row.flag,
                    Some(Flag::Limits | Flag::Unreached | Flag::Invalid)
                ),
                "seed {seed} line {}: {:?} {}",
                row.line,
                row.flag,
                row.message
            );
            used += usize::from(row.flag.is_none());
            let after = (marker_at(&truth, &s.q_corrected, false) - target).norm();
            assert!(after < 0.05e-3, "seed {seed} line {}: {after} m", row.line);
            assert!(s.predicted.position_m < 1e-9, "{s:?}");
            errors.push(after);
            sigmas.push(row.uncertainty_m.unwrap());
        }
        assert!(
            used >= 190,
            "seed {seed}: {} of 200 rows singular",
            200 - used
        );
    }
    let ratio = rms(&errors) / rms(&sigmas);
    println!(
        "nominal RMS {:.3} mm, compensated RMS {:.5} mm, 1σ RMS {:.5} mm, ratio {ratio:.3}",
        rms(&before) * 1e3,
        rms(&errors) * 1e3,
        rms(&sigmas) * 1e3
    );
    assert!(rms(&before) > 1e-3, "nominal misses by {} m", rms(&before));
    assert!((0.7..=1.4).contains(&ratio), "actual/predicted {ratio}");
}

/// configs/ur5e-sim.yaml (frames estimated: targets in the measurement
/// frame), a smooth 500-row nominal trajectory: no joint step over 10× the
/// median step, and the true robot within 0.05 mm of the nominal
/// Cartesian path.
#[test]
fn a_ur5e_trajectory_stays_on_its_branch_and_path() {
    let run = run_seeded("configs/ur5e-sim.yaml", 7);
    let saved = saved(&run);
    let truth = truth(&run);
    let model = &saved.nominal.model;
    let names = model.joint_names();
    let mut text = format!("time_s,{}\n", names.join(","));
    let mut qs = Vec::new();
    for k in 0..500 {
        let t = k as f64 / 499.0;
        let q: Vec<f64> = (0..6)
            .map(|i| {
                0.4 + 0.9 * (std::f64::consts::TAU * t * (1.0 + 0.3 * i as f64) + i as f64).sin()
            })
            .collect();
        let cells: Vec<String> = q.iter().map(|v| v.to_string()).collect();
        text += &format!("{},{}\n", t * 10.0, cells.join(","));
        qs.push(q);
    }
    let program = program::compensate(
        &saved,
        &text,
        Path::new("traj.csv"),
        &Settings::new(Input::Trajectory),
    )
    .unwrap();
    assert_eq!(program.carried, ["time_s"]);
    let corrected: Vec<&Vec<f64>> = program
        .rows
        .iter()
        .map(|r| &r.solution.as_ref().unwrap().q_corrected)
        .collect();
    let steps: Vec<f64> = corrected
        .windows(2)
        .map(|w| {
            w[0].iter()
                .zip(w[1])
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
        })
        .collect();
    let mut sorted = steps.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    let largest = sorted[sorted.len() - 1];
    assert!(
        largest <= 10.0 * median,
        "step {largest} rad, median {median} rad"
    );
    let mut worst = 0.0_f64;
    for (row, q) in program.rows.iter().zip(&qs) {
        assert_eq!(row.flag, None, "line {}: {}", row.line, row.message);
        let path = marker_at(&saved.nominal, q, true);
        let reached = marker_at(&truth, &row.solution.as_ref().unwrap().q_corrected, true);
        worst = worst.max((reached - path).norm());
    }
    println!("largest step {largest:.5} rad (median {median:.5}); true robot off the path by at most {:.4} mm", worst * 1e3);
    assert!(worst < 0.05e-3, "{worst} m");
}

/// The UR10 motion-capture calibration (pose data, frames and marker
/// estimated): 50 pose targets (qw..qz) where the nominal model puts the
/// marker frame at random joints (the elbow bent by 0.3 rad or more: a
/// stretched arm's targets may lie beyond the identified arm's reach,
/// which is flagged `unreached`), given with those joints. The identified
/// model, evaluated here through its own frames, reaches each position and
/// orientation; the 1σ of both is reported.
#[test]
fn ur10_pose_targets_are_reached_by_the_identified_model() {
    let run = support::run_config("ur10-mocap.yaml");
    let saved = saved(&run);
    let model = &saved.nominal.model;
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut text = format!("x,y,z,qw,qx,qy,qz,{}\n", model.joint_names().join(","));
    let mut targets = Vec::new();
    while targets.len() < 50 {
        let q: Vec<f64> = random_configuration(model, &mut rng)
            .iter()
            .map(|v| v * 0.5)
            .collect();
        if q[2].abs() < 0.3 {
            continue;
        }
        let mut ws = Workspace::new(model);
        let f = saved.nominal.frames.measurement_from_base
            * tip_pose(model, &q, &mut ws)
            * saved.nominal.frames.markers[0];
        let (p, r) = (f.translation.vector, f.rotation.quaternion());
        let joints: Vec<String> = q.iter().map(|v| v.to_string()).collect();
        text += &format!(
            "{},{},{},{},{},{},{},{}\n",
            p.x,
            p.y,
            p.z,
            r.w,
            r.i,
            r.j,
            r.k,
            joints.join(",")
        );
        targets.push(f);
    }
    let program = program::compensate(
        &saved,
        &text,
        Path::new("t.csv"),
        &Settings::new(Input::Targets),
    )
    .unwrap();
    assert!(program.pose);
    assert!(program
        .header()
        .contains(&"orientation_uncertainty_rad".to_string()));
    let cal = &saved.calibrated;
    for (row, target) in program.rows.iter().zip(&targets) {
        if row.flag == Some(Flag::Singular) {
            continue;
        }
        assert_eq!(row.flag, None, "line {}: {}", row.line, row.message);
        let q = &row.solution.as_ref().unwrap().q_corrected;
        let mut ws = Workspace::new(&cal.model);
        let f = cal.frames.measurement_from_base
            * tip_pose(&cal.model, q, &mut ws)
            * cal.frames.markers[0];
        let (dp, dr) = robocal_model::frame::pose_distance(&f, target);
        assert!(dp < 1e-9 && dr < 1e-9, "{dp} m, {dr} rad");
        assert!(row.uncertainty_m.unwrap() > 0.0);
        assert!(row.orientation_uncertainty_rad.unwrap() > 0.0);
    }
    // The same joints as a trajectory: each row's target is the nominal
    // marker frame there, position and orientation (pose data).
    let joints_only: String = text
        .lines()
        .map(|l| l.split(',').skip(7).collect::<Vec<_>>().join(",") + "\n")
        .collect();
    let program = program::compensate(
        &saved,
        &joints_only,
        Path::new("traj.csv"),
        &Settings::new(Input::Trajectory),
    )
    .unwrap();
    assert!(program.pose);
    for (row, target) in program.rows.iter().zip(&targets) {
        if row.flag.is_some() {
            continue;
        }
        let q = &row.solution.as_ref().unwrap().q_corrected;
        let mut ws = Workspace::new(&cal.model);
        let f = cal.frames.measurement_from_base
            * tip_pose(&cal.model, q, &mut ws)
            * cal.frames.markers[0];
        let (dp, dr) = robocal_model::frame::pose_distance(&f, target);
        assert!(dp < 1e-9 && dr < 1e-9, "trajectory: {dp} m, {dr} rad");
    }
}

/// report.json → Saved gives back the run's own calibration bit for bit:
/// models, frames, covariance and the chain's URDF origins; and the
/// uncertainty a saved calibration reports equals the run's own
/// propagation (uncertainty::position_variances on the live calibration,
/// an estimated marker included).
#[test]
fn a_saved_calibration_is_the_run_itself() {
    let run = run_seeded("configs/ur5e-sim.yaml", 3);
    let saved = saved(&run);
    let cal = &run.outcome.fit.calibration;
    assert_eq!(saved.calibrated, cal.estimate);
    assert_eq!(saved.nominal, run.outcome.baseline);
    let c = cal.covariance.as_ref().unwrap();
    let s = saved.covariance.as_ref().unwrap();
    assert_eq!(s.unknowns, c.unknowns);
    assert_eq!(s.matrix, c.matrix);
    assert!(c
        .unknowns
        .iter()
        .any(|u| matches!(u, robocal_solver::Unknown::Marker(..))));
    for name in &run.setup.robot.chain.path {
        let original = run.setup.robot.tree.joint(name).unwrap();
        let again = saved.tree.joint(name).unwrap();
        assert_eq!(again.origin, original.origin, "{name}");
        assert_eq!(again.axis, original.axis, "{name}");
    }
    // The 1σ of compensated points against the live calibration's.
    let model = &saved.nominal.model;
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let qs: Vec<Vec<f64>> = (0..20)
        .map(|_| random_configuration(model, &mut rng))
        .collect();
    let compensator = robocal_solver::compensate::Compensator::new(
        &saved.nominal,
        &saved.calibrated,
        saved.covariance.as_ref(),
        robocal_solver::compensate::TargetFrame::Measurement,
        Controlled::Marker(0),
        (0..6).collect(),
    )
    .unwrap();
    let refs: Vec<&[f64]> = qs.iter().map(Vec::as_slice).collect();
    let (sigma, _) = compensator.uncertainties(&refs, false).unwrap();
    let probes: Vec<robocal_solver::Observation> = qs
        .iter()
        .map(|q| robocal_solver::Observation {
            q: q.clone(),
            readings: vec![robocal_solver::MarkerReading {
                marker: 0,
                position: nalgebra::Vector3::zeros(),
                orientation: None,
            }],
            line: None,
        })
        .collect();
    let live = robocal_solver::uncertainty::position_variances(cal, &probes).unwrap();
    for (s, v) in sigma.iter().zip(&live) {
        assert!(
            (s - v.sqrt()).abs() <= 1e-12 * v.sqrt(),
            "{s} against {}",
            v.sqrt()
        );
    }
}

/// PUMA, moving joints 1–3 only (the paper's compensation): the wrist keeps
/// its nominal joints exactly, and the true robot still reaches each
/// target within 0.05 mm; a row whose given joints are outside the limits
/// is flagged `limits`; the tip link's frame as the controlled frame
/// reaches nominal tip positions on the identified model (its FK here);
/// carried cells with commas are quoted.
#[test]
fn puma_joint_subsets_tip_targets_and_limits() {
    let run = run_seeded("configs/puma-tool.yaml", 2);
    let saved = saved(&run);
    let truth = truth(&run);
    let (text, qs) = puma_program(&saved, 7);
    let mut subset = Settings::new(Input::Targets);
    subset.joints = Some(vec!["joint_1".into(), "joint_2".into(), "joint_3".into()]);
    let program = program::compensate(&saved, &text, Path::new("t.csv"), &subset).unwrap();
    for (row, q) in program.rows.iter().zip(&qs) {
        let s = row.solution.as_ref().unwrap();
        assert_eq!(s.q_corrected[3..], s.q_nominal[3..]);
        if row.flag.is_none() {
            let target = marker_at(&saved.nominal, q, false);
            let after = (marker_at(&truth, &s.q_corrected, false) - target).norm();
            assert!(after < 0.05e-3, "line {}: {after} m", row.line);
        }
    }
    assert!(program.rows.iter().filter(|r| r.flag.is_none()).count() >= 180);
    // Given joints outside the limits.
    let model = &saved.nominal.model;
    let mut q = qs[0].clone();
    q[2] = model.rows[2].upper.unwrap() + 0.1;
    let p = marker_at(&saved.nominal, &q, false);
    let cells: Vec<String> = q.iter().map(|v| v.to_string()).collect();
    let bad = format!(
        "x,y,z,{}\n{},{},{},{}\n",
        model.joint_names().join(","),
        p.x,
        p.y,
        p.z,
        cells.join(",")
    );
    let program = program::compensate(
        &saved,
        &bad,
        Path::new("t.csv"),
        &Settings::new(Input::Targets),
    )
    .unwrap();
    assert_eq!(program.rows[0].flag, Some(Flag::Limits));
    assert!(
        program.rows[0].message.contains("joint_3"),
        "{}",
        program.rows[0].message
    );
    // The tip link's frame.
    let mut tip = Settings::new(Input::Targets);
    tip.controlled = Controlled::Tip;
    let mut text = String::from("label,x,y,z\n");
    for q in &qs[..20] {
        let mut ws = Workspace::new(model);
        let p = tip_pose(model, q, &mut ws).translation.vector;
        text += &format!(
            "\"tip, {}\",{},{},{}\n",
            text.lines().count(),
            p.x,
            p.y,
            p.z
        );
    }
    let program = program::compensate(&saved, &text, Path::new("t.csv"), &tip).unwrap();
    let cal = &saved.calibrated.model;
    for (row, q) in program.rows.iter().zip(&qs) {
        assert!(row.flag.is_none() || row.flag == Some(Flag::Singular));
        let mut ws = Workspace::new(model);
        let target = tip_pose(model, q, &mut ws).translation.vector;
        let mut ws = Workspace::new(cal);
        let reached = tip_pose(cal, &row.solution.as_ref().unwrap().q_corrected, &mut ws);
        assert!((reached.translation.vector - target).norm() < 1e-9);
        assert!(row.carried[0].starts_with("tip, "));
    }
    let csv = program.csv();
    assert!(
        csv.lines().nth(1).unwrap().starts_with("\"tip, 1\","),
        "{csv}"
    );
}
