//! calibration.json: the calibration of a run on its own, in a versioned
//! layout (`schema_version`; its JSON Schema is schemas/calibration.schema.json,
//! generated from these types).
//!
//! It holds what a later tool needs and where it came from: the chain and
//! its URDF joints as the URDF wrote them, the nominal and calibrated models
//! (DH/Hayati tables with base and tool) and the frames fitted to each, the
//! markers, every parameter's estimate and σ, the covariance of the
//! estimated ones with their ids and units, the verdict, robocal's version
//! and the sha256 of every input file. Numbers are written in their
//! shortest round-trip form, so that a model read back is bit for bit the
//! model that was written.

use robocal_common::Verdict;
use robocal_solver::ParameterEstimate;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::records::{
    ChainReport, CovarianceReport, Inputs, MeasurementReport, ModelsReport, Outputs,
};

/// The layout version this robocal writes and reads. A robocal that changes
/// the layout raises it; a file of a later version is refused rather than
/// misread.
pub const SCHEMA_VERSION: u32 = 1;

/// The saved calibration of a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct CalibrationFile {
    /// The layout's version ([`SCHEMA_VERSION`]).
    pub schema_version: u32,
    /// The robocal version that wrote it.
    pub robocal_version: String,
    /// The files the run read, with their sha256.
    pub inputs: Inputs,
    /// The robot's name.
    pub robot: String,
    /// The chain calibrated, and its URDF joints as the URDF wrote them.
    pub chain: ChainReport,
    /// What was measured, and where it came from.
    pub measurement: MeasurementReport,
    /// Whether the measurement frame and the markers were estimated (else
    /// known): targets are then given in the measurement frame by default.
    pub frames_estimated: bool,
    /// The markers' numbers, as in the measurement file (1, 2, … for
    /// simulations), in the order of the frames' markers.
    pub marker_numbers: Vec<usize>,
    /// The nominal and calibrated models and their frames, exactly.
    pub models: ModelsReport,
    /// Every parameter: estimate, σ and status (m or rad, per its unit).
    pub parameters: Vec<ParameterEstimate<()>>,
    /// Covariance of the estimated parameters (none without redundancy).
    pub covariance: Option<CovarianceReport>,
    /// σ̂: the residuals' RMS in units of the declared noise (none without redundancy).
    pub sigma_hat: Option<f64>,
    /// The verdict: a poor calibration is refused by later tools unless
    /// they are told to accept it.
    pub quality: Verdict,
    /// The files the run wrote beside it.
    pub outputs: Option<Outputs>,
}

impl CalibrationFile {
    /// calibration.json's text: pretty JSON and a final newline.
    pub fn to_json(&self) -> String {
        let mut text = serde_json::to_string_pretty(self).unwrap_or_default();
        text.push('\n');
        text
    }

    /// The JSON Schema of calibration.json, generated from this type (the text of
    /// `schemas/calibration.schema.json`).
    pub fn json_schema() -> String {
        let schema = schemars::schema_for!(CalibrationFile);
        let mut text = serde_json::to_string_pretty(&schema).unwrap_or_default();
        text.push('\n');
        text
    }

    /// The parameter with id `id`.
    pub fn parameter(&self, id: &str) -> Option<&ParameterEstimate<()>> {
        self.parameters.iter().find(|p| p.id == id)
    }
}
