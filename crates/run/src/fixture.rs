//! The run the unit tests share: configs/puma-tool.yaml (the paper's
//! simulation, frames known, one compensation target), executed once.
//! Set-ups from configuration text come from robocal-config's fixtures.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::sync::OnceLock;

pub use robocal_config::fixtures::{repo, setup};
use robocal_config::{ConfigFile, Setup};
use robocal_solver::progress::Silent;

use crate::Outcome;

/// configs/puma-tool.yaml's set-up and outcome.
pub fn puma_tool() -> &'static (Setup, Outcome) {
    static RUN: OnceLock<(Setup, Outcome)> = OnceLock::new();
    RUN.get_or_init(|| {
        let setup = Setup::new(ConfigFile::read(&repo("configs/puma-tool.yaml")).unwrap()).unwrap();
        let outcome = crate::execute(&setup, &Silent).unwrap();
        (setup, outcome)
    })
}
