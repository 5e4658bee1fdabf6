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
//! A parameter is `weak` when it is identifiable but its standard deviation
//! exceeds `weak_ratio` (default 0.1) times its expected deviation size: the
//! data cannot resolve a deviation of the size it is meant to find to better
//! than 10 %.

use nalgebra::{DMatrix, DVector};
use robocal_model::{KinematicModel, Param};

use crate::identifiability::{analyze_with, scale_columns, ExpectedSize, Identifiability};
use crate::linalg::{inverse_gram, inverse_gram_diagonal, least_squares};
use crate::measurement::{position_errors, rms_max, MeasurementSetup, Observation};
use crate::problem::{linearize, residuals};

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

/// The result of identification.
#[derive(Clone, Debug)]
pub struct Calibration {
    /// The identified model.
    pub model: KinematicModel,
    /// The parameters asked for.
    pub params: Vec<Param>,
    /// Their nominal values (m, rad).
    pub nominal: Vec<f64>,
    /// Their estimates (nominal for unidentifiable ones).
    pub estimate: Vec<f64>,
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
    params: &[Param],
    u: &crate::identifiability::Unidentified,
) -> String {
    let id = model.param_id(params[u.index]);
    if u.no_effect {
        return format!("{id} (no effect on the measurements)");
    }
    if u.trades_with.is_empty() {
        return format!("{id} (dependent on the others)");
    }
    let terms: Vec<String> = u
        .trades_with
        .iter()
        .map(|&(i, k)| format!("{} ×{k:.4}", model.param_id(params[i])))
        .collect();
    format!("{id} (trades with {})", terms.join(", "))
}

fn cost(e: &DVector<f64>) -> f64 {
    e.norm_squared()
}

fn apply(model: &KinematicModel, params: &[Param], step: &[f64]) -> KinematicModel {
    let mut m = model.clone();
    for (&p, &d) in params.iter().zip(step) {
        if d != 0.0 {
            m.set(p, model.get(p) + d);
        }
    }
    m
}

struct Step {
    model: KinematicModel,
    step: Vec<f64>,
    scaled_norm: f64,
    lambda: Option<f64>,
}

/// One step on `data`: Gauss–Newton, or Levenberg–Marquardt with damping
/// `lambda` (updated). `None` when no trial lowered the cost.
#[allow(clippy::too_many_arguments)]
fn take_step(
    model: &KinematicModel,
    setup: &MeasurementSetup,
    data: &[Observation],
    params: &[Param],
    ident: &Identifiability,
    jacobian: &DMatrix<f64>,
    e: &DVector<f64>,
    opts: &IdentifyOptions,
    lambda: &mut f64,
) -> Option<Step> {
    let cols = &ident.identifiable;
    let scaled = scale_columns(jacobian, params, &opts.expected);
    let js = DMatrix::from_fn(scaled.nrows(), cols.len(), |i, k| scaled[(i, cols[k])]);
    let to_step = |y: &DVector<f64>| {
        let mut step = vec![0.0; params.len()];
        for (k, &j) in cols.iter().enumerate() {
            step[j] = y[k] * opts.expected.of(params[j]);
        }
        let scaled_norm = y.iter().map(|v| v.abs()).fold(0.0, f64::max);
        (step, scaled_norm)
    };
    let c0 = cost(e);
    if opts.method == Method::GaussNewton {
        let (y, _) = least_squares(&js, e);
        let (step, scaled_norm) = to_step(&y);
        let trial = apply(model, params, &step);
        let c1 = cost(&residuals(&trial, setup, data));
        // At the optimum a tiny step may not lower the cost by rounding: accept it.
        if c1.is_finite() && (c1 <= c0 || scaled_norm < opts.tolerance) {
            return Some(Step {
                model: trial,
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
        let trial = apply(model, params, &step);
        let c1 = cost(&residuals(&trial, setup, data));
        if c1.is_finite() && c1 < c0 {
            let used = *lambda;
            *lambda = (*lambda / 10.0).max(1e-12 * mean_sq);
            return Some(Step {
                model: trial,
                step,
                scaled_norm,
                lambda: Some(used),
            });
        }
        if scaled_norm < opts.tolerance {
            // Even the damped step is negligible: nothing left to gain.
            return Some(Step {
                model: model.clone(),
                step: vec![0.0; params.len()],
                scaled_norm: 0.0,
                lambda: Some(*lambda),
            });
        }
        *lambda *= 10.0;
    }
    None
}

/// Identifies `params` of `nominal` from measurement `batches`.
///
/// `campaign` lists every pose whose error the history should track (for
/// the paper's figures: all measured poses); pass the concatenated batches.
pub fn identify(
    nominal: &KinematicModel,
    params: &[Param],
    setup: &MeasurementSetup,
    batches: &[Vec<Observation>],
    opts: &IdentifyOptions,
) -> Result<Calibration, IdentifyError> {
    if params.is_empty() {
        return Err(IdentifyError::NoParameters);
    }
    let campaign: Vec<Observation> = batches.iter().flatten().cloned().collect();
    let per_pose = setup.kind.equations();
    let final_data: Vec<Observation> = match opts.scheme {
        Scheme::Cumulative => campaign.clone(),
        Scheme::Newest => batches.last().cloned().unwrap_or_default(),
    };
    let smallest = match opts.scheme {
        Scheme::Cumulative => final_data.len(),
        Scheme::Newest => batches.iter().map(Vec::len).min().unwrap_or(0),
    };
    if smallest * per_pose < params.len() {
        return Err(IdentifyError::TooFewEquations {
            equations: smallest * per_pose,
            poses: smallest,
            parameters: params.len(),
            needed: params.len().div_ceil(per_pose),
        });
    }

    let mut model = nominal.clone();
    let mut iterations = Vec::new();
    let mut lambda = 0.0;
    let mut termination = Termination::MaxIterations;
    let n_batches = batches.len();
    // Parameters frozen at nominal: unidentifiable at an estimate after
    // having moved (a redundant pair whose pivot order flipped).
    let mut frozen = vec![false; params.len()];
    // Parameters estimated in the previous iteration: pivoted first next time.
    let mut estimated = vec![false; params.len()];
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
            let lin = linearize(&model, setup, &data, params);
            if !lin.residuals.iter().all(|v| v.is_finite()) {
                termination = Termination::Diverged;
                break;
            }
            let ident = analyze_with(
                &lin.jacobian,
                params,
                &opts.expected,
                opts.rank_tolerance,
                &estimated,
                &frozen,
            );
            for (j, e) in estimated.iter_mut().enumerate() {
                *e = ident.identifiable.contains(&j);
            }
            if ident.rank == 0 {
                return Err(IdentifyError::RankZero {
                    ids: params
                        .iter()
                        .map(|&p| nominal.param_id(p))
                        .collect::<Vec<_>>()
                        .join(", "),
                });
            }
            let Some(step) = take_step(
                &model,
                setup,
                &data,
                params,
                &ident,
                &lin.jacobian,
                &lin.residuals,
                opts,
                &mut lambda,
            ) else {
                termination = Termination::Stalled;
                break;
            };
            model = step.model;
            let fitted = position_errors(&model, setup, &data);
            let (rms_m, max_m) = rms_max(&fitted);
            iterations.push(Iteration {
                batch,
                poses: data.len(),
                step_norm: step.scaled_norm,
                step: step.step,
                estimates: params.iter().map(|&p| model.get(p)).collect(),
                lambda: step.lambda,
                rms_m,
                max_m,
                pose_errors_m: position_errors(&model, setup, &campaign),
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
        // Rank analysis at the estimate, over all parameters.
        let lin = linearize(&model, setup, &final_data, params);
        let ident = analyze_with(
            &lin.jacobian,
            params,
            &opts.expected,
            opts.rank_tolerance,
            &estimated,
            &frozen,
        );
        let moved: Vec<usize> = ident
            .unidentified
            .iter()
            .map(|u| u.index)
            .filter(|&j| !frozen[j] && model.get(params[j]) != nominal.get(params[j]))
            .collect();
        let can_refine = opts.scheme == Scheme::Cumulative || n_batches == 1;
        if moved.is_empty() || !can_refine || termination == Termination::Diverged {
            break ident;
        }
        // Reset them to nominal and let the identifiable ones re-converge.
        for &j in &moved {
            frozen[j] = true;
            model.set(params[j], nominal.get(params[j]));
        }
        k = k.max(n_batches);
        limit = k + opts.max_iterations;
    };
    let lin = linearize(&model, setup, &final_data, params);
    let m = lin.residuals.len();
    let p = ident.rank;
    let dof = m.saturating_sub(p);
    let sigma_hat = if dof > 0 {
        (cost(&lin.residuals) / dof as f64).sqrt()
    } else {
        f64::NAN
    };
    let scaled = scale_columns(&lin.jacobian, params, &opts.expected);
    let basis = DMatrix::from_fn(m, p, |i, k| scaled[(i, ident.identifiable[k])]);
    let mut std = vec![None; params.len()];
    let mut covariance = DMatrix::zeros(p, p);
    if p > 0 && dof > 0 {
        let (_, r) = least_squares(&basis, &lin.residuals);
        let diag = inverse_gram_diagonal(&r);
        let cov_scaled = inverse_gram(&r);
        for (k, &j) in ident.identifiable.iter().enumerate() {
            std[j] = Some(sigma_hat * opts.expected.of(params[j]) * diag[k].sqrt());
        }
        covariance = DMatrix::from_fn(p, p, |a, b| {
            let (ja, jb) = (ident.identifiable[a], ident.identifiable[b]);
            sigma_hat
                * sigma_hat
                * cov_scaled[(a, b)]
                * opts.expected.of(params[ja])
                * opts.expected.of(params[jb])
        });
    }
    let status: Vec<Status> = (0..params.len())
        .map(|j| {
            if !ident.identifiable.contains(&j) {
                Status::Unidentifiable
            } else if std[j].is_some_and(|s| s > opts.weak_ratio * opts.expected.of(params[j])) {
                Status::Weak
            } else {
                Status::Identifiable
            }
        })
        .collect();
    // Parameters unidentifiable at the end keep their nominal values.
    for u in &ident.unidentified {
        let p = params[u.index];
        model.set(p, nominal.get(p));
    }
    if opts.select == Select::Strict && !ident.unidentified.is_empty() {
        let details: Vec<String> = ident
            .unidentified
            .iter()
            .map(|u| describe_unidentified(nominal, params, u))
            .collect();
        return Err(IdentifyError::Unidentifiable {
            details: details.join("; "),
        });
    }
    Ok(Calibration {
        nominal: params.iter().map(|&p| nominal.get(p)).collect(),
        estimate: params.iter().map(|&p| model.get(p)).collect(),
        model,
        params: params.to_vec(),
        std,
        status,
        identifiability: ident,
        covariance,
        sigma_hat,
        dof,
        iterations,
        termination,
    })
}
