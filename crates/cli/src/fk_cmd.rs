//! `robocal fk`: tip poses of joint configurations read from a CSV file.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{bail, Context};
use clap::ValueEnum;
use nalgebra::Isometry3;
use robocal_model::{chain_fk, tip_pose, KinematicModel, Workspace};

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
    let path = &args.joints;
    if !path.exists() {
        bail!(
            "--joints {}: no such file; --joints takes a CSV file whose header names the chain's moving joints ({}) and whose rows are configurations (rad, m), not the values themselves",
            path.display(),
            chain.joint_names().join(", ")
        );
    }
    let text = std::fs::read_to_string(path).with_context(|| format!("{}", path.display()))?;
    let table =
        robocal_solver::csv::parse_csv(&text).with_context(|| format!("{}", path.display()))?;
    let names = chain.joint_names();
    for column in &table.header {
        if !names.contains(&column.as_str()) {
            let hint = robocal_model::suggest::did_you_mean(column, names.iter().copied())
                .map(|n| format!(" (did you mean '{n}'?)"))
                .unwrap_or_default();
            bail!(
                "{}: column '{column}' is not a moving joint of the chain {} → {}{hint} (joints: {})",
                path.display(),
                chain.base_link,
                chain.tip_link,
                names.join(", ")
            );
        }
    }
    let order: Vec<usize> = names
        .iter()
        .map(|n| {
            table
                .column(n)
                .with_context(|| format!("{}: no column for joint '{n}'", path.display()))
        })
        .collect::<anyhow::Result<_>>()?;

    let model = KinematicModel::from_chain(&chain);
    let mut ws = Workspace::new(&model);
    let mut out = String::from("x,y,z,qw,qx,qy,qz\n");
    let mut warnings = 0;
    let mut q = vec![0.0; names.len()];
    for (row, line) in table.rows.iter().zip(&table.lines) {
        for (k, &col) in order.iter().enumerate() {
            q[k] = row[col];
            let joint = &chain.joints[k];
            if !joint.within_limits(q[k]) {
                warnings += 1;
                if warnings <= MAX_WARNINGS {
                    let unit = match joint.kind {
                        robocal_model::JointKind::Revolute => "rad",
                        robocal_model::JointKind::Prismatic => "m",
                    };
                    eprintln!(
                        "warning: {}:{line}: joint '{}' = {} {unit} is outside its limits [{}, {}] {unit}",
                        path.display(),
                        joint.name,
                        q[k],
                        joint.lower.unwrap_or(f64::NEG_INFINITY),
                        joint.upper.unwrap_or(f64::INFINITY),
                    );
                }
            }
        }
        let pose = match args.model {
            ModelKind::Urdf => chain_fk(&chain, &q),
            ModelKind::Dh => tip_pose(&model, &q, &mut ws),
        };
        out += &pose_csv(&pose);
    }
    if warnings > MAX_WARNINGS {
        eprintln!(
            "warning: {} more joint values outside their limits",
            warnings - MAX_WARNINGS
        );
    }
    std::io::stdout().lock().write_all(out.as_bytes())?;
    Ok(())
}

/// One CSV line, 17 significant digits, quaternion with qw ≥ 0.
fn pose_csv(pose: &Isometry3<f64>) -> String {
    let t = pose.translation.vector;
    let mut q = *pose.rotation.quaternion();
    if q.w < 0.0 {
        q = -q;
    }
    format!(
        "{:.16e},{:.16e},{:.16e},{:.16e},{:.16e},{:.16e},{:.16e}\n",
        t.x, t.y, t.z, q.w, q.i, q.j, q.k
    )
}
