//! `robocal simulate`: a simulated campaign written as a measurement file.

use std::path::PathBuf;

use anyhow::anyhow;
use robocal_solver::simulate::simulate;
use robocal_solver::MeasurementKind;
use serde_json::json;

use crate::run_cmd::prepare;
use crate::{FailExt, Failure};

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
    let cfg = args.config.display().to_string();
    let run = prepare(&args.config).input()?;
    if run.file_data.is_some() {
        return Err(Failure::input(anyhow!(
            "{cfg}: robocal simulate needs a `simulate:` source, not a file"
        )));
    }
    let truth_path = args.out.with_extension("truth.json");
    let inputs = run.input_paths(&args.config);
    crate::files::check_not_inputs(
        &[&args.out, &truth_path],
        &inputs.iter().map(PathBuf::as_path).collect::<Vec<_>>(),
    )
    .input()?;
    let sim = simulate(&run.nominal, &run.frames, &run.setup, &run.spec);
    let pose = run.setup.kind == MeasurementKind::Pose;
    let names = run.nominal.joint_names();
    let mut header: Vec<String> = names.iter().map(|n| n.to_string()).collect();
    for k in 1..=run.frames.markers.len() {
        header.extend(["x", "y", "z"].iter().map(|c| format!("{c}{k}")));
        if pose {
            header.extend(["phix", "phiy", "phiz"].iter().map(|c| format!("{c}{k}")));
        }
    }
    let mut csv = header.join(",") + "\n";
    for o in sim.batches.iter().flatten() {
        let mut cells: Vec<String> = o.q.iter().map(|v| format!("{v}")).collect();
        for r in &o.readings {
            cells.extend(r.position.iter().map(|v| format!("{v}")));
            if pose {
                let rpy = robocal_model::frame::rotation_rpy(&r.orientation.unwrap_or_default());
                cells.extend(rpy.iter().map(|v| format!("{v}")));
            }
        }
        csv += &(cells.join(",") + "\n");
    }
    let parameters: serde_json::Map<String, serde_json::Value> = sim
        .truth
        .parameters()
        .into_iter()
        .map(|p| (sim.truth.param_id(p), json!(sim.truth.get(p))))
        .collect();
    let frame = robocal_model::XyzRpy::from_isometry(&run.frames.frame);
    let truth = json!({
        "units": "m, rad",
        "parameters": parameters,
        "base_in_measurement_frame": {"xyz": frame.xyz, "rpy": frame.rpy},
        "markers_in_tip": run.frames.markers.iter().map(|m| m.translation.vector.as_slice().to_vec()).collect::<Vec<_>>(),
        "noise": {"position_m": run.setup.noise.position_m, "orientation_rad": pose.then_some(run.setup.noise.orientation_rad)},
        "seed": run.spec.seed,
    });
    if sim.batches.iter().all(Vec::is_empty) {
        return Err(Failure::input(anyhow!(
            "{cfg}: the simulation produced no poses"
        )));
    }
    let mut truth_text =
        serde_json::to_string_pretty(&truth).map_err(|e| Failure::calibration(e.into()))?;
    truth_text.push('\n');
    crate::files::write_outputs(
        &[
            (args.out.clone(), csv.into_bytes()),
            (truth_path.clone(), truth_text.into_bytes()),
        ],
        &[],
        args.force,
    )
    .input()?;
    println!(
        "wrote {} ({} poses, {} marker(s), lengths in m, angles in rad) and {}",
        args.out.display(),
        sim.batches.iter().map(Vec::len).sum::<usize>(),
        run.frames.markers.len(),
        truth_path.display()
    );
    Ok(())
}
