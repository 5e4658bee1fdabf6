//! Compensation with a calibration: the nominal and identified models seen
//! from the frame targets are given in, the controlled frame on the tip
//! link, the joints that may move, and the covariance the uncertainties
//! come from ([`Compensator`]). Used for the configured targets of a run and
//! for whole programs alike.
//!
//! The controlled point is a marker (by default the first one measured) or
//! the tip link's frame. With known frames targets are in the base link
//! frame. With estimated frames they are usually in the measurement frame:
//! the base link's placement trades with the instrument's frame and cannot
//! be observed on its own, so a base-frame target would carry that
//! unobservable offset. Each model is seen through its own frames: the
//! nominal IK through the frames fitted on nominal geometry, the correction
//! through the identified ones.
//!
//! Each solution reports the error the identified model predicts at the
//! corrected joints, and the 1σ uncertainty of that position from the
//! parameter covariance, √trace(J·C·Jᵀ): what the correction is worth on
//! real data, where no truth exists. For base-frame targets the frame's
//! unknowns are left out of C (a point in the base link frame does not
//! depend on where the instrument stood).
//!
//! A position target leaves the orientation free: the correction is the
//! smallest joint step (damped least squares from the nominal joints) that
//! brings the point onto the target, so a 6-joint arm may tilt its tool by
//! a few mrad to do it. Holding the nominal orientation instead was tried:
//! near a wrist singularity it takes joint steps of a radian, and the
//! position calibration says nothing of orientation errors anyway. To keep
//! the orientation, calibrate with pose data and give pose targets.
//!
//! A solution is flagged when it should not be used as it is ([`Flag`]):
//! `unreached` when the identified model does not reach the target within
//! the IK tolerance (1e-10 m, 1e-10 rad), `limits` when a joint limit is why,
//! `singular` when it is reached but the Jacobian of the moving joints is
//! close to singular there (smallest over largest singular value below
//! [`SINGULAR_RATIO`]; rows in m, rotation rows times the reach), where a
//! small Cartesian correction takes a large joint motion.

use nalgebra::Isometry3;
use robocal_model::KinematicModel;

use super::{
    at_limit, conditioning, inverse_kinematics, reached, solve_from, target_error, IkError,
    IkOptions, Placement, PoseError, Target,
};
use crate::measurement::{MarkerReading, Observation};
use crate::problem::{Estimate, Unknown};
use crate::uncertainty::variances_at;
use crate::Covariance;

/// The frame compensation targets are given, compensated and judged in.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum TargetFrame {
    /// The base link frame (frames known).
    Base,
    /// The measurement frame (frames estimated: the base link's placement
    /// trades with the instrument's frame and is not observable alone).
    Measurement,
}

impl TargetFrame {
    /// `base link` or `measurement`, as messages name it.
    pub fn word(self) -> &'static str {
        match self {
            TargetFrame::Base => "base link",
            TargetFrame::Measurement => "measurement",
        }
    }
}

/// Why a compensator cannot be made for the settings asked.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum CompensatorError {
    /// A marker the calibration does not have.
    #[error(
        "controlled frame: marker {asked} asked for, but the calibration has {markers} marker(s)"
    )]
    NoSuchMarker {
        /// The marker asked for, 1-based.
        asked: usize,
        /// The markers the calibration has.
        markers: usize,
    },
    /// Joints to move that are not distinct joints of the chain, or none.
    #[error("joints: the joints to move must be distinct joints of the chain ({}), at least one", chain.join(", "))]
    Joints {
        /// The chain's moving joints.
        chain: Vec<String>,
    },
}

/// Smallest over largest singular value of the moving joints' Jacobian
/// below which a solution is flagged `singular` (a condition number of 1000).
pub const SINGULAR_RATIO: f64 = 1e-3;

/// Why a compensated command should not be used as it is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Flag {
    /// The row could not be read (its message says why).
    Invalid,
    /// A joint limit stops the identified model short of the target, or the
    /// nominal joints given are outside the limits.
    Limits,
    /// The identified model does not reach the target (out of reach, or no
    /// nominal IK solution).
    Unreached,
    /// Reached, but close to a singularity.
    Singular,
}

impl Flag {
    /// The flag as the output CSV writes it.
    pub fn as_str(self) -> &'static str {
        match self {
            Flag::Invalid => "invalid",
            Flag::Limits => "limits",
            Flag::Unreached => "unreached",
            Flag::Singular => "singular",
        }
    }

    /// Whether a row so flagged still has a command to send: only
    /// `singular` (reached, with a sensitive correction) does.
    pub fn usable(self) -> bool {
        self == Flag::Singular
    }
}

/// The frame on the tip link that targets are of.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Controlled {
    /// A marker (0-based index in the frames): a measured point.
    Marker(usize),
    /// The tip link's own frame (the chain's tool frame).
    Tip,
}

/// One target's solution on the identified model.
#[derive(Clone, Debug, PartialEq)]
pub struct Solution {
    /// The nominal joints it started from.
    pub q_nominal: Vec<f64>,
    /// The corrected joints.
    pub q_corrected: Vec<f64>,
    /// The identified model's error at the corrected joints (orientation 0
    /// for a position target).
    pub predicted: PoseError,
    /// Why it should not be used as it is, if it should not.
    pub flag: Option<Flag>,
}

/// Compensation with a calibration: the nominal and identified models seen
/// from the target frame, the joints that may move, and the covariance the
/// uncertainties come from.
#[derive(Clone, Debug)]
pub struct Compensator<'a> {
    nominal: Placement<'a>,
    identified: Placement<'a>,
    /// The identified estimate the uncertainties are probed on (in the
    /// target frame, the tip added as a marker when it is controlled).
    probe: Estimate,
    /// The probe's marker.
    probe_marker: usize,
    /// The covariance as the target frame sees it.
    covariance: Option<Covariance>,
    joints: Vec<usize>,
    /// The IK settings.
    pub options: IkOptions,
    reach: f64,
}

/// A model's reach (m): its links' lengths, base and tool added.
fn reach(model: &KinematicModel) -> f64 {
    let norm = |v: &[f64; 3]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    model.rows.iter().map(|r| r.a.hypot(r.d)).sum::<f64>()
        + norm(&model.base.xyz)
        + norm(&model.tool.xyz)
}

/// An upper bound (m) of the distance from the base link's origin to the
/// tip link's at any configuration: the links' lengths, base and tool added,
/// and the travel of prismatic joints (infinite when unbounded).
pub fn reach_bound(model: &KinematicModel) -> f64 {
    let travel: f64 = model
        .rows
        .iter()
        .filter(|r| r.kind == robocal_model::JointKind::Prismatic)
        .map(|r| match (r.lower, r.upper) {
            (Some(lo), Some(hi)) => lo.abs().max(hi.abs()),
            _ => f64::INFINITY,
        })
        .sum();
    reach(model) + travel
}

/// A model seen from the target frame through its estimate's frames,
/// controlling `controlled` (which must exist).
pub fn place(e: &Estimate, frame: TargetFrame, controlled: Controlled) -> Placement<'_> {
    Placement {
        model: &e.model,
        base: match frame {
            TargetFrame::Base => Isometry3::identity(),
            TargetFrame::Measurement => e.frames.measurement_from_base,
        },
        marker: match controlled {
            Controlled::Marker(k) => e.frames.markers[k],
            Controlled::Tip => Isometry3::identity(),
        },
    }
}

impl<'a> Compensator<'a> {
    /// A compensator of `controlled` in `frame`, moving `joints` (indices),
    /// from the nominal estimate (the model and the frames fitted to it) to
    /// the identified one, whose unknowns have covariance `covariance`. An
    /// error for a marker the frames do not have, or joints that are not
    /// the model's, repeated or none.
    pub fn new(
        nominal: &'a Estimate,
        identified: &'a Estimate,
        covariance: Option<&Covariance>,
        frame: TargetFrame,
        controlled: Controlled,
        joints: Vec<usize>,
    ) -> Result<Compensator<'a>, CompensatorError> {
        let markers = identified
            .frames
            .markers
            .len()
            .min(nominal.frames.markers.len());
        if let Controlled::Marker(k) = controlled {
            if k >= markers {
                return Err(CompensatorError::NoSuchMarker {
                    asked: k + 1,
                    markers,
                });
            }
        }
        let dof = identified.model.dof();
        let mut sorted = joints.clone();
        sorted.sort_unstable();
        sorted.dedup();
        if joints.is_empty() || sorted.len() != joints.len() || sorted.iter().any(|&k| k >= dof) {
            return Err(CompensatorError::Joints {
                chain: identified
                    .model
                    .joint_names()
                    .iter()
                    .map(|n| n.to_string())
                    .collect(),
            });
        }
        // The probe reads the controlled marker itself, so that its own
        // unknowns (an estimated marker) count; the tip is an extra marker
        // that no unknown moves.
        let mut probe = identified.clone();
        let probe_marker = match controlled {
            Controlled::Marker(k) => k,
            Controlled::Tip => {
                probe.frames.markers.push(Isometry3::identity());
                probe.frames.markers.len() - 1
            }
        };
        if frame == TargetFrame::Base {
            probe.frames.measurement_from_base = Isometry3::identity();
        }
        let covariance = covariance.map(|c| {
            let mut c = c.clone();
            if frame == TargetFrame::Base {
                for (i, u) in c.unknowns.iter().enumerate() {
                    if matches!(u, Unknown::Frame(_)) {
                        c.matrix.row_mut(i).fill(0.0);
                        c.matrix.column_mut(i).fill(0.0);
                    }
                }
            }
            c
        });
        Ok(Compensator {
            reach: reach(&identified.model),
            nominal: place(nominal, frame, controlled),
            identified: place(identified, frame, controlled),
            probe,
            probe_marker,
            covariance,
            joints,
            options: IkOptions::default(),
        })
    }

    /// The nominal model.
    pub fn nominal_model(&self) -> &KinematicModel {
        self.nominal.model
    }

    /// The nominal model's IK of `target` from `start`, then (`restarts`)
    /// from random configurations when that fails.
    pub fn nominal_ik(
        &self,
        target: &Target,
        start: &[f64],
        restarts: bool,
    ) -> Result<Vec<f64>, IkError> {
        let seen = target.seen_from(&self.nominal.base.inverse());
        // Beyond every configuration's reach (a target in mm, say): no IK.
        let bound = reach_bound(self.nominal.model) + self.nominal.marker.translation.vector.norm();
        let distance = seen.position().norm();
        if distance > bound {
            return Err(IkError::Unreachable {
                distance_m: distance - bound,
                closest: start.to_vec(),
            });
        }
        let options = IkOptions {
            restarts: if restarts { self.options.restarts } else { 0 },
            ..self.options
        };
        inverse_kinematics(
            self.nominal.model,
            &self.nominal.marker,
            &seen,
            start,
            &options,
        )
    }

    /// Where the nominal model puts the controlled frame at `q`, as a target
    /// of `pose` or position kind.
    pub fn nominal_target(&self, q: &[f64], pose: bool) -> Target {
        let mut ws = robocal_model::Workspace::new(self.nominal.model);
        let frame = self.nominal.pose(q, &mut ws);
        if pose {
            Target::Pose(frame)
        } else {
            Target::Position(frame.translation.vector)
        }
    }

    /// Corrects `q_nominal` on the identified model until it reaches
    /// `target`, starting from `seed` (by default `q_nominal`), and flags the
    /// result.
    pub fn correct(&self, target: &Target, q_nominal: &[f64], seed: Option<&[f64]>) -> Solution {
        let seen = target.seen_from(&self.identified.base.inverse());
        let (q, e) = solve_from(
            self.identified.model,
            &self.identified.marker,
            &seen,
            seed.unwrap_or(q_nominal),
            &self.joints,
            &self.options,
        );
        let pose = matches!(target, Target::Pose(_));
        let c = || {
            conditioning(
                self.identified.model,
                &self.identified.marker,
                &q,
                &self.joints,
                pose,
                self.reach,
            )
        };
        let flag = if !reached(&e, &self.options) {
            // Missed at a limit, or stalled near a singularity (where the
            // correction is ill-posed), or missed for another reason.
            Some(if at_limit(self.identified.model, &q, &self.joints) {
                Flag::Limits
            } else if c() < SINGULAR_RATIO {
                Flag::Singular
            } else {
                Flag::Unreached
            })
        } else {
            (c() < SINGULAR_RATIO).then_some(Flag::Singular)
        };
        let predicted = target_error(&self.identified, target, &q);
        Solution {
            predicted,
            q_nominal: q_nominal.to_vec(),
            q_corrected: q,
            flag,
        }
    }

    /// 1σ position (m) and, for `orientation`, orientation (rad)
    /// uncertainty of the controlled frame at each configuration (3-D RMS);
    /// `None` without a covariance.
    pub fn uncertainties(
        &self,
        configurations: &[&[f64]],
        orientation: bool,
    ) -> Option<(Vec<f64>, Option<Vec<f64>>)> {
        let c = self.covariance.as_ref()?;
        let marker = self.probe_marker;
        let probes: Vec<Observation> = configurations
            .iter()
            .map(|q| Observation {
                q: q.to_vec(),
                readings: vec![MarkerReading {
                    marker,
                    position: nalgebra::Vector3::zeros(),
                    orientation: None,
                }],
                line: None,
            })
            .collect();
        let root = |v: Vec<f64>| v.into_iter().map(|x| x.max(0.0).sqrt()).collect();
        let position = root(variances_at(&self.probe, c, &probes, false));
        let turn = orientation.then(|| root(variances_at(&self.probe, c, &probes, true)));
        Some((position, turn))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compensate::default_start;
    use rand::SeedableRng;
    use robocal_model::{tip_pose, Workspace};

    /// The reach bound against the tip's distance at 2 000 random
    /// configurations, and the default start against the limits.
    #[test]
    fn the_reach_bound_holds_and_the_default_start_is_within_limits() {
        let model = robocal_model::reference::puma560();
        let bound = reach_bound(&model);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut ws = Workspace::new(&model);
        let mut farthest = 0.0_f64;
        for _ in 0..2000 {
            let q = crate::simulate::random_configuration(&model, &mut rng);
            farthest = farthest.max(tip_pose(&model, &q, &mut ws).translation.vector.norm());
        }
        assert!(
            farthest <= bound && farthest > 0.5 * bound,
            "{farthest} m, bound {bound} m"
        );
        let mut shifted = model.clone();
        shifted.rows[1].lower = Some(0.5);
        shifted.rows[2].upper = Some(-0.2);
        shifted.rows[3].lower = None;
        let start = default_start(&shifted);
        assert!(shifted
            .rows
            .iter()
            .zip(&start)
            .all(|(r, &v)| r.within_limits(v)));
        assert_eq!(start[3], 0.0);
    }

    /// The corrected joints reach the target on the identified model, and
    /// the 1σ uncertainty is √(JCJᵀ) with J by finite differences (a
    /// second formula) for one uncertain parameter; settings it cannot
    /// honour are refused.
    #[test]
    fn a_compensator_corrects_and_propagates_the_covariance() {
        use crate::measurement::Frames;
        use robocal_model::{Param, RowParam};
        let nominal = robocal_model::reference::puma560();
        let mut model = nominal.clone();
        let theta = Param::Row(1, RowParam::Theta);
        model.set(theta, 2e-3);
        let frames = Frames::single_point(nalgebra::Vector3::new(0.0, 0.0, 0.1));
        let before = Estimate {
            model: nominal.clone(),
            frames: frames.clone(),
        };
        let after = Estimate {
            model: model.clone(),
            frames,
        };
        let sigma = 1e-4;
        let covariance = Covariance {
            unknowns: vec![Unknown::Model(theta)],
            matrix: nalgebra::DMatrix::from_element(1, 1, sigma * sigma),
        };
        let all: Vec<usize> = (0..6).collect();
        let c = Compensator::new(
            &before,
            &after,
            Some(&covariance),
            TargetFrame::Base,
            Controlled::Marker(0),
            all.clone(),
        )
        .unwrap();
        let q0 = [0.2, -0.6, 0.5, 0.3, 0.6, -0.2];
        let target = c.nominal_target(&q0, false);
        let s = c.correct(&target, &q0, None);
        assert_eq!(s.flag, None);
        assert!(s.predicted.position_m < 1e-9, "{:?}", s.predicted);
        let (position, turn) = c.uncertainties(&[&s.q_corrected], false).unwrap();
        assert!(turn.is_none());
        let point = |m: &KinematicModel| {
            let mut ws = robocal_model::Workspace::new(m);
            robocal_model::point_position(
                m,
                &s.q_corrected,
                &nalgebra::Vector3::new(0.0, 0.0, 0.1),
                &mut ws,
            )
        };
        let h = 1e-7;
        let mut plus = model.clone();
        plus.set(theta, 2e-3 + h);
        let mut minus = model.clone();
        minus.set(theta, 2e-3 - h);
        let dp = (point(&plus) - point(&minus)) / (2.0 * h);
        let expected = dp.norm() * sigma;
        assert!(
            (position[0] - expected).abs() < 1e-6 * expected,
            "{} vs {expected}",
            position[0]
        );
        let refused = |joints: Vec<usize>, controlled| {
            Compensator::new(&before, &after, None, TargetFrame::Base, controlled, joints).err()
        };
        assert_eq!(
            refused(all.clone(), Controlled::Marker(1)),
            Some(CompensatorError::NoSuchMarker {
                asked: 2,
                markers: 1
            })
        );
        assert!(matches!(
            refused(vec![0, 0], Controlled::Tip),
            Some(CompensatorError::Joints { .. })
        ));
        assert!(matches!(
            refused(Vec::new(), Controlled::Tip),
            Some(CompensatorError::Joints { .. })
        ));
    }
}
