//! `robocal`: kinematic calibration of serial robot arms, command-line front end.
//!
//! Exit codes: 0 success; 2 bad input (unreadable or invalid file, unknown
//! link or joint, bad arguments).

mod dh_cmd;
mod fk_cmd;

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand};

/// Kinematic calibration of serial robot arms.
#[derive(Parser)]
#[command(name = "robocal", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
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

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Dh(args) => dh_cmd::run(args),
        Command::Fk(args) => fk_cmd::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}
