//! `robocal dh`: the DH/Hayati table of a chain.

use std::io::Write;

use robocal_model::tables::DhTable;
use robocal_model::{Convention, KinematicModel, XyzRpy};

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

/// `v` with 4 decimals in `width` columns, never "-0.0000".
fn fixed(v: f64, width: usize) -> String {
    let s = format!("{v:width$.4}");
    if s.trim().parse::<f64>() == Ok(0.0) {
        format!("{:width$.4}", 0.0)
    } else {
        s
    }
}

fn frame_line(name: &str, f: &XyzRpy) -> String {
    let mm = f.xyz.map(|v| fixed(v * 1e3, 10));
    let deg = f.rpy.map(|v| fixed(v.to_degrees(), 9));
    format!(
        "{name:<5} xyz = ({}, {}, {}) mm   rpy = ({}, {}, {}) deg",
        mm[0], mm[1], mm[2], deg[0], deg[1], deg[2]
    )
}

/// The model as a human-readable table (mm, deg).
fn to_table(model: &KinematicModel) -> String {
    let mut out = format!(
        "robot '{}': {} → {}, {} moving joints\n",
        model.robot,
        model.base_link,
        model.tip_link,
        model.dof()
    );
    out += &frame_line("base", &model.base);
    out += "\n";
    let width = model
        .rows
        .iter()
        .map(|r| r.joint.chars().count())
        .max()
        .unwrap_or(5)
        .max(5);
    out += &format!(
        " #  {:<width$}  {:<9}  {:<6}  {:>11}  {:>11}  {:>11}  {:>11}  {:>10}\n",
        "joint", "kind", "conv", "theta (deg)", "d (mm)", "a (mm)", "alpha (deg)", "beta (deg)"
    );
    for (i, r) in model.rows.iter().enumerate() {
        let d = match r.convention {
            Convention::Dh => fixed(r.d * 1e3, 11),
            Convention::Hayati => format!("{:>11}", "-"),
        };
        let beta = match r.convention {
            Convention::Hayati => fixed(r.beta.to_degrees(), 10),
            Convention::Dh => format!("{:>10}", "-"),
        };
        out += &format!(
            "{:>2}  {:<width$}  {:<9}  {:<6}  {}  {d}  {}  {}  {beta}\n",
            i + 1,
            r.joint,
            r.kind.as_str(),
            r.convention.as_str(),
            fixed(r.theta.to_degrees(), 11),
            fixed(r.a * 1e3, 11),
            fixed(r.alpha.to_degrees(), 11),
        );
    }
    out += &frame_line("tool", &model.tool);
    out += "\n\nrows: dh     A = Rz(theta + q) Tz(d) Tx(a) Rx(alpha)\n";
    out += "      hayati A = Rz(theta + q) Tx(a) Rx(alpha) Ry(beta), no d (axis parallel to the next)\n";
    out += "      prismatic joints add q to d instead of theta\n";
    out
}

/// Runs `robocal dh`.
pub fn run(args: &DhArgs) -> anyhow::Result<()> {
    let chain = args.chain.load()?;
    let model = KinematicModel::from_chain(&chain);
    let text = if args.json {
        to_json(&model)? + "\n"
    } else {
        to_table(&model)
    };
    std::io::stdout().lock().write_all(text.as_bytes())?;
    Ok(())
}
