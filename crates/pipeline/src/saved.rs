//! A calibration read back from its report.json, for the tools that use it
//! later (`robocal compensate`, `robocal export`): the nominal and
//! identified models and frames, exactly as the run had them (report.json's
//! `models`), the covariance of the estimated unknowns (by id), and the
//! chain's URDF joints (`chain.urdf_joints`, read back through the URDF
//! parser). No URDF or configuration file is needed: the report alone
//! holds the calibration, so it still works when those have moved.

use std::path::{Path, PathBuf};

use nalgebra::DMatrix;
use robocal_model::urdf::{self, RobotTree};
use robocal_model::SerialChain;
use robocal_solver::{Covariance, Estimate, MeasurementKind, Unknown};

use crate::error::Error;
use crate::inputs::read_text;
use crate::plan::TargetFrame;
use crate::report::Report;
use robocal_model::tables::chain_urdf;

/// The report's name in a run's folder, unless the configuration chose another.
pub const REPORT_FILE: &str = "report.json";

/// Most bytes of a report.json read back (a 100 000-pose run writes about 60 MB).
pub const MAX_REPORT_BYTES: u64 = 4 * 1024 * 1024 * 1024;

/// A calibration, as its report holds it.
#[derive(Clone, Debug)]
pub struct Saved {
    /// The report file.
    pub path: PathBuf,
    /// The report.
    pub report: Report,
    /// The nominal model and the frames fitted to it.
    pub nominal: Estimate,
    /// The identified model and frames.
    pub calibrated: Estimate,
    /// Covariance of the estimated unknowns (none without redundancy).
    pub covariance: Option<Covariance>,
    /// What the calibration measured.
    pub kind: MeasurementKind,
    /// The chain's URDF joints as a tree, and its text.
    pub tree: RobotTree,
    /// The text `tree` was parsed from.
    pub urdf_text: String,
    /// The chain, from `tree`.
    pub chain: SerialChain,
}

/// The report file `path` names: the file itself, or a run's folder's
/// report.json.
pub fn report_path(path: &Path) -> PathBuf {
    if path.is_dir() {
        path.join(REPORT_FILE)
    } else {
        path.to_path_buf()
    }
}

/// The covariance of a report, its ids read back as unknowns of `model`
/// with `markers` markers; an error names the key.
fn covariance(
    c: &crate::report::CovarianceReport,
    model: &robocal_model::KinematicModel,
    markers: usize,
) -> Result<Covariance, (&'static str, String)> {
    let p = c.ids.len();
    if c.matrix.len() != p || c.matrix.iter().any(|r| r.len() != p) {
        return Err((
            "covariance.matrix",
            format!("not {p} × {p}, one row and column per id"),
        ));
    }
    if c.matrix.iter().flatten().any(|v| !v.is_finite()) {
        return Err((
            "covariance.matrix",
            "holds a number that is not finite".into(),
        ));
    }
    for i in 0..p {
        if c.matrix[i][i] < 0.0 {
            return Err((
                "covariance.matrix",
                format!("the variance of {} is negative", c.ids[i]),
            ));
        }
        for j in 0..i {
            let (a, b) = (c.matrix[i][j], c.matrix[j][i]);
            if (a - b).abs()
                > 1e-9
                    * (c.matrix[i][i] * c.matrix[j][j])
                        .sqrt()
                        .max(f64::MIN_POSITIVE)
            {
                return Err((
                    "covariance.matrix",
                    format!(
                        "not symmetric: ({}, {}) is {a} but ({}, {}) is {b}",
                        c.ids[i], c.ids[j], c.ids[j], c.ids[i]
                    ),
                ));
            }
        }
        if c.ids[..i].contains(&c.ids[i]) {
            return Err(("covariance.ids", format!("{} appears twice", c.ids[i])));
        }
    }
    let unknowns = c
        .ids
        .iter()
        .map(|id| Unknown::from_id(id, model))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| ("covariance.ids", e))?;
    if let Some(u) = unknowns
        .iter()
        .find(|u| matches!(u, Unknown::Marker(k, _) if *k >= markers))
    {
        return Err((
            "covariance.ids",
            format!("{} names a marker the frames do not have", u.id(model)),
        ));
    }
    Ok(Covariance {
        unknowns,
        matrix: DMatrix::from_fn(p, p, |i, j| c.matrix[i][j]),
    })
}

impl Saved {
    /// Reads the calibration of a report.json, or of a run's folder.
    pub fn read(path: &Path) -> Result<Saved, Error> {
        let path = report_path(path);
        let input = read_text(&path, MAX_REPORT_BYTES, None)?;
        let report: Report = serde_json::from_str(&input.text).map_err(|e| Error::Saved {
            path: path.clone(),
            key: format!("line {}", e.line()),
            message: format!("not a robocal report.json: {e}"),
        })?;
        Saved::from_report(report, &path)
    }

    /// The calibration of `report` (read from `path`, for messages).
    pub fn from_report(report: Report, path: &Path) -> Result<Saved, Error> {
        let bad = |key: &str, message: String| Error::Saved {
            path: path.to_path_buf(),
            key: key.to_string(),
            message,
        };
        let models = report.models.as_ref().ok_or_else(|| {
            bad(
                "models",
                format!(
                    "absent: the report was written by robocal {}, before the calibration was saved in it; run `robocal run` again",
                    report.robocal_version
                ),
            )
        })?;
        let nominal = models
            .nominal
            .to_model()
            .map_err(|e| bad("models.nominal", e.to_string()))?;
        let calibrated = models
            .calibrated
            .to_model()
            .map_err(|e| bad("models.calibrated", e.to_string()))?;
        let same_joints = nominal.joint_names() == calibrated.joint_names()
            && nominal.joint_names() == report.chain.joints;
        if !same_joints {
            return Err(bad(
                "models",
                format!(
                    "the models' joints ({}; {}) are not the chain's ({})",
                    nominal.joint_names().join(", "),
                    calibrated.joint_names().join(", "),
                    report.chain.joints.join(", ")
                ),
            ));
        }
        let nominal_frames = models
            .nominal_frames
            .to_frames()
            .map_err(|e| bad("models.nominal_frames", e))?;
        let calibrated_frames = models
            .calibrated_frames
            .to_frames()
            .map_err(|e| bad("models.calibrated_frames", e))?;
        if calibrated_frames.markers.is_empty()
            || calibrated_frames.markers.len() != nominal_frames.markers.len()
        {
            return Err(bad(
                "models.calibrated_frames.markers",
                "expected as many markers as models.nominal_frames, and at least one".into(),
            ));
        }
        let covariance = report
            .covariance
            .as_ref()
            .map(|c| covariance(c, &calibrated, calibrated_frames.markers.len()))
            .transpose()
            .map_err(|(key, message)| bad(key, message))?;
        if report.chain.urdf_joints.is_empty() {
            return Err(bad(
                "chain.urdf_joints",
                "absent: the report was written before the chain was saved in it; run `robocal run` again".into(),
            ));
        }
        let urdf_text = chain_urdf(&report.robot, &report.chain.urdf_joints);
        let chain_error = |e: robocal_model::ModelError| bad("chain.urdf_joints", e.to_string());
        let tree = urdf::parse_str(&urdf_text).map_err(chain_error)?;
        let chain = SerialChain::from_tree(
            &tree,
            Some(&report.chain.base_link),
            Some(&report.chain.tip_link),
        )
        .map_err(chain_error)?;
        if chain.joint_names() != report.chain.joints {
            return Err(bad(
                "chain.urdf_joints",
                format!(
                    "the joints' chain moves {}, not the report's {}",
                    chain.joint_names().join(", "),
                    report.chain.joints.join(", ")
                ),
            ));
        }
        Ok(Saved {
            path: path.to_path_buf(),
            kind: report.measurement.kind,
            nominal: Estimate {
                model: nominal,
                frames: nominal_frames,
            },
            calibrated: Estimate {
                model: calibrated,
                frames: calibrated_frames,
            },
            covariance,
            tree,
            urdf_text,
            chain,
            report,
        })
    }

    /// Why the run judged this calibration poor (its problems, joined), if
    /// it did.
    pub fn poor(&self) -> Option<String> {
        let q = &self.report.quality;
        q.poor.then(|| {
            q.problems
                .iter()
                .map(|p| p.message.as_str())
                .collect::<Vec<_>>()
                .join("; ")
        })
    }

    /// The frame targets are given in by default: the measurement frame
    /// when the calibration estimated it, the base link frame otherwise.
    pub fn default_frame(&self) -> TargetFrame {
        if self.report.frames.estimated {
            TargetFrame::Measurement
        } else {
            TargetFrame::Base
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::{CovarianceReport, Unit};

    fn report(ids: &[&str], matrix: Vec<Vec<f64>>) -> CovarianceReport {
        CovarianceReport {
            ids: ids.iter().map(|s| s.to_string()).collect(),
            units: vec![Unit::Metre; ids.len()],
            matrix,
        }
    }

    #[test]
    fn a_covariance_is_refused_unless_it_is_one() {
        let model = robocal_model::reference::puma560();
        let ok = report(
            &["joint_1.a", "marker1.x"],
            vec![vec![2.0, 0.5], vec![0.5, 1.0]],
        );
        let c = covariance(&ok, &model, 1).unwrap();
        assert_eq!(
            c.unknowns[1],
            Unknown::Marker(0, robocal_model::FrameCoord::X)
        );
        let cases = [
            (report(&["joint_1.a"], vec![vec![1.0, 0.0]]), "not 1 × 1"),
            (report(&["joint_1.a"], vec![vec![-1.0]]), "negative"),
            (
                report(
                    &["joint_1.a", "joint_1.d"],
                    vec![vec![1.0, 0.2], vec![0.3, 1.0]],
                ),
                "symmetric",
            ),
            (
                report(
                    &["joint_1.a", "joint_1.a"],
                    vec![vec![1.0, 0.0], vec![0.0, 1.0]],
                ),
                "twice",
            ),
            (report(&["joint_1.q"], vec![vec![1.0]]), "joint_1"),
            (report(&["marker2.x"], vec![vec![1.0]]), "marker"),
            (report(&["joint_1.a"], vec![vec![f64::NAN]]), "finite"),
        ];
        for (bad, word) in cases {
            let (_, message) = covariance(&bad, &model, 1).unwrap_err();
            assert!(message.contains(word), "{word}: {message}");
        }
    }
}
