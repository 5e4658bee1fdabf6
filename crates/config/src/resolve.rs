//! Reading the configuration's values into SI numbers, with errors that
//! name the file and key, and notes for what is legal but suspicious.

use std::path::{Path, PathBuf};

use robocal_common::{Finding, FindingKind};

use crate::error::{ConfigError, Setting};
use crate::units::{Dimension, Quantity, Vector3Q};

/// One full turn: an angle written without a unit above this is almost
/// always degrees meant.
const TURN: f64 = std::f64::consts::TAU;

/// Resolves configuration values; collects findings for the report.
pub(crate) struct Resolver {
    /// The configuration file, for messages.
    pub path: PathBuf,
    /// What was noticed, in the order it arose.
    pub findings: Vec<Finding>,
}

impl Resolver {
    pub fn new(path: &Path) -> Resolver {
        Resolver {
            path: path.to_path_buf(),
            findings: Vec::new(),
        }
    }

    /// An error at `key`.
    pub fn error(&self, key: &str, problem: impl Into<Setting>) -> ConfigError {
        ConfigError::Setting {
            path: self.path.clone(),
            key: key.to_string(),
            problem: Box::new(problem.into()),
        }
    }

    /// Notes `kind`.
    pub fn note(&mut self, kind: FindingKind) {
        self.findings.push(kind.into());
    }

    fn unitless_angle_note(&mut self, key: &str, values: &[Quantity]) {
        let big: Vec<f64> = values
            .iter()
            .filter(|q| q.unitless() && q.si.abs() > TURN)
            .map(|q| q.written)
            .collect();
        if !big.is_empty() {
            self.note(FindingKind::UnitlessAngle {
                key: key.to_string(),
                values: big,
            });
        }
    }

    /// A scalar of dimension `dim` at `key`, SI.
    pub fn scalar(&mut self, q: &Quantity, dim: Dimension, key: &str) -> Result<f64, ConfigError> {
        let v = q.get(dim).map_err(|m| self.error(key, m))?;
        if dim == Dimension::Angle {
            self.unitless_angle_note(key, std::slice::from_ref(q));
        }
        Ok(v)
    }

    /// A length at `key`, m.
    pub fn length(&mut self, q: &Quantity, key: &str) -> Result<f64, ConfigError> {
        self.scalar(q, Dimension::Length, key)
    }

    /// An angle at `key`, rad.
    pub fn angle(&mut self, q: &Quantity, key: &str) -> Result<f64, ConfigError> {
        self.scalar(q, Dimension::Angle, key)
    }

    /// A positive length or angle at `key`.
    pub fn positive(
        &mut self,
        q: &Quantity,
        dim: Dimension,
        key: &str,
    ) -> Result<f64, ConfigError> {
        let v = self.scalar(q, dim, key)?;
        if v <= 0.0 {
            return Err(self.error(key, Setting::NotPositive { written: q.written }));
        }
        Ok(v)
    }

    /// A 3-vector of dimension `dim` at `key`, SI.
    pub fn vector(
        &mut self,
        v: &Vector3Q,
        dim: Dimension,
        key: &str,
    ) -> Result<[f64; 3], ConfigError> {
        let out = v.get(dim).map_err(|m| self.error(key, m))?;
        if dim == Dimension::Angle {
            self.unitless_angle_note(key, &v.0);
        }
        Ok(out)
    }
}
