//! Point groups: readings in which the tool point sits at one unknown
//! point (a ball in a socket, a pointer on a fiducial), as tracker-free
//! campaigns record them. A group is only its joint configurations; what
//! ties groups together (a known distance between two groups' points) is
//! declared beside them.
//!
//! The MUKCa layout (a block with two sockets on the table, a ball on the
//! hand) stores each group as a headerless CSV file: one configuration a
//! row, one column per moving joint in chain order (rad, m for prismatic
//! joints), nothing else. [`parse_joint_rows`] reads one such file's text;
//! finding the files is the configuration layer's.

/// One reading of a point group: the configuration and the line it came from.
#[derive(Clone, Debug, PartialEq)]
pub struct GroupReading {
    /// 1-based line of the file.
    pub line: usize,
    /// Joint values (rad, m), chain order.
    pub q: Vec<f64>,
}

/// The readings of one unknown point.
#[derive(Clone, Debug, PartialEq)]
pub struct PointGroup {
    /// Its name (e.g. `front_left/hole_0`).
    pub name: String,
    /// Its readings.
    pub readings: Vec<GroupReading>,
}

/// A known distance between the points of two groups.
#[derive(Clone, Debug, PartialEq)]
pub struct KnownDistance {
    /// Index of the first group.
    pub a: usize,
    /// Index of the second group.
    pub b: usize,
    /// The distance, m.
    pub distance_m: f64,
    /// Its tolerance (one σ), m.
    pub tolerance_m: f64,
}

/// Fewest readings a point group needs: one reading says nothing of its
/// point beyond where the nominal robot puts it.
pub const MIN_GROUP_READINGS: usize = 2;

/// What is wrong with a headerless joint file, and where.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum JointRowsError {
    /// A row with another number of values than the chain's joints.
    #[error("line {line}: {found} values, but the chain has {expected} moving joints (one column each, no header)")]
    Columns {
        /// The line.
        line: usize,
        /// Values found.
        found: usize,
        /// Moving joints.
        expected: usize,
    },
    /// A value that is not a number (a header row, a stray character).
    #[error("line {line}, column {column}: \"{value}\" is not a number (the file has no header: one configuration a row)")]
    NotNumber {
        /// The line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The cell.
        value: String,
    },
    /// NaN or infinite.
    #[error("line {line}, column {column}: {value} is not a finite number")]
    NotFinite {
        /// The line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The cell.
        value: String,
    },
    /// Fewer readings than [`MIN_GROUP_READINGS`].
    #[error("{readings} reading(s): a point group needs at least {MIN_GROUP_READINGS} configurations at its point")]
    FewReadings {
        /// Readings found.
        readings: usize,
    },
}

/// The rows of a headerless joint file with `joints` columns: blank lines
/// and lines starting with `#` skipped, values separated by commas (and
/// optional spaces), CRLF and a UTF-8 byte-order mark accepted.
pub fn parse_joint_rows(text: &str, joints: usize) -> Result<Vec<GroupReading>, JointRowsError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let row = raw.trim();
        if row.is_empty() || row.starts_with('#') {
            continue;
        }
        let cells: Vec<&str> = row.split(',').map(str::trim).collect();
        if cells.len() != joints {
            return Err(JointRowsError::Columns {
                line,
                found: cells.len(),
                expected: joints,
            });
        }
        let mut q = Vec::with_capacity(joints);
        for (c, cell) in cells.iter().enumerate() {
            let value: f64 = cell.parse().map_err(|_| JointRowsError::NotNumber {
                line,
                column: c + 1,
                value: (*cell).to_string(),
            })?;
            if !value.is_finite() {
                return Err(JointRowsError::NotFinite {
                    line,
                    column: c + 1,
                    value: (*cell).to_string(),
                });
            }
            q.push(value);
        }
        out.push(GroupReading { line, q });
    }
    if out.len() < MIN_GROUP_READINGS {
        return Err(JointRowsError::FewReadings {
            readings: out.len(),
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_read_with_their_lines() {
        let text = "\u{feff}# a comment\n0.1, 0.2,0.3\r\n\n-1e-3,2,3.5\n";
        let rows = parse_joint_rows(text, 3).unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!((rows[0].line, rows[0].q.clone()), (2, vec![0.1, 0.2, 0.3]));
        assert_eq!(
            (rows[1].line, rows[1].q.clone()),
            (4, vec![-1e-3, 2.0, 3.5])
        );
    }

    #[test]
    fn bad_rows_are_named_by_line_and_column() {
        let columns = parse_joint_rows("1,2,3\n1,2\n", 3).unwrap_err();
        assert_eq!(
            columns,
            JointRowsError::Columns {
                line: 2,
                found: 2,
                expected: 3
            }
        );
        assert!(columns.to_string().starts_with("line 2: 2 values"));
        let header = parse_joint_rows("j1,j2\n1,2\n", 2).unwrap_err();
        assert!(matches!(
            header,
            JointRowsError::NotNumber {
                line: 1,
                column: 1,
                ..
            }
        ));
        let nan = parse_joint_rows("1,2\n1,NaN\n", 2).unwrap_err();
        assert!(matches!(
            nan,
            JointRowsError::NotFinite {
                line: 2,
                column: 2,
                ..
            }
        ));
        let one = parse_joint_rows("1,2\n", 2).unwrap_err();
        assert_eq!(one, JointRowsError::FewReadings { readings: 1 });
        assert!(one.to_string().contains("at least 2"));
    }
}
