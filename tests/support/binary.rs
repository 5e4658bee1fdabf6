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
