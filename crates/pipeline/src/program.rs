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

use nalgebra::{Isometry3, Quaternion, UnitQuaternion, Vector3};
use robocal_model::JointKind;
use robocal_solver::compensate::Target;
use robocal_solver::csv::Table;
use robocal_solver::measurement_file::MeasurementFileError;
use robocal_solver::{MeasurementKind, TableError};

use crate::compensation::{default_start, Compensator, Controlled, Flag, Solution};
use crate::error::Error;
use crate::plan::TargetFrame;
use crate::saved::Saved;

/// Most rows a program may have.
pub const MAX_ROWS: usize = 10_000_000;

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

/// How to compensate.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Targets or a trajectory.
    pub input: Input,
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
    /// Things the user should know (columns carried but perhaps meant to
    /// be read, a frame whose placement is unobservable).
    pub notes: Vec<String>,
}

/// A row as read.
struct Read {
    line: usize,
    carried: Vec<String>,
    /// Target and joints, or why the row cannot be used.
    content: Result<(Option<Target>, Option<Vec<f64>>), String>,
}

/// The columns found in the header.
struct Columns {
    position: Option<[usize; 3]>,
    quaternion: Option<[usize; 4]>,
    joints: Option<Vec<usize>>,
    carried: Vec<usize>,
}

fn bad_file(path: &Path, line: Option<usize>, message: String) -> Error {
    Error::Data {
        path: path.to_path_buf(),
        line,
        message,
    }
}

/// A group of columns: all present, none, or an error naming what is missing.
fn group(
    table: &Table<'_>,
    names: &[&str],
    what: &str,
    path: &Path,
) -> Result<Option<Vec<usize>>, Error> {
    let found: Vec<Option<usize>> = names.iter().map(|n| table.column(n)).collect();
    if found.iter().all(Option::is_none) {
        return Ok(None);
    }
    let missing: Vec<&str> = names
        .iter()
        .zip(&found)
        .filter(|(_, f)| f.is_none())
        .map(|(n, _)| *n)
        .collect();
    if !missing.is_empty() {
        return Err(bad_file(
            path,
            Some(1),
            format!(
                "{what} needs the columns {}; missing: {}",
                names.join(","),
                missing.join(",")
            ),
        ));
    }
    Ok(Some(found.into_iter().flatten().collect()))
}

fn columns(table: &Table<'_>, saved: &Saved, input: Input, path: &Path) -> Result<Columns, Error> {
    let joint_names = saved.calibrated.model.joint_names();
    let joints = group(table, &joint_names, "a joint configuration", path)?;
    let header = table.header().join(",");
    let (position, quaternion) = match input {
        Input::Targets => {
            let position = group(table, &["x", "y", "z"], "a target position", path)?;
            let quaternion = group(
                table,
                &["qw", "qx", "qy", "qz"],
                "a target orientation",
                path,
            )?;
            if position.is_none() {
                return Err(bad_file(
                    path,
                    Some(1),
                    format!("a targets file needs the columns x,y,z (m); the header is {header}"),
                ));
            }
            if quaternion.is_some() && saved.kind == MeasurementKind::Position {
                return Err(bad_file(
                    path,
                    Some(1),
                    format!(
                        "columns qw,qx,qy,qz give orientations, but the calibration in {} measured positions only, so it knows nothing of orientation errors; remove them (targets are then positions)",
                        saved.path.display()
                    ),
                ));
            }
            (
                position.map(|p| [p[0], p[1], p[2]]),
                quaternion.map(|q| [q[0], q[1], q[2], q[3]]),
            )
        }
        Input::Trajectory => {
            if joints.is_none() {
                return Err(bad_file(
                    path,
                    Some(1),
                    format!(
                        "a trajectory needs a column for every moving joint ({}); the header is {header}",
                        joint_names.join(",")
                    ),
                ));
            }
            (None, None)
        }
    };
    // Every column but the joints' (which the output holds corrected) is
    // carried, the targets' included, so that rows match by their content.
    let used: Vec<usize> = joints.iter().flatten().copied().collect();
    let carried: Vec<usize> = (0..table.header().len())
        .filter(|c| !used.contains(c))
        .collect();
    if let Some(&c) = carried
        .iter()
        .find(|&&c| RESULT_COLUMNS.contains(&table.header()[c].as_str()))
    {
        return Err(bad_file(
            path,
            Some(1),
            format!(
                "column '{}' is one that robocal compensate writes (a compensated file given as input?); remove it",
                table.header()[c]
            ),
        ));
    }
    Ok(Columns {
        position,
        quaternion,
        joints,
        carried,
    })
}

/// The columns the output adds after the joints.
const RESULT_COLUMNS: [&str; 8] = [
    "predicted_error_m",
    "uncertainty_m",
    "predicted_orientation_error_rad",
    "orientation_uncertainty_rad",
    "correction_rad",
    "correction_m",
    "flag",
    "message",
];

/// Notes on carried columns whose names suggest they were meant to be read:
/// an orientation robocal does not read, or a near miss of a joint's name.
fn carried_notes(names: &[String], saved: &Saved, input: Input) -> Vec<String> {
    let joints = saved.calibrated.model.joint_names();
    let mut notes = Vec::new();
    for n in names {
        let lower = n.to_ascii_lowercase();
        if input == Input::Targets
            && [
                "roll", "pitch", "yaw", "rx", "ry", "rz", "rpy", "a", "b", "c", "w",
            ]
            .contains(&lower.as_str())
        {
            notes.push(format!(
                "column '{n}' is carried unchanged, not read: orientations are qw,qx,qy,qz (a unit quaternion), and only for pose calibrations"
            ));
        } else if let Some(j) = joints.iter().find(|j| {
            let j = j.to_ascii_lowercase();
            j == lower || (lower.len() >= 3 && (j.contains(&lower) || lower.contains(&j)))
        }) {
            notes.push(format!(
                "column '{n}' is carried unchanged, not read as joint '{j}': a joint column's name is the joint's, exactly, and every joint needs one"
            ));
        }
    }
    notes
}

/// What [`read_rows`] found: the carried columns' names, every row (each
/// read or told why not), whether the targets have orientations, and notes.
type ReadRows = (Vec<String>, Vec<Read>, bool, Vec<String>);

/// Every row of `text`, each read or told why not.
fn read_rows(text: &str, saved: &Saved, input: Input, path: &Path) -> Result<ReadRows, Error> {
    let table_error = |e: TableError| Error::Measurements {
        path: path.to_path_buf(),
        cause: MeasurementFileError::Table(e),
    };
    let mut table = Table::new(text).map_err(table_error)?;
    let cols = columns(&table, saved, input, path)?;
    let names: Vec<String> = cols
        .carried
        .iter()
        .map(|&c| table.header()[c].clone())
        .collect();
    let model = &saved.calibrated.model;
    let mut rows = Vec::new();
    for row in table.rows() {
        if rows.len() == MAX_ROWS {
            return Err(bad_file(path, None, format!("more than {MAX_ROWS} rows")));
        }
        let row = match row {
            Ok(r) => r,
            // A row that cannot be split keeps its place, flagged.
            Err(e @ (TableError::Ragged { .. } | TableError::Malformed { .. })) => {
                let line = match &e {
                    TableError::Ragged { line, .. } | TableError::Malformed { line, .. } => *line,
                    _ => 0,
                };
                rows.push(Read {
                    line,
                    carried: vec![String::new(); names.len()],
                    content: Err(e.to_string()),
                });
                continue;
            }
            Err(e) => return Err(table_error(e)),
        };
        let carried = cols
            .carried
            .iter()
            .map(|&c| row.text(c).to_string())
            .collect();
        let number = |c: usize, n: &str| row.number(c, n).map_err(|e| e.to_string());
        let content = (|| {
            let joints = match &cols.joints {
                Some(js) => Some(
                    js.iter()
                        .zip(&model.rows)
                        .map(|(&c, r)| number(c, &r.joint))
                        .collect::<Result<Vec<f64>, String>>()?,
                ),
                None => None,
            };
            let target = match cols.position {
                None => None,
                Some(p) => {
                    let xyz =
                        Vector3::new(number(p[0], "x")?, number(p[1], "y")?, number(p[2], "z")?);
                    Some(match cols.quaternion {
                        None => Target::Position(xyz),
                        Some(q) => {
                            let q = Quaternion::new(
                                number(q[0], "qw")?,
                                number(q[1], "qx")?,
                                number(q[2], "qy")?,
                                number(q[3], "qz")?,
                            );
                            if (q.norm() - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
                                return Err(format!(
                                    "the quaternion (qw,qx,qy,qz) has norm {:.6}, not 1 (within {QUATERNION_NORM_TOLERANCE})",
                                    q.norm()
                                ));
                            }
                            Target::Pose(Isometry3::from_parts(
                                xyz.into(),
                                UnitQuaternion::new_normalize(q),
                            ))
                        }
                    })
                }
            };
            Ok((target, joints))
        })();
        rows.push(Read {
            line: row.line(),
            carried,
            content: content.map_err(|e| with_line(&e, row.line())),
        });
    }
    let notes = carried_notes(&names, saved, input);
    Ok((names, rows, cols.quaternion.is_some(), notes))
}

/// A row's message, starting with its line (`line N: ...`) whether the
/// table's message had it (`line N, column ...`) or not.
fn with_line(message: &str, line: usize) -> String {
    let rest = message
        .strip_prefix(&format!("line {line}, "))
        .or_else(|| message.strip_prefix(&format!("line {line}: ")))
        .unwrap_or(message);
    format!("line {line}: {rest}")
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
fn moving(saved: &Saved, names: &Option<Vec<String>>) -> Result<Vec<usize>, Error> {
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
                .ok_or_else(|| Error::Setting {
                    setting: "joints",
                    message: format!(
                        "'{n}' is not a moving joint of the calibrated chain ({})",
                        model.joint_names().join(", ")
                    ),
                })
        })
        .collect()
}

/// The marker and seed asked for exist.
fn check_settings(saved: &Saved, settings: &Settings) -> Result<(), Error> {
    let model = &saved.calibrated.model;
    if let Some(seed) = &settings.seed {
        if seed.len() != model.dof() {
            return Err(Error::Setting {
                setting: "seed joints",
                message: format!(
                    "{} values given, but the chain has {} joints ({})",
                    seed.len(),
                    model.dof(),
                    model.joint_names().join(", ")
                ),
            });
        }
        if let Some((v, r)) = seed.iter().zip(&model.rows).find(|(v, _)| !v.is_finite()) {
            return Err(Error::Setting {
                setting: "seed joints",
                message: format!("{} = {v} is not a finite number", r.joint),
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
) -> Result<Program, Error> {
    check_settings(saved, settings)?;
    let model = &saved.calibrated.model;
    let joints = moving(saved, &settings.joints)?;
    let frame = settings.frame.unwrap_or_else(|| saved.default_frame());
    let (carried, rows, orientations, mut notes) = read_rows(text, saved, settings.input, path)?;
    if frame == TargetFrame::Base && saved.report.frames.estimated {
        notes.push(
            "targets in the base link frame, but the calibration estimated the measurement frame: the base link's placement is not observable, so base-frame positions carry its unknown offset, which the uncertainties leave out".into(),
        );
    }
    let compensator = Compensator::new(
        &saved.nominal,
        &saved.calibrated,
        saved.covariance.as_ref(),
        frame,
        settings.controlled,
        joints.clone(),
    )?;
    let pose_calibration = saved.kind == MeasurementKind::Pose;
    let mut out: Vec<Row> = Vec::with_capacity(rows.len());
    let mut seed = settings
        .seed
        .clone()
        .unwrap_or_else(|| default_start(model));
    for read in rows {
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
                out.push(row);
                continue;
            }
        };
        let limits = given.as_ref().and_then(|q| outside_limits(saved, q));
        let (mut solution, why) = solve_row(
            &compensator,
            settings.input,
            pose_calibration,
            (target, given),
            &mut seed,
        );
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
        out.push(row);
    }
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
        notes,
    })
}

/// "1 row", "n rows".
fn count(n: usize) -> String {
    if n == 1 {
        "1 row".into()
    } else {
        format!("{n} rows")
    }
}

/// A number for the output: shortest round-trip form.
fn number(v: f64) -> String {
    let mut b = ryu::Buffer::new();
    b.format(v).to_string()
}

/// A CSV cell: quoted when it holds a comma, quote or line break.
pub(crate) fn cell(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

impl Program {
    /// Whether the chain has a prismatic joint (then `correction_m` is written).
    fn has_prismatic(&self) -> bool {
        self.joints.iter().any(|(_, p)| *p)
    }

    /// The largest change of a revolute (rad) or, for `prismatic`, a
    /// prismatic joint (m) in `s`.
    fn largest_correction(&self, s: &Solution, prismatic: bool) -> f64 {
        self.joints
            .iter()
            .zip(s.q_corrected.iter().zip(&s.q_nominal))
            .filter(|((_, p), _)| *p == prismatic)
            .map(|(_, (c, n))| (c - n).abs())
            .fold(0.0, f64::max)
    }

    /// The output CSV's header.
    pub fn header(&self) -> Vec<String> {
        let mut h: Vec<String> = self.carried.clone();
        h.extend(self.joints.iter().map(|(n, _)| n.clone()));
        h.push("predicted_error_m".into());
        h.push("uncertainty_m".into());
        if self.pose {
            h.push("predicted_orientation_error_rad".into());
            h.push("orientation_uncertainty_rad".into());
        }
        h.push("correction_rad".into());
        if self.has_prismatic() {
            h.push("correction_m".into());
        }
        h.push("flag".into());
        h.push("message".into());
        h
    }

    /// The output CSV.
    pub fn csv(&self) -> String {
        let mut out = self
            .header()
            .iter()
            .map(|h| cell(h))
            .collect::<Vec<_>>()
            .join(",");
        out.push('\n');
        let opt = |v: Option<f64>| v.map(number).unwrap_or_default();
        for row in &self.rows {
            let mut cells: Vec<String> = row.carried.iter().map(|c| cell(c)).collect();
            match &row.solution {
                Some(s) => {
                    cells.extend(s.q_corrected.iter().map(|&v| number(v)));
                    cells.push(number(s.predicted.position_m));
                    cells.push(opt(row.uncertainty_m));
                    if self.pose {
                        cells.push(number(s.predicted.orientation_rad));
                        cells.push(opt(row.orientation_uncertainty_rad));
                    }
                    cells.push(number(self.largest_correction(s, false)));
                    if self.has_prismatic() {
                        cells.push(number(self.largest_correction(s, true)));
                    }
                }
                None => {
                    let blanks = self.joints.len()
                        + 3
                        + 2 * usize::from(self.pose)
                        + usize::from(self.has_prismatic());
                    cells.extend(std::iter::repeat_n(String::new(), blanks));
                }
            }
            cells.push(row.flag.map(Flag::as_str).unwrap_or_default().into());
            cells.push(cell(&row.message));
            out += &cells.join(",");
            out.push('\n');
        }
        out
    }

    /// How many rows carry each flag.
    pub fn flag_counts(&self) -> Vec<(Flag, usize)> {
        [Flag::Invalid, Flag::Limits, Flag::Unreached, Flag::Singular]
            .into_iter()
            .map(|f| (f, self.rows.iter().filter(|r| r.flag == Some(f)).count()))
            .filter(|(_, n)| *n > 0)
            .collect()
    }

    /// A few lines for the terminal: rows, flags (with the first lines of
    /// each), the predicted error and uncertainty, the largest correction
    /// ([`Program::notes`] are not among them).
    pub fn summary(&self) -> String {
        let solved: Vec<&Row> = self.rows.iter().filter(|r| r.solution.is_some()).collect();
        let frame = match self.frame {
            TargetFrame::Base => "the base link frame",
            TargetFrame::Measurement => "the measurement frame",
        };
        let mut s = format!(
            "{} compensated in {frame}, moving {}\n",
            count(self.rows.len()),
            self.moved.join(", ")
        );
        let ok: Vec<&&Row> = solved.iter().filter(|r| r.flag.is_none()).collect();
        if !ok.is_empty() {
            let max = |f: &dyn Fn(&Row) -> Option<f64>| {
                ok.iter()
                    .filter_map(|r| f(r))
                    .fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.max(v))))
            };
            let predicted = max(&|r| r.solution.as_ref().map(|s| s.predicted.position_m));
            let sigma = max(&|r| r.uncertainty_m);
            let correction = max(&|r| {
                r.solution
                    .as_ref()
                    .map(|s| self.largest_correction(s, false))
            });
            s += &format!(
                "{} unflagged: predicted error up to {:.2e} mm, 1σ uncertainty up to {}, largest joint correction {:.4} mrad\n",
                count(ok.len()),
                predicted.unwrap_or(0.0) * 1e3,
                sigma.map_or("unknown (no covariance)".into(), |v| format!("{:.4} mm", v * 1e3)),
                correction.unwrap_or(0.0) * 1e3
            );
        }
        for (flag, n) in self.flag_counts() {
            let lines: Vec<String> = self
                .rows
                .iter()
                .filter(|r| r.flag == Some(flag))
                .take(5)
                .map(|r| with_line(&r.message, r.line))
                .collect();
            let more = if n > lines.len() {
                format!("; and {} more", n - lines.len())
            } else {
                String::new()
            };
            s += &format!(
                "{} flagged {}: {}{more}\n",
                count(n),
                flag.as_str(),
                lines.join("; ")
            );
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_start_with_their_line_and_cells_are_quoted_when_needed() {
        assert_eq!(
            with_line("line 4, column 'x': nan", 4),
            "line 4: column 'x': nan"
        );
        assert_eq!(with_line("line 4: 3 values", 4), "line 4: 3 values");
        assert_eq!(with_line("bad norm", 7), "line 7: bad norm");
        assert_eq!(cell("plain"), "plain");
        assert_eq!(cell("a,b"), "\"a,b\"");
        assert_eq!(cell("say \"hi\""), "\"say \"\"hi\"\"\"");
        let table = robocal_solver::csv::Table::new("v\n\"a,b\"\n")
            .unwrap()
            .header()
            .to_vec();
        assert_eq!(table, ["v"]);
    }
}
