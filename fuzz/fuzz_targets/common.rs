//! Shared by the config and pipeline targets: a scratch folder holding the
//! PUMA 560 URDF (robot.urdf), a measurement file (data.csv) and the fuzzed
//! configuration (run.yaml).
use std::path::PathBuf;

/// The PUMA 560 description of robots/.
pub const PUMA: &str = include_str!("../../robots/puma560.urdf");

/// Writes the three files into a fresh folder; returns it and the config path.
pub fn scratch(config: &str, csv: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().expect("temp dir");
    std::fs::write(dir.path().join("robot.urdf"), PUMA).expect("write urdf");
    std::fs::write(dir.path().join("data.csv"), csv).expect("write csv");
    let path = dir.path().join("run.yaml");
    std::fs::write(&path, config).expect("write config");
    (dir, path)
}

/// Splits an input into configuration text and CSV text at a line `%%`.
pub fn split(text: &str) -> (&str, &str) {
    match text.split_once("\n%%\n") {
        Some((c, d)) => (c, d),
        None => (text, "joint_1,joint_2,joint_3,joint_4,joint_5,joint_6,x1,y1,z1\n"),
    }
}
