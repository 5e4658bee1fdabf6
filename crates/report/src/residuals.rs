//! Per-reading residuals: one row per marker reading of the fit and
//! validation sets, with the measured position, the predictions before and
//! after calibration, their errors and the reading's robust weight.
//!
//! For cross-validation the validation rows are each reading's held-out
//! prediction (before: the frames-only fit of the other poses; after: their
//! calibration). For a simulation's fresh poses "measured" is the true
//! robot's noise-free position. Positions are in the measurement frame, m.
//! Readings with an orientation (pose data) also have their orientation
//! errors before and after, rad (the angle of the rotation between the
//! measured and the predicted frame); the cells are empty for position
//! readings, and the two columns may be missing in a residuals.csv written
//! before they existed.

use rayon::prelude::*;
use robocal_common::text::CsvText;

use robocal_config::setup::Validation;
use robocal_config::sources::Source;
use robocal_config::Setup;
use robocal_run::execute::Outcome;
use robocal_solver::calibrate::{predicted_positions, reading_orientation_errors};
use robocal_solver::Observation;

/// The residuals.csv header.
pub const HEADER: &str = "set,pose,line,marker,measured_x_m,measured_y_m,measured_z_m,before_x_m,before_y_m,before_z_m,after_x_m,after_y_m,after_z_m,error_before_m,error_after_m,weight,orientation_error_before_rad,orientation_error_after_rad";

/// The set a reading belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Set {
    /// The fitted poses.
    Fit,
    /// The validation's poses (held out, fresh, or from a validation file).
    Validation,
}

impl Set {
    /// `fit` or `validation`.
    pub fn as_str(self) -> &'static str {
        match self {
            Set::Fit => "fit",
            Set::Validation => "validation",
        }
    }
}

/// One reading.
#[derive(Clone, Debug, PartialEq)]
pub struct Residual {
    /// Fit or validation.
    pub set: Set,
    /// 1-based pose within its set: the fitted poses; the validation
    /// poses (simulated or file), or for cross-validation every pose of the
    /// campaign (with `fit: newest` the fit rows are the newest batch only).
    pub pose: usize,
    /// Its line in the measurement file, if it came from one.
    pub line: Option<usize>,
    /// The marker's number (as in the file; 1, 2, ... for simulations).
    pub marker: usize,
    /// Measured position, m.
    pub measured: [f64; 3],
    /// Predicted before calibration, m.
    pub before: [f64; 3],
    /// Predicted after calibration, m.
    pub after: [f64; 3],
    /// Robust weight of the pose in the fit (fit rows only).
    pub weight: Option<f64>,
    /// Orientation error before calibration, rad (readings with an orientation).
    pub orientation_before_rad: Option<f64>,
    /// Orientation error after calibration, rad.
    pub orientation_after_rad: Option<f64>,
}

impl Residual {
    /// Position error before calibration, m.
    pub fn error_before(&self) -> f64 {
        distance(&self.measured, &self.before)
    }

    /// Position error after calibration, m.
    pub fn error_after(&self) -> f64 {
        distance(&self.measured, &self.after)
    }
}

fn distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// Every reading of the fit, then of the validation.
pub fn rows(setup: &Setup, outcome: &Outcome) -> Vec<Residual> {
    let numbers: Vec<usize> = match &setup.source {
        Source::File(f) => f.data.markers.clone(),
        Source::Simulated(s) => (1..=s.frames.markers.len()).collect(),
    };
    let number = |k: usize| numbers.get(k).copied().unwrap_or(k + 1);
    let fitted = outcome.fitted();
    let before = predicted_positions(&outcome.baseline, &fitted);
    let after = predicted_positions(&outcome.fit.calibration.estimate, &fitted);
    let orientation_before = reading_orientation_errors(&outcome.baseline, &fitted);
    let orientation_after = reading_orientation_errors(&outcome.fit.calibration.estimate, &fitted);
    let weights = &outcome.fit.calibration.weights;
    let mut out = Vec::new();
    let readings = fitted
        .iter()
        .enumerate()
        .flat_map(|(i, o)| o.readings.iter().map(move |r| (i, o, r)));
    let orientations = orientation_before.into_iter().zip(orientation_after);
    for (((i, o, r), (b, a)), (ob, oa)) in readings.zip(before.iter().zip(&after)).zip(orientations)
    {
        out.push(Residual {
            orientation_before_rad: ob,
            orientation_after_rad: oa,
            set: Set::Fit,
            pose: i + 1,
            line: o.line,
            marker: number(r.marker),
            measured: r.position.into(),
            before: (*b).into(),
            after: (*a).into(),
            weight: weights.get(i).copied(),
        });
    }
    if let Some(v) = &outcome.validation {
        let source: Vec<Observation> = match (&setup.validation, &outcome.measured.truth) {
            (Some(Validation::File(f)), _) => f.data.observations.clone(),
            (None, Some(t)) => t.validation.clone(),
            _ => outcome.measured.all(),
        };
        for h in &v.held_out.readings {
            out.push(Residual {
                set: Set::Validation,
                pose: h.pose + 1,
                line: source.get(h.pose).and_then(|o| o.line),
                marker: number(h.marker),
                measured: h.measured.into(),
                before: h.before.into(),
                after: h.after.into(),
                weight: None,
                orientation_before_rad: h.orientation.map(|o| o.before_rad),
                orientation_after_rad: h.orientation.map(|o| o.after_rad),
            });
        }
    }
    out
}

/// residuals.csv: [`HEADER`], then one line a reading (numbers in the
/// shortest form that reads back exactly; empty cells for no line and no
/// weight).
pub fn csv(rows: &[Residual]) -> String {
    // Formatting 11 numbers a row dominates for large campaigns: chunks of
    // rows in parallel, each its own CSV text, joined in order.
    let chunks: Vec<String> = rows
        .par_chunks(4096)
        .map(|chunk| {
            let mut text = CsvText::new();
            let mut digits = ryu::Buffer::new();
            for r in chunk {
                csv_row(&mut text, &mut digits, r);
            }
            text.finish()
        })
        .collect();
    let mut header = CsvText::new();
    header.record(HEADER.split(','));
    let mut s = header.finish();
    s.extend(chunks);
    s
}

/// One row of residuals.csv. Numbers in ryu's shortest round-trip digits:
/// several times faster than `{:e}`, which dominated the output of large
/// campaigns.
fn csv_row(text: &mut CsvText, digits: &mut ryu::Buffer, r: &Residual) {
    let mut whole = itoa::Buffer::new();
    text.field(r.set.as_str());
    text.field(whole.format(r.pose));
    text.field(r.line.map_or("", |l| whole.format(l)));
    text.field(whole.format(r.marker));
    let numbers = r.measured.iter().chain(&r.before).chain(&r.after);
    for v in numbers.copied().chain([r.error_before(), r.error_after()]) {
        text.field(digits.format(v));
    }
    text.field(r.weight.map_or("", |w| digits.format(w)));
    for v in [r.orientation_before_rad, r.orientation_after_rad] {
        text.field(v.map_or("", |v| digits.format(v)));
    }
    text.end_record();
}

/// The rows of a residuals.csv text (as [`csv`] writes it): for
/// re-rendering a saved run. The error says the line and column.
pub fn parse(text: &str) -> Result<Vec<Residual>, robocal_solver::TableError> {
    use robocal_solver::csv::Table;
    use robocal_solver::TableError;
    let mut table = Table::new(text)?;
    let col = |name: &str| {
        table.column(name).ok_or_else(|| TableError::Malformed {
            line: 1,
            message: format!("no column '{name}' (a residuals.csv has: {HEADER})"),
        })
    };
    let names: Vec<&str> = HEADER.split(',').collect();
    // The orientation columns (the last two) are optional: a file written
    // before they existed has none.
    let required = names.len() - 2;
    let cols: Vec<usize> = names[..required]
        .iter()
        .map(|n| col(n))
        .collect::<Result<_, _>>()?;
    let orientation_cols: Vec<Option<usize>> =
        names[required..].iter().map(|n| table.column(n)).collect();
    let mut out = Vec::new();
    for row in table.rows() {
        let row = row?;
        let set = match row.text(cols[0]) {
            "fit" => Set::Fit,
            "validation" => Set::Validation,
            other => {
                return Err(TableError::Malformed {
                    line: row.line(),
                    message: format!("set '{other}' is neither fit nor validation"),
                })
            }
        };
        let num = |k: usize| row.number(cols[k], names[k]);
        let opt = |k: usize| -> Result<Option<f64>, TableError> {
            if row.text(cols[k]).is_empty() {
                Ok(None)
            } else {
                num(k).map(Some)
            }
        };
        let xyz =
            |k: usize| -> Result<[f64; 3], TableError> { Ok([num(k)?, num(k + 1)?, num(k + 2)?]) };
        let whole = |k: usize, v: f64| -> Result<usize, TableError> {
            if v.fract() == 0.0 && (1.0..1e12).contains(&v) {
                Ok(v as usize)
            } else {
                Err(TableError::Malformed {
                    line: row.line(),
                    message: format!("{} = {v} is not a positive whole number", names[k]),
                })
            }
        };
        let orientation = |k: usize| -> Result<Option<f64>, TableError> {
            match orientation_cols[k] {
                Some(c) if !row.text(c).is_empty() => row.number(c, names[required + k]).map(Some),
                _ => Ok(None),
            }
        };
        let line = match opt(2)? {
            Some(v) => Some(whole(2, v)?),
            None => None,
        };
        out.push(Residual {
            set,
            pose: whole(1, num(1)?)?,
            line,
            marker: whole(3, num(3)?)?,
            measured: xyz(4)?,
            before: xyz(7)?,
            after: xyz(10)?,
            weight: opt(15)?,
            orientation_before_rad: orientation(0)?,
            orientation_after_rad: orientation(1)?,
        });
    }
    Ok(out)
}
