//! Never lose data, never give a different answer: byte-identical outputs
//! for the same configuration and seed, reruns that replace only robocal's
//! own files, Ctrl-C that leaves no partial file, joint limits, and poor
//! calibrations that need `--allow-poor`.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

mod support;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};
#[path = "support/binary.rs"]
mod binary;
use binary::{robocal_env, stderr};
use support::repo;

fn run_into(config: &str, out: &Path, extra: &[&str], env: &[(&str, &str)]) -> Output {
    let mut args = vec!["run", config, "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    robocal_env(&args, env)
}

/// Names of the files in `dir` (empty if it does not exist).
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

#[test]
fn same_config_and_seed_give_byte_identical_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    // The paper's simulation, real motion-capture data with unknown frames
    // and leave-one-out, and a simulated pose campaign with outliers.
    for config in [
        "configs/puma.yaml",
        "configs/ur10-mocap.yaml",
        "configs/puma-tool.yaml",
    ] {
        let mut seen: Option<(Vec<u8>, Vec<u8>)> = None;
        // robocal computes on one thread (faer with Par::Seq); the thread
        // settings of the libraries it links must not change a byte.
        for threads in ["1", "2", "1"] {
            let o = run_into(
                config,
                &out,
                &[],
                &[("RAYON_NUM_THREADS", threads), ("OMP_NUM_THREADS", threads)],
            );
            assert!(o.status.success(), "{config}: {}", stderr(&o));
            let urdf = names(&out)
                .into_iter()
                .find(|n| n.ends_with("_calibrated.urdf"))
                .unwrap();
            let bytes = (
                std::fs::read(out.join("report.json")).unwrap(),
                std::fs::read(out.join(&urdf)).unwrap(),
            );
            match &seen {
                None => seen = Some(bytes),
                Some(first) => {
                    assert!(
                        first.0 == bytes.0,
                        "{config}: report.json differs between runs"
                    );
                    assert!(first.1 == bytes.1, "{config}: {urdf} differs between runs");
                }
            }
            // The wall-clock timings live beside the report.
            let timing: serde_json::Value =
                serde_json::from_slice(&std::fs::read(out.join("timing.json")).unwrap()).unwrap();
            assert!(timing["total_s"].as_f64().unwrap() > 0.0);
        }
        std::fs::remove_dir_all(&out).unwrap();
    }
}

#[test]
fn reruns_replace_own_outputs_but_never_a_strangers_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let report = out.join("report.json");
    assert!(run_into("configs/puma.yaml", &out, &[], &[])
        .status
        .success());
    // The README's command can be repeated.
    let again = run_into("configs/puma.yaml", &out, &[], &[]);
    assert!(again.status.success(), "{}", stderr(&again));

    // A file robocal did not write is left alone, and so is everything else.
    let urdf = out.join("puma560_calibrated.urdf");
    let urdf_before = std::fs::read(&urdf).unwrap();
    std::fs::write(&report, "my notes\n").unwrap();
    let o = run_into("configs/puma.yaml", &out, &[], &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("report.json") && e.contains("did not write it") && e.contains("--force"),
        "{e}"
    );
    assert_eq!(std::fs::read_to_string(&report).unwrap(), "my notes\n");
    assert_eq!(std::fs::read(&urdf).unwrap(), urdf_before);
    assert!(names(&out).iter().all(|n| !n.starts_with(".robocal-tmp.")));

    // --force overwrites it; a hand-edited calibrated URDF is protected too.
    assert!(run_into("configs/puma.yaml", &out, &["--force"], &[])
        .status
        .success());
    assert!(std::fs::read_to_string(&report)
        .unwrap()
        .contains("\"parameters\""));
    let mut edited = std::fs::read_to_string(&urdf).unwrap();
    edited.push_str("<!-- tuned by hand -->\n");
    std::fs::write(&urdf, &edited).unwrap();
    let o = run_into("configs/puma.yaml", &out, &[], &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("puma560_calibrated.urdf"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read_to_string(&urdf).unwrap(), edited);

    // `robocal simulate` follows the same rule.
    let csv = dir.path().join("campaign.csv");
    std::fs::write(&csv, "precious,data\n").unwrap();
    let o = robocal_env(
        &[
            "simulate",
            "configs/puma.yaml",
            "--out",
            csv.to_str().unwrap(),
        ],
        &[],
    );
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), "precious,data\n");
}

/// Sends SIGINT to a child, as Ctrl-C in a terminal does.
fn interrupt(pid: u32) {
    let s = Command::new("kill")
        .args(["-INT", &pid.to_string()])
        .status()
        .unwrap();
    assert!(s.success());
}

fn spawn_run(config: &str, out: &Path, env: &[(&str, &str)]) -> std::process::Child {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_robocal"));
    cmd.args(["run", config, "--out", out.to_str().unwrap()])
        .current_dir(repo())
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.spawn().unwrap()
}

#[test]
fn ctrl_c_while_writing_leaves_the_previous_outputs_whole() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    assert!(run_into("configs/puma.yaml", &out, &[], &[])
        .status
        .success());
    let before: Vec<(String, Vec<u8>)> = names(&out)
        .into_iter()
        .map(|n| {
            let b = std::fs::read(out.join(&n)).unwrap();
            (n, b)
        })
        .collect();
    // A different campaign into the same folder, interrupted once its first
    // temporary file exists (each waits 2 s before the renames).
    let child = spawn_run(
        "configs/puma-tool.yaml",
        &out,
        &[("ROBOCAL_TEST_WRITE_DELAY_MS", "2000")],
    );
    let t0 = Instant::now();
    while !names(&out).iter().any(|n| n.starts_with(".robocal-tmp.")) {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "no temporary file appeared"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    interrupt(child.id());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    assert!(stderr(&o).contains("interrupted"), "{}", stderr(&o));
    let after: Vec<(String, Vec<u8>)> = names(&out)
        .into_iter()
        .map(|n| {
            let b = std::fs::read(out.join(&n)).unwrap();
            (n, b)
        })
        .collect();
    assert!(
        before == after,
        "the interrupted run changed {:?}",
        names(&out)
    );
}

#[test]
fn ctrl_c_at_any_moment_leaves_all_outputs_or_none() {
    let dir = tempfile::tempdir().unwrap();
    let complete = [
        ".robocal-lock",
        ".robocal-manifest.json",
        "calibration.json",
        "report.html",
        "report.json",
        "residuals.csv",
        "timing.json",
        "ur10e_calibrated.urdf",
    ];
    let mut completed = 0;
    for (k, delay_ms) in [0u64, 2, 10, 30, 60, 120, 250, 5000]
        .into_iter()
        .enumerate()
    {
        let out = dir.path().join(format!("o{k}"));
        let child = spawn_run("configs/ur10-mocap.yaml", &out, &[]);
        std::thread::sleep(Duration::from_millis(delay_ms));
        interrupt(child.id());
        let o = child.wait_with_output().unwrap();
        let files = names(&out);
        match o.status.code() {
            // None: the signal came before the handler was installed, so
            // before any output was begun.
            Some(130) | Some(0) | None => {}
            other => panic!("delay {delay_ms} ms: exit {other:?}: {}", stderr(&o)),
        }
        assert!(
            files.is_empty() || files == complete,
            "delay {delay_ms} ms: left {files:?}"
        );
        if !files.is_empty() {
            let report: serde_json::Value =
                serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
            assert!(report["parameters"].is_array());
            completed += 1;
        }
    }
    // The last one (5 s) finished before the signal: the complete set is
    // what a run leaves, so the check above compared against the real thing.
    assert!(completed >= 1, "no run completed");
}

#[test]
fn poor_calibrations_need_allow_poor() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    // The paper's newest-batch reading never converges: the batches cap it.
    let o = run_into("configs/puma-newest.yaml", &out, &[], &[]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("poor calibration") && e.contains("--allow-poor"),
        "{e}"
    );
    // The remedy names what stopped it, the batches, not the iteration cap
    // (50, never reached by its 8 batches).
    assert!(
        e.contains("simulate.batches")
            && e.contains("simulate.fit: cumulative")
            && !e.contains("solver.max_iterations"),
        "{e}"
    );
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["quality"]["poor"], true);
    assert_eq!(report["termination"], "max_iterations");
    let problem = &report["quality"]["problems"][0];
    assert_eq!(problem["kind"], "not_converged", "{problem}");
    assert_eq!(problem["cap"]["setting"], "newest_batches", "{problem}");
    assert_eq!(problem["cap"]["batches"], 8, "{problem}");
    assert!(report["calibrated_urdf"].is_null());
    assert!(!out.join("puma560_calibrated.urdf").exists());

    let o = run_into("configs/puma-newest.yaml", &out, &["--allow-poor"], &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("accepted by --allow-poor"));
    assert!(out.join("puma560_calibrated.urdf").exists());

    // Without --allow-poor again: robocal's own earlier URDF is withdrawn,
    // so no calibrated URDF sits beside a report that calls its run poor...
    let o = run_into("configs/puma-newest.yaml", &out, &[], &[]);
    assert_eq!(o.status.code(), Some(3));
    assert!(!out.join("puma560_calibrated.urdf").exists());
    assert!(String::from_utf8_lossy(&o.stdout).contains("removed"));
    // ...but a URDF robocal did not write stays where it is: it blocks the
    // run before any computation, as it would block a good run.
    std::fs::write(out.join("puma560_calibrated.urdf"), "mine\n").unwrap();
    let o = run_into("configs/puma-newest.yaml", &out, &[], &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("did not write it"), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(out.join("puma560_calibrated.urdf")).unwrap(),
        "mine\n"
    );

    // The paper's own scheme is not poor.
    let good = dir.path().join("good");
    assert!(run_into("configs/puma.yaml", &good, &[], &[])
        .status
        .success());
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(good.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["quality"]["poor"], false);
    assert_eq!(report["quality"]["problems"].as_array().unwrap().len(), 0);
}

/// configs/tiago-mocap.yaml without its validation, with `joint_limits`.
fn tiago_config(dir: &Path, policy: &str) -> PathBuf {
    let text = std::fs::read_to_string(repo().join("configs/tiago-mocap.yaml")).unwrap();
    let data = repo().join("tests/data/mocap");
    let text = text
        .replace("../tests/data/mocap", data.to_str().unwrap())
        .replace("validation:\n  loo: true", "")
        .replace("select_model: bic-forward", "select_model: none")
        .replace(
            "markers: [1]",
            &format!("markers: [1]\n      joint_limits: {policy}"),
        );
    let path = dir.join(format!("tiago-{policy}.yaml"));
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn joint_values_outside_the_limits_warn_or_fail_per_config() {
    // Row 3 of the TIAGo campaign (line 4) has the torso at 0.3502 m, above
    // the URDF's 0.35 m limit: a real encoder reading past a soft limit.
    let dir = tempfile::tempdir().unwrap();
    let warn = tiago_config(dir.path(), "warn");
    let o = run_into(warn.to_str().unwrap(), &dir.path().join("w"), &[], &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(s.contains("tiago_measurements.csv line 4: joint 'torso_lift_joint' = 0.3502 m is outside its URDF limits [0.0000, 0.3500] m"), "{s}");

    let error = tiago_config(dir.path(), "error");
    let o = run_into(error.to_str().unwrap(), &dir.path().join("e"), &[], &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("line 4: joint 'torso_lift_joint'"),
        "{}",
        stderr(&o)
    );
    assert!(!dir.path().join("e").exists());

    let ignore = tiago_config(dir.path(), "ignore");
    let o = run_into(ignore.to_str().unwrap(), &dir.path().join("i"), &[], &[]);
    assert!(o.status.success());
    assert!(!String::from_utf8_lossy(&o.stdout).contains("outside its URDF limits"));
}

#[test]
fn cross_validation_works_with_known_frames() {
    // A simulation measures in the base frame (frames known): the
    // uncalibrated reference of each fold is then the nominal model itself,
    // which used to fail as "no parameter to identify".
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo().join("configs/puma.yaml"))
        .unwrap()
        .replace(
            "../robots/puma560.urdf",
            repo().join("robots/puma560.urdf").to_str().unwrap(),
        )
        .replace("batches: 4 ", "batches: 1 ")
        .replace("poses: 10 ", "poses: 40 ");
    let cfg = dir.path().join("cv.yaml");
    std::fs::write(&cfg, text + "validation: {kfold: 5, seed: 2}\n").unwrap();
    let out = dir.path().join("o");
    let o = run_into(cfg.to_str().unwrap(), &out, &[], &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    let v = &report["validation"];
    assert_eq!(v["poses"], 40);
    // Table 3's deviations move the flange by millimetres; the calibration
    // predicts held-out poses to the tracker's noise level (0.01 mm per axis).
    let (before, after) = (
        v["rms_before_m"].as_f64().unwrap(),
        v["rms_after_m"].as_f64().unwrap(),
    );
    assert!(before > 2e-3, "{before}");
    assert!(after < 3.0 * 1e-5 * 3f64.sqrt(), "{after}");
}

/// Ctrl-C just after a first run took its folder's lock (the window where
/// only the folder and the lock file exist): nothing is left, not even the
/// folders the run created.
#[test]
fn ctrl_c_after_the_lock_of_a_first_run_leaves_no_folder() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("new/o");
    let child = spawn_run("configs/puma.yaml", &out, &[("ROBOCAL_TEST_PAUSE_AT", "1")]);
    let t0 = std::time::Instant::now();
    while !out.join(".robocal-lock").exists() {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "the lock never appeared"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    interrupt(child.id());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    assert!(!dir.path().join("new").exists(), "{:?} left", names(&out));
}

/// A shipped real-data configuration, copied into `dir` with its data paths
/// made absolute and `edit` applied to its text.
fn real_config(dir: &Path, name: &str, edit: impl Fn(String) -> String) -> PathBuf {
    let text = std::fs::read_to_string(repo().join("configs").join(name)).unwrap();
    let data = repo().join("tests/data/mocap");
    let text = edit(text.replace("../tests/data/mocap", data.to_str().unwrap()));
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn a_noise_written_without_its_unit_is_poor_naming_the_key() {
    // `position: 0.02`, meant as mm, is read as 20 mm: the TIAGo's residuals
    // (σ̂ 0.88 of 2 mm with the unit written) are then far below it.
    let dir = tempfile::tempdir().unwrap();
    let cfg = real_config(dir.path(), "tiago-mocap.yaml", |t| {
        t.replace("position: 2 mm ", "position: 0.02 ")
    });
    let out = dir.path().join("o");
    let o = run_into(cfg.to_str().unwrap(), &out, &[], &[]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{e}");
    assert!(
        e.contains("far below the declared noise")
            && e.contains("measurements.noise.position is written without a unit (0.02)")
            && e.contains("`0.02 mm`"),
        "{e}"
    );
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    let problem = &report["quality"]["problems"][0];
    assert_eq!(problem["kind"], "below_noise", "{problem}");
    assert_eq!(problem["position_unitless"], true, "{problem}");
    let sigma_hat = problem["sigma_hat"].as_f64().unwrap();
    // σ̂ in units of the declared 20 mm: the estimated noise is a few mm.
    assert!(sigma_hat < 0.3 && sigma_hat * 20.0 > 0.5, "{sigma_hat}");

    // With its unit the same data are good (the shipped configuration).
    let good = dir.path().join("g");
    let o = run_into(
        repo().join("configs/tiago-mocap.yaml").to_str().unwrap(),
        &good,
        &[],
        &[],
    );
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn joint_angles_logged_in_degrees_are_refused_naming_the_unit_key() {
    // The UR10 campaign with its joint columns written in degrees, the file
    // still declared in rad: refused before any computation (exit 2), naming
    // the key that reads it, not a poor fit with advice about iterations.
    let dir = tempfile::tempdir().unwrap();
    let src =
        std::fs::read_to_string(repo().join("tests/data/mocap/ur10_measurements.csv")).unwrap();
    let mut lines = src.lines();
    let header = lines.next().unwrap();
    let mut csv = format!("{header}\n");
    for line in lines {
        let cells: Vec<String> = line
            .split(',')
            .enumerate()
            .map(|(i, c)| {
                let v: f64 = c.parse().unwrap();
                if i >= 6 {
                    format!("{}", v.to_degrees())
                } else {
                    c.to_string()
                }
            })
            .collect();
        csv += &(cells.join(",") + "\n");
    }
    let data = dir.path().join("ur10_degrees.csv");
    std::fs::write(&data, csv).unwrap();
    let cfg = real_config(dir.path(), "ur10-mocap.yaml", |t| {
        let shipped = repo().join("tests/data/mocap/ur10_measurements.csv");
        t.replace(shipped.to_str().unwrap(), data.to_str().unwrap())
    });
    let out = dir.path().join("o");
    let o = run_into(cfg.to_str().unwrap(), &out, &[], &[]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("ur10_degrees.csv")
            && e.contains("measurements.source.file.units.angle: deg")
            && !e.contains("max_iterations"),
        "{e}"
    );
    assert!(!out.exists());
}
