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
            cells.push(row.message.clone());
            out.record(&cells);
        }
        out.finish()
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
