//! CSV tables of numbers: a header row of column names, then one record a
//! line, streamed: a row's cells are parsed as numbers only for the
//! columns asked for, so a column that is not used (a capture's timestamp)
//! may hold anything. Lines with quoted fields are split by the `csv`
//! crate; a quoted field may hold commas but not line breaks, so that every
//! message names the file's own line.
//!
//! Accepted: `,` separators, surrounding spaces, CRLF line endings, a UTF-8
//! byte-order mark, blank lines and lines starting with `#` (skipped),
//! quoted fields. Every cell read must be a finite number.

use std::borrow::Cow;
use std::collections::HashMap;

/// Most columns a table may have (no robot's capture file comes near it).
pub const MAX_COLUMNS: usize = 10_000;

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
    /// More columns than [`MAX_COLUMNS`].
    #[error("line {line}: {columns} columns, more than the {MAX_COLUMNS} accepted")]
    TooManyColumns {
        /// Header line.
        line: usize,
        /// Columns found.
        columns: usize,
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
    /// Malformed CSV (an unterminated quote, bytes that are not UTF-8).
    #[error("line {line}: {message}")]
    Malformed {
        /// Where the reader stopped.
        line: usize,
        /// The reader's explanation.
        message: String,
    },
    /// A header but no records.
    #[error("the file has a header but no data rows")]
    NoRows,
}

/// One record: its line and its cells.
#[derive(Clone, Debug)]
pub struct Row<'a> {
    line: usize,
    cells: Vec<Cow<'a, str>>,
}

/// A table being read: the header, then [`Table::rows`].
pub struct Table<'a> {
    header: Vec<String>,
    lines: std::iter::Enumerate<std::str::Lines<'a>>,
}

/// Whether a line holds no record: blank, or a `#` comment.
fn skipped(line: &str) -> bool {
    let t = line.trim();
    t.is_empty() || t.starts_with('#')
}

/// The cells of one line. Quoted fields go through the `csv` crate; a line
/// without quotes is split at its commas directly. A quoted field cannot
/// span lines (the line numbers of messages stay the file's own).
fn cells(text: &str, line: usize) -> Result<Vec<Cow<'_, str>>, TableError> {
    let text = text.trim_end_matches('\r');
    if !text.contains('"') {
        return Ok(text.split(',').map(|c| Cow::Borrowed(c.trim())).collect());
    }
    let text = &quotes_at_field_edges(text);
    let mut reader = ::csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(::csv::Trim::All)
        .from_reader(text.as_bytes());
    let mut record = ::csv::StringRecord::new();
    let malformed = |message: String| TableError::Malformed { line, message };
    match reader.read_record(&mut record) {
        Ok(true) => {}
        Ok(false) => return Ok(vec![Cow::Borrowed("")]),
        Err(e) => return Err(malformed(e.to_string())),
    }
    // A quote left open swallows the rest: the record ends past the line.
    let mut rest = ::csv::StringRecord::new();
    if reader.read_record(&mut rest).unwrap_or(false) || text.matches('"').count() % 2 == 1 {
        return Err(malformed("a quoted field is not closed on its line".into()));
    }
    Ok(record.iter().map(|c| Cow::Owned(c.to_string())).collect())
}

/// `line` with the spaces between a field's edge and its opening or closing
/// quote left out: `a, "b" ,c` is meant as `a,"b",c`, which the CSV parser
/// reads as quoting (a quote after spaces is text to it). A quote inside a
/// field stays text, and a quoted field's content is kept whole: a name
/// that itself begins and ends with a quote reads back as written.
fn quotes_at_field_edges(line: &str) -> String {
    let chars: Vec<char> = line.chars().collect();
    let mut out = String::with_capacity(line.len());
    let (mut quoted, mut i) = (false, 0);
    let spaces_from = |mut j: usize| {
        while j < chars.len() && chars[j].is_whitespace() {
            j += 1;
        }
        j
    };
    while i < chars.len() {
        let c = chars[i];
        if quoted {
            out.push(c);
            if c == '"' {
                if chars.get(i + 1) == Some(&'"') {
                    out.push('"');
                    i += 2;
                    continue;
                }
                quoted = false;
                let j = spaces_from(i + 1);
                if j == chars.len() || chars[j] == ',' {
                    i = j;
                    continue;
                }
            }
            i += 1;
            continue;
        }
        let at_start = out.is_empty() || out.ends_with(',');
        if at_start && c.is_whitespace() {
            let j = spaces_from(i);
            if chars.get(j) == Some(&'"') {
                i = j;
                continue;
            }
        }
        if at_start && c == '"' {
            quoted = true;
        }
        out.push(c);
        i += 1;
    }
    out
}

impl<'a> Table<'a> {
    /// Reads the header of `text`.
    pub fn new(text: &'a str) -> Result<Table<'a>, TableError> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut lines = text.lines().enumerate();
        let (header_line, header) = loop {
            match lines.next() {
                None => return Err(TableError::Empty),
                Some((_, l)) if skipped(l) => continue,
                Some((i, l)) => break (i + 1, l),
            }
        };
        let header: Vec<String> = cells(header, header_line)?
            .iter()
            .map(|c| c.to_string())
            .collect();
        if header.len() > MAX_COLUMNS {
            return Err(TableError::TooManyColumns {
                line: header_line,
                columns: header.len(),
            });
        }
        check_header(&header, header_line)?;
        Ok(Table { header, lines })
    }

    /// The column names, in file order.
    pub fn header(&self) -> &[String] {
        &self.header
    }

    /// Index of the column named `name`.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// The records, each as long as the header (blank and comment lines skipped).
    pub fn rows(&mut self) -> impl Iterator<Item = Result<Row<'a>, TableError>> + use<'_, 'a> {
        let expected = self.header.len();
        self.lines
            .by_ref()
            .filter(|(_, l)| !skipped(l))
            .map(move |(i, l)| {
                let line = i + 1;
                let cells = cells(l, line)?;
                if cells.len() != expected {
                    return Err(TableError::Ragged {
                        line,
                        expected,
                        found: cells.len(),
                    });
                }
                Ok(Row { line, cells })
            })
    }
}

/// Names present, distinct (in linear time), and not one column holding
/// another separator.
fn check_header(header: &[String], line: usize) -> Result<(), TableError> {
    if let [only] = header {
        for (c, separator) in [(';', "';'"), ('\t', "tabs"), ('|', "'|'")] {
            if only.contains(c) {
                return Err(TableError::NotCommaSeparated { line, separator });
            }
        }
    }
    let mut seen: HashMap<&str, usize> = HashMap::with_capacity(header.len());
    for (i, name) in header.iter().enumerate() {
        if name.is_empty() {
            return Err(TableError::EmptyColumnName {
                line,
                column: i + 1,
            });
        }
        if let Some(&j) = seen.get(name.as_str()) {
            return Err(TableError::DuplicateColumn {
                line,
                name: name.clone(),
                first: j + 1,
                second: i + 1,
            });
        }
        seen.insert(name, i);
    }
    Ok(())
}

impl Row<'_> {
    /// The record's line in the file.
    pub fn line(&self) -> usize {
        self.line
    }

    /// Cell `col` as text, trimmed (empty when missing).
    pub fn text(&self, col: usize) -> &str {
        self.cells.get(col).map_or("", |c| c.as_ref())
    }

    /// Cell `col` as a finite number; `name` is its column, for messages.
    pub fn number(&self, col: usize, name: &str) -> Result<f64, TableError> {
        let value = self.cells.get(col).map_or("", |c| c.as_ref());
        let v: f64 = value.parse().map_err(|_| TableError::NotNumber {
            line: self.line,
            column: name.to_string(),
            value: value.to_string(),
        })?;
        if !v.is_finite() {
            return Err(TableError::NotFinite {
                line: self.line,
                column: name.to_string(),
                value: value.to_string(),
            });
        }
        Ok(v)
    }
}

/// A table of numbers read whole: every cell of every column parsed.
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

/// Parses a CSV table whose every cell is a number.
pub fn parse_csv(text: &str) -> Result<NumericTable, TableError> {
    let mut table = Table::new(text)?;
    let header = table.header().to_vec();
    let mut rows = Vec::new();
    let mut lines = Vec::new();
    for row in table.rows() {
        let row = row?;
        let values = (0..header.len())
            .map(|c| row.number(c, &header[c]))
            .collect::<Result<Vec<f64>, _>>()?;
        rows.push(values);
        lines.push(row.line());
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
    fn reads_crlf_comments_spaces_and_quotes() {
        let t =
            parse_csv("\u{feff}# joints\r\n a , \"b\"\r\n1, -.5e-3\r\n\r\n2,\"3\"\r\n").unwrap();
        assert_eq!(t.header, ["a", "b"]);
        assert_eq!(t.rows, vec![vec![1.0, -0.5e-3], vec![2.0, 3.0]]);
        assert_eq!(t.lines, [3, 5]);
        // Spaces at a quoted field's edges are not part of it; quotes that a
        // name itself holds (written doubled) are.
        assert_eq!(
            cells(r#"a, "b" ,"""c""", "d,e" "#, 1).unwrap(),
            ["a", "b", "\"c\"", "d,e"]
        );
        assert_eq!(cells(r#"x "y" z,w"#, 1).unwrap(), ["x \"y\" z", "w"]);
    }

    #[test]
    fn unread_columns_may_hold_anything() {
        let mut t = Table::new("time,q\n\"2026-12-15T06:00:00, UTC\",0.5\n").unwrap();
        let rows: Vec<Row> = t.rows().collect::<Result<_, _>>().unwrap();
        assert_eq!(rows[0].number(1, "q").unwrap(), 0.5);
        assert!(rows[0].number(0, "time").is_err());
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
        let e = parse_csv("a,b\n\"1,2\n").unwrap_err().to_string();
        assert!(e.contains("line"), "{e}");
        assert_eq!(parse_csv("\n# x\n").unwrap_err(), TableError::Empty);
        assert_eq!(parse_csv("a,b\n").unwrap_err(), TableError::NoRows);
        let wide = (0..=MAX_COLUMNS)
            .map(|i| format!("c{i}"))
            .collect::<Vec<_>>()
            .join(",");
        assert!(matches!(
            parse_csv(&wide).unwrap_err(),
            TableError::TooManyColumns { .. }
        ));
    }
}
