//! Priors on the model's parameters: MAP identification, empirical Bayes
//! and the evidence.
//!
//! A prior puts θ_j ~ N(μ_j, τ_j²) on each model parameter j (the DH/Hayati
//! row parameters, base and tool); μ_j is the nominal value or an earlier
//! calibration's estimate. The measurement frame and the markers have no
//! prior (flat). With the weighted residuals e (instrument σ, so e is in
//! units of the declared noise) and s the noise scale estimated with them,
//! the MAP estimate minimises
//!
//! ```text
//! Φ(θ) = ‖e(θ)‖² / s² + Σ_j (θ_j − μ_j)² / τ_j²
//! ```
//!
//! Gauss–Newton solves it as least squares with one prior row per penalised
//! parameter stacked under the Jacobian, [J; (s/τ_j)·E_j]·δ ≈ [e; s·(μ_j − θ_j)/τ_j],
//! on the same faer QR as without a prior (never the normal equations). The
//! posterior covariance is s²·(ÃᵀÃ)⁻¹ for that stacked Ã, from its R factor.
//!
//! **Noise and the prior scale** are estimated by maximising the marginal
//! likelihood (type-II maximum likelihood, MacKay's evidence framework) at
//! the linearisation, one scale per kind (lengths, angles) with
//! `empirical`. With Σ the posterior covariance and γ_j = 1 − Σ_jj/τ_j² the
//! share of parameter j that the data determine, the stationary point is
//!
//! ```text
//! τ_k² = Σ_{j∈k} (θ_j − μ_j)² / Σ_{j∈k} γ_j        s² = ‖e‖² / (m − γ)
//! γ = k_f + Σ_j γ_j    (the effective number of parameters)
//! ```
//!
//! with k_f the unpenalised unknowns (frame, markers) and m the equations.
//! This is the stationary point of the marginal likelihood with the frame
//! and markers integrated out under a flat prior (so each costs one degree
//! of freedom of the noise, as in REML);
//! the fixed point is iterated to convergence on each linearisation, then
//! the Gauss–Newton step is taken with it.
//!
//! **The evidence** log p(y | model) that compares models is the exact
//! Gaussian marginal likelihood of the linearised model for the penalised
//! parameters, at those τ and s, with the unpenalised ones given
//! unit-information priors (Kass & Wasserman 1995) in place of the flat
//! one, so that each costs ½·ln m, exactly as in BIC:
//!
//! ```text
//! ln p(y) = −(m/2)·ln(2π s²) − ‖e‖²/(2s²) − ½ Σ_j (θ_j − μ_j)²/τ_j²
//!           − ½ ln det(I + P·S/s²) − (k_f/2)·ln m
//! ```
//!
//! with P = diag(τ_j²) and S = J_rᵀ(I − Π_f)J_r the penalised columns'
//! information beyond the unpenalised ones (Π_f the projection on their
//! columns); ln det(I + P·S/s²) = ln det H − ln det H_ff + ln det P, both
//! determinants from R factors. A model without a prior is the case P → 0
//! for what it keeps at nominal and unit-information for what it estimates:
//! ln p(y) = −(m/2)(ln(2π·RSS/m) + 1) − (k/2)·ln m = −BIC/2 − (m/2)(1 + ln 2π)
//! ([`bic_log_evidence`]): the same unit-information treatment of what is
//! not penalised, at each candidate's own estimate of the noise. (The prior
//! candidate's s is the flat-prior marginal's maximiser above; the score
//! with unit-information priors would peak at s² = ‖e‖²/(m − Σ_j γ_j), a
//! difference of about k_f²/(4(m − γ)) nats, 0.2–0.3 on the shipped data.)

use nalgebra::{DMatrix, DVector};
use robocal_model::Param;

use crate::linalg::{inverse_gram_diagonal, least_squares};
use crate::problem::{Estimate, Unknown};

/// The prior σ of one kind of parameter (lengths or angles).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sigma {
    /// Declared (m or rad).
    Declared(f64),
    /// Estimated by maximising the marginal likelihood (empirical Bayes).
    Empirical,
}

/// A prior on the model's parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Prior {
    /// σ of the lengths not in `sigmas`; `None`: those are unpenalised.
    pub length: Option<Sigma>,
    /// σ of the angles not in `sigmas`; `None`: those are unpenalised.
    pub angle: Option<Sigma>,
    /// Parameters with their own declared σ (m, rad), never estimated.
    pub sigmas: Vec<(Param, f64)>,
    /// Prior means (m, rad) in place of the nominal values (an earlier calibration).
    pub means: Vec<(Param, f64)>,
}

impl Prior {
    /// The empirical-Bayes prior centred on the nominal model.
    pub fn empirical() -> Prior {
        Prior {
            length: Some(Sigma::Empirical),
            angle: Some(Sigma::Empirical),
            sigmas: Vec::new(),
            means: Vec::new(),
        }
    }
}

/// What the prior did in a calibration.
#[derive(Clone, Debug, PartialEq)]
pub struct PriorFit {
    /// Whether a scale was estimated (empirical Bayes).
    pub empirical: bool,
    /// Whether the lengths' scale was estimated.
    pub length_empirical: bool,
    /// Whether the angles' scale was estimated.
    pub angle_empirical: bool,
    /// σ of a length (m) used for the lengths without their own, if penalised.
    pub length_m: Option<f64>,
    /// σ of an angle (rad) used for the angles without their own, if penalised.
    pub angle_rad: Option<f64>,
    /// The effective number of parameters γ.
    pub effective_parameters: f64,
    /// The log evidence ln p(y | model) (dimensionless, residuals in units of the declared noise).
    pub log_evidence: f64,
}

/// Bounds of an empirical scale, in units of the expected size: below, the
/// kind is effectively at its prior mean; above, effectively unpenalised.
const SCALE_RANGE: (f64, f64) = (1e-3, 1e3);

/// The prior of one problem, resolved per unknown.
#[derive(Clone, Debug)]
pub(crate) struct Active {
    /// Each unknown's kind group (0 lengths, 1 angles) when its σ is the
    /// scale's; `None` when it has its own σ or no prior.
    group: Vec<Option<usize>>,
    /// Each unknown's own σ, if declared.
    own: Vec<Option<f64>>,
    /// Prior mean of each unknown (its value, as [`Estimate::value`]).
    mean: Vec<f64>,
    /// The current scales (m, rad).
    pub scales: [f64; 2],
    /// The noise scale s (units of the declared noise).
    pub noise: f64,
    /// Whether each kind's scale is estimated.
    empirical: [bool; 2],
    /// Whether each kind without its own σ is penalised.
    penalised: [bool; 2],
    /// The expected sizes: the empirical scales' bounds are relative to them.
    expected: crate::ExpectedSize,
}

/// The linear MAP solution of one linearisation.
struct LinearMap {
    /// Step of each unknown of `cols` (m, rad).
    step: Vec<f64>,
    /// Posterior variance of each of `cols`.
    variance: Vec<f64>,
    /// The data part ‖b − A·δ‖².
    rss: f64,
    /// ln det of the scaled stacked matrix's Gram matrix, from its R factor.
    log_det: f64,
}

impl Active {
    /// Resolves `prior` for `unknowns` from `start` (model unknowns only).
    pub(crate) fn new(
        prior: &Prior,
        unknowns: &[Unknown],
        start: &Estimate,
        expected: &crate::ExpectedSize,
    ) -> Active {
        let n = unknowns.len();
        let mut group = vec![None; n];
        let mut own = vec![None; n];
        let mut mean = vec![0.0; n];
        for (j, &u) in unknowns.iter().enumerate() {
            mean[j] = start.value(u, &start.frames);
            let Unknown::Model(p) = u else { continue };
            if let Some(&(_, m)) = prior.means.iter().find(|(q, _)| *q == p) {
                mean[j] = m;
            }
            let kind = usize::from(u.is_angle());
            match prior.sigmas.iter().find(|(q, _)| *q == p) {
                Some(&(_, s)) => own[j] = Some(s),
                None if [prior.length, prior.angle][kind].is_some() => group[j] = Some(kind),
                None => {}
            }
        }
        let kinds = [prior.length, prior.angle];
        let defaults = [expected.length_m, expected.angle_rad];
        let scale = |k: usize| match kinds[k] {
            Some(Sigma::Declared(v)) => v,
            _ => defaults[k],
        };
        let empirical = |k: usize| kinds[k] == Some(Sigma::Empirical);
        Active {
            group,
            own,
            mean,
            scales: [scale(0), scale(1)],
            noise: 1.0,
            empirical: [empirical(0), empirical(1)],
            penalised: [kinds[0].is_some(), kinds[1].is_some()],
            expected: *expected,
        }
    }

    /// The scale of kind g (0 lengths, 1 angles) when its parameters are penalised.
    pub(crate) fn scale(&self, g: usize) -> Option<f64> {
        self.penalised[g].then_some(self.scales[g])
    }

    /// Whether any unknown is penalised.
    pub(crate) fn any(&self) -> bool {
        self.group
            .iter()
            .zip(&self.own)
            .any(|(g, o)| g.is_some() || o.is_some())
    }

    /// The prior σ of unknown j (m, rad), `None` when unpenalised.
    pub(crate) fn sigma(&self, j: usize) -> Option<f64> {
        self.own[j].or(self.group[j].map(|g| self.scales[g]))
    }

    /// Whether a scale is estimated (empirical Bayes).
    pub(crate) fn is_empirical(&self) -> bool {
        self.empirical.iter().any(|&e| e)
    }

    /// Whether kind g's scale (0 lengths, 1 angles) is estimated.
    pub(crate) fn is_empirical_kind(&self, g: usize) -> bool {
        self.empirical[g]
    }

    /// The prior mean of unknown j.
    pub(crate) fn mean(&self, j: usize) -> f64 {
        self.mean[j]
    }

    /// θ_j − μ_j of every unknown at `estimate` (0 for the unpenalised).
    pub(crate) fn deviations(
        &self,
        estimate: &Estimate,
        unknowns: &[Unknown],
        start: &Estimate,
    ) -> Vec<f64> {
        unknowns
            .iter()
            .enumerate()
            .map(|(j, &u)| match self.sigma(j) {
                Some(_) => estimate.value(u, &start.frames) - self.mean[j],
                None => 0.0,
            })
            .collect()
    }

    /// The prior's part of the cost, Σ (s·(θ_j − μ_j)/τ_j)², at deviations `w`.
    pub(crate) fn cost(&self, w: &[f64]) -> f64 {
        (0..w.len())
            .filter_map(|j| self.sigma(j).map(|t| (self.noise * w[j] / t).powi(2)))
            .sum()
    }

    /// `jacobian` and `rhs` (the data's, physical units) with one prior row
    /// per penalised unknown stacked under them, at deviations `w`.
    pub(crate) fn stack(
        &self,
        jacobian: &DMatrix<f64>,
        rhs: &DVector<f64>,
        w: &[f64],
    ) -> (DMatrix<f64>, DVector<f64>) {
        let penalised: Vec<(usize, f64)> = (0..w.len())
            .filter_map(|j| self.sigma(j).map(|t| (j, t)))
            .collect();
        let (k, p) = (jacobian.nrows(), jacobian.ncols());
        let mut a = DMatrix::zeros(k + penalised.len(), p);
        a.view_mut((0, 0), (k, p)).copy_from(jacobian);
        let mut b = DVector::zeros(k + penalised.len());
        b.rows_mut(0, k).copy_from(rhs);
        for (row, &(j, t)) in penalised.iter().enumerate() {
            a[(k + row, j)] = self.noise / t;
            b[k + row] = -self.noise * w[j] / t;
        }
        (a, b)
    }

    /// The prior rows of the least squares along `cols` with columns scaled
    /// by `sizes`, at deviations `w`: (position in `cols`, its entry, its
    /// right-hand side), one per penalised unknown.
    pub(crate) fn penalty_rows(
        &self,
        w: &[f64],
        cols: &[usize],
        sizes: &[f64],
    ) -> Vec<(usize, f64, f64)> {
        cols.iter()
            .enumerate()
            .filter_map(|(c, &j)| {
                self.sigma(j)
                    .map(|t| (c, self.noise * sizes[j] / t, -self.noise * w[j] / t))
            })
            .collect()
    }

    /// The MAP step of the linearisation (J ≈ `a`, e ≈ `b`) along `cols`
    /// at deviations `w`, with the current noise and scales: least squares
    /// of the columns scaled by `sizes`, the prior rows stacked under them.
    fn solve(
        &self,
        a: &DMatrix<f64>,
        b: &DVector<f64>,
        w: &[f64],
        cols: &[usize],
        sizes: &[f64],
    ) -> LinearMap {
        let (k, n) = (a.nrows(), cols.len());
        let pen: Vec<(usize, f64)> = cols
            .iter()
            .enumerate()
            .filter_map(|(c, &j)| self.sigma(j).map(|t| (c, t)))
            .collect();
        let mut s = DMatrix::zeros(k + pen.len(), n);
        for (c, &j) in cols.iter().enumerate() {
            for i in 0..k {
                s[(i, c)] = a[(i, j)] * sizes[j];
            }
        }
        let mut rhs = DVector::zeros(k + pen.len());
        rhs.rows_mut(0, b.len()).copy_from(b);
        for (r, &(c, t)) in pen.iter().enumerate() {
            let j = cols[c];
            s[(k + r, c)] = self.noise * sizes[j] / t;
            rhs[k + r] = -self.noise * w[j] / t;
        }
        let (y, r) = least_squares(&s, &rhs);
        let diag = inverse_gram_diagonal(&r);
        let step: Vec<f64> = cols
            .iter()
            .enumerate()
            .map(|(c, &j)| y[c] * sizes[j])
            .collect();
        let variance = cols
            .iter()
            .enumerate()
            .map(|(c, &j)| self.noise.powi(2) * diag[c] * sizes[j].powi(2))
            .collect();
        let rss = (b - s.rows(0, k) * &y).norm_squared();
        LinearMap {
            step,
            variance,
            rss,
            log_det: (0..n).map(|i| 2.0 * r[(i, i)].abs().ln()).sum(),
        }
    }

    /// γ_j of each of `cols` (1 for the unpenalised) from posterior variances.
    fn shares(&self, cols: &[usize], variance: &[f64]) -> Vec<f64> {
        cols.iter()
            .zip(variance)
            .map(|(&j, v)| match self.sigma(j) {
                Some(t) => (1.0 - v / (t * t)).clamp(0.0, 1.0),
                None => 1.0,
            })
            .collect()
    }

    /// Iterates the noise (and, when empirical, the scales) to the
    /// stationary point of the marginal likelihood of the linearisation
    /// (J ≈ `a`, e ≈ `b`, `m` equations) along `cols`, at deviations `w`.
    pub(crate) fn update(
        &mut self,
        a: &DMatrix<f64>,
        b: &DVector<f64>,
        w: &[f64],
        cols: &[usize],
        sizes: &[f64],
        m: usize,
    ) {
        let expected = self.expected;
        let bounds = |g: usize| {
            let e = if g == 1 {
                expected.angle_rad
            } else {
                expected.length_m
            };
            (SCALE_RANGE.0 * e, SCALE_RANGE.1 * e)
        };
        for _ in 0..500 {
            let map = self.solve(a, b, w, cols, sizes);
            let gamma = self.shares(cols, &map.variance);
            let total: f64 = gamma.iter().sum();
            let noise = (map.rss / (m as f64 - total).max(1.0)).sqrt().max(1e-12);
            let mut scales = self.scales;
            for (g, scale) in scales.iter_mut().enumerate() {
                if self.empirical[g] {
                    let (mut sq, mut share) = (0.0, 0.0);
                    for (k, &j) in cols.iter().enumerate() {
                        if self.group[j] == Some(g) {
                            sq += (w[j] + map.step[k]).powi(2);
                            share += gamma[k];
                        }
                    }
                    if share > 0.0 {
                        let (lo, hi) = bounds(g);
                        *scale = (sq / share).sqrt().clamp(lo, hi);
                    } else if sq == 0.0 && cols.iter().any(|&j| self.group[j] == Some(g)) {
                        *scale = bounds(g).0;
                    }
                }
            }
            let change = (noise / self.noise - 1.0).abs().max(
                scales
                    .iter()
                    .zip(&self.scales)
                    .map(|(a, b)| (a / b - 1.0).abs())
                    .fold(0.0, f64::max),
            );
            self.noise = noise;
            self.scales = scales;
            if change < 1e-9 {
                break;
            }
        }
    }

    /// The effective number of parameters and the log evidence of the
    /// linearisation (J ≈ `a`, e ≈ `b`, `m` equations) along `cols`, at
    /// deviations `w` (see the module documentation).
    pub(crate) fn evidence(
        &self,
        a: &DMatrix<f64>,
        b: &DVector<f64>,
        w: &[f64],
        cols: &[usize],
        sizes: &[f64],
        m: usize,
    ) -> (f64, f64) {
        let map = self.solve(a, b, w, cols, sizes);
        let gamma: f64 = self.shares(cols, &map.variance).iter().sum();
        let s2 = self.noise * self.noise;
        let pen: Vec<(usize, usize, f64)> = cols
            .iter()
            .enumerate()
            .filter_map(|(k, &j)| self.sigma(j).map(|t| (k, j, t)))
            .collect();
        let free: Vec<usize> = cols
            .iter()
            .copied()
            .filter(|&j| self.sigma(j).is_none())
            .collect();
        // ln det(I + P·S/s²) = ln det H − ln det H_ff + ln det P, with H
        // the Hessian of Φ/2 in physical units: each determinant from the
        // R factor of its scaled matrix (the stacked one: the MAP solve's),
        // sizes and s taken back out.
        let frames = DMatrix::from_fn(a.nrows(), free.len(), |i, k| {
            a[(i, free[k])] * sizes[free[k]]
        });
        let logdet_frames = if free.is_empty() {
            0.0
        } else {
            let (_, r) = least_squares(&frames, &DVector::zeros(frames.nrows()));
            (0..r.ncols()).map(|i| 2.0 * r[(i, i)].abs().ln()).sum()
        };
        let log_sizes = |js: &[usize]| js.iter().map(|&j| 2.0 * sizes[j].ln()).sum::<f64>();
        let logdet_h = map.log_det - log_sizes(cols) - cols.len() as f64 * s2.ln();
        let logdet_hff = logdet_frames - log_sizes(&free) - free.len() as f64 * s2.ln();
        let logdet_p: f64 = pen.iter().map(|&(_, _, t)| 2.0 * t.ln()).sum();
        let quad: f64 = pen
            .iter()
            .map(|&(k, j, t)| ((w[j] + map.step[k]) / t).powi(2))
            .sum();
        let m = m as f64;
        let log_evidence = -0.5 * m * (2.0 * std::f64::consts::PI * s2).ln()
            - map.rss / (2.0 * s2)
            - 0.5 * quad
            - 0.5 * (logdet_h - logdet_hff + logdet_p)
            - 0.5 * free.len() as f64 * m.ln();
        (gamma, log_evidence)
    }
}

/// The prior σ of each of `unknowns` (m, rad) before any data, `None` for
/// the unpenalised (frame, markers, parameters without a prior): a declared
/// σ as declared, an empirical scale at the expected size of its kind.
pub fn prior_sigmas(
    prior: &Prior,
    unknowns: &[Unknown],
    start: &Estimate,
    expected: &crate::ExpectedSize,
) -> Vec<Option<f64>> {
    let active = Active::new(prior, unknowns, start, expected);
    (0..unknowns.len()).map(|j| active.sigma(j)).collect()
}

/// The log evidence of a fit without a prior (k estimated unknowns, `rss`
/// its weighted residual sum of squares over `m` equations), by the
/// unit-information (BIC) approximation: −BIC/2 − (m/2)(1 + ln 2π).
pub fn bic_log_evidence(rss: f64, m: usize, k: usize) -> f64 {
    let m = m as f64;
    -0.5 * m * ((2.0 * std::f64::consts::PI * rss / m).ln() + 1.0) - 0.5 * k as f64 * m.ln()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ExpectedSize;
    use rand::{Rng, SeedableRng};
    use robocal_model::{FrameCoord, RowParam};

    /// A linear problem: m equations, the first `free` unknowns unpenalised
    /// (frame coordinates), the others robot parameters of both kinds.
    fn problem(
        m: usize,
        free: usize,
        robot: usize,
        seed: u64,
    ) -> (Vec<Unknown>, DMatrix<f64>, DVector<f64>) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut unknowns: Vec<Unknown> = FrameCoord::ALL[..free]
            .iter()
            .map(|&c| Unknown::Frame(c))
            .collect();
        for k in 0..robot {
            let kind = if k % 2 == 0 {
                RowParam::A
            } else {
                RowParam::Alpha
            };
            unknowns.push(Unknown::Model(Param::Row(k / 2, kind)));
        }
        let a = DMatrix::from_fn(m, free + robot, |_, _| rng.random_range(-300.0..300.0));
        let b = DVector::from_fn(m, |_, _| rng.random_range(-2.0..2.0));
        (unknowns, a, b)
    }

    fn active(unknowns: &[Unknown], scales: [f64; 2], noise: f64) -> Active {
        let prior = Prior {
            length: Some(Sigma::Declared(scales[0])),
            angle: Some(Sigma::Declared(scales[1])),
            sigmas: Vec::new(),
            means: Vec::new(),
        };
        let start = Estimate {
            model: robocal_model::reference::puma560(),
            frames: crate::Frames::single_point(nalgebra::Vector3::zeros()),
        };
        let mut a = Active::new(&prior, unknowns, &start, &ExpectedSize::default());
        a.noise = noise;
        a
    }

    /// The second formula: the Gaussian marginal b ~ N(0, C),
    /// C = s²I + J_r·P·J_rᵀ, with the first `free` (unpenalised) columns
    /// integrated out under a flat prior of unit density (generalised
    /// least squares on C). Matrices are formed: fine for a test.
    fn flat_marginal(a: &DMatrix<f64>, b: &DVector<f64>, free: usize, act: &Active) -> f64 {
        let p = a.ncols();
        let s = act.noise;
        let jr = a.columns(free, p - free).into_owned();
        let pdiag = DMatrix::from_diagonal(&DVector::from_fn(p - free, |k, _| {
            act.sigma(free + k).unwrap().powi(2)
        }));
        let c = DMatrix::identity(a.nrows(), a.nrows()) * (s * s) + &jr * pdiag * jr.transpose();
        let ci = c.clone().try_inverse().unwrap();
        let two_pi = 2.0 * std::f64::consts::PI;
        let mut out = -0.5 * (a.nrows() as f64 * two_pi.ln() + c.determinant().ln());
        if free == 0 {
            return out - 0.5 * (b.transpose() * &ci * b)[0];
        }
        let jf = a.columns(0, free).into_owned();
        let g = jf.transpose() * &ci * &jf;
        let proj = &ci - &ci * &jf * g.clone().try_inverse().unwrap() * jf.transpose() * &ci;
        out -= 0.5 * (b.transpose() * proj * b)[0];
        out + 0.5 * free as f64 * two_pi.ln() - 0.5 * g.determinant().ln()
    }

    /// The log evidence against the second formula, with the unpenalised
    /// coordinates' unit-information density ln N(0; 0, (J_fᵀJ_f/(m·s²))⁻¹).
    #[test]
    fn evidence_is_the_marginal_likelihood() {
        for (free, seed) in [(0, 1), (3, 2)] {
            let (unknowns, a, b) = problem(40, free, 8, seed);
            let p = unknowns.len();
            let (s, scales) = (1.3, [2e-3, 4e-3]);
            let act = active(&unknowns, scales, s);
            let cols: Vec<usize> = (0..p).collect();
            let sizes = vec![1e-3; p];
            let (_, ln_ev) = act.evidence(&a, &b, &vec![0.0; p], &cols, &sizes, a.nrows());
            let m = a.nrows() as f64;
            let mut expected = flat_marginal(&a, &b, free, &act);
            if free > 0 {
                let jf = a.columns(0, free).into_owned();
                let unit = jf.transpose() * &jf / (m * s * s);
                expected += -0.5 * free as f64 * (2.0 * std::f64::consts::PI).ln()
                    + 0.5 * unit.determinant().ln();
            }
            assert!(
                (ln_ev - expected).abs() < 1e-8 * expected.abs(),
                "{free} free: {ln_ev} against {expected}"
            );
        }
    }

    /// The empirical-Bayes fixed point maximises the marginal likelihood
    /// (the frame coordinates integrated out): moving either scale or the
    /// noise by ±5 % lowers it.
    #[test]
    fn empirical_scales_maximise_the_marginal_likelihood() {
        let (unknowns, a, b) = problem(60, 3, 10, 7);
        let p = unknowns.len();
        let mut act = active(&unknowns, [1e-3, 1e-3], 1.0);
        act.empirical = [true, true];
        let cols: Vec<usize> = (0..p).collect();
        let sizes = vec![1e-3; p];
        act.update(&a, &b, &vec![0.0; p], &cols, &sizes, a.nrows());
        let best = flat_marginal(&a, &b, 3, &act);
        for factor in [0.95, 1.05] {
            for which in 0..3 {
                let mut moved = act.clone();
                match which {
                    2 => moved.noise *= factor,
                    g => moved.scales[g] *= factor,
                }
                let ln_ml = flat_marginal(&a, &b, 3, &moved);
                assert!(ln_ml < best, "{which} ×{factor}: {ln_ml} ≥ {best}");
            }
        }
    }

    /// Without a prior the BIC approximation: −BIC/2 − (m/2)(1 + ln 2π).
    #[test]
    fn bic_log_evidence_is_minus_half_bic() {
        let (rss, m, k) = (57.0, 90, 7);
        let bic = m as f64 * (rss / m as f64).ln() + k as f64 * (m as f64).ln();
        let expected = -bic / 2.0 - m as f64 / 2.0 * (1.0 + (2.0 * std::f64::consts::PI).ln());
        assert!((bic_log_evidence(rss, m, k) - expected).abs() < 1e-12);
    }
}
