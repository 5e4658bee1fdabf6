//! A whole calibration of one data set, and its validation.
//!
//! [`Calibrator::fit`] makes every choice from the data it is given: starting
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
//! `Evidence`: four candidates compared by their log evidence
//! ([`crate::prior`]): the frames alone, the sparse model of `Forward`
//! (BIC ≈ −2 ln evidence), the last candidate complete under a prior
//! (the configured one, or the empirical-Bayes prior), whose evidence is
//! the Gaussian marginal likelihood at the linearisation, and the last
//! candidate complete without a prior (plain least squares, by BIC). The
//! highest log evidence + log model prior wins.
//!
//! With pose data each kind (position, orientation) has its own noise
//! level ([`crate::identify::components`]): the BIC is then
//! Σ_k m_k·ln(RSS_k/m_k) + k·ln(m), RSS_k in units of the kind's declared
//! σ, and the evidence is in those units too, so that candidates compare
//! on the same footing whatever weights each fit settled on.
//!
//! Every choice is recorded as a [`SelectionStep`]: the unknowns it added,
//! its score, and whether the chosen model contains it; `Evidence` records
//! its four candidates as [`EvidenceScore`]s, and the forward steps.

use std::borrow::Cow;

use rayon::prelude::*;
use robocal_model::{FrameCoord, KinematicModel};

use crate::identify::{identify, Calibration, IdentifyError, IdentifyOptions, Scheme};
use crate::measurement::{Frames, MeasurementKind, MeasurementSetup, Observation};
use crate::problem::{Estimate, Problem, Unknown};
use crate::progress::{Progress, Silent};
use crate::registration::initial_frames;

mod folds;
pub mod reregister;
mod selection;

pub use folds::{
    held_out_readings, holdout, kfold, loo, predicted_positions, reading_orientation_errors,
    CrossValidation, HeldOut, OrientationErrors,
};
use selection::State;
pub use selection::{bic, ln_choose};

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
    /// under a prior or without one, by their log evidence.
    Evidence,
}

/// A candidate of evidence selection.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum Candidate {
    /// Nominal geometry, frames estimated (or known).
    FramesOnly,
    /// The BIC forward-selected sparse model.
    Sparse,
    /// Every parameter of the last candidate, under the prior.
    Prior,
    /// Every identifiable parameter of the last candidate, no prior.
    LeastSquares,
}

impl Candidate {
    /// `frames_only`, `sparse`, `prior` or `least_squares`.
    pub fn as_str(self) -> &'static str {
        match self {
            Candidate::FramesOnly => "frames_only",
            Candidate::Sparse => "sparse",
            Candidate::Prior => "prior",
            Candidate::LeastSquares => "least_squares",
        }
    }
}

/// One candidate's score in evidence selection.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct EvidenceScore {
    /// `frames_only`, `sparse` (BIC forward), `prior` (complete, under the
    /// prior) or `least_squares` (complete, no prior).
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
    /// Why its fit failed, in words, if it did.
    pub failure: Option<String>,
    /// Whether it was chosen.
    pub chosen: bool,
}

/// Everything needed to calibrate a data set.
#[derive(Clone, Debug)]
pub struct Calibrator {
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

/// The outcome of [`Calibrator::fit`].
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

impl Calibrator {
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

    pub(crate) fn fit_set(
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

    /// [`Calibrator::fit`], reporting the model-selection steps to `progress`.
    pub fn fit_with(
        &self,
        batches: &[Vec<Observation>],
        progress: &dyn Progress,
    ) -> Result<Fit, IdentifyError> {
        let all = one_batch(batches);
        // The true cause of degenerate data first, before a frame is
        // registered or a model chosen: the same whatever those settings.
        let complete = self.candidates.last().map_or(0, Vec::len) + self.frame_unknowns().len();
        crate::identify::degenerate::check(&self.setup, &all[0], complete)?;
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
    pub(crate) fn fitted(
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

    /// The frames-only plan: nominal geometry, frames estimated (or known).
    pub fn frames_only(&self) -> Calibrator {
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

    pub(crate) fn baseline_with(
        &self,
        frames_only: &Calibrator,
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
}

/// Every pose of `batches` as one batch: borrowed when they already are
/// one (no copy of a large campaign).
pub(crate) fn one_batch(batches: &[Vec<Observation>]) -> Cow<'_, [Vec<Observation>]> {
    if batches.len() == 1 {
        Cow::Borrowed(batches)
    } else {
        Cow::Owned(vec![batches.iter().flatten().cloned().collect()])
    }
}

/// RMS of errors.
pub fn rms(e: &[f64]) -> f64 {
    if e.is_empty() {
        return 0.0;
    }
    (e.iter().map(|v| v * v).sum::<f64>() / e.len() as f64).sqrt()
}

pub(crate) fn best(scores: &[Option<f64>]) -> Option<usize> {
    scores
        .iter()
        .enumerate()
        .filter_map(|(i, s)| s.map(|s| (i, s)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}
#[cfg(test)]
mod tests {
    use super::*;
    use crate::measurement::Noise;
    use crate::simulate::{simulate, SimulationSpec};
    use nalgebra::Vector3;
    use robocal_model::{reference, Param, RowParam};

    const POINT: [f64; 3] = [0.05, 0.0, 0.1];

    fn setup() -> MeasurementSetup {
        MeasurementSetup {
            kind: MeasurementKind::Position,
            noise: Noise {
                position_m: 1e-5,
                orientation_rad: 1.0,
            },
        }
    }

    /// A PUMA whose joint_2.theta is 2 mrad and joint_3.a 0.5 mm off
    /// nominal, measured at `poses` random poses through known frames.
    fn campaign(poses: usize) -> (Calibrator, Vec<Vec<Observation>>) {
        let nominal = reference::puma560();
        let frames = Frames::single_point(Vector3::from(POINT));
        let spec = SimulationSpec {
            deviations: vec![
                (Param::Row(1, RowParam::Theta), 2e-3),
                (Param::Row(2, RowParam::A), 0.5e-3),
            ],
            random: None,
            seed: 11,
            noise_seed: None,
            batches: 1,
            poses_per_batch: poses,
            validation_poses: 0,
            outliers: None,
            configurations: Vec::new(),
        };
        let sim = simulate(&nominal, &frames, &setup(), &spec);
        let calibrator = Calibrator {
            candidates: vec![vec![
                Unknown::Model(Param::Row(1, RowParam::Theta)),
                Unknown::Model(Param::Row(2, RowParam::A)),
            ]],
            nominal,
            setup: setup(),
            known_frames: Some(frames),
            frame_guess: None,
            markers: 1,
            selection: ModelSelection::None,
            options: IdentifyOptions::default(),
        };
        (calibrator, sim.batches)
    }

    #[test]
    fn folds_partition_the_poses() {
        for (n, k) in [(10, 3), (7, 7), (100, 10), (5, 9)] {
            let folds = kfold(n, k, 4);
            let mut all: Vec<usize> = folds.iter().flatten().copied().collect();
            all.sort_unstable();
            assert_eq!(all, (0..n).collect::<Vec<_>>(), "every pose once");
            let sizes: Vec<usize> = folds.iter().map(Vec::len).collect();
            let (lo, hi) = (sizes.iter().min().unwrap(), sizes.iter().max().unwrap());
            assert!(hi - lo <= 1, "balanced: {sizes:?}");
            assert_eq!(folds, kfold(n, k, 4), "the seed decides");
        }
        assert_eq!(loo(3), [vec![0], vec![1], vec![2]]);
        // round(20 × 0.25) = 5 poses held out; always at least one, never all.
        assert_eq!(holdout(20, 0.25, 1)[0].len(), 5);
        assert_eq!(holdout(3, 0.01, 1)[0].len(), 1);
        assert_eq!(holdout(3, 0.99, 1)[0].len(), 2);
    }

    #[test]
    fn counting_and_rms_match_their_closed_forms() {
        assert!((ln_choose(5, 2) - 10f64.ln()).abs() < 1e-12);
        assert!((ln_choose(40, 3) - 9880f64.ln()).abs() < 1e-12);
        assert_eq!(ln_choose(7, 0), 0.0);
        assert_eq!(ln_choose(7, 7), 0.0);
        assert!((rms(&[3.0, 4.0]) - 12.5f64.sqrt()).abs() < 1e-15);
        assert_eq!(rms(&[]), 0.0);
        assert_eq!(best(&[Some(3.0), None, Some(-1.0), Some(2.0)]), Some(2));
        assert_eq!(best(&[None, None]), None);
    }

    /// A fit recovers the deviations within 4σ; with known frames the
    /// baseline is the nominal model itself.
    #[test]
    fn a_fit_recovers_the_deviations_and_the_baseline_is_nominal() {
        let (calibrator, batches) = campaign(30);
        let fit = calibrator.fit(&batches).unwrap();
        for (id, truth) in [("joint_2.theta", 2e-3), ("joint_3.a", 0.5e-3)] {
            let p = fit.calibration.parameter(id).unwrap();
            let sd = p.std.unwrap();
            assert!(
                (p.estimate - p.nominal - truth).abs() < 4.0 * sd,
                "{id}: {} vs {truth}",
                p.estimate - p.nominal
            );
        }
        assert_eq!(fit.model_size, 2);
        let baseline = calibrator.baseline(&batches).unwrap();
        assert_eq!(baseline.model, calibrator.nominal);
        assert_eq!(baseline.frames, Frames::single_point(Vector3::from(POINT)));
    }

    /// Each fold's held-out prediction is that of a fit without the fold's
    /// poses (a second computation, pose by pose).
    #[test]
    fn cross_validation_predicts_each_fold_from_a_fit_without_it() {
        let (calibrator, batches) = campaign(12);
        let data = &batches[0];
        let folds = kfold(data.len(), 3, 2);
        let cv = calibrator.cross_validate(data, &folds, &Silent).unwrap();
        assert_eq!(cv.readings.len(), data.len());
        assert_eq!(cv.model_sizes, [2, 2, 2]);
        for (f, fold) in folds.iter().enumerate() {
            let train: Vec<Observation> = (0..data.len())
                .filter(|i| !fold.contains(i))
                .map(|i| data[i].clone())
                .collect();
            let direct = calibrator.fit(&[train]).unwrap();
            let held: Vec<Observation> = fold.iter().map(|&i| data[i].clone()).collect();
            let predicted = predicted_positions(&direct.calibration.estimate, &held);
            let from_cv: Vec<&HeldOut> = cv.readings.iter().filter(|r| r.fold == f).collect();
            assert_eq!(from_cv.len(), fold.len());
            for (r, p) in from_cv.iter().zip(&predicted) {
                assert!((r.after - p).norm() < 1e-12, "fold {f}");
                assert_eq!(r.measured, data[r.pose].readings[0].position);
            }
        }
    }

    /// With the frames known and nothing to gain, BIC keeps the nominal
    /// model: a robot that matches its drawing is not "calibrated".
    #[test]
    fn bic_selection_keeps_nothing_for_an_exact_robot() {
        let nominal = reference::puma560();
        let frames = Frames::single_point(Vector3::from(POINT));
        let spec = SimulationSpec {
            deviations: Vec::new(),
            random: None,
            seed: 5,
            noise_seed: None,
            batches: 1,
            poses_per_batch: 25,
            validation_poses: 0,
            outliers: None,
            configurations: Vec::new(),
        };
        let sim = simulate(&nominal, &frames, &setup(), &spec);
        let thetas: Vec<Unknown> = (0..6)
            .map(|i| Unknown::Model(Param::Row(i, RowParam::Theta)))
            .collect();
        let calibrator = Calibrator {
            candidates: vec![Vec::new(), thetas],
            nominal,
            setup: setup(),
            known_frames: Some(frames),
            frame_guess: None,
            markers: 1,
            selection: ModelSelection::Bic,
            options: IdentifyOptions::default(),
        };
        assert_eq!(
            calibrator.fit(&sim.batches).unwrap_err(),
            IdentifyError::NothingSelected
        );
    }
}
