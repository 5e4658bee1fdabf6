//! Configurations the tests of robocal's layers start from. Not part of the
//! API (hidden from the docs). Compiled always rather than behind a feature:
//! a feature that only the tests turn on would build this crate and every
//! crate above it a second time for the tests (see crates/features).

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::path::{Path, PathBuf};

use crate::{ConfigError, ConfigFile, Setup};

/// The repository's file or folder `name`.
pub fn repo(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(name)
}

/// The PUMA 560 of robots/ (named by its absolute path, so that the text
/// may sit in any folder) identifying `joints.theta` and `joints.a` from
/// positions of the tool point (50, 0, 100) mm, noise 0.01 mm, measured by
/// `source` (`{simulate: {seed: 1, poses: 10}}`, say); the YAML of more
/// sections may follow it.
pub fn puma(source: &str) -> String {
    format!(
        "robot: {{urdf: {}}}
parameters: {{identify: [joints.theta, joints.a]}}
measurements:
  type: position
  point: 50 0 100 mm
  noise: {{position: 0.01 mm}}
  source: {source}
",
        repo("robots/puma560.urdf").display()
    )
}

/// [`puma`] simulated with seed 1 at 10 poses.
pub fn puma_sim() -> String {
    puma("{simulate: {seed: 1, poses: 10}}")
}

/// The set-up of `text` as a configuration file `t.yaml` in `dir`.
pub fn setup_in(dir: &Path, text: &str) -> Result<Setup, ConfigError> {
    Setup::new(ConfigFile::parse(text, &dir.join("t.yaml"), dir)?)
}

/// The set-up of `text` as a configuration file `t.yaml` in configs/.
pub fn setup(text: &str) -> Result<Setup, ConfigError> {
    setup_in(&repo("configs"), text)
}
