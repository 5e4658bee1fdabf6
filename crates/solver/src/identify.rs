//! Parameter identification by iterated least squares (paper eqs. 8–10).
//!
//! Each iteration linearises at the current estimate, decides which
//! parameters the data identify there ([`crate::identifiability`]), and
//! solves the scaled least-squares step J_s·y ≈ e by faer's QR, δ = diag(e)·y.
//! Gauss–Newton takes that step when it lowers the cost ‖e‖²; otherwise, and
//! always with `Method::LevenbergMarquardt`, the damped step
//! [J_s; √λ·I]·y ≈ [e; 0] (also by QR) is tried with λ raised tenfold until
//! the cost falls. Converged when the scaled step max_j |δ_j| / e_j is below
//! the tolerance.
//!
//! After the last iteration the rank analysis is repeated at the final
//! estimate, and the standard deviations come from the R factor of the
//! scaled identifiable Jacobian: std_j = σ̂·e_j·‖row_j(R⁻¹)‖ with
//! σ̂² = ‖e‖² / (m − p), which is σ̂·sqrt(diag((JᵀJ)⁻¹)) without forming JᵀJ.
//! σ̂ is dimensionless (residuals are weighted by the instrument σ): ≈ 1 when
//! the instrument is as precise as declared.
//!
//! With a robust loss (Huber or Cauchy) the poses are reweighted before each
//! iteration (iteratively reweighted least squares): u_i, the RMS weighted
//! residual of pose i per coordinate, against the scale c gives Huber
//! w = min(1, c/u_i) or Cauchy w = 1/(1 + (u_i/c)²).
//!
//! A parameter is `weak` when it is identifiable but its standard deviation
//! exceeds `weak_ratio` (default 0.1) times its expected deviation size: the
//! data cannot resolve a deviation of the size it is meant to find to better
//! than 10 %.

use nalgebra::{DMatrix, DVector};
use robocal_model::KinematicModel;

use crate::identifiability::{analyze_with, scale_columns, ExpectedSize, Identifiability};
use crate::linalg::{inverse_gram, inverse_gram_diagonal, least_squares};
use crate::measurement::{position_errors, rms_max, MeasurementSetup, Observation};
use crate::problem::{linearize, residuals, Estimate, Unknown};

/// The step rule.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Gauss–Newton, falling back to Levenberg–Marquardt when a step fails.
    GaussNewton,
    /// Levenberg–Marquardt throughout.
    LevenbergMarquardt,
}

/// What to do with parameters the data cannot identify.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Select {
    /// Estimate the identifiable ones; the others keep their values (warned).
    Auto,
    /// Fail, listing them.
    Strict,
}

/// How measurement batches are used over the iterations.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scheme {
    /// Iteration k fits all batches measured so far (1..k), one step each;
    /// then iterations continue on all poses until converged.
    Cumulative,
    /// Iteration k fits batch k alone, one step each (a reading of the
    /// paper's text); the number of batches caps the iterations.
    Newest,
}

/// A robust loss for iteratively reweighted least squares.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Loss {
    /// w = min(1, c/u).
    Huber,
    /// w = 1 / (1 + (u/c)²).
    Cauchy,
}

/// The scale c of the robust loss.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RobustScale {
    /// c = k × the median pose's RMS residual (adapts to the real noise).
    Median(f64),
    /// c in units of the declared instrument σ.
    Sigma(f64),
}

/// Robust estimation settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Robust {
    /// The loss.
    pub loss: Loss,
    /// Its scale.
    pub scale: RobustScale,
}

/// Solver settings.
#[derive(Clone, Debug, PartialEq)]
pub struct IdentifyOptions {
    /// Step rule.
    pub method: Method,
    /// Most iterations in all.
    pub max_iterations: usize,
    /// Converged when max_j |δ_j| / e_j falls below this.
    pub tolerance: f64,
    /// Relative pivot tolerance of the rank decision.
    pub rank_tolerance: f64,
    /// Expected deviation sizes (scaling and weak rule).
    pub expected: ExpectedSize,
    /// Weak when std > weak_ratio × expected size.
    pub weak_ratio: f64,
    /// Unidentifiable parameters: keep nominal (auto) or fail (strict).
    pub select: Select,
    /// Use of the batches.
    pub scheme: Scheme,
    /// Robust loss, if any.
    pub robust: Option<Robust>,
}

impl Default for IdentifyOptions {
    fn default() -> Self {
        IdentifyOptions {
            method: Method::GaussNewton,
            max_iterations: 50,
            tolerance: 1e-6,
            rank_tolerance: 1e-6,
            expected: ExpectedSize::default(),
            weak_ratio: 0.1,
            select: Select::Auto,
            scheme: Scheme::Cumulative,
            robust: None,
        }
    }
}

/// Why the iterations stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Termination {
    /// The scaled step fell below the tolerance.
    Converged,
    /// The iteration limit was reached first.
    MaxIterations,
    /// No damped step lowered the cost (a local minimum, or a bad model).
    Stalled,
    /// The cost became non-finite.
    Diverged,
}

impl Termination {
    /// `converged`, `max_iterations`, `stalled` or `diverged`.
    pub fn as_str(self) -> &'static str {
        match self {
            Termination::Converged => "converged",
            Termination::MaxIterations => "max_iterations",
            Termination::Stalled => "stalled",
            Termination::Diverged => "diverged",
        }
    }
}

/// Identifiability status of one parameter at the final estimate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// Estimated with a standard deviation small against its expected size.
    Identifiable,
    /// Estimated, but its standard deviation is large against its expected size.
    Weak,
    /// Not identifiable: kept at its nominal value.
    Unidentifiable,
}

impl Status {
    /// `identifiable`, `weak` or `unidentifiable`.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Identifiable => "identifiable",
            Status::Weak => "weak",
            Status::Unidentifiable => "unidentifiable",
        }
    }
}

/// One iteration's record (the data behind the paper's figs. 5–6).
#[derive(Clone, Debug, PartialEq)]
pub struct Iteration {
    /// 1-based batch fitted in this iteration (`None` in the refinement phase).
    pub batch: Option<usize>,
    /// Poses fitted.
    pub poses: usize,
    /// max_j |δ_j| / e_j of the step taken.
    pub step_norm: f64,
    /// The step of every parameter (m or rad; 0 for those not estimated).
    pub step: Vec<f64>,
    /// Parameter values after the step.
    pub estimates: Vec<f64>,
    /// Levenberg–Marquardt damping used, if the step was damped.
    pub lambda: Option<f64>,
    /// RMS position error (m) of the fitted poses after the step.
    pub rms_m: f64,
    /// Largest position error (m) of the fitted poses after the step.
    pub max_m: f64,
    /// Position error (m) of every pose of the campaign after the step.
    pub pose_errors_m: Vec<f64>,
}

/// What to identify: the starting point (nominal model, starting frames),
/// the unknowns, and how measurements are weighted.
#[derive(Clone, Debug)]
pub struct Problem {
    /// Nominal model and starting frames.
    pub start: Estimate,
    /// The unknowns, in report order.
    pub unknowns: Vec<Unknown>,
    /// Measurement kind and noise.
    pub setup: MeasurementSetup,
}

impl Problem {
    /// Expected deviation size of each unknown (m, rad).
    pub fn sizes(&self, expected: &ExpectedSize) -> Vec<f64> {
        self.unknowns.iter().map(|&u| expected.of(u)).collect()
    }
}

/// The result of identification.
#[derive(Clone, Debug)]
pub struct Calibration {
    /// The identified model and frames.
    pub estimate: Estimate,
    /// The unknowns.
    pub params: Vec<Unknown>,
    /// Their starting values (m, rad; rotations relative to the start: 0).
    pub nominal: Vec<f64>,
    /// Their estimates (the start for unidentifiable ones).
    pub estimate_values: Vec<f64>,
    /// Standard deviations (m, rad); `None` when not estimated or m = p.
    pub std: Vec<Option<f64>>,
    /// Status of each parameter.
    pub status: Vec<Status>,
    /// Rank analysis at the final estimate.
    pub identifiability: Identifiability,
    /// Covariance (m², rad², ...) of the identifiable parameters, in the
    /// order of `identifiability.identifiable`.
    pub covariance: DMatrix<f64>,
    /// σ̂: RMS weighted residual, ‖e‖ / sqrt(m − p).
    pub sigma_hat: f64,
    /// Equations minus estimated parameters.
    pub dof: usize,
    /// Iteration history.
    pub iterations: Vec<Iteration>,
    /// Why the iterations stopped.
    pub termination: Termination,
    /// Robust weight of each observation of the final fit (1 without a robust loss).
    pub weights: Vec<f64>,
}

impl Calibration {
    /// The estimates (m, rad), in unknown order.
    pub fn estimate(&self) -> &[f64] {
        &self.estimate_values
    }
}

/// Why identification could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum IdentifyError {
    /// No parameter selected.
    #[error("no parameter to identify")]
    NoParameters,
    /// Fewer equations than parameters.
    #[error("{equations} equations ({poses} poses) for {parameters} parameters: measure at least {needed} poses")]
    TooFewEquations {
        /// Equations available.
        equations: usize,
        /// Poses available.
        poses: usize,
        /// Parameters asked for.
        parameters: usize,
        /// Poses needed.
        needed: usize,
    },
    /// Every pose has the same joint values: the data cannot tell anything apart.
    #[error(
        "all {poses} poses have the same joint values: measure the robot in varied configurations"
    )]
    IdenticalPoses {
        /// Number of poses.
        poses: usize,
    },
    /// The data identify nothing.
    #[error("the data identify none of the parameters (rank 0): {ids}")]
    RankZero {
        /// All parameter ids.
        ids: String,
    },
    /// `select: strict` and some parameters are not identifiable.
    #[error("select: strict, but these parameters are not identifiable from the data: {details}")]
    Unidentifiable {
        /// Each id with what it trades with.
        details: String,
    },
}

/// Describes an unidentifiable parameter: "id (trades with a ×k, b ×k)".
pub fn describe_unidentified(
    model: &KinematicModel,
    params: &[Unknown],
    u: &crate::identifiability::Unidentified,
) -> String {
    let id = params[u.index].id(model);
    if u.no_effect {
        return format!("{id} (no effect on the measurements)");
    }
    if u.trades_with.is_empty() {
        return format!("{id} (dependent on the others)");
    }
    let terms: Vec<String> = u
        .trades_with
        .iter()
        .map(|&(i, k)| format!("{} ×{k:.4}", params[i].id(model)))
        .collect();
    format!("{id} (trades with {})", terms.join(", "))
}

fn cost(e: &DVector<f64>) -> f64 {
    e.norm_squared()
}

struct Step {
    estimate: Estimate,
    step: Vec<f64>,
    scaled_norm: f64,
    lambda: Option<f64>,
}

/// Everything a step needs besides the point and the data.
struct StepContext<'a> {
    problem: &'a Problem,
    sizes: &'a [f64],
    opts: &'a IdentifyOptions,
    weights: &'a [f64],
}

/// One step on `data`: Gauss–Newton, or Levenberg–Marquardt with damping
/// `lambda` (updated). `None` when no trial lowered the cost.
fn take_step(
    ctx: &StepContext<'_>,
    current: &Estimate,
    data: &[Observation],
    ident: &Identifiability,
    jacobian: &DMatrix<f64>,
    e: &DVector<f64>,
    lambda: &mut f64,
) -> Option<Step> {
    let (unknowns, opts) = (&ctx.problem.unknowns, ctx.opts);
    let cols = &ident.identifiable;
    let scaled = scale_columns(jacobian, ctx.sizes);
    let js = DMatrix::from_fn(scaled.nrows(), cols.len(), |i, k| scaled[(i, cols[k])]);
    let to_step = |y: &DVector<f64>| {
        let mut step = vec![0.0; unknowns.len()];
        for (k, &j) in cols.iter().enumerate() {
            step[j] = y[k] * ctx.sizes[j];
        }
        let scaled_norm = y.iter().map(|v| v.abs()).fold(0.0, f64::max);
        (step, scaled_norm)
    };
    let trial_cost = |step: &[f64]| {
        let trial = current.apply(unknowns, step);
        let c = cost(&residuals(
            &trial,
            &ctx.problem.setup,
            data,
            Some(ctx.weights),
        ));
        (trial, c)
    };
    let c0 = cost(e);
    if opts.method == Method::GaussNewton {
        let (y, _) = least_squares(&js, e);
        let (step, scaled_norm) = to_step(&y);
        let (trial, c1) = trial_cost(&step);
        // At the optimum a tiny step may not lower the cost by rounding: accept it.
        if c1.is_finite() && (c1 <= c0 || scaled_norm < opts.tolerance) {
            return Some(Step {
                estimate: trial,
                step,
                scaled_norm,
                lambda: None,
            });
        }
    }
    // Levenberg–Marquardt: augmented least squares, damping raised until the cost falls.
    let p = cols.len();
    let mean_sq = (0..p).map(|k| js.column(k).norm_squared()).sum::<f64>() / p.max(1) as f64;
    if *lambda <= 0.0 {
        *lambda = 1e-3 * mean_sq.max(f64::MIN_POSITIVE);
    }
    for _ in 0..20 {
        let mut aug = DMatrix::zeros(js.nrows() + p, p);
        aug.view_mut((0, 0), (js.nrows(), p)).copy_from(&js);
        for k in 0..p {
            aug[(js.nrows() + k, k)] = lambda.sqrt();
        }
        let mut rhs = DVector::zeros(js.nrows() + p);
        rhs.rows_mut(0, e.len()).copy_from(e);
        let (y, _) = least_squares(&aug, &rhs);
        let (step, scaled_norm) = to_step(&y);
        let (trial, c1) = trial_cost(&step);
        if c1.is_finite() && c1 < c0 {
            let used = *lambda;
            *lambda = (*lambda / 10.0).max(1e-12 * mean_sq);
            return Some(Step {
                estimate: trial,
                step,
                scaled_norm,
                lambda: Some(used),
            });
        }
        if scaled_norm < opts.tolerance {
            // Even the damped step is negligible: nothing left to gain.
            return Some(Step {
                estimate: current.clone(),
                step: vec![0.0; unknowns.len()],
                scaled_norm: 0.0,
                lambda: Some(*lambda),
            });
        }
        *lambda *= 10.0;
    }
    None
}

/// Robust weights of `data` at `estimate` (all 1 without a robust loss).
pub fn robust_weights(
    estimate: &Estimate,
    setup: &MeasurementSetup,
    data: &[Observation],
    robust: Option<&Robust>,
) -> Vec<f64> {
    let Some(robust) = robust else {
        return vec![1.0; data.len()];
    };
    let e = residuals(estimate, setup, data, None);
    let d = setup.kind.equations();
    let mut u = Vec::with_capacity(data.len());
    let mut row = 0;
    for o in data {
        let n = o.readings.len() * d;
        let ss: f64 = e.rows(row, n).norm_squared();
        u.push((ss / n.max(1) as f64).sqrt());
        row += n;
    }
    let c = match robust.scale {
        RobustScale::Sigma(k) => k,
        RobustScale::Median(k) => {
            let mut sorted = u.clone();
            sorted.sort_by(f64::total_cmp);
            k * sorted.get(sorted.len() / 2).copied().unwrap_or(1.0)
        }
    };
    u.iter()
        .map(|&ui| {
            if c <= 0.0 {
                return 1.0;
            }
            match robust.loss {
                Loss::Huber => (c / ui).min(1.0),
                Loss::Cauchy => 1.0 / (1.0 + (ui / c).powi(2)),
            }
        })
        .collect()
}

/// Identifies `problem.unknowns` from measurement `batches`.
pub fn identify(
    problem: &Problem,
    batches: &[Vec<Observation>],
    opts: &IdentifyOptions,
) -> Result<Calibration, IdentifyError> {
    let unknowns = &problem.unknowns;
    let setup = &problem.setup;
    let start = &problem.start;
    if unknowns.is_empty() {
        return Err(IdentifyError::NoParameters);
    }
    let sizes = problem.sizes(&opts.expected);
    let campaign: Vec<Observation> = batches.iter().flatten().cloned().collect();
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
    let final_data: Vec<Observation> = match opts.scheme {
        Scheme::Cumulative => campaign.clone(),
        Scheme::Newest => batches.last().cloned().unwrap_or_default(),
    };
    let (smallest_eq, smallest_poses) = match opts.scheme {
        Scheme::Cumulative => (equations(&final_data), final_data.len()),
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

    let mut current = start.clone();
    let mut iterations = Vec::new();
    let mut lambda = 0.0;
    let mut termination = Termination::MaxIterations;
    let n_batches = batches.len();
    // Unknowns frozen at their start: unidentifiable at an estimate after
    // having moved (a redundant pair whose pivot order flipped).
    let mut frozen = vec![false; unknowns.len()];
    // Unknowns estimated in the previous iteration: pivoted first next time.
    let mut estimated = vec![false; unknowns.len()];
    let mut weights = vec![1.0; final_data.len()];
    let mut k = 0;
    let mut limit = opts.max_iterations;
    let ident = loop {
        while k < limit {
            let (data, batch): (Vec<Observation>, Option<usize>) = if n_batches > 1 && k < n_batches
            {
                match opts.scheme {
                    Scheme::Cumulative => (
                        batches[..=k].iter().flatten().cloned().collect(),
                        Some(k + 1),
                    ),
                    Scheme::Newest => (batches[k].clone(), Some(k + 1)),
                }
            } else if n_batches > 1 && opts.scheme == Scheme::Newest {
                break; // the batches cap the iterations
            } else {
                (final_data.clone(), None)
            };
            let w = robust_weights(&current, setup, &data, opts.robust.as_ref());
            let lin = linearize(&current, setup, &data, unknowns, Some(&w));
            if !lin.residuals.iter().all(|v| v.is_finite()) {
                termination = Termination::Diverged;
                break;
            }
            let ident = analyze_with(
                &lin.jacobian,
                &sizes,
                opts.rank_tolerance,
                &estimated,
                &frozen,
            );
            if ident.rank == 0 {
                return Err(IdentifyError::RankZero {
                    ids: unknowns
                        .iter()
                        .map(|u| u.id(&start.model))
                        .collect::<Vec<_>>()
                        .join(", "),
                });
            }
            for (j, e) in estimated.iter_mut().enumerate() {
                *e = ident.identifiable.contains(&j);
            }
            let ctx = StepContext {
                problem,
                sizes: &sizes,
                opts,
                weights: &w,
            };
            let Some(step) = take_step(
                &ctx,
                &current,
                &data,
                &ident,
                &lin.jacobian,
                &lin.residuals,
                &mut lambda,
            ) else {
                termination = Termination::Stalled;
                break;
            };
            current = step.estimate;
            let fitted = position_errors(&current.model, &current.frames, &data);
            let (rms_m, max_m) = rms_max(&fitted);
            iterations.push(Iteration {
                batch,
                poses: data.len(),
                step_norm: step.scaled_norm,
                step: step.step,
                estimates: unknowns
                    .iter()
                    .map(|&u| current.value(u, &start.frames))
                    .collect(),
                lambda: step.lambda,
                rms_m,
                max_m,
                pose_errors_m: position_errors(&current.model, &current.frames, &campaign),
            });
            k += 1;
            let batches_done = batch.is_none_or(|b| b == n_batches);
            if step.scaled_norm < opts.tolerance && batches_done {
                termination = Termination::Converged;
                break;
            }
        }
        if opts.scheme == Scheme::Newest && n_batches > 1 {
            termination = match iterations.last() {
                Some(it) if it.step_norm < opts.tolerance => Termination::Converged,
                Some(_) => Termination::MaxIterations,
                None => termination,
            };
        }
        // Rank analysis at the estimate.
        weights = robust_weights(&current, setup, &final_data, opts.robust.as_ref());
        let lin = linearize(&current, setup, &final_data, unknowns, Some(&weights));
        let ident = analyze_with(
            &lin.jacobian,
            &sizes,
            opts.rank_tolerance,
            &estimated,
            &frozen,
        );
        let moved: Vec<usize> = ident
            .unidentified
            .iter()
            .map(|u| u.index)
            .filter(|&j| {
                !frozen[j]
                    && current.value(unknowns[j], &start.frames)
                        != start.value(unknowns[j], &start.frames)
            })
            .collect();
        let can_refine = opts.scheme == Scheme::Cumulative || n_batches == 1;
        if moved.is_empty() || !can_refine || termination == Termination::Diverged {
            break ident;
        }
        // Put them back at the start and let the identifiable ones re-converge.
        for &j in &moved {
            frozen[j] = true;
            current.reset(unknowns[j], start);
        }
        k = k.max(n_batches);
        limit = k + opts.max_iterations;
    };
    let lin = linearize(&current, setup, &final_data, unknowns, Some(&weights));
    let m = lin.residuals.len();
    let p = ident.rank;
    let dof = m.saturating_sub(p);
    let sigma_hat = if dof > 0 {
        (cost(&lin.residuals) / dof as f64).sqrt()
    } else {
        f64::NAN
    };
    let scaled = scale_columns(&lin.jacobian, &sizes);
    let basis = DMatrix::from_fn(m, p, |i, k| scaled[(i, ident.identifiable[k])]);
    let mut std = vec![None; unknowns.len()];
    let mut covariance = DMatrix::zeros(p, p);
    if p > 0 && dof > 0 {
        let (_, r) = least_squares(&basis, &lin.residuals);
        let diag = inverse_gram_diagonal(&r);
        let cov_scaled = inverse_gram(&r);
        for (k, &j) in ident.identifiable.iter().enumerate() {
            std[j] = Some(sigma_hat * sizes[j] * diag[k].sqrt());
        }
        covariance = DMatrix::from_fn(p, p, |a, b| {
            let (ja, jb) = (ident.identifiable[a], ident.identifiable[b]);
            sigma_hat * sigma_hat * cov_scaled[(a, b)] * sizes[ja] * sizes[jb]
        });
    }
    let status: Vec<Status> = (0..unknowns.len())
        .map(|j| {
            if !ident.identifiable.contains(&j) {
                Status::Unidentifiable
            } else if std[j].is_some_and(|s| s > opts.weak_ratio * sizes[j]) {
                Status::Weak
            } else {
                Status::Identifiable
            }
        })
        .collect();
    // Unknowns unidentifiable at the end keep their starting values.
    for u in &ident.unidentified {
        current.reset(unknowns[u.index], start);
    }
    if opts.select == Select::Strict && !ident.unidentified.is_empty() {
        let details: Vec<String> = ident
            .unidentified
            .iter()
            .map(|u| describe_unidentified(&start.model, unknowns, u))
            .collect();
        return Err(IdentifyError::Unidentifiable {
            details: details.join("; "),
        });
    }
    Ok(Calibration {
        nominal: unknowns
            .iter()
            .map(|&u| start.value(u, &start.frames))
            .collect(),
        estimate_values: unknowns
            .iter()
            .map(|&u| current.value(u, &start.frames))
            .collect(),
        estimate: current,
        params: unknowns.clone(),
        std,
        status,
        identifiability: ident,
        covariance,
        sigma_hat,
        dof,
        iterations,
        termination,
        weights,
    })
}
