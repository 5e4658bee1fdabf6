//! A compensated program written out: the output CSV and a few lines for
//! the terminal.

use robocal_common::text::{number, CsvText};
use robocal_solver::compensate::{Flag, Solution, TargetFrame};

use super::read::with_line;
use super::{Program, Row};

/// "1 row", "n rows".
fn count(n: usize) -> String {
    if n == 1 {
        "1 row".into()
    } else {
        format!("{n} rows")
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

    /// The output CSV (cells quoted where a CSV reader needs it).
    pub fn csv(&self) -> String {
        let mut out = CsvText::new();
        out.record(self.header());
        let opt = |v: Option<f64>| v.map(number).unwrap_or_default();
        for row in &self.rows {
            let mut cells: Vec<String> = row.carried.clone();
            match &row.solution {
                Some(s) => {
                    // A row with no usable command carries no joint values:
                    // a script that ignores `flag` sends nothing.
                    if row.usable() {
                        cells.extend(s.q_corrected.iter().map(|&v| number(v)));
                    } else {
                        cells.extend(std::iter::repeat_n(String::new(), self.joints.len()));
                    }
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
            cells.push(row.message.clone());
            out.record(&cells);
        }
        out.finish()
    }

    /// How many rows have a command to send (unflagged or `singular`).
    pub fn usable(&self) -> usize {
        self.rows.iter().filter(|r| r.usable()).count()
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
    /// ([`Program::findings`] are not among them).
    pub fn summary(&self) -> String {
        let solved: Vec<&Row> = self.rows.iter().filter(|r| r.solution.is_some()).collect();
        let frame = match self.frame {
            TargetFrame::Base => "the base link frame",
            TargetFrame::Measurement => "the measurement frame",
        };
        let mut s = format!(
            "{} of {} compensated in {frame}, moving {}\n",
            self.usable(),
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
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use robocal_solver::compensate::PoseError;
    use robocal_solver::csv::Table;

    use super::*;

    fn solution(q_nominal: &[f64], dq: &[f64], flag: Option<Flag>) -> Solution {
        Solution {
            q_nominal: q_nominal.to_vec(),
            q_corrected: q_nominal.iter().zip(dq).map(|(q, d)| q + d).collect(),
            predicted: PoseError {
                position_m: 1.25e-7,
                orientation_rad: 2.5e-6,
            },
            flag,
        }
    }

    fn row(line: usize, solution: Option<Solution>, flag: Option<Flag>, message: &str) -> Row {
        Row {
            line,
            carried: vec![format!("p{line}"), "0.5".into()],
            uncertainty_m: solution.as_ref().map(|_| 3e-5),
            orientation_uncertainty_rad: solution.as_ref().map(|_| 4e-4),
            solution,
            flag,
            message: message.into(),
        }
    }

    /// Three joints (the middle one prismatic): a solved row, an invalid
    /// one, an unreached one.
    fn program(pose: bool, prismatic: bool) -> Program {
        let q = [0.1, 0.2, 0.3];
        let dq = [2e-3, -5e-3, -3e-3];
        Program {
            carried: vec!["point".into(), "x".into()],
            joints: vec![
                ("j1".into(), false),
                ("j2".into(), prismatic),
                ("j3".into(), false),
            ],
            pose,
            frame: TargetFrame::Base,
            moved: vec!["j1".into(), "j3".into()],
            rows: vec![
                row(2, Some(solution(&q, &dq, None)), None, ""),
                row(
                    3,
                    None,
                    Some(Flag::Invalid),
                    "column 'x': \"nan\", not a number",
                ),
                row(
                    4,
                    Some(solution(&q, &[0.0; 3], Some(Flag::Unreached))),
                    Some(Flag::Unreached),
                    "the nominal model reaches no closer than 2.000 mm",
                ),
            ],
            findings: Vec::new(),
        }
    }

    #[test]
    fn the_header_has_the_documented_columns_for_each_kind_of_program() {
        let plain = program(false, false).header();
        assert_eq!(
            plain,
            [
                "point",
                "x",
                "j1",
                "j2",
                "j3",
                "predicted_error_m",
                "uncertainty_m",
                "correction_rad",
                "flag",
                "message"
            ]
        );
        let full = program(true, true).header();
        assert_eq!(
            full[5..],
            [
                "predicted_error_m",
                "uncertainty_m",
                "predicted_orientation_error_rad",
                "orientation_uncertainty_rad",
                "correction_rad",
                "correction_m",
                "flag",
                "message"
            ]
        );
    }

    #[test]
    fn the_csv_reads_back_with_the_corrections_taken_per_joint_kind() {
        let p = program(true, true);
        let csv = p.csv();
        let mut table = Table::new(&csv).unwrap();
        assert_eq!(table.header(), p.header().as_slice());
        let col = |t: &Table<'_>, n: &str| t.column(n).unwrap();
        let (j2, rad, m, flag, message) = (
            col(&table, "j2"),
            col(&table, "correction_rad"),
            col(&table, "correction_m"),
            col(&table, "flag"),
            col(&table, "message"),
        );
        let (err, turn) = (
            col(&table, "predicted_error_m"),
            col(&table, "orientation_uncertainty_rad"),
        );
        let rows: Vec<_> = table.rows().map(Result::unwrap).collect();
        assert_eq!(rows.len(), 3);
        let num = |r: &robocal_solver::csv::Row<'_>, c: usize| r.text(c).parse::<f64>().unwrap();
        // Revolute j1, j3 moved 2 and 3 mrad; the prismatic j2 5 mm.
        assert!((num(&rows[0], rad) - 3e-3).abs() < 1e-15);
        assert!((num(&rows[0], m) - 5e-3).abs() < 1e-15);
        assert_eq!(num(&rows[0], j2), 0.2 - 5e-3);
        assert_eq!(num(&rows[0], err), 1.25e-7);
        assert_eq!(num(&rows[0], turn), 4e-4);
        assert_eq!(rows[0].text(flag), "");
        // The invalid row keeps its place and message, its numbers empty.
        assert_eq!(rows[1].text(0), "p3");
        assert!((2..flag).all(|c| rows[1].text(c).is_empty()));
        assert_eq!(rows[1].text(flag), "invalid");
        assert_eq!(rows[1].text(message), "column 'x': \"nan\", not a number");
        assert_eq!(rows[2].text(flag), "unreached");
        assert_eq!(num(&rows[2], rad), 0.0);
        // An unreached row has no command: its joint cells are empty, its
        // predicted error (why it is flagged) is written.
        assert!((2..5).all(|c| rows[2].text(c).is_empty()));
        assert_eq!(num(&rows[2], err), 1.25e-7);
    }

    #[test]
    fn a_chain_without_a_prismatic_joint_counts_every_joint_in_radians() {
        let p = program(false, false);
        let s = p.rows[0].solution.as_ref().unwrap();
        // |Δq| = 2, 5, 3 mrad: the largest is j2's.
        assert!((p.largest_correction(s, false) - 5e-3).abs() < 1e-15);
        assert_eq!(p.largest_correction(s, true), 0.0);
    }

    #[test]
    fn flags_are_counted_in_order_and_summarised_with_their_lines() {
        let mut p = program(false, false);
        assert_eq!(p.flag_counts(), [(Flag::Invalid, 1), (Flag::Unreached, 1)]);
        let s = p.summary();
        assert!(
            s.contains("1 of 3 rows compensated in the base link frame, moving j1, j3"),
            "{s}"
        );
        // One unflagged row: 1.25e-7 m is 1.25e-4 mm, σ 0.03 mm, Δq 5 mrad.
        assert!(
            s.contains("1 row unflagged: predicted error up to 1.25e-4 mm"),
            "{s}"
        );
        assert!(s.contains("up to 0.0300 mm"), "{s}");
        assert!(s.contains("largest joint correction 5.0000 mrad"), "{s}");
        assert!(
            s.contains("1 row flagged invalid: line 3: column 'x'"),
            "{s}"
        );
        // Five lines shown of each flag, the rest counted.
        for line in 5..12 {
            p.rows.push(row(line, None, Some(Flag::Invalid), "bad"));
        }
        let s = p.summary();
        assert!(s.contains("8 rows flagged invalid"), "{s}");
        // Lines 3 and 5..=8 shown; 9, 10, 11 counted.
        assert!(s.contains("line 8: bad; and 3 more"), "{s}");
        assert!(!s.contains("line 9"), "{s}");
    }

    #[test]
    fn a_summary_without_a_covariance_says_the_uncertainty_is_unknown() {
        let mut p = program(false, false);
        p.frame = TargetFrame::Measurement;
        for r in &mut p.rows {
            r.uncertainty_m = None;
        }
        let s = p.summary();
        assert!(s.contains("in the measurement frame"), "{s}");
        assert!(s.contains("unknown (no covariance)"), "{s}");
        assert_eq!(count(1), "1 row");
        assert_eq!(count(0), "0 rows");
    }
}
