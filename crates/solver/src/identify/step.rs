//! One step of the iterated least squares: the linear system of a
//! linearisation (the prior's rows stacked under it), the Gauss–Newton step
//! and the Levenberg–Marquardt fallback, and the robust weights.

use nalgebra::{DMatrix, DVector};

use crate::identifiability::scale_columns;
use crate::linalg::least_squares;
use crate::measurement::{MeasurementSetup, Observation};
use crate::prior::Active;
use crate::problem::{residuals, Estimate, Problem, Reduced};

use super::{IdentifyOptions, Loss, Method, Robust, RobustScale};

pub(super) fn cost(e: &DVector<f64>) -> f64 {
    e.norm_squared()
}

/// Σ ψ(u)² of the robust loss: with the residuals r = √w·e weighted by each
/// pose's robust weight w, ψ = w·e = √w·r. Plain least squares (w = 1) gives
/// ‖r‖². A gross outlier then counts with its bounded influence, not with
/// its full size, in σ̂: the noise it reports is that of the poses the fit
/// believes (Huber's M-estimate of scale, up to its consistency factor).
pub(super) fn psi_cost(
    r: &DVector<f64>,
    data: &[Observation],
    w: &[f64],
    setup: &MeasurementSetup,
) -> f64 {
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

pub(super) struct Step {
    pub(super) estimate: Estimate,
    pub(super) step: Vec<f64>,
    pub(super) scaled_norm: f64,
    pub(super) lambda: Option<f64>,
    /// The weighted residuals at `estimate`, when the step computed them.
    pub(super) residuals: Option<DVector<f64>>,
}

/// Everything a step needs besides the point and the data.
pub(super) struct StepContext<'a> {
    pub(super) problem: &'a Problem,
    /// The noise the equations are weighted with.
    pub(super) setup: &'a MeasurementSetup,
    pub(super) sizes: &'a [f64],
    pub(super) opts: &'a IdentifyOptions,
    pub(super) weights: &'a [f64],
    /// The prior's rows and cost, if any.
    pub(super) prior: Option<&'a Active>,
}

/// The linearisation as least squares: J and e (reduced), with the prior's
/// rows stacked under them, and the cost ‖e‖² (+ the prior's) at the point.
pub(super) struct System {
    pub(super) jacobian: DMatrix<f64>,
    pub(super) rhs: DVector<f64>,
    pub(super) cost: f64,
}

impl System {
    pub(super) fn new(lin: &Reduced, prior: Option<(&Active, &[f64])>) -> System {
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
pub(super) fn take_step(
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
        let e = residuals(&trial, ctx.setup, data, Some(ctx.weights));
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
