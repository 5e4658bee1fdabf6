//! Identification at 1 000, 10 000 and 100 000 poses: the campaign of
//! configs/bench-100k.yaml (UR5e, complete model of 45 unknowns, rank 27,
//! tracker frame and marker estimated, position data) with its poses
//! changed, simulated once; each iteration is `Calibrator::fit` (the start frames'
//! registration, the Gauss–Newton iterations, the rank analysis and the
//! covariance), what timing.json calls `identify_s`. Run with
//! `cargo bench -p robocal-pipeline`; BENCHMARKS.md has the numbers.

#![allow(missing_docs, clippy::unwrap_used)]

use std::path::Path;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use robocal_pipeline::{run::measure::measure, ConfigFile, Setup};

fn setup(poses: usize, dir: &Path) -> Setup {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let text = std::fs::read_to_string(repo.join("configs/bench-100k.yaml")).unwrap();
    let urdf = repo.join("robots/ur5e.urdf");
    let text = text
        .replace("poses: 100000", &format!("poses: {poses}"))
        .replace("../robots/ur5e.urdf", urdf.to_str().unwrap());
    let path = dir.join(format!("bench-{poses}.yaml"));
    std::fs::write(&path, text).unwrap();
    Setup::new(ConfigFile::read(&path).unwrap()).unwrap()
}

fn identify(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let mut group = c.benchmark_group("identify_ur5e_complete");
    group.sample_size(10);
    for poses in [1_000, 10_000, 100_000] {
        let setup = setup(poses, dir.path());
        let measured = measure(&setup);
        group.bench_with_input(BenchmarkId::from_parameter(poses), &measured, |b, m| {
            b.iter(|| setup.calibrator.fit(&m.batches).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, identify);
criterion_main!(benches);
