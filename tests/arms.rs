//! The arms in robots/, simulated with an unknown tracker frame and marker:
//! identifiable counts match theory, and validation reaches the noise limit.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

mod support;
use support::{repo, run_file, setup_of, within_4_sigma};

use robocal_pipeline::{run_setup, Silent};
use robocal_solver::calibrate::rms;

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
        let mut plan = setup_of(&repo().join("configs").join(config));
        let (mut measured, mut predicted) = (0.0, 0.0);
        let draws = 6;
        for k in 0..draws {
            plan.simulation_mut().unwrap().spec.noise_seed = Some(100 + k);
            let run = run_setup(plan.clone(), &Silent).unwrap();
            let out = &run.outcome;
            assert_eq!(out.fit.calibration.identifiability.rank, rank, "{config}");
            // Redundant groups are named, and their estimates are right for
            // the group: within 4σ of the equivalent truth.
            within_4_sigma(&run);
            let v = out.validation.as_ref().unwrap();
            let (before, after) = (
                rms(&v.held_out.before_errors()),
                rms(&v.held_out.after_errors()),
            );
            assert!(
                before > 0.5e-3 && after < before / 20.0,
                "{config}: {before} → {after}"
            );
            measured += after * after / draws as f64;
            predicted += out.predicted_validation_rms_m.unwrap().powi(2) / draws as f64;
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
    run_file(&path).outcome.fit.calibration.identifiability.rank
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

/// A 30-joint chain converts and calibrates like a 6-joint one.
#[test]
fn a_thirty_joint_chain_calibrates() {
    let dir = tempfile::tempdir().unwrap();
    let n = 30;
    let mut urdf = String::from("<robot name=\"snake\">\n  <link name=\"l0\"/>\n");
    for i in 1..=n {
        // Alternating axes, 0.08 m links, a twist every joint.
        let axis = if i % 2 == 0 { "0 1 0" } else { "0 0 1" };
        urdf += &format!(
            "  <link name=\"l{i}\"/>\n  <joint name=\"j{i}\" type=\"revolute\"><parent link=\"l{}\"/><child link=\"l{i}\"/><origin xyz=\"0.08 0.01 0\" rpy=\"0.3 0 0\"/><axis xyz=\"{axis}\"/><limit lower=\"-0.8\" upper=\"0.8\" effort=\"1\" velocity=\"1\"/></joint>\n",
            i - 1
        );
    }
    urdf += "  <link name=\"tip\"/>\n  <joint name=\"t\" type=\"fixed\"><parent link=\"l30\"/><child link=\"tip\"/><origin xyz=\"0.05 0 0\"/></joint>\n</robot>\n";
    std::fs::write(dir.path().join("snake.urdf"), &urdf).unwrap();
    let config = dir.path().join("snake.yaml");
    std::fs::write(
        &config,
        "robot: {urdf: snake.urdf}\nparameters: {identify: [joints.theta]}\nmeasurements:\n  type: position\n  noise: {position: 0.01 mm}\n  source: {simulate: {seed: 5, poses: 60, validation_poses: 50, random: {length: 0.2 mm, angle: 0.5 mrad}}}\n",
    )
    .unwrap();
    let run = run_file(&config);
    assert_eq!(run.setup.nominal().dof(), n);
    let out = &run.outcome;
    assert_eq!(
        out.fit.calibration.termination,
        robocal_solver::Termination::Converged
    );
    let v = out.validation.as_ref().unwrap();
    let (before, after) = (
        rms(&v.held_out.before_errors()),
        rms(&v.held_out.after_errors()),
    );
    let predicted = out.predicted_validation_rms_m.unwrap();
    assert!(after < before / 10.0, "{before} → {after}");
    assert!(
        after < 2.0 * predicted,
        "after {after}, predicted {predicted}"
    );
}

/// Every vendor chain of tests/data/vendor (UR, Franka, KUKA, Kinova,
/// UFactory, Unitree, SO-100, Baxter, TIAGo) calibrates completely with an
/// unknown tracker frame and marker: Everett's count 4R + 2P + 3,
/// convergence, and a calibration that is not poor.
#[test]
fn vendor_chains_calibrate_completely() {
    let dir = repo().join("tests/data/vendor");
    let manifest = std::fs::read_to_string(dir.join("manifest.csv")).unwrap();
    let mut checked = 0;
    for line in manifest.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let (name, file, base, tip) = (f[0], f[1], f[2], f[3]);
        let tmp = tempfile::tempdir().unwrap();
        let path = tmp.path().join("c.yaml");
        std::fs::write(
            &path,
            format!(
                "robot: {{urdf: {}, base: {base}, tip: {tip}}}\nparameters: {{identify: [all]}}\nmeasurements:\n  type: position\n  noise: {{position: 0.02 mm}}\n  frames: estimate\n  source:\n    simulate: {{seed: 3, poses: 80, validation_poses: 100, random: {{length: 0.5 mm, angle: 0.5 mrad, parameters: [joints]}}, frame: {{xyz: 2.1 -0.5 0.3, rpy: 0 0 2.6}}, markers: [0.03 -0.02 0.08]}}\n",
                dir.join(file).display()
            ),
        )
        .unwrap();
        let run = run_file(&path);
        let chain = &run.setup.robot.chain;
        let prismatic = chain
            .joints
            .iter()
            .filter(|j| j.kind == robocal_model::JointKind::Prismatic)
            .count();
        let revolute = chain.dof() - prismatic;
        let cal = &run.outcome.fit.calibration;
        assert_eq!(
            cal.identifiability.rank,
            4 * revolute + 2 * prismatic + 3,
            "{name}"
        );
        assert_eq!(
            cal.termination,
            robocal_solver::Termination::Converged,
            "{name}"
        );
        assert!(run.problems.is_empty(), "{name}: {:?}", run.problems);
        within_4_sigma(&run);
        let v = run.outcome.validation.as_ref().unwrap();
        let (before, after) = (
            rms(&v.held_out.before_errors()),
            rms(&v.held_out.after_errors()),
        );
        assert!(after < before / 20.0, "{name}: {before} → {after}");
        checked += 1;
    }
    assert!(checked >= 10);
}
