//! Model selection (see the parent module): nested candidates by BIC or
//! cross-validation, forward selection by BIC, and evidence selection
//! among the frames alone, the sparse forward model and the complete
//! model under a prior.

use crate::identify::{Calibration, IdentifyError};
use crate::measurement::{MeasurementKind, MeasurementSetup, Observation};
use crate::prior::Prior;
use crate::problem::{residuals, Estimate, Unknown};
use crate::progress::Progress;

use super::{Calibrator, Candidate, EvidenceScore, Fit, SelectionStep};
use crate::measurement::Frames;

impl Calibrator {
    /// The remaining unknown of `remaining` that most lowers the
    /// linearised residual at `state`, if any adds a direction of its own.
    pub(crate) fn best_addition(&self, state: &State, remaining: &[Unknown]) -> Option<usize> {
        let (estimate, weights, current, ident, data) = match state {
            State::Fitted(c, data) => (
                &c.estimate,
                Some(c.weights.as_slice()),
                c.unknowns(),
                c.identifiability.identifiable.clone(),
                data,
            ),
            State::Nominal(e, data) => (e, None, Vec::new(), Vec::new(), data),
        };
        let mut columns = current.clone();
        columns.extend_from_slice(remaining);
        // On the reduced problem: the projections and gains below are inner
        // products of the columns, which it keeps.
        let lin = crate::problem::reduce(estimate, &self.setup, data, &columns, weights);
        let sizes = self.options.expected.sizes(&columns);
        let scaled = crate::identifiability::scale_columns(&lin.jacobian(), &sizes);
        let basis =
            nalgebra::DMatrix::from_fn(scaled.nrows(), ident.len(), |i, k| scaled[(i, ident[k])]);
        let project = |v: &nalgebra::DVector<f64>| {
            if ident.is_empty() {
                v.clone()
            } else {
                let (c, _) = crate::linalg::least_squares(&basis, v);
                v - &basis * c
            }
        };
        let r = project(&lin.rhs());
        let mut pick: Option<(usize, f64)> = None;
        for k in 0..remaining.len() {
            let col = scaled.column(current.len() + k).into_owned();
            let c = project(&col);
            let norm2 = c.norm_squared();
            if norm2 <= 1e-12 * col.norm_squared().max(f64::MIN_POSITIVE) {
                continue;
            }
            let gain = c.dot(&r).powi(2) / norm2;
            if pick.is_none_or(|(_, g)| gain > g) {
                pick = Some((k, gain));
            }
        }
        pick.map(|(k, _)| k)
    }

    /// Forward selection by BIC (see the module documentation); `scored`
    /// is the data the nominal model is scored on.
    pub(crate) fn forward(
        &self,
        start: &Frames,
        batches: &[Vec<Observation>],
        scored: &[Observation],
        progress: &dyn Progress,
    ) -> Result<Fit, IdentifyError> {
        let frames_only = self.fitted(&[], start, batches, scored)?;
        self.forward_from(frames_only, start, batches, progress)
    }

    /// Forward selection from `frames_only`, the fit of no robot unknown.
    fn forward_from(
        &self,
        frames_only: State,
        start: &Frames,
        batches: &[Vec<Observation>],
        progress: &dyn Progress,
    ) -> Result<Fit, IdentifyError> {
        let pool: Vec<Unknown> = self.candidates.last().cloned().unwrap_or_default();
        progress.begin("model selection (BIC forward)", Some(pool.len()));
        let mut set: Vec<Unknown> = Vec::new();
        let mut best = frames_only;
        let mut best_bic = best.bic(&self.setup);
        let mut steps = vec![SelectionStep {
            added: Vec::new(),
            score: Some(best_bic),
            failure: None,
            in_model: true,
        }];
        loop {
            let remaining: Vec<Unknown> =
                pool.iter().copied().filter(|u| !set.contains(u)).collect();
            let Some(k) = self.best_addition(&best, &remaining) else {
                break;
            };
            progress.advance();
            let mut trial_set = set.clone();
            trial_set.push(remaining[k]);
            let trial = self.fit_set(&trial_set, start, batches).map(|c| {
                let data = c.fitted_poses(batches).into_owned();
                State::Fitted(c, data)
            });
            let trial_bic = trial.as_ref().ok().map(|t| t.bic(&self.setup));
            let better = trial_bic.is_some_and(|b| b < best_bic);
            let (trial, failure) = match trial {
                Ok(t) => (Some(t), None),
                Err(e) => (None, Some(e)),
            };
            steps.push(SelectionStep {
                added: vec![remaining[k]],
                score: trial_bic,
                failure,
                in_model: better,
            });
            let (Some(trial), Some(trial_bic), true) = (trial, trial_bic, better) else {
                break;
            };
            set = trial_set;
            best = trial;
            best_bic = trial_bic;
        }
        progress.end();
        let State::Fitted(calibration, _) = best else {
            return Err(IdentifyError::NothingSelected);
        };
        Ok(Fit {
            model_size: set.len(),
            calibration,
            steps,
            start: start.clone(),
            evidence: Vec::new(),
        })
    }

    /// Evidence selection (see the module documentation).
    pub(crate) fn by_evidence(
        &self,
        start: &Frames,
        batches: &[Vec<Observation>],
        scored: &[Observation],
        progress: &dyn Progress,
    ) -> Result<Fit, IdentifyError> {
        let mut plain = self.clone();
        plain.options.prior = None;
        let pool: Vec<Unknown> = self.candidates.last().cloned().unwrap_or_default();
        let mut full = self.clone();
        full.options.prior = Some(self.options.prior.clone().unwrap_or_else(Prior::empirical));
        // The forward path starts from the frames-only fit; the complete
        // model's fit is independent of both: in parallel.
        let ((frames, sparse), (complete, least_squares)) = rayon::join(
            || {
                let frames = plain.fitted(&[], start, batches, scored);
                let sparse = frames
                    .clone()
                    .and_then(|f| plain.forward_from(f, start, batches, progress));
                (frames, sparse)
            },
            || {
                rayon::join(
                    || full.fit_set(&pool, start, batches),
                    || plain.fit_set(&pool, start, batches),
                )
            },
        );
        let setup = &self.setup;
        let frames = match frames {
            Ok(State::Fitted(c, data)) => {
                Scored::new(Candidate::FramesOnly, 0, Ok(c), &data, setup)
            }
            Ok(State::Nominal(e, data)) => Scored {
                candidate: Candidate::FramesOnly,
                parameters: 0,
                log_evidence: Ok((log_evidence_of(&e, None, 0, setup, &data), 0.0)),
                log_model_prior: 0.0,
                calibration: None,
                steps: Vec::new(),
            },
            Err(e) => Scored::new(Candidate::FramesOnly, 0, Err(e), &[], setup),
        };
        let mut sparse = match sparse {
            Ok(fit) => {
                let data = fit.calibration.fitted_poses(batches).into_owned();
                let mut s = Scored::new(
                    Candidate::Sparse,
                    fit.model_size,
                    Ok(fit.calibration),
                    &data,
                    setup,
                );
                s.steps = fit.steps;
                s
            }
            Err(e) => Scored::new(Candidate::Sparse, 0, Err(e), &[], setup),
        };
        // The sparse model is the best of the C(p, k) subsets of its size
        // the search chose among: its model prior (uniform over sizes,
        // then over the subsets of a size) takes that search into account.
        sparse.log_model_prior = -ln_choose(pool.len(), sparse.parameters);
        // The complete model, under the prior and without one (every
        // identifiable parameter, scored as the sparse model is): two
        // variants of one size, sharing its prior probability.
        let complete = Scored::complete(Candidate::Prior, pool.len(), complete, batches, setup);
        let least_squares = Scored::complete(
            Candidate::LeastSquares,
            pool.len(),
            least_squares,
            batches,
            setup,
        );
        let mut all = [frames, sparse, complete, least_squares];
        // The highest score; the nominal model itself (known frames)
        // winning means nothing is worth identifying, as with `Forward`.
        let Some(chosen) = (0..all.len())
            .filter_map(|i| all[i].score().map(|v| (i, v)))
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
        else {
            // Nothing fitted: the complete model's error says most.
            return Err(all
                .into_iter()
                .rev()
                .find_map(|s| s.log_evidence.err())
                .unwrap_or(IdentifyError::NothingSelected));
        };
        let evidence = all
            .iter()
            .enumerate()
            .map(|(i, s)| EvidenceScore {
                candidate: s.candidate,
                log_evidence: s.log_evidence.as_ref().ok().map(|v| v.0),
                log_model_prior: s.log_model_prior,
                score: s.score(),
                parameters: s.parameters,
                effective_parameters: s.log_evidence.as_ref().ok().map(|v| v.1),
                failure: s.log_evidence.as_ref().err().map(ToString::to_string),
                chosen: i == chosen,
            })
            .collect();
        let steps = std::mem::take(&mut all[1].steps);
        let model_size = all[chosen].parameters;
        let Some(calibration) = all[chosen].calibration.take() else {
            return Err(IdentifyError::NothingSelected);
        };
        Ok(Fit {
            calibration,
            steps,
            model_size,
            start: start.clone(),
            evidence,
        })
    }
}

/// One candidate of evidence selection, fitted and scored.
struct Scored {
    candidate: Candidate,
    /// Robot unknowns it estimates.
    parameters: usize,
    /// (log evidence, effective number of parameters), or why its fit failed.
    log_evidence: Result<(f64, f64), IdentifyError>,
    log_model_prior: f64,
    /// Its calibration (none for the nominal model itself).
    calibration: Option<Calibration>,
    /// Its forward path (the sparse candidate's).
    steps: Vec<SelectionStep>,
}

impl Scored {
    /// A fitted candidate scored on `data`: under a prior its own evidence,
    /// without one by BIC.
    fn new(
        candidate: Candidate,
        parameters: usize,
        fit: Result<Calibration, IdentifyError>,
        data: &[Observation],
        setup: &MeasurementSetup,
    ) -> Scored {
        let (log_evidence, calibration) = match fit {
            Ok(c) => {
                let score = match &c.prior {
                    Some(p) => (p.log_evidence, p.effective_parameters),
                    None => {
                        let k = c.identifiability.rank;
                        let l = log_evidence_of(&c.estimate, Some(&c.weights), k, setup, data);
                        (l, k as f64)
                    }
                };
                (Ok(score), Some(c))
            }
            Err(e) => (Err(e), None),
        };
        Scored {
            candidate,
            parameters,
            log_evidence,
            log_model_prior: 0.0,
            calibration,
            steps: Vec::new(),
        }
    }

    /// A variant of the complete model (`parameters` robot unknowns),
    /// scored on the poses it fitted; its model prior −ln 2 (the complete
    /// size's shared by its two variants, with and without the prior).
    fn complete(
        candidate: Candidate,
        parameters: usize,
        fit: Result<Calibration, IdentifyError>,
        batches: &[Vec<Observation>],
        setup: &MeasurementSetup,
    ) -> Scored {
        let data = match &fit {
            Ok(c) => c.fitted_poses(batches).into_owned(),
            Err(_) => Vec::new(),
        };
        let mut s = Scored::new(candidate, parameters, fit, &data, setup);
        s.log_model_prior = -std::f64::consts::LN_2;
        s
    }

    /// Log evidence + log model prior.
    fn score(&self) -> Option<f64> {
        self.log_evidence
            .as_ref()
            .ok()
            .map(|v| v.0 + self.log_model_prior)
    }
}

/// A candidate of model selection: identified, or the nominal model itself
/// (no robot unknown, frames known: nothing to identify).
// One value per model selection, never stored in bulk: its size does not matter.
#[allow(clippy::large_enum_variant)]
/// Each with the data it is scored on.
#[derive(Clone)]
pub(crate) enum State {
    Fitted(Calibration, Vec<Observation>),
    Nominal(Estimate, Vec<Observation>),
}

impl State {
    pub(crate) fn bic(&self, setup: &MeasurementSetup) -> f64 {
        match self {
            State::Fitted(c, data) => bic(c, setup, data),
            State::Nominal(e, data) => bic_of(e, None, 0, setup, data),
        }
    }
}

/// BIC of a calibration on `data` (the data it was fitted to, whose robust
/// weights it holds): m·ln(RSS/m) + k·ln(m).
pub fn bic(c: &Calibration, setup: &MeasurementSetup, data: &[Observation]) -> f64 {
    bic_of(
        &c.estimate,
        Some(&c.weights),
        c.identifiability.rank,
        setup,
        data,
    )
}

pub(crate) fn bic_of(
    e: &Estimate,
    weights: Option<&[f64]>,
    rank: usize,
    setup: &MeasurementSetup,
    data: &[Observation],
) -> f64 {
    let r = residuals(e, setup, data, weights);
    let m = r.len() as f64;
    let fit: f64 = match setup.kind {
        MeasurementKind::Position => m * (r.norm_squared() / m).ln(),
        // Each kind with its own noise level (the variance components of
        // the fit): Σ_k m_k·ln(RSS_k/m_k), RSS_k in units of the kind's
        // declared σ. Rows alternate 3 of position and 3 of orientation a
        // reading; one without an orientation has no orientation equations.
        MeasurementKind::Pose => {
            let (mut rss, mut rows) = ([0.0; 2], [0usize; 2]);
            let readings = data.iter().flat_map(|o| &o.readings);
            for (k, reading) in readings.enumerate() {
                let kinds = if reading.orientation.is_some() { 2 } else { 1 };
                for kind in 0..kinds {
                    rss[kind] += r.rows(6 * k + 3 * kind, 3).norm_squared();
                    rows[kind] += 3;
                }
            }
            (0..2)
                .filter(|&kind| rows[kind] > 0 && rss[kind] > 0.0)
                .map(|kind| rows[kind] as f64 * (rss[kind] / rows[kind] as f64).ln())
                .sum()
        }
    };
    fit + rank as f64 * (crate::problem::equations(setup, data) as f64).ln()
}

/// The log evidence of an estimate without a prior on `data`, by BIC
/// ([`crate::prior::bic_log_evidence`]): −BIC/2 − (m/2)(1 + ln 2π).
fn log_evidence_of(
    e: &Estimate,
    weights: Option<&[f64]>,
    rank: usize,
    setup: &MeasurementSetup,
    data: &[Observation],
) -> f64 {
    let m = crate::problem::equations(setup, data) as f64;
    -0.5 * bic_of(e, weights, rank, setup, data)
        - 0.5 * m * (1.0 + (2.0 * std::f64::consts::PI).ln())
}

/// ln C(n, k), the log of the number of subsets of size k of n.
pub fn ln_choose(n: usize, k: usize) -> f64 {
    let k = k.min(n - k.min(n));
    (0..k).map(|i| ((n - i) as f64 / (i + 1) as f64).ln()).sum()
}
