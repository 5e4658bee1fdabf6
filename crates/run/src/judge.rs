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
//! - the fit is far below the declared noise: σ̂ under
//!   min(0.3, √(χ²₀.₀₀₁(ν)/ν)), a noise declared over 3× too high (often a
//!   number written without its unit, read as metres), which makes the
//!   rank analysis drop parameters the data determine and widens every σ;
//! - the fit has no redundancy (ν = 0), so nothing checks it;
//! - validation says the calibration generalises badly: validation RMS
//!   above 1.5 × the RMS its covariance predicts. A validation RMS merely
//!   worse than before calibration is a warning only (a finding): a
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

use robocal_common::verdict::{IterationCap, PREDICTION_FACTOR};
use robocal_common::{Finding, FindingKind, Problem};
use robocal_config::Setup;
use robocal_solver::calibrate::rms;
use robocal_solver::compensate::{Target, TargetFrame};
use robocal_solver::identify::components::NoiseKind;
use robocal_solver::{MeasurementKind, Scheme, Status, Termination};

use crate::execute::Outcome;

/// Factor over the declared noise that a fit may reach before it is poor,
/// whatever the degrees of freedom.
pub const NOISE_FACTOR: f64 = 1.5;

/// The 99.9 % quantile of χ² with `dof` degrees of freedom, by the
/// Wilson–Hilferty approximation (within 4 % for dof ≥ 1, 0.6 % for dof ≥ 10).
pub fn chi2_quantile_999(dof: usize) -> f64 {
    const Z_999: f64 = 3.090_232_306_167_813;
    let k = dof as f64;
    let c = 2.0 / (9.0 * k);
    k * (1.0 - c + Z_999 * c.sqrt()).powi(3)
}

/// Factor under the declared noise below which a fit is poor, whatever the
/// degrees of freedom: a declared noise over 3× what the fit finds.
pub const LOW_NOISE_FACTOR: f64 = 0.3;

/// The 0.1 % quantile of χ² with `dof` degrees of freedom, by the
/// Wilson–Hilferty approximation (below the true quantile for few degrees
/// of freedom, so a rule built on it errs towards not flagging; within 7 %
/// for dof ≥ 10, 1 % for dof ≥ 30).
pub fn chi2_quantile_001(dof: usize) -> f64 {
    const Z_999: f64 = 3.090_232_306_167_813;
    let k = dof as f64;
    let c = 2.0 / (9.0 * k);
    k * (1.0 - c - Z_999 * c.sqrt()).max(0.0).powi(3)
}

/// Smallest acceptable σ̂ (declared-noise units) with `dof` degrees of
/// freedom: min(0.3, √(χ²₀.₀₀₁(ν)/ν)), so that a correctly declared noise
/// is flagged by chance less than once in a thousand runs.
pub fn sigma_floor(dof: usize) -> f64 {
    LOW_NOISE_FACTOR.min((chi2_quantile_001(dof) / dof as f64).sqrt())
}

/// Largest acceptable σ̂ (declared-noise units) with `dof` degrees of freedom.
pub fn sigma_limit(dof: usize) -> f64 {
    NOISE_FACTOR.max((chi2_quantile_999(dof) / dof as f64).sqrt())
}

/// The signs of overfitting in the validation (warnings; the one above the
/// prediction is also a [`Problem`]).
pub fn overfitting(outcome: &Outcome) -> Vec<FindingKind> {
    let Some(v) = &outcome.validation else {
        return Vec::new();
    };
    let (before, after) = (
        rms(&v.held_out.before_errors()),
        rms(&v.held_out.after_errors()),
    );
    let mut out = Vec::new();
    // Nothing fitted beyond the frames (`identify: frames`): the
    // calibrated model is the nominal one, and nothing can overfit.
    let robot_fitted = outcome.fit.model_size > 0 || v.held_out.model_sizes.iter().any(|&k| k > 0);
    if robot_fitted && after > before * (1.0 + 1e-9) {
        out.push(FindingKind::WorseThanBefore {
            before_rms_m: before,
            after_rms_m: after,
        });
    }
    // A re-registered file's error holds its re-fitted frames' too, which
    // the covariance's prediction leaves out: no comparison with it.
    let predicted = outcome
        .predicted_validation_rms_m
        .filter(|_| !v.reregistered);
    if let Some(predicted) = predicted {
        if after > PREDICTION_FACTOR * predicted {
            out.push(FindingKind::AbovePrediction {
                validation_rms_m: after,
                predicted_rms_m: predicted,
            });
        }
    }
    out
}

/// What the run noticed: the set-up's findings, the parameters the data
/// could not identify, those that stand for a group, the weak ones, and
/// the signs of overfitting.
pub fn findings(setup: &Setup, outcome: &Outcome) -> Vec<Finding> {
    let cal = &outcome.fit.calibration;
    let mut out = setup.findings.clone();
    out.extend(few_points(setup, outcome));
    out.extend(instrument_moved(setup, outcome));
    for p in &cal.parameters {
        match p.status {
            Status::Unidentifiable => out.push(
                FindingKind::Unidentifiable {
                    id: p.id.clone(),
                    no_effect: p.no_effect,
                    trades_with: p.trades_with.iter().map(|d| d.detached()).collect(),
                }
                .into(),
            ),
            Status::Combined => out.push(
                FindingKind::Combined {
                    id: p.id.clone(),
                    absorbs: p.absorbs.iter().map(|d| d.detached()).collect(),
                }
                .into(),
            ),
            _ => {}
        }
    }
    let weak: Vec<String> = cal
        .ids_with(Status::Weak)
        .into_iter()
        .map(String::from)
        .collect();
    if !weak.is_empty() {
        out.push(
            FindingKind::Weak {
                ids: weak,
                weak_ratio: setup.calibrator.options.weak_ratio,
            }
            .into(),
        );
    }
    out.extend(overfitting(outcome).into_iter().map(Finding::from));
    out
}

/// How many times the prediction a validation file's error must be for the
/// warning that the instrument may have moved.
pub const MOVED_FACTOR: f64 = 10.0;

/// A warning when a validation file seen through the calibration's frames
/// (not re-registered) misses by far more than predicted.
fn instrument_moved(setup: &Setup, outcome: &Outcome) -> Option<Finding> {
    let v = outcome.validation.as_ref()?;
    if v.kind != robocal_common::ValidationKind::File || setup.reregister.is_some() {
        return None;
    }
    let after = rms(&v.held_out.after_errors());
    let predicted = outcome.predicted_validation_rms_m?;
    (after > MOVED_FACTOR * predicted).then(|| {
        FindingKind::InstrumentMoved {
            validation_rms_m: after,
            predicted_rms_m: predicted,
        }
        .into()
    })
}

/// A warning when the measurement frame is estimated from position data
/// with fewer than 4 distinct measured points, or points on one line.
fn few_points(setup: &Setup, outcome: &Outcome) -> Option<Finding> {
    let id = &setup.calibrator;
    if id.known_frames.is_some() || id.setup.kind != robocal_solver::MeasurementKind::Position {
        return None;
    }
    let batches = &outcome.measured.batches;
    let spread = robocal_solver::identify::degenerate::point_spread(&id.setup, batches, 4);
    (spread.distinct < 4 || spread.collinear).then(|| {
        FindingKind::FewPoints {
            distinct: spread.distinct,
            readings: batches.iter().flatten().map(|o| o.readings.len()).sum(),
            collinear: spread.collinear,
        }
        .into()
    })
}

/// The setting that ended the iterations when they ran out: under
/// `fit: newest` with several batches, the batches when the last one was
/// fitted (each iteration fits the next batch alone), else
/// `solver.max_iterations`.
fn iteration_cap(setup: &Setup, outcome: &Outcome) -> Option<IterationCap> {
    let cal = &outcome.fit.calibration;
    if cal.termination != Termination::MaxIterations {
        return None;
    }
    let batches = outcome.measured.batches.len();
    let last_batch = cal.iterations.last().and_then(|i| i.batch);
    if setup.calibrator.options.scheme == Scheme::Newest
        && batches > 1
        && last_batch == Some(batches)
    {
        return Some(IterationCap::NewestBatches { batches });
    }
    Some(IterationCap::MaxIterations {
        value: setup.calibrator.options.max_iterations,
    })
}

/// The σ̂ rules, high and low, of each measured kind with its own σ̂ and
/// degrees of freedom (position data: the one σ̂ of the fit).
fn noise_levels(setup: &Setup, cal: &robocal_solver::Calibration) -> Vec<Problem> {
    let noise = &setup.setup().noise;
    let pose = setup.setup().kind == MeasurementKind::Pose;
    let mut out = Vec::new();
    for c in &cal.noise {
        let Some(s) = c.sigma_hat.filter(|s| s.is_finite()) else {
            continue;
        };
        // One kind holds all the equations: the fit's own degrees of freedom.
        let dof = if cal.noise.len() == 1 {
            cal.residual_dof
        } else {
            c.dof.floor() as usize
        };
        if dof == 0 {
            continue;
        }
        // A position verdict speaks of the position's setting alone; pose
        // data say so (`noise_orientation_rad`), without the orientation's slips.
        let orientation = c.kind == NoiseKind::Orientation;
        if s > sigma_limit(dof) {
            out.push(Problem::AboveNoise {
                measured: c.kind,
                sigma_hat: s,
                limit: sigma_limit(dof),
                residual_dof: dof,
                noise_position_m: noise.position_m,
                noise_orientation_rad: pose.then_some(noise.orientation_rad),
            });
        } else if s < sigma_floor(dof) {
            out.push(Problem::BelowNoise {
                measured: c.kind,
                sigma_hat: s,
                limit: sigma_floor(dof),
                residual_dof: dof,
                noise_position_m: noise.position_m,
                position_unitless: setup.unitless_noise.position && !orientation,
                noise_orientation_rad: pose.then_some(noise.orientation_rad),
                orientation_unitless: pose && orientation && setup.unitless_noise.orientation,
            });
        }
    }
    out
}

/// Why the calibration is poor; empty when it is good.
pub fn judge(setup: &Setup, outcome: &Outcome) -> Vec<Problem> {
    let frame = setup
        .compensation
        .as_ref()
        .map_or(TargetFrame::Base, |c| c.frame);
    let cal = &outcome.fit.calibration;
    let mut out = Vec::new();
    if cal.termination != Termination::Converged {
        out.push(Problem::NotConverged {
            termination: cal.termination,
            cap: iteration_cap(setup, outcome),
        });
    }
    if cal.sigma_hat.is_none() {
        out.push(Problem::NoRedundancy);
    } else {
        out.extend(noise_levels(setup, cal));
    }
    for o in overfitting(outcome) {
        if let FindingKind::AbovePrediction {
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

    #[test]
    fn lower_chi2_quantile_matches_tables_and_errs_low() {
        // χ²₀.₀₀₁ from the same tables.
        for (dof, table) in [(5, 0.210), (10, 1.479), (30, 11.588), (100, 61.918)] {
            let q = chi2_quantile_001(dof);
            assert!(q <= table * 1.001, "dof {dof}: {q} above {table}");
            let tol = match dof {
                d if d >= 30 => 0.01,
                d if d >= 10 => 0.07,
                _ => 0.4,
            };
            assert!((q / table - 1.0).abs() < tol, "dof {dof}: {q} vs {table}");
        }
        // Few degrees of freedom: chance alone gives small σ̂, the floor drops.
        assert!(sigma_floor(3) < 0.1);
        assert!((sigma_floor(5) - (0.140_f64 / 5.0).sqrt()).abs() < 0.01);
        assert_eq!(sigma_floor(10), LOW_NOISE_FACTOR);
        assert_eq!(sigma_floor(1000), LOW_NOISE_FACTOR);
    }
}
