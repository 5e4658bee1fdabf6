//! Reading a program: its columns checked (groups whole, none of the
//! output's own), every row read or told why not, and the carried columns
//! whose names suggest they were meant to be read.

use std::path::Path;

use nalgebra::{Isometry3, Quaternion, UnitQuaternion, Vector3};
use robocal_common::{Finding, FindingKind};
use robocal_model::{JointKind, KinematicModel};
use robocal_saved::Saved;
use robocal_solver::compensate::Target;
use robocal_solver::csv::{Row, Table};
use robocal_solver::{MeasurementKind, TableError};

use super::{Input, InputUnits, MAX_ROWS, QUATERNION_NORM_TOLERANCE};
use crate::error::{ColumnProblem, ProgramError};

/// A row's target and joints, or why the row cannot be used.
type RowContent = Result<(Option<Target>, Option<Vec<f64>>), String>;

/// A row as read.
pub(super) struct Read {
    pub(super) line: usize,
    pub(super) carried: Vec<String>,
    /// Target and joints, or why the row cannot be used.
    pub(super) content: RowContent,
}

/// The columns found in the header.
struct Columns {
    position: Option<[usize; 3]>,
    quaternion: Option<[usize; 4]>,
    joints: Option<Vec<usize>>,
    carried: Vec<usize>,
}

fn bad_columns(path: &Path, problem: ColumnProblem) -> ProgramError {
    ProgramError::Columns {
        path: path.to_path_buf(),
        problem: Box::new(problem),
    }
}

/// A group of columns: all present, none, or an error naming what is missing.
fn group(
    table: &Table<'_>,
    names: &[&str],
    what: &'static str,
    path: &Path,
) -> Result<Option<Vec<usize>>, ProgramError> {
    let found: Vec<Option<usize>> = names.iter().map(|n| table.column(n)).collect();
    if found.iter().all(Option::is_none) {
        return Ok(None);
    }
    let missing: Vec<String> = names
        .iter()
        .zip(&found)
        .filter(|(_, f)| f.is_none())
        .map(|(n, _)| n.to_string())
        .collect();
    if !missing.is_empty() {
        return Err(bad_columns(
            path,
            ColumnProblem::Partial {
                what,
                columns: names.iter().map(|n| n.to_string()).collect(),
                missing,
            },
        ));
    }
    Ok(Some(found.into_iter().flatten().collect()))
}

fn columns(
    table: &Table<'_>,
    saved: &Saved,
    input: Input,
    path: &Path,
) -> Result<Columns, ProgramError> {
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
                return Err(bad_columns(path, ColumnProblem::NoPosition { header }));
            }
            if quaternion.is_some() && saved.kind() == MeasurementKind::Position {
                return Err(bad_columns(
                    path,
                    ColumnProblem::Orientation {
                        calibration: saved.path.clone(),
                    },
                ));
            }
            (
                position.map(|p| [p[0], p[1], p[2]]),
                quaternion.map(|q| [q[0], q[1], q[2], q[3]]),
            )
        }
        Input::Trajectory => {
            if joints.is_none() {
                return Err(bad_columns(
                    path,
                    ColumnProblem::NoJoints {
                        joints: joint_names.iter().map(|n| n.to_string()).collect(),
                        header,
                    },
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
        return Err(bad_columns(
            path,
            ColumnProblem::Result {
                column: table.header()[c].clone(),
            },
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
pub(super) const RESULT_COLUMNS: [&str; 8] = [
    "predicted_error_m",
    "uncertainty_m",
    "predicted_orientation_error_rad",
    "orientation_uncertainty_rad",
    "correction_rad",
    "correction_m",
    "flag",
    "message",
];

/// Findings on carried columns whose names suggest they were meant to be
/// read: an orientation robocal does not read, or a near miss of a joint's
/// name.
fn carried_notes(names: &[String], saved: &Saved, input: Input) -> Vec<Finding> {
    let joints = saved.calibrated.model.joint_names();
    let mut notes: Vec<Finding> = Vec::new();
    for n in names {
        let lower = n.to_ascii_lowercase();
        if input == Input::Targets
            && [
                "roll", "pitch", "yaw", "rx", "ry", "rz", "rpy", "a", "b", "c", "w",
            ]
            .contains(&lower.as_str())
        {
            notes.push(FindingKind::OrientationColumn { column: n.clone() }.into());
        } else if let Some(j) = joints.iter().find(|j| {
            let j = j.to_ascii_lowercase();
            j == lower || (lower.len() >= 3 && (j.contains(&lower) || lower.contains(&j)))
        }) {
            notes.push(
                FindingKind::NearJointName {
                    column: n.clone(),
                    joint: j.to_string(),
                }
                .into(),
            );
        }
    }
    notes
}

/// What [`read_rows`] found.
pub(super) struct ReadRows {
    /// The carried columns' names.
    pub(super) carried: Vec<String>,
    /// Every row, each read or told why not.
    pub(super) rows: Vec<Read>,
    /// Whether the targets have orientations.
    pub(super) orientations: bool,
    /// What reading noticed.
    pub(super) findings: Vec<Finding>,
}

/// Every row of `text`, each read or told why not.
pub(super) fn read_rows(
    text: &str,
    saved: &Saved,
    input: Input,
    path: &Path,
    units: InputUnits,
) -> Result<ReadRows, ProgramError> {
    let table_error = |cause: TableError| ProgramError::Table {
        path: path.to_path_buf(),
        cause,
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
            return Err(ProgramError::TooManyRows {
                path: path.to_path_buf(),
                max: MAX_ROWS,
            });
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
        let content = row_content(&row, &cols, model, units);
        rows.push(Read {
            line: row.line(),
            carried,
            content: content.map_err(|e| with_line(&e, row.line())),
        });
    }
    Ok(ReadRows {
        findings: carried_notes(&names, saved, input),
        carried: names,
        rows,
        orientations: cols.quaternion.is_some(),
    })
}

/// The target and joints of a row, or why it cannot be used.
fn row_content(
    row: &Row<'_>,
    cols: &Columns,
    model: &KinematicModel,
    units: InputUnits,
) -> RowContent {
    let number = |c: usize, n: &str| row.number(c, n).map_err(|e| e.to_string());
    let joints = match &cols.joints {
        Some(js) => Some(
            js.iter()
                .zip(&model.rows)
                .map(|(&c, r)| {
                    let unit = match r.kind {
                        JointKind::Revolute => units.angle_rad,
                        JointKind::Prismatic => units.length_m,
                    };
                    number(c, &r.joint).map(|v| v * unit)
                })
                .collect::<Result<Vec<f64>, String>>()?,
        ),
        None => None,
    };
    let Some(p) = cols.position else {
        return Ok((None, joints));
    };
    let xyz =
        Vector3::new(number(p[0], "x")?, number(p[1], "y")?, number(p[2], "z")?) * units.length_m;
    let target = match cols.quaternion {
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
    };
    Ok((Some(target), joints))
}

/// A row's message, starting with its line (`line N: ...`) whether the
/// table's message had it (`line N, column ...`) or not.
pub(super) fn with_line(message: &str, line: usize) -> String {
    let rest = message
        .strip_prefix(&format!("line {line}, "))
        .or_else(|| message.strip_prefix(&format!("line {line}: ")))
        .unwrap_or(message);
    format!("line {line}: {rest}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_start_with_their_line() {
        assert_eq!(
            with_line("line 4, column 'x': nan", 4),
            "line 4: column 'x': nan"
        );
        assert_eq!(with_line("line 4: 3 values", 4), "line 4: 3 values");
        assert_eq!(with_line("bad norm", 7), "line 7: bad norm");
    }
}
