//! `robocal report`: report.html again, from a saved report.json (named, or
//! in a run's folder) and the residuals.csv beside it.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context};
use robocal_pipeline::common::input::read_text;
use robocal_pipeline::common::names::{
    CALIBRATION_FILE, HTML_FILE, MAX_RESIDUALS_BYTES, MAX_SAVED_BYTES, REPORT_FILE, RESIDUALS_FILE,
};
use robocal_pipeline::report::{html, residuals};
use robocal_pipeline::{Report, Saved};

use crate::failure::{FailExt, Failure};
use crate::files;

/// Arguments of `robocal report`.
#[derive(clap::Args, Debug)]
pub struct ReportArgs {
    /// A run's folder, or a report.json written by `robocal run` (its
    /// residuals.csv beside it).
    #[arg(value_name = "DIR|REPORT.json")]
    report: PathBuf,
    /// The page to write (default: report.html beside the report).
    #[arg(long, short = 'o', value_name = "FILE.html")]
    out: Option<PathBuf>,
    /// Overwrite an output file that robocal did not write (or that was changed since).
    #[arg(long)]
    force: bool,
}

/// A file's text, size-limited (`max` bytes) and UTF-8 checked (the run's
/// own reader).
fn read(path: &Path, max: u64) -> Result<String, Failure> {
    Ok(read_text(path, max, None)?.text)
}

/// The report.json of a run's folder: the name its calibration.json
/// records (`outputs.report`), else report.json.
fn report_in(dir: &Path) -> Result<PathBuf, Failure> {
    let calibration = dir.join(CALIBRATION_FILE);
    let name = match std::fs::read(&calibration) {
        Ok(bytes) => serde_json::from_slice::<serde_json::Value>(&bytes)
            .ok()
            .and_then(|v| v["outputs"]["report"].as_str().map(String::from))
            .filter(|n| robocal_outputs::check_name(n).is_ok())
            .unwrap_or_else(|| REPORT_FILE.to_string()),
        Err(_) => REPORT_FILE.to_string(),
    };
    let path = dir.join(name);
    if !path.is_file() {
        return Err(Failure::input(anyhow!(
            "{}: a folder without {}; robocal report takes a run's folder or its report.json",
            dir.display(),
            path.file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
        )));
    }
    Ok(path)
}

/// `out` is not one of the run's other outputs in its folder: those are
/// robocal's too, and never get an HTML page written over them.
fn not_a_run_output(report: &Report, out: &Path, dir: &Path) -> Result<(), Failure> {
    // The run's other outputs are robocal's too: never an HTML page over them.
    if let Some(o) = &report.outputs {
        let others = [
            Some(&o.report),
            o.calibrated_urdf.as_ref(),
            Some(&o.residuals),
            Some(&o.timing),
        ];
        let same_dir = |p: &Path| {
            let parent = match p.parent() {
                Some(d) if !d.as_os_str().is_empty() => d,
                _ => Path::new("."),
            };
            files::same_file(parent, dir)
        };
        if same_dir(out)
            && others
                .iter()
                .flatten()
                .any(|n| out.file_name() == Some(std::ffi::OsStr::new(n.as_str())))
        {
            return Err(Failure::input(anyhow!(
                "{}: that is one of the run's own outputs, not its page; choose another -o",
                out.display()
            )));
        }
    }
    Ok(())
}

/// The calibration the page comes from, as (file, sha256): the
/// calibration.json beside the report, else the report itself (a run
/// before calibration.json). Where the folder's manifest records what the
/// report and the residuals were derived from, both must be that
/// calibration: the folder then holds one run's files.
fn calibration_of(
    dir: &Path,
    report: &Path,
    residuals: &Path,
    report_text: &str,
) -> Result<(PathBuf, String), Failure> {
    let folder = robocal_outputs::Folder::new(dir);
    let beside = dir.join(CALIBRATION_FILE);
    let source = if beside.is_file() {
        // The calibration's own report, read with it and compared key by
        // key (a report.json of another run is refused, naming the key).
        let saved = Saved::read(report)?;
        if !files::same_file(&saved.path, &beside) {
            return Err(Failure::input(anyhow!(
                "{} is not the report of {} beside it (that one is {}): the page would describe another calibration; render it from a folder of its own",
                report.display(),
                beside.display(),
                saved
                    .outputs()
                    .map_or(REPORT_FILE, |o| o.report.as_str())
            )));
        }
        (beside, saved.sha256)
    } else {
        (
            report.to_path_buf(),
            robocal_outputs::content_hash(report_text.as_bytes()),
        )
    };
    for file in [report, residuals] {
        let name = file
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let from = folder.origin(&name).and_then(|o| o.calibration_sha256);
        if from.is_some_and(|h| h != source.1) {
            return Err(Failure::input(anyhow!(
                "{} was written from another calibration than {}: the folder holds files of two runs; run the calibration again",
                file.display(),
                source.0.display()
            )));
        }
    }
    Ok(source)
}

/// Runs `robocal report`.
pub fn run(args: &ReportArgs) -> Result<(), Failure> {
    let report_path = if args.report.is_dir() {
        report_in(&args.report)?
    } else {
        args.report.clone()
    };
    let dir = files::folder_of(&report_path);
    // Read under the folder's lock, after an interrupted write is
    // completed: the report, its residuals and calibration are one run's.
    let lock = robocal_outputs::Folder::new(&dir).read_lock().input()?;
    let raw = read(&report_path, MAX_SAVED_BYTES)?;
    // A byte-order mark is no JSON; the other readers leave it out too.
    let text = raw.strip_prefix('\u{feff}').unwrap_or(&raw);
    let report: Report = serde_json::from_str(text)
        .with_context(|| format!("{}: not a robocal report.json", report_path.display()))
        .input()?;
    let residuals_name = report
        .outputs
        .as_ref()
        .map_or(RESIDUALS_FILE.to_string(), |o| o.residuals.clone());
    robocal_outputs::check_name(&residuals_name)
        .map_err(|e| anyhow!("{}: outputs.residuals: {e}", report_path.display()))
        .input()?;
    let residuals_path = dir.join(&residuals_name);
    if !residuals_path.exists() {
        return Err(Failure::input(anyhow!(
            "{}: the page is drawn from the report and its {residuals_name}, which must sit beside it ({} is missing); copy it there, or run the calibration again",
            report_path.display(),
            residuals_path.display()
        )));
    }
    let rows = residuals::parse(&read(&residuals_path, MAX_RESIDUALS_BYTES)?)
        .map_err(|e| anyhow!("{}: {e}", residuals_path.display()))
        .input()?;
    // The residuals must be this report's: as many readings in each set.
    let count = |set| rows.iter().filter(|r| r.set == set).count();
    let fit = count(residuals::Set::Fit);
    let validation = count(residuals::Set::Validation);
    let expected = report.validation.as_ref().map_or(0, |v| v.readings);
    let sq: f64 = rows
        .iter()
        .filter(|r| r.set == residuals::Set::Fit)
        .map(|r| r.error_after().powi(2))
        .sum();
    let rms = (sq / fit.max(1) as f64).sqrt();
    let reported = report.fit.rms_after_m;
    let same_rms = (rms - reported).abs() <= 1e-6 * rms.max(reported) + 1e-15;
    if !same_rms && fit == report.fit.readings {
        return Err(Failure::input(anyhow!(
            "{}: its fit readings' RMS after calibration is {:.6} mm, but {} reports {:.6} mm: they are not from the same run",
            residuals_path.display(),
            rms * 1e3,
            report_path.display(),
            reported * 1e3
        )));
    }
    if fit != report.fit.readings || validation != expected {
        return Err(Failure::input(anyhow!(
            "{} has {fit} fit and {validation} validation readings, but {} reports {} and {expected}: they are not from the same run",
            residuals_path.display(),
            report_path.display(),
            report.fit.readings
        )));
    }
    let source = calibration_of(&dir, &report_path, &residuals_path, &raw)?;
    drop(lock);
    let page = html::render(&report, &rows);
    let out = match &args.out {
        Some(o) => o.clone(),
        None => {
            let name = report
                .outputs
                .as_ref()
                .and_then(|o| o.html.clone())
                .unwrap_or_else(|| HTML_FILE.into());
            robocal_outputs::check_name(&name)
                .map_err(|e| anyhow!("{}: outputs.html: {e}", report_path.display()))
                .input()?;
            dir.join(name)
        }
    };
    not_a_run_output(&report, &out, &dir)?;
    if out.extension().and_then(|e| e.to_str()) != Some("html") {
        return Err(Failure::input(anyhow!(
            "{}: the page is written to a .html file",
            out.display()
        )));
    }
    files::write_one(
        &out,
        page.into_bytes(),
        &[&report_path, &residuals_path],
        args.force,
        "report",
        (&source.0, &source.1),
    )?;
    println!("wrote {}", out.display());
    Ok(())
}
