//! Whether a finished calibration is good enough to use. A calibration is
//! *poor* when any [`Problem`] holds; a command line then refuses to write
//! its calibrated URDF unless told to accept it:
//!
//! - the solver's termination is not `converged`;
//! - the fit does not reach the noise the configuration declares: the
//!   residuals' noise estimate σ̂ (in units of the declared noise) exceeds
//!   max(1.5, √(χ²₀.₉₉₉(ν)/ν)) with ν the residual degrees of freedom, so a
//!   correct model with correctly declared noise is flagged by chance less
//!   than once in a thousand runs even with few equations;
//! - the fit has no redundancy (ν = 0), so nothing checks it;
//! - validation says the calibration generalises badly: validation RMS
//!   above 1.5 × the RMS its covariance predicts. A validation RMS merely
//!   worse than before calibration is a warning only ([`Overfitting`]): a
//!   robot that already matches its nominal model (a validation RMS of 0
//!   before, in a simulation) can only gain estimation noise, within the
//!   prediction;
//! - a compensated target that the true robot (simulations) misses by more
//!   after compensation than before, judged in the compensation frame: in
//!   position, or for a pose target in the error the compensation itself
//!   minimises, √(position² + orientation²) with metres and radians
//!   weighed alike as the inverse kinematics weighs them (a correction
//!   through fewer joints than the pose needs may trade one for the other). Unlike the validation
//!   rule there is no allowance for estimation noise: the targets are the
//!   very places the robot will be driven to, and a correction that moves it
//!   away from one, however slightly, should not be applied there (a robot
//!   that already matches its nominal model is such a case: its
//!   compensation can only add the estimate's noise).

use std::fmt;

use robocal_solver::calibrate::rms;
use robocal_solver::compensate::Target;
use robocal_solver::Termination;

use crate::execute::Outcome;
use crate::plan::{RunPlan, TargetFrame};

/// Factor over the declared noise that a fit may reach before it is poor,
/// whatever the degrees of freedom.
pub const NOISE_FACTOR: f64 = 1.5;

/// Validation RMS over the covariance's prediction beyond which a
/// calibration generalises badly.
pub const PREDICTION_FACTOR: f64 = 1.5;

/// The 99.9 % quantile of χ² with `dof` degrees of freedom, by the
/// Wilson–Hilferty approximation (within 4 % for dof ≥ 1, 0.6 % for dof ≥ 10).
pub fn chi2_quantile_999(dof: usize) -> f64 {
    const Z_999: f64 = 3.090_232_306_167_813;
    let k = dof as f64;
    let c = 2.0 / (9.0 * k);
    k * (1.0 - c + Z_999 * c.sqrt()).powi(3)
}

/// Largest acceptable σ̂ (declared-noise units) with `dof` degrees of freedom.
pub fn sigma_limit(dof: usize) -> f64 {
    NOISE_FACTOR.max((chi2_quantile_999(dof) / dof as f64).sqrt())
}

/// Why a calibration is poor.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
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

fn above_prediction(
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

/// A sign of overfitting in the validation: a warning, and for
/// [`Overfitting::AbovePrediction`] also a [`Problem`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Overfitting {
    /// The calibrated validation error exceeds the uncalibrated one.
    WorseThanBefore {
        /// Validation RMS before calibration, m.
        before_rms_m: f64,
        /// After, m.
        after_rms_m: f64,
    },
    /// The validation error exceeds 1.5 × what the covariance predicts.
    AbovePrediction {
        /// Validation RMS, m.
        validation_rms_m: f64,
        /// The RMS the covariance predicts, m.
        predicted_rms_m: f64,
    },
}

impl fmt::Display for Overfitting {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Overfitting::WorseThanBefore {
                before_rms_m,
                after_rms_m,
            } => write!(
                f,
                "validation RMS {:.4} mm after calibration is worse than {:.4} mm before",
                after_rms_m * 1e3,
                before_rms_m * 1e3
            ),
            Overfitting::AbovePrediction {
                validation_rms_m,
                predicted_rms_m,
            } => above_prediction(f, *validation_rms_m, *predicted_rms_m),
        }
    }
}

/// The signs of overfitting in the validation.
pub fn overfitting(outcome: &Outcome) -> Vec<Overfitting> {
    let Some(v) = &outcome.validation else {
        return Vec::new();
    };
    let (before, after) = (
        rms(&v.held_out.before_errors()),
        rms(&v.held_out.after_errors()),
    );
    let mut out = Vec::new();
    if after > before {
        out.push(Overfitting::WorseThanBefore {
            before_rms_m: before,
            after_rms_m: after,
        });
    }
    if let Some(predicted) = outcome.predicted_validation_rms_m {
        if after > PREDICTION_FACTOR * predicted {
            out.push(Overfitting::AbovePrediction {
                validation_rms_m: after,
                predicted_rms_m: predicted,
            });
        }
    }
    out
}

/// Why the calibration is poor; empty when it is good.
pub fn judge(plan: &RunPlan, outcome: &Outcome) -> Vec<Problem> {
    let noise_position_m = plan.setup().noise.position_m;
    let frame = plan
        .compensation
        .as_ref()
        .map_or(TargetFrame::Base, |c| c.frame);
    let cal = &outcome.fit.calibration;
    let mut out = Vec::new();
    if cal.termination != Termination::Converged {
        out.push(Problem::NotConverged {
            termination: cal.termination,
        });
    }
    match cal.sigma_hat {
        None => out.push(Problem::NoRedundancy),
        Some(s) if s.is_finite() && s > sigma_limit(cal.residual_dof) => {
            out.push(Problem::AboveNoise {
                sigma_hat: s,
                limit: sigma_limit(cal.residual_dof),
                residual_dof: cal.residual_dof,
                noise_position_m,
            })
        }
        Some(_) => {}
    }
    for o in overfitting(outcome) {
        if let Overfitting::AbovePrediction {
            validation_rms_m,
            predicted_rms_m,
        } = o
        {
            out.push(Problem::ValidationAbovePrediction {
                validation_rms_m,
                predicted_rms_m,
            });
        }
    }
    for (target, c) in outcome.compensation.iter().enumerate() {
        let (Some(before), Some(after)) = (c.true_before, c.true_after) else {
            continue;
        };
        let pose = matches!(c.solved.target, Target::Pose(_));
        let worse = if pose {
            after.combined() > before.combined()
        } else {
            after.position_m > before.position_m
        };
        if worse {
            out.push(Problem::CompensationWorse {
                target,
                target_m: c.solved.target.position().into(),
                frame,
                before_m: before.position_m,
                after_m: after.position_m,
                before_rad: pose.then_some(before.orientation_rad),
                after_rad: pose.then_some(after.orientation_rad),
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chi2_quantile_matches_tables() {
        // χ²₀.₉₉₉ from standard tables (NIST/SEMATECH e-Handbook 1.3.6.7.4).
        for (dof, table) in [
            (1, 10.828),
            (5, 20.515),
            (10, 29.588),
            (30, 59.703),
            (100, 149.449),
        ] {
            let q = chi2_quantile_999(dof);
            let tol = if dof >= 10 { 0.006 } else { 0.04 };
            assert!((q / table - 1.0).abs() < tol, "dof {dof}: {q} vs {table}");
        }
        assert!((sigma_limit(5) - (20.515_f64 / 5.0).sqrt()).abs() < 0.05);
        assert_eq!(sigma_limit(1000), NOISE_FACTOR);
    }
}
