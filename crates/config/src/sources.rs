//! Where the measurements come from: a simulated campaign or a measurement
//! file, resolved from the configuration and checked against the robot.
//! A file is checked here, before any fit, for what would otherwise only
//! show as a bad calibration much later: joint values outside the URDF
//! limits, and a length unit mix-up (the measured points spread ~1000×
//! more or less than the robot's tip moves).

use std::path::{Path, PathBuf};

use nalgebra::Isometry3;
use robocal_model::units::{unit_slips, JointRange};
use robocal_model::{JointKind, KinematicModel, Param, SerialChain, XyzRpy};
use robocal_solver::measurement_file::{self, FileLayout, MeasurementFile};
use robocal_solver::simulate::{RandomDeviations, SimulationSpec};
use robocal_solver::{Frames, MeasurementKind};

use robocal_common::input::{read_text, tidy, InputText, NamedBy, MAX_MEASUREMENT_BYTES};
use robocal_common::FindingKind;

use crate::error::{ConfigError, DataProblem, Resource, Setting, SpreadHint};
use crate::params::param_set;
use crate::resolve::Resolver;
use crate::schema::{FileConfig, JointLimitsConfig, PoseConfig, SimulateConfig};
use crate::units::Dimension;

/// Most poses a simulation may ask for (per campaign and for validation).
pub const MAX_SIMULATED_POSES: usize = 1_000_000;

/// A simulated campaign.
#[derive(Clone, Debug)]
pub struct Simulated {
    /// What to simulate.
    pub spec: SimulationSpec,
    /// The true frames between the robot and the instrument.
    pub frames: Frames,
    /// The `poses_file` the configurations were read from, if any.
    pub poses_file: Option<InputText>,
}

/// Measurements read from a file.
#[derive(Clone, Debug)]
pub struct MeasuredFile {
    /// The file as the configuration names it (relative to its folder).
    pub named: String,
    /// The file (joined to the configuration's folder, `..` folded).
    pub path: PathBuf,
    /// sha256 of its bytes.
    pub sha256: String,
    /// Its contents.
    pub data: MeasurementFile,
}

/// Where the measurements come from.
#[derive(Clone, Debug)]
pub enum Source {
    /// A simulated campaign of a true robot that deviates from nominal.
    Simulated(Simulated),
    /// A measurement file.
    File(MeasuredFile),
}

impl Source {
    /// The number of markers measured.
    pub fn markers(&self) -> usize {
        match self {
            Source::Simulated(s) => s.frames.markers.len(),
            Source::File(f) => f.data.markers.len(),
        }
    }
}

/// A pose written as xyz and rpy, SI.
pub(crate) fn pose(
    r: &mut Resolver,
    p: &PoseConfig,
    key: &str,
) -> Result<Isometry3<f64>, ConfigError> {
    let xyz = r.vector(&p.xyz, Dimension::Length, &format!("{key}.xyz"))?;
    let rpy = r.vector(&p.rpy, Dimension::Angle, &format!("{key}.rpy"))?;
    Ok(XyzRpy { xyz, rpy }.to_isometry())
}

/// The simulated campaign's true frames: `frame` and `markers` of the
/// simulation, else the identity frame and `point`.
pub(crate) fn simulated_frames(
    r: &mut Resolver,
    sim: &SimulateConfig,
    point: [f64; 3],
) -> Result<Frames, ConfigError> {
    const KEY: &str = "measurements.source.simulate";
    let mut frames = Frames::single_point(point.into());
    if let Some(f) = &sim.frame {
        frames.measurement_from_base = pose(r, f, &format!("{KEY}.frame"))?;
    }
    if let Some(list) = &sim.markers {
        if list.is_empty() {
            return Err(r.error(&format!("{KEY}.markers"), Setting::NoMarker));
        }
        frames.markers = list
            .iter()
            .map(|v| {
                let p = r.vector(v, Dimension::Length, &format!("{KEY}.markers"))?;
                Ok(Isometry3::translation(p[0], p[1], p[2]))
            })
            .collect::<Result<_, ConfigError>>()?;
    }
    Ok(frames)
}

/// A simulation's explicit deviations (parameter, SI value) and its random
/// ones, if any.
type Deviations = (Vec<(Param, f64)>, Option<RandomDeviations>);

/// The true robot's deviations from nominal: the explicit ones, and the
/// random ones of the parameters `random.parameters` names (default
/// `identified`, those the configuration identifies).
fn deviations(
    r: &mut Resolver,
    sim: &SimulateConfig,
    nominal: &KinematicModel,
    identified: &[Param],
) -> Result<Deviations, ConfigError> {
    const KEY: &str = "measurements.source.simulate";
    let mut deviations = Vec::new();
    for (id, q) in &sim.deviations {
        let key = format!("{KEY}.deviations.{id}");
        let p = nominal
            .param_by_id(id)
            .map_err(|e| r.error(&format!("{KEY}.deviations"), e))?;
        let dim = if p.is_angle() {
            Dimension::Angle
        } else {
            Dimension::Length
        };
        deviations.push((p, r.scalar(q, dim, &key)?));
    }
    let Some(rc) = &sim.random else {
        return Ok((deviations, None));
    };
    let params = match &rc.parameters {
        Some(words) => {
            let mut out = Vec::new();
            for w in words {
                out.extend(
                    param_set(nominal, w)
                        .map_err(|e| r.error(&format!("{KEY}.random.parameters"), e))?,
                );
            }
            out
        }
        None => identified.to_vec(),
    };
    let random = RandomDeviations {
        params,
        length_m: r.length(&rc.length, &format!("{KEY}.random.length"))?,
        angle_rad: r.angle(&rc.angle, &format!("{KEY}.random.angle"))?,
    };
    Ok((deviations, Some(random)))
}

/// The simulation's specification; `identified` are the parameters the
/// configuration identifies (the default of `random.parameters`).
pub(crate) fn simulation_spec(
    r: &mut Resolver,
    sim: &SimulateConfig,
    dir: &Path,
    chain: &SerialChain,
    nominal: &KinematicModel,
    identified: &[Param],
) -> Result<(SimulationSpec, Option<InputText>), ConfigError> {
    const KEY: &str = "measurements.source.simulate";
    let (poses, configurations, file) = match (sim.poses, &sim.poses_file) {
        (Some(n), None) => (n, Vec::new(), None),
        (None, Some(named)) => {
            if sim.batches != 1 {
                return Err(r.error(
                    &format!("{KEY}.batches"),
                    Setting::PosesFileBatches {
                        batches: sim.batches,
                    },
                ));
            }
            let by = NamedBy {
                config: r.path.clone(),
                key: format!("{KEY}.poses_file"),
            };
            let f = crate::joint_files::read(&dir.join(named), by, chain)?;
            (f.configurations.len(), f.configurations, Some(f.input))
        }
        (Some(_), Some(_)) => return Err(r.error(KEY, Setting::PosesBoth)),
        (None, None) => return Err(r.error(KEY, Setting::PosesNone)),
    };
    if poses == 0 || sim.batches == 0 {
        return Err(r.error(
            KEY,
            Setting::NoPoses {
                poses,
                batches: sim.batches,
            },
        ));
    }
    let total = poses.saturating_mul(sim.batches);
    if total > MAX_SIMULATED_POSES || sim.validation_poses > MAX_SIMULATED_POSES {
        return Err(r.error(
            KEY,
            Setting::TooManyPoses {
                poses,
                batches: sim.batches,
                validation: sim.validation_poses,
                max: MAX_SIMULATED_POSES,
            },
        ));
    }
    let (deviations, random) = deviations(r, sim, nominal, identified)?;
    let outliers = match &sim.outliers {
        Some(o) => {
            if !(0.0..=1.0).contains(&o.fraction) {
                return Err(r.error(
                    &format!("{KEY}.outliers.fraction"),
                    Setting::Fraction {
                        value: o.fraction,
                        open: false,
                    },
                ));
            }
            Some((
                o.fraction,
                r.length(&o.size, &format!("{KEY}.outliers.size"))?,
            ))
        }
        None => None,
    };
    let spec = SimulationSpec {
        deviations,
        random,
        seed: sim.seed,
        noise_seed: None,
        batches: sim.batches,
        poses_per_batch: poses,
        validation_poses: sim.validation_poses,
        outliers,
        configurations,
    };
    Ok((spec, file))
}

/// The factor of a file's unit `name` (default `default`) among `table`,
/// whose names `known` lists.
fn unit_factor(
    r: &Resolver,
    name: Option<&str>,
    default: &str,
    (table, known): (&[(&str, f64)], &'static str),
    key: &str,
) -> Result<f64, ConfigError> {
    let name = name.unwrap_or(default);
    table
        .iter()
        .find(|(n, _)| *n == name)
        .map(|&(_, v)| v)
        .ok_or_else(|| {
            r.error(
                key,
                Setting::FileUnit {
                    name: name.to_string(),
                    known,
                },
            )
        })
}

/// What a measurement file is read for.
pub(crate) struct FileRequest<'a> {
    /// The folder the configuration's paths are relative to.
    pub dir: &'a Path,
    /// The file, as the configuration names it.
    pub named: &'a Path,
    /// Its options.
    pub config: &'a FileConfig,
    /// The chain measured.
    pub chain: &'a SerialChain,
    /// Position or pose.
    pub kind: MeasurementKind,
    /// The configuration key that names it.
    pub key: &'a str,
    /// Robot parameters identified (for the memory estimate).
    pub robot_unknowns: usize,
    /// Whether the frames and marker offsets are unknowns too.
    pub estimate_frames: bool,
    /// The declared position noise σ, m (fit data that do not move beyond
    /// it are left to the identification, which names them).
    pub noise_m: f64,
    /// Whether the file is fitted (the measurements), not only predicted
    /// (a validation file).
    pub fitted: bool,
}

/// Refuses, before the rows are parsed, a file whose poses (its lines, at
/// most) would need more working memory than [`crate::limits`] allows.
fn check_size(
    r: &Resolver,
    req: &FileRequest<'_>,
    text: &str,
    layout: &FileLayout,
) -> Result<(), ConfigError> {
    // Every line after the header is a pose at most.
    let lines = text.bytes().filter(|&b| b == b'\n').count() + usize::from(!text.ends_with('\n'));
    let rows = lines.saturating_sub(1);
    let Ok(table) = robocal_solver::csv::Table::new(text).map(|t| t.header().to_vec()) else {
        return Ok(()); // the full read says what is wrong
    };
    let markers = match &layout.markers {
        Some(list) => list.len(),
        None => table
            .iter()
            .filter(|h| {
                *h == "x"
                    || (h.starts_with('x')
                        && h[1..].bytes().all(|b| b.is_ascii_digit())
                        && h.len() > 1)
            })
            .count()
            .max(1),
    };
    let frame = if req.estimate_frames {
        6 + markers
            * if req.kind == MeasurementKind::Pose {
                6
            } else {
                3
            }
    } else {
        0
    };
    let bytes = crate::limits::working_bytes(
        rows as u64,
        markers as u64,
        req.kind.equations() as u64,
        (req.robot_unknowns + frame) as u64,
    );
    if bytes > crate::limits::MAX_WORKING_BYTES {
        return Err(ConfigError::Resources {
            path: r.path.clone(),
            resource: Resource::Memory {
                file_key: Some(req.key.to_string()),
                unknowns: req.robot_unknowns + frame,
                poses: rows,
                markers,
                bytes,
                limit: crate::limits::MAX_WORKING_BYTES,
            },
        });
    }
    Ok(())
}

/// Reads the measurement file the request names; notes go to the resolver.
pub(crate) fn read_measurement_file(
    r: &mut Resolver,
    req: &FileRequest<'_>,
) -> Result<MeasuredFile, ConfigError> {
    let (dir, named, f, chain, kind, key) =
        (req.dir, req.named, req.config, req.chain, req.kind, req.key);
    if let Some(list) = &f.markers {
        let distinct: std::collections::BTreeSet<_> = list.iter().collect();
        if list.is_empty() || distinct.len() != list.len() {
            return Err(r.error(
                "measurements.source.file.markers",
                Setting::Markers {
                    markers: list.clone(),
                },
            ));
        }
    }
    let units = f.units.as_ref();
    let layout = FileLayout {
        length_unit_m: unit_factor(
            r,
            units.and_then(|u| u.length.as_deref()),
            "m",
            (&[("m", 1.0), ("mm", 1e-3)], "m or mm"),
            "measurements.source.file.units.length",
        )?,
        angle_unit_rad: unit_factor(
            r,
            units.and_then(|u| u.angle.as_deref()),
            "rad",
            (
                &[("rad", 1.0), ("deg", std::f64::consts::PI / 180.0)],
                "rad or deg",
            ),
            "measurements.source.file.units.angle",
        )?,
        markers: f.markers.clone(),
        ignore_extra_columns: f.ignore_extra_columns,
        orientation: kind == MeasurementKind::Pose,
    };
    let by = Some(NamedBy {
        config: r.path.clone(),
        key: key.to_string(),
    });
    let input = read_text(&dir.join(named), MAX_MEASUREMENT_BYTES, by)?;
    check_size(r, req, &input.text, &layout)?;
    // Messages name the file from here, `..` folded; the report and the
    // notes as the configuration does, so that they do not depend on the
    // working folder.
    let path = input.path.as_path();
    let named = tidy(named);
    let joints: Vec<(&str, bool)> = chain
        .joints
        .iter()
        .map(|j| (j.name.as_str(), j.kind == JointKind::Prismatic))
        .collect();
    let data = measurement_file::read(&input.text, &joints, &layout).map_err(|cause| {
        ConfigError::Measurements {
            path: path.to_path_buf(),
            cause,
        }
    })?;
    if data.observations.is_empty() {
        return Err(ConfigError::Data {
            path: path.to_path_buf(),
            line: None,
            problem: Box::new(DataProblem::NoMeasurements),
        });
    }
    if f.joint_limits != JointLimitsConfig::Ignore {
        check_joint_units(path, &data, chain, &layout)?;
    }
    check_joint_limits(r, path, &named, &data, chain, f.joint_limits)?;
    // Motionless fit data are left to the identification, which names
    // them; a validation file is not fitted, so it keeps every check.
    if !(req.fitted
        && robocal_solver::identify::degenerate::motionless(&data.observations, req.noise_m))
    {
        check_units(path, &data, chain, &layout)?;
    }
    Ok(MeasuredFile {
        named: named.display().to_string(),
        path: input.path,
        sha256: input.sha256,
        data,
    })
}

/// Measured points spread ~1000× more or less than the robot's tip moves
/// when the file's length unit is not the one configured; joint angles in
/// degrees read as radians (or the reverse) scatter the nominal tip or
/// freeze it. Markers sit near the tip, so for sound data the two spreads
/// agree within a small factor. When they do not, the units that would make
/// them agree are named: the length unit, the angle unit, or both.
fn check_units(
    path: &Path,
    data: &MeasurementFile,
    chain: &SerialChain,
    layout: &FileLayout,
) -> Result<(), ConfigError> {
    let plausible = |r: f64| (0.05..=20.0).contains(&r);
    let model = KinematicModel::from_chain(chain);
    // The spread ratio if the file's angles and lengths were `a` and `l`
    // times what they were read as.
    let ratio = |a: f64, l: f64| {
        let scaled: Vec<robocal_solver::Observation> = data
            .observations
            .iter()
            .map(|o| {
                let mut o = o.clone();
                for (q, j) in o.q.iter_mut().zip(&chain.joints) {
                    *q *= match j.kind {
                        JointKind::Revolute => a,
                        JointKind::Prismatic => l,
                    };
                }
                for r in &mut o.readings {
                    r.position *= l;
                }
                o
            })
            .collect();
        robocal_solver::registration::scale_ratio(&model, &scaled)
    };
    let read_as = ratio(1.0, 1.0);
    if plausible(read_as) {
        return Ok(());
    }
    let degrees = std::f64::consts::PI / 180.0;
    let (other_angle, angle_now, angle_alt) = if layout.angle_unit_rad == 1.0 {
        (degrees, "rad", "deg")
    } else {
        (1.0 / degrees, "deg", "rad")
    };
    let (other_length, length_now, length_alt) = if layout.length_unit_m == 1.0 {
        (1e-3, "m", "mm")
    } else {
        (1e3, "mm", "m")
    };
    let reach = chain.reach();
    let hint = if plausible(ratio(other_angle, 1.0)) {
        SpreadHint::Angle {
            now: angle_now,
            alt: angle_alt,
        }
    } else if plausible(ratio(1.0, other_length)) {
        SpreadHint::Length {
            now: length_now,
            alt: length_alt,
        }
    } else if plausible(ratio(other_angle, other_length)) {
        SpreadHint::Both {
            length: length_alt,
            angle: angle_alt,
        }
    } else if reach > SerialChain::PLAUSIBLE_REACH_M {
        SpreadHint::UrdfInMm { reach_m: reach }
    } else {
        SpreadHint::NotThisRobot
    };
    Err(ConfigError::Data {
        path: path.to_path_buf(),
        line: None,
        problem: Box::new(DataProblem::Spread {
            ratio: read_as,
            hint,
        }),
    })
}

/// Joint columns read in the file's units (rad, m unless `units` says
/// otherwise) that look like degrees or millimetres
/// ([`robocal_model::units`]) are refused, naming the unit and the key that
/// sets it. `joint_limits: ignore` skips the check.
fn check_joint_units(
    path: &Path,
    data: &MeasurementFile,
    chain: &SerialChain,
    layout: &FileLayout,
) -> Result<(), ConfigError> {
    let ranges = JointRange::of_chain(chain);
    let rows = data.observations.iter().map(|o| o.q.as_slice());
    let slip = unit_slips(&ranges, rows)
        .into_iter()
        .find(|s| match s.kind {
            // Values read in the configured unit: only SI ones are judged.
            JointKind::Revolute => layout.angle_unit_rad == 1.0,
            JointKind::Prismatic => layout.length_unit_m == 1.0,
        });
    let Some(slip) = slip else {
        return Ok(());
    };
    let (joint, value) = slip.largest;
    Err(ConfigError::Data {
        path: path.to_path_buf(),
        line: None,
        problem: Box::new(DataProblem::JointUnit {
            joint: chain.joints[joint].name.clone(),
            value,
            read_as: slip.read_as(),
            looks_like: slip.looks_like(),
            key: match slip.kind {
                JointKind::Revolute => "angle",
                JointKind::Prismatic => "length",
            },
            rows_outside: slip.rows_outside,
            rows: slip.rows,
        }),
    })
}

/// Applies `measurements.source.file.joint_limits` to the rows of `data`.
fn check_joint_limits(
    r: &mut Resolver,
    path: &Path,
    named: &Path,
    data: &MeasurementFile,
    chain: &SerialChain,
    policy: JointLimitsConfig,
) -> Result<(), ConfigError> {
    if policy == JointLimitsConfig::Ignore {
        return Ok(());
    }
    // Slack for limits written in degrees and read back in radians.
    const SLACK: f64 = 1e-9;
    let mut outside = Vec::new();
    for (row, obs) in data.observations.iter().enumerate() {
        for (j, &q) in chain.joints.iter().zip(&obs.q) {
            let below = j.lower.is_some_and(|l| q < l - SLACK);
            let above = j.upper.is_some_and(|u| q > u + SLACK);
            if below || above {
                outside.push((obs.line.unwrap_or(row + 2), j, q));
            }
        }
    }
    let Some(&(line, joint, value)) = outside.first() else {
        return Ok(());
    };
    let unit = match joint.kind {
        JointKind::Revolute => "rad",
        JointKind::Prismatic => "m",
    };
    if policy == JointLimitsConfig::Error {
        return Err(ConfigError::Data {
            path: path.to_path_buf(),
            line: Some(line),
            problem: Box::new(DataProblem::OutsideLimits {
                joint: joint.name.clone(),
                value,
                unit,
                lower: joint.lower,
                upper: joint.upper,
            }),
        });
    }
    r.note(FindingKind::OutsideLimits {
        file: named.display().to_string(),
        line,
        joint: joint.name.clone(),
        value,
        unit: unit.into(),
        lower: joint.lower,
        upper: joint.upper,
        more: outside.len() - 1,
    });
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use super::*;
    use rand::{Rng, SeedableRng};
    use robocal_model::{tip_pose, Workspace};

    fn puma() -> SerialChain {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/puma560.urdf");
        let tree = robocal_model::urdf::parse_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        SerialChain::from_tree(&tree, None, None).unwrap()
    }

    /// A measurement file of 30 nominal PUMA poses (tip 0.1 m along the
    /// flange's z), joints scaled by `angle` and positions by `length`
    /// as written; returns the text and the true (SI) tip points.
    fn campaign(chain: &SerialChain, angle: f64, length: f64) -> (String, Vec<[f64; 3]>) {
        let model = KinematicModel::from_chain(chain);
        let mut ws = Workspace::new(&model);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let mut text = String::from("joint_1,joint_2,joint_3,joint_4,joint_5,joint_6,x,y,z\n");
        let mut points = Vec::new();
        for _ in 0..30 {
            let q: Vec<f64> = chain
                .joints
                .iter()
                .map(|j| rng.random_range(j.lower.unwrap() * 0.9..j.upper.unwrap() * 0.9))
                .collect();
            let p = tip_pose(&model, &q, &mut ws) * nalgebra::Point3::new(0.0, 0.0, 0.1);
            let cells: Vec<String> = q
                .iter()
                .map(|v| v * angle)
                .chain(p.coords.iter().map(|v| v * length))
                .map(|v| format!("{v:?}"))
                .collect();
            text += &(cells.join(",") + "\n");
            points.push([p.x, p.y, p.z]);
        }
        (text, points)
    }

    /// `text` read as measurements.source.file with options `yaml`.
    fn read(
        chain: &SerialChain,
        text: &str,
        yaml: &str,
    ) -> (Result<MeasuredFile, ConfigError>, Vec<FindingKind>) {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("m.csv"), text).unwrap();
        let config: FileConfig = serde_yaml::from_str(&format!("{{path: m.csv, {yaml}}}")).unwrap();
        let mut r = Resolver::new(&dir.path().join("c.yaml"));
        let req = FileRequest {
            dir: dir.path(),
            named: &config.path,
            config: &config,
            chain,
            kind: MeasurementKind::Position,
            key: "measurements.source.file.path",
            robot_unknowns: 24,
            estimate_frames: true,
            noise_m: 1e-5,
            fitted: true,
        };
        let out = read_measurement_file(&mut r, &req);
        (out, r.findings.into_iter().map(|f| f.kind).collect())
    }

    #[test]
    fn a_file_in_millimetres_or_degrees_reads_as_si() {
        let chain = puma();
        let (si, points) = campaign(&chain, 1.0, 1.0);
        let (mm_deg, _) = campaign(&chain, 180.0 / std::f64::consts::PI, 1e3);
        let (a, _) = read(&chain, &si, "");
        let (b, findings) = read(&chain, &mm_deg, "units: {length: mm, angle: deg}");
        let (a, b) = (a.unwrap(), b.unwrap());
        assert!(findings.is_empty(), "{findings:?}");
        assert_eq!(a.data.observations.len(), 30);
        for ((oa, ob), p) in a
            .data
            .observations
            .iter()
            .zip(&b.data.observations)
            .zip(&points)
        {
            for (qa, qb) in oa.q.iter().zip(&ob.q) {
                assert!((qa - qb).abs() < 1e-14, "{qa} {qb}");
            }
            let (ra, rb) = (oa.readings[0].position, ob.readings[0].position);
            assert!((ra - rb).norm() < 1e-15 && (ra - nalgebra::Vector3::from(*p)).norm() < 1e-15);
        }
        assert_eq!(a.named, "m.csv");
        assert_eq!(a.sha256, robocal_common::sha256_hex(si.as_bytes()));
    }

    #[test]
    fn a_unit_mix_up_is_named_before_any_fit() {
        let chain = puma();
        let hint = |text: &str, yaml: &str| match read(&chain, text, yaml).0.unwrap_err() {
            ConfigError::Data { problem, .. } => match *problem {
                DataProblem::Spread { ratio, hint } => (ratio, hint),
                other => panic!("{other}"),
            },
            other => panic!("{other}"),
        };
        let (mm, _) = campaign(&chain, 1.0, 1e3);
        let (ratio, h) = hint(&mm, "");
        assert!((500.0..2000.0).contains(&ratio), "{ratio}");
        assert!(
            matches!(
                h,
                SpreadHint::Length {
                    now: "m",
                    alt: "mm"
                }
            ),
            "{h:?}"
        );
        let (si, _) = campaign(&chain, 1.0, 1.0);
        let (ratio, h) = hint(&si, "units: {length: mm}");
        assert!((5e-4..2e-3).contains(&ratio), "{ratio}");
        assert!(
            matches!(
                h,
                SpreadHint::Length {
                    now: "mm",
                    alt: "m"
                }
            ),
            "{h:?}"
        );
        // Radians read as degrees freeze the nominal tip (degrees read as
        // radians only wrap the angles, which no spread can tell).
        let (_, h) = hint(&si, "units: {angle: deg}");
        assert!(
            matches!(
                h,
                SpreadHint::Angle {
                    now: "deg",
                    alt: "rad"
                }
            ),
            "{h:?}"
        );
    }

    #[test]
    fn joint_angles_logged_in_degrees_are_refused_naming_the_unit_key() {
        let chain = puma();
        let (deg, _) = campaign(&chain, 180.0 / std::f64::consts::PI, 1.0);
        let err = read(&chain, &deg, "").0.unwrap_err();
        let ConfigError::Data { problem, line, .. } = &err else {
            panic!("{err}")
        };
        let DataProblem::JointUnit {
            looks_like,
            read_as,
            key,
            rows,
            rows_outside,
            value,
            ..
        } = problem.as_ref()
        else {
            panic!("{err}")
        };
        assert_eq!(
            (*looks_like, *read_as, *key, *rows),
            ("deg", "rad", "angle", 30)
        );
        assert_eq!(*line, None);
        // 90 % of the PUMA's limits in degrees leave them in (nearly) every row.
        assert!(*rows_outside >= 25, "{rows_outside}");
        assert!(value.abs() > 100.0, "{value}");
        let text = err.to_string();
        assert!(
            text.contains("set measurements.source.file.units.angle: deg"),
            "{text}"
        );
        assert!(text.contains("m.csv"), "{text}");
        // Declared, the same file reads; so does it with joint_limits: ignore
        // (the angles then wrap, which nothing else can tell).
        assert!(read(&chain, &deg, "units: {angle: deg}").0.is_ok());
        assert!(read(&chain, &deg, "joint_limits: ignore").0.is_ok());
        // Radians are left alone.
        let (si, _) = campaign(&chain, 1.0, 1.0);
        assert!(read(&chain, &si, "").0.is_ok());
    }

    #[test]
    fn joint_values_outside_the_limits_follow_the_policy() {
        let chain = puma();
        let (si, _) = campaign(&chain, 1.0, 1.0);
        // Rows 3 and 5 (lines 4 and 6) put joint_2 at 4 rad, above its 3.93.
        let text: String = si
            .lines()
            .enumerate()
            .map(|(i, l)| {
                let mut cells: Vec<&str> = l.split(',').collect();
                if i == 3 || i == 5 {
                    cells[1] = "4.0";
                }
                cells.join(",") + "\n"
            })
            .collect();
        let (ok, findings) = read(&chain, &text, "");
        assert!(ok.is_ok());
        match findings.as_slice() {
            [FindingKind::OutsideLimits {
                line: 4,
                joint,
                value,
                more: 1,
                upper,
                ..
            }] => {
                assert_eq!(joint, "joint_2");
                assert_eq!(*value, 4.0);
                assert_eq!(*upper, chain.joints[1].upper);
            }
            other => panic!("{other:?}"),
        }
        let (quiet, findings) = read(&chain, &text, "joint_limits: ignore");
        assert!(quiet.is_ok() && findings.is_empty(), "{findings:?}");
        match read(&chain, &text, "joint_limits: error").0.unwrap_err() {
            ConfigError::Data {
                line: Some(4),
                problem,
                ..
            } => {
                assert!(matches!(
                    *problem,
                    DataProblem::OutsideLimits {
                        value: 4.0,
                        unit: "rad",
                        ..
                    }
                ));
            }
            other => panic!("{other}"),
        }
    }

    #[test]
    fn markers_must_be_distinct_and_units_known() {
        let chain = puma();
        let (si, _) = campaign(&chain, 1.0, 1.0);
        for (yaml, key) in [
            ("markers: [1, 1]", "measurements.source.file.markers"),
            ("markers: []", "measurements.source.file.markers"),
            (
                "units: {length: inch}",
                "measurements.source.file.units.length",
            ),
            (
                "units: {angle: grad}",
                "measurements.source.file.units.angle",
            ),
        ] {
            match read(&chain, &si, yaml).0.unwrap_err() {
                ConfigError::Setting { key: k, .. } => assert_eq!(k, key, "{yaml}"),
                other => panic!("{yaml}: {other}"),
            }
        }
    }

    /// `sim` (YAML of measurements.source.simulate) resolved for the PUMA,
    /// identifying every theta.
    fn spec(sim: &str) -> Result<SimulationSpec, ConfigError> {
        let chain = puma();
        let nominal = KinematicModel::from_chain(&chain);
        let identified: Vec<Param> = (0..6)
            .map(|i| Param::Row(i, robocal_model::RowParam::Theta))
            .collect();
        let sim: SimulateConfig = serde_yaml::from_str(sim).unwrap();
        let mut r = Resolver::new(Path::new("c.yaml"));
        simulation_spec(&mut r, &sim, Path::new("."), &chain, &nominal, &identified).map(|(s, _)| s)
    }

    #[test]
    fn a_simulation_resolves_to_si_deviations() {
        let s = spec("{seed: 3, poses: 12, batches: 2, deviations: {joint_2.a: 2 mm, joint_3.theta: -3 mrad}, random: {length: 0.1 mm, angle: 0.2 mrad}}").unwrap();
        let chain = puma();
        let nominal = KinematicModel::from_chain(&chain);
        let by_id = |id: &str| nominal.param_by_id(id).unwrap();
        assert_eq!(
            s.deviations,
            vec![(by_id("joint_2.a"), 2e-3), (by_id("joint_3.theta"), -3e-3)]
        );
        let random = s.random.unwrap();
        assert_eq!(
            random.params.len(),
            6,
            "the identified parameters by default"
        );
        assert!((random.length_m - 1e-4).abs() < 1e-18 && (random.angle_rad - 2e-4).abs() < 1e-18);
        assert_eq!(
            (s.seed, s.poses_per_batch, s.batches, s.validation_poses),
            (3, 12, 2, 100)
        );
        let only = spec("{seed: 3, poses: 5, random: {length: 1 mm, angle: 1 mrad, parameters: [joint_2.a, joints.d]}}").unwrap();
        let ids: Vec<String> = only
            .random
            .unwrap()
            .params
            .iter()
            .map(|&p| nominal.param_id(p))
            .collect();
        assert!(ids.contains(&"joint_2.a".to_string()), "{ids:?}");
        assert!(
            ids.len() >= 6 && ids.iter().all(|id| id == "joint_2.a" || id.ends_with(".d")),
            "{ids:?}"
        );
    }

    #[test]
    fn a_simulation_that_cannot_run_names_its_key() {
        for (sim, key) in [
            (
                "{seed: 1, poses: 5, poses_file: p.csv}",
                "measurements.source.simulate",
            ),
            ("{seed: 1}", "measurements.source.simulate"),
            ("{seed: 1, poses: 0}", "measurements.source.simulate"),
            ("{seed: 1, poses: 2000000}", "measurements.source.simulate"),
            (
                "{seed: 1, poses: 5, deviations: {joint_9.a: 1 mm}}",
                "measurements.source.simulate.deviations",
            ),
            (
                "{seed: 1, poses: 5, deviations: {joint_2.a: 1 mrad}}",
                "measurements.source.simulate.deviations.joint_2.a",
            ),
            (
                "{seed: 1, poses: 5, outliers: {fraction: 1.5, size: 1 mm}}",
                "measurements.source.simulate.outliers.fraction",
            ),
            (
                "{seed: 1, poses_file: p.csv, batches: 2}",
                "measurements.source.simulate.batches",
            ),
        ] {
            match spec(sim).unwrap_err() {
                ConfigError::Setting { key: k, .. } => assert_eq!(k, key, "{sim}"),
                other => panic!("{sim}: {other}"),
            }
        }
    }
}
