//! The `robocal` command: argument parsing, configuration files, reports and
//! output files around the robocal-model and robocal-solver libraries.
//!
//! Exit codes: 0 success; 1 the calibration failed (data that identify
//! nothing, `select: strict` with unidentifiable parameters, an unreachable
//! compensation target, a model the URDF cannot express); 2 bad input
//! (unreadable or invalid file, unknown key, link, joint or parameter,
//! contradictory or impossible settings, bad arguments, an output file
//! robocal did not write in the way without `--force`); 130 interrupted by
//! Ctrl-C (no output left half-written); 3 a poor calibration (see
//! [`quality`]): the report is written, the calibrated URDF only with
//! `--allow-poor`.

pub mod config;
pub mod dh_cmd;
pub mod files;
pub mod fk_cmd;
pub mod quality;
pub mod report;
pub mod run_cmd;
pub mod sim_cmd;
pub mod units;

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand};

/// Kinematic calibration of serial robot arms.
#[derive(Parser)]
#[command(name = "robocal", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Calibrate as a configuration file says; write report.json and a calibrated URDF.
    Run(run_cmd::RunArgs),
    /// Write a simulated campaign as a measurement file (and its truth as JSON).
    Simulate(sim_cmd::SimulateArgs),
    /// Print the DH/Hayati table of a URDF chain (mm and deg; --json: SI units).
    Dh(dh_cmd::DhArgs),
    /// Forward kinematics of joint configurations read from a CSV file.
    Fk(fk_cmd::FkArgs),
}

/// The chain to work on: a URDF file and optional base and tip links.
#[derive(clap::Args, Debug)]
pub struct ChainArgs {
    /// URDF file describing the robot.
    pub urdf: PathBuf,
    /// Base link (default: the tree's root).
    #[arg(long, value_name = "LINK")]
    pub base: Option<String>,
    /// Tip link (default: the only leaf below the base).
    #[arg(long, value_name = "LINK")]
    pub tip: Option<String>,
}

impl ChainArgs {
    /// Reads the URDF and extracts the chain.
    pub fn load(&self) -> anyhow::Result<robocal_model::SerialChain> {
        robocal_model::load_chain(&self.urdf, self.base.as_deref(), self.tip.as_deref())
            .with_context(|| format!("{}", self.urdf.display()))
    }
}

/// An error with the exit code it deserves.
#[derive(Debug)]
pub struct Failure {
    /// 1 (calibration failed) or 2 (bad input).
    pub code: u8,
    /// What went wrong.
    pub error: anyhow::Error,
}

impl Failure {
    /// Bad input: exit code 2.
    pub fn input(error: anyhow::Error) -> Failure {
        Failure { code: 2, error }
    }

    /// A calibration that could not be done: exit code 1.
    pub fn calibration(error: anyhow::Error) -> Failure {
        Failure { code: 1, error }
    }
}

/// Marks a result's error as bad input.
pub trait FailExt<T> {
    /// Error → [`Failure::input`].
    fn input(self) -> Result<T, Failure>;
}

impl<T, E: Into<anyhow::Error>> FailExt<T> for Result<T, E> {
    fn input(self) -> Result<T, Failure> {
        self.map_err(|e| Failure::input(e.into()))
    }
}

/// Runs the command line; returns the process exit code.
pub fn main_entry() -> ExitCode {
    let cli = Cli::parse();
    files::install_interrupt_handler();
    files::install_panic_hook();
    let result = match &cli.command {
        Command::Run(args) => run_cmd::run(args),
        Command::Simulate(args) => sim_cmd::run(args),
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
