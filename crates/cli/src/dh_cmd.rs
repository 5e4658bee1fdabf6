//! `robocal dh`: the DH/Hayati table of a chain.

use std::io::Write;

use robocal_model::tables::DhTable;
use robocal_model::KinematicModel;
use robocal_pipeline::tools::exports::dh_text;

use crate::args::ChainArgs;

/// Arguments of `robocal dh`.
#[derive(clap::Args, Debug)]
pub struct DhArgs {
    #[command(flatten)]
    chain: ChainArgs,
    /// Print JSON (SI units: m, rad) instead of a table (mm, deg).
    #[arg(long)]
    json: bool,
}

/// The model as JSON, SI units; `d` is null on hayati rows, `beta` on dh rows.
fn to_json(model: &KinematicModel) -> serde_json::Result<String> {
    serde_json::to_string_pretty(&DhTable::of(model))
}

/// Runs `robocal dh`.
pub fn run(args: &DhArgs) -> anyhow::Result<()> {
    let chain = args.chain.load()?;
    let model = KinematicModel::from_chain(&chain);
    let text = if args.json {
        to_json(&model)? + "\n"
    } else {
        dh_text(&model)
    };
    std::io::stdout().lock().write_all(text.as_bytes())?;
    Ok(())
}
