//! robocal-config: a configuration file becomes the set-up of a run.
//!
//! ```text
//! YAML ──schema::parse──▶ Config ──Setup::new──▶ Setup
//!        (serde types,             (every value in SI, the URDF and the
//!         unknown keys refused)     measurement files read, parameters
//!                                   chosen, settings checked together,
//!                                   resources estimated)
//! ```
//!
//! [`schema`] mirrors the YAML (configs/README.md documents it key by key);
//! [`units`] reads quantities with units; [`setup`] resolves and checks;
//! [`sources`] reads the simulation or the measurement file; [`limits`]
//! refuses a run beyond the memory and time robocal allows, before any
//! work; [`joint_files`] reads files of joint configurations;
//! [`pose_planning`] resolves `plan:` for pose planning. Every problem is a
//! [`ConfigError`] naming the file and the key; what is legal but worth a
//! word becomes a finding of the set-up.
//!
//! This layer reads the saved calibration of an earlier run (a prior mean)
//! and nothing above it: it never names the run, the report or the tools.

pub mod error;
#[doc(hidden)]
pub mod fixtures;
pub mod joint_files;
pub mod limits;
pub mod params;
pub mod pose_planning;
mod resolve;
pub mod schema;
pub mod setup;
pub mod socket_files;
pub mod sources;
pub mod units;

pub use error::ConfigError;
pub use setup::{ConfigFile, Setup, UnitlessNoise};
