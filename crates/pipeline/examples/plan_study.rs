//! What planning buys, over seeds: configs/ur5e-sim.yaml (UR5e complete
//! model, unknown tracker frame and marker, position data, 1 000 random
//! candidates), K planned poses. Per seed it prints the predicted
//! validation RMS (model error at the declared noise) of the D-optimal set,
//! of the D + I refined set and the median of 20 random sets, the random
//! poses that match, and, over 100 random sets, the Spearman correlation
//! of each observability index with the predicted RMS (−1: a larger index
//! always means a smaller error); then the time of each stage of planning
//! 30 poses from 10 000 candidates. The README's planning figures and
//! BENCHMARKS.md's stage times come from
//! `cargo run --release -p robocal-pipeline --example plan_study -- 20 20`.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::path::Path;
use std::time::Instant;

use robocal_pipeline::tools::planning::{prepare, PlanRequest, PlanSize};
use robocal_pipeline::{ConfigFile, Setup};
use robocal_solver::design::median;

/// Ranks (0-based, ties broken by order) of `v`.
fn ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut r = vec![0.0; v.len()];
    for (k, &i) in idx.iter().enumerate() {
        r[i] = k as f64;
    }
    r
}

fn spearman(a: &[f64], b: &[f64]) -> f64 {
    let (ra, rb) = (ranks(a), ranks(b));
    let n = a.len() as f64;
    let d2: f64 = ra.iter().zip(&rb).map(|(x, y)| (x - y).powi(2)).sum();
    1.0 - 6.0 * d2 / (n * (n * n - 1.0))
}

fn main() {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().unwrap())
        .collect();
    let (k, seeds) = (
        args.first().copied().unwrap_or(20),
        args.get(1).copied().unwrap_or(20),
    );
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let run = Setup::new(ConfigFile::read(&repo.join("configs/ur5e-sim.yaml")).unwrap()).unwrap();
    let (mut d_ratio, mut i_ratio, mut i_gain, mut matching) = (vec![], vec![], vec![], vec![]);
    let mut rho = vec![Vec::new(); 5];
    println!("seed  D-opt mm  D+I mm  random mm  D+I/random  matching");
    for seed in 0..seeds as u64 {
        let request = PlanRequest {
            size: PlanSize::Poses(k),
            candidates: None,
            seed,
        };
        let prepared = prepare(&run, &request).unwrap();
        let design = prepared.candidates.design(k, 1e-6).unwrap();
        let rms = |set: &[usize]| {
            design
                .evaluate(set)
                .predicted_rms_m
                .unwrap_or(f64::INFINITY)
        };
        let d = rms(&design.d_optimal().chosen);
        let di = rms(&design.select().chosen);
        let sets = design.random_sets(k, 100, seed + 77);
        let criteria: Vec<_> = sets.iter().map(|s| design.evaluate(s)).collect();
        let mut random: Vec<f64> = criteria[..20]
            .iter()
            .map(|c| c.predicted_rms_m.unwrap_or(f64::INFINITY))
            .collect();
        let random = median(&mut random).unwrap();
        // The fewest random poses whose median matches the plan.
        let mut m = k;
        loop {
            let mut v: Vec<f64> = design
                .random_sets(m, 20, seed + 99)
                .iter()
                .map(|s| rms(s))
                .collect();
            if median(&mut v).unwrap() <= di || m >= 4 * k {
                break;
            }
            m += 1;
        }
        let rms_all: Vec<f64> = criteria
            .iter()
            .map(|c| c.predicted_rms_m.unwrap_or(f64::INFINITY))
            .collect();
        for (j, r) in rho.iter_mut().enumerate() {
            let o: Vec<f64> = criteria.iter().map(|c| c.o[j]).collect();
            r.push(spearman(&o, &rms_all));
        }
        println!(
            "{seed:>4}  {:>8.4}  {:>6.4}  {:>9.4}  {:>10.3}  {m:>8}",
            d * 1e3,
            di * 1e3,
            random * 1e3,
            di / random
        );
        d_ratio.push(d / random);
        i_ratio.push(di / random);
        i_gain.push(1.0 - di / d);
        matching.push(m as f64 / k as f64);
    }
    print_summary(k, seeds, &d_ratio, &i_ratio, &i_gain, &matching, &rho);
    stage_times(&run);
}

/// Means and ranges over the seeds of the ratios and the correlations.
fn print_summary(
    k: usize,
    seeds: usize,
    d_ratio: &[f64],
    i_ratio: &[f64],
    i_gain: &[f64],
    matching: &[f64],
    rho: &[Vec<f64>],
) {
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let max = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let min = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    println!("K = {k}, {seeds} seeds:");
    println!(
        "  predicted RMS / random median: D-optimal {:.3} (max {:.3}), D + I {:.3} (max {:.3})",
        mean(d_ratio),
        max(d_ratio),
        mean(i_ratio),
        max(i_ratio)
    );
    println!(
        "  the I refinement lowers the predicted RMS by {:.1} % on average ({:.1} to {:.1} %)",
        100.0 * mean(i_gain),
        100.0 * min(i_gain),
        100.0 * max(i_gain)
    );
    println!(
        "  random poses matching the plan: {:.2} × K on average ({:.2} to {:.2})",
        mean(matching),
        min(matching),
        max(matching)
    );
    for (j, r) in rho.iter().enumerate() {
        println!("  O{}: Spearman ρ with the predicted RMS over 100 random sets: mean {:.2} (from {:.2} to {:.2})", j + 1, mean(r), min(r), max(r));
    }
}

/// The time of each stage of planning 30 poses from 10 000 candidates.
fn stage_times(run: &Setup) {
    let request = PlanRequest {
        size: PlanSize::Poses(30),
        candidates: Some(10_000),
        seed: 1,
    };
    let t = Instant::now();
    let prepared = prepare(run, &request).unwrap();
    let t_prepare = t.elapsed().as_secs_f64();
    let design = prepared.candidates.design(30, 1e-6).unwrap();
    let t = Instant::now();
    design.greedy();
    let t_greedy = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let d = design.d_optimal();
    let t_d = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let all = design.select();
    let t_all = t.elapsed().as_secs_f64();
    println!(
        "10 000 candidates, K = 30: candidates and Jacobians {t_prepare:.3} s, greedy {t_greedy:.3} s, greedy + DETMAX {t_d:.3} s ({} swaps, {} passes), + I refinement {t_all:.3} s ({} more swaps)",
        d.d_swaps, d.passes, all.i_swaps
    );
}
