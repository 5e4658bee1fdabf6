//! Uncertainty of predicted positions.
//!
//! With C the covariance of the estimated parameters and J_k (3 × p) the
//! Jacobian of reading k's predicted marker position with respect to them,
//! the predicted position's covariance is J_k·C·J_kᵀ and its trace the
//! expected squared 3-D error the estimate's uncertainty causes there.
//! Each trace is Σ_rows (J_r·C)·J_rᵀ, O(p²) a row: the m × m matrix J·C·Jᵀ
//! is never formed.

use crate::identify::{Calibration, Covariance};
use crate::measurement::{MeasurementKind, MeasurementSetup, Noise, Observation};
use crate::problem::Estimate;
use std::ops::Range;

use nalgebra::DMatrix;
use rayon::prelude::*;

use crate::problem::{blocks, rows, Linearizer};

/// trace(J_k·C·J_kᵀ) (m²) for every reading k of `data`, observation by
/// observation, in the frame the calibration's estimate predicts in; `None`
/// when the calibration has no covariance (no redundancy).
pub fn position_variances(cal: &Calibration, data: &[Observation]) -> Option<Vec<f64>> {
    let c = cal.covariance.as_ref()?;
    Some(traces(&cal.estimate, c, data, MeasurementKind::Position, 0))
}

/// The same for the orientation of each reading's marker frame (rad²): the
/// trace of the covariance of its small rotation.
pub fn orientation_variances(cal: &Calibration, data: &[Observation]) -> Option<Vec<f64>> {
    let c = cal.covariance.as_ref()?;
    Some(traces(&cal.estimate, c, data, MeasurementKind::Pose, 3))
}

/// [`position_variances`] (`orientation` false) or
/// [`orientation_variances`] at `estimate`, with covariance `covariance` of
/// its unknowns (a calibration read back from its report).
pub fn variances_at(
    estimate: &Estimate,
    covariance: &Covariance,
    data: &[Observation],
    orientation: bool,
) -> Vec<f64> {
    if orientation {
        traces(estimate, covariance, data, MeasurementKind::Pose, 3)
    } else {
        traces(estimate, covariance, data, MeasurementKind::Position, 0)
    }
}

/// trace of the 3 × 3 block of J·C·Jᵀ at rows `offset..offset + 3` of each
/// reading (of 3 rows for position, 6 for pose).
fn traces(
    estimate: &Estimate,
    covariance: &Covariance,
    data: &[Observation],
    kind: MeasurementKind,
    offset: usize,
) -> Vec<f64> {
    let unknowns = &covariance.unknowns;
    // Unit noise: the Jacobian rows are then plain ∂p/∂ζ and ∂r/∂ζ.
    let setup = MeasurementSetup {
        kind,
        noise: Noise {
            position_m: 1.0,
            orientation_rad: 1.0,
        },
    };
    let lin = Linearizer::new(estimate, &setup, unknowns);
    let d = kind.equations();
    let p = unknowns.len();
    // Block by block of rows (in parallel; each trace is its own sum, so
    // the result does not depend on the threads).
    let block = |range: &Range<usize>| {
        let obs = &data[range.clone()];
        let mut j = DMatrix::zeros(rows(&setup, obs), p);
        lin.fill(obs, None, |i, c, v| {
            if c < p {
                j[(i, c)] = v;
            }
        });
        let jc = &j * &covariance.matrix;
        (0..j.nrows() / d)
            .map(|k| {
                let rows = d * k + offset..d * k + offset + 3;
                rows.map(|r| jc.row(r).dot(&j.row(r))).sum()
            })
            .collect::<Vec<f64>>()
    };
    let parts: Vec<Vec<f64>> = blocks(&setup, data).par_iter().map(block).collect();
    parts.concat()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::identify::{identify, IdentifyOptions};
    use crate::measurement::Frames;
    use crate::problem::{linearize, Estimate, Problem, Unknown};
    use crate::simulate::{simulate, SimulationSpec};
    use nalgebra::Vector3;
    use robocal_model::{reference, Param, RowParam};

    /// Against the full matrix J·C·Jᵀ formed explicitly (a second formula,
    /// fine at this size).
    #[test]
    fn traces_match_the_full_product() {
        let nominal = reference::puma560();
        let setup = MeasurementSetup {
            kind: MeasurementKind::Position,
            noise: Noise {
                position_m: 1e-4,
                orientation_rad: 1.0,
            },
        };
        let frames = Frames::single_point(Vector3::new(0.05, 0.0, 0.1));
        let spec = SimulationSpec {
            deviations: vec![(Param::Row(1, RowParam::A), 1e-3)],
            random: None,
            seed: 2,
            noise_seed: None,
            batches: 1,
            poses_per_batch: 25,
            validation_poses: 7,
            outliers: None,
            configurations: Vec::new(),
        };
        let sim = simulate(&nominal, &frames, &setup, &spec);
        let unknowns: Vec<Unknown> = (0..6)
            .flat_map(|i| [RowParam::Theta, RowParam::A].map(|p| Unknown::Model(Param::Row(i, p))))
            .collect();
        let problem = Problem {
            start: Estimate {
                model: nominal,
                frames,
            },
            unknowns,
            setup,
        };
        let cal = identify(&problem, &sim.batches, &IdentifyOptions::default()).unwrap();
        let v = position_variances(&cal, &sim.validation).unwrap();
        let covariance = cal.covariance.as_ref().unwrap();
        let unit = MeasurementSetup {
            kind: MeasurementKind::Position,
            noise: Noise {
                position_m: 1.0,
                orientation_rad: 1.0,
            },
        };
        let j = linearize(
            &cal.estimate,
            &unit,
            &sim.validation,
            &covariance.unknowns,
            None,
        )
        .jacobian;
        let full = &j * &covariance.matrix * j.transpose();
        assert_eq!(v.len(), 7);
        for (k, vk) in v.iter().enumerate() {
            let t: f64 = (0..3).map(|r| full[(3 * k + r, 3 * k + r)]).sum();
            assert!((vk - t).abs() <= 1e-12 * t.abs(), "{vk} vs {t}");
            assert!(*vk > 0.0);
        }
    }
}
