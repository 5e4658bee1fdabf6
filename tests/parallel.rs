//! Both cores, the same answer: cross-validation folds, model-selection
//! candidates and the streamed identification run in parallel, and every
//! reduction is made in a fixed order, so the outputs of a run on one
//! thread and on two are byte-identical (issue 11).

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

#[path = "support/binary.rs"]
mod binary;
mod support;
use binary::{robocal_env, stderr};
use std::path::Path;

/// report.json and residuals.csv of `config` run on `threads` threads.
fn outputs(config: &Path, out: &Path, threads: &str) -> (Vec<u8>, Vec<u8>) {
    let o = robocal_env(
        &[
            "run",
            config.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "-q",
        ],
        &[("RAYON_NUM_THREADS", threads)],
    );
    assert!(o.status.success(), "{}: {}", config.display(), stderr(&o));
    (
        std::fs::read(out.join("report.json")).unwrap(),
        std::fs::read(out.join("residuals.csv")).unwrap(),
    )
}

fn same_on_one_and_two_threads(config: &Path) {
    let dir = tempfile::tempdir().unwrap();
    let one = outputs(config, &dir.path().join("one"), "1");
    let two = outputs(config, &dir.path().join("two"), "2");
    assert!(one.0 == two.0, "{}: report.json differs", config.display());
    assert!(
        one.1 == two.1,
        "{}: residuals.csv differs",
        config.display()
    );
}

/// Real data: leave-one-out (34 folds in parallel) around BIC forward
/// selection.
#[test]
fn leave_one_out_is_the_same_on_one_and_two_threads() {
    same_on_one_and_two_threads(&support::repo().join("configs/tiago-mocap.yaml"));
}

/// Simulated: nested candidates scored by 5-fold cross-validation in
/// parallel, k-fold validation, and 8 000 poses, so that identification
/// streams several blocks of rows in parallel chunks.
#[test]
fn selection_and_streamed_blocks_are_the_same_on_one_and_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = support::repo().join("robots/ur5e.urdf");
    let config = dir.path().join("parallel.yaml");
    std::fs::write(
        &config,
        format!(
            "robot: {{urdf: {}}}\n\
             parameters: {{identify: [all], select_model: cv}}\n\
             measurements:\n  type: position\n  noise: {{position: 0.02 mm}}\n  frames: estimate\n\
             \x20 source:\n    simulate:\n      seed: 3\n      poses: 8000\n      validation_poses: 50\n\
             \x20     random: {{length: 0.5 mm, angle: 0.5 mrad, parameters: [joints]}}\n\
             \x20     frame: {{xyz: 2100 -500 300 mm, rpy: 0 0 150 deg}}\n\
             \x20     markers: [30 -20 80 mm]\n\
             validation: {{kfold: 3}}\n",
            urdf.display()
        ),
    )
    .unwrap();
    same_on_one_and_two_threads(&config);
}

/// An absurd thread count is capped (with a note) instead of spending
/// minutes creating threads; the report is the same.
#[test]
fn a_huge_thread_count_is_capped() {
    let dir = tempfile::tempdir().unwrap();
    let config = support::repo().join("configs/puma.yaml");
    let (report, _) = outputs(&config, &dir.path().join("one"), "1");
    let o = robocal_env(
        &[
            "run",
            config.to_str().unwrap(),
            "--out",
            dir.path().join("many").to_str().unwrap(),
            "-q",
        ],
        &[("RAYON_NUM_THREADS", "99999")],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("using 256 threads"), "{}", stderr(&o));
    assert!(std::fs::read(dir.path().join("many/report.json")).unwrap() == report);
}

/// `robocal plan` over 5 000 candidates (the swaps are scanned in parallel
/// chunks of 1 024): plan.json and poses.csv the same on one thread and two.
#[test]
fn plans_are_the_same_on_one_and_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let config = support::repo().join("configs/ur5e-sim.yaml");
    let plan = |threads: &str| {
        let out = dir.path().join(threads);
        let o = robocal_env(
            &[
                "plan",
                config.to_str().unwrap(),
                "--poses",
                "25",
                "--candidates",
                "5000",
                "--out",
                out.to_str().unwrap(),
            ],
            &[("RAYON_NUM_THREADS", threads)],
        );
        assert!(o.status.success(), "{}", stderr(&o));
        (
            std::fs::read(out.join("plan.json")).unwrap(),
            std::fs::read(out.join("poses.csv")).unwrap(),
        )
    };
    let (one, two) = (plan("1"), plan("2"));
    assert!(one.0 == two.0, "plan.json differs");
    assert!(one.1 == two.1, "poses.csv differs");
}
