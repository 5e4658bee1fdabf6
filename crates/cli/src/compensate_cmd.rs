//! `robocal compensate`: corrected joint commands for a whole program
//! (robocal-pipeline's `program`), from a saved calibration.

use std::path::PathBuf;

use anyhow::anyhow;
use robocal_pipeline::common::input::{read_text, MAX_MEASUREMENT_BYTES};
use robocal_pipeline::tools::program::{self, Input, InputUnits, Settings};
use robocal_pipeline::Saved;
use robocal_solver::compensate::{Controlled, TargetFrame};

use crate::failure::{FailExt, Failure, POOR};
use crate::files;

/// The frame targets are given in.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
enum FrameArg {
    /// The robot's base link frame.
    Base,
    /// The instrument's frame (the default when the calibration estimated it).
    Measurement,
}

/// The length unit of the input's positions and prismatic joints.
#[derive(clap::ValueEnum, Clone, Copy, Debug, Default)]
enum LengthUnit {
    /// Metres.
    #[default]
    M,
    /// Millimetres.
    Mm,
}

/// The angle unit of the input's revolute joints.
#[derive(clap::ValueEnum, Clone, Copy, Debug, Default)]
enum AngleUnit {
    /// Radians.
    #[default]
    Rad,
    /// Degrees.
    Deg,
}

/// Arguments of `robocal compensate`.
#[derive(clap::Args, Debug)]
pub struct CompensateArgs {
    /// The calibration: a run's output folder, its calibration.json, or its report.json.
    #[arg(long, value_name = "DIR|FILE.json")]
    calibration: PathBuf,
    /// Cartesian targets: x,y,z (m), optional qw,qx,qy,qz and the nominal joints.
    #[arg(
        long,
        value_name = "FILE.csv",
        required_unless_present = "trajectory",
        conflicts_with = "trajectory"
    )]
    targets: Option<PathBuf>,
    /// A nominal joint trajectory: one column per moving joint (rad, m).
    #[arg(long, value_name = "FILE.csv")]
    trajectory: Option<PathBuf>,
    /// The output CSV.
    #[arg(long, short = 'o', value_name = "FILE.csv")]
    out: PathBuf,
    /// The frame targets are in (default: measurement if the calibration estimated it, else base).
    #[arg(long, value_enum)]
    frame: Option<FrameArg>,
    /// The frame on the tip link that targets are of: marker1 (the measured point, default), markerN, or tip (the tip link's frame).
    #[arg(long, value_name = "FRAME", default_value = "marker1")]
    tool: String,
    /// Joints that may move, comma-separated (default: all).
    #[arg(long, value_name = "J1,J2,...", value_delimiter = ',')]
    joints: Option<Vec<String>>,
    /// Where the first IK without joints starts: one value per moving joint, comma-separated (rad, m).
    #[arg(
        long,
        value_name = "Q1,Q2,...",
        value_delimiter = ',',
        allow_hyphen_values = true
    )]
    seed_joints: Option<Vec<f64>>,
    /// The unit of the input's x, y, z and prismatic joints (the output is in m).
    #[arg(long, value_enum, default_value = "m")]
    length_unit: LengthUnit,
    /// The unit of the input's revolute joints (the output is in rad).
    #[arg(long, value_enum, default_value = "rad")]
    angle_unit: AngleUnit,
    /// Use a calibration its run judged poor.
    #[arg(long)]
    allow_poor: bool,
    /// Overwrite an output file that robocal did not write (or that was changed since).
    #[arg(long)]
    force: bool,
    /// Print nothing but errors.
    #[arg(long, short)]
    quiet: bool,
}

/// `marker1`, `markerN` or `tip`.
fn controlled(word: &str) -> Result<Controlled, Failure> {
    if word == "tip" {
        return Ok(Controlled::Tip);
    }
    word.strip_prefix("marker")
        .and_then(|k| {
            if k.is_empty() {
                Some(1)
            } else {
                k.parse::<usize>().ok()
            }
        })
        .filter(|&k| k >= 1)
        .map(|k| Controlled::Marker(k - 1))
        .ok_or_else(|| {
            Failure::input(anyhow!(
                "--tool {word}: expected marker1, marker2, ... or tip"
            ))
        })
}

/// Runs `robocal compensate`.
pub fn run(args: &CompensateArgs) -> Result<(), Failure> {
    let (path, input) = match (&args.targets, &args.trajectory) {
        (Some(t), _) => (t, Input::Targets),
        (None, Some(t)) => (t, Input::Trajectory),
        (None, None) => return Err(Failure::input(anyhow!("give --targets or --trajectory"))),
    };
    let settings = Settings {
        input,
        units: InputUnits {
            length_m: match args.length_unit {
                LengthUnit::M => 1.0,
                LengthUnit::Mm => 1e-3,
            },
            angle_rad: match args.angle_unit {
                AngleUnit::Rad => 1.0,
                AngleUnit::Deg => std::f64::consts::PI / 180.0,
            },
        },
        frame: args.frame.map(|f| match f {
            FrameArg::Base => TargetFrame::Base,
            FrameArg::Measurement => TargetFrame::Measurement,
        }),
        controlled: controlled(&args.tool)?,
        joints: args.joints.clone(),
        seed: args.seed_joints.clone(),
    };
    files::check_not_inputs(&[&args.out], &[path, &args.calibration], "--out").input()?;
    let saved = Saved::read(&args.calibration)?;
    files::refuse_poor(&saved, args.allow_poor)?;
    files::refuse_run_outputs(&args.out, &saved)?;
    let text = read_text(path, MAX_MEASUREMENT_BYTES, None)?;
    let program = program::compensate(&saved, &text.text, path, &settings)?;
    let mut inputs: Vec<&std::path::Path> = saved.read.iter().map(PathBuf::as_path).collect();
    inputs.push(path);
    files::write_one(
        &args.out,
        program.csv().into_bytes(),
        &inputs,
        args.force,
        "compensate",
        (&saved.path, &saved.sha256),
    )?;
    files::print_findings(&saved.findings);
    files::print_findings(&program.findings);
    if !args.quiet {
        print!("{}", program.summary());
        println!("wrote {}", args.out.display());
    }
    let unusable: usize = program
        .flag_counts()
        .iter()
        .filter(|(f, _)| !f.usable())
        .map(|(_, n)| n)
        .sum();
    if unusable > 0 {
        return Err(Failure {
            code: POOR,
            error: anyhow!(
                "{unusable} of {} rows have no usable command (flagged in {}: column flag, and message)",
                program.rows.len(),
                args.out.display()
            ),
        });
    }
    Ok(())
}
