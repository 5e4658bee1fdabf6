//! Running the `robocal` executable, for the tests of the command-line crate.
#![allow(dead_code)]

use std::process::{Command, Output};

/// Runs the `robocal` binary in the repository root.
pub fn robocal(args: &[&str]) -> Output {
    robocal_env(args, &[])
}

/// Runs the `robocal` binary in the repository root with extra environment.
pub fn robocal_env(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_robocal"));
    cmd.args(args).current_dir(crate::support::repo());
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.output().expect("run robocal")
}

/// Standard output as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Standard error as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `robocal run CONFIG --out OUT -q` (CONFIG relative to the repository
/// root), which must succeed.
pub fn run_into(config: &str, out: &std::path::Path) {
    let o = robocal(&[
        "run",
        crate::support::repo().join(config).to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{config}: {}", stderr(&o));
}

/// sha256 in lower-case hex, as robocal's manifest records.
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The folder holds one calibration's files: every file its manifest
/// records as derived from a calibration is there, unchanged, and derived
/// from the calibration.json beside it; returns how many such files.
pub fn assert_one_calibration(dir: &std::path::Path) -> usize {
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join(".robocal-manifest.json")).unwrap())
            .unwrap();
    let calibration = std::fs::read(dir.join("calibration.json")).ok();
    let mut derived = 0;
    for (name, origin) in manifest["from"].as_object().unwrap() {
        let Some(from) = origin["calibration_sha256"].as_str() else {
            continue;
        };
        let bytes = std::fs::read(dir.join(name))
            .unwrap_or_else(|_| panic!("{name}: recorded, but not there"));
        assert_eq!(
            manifest["written"][name].as_str(),
            Some(sha256_hex(&bytes).as_str()),
            "{name}: not what robocal wrote"
        );
        if let Some(c) = &calibration {
            assert_eq!(
                from,
                sha256_hex(c),
                "{name} ({}) is derived from another calibration than calibration.json",
                origin["command"]
            );
        }
        derived += 1;
    }
    derived
}
