//! `robocal compensate` on one core: 10 000 rows of a program, from the
//! CSV text to the corrected rows with their uncertainties (reading,
//! nominal IK, correction on the identified model, flags, √trace(J·C·Jᵀ)).
//! - PUMA (configs/puma-tool.yaml), 10 000 Cartesian targets without
//!   joints: each nominal IK starts from the previous row's solution;
//! - the same targets with their nominal joints;
//! - UR5e (configs/ur5e-sim.yaml, frames estimated), a 10 000-row joint
//!   trajectory.
//!
//! Run with `cargo bench -p robocal-pipeline --bench compensate`;
//! BENCHMARKS.md has the numbers.

#![allow(missing_docs, clippy::unwrap_used)]

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use robocal_model::{tip_pose, Workspace};
use robocal_pipeline::tools::program::{compensate, Input, Settings};
use robocal_pipeline::Saved;
use robocal_pipeline::{calibrate, Silent};

const ROWS: usize = 10_000;

fn saved(config: &str) -> Saved {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let run = calibrate(&repo.join(config), &Silent).unwrap();
    Saved::from_file(
        run.calibration,
        Path::new("calibration.json"),
        String::new(),
    )
    .unwrap()
}

/// A smooth joint path over the middle 70 % of each joint's range, `ROWS` rows.
fn path(model: &robocal_model::KinematicModel) -> Vec<Vec<f64>> {
    (0..ROWS)
        .map(|k| {
            let t = k as f64 / ROWS as f64;
            model
                .rows
                .iter()
                .enumerate()
                .map(|(i, r)| {
                    let (lo, hi) = (r.lower.unwrap_or(-3.0), r.upper.unwrap_or(3.0));
                    let wave =
                        (std::f64::consts::TAU * t * (1.0 + 0.3 * i as f64) + i as f64).sin();
                    0.5 * (lo + hi) + 0.35 * (hi - lo) * wave
                })
                .collect()
        })
        .collect()
}

fn programs(c: &mut Criterion) {
    let one_core = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let puma = saved("configs/puma-tool.yaml");
    let model = &puma.nominal.model;
    let marker = puma.nominal.frames.markers[0];
    let mut ws = Workspace::new(model);
    let (mut bare, mut with_joints) = (
        String::from("x,y,z\n"),
        format!("x,y,z,{}\n", model.joint_names().join(",")),
    );
    for q in path(model) {
        let p = (tip_pose(model, &q, &mut ws) * marker).translation.vector;
        bare += &format!("{},{},{}\n", p.x, p.y, p.z);
        let joints: Vec<String> = q.iter().map(|v| v.to_string()).collect();
        with_joints += &format!("{},{},{},{}\n", p.x, p.y, p.z, joints.join(","));
    }
    let ur5e = saved("configs/ur5e-sim.yaml");
    let mut trajectory = format!("{}\n", ur5e.nominal.model.joint_names().join(","));
    for q in path(&ur5e.nominal.model) {
        let cells: Vec<String> = q.iter().map(|v| v.to_string()).collect();
        trajectory += &format!("{}\n", cells.join(","));
    }
    let mut group = c.benchmark_group("compensate_10000_rows_one_core");
    group.sample_size(10);
    let cases = [
        ("puma_targets", &puma, &bare, Input::Targets),
        (
            "puma_targets_with_joints",
            &puma,
            &with_joints,
            Input::Targets,
        ),
        ("ur5e_trajectory", &ur5e, &trajectory, Input::Trajectory),
    ];
    for (name, saved, text, input) in cases {
        let s = Settings::new(input);
        let check = compensate(saved, text, Path::new("bench.csv"), &s).unwrap();
        assert_eq!(check.rows.len(), ROWS);
        let flagged = check.rows.iter().filter(|r| r.flag.is_some()).count();
        println!("{name}: {flagged} of {ROWS} rows flagged");
        group.bench_function(name, |b| {
            b.iter(|| {
                one_core.install(|| compensate(saved, text, Path::new("bench.csv"), &s).unwrap())
            })
        });
    }
    group.finish();
}

criterion_group!(benches, programs);
criterion_main!(benches);
