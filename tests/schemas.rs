//! The JSON Schemas of report.json and calibration.json under `schemas/`
//! are generated from the Rust types (schemars) and checked in; these tests
//! hold them to the types and every shipped configuration's files to them.
//!
//! After changing a report or calibration type, regenerate the schemas
//! with `ROBOCAL_WRITE_SCHEMAS=1 cargo test -p robocal-pipeline --test schemas`
//! and review the difference.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use robocal_pipeline::{calibrate, CalibrationFile, Report, Silent};
use serde_json::Value;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Each checked-in schema file and the text generated from its type.
fn generated() -> [(&'static str, String); 2] {
    [
        ("report.schema.json", Report::json_schema()),
        ("calibration.schema.json", CalibrationFile::json_schema()),
    ]
}

fn validator(file: &str) -> jsonschema::Validator {
    let text = std::fs::read_to_string(repo().join("schemas").join(file)).unwrap();
    jsonschema::validator_for(&serde_json::from_str(&text).unwrap()).unwrap()
}

/// Every way `instance` breaks the schema, one per line with its JSON
/// pointer.
fn violations(validator: &jsonschema::Validator, instance: &Value) -> Vec<String> {
    validator
        .iter_errors(instance)
        .map(|e| format!("{}: {e}", e.instance_path()))
        .collect()
}

#[test]
fn checked_in_schemas_are_generated_from_the_types() {
    let write = std::env::var_os("ROBOCAL_WRITE_SCHEMAS").is_some();
    for (file, text) in generated() {
        let path = repo().join("schemas").join(file);
        if write {
            std::fs::write(&path, &text).unwrap();
        }
        let checked_in = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(
            checked_in == text,
            "schemas/{file} differs from the types; regenerate it with \
             ROBOCAL_WRITE_SCHEMAS=1 cargo test -p robocal-pipeline --test schemas"
        );
        let schema: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(
            schema["$schema"], "https://json-schema.org/draft/2020-12/schema",
            "{file}"
        );
        jsonschema::validator_for(&schema).unwrap();
    }
}

#[test]
fn every_shipped_configs_files_follow_the_schemas() {
    let (report, calibration) = (
        validator("report.schema.json"),
        validator("calibration.schema.json"),
    );
    let mut configs: Vec<PathBuf> = std::fs::read_dir(repo().join("configs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "yaml"))
        .collect();
    configs.sort();
    assert!(configs.len() >= 10, "{configs:?}");
    for config in &configs {
        let run =
            calibrate(config, &Silent).unwrap_or_else(|e| panic!("{}: {e}", config.display()));
        for (name, v, text) in [
            ("report.json", &report, run.report.to_json()),
            ("calibration.json", &calibration, run.calibration.to_json()),
        ] {
            let instance: Value = serde_json::from_str(&text).unwrap();
            let broken = violations(v, &instance);
            assert!(
                broken.is_empty(),
                "{}'s {name} breaks its schema:\n{}",
                config.display(),
                broken.join("\n")
            );
        }
    }
}

/// The schemas are not vacuous: a saved calibration with a parameter's
/// estimate as text, or without its schema version, is refused.
#[test]
fn the_schemas_refuse_a_damaged_file() {
    let calibration = validator("calibration.schema.json");
    let report = validator("report.schema.json");
    let run = calibrate(&repo().join("configs/puma.yaml"), &Silent).unwrap();
    let good: Value = serde_json::from_str(&run.calibration.to_json()).unwrap();
    assert!(violations(&calibration, &good).is_empty());

    let mut text_value = good.clone();
    text_value["parameters"][0]["estimate"] = Value::from("0.1 rad");
    let broken = violations(&calibration, &text_value);
    assert!(
        broken
            .iter()
            .any(|b| b.starts_with("/parameters/0/estimate")),
        "{broken:?}"
    );

    let mut unversioned = good.clone();
    unversioned
        .as_object_mut()
        .unwrap()
        .remove("schema_version");
    assert!(!violations(&calibration, &unversioned).is_empty());

    let mut report_json: Value = serde_json::from_str(&run.report.to_json()).unwrap();
    assert!(violations(&report, &report_json).is_empty());
    let findings = report_json["findings"].as_array_mut().unwrap();
    findings.push(Value::from("note: a prefixed string"));
    let at = findings.len() - 1;
    report_json["quality"]["poor"] = Value::from("no");
    let broken = violations(&report, &report_json);
    assert!(
        broken.iter().any(|b| b.starts_with("/quality/poor")),
        "{broken:?}"
    );
    assert!(
        broken
            .iter()
            .any(|b| b.starts_with(&format!("/findings/{at}"))),
        "{broken:?}"
    );
}
