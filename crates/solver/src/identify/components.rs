//! Variance components: one noise level per measured kind.
//!
//! Pose data mix two kinds of equations, positions (m) and orientations
//! (rad), each weighted by its declared σ. When one of them is declared
//! wrong (mrad written for deg, a camera's orientation trusted like a
//! tracker's), a single noise scale cannot fit both: the kind declared too
//! precise dominates the fit, and the other kind's noise is misjudged.
//! Each kind k therefore has its own noise level, estimated with its own
//! residual degrees of freedom (Förstner's variance-component estimation):
//!
//! ```text
//! σ̂_k² = ‖ê_k‖² / r_k        r_k = m_k − tr(H_kk)
//! ```
//!
//! with ê_k the kind's residuals after the step (in units of its declared
//! σ), m_k its equations and H the hat matrix of the fit's data rows (the
//! prior's rows included in its inverse, so that Σ_k tr(H_kk) = γ, the
//! effective number of parameters). Position is the reference: the
//! orientation rows are weighted by c·σ_o (c = σ̂_o/σ̂_p), iterated to the
//! fixed point on each linearisation (the prior's own fixed point inside
//! each round), so that the step, the prior, the covariance, the robust
//! loss and the evidence all weigh each kind by the noise its residuals
//! show, and the overall scale σ̂ is σ̂_p. Position data have one kind and
//! are fitted as before.
//!
//! Everything is computed on the two kinds' reduced linearisations
//! ([`Reduced`], p × p each): tr(H_kk) = ‖A_k·R⁻¹‖²_F with A_k the kind's
//! scaled rows and R the factor of all rows stacked.

use nalgebra::{DMatrix, DVector};

use crate::linalg::{least_squares, r_inverse};
use crate::measurement::{MeasurementSetup, Observation};
use crate::prior::Active;
use crate::problem::{reduce, Estimate, Reduced, Unknown};

/// A kind of measured coordinate, with its own noise level.
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    serde::Serialize,
    serde::Deserialize,
    schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum NoiseKind {
    /// Marker positions (m).
    #[default]
    Position,
    /// Marker orientations (rad), pose data.
    Orientation,
}

impl NoiseKind {
    /// `position` or `orientation`.
    pub fn as_str(self) -> &'static str {
        match self {
            NoiseKind::Position => "position",
            NoiseKind::Orientation => "orientation",
        }
    }
}

/// One kind's noise, estimated from the residuals of a fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoiseComponent {
    /// The kind.
    pub kind: NoiseKind,
    /// Its equations.
    pub equations: usize,
    /// Its residual degrees of freedom m_k − tr(H_kk).
    pub dof: f64,
    /// σ̂_k, in units of the kind's declared σ; `None` without redundancy.
    pub sigma_hat: Option<f64>,
    /// The σ its equations were weighted with, in units of the declared σ.
    pub weight: f64,
}

/// Largest ratio of the orientation's noise level to the position's
/// relative to the declared ones, either way.
const FACTOR_RANGE: f64 = 1e3;

/// The two kinds' reduced linearisations of pose data.
#[derive(Clone, Debug)]
pub(super) struct Split {
    position: Reduced,
    orientation: Reduced,
    /// Equations of each kind.
    equations: [usize; 2],
}

impl Split {
    /// The position rows and the orientation rows of `data` at `estimate`,
    /// each reduced alone (the other kind's rows weighted by zero), at
    /// the `declared` noise.
    pub(super) fn new(
        estimate: &Estimate,
        declared: &MeasurementSetup,
        data: &[Observation],
        unknowns: &[Unknown],
        weights: &[f64],
    ) -> Split {
        let mut position = declared.clone();
        position.noise.orientation_rad = f64::INFINITY;
        let mut orientation = declared.clone();
        orientation.noise.position_m = f64::INFINITY;
        let readings = |f: fn(&crate::measurement::MarkerReading) -> bool| {
            3 * data
                .iter()
                .flat_map(|o| &o.readings)
                .filter(|r| f(r))
                .count()
        };
        Split {
            position: reduce(estimate, &position, data, unknowns, Some(weights)),
            orientation: reduce(estimate, &orientation, data, unknowns, Some(weights)),
            equations: [readings(|_| true), readings(|r| r.orientation.is_some())],
        }
    }

    /// The linearisation of all rows, the orientation rows' σ `factor`
    /// times the declared.
    pub(super) fn merged(&self, factor: f64) -> Reduced {
        Reduced::merged(&self.position, &self.orientation, factor)
    }

    /// Each kind's (post-step residual sum of squares in units of its
    /// declared σ, residual degrees of freedom), fitted along `cols` with
    /// the orientation rows' σ `factor` times the declared, under `prior`.
    fn sums(
        &self,
        factor: f64,
        cols: &[usize],
        sizes: &[f64],
        prior: Option<(&Active, &[f64])>,
    ) -> [(f64, f64); 2] {
        let n = cols.len();
        let scaled = |r: &Reduced, f: f64| {
            let j = r.jacobian();
            DMatrix::from_fn(j.nrows(), n, |i, c| j[(i, cols[c])] * sizes[cols[c]] / f)
        };
        let (jp, jo) = (
            scaled(&self.position, 1.0),
            scaled(&self.orientation, factor),
        );
        let (ep, eo) = (self.position.rhs(), self.orientation.rhs() / factor);
        let pen = prior.map_or_else(Vec::new, |(p, w)| p.penalty_rows(w, cols, sizes));
        if n == 0 {
            return [
                (ep.norm_squared(), self.equations[0] as f64),
                (
                    eo.norm_squared() * factor * factor,
                    self.equations[1] as f64,
                ),
            ];
        }
        let rows = jp.nrows() + jo.nrows() + pen.len();
        let mut a = DMatrix::zeros(rows, n);
        let mut b = DVector::zeros(rows);
        a.view_mut((0, 0), jp.shape()).copy_from(&jp);
        a.view_mut((jp.nrows(), 0), jo.shape()).copy_from(&jo);
        b.rows_mut(0, ep.len()).copy_from(&ep);
        b.rows_mut(ep.len(), eo.len()).copy_from(&eo);
        let top = jp.nrows() + jo.nrows();
        for (k, &(c, v, rhs)) in pen.iter().enumerate() {
            a[(top + k, c)] = v;
            b[top + k] = rhs;
        }
        let (y, r) = least_squares(&a, &b);
        let inv = r_inverse(&r);
        let trace = |j: &DMatrix<f64>| (j * &inv).norm_squared();
        [
            (
                (ep - &jp * &y).norm_squared(),
                self.equations[0] as f64 - trace(&jp),
            ),
            (
                (eo - &jo * &y).norm_squared() * factor * factor,
                self.equations[1] as f64 - trace(&jo),
            ),
        ]
    }

    /// The orientation factor σ̂_o/σ̂_p these sums give; `None` when a kind
    /// has no redundancy or no residual.
    fn next_factor(sums: &[(f64, f64); 2]) -> Option<f64> {
        let [(rp, dp), (ro, d_o)] = *sums;
        (dp >= 0.5 && d_o >= 0.5 && rp > 0.0 && ro > 0.0).then(|| {
            ((ro / d_o) / (rp / dp))
                .sqrt()
                .clamp(1.0 / FACTOR_RANGE, FACTOR_RANGE)
        })
    }

    /// The orientation factor at the fixed point on this linearisation,
    /// from `factor`, along `cols`; the prior's noise and scales (at
    /// deviations `w`) brought to their own fixed point in each round.
    pub(super) fn settle(
        &self,
        mut factor: f64,
        cols: &[usize],
        sizes: &[f64],
        mut prior: Option<(&mut Active, &[f64])>,
    ) -> f64 {
        for _ in 0..100 {
            if let Some((p, w)) = prior.as_mut() {
                let lin = self.merged(factor);
                p.update(
                    &lin.jacobian(),
                    &lin.rhs(),
                    w,
                    cols,
                    sizes,
                    self.equations[0] + self.equations[1],
                );
            }
            let sums = self.sums(factor, cols, sizes, prior.as_ref().map(|(p, w)| (&**p, *w)));
            let Some(next) = Split::next_factor(&sums) else {
                break;
            };
            let change = (next / factor - 1.0).abs();
            factor = next;
            if change < 1e-6 {
                break;
            }
        }
        factor
    }

    /// Each kind's noise component at `factor`, fitted along `cols`.
    pub(super) fn components(
        &self,
        factor: f64,
        cols: &[usize],
        sizes: &[f64],
        prior: Option<(&Active, &[f64])>,
    ) -> Vec<NoiseComponent> {
        let sums = self.sums(factor, cols, sizes, prior);
        [NoiseKind::Position, NoiseKind::Orientation]
            .iter()
            .zip(sums)
            .zip([self.equations[0], self.equations[1]])
            .zip([1.0, factor])
            .map(
                |(((&kind, (rss, dof)), equations), weight)| NoiseComponent {
                    kind,
                    equations,
                    dof: dof.max(0.0),
                    sigma_hat: (dof >= 0.5).then(|| (rss / dof).sqrt()),
                    weight,
                },
            )
            .collect()
    }

    /// The orientation equations.
    pub(super) fn orientation_equations(&self) -> usize {
        self.equations[1]
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{Isometry3, Translation3, UnitQuaternion};
    use robocal_model::{reference, Param, RowParam};

    use super::*;
    use crate::identify::{identify, IdentifyOptions};
    use crate::measurement::{Frames, MeasurementKind, Noise};
    use crate::problem::{linearize, Problem};
    use crate::simulate::{simulate, SimulationSpec};

    fn pose(position_m: f64, orientation_rad: f64) -> MeasurementSetup {
        MeasurementSetup {
            kind: MeasurementKind::Pose,
            noise: Noise {
                position_m,
                orientation_rad,
            },
        }
    }

    /// The components against a second formula: the hat matrix
    /// H = J(JᵀJ)⁻¹Jᵀ of the full weighted Jacobian at the estimate, formed
    /// by the normal equations (harmless at this size), its trace over each
    /// kind's rows, and each kind's residuals. PUMA pose data whose
    /// orientation σ is declared 10× too small: the fixed point weighs the
    /// orientation by σ̂_o/σ̂_p and finds it about 10× its declared value.
    #[test]
    fn components_match_the_hat_matrix_and_the_fixed_point() {
        let nominal = reference::puma560();
        let frames = Frames {
            measurement_from_base: Isometry3::identity(),
            markers: vec![Isometry3::from_parts(
                Translation3::new(0.05, 0.0, 0.1),
                UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3),
            )],
        };
        let truth = pose(1e-5, 1e-4);
        let params = [
            Param::Row(1, RowParam::Theta),
            Param::Row(2, RowParam::A),
            Param::Row(3, RowParam::D),
        ];
        let spec = SimulationSpec {
            deviations: params.iter().map(|&p| (p, 1e-3)).collect(),
            random: None,
            seed: 4,
            noise_seed: None,
            batches: 1,
            poses_per_batch: 40,
            validation_poses: 0,
            outliers: None,
            configurations: Vec::new(),
        };
        let sim = simulate(&nominal, &frames, &truth, &spec);
        let problem = Problem {
            start: crate::problem::Estimate {
                model: nominal,
                frames,
            },
            unknowns: params.iter().map(|&p| Unknown::Model(p)).collect(),
            setup: pose(1e-5, 1e-5),
        };
        let cal = identify(&problem, &sim.batches, &IdentifyOptions::default()).unwrap();
        let weighted = MeasurementSetup {
            kind: MeasurementKind::Pose,
            noise: cal.weighting,
        };
        let c = cal.weighting.orientation_rad / 1e-5;
        let lin = linearize(
            &cal.estimate,
            &weighted,
            &sim.batches[0],
            &problem.unknowns,
            None,
        );
        let j = &lin.jacobian;
        let hat = j * (j.transpose() * j).try_inverse().unwrap() * j.transpose();
        let (mut trace, mut rss, mut rows) = ([0.0; 2], [0.0; 2], [0.0; 2]);
        for i in 0..j.nrows() {
            let k = (i / 3) % 2;
            trace[k] += hat[(i, i)];
            rss[k] += lin.residuals[i].powi(2);
            rows[k] += 1.0;
        }
        // Orientation residuals back in units of the declared σ.
        rss[1] *= c * c;
        for (k, kind) in [NoiseKind::Position, NoiseKind::Orientation]
            .iter()
            .enumerate()
        {
            let comp = cal.noise_of(*kind).unwrap();
            let dof = rows[k] - trace[k];
            assert!(
                (comp.dof - dof).abs() < 1e-9 * dof,
                "{kind:?}: {} against {dof}",
                comp.dof
            );
            let sigma = (rss[k] / dof).sqrt();
            let got = comp.sigma_hat.unwrap();
            assert!(
                (got / sigma - 1.0).abs() < 1e-6,
                "{kind:?}: {got} against {sigma}"
            );
        }
        let (p, o) = (
            cal.noise_of(NoiseKind::Position)
                .unwrap()
                .sigma_hat
                .unwrap(),
            cal.noise_of(NoiseKind::Orientation)
                .unwrap()
                .sigma_hat
                .unwrap(),
        );
        assert!(
            (o / p / c - 1.0).abs() < 1e-4,
            "fixed point: {o} / {p} against {c}"
        );
        assert!(o > 7.0 && o < 13.0 && (p - 1.0).abs() < 0.3, "{p}, {o}");
    }
}
