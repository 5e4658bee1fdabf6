//! Numerical edge cases, end to end: measurement data taken at wrist
//! singularities, and joint axes a thousandth of a degree from parallel.
//! (A 30-joint chain and length-unit mix-ups are tested in
//! crates/model/tests and tests/error_matrix.rs.)

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

mod support;
use std::path::{Path, PathBuf};
use std::process::Output;
#[path = "support/binary.rs"]
mod binary;
use binary::{robocal, stderr};
use support::repo;

use nalgebra::Point3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robocal_model::{load_chain, tip_pose, KinematicModel, Workspace};
use robocal_solver::simulate::gaussian;

/// The paper's θ and a deviations of joints 1-3 and θ of joints 4-6 (rad, m).
const DEVIATIONS: [(&str, f64); 9] = [
    ("joint_1.theta", 3.1480e-3),
    ("joint_1.a", 1.4684e-3),
    ("joint_2.theta", -0.1414e-3),
    ("joint_2.a", 2.5186e-3),
    ("joint_3.theta", -3.109e-3),
    ("joint_3.a", 1.7107e-3),
    ("joint_4.theta", 0.7147e-3),
    ("joint_5.theta", 1.7409e-3),
    ("joint_6.theta", 1.8491e-3),
];

const NOISE_M: f64 = 1e-5;
const POINT: [f64; 3] = [0.05, 0.0, 0.1];

/// A measurement file of the deviated PUMA's tool point at (50, 0, 100) mm;
/// `singular(k)` says whether pose k is at the real robot's wrist
/// singularity: joint 5 at minus its zero-offset deviation, so that axes 4
/// and 6 of the deviated robot are exactly aligned.
fn campaign(n: usize, singular: impl Fn(usize) -> bool) -> (String, KinematicModel) {
    let chain = load_chain(&repo().join("robots/puma560.urdf"), None, None).unwrap();
    let mut truth = KinematicModel::from_chain(&chain);
    for (id, dev) in DEVIATIONS {
        let p = truth.param_by_id(id).unwrap();
        truth.set(p, truth.get(p) + dev);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut ws = Workspace::new(&truth);
    let mut csv = String::from("joint_1,joint_2,joint_3,joint_4,joint_5,joint_6,x,y,z\n");
    for k in 0..n {
        let mut q: Vec<f64> = chain
            .joints
            .iter()
            .map(|j| {
                let (lo, hi) = (j.lower.unwrap(), j.upper.unwrap());
                lo + (hi - lo) * rng.random::<f64>()
            })
            .collect();
        if singular(k) {
            q[4] = -DEVIATIONS[7].1;
        }
        let p = tip_pose(&truth, &q, &mut ws) * Point3::from(POINT);
        let cells: Vec<String> = q
            .iter()
            .copied()
            .chain(p.coords.iter().map(|c| c + NOISE_M * gaussian(&mut rng)))
            .map(|v| format!("{v}"))
            .collect();
        csv += &(cells.join(",") + "\n");
    }
    (csv, truth)
}

fn file_config(dir: &Path, csv: &str) -> PathBuf {
    std::fs::write(dir.join("data.csv"), csv).unwrap();
    let text = format!(
        "robot: {{urdf: {}}}
parameters: {{identify: [joints.theta, joints.a]}}
measurements:
  type: position
  point: 50 0 100 mm
  frames: known
  noise: {{position: 0.01 mm}}
  source: {{file: {{path: data.csv}}}}
",
        repo().join("robots/puma560.urdf").display()
    );
    let path = dir.join("c.yaml");
    std::fs::write(&path, text).unwrap();
    path
}

fn run(dir: &Path, config: &Path) -> (Output, serde_json::Value) {
    let out = dir.join("out");
    let o = robocal(&[
        "run",
        config.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let report = std::fs::read(out.join("report.json"))
        .map(|b| serde_json::from_slice(&b).unwrap())
        .unwrap_or_default();
    (o, report)
}

fn param<'a>(report: &'a serde_json::Value, id: &str) -> &'a serde_json::Value {
    report["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["id"] == id)
        .unwrap()
}

#[test]
fn half_the_poses_at_the_wrist_singularity_still_calibrate() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, truth) = campaign(40, |k| k % 2 == 0);
    let (o, report) = run(dir.path(), &file_config(dir.path(), &csv));
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(report["termination"], "converged");
    assert_eq!(report["quality"]["poor"], false);
    assert_eq!(report["identifiability"]["rank"], 12);
    // Every estimate within 4σ of the truth it was simulated from.
    for p in report["parameters"].as_array().unwrap() {
        let id = p["id"].as_str().unwrap();
        let t = truth.get(truth.param_by_id(id).unwrap());
        let (e, s) = (p["estimate"].as_f64().unwrap(), p["std"].as_f64().unwrap());
        assert!((e - t).abs() < 4.0 * s, "{id}: {e} vs truth {t} (σ {s})");
    }
}

#[test]
fn all_poses_at_the_wrist_singularity_leave_sums_of_aligned_parameters() {
    // With axes 4 and 6 aligned in every pose, only θ4 + θ6 acts on the
    // tool point, and a4 and a5 point the same way: only a4 + a5 acts. In
    // each pair one parameter must be reported unidentifiable, trading with
    // the other by a factor of ±1, and the other must carry the combination.
    let dir = tempfile::tempdir().unwrap();
    let (csv, truth) = campaign(40, |_| true);
    let (o, report) = run(dir.path(), &file_config(dir.path(), &csv));
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(report["termination"], "converged");
    assert_eq!(report["identifiability"]["rank"], 10);
    let details: Vec<&serde_json::Value> = report["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| p["status"] == "unidentifiable")
        .collect();
    let get = |id: &str| truth.get(truth.param_by_id(id).unwrap());
    for pair in [
        ["joint_4.theta", "joint_6.theta"],
        ["joint_4.a", "joint_5.a"],
    ] {
        let lost: Vec<&serde_json::Value> = details
            .iter()
            .filter(|d| pair.contains(&d["id"].as_str().unwrap()))
            .copied()
            .collect();
        assert_eq!(lost.len(), 1, "{pair:?}: {details:?}");
        let lost_id = lost[0]["id"].as_str().unwrap();
        let kept = if lost_id == pair[0] { pair[1] } else { pair[0] };
        let k = lost[0]["trades_with"]
            .as_array()
            .unwrap()
            .iter()
            .find(|t| t["id"] == kept)
            .unwrap()["factor"]
            .as_f64()
            .unwrap();
        assert!((k.abs() - 1.0).abs() < 1e-3, "{pair:?}: factor {k}");
        let p = param(&report, kept);
        // The kept one stands for the sum: `combined`, absorbing the other.
        assert_eq!(p["status"], "combined", "{kept}");
        assert!(p["absorbs"]
            .as_array()
            .unwrap()
            .iter()
            .any(|a| a["id"] == lost_id));
        let (e, s) = (p["estimate"].as_f64().unwrap(), p["std"].as_f64().unwrap());
        let expected =
            get(kept) + k * (get(lost_id) - param(&report, lost_id)["nominal"].as_f64().unwrap());
        assert!(
            (e - expected).abs() < 4.0 * s,
            "{kept}: {e} vs {expected} (σ {s})"
        );
        assert_eq!(
            param(&report, lost_id)["estimate"],
            param(&report, lost_id)["nominal"]
        );
    }
}

/// robots/puma560.urdf with joint 3's axis tilted by 0.001° about x: joints
/// 2 and 3 are no longer exactly parallel.
fn tilted_puma(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(repo().join("robots/puma560.urdf")).unwrap();
    let tilt = 1e-3_f64.to_radians();
    let old = "<origin xyz=\"0.6 0 0\" rpy=\"0 0 0\"/>";
    assert!(text.contains(old));
    let text = text.replace(
        old,
        &format!("<origin xyz=\"0.6 0 0\" rpy=\"{tilt} 0 0\"/>"),
    );
    let path = dir.join("puma_tilted.urdf");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn axes_a_thousandth_of_a_degree_from_parallel_convert_and_calibrate() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = tilted_puma(dir.path());
    let urdf_s = urdf.to_str().unwrap();
    // The DH model reproduces the URDF's own FK (a second formula).
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut joints = String::from("joint_1,joint_2,joint_3,joint_4,joint_5,joint_6\n");
    for _ in 0..50 {
        let q: Vec<String> = (0..6)
            .map(|_| format!("{}", rng.random_range(-1.5..1.5)))
            .collect();
        joints += &(q.join(",") + "\n");
    }
    let jpath = dir.path().join("q.csv");
    std::fs::write(&jpath, joints).unwrap();
    let fk = |model: &str| -> Vec<Vec<f64>> {
        let o = robocal(&[
            "fk",
            urdf_s,
            "--joints",
            jpath.to_str().unwrap(),
            "--model",
            model,
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(|c| c.parse().unwrap()).collect())
            .collect()
    };
    let (a, b) = (fk("urdf"), fk("dh"));
    assert_eq!(a.len(), 50);
    for (ra, rb) in a.iter().zip(&b) {
        let gap = (0..3).map(|i| (ra[i] - rb[i]).powi(2)).sum::<f64>().sqrt();
        let dq: f64 = (3..7).map(|i| (ra[i] - rb[i]).abs()).fold(0.0, f64::max);
        assert!(gap < 1e-12 && dq < 1e-12, "{gap:e} m, {dq:e}");
    }
    // Joint 2's row stays a Hayati row carrying the tilt.
    let o = robocal(&["dh", urdf_s, "--json"]);
    let dh: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let row = &dh["rows"][1];
    assert_eq!(row["convention"], "hayati");
    let tilt = row["alpha"].as_f64().unwrap().abs() + row["beta"].as_f64().unwrap().abs();
    assert!((tilt - 1e-3_f64.to_radians()).abs() < 1e-12, "{row}");

    // The paper's calibration on this robot is as good as on the exact one.
    let config = std::fs::read_to_string(repo().join("configs/puma.yaml"))
        .unwrap()
        .replace("../robots/puma560.urdf", urdf_s);
    let cpath = dir.path().join("tilted.yaml");
    std::fs::write(&cpath, config).unwrap();
    let (o, report) = run(dir.path(), &cpath);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(report["termination"], "converged");
    let rms = report["validation"]["rms_after_m"].as_f64().unwrap();
    assert!(rms < 2e-5, "validation RMS {rms} m");
}
