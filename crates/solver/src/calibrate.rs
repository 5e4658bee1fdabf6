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

use nalgebra::{Point3, Vector3};
use robocal_model::{FrameCoord, KinematicModel};

use crate::frames_start::initial_frames;
use crate::identify::{identify, Calibration, IdentifyError, IdentifyOptions, Problem};
use crate::measurement::{position_errors, Frames, MeasurementKind, MeasurementSetup, Observation};
use crate::problem::{residuals, Estimate, Unknown};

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

/// The outcome of [`Plan::fit`].
#[derive(Clone, Debug)]
pub struct Fit {
    /// The chosen calibration.
    pub calibration: Calibration,
    /// Index of the chosen candidate.
    pub chosen: usize,
    /// Each candidate's score (BIC, or CV RMS in m); empty without selection.
    pub scores: Vec<Option<f64>>,
    /// The starting frames used.
    pub start: Frames,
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
            (None, Some(g)) => crate::frames_start::initial_frames_from(
                &self.nominal,
                data,
                self.markers,
                Some(*g),
            ),
            (None, None) => initial_frames(&self.nominal, data, self.markers),
        }
    }

    /// The unknowns of candidate `i` (frames first when estimated).
    pub fn unknowns(&self, i: usize) -> Vec<Unknown> {
        let mut out = if self.known_frames.is_none() {
            frame_unknowns(self.markers, self.setup.kind)
        } else {
            Vec::new()
        };
        out.extend(self.candidates.get(i).cloned().unwrap_or_default());
        out
    }

    fn fit_candidate(
        &self,
        i: usize,
        start: &Frames,
        batches: &[Vec<Observation>],
    ) -> Result<Calibration, IdentifyError> {
        let problem = Problem {
            start: Estimate {
                model: self.nominal.clone(),
                frames: start.clone(),
            },
            unknowns: self.unknowns(i),
            setup: self.setup.clone(),
        };
        identify(&problem, batches, &self.options)
    }

    /// Calibrates from `batches`, making every choice from them alone.
    pub fn fit(&self, batches: &[Vec<Observation>]) -> Result<Fit, IdentifyError> {
        let all: Vec<Observation> = batches.iter().flatten().cloned().collect();
        let start = self.start_frames(&all);
        let last = self.candidates.len().saturating_sub(1);
        if self.selection == ModelSelection::Forward {
            return self.forward(&start, batches, &all);
        }
        let (chosen, scores) = match self.selection {
            ModelSelection::None | ModelSelection::Forward => (last, Vec::new()),
            ModelSelection::Bic => {
                let scores: Vec<Option<f64>> = (0..self.candidates.len())
                    .map(|i| {
                        self.fit_candidate(i, &start, batches)
                            .ok()
                            .map(|c| bic(&c, &self.setup, &all))
                    })
                    .collect();
                (best(&scores).unwrap_or(last), scores)
            }
            ModelSelection::Cv(k) => {
                let folds = kfold(all.len(), k.max(2), 0x5eed);
                let scores: Vec<Option<f64>> = (0..self.candidates.len())
                    .map(|i| {
                        let mut single = self.clone();
                        single.candidates = vec![self.candidates[i].clone()];
                        single.selection = ModelSelection::None;
                        single
                            .cross_validate(&all, &folds)
                            .ok()
                            .map(|cv| rms(&cv.after_m))
                    })
                    .collect();
                (best(&scores).unwrap_or(last), scores)
            }
        };
        let calibration = self.fit_candidate(chosen, &start, batches)?;
        Ok(Fit {
            calibration,
            chosen,
            scores,
            start,
        })
    }

    fn fit_set(
        &self,
        set: &[Unknown],
        start: &Frames,
        batches: &[Vec<Observation>],
    ) -> Result<Calibration, IdentifyError> {
        let mut unknowns = self.unknowns(usize::MAX);
        unknowns.extend_from_slice(set);
        let problem = Problem {
            start: Estimate {
                model: self.nominal.clone(),
                frames: start.clone(),
            },
            unknowns,
            setup: self.setup.clone(),
        };
        identify(&problem, batches, &self.options)
    }

    /// Forward selection by BIC (see the module documentation).
    fn forward(
        &self,
        start: &Frames,
        batches: &[Vec<Observation>],
        all: &[Observation],
    ) -> Result<Fit, IdentifyError> {
        let pool: Vec<Unknown> = self.candidates.last().cloned().unwrap_or_default();
        let mut set: Vec<Unknown> = Vec::new();
        let mut best_fit = self.fit_set(&set, start, batches)?;
        let mut best_bic = bic(&best_fit, &self.setup, all);
        let mut scores = vec![Some(best_bic)];
        loop {
            let remaining: Vec<Unknown> =
                pool.iter().copied().filter(|u| !set.contains(u)).collect();
            if remaining.is_empty() {
                break;
            }
            // Linearised gain of each remaining parameter at the current fit.
            let current = &best_fit.params;
            let mut columns = current.clone();
            columns.extend_from_slice(&remaining);
            let lin = crate::problem::linearize(
                &best_fit.estimate,
                &self.setup,
                all,
                &columns,
                Some(&best_fit.weights),
            );
            let sizes: Vec<f64> = columns
                .iter()
                .map(|&u| self.options.expected.of(u))
                .collect();
            let scaled = crate::identifiability::scale_columns(&lin.jacobian, &sizes);
            let ident: Vec<usize> = best_fit.identifiability.identifiable.clone();
            let basis = nalgebra::DMatrix::from_fn(scaled.nrows(), ident.len(), |i, k| {
                scaled[(i, ident[k])]
            });
            let project = |v: &nalgebra::DVector<f64>| {
                if ident.is_empty() {
                    v.clone()
                } else {
                    let (c, _) = crate::linalg::least_squares(&basis, v);
                    v - &basis * c
                }
            };
            let r = project(&lin.residuals);
            let mut pick: Option<(usize, f64)> = None;
            for (k, _) in remaining.iter().enumerate() {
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
            let Some((k, _)) = pick else { break };
            let mut trial_set = set.clone();
            trial_set.push(remaining[k]);
            let Ok(trial) = self.fit_set(&trial_set, start, batches) else {
                break;
            };
            let trial_bic = bic(&trial, &self.setup, all);
            if trial_bic >= best_bic {
                break;
            }
            set = trial_set;
            best_fit = trial;
            best_bic = trial_bic;
            scores.push(Some(best_bic));
        }
        Ok(Fit {
            chosen: set.len(),
            calibration: best_fit,
            scores,
            start: start.clone(),
        })
    }

    /// The frames-only plan: nominal geometry, frames estimated (or known).
    pub fn frames_only(&self) -> Plan {
        let mut p = self.clone();
        p.candidates = vec![Vec::new()];
        p.selection = ModelSelection::None;
        p
    }

    /// The uncalibrated reference on `data`: the nominal model seen through
    /// the known frames, or through frames fitted on nominal geometry.
    pub fn baseline(&self, data: &[Observation]) -> Result<Estimate, IdentifyError> {
        self.baseline_with(&self.frames_only(), data)
    }

    fn baseline_with(
        &self,
        frames_only: &Plan,
        data: &[Observation],
    ) -> Result<Estimate, IdentifyError> {
        match &self.known_frames {
            Some(frames) => Ok(Estimate {
                model: self.nominal.clone(),
                frames: frames.clone(),
            }),
            None => Ok(frames_only
                .fit(std::slice::from_ref(&data.to_vec()))?
                .calibration
                .estimate),
        }
    }

    /// Cross-validation over `folds` (held-out indices into `data`): marker
    /// position errors of the held-out poses, with the frames-only fit
    /// ("before") and with the full plan ("after").
    pub fn cross_validate(
        &self,
        data: &[Observation],
        folds: &[Vec<usize>],
    ) -> Result<CrossValidation, IdentifyError> {
        let frames_only = self.frames_only();
        let mut out = CrossValidation::default();
        for test in folds {
            let train: Vec<Observation> = data
                .iter()
                .enumerate()
                .filter(|(i, _)| !test.contains(i))
                .map(|(_, o)| o.clone())
                .collect();
            let held: Vec<Observation> = test.iter().map(|&i| data[i].clone()).collect();
            let e = self.baseline_with(&frames_only, &train)?;
            let after = self.fit(std::slice::from_ref(&train))?;
            out.before_m
                .extend(position_errors(&e.model, &e.frames, &held));
            let e = &after.calibration.estimate;
            out.after_m
                .extend(position_errors(&e.model, &e.frames, &held));
            out.chosen.push(after.chosen);
        }
        Ok(out)
    }
}

/// Held-out errors of a cross-validation.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CrossValidation {
    /// Marker position errors (m) with the frames fitted on nominal geometry.
    pub before_m: Vec<f64>,
    /// Marker position errors (m) after calibration.
    pub after_m: Vec<f64>,
    /// The candidate chosen in each fold.
    pub chosen: Vec<usize>,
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

/// BIC of a calibration on `data`: m·ln(RSS/m) + k·ln(m).
pub fn bic(c: &Calibration, setup: &MeasurementSetup, data: &[Observation]) -> f64 {
    let e = residuals(&c.estimate, setup, data, Some(&c.weights));
    let m = e.len() as f64;
    let k = c.identifiability.rank as f64;
    m * (e.norm_squared() / m).ln() + k * m.ln()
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

/// Position of every reading predicted by an estimate (for reports).
pub fn predicted_positions(e: &Estimate, data: &[Observation]) -> Vec<Vector3<f64>> {
    let mut ws = robocal_model::Workspace::new(&e.model);
    data.iter()
        .flat_map(|o| o.readings.iter().map(move |r| (o, r)))
        .map(|(o, r)| {
            (crate::measurement::predict(&e.model, &e.frames, r.marker, &o.q, &mut ws)
                * Point3::origin())
            .coords
        })
        .collect()
}
