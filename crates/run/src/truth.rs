//! What a simulated calibration should have found.
//!
//! A parameter's raw truth is its value on the true robot (frames and
//! markers relative to the start frames, like the estimates). When some
//! parameters of a redundant group are kept at their start, the estimated
//! ones absorb their effect, and the raw truth is not what an unbiased
//! estimate converges to. The *equivalent truth* is: the value that the
//! same identified set (same unknowns estimated, the others at the same
//! start) takes when fitted to noise-free readings of the true robot,
//! through the true frames, at the same poses. estimate − equivalent truth
//! is then pure estimation noise, so error/std is meaningful for every
//! estimated parameter. Under a prior (MAP) the raw truth is the reference.

use std::collections::BTreeMap;

use robocal_solver::calibrate::Fit;
use robocal_solver::identify::refit;
use robocal_solver::measurement::par_chunks;
use robocal_solver::simulate::measure;
use robocal_solver::{Estimate, Observation, Unknown};

use robocal_config::Setup;

use crate::measure::Truth;

/// The true value of `u` relative to the start frames of `fit`.
pub fn raw_truth(truth: &Truth, fit: &Fit, u: Unknown) -> f64 {
    let true_estimate = Estimate {
        model: truth.model.clone(),
        frames: truth.frames.clone(),
    };
    true_estimate.value(u, &fit.start)
}

/// The equivalent truth of every estimated parameter: the fit's
/// identified set refitted to noise-free readings of `truth` at the poses
/// `fitted`.
pub fn equivalent_truth(
    setup: &Setup,
    fit: &Fit,
    truth: &Truth,
    fitted: &[Observation],
) -> BTreeMap<Unknown, f64> {
    let cal = &fit.calibration;
    // Under a prior the estimate is the parameter itself shrunk towards
    // the prior mean, not a group's value: an unpenalised refit would move
    // the directions the data do not see, so the raw truth stands (an
    // empty map: the report falls back to it).
    if cal.prior.is_some() {
        return BTreeMap::new();
    }
    let calibrator = &setup.calibrator;
    let setup = setup.setup();
    let clean: Vec<Observation> = par_chunks(fitted, |_, chunk| {
        let mut ws = robocal_model::Workspace::new(&truth.model);
        chunk
            .iter()
            .map(|o| {
                measure(
                    &truth.model,
                    &truth.frames,
                    setup,
                    o.q.clone(),
                    &mut ws,
                    None,
                )
            })
            .collect()
    });
    let problem = robocal_solver::Problem {
        start: Estimate {
            model: calibrator.nominal.clone(),
            frames: fit.start.clone(),
        },
        unknowns: cal.unknowns(),
        setup: setup.clone(),
    };
    let columns = &cal.identifiability.identifiable;
    // From the estimate: the noise-free optimum is next to it, so the
    // iterations are few (the same optimum as from the start).
    let values = refit(
        &problem,
        &cal.estimate,
        &clean,
        columns,
        &calibrator.options,
    );
    cal.parameters
        .iter()
        .zip(values)
        .filter(|(p, _)| p.status.is_estimated())
        .map(|(p, v)| (p.unknown, v))
        .collect()
}
