//! Simulated measurement campaigns.
//!
//! The "true" robot is the nominal model plus parameter deviations (given
//! per parameter, or drawn as Gaussians of a given size). Configurations are
//! drawn uniformly within the joint limits (±π for unlimited revolute
//! joints, ±0.5 m for unlimited prismatic ones). A measurement is the true
//! pose of the measured frame plus Gaussian noise: σ_p per position axis and,
//! for pose data, a rotation by a vector of σ_r per axis. Validation poses
//! are fresh configurations evaluated noise-free on the true robot.
//!
//! Separate random streams, all derived from the one seed, draw the
//! configurations, the deviations and the noise, so changing the noise seed
//! (`noise_seed`) redraws the noise on the very same configurations.

use nalgebra::{Point3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robocal_model::{KinematicModel, Param, Workspace};

use crate::measurement::{
    predict, Frames, MarkerReading, MeasurementKind, MeasurementSetup, Observation,
};

/// Random parameter deviations.
#[derive(Clone, Debug, PartialEq)]
pub struct RandomDeviations {
    /// Parameters that deviate.
    pub params: Vec<Param>,
    /// σ of a length deviation, m.
    pub length_m: f64,
    /// σ of an angle deviation, rad.
    pub angle_rad: f64,
}

/// What to simulate.
#[derive(Clone, Debug, PartialEq)]
pub struct SimulationSpec {
    /// Explicit deviations (m, rad), added to the nominal values.
    pub deviations: Vec<(Param, f64)>,
    /// Random deviations, added on top of the explicit ones.
    pub random: Option<RandomDeviations>,
    /// Seed of every random stream.
    pub seed: u64,
    /// Override of the noise stream's seed (Monte Carlo over the noise).
    pub noise_seed: Option<u64>,
    /// Number of batches (1 = a single campaign).
    pub batches: usize,
    /// Poses per batch.
    pub poses_per_batch: usize,
    /// Noise-free validation poses on the true robot.
    pub validation_poses: usize,
    /// Gross outliers: (fraction of poses, size in m) added to every marker of
    /// those poses in a random direction.
    pub outliers: Option<(f64, f64)>,
    /// Configurations to measure at (one batch of them, in place of
    /// `batches` × `poses_per_batch` random ones); empty: random.
    pub configurations: Vec<Vec<f64>>,
}

/// A simulated campaign.
#[derive(Clone, Debug)]
pub struct Simulation {
    /// The true robot.
    pub truth: KinematicModel,
    /// Measured batches.
    pub batches: Vec<Vec<Observation>>,
    /// Validation poses: exact measurements of the true robot.
    pub validation: Vec<Observation>,
}

/// A standard normal variate (Box–Muller).
pub fn gaussian(rng: &mut impl Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // in (0, 1]
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Limits beyond this magnitude (rad or m) are URDF placeholders for
/// "unbounded" (1e16 and the like), not ranges to draw from.
pub const UNBOUNDED_LIMIT: f64 = 1e3;

/// The range configurations of a joint are drawn from: its limits; where a
/// limit is absent (or an "unbounded" placeholder beyond
/// [`UNBOUNDED_LIMIT`]), ±π for a revolute joint and ±0.5 m for a prismatic
/// one, or that width (2π, 1 m) on the open side of a one-sided limit.
pub fn joint_range(
    kind: robocal_model::JointKind,
    lower: Option<f64>,
    upper: Option<f64>,
) -> (f64, f64) {
    let half = match kind {
        robocal_model::JointKind::Revolute => std::f64::consts::PI,
        robocal_model::JointKind::Prismatic => 0.5,
    };
    let usable = |v: Option<f64>| v.filter(|v| v.abs() <= UNBOUNDED_LIMIT);
    match (usable(lower), usable(upper)) {
        (Some(lo), Some(hi)) => (lo, hi),
        (Some(lo), None) => (lo, lo + 2.0 * half),
        (None, Some(hi)) => (hi - 2.0 * half, hi),
        (None, None) => (-half, half),
    }
}

/// A configuration drawn uniformly within the joint limits ([`joint_range`]).
pub fn random_configuration(model: &KinematicModel, rng: &mut impl Rng) -> Vec<f64> {
    model
        .rows
        .iter()
        .map(|r| {
            let (lo, hi) = joint_range(r.kind, r.lower, r.upper);
            if hi > lo {
                rng.random_range(lo..=hi)
            } else {
                lo
            }
        })
        .collect()
}

/// The true measurement of every marker of `frames` at `q`, plus noise
/// when `rng` is given.
pub fn measure(
    model: &KinematicModel,
    frames: &Frames,
    setup: &MeasurementSetup,
    q: Vec<f64>,
    ws: &mut Workspace,
    mut noise: Option<&mut ChaCha8Rng>,
) -> Observation {
    let readings = (0..frames.markers.len())
        .map(|marker| {
            let pose = predict(model, frames, marker, &q, ws);
            let mut position = (pose * Point3::origin()).coords;
            let mut rotation = pose.rotation;
            if let Some(rng) = noise.as_deref_mut() {
                position += Vector3::new(gaussian(rng), gaussian(rng), gaussian(rng))
                    * setup.noise.position_m;
                if setup.kind == MeasurementKind::Pose {
                    let v = Vector3::new(gaussian(rng), gaussian(rng), gaussian(rng))
                        * setup.noise.orientation_rad;
                    rotation = UnitQuaternion::from_scaled_axis(v) * rotation;
                }
            }
            MarkerReading {
                marker,
                position,
                orientation: (setup.kind == MeasurementKind::Pose).then_some(rotation),
            }
        })
        .collect();
    Observation {
        q,
        readings,
        line: None,
    }
}

/// Runs a simulated campaign on `nominal`, measured through the true `frames`.
pub fn simulate(
    nominal: &KinematicModel,
    frames: &Frames,
    setup: &MeasurementSetup,
    spec: &SimulationSpec,
) -> Simulation {
    let mut config_rng = ChaCha8Rng::seed_from_u64(spec.seed);
    let mut deviation_rng = ChaCha8Rng::seed_from_u64(spec.seed ^ 0xD1B5_4A32_D192_ED03);
    let mut noise_rng =
        ChaCha8Rng::seed_from_u64(spec.noise_seed.unwrap_or(spec.seed ^ 0x9E37_79B9_7F4A_7C15));
    let mut truth = nominal.clone();
    for &(p, d) in &spec.deviations {
        truth.set(p, truth.get(p) + d);
    }
    if let Some(random) = &spec.random {
        for &p in &random.params {
            let size = if p.is_angle() {
                random.angle_rad
            } else {
                random.length_m
            };
            truth.set(p, truth.get(p) + size * gaussian(&mut deviation_rng));
        }
    }
    let mut ws = Workspace::new(&truth);
    let mut outlier_rng = ChaCha8Rng::seed_from_u64(spec.seed ^ 0x0B5E_55ED_0B5E_55ED);
    // Given configurations are measured as one batch; as many random ones
    // are drawn and dropped, so that the validation poses are those of a
    // random campaign of the same size and seed (a planned set and a random
    // one are then judged on the same poses).
    let given = !spec.configurations.is_empty();
    let (batches, per_batch) = if given {
        (1, spec.configurations.len())
    } else {
        (spec.batches, spec.poses_per_batch)
    };
    let mut next = 0;
    let batches = (0..batches)
        .map(|_| {
            (0..per_batch)
                .map(|_| {
                    let mut q = random_configuration(nominal, &mut config_rng);
                    if given {
                        q.clone_from(&spec.configurations[next]);
                        next += 1;
                    }
                    let mut o = measure(&truth, frames, setup, q, &mut ws, Some(&mut noise_rng));
                    if let Some((fraction, size)) = spec.outliers {
                        if outlier_rng.random::<f64>() < fraction {
                            let v = Vector3::new(
                                gaussian(&mut outlier_rng),
                                gaussian(&mut outlier_rng),
                                gaussian(&mut outlier_rng),
                            );
                            for r in &mut o.readings {
                                r.position += v.normalize() * size;
                            }
                        }
                    }
                    o
                })
                .collect()
        })
        .collect();
    let validation = (0..spec.validation_poses)
        .map(|_| {
            let q = random_configuration(nominal, &mut config_rng);
            measure(&truth, frames, setup, q, &mut ws, None)
        })
        .collect();
    Simulation {
        truth,
        batches,
        validation,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use robocal_model::JointKind::{Prismatic, Revolute};
    use std::f64::consts::PI;

    /// The ranges drawn from: the limits; the defaults where a limit is
    /// absent or an "unbounded" placeholder; the default width on the open
    /// side of a one-sided limit.
    #[test]
    fn joint_ranges_follow_the_limits_and_never_overflow() {
        assert_eq!(joint_range(Revolute, Some(-2.0), Some(1.0)), (-2.0, 1.0));
        assert_eq!(joint_range(Revolute, None, None), (-PI, PI));
        assert_eq!(joint_range(Prismatic, None, None), (-0.5, 0.5));
        assert_eq!(joint_range(Revolute, Some(-1e16), Some(1e16)), (-PI, PI));
        assert_eq!(
            joint_range(Revolute, Some(-f64::MAX), Some(f64::MAX)),
            (-PI, PI)
        );
        assert_eq!(joint_range(Prismatic, Some(0.6), None), (0.6, 1.6));
        assert_eq!(joint_range(Prismatic, None, Some(-0.6)), (-1.6, -0.6));
        assert_eq!(
            joint_range(Revolute, Some(0.0), Some(1e16)),
            (0.0, 2.0 * PI)
        );
    }
}
