//! report.html again, from a saved report.json (named, or in a run's
//! folder) and the residuals.csv beside it, read under the folder's lock
//! and checked to be one run's: the report against the calibration.json
//! beside it (key by key), the residuals against the report (readings per
//! set and the fit RMS), and the manifest's record of what each came from.

use std::path::{Path, PathBuf};

use robocal_common::names::{
    CALIBRATION_FILE, HTML_FILE, MAX_RESIDUALS_BYTES, MAX_SAVED_BYTES, REPORT_FILE, RESIDUALS_FILE,
};
use robocal_common::{folder_of, read_text, same_file, InputError};
use robocal_outputs::{check_name, content_hash, Folder};
use robocal_saved::{Saved, SavedError};

use crate::{html, residuals, Report};

/// Why the page cannot be drawn again.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AgainError {
    /// A folder without its report.
    #[error("{}: a folder without {name}; robocal report takes a run's folder or its report.json", dir.display())]
    NoReport {
        /// The folder.
        dir: PathBuf,
        /// The report's name.
        name: String,
    },
    /// A file that cannot be read.
    #[error(transparent)]
    Input(#[from] InputError),
    /// The folder's lock or an interrupted write.
    #[error(transparent)]
    Folder(#[from] Box<robocal_outputs::Error>),
    /// The calibration beside the report.
    #[error(transparent)]
    Saved(#[from] SavedError),
    /// Not a report.json.
    #[error("{}: not a robocal report.json: {cause}", path.display())]
    NotJson {
        /// The file.
        path: PathBuf,
        /// The parser's explanation.
        cause: serde_json::Error,
    },
    /// An output name the report records that is no plain file name.
    #[error("{}: outputs.{key}: {cause}", report.display())]
    BadName {
        /// The report.
        report: PathBuf,
        /// `residuals` or `html`.
        key: &'static str,
        /// Why.
        cause: Box<robocal_outputs::Error>,
    },
    /// No residuals.csv beside the report.
    #[error("{}: the page is drawn from the report and its {name}, which must sit beside it ({} is missing); copy it there, or run the calibration again", report.display(), residuals.display())]
    NoResiduals {
        /// The report.
        report: PathBuf,
        /// The residuals' name.
        name: String,
        /// Where they should be.
        residuals: PathBuf,
    },
    /// A residuals.csv that cannot be read.
    #[error("{}: {cause}", path.display())]
    Residuals {
        /// The file.
        path: PathBuf,
        /// Why.
        cause: robocal_solver::TableError,
    },
    /// Residuals of another run: other counts.
    #[error("{} has {fit} fit and {validation} validation readings, but {} reports {expected_fit} and {expected_validation}: they are not from the same run", residuals.display(), report.display())]
    Counts {
        /// The residuals.
        residuals: PathBuf,
        /// The report.
        report: PathBuf,
        /// Fit readings in the residuals.
        fit: usize,
        /// Validation readings in the residuals.
        validation: usize,
        /// Fit readings the report counts.
        expected_fit: usize,
        /// Validation readings the report counts.
        expected_validation: usize,
    },
    /// Residuals of another run: another fit RMS.
    #[error("{}: its fit readings' RMS after calibration is {:.6} mm, but {} reports {:.6} mm: they are not from the same run", residuals.display(), rms_m * 1e3, report.display(), reported_m * 1e3)]
    Rms {
        /// The residuals.
        residuals: PathBuf,
        /// The report.
        report: PathBuf,
        /// Their fit RMS, m.
        rms_m: f64,
        /// The report's, m.
        reported_m: f64,
    },
    /// A report that is not the calibration's beside it.
    #[error("{} is not the report of {} beside it (that one is {its}): the page would describe another calibration; render it from a folder of its own", report.display(), calibration.display())]
    NotItsReport {
        /// The report.
        report: PathBuf,
        /// The calibration.
        calibration: PathBuf,
        /// The calibration's report.
        its: String,
    },
    /// A file the manifest records as derived from another calibration.
    #[error("{} was written from another calibration than {}: the folder holds files of two runs; run the calibration again", file.display(), calibration.display())]
    OtherRun {
        /// The file.
        file: PathBuf,
        /// The calibration.
        calibration: PathBuf,
    },
    /// A page aimed at one of the run's other outputs.
    #[error("{}: that is one of the run's own outputs, not its page; choose another -o", out.display())]
    RunOutput {
        /// The page asked for.
        out: PathBuf,
    },
    /// A page whose name does not end in .html.
    #[error("{}: the page is written to a .html file", out.display())]
    NotHtml {
        /// The page asked for.
        out: PathBuf,
    },
}

/// The page, where it goes, and what it was drawn from.
#[derive(Clone, Debug)]
pub struct Again {
    /// report.html's text.
    pub html: String,
    /// Where it goes.
    pub out: PathBuf,
    /// The report and residuals read.
    pub read: [PathBuf; 2],
    /// The calibration it describes (calibration.json, else the report)
    /// and the sha256 of its bytes.
    pub source: (PathBuf, String),
}

/// The report.json of a run's folder: the name its calibration.json
/// records (`outputs.report`), else report.json.
fn report_in(dir: &Path) -> Result<PathBuf, AgainError> {
    let name = std::fs::read(dir.join(CALIBRATION_FILE))
        .ok()
        .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
        .and_then(|v| v["outputs"]["report"].as_str().map(String::from))
        .filter(|n| check_name(n).is_ok())
        .unwrap_or_else(|| REPORT_FILE.to_string());
    let path = dir.join(&name);
    if !path.is_file() {
        return Err(AgainError::NoReport {
            dir: dir.to_path_buf(),
            name,
        });
    }
    Ok(path)
}

/// The page again for `given` (a run's folder or a report.json), written
/// to `out` (default: the report's own page beside it).
pub fn again(given: &Path, out: Option<&Path>) -> Result<Again, AgainError> {
    let report_path = if given.is_dir() {
        report_in(given)?
    } else {
        given.to_path_buf()
    };
    let dir = folder_of(&report_path);
    // Read under the folder's lock, after an interrupted write is
    // completed: the report, its residuals and calibration are one run's.
    let lock = Folder::new(&dir).read_lock().map_err(Box::new)?;
    let raw = read_text(&report_path, MAX_SAVED_BYTES, None)?.text;
    // A byte-order mark is no JSON; the other readers leave it out too.
    let text = raw.strip_prefix('\u{feff}').unwrap_or(&raw);
    let report: Report = serde_json::from_str(text).map_err(|cause| AgainError::NotJson {
        path: report_path.clone(),
        cause,
    })?;
    let name = |key, n: Option<&String>, default: &str| {
        let n = n.cloned().unwrap_or_else(|| default.to_string());
        check_name(&n)
            .map(|()| n)
            .map_err(|cause| AgainError::BadName {
                report: report_path.clone(),
                key,
                cause: Box::new(cause),
            })
    };
    let o = report.outputs.as_ref();
    let residuals_name = name("residuals", o.map(|o| &o.residuals), RESIDUALS_FILE)?;
    let residuals_path = dir.join(&residuals_name);
    if !residuals_path.exists() {
        return Err(AgainError::NoResiduals {
            report: report_path,
            name: residuals_name,
            residuals: residuals_path,
        });
    }
    let rows = residuals::parse(&read_text(&residuals_path, MAX_RESIDUALS_BYTES, None)?.text)
        .map_err(|cause| AgainError::Residuals {
            path: residuals_path.clone(),
            cause,
        })?;
    check_residuals(&report, &rows, &report_path, &residuals_path)?;
    let source = calibration_of(&dir, &report_path, &residuals_path, &raw)?;
    drop(lock);
    let out = match out {
        Some(o) => o.to_path_buf(),
        None => dir.join(name("html", o.and_then(|o| o.html.as_ref()), HTML_FILE)?),
    };
    not_a_run_output(&report, &out, &dir)?;
    if out.extension().and_then(|e| e.to_str()) != Some("html") {
        return Err(AgainError::NotHtml { out });
    }
    Ok(Again {
        html: html::render(&report, &rows),
        out,
        read: [report_path, residuals_path],
        source,
    })
}

/// The residuals are the report's: as many readings in each set, and the
/// same fit RMS after calibration (relative 1e-6).
fn check_residuals(
    report: &Report,
    rows: &[residuals::Residual],
    report_path: &Path,
    residuals_path: &Path,
) -> Result<(), AgainError> {
    let fit_rows = || rows.iter().filter(|r| r.set == residuals::Set::Fit);
    let fit = fit_rows().count();
    let validation = rows.len() - fit;
    let expected_validation = report.validation.as_ref().map_or(0, |v| v.readings);
    if fit != report.fit.readings || validation != expected_validation {
        return Err(AgainError::Counts {
            residuals: residuals_path.to_path_buf(),
            report: report_path.to_path_buf(),
            fit,
            validation,
            expected_fit: report.fit.readings,
            expected_validation,
        });
    }
    let sq: f64 = fit_rows().map(|r| r.error_after().powi(2)).sum();
    let rms_m = (sq / fit.max(1) as f64).sqrt();
    let reported_m = report.fit.rms_after_m;
    if (rms_m - reported_m).abs() > 1e-6 * rms_m.max(reported_m) + 1e-15 {
        return Err(AgainError::Rms {
            residuals: residuals_path.to_path_buf(),
            report: report_path.to_path_buf(),
            rms_m,
            reported_m,
        });
    }
    Ok(())
}

/// `out` is not one of the run's other outputs in its folder: those are
/// robocal's too, and never get an HTML page written over them.
fn not_a_run_output(report: &Report, out: &Path, dir: &Path) -> Result<(), AgainError> {
    let Some(o) = &report.outputs else {
        return Ok(());
    };
    let others = [
        Some(&o.report),
        o.calibrated_urdf.as_ref(),
        Some(&o.residuals),
        Some(&o.timing),
    ];
    let named = others
        .iter()
        .flatten()
        .any(|n| out.file_name() == Some(std::ffi::OsStr::new(n.as_str())));
    if named && same_file(&folder_of(out), dir) {
        return Err(AgainError::RunOutput {
            out: out.to_path_buf(),
        });
    }
    Ok(())
}

/// The calibration the page comes from, as (file, sha256): the
/// calibration.json beside the report (which must be its report, agreeing
/// key by key), else the report itself (a run before calibration.json).
/// Where the folder's manifest records what the report and the residuals
/// were derived from, both must be that calibration.
fn calibration_of(
    dir: &Path,
    report: &Path,
    residuals: &Path,
    report_text: &str,
) -> Result<(PathBuf, String), AgainError> {
    let folder = Folder::new(dir);
    let beside = dir.join(CALIBRATION_FILE);
    let source = if beside.is_file() {
        let saved = Saved::read(report)?;
        if !same_file(&saved.path, &beside) {
            return Err(AgainError::NotItsReport {
                report: report.to_path_buf(),
                calibration: beside,
                its: saved
                    .outputs()
                    .map_or(REPORT_FILE, |o| o.report.as_str())
                    .to_string(),
            });
        }
        (beside, saved.sha256)
    } else {
        (report.to_path_buf(), content_hash(report_text.as_bytes()))
    };
    for file in [report, residuals] {
        let name = file
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let from = folder.origin(&name).and_then(|o| o.calibration_sha256);
        if from.is_some_and(|h| h != source.1) {
            return Err(AgainError::OtherRun {
                file: file.to_path_buf(),
                calibration: source.0,
            });
        }
    }
    Ok(source)
}
