//! Real motion-capture data (FIGAROH examples, tests/data/README.md) and
//! unknown measurement frames.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

mod support;

use support::{repo, run_config, run_file, setup_of};

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use robocal_model::{reference, FrameCoord};
use robocal_pipeline::common::ValidationKind;
use robocal_solver::calibrate::{frame_unknowns, rms, Calibrator, ModelSelection};
use robocal_solver::simulate::{simulate, SimulationSpec};
use robocal_solver::{Frames, IdentifyOptions, MeasurementKind, MeasurementSetup, Noise};

/// (LOO RMS before, after), m.
fn loo_of(config: &str) -> (f64, f64) {
    let run = run_config(config);
    let out = &run.outcome;
    let v = out.validation.as_ref().unwrap();
    assert_eq!(v.kind, ValidationKind::Loo);
    assert_eq!(
        v.held_out.readings.len(),
        out.measured.batches[0]
            .iter()
            .map(|o| o.readings.len())
            .sum::<usize>()
    );
    (
        rms(&v.held_out.before_errors()),
        rms(&v.held_out.after_errors()),
    )
}

/// Reference (a Python peer tool on the same files, leave-one-out marker
/// position RMS): UR10 4.02 mm frames only / 4.27 mm full calibration;
/// TIAGo marker 1: 4.56 mm frames only / 4.19 mm full.
///
/// Issue 16's targets, with the same `select_model: evidence` in the three
/// configurations (the evidence picks the sparse model or the complete
/// model under the empirical-Bayes prior, fold by fold): UR10 ≤ 3.80 mm,
/// TIAGo ≤ 3.85 mm, TIAGo with three markers ≤ 4.25 mm (a study of the same
/// data found 3.62 mm for the prior on the TIAGo, and 4.03–4.09 mm for it on
/// the UR10, where BIC forward gave 3.696 mm). Issue 25's: within 1 % of
/// those results or better, with each kind's own noise level and least
/// squares among the candidates: UR10 ≤ 3.733 mm, TIAGo ≤ 3.857 mm, TIAGo
/// with three markers ≤ 4.138 mm.
#[test]
fn ur10_leave_one_out_beats_the_peer_and_frames_only() {
    assert_eq!(
        setup_of(&repo().join("configs/ur10-mocap.yaml"))
            .calibrator
            .selection,
        ModelSelection::Evidence
    );
    let (before, after) = loo_of("ur10-mocap.yaml");
    // Our frames-only figure agrees with the peer's (same data, same
    // model; the peer weighs orientation by its declared σ, robocal by the
    // orientation's own noise level, 0.37 × the declared: 4.07 mm).
    assert!((before - 4.02e-3).abs() < 0.05e-3, "frames only {before}");
    assert!(
        after <= 3.733e-3 && after < before,
        "after {after}, before {before}"
    );
}

#[test]
fn tiago_leave_one_out_beats_the_peer_and_frames_only() {
    for config in ["tiago-mocap.yaml", "tiago-mocap-3markers.yaml"] {
        let plan = setup_of(&repo().join("configs").join(config));
        assert_eq!(
            plan.calibrator.selection,
            ModelSelection::Evidence,
            "{config}"
        );
    }
    let (before, after) = loo_of("tiago-mocap.yaml");
    assert!((before - 4.56e-3).abs() < 0.05e-3, "frames only {before}");
    assert!(
        after <= 3.857e-3 && after < before,
        "after {after}, before {before}"
    );
    // The fold-by-fold choice is reported, one per fold.
    let run = run_config("tiago-mocap.yaml");
    let v = run.report.validation.as_ref().unwrap();
    assert_eq!(v.candidate_per_fold.len(), v.parameters_per_fold.len());
    for (c, k) in v.candidate_per_fold.iter().zip(&v.parameters_per_fold) {
        let expected = match c {
            robocal_solver::calibrate::Candidate::Prior
            | robocal_solver::calibrate::Candidate::LeastSquares => 32,
            robocal_solver::calibrate::Candidate::FramesOnly => 0,
            robocal_solver::calibrate::Candidate::Sparse => *k,
        };
        assert_eq!(*k, expected, "{c:?}");
    }
    let (before3, after3) = loo_of("tiago-mocap-3markers.yaml");
    assert!(
        after3 <= 4.138e-3 && after3 < before3,
        "3 markers: {after3} vs {before3}"
    );
}

/// A measurement frame anywhere (here pitched 90°, where rpy would lock)
/// and an unknown marker: recovered from the automatic start.
#[test]
fn unknown_frames_are_recovered_from_the_automatic_start() {
    let nominal = reference::puma560();
    let truth = Frames {
        measurement_from_base: Isometry3::from_parts(
            Translation3::new(1.7, -0.4, 0.9),
            UnitQuaternion::from_euler_angles(0.3, std::f64::consts::FRAC_PI_2, -2.0),
        ),
        markers: vec![Isometry3::translation(0.06, -0.03, 0.12)],
    };
    let setup = MeasurementSetup {
        kind: MeasurementKind::Position,
        noise: Noise {
            position_m: 1e-5,
            orientation_rad: 1.0,
        },
    };
    let spec = SimulationSpec {
        deviations: Vec::new(),
        random: None,
        seed: 21,
        noise_seed: None,
        batches: 1,
        poses_per_batch: 30,
        validation_poses: 0,
        outliers: None,
        configurations: Vec::new(),
    };
    let sim = simulate(&nominal, &truth, &setup, &spec);
    let plan = Calibrator {
        nominal: nominal.clone(),
        setup,
        known_frames: None,
        frame_guess: None,
        markers: 1,
        candidates: vec![Vec::new()],
        selection: ModelSelection::None,
        options: IdentifyOptions::default(),
    };
    assert_eq!(
        plan.unknowns(0),
        frame_unknowns(1, MeasurementKind::Position)
    );
    assert!(plan
        .unknowns(0)
        .contains(&robocal_solver::Unknown::Frame(FrameCoord::Ry)));
    let fit = plan.fit(&sim.batches).unwrap();
    let est = &fit.calibration.estimate.frames;
    let dp = (est.measurement_from_base.translation.vector
        - truth.measurement_from_base.translation.vector)
        .norm();
    let dr = est
        .measurement_from_base
        .rotation
        .angle_to(&truth.measurement_from_base.rotation);
    let dm = (est.markers[0].translation.vector - truth.markers[0].translation.vector).norm();
    assert!(
        dp < 0.05e-3 && dr < 0.05e-3 && dm < 0.05e-3,
        "{dp:e} m, {dr:e} rad, marker {dm:e} m"
    );
    assert!((0.8..1.25).contains(&fit.calibration.sigma_hat.unwrap()));
    // A user's guess of the frame, 5 mm and 20 mrad off, converges as well.
    let mut guessed = plan.clone();
    let off = Isometry3::from_parts(
        Translation3::new(0.005, 0.0, -0.003),
        UnitQuaternion::from_euler_angles(0.02, -0.01, 0.0),
    );
    guessed.frame_guess = Some(off * truth.measurement_from_base);
    let g = guessed.fit(&sim.batches).unwrap();
    let dg = (g
        .calibration
        .estimate
        .frames
        .measurement_from_base
        .translation
        .vector
        - truth.measurement_from_base.translation.vector)
        .norm();
    assert!(dg < 0.05e-3, "from a guess: {dg:e} m");
    // The automatic start alone is already close (millimetres at most).
    let dm0 = (fit.start.markers[0].translation.vector - Vector3::new(0.06, -0.03, 0.12)).norm();
    assert!(dm0 < 2e-3, "start marker {dm0}");
}

/// A simulated campaign written as a measurement file (what `robocal
/// simulate` writes) replays as a file-based run: the calibrated
/// predictions match the true robot seen through the true frames (read
/// back from the truth JSON) to the noise-limited level.
#[test]
fn simulated_campaign_replays_from_its_file() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("campaign.csv");
    let plan = setup_of(&repo().join("configs/panda-sim.yaml"));
    let c = robocal_pipeline::run::campaign::campaign(&plan, plan.simulation().unwrap());
    std::fs::write(&csv, &c.csv).unwrap();
    let truth = serde_json::to_value(&c.truth).unwrap();
    let config = dir.path().join("replay.yaml");
    std::fs::write(
        &config,
        format!(
            "robot: {{urdf: {}}}\nparameters: {{identify: [all]}}\nmeasurements:\n  type: position\n  noise: {{position: 0.02 mm}}\n  source: {{file: {{path: {}}}}}\n",
            repo().join("robots/panda.urdf").display(),
            csv.display()
        ),
    )
    .unwrap();
    let run = run_file(&config);
    assert!(
        run.setup.frames_estimated(),
        "files estimate the frames by default"
    );
    let sigma = run.outcome.fit.calibration.sigma_hat.unwrap();
    assert!((0.8..1.25).contains(&sigma), "σ̂ {sigma}");
    // The true robot and frames from the truth file.
    let mut model = run.setup.nominal().clone();
    for (id, v) in truth["parameters"].as_object().unwrap() {
        model.set(model.param_by_id(id).unwrap(), v.as_f64().unwrap());
    }
    let f = &truth["base_in_measurement_frame"];
    let get3 = |v: &serde_json::Value| {
        [
            v[0].as_f64().unwrap(),
            v[1].as_f64().unwrap(),
            v[2].as_f64().unwrap(),
        ]
    };
    let m = get3(&truth["markers_in_tip_m"][0]);
    let true_frames = Frames {
        measurement_from_base: robocal_model::XyzRpy {
            xyz: get3(&f["xyz_m"]),
            rpy: get3(&f["rpy_rad"]),
        }
        .to_isometry(),
        markers: vec![Isometry3::translation(m[0], m[1], m[2])],
    };
    let est = &run.outcome.fit.calibration.estimate;
    let mut ws = robocal_model::Workspace::new(&model);
    let mut worst: f64 = 0.0;
    for k in 0..50 {
        let q: Vec<f64> = model
            .rows
            .iter()
            .enumerate()
            .map(|(i, r)| {
                let (lo, hi) = (r.lower.unwrap(), r.upper.unwrap());
                lo + (hi - lo) * (0.5 + 0.45 * ((k * 7 + i * 3) as f64).sin())
            })
            .collect();
        let a = robocal_solver::measurement::predict(&model, &true_frames, 0, &q, &mut ws)
            .translation
            .vector;
        let b = robocal_solver::measurement::predict(&est.model, &est.frames, 0, &q, &mut ws)
            .translation
            .vector;
        worst = worst.max((a - b).norm());
    }
    assert!(
        worst < 0.1e-3,
        "replayed calibration off the truth by {worst} m"
    );
}

/// k-fold, hold-out and file validation of a file-based run.
#[test]
fn every_validation_kind_runs_on_files() {
    let dir = tempfile::tempdir().unwrap();
    let data = repo().join("tests/data/mocap/tiago_measurements.csv");
    let text = std::fs::read_to_string(&data).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    // The last 8 poses as a separate validation file.
    let (head, tail) = lines.split_at(lines.len() - 8);
    std::fs::write(dir.path().join("fit.csv"), head.join("\n") + "\n").unwrap();
    std::fs::write(
        dir.path().join("check.csv"),
        format!("{}\n{}\n", lines[0], tail.join("\n")),
    )
    .unwrap();
    for (validation, kind, poses) in [
        ("{kfold: 4, seed: 1}", "kfold", 26),
        ("{holdout: 0.25, seed: 2}", "holdout", 7),
        ("{file: check.csv}", "file", 8),
    ] {
        let cfg = dir.path().join(format!("{kind}.yaml"));
        std::fs::write(
            &cfg,
            format!(
                "robot: {{urdf: {}, base: base_footprint, tip: wrist_ft_tool_link}}\nparameters: {{identify: [joints.theta]}}\nmeasurements:\n  type: position\n  noise: {{position: 2 mm}}\n  source: {{file: {{path: fit.csv, markers: [1]}}}}\nvalidation: {validation}\n",
                repo().join("tests/data/mocap/tiago_hey5.urdf").display()
            ),
        )
        .unwrap();
        let run = run_file(&cfg);
        let v = run.outcome.validation.as_ref().unwrap();
        assert_eq!(serde_json::to_value(v.kind).unwrap(), kind);
        // A validation file is an input: the report says which, and its hash.
        let source = &run.report.validation.as_ref().unwrap().source;
        match source {
            Some(robocal_pipeline::saved::records::SourceReport::File {
                path,
                sha256,
                rows,
                ..
            }) => {
                assert_eq!(kind, "file");
                assert!(path.ends_with("check.csv"), "{path}");
                assert_eq!(*rows, 8);
                assert_eq!(
                    *sha256,
                    robocal_pipeline::common::sha256_hex(
                        &std::fs::read(dir.path().join("check.csv")).unwrap()
                    )
                );
            }
            None => assert_ne!(kind, "file"),
            s => panic!("{s:?}"),
        }
        assert_eq!(v.held_out.readings.len(), poses, "{kind}");
        // Millimetre motion capture: held-out errors of a few millimetres.
        let (b, a) = (
            rms(&v.held_out.before_errors()),
            rms(&v.held_out.after_errors()),
        );
        assert!(
            (1e-3..10e-3).contains(&b) && (1e-3..10e-3).contains(&a),
            "{kind}: {b} {a}"
        );
    }
}
