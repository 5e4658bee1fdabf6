//! Why a calibration is poor: each [`Problem`] holds when the calibration
//! should not be used as it is (the rules are the run's, in
//! robocal-run's `judge`), and the [`Verdict`] lists them. A saved
//! calibration carries its verdict, so that every later tool refuses a poor
//! calibration unless told to accept it.

use std::fmt;

use robocal_solver::compensate::TargetFrame;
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
    },
    /// As many equations as estimated parameters: nothing checks the fit.
    NoRedundancy,
    /// The residuals are above the declared noise.
    AboveNoise {
        /// σ̂, in units of the declared noise.
        sigma_hat: f64,
        /// The largest σ̂ a correct model reaches with these degrees of freedom.
        limit: f64,
        /// The residual's degrees of freedom.
        residual_dof: usize,
        /// The declared noise per coordinate, m.
        noise_position_m: f64,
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

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Problem::NotConverged { termination } => write!(
                f,
                "the solver stopped by `{}`, not `converged` (solver.max_iterations, \
                 solver.tolerance, or a model that does not fit the data)",
                termination.as_str()
            ),
            Problem::NoRedundancy => write!(
                f,
                "the fit has no redundancy (as many equations as identified parameters), \
                 so nothing checks it against the noise: measure more poses"
            ),
            Problem::AboveNoise {
                sigma_hat,
                limit,
                residual_dof,
                noise_position_m,
            } => write!(
                f,
                "the fit does not reach the declared noise: the residuals are {sigma_hat:.2} × \
                 measurements.noise ({} mm per coordinate), above the {limit:.2} × a correct \
                 model reaches with {residual_dof} degrees of freedom (noise {:.4} mm per \
                 coordinate estimated); check the noise setting, the data, or the parameters \
                 identified",
                noise_position_m * 1e3,
                sigma_hat * noise_position_m * 1e3
            ),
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
