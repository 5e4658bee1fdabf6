//! The constraints of `plan:` tested on candidate configurations: joint
//! margins, the instrument's working volume, the floor and keep-out boxes
//! (link origins and measured points only: robocal has no model of the
//! robot's body), and the distance from singularity.

use nalgebra::{DMatrix, Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robocal_config::pose_planning::PlanSettings;
use robocal_model::{joint_jacobian, JointKind, KinematicModel, SerialChain, Workspace};
use robocal_solver::simulate::joint_range;
use robocal_solver::Frames;
use schemars::JsonSchema;
use serde::Serialize;

/// Draws per wanted configuration before giving up on the constraints.
const ATTEMPTS: usize = 100;

/// Why candidates were turned away, by the first constraint each failed.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, JsonSchema)]
pub struct Rejections {
    /// Within `plan.joint_margin` of a limit (file candidates).
    pub joint_margin: usize,
    /// A measured point outside the working volume.
    pub volume: usize,
    /// A link origin or measured point within the clearance of the floor.
    pub floor: usize,
    /// A link origin or measured point in a keep-out box.
    pub keep_out: usize,
    /// Too close to a singular configuration.
    pub singular: usize,
}

impl std::fmt::Display for Rejections {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "joint margin {}, working volume {}, floor {}, keep-out boxes {}, singularity {}",
            self.joint_margin, self.volume, self.floor, self.keep_out, self.singular
        )
    }
}

impl Rejections {
    /// All the candidates turned away.
    pub fn total(&self) -> usize {
        self.joint_margin + self.volume + self.floor + self.keep_out + self.singular
    }
}

/// The constraints, ready to test configurations.
pub(crate) struct Feasibility<'a> {
    pub(crate) settings: &'a PlanSettings,
    pub(crate) chain: &'a SerialChain,
    pub(crate) model: &'a KinematicModel,
    pub(crate) frames: &'a Frames,
    pub(crate) reach: f64,
}

/// Which constraint a configuration fails.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Failed {
    Margin,
    Volume,
    Floor,
    KeepOut,
    Singular,
}

impl Feasibility<'_> {
    pub(crate) fn check(
        &self,
        q: &[f64],
        ws: &mut Workspace,
        jac: &mut DMatrix<f64>,
    ) -> Option<Failed> {
        let s = self.settings;
        for (j, &v) in self.chain.joints.iter().zip(q) {
            let m = match j.kind {
                JointKind::Revolute => s.joint_margin_rad,
                JointKind::Prismatic => s.prismatic_margin_m,
            };
            if j.lower.is_some_and(|lo| v < lo + m) || j.upper.is_some_and(|hi| v > hi - m) {
                return Some(Failed::Margin);
            }
        }
        // The measured points, only for the constraints that look at them.
        let placed = s.volume.is_some() || s.floor_m.is_some() || !s.keep_out.is_empty();
        let markers: Vec<Vector3<f64>> = if placed {
            self.frames
                .markers
                .iter()
                .map(|mk| robocal_model::point_position(self.model, q, &mk.translation.vector, ws))
                .collect()
        } else {
            Vec::new()
        };
        if let Some(v) = &s.volume {
            let w = &self.frames.measurement_from_base;
            if markers
                .iter()
                .any(|p| !v.contains(&(w * Point3::from(*p)).coords))
            {
                return Some(Failed::Volume);
            }
        }
        if s.floor_m.is_some() || !s.keep_out.is_empty() {
            let mut points: Vec<Vector3<f64>> = self
                .chain
                .joint_frames(q)
                .iter()
                .map(|f| f.translation.vector)
                .collect();
            points.push(robocal_model::chain_fk(self.chain, q).translation.vector);
            points.extend(markers.iter().copied());
            if let Some(z) = s.floor_m {
                if points.iter().any(|p| p.z < z + s.clearance_m) {
                    return Some(Failed::Floor);
                }
            }
            if points
                .iter()
                .any(|p| s.keep_out.iter().any(|b| b.contains(p, s.clearance_m)))
            {
                return Some(Failed::KeepOut);
            }
        }
        if let Some(min) = s.min_singular_value {
            let point = self.frames.markers[0].translation.vector;
            joint_jacobian(self.model, q, &point, ws, jac);
            // Revolute columns: m/rad and rad/rad, the linear part divided
            // by the reach; prismatic ones are m/m already.
            let mut scaled = jac.clone();
            for (c, j) in self.chain.joints.iter().enumerate() {
                if j.kind == JointKind::Revolute {
                    for r in 0..3 {
                        scaled[(r, c)] /= self.reach;
                    }
                }
            }
            let sv = scaled.singular_values();
            let smallest = sv.iter().copied().fold(f64::INFINITY, f64::min);
            if smallest < min {
                return Some(Failed::Singular);
            }
        }
        None
    }

    pub(crate) fn count(rejected: &mut Rejections, f: Failed) {
        match f {
            Failed::Margin => rejected.joint_margin += 1,
            Failed::Volume => rejected.volume += 1,
            Failed::Floor => rejected.floor += 1,
            Failed::KeepOut => rejected.keep_out += 1,
            Failed::Singular => rejected.singular += 1,
        }
    }

    /// A configuration drawn uniformly within the limits less the margins
    /// (the simulation's ranges, [`joint_range`]).
    fn draw(&self, rng: &mut ChaCha8Rng) -> Vec<f64> {
        let s = self.settings;
        self.chain
            .joints
            .iter()
            .map(|j| {
                let m = match j.kind {
                    JointKind::Revolute => s.joint_margin_rad,
                    JointKind::Prismatic => s.prismatic_margin_m,
                };
                let (lo, hi) = joint_range(j.kind, j.lower, j.upper);
                let lo = if j.lower == Some(lo) { lo + m } else { lo };
                let hi = if j.upper == Some(hi) { hi - m } else { hi };
                if hi > lo {
                    rng.random_range(lo..=hi)
                } else {
                    lo
                }
            })
            .collect()
    }

    /// Up to `wanted` feasible random configurations, at most
    /// [`ATTEMPTS`]·`wanted` drawn; the rejections and the number drawn.
    pub(crate) fn sample(&self, wanted: usize, seed: u64) -> (Vec<Vec<f64>>, Rejections, usize) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut ws = Workspace::new(self.model);
        let mut jac = DMatrix::zeros(6, self.model.dof());
        let (mut out, mut rejected, mut drawn) = (Vec::new(), Rejections::default(), 0);
        while out.len() < wanted && drawn < ATTEMPTS * wanted {
            let q = self.draw(&mut rng);
            drawn += 1;
            match self.check(&q, &mut ws, &mut jac) {
                None => out.push(q),
                Some(f) => Self::count(&mut rejected, f),
            }
        }
        (out, rejected, drawn)
    }
}
