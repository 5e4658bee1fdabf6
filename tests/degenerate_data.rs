//! Degenerate data sets get their true cause whatever the frames and
//! model-selection settings: all poses identical, one measured point
//! although the joints move, all poses alike but one. And a frame fixed by
//! too few distinct points gets a warning.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

#[path = "support/binary.rs"]
mod binary;
mod support;
use binary::{robocal, stderr};
use std::path::Path;
use support::repo;

/// A simulated PUMA campaign (40 poses), as the rows of its CSV file.
fn campaign(dir: &Path) -> (String, Vec<Vec<String>>) {
    let csv = dir.join("sim.csv");
    let o = robocal(&[
        "simulate",
        "configs/puma.yaml",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().to_string();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (header, rows)
}

fn csv(header: &str, rows: &[Vec<String>]) -> String {
    let mut out = format!("{header}\n");
    for r in rows {
        out.push_str(&r.join(","));
        out.push('\n');
    }
    out
}

/// The configuration: the PUMA, `identify`, the file, `frames`, `select`.
fn config(identify: &str, frames: &str, select: &str) -> String {
    format!(
        "robot: {{urdf: {}}}\n\
         parameters: {{identify: {identify}, select_model: {select}}}\n\
         measurements:\n  type: position\n  frames: {frames}\n  noise: {{position: 0.01 mm}}\n  \
         source: {{file: {{path: m.csv}}}}\n",
        repo().join("robots/puma560.urdf").display()
    )
}

#[test]
fn degenerate_data_get_their_true_cause_under_every_setting() {
    let dir = tempfile::tempdir().unwrap();
    let (header, rows) = campaign(dir.path());
    let joints = 6;
    let identical: Vec<Vec<String>> = vec![rows[0].clone(); rows.len()];
    let one_point: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            let mut r = r.clone();
            r[joints..].clone_from_slice(&rows[0][joints..]);
            r
        })
        .collect();
    let mut all_but_one = identical.clone();
    *all_but_one.last_mut().unwrap() = rows[1].clone();
    let sets = [
        ("identical poses", identical, "same joint values"),
        ("one distinct point", one_point, "measure one point"),
        (
            "all alike but one",
            all_but_one,
            "only 2 distinct joint configurations",
        ),
    ];
    let mut cases = 0;
    for (what, data, cause) in &sets {
        std::fs::write(dir.path().join("m.csv"), csv(&header, data)).unwrap();
        for identify in ["[joints.theta]", "[joints.theta, joints.a]", "[all]"] {
            for frames in ["estimate", "known"] {
                for select in ["none", "bic", "bic-forward", "cv", "evidence"] {
                    let cfg = dir.path().join("c.yaml");
                    std::fs::write(&cfg, config(identify, frames, select)).unwrap();
                    let out = dir.path().join("out");
                    let o =
                        robocal(&["run", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()]);
                    let e = stderr(&o);
                    let setting = format!("{what}, identify {identify}, frames {frames}, {select}");
                    assert_eq!(o.status.code(), Some(1), "{setting}: {e}");
                    assert!(e.contains(cause), "{setting}: expected '{cause}': {e}");
                    assert!(!out.exists(), "{setting}: wrote outputs");
                    cases += 1;
                }
            }
        }
    }
    assert_eq!(cases, 90);
}

/// Frames estimated from points on one line, or from fewer than four
/// distinct points, get a warning naming the count; a varied campaign none.
#[test]
fn a_frame_fixed_by_too_few_distinct_points_is_warned_of() {
    let dir = tempfile::tempdir().unwrap();
    let (header, rows) = campaign(dir.path());
    let cfg = dir.path().join("c.yaml");
    std::fs::write(&cfg, config("[joints.theta]", "estimate", "none")).unwrap();
    let run = |data: &[Vec<String>]| {
        std::fs::write(dir.path().join("m.csv"), csv(&header, data)).unwrap();
        let out = dir.path().join("out");
        let o = robocal(&[
            "run",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--allow-poor",
            "--force",
        ]);
        let report: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
        let kinds: Vec<String> = report["findings"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f["kind"].as_str().unwrap().to_string())
            .collect();
        (
            kinds,
            stderr(&o),
            String::from_utf8_lossy(&o.stdout).into_owned(),
        )
    };
    let (kinds, _, _) = run(&rows);
    assert!(!kinds.iter().any(|k| k == "few_points"), "{kinds:?}");
    // Varied configurations, but the readings at three points only.
    let few: Vec<Vec<String>> = rows
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let mut r = r.clone();
            r[6..].clone_from_slice(&rows[i % 3][6..]);
            r
        })
        .collect();
    let (kinds, e, out) = run(&few);
    assert!(kinds.iter().any(|k| k == "few_points"), "{kinds:?} {e}");
    assert!(out.contains("3 distinct measured points"), "{out}");
}
