//! Parameter identification by iterated least squares (paper eqs. 8–10).
//!
//! Each iteration linearises at the current estimate, decides which
//! parameters the data identify there ([`crate::identifiability`]), and
//! solves the scaled least-squares step J_s·y ≈ e by faer's QR, δ = diag(e)·y.
//! With a prior ([`crate::prior`]) one prior row per penalised parameter is
//! stacked under J and e, for the rank analysis, the step and the
//! covariance alike (the analysis is then of the data and the prior
//! together), the cost adds Σ(s·(θ_j − μ_j)/τ_j)², σ̂ is the noise scale s
//! estimated with the prior's scales, with m − γ residual degrees of
//! freedom (γ the effective number of parameters), and the covariance is
//! the posterior's.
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
//!
//! A parameter is `combined` when it is estimated but its estimate also
//! carries what unidentifiable parameters, kept at their start, would have
//! contributed: with J_j ≈ Σ k_ij·J_i for an unidentifiable j, a true
//! deviation δ_j shows up as k_ij·δ_j in the estimate of i. The estimate is
//! then right for the group, not for the parameter itself. i is combined
//! when some j of expected size e_j would shift it by at least
//! [`ABSORBS_SIGMA`] of its standard deviation: |k_ij|·e_j ≥ 0.5·σ_i
//! (the smaller shifts are within the estimate's own noise). The status
//! `combined` wins over `weak`.
//!
//! The solve is a small state machine (a private `Solver`): `step` takes one
//! iteration, `refreeze` repeats the rank analysis at the estimate and
//! freezes parameters that turned out unidentifiable after having moved (a
//! redundant pair whose pivot order flipped), and `finish` computes the
//! statistics.

use std::borrow::Cow;
use std::ops::Range;

use nalgebra::{DMatrix, DVector};

use crate::identifiability::ExpectedSize;
use crate::identifiability::{analyze_with, scale_columns, Identifiability};
use crate::linalg::{inverse_gram, inverse_gram_diagonal, least_squares};
use crate::measurement::{position_errors, rms_max, MeasurementSetup, Observation};
use crate::prior::{Active, Prior, PriorFit};
use crate::problem::{reduce, residuals, Estimate, Problem, Reduced, Unknown};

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
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Scheme {
    /// Iteration k fits all batches measured so far (1..k), one step each;
    /// then iterations continue on all poses until converged.
    Cumulative,
    /// Iteration k fits batch k alone, one step each (a reading of the
    /// paper's text); the number of batches caps the iterations.
    Newest,
}

impl Scheme {
    /// `cumulative` or `newest`, as configurations write it.
    pub fn as_str(self) -> &'static str {
        match self {
            Scheme::Cumulative => "cumulative",
            Scheme::Newest => "newest",
        }
    }
}

/// A robust loss for iteratively reweighted least squares.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Loss {
    /// w = min(1, c/u).
    Huber,
    /// w = 1 / (1 + (u/c)²).
    Cauchy,
}

impl Loss {
    /// `huber` or `cauchy`, as configurations write it.
    pub fn as_str(self) -> &'static str {
        match self {
            Loss::Huber => "huber",
            Loss::Cauchy => "cauchy",
        }
    }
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
    /// A prior on the model's parameters (MAP identification), if any.
    pub prior: Option<Prior>,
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
            prior: None,
        }
    }
}

/// Why the iterations stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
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
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Estimated with a standard deviation small against its expected size;
    /// the estimate stands for the parameter itself.
    Identifiable,
    /// Estimated, but its standard deviation is large against its expected size.
    Weak,
    /// Estimated, but the estimate also carries unidentifiable parameters
    /// kept at their start ([`ParameterEstimate::absorbs`]): right for the
    /// group, not for the parameter alone.
    Combined,
    /// Estimated under a prior, but the data added little: the posterior
    /// σ is above [`PRIOR_DOMINATED`] × the prior σ.
    Prior,
    /// Not identifiable: kept at its start value.
    Unidentifiable,
}

impl Status {
    /// `identifiable`, `weak`, `combined`, `prior` or `unidentifiable`.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Identifiable => "identifiable",
            Status::Weak => "weak",
            Status::Combined => "combined",
            Status::Prior => "prior",
            Status::Unidentifiable => "unidentifiable",
        }
    }

    /// Whether the parameter was estimated (not kept at its start).
    pub fn is_estimated(self) -> bool {
        self != Status::Unidentifiable
    }
}

/// A shift of `combined` estimate i per unit of an unidentifiable j: below
/// this fraction of σ_i, for a deviation of j of its expected size, the
/// shift is lost in the estimate's own noise and i stays identifiable.
pub const ABSORBS_SIGMA: f64 = 0.5;

/// A parameter under a prior whose posterior σ exceeds this fraction of its
/// prior σ has the status `prior`: the data narrowed it by less than 10 %.
pub const PRIOR_DOMINATED: f64 = 0.9;

/// One iteration's record (the data behind the paper's figs. 5–6).
#[derive(Clone, Debug, PartialEq)]
pub struct Iteration {
    /// 1-based batch fitted in this iteration (`None` in the refinement phase).
    pub batch: Option<usize>,
    /// Poses fitted.
    pub poses: usize,
    /// max_j |δ_j| / e_j of the step taken.
    pub step_norm: f64,
    /// The step of every parameter (m or rad; 0 for those not estimated),
    /// in the order of [`Calibration::parameters`].
    pub step: Vec<f64>,
    /// Parameter values after the step, in the same order.
    pub estimates: Vec<f64>,
    /// Levenberg–Marquardt damping used, if the step was damped.
    pub lambda: Option<f64>,
    /// RMS position error (m) of the fitted poses after the step.
    pub rms_m: f64,
    /// Largest position error (m) of the fitted poses after the step.
    pub max_m: f64,
    /// Position error (m) of every marker reading of the campaign after the
    /// step, pose by pose (one a pose with one marker).
    pub reading_errors_m: Vec<f64>,
}

/// One term of a linear dependence between parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Dependence {
    /// The other parameter.
    pub unknown: Unknown,
    /// Its stable id.
    pub id: String,
    /// k in J_j ≈ Σ k·J_i (units of i per unit of j).
    pub factor: f64,
}

/// Everything identification found about one parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct ParameterEstimate {
    /// The unknown.
    pub unknown: Unknown,
    /// Its stable id (`joint_2.theta`, `frame.rx`, `marker1.x`).
    pub id: String,
    /// Start value (m, rad; rotations of frames and markers relative to the start: 0).
    pub nominal: f64,
    /// Estimate (the start value when unidentifiable).
    pub estimate: f64,
    /// Standard deviation (m, rad); `None` when not estimated or m = p.
    pub std: Option<f64>,
    /// Identifiability status.
    pub status: Status,
    /// For a `combined` parameter: the unidentifiable ones whose effect its
    /// estimate carries, estimate_i ≈ truth_i + Σ factor·(truth_j − start_j).
    pub absorbs: Vec<Dependence>,
    /// For an unidentifiable parameter: the estimated ones it trades with
    /// (largest first, at most six).
    pub trades_with: Vec<Dependence>,
    /// An unidentifiable parameter with no effect at all on the measurements.
    pub no_effect: bool,
    /// Its prior σ (m, rad) under a prior; `None` without one (frames, markers).
    pub prior_std: Option<f64>,
    /// Its prior mean (m, rad) under a prior.
    pub prior_mean: Option<f64>,
}

impl ParameterEstimate {
    /// Whether the unknown is an angle (rad) rather than a length (m).
    pub fn is_angle(&self) -> bool {
        self.unknown.is_angle()
    }
}

/// The covariance of the estimated parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Covariance {
    /// The estimated unknowns, in matrix order (the order of
    /// [`Calibration::parameters`], unidentifiable ones left out).
    pub unknowns: Vec<Unknown>,
    /// The matrix (m², m·rad, rad²), σ̂² (JᵀJ)⁻¹ in physical units (the
    /// posterior covariance σ̂²(JᵀJ + σ̂²P⁻¹)⁻¹ under a prior).
    pub matrix: DMatrix<f64>,
}

/// The result of identification.
#[derive(Clone, Debug)]
pub struct Calibration {
    /// The identified model and frames.
    pub estimate: Estimate,
    /// One entry per unknown, in the problem's order.
    pub parameters: Vec<ParameterEstimate>,
    /// Rank analysis at the final estimate (indices into `parameters`).
    pub identifiability: Identifiability,
    /// Covariance of the estimated parameters; `None` without redundancy
    /// (m = p), where the data say nothing of the noise.
    pub covariance: Option<Covariance>,
    /// σ̂: RMS weighted residual, ‖e‖ / sqrt(m − p) (m − γ, the effective
    /// number of parameters, under a prior); `None` when m = p.
    pub sigma_hat: Option<f64>,
    /// The residual's degrees of freedom m − p: equations minus estimated parameters.
    pub residual_dof: usize,
    /// Iteration history.
    pub iterations: Vec<Iteration>,
    /// Why the iterations stopped.
    pub termination: Termination,
    /// Robust weight of each observation of the final fit (1 without a robust loss).
    pub weights: Vec<f64>,
    /// The batches (indices into the batches given) of the final fit: the
    /// poses `weights`, σ̂ and the covariance describe. All batches, or the
    /// newest with `Scheme::Newest`, unless the iterations stopped early.
    pub fitted: Range<usize>,
    /// What the prior did (MAP identification), if there was one.
    pub prior: Option<PriorFit>,
}

impl Calibration {
    /// The poses of the final fit, out of the `batches` it was identified
    /// from (borrowed when they are one batch).
    pub fn fitted_poses<'b>(&self, batches: &'b [Vec<Observation>]) -> Cow<'b, [Observation]> {
        match batches.get(self.fitted.clone()) {
            Some(range) => joined(range, 0..range.len()),
            None => Cow::Owned(Vec::new()),
        }
    }
}

impl Calibration {
    /// The parameter with id `id`.
    pub fn parameter(&self, id: &str) -> Option<&ParameterEstimate> {
        self.parameters.iter().find(|p| p.id == id)
    }

    /// The unknowns, in order.
    pub fn unknowns(&self) -> Vec<Unknown> {
        self.parameters.iter().map(|p| p.unknown).collect()
    }

    /// The estimates (m, rad), in order.
    pub fn values(&self) -> Vec<f64> {
        self.parameters.iter().map(|p| p.estimate).collect()
    }

    /// Ids of the parameters with `status`.
    pub fn ids_with(&self, status: Status) -> Vec<&str> {
        self.parameters
            .iter()
            .filter(|p| p.status == status)
            .map(|p| p.id.as_str())
            .collect()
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
    /// Model selection kept no parameter at all (known frames): the nominal
    /// model explains the data best.
    #[error("model selection kept none of the parameters: with the frames known, the nominal model explains the data best; identify the parameters without select_model to see what the data say of them")]
    NothingSelected,
    /// `select: strict` and some parameters are not identifiable.
    #[error("select: strict, but these parameters are not identifiable from the data: {details}")]
    Unidentifiable {
        /// Each id with what it trades with.
        details: String,
    },
}

impl IdentifyError {
    /// Whether the error lies in what was asked (too few poses for the
    /// parameters, none selected) rather than in what the data show.
    pub fn is_bad_request(&self) -> bool {
        matches!(
            self,
            IdentifyError::NoParameters | IdentifyError::TooFewEquations { .. }
        )
    }
}

/// Describes an unidentifiable parameter: "id (trades with a ×k, b ×k)".
pub fn describe_unidentified(p: &ParameterEstimate) -> String {
    if p.no_effect {
        return format!("{} (no effect on the measurements)", p.id);
    }
    if p.trades_with.is_empty() {
        return format!("{} (dependent on the others)", p.id);
    }
    format!("{} (trades with {})", p.id, describe_terms(&p.trades_with))
}

/// "a ×k, b ×k" for a list of dependence terms.
pub fn describe_terms(terms: &[Dependence]) -> String {
    let terms: Vec<String> = terms
        .iter()
        .map(|d| format!("{} ×{:.4}", d.id, d.factor))
        .collect();
    terms.join(", ")
}

fn cost(e: &DVector<f64>) -> f64 {
    e.norm_squared()
}

/// Σ ψ(u)² of the robust loss: with the residuals r = √w·e weighted by each
/// pose's robust weight w, ψ = w·e = √w·r. Plain least squares (w = 1) gives
/// ‖r‖². A gross outlier then counts with its bounded influence, not with
/// its full size, in σ̂: the noise it reports is that of the poses the fit
/// believes (Huber's M-estimate of scale, up to its consistency factor).
fn psi_cost(r: &DVector<f64>, data: &[Observation], w: &[f64], setup: &MeasurementSetup) -> f64 {
    let d = setup.kind.equations();
    let mut row = 0;
    let mut sum = 0.0;
    for (o, &wi) in data.iter().zip(w) {
        let n = o.readings.len() * d;
        sum += wi * r.rows(row, n).norm_squared();
        row += n;
    }
    sum
}

struct Step {
    estimate: Estimate,
    step: Vec<f64>,
    scaled_norm: f64,
    lambda: Option<f64>,
    /// The weighted residuals at `estimate`, when the step computed them.
    residuals: Option<DVector<f64>>,
}

/// Everything a step needs besides the point and the data.
struct StepContext<'a> {
    problem: &'a Problem,
    sizes: &'a [f64],
    opts: &'a IdentifyOptions,
    weights: &'a [f64],
    /// The prior's rows and cost, if any.
    prior: Option<&'a Active>,
}

/// The linearisation as least squares: J and e (reduced), with the prior's
/// rows stacked under them, and the cost ‖e‖² (+ the prior's) at the point.
struct System {
    jacobian: DMatrix<f64>,
    rhs: DVector<f64>,
    cost: f64,
}

impl System {
    fn new(lin: &Reduced, prior: Option<(&Active, &[f64])>) -> System {
        let (jacobian, rhs) = (lin.jacobian(), lin.rhs());
        let data = cost(&lin.residuals);
        match prior {
            Some((p, w)) => {
                let (jacobian, rhs) = p.stack(&jacobian, &rhs, w);
                System {
                    jacobian,
                    rhs,
                    cost: data + p.cost(w),
                }
            }
            None => System {
                jacobian,
                rhs,
                cost: data,
            },
        }
    }
}

/// One step on `data` along the columns `cols`: Gauss–Newton, or
/// Levenberg–Marquardt with damping `lambda` (updated). `None` when no
/// trial lowered the cost.
fn take_step(
    ctx: &StepContext<'_>,
    current: &Estimate,
    data: &[Observation],
    cols: &[usize],
    sys: &System,
    lambda: &mut f64,
) -> Option<Step> {
    let (unknowns, opts) = (&ctx.problem.unknowns, ctx.opts);
    let e = &sys.rhs;
    let scaled = scale_columns(&sys.jacobian, ctx.sizes);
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
        let e = residuals(&trial, &ctx.problem.setup, data, Some(ctx.weights));
        let prior = ctx.prior.map_or(0.0, |p| {
            p.cost(&p.deviations(&trial, unknowns, &ctx.problem.start))
        });
        (trial, cost(&e) + prior, e)
    };
    let c0 = sys.cost;
    if opts.method == Method::GaussNewton {
        let (y, _) = least_squares(&js, e);
        let (step, scaled_norm) = to_step(&y);
        let (trial, c1, e1) = trial_cost(&step);
        // At the optimum a tiny step may not lower the cost by rounding: accept it.
        if c1.is_finite() && (c1 <= c0 || scaled_norm < opts.tolerance) {
            return Some(Step {
                estimate: trial,
                step,
                scaled_norm,
                lambda: None,
                residuals: Some(e1),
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
        let (trial, c1, e1) = trial_cost(&step);
        if c1.is_finite() && c1 < c0 {
            let used = *lambda;
            *lambda = (*lambda / 10.0).max(1e-12 * mean_sq);
            return Some(Step {
                estimate: trial,
                step,
                scaled_norm,
                lambda: Some(used),
                residuals: Some(e1),
            });
        }
        if scaled_norm < opts.tolerance {
            // Even the damped step is negligible: nothing left to gain.
            return Some(Step {
                estimate: current.clone(),
                step: vec![0.0; unknowns.len()],
                scaled_norm: 0.0,
                lambda: Some(*lambda),
                residuals: None,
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
fn joined(batches: &[Vec<Observation>], range: Range<usize>) -> Cow<'_, [Observation]> {
    match &batches[range] {
        [one] => Cow::Borrowed(one.as_slice()),
        many => Cow::Owned(many.iter().flatten().cloned().collect()),
    }
}

/// The iterated least squares of [`identify`], as a state machine.
struct Solver<'a> {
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
}

impl<'a> Solver<'a> {
    fn new(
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
        let w = robust_weights(&self.current, &problem.setup, &data, opts.robust.as_ref());
        let lin = reduce(
            &self.current,
            &problem.setup,
            &data,
            &problem.unknowns,
            Some(&w),
        );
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
        let priority = self.priority();
        let Some(prior) = self.prior.as_mut() else {
            return System::new(lin, None);
        };
        let w = prior.deviations(&self.current, &problem.unknowns, &problem.start);
        let cols: Vec<usize> = if self.estimated.iter().any(|&e| e) {
            (0..w.len()).filter(|&j| self.estimated[j]).collect()
        } else {
            let sys = System::new(lin, Some((prior, w.as_slice())));
            analyze_with(
                &sys.jacobian,
                &self.sizes,
                self.opts.rank_tolerance,
                &priority,
                &self.frozen,
            )
            .identifiable
        };
        let (jacobian, rhs) = (lin.jacobian(), lin.rhs());
        let m = lin.residuals.len();
        prior.update(&jacobian, &rhs, &w, &cols, &self.sizes, m);
        System::new(lin, Some((prior, w.as_slice())))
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
        let sigma = self.problem.setup.noise.position_m;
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
        self.iterations.push(Iteration {
            batch,
            poses: data.len(),
            step_norm,
            step,
            estimates: self
                .problem
                .unknowns
                .iter()
                .map(|&u| current.value(u, start))
                .collect(),
            lambda,
            rms_m,
            max_m,
            reading_errors_m: campaign,
        });
    }

    /// Iterates until converged, stalled, diverged or out of iterations.
    fn iterate(&mut self) -> Result<(), IdentifyError> {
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
        robust_weights(
            &self.current,
            &self.problem.setup,
            data,
            self.opts.robust.as_ref(),
        )
    }

    /// The rank analysis at the estimate. Unknowns it finds unidentifiable
    /// after they moved are put back at their start and frozen, and `None`
    /// asks for another round of iterations; otherwise the final analysis
    /// and the linearisation it was made on (the fitted poses at their
    /// final weights).
    fn refreeze(&mut self) -> Option<(Identifiability, Reduced)> {
        let problem = self.problem;
        let data = self.fitted_data();
        let lin = reduce(
            &self.current,
            &problem.setup,
            &data,
            &problem.unknowns,
            Some(&self.final_weights(&data)),
        );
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
    fn finish(
        mut self,
        ident: Identifiability,
        lin: &Reduced,
    ) -> Result<Calibration, IdentifyError> {
        let problem = self.problem;
        let (unknowns, start) = (&problem.unknowns, &problem.start);
        let data = self.fitted_data();
        let weights = self.final_weights(&data);
        let m = lin.residuals.len();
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
        })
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
                    id: u.id(model),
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

/// Identifies `problem.unknowns` from measurement `batches`.
pub fn identify(
    problem: &Problem,
    batches: &[Vec<Observation>],
    opts: &IdentifyOptions,
) -> Result<Calibration, IdentifyError> {
    let mut solver = Solver::new(problem, batches, opts)?;
    loop {
        solver.iterate()?;
        if let Some((ident, lin)) = solver.refreeze() {
            return solver.finish(ident, &lin);
        }
    }
}

/// Least squares of `data` along the unknowns `columns` only (indices into
/// `problem.unknowns`), iterated from `from`, the other unknowns kept at
/// their values there; no rank decision. Returns the values of every
/// unknown at the optimum (relative to the start frames, as
/// [`ParameterEstimate::estimate`]). Used to fit a fixed parameter set to
/// noise-free readings: the "equivalent truth" of a simulation, from the
/// calibration's estimate (whose unidentified unknowns are at their start).
pub fn refit(
    problem: &Problem,
    from: &Estimate,
    data: &[Observation],
    columns: &[usize],
    opts: &IdentifyOptions,
) -> Vec<f64> {
    // Only the columns fitted: the steps on them are the same as on all
    // the columns restricted to them, and the rows cost less to reduce.
    let sub = Problem {
        start: problem.start.clone(),
        unknowns: columns.iter().map(|&j| problem.unknowns[j]).collect(),
        setup: problem.setup.clone(),
    };
    let every: Vec<usize> = (0..columns.len()).collect();
    let sizes = opts.expected.sizes(&sub.unknowns);
    let weights = vec![1.0; data.len()];
    let ctx = StepContext {
        problem: &sub,
        sizes: &sizes,
        opts,
        weights: &weights,
        prior: None,
    };
    let mut current = from.clone();
    let mut lambda = 0.0;
    for _ in 0..opts.max_iterations {
        let lin = reduce(&current, &sub.setup, data, &sub.unknowns, Some(&weights));
        let sys = System::new(&lin, None);
        let Some(step) = take_step(&ctx, &current, data, &every, &sys, &mut lambda) else {
            break;
        };
        current = step.estimate;
        if step.scaled_norm < opts.tolerance {
            break;
        }
    }
    let start = &problem.start.frames;
    problem
        .unknowns
        .iter()
        .map(|&u| current.value(u, start))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measurement::{Frames, MeasurementKind, Noise};
    use crate::simulate::{simulate, SimulationSpec};
    use nalgebra::Vector3;
    use robocal_model::{reference, Param, RowParam};

    /// θ1 and the base yaw rotate the PUMA alike: with both asked for, one is
    /// kept at its start and the other estimate carries both (`combined`),
    /// absorbing it by the factor ±1; the theta of joint 2 stays identifiable.
    #[test]
    fn a_redundant_pair_is_combined_not_identifiable() {
        let nominal = reference::puma560();
        let setup = MeasurementSetup {
            kind: MeasurementKind::Position,
            noise: Noise {
                position_m: 1e-5,
                orientation_rad: 1.0,
            },
        };
        let spec = SimulationSpec {
            deviations: vec![
                (Param::Row(0, RowParam::Theta), 1e-3),
                (Param::Row(1, RowParam::Theta), -2e-3),
            ],
            random: None,
            seed: 3,
            noise_seed: None,
            batches: 1,
            poses_per_batch: 30,
            validation_poses: 0,
            outliers: None,
            configurations: Vec::new(),
        };
        let frames = Frames::single_point(Vector3::new(0.05, 0.0, 0.1));
        let sim = simulate(&nominal, &frames, &setup, &spec);
        let problem = Problem {
            start: Estimate {
                model: nominal.clone(),
                frames,
            },
            unknowns: vec![
                Unknown::Model(Param::Base(robocal_model::FrameCoord::Rz)),
                Unknown::Model(Param::Row(0, RowParam::Theta)),
                Unknown::Model(Param::Row(1, RowParam::Theta)),
            ],
            setup,
        };
        let cal = identify(&problem, &sim.batches, &IdentifyOptions::default()).unwrap();
        let statuses: Vec<Status> = cal.parameters.iter().map(|p| p.status).collect();
        assert_eq!(
            statuses.iter().filter(|&&s| s == Status::Combined).count(),
            1,
            "{statuses:?}"
        );
        let combined = cal
            .parameters
            .iter()
            .find(|p| p.status == Status::Combined)
            .unwrap();
        let kept = cal
            .parameters
            .iter()
            .find(|p| p.status == Status::Unidentifiable)
            .unwrap();
        assert_eq!(combined.absorbs.len(), 1);
        assert_eq!(combined.absorbs[0].id, kept.id);
        assert!(
            (combined.absorbs[0].factor - 1.0).abs() < 1e-9,
            "{:?}",
            combined.absorbs
        );
        // The combined estimate is the sum of the two true deviations.
        let sum = 1e-3;
        let sd = combined.std.unwrap();
        assert!((combined.estimate - combined.nominal - sum).abs() < 4.0 * sd);
        assert_eq!(
            cal.parameter("joint_2.theta").unwrap().status,
            Status::Identifiable
        );
        // Refitted to noise-free readings, the same set gives the group's value.
        let mut ws = robocal_model::Workspace::new(&sim.truth);
        let clean: Vec<Observation> = sim.batches[0]
            .iter()
            .map(|o| {
                crate::simulate::measure(
                    &sim.truth,
                    &problem.start.frames,
                    &problem.setup,
                    o.q.clone(),
                    &mut ws,
                    None,
                )
            })
            .collect();
        let columns: Vec<usize> = cal.identifiability.identifiable.clone();
        let equivalent = refit(
            &problem,
            &problem.start,
            &clean,
            &columns,
            &IdentifyOptions::default(),
        );
        let j = cal
            .parameters
            .iter()
            .position(|p| p.status == Status::Combined)
            .unwrap();
        assert!(
            (equivalent[j] - combined.nominal - sum).abs() < 1e-9,
            "{}",
            equivalent[j]
        );
        // From the estimate (as the pipeline refits), the same optimum: not
        // the estimate itself, which the noise moved.
        let from_estimate = refit(
            &problem,
            &cal.estimate,
            &clean,
            &columns,
            &IdentifyOptions::default(),
        );
        for (k, (a, b)) in from_estimate.iter().zip(&equivalent).enumerate() {
            assert!(
                (a - b).abs() < 1e-10,
                "{k}: {a} from the estimate, {b} from the start"
            );
        }
        assert!(
            (from_estimate[j] - combined.estimate).abs() > 1e-9,
            "the refit moved off the noisy estimate"
        );
    }
}
