//! A noise level per measured kind (issue 25): pose data whose orientation
//! noise is declared ten times too small, and dense truths where least
//! squares is the right model, on four arms of robots/ with their frames
//! unknown, checked against simulations whose truth is known.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

mod support;

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use robocal_model::{KinematicModel, Param};
use robocal_pipeline::config::params::param_set;
use robocal_run::judge::{sigma_floor, sigma_limit};
use robocal_solver::calibrate::{rms, Calibrator, ModelSelection};
use robocal_solver::identify::components::NoiseKind;
use robocal_solver::measurement::position_errors;
use robocal_solver::prior::Prior;
use robocal_solver::simulate::{simulate, RandomDeviations, SimulationSpec};
use robocal_solver::{
    Frames, IdentifyOptions, MeasurementKind, MeasurementSetup, Noise, Observation, Unknown,
};
use support::repo;

/// The arms of the study: (URDF under robots/, poses of a campaign).
const ARMS: [(&str, usize); 4] = [
    ("ur5e.urdf", 20),
    ("puma560.urdf", 20),
    ("panda.urdf", 25),
    ("iiwa14.urdf", 25),
];

fn pose_setup(position_m: f64, orientation_rad: f64) -> MeasurementSetup {
    MeasurementSetup {
        kind: MeasurementKind::Pose,
        noise: Noise {
            position_m,
            orientation_rad,
        },
    }
}

/// A tracker 2 m away, turned, and a marker frame 60 mm off the flange.
fn true_frames() -> Frames {
    Frames {
        measurement_from_base: Isometry3::from_parts(
            Translation3::new(1.6, -0.9, 0.4),
            UnitQuaternion::from_euler_angles(0.05, -0.1, 2.3),
        ),
        markers: vec![Isometry3::from_parts(
            Translation3::new(0.02, -0.03, 0.06),
            UnitQuaternion::from_euler_angles(0.3, 0.2, -0.4),
        )],
    }
}

struct Case {
    nominal: KinematicModel,
    params: Vec<Param>,
    batches: Vec<Vec<Observation>>,
    validation: Vec<Observation>,
}

/// A campaign of `poses` pose readings of the arm `urdf`, every joint
/// parameter off by Gaussian deviations of σ `size` (m, rad), measured with
/// the noise of `truth`; and 200 noise-free validation poses.
fn case(urdf: &str, poses: usize, size: f64, truth: &MeasurementSetup, seed: u64) -> Case {
    let chain = robocal_model::load_chain(&repo().join("robots").join(urdf), None, None).unwrap();
    let nominal = KinematicModel::from_chain(&chain);
    let params = param_set(&nominal, "joints").unwrap();
    let spec = SimulationSpec {
        deviations: Vec::new(),
        random: Some(RandomDeviations {
            params: params.clone(),
            length_m: size,
            angle_rad: size,
        }),
        seed,
        noise_seed: None,
        batches: 1,
        poses_per_batch: poses,
        validation_poses: 200,
        outliers: None,
        configurations: Vec::new(),
    };
    let sim = simulate(&nominal, &true_frames(), truth, &spec);
    Case {
        nominal,
        params,
        batches: sim.batches,
        validation: sim.validation,
    }
}

/// A calibrator of `case` at the `declared` noise, frames estimated.
fn calibrator(
    case: &Case,
    declared: &MeasurementSetup,
    selection: ModelSelection,
    prior: Option<Prior>,
) -> Calibrator {
    Calibrator {
        nominal: case.nominal.clone(),
        setup: declared.clone(),
        known_frames: None,
        frame_guess: None,
        markers: 1,
        candidates: vec![case.params.iter().map(|&p| Unknown::Model(p)).collect()],
        selection,
        options: IdentifyOptions {
            prior,
            ..IdentifyOptions::default()
        },
    }
}

/// The true-robot validation RMS (m) of a calibration of `case`.
fn held_out(c: &Calibrator, case: &Case) -> f64 {
    let fit = c.fit(&case.batches).unwrap();
    let e = &fit.calibration.estimate;
    rms(&position_errors(&e.model, &e.frames, &case.validation))
}

fn geometric_mean(v: &[f64]) -> f64 {
    (v.iter().map(|x| x.ln()).sum::<f64>() / v.len() as f64).exp()
}

/// The mis-declared case: true noise 0.2 mm / 0.5 mrad, declared
/// 0.2 mm / 0.05 mrad. Over 4 arms × 4 seeds, evidence selection with the
/// empirical prior, and the prior alone, stay within 1.05× of least
/// squares (geometric mean of the true-robot validation RMS); each fit
/// gives each kind's σ̂ within 20 % of its truth, and only the
/// orientation breaks the σ̂ rules.
#[test]
fn a_misdeclared_orientation_noise_is_found_and_does_not_spoil_the_fit() {
    let truth = pose_setup(0.2e-3, 0.5e-3);
    let declared = pose_setup(0.2e-3, 0.05e-3);
    let (mut evidence, mut prior_alone) = (Vec::new(), Vec::new());
    let mut ratios = [Vec::new(), Vec::new()];
    for (urdf, poses) in ARMS {
        for seed in 0..4 {
            let case = case(urdf, poses, 0.5e-3, &truth, 2500 + seed);
            let ls = calibrator(&case, &declared, ModelSelection::None, None);
            let ev = calibrator(
                &case,
                &declared,
                ModelSelection::Evidence,
                Some(Prior::empirical()),
            );
            let map = calibrator(
                &case,
                &declared,
                ModelSelection::None,
                Some(Prior::empirical()),
            );
            let fit = ls.fit(&case.batches).unwrap();
            let cal = &fit.calibration;
            let e = &cal.estimate;
            let ls_rms = rms(&position_errors(&e.model, &e.frames, &case.validation));
            let (ev_rms, map_rms) = (held_out(&ev, &case), held_out(&map, &case));
            evidence.push(ev_rms / ls_rms);
            prior_alone.push(map_rms / ls_rms);
            let level = |k: NoiseKind| cal.noise_of(k).unwrap();
            let (p, o) = (level(NoiseKind::Position), level(NoiseKind::Orientation));
            let (sp, so) = (p.sigma_hat.unwrap(), o.sigma_hat.unwrap());
            eprintln!(
                "{urdf} seed {seed}: validation RMS least squares {:.4} mm, evidence {:.4} mm, prior {:.4} mm; σ̂ position ×{sp:.3} ({:.1} dof), orientation ×{so:.3} ({:.1} dof)",
                ls_rms * 1e3,
                ev_rms * 1e3,
                map_rms * 1e3,
                p.dof,
                o.dof
            );
            // σ̂ with ν degrees of freedom scatters by 1/√(2ν) (about 10 %
            // here): each fit within 4 of those, their mean within 20 %.
            for (s, truth, dof, kind) in [
                (sp, 1.0, p.dof, "position"),
                (so, 10.0, o.dof, "orientation"),
            ] {
                let bound = 4.0 / (2.0 * dof).sqrt();
                assert!(
                    (s / truth - 1.0).abs() <= bound,
                    "{urdf} {seed}: {kind} σ̂ ×{s}"
                );
            }
            ratios[0].push(sp);
            ratios[1].push(so / 10.0);
            let dof = |d: f64| d.floor() as usize;
            assert!(sp <= sigma_limit(dof(p.dof)) && sp >= sigma_floor(dof(p.dof)));
            assert!(so > sigma_limit(dof(o.dof)), "the orientation is named");
        }
    }
    for (r, kind) in ratios.iter().zip(["position", "orientation"]) {
        let g = geometric_mean(r);
        eprintln!("{kind}: σ̂ / true σ, geometric mean {g:.3}");
        assert!((g - 1.0).abs() <= 0.2, "{kind}: σ̂ {g:.3} × the truth");
    }
    let (ev, map) = (geometric_mean(&evidence), geometric_mean(&prior_alone));
    eprintln!("geometric mean against least squares: evidence {ev:.4}, prior {map:.4}");
    assert!(ev <= 1.05, "evidence {ev:.4}× least squares");
    assert!(map <= 1.05, "prior {map:.4}× least squares");
}

/// Dense truth, informative data (0.5 mm / 0.5 mrad deviations on every
/// joint parameter, 80 poses, 0.02 mm / 0.02 mrad noise, declared right):
/// evidence selection within 1.01× of least squares (geometric mean over
/// 4 arms × 2 seeds).
#[test]
fn evidence_matches_least_squares_on_a_dense_truth() {
    let setup = pose_setup(0.02e-3, 0.02e-3);
    let mut ratios = Vec::new();
    for (urdf, _) in ARMS {
        for seed in 0..2 {
            let case = case(urdf, 80, 0.5e-3, &setup, 2600 + seed);
            let ls = held_out(
                &calibrator(&case, &setup, ModelSelection::None, None),
                &case,
            );
            let ev = calibrator(&case, &setup, ModelSelection::Evidence, None);
            let fit = ev.fit(&case.batches).unwrap();
            let e = &fit.calibration.estimate;
            let ev_rms = rms(&position_errors(&e.model, &e.frames, &case.validation));
            let chosen = fit
                .evidence
                .iter()
                .find(|s| s.chosen)
                .map(|s| s.candidate.as_str());
            eprintln!(
                "{urdf} seed {seed}: least squares {:.5} mm, evidence {:.5} mm ({chosen:?})",
                ls * 1e3,
                ev_rms * 1e3
            );
            ratios.push(ev_rms / ls);
        }
    }
    let g = geometric_mean(&ratios);
    eprintln!("geometric mean: evidence {g:.4}× least squares");
    assert!(g <= 1.01, "evidence {g:.4}× least squares");
}
