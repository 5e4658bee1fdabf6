//! The iterated least squares of [`super::identify`] as a state machine:
//! `step` takes one iteration, `refreeze` repeats the rank analysis at the
//! estimate and freezes parameters that turned out unidentifiable after
//! having moved, and `finish` computes the statistics.

use std::borrow::Cow;
use std::ops::Range;

use nalgebra::{DMatrix, DVector};

use crate::identifiability::{analyze_with, scale_columns, Identifiability};
use crate::linalg::{inverse_gram, inverse_gram_diagonal, least_squares};
use crate::measurement::{
    position_errors, rms_max, MeasurementKind, MeasurementSetup, Observation,
};
use crate::prior::{Active, PriorFit};
use crate::problem::{reduce, Estimate, Problem, Reduced};

use super::components::{NoiseComponent, NoiseKind, Split};
use super::step::{psi_cost, robust_weights, take_step, Step, StepContext, System};
use super::{
    describe_unidentified, Calibration, Covariance, Dependence, IdentifyError, IdentifyOptions,
    Iteration, ParameterEstimate, Scheme, Select, Status, Termination, ABSORBS_SIGMA,
    PRIOR_DOMINATED,
};

/// The checks before any iteration: something to identify, poses that
/// differ, and enough equations.
fn check_request(
    problem: &Problem,
    batches: &[Vec<Observation>],
    campaign: &[Observation],
    final_data: &[Observation],
    opts: &IdentifyOptions,
) -> Result<(), IdentifyError> {
    let unknowns = &problem.unknowns;
    let setup = &problem.setup;
    if unknowns.is_empty() {
        return Err(IdentifyError::NoParameters);
    }
    if campaign.len() > 1
        && campaign.iter().all(|o| {
            o.q.iter()
                .zip(&campaign[0].q)
                .all(|(a, b)| (a - b).abs() <= 1e-12 * (1.0 + b.abs()))
        })
    {
        return Err(IdentifyError::IdenticalPoses {
            poses: campaign.len(),
        });
    }
    let equations = |obs: &[Observation]| crate::problem::rows(setup, obs);
    let (smallest_eq, smallest_poses) = match opts.scheme {
        Scheme::Cumulative => (equations(final_data), final_data.len()),
        Scheme::Newest => batches
            .iter()
            .map(|b| (equations(b), b.len()))
            .min()
            .unwrap_or((0, 0)),
    };
    if smallest_eq < unknowns.len() {
        let per_pose = smallest_eq
            .checked_div(smallest_poses)
            .unwrap_or(setup.kind.equations())
            .max(1);
        return Err(IdentifyError::TooFewEquations {
            equations: smallest_eq,
            poses: smallest_poses,
            parameters: unknowns.len(),
            needed: unknowns.len().div_ceil(per_pose),
        });
    }
    Ok(())
}

/// The poses of `batches[range]`: borrowed when they are one batch (no
/// copy of a large campaign), else gathered.
pub(super) fn joined(batches: &[Vec<Observation>], range: Range<usize>) -> Cow<'_, [Observation]> {
    match &batches[range] {
        [one] => Cow::Borrowed(one.as_slice()),
        many => Cow::Owned(many.iter().flatten().cloned().collect()),
    }
}

/// The iterated least squares of [`identify`], as a state machine.
pub(super) struct Solver<'a> {
    problem: &'a Problem,
    batches: &'a [Vec<Observation>],
    opts: &'a IdentifyOptions,
    sizes: Vec<f64>,
    /// Every pose of every batch.
    campaign: Cow<'a, [Observation]>,
    /// The poses of the final fit (all, or the newest batch).
    final_data: Cow<'a, [Observation]>,
    /// The batches of the last step taken: what the final statistics
    /// describe (fewer than `final_data` when the iterations stopped early).
    fitted: Range<usize>,
    current: Estimate,
    iterations: Vec<Iteration>,
    lambda: f64,
    termination: Termination,
    /// Unknowns frozen at their start: unidentifiable at an estimate after
    /// having moved (a redundant pair whose pivot order flipped).
    frozen: Vec<bool>,
    /// Unknowns estimated in the previous iteration: pivoted first next time.
    estimated: Vec<bool>,
    /// Iterations taken, and the limit of this round.
    k: usize,
    limit: usize,
    /// The prior, with its current noise and scales, if any unknown has one.
    prior: Option<Active>,
    /// The unknowns' ids, in order.
    ids: Vec<String>,
    /// The noise the equations are weighted with: the declared, the
    /// orientation's times `factor` (see [`super::components`]).
    setup: MeasurementSetup,
    /// Pose data's orientation σ relative to the declared (variance
    /// components); `None` for one kind of equations.
    factor: Option<f64>,
    /// The last linearisation split by kind (pose data).
    split: Option<Split>,
    /// The equations of the last linearisation (its rows, less the zero
    /// orientation rows of pose readings without an orientation).
    equations: usize,
}

impl<'a> Solver<'a> {
    pub(super) fn new(
        problem: &'a Problem,
        batches: &'a [Vec<Observation>],
        opts: &'a IdentifyOptions,
    ) -> Result<Solver<'a>, IdentifyError> {
        let campaign = joined(batches, 0..batches.len());
        let final_data = match opts.scheme {
            Scheme::Cumulative => campaign.clone(),
            Scheme::Newest => joined(batches, batches.len().saturating_sub(1)..batches.len()),
        };
        check_request(problem, batches, &campaign, &final_data, opts)?;
        let n = problem.unknowns.len();
        let fitted = if batches.len() > 1 {
            0..1
        } else {
            0..batches.len()
        };
        Ok(Solver {
            problem,
            batches,
            opts,
            sizes: opts.expected.sizes(&problem.unknowns),
            ids: problem
                .unknowns
                .iter()
                .map(|u| u.id(&problem.start.model))
                .collect(),
            campaign,
            final_data,
            fitted,
            current: problem.start.clone(),
            iterations: Vec::new(),
            lambda: 0.0,
            termination: Termination::MaxIterations,
            frozen: vec![false; n],
            estimated: vec![false; n],
            k: 0,
            limit: opts.max_iterations,
            prior: opts
                .prior
                .as_ref()
                .map(|p| Active::new(p, &problem.unknowns, &problem.start, &opts.expected))
                .filter(Active::any),
            setup: problem.setup.clone(),
            factor: (problem.setup.kind == MeasurementKind::Pose && opts.noise_per_kind)
                .then_some(1.0),
            split: None,
            equations: 0,
        })
    }

    /// The data of the next iteration and its 1-based batch; `None` when
    /// the batches cap the iterations (`newest`).
    fn next_data(&self) -> Option<(Cow<'a, [Observation]>, Option<usize>)> {
        let n_batches = self.batches.len();
        let k = self.k;
        if n_batches > 1 && k < n_batches {
            Some(match self.opts.scheme {
                Scheme::Cumulative => (joined(self.batches, 0..k + 1), Some(k + 1)),
                Scheme::Newest => (joined(self.batches, k..k + 1), Some(k + 1)),
            })
        } else if n_batches > 1 && self.opts.scheme == Scheme::Newest {
            None
        } else {
            Some((self.final_data.clone(), None))
        }
    }

    /// The batches an iteration fitting `batch` (1-based; `None`: the final
    /// data) uses.
    fn batch_range(&self, batch: Option<usize>) -> Range<usize> {
        let n = self.batches.len();
        match (batch, self.opts.scheme) {
            (Some(b), Scheme::Cumulative) => 0..b,
            (Some(b), Scheme::Newest) => b - 1..b,
            (None, Scheme::Cumulative) => 0..n,
            (None, Scheme::Newest) => n.saturating_sub(1)..n,
        }
    }

    /// The poses the final statistics describe: those of the last step.
    fn fitted_data(&self) -> Cow<'a, [Observation]> {
        joined(self.batches, self.fitted.clone())
    }

    /// One iteration; `Ok(false)` when the iterations are over.
    fn step(&mut self) -> Result<bool, IdentifyError> {
        let Some((data, batch)) = self.next_data() else {
            return Ok(false);
        };
        let (problem, opts) = (self.problem, self.opts);
        let w = robust_weights(&self.current, &self.setup, &data, opts.robust.as_ref());
        let lin = self.linearise(&data, &w);
        if !lin.residuals.iter().all(|v| v.is_finite()) {
            self.termination = Termination::Diverged;
            return Ok(false);
        }
        let sys = self.system(&lin);
        let ident = analyze_with(
            &sys.jacobian,
            &self.sizes,
            opts.rank_tolerance,
            &self.priority(),
            &self.frozen,
        );
        if ident.rank == 0 {
            return Err(IdentifyError::RankZero {
                ids: problem
                    .unknowns
                    .iter()
                    .map(|u| u.id(&problem.start.model))
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        }
        for (j, e) in self.estimated.iter_mut().enumerate() {
            *e = ident.identifiable.contains(&j);
        }
        let ctx = StepContext {
            problem,
            setup: &self.setup,
            sizes: &self.sizes,
            opts,
            weights: &w,
            prior: self.prior.as_ref(),
        };
        let Some(step) = take_step(
            &ctx,
            &self.current,
            &data,
            &ident.identifiable,
            &sys,
            &mut self.lambda,
        ) else {
            self.termination = Termination::Stalled;
            return Ok(false);
        };
        self.fitted = self.batch_range(batch);
        let scaled_norm = step.scaled_norm;
        self.record(&data, batch, step, &w);
        self.k += 1;
        let batches_done = batch.is_none_or(|b| b == self.batches.len());
        if scaled_norm < opts.tolerance && batches_done {
            self.termination = Termination::Converged;
            return Ok(false);
        }
        Ok(true)
    }

    /// The columns the rank analysis pivots first: those estimated last (so
    /// that, of a redundant pair, the one being estimated stays so); under
    /// a prior, the unpenalised ones (frame, markers), so that what the data
    /// cannot tell apart from them is left to the prior rather than freezing
    /// the frame and pushing its offsets into the robot's parameters.
    fn priority(&self) -> Vec<bool> {
        match &self.prior {
            Some(p) => (0..self.estimated.len())
                .map(|j| p.sigma(j).is_none())
                .collect(),
            None => self.estimated.clone(),
        }
    }

    /// The least-squares system of linearisation `lin`: with a prior, its
    /// noise (and empirical scales) first brought to the marginal
    /// likelihood's stationary point on this linearisation, along the
    /// unknowns estimated last (or, at the start, those the data and the
    /// current prior identify).
    fn system(&mut self, lin: &Reduced) -> System {
        let problem = self.problem;
        let Some(w) = self
            .prior
            .as_ref()
            .map(|p| p.deviations(&self.current, &problem.unknowns, &problem.start))
        else {
            return System::new(lin, None);
        };
        let cols = self.columns(lin, &w);
        let Some(prior) = self.prior.as_mut() else {
            return System::new(lin, None);
        };
        let (jacobian, rhs) = (lin.jacobian(), lin.rhs());
        prior.update(&jacobian, &rhs, &w, &cols, &self.sizes, self.equations);
        System::new(lin, Some((prior, w.as_slice())))
    }

    /// The unknowns the fixed points of linearisation `lin` are taken
    /// along: those estimated last or, at the start, those the data and
    /// the current prior (at deviations `w`) identify.
    fn columns(&self, lin: &Reduced, w: &[f64]) -> Vec<usize> {
        if self.estimated.iter().any(|&e| e) {
            return (0..self.estimated.len())
                .filter(|&j| self.estimated[j])
                .collect();
        }
        let sys = System::new(lin, self.prior.as_ref().map(|p| (p, w)));
        analyze_with(
            &sys.jacobian,
            &self.sizes,
            self.opts.rank_tolerance,
            &self.priority(),
            &self.frozen,
        )
        .identifiable
    }

    /// The linearisation of `data` (robust weights `w`) at the current
    /// estimate; for pose data, with the orientation's noise level first
    /// brought to its fixed point on it (and the weighting updated).
    fn linearise(&mut self, data: &[Observation], w: &[f64]) -> Reduced {
        let problem = self.problem;
        self.equations = crate::problem::equations(&problem.setup, data);
        let Some(factor) = self.factor else {
            self.split = None;
            return reduce(&self.current, &self.setup, data, &problem.unknowns, Some(w));
        };
        let split = Split::new(&self.current, &problem.setup, data, &problem.unknowns, w);
        let lin = split.merged(factor);
        if !lin.residuals.iter().all(|v| v.is_finite()) {
            return lin;
        }
        let dev = self.prior.as_ref().map_or_else(Vec::new, |p| {
            p.deviations(&self.current, &problem.unknowns, &problem.start)
        });
        let cols = self.columns(&lin, &dev);
        let prior = self.prior.as_mut().map(|p| (p, dev.as_slice()));
        let factor = split.settle(factor, &cols, &self.sizes, prior);
        self.factor = Some(factor);
        self.setup.noise.orientation_rad = problem.setup.noise.orientation_rad * factor;
        let lin = split.merged(factor);
        self.split = Some(split);
        lin
    }

    /// Takes `step` (made on `data` with robust weights `weights`) and
    /// records its iteration.
    fn record(&mut self, data: &[Observation], batch: Option<usize>, step: Step, weights: &[f64]) {
        self.current = step.estimate;
        let current = &self.current;
        let errors = |obs: &[Observation]| position_errors(&current.model, &current.frames, obs);
        // The step's residuals e = √w·(p_meas − p)/σ give the position
        // errors ‖p_meas − p‖ = σ·‖e‖/√w without another pass of kinematics.
        let d = self.problem.setup.kind.equations();
        let sigma = self.setup.noise.position_m;
        let fitted = match &step.residuals {
            Some(e) if weights.iter().all(|&w| w > 0.0) => {
                let mut out = Vec::with_capacity(e.len() / d);
                let mut row = 0;
                for (o, w) in data.iter().zip(weights) {
                    for _ in &o.readings {
                        out.push(sigma * e.rows(row, 3).norm() / w.sqrt());
                        row += d;
                    }
                }
                out
            }
            _ => errors(data),
        };
        // The data of an iteration is a run of whole batches of the
        // campaign: as long as the campaign, it is the campaign.
        let campaign = if data.len() == self.campaign.len() {
            fitted.clone()
        } else {
            errors(&self.campaign)
        };
        let (step, step_norm, lambda) = (step.step, step.scaled_norm, step.lambda);
        let (rms_m, max_m) = rms_max(&fitted);
        let start = &self.problem.start.frames;
        let unknowns = &self.problem.unknowns;
        self.iterations.push(Iteration {
            batch,
            poses: data.len(),
            step_norm,
            steps: self.ids.iter().cloned().zip(step).collect(),
            estimates: self
                .ids
                .iter()
                .zip(unknowns)
                .map(|(id, &u)| (id.clone(), current.value(u, start)))
                .collect(),
            lambda,
            rms_m,
            max_m,
            reading_errors_m: campaign,
        });
    }

    /// Iterates until converged, stalled, diverged or out of iterations.
    pub(super) fn iterate(&mut self) -> Result<(), IdentifyError> {
        self.termination = Termination::MaxIterations;
        while self.k < self.limit {
            if !self.step()? {
                break;
            }
        }
        if self.opts.scheme == Scheme::Newest && self.batches.len() > 1 {
            self.termination = match self.iterations.last() {
                Some(it) if it.step_norm < self.opts.tolerance => Termination::Converged,
                Some(_) => Termination::MaxIterations,
                None => self.termination,
            };
        }
        Ok(())
    }

    /// The fitted poses' robust weights at the current estimate.
    fn final_weights(&self, data: &[Observation]) -> Vec<f64> {
        robust_weights(&self.current, &self.setup, data, self.opts.robust.as_ref())
    }

    /// The rank analysis at the estimate. Unknowns it finds unidentifiable
    /// after they moved are put back at their start and frozen, and `None`
    /// asks for another round of iterations; otherwise the final analysis
    /// and the linearisation it was made on (the fitted poses at their
    /// final weights).
    pub(super) fn refreeze(&mut self) -> Option<(Identifiability, Reduced)> {
        let problem = self.problem;
        let data = self.fitted_data();
        let weights = self.final_weights(&data);
        let lin = self.linearise(&data, &weights);
        let sys = self.system(&lin);
        let ident = analyze_with(
            &sys.jacobian,
            &self.sizes,
            self.opts.rank_tolerance,
            &self.priority(),
            &self.frozen,
        );
        let start = &problem.start;
        let moved: Vec<usize> = ident
            .unidentified
            .iter()
            .map(|u| u.index)
            .filter(|&j| {
                let u = problem.unknowns[j];
                !self.frozen[j]
                    && self.current.value(u, &start.frames) != start.value(u, &start.frames)
            })
            .collect();
        let n_batches = self.batches.len();
        let can_refine = self.opts.scheme == Scheme::Cumulative || n_batches == 1;
        if moved.is_empty() || !can_refine || self.termination == Termination::Diverged {
            return Some((ident, lin));
        }
        for &j in &moved {
            self.frozen[j] = true;
            self.current.reset(problem.unknowns[j], start);
        }
        self.k = self.k.max(n_batches);
        self.limit = self.k + self.opts.max_iterations;
        None
    }

    /// Statistics at the final estimate: σ̂, standard deviations, covariance,
    /// statuses; unidentifiable unknowns back at their start.
    pub(super) fn finish(
        mut self,
        ident: Identifiability,
        lin: &Reduced,
    ) -> Result<Calibration, IdentifyError> {
        let problem = self.problem;
        let (unknowns, start) = (&problem.unknowns, &problem.start);
        let data = self.fitted_data();
        let weights = self.final_weights(&data);
        let m = self.equations;
        let p = ident.rank;
        let mut residual_dof = m.saturating_sub(p);
        let mut prior_fit = None;
        let (sys, sigma_hat) = match self.prior.as_mut() {
            Some(prior) => {
                let w = prior.deviations(&self.current, unknowns, start);
                let (jacobian, rhs) = (lin.jacobian(), lin.rhs());
                // The noise and scales of the final linearisation, from
                // `refreeze`: those the estimate was made with.
                let cols = &ident.identifiable;
                let (effective_parameters, log_evidence) =
                    prior.evidence(&jacobian, &rhs, &w, cols, &self.sizes, m);
                // In units of the declared noise, as the other candidates'
                // evidence: the orientation residuals were divided by the factor.
                let log_evidence = log_evidence
                    - self
                        .split
                        .as_ref()
                        .zip(self.factor)
                        .map_or(0.0, |(s, f)| s.orientation_equations() as f64 * f.ln());
                prior_fit = Some(PriorFit {
                    empirical: prior.is_empirical(),
                    length_empirical: prior.is_empirical_kind(0),
                    angle_empirical: prior.is_empirical_kind(1),
                    length_m: prior.scale(0),
                    angle_rad: prior.scale(1),
                    effective_parameters,
                    log_evidence,
                });
                // The residual's degrees of freedom are m − γ under a prior.
                residual_dof = (m as f64 - effective_parameters).max(0.0).floor() as usize;
                let sigma_hat = (m as f64 - effective_parameters >= 1.0).then_some(prior.noise);
                (System::new(lin, Some((prior, w.as_slice()))), sigma_hat)
            }
            None => {
                let sigma_hat = (residual_dof > 0).then(|| {
                    (psi_cost(&lin.residuals, &data, &weights, &problem.setup)
                        / residual_dof as f64)
                        .sqrt()
                });
                (System::new(lin, None), sigma_hat)
            }
        };
        let (std, matrix) = covariance(&sys.jacobian, &sys.rhs, &self.sizes, &ident, sigma_hat);
        let noise = self.noise_components(&ident, sigma_hat, residual_dof);
        for u in &ident.unidentified {
            self.current.reset(unknowns[u.index], start);
        }
        let parameters = self.parameter_estimates(&ident, &std);
        if self.opts.select == Select::Strict && !ident.unidentified.is_empty() {
            let details: Vec<String> = parameters
                .iter()
                .filter(|p| p.status == Status::Unidentifiable)
                .map(describe_unidentified)
                .collect();
            return Err(IdentifyError::Unidentifiable {
                details: details.join("; "),
            });
        }
        Ok(Calibration {
            estimate: self.current,
            covariance: matrix.map(|matrix| Covariance {
                unknowns: ident.identifiable.iter().map(|&j| unknowns[j]).collect(),
                matrix,
            }),
            parameters,
            identifiability: ident,
            sigma_hat,
            residual_dof,
            iterations: self.iterations,
            termination: self.termination,
            weights,
            fitted: self.fitted,
            prior: prior_fit,
            noise,
            weighting: self.setup.noise,
        })
    }

    /// Each kind's noise at the final estimate: for one kind, σ̂ itself.
    fn noise_components(
        &self,
        ident: &Identifiability,
        sigma_hat: Option<f64>,
        residual_dof: usize,
    ) -> Vec<NoiseComponent> {
        match (&self.split, self.factor) {
            (Some(split), Some(factor)) => {
                let w = self.prior.as_ref().map(|p| {
                    p.deviations(&self.current, &self.problem.unknowns, &self.problem.start)
                });
                let prior = self.prior.as_ref().zip(w.as_deref());
                split.components(factor, &ident.identifiable, &self.sizes, prior)
            }
            _ => {
                // One scale for every kind: each shares σ̂ and the degrees of freedom.
                let readings: usize = self.fitted_data().iter().map(|o| o.readings.len()).sum();
                let kinds: &[NoiseKind] = match self.setup.kind {
                    MeasurementKind::Position => &[NoiseKind::Position],
                    MeasurementKind::Pose => &[NoiseKind::Position, NoiseKind::Orientation],
                };
                kinds
                    .iter()
                    .map(|&kind| NoiseComponent {
                        kind,
                        equations: 3 * readings,
                        dof: residual_dof as f64,
                        sigma_hat,
                        weight: 1.0,
                    })
                    .collect()
            }
        }
    }

    fn parameter_estimates(
        &self,
        ident: &Identifiability,
        std: &[Option<f64>],
    ) -> Vec<ParameterEstimate> {
        let (unknowns, start) = (&self.problem.unknowns, &self.problem.start);
        let model = &start.model;
        let term = |i: usize, factor: f64| Dependence {
            unknown: unknowns[i],
            id: unknowns[i].id(model),
            factor,
        };
        let mut out: Vec<ParameterEstimate> = unknowns
            .iter()
            .enumerate()
            .map(|(j, &u)| {
                let prior_std = self.prior.as_ref().and_then(|p| p.sigma(j));
                let status = if !ident.identifiable.contains(&j) {
                    Status::Unidentifiable
                } else if std[j]
                    .zip(prior_std)
                    .is_some_and(|(s, t)| s > PRIOR_DOMINATED * t)
                {
                    Status::Prior
                } else if std[j].is_some_and(|s| s > self.opts.weak_ratio * self.sizes[j]) {
                    Status::Weak
                } else {
                    Status::Identifiable
                };
                ParameterEstimate {
                    unknown: u,
                    id: self.ids[j].clone(),
                    unit: u.unit(),
                    nominal: start.value(u, &start.frames),
                    estimate: self.current.value(u, &start.frames),
                    std: std[j],
                    status,
                    absorbs: Vec::new(),
                    trades_with: Vec::new(),
                    no_effect: false,
                    prior_std,
                    prior_mean: prior_std.and(self.prior.as_ref().map(|p| p.mean(j))),
                }
            })
            .collect();
        for dep in &ident.unidentified {
            let j = dep.index;
            out[j].no_effect = dep.no_effect;
            out[j].trades_with = dep.trades_with.iter().map(|&(i, k)| term(i, k)).collect();
            for &(i, k) in &dep.dependence {
                // The shift of estimate i by a deviation of j of expected size.
                let shift = (k * self.sizes[j]).abs();
                let noise = std[i].unwrap_or(0.01 * self.sizes[i] / ABSORBS_SIGMA);
                if shift >= ABSORBS_SIGMA * noise {
                    out[i].absorbs.push(term(j, k));
                    out[i].status = Status::Combined;
                }
            }
        }
        for p in &mut out {
            p.absorbs
                .sort_by(|a, b| b.factor.abs().total_cmp(&a.factor.abs()));
        }
        out
    }
}

/// Standard deviations (m, rad; per unknown, `None` when not estimated)
/// and covariance of the identifiable unknowns (`None` without σ̂), from
/// the R factor of the scaled identifiable Jacobian.
fn covariance(
    jacobian: &DMatrix<f64>,
    residuals: &DVector<f64>,
    sizes: &[f64],
    ident: &Identifiability,
    sigma_hat: Option<f64>,
) -> (Vec<Option<f64>>, Option<DMatrix<f64>>) {
    let p = ident.rank;
    let mut std = vec![None; sizes.len()];
    let Some(sigma) = sigma_hat.filter(|_| p > 0) else {
        return (std, None);
    };
    let scaled = scale_columns(jacobian, sizes);
    let basis = DMatrix::from_fn(scaled.nrows(), p, |i, k| scaled[(i, ident.identifiable[k])]);
    let (_, r) = least_squares(&basis, residuals);
    let diag = inverse_gram_diagonal(&r);
    let cov_scaled = inverse_gram(&r);
    for (k, &j) in ident.identifiable.iter().enumerate() {
        std[j] = Some(sigma * sizes[j] * diag[k].sqrt());
    }
    let matrix = DMatrix::from_fn(p, p, |a, b| {
        let (ja, jb) = (ident.identifiable[a], ident.identifiable[b]);
        sigma * sigma * cov_scaled[(a, b)] * sizes[ja] * sizes[jb]
    });
    (std, Some(matrix))
}
