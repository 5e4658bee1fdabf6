//! Optimal experimental design: which poses to measure.
//!
//! Each candidate configuration i contributes r rows A_i (r = equations ×
//! markers) of the identification Jacobian, weighted by the declared noise
//! (rows ÷ σ) and scaled by the expected deviation sizes (columns × e_j, as
//! in [`crate::identifiability`]): the unknowns are then z_j = ζ_j / e_j and
//! the information of a set S of poses is
//!
//! ```text
//! M(S) = Σ_{i∈S} A_iᵀ A_i,    Cov(ẑ) = M(S)⁻¹  (at the declared noise)
//! ```
//!
//! over the unknowns the candidates can identify (the rank analysis of
//! identification, on the mean information of K candidate poses; the others
//! are fixed, as identification fixes them, and reported with what they
//! trade with).
//!
//! * **D-criterion**: ln det M(S), the (log) volume of the confidence
//!   ellipsoid's inverse. Maximised by a greedy start (each step adds the
//!   pose with the largest ln det(I + A_i M⁻¹ A_iᵀ), from M = δ·I with a
//!   ridge δ of 10⁻⁶ of a pose's mean information, so that the first poses
//!   are chosen while M is still singular), then an exchange of the DETMAX
//!   family (Mitchell 1974), strictly the modified Fedorov exchange of Cook
//!   and Nachtsheim (1980): for each chosen pose o in turn, the candidate i
//!   whose swap most increases ln det is swapped in, until a whole pass
//!   improves nothing (so no single swap improves the set). A swap changes M by U·C·Uᵀ with
//!   U = [A_iᵀ A_oᵀ], C = diag(I, −I); with T = C + UᵀM⁻¹U (2r × 2r),
//!   det M' = det M · det C · det T, and Woodbury's identity
//!   M'⁻¹ = M⁻¹ − M⁻¹U T⁻¹ UᵀM⁻¹ updates the inverse in O(p²·r) instead of
//!   a refactorisation. The blocks G_i = A_i M⁻¹ A_iᵀ of every candidate are
//!   updated the same way (G_i' = G_i − Y_i T⁻¹ Y_iᵀ, Y = A·M⁻¹U), so that
//!   evaluating all N swaps of one chosen pose costs one N·r × p by p × r
//!   product and N small 2r × 2r factorisations.
//! * **I-criterion**: the mean squared model error of the predicted marker
//!   position on fresh random poses, σ_p² · trace(M⁻¹ M̄), with M̄ the mean
//!   information of one reading's position rows over random configurations
//!   in the working range. A refinement pass swaps poses that lower it
//!   (trace(M'⁻¹M̄) = trace(M⁻¹M̄) − trace(T⁻¹ UᵀHU), H = M⁻¹M̄M⁻¹, whose
//!   blocks A_i H A_iᵀ are updated by Woodbury's identity like G's), never
//!   letting ln det fall below the greedy start's.
//!
//! M itself is formed (from the K chosen poses, at each pass's fresh start)
//! only for these updates, over the identifiable columns scaled by their
//! expected sizes, where it is well conditioned; the criteria reported for a
//! set come from the SVD of its stacked rows, never from an inverse of M.
//!
//! **Under a prior** (`Candidates::with_prior`), the information of a set
//! is the posterior's, M(S) + P with P = diag(e_j²/τ_j²) the prior's
//! precision of the scaled unknowns (0 for the frame and markers, which
//! have none), τ_j the declared prior σ, or, for an empirical-Bayes scale,
//! the expected size of its kind (the scale before any data). Every
//! criterion, the exchange and the predicted σ and RMS are then the
//! posterior's: poses are chosen for what the prior does not already know.
//!
//! The observability indices of a set (Sun and Hollerbach, "Observability
//! index selection for robot calibration", ICRA 2008), from the singular
//! values σ_1 ≥ … ≥ σ_L of the stacked scaled Jacobian of K poses:
//!
//! ```text
//! O1 = (σ_1 ⋯ σ_L)^(1/L) / √K     (Borm and Menq; D-optimality)
//! O2 = σ_L / σ_1                  (inverse condition number, Driels and Pathre)
//! O3 = σ_L                        (minimum singular value, Nahvi et al.; E-optimality)
//! O4 = σ_L² / σ_1                 (noise amplification index, Nahvi and Hollerbach)
//! O5 = 1 / (1/σ_1 + … + 1/σ_L)    (Sun and Hollerbach; related to A-optimality)
//! ```
//!
//! With the scaled columns they are dimensionless: σ_j is the effect, in
//! units of the instrument's σ, of a deviation of expected size along the
//! j-th principal direction.

use nalgebra::{DMatrix, DVector};
use rand::seq::index::sample;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::identifiability::{analyze, ExpectedSize, Identifiability, MIN_SIGNAL};
use crate::linalg::r_factor;
use crate::measurement::{MarkerReading, MeasurementKind, MeasurementSetup, Noise, Observation};
use crate::problem::{linearize, Estimate, Unknown};

mod exchange;

use exchange::{block_into, cholesky, stack, State};

/// Ridge of the greedy start, relative to a pose's mean information.
const RIDGE: f64 = 1e-6;

/// Most exchange passes (each improves ln det; a few suffice in practice).
const MAX_PASSES: usize = 50;

/// Least improvement of ln det (or relative improvement of the I-criterion)
/// for a swap to count: below it, the change is rounding.
const IMPROVEMENT: f64 = 1e-9;

/// Candidates of one unit of parallel work when building the rows.
const CHUNK: usize = 256;

/// Candidates of one unit of parallel work when scanning swaps.
const SCAN_CHUNK: usize = 1024;

/// What a design cannot do.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DesignError {
    /// Fewer candidates than poses asked for.
    #[error("{poses} poses asked for, but only {candidates} candidate configurations")]
    TooFewCandidates {
        /// Poses asked for.
        poses: usize,
        /// Candidates available.
        candidates: usize,
    },
    /// K poses give fewer equations than there are identifiable unknowns.
    #[error("{poses} poses give {equations} equations for {unknowns} identifiable unknowns: plan at least {needed} poses")]
    TooFewPoses {
        /// Poses asked for.
        poses: usize,
        /// Their equations.
        equations: usize,
        /// Identifiable unknowns.
        unknowns: usize,
        /// Least number of poses.
        needed: usize,
    },
    /// Nothing is identifiable from the candidates.
    #[error("the candidate configurations identify none of the unknowns")]
    NothingIdentifiable,
}

/// The information of every candidate pose about the unknowns, before the
/// rank analysis.
#[derive(Clone, Debug)]
pub struct Candidates {
    /// The unknowns (columns), in the problem's order.
    pub unknowns: Vec<Unknown>,
    /// Their expected deviation sizes, m or rad.
    pub sizes: Vec<f64>,
    /// Rows one pose contributes.
    pub rows_per_pose: usize,
    /// The number of candidates.
    pub count: usize,
    /// Scaled weighted rows of every candidate (candidate i: rows i·r..(i+1)·r).
    scaled: DMatrix<f64>,
    /// R factor of the weighted (unscaled) rows of all candidates.
    r: DMatrix<f64>,
    /// The same of the validation configurations (random poses of the
    /// working range), for comparison.
    validation_r: DMatrix<f64>,
    /// Their number.
    validation_count: usize,
    /// Mean scaled information of one validation reading's position rows
    /// (per σ_p²), every unknown.
    mean_validation: DMatrix<f64>,
    /// Declared position noise σ_p, m.
    position_noise_m: f64,
    /// The prior's precision of each scaled unknown (0: no prior).
    prior: Vec<f64>,
}

/// Readings at `q` of every marker (their values are not used: only the
/// rows of the Jacobian are).
fn observation(markers: usize, q: &[f64]) -> Observation {
    Observation {
        q: q.to_vec(),
        readings: (0..markers)
            .map(|marker| MarkerReading {
                marker,
                position: nalgebra::Vector3::zeros(),
                orientation: None,
            })
            .collect(),
        line: None,
    }
}

/// The weighted Jacobian rows (observation by observation) of `configurations`.
fn weighted_rows(
    estimate: &Estimate,
    setup: &MeasurementSetup,
    unknowns: &[Unknown],
    configurations: &[Vec<f64>],
) -> DMatrix<f64> {
    let r = setup.kind.equations() * estimate.frames.markers.len();
    let p = unknowns.len();
    let markers = estimate.frames.markers.len();
    let parts: Vec<DMatrix<f64>> = configurations
        .par_chunks(CHUNK)
        .map(|chunk| {
            let obs: Vec<Observation> = chunk.iter().map(|q| observation(markers, q)).collect();
            linearize(estimate, setup, &obs, unknowns, None).jacobian
        })
        .collect();
    let mut out = DMatrix::zeros(configurations.len() * r, p);
    let mut row = 0;
    for part in parts {
        out.rows_mut(row, part.nrows()).copy_from(&part);
        row += part.nrows();
    }
    out
}

impl Candidates {
    /// The information of `candidates` (joint configurations) about
    /// `unknowns` of the identification at `estimate` (nominal model and
    /// frame guess), for data of `setup`; `validation` are random
    /// configurations in the working range, for the I-criterion.
    pub fn new(
        estimate: &Estimate,
        setup: &MeasurementSetup,
        unknowns: &[Unknown],
        expected: &ExpectedSize,
        candidates: &[Vec<f64>],
        validation: &[Vec<f64>],
    ) -> Candidates {
        let sizes = expected.sizes(unknowns);
        let weighted = weighted_rows(estimate, setup, unknowns, candidates);
        let r = r_factor(&weighted);
        let mut scaled = weighted;
        for (j, &e) in sizes.iter().enumerate() {
            scaled.column_mut(j).scale_mut(e);
        }
        let position = MeasurementSetup {
            kind: MeasurementKind::Position,
            noise: Noise {
                position_m: setup.noise.position_m,
                orientation_rad: setup.noise.orientation_rad,
            },
        };
        let validation_r = r_factor(&weighted_rows(estimate, setup, unknowns, validation));
        let mut v = weighted_rows(estimate, &position, unknowns, validation);
        for (j, &e) in sizes.iter().enumerate() {
            v.column_mut(j).scale_mut(e);
        }
        let readings = (validation.len() * estimate.frames.markers.len()).max(1);
        let mean_validation = v.tr_mul(&v) / readings as f64;
        Candidates {
            unknowns: unknowns.to_vec(),
            sizes,
            rows_per_pose: setup.kind.equations() * estimate.frames.markers.len(),
            count: candidates.len(),
            scaled,
            r,
            validation_r,
            validation_count: validation.len(),
            mean_validation,
            position_noise_m: setup.noise.position_m,
            prior: vec![0.0; unknowns.len()],
        }
    }

    /// The same candidates planned for the posterior under prior σ
    /// `sigmas` (m, rad; one per unknown, `None`: no prior), see the module
    /// documentation.
    pub fn with_prior(mut self, sigmas: &[Option<f64>]) -> Candidates {
        self.prior = self
            .sizes
            .iter()
            .zip(sigmas)
            .map(|(e, s)| s.map_or(0.0, |t| (e / t).powi(2)))
            .collect();
        self
    }

    /// Whether the candidates are planned under a prior.
    pub fn has_prior(&self) -> bool {
        self.prior.iter().any(|&p| p > 0.0)
    }

    /// The rank analysis of `poses` poses of the candidates' mean
    /// information (their R factor scaled by √(K/N)): what a campaign of
    /// that size from them can identify.
    pub fn identifiability(&self, poses: usize, rank_tolerance: f64) -> Identifiability {
        let f = (poses as f64 / self.count.max(1) as f64).sqrt();
        analyze(&(&self.r * f), &self.sizes, rank_tolerance)
    }

    /// The same analysis for `poses` random poses of the working range
    /// (the validation configurations): what the candidates could identify
    /// if they spanned it.
    pub fn working_range_identifiability(
        &self,
        poses: usize,
        rank_tolerance: f64,
    ) -> Identifiability {
        let f = (poses as f64 / self.validation_count.max(1) as f64).sqrt();
        analyze(&(&self.validation_r * f), &self.sizes, rank_tolerance)
    }

    /// The design problem of `poses` poses over the unknowns that many
    /// poses of these candidates can identify.
    pub fn design(&self, poses: usize, rank_tolerance: f64) -> Result<Design, DesignError> {
        let identifiability = self.identifiability(poses, rank_tolerance);
        let cols = identifiability.identifiable.clone();
        if cols.is_empty() {
            return Err(DesignError::NothingIdentifiable);
        }
        if poses > self.count {
            return Err(DesignError::TooFewCandidates {
                poses,
                candidates: self.count,
            });
        }
        let r = self.rows_per_pose;
        if poses * r < cols.len() {
            return Err(DesignError::TooFewPoses {
                poses,
                equations: poses * r,
                unknowns: cols.len(),
                needed: cols.len().div_ceil(r),
            });
        }
        let a = DMatrix::from_fn(self.scaled.nrows(), cols.len(), |i, k| {
            self.scaled[(i, cols[k])]
        });
        let mean_validation = DMatrix::from_fn(cols.len(), cols.len(), |i, j| {
            self.mean_validation[(cols[i], cols[j])]
        });
        Ok(Design {
            prior: cols.iter().map(|&j| self.prior[j]).collect(),
            unknowns: cols.iter().map(|&j| self.unknowns[j]).collect(),
            sizes: cols.iter().map(|&j| self.sizes[j]).collect(),
            columns: cols,
            identifiability,
            poses,
            r,
            a,
            mean_validation,
            position_noise_m: self.position_noise_m,
            rank_tolerance,
        })
    }
}

/// Choosing `poses` of the candidates for the identifiable unknowns.
#[derive(Clone, Debug)]
pub struct Design {
    /// The identifiable unknowns the criteria are over.
    pub unknowns: Vec<Unknown>,
    /// Their expected sizes, m or rad.
    pub sizes: Vec<f64>,
    /// Their indices in [`Candidates::unknowns`].
    pub columns: Vec<usize>,
    /// The rank analysis that chose them.
    pub identifiability: Identifiability,
    /// Poses to choose (K).
    pub poses: usize,
    r: usize,
    a: DMatrix<f64>,
    mean_validation: DMatrix<f64>,
    position_noise_m: f64,
    rank_tolerance: f64,
    /// The prior's precision of each scaled unknown (0: no prior).
    prior: Vec<f64>,
}

/// The criteria of one set of poses.
#[derive(Clone, Debug, PartialEq)]
pub struct Criteria {
    /// ln det M (−∞ when singular).
    pub log_det: f64,
    /// Singular values of the stacked scaled Jacobian, largest first.
    pub singular_values: Vec<f64>,
    /// Numerical rank (pivots above the rank tolerance and 0.1 σ).
    pub rank: usize,
    /// O1 to O5 (see the module's header).
    pub o: [f64; 5],
    /// Predicted σ of each unknown at the declared noise (m or rad);
    /// `None` when M is singular.
    pub sigma: Option<Vec<f64>>,
    /// Predicted validation RMS (m): the model error alone, at the declared
    /// noise, on fresh random poses; `None` when M is singular.
    pub predicted_rms_m: Option<f64>,
}

/// A chosen set and how it was reached.
#[derive(Clone, Debug, PartialEq)]
pub struct Selection {
    /// Candidate indices, in the order chosen.
    pub chosen: Vec<usize>,
    /// ln det of the greedy start (the floor of the refinement).
    pub greedy_log_det: f64,
    /// Swaps made by the D exchange.
    pub d_swaps: usize,
    /// Swaps made by the I refinement.
    pub i_swaps: usize,
    /// Exchange passes (D and I).
    pub passes: usize,
}

impl Design {
    /// The number of candidates.
    pub fn candidates(&self) -> usize {
        self.a.nrows() / self.r
    }

    fn ridge(&self) -> f64 {
        let n = self.candidates().max(1) as f64;
        let mean_trace = (0..self.a.ncols())
            .map(|j| self.a.column(j).norm_squared())
            .sum::<f64>()
            / n
            / self.a.ncols() as f64;
        RIDGE * mean_trace.max(f64::MIN_POSITIVE)
    }

    /// Greedy selection alone: from the ridge, add the pose with the
    /// largest ln det(I + A_i M⁻¹ A_iᵀ) until there are K.
    pub fn greedy(&self) -> Vec<usize> {
        let Some(mut s) = State::new(self, Vec::new(), self.ridge()) else {
            return Vec::new();
        };
        let r = self.r;
        let mut buf = vec![0.0; r * r];
        while s.chosen.len() < self.poses {
            let mut best: Option<(usize, f64)> = None;
            for i in 0..self.candidates() {
                if s.in_set[i] {
                    continue;
                }
                block_into(&s.g, r, i, &mut buf);
                for k in 0..r {
                    buf[k * r + k] += 1.0;
                }
                if let Some(gain) = cholesky(&mut buf, r) {
                    if best.is_none_or(|(_, g)| gain > g) {
                        best = Some((i, gain));
                    }
                }
            }
            let Some((i, _)) = best else { break };
            if s.update(&[(i, 1.0)]).is_none() {
                break;
            }
            s.chosen.push(i);
        }
        s.chosen
    }

    /// The whole selection: greedy, DETMAX exchange, I refinement.
    pub fn select(&self) -> Selection {
        self.selection(true)
    }

    /// Greedy start and DETMAX exchange alone: the D-optimal set, without
    /// the I refinement (for comparison).
    pub fn d_optimal(&self) -> Selection {
        self.selection(false)
    }

    /// The criteria of `set` (candidate indices), computed from scratch.
    pub fn evaluate(&self, set: &[usize]) -> Criteria {
        let p = self.a.ncols();
        // Under a prior, its rows √P_jj stacked under the poses'.
        let s = {
            let poses = stack(&self.a, self.r, set);
            let prior: Vec<usize> = (0..p).filter(|&j| self.prior[j] > 0.0).collect();
            let rows = poses.nrows();
            let mut s = poses.resize_vertically(rows + prior.len(), 0.0);
            for (k, &j) in prior.iter().enumerate() {
                s[(rows + k, j)] = self.prior[j].sqrt();
            }
            s
        };
        // The SVD S = U·Σ·Vᵀ of the stacked rows gives everything without
        // forming SᵀS: C = V·Σ⁻²·Vᵀ, so C_jj = Σ_k V_jk²/σ_k² and
        // trace(C·M̄) = Σ_k v_kᵀM̄v_k / σ_k².
        let svd = (s.nrows() >= p).then(|| s.svd(false, true));
        let mut pairs: Vec<(f64, Option<DVector<f64>>)> = match &svd {
            Some(svd) => match &svd.v_t {
                Some(vt) => (0..p)
                    .map(|k| (svd.singular_values[k], Some(vt.row(k).transpose())))
                    .collect(),
                None => Vec::new(),
            },
            None => Vec::new(),
        };
        pairs.sort_by(|a, b| b.0.total_cmp(&a.0));
        let mut sv: Vec<f64> = pairs.iter().map(|(v, _)| *v).collect();
        sv.resize(p, 0.0);
        let largest = sv.first().copied().unwrap_or(0.0);
        let rank = sv
            .iter()
            .filter(|&&v| v > self.rank_tolerance * largest && v >= MIN_SIGNAL)
            .count();
        let smallest = sv.last().copied().unwrap_or(0.0);
        // Singular: a direction the set does not see at all (to rounding).
        let regular = largest > 0.0 && smallest > 1e-14 * largest;
        let l = p as f64;
        let log_det = if regular {
            2.0 * sv.iter().map(|v| v.ln()).sum::<f64>()
        } else {
            f64::NEG_INFINITY
        };
        let geometric = (log_det / (2.0 * l)).exp();
        let ratio = |num: f64| if largest > 0.0 { num / largest } else { 0.0 };
        let o = [
            geometric / (set.len().max(1) as f64).sqrt(),
            ratio(smallest),
            smallest,
            ratio(smallest * smallest),
            if regular {
                1.0 / sv.iter().map(|v| 1.0 / v).sum::<f64>()
            } else {
                0.0
            },
        ];
        let (sigma, predicted_rms_m) = if regular {
            let mut var = vec![0.0; p];
            let mut trace = 0.0;
            for (value, v) in &pairs {
                let Some(v) = v else { continue };
                let w = 1.0 / (value * value);
                for (j, x) in v.iter().enumerate() {
                    var[j] += w * x * x;
                }
                trace += w * (v.transpose() * &self.mean_validation * v)[(0, 0)];
            }
            let sigma = var
                .iter()
                .zip(&self.sizes)
                .map(|(v, e)| v.sqrt() * e)
                .collect();
            (
                Some(sigma),
                Some(self.position_noise_m * trace.max(0.0).sqrt()),
            )
        } else {
            (None, None)
        };
        Criteria {
            log_det,
            singular_values: sv,
            rank,
            o,
            sigma,
            predicted_rms_m,
        }
    }

    /// `count` random sets of `size` distinct candidates (seeded).
    pub fn random_sets(&self, size: usize, count: usize, seed: u64) -> Vec<Vec<usize>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let n = self.candidates();
        (0..count)
            .map(|_| sample(&mut rng, n, size.min(n)).into_vec())
            .collect()
    }
}

/// The median of `values` (NaN-free), `None` when empty.
pub fn median(values: &mut [f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    let n = values.len();
    Some(if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    })
}

#[cfg(test)]
mod tests {
    use super::exchange::{blocks, lu_solve, SwapScratch};
    use super::*;
    use crate::measurement::Frames;
    use crate::simulate::random_configuration;
    use robocal_model::{reference, Param, RowParam};

    /// A design over the rows `rows` (r = 1 each) with M̄ = I and σ_p = 1.
    fn toy(rows: &[[f64; 2]], poses: usize) -> Design {
        let a = DMatrix::from_fn(rows.len(), 2, |i, j| rows[i][j]);
        Design {
            unknowns: vec![
                Unknown::Model(Param::Row(0, RowParam::A)),
                Unknown::Model(Param::Row(1, RowParam::A)),
            ],
            sizes: vec![1.0, 1.0],
            columns: vec![0, 1],
            identifiability: Identifiability {
                identifiable: vec![0, 1],
                unidentified: Vec::new(),
                rank: 2,
                condition_number: 1.0,
                singular_values: vec![3.0, 2.0],
            },
            poses,
            r: 1,
            a,
            mean_validation: DMatrix::identity(2, 2),
            position_noise_m: 1.0,
            rank_tolerance: 1e-6,
            prior: vec![0.0; 2],
        }
    }

    /// Under a prior the criteria are the posterior's: σ_j =
    /// e_j·√((AᵀA + P)⁻¹)_jj and ln det(AᵀA + P), against the normal
    /// equations formed by hand (a second formula, harmless at this size).
    #[test]
    fn a_prior_adds_its_precision_to_the_information() {
        let rows = [[3.0, 0.0], [0.0, 2.0], [1.0, 1.0]];
        let mut d = toy(&rows, 2);
        d.prior = vec![0.5, 0.0];
        let set = [0, 2];
        let c = d.evaluate(&set);
        let a = DMatrix::from_fn(2, 2, |i, j| rows[set[i]][j]);
        let mut m = a.transpose() * &a;
        m[(0, 0)] += 0.5;
        let inv = m.clone().try_inverse().unwrap();
        let sigma = c.sigma.unwrap();
        for j in 0..2 {
            assert!((sigma[j] - inv[(j, j)].sqrt()).abs() < 1e-12, "{j}");
        }
        assert!((c.log_det - m.determinant().ln()).abs() < 1e-12);
        // The exchange sees the same: its chosen set's ln det is the
        // posterior's, and no single swap improves it.
        let sel = d.select();
        let best = d.evaluate(&sel.chosen).log_det;
        for other in [[0, 1], [0, 2], [1, 2]] {
            assert!(d.evaluate(&other).log_det <= best + 1e-12, "{other:?}");
        }
    }

    /// The indices and criteria of a set with known singular values 3 and
    /// 2 (closed forms), and the D-optimal pair of three candidates by
    /// enumeration: det 36 for {0, 1}, 9 for {0, 2}, 4 for {1, 2}.
    #[test]
    fn criteria_match_their_closed_forms_and_the_best_pair_is_found() {
        let d = toy(&[[3.0, 0.0], [0.0, 2.0], [1.0, 1.0]], 2);
        let c = d.evaluate(&[0, 1]);
        assert!((c.log_det - 36f64.ln()).abs() < 1e-12);
        let expected = [6f64.sqrt() / 2f64.sqrt(), 2.0 / 3.0, 2.0, 4.0 / 3.0, 1.2];
        for (k, (got, want)) in c.o.iter().zip(expected).enumerate() {
            assert!((got - want).abs() < 1e-12, "O{}: {got} vs {want}", k + 1);
        }
        let rms = c.predicted_rms_m.unwrap();
        assert!((rms - (1.0f64 / 9.0 + 0.25).sqrt()).abs() < 1e-12);
        let sigma = c.sigma.unwrap();
        assert!((sigma[0] - 1.0 / 3.0).abs() < 1e-12 && (sigma[1] - 0.5).abs() < 1e-12);
        let mut chosen = d.select().chosen;
        chosen.sort_unstable();
        assert_eq!(chosen, [0, 1]);
        assert_eq!(d.evaluate(&[1, 2]).rank, 2);
        assert_eq!(d.evaluate(&[0]).log_det, f64::NEG_INFINITY);
    }

    /// PUMA 560, the paper's 12 parameters, an off-axis point, 400 random
    /// candidates.
    fn puma(poses: usize) -> Design {
        let model = reference::puma560();
        let setup = MeasurementSetup {
            kind: MeasurementKind::Position,
            noise: Noise {
                position_m: 1e-5,
                orientation_rad: 1.0,
            },
        };
        let estimate = Estimate {
            model: model.clone(),
            frames: Frames::single_point(nalgebra::Vector3::new(0.05, 0.0, 0.1)),
        };
        let unknowns: Vec<Unknown> = (0..6)
            .flat_map(|i| [RowParam::Theta, RowParam::A].map(|p| Unknown::Model(Param::Row(i, p))))
            .collect();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut draw = |n: usize| -> Vec<Vec<f64>> {
            (0..n)
                .map(|_| random_configuration(&model, &mut rng))
                .collect()
        };
        let (candidates, validation) = (draw(400), draw(300));
        Candidates::new(
            &estimate,
            &setup,
            &unknowns,
            &ExpectedSize::default(),
            &candidates,
            &validation,
        )
        .design(poses, 1e-6)
        .unwrap()
    }

    /// The rank-one (Woodbury) updates against the information recomputed
    /// from scratch (a second formula): after greedy additions and after a
    /// swap, ln det and every candidate's G block; and a swap's predicted
    /// changes of ln det and of trace(M⁻¹M̄) against the two sets' values.
    #[test]
    fn updates_agree_with_recomputation() {
        let d = puma(15);
        let greedy = d.greedy();
        assert_eq!(greedy.len(), 15);
        let mut s = State::new(&d, Vec::new(), d.ridge()).unwrap();
        for &i in &greedy {
            s.update(&[(i, 1.0)]).unwrap();
            s.chosen.push(i);
        }
        let fresh = State::new(&d, greedy.clone(), d.ridge()).unwrap();
        assert!((s.log_det - fresh.log_det).abs() < 1e-8 * fresh.log_det.abs());
        // From M = δ·I the updates cancel ~1/RIDGE = 10⁶ (the condition
        // number of the start) down to O(1): they keep about ε/RIDGE
        // relative accuracy, enough to choose by (the exchange then
        // recomputes without the ridge, checked to 1e-9 below).
        let err = (&s.g - &fresh.g).amax() / fresh.g.amax();
        assert!(err < 1e3 * f64::EPSILON / RIDGE, "{err:e}");
        let mut exact = State::new(&d, greedy.clone(), 0.0).unwrap();
        assert!((exact.log_det - d.evaluate(&greedy).log_det).abs() < 1e-9 * exact.log_det.abs());
        // Swap the first chosen pose for a candidate outside the set.
        let (o, i) = (
            greedy[0],
            (0..d.candidates()).find(|c| !greedy.contains(c)).unwrap(),
        );
        let r = d.r;
        let ao = d.a.rows(o * r, r).transpose();
        let xs = &d.a * (&exact.minv * &ao);
        let h = &exact.minv * &d.mean_validation * &exact.minv;
        let hb = blocks(&d.a, r, &(&d.a * &h));
        let hx = &d.a * (&h * &ao);
        let mut b = vec![vec![0.0; r * r]; 6];
        block_into(&exact.g, r, i, &mut b[0]);
        block_into(&xs, r, i, &mut b[1]);
        block_into(&xs, r, o, &mut b[2]);
        block_into(&hb, r, i, &mut b[3]);
        block_into(&hx, r, i, &mut b[4]);
        block_into(&hx, r, o, &mut b[5]);
        let (dl, dt) = SwapScratch::new(r)
            .evaluate(r, &b[0], &b[1], &b[2], Some((&b[3], &b[4], &b[5])))
            .unwrap();
        let mut swapped = greedy.clone();
        swapped[0] = i;
        let before = d.evaluate(&greedy);
        let after = d.evaluate(&swapped);
        assert!((before.log_det + dl - after.log_det).abs() < 1e-9 * after.log_det.abs());
        let trace = |c: &Criteria| (c.predicted_rms_m.unwrap() / d.position_noise_m).powi(2);
        assert!((trace(&before) + dt - trace(&after)).abs() < 1e-9 * trace(&after));
        exact.track_h = true;
        exact.refresh().unwrap();
        exact.update(&[(i, 1.0), (o, -1.0)]).unwrap();
        assert!((exact.log_det - after.log_det).abs() < 1e-9 * after.log_det.abs());
        let mut fresh = State::new(&d, swapped, 0.0).unwrap();
        fresh.track_h = true;
        fresh.refresh().unwrap();
        for (name, updated, recomputed) in [("G", &exact.g, &fresh.g), ("H", &exact.hb, &fresh.hb)]
        {
            let err = (updated - recomputed).amax() / recomputed.amax();
            assert!(err < 1e-9, "{name} blocks after a swap: {err:e}");
        }
        assert!((exact.trace - trace(&after)).abs() < 1e-9 * trace(&after));
    }

    /// The exchange never ends below its greedy start nor below the best
    /// of 100 random sets; the I refinement lowers the predicted error of
    /// the D-optimal set, trading ln det for it no lower than greedy's.
    #[test]
    fn the_selection_beats_greedy_and_random_sets() {
        let d = puma(15);
        let sel = d.select();
        let planned = d.evaluate(&sel.chosen);
        assert_eq!(planned.rank, 12, "all 12 of the paper's parameters");
        let greedy = d.evaluate(&d.greedy());
        assert!(planned.log_det >= greedy.log_det);
        assert!((sel.greedy_log_det - greedy.log_det).abs() < 1e-9);
        let best = d
            .random_sets(15, 100, 3)
            .iter()
            .map(|s| d.evaluate(s).log_det)
            .fold(f64::NEG_INFINITY, f64::max);
        assert!(planned.log_det > best, "{} vs {best}", planned.log_det);
        let d_optimal = d.evaluate(&d.d_optimal().chosen);
        assert!(planned.predicted_rms_m.unwrap() <= d_optimal.predicted_rms_m.unwrap());
        assert!(
            planned.log_det >= greedy.log_det,
            "the floor of the refinement"
        );
        let mut unique = sel.chosen.clone();
        unique.sort_unstable();
        unique.dedup();
        assert_eq!(unique.len(), 15, "distinct poses");
    }

    #[test]
    fn the_small_factorisations_agree_with_nalgebra() {
        let a = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0]);
        let mut buf: Vec<f64> = a.transpose().as_slice().to_vec();
        let ld = cholesky(&mut buf, 3).unwrap();
        assert!((ld - a.determinant().ln()).abs() < 1e-12);
        let t = DMatrix::from_row_slice(3, 3, &[0.0, 2.0, 1.0, 1.0, -1.0, 0.5, 3.0, 0.2, -2.0]);
        let b = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 1.0, 2.0, -1.0]);
        let mut tb: Vec<f64> = t.transpose().as_slice().to_vec();
        let mut bb: Vec<f64> = b.transpose().as_slice().to_vec();
        let (ld, sign) = lu_solve(&mut tb, 3, &mut bb, 2).unwrap();
        let det = t.determinant();
        assert!((ld - det.abs().ln()).abs() < 1e-12 && sign == det.signum());
        let x = t.try_inverse().unwrap() * b;
        for i in 0..3 {
            for j in 0..2 {
                assert!((bb[i * 2 + j] - x[(i, j)]).abs() < 1e-12);
            }
        }
    }
}
