//! Numeric CSV tables: a header row of column names, then one record a row.
//!
//! Accepted: `,` separators, surrounding spaces, CRLF line endings, a UTF-8
//! byte-order mark, blank lines and lines starting with `#` (skipped),
//! header names in double quotes. Every cell must be a finite number.

/// A parsed table: column names and numeric rows.
#[derive(Clone, Debug, PartialEq)]
pub struct NumericTable {
    /// Column names, in file order.
    pub header: Vec<String>,
    /// One entry per record, each as long as the header.
    pub rows: Vec<Vec<f64>>,
    /// 1-based file line of each record (for messages).
    pub lines: Vec<usize>,
}

impl NumericTable {
    /// Index of the column named `name`.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }
}

/// What is wrong with a table, and where.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TableError {
    /// Nothing but blank or comment lines.
    #[error("the file is empty: expected a header row of column names")]
    Empty,
    /// The header names a column twice.
    #[error(
        "line {line}: column '{name}' appears twice in the header (columns {first} and {second})"
    )]
    DuplicateColumn {
        /// Header line.
        line: usize,
        /// The repeated name.
        name: String,
        /// 1-based first position.
        first: usize,
        /// 1-based second position.
        second: usize,
    },
    /// A header cell is empty.
    #[error("line {line}: column {column} of the header has no name")]
    EmptyColumnName {
        /// Header line.
        line: usize,
        /// 1-based column.
        column: usize,
    },
    /// A record has another number of cells than the header.
    #[error("line {line}: {found} values, but the header has {expected} columns")]
    Ragged {
        /// Record line.
        line: usize,
        /// Header width.
        expected: usize,
        /// Cells found.
        found: usize,
    },
    /// A cell is not a number.
    #[error("line {line}, column '{column}': \"{value}\" is not a number")]
    NotNumber {
        /// Record line.
        line: usize,
        /// Column name.
        column: String,
        /// The cell.
        value: String,
    },
    /// A cell is NaN or infinite.
    #[error("line {line}, column '{column}': {value} is not a finite number")]
    NotFinite {
        /// Record line.
        line: usize,
        /// Column name.
        column: String,
        /// The cell.
        value: String,
    },
    /// The header is one column holding another separator.
    #[error("line {line}: the columns are separated by {separator}; robocal reads comma-separated files")]
    NotCommaSeparated {
        /// Header line.
        line: usize,
        /// The separator found, described.
        separator: &'static str,
    },
    /// A header but no records.
    #[error("the file has a header but no data rows")]
    NoRows,
}

fn cells(line: &str) -> Vec<&str> {
    line.split(',').map(|c| c.trim()).collect()
}

/// Parses a numeric CSV table.
pub fn parse_csv(text: &str) -> Result<NumericTable, TableError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut records = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end_matches('\r')))
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let (header_line, header) = records.next().ok_or(TableError::Empty)?;
    let header: Vec<String> = cells(header)
        .into_iter()
        .map(|c| c.trim_matches('"').trim().to_string())
        .collect();
    if let [only] = header.as_slice() {
        for (c, separator) in [(';', "';'"), ('\t', "tabs"), ('|', "'|'")] {
            if only.contains(c) {
                return Err(TableError::NotCommaSeparated {
                    line: header_line,
                    separator,
                });
            }
        }
    }
    for (i, name) in header.iter().enumerate() {
        if name.is_empty() {
            return Err(TableError::EmptyColumnName {
                line: header_line,
                column: i + 1,
            });
        }
        if let Some(j) = header[..i].iter().position(|h| h == name) {
            return Err(TableError::DuplicateColumn {
                line: header_line,
                name: name.clone(),
                first: j + 1,
                second: i + 1,
            });
        }
    }
    let mut rows = Vec::new();
    let mut lines = Vec::new();
    for (line, record) in records {
        let values = cells(record);
        if values.len() != header.len() {
            return Err(TableError::Ragged {
                line,
                expected: header.len(),
                found: values.len(),
            });
        }
        let mut row = Vec::with_capacity(values.len());
        for (value, column) in values.iter().zip(&header) {
            let v: f64 = value.parse().map_err(|_| TableError::NotNumber {
                line,
                column: column.clone(),
                value: value.to_string(),
            })?;
            if !v.is_finite() {
                return Err(TableError::NotFinite {
                    line,
                    column: column.clone(),
                    value: value.to_string(),
                });
            }
            row.push(v);
        }
        rows.push(row);
        lines.push(line);
    }
    if rows.is_empty() {
        return Err(TableError::NoRows);
    }
    Ok(NumericTable {
        header,
        rows,
        lines,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_crlf_comments_and_spaces() {
        let t = parse_csv("\u{feff}# joints\r\n a , \"b\"\r\n1, -.5e-3\r\n\r\n2,3\r\n").unwrap();
        assert_eq!(t.header, ["a", "b"]);
        assert_eq!(t.rows, vec![vec![1.0, -0.5e-3], vec![2.0, 3.0]]);
        assert_eq!(t.lines, [3, 5]);
    }

    #[test]
    fn errors_name_line_and_column() {
        let e = parse_csv("a,b\n1,2\n3,x\n").unwrap_err().to_string();
        assert!(
            e.contains("line 3") && e.contains("'b'") && e.contains("\"x\""),
            "{e}"
        );
        let e = parse_csv("a,b\n1,NaN\n").unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("finite"), "{e}");
        let e = parse_csv("a,b\n1,2,3\n").unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("3 values"), "{e}");
        let e = parse_csv("a,a\n1,2\n").unwrap_err().to_string();
        assert!(e.contains("twice"), "{e}");
        assert_eq!(parse_csv("\n# x\n"), Err(TableError::Empty));
        assert_eq!(parse_csv("a,b\n"), Err(TableError::NoRows));
    }
}
