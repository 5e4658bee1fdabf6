//! `robocal fk`: tip poses of joint configurations read from a CSV file.

use std::io::Write;
use std::path::PathBuf;

use clap::ValueEnum;
use robocal_pipeline::tools::fk;

use crate::args::ChainArgs;

/// Which model evaluates the poses.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum ModelKind {
    /// The URDF's own joint transforms.
    Urdf,
    /// The converted DH/Hayati model.
    Dh,
}

/// Arguments of `robocal fk`.
#[derive(clap::Args, Debug)]
pub struct FkArgs {
    #[command(flatten)]
    chain: ChainArgs,
    /// CSV file: a header naming the chain's moving joints (any order), one
    /// configuration a row (rad for revolute, m for prismatic joints).
    #[arg(long, value_name = "CSV")]
    joints: PathBuf,
    /// Model that evaluates the poses.
    #[arg(long, value_enum, default_value = "urdf")]
    model: ModelKind,
}

/// Most out-of-limit warnings printed one by one; the rest are counted.
const MAX_WARNINGS: usize = 10;

/// Runs `robocal fk`: prints `x,y,z,qw,qx,qy,qz` (m; unit quaternion, qw ≥ 0).
pub fn run(args: &FkArgs) -> anyhow::Result<()> {
    let chain = args.chain.load()?;
    let poses = fk::poses(&chain, &args.joints, matches!(args.model, ModelKind::Dh))?;
    for o in poses.outside.iter().take(MAX_WARNINGS) {
        eprintln!(
            "warning: {}:{}: joint '{}' = {} {unit} is outside its limits [{}, {}] {unit}",
            args.joints.display(),
            o.line,
            o.joint,
            o.value,
            o.limits.0,
            o.limits.1,
            unit = o.unit
        );
    }
    if poses.outside.len() > MAX_WARNINGS {
        eprintln!(
            "warning: {} more joint values outside their limits",
            poses.outside.len() - MAX_WARNINGS
        );
    }
    std::io::stdout().lock().write_all(poses.csv.as_bytes())?;
    Ok(())
}
