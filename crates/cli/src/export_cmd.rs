//! `robocal export`: a saved calibration in the forms other tools read
//! (robocal-pipeline's `exports`), each checked before it is written.

use std::path::{Path, PathBuf};

use anyhow::anyhow;
use robocal_pipeline::common::{Format, FORMATS};
use robocal_pipeline::tools::exports::{export, Exportable};
use robocal_pipeline::Saved;

use crate::failure::{Failure, CALIBRATION_FAILED};
use crate::files;

/// Arguments of `robocal export`.
#[derive(clap::Args, Debug)]
pub struct ExportArgs {
    /// The calibration: a run's output folder, its calibration.json, or its report.json.
    calibration: PathBuf,
    /// What to write: dh (DH table as YAML, JSON, CSV), joint-origins (YAML for xacro), ur-kinematics (UR's kinematics YAML); repeat or separate by commas.
    #[arg(
        long,
        short,
        value_name = "FORMAT",
        value_delimiter = ',',
        required = true
    )]
    format: Vec<String>,
    /// Output folder (default: the calibration's folder).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Export a calibration its run judged poor.
    #[arg(long)]
    allow_poor: bool,
    /// Overwrite output files that robocal did not write (or that were changed since).
    #[arg(long)]
    force: bool,
}

/// Runs `robocal export`.
pub fn run(args: &ExportArgs) -> Result<(), Failure> {
    let mut formats: Vec<Format> = Vec::new();
    for name in &args.format {
        let f = Format::parse(name).ok_or_else(|| {
            Failure::input(anyhow!(
                "--format {name}: unknown (known: {})",
                FORMATS.map(Format::as_str).join(", ")
            ))
        })?;
        if !formats.contains(&f) {
            formats.push(f);
        }
    }
    let saved = Saved::read(&args.calibration)?;
    files::refuse_poor(&saved, args.allow_poor)?;
    let exportable = Exportable {
        tree: &saved.tree,
        chain: &saved.chain,
        nominal: &saved.nominal.model,
        calibrated: &saved.calibrated.model,
    };
    let mut outputs = Vec::new();
    let mut findings = saved.findings.clone();
    for &f in &formats {
        let written = export(&exportable, f).map_err(|e| {
            let error = anyhow!("{}: {}: {e}", saved.path.display(), f.as_str());
            if e.is_bad_request() {
                Failure::input(error)
            } else {
                Failure {
                    code: CALIBRATION_FAILED,
                    error,
                }
            }
        })?;
        outputs.extend(written.files.into_iter().map(|(n, t)| (n, t.into_bytes())));
        findings.extend(written.findings);
    }
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| files::folder_of(&saved.path));
    let inputs: Vec<&Path> = saved.read.iter().map(PathBuf::as_path).collect();
    files::write_derived(
        &dir,
        &outputs,
        &inputs,
        args.force,
        ("export", "--out"),
        (&saved.path, &saved.sha256),
    )?;
    files::print_findings(&findings);
    for (name, _) in &outputs {
        println!("wrote {}", dir.join(name).display());
    }
    Ok(())
}
