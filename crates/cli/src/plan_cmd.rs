//! `robocal plan`: the poses to measure (robocal-pipeline's planning),
//! written as poses.csv and plan.json.

use std::path::{Path, PathBuf};

use anyhow::anyhow;
use robocal_pipeline::common::names::{PLAN_FILE, POSES_FILE};
use robocal_pipeline::config::units::{Dimension, Quantity};
use robocal_pipeline::tools::planning::{self, PlanRequest, PlanSize};
use robocal_pipeline::tools::planning::{PlanError, PlanProblem};
use robocal_pipeline::{ConfigFile, Setup};

use crate::failure::{FailExt, Failure};
use crate::files;

/// A plan estimated to take longer than this (s) is announced on stderr.
const ANNOUNCE_SECONDS: f64 = 10.0;

/// Arguments of `robocal plan`.
#[derive(clap::Args, Debug)]
#[command(group(clap::ArgGroup::new("size").required(true).args(["poses", "target_rms"])))]
pub struct PlanArgs {
    /// Configuration file of the calibration to plan for (its `plan:` section holds the constraints).
    config: PathBuf,
    /// Poses to plan.
    #[arg(long, short = 'k', value_name = "K")]
    poses: Option<usize>,
    /// Plan the fewest poses whose predicted validation RMS (the model error, at the declared noise) meets this, e.g. 0.02mm.
    #[arg(long, value_name = "LENGTH", allow_hyphen_values = true)]
    target_rms: Option<String>,
    /// Candidate configurations to draw within the joint limits (default 1000).
    #[arg(long, value_name = "N")]
    candidates: Option<usize>,
    /// Seed of the candidates, the validation poses and the random sets.
    #[arg(long, value_name = "S", default_value_t = 1)]
    seed: u64,
    /// Output folder (default: `out/<config name>-plan`).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Overwrite output files that robocal did not write (or that were changed since).
    #[arg(long)]
    force: bool,
    /// Print plan.json on stdout instead of the summary.
    #[arg(long)]
    json: bool,
}

/// The size of the plan `args` ask for: `--poses`, or `--target-rms` with
/// its unit.
fn size(args: &PlanArgs) -> Result<PlanSize, Failure> {
    let bad = |t: &str, e: &dyn std::fmt::Display| Failure::input(anyhow!("--target-rms {t}: {e}"));
    match (args.poses, &args.target_rms) {
        (Some(0), _) => Err(Failure::input(anyhow!("--poses must be at least 1"))),
        (Some(k), _) => Ok(PlanSize::Poses(k)),
        (None, Some(t)) => {
            let parsed = Quantity::parse(t).map_err(|e| bad(t, &e))?;
            let q = parsed.get(Dimension::Length).map_err(|e| bad(t, &e))?;
            if q.is_nan() || q <= 0.0 {
                return Err(bad(t, &"must be a positive length, e.g. 0.02mm"));
            }
            if parsed.unitless() {
                return Err(bad(
                    t,
                    &"give the unit, e.g. 0.02mm (a bare number would be metres)",
                ));
            }
            Ok(PlanSize::TargetRms(q))
        }
        (None, None) => Err(Failure::input(anyhow!("give --poses or --target-rms"))),
    }
}

/// A plan refused for its estimated time, with the options that change it.
fn in_flags(e: PlanError) -> Failure {
    match &e {
        PlanError::Request { problem, .. } if matches!(**problem, PlanProblem::Time { .. }) => {
            Failure::input(anyhow!("{e} (--candidates, --poses)"))
        }
        _ => e.into(),
    }
}

/// `--candidates` checked against the library's limit (in the flag's
/// words) and against a candidates file, before the output folder is
/// touched.
fn check_candidates(args: &PlanArgs, setup: &Setup) -> Result<(), Failure> {
    let Some(n) = args.candidates else {
        return Ok(());
    };
    if let Err(e) = planning::check_candidates(setup, n) {
        return Err(Failure::input(match &e {
            PlanError::Request { problem, .. } => match problem.as_ref() {
                PlanProblem::CandidateCount { count, max } => {
                    anyhow!("--candidates must be between 1 and {max}, got {count}")
                }
                _ => e.into(),
            },
            _ => e.into(),
        }));
    }
    if setup
        .planning
        .as_ref()
        .is_some_and(|p| p.candidates.is_some())
    {
        return Err(Failure::input(anyhow!(
            "--candidates: {}: plan.candidates lists the candidates; use one or the other",
            args.config.display()
        )));
    }
    Ok(())
}

/// Runs `robocal plan`.
pub fn run(args: &PlanArgs) -> Result<(), Failure> {
    let size = size(args)?;
    let setup = Setup::new(ConfigFile::read(&args.config)?)?;
    check_candidates(args, &setup)?;
    let dir = args.out.clone().unwrap_or_else(|| {
        PathBuf::from("out").join(format!(
            "{}-plan",
            args.config
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "run".into())
        ))
    });
    let names = [POSES_FILE, PLAN_FILE];
    let inputs = setup.input_paths();
    let inputs: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
    let folder = files::ready_folder(&dir, &names, &inputs, args.force, "--out")?;
    let request = PlanRequest {
        size,
        candidates: args.candidates,
        seed: args.seed,
    };
    // The estimate before any work (a plan beyond the limit is refused
    // by planning::plan with it); a long one is announced.
    let est = planning::estimate(&setup, &request)?;
    if est.seconds > ANNOUNCE_SECONDS && est.seconds <= planning::MAX_PLAN_SECONDS {
        eprintln!(
            "planning: {} poses from {} candidates with {} unknowns, estimated {:.0} s (at most {:.0} s)",
            est.poses,
            est.candidates,
            est.unknowns,
            est.seconds,
            planning::MAX_PLAN_SECONDS
        );
    }
    let t = std::time::Instant::now();
    let result = planning::plan(&setup, &request).map_err(in_flags)?;
    let seconds = t.elapsed().as_secs_f64();
    let json = result.report.to_json();
    folder
        .write(
            &[
                (POSES_FILE.to_string(), result.poses_csv().into_bytes()),
                (PLAN_FILE.to_string(), json.clone().into_bytes()),
            ],
            &[],
            args.force,
            &robocal_outputs::Origin::command("plan"),
        )
        .input()?;
    if args.json {
        print!("{json}");
    } else {
        print!("{}", planning::summary(&result.report));
        println!("planned in {seconds:.3} s");
        for n in names {
            println!("wrote {}", dir.join(n).display());
        }
    }
    match &result.report.target {
        Some(t) if !t.met => Err(Failure {
            code: crate::failure::POOR,
            error: anyhow!(
                "{}: the target {} mm is not met even with {} poses; {} holds that plan",
                args.config.display(),
                t.rms_m * 1e3,
                result.report.poses,
                dir.join(PLAN_FILE).display()
            ),
        }),
        _ => Ok(()),
    }
}
