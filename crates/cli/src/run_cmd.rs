//! `robocal run`: the calibration a configuration file describes
//! (robocal-pipeline), its output files, and the summary.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::anyhow;
use robocal_outputs::{Folder, Origin};
use robocal_pipeline::common::names::{CALIBRATION_FILE, HTML_FILE, RESIDUALS_FILE, TIMING_FILE};
use robocal_pipeline::common::FORMATS;
use robocal_pipeline::report::{html, residuals, summary};
use robocal_pipeline::saved::records::Outputs;
use robocal_pipeline::{ConfigFile, Setup};

use crate::failure::{FailExt, Failure, POOR};
use crate::files;
use crate::progress::Bars;

/// Arguments of `robocal run`.
#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// Configuration file (YAML; see configs/README.md).
    config: PathBuf,
    /// Output folder (default: the config's output.dir, else `out/<config name>`).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Overwrite output files that robocal did not write (or that were changed since).
    #[arg(long)]
    force: bool,
    /// Accept a poor calibration (not converged, fit above the declared
    /// noise, validation much worse than predicted, compensation that makes
    /// the true robot worse): write its URDF and exit 0.
    #[arg(long)]
    allow_poor: bool,
    /// Print nothing on stdout (errors, warnings and notes still go to stderr; no progress bars).
    #[arg(long, short, conflicts_with = "json")]
    quiet: bool,
    /// Print the report (report.json's contents) on stdout instead of the summary.
    #[arg(long)]
    json: bool,
}

/// Where a run's files go: one folder, plain names inside it.
struct OutputPaths {
    dir: PathBuf,
    report: String,
    calibration: String,
    urdf: String,
    residuals: String,
    timing: String,
    html: String,
    exports: Vec<String>,
}

impl OutputPaths {
    fn new(args: &RunArgs, setup: &Setup) -> OutputPaths {
        let dir = match (&args.out, &setup.output.dir) {
            (Some(d), _) => d.clone(),
            (None, Some(d)) => setup.config_dir.join(d),
            (None, None) => PathBuf::from("out").join(
                args.config
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_else(|| "run".into()),
            ),
        };
        OutputPaths {
            dir,
            report: setup.report_name(),
            calibration: CALIBRATION_FILE.into(),
            urdf: setup.urdf_name(),
            residuals: RESIDUALS_FILE.into(),
            timing: TIMING_FILE.into(),
            html: HTML_FILE.into(),
            exports: setup
                .formats
                .iter()
                .flat_map(|f| f.files())
                .map(|n| n.to_string())
                .collect(),
        }
    }

    fn names(&self) -> Vec<&str> {
        let mut names = vec![
            self.urdf.as_str(),
            &self.report,
            &self.calibration,
            &self.residuals,
            &self.timing,
            &self.html,
        ];
        names.extend(self.exports.iter().map(String::as_str));
        names
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// The folder, ready before any computation (see
    /// [`files::ready_folder`]).
    fn ready(&self, setup: &Setup, force: bool) -> Result<Folder, Failure> {
        let inputs = setup.input_paths();
        let inputs: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
        files::ready_folder(&self.dir, &self.names(), &inputs, force, "--out")
    }

    /// The names the report and the saved calibration list.
    fn outputs(&self, accepted: bool, exports: Vec<String>) -> Outputs {
        Outputs {
            report: self.report.clone(),
            calibrated_urdf: accepted.then(|| self.urdf.clone()),
            residuals: self.residuals.clone(),
            timing: self.timing.clone(),
            html: Some(self.html.clone()),
            exports: if accepted { exports } else { Vec::new() },
            calibration: Some(self.calibration.clone()),
        }
    }
}

/// Runs `robocal run`.
pub fn run(args: &RunArgs) -> Result<(), Failure> {
    let t0 = Instant::now();
    let setup = Setup::new(ConfigFile::read(&args.config)?)?;
    let paths = OutputPaths::new(args, &setup);
    let folder = paths.ready(&setup, args.force)?;
    let bars = Bars::on_stderr(args.quiet);
    let run = robocal_pipeline::run_setup(setup, &bars)?;
    let accepted = run.problems.is_empty() || args.allow_poor;
    // Names, not paths: the report is the same from any working folder.
    let outputs = paths.outputs(
        accepted,
        run.exports.files.iter().map(|(n, _)| n.clone()).collect(),
    );
    let mut report = run.report.clone();
    report.outputs = Some(outputs.clone());
    let mut calibration = run.calibration.clone();
    calibration.outputs = Some(outputs);
    let t1 = Instant::now();
    let written = outputs_of(&run, &paths, &report, &calibration, accepted, t0, t1);
    // Exports of an earlier run that this one does not write are withdrawn:
    // they would describe another calibration.
    let mut withdraw: Vec<String> = FORMATS
        .iter()
        .flat_map(|f| f.files())
        .map(|n| n.to_string())
        .filter(|n| !written.iter().any(|(o, _)| o == n))
        .collect();
    if !accepted {
        withdraw.push(paths.urdf.clone());
    }
    let inputs = run.setup.input_paths();
    let removed = commit(&folder, &paths, &written, withdraw, &inputs, args.force)?;
    let mut findings = report.findings.clone();
    findings.extend(run.exports.findings.iter().cloned());
    if args.json || args.quiet {
        // The summary carries the findings; without it they go to stderr,
        // with the files this run removed.
        files::print_findings(&findings);
        for name in &removed {
            eprintln!(
                "note: removed {} (from the folder's previous calibration, superseded by this one)",
                paths.path(name).display()
            );
        }
    }
    if args.json {
        print!("{}", report.to_json());
    } else if !args.quiet {
        print!("{}", summary::render(&report));
        for f in &run.exports.findings {
            println!("{f}");
        }
        println!(
            "\ntiming: identification {:.3} s",
            run.outcome.timing.identify_s
        );
        for (name, _) in &written {
            println!("wrote {}", paths.path(name).display());
        }
        for name in &removed {
            println!(
                "removed {} (from the folder's previous calibration, superseded by this one)",
                paths.path(name).display()
            );
        }
    }
    verdict(args, &run, &paths)
}

/// Commits the run's files as one transaction. Every file is recorded as
/// derived from the new calibration.json; what robocal wrote here from an
/// earlier calibration (another configuration's report, an export, a page
/// or a compensated program) is withdrawn with it, so the folder never
/// holds files of two calibrations.
fn commit(
    folder: &Folder,
    paths: &OutputPaths,
    written: &[(String, Vec<u8>)],
    mut withdraw: Vec<String>,
    inputs: &[PathBuf],
    force: bool,
) -> Result<Vec<String>, Failure> {
    let sha = written
        .iter()
        .find(|(n, _)| *n == paths.calibration)
        .map(|(_, b)| robocal_outputs::content_hash(b))
        .unwrap_or_default();
    let txn = folder.begin().input()?;
    for (name, origin) in txn.origins() {
        let stale = origin.calibration_sha256.is_some_and(|c| c != sha);
        let input = inputs
            .iter()
            .any(|i| files::would_replace(&paths.path(&name), i));
        if stale && !input && !written.iter().any(|(n, _)| *n == name) && !withdraw.contains(&name)
        {
            withdraw.push(name);
        }
    }
    txn.write(written, &withdraw, force, &Origin::derived("run", &sha))
        .input()
}

/// The files a run writes: the calibrated URDF and the exports when the
/// calibration is accepted, the report, the saved calibration, residuals,
/// page and timings always.
fn outputs_of(
    run: &robocal_pipeline::Run,
    paths: &OutputPaths,
    report: &robocal_pipeline::Report,
    calibration: &robocal_pipeline::CalibrationFile,
    accepted: bool,
    t0: Instant,
    t1: Instant,
) -> Vec<(String, Vec<u8>)> {
    // The readings' predictions once, for residuals.csv and the page.
    let rows = residuals::rows(&run.setup, &run.outcome);
    let residuals = residuals::csv(&rows).into_bytes();
    let page = html::render(report, &rows).into_bytes();
    let mut out = Vec::new();
    if accepted {
        out.push((paths.urdf.clone(), run.calibrated_urdf.clone().into_bytes()));
    }
    out.push((paths.report.clone(), report.to_json().into_bytes()));
    out.push((
        paths.calibration.clone(),
        calibration.to_json().into_bytes(),
    ));
    out.push((paths.residuals.clone(), residuals));
    out.push((paths.html.clone(), page));
    // Every stage, then everything but the writing itself (which holds
    // this file).
    let mut timing = serde_json::to_value(run.outcome.timing).unwrap_or_default();
    timing["export_s"] = run.export_s.into();
    timing["format_s"] = t1.elapsed().as_secs_f64().into();
    timing["total_s"] = t0.elapsed().as_secs_f64().into();
    out.push((paths.timing.clone(), format!("{timing:#}\n").into_bytes()));
    if accepted {
        for (name, text) in &run.exports.files {
            out.push((name.clone(), text.clone().into_bytes()));
        }
    }
    out
}

/// Exit 0 for a good calibration (or a poor one accepted), 3 for a poor one.
fn verdict(
    args: &RunArgs,
    run: &robocal_pipeline::Run,
    paths: &OutputPaths,
) -> Result<(), Failure> {
    if run.problems.is_empty() {
        return Ok(());
    }
    let list: String = run.problems.iter().map(|p| format!("\n  - {p}")).collect();
    if args.allow_poor {
        eprintln!("warning: poor calibration, accepted by --allow-poor:{list}");
        return Ok(());
    }
    Err(Failure {
        code: POOR,
        error: anyhow!(
            "{}: poor calibration, so {} was not written:{list}\n\
             {} says more; --allow-poor accepts the calibration and writes the URDF",
            args.config.display(),
            paths.path(&paths.urdf).display(),
            paths.path(&paths.report).display()
        ),
    })
}
