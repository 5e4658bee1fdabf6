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
