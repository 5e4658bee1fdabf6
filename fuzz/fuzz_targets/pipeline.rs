//! The whole `robocal run` computation (set-up, identify, validate,
//! compensate, export, judge, report) on small fuzzed configurations and measurement files
//! for the PUMA 560. Inputs asking for much work (many poses, iterations or
//! folds) are skipped so each run stays short. Oracle: no panic, a
//! successful run's calibrated URDF loads again, and its report reads back.
#![no_main]

use libfuzzer_sys::fuzz_target;
use robocal_pipeline::config::schema;
use robocal_pipeline::{ConfigFile, Setup, Silent};

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let (config_text, csv) = common::split(text);
    let Ok(cfg) = schema::parse(config_text) else {
        return;
    };
    if !small(&cfg, csv) {
        return;
    }
    let (_dir, path) = common::scratch(config_text, csv);
    let Ok(setup) = ConfigFile::read(&path).and_then(Setup::new) else {
        return;
    };
    if let Ok(run) = robocal_pipeline::run_setup(setup, &Silent) {
        robocal_model::urdf::parse_str(&run.calibrated_urdf)
            .expect("calibrated URDF loads");
        // The report reads back as it was written.
        let text = run.report.to_json();
        let back: robocal_pipeline::Report = serde_json::from_str(&text).expect("report reads back");
        assert_eq!(back.to_json(), text);
    }
});

/// Whether the run is small enough to fuzz quickly.
fn small(cfg: &schema::Config, csv: &str) -> bool {
    let sim_ok = cfg.measurements.source.simulate.as_ref().is_none_or(|s| {
        s.poses.unwrap_or(0).saturating_mul(s.batches.max(1)) <= 60 && s.batches <= 4 && s.validation_poses <= 60
    });
    let rows = csv.lines().count();
    let iterations_ok = cfg.solver.max_iterations.is_none_or(|n| n <= 30);
    let validation_ok = cfg.validation.as_ref().is_none_or(|v| {
        v.kfold.is_none_or(|k| k <= 6) && (v.loo != Some(true) || rows <= 30)
    });
    let targets_ok = cfg.compensation.as_ref().is_none_or(|c| c.targets.len() <= 3);
    sim_ok && rows <= 60 && iterations_ok && validation_ok && targets_ok
}
