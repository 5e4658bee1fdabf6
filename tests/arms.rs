//! The arms in robots/, simulated with an unknown tracker frame and marker:
//! identifiable counts match theory, and validation reaches the noise limit.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

use std::path::{Path, PathBuf};

use robocal_cli::report::predicted_validation_rms;
use robocal_cli::run_cmd::{execute, prepare, stats};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Over several noise draws, the validation RMS after calibration is within
/// 1.2× of the RMS the covariance predicts (one draw of a ~30-dimensional
/// estimation error fluctuates by ~±15 %, hence the average).
#[test]
fn simulated_arms_reach_the_noise_limited_prediction() {
    for (config, rank) in [
        ("ur5e-sim.yaml", 27),
        ("panda-sim.yaml", 31),
        ("iiwa14-sim.yaml", 31),
    ] {
        let mut run = prepare(&repo().join("configs").join(config)).unwrap();
        let (mut measured, mut predicted) = (0.0, 0.0);
        let draws = 6;
        for k in 0..draws {
            run.spec.noise_seed = Some(100 + k);
            let out = execute(&run, config).map_err(|f| f.error).unwrap();
            assert_eq!(out.calibration.identifiability.rank, rank, "{config}");
            let v = out.validation.as_ref().unwrap();
            let (before, after) = (stats(&v.before_m).0, stats(&v.after_m).0);
            assert!(
                before > 0.5e-3 && after < before / 20.0,
                "{config}: {before} → {after}"
            );
            measured += after * after / draws as f64;
            predicted += predicted_validation_rms(&run, &out).powi(2) / draws as f64;
        }
        let ratio = (measured / predicted).sqrt();
        eprintln!("{config}: validation RMS / predicted = {ratio:.3}");
        assert!((0.8..1.2).contains(&ratio), "{config}: ratio {ratio}");
    }
}

fn rank_of(text: &str) -> usize {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("c.yaml");
    std::fs::write(&path, text).unwrap();
    let run = prepare(&path).unwrap();
    execute(&run, "c.yaml")
        .map_err(|f| f.error)
        .unwrap()
        .calibration
        .identifiability
        .rank
}

/// Complete model with an unknown measurement frame and marker: 4R + 2P + 3
/// with position data, 4R + 2P + 6 with pose data (Everett's count).
#[test]
fn identifiable_counts_match_theory_for_every_arm() {
    for (urdf, tip, revolute, prismatic) in [
        ("robots/puma560.urdf", "flange", 6, 0),
        ("robots/ur5e.urdf", "flange", 6, 0),
        ("robots/panda.urdf", "flange", 7, 0),
        ("robots/iiwa14.urdf", "flange", 7, 0),
        (
            "tests/data/mocap/tiago_hey5.urdf",
            "wrist_ft_tool_link",
            7,
            1,
        ),
    ] {
        let base = if prismatic > 0 {
            "base_footprint"
        } else {
            "base_link"
        };
        for (kind, extra) in [("position", 3), ("pose", 6)] {
            let text = format!(
                "robot: {{urdf: {}, base: {base}, tip: {tip}}}\nparameters: {{identify: [all]}}\nmeasurements:\n  type: {kind}\n  noise: {{position: 0.02 mm, orientation: 0.02 mrad}}\n  frames: estimate\n  source:\n    simulate: {{seed: 3, poses: 60, validation_poses: 10, random: {{length: 0.5 mm, angle: 0.5 mrad, parameters: [joints]}}, frame: {{xyz: 1.5 -0.3 0.8, rpy: 0.2 0.7 -1.1}}, markers: [0.03 -0.02 0.08]}}\n",
                repo().join(urdf).display()
            );
            let expected = 4 * revolute + 2 * prismatic + extra;
            assert_eq!(rank_of(&text), expected, "{urdf} {kind}");
        }
    }
}
