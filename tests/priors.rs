//! Priors (issue 16): MAP identification with declared and empirical-Bayes
//! priors, checked against simulations whose truth is known.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

mod support;

use nalgebra::Vector3;
use robocal_model::{KinematicModel, Param};
use robocal_pipeline::config::params::param_set;
use robocal_solver::calibrate::rms;
use robocal_solver::measurement::position_errors;
use robocal_solver::prior::{Prior, Sigma};
use robocal_solver::simulate::{simulate, RandomDeviations, SimulationSpec};
use robocal_solver::{
    identify, Estimate, Frames, IdentifyOptions, MeasurementKind, MeasurementSetup, Noise, Problem,
    Status, Unknown,
};
use support::{repo, run_file};

/// The validation RMS (m) of configs/NAME run with `prior` (YAML, or none)
/// added under `parameters:`.
fn validation_rms(name: &str, prior: Option<&str>) -> f64 {
    let text = std::fs::read_to_string(repo().join("configs").join(name)).unwrap();
    let robots = repo().join("robots");
    let mut text = text.replace("../robots/", &format!("{}/", robots.display()));
    if let Some(p) = prior {
        text = text.replacen("parameters:\n", &format!("parameters:\n  prior: {p}\n"), 1);
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, text).unwrap();
    let run = run_file(&path);
    run.report.validation.as_ref().unwrap().rms_after_m
}

/// Rich simulated data (the PUMA of the paper, 40 poses; the UR5e with its
/// frames estimated, 60 poses): a declared prior ten times the true
/// deviations (the RMS of each kind's) leaves the validation RMS within 2 %,
/// and the empirical-Bayes prior does no worse than none, within 2 %.
#[test]
fn a_weak_or_empirical_prior_leaves_rich_data_alone() {
    // PUMA: lengths RMS 2.03 mm, angles 2.02 mrad (paper table 3);
    // UR5e: random deviations of σ 0.5 mm, 0.5 mrad.
    for (config, declared) in [
        ("puma.yaml", "{length: 20.3 mm, angle: 20.2 mrad}"),
        ("ur5e-sim.yaml", "{length: 5 mm, angle: 5 mrad}"),
    ] {
        let none = validation_rms(config, None);
        let weak = validation_rms(config, Some(declared));
        let empirical = validation_rms(config, Some("empirical"));
        eprintln!("{config}: validation RMS without a prior {none:.4e} m, declared {weak:.4e} m, empirical {empirical:.4e} m");
        assert!(
            (weak / none - 1.0).abs() < 0.02,
            "{config}: declared prior {weak} m against {none} m"
        );
        assert!(
            empirical <= 1.02 * none,
            "{config}: empirical prior {empirical} m against {none} m"
        );
    }
}

/// The UR5e of robots/, its joint parameters as unknowns, position data of
/// σ `noise_m` at the marker `point` (tip link frame), frames known.
fn ur5e(noise_m: f64, point: Vector3<f64>) -> (Vec<Param>, Problem) {
    let chain = robocal_model::load_chain(&repo().join("robots/ur5e.urdf"), None, None).unwrap();
    let nominal = KinematicModel::from_chain(&chain);
    let params = param_set(&nominal, "joints").unwrap();
    let problem = Problem {
        start: Estimate {
            model: nominal,
            frames: Frames::single_point(point),
        },
        unknowns: params.iter().map(|&p| Unknown::Model(p)).collect(),
        setup: MeasurementSetup {
            kind: MeasurementKind::Position,
            noise: Noise {
                position_m: noise_m,
                orientation_rad: 1.0,
            },
        },
    };
    (params, problem)
}

/// A simulated campaign of `poses` poses (and `validation` noise-free
/// ones) with random deviations of σ `size` (m, rad) on `params`.
fn campaign(
    problem: &Problem,
    params: &[Param],
    size: f64,
    seed: u64,
    poses: usize,
    validation: usize,
) -> robocal_solver::simulate::Simulation {
    let spec = SimulationSpec {
        deviations: Vec::new(),
        random: Some(RandomDeviations {
            params: params.to_vec(),
            length_m: size,
            angle_rad: size,
        }),
        seed,
        noise_seed: None,
        batches: 1,
        poses_per_batch: poses,
        validation_poses: validation,
        outliers: None,
        configurations: Vec::new(),
    };
    simulate(
        &problem.start.model,
        &problem.start.frames,
        &problem.setup,
        &spec,
    )
}

/// Monte Carlo over 100 draws of a simulated UR5e (25 poses, 1 mm noise,
/// frames known), each with its own true deviations drawn from a known
/// prior (σ 1 mm, 1 mrad on every joint parameter) and its own noise:
/// MAP with the empirical prior predicts held-out poses better than plain
/// least squares of the complete model, and its posterior σ matches the
/// spread of the estimates around the truths within ±20 %, for lengths and
/// for angles.
#[test]
fn empirical_prior_beats_least_squares_and_its_sigma_is_honest() {
    let (params, problem) = ur5e(1e-3, Vector3::new(0.03, -0.02, 0.08));
    let map_options = IdentifyOptions {
        prior: Some(Prior::empirical()),
        ..IdentifyOptions::default()
    };
    let (mut ls_rms, mut map_rms) = (Vec::new(), Vec::new());
    // Per kind (lengths, angles): squared errors and squared posterior σ.
    let mut err2 = [0.0; 2];
    let mut var = [0.0; 2];
    let mut count = [0usize; 2];
    let mut prior_dominated = 0;
    for draw in 0..100 {
        let sim = campaign(&problem, &params, 1e-3, 1600 + draw, 25, 200);
        let held_out = |e: &Estimate| rms(&position_errors(&e.model, &e.frames, &sim.validation));
        let ls = identify(&problem, &sim.batches, &IdentifyOptions::default()).unwrap();
        let map = identify(&problem, &sim.batches, &map_options).unwrap();
        ls_rms.push(held_out(&ls.estimate));
        map_rms.push(held_out(&map.estimate));
        for p in &map.parameters {
            let Unknown::Model(param) = p.unknown else {
                continue;
            };
            let k = usize::from(p.is_angle());
            let std = p.std.expect("MAP estimates every parameter with a σ");
            err2[k] += (p.estimate - sim.truth.get(param)).powi(2);
            var[k] += std * std;
            count[k] += 1;
            prior_dominated += usize::from(p.status == Status::Prior);
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (ls_mean, map_mean) = (mean(&ls_rms), mean(&map_rms));
    let wins = ls_rms.iter().zip(&map_rms).filter(|(l, m)| m < l).count();
    eprintln!(
        "{} joint parameters; validation RMS: least squares {:.4} mm, MAP {:.4} mm (MAP better in {wins} of 100); prior-dominated estimates {prior_dominated}",
        params.len(),
        ls_mean * 1e3,
        map_mean * 1e3
    );
    assert!(
        map_mean < ls_mean,
        "MAP {map_mean} m, least squares {ls_mean} m"
    );
    for (k, kind) in ["lengths", "angles"].iter().enumerate() {
        let spread = (err2[k] / count[k] as f64).sqrt();
        let sigma = (var[k] / count[k] as f64).sqrt();
        eprintln!(
            "{kind}: spread {spread:.3e}, posterior σ {sigma:.3e}, ratio {:.3}",
            sigma / spread
        );
        assert!(
            (sigma / spread - 1.0).abs() <= 0.2,
            "{kind}: posterior σ {sigma} against a spread of {spread}"
        );
    }
}

/// A declared prior with a σ of its own on one parameter: that parameter's
/// posterior σ never exceeds its prior σ, and with data that say nothing of
/// it (a parameter the measurements cannot see), it keeps the prior σ and is
/// reported `prior`.
#[test]
fn declared_sigmas_bound_the_posterior() {
    // The marker on the last axis: the last joint's theta moves nothing.
    let (params, problem) = ur5e(1e-4, Vector3::new(0.0, 0.0, 0.08));
    let nominal = problem.start.model.clone();
    let last_theta = *params
        .iter()
        .rfind(|p| matches!(p, Param::Row(_, robocal_model::RowParam::Theta)))
        .unwrap();
    let sim = campaign(&problem, &params, 5e-4, 5, 40, 0);
    let options = IdentifyOptions {
        prior: Some(Prior {
            length: Some(Sigma::Declared(1e-3)),
            angle: Some(Sigma::Declared(1e-3)),
            sigmas: vec![(last_theta, 2e-3)],
            means: Vec::new(),
        }),
        ..IdentifyOptions::default()
    };
    let cal = identify(&problem, &sim.batches, &options).unwrap();
    for p in &cal.parameters {
        let prior = p.prior_std.unwrap();
        let std = p.std.unwrap();
        assert!(
            std <= prior * (1.0 + 1e-9),
            "{}: {std} > prior {prior}",
            p.id
        );
    }
    let id = nominal.param_id(last_theta);
    let p = cal.parameter(&id).unwrap();
    assert_eq!(p.prior_std, Some(2e-3));
    assert_eq!(p.status, Status::Prior, "{id}");
    assert!(
        (p.std.unwrap() / 2e-3 - 1.0).abs() < 1e-4,
        "{id}: {:?}",
        p.std
    );
    // The data barely see it: it moves by far less than its prior σ.
    assert!(
        (p.estimate - p.nominal).abs() < 0.01 * 2e-3,
        "{id} moved by {} without data",
        p.estimate - p.nominal
    );
}

/// `prior.mean` from an earlier calibration's report: the prior means are
/// that report's estimates of the parameters identified, and the new
/// report lists them.
#[test]
fn prior_mean_comes_from_an_earlier_report() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo().join("configs/puma.yaml"))
        .unwrap()
        .replace(
            "../robots/",
            &format!("{}/", repo().join("robots").display()),
        );
    let first = dir.path().join("first.yaml");
    std::fs::write(&first, &text).unwrap();
    let earlier = run_file(&first);
    let old = dir.path().join("old");
    std::fs::create_dir(&old).unwrap();
    std::fs::write(
        old.join("report.json"),
        serde_json::to_string(&earlier.report).unwrap(),
    )
    .unwrap();
    let second = dir.path().join("second.yaml");
    std::fs::write(
        &second,
        text.replacen(
            "parameters:\n",
            "parameters:\n  prior: {length: 1 mm, angle: 1 mrad, mean: old}\n",
            1,
        ),
    )
    .unwrap();
    let run = run_file(&second);
    let mut checked = 0;
    for p in &run.report.parameters {
        let before = earlier
            .report
            .parameters
            .iter()
            .find(|q| q.id == p.id)
            .unwrap();
        assert_eq!(p.prior_mean, Some(before.estimate), "{}", p.id);
        assert!(p.prior_std.is_some(), "{}", p.id);
        checked += 1;
    }
    assert_eq!(checked, 12);
    assert!(run.report.prior.as_ref().unwrap().mean.ends_with("old"));
}

/// A wide prior on real data (the TIAGo, 50 mm / 50 mrad, no validation):
/// the capture frame and the marker are still estimated, as by least
/// squares; what the data cannot tell apart from them (the last joint's
/// offset against the marker) stays at its prior mean instead of taking the
/// frame's offset into the robot's geometry.
#[test]
fn a_wide_prior_leaves_the_frames_estimated() {
    let data = repo().join("tests/data/mocap");
    let text = std::fs::read_to_string(repo().join("configs/tiago-mocap.yaml"))
        .unwrap()
        .replace("../tests/data/mocap/", &format!("{}/", data.display()))
        .replace(
            "select_model: evidence",
            "prior: {length: 50 mm, angle: 50 mrad}",
        )
        .replace("validation:\n  loo: true", "");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("wide.yaml");
    std::fs::write(&path, text).unwrap();
    let run = run_file(&path);
    for p in &run.report.parameters {
        if p.id.starts_with("frame.") || p.id.starts_with("marker") {
            assert_ne!(p.status, Status::Unidentifiable, "{}", p.id);
        }
    }
    let d7 = run
        .report
        .parameters
        .iter()
        .find(|p| p.id == "arm_7_joint.d")
        .unwrap();
    assert!(
        (d7.estimate - d7.nominal).abs() < 1e-6,
        "arm_7_joint.d moved {}",
        d7.estimate - d7.nominal
    );
}
