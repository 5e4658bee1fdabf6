//! `robocal`: the command line of the robocal libraries. It parses
//! arguments, calls the libraries (the calibration itself is
//! robocal-pipeline's), writes the output files and prints summaries.
//!
//! Exit codes: 0 success; 1 the calibration failed (data that identify
//! nothing, `select: strict` with unidentifiable parameters, an unreachable
//! compensation target, a model the URDF cannot express); 2 bad input
//! (unreadable or invalid file, unknown key, link, joint or parameter,
//! contradictory or impossible settings, bad arguments, an output file
//! robocal did not write in the way without `--force`); 3 a poor
//! calibration (the report is written, the calibrated URDF only with
//! `--allow-poor`), a `robocal plan --target-rms` not met (the plan is
//! written), or a `robocal compensate` with rows that have no usable
//! command (the output is written, those rows flagged); 130 interrupted by Ctrl-C (no output left half-written).

mod args;
mod compensate_cmd;
mod dh_cmd;
mod export_cmd;
mod failure;
mod files;
mod fk_cmd;
mod plan_cmd;
mod progress;
mod report_cmd;
mod run_cmd;
mod sim_cmd;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

use failure::FailExt;

/// Kinematic calibration of serial robot arms.
#[derive(Parser)]
#[command(name = "robocal", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Calibrate as a configuration file says; write report.json, residuals.csv and a calibrated URDF.
    Run(run_cmd::RunArgs),
    /// Choose the poses to measure for a configuration's calibration; write poses.csv and plan.json.
    Plan(plan_cmd::PlanArgs),
    /// Correct the joints of a whole program (Cartesian targets or a joint trajectory) with a saved calibration.
    Compensate(compensate_cmd::CompensateArgs),
    /// Write a saved calibration as a DH table, joint origins for xacro, or UR's kinematics YAML.
    Export(export_cmd::ExportArgs),
    /// Render report.html again from a saved report.json and its residuals.csv.
    Report(report_cmd::ReportArgs),
    /// Write a simulated campaign as a measurement file (and its truth as JSON).
    Simulate(sim_cmd::SimulateArgs),
    /// Print the DH/Hayati table of a URDF chain (mm and deg; --json: SI units).
    Dh(dh_cmd::DhArgs),
    /// Forward kinematics of joint configurations read from a CSV file.
    Fk(fk_cmd::FkArgs),
}

/// Most worker threads robocal starts, whatever `RAYON_NUM_THREADS` asks:
/// a typo of 99999 would otherwise spend minutes creating threads.
const MAX_THREADS: usize = 256;

/// One worker thread a core, or `RAYON_NUM_THREADS` (rayon's own setting)
/// up to [`MAX_THREADS`]. The results do not depend on the number.
fn configure_threads() {
    let asked = std::env::var("RAYON_NUM_THREADS")
        .ok()
        .and_then(|v| v.trim().parse::<usize>().ok());
    if let Some(n) = asked.filter(|&n| n > MAX_THREADS) {
        eprintln!(
            "note: RAYON_NUM_THREADS={n} is more than {MAX_THREADS}; using {MAX_THREADS} threads"
        );
        // Only fails when a pool exists already, which it cannot yet.
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(MAX_THREADS)
            .build_global();
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    configure_threads();
    files::install_interrupt_handler();
    files::install_panic_hook();
    let result = match &cli.command {
        Command::Run(args) => run_cmd::run(args),
        Command::Simulate(args) => sim_cmd::run(args),
        Command::Plan(args) => plan_cmd::run(args),
        Command::Report(args) => report_cmd::run(args),
        Command::Compensate(args) => compensate_cmd::run(args),
        Command::Export(args) => export_cmd::run(args),
        Command::Dh(args) => dh_cmd::run(args).input(),
        Command::Fk(args) => fk_cmd::run(args).input(),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {:#}", f.error);
            ExitCode::from(f.code)
        }
    }
}
