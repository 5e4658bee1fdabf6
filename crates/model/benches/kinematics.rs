//! Kinematics speed: pose, pose + 6 × n joint Jacobian and pose + 6 ×
//! (12 + 4n) parameter Jacobian of a 6R arm (the UR5, tip tool0) and a 7R
//! arm (the KUKA iiwa 14), over 1 000 configurations cycled so that every
//! joint angle varies. Run with `cargo bench -p robocal-model`;
//! BENCHMARKS.md has the numbers and the side-by-side with Pinocchio.

#![allow(missing_docs, clippy::unwrap_used)]

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{DMatrix, Vector3};
use robocal_model::{
    joint_jacobian, load_chain, parameter_jacobian, tip_pose, KinematicModel, Workspace,
};
use std::hint::black_box;
use std::path::Path;

/// 1 000 configurations in ±2.8 rad, the same for every run.
fn configurations(dof: usize) -> Vec<Vec<f64>> {
    (0..1000)
        .map(|k| {
            (0..dof)
                .map(|i| 2.8 * (0.618_034 * (k * dof + i) as f64).sin())
                .collect()
        })
        .collect()
}

fn bench_model(c: &mut Criterion, name: &str, model: &KinematicModel) {
    let mut ws = Workspace::new(model);
    let qs = configurations(model.dof());
    let point = Vector3::zeros();
    let mut jq = DMatrix::zeros(6, model.dof());
    let mut jp = DMatrix::zeros(6, model.n_params());
    let mut k = 0;
    let mut next = || {
        k = (k + 1) % qs.len();
        &qs[k]
    };
    c.bench_function(&format!("{name}/pose"), |b| {
        b.iter(|| tip_pose(model, black_box(next()), &mut ws))
    });
    c.bench_function(&format!("{name}/pose+joint_jacobian"), |b| {
        b.iter(|| joint_jacobian(model, black_box(next()), &point, &mut ws, &mut jq))
    });
    c.bench_function(&format!("{name}/pose+parameter_jacobian"), |b| {
        b.iter(|| parameter_jacobian(model, black_box(next()), &point, &mut ws, &mut jp))
    });
}

fn vendor(file: &str, tip: Option<&str>) -> KinematicModel {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/data/vendor")
        .join(file);
    KinematicModel::from_chain(&load_chain(&path, None, tip).unwrap())
}

fn kinematics(c: &mut Criterion) {
    bench_model(c, "ur5", &vendor("ur5_robot.urdf", Some("tool0")));
    bench_model(c, "iiwa14", &vendor("kuka_iiwa14.urdf", None));
}

criterion_group!(benches, kinematics);
criterion_main!(benches);
