//! Data that cannot calibrate what was asked, named by their true cause
//! before any frame is registered or model chosen, so that every frames
//! and model-selection setting gives the same message: poses that are all
//! one configuration, a measured point that never moves, too few distinct
//! configurations for the parameters. And the count of distinct measured
//! points behind an estimated frame, for a warning.

use std::collections::HashSet;

use nalgebra::{Matrix3, Vector3};

use super::IdentifyError;
use crate::measurement::{MeasurementSetup, Observation};

/// Readings within this many σ·√2 (σ the declared noise per coordinate,
/// √2 for two noisy readings) of their marker's first count as one point:
/// two readings of one point differ by more with probability about 1e-11.
const SAME_POINT_SIGMAS: f64 = 10.0;

/// Joint values closer than this (relative) are one configuration.
const SAME_JOINTS: f64 = 1e-12;

/// Whether two joint vectors are one configuration.
fn same_joints(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| (x - y).abs() <= SAME_JOINTS * (1.0 + y.abs()))
}

/// Distinct joint configurations among `data`, counted up to `cap` (the
/// count stops there: only "fewer than cap" matters), with their readings.
fn distinct_configurations(data: &[Observation], cap: usize) -> (usize, usize) {
    let mut seen: HashSet<Vec<i64>> = HashSet::new();
    let mut readings = 0;
    let mut kept: Vec<&[f64]> = Vec::new();
    for o in data {
        // Quantised (1e-9) for the hash; values closer than that but on
        // either side of a grid line are caught by the comparison with the
        // few kept so far (at most `cap`), at [`SAME_JOINTS`].
        let key: Vec<i64> = o.q.iter().map(|v| (v * 1e9).round() as i64).collect();
        if seen.contains(&key) || kept.iter().any(|k| same_joints(k, &o.q)) {
            continue;
        }
        seen.insert(key);
        kept.push(&o.q);
        readings += o.readings.len();
        if kept.len() >= cap {
            break;
        }
    }
    (kept.len(), readings)
}

/// The first reason `data` cannot identify `unknowns` unknowns, whatever
/// the frames and model-selection settings: [`IdentifyError::IdenticalPoses`],
/// [`IdentifyError::SamePoint`] or [`IdentifyError::TooFewDistinct`].
pub fn check(
    setup: &MeasurementSetup,
    data: &[Observation],
    unknowns: usize,
) -> Result<(), IdentifyError> {
    let poses = data.len();
    if poses < 2 {
        return Ok(());
    }
    let per_reading = setup.kind.equations().max(1);
    // Distinct configurations with one equation to spare: repeats only
    // average the noise, so without a spare equation among the distinct
    // ones nothing checks the model (and their residual degrees of freedom
    // would be counted from the repeats). The unknowns are the complete
    // model's, whatever the model selection: the configuration asks for
    // them, and the message must not depend on that setting.
    let per_pose = data
        .iter()
        .map(|o| o.readings.len())
        .max()
        .unwrap_or(1)
        .max(1);
    let cap = (unknowns / per_reading + 1).max(2);
    let (distinct, readings) = distinct_configurations(data, cap + 1);
    if distinct == 1 {
        return Err(IdentifyError::IdenticalPoses { poses });
    }
    if let Some(spread_m) = one_point(setup, data) {
        return Err(IdentifyError::SamePoint {
            readings: data.iter().map(|o| o.readings.len()).sum(),
            spread_m,
        });
    }
    if distinct < poses && readings * per_reading <= unknowns {
        return Err(IdentifyError::TooFewDistinct {
            poses,
            distinct,
            parameters: unknowns,
            needed: (unknowns / (per_reading * per_pose) + 1).max(2),
        });
    }
    Ok(())
}

/// A marker's first reading: position and orientation.
type First = (Vector3<f64>, Option<nalgebra::UnitQuaternion<f64>>);

/// Whether `data` hold one configuration only, or readings of one point
/// only (position σ `position_sigma_m`): the data [`check`] refuses, which
/// earlier plausibility checks (units, spread) leave to it, so that its
/// message names the cause.
pub fn motionless(data: &[Observation], position_sigma_m: f64) -> bool {
    let setup = MeasurementSetup {
        kind: crate::measurement::MeasurementKind::Position,
        noise: crate::measurement::Noise {
            position_m: position_sigma_m,
            orientation_rad: 0.0,
        },
    };
    data.len() >= 2
        && (distinct_configurations(data, 2).0 == 1 || one_point(&setup, data).is_some())
}

/// The largest distance (m) of any reading from its marker's first, when
/// every marker's readings sit within [`SAME_POINT_SIGMAS`] of one point
/// (pose data: and the orientations within as many σ of theirs); `None` as
/// soon as one reading is farther.
fn one_point(setup: &MeasurementSetup, data: &[Observation]) -> Option<f64> {
    let radius = SAME_POINT_SIGMAS * std::f64::consts::SQRT_2 * setup.noise.position_m;
    let turn = SAME_POINT_SIGMAS * std::f64::consts::SQRT_2 * setup.noise.orientation_rad;
    let mut first: Vec<Option<First>> = Vec::new();
    let mut spread: f64 = 0.0;
    for o in data {
        for r in &o.readings {
            if first.len() <= r.marker {
                first.resize(r.marker + 1, None);
            }
            match &first[r.marker] {
                None => first[r.marker] = Some((r.position, r.orientation)),
                Some((p, q)) => {
                    let d = (r.position - p).norm();
                    if d > radius {
                        return None;
                    }
                    if let (Some(a), Some(b)) = (q, r.orientation) {
                        if a.angle_to(&b) > turn {
                            return None;
                        }
                    }
                    spread = spread.max(d);
                }
            }
        }
    }
    Some(spread)
}

/// The measured points behind an estimated frame: how many distinct points
/// (readings within [`SAME_POINT_SIGMAS`] σ of one another count once),
/// counted up to `cap`, and whether they lie on one line (the frame's
/// rotation about it is then fixed by nothing but the noise).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointSpread {
    /// Distinct points (at most the cap).
    pub distinct: usize,
    /// Whether they lie on one line, within the same tolerance.
    pub collinear: bool,
}

/// [`PointSpread`] of the readings of `batches`.
pub fn point_spread(
    setup: &MeasurementSetup,
    batches: &[Vec<Observation>],
    cap: usize,
) -> PointSpread {
    let radius = SAME_POINT_SIGMAS * std::f64::consts::SQRT_2 * setup.noise.position_m;
    let mut points: Vec<Vector3<f64>> = Vec::new();
    let mut all = Vector3::zeros();
    let mut second = Matrix3::zeros();
    let mut n = 0.0;
    for r in batches.iter().flatten().flat_map(|o| &o.readings) {
        all += r.position;
        second += r.position * r.position.transpose();
        n += 1.0;
        if points.len() < cap && points.iter().all(|p| (p - r.position).norm() > radius) {
            points.push(r.position);
        }
    }
    if n < 1.0 {
        return PointSpread {
            distinct: 0,
            collinear: true,
        };
    }
    let mean = all / n;
    let covariance = second / n - mean * mean.transpose();
    let mut spreads: Vec<f64> = covariance
        .symmetric_eigenvalues()
        .iter()
        .map(|v| v.max(0.0).sqrt())
        .collect();
    spreads.sort_by(f64::total_cmp);
    // The second-largest spread: zero on a line, beyond the noise off it.
    let collinear = spreads[1] <= SAME_POINT_SIGMAS * setup.noise.position_m;
    PointSpread {
        distinct: points.len(),
        collinear,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measurement::{MeasurementKind, Noise};

    fn setup() -> MeasurementSetup {
        MeasurementSetup {
            kind: MeasurementKind::Position,
            noise: Noise {
                position_m: 1e-5,
                orientation_rad: 1e-4,
            },
        }
    }

    fn at(q: f64, p: [f64; 3]) -> Observation {
        Observation::single(vec![q, 0.0], Vector3::from(p), None)
    }

    /// Points on a line are collinear, one off it by 10 mm is not; points
    /// 1 µm apart (under the 10σ of 10 µm noise) count once.
    #[test]
    fn distinct_points_and_lines() {
        let line: Vec<Observation> = (0..5)
            .map(|i| at(i as f64, [0.1 * i as f64, 0.0, 0.0]))
            .collect();
        let s = point_spread(&setup(), std::slice::from_ref(&line), 4);
        assert_eq!((s.distinct, s.collinear), (4, true));
        let mut off = line;
        off.push(at(9.0, [0.2, 0.01, 0.0]));
        assert!(!point_spread(&setup(), &[off], 10).collinear);
        let close: Vec<Observation> = (0..5)
            .map(|i| at(i as f64, [1e-6 * i as f64, 0.0, 0.0]))
            .collect();
        assert_eq!(
            point_spread(&setup(), std::slice::from_ref(&close), 4).distinct,
            1
        );
        assert!(matches!(
            check(&setup(), &close, 2),
            Err(IdentifyError::SamePoint { readings: 5, .. })
        ));
        assert!(motionless(&close, 1e-5));
    }

    /// Two configurations repeated: 6 equations leave none to spare for 6
    /// unknowns, and suffice for 5.
    #[test]
    fn repeated_configurations_are_counted_once() {
        let data: Vec<Observation> = (0..10)
            .map(|i| at((i % 2) as f64, [0.1 * (i % 2) as f64, 0.0, 0.0]))
            .collect();
        assert!(matches!(
            check(&setup(), &data, 6),
            Err(IdentifyError::TooFewDistinct {
                distinct: 2,
                needed: 3,
                ..
            })
        ));
        assert!(check(&setup(), &data, 5).is_ok());
        let same = vec![at(0.5, [0.0; 3]); 3];
        assert!(matches!(
            check(&setup(), &same, 1),
            Err(IdentifyError::IdenticalPoses { poses: 3 })
        ));
    }
}
