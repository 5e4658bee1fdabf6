//! Times robocal's kinematics kernels on given configurations, for
//! `benches/compare/` (side by side with Pinocchio) and for instruction
//! counts under callgrind.
//!
//! ```text
//! cargo run --release -p robocal-model --example kernels -- URDF CONFIGS.csv OP SWEEPS [TIP]
//! ```
//!
//! OP is `pose` (tip pose), `jacobian` (pose + 6 × n joint Jacobian) or
//! `parameters` (pose + 6 × (12 + 4n) parameter Jacobian). CONFIGS.csv has
//! a header naming the chain's joints and one configuration a row (rad, m). Each sweep evaluates every configuration once; the output is one
//! line `OP calls=N median_ns=… min_ns=…`: the median and least thread-CPU
//! time per call over the sweeps. `SWEEPS` = `untimed:K` runs K sweeps
//! without timing them, for instruction counts: the difference between
//! the counts of K = 2 and K = 1, divided by the configurations, is the
//! kernel's, without start-up and file reading.

#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;
use std::path::Path;

use nalgebra::{DMatrix, Vector3};
use robocal_model::{
    joint_jacobian, load_chain, parameter_jacobian, tip_pose, KinematicModel, Workspace,
};

/// Thread CPU time, ns.
fn thread_ns() -> u64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes one timespec through a valid pointer.
    #[allow(unsafe_code)]
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    assert_eq!(rc, 0, "clock_gettime");
    t.tv_sec as u64 * 1_000_000_000 + t.tv_nsec as u64
}

/// The configurations of the file, in the chain's joint order (the header
/// names the joints, in any order).
fn read_configs(path: &Path, model: &KinematicModel) -> Vec<f64> {
    let text = std::fs::read_to_string(path).expect("read the configurations");
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .expect("a header")
        .split(',')
        .map(str::trim)
        .collect();
    let order: Vec<usize> = model
        .joint_names()
        .iter()
        .map(|j| {
            header
                .iter()
                .position(|h| h == j)
                .expect("a column for every joint")
        })
        .collect();
    let mut q = Vec::new();
    for line in lines.filter(|l| !l.trim().is_empty()) {
        let row: Vec<f64> = line
            .split(',')
            .map(|v| v.trim().parse().expect("a number"))
            .collect();
        assert_eq!(row.len(), header.len(), "a row of {} values", row.len());
        q.extend(order.iter().map(|&k| row[k]));
    }
    q
}

fn sweep(
    model: &KinematicModel,
    op: &str,
    q: &[f64],
    ws: &mut Workspace,
    jq: &mut DMatrix<f64>,
    jp: &mut DMatrix<f64>,
) -> f64 {
    let n = model.dof();
    let point = Vector3::zeros();
    let mut acc = 0.0;
    for qi in q.chunks_exact(n) {
        let qi = black_box(qi);
        let pose = match op {
            "pose" => tip_pose(model, qi, ws),
            "jacobian" => joint_jacobian(model, qi, &point, ws, jq),
            "parameters" => parameter_jacobian(model, qi, &point, ws, jp),
            _ => panic!("OP is pose, jacobian or parameters"),
        };
        // What Pinocchio's side adds up too: a check that both compute the same.
        acc += pose.translation.vector.x + if op == "jacobian" { jq[(0, 0)] } else { 0.0 };
        black_box(&jq);
        black_box(&jp);
    }
    acc
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    assert!(
        args.len() >= 5,
        "usage: kernels URDF CONFIGS.csv OP SWEEPS [TIP]"
    );
    let chain = load_chain(Path::new(&args[1]), None, args.get(5).map(String::as_str))
        .expect("load the URDF");
    let model = KinematicModel::from_chain(&chain);
    let q = read_configs(Path::new(&args[2]), &model);
    let op = args[3].as_str();
    let (untimed, sweeps) = match args[4].strip_prefix("untimed:") {
        Some(k) => (true, k.parse::<usize>().expect("untimed:K")),
        None => (false, args[4].parse::<usize>().expect("SWEEPS")),
    };
    let mut ws = Workspace::new(&model);
    let mut jq = DMatrix::zeros(6, model.dof());
    let mut jp = DMatrix::zeros(6, model.n_params());
    let calls = q.len() / model.dof();
    let mut acc = 0.0;
    if untimed {
        for _ in 0..sweeps {
            acc = black_box(sweep(&model, op, &q, &mut ws, &mut jq, &mut jp));
        }
        println!("{op} calls={calls} acc={acc:.6e} tip={}", chain.tip_link);
        return;
    }
    let mut per_call: Vec<f64> = (0..sweeps)
        .map(|_| {
            let t0 = thread_ns();
            acc = black_box(sweep(&model, op, &q, &mut ws, &mut jq, &mut jp));
            (thread_ns() - t0) as f64 / calls as f64
        })
        .collect();
    per_call.sort_by(f64::total_cmp);
    println!(
        "{op} calls={calls} median_ns={:.1} min_ns={:.1} acc={acc:.6e} tip={}",
        per_call[per_call.len() / 2],
        per_call[0],
        chain.tip_link
    );
}
