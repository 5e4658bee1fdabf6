//! `robocal simulate`: a simulated campaign written as a measurement file.

use std::path::{Path, PathBuf};

use anyhow::anyhow;
use robocal_pipeline::run::campaign::campaign;
use robocal_pipeline::{ConfigFile, Setup};

use crate::failure::{FailExt, Failure};
use crate::files;

/// Arguments of `robocal simulate`.
#[derive(clap::Args, Debug)]
pub struct SimulateArgs {
    /// Configuration file with a `measurements.source.simulate` block.
    config: PathBuf,
    /// Measurement file to write (CSV); the truth goes to FILE.truth.json beside it.
    #[arg(long, value_name = "FILE.csv")]
    out: PathBuf,
    /// Overwrite output files that robocal did not write (or that were changed since).
    #[arg(long)]
    force: bool,
}

/// Runs `robocal simulate`: joint columns (rad, m), then for each marker k
/// `x<k>,y<k>,z<k>` (m) and, for pose data, `phix<k>,phiy<k>,phiz<k>` (rad),
/// one row per simulated pose, every batch in order.
pub fn run(args: &SimulateArgs) -> Result<(), Failure> {
    let setup = Setup::new(ConfigFile::read(&args.config)?)?;
    let Some(sim) = setup.simulation() else {
        return Err(Failure::input(anyhow!(
            "{}: robocal simulate needs a `simulate:` source, not a file",
            args.config.display()
        )));
    };
    let truth_path = args.out.with_extension("truth.json");
    let name = |p: &Path| {
        p.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    let (csv_name, truth_name) = (name(&args.out), name(&truth_path));
    let inputs = setup.input_paths();
    let inputs: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
    let folder = files::ready_folder(
        &files::folder_of(&args.out),
        &[&csv_name, &truth_name],
        &inputs,
        args.force,
        "--out",
    )?;
    let c = campaign(&setup, sim);
    if c.poses == 0 {
        return Err(Failure::input(anyhow!(
            "{}: the simulation produced no poses",
            args.config.display()
        )));
    }
    let truth =
        serde_json::to_string_pretty(&c.truth).map_err(|e| Failure::input(e.into()))? + "\n";
    folder
        .write(
            &[
                (csv_name, c.csv.into_bytes()),
                (truth_name, truth.into_bytes()),
            ],
            &[],
            args.force,
            &robocal_outputs::Origin::command("simulate"),
        )
        .input()?;
    println!(
        "wrote {} ({} poses, {} marker(s), lengths in m, angles in rad) and {}",
        args.out.display(),
        c.poses,
        c.markers,
        truth_path.display()
    );
    Ok(())
}
