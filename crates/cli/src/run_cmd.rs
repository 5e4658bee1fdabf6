//! `robocal run`: the calibration a configuration file describes
//! (robocal-pipeline), its output files, and the summary.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::anyhow;
use robocal_pipeline::exports::FORMATS;
use robocal_pipeline::plan::{HTML_FILE, RESIDUALS_FILE, TIMING_FILE};
use robocal_pipeline::report::Outputs;
use robocal_pipeline::{summary, ConfigFile, RunPlan};

use robocal_outputs::Folder;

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
    folder: Folder,
    report: String,
    urdf: String,
    residuals: String,
    timing: String,
    html: String,
    exports: Vec<String>,
}

impl OutputPaths {
    fn new(args: &RunArgs, plan: &RunPlan) -> OutputPaths {
        let dir = match (&args.out, &plan.output.dir) {
            (Some(d), _) => d.clone(),
            (None, Some(d)) => plan.config_dir.join(d),
            (None, None) => PathBuf::from("out").join(
                args.config
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_else(|| "run".into()),
            ),
        };
        OutputPaths {
            folder: Folder::new(&dir),
            report: plan.report_name(),
            urdf: plan.urdf_name(),
            residuals: RESIDUALS_FILE.into(),
            timing: TIMING_FILE.into(),
            html: HTML_FILE.into(),
            exports: plan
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
            &self.residuals,
            &self.timing,
            &self.html,
        ];
        names.extend(self.exports.iter().map(String::as_str));
        names
    }

    fn path(&self, name: &str) -> PathBuf {
        self.folder.dir().join(name)
    }

    /// Fails before any computation if an output is in the way; first
    /// completes a write that a killed run left in the folder.
    fn check(&self, plan: &RunPlan, force: bool) -> Result<(), Failure> {
        let dir = self.folder.dir();
        let inputs = plan.input_paths();
        if dir.exists() && !dir.is_dir() {
            let what = if inputs.iter().any(|i| files::same_file(i, dir)) {
                "an input file"
            } else {
                "a file"
            };
            return Err(Failure::input(anyhow!(
                "the output folder {} is {what}, not a folder; choose another --out",
                dir.display()
            )));
        }
        let outputs: Vec<PathBuf> = self.names().iter().map(|n| self.path(n)).collect();
        let outputs: Vec<&Path> = outputs.iter().map(PathBuf::as_path).collect();
        let inputs: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
        files::check_not_inputs(&outputs, &inputs).input()?;
        self.folder.recover().input()?;
        self.folder.check(&self.names(), force).input()
    }
}

/// Runs `robocal run`.
pub fn run(args: &RunArgs) -> Result<(), Failure> {
    let t0 = Instant::now();
    let plan = RunPlan::new(ConfigFile::read(&args.config)?)?;
    let paths = OutputPaths::new(args, &plan);
    paths.check(&plan, args.force)?;
    let bars = Bars::on_stderr(args.quiet);
    let run = robocal_pipeline::run_plan(plan, &bars)?;
    let accepted = run.problems.is_empty() || args.allow_poor;
    let mut report = run.report.clone();
    // Names, not paths: the report is the same from any working folder.
    report.outputs = Some(Outputs {
        report: paths.report.clone(),
        calibrated_urdf: accepted.then(|| paths.urdf.clone()),
        residuals: paths.residuals.clone(),
        timing: paths.timing.clone(),
        html: Some(paths.html.clone()),
        exports: if accepted {
            run.outcome.exports.iter().map(|(n, _)| n.clone()).collect()
        } else {
            Vec::new()
        },
    });
    let t1 = Instant::now();
    let report_json = report.to_json().into_bytes();
    // The readings' predictions once, for residuals.csv and the page.
    let rows = robocal_pipeline::residuals::rows(&run.plan, &run.outcome);
    let residuals = robocal_pipeline::residuals::csv(&rows).into_bytes();
    let html = robocal_pipeline::html::render(&report, &rows).into_bytes();
    // Every stage, then everything but the writing itself (which holds
    // this file).
    let mut timing = serde_json::to_value(run.outcome.timing).unwrap_or_default();
    timing["format_s"] = t1.elapsed().as_secs_f64().into();
    timing["total_s"] = t0.elapsed().as_secs_f64().into();
    let mut outputs = vec![
        (paths.report.clone(), report_json),
        (paths.residuals.clone(), residuals),
        (paths.html.clone(), html),
        (paths.timing.clone(), format!("{timing:#}\n").into_bytes()),
    ];
    // Exports of an earlier run that this one does not write are withdrawn:
    // they would describe another calibration.
    let mut withdraw: Vec<String> = FORMATS
        .iter()
        .flat_map(|f| f.files())
        .map(|n| n.to_string())
        .collect();
    if accepted {
        outputs.insert(
            0,
            (
                paths.urdf.clone(),
                run.outcome.calibrated_urdf.clone().into_bytes(),
            ),
        );
        for (name, text) in &run.outcome.exports {
            outputs.push((name.clone(), text.clone().into_bytes()));
        }
        withdraw.retain(|n| !outputs.iter().any(|(o, _)| o == n));
    } else {
        withdraw.push(paths.urdf.clone());
    }
    let removed = paths
        .folder
        .write(&outputs, &withdraw, args.force)
        .input()?;
    if args.json || args.quiet {
        // The summary carries the notes and warnings; without it they go to stderr.
        let summary = summary::render(&report);
        for line in summary.lines().filter(|l| summary::is_warning(l)) {
            eprintln!("{line}");
        }
    }
    if args.json {
        print!("{}", report.to_json());
    } else if !args.quiet {
        print!("{}", summary::render(&report));
        println!(
            "\ntiming: identification {:.3} s",
            run.outcome.timing.identify_s
        );
        for (name, _) in &outputs {
            println!("wrote {}", paths.path(name).display());
        }
        for name in &removed {
            println!(
                "removed {} (the previous run's, superseded by this one)",
                paths.path(name).display()
            );
        }
    }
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
