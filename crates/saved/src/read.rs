//! A saved calibration read back, for the tools that use it later
//! (`robocal compensate`, `robocal export`, a prior mean, Python): the
//! nominal and identified models and frames exactly as the run had them,
//! the covariance of the estimated unknowns (by id), and the chain's URDF
//! joints read back through the URDF parser. No URDF or configuration file
//! is needed: the saved file alone holds the calibration.
//!
//! What is read: a run's folder (its calibration.json), a calibration.json,
//! or a report.json. A report.json of the current release holds the same
//! calibration and is still accepted, with a note, where no calibration.json
//! sits beside it. Where both sit in one folder, both are read: a damaged
//! report.json, or one that disagrees with the calibration.json, is refused,
//! naming it, since the folder then holds files of different runs. (The
//! report is the one calibration.json's `outputs.report` names, report.json
//! by default; another report file named directly is read on its own.)

use std::path::{Path, PathBuf};

use nalgebra::DMatrix;
use robocal_common::names::{CALIBRATION_FILE, MAX_SAVED_BYTES, REPORT_FILE};
use robocal_common::{folder_of, read_text, same_file, Finding, FindingKind, Verdict};
use robocal_model::tables::chain_urdf;
use robocal_model::urdf::{self, RobotTree};
use robocal_model::{KinematicModel, SerialChain};
use robocal_solver::compensate::TargetFrame;
use robocal_solver::{Covariance, Estimate, MeasurementKind, ParameterEstimate, Unknown};
use serde::Deserialize;

use crate::error::{Problem, SavedError};
use crate::file::{CalibrationFile, SCHEMA_VERSION};
use crate::records::{
    ChainReport, CovarianceReport, Inputs, MeasurementReport, ModelsReport, Outputs,
};

/// A calibration, read back and checked.
#[derive(Clone, Debug)]
pub struct Saved {
    /// The file it was read from (calibration.json, or a report.json).
    pub path: PathBuf,
    /// sha256 of that file's bytes.
    pub sha256: String,
    /// Every file read: the calibration, and the report checked beside it.
    pub read: Vec<PathBuf>,
    /// The saved calibration.
    pub file: CalibrationFile,
    /// The nominal model and the frames fitted to it.
    pub nominal: Estimate,
    /// The identified model and frames.
    pub calibrated: Estimate,
    /// Covariance of the estimated unknowns (none without redundancy).
    pub covariance: Option<Covariance>,
    /// The chain's URDF joints as a tree.
    pub tree: RobotTree,
    /// The text `tree` was parsed from.
    pub urdf_text: String,
    /// The chain, from `tree`.
    pub chain: SerialChain,
    /// What reading it noticed (a report.json read in place of a
    /// calibration.json).
    pub findings: Vec<Finding>,
}

/// The part of a report.json that restates its calibration (the report's
/// other fields are the run's account, not the calibration).
#[derive(Deserialize)]
struct ReportView {
    robocal_version: String,
    inputs: Inputs,
    robot: String,
    chain: ChainReport,
    measurement: MeasurementReport,
    frames: FramesView,
    #[serde(default)]
    models: Option<ModelsReport>,
    parameters: Vec<ParameterEstimate<()>>,
    covariance: Option<CovarianceReport>,
    sigma_hat: Option<f64>,
    quality: Verdict,
    outputs: Option<Outputs>,
}

#[derive(Deserialize)]
struct FramesView {
    estimated: bool,
    marker_numbers: Vec<usize>,
}

/// Only the layout version, to tell a calibration.json from a report.json.
#[derive(Deserialize)]
struct Version {
    #[serde(default)]
    schema_version: Option<u32>,
}

/// A file read and parsed: a calibration, or a report's view of one.
enum Parsed {
    Calibration(Box<CalibrationFile>),
    Report(Box<ReportView>),
}

fn parse(text: &str) -> Result<Parsed, serde_json::Error> {
    // A UTF-8 byte-order mark, which editors on some systems add and the
    // CSV readers accept, is no JSON: it is left out.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let version: Version = serde_json::from_str(text)?;
    Ok(match version.schema_version {
        Some(_) => Parsed::Calibration(Box::new(serde_json::from_str(text)?)),
        None => Parsed::Report(Box::new(serde_json::from_str(text)?)),
    })
}

impl ReportView {
    /// The calibration a report restates.
    fn into_file(self, path: &Path) -> Result<CalibrationFile, SavedError> {
        let models = self.models.ok_or_else(|| {
            invalid(
                path,
                "models",
                Problem::Absent {
                    version: self.robocal_version.clone(),
                },
            )
        })?;
        Ok(CalibrationFile {
            schema_version: SCHEMA_VERSION,
            robocal_version: self.robocal_version,
            inputs: self.inputs,
            robot: self.robot,
            chain: self.chain,
            measurement: self.measurement,
            frames_estimated: self.frames.estimated,
            marker_numbers: self.frames.marker_numbers,
            models,
            parameters: self.parameters,
            covariance: self.covariance,
            sigma_hat: self.sigma_hat,
            quality: self.quality,
            outputs: self.outputs,
        })
    }
}

/// The keys of `text` (a calibration.json) that `file`, parsed from it,
/// does not hold: what this release would silently drop. Keys whose value
/// is null are not counted (an absent optional value).
fn unknown_keys(text: &str, file: &CalibrationFile) -> Vec<String> {
    fn walk(input: &serde_json::Value, known: &serde_json::Value, at: &str, out: &mut Vec<String>) {
        use serde_json::Value;
        match (input, known) {
            (Value::Object(a), Value::Object(b)) => {
                for (k, v) in a {
                    let path = if at.is_empty() {
                        k.clone()
                    } else {
                        format!("{at}.{k}")
                    };
                    match b.get(k) {
                        Some(w) => walk(v, w, &path, out),
                        None if v.is_null() => {}
                        None => out.push(path),
                    }
                }
            }
            (Value::Array(a), Value::Array(b)) => {
                for (k, (v, w)) in a.iter().zip(b).enumerate() {
                    walk(v, w, &format!("{at}[{k}]"), out);
                }
            }
            _ => {}
        }
    }
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let (Ok(input), Ok(known)) = (
        serde_json::from_str::<serde_json::Value>(text),
        serde_json::to_value(file),
    ) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    walk(&input, &known, "", &mut out);
    out
}

/// The joint limits of a saved calibration: ordered in its URDF joints, and
/// the same in both models.
fn check_limits(
    file: &CalibrationFile,
    nominal: &KinematicModel,
    calibrated: &KinematicModel,
) -> Result<(), (&'static str, Problem)> {
    let joints = &file.chain.urdf_joints;
    limits_ordered(joints).map_err(|p| ("chain.urdf_joints", p))?;
    limits_agree(nominal, joints).map_err(|p| ("models.nominal", p))?;
    limits_agree(calibrated, joints).map_err(|p| ("models.calibrated", p))
}

/// The chain's URDF joints' limits, each lower at most its upper.
fn limits_ordered(joints: &[robocal_model::tables::UrdfJointTable]) -> Result<(), Problem> {
    for j in joints {
        if let (Some(lower), Some(upper)) = (j.lower, j.upper) {
            if lower > upper {
                return Err(Problem::LimitsReversed {
                    joint: j.name.clone(),
                    lower,
                    upper,
                });
            }
        }
    }
    Ok(())
}

/// A model's joint limits against the chain's URDF joints': the same.
fn limits_agree(
    model: &KinematicModel,
    joints: &[robocal_model::tables::UrdfJointTable],
) -> Result<(), Problem> {
    for r in &model.rows {
        let Some(j) = joints.iter().find(|j| j.name == r.joint) else {
            continue;
        };
        let prismatic = j.kind == "prismatic";
        if prismatic != (r.kind == robocal_model::JointKind::Prismatic) {
            return Err(Problem::KindDiffers {
                joint: r.joint.clone(),
                urdf: j.kind.clone(),
            });
        }
        if (r.lower, r.upper) != (j.lower, j.upper) {
            return Err(Problem::LimitsDiffer {
                joint: r.joint.clone(),
                unit: match r.kind {
                    robocal_model::JointKind::Revolute => "rad",
                    robocal_model::JointKind::Prismatic => "m",
                },
                model: (r.lower, r.upper),
                urdf: (j.lower, j.upper),
            });
        }
    }
    Ok(())
}

fn invalid(path: &Path, key: &str, problem: Problem) -> SavedError {
    SavedError::Invalid {
        path: path.to_path_buf(),
        key: key.to_string(),
        problem: Box::new(problem),
    }
}

/// The first key where a report's calibration and a calibration.json
/// differ, if any (robocal's version, inputs and outputs aside: a report
/// names the same files).
fn first_difference(a: &CalibrationFile, b: &CalibrationFile) -> Option<&'static str> {
    let estimates = |f: &CalibrationFile| -> Vec<(String, u64, Option<u64>)> {
        f.parameters
            .iter()
            .map(|p| (p.id.clone(), p.estimate.to_bits(), p.std.map(f64::to_bits)))
            .collect()
    };
    [
        ("robot", a.robot == b.robot),
        ("chain", a.chain == b.chain),
        ("measurement", a.measurement == b.measurement),
        ("frames.estimated", a.frames_estimated == b.frames_estimated),
        (
            "frames.marker_numbers",
            a.marker_numbers == b.marker_numbers,
        ),
        ("models", a.models == b.models),
        ("parameters", estimates(a) == estimates(b)),
        ("covariance", a.covariance == b.covariance),
        ("quality", a.quality == b.quality),
    ]
    .into_iter()
    .find(|(_, same)| !same)
    .map(|(key, _)| key)
}

/// The covariance of a saved calibration, its ids read back as unknowns of
/// `model` with `markers` markers; an error names the key.
/// Most negative eigenvalue a saved covariance's correlation matrix may
/// have: rounding, in a matrix whose entries are at most 1.
pub const PSD_TOLERANCE: f64 = 1e-9;

/// A symmetric, finite covariance with non-negative variances checked for
/// negative directions: the eigenvalues of its correlation matrix (the
/// covariance scaled by its standard deviations; a zero variance leaves
/// its row and column zero) must be at least −[`PSD_TOLERANCE`].
fn positive_semi_definite(c: &CovarianceReport) -> Result<(), (&'static str, Problem)> {
    let p = c.ids.len();
    if p == 0 {
        return Ok(());
    }
    let s: Vec<f64> = (0..p).map(|i| c.matrix[i][i].sqrt()).collect();
    let rho = DMatrix::from_fn(p, p, |i, j| {
        if s[i] > 0.0 && s[j] > 0.0 {
            c.matrix[i][j] / (s[i] * s[j])
        } else if i == j || c.matrix[i][j] == 0.0 {
            0.0
        } else {
            // A covariance with a zero variance: no correlation can be
            // anything but 0; an infinite entry shows the contradiction.
            f64::INFINITY
        }
    });
    if rho.iter().any(|v| !v.is_finite()) {
        let (i, _) = (0..p)
            .flat_map(|i| (0..p).map(move |j| (i, j)))
            .find(|&(i, j)| !rho[(i, j)].is_finite())
            .unwrap_or((0, 0));
        return Err((
            "covariance.matrix",
            Problem::NotPositiveSemiDefinite {
                eigenvalue: f64::NEG_INFINITY,
                tolerance: PSD_TOLERANCE,
                id: c.ids[i].clone(),
            },
        ));
    }
    let eigen = nalgebra::SymmetricEigen::new(rho);
    let (k, &least) = eigen
        .eigenvalues
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .unwrap_or((0, &0.0));
    if least < -PSD_TOLERANCE {
        let v = eigen.eigenvectors.column(k);
        let heaviest = v.iamax();
        return Err((
            "covariance.matrix",
            Problem::NotPositiveSemiDefinite {
                eigenvalue: least,
                tolerance: PSD_TOLERANCE,
                id: c.ids[heaviest].clone(),
            },
        ));
    }
    Ok(())
}

fn covariance(
    c: &CovarianceReport,
    model: &KinematicModel,
    markers: usize,
) -> Result<Covariance, (&'static str, Problem)> {
    let p = c.ids.len();
    if c.matrix.len() != p || c.matrix.iter().any(|r| r.len() != p) {
        return Err(("covariance.matrix", Problem::Shape { ids: p }));
    }
    if c.matrix.iter().flatten().any(|v| !v.is_finite()) {
        return Err(("covariance.matrix", Problem::NotFinite));
    }
    for i in 0..p {
        if c.matrix[i][i] < 0.0 {
            return Err((
                "covariance.matrix",
                Problem::NegativeVariance {
                    id: c.ids[i].clone(),
                },
            ));
        }
        for j in 0..i {
            let (a, b) = (c.matrix[i][j], c.matrix[j][i]);
            let scale = (c.matrix[i][i] * c.matrix[j][j])
                .sqrt()
                .max(f64::MIN_POSITIVE);
            if (a - b).abs() > 1e-9 * scale {
                return Err((
                    "covariance.matrix",
                    Problem::NotSymmetric {
                        a: c.ids[i].clone(),
                        b: c.ids[j].clone(),
                        ab: a,
                        ba: b,
                    },
                ));
            }
        }
        if c.ids[..i].contains(&c.ids[i]) {
            return Err((
                "covariance.ids",
                Problem::Twice {
                    id: c.ids[i].clone(),
                },
            ));
        }
    }
    positive_semi_definite(c)?;
    let unknowns = c
        .ids
        .iter()
        .map(|id| Unknown::from_id(id, model))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| ("covariance.ids", Problem::UnknownId(e)))?;
    if let Some(u) = unknowns
        .iter()
        .find(|u| matches!(u, Unknown::Marker(k, _) if *k >= markers))
    {
        return Err(("covariance.ids", Problem::NoSuchMarker { id: u.id(model) }));
    }
    if !c.units.is_empty() {
        if c.units.len() != p {
            return Err(("covariance.units", Problem::Shape { ids: p }));
        }
        for ((u, unit), id) in unknowns.iter().zip(&c.units).zip(&c.ids) {
            if u.unit() != *unit {
                return Err((
                    "covariance.units",
                    Problem::WrongUnit {
                        id: id.clone(),
                        found: unit.as_str(),
                        expected: u.unit().as_str(),
                    },
                ));
            }
        }
    }
    Ok(Covariance {
        unknowns,
        matrix: DMatrix::from_fn(p, p, |i, j| c.matrix[i][j]),
    })
}

impl Saved {
    /// Reads the calibration of a run's folder, a calibration.json or a
    /// report.json (see the module documentation).
    ///
    /// The folder is read under its lock, after an interrupted write there
    /// is completed (robocal-outputs), so the files read are one run's.
    pub fn read(path: &Path) -> Result<Saved, SavedError> {
        let dir = if path.is_dir() {
            path.to_path_buf()
        } else {
            folder_of(path)
        };
        let _lock = robocal_outputs::Folder::new(&dir)
            .read_lock()
            .map_err(|cause| SavedError::Folder {
                dir: dir.clone(),
                cause,
            })?;
        Saved::read_unlocked(path)
    }

    fn read_unlocked(path: &Path) -> Result<Saved, SavedError> {
        if path.is_dir() {
            let calibration = path.join(CALIBRATION_FILE);
            if calibration.exists() {
                return Saved::read_file(&calibration);
            }
            let report = path.join(REPORT_FILE);
            if report.exists() {
                return Saved::read_file(&report);
            }
            return Err(SavedError::Empty {
                dir: path.to_path_buf(),
            });
        }
        Saved::read_file(path)
    }

    fn read_file(path: &Path) -> Result<Saved, SavedError> {
        let input = read_text(path, MAX_SAVED_BYTES, None)?;
        let not_json = |cause| SavedError::NotJson {
            path: path.to_path_buf(),
            cause,
        };
        match parse(&input.text).map_err(not_json)? {
            Parsed::Calibration(file) => {
                let keys = unknown_keys(&input.text, &file);
                if !keys.is_empty() {
                    let first = keys[0].clone();
                    return Err(invalid(path, &first, Problem::UnknownKeys { keys }));
                }
                let mut saved = Saved::from_file(*file, path, input.sha256)?;
                saved.check_report_beside()?;
                Ok(saved)
            }
            Parsed::Report(view) => {
                // The report of the calibration.json beside it: that is the
                // calibration, which the report must restate.
                let calibration = folder_of(path).join(CALIBRATION_FILE);
                if calibration.exists() && is_its_report(&calibration, path) {
                    let mut saved = Saved::read_file(&calibration)?;
                    if !saved.read.iter().any(|p| same_file(p, path)) {
                        saved.check_report(path, view.into_file(path)?)?;
                    }
                    return Ok(saved);
                }
                let mut saved = Saved::from_file(view.into_file(path)?, path, input.sha256)?;
                saved.findings.push(
                    FindingKind::ReadFromReport {
                        report: path.display().to_string(),
                    }
                    .into(),
                );
                Ok(saved)
            }
        }
    }

    /// The report.json a run wrote beside this calibration, if it is there,
    /// read and compared.
    fn check_report_beside(&mut self) -> Result<(), SavedError> {
        let name = self
            .file
            .outputs
            .as_ref()
            .map_or(REPORT_FILE, |o| o.report.as_str());
        let report = folder_of(&self.path).join(name);
        if !report.is_file() {
            return Ok(());
        }
        let input = read_text(&report, MAX_SAVED_BYTES, None)?;
        let damaged = |cause| SavedError::DamagedReport {
            report: report.clone(),
            calibration: self.path.clone(),
            cause,
        };
        let view: ReportView = serde_json::from_str(&input.text).map_err(damaged)?;
        let file = view.into_file(&report)?;
        self.check_report(&report, file)
    }

    fn check_report(&mut self, report: &Path, file: CalibrationFile) -> Result<(), SavedError> {
        if let Some(key) = first_difference(&file, &self.file) {
            return Err(SavedError::Disagree {
                report: report.to_path_buf(),
                calibration: self.path.clone(),
                key,
            });
        }
        self.read.push(report.to_path_buf());
        Ok(())
    }

    /// The calibration of `file` (read from `path`, whose bytes hash to
    /// `sha256`), every part checked.
    pub fn from_file(
        file: CalibrationFile,
        path: &Path,
        sha256: String,
    ) -> Result<Saved, SavedError> {
        let bad = |key: &str, problem: Problem| invalid(path, key, problem);
        if file.schema_version > SCHEMA_VERSION {
            return Err(SavedError::Newer {
                path: path.to_path_buf(),
                version: file.schema_version,
                supported: SCHEMA_VERSION,
            });
        }
        if file.schema_version == 0 {
            return Err(bad("schema_version", Problem::Version(0)));
        }
        let models = &file.models;
        let nominal = models
            .nominal
            .to_model()
            .map_err(|e| bad("models.nominal", e.into()))?;
        let calibrated = models
            .calibrated
            .to_model()
            .map_err(|e| bad("models.calibrated", e.into()))?;
        let names = |m: &KinematicModel| -> Vec<String> {
            m.joint_names().iter().map(|n| n.to_string()).collect()
        };
        if names(&nominal) != names(&calibrated) || names(&nominal) != file.chain.joints {
            return Err(bad(
                "models",
                Problem::ModelJoints {
                    nominal: names(&nominal),
                    calibrated: names(&calibrated),
                    chain: file.chain.joints.clone(),
                },
            ));
        }
        check_limits(&file, &nominal, &calibrated).map_err(|(key, p)| bad(key, p))?;
        let nominal_frames = models
            .nominal_frames
            .to_frames()
            .map_err(|e| bad("models.nominal_frames", e.into()))?;
        let calibrated_frames = models
            .calibrated_frames
            .to_frames()
            .map_err(|e| bad("models.calibrated_frames", e.into()))?;
        if calibrated_frames.markers.is_empty()
            || calibrated_frames.markers.len() != nominal_frames.markers.len()
        {
            return Err(bad("models.calibrated_frames.markers", Problem::Markers));
        }
        let covariance = file
            .covariance
            .as_ref()
            .map(|c| covariance(c, &calibrated, calibrated_frames.markers.len()))
            .transpose()
            .map_err(|(key, problem)| bad(key, problem))?;
        if file.chain.urdf_joints.is_empty() {
            return Err(bad(
                "chain.urdf_joints",
                Problem::Absent {
                    version: file.robocal_version.clone(),
                },
            ));
        }
        let urdf_text = chain_urdf(&file.robot, &file.chain.urdf_joints);
        let chain_error = |e: robocal_model::ModelError| bad("chain.urdf_joints", e.into());
        let tree = urdf::parse_str(&urdf_text).map_err(chain_error)?;
        let chain = SerialChain::from_tree(
            &tree,
            Some(&file.chain.base_link),
            Some(&file.chain.tip_link),
        )
        .map_err(chain_error)?;
        let moved: Vec<String> = chain.joint_names().iter().map(|n| n.to_string()).collect();
        if moved != file.chain.joints {
            return Err(bad(
                "chain.urdf_joints",
                Problem::ChainMoves {
                    found: moved,
                    expected: file.chain.joints.clone(),
                },
            ));
        }
        Ok(Saved {
            path: path.to_path_buf(),
            sha256,
            read: vec![path.to_path_buf()],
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
            file,
            findings: Vec::new(),
        })
    }

    /// What the calibration measured.
    pub fn kind(&self) -> MeasurementKind {
        self.file.measurement.kind
    }

    /// Why the run judged this calibration poor (its problems, joined), if
    /// it did.
    pub fn poor(&self) -> Option<String> {
        self.file.quality.why_poor()
    }

    /// The frame targets are given in by default: the measurement frame
    /// when the calibration estimated it, the base link frame otherwise.
    pub fn default_frame(&self) -> TargetFrame {
        if self.file.frames_estimated {
            TargetFrame::Measurement
        } else {
            TargetFrame::Base
        }
    }

    /// The files the run wrote beside it, by name, if it says.
    pub fn outputs(&self) -> Option<&Outputs> {
        self.file.outputs.as_ref()
    }
}

/// Whether `report` is the report of the run that wrote `calibration`
/// (beside it): the one its `outputs.report` names, else report.json. A
/// calibration.json that cannot be read names report.json, so that
/// reading that report refuses the damaged calibration beside it.
fn is_its_report(calibration: &Path, report: &Path) -> bool {
    #[derive(Deserialize)]
    struct Named {
        #[serde(default)]
        outputs: Option<Outputs>,
    }
    let own = read_text(calibration, MAX_SAVED_BYTES, None)
        .ok()
        .and_then(|input| serde_json::from_str::<Named>(&input.text).ok())
        .and_then(|named| named.outputs)
        .map_or_else(|| REPORT_FILE.to_string(), |o| o.report);
    report.file_name() == Some(std::ffi::OsStr::new(&own))
}

#[cfg(test)]
mod tests {
    use super::*;
    use robocal_solver::Unit;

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
        let mut angle = report(&["joint_1.theta"], vec![vec![1.0]]);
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
            // Symmetric, variances positive, but |ρ| = 2: a negative direction.
            (
                report(
                    &["joint_1.a", "joint_1.d"],
                    vec![vec![1.0, 2.0], vec![2.0, 1.0]],
                ),
                "not positive semi-definite: its correlation matrix has the eigenvalue -1.000e0",
            ),
            // A zero variance with a non-zero covariance.
            (
                report(
                    &["joint_1.a", "joint_1.d"],
                    vec![vec![0.0, 0.1], vec![0.1, 1.0]],
                ),
                "not positive semi-definite",
            ),
            (angle.clone(), "unit of joint_1.theta is m"),
        ];
        for (bad, word) in cases {
            let (_, problem) = covariance(&bad, &model, 1).unwrap_err();
            assert!(problem.to_string().contains(word), "{word}: {problem}");
        }
        angle.units = vec![Unit::Radian];
        assert!(covariance(&angle, &model, 1).is_ok());
        // Singular but semi-definite (ρ = 1, the rounding of a real fit): kept.
        let singular = report(
            &["joint_1.a", "joint_1.d"],
            vec![vec![4.0, 2.0], vec![2.0, 1.0]],
        );
        assert!(covariance(&singular, &model, 1).is_ok());
    }

    /// A saved PUMA calibration (nominal = calibrated) written to a folder.
    fn puma_file() -> CalibrationFile {
        let text = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/puma560.urdf"),
        )
        .unwrap();
        let tree = urdf::parse_str(&text).unwrap();
        let chain = SerialChain::from_tree(&tree, None, None).unwrap();
        let model = KinematicModel::from_chain(&chain);
        crate::fixtures::position_file(&tree, &chain, &model, &model, [0.05, 0.0, 0.1])
    }

    fn read_text_as_calibration(text: &str) -> Result<Saved, SavedError> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(CALIBRATION_FILE);
        std::fs::write(&path, text).unwrap();
        Saved::read(dir.path())
    }

    #[test]
    fn a_tampered_calibration_is_refused_naming_the_key_and_a_bom_is_accepted() {
        let file = puma_file();
        let text = file.to_json();
        assert!(read_text_as_calibration(&text).is_ok());
        // A byte-order mark, as some editors write it.
        assert!(read_text_as_calibration(&format!("\u{feff}{text}")).is_ok());
        let refused = |f: &dyn Fn(&mut serde_json::Value), words: &[&str]| {
            let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
            f(&mut v);
            let e = read_text_as_calibration(&v.to_string())
                .unwrap_err()
                .to_string();
            for w in words {
                assert!(e.contains(w), "'{w}' not in: {e}");
            }
        };
        refused(
            &|v| {
                v["extra"] = 1.into();
                v["models"]["surprise"] = serde_json::json!({"a": 1});
            },
            &["unknown key(s) extra, models.surprise"],
        );
        refused(
            &|v| {
                let j = &mut v["chain"]["urdf_joints"][1];
                let (lo, hi) = (j["lower"].clone(), j["upper"].clone());
                j["lower"] = hi;
                j["upper"] = lo;
            },
            &[
                "chain.urdf_joints",
                "joint 'joint_2': lower limit",
                "is above upper limit",
            ],
        );
        refused(
            &|v| v["models"]["calibrated"]["rows"][0]["upper"] = 1.0.into(),
            &[
                "models.calibrated",
                "joint 'joint_1'",
                "are not its URDF joint's",
                "rad",
            ],
        );
        refused(
            &|v| {
                let r = &mut v["models"]["nominal"]["rows"][2];
                let (lo, hi) = (r["lower"].clone(), r["upper"].clone());
                r["lower"] = hi;
                r["upper"] = lo;
            },
            &["models.nominal", "row 'joint_3'", "is above upper limit"],
        );
        refused(&|v| v["schema_version"] = 99.into(), &["99"]);
    }
}
