//! A whole calibration of one data set, and its validation.
//!
//! [`Plan::fit`] makes every choice from the data it is given: starting
//! frames (registration, unless known or guessed), identifiability,
//! estimation, and, with model selection, which of the nested candidate
//! parameter sets to keep. Cross-validation calls it once per fold, so each
//! fold's choices are made without its held-out poses.
//!
//! Model selection compares nested candidates (the frames alone, then more
//! and more robot parameters). `Bic`: m·ln(RSS/m) + k·ln(m), with RSS the
//! weighted residual sum of squares, m the equations and k the identifiable
//! unknowns (σ need not be known). `Cv`: the K-fold cross-validated RMS
//! marker position error within the data given. `Forward`: start from the
//! frames alone and add, one at a time, the robot parameter of the last
//! candidate that most lowers the residual (linearised: the squared
//! projection of the residual on that column's part orthogonal to the
//! current columns), refit, and keep it while the BIC falls.
//!
//! `Evidence`: three candidates compared by their log evidence
//! ([`crate::prior`]): the frames alone, the sparse model of `Forward`
//! (BIC ≈ −2 ln evidence), and the last candidate complete under a prior
//! (the configured one, or the empirical-Bayes prior), whose evidence is
//! the Gaussian marginal likelihood at the linearisation. The highest wins.
//!
//! Every choice is recorded as a [`SelectionStep`]: the unknowns it added,
//! its score, and whether the chosen model contains it; `Evidence` records
//! its three candidates as [`EvidenceScore`]s, and the forward steps.

use std::borrow::Cow;

use nalgebra::Vector3;
use rayon::prelude::*;
use robocal_model::{FrameCoord, KinematicModel};

use crate::identify::{identify, Calibration, IdentifyError, IdentifyOptions, Scheme};
use crate::measurement::{Frames, MeasurementKind, MeasurementSetup, Observation};
use crate::prior::Prior;
use crate::problem::{residuals, Estimate, Problem, Unknown};
use crate::progress::{Progress, Silent};
use crate::registration::initial_frames;

/// How to choose among candidate parameter sets.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModelSelection {
    /// Use the last (largest) candidate.
    None,
    /// Bayesian information criterion.
    Bic,
    /// K-fold cross-validation within the data.
    Cv(usize),
    /// Forward selection of single parameters from the last candidate, by BIC.
    Forward,
    /// The frames alone, the forward-selected model, or the complete model
    /// under a prior, by their log evidence.
    Evidence,
}

/// A candidate of evidence selection.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Candidate {
    /// Nominal geometry, frames estimated (or known).
    FramesOnly,
    /// The BIC forward-selected sparse model.
    Sparse,
    /// Every parameter of the last candidate, under the prior.
    Prior,
}

impl Candidate {
    /// `frames_only`, `sparse` or `prior`.
    pub fn as_str(self) -> &'static str {
        match self {
            Candidate::FramesOnly => "frames_only",
            Candidate::Sparse => "sparse",
            Candidate::Prior => "prior",
        }
    }
}

/// One candidate's score in evidence selection.
#[derive(Clone, Debug, PartialEq)]
pub struct EvidenceScore {
    /// Which candidate.
    pub candidate: Candidate,
    /// Its log evidence ln p(data | model) (dimensionless); `None` when its fit failed.
    pub log_evidence: Option<f64>,
    /// ln of its prior probability among the models of its size, −ln C(p, k)
    /// (0 for the frames alone and the complete model).
    pub log_model_prior: f64,
    /// What is compared: log evidence + log model prior (higher is better).
    pub score: Option<f64>,
    /// Robot unknowns it estimates.
    pub parameters: usize,
    /// Its effective number of parameters (frames and markers included).
    pub effective_parameters: Option<f64>,
    /// Why its fit failed, if it did.
    pub failure: Option<IdentifyError>,
    /// Whether it was chosen.
    pub chosen: bool,
}

/// Everything needed to calibrate a data set.
#[derive(Clone, Debug)]
pub struct Plan {
    /// The nominal model.
    pub nominal: KinematicModel,
    /// Measurement kind and noise.
    pub setup: MeasurementSetup,
    /// Known frames, or `None` to estimate them.
    pub known_frames: Option<Frames>,
    /// Starting guess of the measurement frame (default: registration);
    /// marker offsets always start from the linear least squares given it.
    pub frame_guess: Option<nalgebra::Isometry3<f64>>,
    /// Number of markers.
    pub markers: usize,
    /// Nested candidate sets of robot unknowns, smallest first (may start empty).
    pub candidates: Vec<Vec<Unknown>>,
    /// How to choose among them.
    pub selection: ModelSelection,
    /// Solver settings.
    pub options: IdentifyOptions,
}

/// One step of model selection.
#[derive(Clone, Debug, PartialEq)]
pub struct SelectionStep {
    /// The robot unknowns this step adds to the previous one (none for the
    /// first, frames-only or smallest, candidate's own set).
    pub added: Vec<Unknown>,
    /// Its score (BIC, or cross-validated RMS in m); `None` when its fit failed.
    pub score: Option<f64>,
    /// Why its fit failed, if it did.
    pub failure: Option<IdentifyError>,
    /// Whether the chosen model contains this step.
    pub in_model: bool,
}

/// The outcome of [`Plan::fit`].
#[derive(Clone, Debug)]
pub struct Fit {
    /// The chosen calibration.
    pub calibration: Calibration,
    /// The model-selection steps (empty without selection).
    pub steps: Vec<SelectionStep>,
    /// Number of robot unknowns (not frames or markers) in the chosen model.
    pub model_size: usize,
    /// The starting frames used.
    pub start: Frames,
    /// The candidates of evidence selection (empty for other selections).
    pub evidence: Vec<EvidenceScore>,
}

/// Frame and marker unknowns: 6 for the frame, 3 (position) or 6 (pose) a marker.
pub fn frame_unknowns(markers: usize, kind: MeasurementKind) -> Vec<Unknown> {
    let mut out: Vec<Unknown> = FrameCoord::ALL.iter().map(|&c| Unknown::Frame(c)).collect();
    for k in 0..markers {
        for &c in &FrameCoord::ALL {
            if !c.is_angle() || kind == MeasurementKind::Pose {
                out.push(Unknown::Marker(k, c));
            }
        }
    }
    out
}

impl Plan {
    fn start_frames(&self, data: &[Observation]) -> Frames {
        match (&self.known_frames, &self.frame_guess) {
            (Some(f), _) => f.clone(),
            (None, Some(g)) => crate::registration::initial_frames_from(
                &self.nominal,
                data,
                self.markers,
                Some(*g),
            ),
            (None, None) => initial_frames(&self.nominal, data, self.markers),
        }
    }

    /// The frame and marker unknowns (none when the frames are known).
    pub fn frame_unknowns(&self) -> Vec<Unknown> {
        if self.known_frames.is_none() {
            frame_unknowns(self.markers, self.setup.kind)
        } else {
            Vec::new()
        }
    }

    /// The unknowns of candidate `i` (frames first when estimated).
    pub fn unknowns(&self, i: usize) -> Vec<Unknown> {
        let mut out = self.frame_unknowns();
        out.extend(self.candidates.get(i).cloned().unwrap_or_default());
        out
    }

    /// The identification problem of robot unknowns `set` (with the frame
    /// unknowns) from the start frames `start`.
    pub fn problem(&self, set: &[Unknown], start: &Frames) -> Problem {
        let mut unknowns = self.frame_unknowns();
        unknowns.extend_from_slice(set);
        Problem {
            start: Estimate {
                model: self.nominal.clone(),
                frames: start.clone(),
            },
            unknowns,
            setup: self.setup.clone(),
        }
    }

    fn fit_set(
        &self,
        set: &[Unknown],
        start: &Frames,
        batches: &[Vec<Observation>],
    ) -> Result<Calibration, IdentifyError> {
        identify(&self.problem(set, start), batches, &self.options)
    }

    /// Calibrates from `batches`, making every choice from them alone.
    pub fn fit(&self, batches: &[Vec<Observation>]) -> Result<Fit, IdentifyError> {
        self.fit_with(batches, &Silent)
    }

    /// [`Plan::fit`], reporting the model-selection steps to `progress`.
    pub fn fit_with(
        &self,
        batches: &[Vec<Observation>],
        progress: &dyn Progress,
    ) -> Result<Fit, IdentifyError> {
        let all = one_batch(batches);
        let start = self.start_frames(&all[0]);
        // Candidates are scored on the data their final fit uses (and its
        // robust weights): all poses, or the newest batch (fewer if the
        // iterations stopped early); the nominal model on these.
        let scored: &[Observation] = match self.options.scheme {
            Scheme::Cumulative => &all[0],
            Scheme::Newest => batches.last().map_or(&[], Vec::as_slice),
        };
        let last = self.candidates.len().saturating_sub(1);
        if self.selection == ModelSelection::Forward {
            return self.forward(&start, batches, scored, progress);
        }
        if self.selection == ModelSelection::Evidence {
            return self.by_evidence(&start, batches, scored, progress);
        }
        if self.selection == ModelSelection::None {
            let set = self.candidates.get(last).cloned().unwrap_or_default();
            return Ok(Fit {
                calibration: self.fit_set(&set, &start, batches)?,
                steps: Vec::new(),
                model_size: set.len(),
                start,
                evidence: Vec::new(),
            });
        }
        let scores = self.nested_scores(&start, batches, scored, progress);
        // `select: strict` is about the parameters asked for: a candidate
        // that holds unidentifiable ones fails the run, it is not skipped.
        if self.options.select == crate::identify::Select::Strict {
            if let Some(Err(e)) = scores
                .iter()
                .find(|s| matches!(s, Err(IdentifyError::Unidentifiable { .. })))
            {
                return Err(e.clone());
            }
        }
        let finite: Vec<Option<f64>> = scores.iter().map(|s| s.as_ref().ok().copied()).collect();
        let chosen = best(&finite).unwrap_or(last);
        let set = self.candidates.get(chosen).cloned().unwrap_or_default();
        if set.is_empty() && self.frame_unknowns().is_empty() {
            return Err(IdentifyError::NothingSelected);
        }
        let steps = scores
            .into_iter()
            .enumerate()
            .map(|(i, score)| SelectionStep {
                added: match i {
                    0 => self.candidates[0].clone(),
                    _ => self.candidates[i]
                        .iter()
                        .copied()
                        .filter(|u| !self.candidates[i - 1].contains(u))
                        .collect(),
                },
                score: score.as_ref().ok().copied(),
                failure: score.err(),
                in_model: i <= chosen,
            })
            .collect();
        Ok(Fit {
            calibration: self.fit_set(&set, &start, batches)?,
            steps,
            model_size: set.len(),
            start,
            evidence: Vec::new(),
        })
    }

    /// The score of every nested candidate (BIC, or K-fold cross-validated
    /// RMS), or why its fit failed.
    fn nested_scores(
        &self,
        start: &Frames,
        batches: &[Vec<Observation>],
        scored: &[Observation],
        progress: &dyn Progress,
    ) -> Vec<Result<f64, IdentifyError>> {
        let all: Vec<Observation> = batches.iter().flatten().cloned().collect();
        let task = match self.selection {
            ModelSelection::Cv(_) => "model selection (cross-validation)",
            _ => "model selection (BIC)",
        };
        progress.begin(task, Some(self.candidates.len()));
        // In parallel, gathered in candidate order.
        let scores = self
            .candidates
            .par_iter()
            .map(|set| {
                let score = match self.selection {
                    ModelSelection::Cv(k) => self.cv_score(set, start, &all, k),
                    _ => self
                        .fitted(set, start, batches, scored)
                        .map(|state| state.bic(&self.setup)),
                };
                progress.advance();
                score
            })
            .collect();
        progress.end();
        scores
    }

    /// The K-fold cross-validated marker position RMS (m) of candidate `set`.
    fn cv_score(
        &self,
        set: &[Unknown],
        start: &Frames,
        all: &[Observation],
        k: usize,
    ) -> Result<f64, IdentifyError> {
        if set.is_empty() && self.frame_unknowns().is_empty() {
            // The nominal model: nothing is fitted, so its held-out errors
            // are its errors.
            let nominal = Estimate {
                model: self.nominal.clone(),
                frames: start.clone(),
            };
            return Ok(rms(&crate::measurement::position_errors(
                &nominal.model,
                &nominal.frames,
                all,
            )));
        }
        let mut single = self.clone();
        single.candidates = vec![set.to_vec()];
        single.selection = ModelSelection::None;
        let folds = kfold(all.len(), k.max(2), 0x5eed);
        single
            .cross_validate(all, &folds, &Silent)
            .map(|cv| rms(&cv.after_errors()))
    }

    /// The estimate of robot unknowns `set`: identified, or, for no robot
    /// unknown with known frames, the nominal model itself.
    fn fitted(
        &self,
        set: &[Unknown],
        start: &Frames,
        batches: &[Vec<Observation>],
        scored: &[Observation],
    ) -> Result<State, IdentifyError> {
        if set.is_empty() && self.frame_unknowns().is_empty() {
            let nominal = Estimate {
                model: self.nominal.clone(),
                frames: start.clone(),
            };
            return Ok(State::Nominal(nominal, scored.to_vec()));
        }
        let c = self.fit_set(set, start, batches)?;
        let data = c.fitted_poses(batches).into_owned();
        Ok(State::Fitted(c, data))
    }

    /// The remaining unknown of `remaining` that most lowers the
    /// linearised residual at `state`, if any adds a direction of its own.
    fn best_addition(&self, state: &State, remaining: &[Unknown]) -> Option<usize> {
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
    fn forward(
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
    fn by_evidence(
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
        let ((frames, sparse), complete) = rayon::join(
            || {
                let frames = plain.fitted(&[], start, batches, scored);
                let sparse = frames
                    .clone()
                    .and_then(|f| plain.forward_from(f, start, batches, progress));
                (frames, sparse)
            },
            || full.fit_set(&pool, start, batches),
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
        let complete = match complete {
            Ok(c) => {
                let data = c.fitted_poses(batches).into_owned();
                Scored::new(Candidate::Prior, pool.len(), Ok(c), &data, setup)
            }
            Err(e) => Scored::new(Candidate::Prior, pool.len(), Err(e), &[], setup),
        };
        let mut all = [frames, sparse, complete];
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
                failure: s.log_evidence.as_ref().err().cloned(),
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

    /// The frames-only plan: nominal geometry, frames estimated (or known).
    pub fn frames_only(&self) -> Plan {
        let mut p = self.clone();
        p.candidates = vec![Vec::new()];
        p.selection = ModelSelection::None;
        p
    }

    /// The uncalibrated reference on every pose of `batches`: the nominal
    /// model seen through the known frames, or through frames fitted on
    /// nominal geometry (to all the poses at once).
    pub fn baseline(&self, batches: &[Vec<Observation>]) -> Result<Estimate, IdentifyError> {
        self.baseline_with(&self.frames_only(), batches)
    }

    fn baseline_with(
        &self,
        frames_only: &Plan,
        batches: &[Vec<Observation>],
    ) -> Result<Estimate, IdentifyError> {
        match &self.known_frames {
            Some(frames) => Ok(Estimate {
                model: self.nominal.clone(),
                frames: frames.clone(),
            }),
            None => Ok(frames_only.fit(&one_batch(batches))?.calibration.estimate),
        }
    }

    /// Cross-validation over `folds` (held-out indices into `data`): the
    /// held-out readings predicted by the frames-only fit ("before") and by
    /// the full plan ("after"), each fitted without them; one step of
    /// `progress` a fold.
    pub fn cross_validate(
        &self,
        data: &[Observation],
        folds: &[Vec<usize>],
        progress: &dyn Progress,
    ) -> Result<CrossValidation, IdentifyError> {
        let frames_only = self.frames_only();
        // The folds in parallel, each its own fit; gathered in fold order,
        // and the first failing fold's error, so the outcome does not
        // depend on the threads.
        let fold = |(fold, test): (usize, &Vec<usize>)| {
            let mut held_out = vec![false; data.len()];
            for &i in test {
                held_out[i] = true;
            }
            let train: Vec<Observation> = data
                .iter()
                .zip(&held_out)
                .filter(|(_, &h)| !h)
                .map(|(o, _)| o.clone())
                .collect();
            let held: Vec<Observation> = test.iter().map(|&i| data[i].clone()).collect();
            let train = [train];
            let before = self.baseline_with(&frames_only, &train)?;
            let after = self.fit(&train)?;
            let b = predicted_positions(&before, &held);
            let a = predicted_positions(&after.calibration.estimate, &held);
            let readings = test
                .iter()
                .flat_map(|&pose| data[pose].readings.iter().map(move |r| (pose, r)));
            let held_out: Vec<HeldOut> = readings
                .zip(b)
                .zip(a)
                .map(|(((pose, r), before), after)| HeldOut {
                    fold,
                    pose,
                    marker: r.marker,
                    measured: r.position,
                    before,
                    after,
                })
                .collect();
            progress.advance();
            let chosen = after
                .evidence
                .iter()
                .find(|e| e.chosen)
                .map(|e| e.candidate);
            Ok((held_out, after.model_size, chosen))
        };
        type FoldResult = Result<(Vec<HeldOut>, usize, Option<Candidate>), IdentifyError>;
        let results: Vec<FoldResult> = folds.par_iter().enumerate().map(fold).collect();
        let mut out = CrossValidation::default();
        for result in results {
            let (held_out, size, chosen) = result?;
            out.readings.extend(held_out);
            out.model_sizes.push(size);
            out.candidates.extend(chosen);
        }
        Ok(out)
    }
}

/// Every pose of `batches` as one batch: borrowed when they already are
/// one (no copy of a large campaign).
fn one_batch(batches: &[Vec<Observation>]) -> Cow<'_, [Vec<Observation>]> {
    if batches.len() == 1 {
        Cow::Borrowed(batches)
    } else {
        Cow::Owned(vec![batches.iter().flatten().cloned().collect()])
    }
}

/// One held-out reading of a cross-validation.
#[derive(Clone, Debug, PartialEq)]
pub struct HeldOut {
    /// The fold (0-based) that held it out.
    pub fold: usize,
    /// Index of its pose in the data.
    pub pose: usize,
    /// Index of its marker.
    pub marker: usize,
    /// Measured position (m).
    pub measured: Vector3<f64>,
    /// Predicted by the frames-only fit of the other poses (m).
    pub before: Vector3<f64>,
    /// Predicted by the calibration of the other poses (m).
    pub after: Vector3<f64>,
}

/// Held-out predictions of a cross-validation.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CrossValidation {
    /// Every held-out reading, fold by fold.
    pub readings: Vec<HeldOut>,
    /// The number of robot unknowns each fold's model selection kept.
    pub model_sizes: Vec<usize>,
    /// The candidate each fold's evidence selection chose (empty for other selections).
    pub candidates: Vec<Candidate>,
}

impl CrossValidation {
    /// Position errors (m) of the frames-only fits.
    pub fn before_errors(&self) -> Vec<f64> {
        self.readings
            .iter()
            .map(|r| (r.measured - r.before).norm())
            .collect()
    }

    /// Position errors (m) of the calibrations.
    pub fn after_errors(&self) -> Vec<f64> {
        self.readings
            .iter()
            .map(|r| (r.measured - r.after).norm())
            .collect()
    }
}

/// RMS of errors.
pub fn rms(e: &[f64]) -> f64 {
    if e.is_empty() {
        return 0.0;
    }
    (e.iter().map(|v| v * v).sum::<f64>() / e.len() as f64).sqrt()
}

fn best(scores: &[Option<f64>]) -> Option<usize> {
    scores
        .iter()
        .enumerate()
        .filter_map(|(i, s)| s.map(|s| (i, s)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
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
enum State {
    Fitted(Calibration, Vec<Observation>),
    Nominal(Estimate, Vec<Observation>),
}

impl State {
    fn bic(&self, setup: &MeasurementSetup) -> f64 {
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

fn bic_of(
    e: &Estimate,
    weights: Option<&[f64]>,
    rank: usize,
    setup: &MeasurementSetup,
    data: &[Observation],
) -> f64 {
    let r = residuals(e, setup, data, weights);
    let m = r.len() as f64;
    m * (r.norm_squared() / m).ln() + rank as f64 * m.ln()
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
    let m = crate::problem::rows(setup, data) as f64;
    -0.5 * bic_of(e, weights, rank, setup, data)
        - 0.5 * m * (1.0 + (2.0 * std::f64::consts::PI).ln())
}

/// ln C(n, k), the log of the number of subsets of size k of n.
pub fn ln_choose(n: usize, k: usize) -> f64 {
    let k = k.min(n - k.min(n));
    (0..k).map(|i| ((n - i) as f64 / (i + 1) as f64).ln()).sum()
}

/// Leave-one-out folds.
pub fn loo(n: usize) -> Vec<Vec<usize>> {
    (0..n).map(|i| vec![i]).collect()
}

/// K folds of a seeded random permutation.
pub fn kfold(n: usize, k: usize, seed: u64) -> Vec<Vec<usize>> {
    let order = permutation(n, seed);
    let k = k.clamp(1, n.max(1));
    (0..k)
        .map(|f| order.iter().copied().skip(f).step_by(k).collect())
        .collect()
}

/// One hold-out fold of `fraction` of the poses (at least one).
pub fn holdout(n: usize, fraction: f64, seed: u64) -> Vec<Vec<usize>> {
    let order = permutation(n, seed);
    let count = ((n as f64 * fraction).round() as usize).clamp(1, n.saturating_sub(1).max(1));
    vec![order.into_iter().take(count).collect()]
}

fn permutation(n: usize, seed: u64) -> Vec<usize> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut order: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        let j = rng.random_range(0..=i);
        order.swap(i, j);
    }
    order
}

/// Position (m) of every reading predicted by an estimate, observation by
/// observation, reading by reading.
pub fn predicted_positions(e: &Estimate, data: &[Observation]) -> Vec<Vector3<f64>> {
    crate::measurement::par_chunks(data, |_, chunk| {
        let mut ws = robocal_model::Workspace::new(&e.model);
        chunk
            .iter()
            .flat_map(|o| o.readings.iter().map(move |r| (o, r)))
            .map(|(o, r)| {
                crate::measurement::predict_position(&e.model, &e.frames, r.marker, &o.q, &mut ws)
            })
            .collect()
    })
}
