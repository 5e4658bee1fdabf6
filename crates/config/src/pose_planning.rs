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

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use nalgebra::{Translation3, UnitQuaternion};

    use super::*;
    use crate::ConfigError;

    fn robots() -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots")
    }

    /// The PUMA with `plan: plan`, as a file in `dir` (the URDF named by
    /// its absolute path).
    fn setup_in(dir: &Path, plan: &str) -> Setup {
        let text = format!("{}plan: {plan}\n", crate::fixtures::puma_sim());
        crate::fixtures::setup_in(dir, &text).unwrap()
    }

    fn resolved(plan: &str) -> Result<PlanSettings, ConfigError> {
        settings(&setup_in(&robots(), plan))
    }

    fn refused(plan: &str) -> (String, Setting) {
        match resolved(plan) {
            Err(ConfigError::Setting { key, problem, .. }) => (key, *problem),
            Err(other) => panic!("{other}"),
            Ok(_) => panic!("accepted: {plan}"),
        }
    }

    #[test]
    fn a_box_contains_its_faces_and_what_its_margin_adds() {
        let b = Cuboid {
            min: Vector3::new(-1.0, 0.0, 2.0),
            max: Vector3::new(1.0, 0.5, 3.0),
        };
        assert!(b.contains(&Vector3::new(0.0, 0.25, 2.5), 0.0));
        assert!(
            b.contains(&Vector3::new(1.0, 0.5, 3.0), 0.0),
            "corners are inside"
        );
        let out = Vector3::new(1.1, 0.25, 2.5);
        assert!(!b.contains(&out, 0.0));
        assert!(b.contains(&out, 0.1 + 1e-12));
        assert!(!b.contains(&out, 0.09));
        // Every axis counts: y below, z above.
        assert!(!b.contains(&Vector3::new(0.0, -0.01, 2.5), 0.0));
        assert!(!b.contains(&Vector3::new(0.0, 0.25, 3.01), 0.0));
        assert!(Volume::Box(b).contains(&Vector3::new(-1.0, 0.0, 2.0)));
        let s = Volume::Sphere {
            center: Vector3::new(1.0, 2.0, 3.0),
            radius: 0.5,
        };
        // 0.3² + 0.4² = 0.5²: on the sphere; a step further is out.
        assert!(s.contains(&Vector3::new(1.3, 2.4, 3.0)));
        assert!(!s.contains(&Vector3::new(1.31, 2.4, 3.0)));
    }

    #[test]
    fn without_a_plan_section_the_defaults_hold() {
        let s = setup_in(&robots(), "null");
        assert!(s.planning.is_none());
        let p = settings(&s).unwrap();
        assert_eq!(
            (p.joint_margin_rad, p.prismatic_margin_m, p.clearance_m),
            (0.0, 0.0, 0.0)
        );
        assert!(p.volume.is_none() && p.frame.is_none() && p.floor_m.is_none());
        assert!(p.keep_out.is_empty() && p.candidates.is_none() && p.findings.is_empty());
    }

    #[test]
    fn every_setting_resolves_to_si() {
        let p = resolved(
            "{joint_margin: 5 deg, clearance: 20 mm, floor: -100 mm, min_singular_value: 0.05,
              frame: {xyz: 1000 0 500 mm, rpy: 0 0 90 deg},
              volume: {sphere: {center: 1 0 0.5, radius: 2500 mm}},
              keep_out: [{min: 0.2 -0.1 -1, max: 0.4 0.1 0}]}",
        )
        .unwrap();
        assert!((p.joint_margin_rad - 5f64.to_radians()).abs() < 1e-15);
        assert!((p.clearance_m - 0.02).abs() < 1e-15);
        assert!((p.floor_m.unwrap() + 0.1).abs() < 1e-15);
        assert_eq!(p.min_singular_value, Some(0.05));
        let expected = Isometry3::from_parts(
            Translation3::new(1.0, 0.0, 0.5),
            UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2),
        );
        let f = p.frame.unwrap();
        assert!((f.translation.vector - expected.translation.vector).norm() < 1e-12);
        assert!(f.rotation.angle_to(&expected.rotation) < 1e-12);
        match p.volume.unwrap() {
            Volume::Sphere { center, radius } => {
                assert_eq!(center, Vector3::new(1.0, 0.0, 0.5));
                assert!((radius - 2.5).abs() < 1e-15);
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(
            p.keep_out,
            [Cuboid {
                min: Vector3::new(0.2, -0.1, -1.0),
                max: Vector3::new(0.4, 0.1, 0.0),
            }]
        );
        // The floor gives the clearance its use; the PUMA has no prismatic joint.
        assert!(p.findings.is_empty(), "{:?}", p.findings);
    }

    #[test]
    fn settings_without_effect_are_said() {
        let p = resolved("{clearance: 10 mm, prismatic_margin: 1 mm}").unwrap();
        let keys: Vec<&str> = p
            .findings
            .iter()
            .filter_map(|f| match &f.kind {
                FindingKind::NoEffect { key, .. } => Some(key.as_str()),
                _ => None,
            })
            .collect();
        assert_eq!(keys, ["plan.clearance", "plan.prismatic_margin"]);
        let with_box =
            resolved("{clearance: 10 mm, keep_out: [{min: 0 0 0, max: 1 1 1}]}").unwrap();
        assert!(with_box.findings.is_empty(), "{:?}", with_box.findings);
    }

    #[test]
    fn impossible_settings_are_refused_by_key() {
        assert!(
            matches!(refused("{joint_margin: -1 deg}"), (k, Setting::Negative) if k == "plan.joint_margin")
        );
        assert!(
            matches!(refused("{clearance: -1 mm}"), (k, Setting::Negative) if k == "plan.clearance")
        );
        for v in ["0", "-0.1", ".nan"] {
            assert!(
                matches!(refused(&format!("{{min_singular_value: {v}}}")), (k, Setting::SingularValue { .. }) if k == "plan.min_singular_value"),
                "{v}"
            );
        }
        match refused("{keep_out: [{min: 0 0 0, max: 1 1 1}, {min: 0 2 0, max: 1 1 1}]}") {
            (k, Setting::Corners { min, max }) => {
                assert_eq!(k, "plan.keep_out[1]");
                assert_eq!((min, max), ([0.0, 2.0, 0.0], [1.0, 1.0, 1.0]));
            }
            (k, p) => panic!("{k}: {p}"),
        }
        let both = "{volume: {box: {min: 0 0 0, max: 1 1 1}, sphere: {center: 0 0 0, radius: 1}}}";
        assert!(matches!(refused(both), (k, Setting::ExactlyOne { .. }) if k == "plan.volume"));
        assert!(
            matches!(refused("{volume: {}}"), (k, Setting::ExactlyOne { .. }) if k == "plan.volume")
        );
        assert!(matches!(
            refused("{volume: {box: {min: 0 0 0, max: 1 0 1}}}"),
            (k, Setting::Corners { .. }) if k == "plan.volume.box"
        ));
    }

    #[test]
    fn a_margin_that_leaves_a_joint_no_range_names_it() {
        // The PUMA's narrowest joint is joint_5, ±100° (3.49 rad): a margin
        // of 1.8 rad a side leaves it nothing, 1.7 rad leaves it 0.09 rad.
        match refused("{joint_margin: 1.8}") {
            (
                k,
                Setting::NoRange {
                    joint,
                    lower,
                    upper,
                    unit,
                },
            ) => {
                assert_eq!(
                    (k.as_str(), joint.as_str(), unit),
                    ("plan.joint_margin", "joint_5", "rad")
                );
                let limit = 100f64.to_radians();
                assert!((lower + limit).abs() < 1e-12 && (upper - limit).abs() < 1e-12);
            }
            (k, p) => panic!("{k}: {p}"),
        }
        assert!(resolved("{joint_margin: 1.7}").is_ok());
    }

    #[test]
    fn candidates_are_read_from_the_configurations_folder() {
        let dir = tempfile::tempdir().unwrap();
        let qs = [
            [0.1, 0.2, -0.3, 0.4, 0.5, -0.6],
            [0.0, 1.0, -1.0, 0.25, -0.5, 2.0],
        ];
        let mut text = String::from("joint_1,joint_2,joint_3,joint_4,joint_5,joint_6\n");
        for q in &qs {
            let cells: Vec<String> = q.iter().map(|v| v.to_string()).collect();
            text += &(cells.join(",") + "\n");
        }
        std::fs::create_dir(dir.path().join("poses")).unwrap();
        std::fs::write(dir.path().join("poses/c.csv"), text).unwrap();
        let s = setup_in(dir.path(), "{candidates: ./poses/c.csv}");
        let p = settings(&s).unwrap();
        let c = p.candidates.unwrap();
        assert_eq!(c.configurations, qs.map(|q| q.to_vec()));
        assert_eq!(c.lines, [2, 3]);
        assert_eq!(p.candidates_named.as_deref(), Some("poses/c.csv"));
        // A file that is not there is refused when poses are planned, not before.
        let missing = setup_in(dir.path(), "{candidates: nope.csv}");
        assert!(settings(&missing).is_err());
    }
}
