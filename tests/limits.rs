//! Resources in proportion to the input: what would exceed a limit is
//! refused before the work, with its estimate; what stays within runs, and
//! writes a report whose size does not grow with iterations × data.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

#[path = "support/binary.rs"]
mod binary;
mod support;
use binary::{robocal, stderr};
use std::fmt::Write as _;
use std::path::Path;
use support::repo;

/// `rows` poses of the UR5e in robots/ at seeded joint values; the marker
/// positions are arbitrary but of the arm's size (the run is refused or
/// calibrated on its size alone).
fn ur5e_file(path: &Path, rows: usize) {
    let mut text = String::with_capacity(rows * 80);
    text.push_str("joint_1,joint_2,joint_3,joint_4,joint_5,joint_6,x,y,z\n");
    let mut s: u64 = 0x2545_f491_4f6c_dd1d;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for _ in 0..rows {
        let v: Vec<f64> = (0..9).map(|_| next()).collect();
        let _ = writeln!(
            text,
            "{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4}",
            v[0] * 3.0,
            v[1] * 3.0,
            v[2] * 3.0,
            v[3] * 3.0,
            v[4] * 3.0,
            v[5] * 3.0,
            v[6] * 0.8,
            v[7] * 0.8,
            v[8] * 0.8
        );
    }
    std::fs::write(path, text).unwrap();
}

fn config(dir: &Path, identify: &str, extra: &str) -> String {
    let path = dir.join("c.yaml");
    std::fs::write(
        &path,
        format!(
            "robot: {{urdf: {}}}\nparameters: {{identify: [{identify}]}}\nmeasurements:\n  type: position\n  noise: {{position: 2 mm}}\n  source: {{file: {{path: m.csv}}}}\n{extra}",
            repo().join("robots/ur5e.urdf").display()
        ),
    )
    .unwrap();
    path.to_str().unwrap().to_string()
}

/// Two million rows of a complete model: refused before identification,
/// with the estimate and the limit, and nothing written.
#[test]
fn two_million_rows_are_refused_with_the_estimate() {
    let dir = tempfile::tempdir().unwrap();
    ur5e_file(&dir.path().join("m.csv"), 2_000_000);
    let cfg = config(dir.path(), "all", "");
    let out = dir.path().join("out");
    let o = robocal(&["run", &cfg, "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("2000000 poses")
            && e.contains("GiB of working memory")
            && e.contains("4.00 GiB"),
        "{e}"
    );
    assert!(!out.exists());
}

/// Leave-one-out over more poses than it can refit in proportionate time.
#[test]
fn leave_one_out_of_many_poses_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    ur5e_file(&dir.path().join("m.csv"), 1500);
    let cfg = config(dir.path(), "joints.theta", "validation: {loo: true}\n");
    let o = robocal(&["run", &cfg, "--out", dir.path().join("o").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("leave-one-out over 1500 poses") && stderr(&o).contains("kfold"),
        "{}",
        stderr(&o)
    );
}

/// A 100 000-row file (which once tried to allocate 720 GB) is calibrated.
#[test]
fn a_hundred_thousand_rows_calibrate() {
    let dir = tempfile::tempdir().unwrap();
    ur5e_file(&dir.path().join("m.csv"), 100_000);
    let cfg = config(dir.path(), "joints.theta", "solver: {max_iterations: 3}\n");
    let out = dir.path().join("o");
    let o = robocal(&[
        "run",
        &cfg,
        "--out",
        out.to_str().unwrap(),
        "--allow-poor",
        "-q",
    ]);
    // Random points fit no robot: a poor calibration, reported, not a crash.
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["fit"]["poses"], 100_000);
    assert_eq!(report["quality"]["poor"], true);
}

/// Many batches: every iteration of a cumulative campaign refits all poses
/// so far. Beyond a limit the per-reading history is summarised, so the
/// report stays in proportion to the data.
#[test]
fn the_report_stays_in_proportion_to_the_data() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("b.yaml");
    let text = |batches: usize| {
        format!(
            "robot: {{urdf: {}}}\nparameters: {{identify: [joints.theta]}}\nmeasurements:\n  type: position\n  point: 50 0 100 mm\n  noise: {{position: 0.01 mm}}\n  source: {{simulate: {{seed: 1, poses: 10, batches: {batches}, validation_poses: 10}}}}\nsolver: {{max_iterations: 1000}}\n",
            repo().join("robots/puma560.urdf").display()
        )
    };
    std::fs::write(&cfg, text(100_000)).unwrap();
    let o = robocal(&[
        "run",
        cfg.to_str().unwrap(),
        "--out",
        dir.path().join("x").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("100000 batches") && stderr(&o).contains("1000 batches"),
        "{}",
        stderr(&o)
    );
    std::fs::write(&cfg, text(300)).unwrap();
    let out = dir.path().join("o");
    let o = robocal(&[
        "run",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--allow-poor",
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(out.join("report.json")).unwrap();
    let report: serde_json::Value = serde_json::from_str(&text).unwrap();
    let iterations = report["iterations"].as_array().unwrap();
    assert!(iterations.len() >= 300);
    let kept: usize = iterations
        .iter()
        .map(|it| it["reading_errors_m"].as_array().unwrap().len())
        .sum();
    assert_eq!(kept, 3000, "the last iteration's 3000 readings only");
    assert!(report["notes"]
        .as_array()
        .unwrap()
        .iter()
        .any(|n| n["kind"] == "summarised"));
    assert!(text.len() < 2_000_000, "report of {} bytes", text.len());
}

/// `robocal plan` beyond its time limit (100 000 candidates × 1 000 poses
/// of the UR5e's 45 unknowns, about half an hour) is refused at once with
/// the estimate and the options to change; nothing is written.
#[test]
fn a_pose_search_beyond_its_time_limit_is_refused_with_the_estimate() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("plan");
    let t = std::time::Instant::now();
    let o = robocal(&[
        "plan",
        "configs/ur5e-sim.yaml",
        "--poses",
        "1000",
        "--candidates",
        "100000",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    // (5 + 0.27 × 45) µs × 1e8 = 1715 s.
    assert!(
        e.contains("estimated at 29 min (at most 15 min)")
            && e.contains("fewer candidates or poses (--candidates, --poses)"),
        "{e}"
    );
    assert!(
        t.elapsed().as_secs() < 60,
        "refused late: {:?}",
        t.elapsed()
    );
    assert!(!out.join("plan.json").exists());
}

/// A program whose compensation is estimated beyond 4 GiB (here 600 000
/// rows of 200 columns: 600 002 lines × (448 + 48 × 200) B + 5 × 240 MB of
/// text + 16 MiB = 7.25 GB = 6.75 GiB) is refused before any row is
/// parsed, naming the estimate; nothing is written.
#[test]
fn a_program_beyond_the_memory_limit_is_refused_with_the_estimate() {
    let dir = tempfile::tempdir().unwrap();
    let cal = dir.path().join("cal");
    let o = robocal(&[
        "run",
        "configs/ur5e-sim.yaml",
        "--out",
        cal.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let program = dir.path().join("wide.csv");
    let header: Vec<String> = (1..=6)
        .map(|j| format!("joint_{j}"))
        .chain((0..194).map(|c| format!("c{c}")))
        .collect();
    let mut text = header.join(",") + "\n";
    let row = format!("{}0\n", "0,".repeat(199));
    text.reserve(row.len() * 600_000);
    for _ in 0..600_000 {
        text.push_str(&row);
    }
    std::fs::write(&program, text).unwrap();
    let out = dir.path().join("out.csv");
    let o = robocal(&[
        "compensate",
        "--calibration",
        cal.to_str().unwrap(),
        "--trajectory",
        program.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("600002 lines of 200 columns would need about 6.75 GiB")
            && e.contains("at most 4.00 GiB")
            && e.contains("split the program"),
        "{e}"
    );
    assert!(!out.exists());
}
