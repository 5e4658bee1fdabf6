//! Helpers shared by the tests in tests/ (each test file is its own crate
//! and uses what it needs). The ones that run the `robocal` executable are
//! in binary.rs, for the tests of the command-line crate only.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use robocal_pipeline::{ConfigFile, Run, Setup, Silent};

/// A two-joint arm (revolute, revolute, a fixed tip 0.5 m out): the
/// robot of the bad-input tables.
pub const TWO_JOINT_URDF: &str = r#"<robot name="r">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.4" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="t" type="fixed"><parent link="l2"/><child link="tip"/><origin xyz="0.5 0 0"/></joint>
</robot>
"#;

/// The repository root.
pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The plan of a configuration file.
pub fn setup_of(path: &Path) -> Setup {
    Setup::new(ConfigFile::read(path).unwrap()).unwrap()
}

/// The whole run of a configuration file.
pub fn run_file(path: &Path) -> Run {
    robocal_pipeline::calibrate(path, &Silent).unwrap()
}

/// The whole run of configs/NAME.
pub fn run_config(name: &str) -> Run {
    run_file(&repo().join("configs").join(name))
}

/// Every estimated parameter of a simulated run lies within 4σ of its
/// equivalent truth (the same set fitted to noise-free readings of the
/// true robot), and an `identifiable` one also within 4σ of its own truth:
/// nothing that stands for a group passes as the parameter itself.
pub fn within_4_sigma(run: &Run) {
    for p in &run.report.parameters {
        let Some(std) = p.std else { continue };
        let equivalent = p.truth.unwrap();
        assert!(
            (p.estimate - equivalent).abs() < 4.0 * std,
            "{}: estimate {} equivalent truth {} std {std}",
            p.id,
            p.estimate,
            equivalent
        );
        if p.status == robocal_solver::Status::Identifiable {
            let truth = p.raw_truth.unwrap();
            assert!(
                (p.estimate - truth).abs() < 4.0 * std,
                "{} is identifiable, but its estimate {} is off its truth {truth} by more than 4σ = {}",
                p.id,
                p.estimate,
                4.0 * std
            );
        }
    }
}
