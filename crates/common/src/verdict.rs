//! Why a calibration is poor: each [`Problem`] holds when the calibration
//! should not be used as it is (the rules are the run's, in
//! robocal-run's `judge`), and the [`Verdict`] lists them. A saved
//! calibration carries its verdict, so that every later tool refuses a poor
//! calibration unless told to accept it.

use std::fmt;

use robocal_solver::compensate::TargetFrame;
use robocal_solver::identify::components::NoiseKind;
use robocal_solver::Termination;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Validation RMS over the covariance's prediction beyond which a
/// calibration generalises badly.
pub const PREDICTION_FACTOR: f64 = 1.5;

/// A problem or finding with its message, as the files robocal writes list it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Said<T> {
    /// The problem, with its data (the `kind` field names it).
    #[serde(flatten)]
    pub what: T,
    /// What it means, in words.
    pub message: String,
}

impl<T: fmt::Display> Said<T> {
    /// The problem and its message.
    pub fn new(what: T) -> Said<T> {
        let message = what.to_string();
        Said { what, message }
    }
}

/// The verdict on a calibration.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Verdict {
    /// Whether any problem holds.
    pub poor: bool,
    /// The problems.
    pub problems: Vec<Said<Problem>>,
}

impl Verdict {
    /// The verdict of `problems`: poor when there is any.
    pub fn of(problems: &[Problem]) -> Verdict {
        Verdict {
            poor: !problems.is_empty(),
            problems: problems.iter().cloned().map(Said::new).collect(),
        }
    }

    /// Why the calibration is poor (its problems' messages, joined), if it is.
    pub fn why_poor(&self) -> Option<String> {
        self.poor.then(|| {
            self.problems
                .iter()
                .map(|p| p.message.as_str())
                .collect::<Vec<_>>()
                .join("; ")
        })
    }
}

/// Why a calibration is poor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[non_exhaustive]
pub enum Problem {
    /// The solver stopped for another reason than convergence.
    NotConverged {
        /// Why it stopped.
        termination: Termination,
        /// The setting that capped the iterations, when they ran out
        /// (`termination` is `max_iterations`).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        cap: Option<IterationCap>,
    },
    /// As many equations as estimated parameters: nothing checks the fit.
    NoRedundancy,
    /// The residuals of one kind are above its declared noise.
    AboveNoise {
        /// The kind of measured coordinate (position or orientation).
        #[serde(default)]
        measured: NoiseKind,
        /// That kind's σ̂, in units of its declared noise.
        sigma_hat: f64,
        /// The largest σ̂ a correct model reaches with these degrees of freedom.
        limit: f64,
        /// The residual's degrees of freedom.
        residual_dof: usize,
        /// The declared noise per coordinate, m.
        noise_position_m: f64,
        /// The declared orientation noise per axis, rad (pose data).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        noise_orientation_rad: Option<f64>,
    },
    /// The residuals far below the declared noise: the noise is declared
    /// too high (often a unit slip), so the rank analysis drops parameters
    /// the data do determine and every σ is too wide.
    BelowNoise {
        /// The kind of measured coordinate (position or orientation).
        #[serde(default)]
        measured: NoiseKind,
        /// That kind's σ̂, in units of its declared noise.
        sigma_hat: f64,
        /// The smallest σ̂ a correctly declared noise reaches by chance here.
        limit: f64,
        /// The residual's degrees of freedom.
        residual_dof: usize,
        /// The declared noise per coordinate, m.
        noise_position_m: f64,
        /// Whether that noise was written without a unit (read as m).
        position_unitless: bool,
        /// The declared orientation noise per axis, rad (pose data).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        noise_orientation_rad: Option<f64>,
        /// Whether that noise was written without a unit (read as rad).
        #[serde(default)]
        orientation_unitless: bool,
    },
    /// Held-out errors well above what the covariance predicts.
    ValidationAbovePrediction {
        /// Validation RMS, m.
        validation_rms_m: f64,
        /// The RMS the covariance predicts, m.
        predicted_rms_m: f64,
    },
    /// A compensated target the true robot misses by more than before.
    CompensationWorse {
        /// 0-based index of the target in `compensation.targets`.
        target: usize,
        /// Its position, m, in `frame`.
        target_m: [f64; 3],
        /// The frame the target is given and judged in.
        frame: TargetFrame,
        /// The true robot's position error before compensation, m.
        before_m: f64,
        /// And after, m.
        after_m: f64,
        /// Pose targets: the true robot's orientation error before, rad.
        before_rad: Option<f64>,
        /// And after, rad.
        after_rad: Option<f64>,
    },
}

/// The setting that ended a run of iterations before they converged.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "setting", rename_all = "snake_case")]
pub enum IterationCap {
    /// `solver.max_iterations`.
    MaxIterations {
        /// Its value.
        value: usize,
    },
    /// `simulate.batches` under `simulate.fit: newest`: each iteration fits
    /// the next batch alone, so the batches end the iterations.
    NewestBatches {
        /// The batches.
        batches: usize,
    },
}

/// The orientation's σ̂ above its limit (pose data).
fn orientation_above(
    f: &mut fmt::Formatter<'_>,
    sigma_hat: f64,
    limit: f64,
    residual_dof: usize,
    declared_rad: f64,
) -> fmt::Result {
    write!(
        f,
        "the orientation residuals do not reach the declared orientation noise: they \
         are {sigma_hat:.2} × measurements.noise.orientation ({} mrad per axis), above \
         the {limit:.2} × a correct model reaches with {residual_dof} degrees of freedom \
         (orientation noise {:.4} mrad per axis estimated; the position's is fitted \
         apart): check measurements.noise.orientation (its unit: mrad or deg; an \
         orientation trusted like the positions) or the orientation data's convention",
        declared_rad * 1e3,
        sigma_hat * declared_rad * 1e3
    )
}

/// The orientation's σ̂ below its floor (pose data).
fn orientation_below(
    f: &mut fmt::Formatter<'_>,
    sigma_hat: f64,
    limit: f64,
    residual_dof: usize,
    r: f64,
    unitless: bool,
) -> fmt::Result {
    write!(
        f,
        "the orientation residuals are far below the declared orientation noise: \
         {sigma_hat:.3} × measurements.noise.orientation ({} mrad per axis), below \
         the {limit:.2} × a correctly declared noise reaches with {residual_dof} \
         degrees of freedom (orientation noise {:.4} mrad per axis estimated); ",
        r * 1e3,
        sigma_hat * r * 1e3
    )?;
    if unitless {
        write!(
            f,
            "measurements.noise.orientation is written without a unit ({r}) and \
             read as rad: write its unit (e.g. `{r} mrad` or `{r} deg`)"
        )
    } else {
        write!(
            f,
            "check measurements.noise.orientation (its unit: mrad or deg; its value)"
        )
    }
}

impl Problem {
    /// The position's σ̂ below its floor, with the unit slips that explain it.
    fn fmt_below(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let Problem::BelowNoise {
            sigma_hat,
            limit,
            residual_dof,
            noise_position_m,
            position_unitless,
            noise_orientation_rad,
            orientation_unitless,
            ..
        } = self
        else {
            return Ok(());
        };
        write!(
            f,
            "the fit is far below the declared noise: the {}residuals are \
             {sigma_hat:.3} × measurements.noise{} ({} mm per coordinate), below the \
             {limit:.2} × a correctly declared noise reaches with {residual_dof} degrees \
             of freedom (noise {:.4} mm per coordinate estimated); a noise declared \
             {:.0}× too high drops parameters the data determine and widens every σ: ",
            if noise_orientation_rad.is_some() {
                "position "
            } else {
                ""
            },
            if noise_orientation_rad.is_some() {
                ".position"
            } else {
                ""
            },
            noise_position_m * 1e3,
            sigma_hat * noise_position_m * 1e3,
            1.0 / sigma_hat.max(f64::MIN_POSITIVE)
        )?;
        let mut slips = Vec::new();
        if *position_unitless {
            slips.push(format!(
                "measurements.noise.position is written without a unit ({noise_position_m}) \
                 and read as m: write its unit (e.g. `{noise_position_m} mm`)"
            ));
        }
        if let (true, Some(r)) = (orientation_unitless, noise_orientation_rad) {
            slips.push(format!(
                "measurements.noise.orientation is written without a unit ({r}) and \
                 read as rad: write its unit (e.g. `{r} mrad` or `{r} deg`)"
            ));
        }
        if slips.is_empty() {
            write!(
                f,
                "check measurements.noise (its unit: mm or µm, mrad or deg; its value)"
            )
        } else {
            write!(f, "{}", slips.join("; "))
        }
    }
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Problem::NotConverged { termination, cap } => not_converged(f, *termination, *cap),
            Problem::NoRedundancy => write!(
                f,
                "the fit has no redundancy (as many equations as identified parameters), \
                 so nothing checks it against the noise: measure more poses"
            ),
            Problem::AboveNoise {
                measured: NoiseKind::Orientation,
                sigma_hat,
                limit,
                residual_dof,
                noise_orientation_rad,
                ..
            } => orientation_above(
                f,
                *sigma_hat,
                *limit,
                *residual_dof,
                noise_orientation_rad.unwrap_or(f64::NAN),
            ),
            Problem::AboveNoise {
                sigma_hat,
                limit,
                residual_dof,
                noise_position_m,
                noise_orientation_rad,
                ..
            } => {
                write!(
                f,
                "the fit does not reach the declared noise: the {}residuals are {sigma_hat:.2} × \
                 measurements.noise{} ({} mm per coordinate), above the {limit:.2} × a correct \
                 model reaches with {residual_dof} degrees of freedom (noise {:.4} mm per \
                 coordinate estimated); check the noise setting, the data, or the parameters \
                 identified",
                if noise_orientation_rad.is_some() { "position " } else { "" },
                if noise_orientation_rad.is_some() { ".position" } else { "" },
                noise_position_m * 1e3,
                sigma_hat * noise_position_m * 1e3
            )
            }
            Problem::BelowNoise {
                measured: NoiseKind::Orientation,
                sigma_hat,
                limit,
                residual_dof,
                noise_orientation_rad,
                orientation_unitless,
                ..
            } => orientation_below(
                f,
                *sigma_hat,
                *limit,
                *residual_dof,
                noise_orientation_rad.unwrap_or(f64::NAN),
                *orientation_unitless,
            ),
            Problem::BelowNoise { .. } => self.fmt_below(f),
            Problem::ValidationAbovePrediction {
                validation_rms_m,
                predicted_rms_m,
            } => above_prediction(f, *validation_rms_m, *predicted_rms_m),
            Problem::CompensationWorse {
                target,
                target_m,
                frame,
                before_m,
                after_m,
                before_rad,
                after_rad,
            } => write!(
                f,
                "compensation makes the true robot worse at target {} ({:.3}, {:.3}, {:.3}) mm \
                 ({} frame): {:.4} mm before, {:.4} mm after{}; the calibration does not hold \
                 there (too few or poorly spread poses, or parameters it cannot see)",
                target + 1,
                target_m[0] * 1e3,
                target_m[1] * 1e3,
                target_m[2] * 1e3,
                frame.word(),
                before_m * 1e3,
                after_m * 1e3,
                match (before_rad, after_rad) {
                    (Some(b), Some(a)) => format!(" ({:.4} mrad → {:.4} mrad)", b * 1e3, a * 1e3),
                    _ => String::new(),
                }
            ),
        }
    }
}

/// Why the solver stopped, naming the setting to change.
fn not_converged(
    f: &mut fmt::Formatter<'_>,
    termination: Termination,
    cap: Option<IterationCap>,
) -> fmt::Result {
    match (termination, cap) {
        (_, Some(IterationCap::NewestBatches { batches })) => write!(
            f,
            "the solver did not converge: fit: newest fits one batch per iteration and the \
             {batches} batches (simulate.batches) ran out before its steps fell below \
             solver.tolerance; measure more batches (simulate.batches), or fit all the data \
             so far (simulate.fit: cumulative)"
        ),
        (_, Some(IterationCap::MaxIterations { value })) => write!(
            f,
            "the solver did not converge within solver.max_iterations ({value}): raise \
             solver.max_iterations, loosen solver.tolerance, or check that the model fits \
             the data"
        ),
        (Termination::Stalled, None) => write!(
            f,
            "the solver stalled (no damped step lowered the cost): a local minimum or a \
             model that does not fit the data; check the data, the parameters identified \
             and their start values"
        ),
        (Termination::Diverged, None) => write!(
            f,
            "the solver diverged (the cost became non-finite): check the data for \
             non-finite or wildly wrong values and the parameters identified"
        ),
        (t, None) => write!(
            f,
            "the solver stopped by `{}`, not `converged` (solver.max_iterations, \
             solver.tolerance, or a model that does not fit the data)",
            t.as_str()
        ),
    }
}

/// "validation RMS … mm exceeds 1.5 × the … mm the covariance predicts".
pub(crate) fn above_prediction(
    f: &mut fmt::Formatter<'_>,
    validation_m: f64,
    predicted_m: f64,
) -> fmt::Result {
    write!(
        f,
        "validation RMS {:.4} mm exceeds {PREDICTION_FACTOR} × the {:.4} mm the covariance predicts",
        validation_m * 1e3,
        predicted_m * 1e3
    )
}
