//! `robocal dh`: the DH/Hayati table of a chain.

use std::io::Write;

use robocal_model::{Convention, KinematicModel, XyzRpy};
use serde::Serialize;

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

#[derive(Serialize)]
struct FrameJson {
    xyz: [f64; 3],
    rpy: [f64; 3],
}

#[derive(Serialize)]
struct RowJson<'a> {
    joint: &'a str,
    kind: &'static str,
    convention: &'static str,
    theta: f64,
    d: Option<f64>,
    a: f64,
    alpha: f64,
    beta: Option<f64>,
    lower: Option<f64>,
    upper: Option<f64>,
}

#[derive(Serialize)]
struct ModelJson<'a> {
    robot: &'a str,
    base_link: &'a str,
    tip_link: &'a str,
    units: &'static str,
    base: FrameJson,
    rows: Vec<RowJson<'a>>,
    tool: FrameJson,
}

fn frame_json(f: &XyzRpy) -> FrameJson {
    FrameJson {
        xyz: f.xyz,
        rpy: f.rpy,
    }
}

/// The model as JSON, SI units; `d` is null on hayati rows, `beta` on dh rows.
fn to_json(model: &KinematicModel) -> serde_json::Result<String> {
    let rows = model
        .rows
        .iter()
        .map(|r| RowJson {
            joint: &r.joint,
            kind: r.kind.as_str(),
            convention: r.convention.as_str(),
            theta: r.theta,
            d: (r.convention == Convention::Dh).then_some(r.d),
            a: r.a,
            alpha: r.alpha,
            beta: (r.convention == Convention::Hayati).then_some(r.beta),
            lower: r.lower,
            upper: r.upper,
        })
        .collect();
    serde_json::to_string_pretty(&ModelJson {
        robot: &model.robot,
        base_link: &model.base_link,
        tip_link: &model.tip_link,
        units: "m, rad",
        base: frame_json(&model.base),
        rows,
        tool: frame_json(&model.tool),
    })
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
