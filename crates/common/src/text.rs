//! Text as robocal writes it: CSV through the csv crate (quoting what a CSV
//! reader would otherwise split or join), numbers in their shortest
//! round-trip digits, and lengths for people in mm.

/// A CSV text being written: optional `#` comment lines, a header, records.
/// Cells holding a comma, a quote or a line break, or beginning with `#`,
/// are quoted (doubling quotes), as the csv crate's readers and every
/// spreadsheet expect.
pub struct CsvText {
    writer: csv::Writer<Vec<u8>>,
}

impl Default for CsvText {
    fn default() -> Self {
        CsvText::new()
    }
}

impl CsvText {
    /// An empty text.
    pub fn new() -> CsvText {
        CsvText::after(Vec::new())
    }

    /// A text whose first lines are `comment`, each written after `# `
    /// (a comment line may not hold a line break: it is cut there).
    pub fn with_comments(comment: &[&str]) -> CsvText {
        let mut start = Vec::new();
        for line in comment {
            let line = line.split(['\n', '\r']).next().unwrap_or_default();
            start.extend_from_slice(b"# ");
            start.extend_from_slice(line.as_bytes());
            start.push(b'\n');
        }
        CsvText::after(start)
    }

    fn after(start: Vec<u8>) -> CsvText {
        CsvText {
            writer: csv::WriterBuilder::new()
                .flexible(true)
                // A cell that begins with '#' is quoted: at the start of a
                // line it would read back as a comment.
                .comment(Some(b'#'))
                .terminator(csv::Terminator::Any(b'\n'))
                .from_writer(start),
        }
    }

    /// Writes one record (the header is a record too).
    pub fn record<I, T>(&mut self, cells: I)
    where
        I: IntoIterator<Item = T>,
        T: AsRef<[u8]>,
    {
        // Writing into memory cannot fail.
        let _ = self.writer.write_record(cells);
    }

    /// Writes one cell of the record being written.
    pub fn field(&mut self, cell: impl AsRef<[u8]>) {
        let _ = self.writer.write_field(cell);
    }

    /// Ends the record whose cells [`CsvText::field`] wrote.
    pub fn end_record(&mut self) {
        let _ = self.writer.write_record(None::<&[u8]>);
    }

    /// The text.
    pub fn finish(self) -> String {
        let bytes = self.writer.into_inner().unwrap_or_default();
        String::from_utf8(bytes).unwrap_or_default()
    }
}

/// A number in the shortest form that reads back exactly (Rust's and every
/// CSV reader's parse).
pub fn number(v: f64) -> String {
    ryu::Buffer::new().format(v).to_string()
}

/// A number as PyYAML, serde_yaml and every CSV reader read it back
/// exactly: shortest round-trip digits, always with a decimal point, and a
/// signed exponent (PyYAML, which xacro uses, reads `1e-5` as a string).
pub fn yaml_number(v: f64) -> String {
    let s = number(v);
    let (mantissa, exponent) = match s.split_once('e') {
        Some((m, e)) => (m.to_string(), Some(e.to_string())),
        None => (s, None),
    };
    let mantissa = if mantissa.contains('.') {
        mantissa
    } else {
        mantissa + ".0"
    };
    match exponent {
        None => mantissa,
        Some(e) if e.starts_with('-') => format!("{mantissa}e{e}"),
        Some(e) => format!("{mantissa}e+{e}"),
    }
}

/// A length (m) in mm with 4 decimals (also mrad of an angle in rad); a
/// value that rounds to zero shows as 0.0000, never -0.0000.
pub fn mm(v: f64) -> String {
    fixed(v * 1e3, 4)
}

/// `v` with `digits` decimals; a value that rounds to zero has no sign
/// ("0.0000", never "-0.0000").
pub fn fixed(v: f64, digits: usize) -> String {
    let s = format!("{v:.digits$}");
    match s.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => s,
    }
}

/// [`mm`] of a value that may be missing or not finite: "—" then.
pub fn mm_or_dash(v: Option<f64>) -> String {
    v.filter(|v| v.is_finite()).map_or("—".into(), mm)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_are_quoted_only_when_a_reader_needs_it() {
        let mut t = CsvText::with_comments(&["robocal: a table", "second\nline cut"]);
        t.record(["a", "b,c", "say \"hi\"", "x\ny", "", "c\rr"]);
        t.field("1");
        t.field("2");
        t.end_record();
        assert_eq!(
            t.finish(),
            "# robocal: a table\n# second\na,\"b,c\",\"say \"\"hi\"\"\",\"x\ny\",,\"c\rr\"\n1,2\n"
        );
    }

    /// Names as URDFs may hold them (commas, quotes, comment markers and
    /// YAML's specials inside, separators, Unicode, inner spaces), generated
    /// from a fixed seed: each one robocal-model lets in reads back exactly
    /// from a CSV header and from a first cell, through robocal's reader.
    #[test]
    fn every_name_a_urdf_may_hold_round_trips_through_csv() {
        let alphabet: Vec<char> = "ab_Z09,\"';|#: {}[]&*!%@`-.é日本/\\ \t\n".chars().collect();
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut tried = 0;
        while tried < 2000 {
            let len = 1 + (next() % 8) as usize;
            let name: String = (0..len)
                .map(|_| alphabet[(next() % alphabet.len() as u64) as usize])
                .collect();
            if robocal_model::suggest::unwritable(&name).is_some() {
                continue;
            }
            tried += 1;
            let mut t = CsvText::new();
            t.record([name.as_str(), "x"]);
            t.record([name.as_str(), "1"]);
            let text = t.finish();
            let mut table = robocal_solver::csv::Table::new(&text)
                .unwrap_or_else(|e| panic!("{name:?}: {e} in {text:?}"));
            assert_eq!(table.header(), [name.clone(), "x".to_string()], "{text:?}");
            let rows: Vec<_> = table.rows().collect::<Result<_, _>>().unwrap();
            assert_eq!(rows.len(), 1, "{name:?}: {text:?}");
            assert_eq!(rows[0].text(0), name, "{text:?}");
        }
    }

    /// A carried cell that begins with '#' (a point id copied from a
    /// quoted input cell) is quoted, so its row is no comment.
    #[test]
    fn a_first_cell_beginning_with_a_hash_is_not_a_comment() {
        let mut t = CsvText::new();
        t.record(["id", "x"]);
        t.record(["#12", "1"]);
        let text = t.finish();
        assert_eq!(text, "id,x\n\"#12\",1\n");
        let mut table = robocal_solver::csv::Table::new(&text).unwrap();
        let rows: Vec<_> = table.rows().collect::<Result<_, _>>().unwrap();
        assert_eq!(rows.len(), 1);
        assert_eq!(rows[0].text(0), "#12");
    }

    #[test]
    fn values_that_round_to_zero_have_no_sign() {
        assert_eq!(mm(-4e-8), "0.0000");
        assert_eq!(mm(-0.0), "0.0000");
        assert_eq!(mm(-6e-8), "-0.0001");
        assert_eq!(fixed(-0.00004, 4), "0.0000");
        assert_eq!(fixed(-1.25, 1), "-1.2");
        assert_eq!(fixed(-3.0, 0), "-3");
    }

    #[test]
    fn numbers_read_back_exactly_and_as_pyyaml_floats() {
        for v in [
            0.0,
            -0.0,
            1.0,
            1e-5,
            -2.5e-12,
            123456.789,
            1e21,
            std::f64::consts::PI,
            0.1 + 0.2,
        ] {
            assert_eq!(number(v).parse::<f64>().unwrap().to_bits(), v.to_bits());
            let s = yaml_number(v);
            assert_eq!(s.parse::<f64>().unwrap().to_bits(), v.to_bits(), "{s}");
            // PyYAML's float: digits, a point, digits, an optional signed exponent.
            let (m, e) = s.split_once('e').unwrap_or((&s, ""));
            assert!(m.trim_start_matches('-').contains('.'), "{s}");
            assert!(
                e.is_empty() || e.starts_with('+') || e.starts_with('-'),
                "{s}"
            );
        }
        assert_eq!(mm(-0.0), "0.0000");
        assert_eq!(mm(1.23456e-3), "1.2346");
        assert_eq!(mm_or_dash(None), "—");
        assert_eq!(mm_or_dash(Some(f64::NAN)), "—");
    }
}
