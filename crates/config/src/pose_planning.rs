//! `plan:` resolved to SI: the constraints and candidates of pose planning
//! (`robocal plan`, robocal-tools' planner). A run parses `plan:`, refusing
//! unknown keys, but resolves it only when poses are planned
//! ([`settings`]): a run does not use it.

use std::path::Path;

use nalgebra::{Isometry3, Vector3};
use robocal_common::input::{tidy, NamedBy};
use robocal_common::{Finding, FindingKind};
use robocal_model::{JointKind, SerialChain};

use crate::error::{ConfigError, Setting};
use crate::joint_files::{self, ConfigurationFile};
use crate::resolve::Resolver;
use crate::schema::{BoxConfig, PlanConfig, VolumeConfig};
use crate::setup::Setup;
use crate::sources::pose;
use crate::units::Dimension;

/// An axis-aligned box, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cuboid {
    /// Lowest corner.
    pub min: Vector3<f64>,
    /// Highest corner.
    pub max: Vector3<f64>,
}

impl Cuboid {
    /// Whether `p` is inside the box grown by `margin` on every side.
    pub fn contains(&self, p: &Vector3<f64>, margin: f64) -> bool {
        (0..3).all(|k| p[k] >= self.min[k] - margin && p[k] <= self.max[k] + margin)
    }
}

/// The instrument's working volume, in the measurement frame, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Volume {
    /// An axis-aligned box.
    Box(Cuboid),
    /// A sphere.
    Sphere {
        /// Centre.
        center: Vector3<f64>,
        /// Radius.
        radius: f64,
    },
}

impl Volume {
    /// Whether `p` is inside.
    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        match self {
            Volume::Box(b) => b.contains(p, 0.0),
            Volume::Sphere { center, radius } => (p - center).norm() <= *radius,
        }
    }
}

/// `plan:` resolved to SI.
#[derive(Clone, Debug, Default)]
pub struct PlanSettings {
    /// Candidates from `plan.candidates`.
    pub candidates: Option<ConfigurationFile>,
    /// The file as the configuration names it.
    pub candidates_named: Option<String>,
    /// `plan.frame`, if given.
    pub frame: Option<Isometry3<f64>>,
    /// Margin from revolute limits, rad.
    pub joint_margin_rad: f64,
    /// Margin from prismatic limits, m.
    pub prismatic_margin_m: f64,
    /// The working volume.
    pub volume: Option<Volume>,
    /// Least scaled smallest singular value of the joint Jacobian.
    pub min_singular_value: Option<f64>,
    /// Floor height in the base link frame, m.
    pub floor_m: Option<f64>,
    /// Keep-out boxes in the base link frame.
    pub keep_out: Vec<Cuboid>,
    /// Clearance from floor and boxes, m.
    pub clearance_m: f64,
    /// Settings that have no effect, said.
    pub findings: Vec<Finding>,
}

fn cuboid(r: &mut Resolver, b: &BoxConfig, key: &str) -> Result<Cuboid, ConfigError> {
    let min = r.vector(&b.min, Dimension::Length, &format!("{key}.min"))?;
    let max = r.vector(&b.max, Dimension::Length, &format!("{key}.max"))?;
    if (0..3).any(|k| min[k] >= max[k]) {
        return Err(r.error(key, Setting::Corners { min, max }));
    }
    Ok(Cuboid {
        min: min.into(),
        max: max.into(),
    })
}

/// The `plan:` of a set-up resolved (reading `plan.candidates`); the
/// defaults without one.
pub fn settings(setup: &Setup) -> Result<PlanSettings, ConfigError> {
    match &setup.planning {
        Some(c) => {
            let mut r = Resolver::new(&setup.config_path);
            resolve(&mut r, c, &setup.config_dir, &setup.robot.chain)
        }
        None => Ok(PlanSettings::default()),
    }
}

/// `plan.volume`: a box or a sphere.
fn volume(r: &mut Resolver, v: &VolumeConfig) -> Result<Volume, ConfigError> {
    Ok(match (&v.cuboid, &v.sphere) {
        (Some(b), None) => Volume::Box(cuboid(r, b, "plan.volume.box")?),
        (None, Some(sp)) => Volume::Sphere {
            center: r
                .vector(&sp.center, Dimension::Length, "plan.volume.sphere.center")?
                .into(),
            radius: r.positive(&sp.radius, Dimension::Length, "plan.volume.sphere.radius")?,
        },
        _ => {
            return Err(r.error(
                "plan.volume",
                Setting::ExactlyOne {
                    options: "`box:` or `sphere:`",
                },
            ))
        }
    })
}

/// Margins that leave every limited joint some range.
fn check_margins(r: &Resolver, s: &PlanSettings, chain: &SerialChain) -> Result<(), ConfigError> {
    for j in &chain.joints {
        let (Some(lo), Some(hi)) = (j.lower, j.upper) else {
            continue;
        };
        let (m, key, unit) = match j.kind {
            JointKind::Revolute => (s.joint_margin_rad, "plan.joint_margin", "rad"),
            JointKind::Prismatic => (s.prismatic_margin_m, "plan.prismatic_margin", "m"),
        };
        if hi - lo <= 2.0 * m && m > 0.0 {
            return Err(r.error(
                key,
                Setting::NoRange {
                    joint: j.name.clone(),
                    lower: lo,
                    upper: hi,
                    unit,
                },
            ));
        }
    }
    Ok(())
}

/// Resolves `plan:` (reading `plan.candidates`).
fn resolve(
    r: &mut Resolver,
    c: &PlanConfig,
    dir: &Path,
    chain: &SerialChain,
) -> Result<PlanSettings, ConfigError> {
    let non_negative = |r: &mut Resolver, q, dim, key: &str| -> Result<f64, ConfigError> {
        let v = r.scalar(q, dim, key)?;
        if v < 0.0 {
            return Err(r.error(key, Setting::Negative));
        }
        Ok(v)
    };
    let mut s = PlanSettings::default();
    if let Some(m) = &c.joint_margin {
        s.joint_margin_rad = non_negative(r, m, Dimension::Angle, "plan.joint_margin")?;
    }
    if let Some(m) = &c.prismatic_margin {
        s.prismatic_margin_m = non_negative(r, m, Dimension::Length, "plan.prismatic_margin")?;
    }
    if let Some(m) = &c.clearance {
        s.clearance_m = non_negative(r, m, Dimension::Length, "plan.clearance")?;
    }
    if let Some(f) = &c.frame {
        s.frame = Some(pose(r, f, "plan.frame")?);
    }
    if let Some(v) = &c.volume {
        s.volume = Some(volume(r, v)?);
    }
    if let Some(v) = c.min_singular_value {
        if !(v.is_finite() && v > 0.0) {
            return Err(r.error(
                "plan.min_singular_value",
                Setting::SingularValue { value: v },
            ));
        }
        s.min_singular_value = Some(v);
    }
    if let Some(f) = &c.floor {
        s.floor_m = Some(r.length(f, "plan.floor")?);
    }
    for (k, b) in c.keep_out.iter().enumerate() {
        s.keep_out
            .push(cuboid(r, b, &format!("plan.keep_out[{k}]"))?);
    }
    check_margins(r, &s, chain)?;
    if let Some(named) = &c.candidates {
        let by = NamedBy {
            config: r.path.clone(),
            key: "plan.candidates".into(),
        };
        s.candidates = Some(joint_files::read(&dir.join(named), by, chain)?);
        s.candidates_named = Some(tidy(named).display().to_string());
    }
    let has = |k: JointKind| chain.joints.iter().any(|j| j.kind == k);
    let mut unused = |key: &str, why: &str| {
        s.findings.push(
            FindingKind::NoEffect {
                key: key.into(),
                why: why.into(),
            }
            .into(),
        );
    };
    if c.clearance.is_some() && s.floor_m.is_none() && s.keep_out.is_empty() {
        unused("plan.clearance", "there is no plan.floor nor plan.keep_out");
    }
    if c.prismatic_margin.is_some() && !has(JointKind::Prismatic) {
        unused("plan.prismatic_margin", "the chain has no prismatic joint");
    }
    if c.joint_margin.is_some() && !has(JointKind::Revolute) {
        unused("plan.joint_margin", "the chain has no revolute joint");
    }
    Ok(s)
}
