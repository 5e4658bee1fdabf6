//! The paper's experiment end to end: simulate 4 × 10 PUMA poses, identify
//! the 12 parameters, compensate one target. `cargo bench -p robocal-solver`.

#![allow(missing_docs, clippy::unwrap_used)]

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Isometry3, Vector3};
use robocal_model::{reference, Param, RowParam};
use robocal_solver::compensate::{compensate, IkOptions, Placement, Target};
use robocal_solver::simulate::{simulate, SimulationSpec};
use robocal_solver::{
    identify, Estimate, Frames, IdentifyOptions, MeasurementKind, MeasurementSetup, Noise, Problem,
    Unknown,
};
use std::hint::black_box;

fn paper(c: &mut Criterion) {
    let nominal = reference::puma560();
    let setup = MeasurementSetup {
        kind: MeasurementKind::Position,
        noise: Noise {
            position_m: 1e-5,
            orientation_rad: 1e-4,
        },
    };
    let theta = [3.1480, -0.1414, -3.109, 0.7147, 1.7409, 1.8491];
    let a = [1.4684, 2.5186, 1.7107, -0.1888, 3.4735, 1.5489];
    let mut params = Vec::new();
    let mut deviations = Vec::new();
    for i in 0..6 {
        for (p, v) in [(RowParam::Theta, theta[i]), (RowParam::A, a[i])] {
            params.push(Param::Row(i, p));
            deviations.push((Param::Row(i, p), v * 1e-3));
        }
    }
    let spec = SimulationSpec {
        deviations,
        random: None,
        seed: 1,
        noise_seed: None,
        batches: 4,
        poses_per_batch: 10,
        validation_poses: 100,
        outliers: None,
        configurations: Vec::new(),
    };
    let frames = Frames::single_point(Vector3::zeros());
    let sim = simulate(&nominal, &frames, &setup, &spec);
    let problem = Problem {
        start: Estimate {
            model: nominal.clone(),
            frames: frames.clone(),
        },
        unknowns: params.iter().map(|&p| Unknown::Model(p)).collect(),
        setup: setup.clone(),
    };
    let opts = IdentifyOptions::default();
    c.bench_function("puma_paper/simulate", |b| {
        b.iter(|| simulate(&nominal, &frames, &setup, black_box(&spec)))
    });
    c.bench_function("puma_paper/identify", |b| {
        b.iter(|| identify(&problem, black_box(&sim.batches), &opts).unwrap())
    });
    let cal = identify(&problem, &sim.batches, &opts).unwrap();
    let target = Target::Position(Vector3::new(0.8, 0.3, -0.3));
    c.bench_function("puma_paper/compensate", |b| {
        b.iter(|| {
            let place = |model| Placement {
                model,
                base: Isometry3::identity(),
                marker: Isometry3::identity(),
            };
            compensate(
                &place(&nominal),
                &place(&cal.estimate.model),
                black_box(&target),
                &[0, 1, 2],
                &IkOptions::default(),
            )
            .unwrap()
        })
    });
}

criterion_group!(benches, paper);
criterion_main!(benches);
