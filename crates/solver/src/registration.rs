//! Automatic starting values for the measurement frame and marker offsets,
//! so a real campaign needs no hand-entered guesses.
//!
//! With the nominal model's tip poses T_i = (R_i, t_i) and marker offsets m_k
//! (all 0 at first), alternate a few times:
//! 1. the measurement frame W from a closed-form point-set registration
//!    (Kabsch/Horn: SVD of the cross-covariance) of the predicted marker
//!    points T_i·m_k onto the measured points p_ik;
//! 2. each marker's offset from the linear least squares
//!    (W_R·R_i)·m_k ≈ p_ik − W·t_i.
//!
//! For pose markers the marker rotation is the chordal mean of
//! (W_R·R_i)ᵀ·R_meas,ik, projected onto SO(3). Gauss–Newton then refines
//! everything jointly.
//!
//! A start needs no more than a few thousand poses: of a larger campaign
//! the registration takes about [`MAX_REGISTRATION_POSES`] spread evenly
//! over it (every k-th reading of each marker), so its cost stays fixed
//! while the fit uses every pose.

use std::borrow::Cow;

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use robocal_model::{tip_pose, KinematicModel, Workspace};

use crate::measurement::{Frames, Observation};

/// The rigid transform T minimising Σ‖b_i − T·a_i‖² (needs 3 non-collinear points).
pub fn register(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> Isometry3<f64> {
    let n = a.len().min(b.len()).max(1) as f64;
    let ca = a.iter().sum::<Vector3<f64>>() / n;
    let cb = b.iter().sum::<Vector3<f64>>() / n;
    let mut h = Matrix3::zeros();
    for (p, q) in a.iter().zip(b) {
        h += (p - ca) * (q - cb).transpose();
    }
    let rotation = project_to_rotation(&h.transpose());
    let t = cb - rotation * ca;
    Isometry3::from_parts(Translation3::from(t), rotation)
}

/// The rotation closest to `m` in the Frobenius norm (SVD, det = +1).
fn project_to_rotation(m: &Matrix3<f64>) -> UnitQuaternion<f64> {
    let svd = m.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return UnitQuaternion::identity();
    };
    let mut d = Matrix3::identity();
    if (u * v_t).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(u * d * v_t))
}

/// Most poses the registration uses (see the module documentation).
pub const MAX_REGISTRATION_POSES: usize = 5000;

/// At most about [`MAX_REGISTRATION_POSES`] of `observations`, spread
/// evenly: every k-th reading of each marker (an equal share of the poses
/// for each marker seen),
/// so that no marker loses all its readings, whatever the pattern in which
/// the markers were seen. Borrowed when all are kept.
fn spread_out(observations: &[Observation], n_markers: usize) -> Cow<'_, [Observation]> {
    if observations.len() <= MAX_REGISTRATION_POSES {
        return Cow::Borrowed(observations);
    }
    let mut count = vec![0usize; n_markers];
    for r in observations.iter().flat_map(|o| &o.readings) {
        if let Some(c) = count.get_mut(r.marker) {
            *c += 1;
        }
    }
    // Each marker seen gets an equal share of the poses.
    let share = (MAX_REGISTRATION_POSES / count.iter().filter(|&&c| c > 0).count().max(1)).max(1);
    let stride: Vec<usize> = count.iter().map(|&c| c.div_ceil(share).max(1)).collect();
    let mut seen = vec![0usize; n_markers];
    let mut kept = Vec::new();
    for o in observations {
        let mut keep = false;
        for r in &o.readings {
            if let (Some(s), Some(&k)) = (seen.get_mut(r.marker), stride.get(r.marker)) {
                keep |= *s % k == 0;
                *s += 1;
            }
        }
        if keep {
            kept.push(o.clone());
        }
    }
    Cow::Owned(kept)
}

/// Starting frames for `observations` under `model`, for `n_markers`
/// markers; orientations are used when the readings have them.
pub fn initial_frames(
    model: &KinematicModel,
    observations: &[Observation],
    n_markers: usize,
) -> Frames {
    initial_frames_from(model, observations, n_markers, None)
}

/// As [`initial_frames`], but with the measurement frame given (a user's
/// guess): only the marker offsets are solved for.
pub fn initial_frames_from(
    model: &KinematicModel,
    observations: &[Observation],
    n_markers: usize,
    frame: Option<Isometry3<f64>>,
) -> Frames {
    let spread = spread_out(observations, n_markers);
    let observations: &[Observation] = &spread;
    let mut ws = Workspace::new(model);
    let tips: Vec<Isometry3<f64>> = observations
        .iter()
        .map(|o| tip_pose(model, &o.q, &mut ws))
        .collect();
    let mut frames = Frames {
        measurement_from_base: Isometry3::identity(),
        markers: vec![Isometry3::identity(); n_markers],
    };
    for _ in 0..8 {
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for (o, tip) in observations.iter().zip(&tips) {
            for r in &o.readings {
                a.push((tip * frames.markers[r.marker]).translation.vector);
                b.push(r.position);
            }
        }
        frames.measurement_from_base = match frame {
            Some(f) => f,
            None => register(&a, &b),
        };
        for k in 0..n_markers {
            let rows: Vec<(
                &Observation,
                &Isometry3<f64>,
                &crate::measurement::MarkerReading,
            )> = observations
                .iter()
                .zip(&tips)
                .flat_map(|(o, t)| {
                    o.readings
                        .iter()
                        .filter(|r| r.marker == k)
                        .map(move |r| (o, t, r))
                })
                .collect();
            if rows.is_empty() {
                continue;
            }
            // The least-squares offset of the stacked system R_i·t ≈ y_i:
            // every R_i is a rotation, so Σ R_iᵀR_i = n·I and the solution
            // is the mean of R_iᵀ·y_i (condition number 1, no QR needed).
            let mut sum = Vector3::zeros();
            for (_, tip, r) in &rows {
                let rot = frames.measurement_from_base.rotation * tip.rotation;
                let rhs = r.position
                    - (frames.measurement_from_base
                        * nalgebra::Point3::from(tip.translation.vector))
                    .coords;
                sum += rot.inverse() * rhs;
            }
            let offset = sum / rows.len() as f64;
            frames.markers[k].translation.vector = Vector3::new(offset[0], offset[1], offset[2]);
            let mut sum = Matrix3::zeros();
            let mut any = false;
            for (_, tip, r) in &rows {
                if let Some(measured) = &r.orientation {
                    let predicted = frames.measurement_from_base.rotation * tip.rotation;
                    sum += (predicted.inverse() * measured)
                        .to_rotation_matrix()
                        .into_inner();
                    any = true;
                }
            }
            if any {
                frames.markers[k].rotation = project_to_rotation(&sum);
            }
        }
    }
    frames
}

/// Spread (RMS distance from the centroid, m) of the measured marker points
/// divided by that of the nominal model's tip points. Near 1 for sound data
/// (markers sit near the tip); ~1000 or ~0.001 when the file's length unit
/// is not the one configured.
pub fn scale_ratio(model: &KinematicModel, observations: &[Observation]) -> f64 {
    let mut ws = Workspace::new(model);
    let mut measured = Vec::new();
    let mut predicted = Vec::new();
    for o in observations {
        let tip = tip_pose(model, &o.q, &mut ws).translation.vector;
        for r in &o.readings {
            measured.push(r.position);
            predicted.push(tip);
        }
    }
    let spread = |p: &[Vector3<f64>]| {
        let n = p.len().max(1) as f64;
        let c = p.iter().sum::<Vector3<f64>>() / n;
        (p.iter().map(|v| (v - c).norm_squared()).sum::<f64>() / n).sqrt()
    };
    let (m, p) = (spread(&measured), spread(&predicted));
    if p > 0.0 {
        m / p
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn registration_recovers_a_known_transform() {
        let t = Isometry3::from_parts(
            Translation3::new(0.5, -1.0, 2.0),
            UnitQuaternion::from_euler_angles(-1.57, 0.4, 2.9),
        );
        let a: Vec<Vector3<f64>> = (0..10)
            .map(|i| Vector3::new((i as f64).sin(), (2.0 * i as f64).cos(), 0.1 * i as f64))
            .collect();
        let b: Vec<Vector3<f64>> = a
            .iter()
            .map(|p| (t * nalgebra::Point3::from(*p)).coords)
            .collect();
        let r = register(&a, &b);
        assert!((r.translation.vector - t.translation.vector).norm() < 1e-12);
        assert!(r.rotation.angle_to(&t.rotation) < 1e-12);
    }

    /// Two markers seen in turn: an even stride over the poses would keep
    /// one marker only; the spread keeps every k-th reading of each.
    #[test]
    fn the_spread_keeps_every_marker() {
        let observations: Vec<Observation> = (0..10_000)
            .map(|i| Observation {
                q: vec![i as f64],
                readings: vec![crate::measurement::MarkerReading {
                    marker: i % 2,
                    position: Vector3::zeros(),
                    orientation: None,
                }],
                line: None,
            })
            .collect();
        let kept = spread_out(&observations, 2);
        assert!(kept.len() <= MAX_REGISTRATION_POSES && kept.len() >= MAX_REGISTRATION_POSES / 2);
        for marker in 0..2 {
            let n = kept
                .iter()
                .filter(|o| o.readings[0].marker == marker)
                .count();
            assert!(
                n >= kept.len() / 3,
                "marker {marker}: {n} of {}",
                kept.len()
            );
        }
        assert!(matches!(
            spread_out(&observations[..100], 2),
            Cow::Borrowed(_)
        ));
    }
}
