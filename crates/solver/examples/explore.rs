#![allow(missing_docs, clippy::unwrap_used)]
use nalgebra::{Isometry3, Vector3};
use robocal_model::{reference, Param, RowParam};
use robocal_solver::simulate::{simulate, SimulationSpec};
use robocal_solver::*;

fn main() {
    let nominal = reference::puma560();
    let tool: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().unwrap())
        .collect();
    let point = if tool.len() == 3 {
        Vector3::new(tool[0], tool[1], tool[2])
    } else {
        Vector3::zeros()
    };
    let setup = MeasurementSetup {
        kind: MeasurementKind::Position,
        marker: Isometry3::translation(point.x, point.y, point.z),
        noise: Noise {
            position_m: 1e-5,
            orientation_rad: 1e-4,
        },
    };
    let th = [3.1480, -0.1414, -3.109, 0.7147, 1.7409, 1.8491];
    let a = [1.4684, 2.5186, 1.7107, -0.1888, 3.4735, 1.5489];
    let mut params = vec![];
    let mut dev = vec![];
    for i in 0..6 {
        params.push(Param::Row(i, RowParam::Theta));
        params.push(Param::Row(i, RowParam::A));
        dev.push((Param::Row(i, RowParam::Theta), th[i] * 1e-3));
        dev.push((Param::Row(i, RowParam::A), a[i] * 1e-3));
    }
    let spec = SimulationSpec {
        deviations: dev,
        random: None,
        seed: 1,
        noise_seed: None,
        batches: 4,
        poses_per_batch: 10,
        validation_poses: 100,
    };
    let sim = simulate(&nominal, &setup, &spec);
    let cal = identify(
        &nominal,
        &params,
        &setup,
        &sim.batches,
        &IdentifyOptions::default(),
    )
    .unwrap();
    for it in &cal.iterations {
        println!(
            "batch {:?} poses {} step {:.3e} rms {:.4} mm max {:.4} mm",
            it.batch,
            it.poses,
            it.step_norm,
            it.rms_m * 1e3,
            it.max_m * 1e3
        );
    }
    println!(
        "termination {:?} sigma_hat {:.3} rank {} cond {:.1}",
        cal.termination,
        cal.sigma_hat,
        cal.identifiability.rank,
        cal.identifiability.condition_number
    );
    for (j, &p) in params.iter().enumerate() {
        let truth = sim.truth.get(p);
        println!(
            "{:14} est-nom {:>9.4} truth-nom {:>9.4} std {:>9.4} z {:>7.2} {}",
            nominal.param_id(p),
            (cal.estimate[j] - cal.nominal[j]) * 1e3,
            (truth - cal.nominal[j]) * 1e3,
            cal.std[j].unwrap_or(f64::NAN) * 1e3,
            (cal.estimate[j] - truth) / cal.std[j].unwrap_or(f64::NAN),
            cal.status[j].as_str()
        );
    }
    for u in &cal.identifiability.unidentified {
        println!(
            "  {}",
            identify::describe_unidentified(&nominal, &params, u)
        );
    }
    let before = measurement::position_errors(&nominal, &setup, &sim.validation);
    let after = measurement::position_errors(&cal.model, &setup, &sim.validation);
    println!(
        "validation rms before {:.4} mm after {:.5} mm",
        measurement::rms_max(&before).0 * 1e3,
        measurement::rms_max(&after).0 * 1e3
    );
    let target = compensate::Target::Position(Vector3::new(0.8, 0.3, -0.3));
    let c = compensate::compensate(
        &nominal,
        &cal.model,
        &setup.marker,
        &target,
        &[0, 1, 2],
        &Default::default(),
    )
    .unwrap();
    let eb = compensate::target_error(&sim.truth, &setup.marker, &target, &c.q_nominal);
    let ea = compensate::target_error(&sim.truth, &setup.marker, &target, &c.q_corrected);
    println!(
        "compensation: corr {:?} before {:.4} mm after {:.5} mm (residual {:.2e})",
        c.correction()
            .iter()
            .map(|v| (v * 1e4).round() / 1e4)
            .collect::<Vec<_>>(),
        eb.0 * 1e3,
        ea.0 * 1e3,
        c.residual_m
    );
}
