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
use std::collections::BTreeMap;
use std::ops::Range;

use nalgebra::DMatrix;

use crate::identifiability::ExpectedSize;
use crate::identifiability::Identifiability;
use crate::measurement::Observation;
use crate::prior::{Prior, PriorFit};
use crate::problem::{reduce, Estimate, Problem, Unit, Unknown};

pub mod components;
pub mod degenerate;
mod solver;
mod step;

use solver::{joined, Solver};
pub use step::robust_weights;
use step::{take_step, StepContext, System};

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
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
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
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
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
    /// Pose data: estimate the orientation's noise level apart from the
    /// position's (variance components, [`components`]); otherwise one
    /// scale for both kinds, as declared.
    pub noise_per_kind: bool,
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
            noise_per_kind: true,
        }
    }
}

/// Why the iterations stopped.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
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
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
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

/// One iteration's record (the data behind the paper's figs. 5–6), its
/// per-parameter values by id.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct Iteration {
    /// 1-based batch fitted in this iteration (`None` in the refinement phase).
    pub batch: Option<usize>,
    /// Poses fitted.
    pub poses: usize,
    /// max_j |δ_j| / e_j of the step taken.
    pub step_norm: f64,
    /// Levenberg–Marquardt damping used, if the step was damped.
    pub lambda: Option<f64>,
    /// RMS position error (m) of the fitted poses after the step.
    pub rms_m: f64,
    /// Largest position error (m) of the fitted poses after the step.
    pub max_m: f64,
    /// Every parameter's value after the step (m, rad), by id.
    pub estimates: BTreeMap<String, f64>,
    /// Every parameter's step (m, rad; 0 for those not estimated), by id.
    #[serde(default)]
    pub steps: BTreeMap<String, f64>,
    /// Position error (m) of every marker reading of the campaign after the
    /// step, pose by pose (one a pose with one marker).
    pub reading_errors_m: Vec<f64>,
}

/// One term of a linear dependence between parameters. `U` names the other
/// parameter for computation: an [`Unknown`] (the default), or nothing
/// (`()`) in a term read back from a saved file, named by its `id` alone.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(bound(serialize = "", deserialize = "U: Default"))]
#[schemars(bound = "")]
pub struct Dependence<U = Unknown> {
    /// The other parameter.
    #[serde(skip)]
    #[schemars(skip)]
    pub unknown: U,
    /// Its stable id.
    pub id: String,
    /// k in J_j ≈ Σ k·J_i: in a parameter's `absorbs` list, units of that
    /// parameter per unit of the other (its estimate carries factor × the
    /// other's deviation); in `trades_with`, units of the other per unit of
    /// this one (a change of this one looks like factor × that change of
    /// the other).
    pub factor: f64,
}

impl<U> Dependence<U> {
    /// The term named by its id alone.
    pub fn detached(&self) -> Dependence<()> {
        Dependence {
            unknown: (),
            id: self.id.clone(),
            factor: self.factor,
        }
    }
}

/// Everything identification found about one parameter, its values in its
/// unit (m or rad). `U` names the parameter for computation: an
/// [`Unknown`] (the default); an estimate read back from a saved file is
/// detached (`()`), named by its `id` alone, which
/// [`Unknown::from_id`] resolves against a model.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(bound(serialize = "", deserialize = "U: Default"))]
#[schemars(bound = "")]
pub struct ParameterEstimate<U = Unknown> {
    /// The unknown.
    #[serde(skip)]
    #[schemars(skip)]
    pub unknown: U,
    /// Its stable id (`joint_2.theta`, `frame.rx`, `marker1.x`).
    pub id: String,
    /// `m` or `rad`.
    pub unit: Unit,
    /// Start value (m, rad; rotations of frames and markers relative to the start: 0).
    pub nominal: f64,
    /// Estimate (the start value when unidentifiable).
    pub estimate: f64,
    /// Standard deviation (m, rad); `None` when not estimated or m = p.
    pub std: Option<f64>,
    /// `identifiable`, `weak`, `combined`, `prior` or `unidentifiable`.
    pub status: Status,
    /// For a `combined` parameter: the unidentifiable ones whose effect its
    /// estimate carries, estimate_i ≈ truth_i + Σ factor·(truth_j − start_j).
    pub absorbs: Vec<Dependence<U>>,
    /// For an unidentifiable parameter: the estimated ones it trades with
    /// (largest first, at most six).
    pub trades_with: Vec<Dependence<U>>,
    /// An unidentifiable parameter with no effect at all on the measurements.
    pub no_effect: bool,
    /// Its prior σ (m, rad) under a prior; `None` without one (frames, markers).
    #[serde(default)]
    pub prior_std: Option<f64>,
    /// Its prior mean (m, rad) under a prior.
    #[serde(default)]
    pub prior_mean: Option<f64>,
}

impl<U> ParameterEstimate<U> {
    /// Whether the value is an angle (rad) rather than a length (m).
    pub fn is_angle(&self) -> bool {
        self.unit == Unit::Radian
    }

    /// The estimate named by its id alone, as it is saved.
    pub fn detached(&self) -> ParameterEstimate<()> {
        ParameterEstimate {
            unknown: (),
            id: self.id.clone(),
            unit: self.unit,
            nominal: self.nominal,
            estimate: self.estimate,
            std: self.std,
            status: self.status,
            absorbs: self.absorbs.iter().map(Dependence::detached).collect(),
            trades_with: self.trades_with.iter().map(Dependence::detached).collect(),
            no_effect: self.no_effect,
            prior_std: self.prior_std,
            prior_mean: self.prior_mean,
        }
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
    /// Each measured kind's noise estimated from the residuals (position;
    /// and orientation, for pose data).
    pub noise: Vec<components::NoiseComponent>,
    /// The noise the final fit weighted its equations with (m, rad): the
    /// declared, the orientation's rescaled by its estimated level relative
    /// to the position's (pose data).
    pub weighting: crate::measurement::Noise,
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
    /// The noise component of `kind`, if the data have that kind.
    pub fn noise_of(&self, kind: components::NoiseKind) -> Option<&components::NoiseComponent> {
        self.noise.iter().find(|c| c.kind == kind)
    }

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
    /// The measured point never moves although the joints do.
    #[error("all {readings} readings measure one point (within {:.3} mm of each other) although the joints move: the instrument did not follow the target (a lost lock, a value repeated), or the marker sits on the axes of the joints that moved; such data fix no frame and no parameter", spread_m * 1e3)]
    SamePoint {
        /// Readings.
        readings: usize,
        /// The largest distance of a reading from the first, m.
        spread_m: f64,
    },
    /// Repeated configurations: too few distinct ones for the unknowns.
    #[error("only {distinct} distinct joint configurations among {poses} poses (the others repeat them and add no information) for {parameters} unknowns, with none to spare: measure at least {needed} varied configurations")]
    TooFewDistinct {
        /// Poses.
        poses: usize,
        /// Distinct configurations.
        distinct: usize,
        /// Unknowns of the complete model (frames included).
        parameters: usize,
        /// Distinct configurations needed.
        needed: usize,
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
pub fn describe_unidentified<U>(p: &ParameterEstimate<U>) -> String {
    if p.no_effect {
        return format!("{} (no effect on the measurements)", p.id);
    }
    if p.trades_with.is_empty() {
        return format!("{} (dependent on the others)", p.id);
    }
    format!("{} (trades with {})", p.id, describe_terms(&p.trades_with))
}

/// "a ×k, b ×k" for a list of dependence terms.
pub fn describe_terms<U>(terms: &[Dependence<U>]) -> String {
    let terms: Vec<String> = terms
        .iter()
        .map(|d| format!("{} ×{:.4}", d.id, d.factor))
        .collect();
    terms.join(", ")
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
        setup: &sub.setup,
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
    use crate::measurement::{Frames, MeasurementKind, MeasurementSetup, Noise};
    use crate::simulate::{simulate, SimulationSpec};
    use nalgebra::Vector3;
    use robocal_model::{reference, Param, RowParam};

    /// θ1 and the base yaw rotate the PUMA alike: with both asked for, one is
    /// kept at its start and the other estimate carries both (`combined`),
    /// absorbing it by the factor ±1; the theta of joint 2 stays identifiable.
    /// A PUMA whose θ1 and θ2 deviate, measured at 30 poses, and the
    /// problem of the base yaw, θ1 and θ2.
    fn redundant_pair() -> (Problem, crate::simulate::Simulation) {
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
        (problem, sim)
    }

    #[test]
    fn a_redundant_pair_is_combined_not_identifiable() {
        let (problem, sim) = redundant_pair();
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
