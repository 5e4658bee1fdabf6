//! Runs the report's unit tests render: configs/puma-tool.yaml (the
//! paper's simulation, frames known) and configs/ur10-mocap.yaml (real
//! pose data, frames estimated), each run once.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use robocal_config::{ConfigFile, Setup};
use robocal_run::Judged;
use robocal_solver::progress::Silent;

/// The repository's file `name`.
pub fn repo(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(name)
}

fn run(config: &str) -> (Setup, Judged) {
    let setup = Setup::new(ConfigFile::read(&repo(config)).unwrap()).unwrap();
    let judged = robocal_run::run(&setup, &Silent).unwrap();
    (setup, judged)
}

/// configs/puma-tool.yaml's set-up and run.
pub fn puma_tool() -> &'static (Setup, Judged) {
    static RUN: OnceLock<(Setup, Judged)> = OnceLock::new();
    RUN.get_or_init(|| run("configs/puma-tool.yaml"))
}

/// configs/ur10-mocap.yaml's set-up and run.
pub fn ur10() -> &'static (Setup, Judged) {
    static RUN: OnceLock<(Setup, Judged)> = OnceLock::new();
    RUN.get_or_init(|| run("configs/ur10-mocap.yaml"))
}
