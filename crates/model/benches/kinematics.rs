//! Kinematics speed: pose and Jacobians of the PUMA 560 and of a 7-DOF arm.
//! Run with `cargo bench -p robocal-model`.

#![allow(missing_docs, clippy::unwrap_used)]

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{DMatrix, Vector3};
use robocal_model::{
    joint_jacobian, parameter_jacobian, reference, tip_pose, KinematicModel, Workspace,
};
use std::hint::black_box;

fn bench_model(c: &mut Criterion, name: &str, model: &KinematicModel) {
    let mut ws = Workspace::new(model);
    let q: Vec<f64> = (0..model.dof()).map(|i| 0.1 * i as f64 - 0.3).collect();
    let point = Vector3::new(0.05, 0.0, 0.1);
    let mut jq = DMatrix::zeros(6, model.dof());
    let mut jp = DMatrix::zeros(6, model.n_params());
    c.bench_function(&format!("{name}/tip_pose"), |b| {
        b.iter(|| tip_pose(model, black_box(&q), &mut ws))
    });
    c.bench_function(&format!("{name}/joint_jacobian"), |b| {
        b.iter(|| joint_jacobian(model, black_box(&q), &point, &mut ws, &mut jq))
    });
    c.bench_function(&format!("{name}/parameter_jacobian"), |b| {
        b.iter(|| parameter_jacobian(model, black_box(&q), &point, &mut ws, &mut jp))
    });
}

fn kinematics(c: &mut Criterion) {
    bench_model(c, "puma560", &reference::puma560());
    let iiwa = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/data/vendor/kuka_iiwa14.urdf");
    let chain = robocal_model::load_chain(&iiwa, None, None).unwrap();
    bench_model(c, "iiwa14", &KinematicModel::from_chain(&chain));
}

criterion_group!(benches, kinematics);
criterion_main!(benches);
