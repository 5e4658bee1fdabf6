//! Compensation of whole programs with a saved calibration
//! (`robocal compensate`): a CSV of Cartesian targets, or a nominal joint
//! trajectory, in; the corrected joints of every row out, with what each is
//! worth.
//!
//! Input (one header row, comma-separated, SI units):
//! - targets: `x,y,z` (m) of the controlled frame, optionally
//!   `qw,qx,qy,qz` (its orientation, pose calibrations only; normalised,
//!   refused when the norm is off 1 by more than 1e-3), optionally every
//!   moving joint of the chain by its URDF name (rad, m): the configuration
//!   the nominal model would use, which picks the IK branch;
//! - a trajectory: every moving joint of the chain. Each row's nominal
//!   Cartesian target is where the nominal model puts the controlled frame
//!   there (its position, and its orientation for pose calibrations).
//!
//! Every other column, the targets' own included, is carried to the output
//! unchanged (a time stamp, a point number). A column group given in part (`qw` without `qx`, some joints
//! but not all) is refused.
//!
//! Branches. A target row with joints starts the nominal IK there, and
//! only there: a target the nominal model does not reach from its own
//! joints is flagged rather than solved on another branch. A row without
//! joints starts from the previous row's nominal solution (the first one
//! from `seed` or [`default_start`]), so a program stays on one branch;
//! where that does not converge, 20 random restarts follow. A trajectory
//! row's correction starts from its own nominal joints (as a target's
//! starts from its nominal IK solution): rows do not depend on each other,
//! and the smallest correction is as continuous as the nominal trajectory
//! away from singularities.
//!
//! Output: the input's columns but the joints (x, y, z and the others), the chain's joints with the corrected
//! values, then `predicted_error_m` (the identified model's remaining
//! error), `uncertainty_m` (1σ, 3-D RMS: √trace(J·C·Jᵀ)), for pose targets
//! `predicted_orientation_error_rad` and `orientation_uncertainty_rad`,
//! `correction_rad` (the largest change of a revolute joint), `correction_m`
//! (of a prismatic joint, when the chain has one), `flag` and `message`.
//! One output row per input row: a row that cannot be read keeps its place,
//! flagged `invalid`, its numbers empty.

use std::path::Path;

use nalgebra::Vector3;
use robocal_common::{Finding, FindingKind};
use robocal_model::JointKind;
use robocal_saved::Saved;
use robocal_solver::compensate::{
    default_start, Compensator, Controlled, Flag, Solution, Target, TargetFrame,
};
use robocal_solver::MeasurementKind;

use crate::error::{ProgramError, SettingProblem};

mod hints;
mod output;
mod read;

use read::{read_rows, ReadRows};

/// Most rows a program may have (a 6-joint trajectory of this many rows is
/// estimated at 3.82 GiB by [`estimate`], within the 4 GiB limit).
pub const MAX_ROWS: usize = 4_000_000;

/// Working memory per program row beyond its text, bytes: this, and
/// [`COLUMN_BYTES`] a column (the row read, its result, the output's
/// text). Measured with `scripts/resources.sh` on a UR5e trajectory (6
/// columns): 708 B a row; the estimate gives 736.
pub const ROW_BYTES: u64 = 448;

/// Working memory per program row and column, bytes (see [`ROW_BYTES`]).
pub const COLUMN_BYTES: u64 = 48;

/// What compensating a program is estimated to need, before any row is
/// parsed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ProgramEstimate {
    /// Lines of the file.
    pub lines: usize,
    /// Columns of its header.
    pub columns: usize,
    /// Peak memory, bytes.
    pub bytes: u64,
}

/// Working memory per byte of the program's text: the text itself, and
/// the carried cells copied into the rows and the output (3.7 B a byte
/// measured on a file of one 1.1 GB cell).
pub const TEXT_BYTES: u64 = 5;

/// The estimated peak memory of compensating the program `text`: the
/// process, [`TEXT_BYTES`] a byte of text, and [`ROW_BYTES`] +
/// [`COLUMN_BYTES`] × columns a line, from the line count and the
/// header's columns.
pub fn estimate(text: &str) -> ProgramEstimate {
    let lines = text.bytes().filter(|&b| b == b'\n').count() + 1;
    let header = text
        .lines()
        .find(|l| !l.trim().is_empty() && !l.trim_start().starts_with('#'))
        .unwrap_or("");
    let columns = header.split(',').count();
    let bytes = robocal_common::names::COMMAND_BASE_BYTES
        + TEXT_BYTES * text.len() as u64
        + lines as u64 * (ROW_BYTES + COLUMN_BYTES * columns as u64);
    ProgramEstimate {
        lines,
        columns,
        bytes,
    }
}

/// How far from 1 a quaternion's norm may be (rounded programs).
pub const QUATERNION_NORM_TOLERANCE: f64 = 1e-3;

/// What the input holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Input {
    /// Cartesian targets.
    Targets,
    /// A nominal joint trajectory.
    Trajectory,
}

/// The units a program's numbers are written in: each value times its
/// factor is SI (the output is SI whatever the input).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InputUnits {
    /// Metres per length unit (1 for m, 1e-3 for mm).
    pub length_m: f64,
    /// Radians per angle unit (1 for rad, π/180 for deg).
    pub angle_rad: f64,
}

impl InputUnits {
    /// Metres and radians.
    pub const SI: InputUnits = InputUnits {
        length_m: 1.0,
        angle_rad: 1.0,
    };
}

/// How to compensate.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Targets or a trajectory.
    pub input: Input,
    /// The units of the input's positions and joints (default SI).
    pub units: InputUnits,
    /// The frame targets are in (default: the calibration's, see
    /// [`Saved::default_frame`]).
    pub frame: Option<TargetFrame>,
    /// The frame on the tip link targets are of.
    pub controlled: Controlled,
    /// Names of the joints that may move (default: all).
    pub joints: Option<Vec<String>>,
    /// Where the first IK without joints starts (chain order, rad / m).
    pub seed: Option<Vec<f64>>,
}

impl Settings {
    /// `input` with every default: the calibration's frame, marker 1
    /// controlled, every joint free, the default IK start.
    pub fn new(input: Input) -> Settings {
        Settings {
            input,
            units: InputUnits::SI,
            frame: None,
            controlled: Controlled::Marker(0),
            joints: None,
            seed: None,
        }
    }
}

/// One output row.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// The input line.
    pub line: usize,
    /// The carried columns' cells.
    pub carried: Vec<String>,
    /// The solution (none for a row that could not be read).
    pub solution: Option<Solution>,
    /// 1σ position uncertainty, m.
    pub uncertainty_m: Option<f64>,
    /// 1σ orientation uncertainty, rad (pose targets).
    pub orientation_uncertainty_rad: Option<f64>,
    /// The flag.
    pub flag: Option<Flag>,
    /// Why it is flagged, in words.
    pub message: String,
}

impl Row {
    /// Whether the row has a command to send: read, solved, and unflagged
    /// or only `singular`.
    pub fn usable(&self) -> bool {
        self.solution.is_some() && self.flag.is_none_or(Flag::usable)
    }
}

/// A compensated program.
#[derive(Clone, Debug, PartialEq)]
pub struct Program {
    /// The carried columns' names.
    pub carried: Vec<String>,
    /// The chain's joints, and whether each is prismatic.
    pub joints: Vec<(String, bool)>,
    /// Whether targets have orientations.
    pub pose: bool,
    /// The frame the targets are in.
    pub frame: TargetFrame,
    /// The joints moved.
    pub moved: Vec<String>,
    /// One per input row.
    pub rows: Vec<Row>,
    /// What the user should know (columns carried but perhaps meant to
    /// be read, a frame whose placement is unobservable).
    pub findings: Vec<Finding>,
}

/// The joints outside their limits in `q`, as a message.
fn outside_limits(saved: &Saved, q: &[f64]) -> Option<String> {
    let outside: Vec<String> = saved
        .calibrated
        .model
        .rows
        .iter()
        .zip(q)
        .filter(|(r, v)| !r.within_limits(**v))
        .map(|(r, v)| {
            let unit = match r.kind {
                JointKind::Revolute => "rad",
                JointKind::Prismatic => "m",
            };
            format!(
                "{} = {v} {unit} outside [{}, {}] {unit}",
                r.joint,
                r.lower.unwrap_or(f64::NEG_INFINITY),
                r.upper.unwrap_or(f64::INFINITY)
            )
        })
        .collect();
    (!outside.is_empty()).then(|| {
        format!(
            "nominal joints outside their limits: {}",
            outside.join("; ")
        )
    })
}

/// The indices of `names` among the chain's joints (all by default).
fn moving(saved: &Saved, names: &Option<Vec<String>>) -> Result<Vec<usize>, ProgramError> {
    let model = &saved.calibrated.model;
    let Some(names) = names else {
        return Ok((0..model.dof()).collect());
    };
    names
        .iter()
        .map(|n| {
            model
                .rows
                .iter()
                .position(|r| &r.joint == n)
                .ok_or_else(|| ProgramError::Setting {
                    setting: "joints",
                    problem: Box::new(SettingProblem::NotAJoint {
                        joint: n.clone(),
                        chain: model.joint_names().iter().map(|j| j.to_string()).collect(),
                    }),
                })
        })
        .collect()
}

/// The marker and seed asked for exist.
fn check_settings(saved: &Saved, settings: &Settings) -> Result<(), ProgramError> {
    let model = &saved.calibrated.model;
    let refuse = |problem| {
        Err(ProgramError::Setting {
            setting: "seed joints",
            problem: Box::new(problem),
        })
    };
    if let Some(seed) = &settings.seed {
        if seed.len() != model.dof() {
            return refuse(SettingProblem::Count {
                given: seed.len(),
                joints: model.dof(),
                chain: model.joint_names().iter().map(|j| j.to_string()).collect(),
            });
        }
        if let Some((v, r)) = seed.iter().zip(&model.rows).find(|(v, _)| !v.is_finite()) {
            return refuse(SettingProblem::NotFinite {
                joint: r.joint.clone(),
                value: *v,
            });
        }
    }
    Ok(())
}

/// Solves one readable row: a trajectory row from its nominal joints, a
/// target from the nominal IK started at its joints or at `seed` (which it
/// then updates).
fn solve_row(
    compensator: &Compensator<'_>,
    input: Input,
    pose_calibration: bool,
    (target, given): (Option<Target>, Option<Vec<f64>>),
    seed: &mut Vec<f64>,
) -> (Solution, String) {
    match input {
        Input::Trajectory => {
            let q_nominal = given.unwrap_or_default();
            let target = compensator.nominal_target(&q_nominal, pose_calibration);
            (
                compensator.correct(&target, &q_nominal, None),
                String::new(),
            )
        }
        Input::Targets => {
            let target = target.unwrap_or(Target::Position(Vector3::zeros()));
            // Given joints choose the branch: no random restarts onto another.
            let restarts = given.is_none();
            let start = given.unwrap_or_else(|| seed.clone());
            match compensator.nominal_ik(&target, &start, restarts) {
                Ok(q_nominal) => {
                    seed.clone_from(&q_nominal);
                    (
                        compensator.correct(&target, &q_nominal, None),
                        String::new(),
                    )
                }
                Err(e) => {
                    let (closest, distance_m) = e.closest();
                    let mut s = compensator.correct(&target, closest, None);
                    s.flag = Some(Flag::Unreached);
                    let hint = if distance_m > 1.0 {
                        " (x, y, z are in metres)"
                    } else {
                        ""
                    };
                    let why = format!(
                        "the nominal model reaches no closer than {:.3} mm{hint}",
                        distance_m * 1e3
                    );
                    (s, why)
                }
            }
        }
    }
}

/// Compensates the program `text` (read from `path`) with `saved`.
pub fn compensate(
    saved: &Saved,
    text: &str,
    path: &Path,
    settings: &Settings,
) -> Result<Program, ProgramError> {
    check_settings(saved, settings)?;
    let est = estimate(text);
    let limit = robocal_common::names::MAX_WORKING_BYTES;
    if est.bytes > limit {
        return Err(ProgramError::Memory {
            path: path.to_path_buf(),
            lines: est.lines,
            columns: est.columns,
            bytes: est.bytes,
            limit,
        });
    }
    let model = &saved.calibrated.model;
    let joints = moving(saved, &settings.joints)?;
    let frame = settings.frame.unwrap_or_else(|| saved.default_frame());
    let ReadRows {
        carried,
        rows,
        orientations,
        mut findings,
    } = read_rows(text, saved, settings.input, path, settings.units)?;
    findings.extend(hints::unit_hints(saved, &rows, settings.units, frame));
    if frame == TargetFrame::Base && saved.file.frames_estimated {
        findings.push(FindingKind::BaseFrameEstimated.into());
    }
    let compensator = Compensator::new(
        &saved.nominal,
        &saved.calibrated,
        saved.covariance.as_ref(),
        frame,
        settings.controlled,
        joints.clone(),
    )?;
    let pose_calibration = saved.kind() == MeasurementKind::Pose;
    let mut seed = settings
        .seed
        .clone()
        .unwrap_or_else(|| default_start(model));
    let mut out: Vec<Row> = rows
        .into_iter()
        .map(|read| {
            solve(
                saved,
                &compensator,
                settings.input,
                pose_calibration,
                read,
                &mut seed,
            )
        })
        .collect();
    let pose = match settings.input {
        Input::Targets => orientations,
        Input::Trajectory => pose_calibration,
    };
    let solved: Vec<&[f64]> = out
        .iter()
        .filter_map(|r| r.solution.as_ref().map(|s| s.q_corrected.as_slice()))
        .collect();
    if let Some((position, turn)) = compensator.uncertainties(&solved, pose) {
        let solved_rows = out.iter_mut().filter(|r| r.solution.is_some());
        for (k, row) in solved_rows.enumerate() {
            row.uncertainty_m = Some(position[k]);
            row.orientation_uncertainty_rad = turn.as_ref().map(|t| t[k]);
        }
    }
    Ok(Program {
        carried,
        joints: model
            .rows
            .iter()
            .map(|r| (r.joint.clone(), r.kind == JointKind::Prismatic))
            .collect(),
        pose,
        frame,
        moved: joints
            .iter()
            .map(|&k| model.rows[k].joint.clone())
            .collect(),
        rows: out,
        findings,
    })
}

/// The output row of one input row: flagged `invalid` when it could not be
/// read, else solved and flagged when its command should not be used.
fn solve(
    saved: &Saved,
    compensator: &Compensator<'_>,
    input: Input,
    pose_calibration: bool,
    read: read::Read,
    seed: &mut Vec<f64>,
) -> Row {
    let mut row = Row {
        line: read.line,
        carried: read.carried,
        solution: None,
        uncertainty_m: None,
        orientation_uncertainty_rad: None,
        flag: None,
        message: String::new(),
    };
    let (target, given) = match read.content {
        Ok(c) => c,
        Err(message) => {
            row.flag = Some(Flag::Invalid);
            row.message = message;
            return row;
        }
    };
    let limits = given.as_ref().and_then(|q| outside_limits(saved, q));
    let (mut solution, why) =
        solve_row(compensator, input, pose_calibration, (target, given), seed);
    row.message = why;
    if let Some(m) = limits {
        solution.flag = Some(Flag::Limits);
        row.message = m;
    } else if row.message.is_empty() {
        row.message = match solution.flag {
            Some(Flag::Unreached) => format!(
                "the identified model stops {:.3} mm from the target",
                solution.predicted.position_m * 1e3
            ),
            Some(Flag::Limits) => format!(
                "a joint limit stops the identified model {:.3} mm from the target",
                solution.predicted.position_m * 1e3
            ),
            Some(Flag::Singular) => {
                "close to a singularity: the correction is sensitive to every error".into()
            }
            _ => String::new(),
        };
    }
    row.flag = solution.flag;
    row.solution = Some(solution);
    row
}

#[cfg(test)]
mod tests;
