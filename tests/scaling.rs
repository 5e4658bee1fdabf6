//! A measurement file of many rows, with the predicted validation RMS
//! (issue 11): the prediction sums trace(J_k·C·J_kᵀ) block of rows by block
//! of rows and never forms the m × m matrix J·C·Jᵀ, which for 20 000 rows of
//! positions would be 60 000² × 8 B = 28.8 GB. Checked against that m × m
//! formula on a small file, and on the large one against the same traces
//! taken reading by reading (each reading's 3 × p Jacobian on its own: the
//! diagonal blocks of J·C·Jᵀ, by another code path).

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

mod support;

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::Vector3;
use robocal_pipeline::Run;
use robocal_solver::measurement::{Frames, MeasurementKind, MeasurementSetup, Noise};
use robocal_solver::problem::linearize;
use robocal_solver::simulate::{simulate, RandomDeviations, SimulationSpec};
use support::repo;

/// A simulated UR5e campaign of `poses` poses written as a measurement file
/// (one marker, through a tracker frame), and its configuration (complete
/// model, frames estimated, 5 % held out): the configuration's path.
fn campaign(dir: &Path, poses: usize) -> std::path::PathBuf {
    let urdf = repo().join("robots/ur5e.urdf");
    let chain = robocal_model::load_chain(&urdf, None, None).unwrap();
    let nominal = robocal_model::KinematicModel::from_chain(&chain);
    let setup = MeasurementSetup {
        kind: MeasurementKind::Position,
        noise: Noise {
            position_m: 2e-5,
            orientation_rad: 1.0,
        },
    };
    let frames = Frames {
        measurement_from_base: nalgebra::Isometry3::new(
            Vector3::new(2.1, -0.5, 0.3),
            Vector3::new(0.0, 0.0, 2.6),
        ),
        markers: vec![nalgebra::Isometry3::translation(0.03, -0.02, 0.08)],
    };
    let spec = SimulationSpec {
        deviations: Vec::new(),
        random: Some(RandomDeviations {
            length_m: 5e-4,
            angle_rad: 5e-4,
            params: nominal.parameters(),
        }),
        seed: 11,
        noise_seed: None,
        batches: 1,
        poses_per_batch: poses,
        validation_poses: 0,
        outliers: None,
        configurations: Vec::new(),
    };
    let sim = simulate(&nominal, &frames, &setup, &spec);
    let mut text = nominal.joint_names().join(",") + ",x1,y1,z1\n";
    for o in &sim.batches[0] {
        for v in &o.q {
            let _ = write!(text, "{v:e},");
        }
        let p = o.readings[0].position;
        let _ = writeln!(text, "{:e},{:e},{:e}", p.x, p.y, p.z);
    }
    std::fs::write(dir.join("m.csv"), text).unwrap();
    let config = dir.join("c.yaml");
    std::fs::write(
        &config,
        format!(
            "robot: {{urdf: {}}}\nparameters: {{identify: [all]}}\n\
             measurements:\n  type: position\n  noise: {{position: 0.02 mm}}\n  frames: estimate\n\
             \x20 source: {{file: {{path: m.csv}}}}\nvalidation: {{holdout: 0.05}}\n",
            urdf.display()
        ),
    )
    .unwrap();
    config
}

/// The report's predicted validation RMS, and the same from `traces` (m²,
/// one a reading of every pose): √(3σ̂²σ_p² + mean trace) for a holdout.
fn predicted(run: &Run, traces: &[f64]) -> (f64, f64) {
    let reported = run.report.uncertainty.predicted_validation_rms_m.unwrap();
    let sigma = run.outcome.fit.calibration.sigma_hat.unwrap() * 2e-5;
    let mean = traces.iter().sum::<f64>() / traces.len() as f64;
    (reported, (3.0 * sigma * sigma + mean).sqrt())
}

fn unit() -> MeasurementSetup {
    MeasurementSetup {
        kind: MeasurementKind::Position,
        noise: Noise {
            position_m: 1.0,
            orientation_rad: 1.0,
        },
    }
}

#[test]
fn the_predicted_validation_rms_equals_the_m_by_m_formula_on_a_small_file() {
    let dir = tempfile::tempdir().unwrap();
    let run = support::run_file(&campaign(dir.path(), 60));
    let cal = &run.outcome.fit.calibration;
    let cov = cal.covariance.as_ref().unwrap();
    let data = run.outcome.measured.all();
    let j = linearize(&cal.estimate, &unit(), &data, &cov.unknowns, None).jacobian;
    let full = &j * &cov.matrix * j.transpose();
    let traces: Vec<f64> = (0..data.len())
        .map(|k| (3 * k..3 * k + 3).map(|r| full[(r, r)]).sum())
        .collect();
    let (reported, formula) = predicted(&run, &traces);
    assert!(
        (reported - formula).abs() <= 1e-9 * formula,
        "{reported} vs {formula}"
    );
}

#[test]
fn twenty_thousand_rows_get_their_predicted_validation_rms() {
    let dir = tempfile::tempdir().unwrap();
    let run = support::run_file(&campaign(dir.path(), 20_000));
    assert_eq!(run.report.fit.poses, 20_000);
    let cal = &run.outcome.fit.calibration;
    let cov = cal.covariance.as_ref().unwrap();
    let traces: Vec<f64> = run
        .outcome
        .measured
        .all()
        .iter()
        .map(|o| {
            let j = linearize(
                &cal.estimate,
                &unit(),
                std::slice::from_ref(o),
                &cov.unknowns,
                None,
            )
            .jacobian;
            (&j * &cov.matrix * j.transpose()).trace()
        })
        .collect();
    let (reported, formula) = predicted(&run, &traces);
    assert!(
        (reported - formula).abs() <= 1e-9 * formula,
        "{reported} vs {formula}"
    );
    // A prediction of the right size: the 0.02 mm noise and then some.
    assert!(
        reported > 3f64.sqrt() * 1.5e-5 && reported < 1e-4,
        "{reported}"
    );
}
