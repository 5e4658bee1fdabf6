//! `robocal plan` at 200 and 10 000 candidates: configs/ur5e-sim.yaml (UR5e
//! complete model, 45 unknowns, tracker frame and marker estimated,
//! position data), K = 30 poses. Each iteration is the whole of
//! `planning::plan`: drawing the candidates and 1 000 validation
//! configurations, their Jacobians, the rank analysis, greedy start,
//! DETMAX exchange, I refinement, 20 random sets for comparison and the
//! search for the matching number of random poses. Run with
//! `cargo bench -p robocal-pipeline --bench plan`; BENCHMARKS.md has the
//! numbers.

#![allow(missing_docs, clippy::unwrap_used)]

use std::path::Path;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use robocal_pipeline::tools::planning::{plan, PlanRequest, PlanSize};
use robocal_pipeline::{ConfigFile, Setup};

fn planning(c: &mut Criterion) {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let run = Setup::new(ConfigFile::read(&repo.join("configs/ur5e-sim.yaml")).unwrap()).unwrap();
    let mut group = c.benchmark_group("plan_ur5e_complete_k30");
    group.sample_size(10);
    for candidates in [200, 10_000] {
        let request = PlanRequest {
            size: PlanSize::Poses(30),
            candidates: Some(candidates),
            seed: 1,
        };
        group.bench_with_input(BenchmarkId::from_parameter(candidates), &request, |b, r| {
            b.iter(|| plan(&run, r).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, planning);
criterion_main!(benches);
