//! `robocal run`: the whole calibration described by a configuration file.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{anyhow, bail, Context};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use robocal_model::export::{calibrated_urdf, non_exportable};
use robocal_model::{urdf, KinematicModel, Param, RowParam, SerialChain};
use robocal_solver::calibrate::{holdout, kfold, loo, CrossValidation, Fit, ModelSelection, Plan};
use robocal_solver::compensate::{compensate, target_error, IkOptions, Target};
use robocal_solver::identify::describe_unidentified;
use robocal_solver::measurement::{position_errors, rms_max};
use robocal_solver::measurement_file::{self, FileLayout, MeasurementFile};
use robocal_solver::simulate::{simulate, RandomDeviations, SimulationSpec};
use robocal_solver::Observation;
use robocal_solver::{
    Calibration, Estimate, ExpectedSize, Frames, IdentifyOptions, Loss, MeasurementKind,
    MeasurementSetup, Method, Noise, Problem, Robust, RobustScale, Scheme, Select, Status, Unknown,
};

use crate::config::{self, Config, KindConfig};
use crate::units::Dimension;
use crate::{FailExt, Failure};

/// Arguments of `robocal run`.
#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// Configuration file (YAML; see configs/README.md).
    config: PathBuf,
    /// Output folder (default: the config's output.dir, else `out/<config name>`).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Overwrite output files that robocal did not write (or that were changed since).
    #[arg(long)]
    force: bool,
    /// Accept a poor calibration (not converged, fit above the declared
    /// noise, or validation much worse than predicted): write its URDF and exit 0.
    #[arg(long)]
    allow_poor: bool,
}

/// Everything a run decided and computed.
pub struct Run {
    /// The configuration as read.
    pub config: Config,
    /// Folder of the configuration file.
    pub config_dir: PathBuf,
    /// URDF path and text.
    pub urdf_path: PathBuf,
    /// The URDF text.
    pub urdf_text: String,
    /// The parsed tree.
    pub tree: robocal_model::RobotTree,
    /// The chain calibrated.
    pub chain: SerialChain,
    /// Its nominal model.
    pub nominal: KinematicModel,
    /// Unknowns to identify, canonical order.
    pub params: Vec<Unknown>,
    /// Notes for the user (parameters left out, ...).
    pub notes: Vec<String>,
    /// The measurement setup.
    pub setup: MeasurementSetup,
    /// The frames between robot and instrument: the truth of a simulation
    /// and the start of identification.
    pub frames: Frames,
    /// Simulation specification.
    pub spec: SimulationSpec,
    /// Identification options.
    pub options: IdentifyOptions,
    /// The whole calibration plan (frames, candidates, selection).
    pub plan: Plan,
    /// Measurements read from a file, if the source is one.
    pub file_data: Option<MeasurementFile>,
    /// How to validate.
    pub validation: Option<Validation>,
}

/// A validation scheme.
#[derive(Clone, Debug)]
pub enum Validation {
    /// Leave-one-out cross-validation.
    Loo,
    /// K-fold cross-validation over a seeded permutation.
    Kfold {
        /// Folds.
        k: usize,
        /// Seed.
        seed: u64,
    },
    /// One held-out random fraction.
    Holdout {
        /// Fraction held out.
        fraction: f64,
        /// Seed.
        seed: u64,
    },
    /// A separate measurement file.
    File(PathBuf, Vec<Observation>),
}

impl Run {
    /// Every file the run reads: the configuration, the URDF, measurement files.
    pub fn input_paths(&self, config_path: &Path) -> Vec<PathBuf> {
        let mut paths = vec![config_path.to_path_buf(), self.urdf_path.clone()];
        if let Some(f) = &self.config.measurements.source.file {
            paths.push(self.config_dir.join(&f.path));
        }
        if let Some(Validation::File(p, _)) = &self.validation {
            paths.push(p.clone());
        }
        paths
    }
}

impl Validation {
    /// `loo`, `kfold`, `holdout` or `file`.
    pub fn kind(&self) -> &'static str {
        match self {
            Validation::Loo => "loo",
            Validation::Kfold { .. } => "kfold",
            Validation::Holdout { .. } => "holdout",
            Validation::File(..) => "file",
        }
    }

    /// Held-out index sets for `n` poses (empty for a file).
    pub fn folds(&self, n: usize) -> Vec<Vec<usize>> {
        match *self {
            Validation::Loo => loo(n),
            Validation::Kfold { k, seed } => kfold(n, k, seed),
            Validation::Holdout { fraction, seed } => holdout(n, fraction, seed),
            Validation::File(..) => Vec::new(),
        }
    }
}

/// Reads a measurement file as the configuration says.
fn read_measurement_file(
    path: &Path,
    f: &config::FileConfig,
    chain: &SerialChain,
    kind: MeasurementKind,
    cfg: &str,
    notes: &mut Vec<String>,
) -> anyhow::Result<MeasurementFile> {
    let unit = |name: &Option<String>,
                default: &str,
                table: &[(&str, f64)],
                what: &str|
     -> anyhow::Result<f64> {
        let name = name.as_deref().unwrap_or(default);
        table
            .iter()
            .find(|(n, _)| *n == name)
            .map(|&(_, v)| v)
            .ok_or_else(|| {
                anyhow!("{cfg}: measurements.source.file.units.{what}: unknown unit '{name}'")
            })
    };
    let units = f.units.as_ref();
    let layout = FileLayout {
        length_unit_m: unit(
            &units.and_then(|u| u.length.clone()),
            "m",
            &[("m", 1.0), ("mm", 1e-3)],
            "length",
        )?,
        angle_unit_rad: unit(
            &units.and_then(|u| u.angle.clone()),
            "rad",
            &[("rad", 1.0), ("deg", std::f64::consts::PI / 180.0)],
            "angle",
        )?,
        markers: f.markers.clone(),
        ignore_extra_columns: f.ignore_extra_columns,
        orientation: kind == MeasurementKind::Pose,
    };
    let text = crate::files::read_text(path, crate::files::MAX_MEASUREMENT_BYTES)
        .with_context(|| format!("{cfg}: measurements.source.file"))?;
    let joints: Vec<(&str, bool)> = chain
        .joints
        .iter()
        .map(|j| {
            (
                j.name.as_str(),
                j.kind == robocal_model::JointKind::Prismatic,
            )
        })
        .collect();
    let data = measurement_file::read(&text, &joints, &layout)
        .with_context(|| format!("{}", path.display()))?;
    if data.observations.is_empty() {
        bail!("{}: no measurements", path.display());
    }
    check_joint_limits(path, &data, chain, f.joint_limits, notes)?;
    // A length unit mix-up scales the measured points by ~1000 against the
    // robot's own motion; markers sit near the tip, so the two spreads agree
    // within a small factor for sound data.
    let model = KinematicModel::from_chain(chain);
    let ratio = robocal_solver::frames_start::scale_ratio(&model, &data.observations);
    if !(0.05..=20.0).contains(&ratio) {
        let reach = chain.reach();
        if reach > SerialChain::PLAUSIBLE_REACH_M {
            bail!(
                "{}: the measured points spread {ratio:.3e} times as far as the robot's tip moves, and the URDF's links add up to {reach:.1} m: the URDF is probably written in millimetres (URDF lengths are metres)",
                path.display()
            );
        }
        bail!(
            "{}: the measured points spread {ratio:.3e} times as far as the robot's tip moves; the file's length unit is probably not {}: set measurements.source.file.units.length",
            path.display(),
            if layout.length_unit_m == 1.0 { "m (mm?)" } else { "mm (m?)" }
        );
    }
    Ok(data)
}

/// Applies `measurements.source.file.joint_limits` to the rows of `data`.
fn check_joint_limits(
    path: &Path,
    data: &MeasurementFile,
    chain: &SerialChain,
    policy: config::JointLimitsConfig,
    notes: &mut Vec<String>,
) -> anyhow::Result<()> {
    if policy == config::JointLimitsConfig::Ignore {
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
                let unit = match j.kind {
                    robocal_model::JointKind::Revolute => "rad",
                    robocal_model::JointKind::Prismatic => "m",
                };
                let bound = |b: Option<f64>| b.map_or("-".to_string(), |v| format!("{v:.4}"));
                outside.push(format!(
                    "{} line {}: joint '{}' = {q:.4} {unit} is outside its URDF limits [{}, {}] {unit}",
                    path.display(),
                    obs.line.unwrap_or(row + 2),
                    j.name,
                    bound(j.lower),
                    bound(j.upper)
                ));
            }
        }
    }
    let Some(first) = outside.first() else {
        return Ok(());
    };
    if policy == config::JointLimitsConfig::Error {
        bail!("{first} (measurements.source.file.joint_limits: error; `warn` keeps such rows)");
    }
    let more = match outside.len() {
        1 => String::new(),
        n => format!(" (and {} more)", n - 1),
    };
    notes.push(format!(
        "{first}{more}; the rows are used (measurements.source.file.joint_limits: warn)"
    ));
    Ok(())
}

fn validation_plan(
    v: &config::ValidationConfig,
    config_dir: &Path,
    chain: &SerialChain,
    kind: MeasurementKind,
    file_cfg: Option<&config::FileConfig>,
    cfg: &str,
    notes: &mut Vec<String>,
) -> anyhow::Result<Validation> {
    let given = [
        v.loo.is_some(),
        v.kfold.is_some(),
        v.holdout.is_some(),
        v.file.is_some(),
    ]
    .iter()
    .filter(|&&b| b)
    .count();
    if given != 1 {
        bail!("{cfg}: validation: give exactly one of loo, kfold, holdout, file");
    }
    let seed = v.seed.unwrap_or(0);
    if v.loo == Some(true) {
        return Ok(Validation::Loo);
    }
    if v.loo == Some(false) {
        bail!("{cfg}: validation.loo: write `loo: true` or leave validation out");
    }
    if let Some(k) = v.kfold {
        if k < 2 {
            bail!("{cfg}: validation.kfold must be at least 2, got {k}");
        }
        return Ok(Validation::Kfold { k, seed });
    }
    if let Some(fr) = v.holdout {
        if !(fr > 0.0 && fr < 1.0) {
            bail!("{cfg}: validation.holdout must be a fraction between 0 and 1, got {fr}");
        }
        return Ok(Validation::Holdout { fraction: fr, seed });
    }
    let path = config_dir.join(
        v.file
            .as_ref()
            .ok_or_else(|| anyhow!("{cfg}: validation: nothing given"))?,
    );
    let f = file_cfg.ok_or_else(|| {
        anyhow!("{cfg}: validation.file needs a file source (its layout options are reused)")
    })?;
    let data = read_measurement_file(&path, f, chain, kind, cfg, notes)?;
    Ok(Validation::File(path, data.observations))
}

fn param_set(model: &KinematicModel, word: &str) -> Result<Vec<Param>, String> {
    let all = model.parameters();
    let row = |p: RowParam| -> Vec<Param> {
        all.iter()
            .copied()
            .filter(|q| matches!(q, Param::Row(_, r) if *r == p))
            .collect()
    };
    Ok(match word {
        "all" | "complete" => all,
        "base" => all.iter().copied().filter(|p| matches!(p, Param::Base(_))).collect(),
        "tool" => all.iter().copied().filter(|p| matches!(p, Param::Tool(_))).collect(),
        "joints" => all.iter().copied().filter(|p| matches!(p, Param::Row(..))).collect(),
        "joints.theta" => row(RowParam::Theta),
        "joints.d" => row(RowParam::D),
        "joints.a" => row(RowParam::A),
        "joints.alpha" => row(RowParam::Alpha),
        "joints.beta" => row(RowParam::Beta),
        id => vec![model.param_by_id(id).map_err(|e| {
            format!("{e} (shorthands: all, base, tool, joints, joints.theta, joints.d, joints.a, joints.alpha, joints.beta)")
        })?],
    })
}

fn is_shorthand(word: &str) -> bool {
    matches!(
        word,
        "all"
            | "complete"
            | "base"
            | "tool"
            | "joints"
            | "joints.theta"
            | "joints.d"
            | "joints.a"
            | "joints.alpha"
            | "joints.beta"
    )
}

/// Most poses a simulation may ask for (per campaign and for validation).
pub const MAX_SIMULATED_POSES: usize = 1_000_000;

/// Most iterations `solver.max_iterations` may ask for.
pub const MAX_ITERATIONS: usize = 10_000;

/// Reads the configuration and everything it names; no computation yet.
pub fn prepare(config_path: &Path) -> anyhow::Result<Run> {
    let (config, config_dir) = config::load(config_path)?;
    let cfg = config_path.display();
    let urdf_path = config_dir.join(&config.robot.urdf);
    let bytes = urdf::read_bytes(&urdf_path).map_err(|e| match e {
        robocal_model::ModelError::Io { .. } => anyhow!("{cfg}: robot.urdf: {e}"),
        e => anyhow!("{}: {e}", urdf_path.display()),
    })?;
    let tree = urdf::parse_bytes(&bytes).with_context(|| format!("{}", urdf_path.display()))?;
    let urdf_text = String::from_utf8_lossy(&bytes).into_owned();
    let chain = SerialChain::from_tree(
        &tree,
        config.robot.base.as_deref(),
        config.robot.tip.as_deref(),
    )
    .with_context(|| format!("{}", urdf_path.display()))?;
    let nominal = KinematicModel::from_chain(&chain);

    // Parameters: the union of `identify`, minus `exclude`, canonical order.
    let mut notes = Vec::new();
    let reach = chain.reach();
    if reach > SerialChain::PLAUSIBLE_REACH_M {
        notes.push(format!(
            "{}: the chain's links add up to {reach:.1} m, implausible for an arm: URDF lengths are metres; is this file written in millimetres?",
            urdf_path.display()
        ));
    }
    let blocked: BTreeSet<Param> = non_exportable(&chain, &nominal).into_iter().collect();
    let mut chosen = BTreeSet::new();
    for word in &config.parameters.identify {
        let set =
            param_set(&nominal, word).map_err(|e| anyhow!("{cfg}: parameters.identify: {e}"))?;
        for p in set {
            if blocked.contains(&p) {
                if !is_shorthand(word) {
                    bail!(
                        "{cfg}: parameters.identify: {} cannot be written to the calibrated URDF: the tip link '{}' is the child of moving joint '{}'; choose a tip link below a fixed joint",
                        nominal.param_id(p),
                        chain.tip_link,
                        chain.path.last().cloned().unwrap_or_default()
                    );
                }
                continue;
            }
            chosen.insert(p);
        }
    }
    let left_out: Vec<String> = blocked
        .iter()
        .filter(|p| {
            config
                .parameters
                .identify
                .iter()
                .any(|w| is_shorthand(w) && param_set(&nominal, w).is_ok_and(|s| s.contains(p)))
        })
        .map(|&p| nominal.param_id(p))
        .collect();
    if !left_out.is_empty() {
        notes.push(format!(
            "left out {}: the tip link '{}' is the child of the last moving joint, so the calibrated URDF could not hold them",
            left_out.join(", "),
            chain.tip_link
        ));
    }
    for word in &config.parameters.exclude {
        let set =
            param_set(&nominal, word).map_err(|e| anyhow!("{cfg}: parameters.exclude: {e}"))?;
        for p in set {
            chosen.remove(&p);
        }
    }
    let order = nominal.parameters();
    let params: Vec<Param> = order
        .iter()
        .copied()
        .filter(|p| chosen.contains(p))
        .collect();
    let unknowns: Vec<Unknown> = params.iter().map(|&p| Unknown::Model(p)).collect();
    if params.is_empty() {
        bail!("{cfg}: parameters.identify: no parameter selected");
    }

    // Measurement setup.
    let m = &config.measurements;
    let point = match &m.point {
        Some(v) => v.get(Dimension::Length, &format!("{cfg}: measurements.point"))?,
        None => [0.0; 3],
    };
    let position_m = m.noise.position.get(
        Dimension::Length,
        &format!("{cfg}: measurements.noise.position"),
    )?;
    if position_m <= 0.0 {
        bail!("{cfg}: measurements.noise.position must be positive, got {} (a noise-free instrument does not exist; use e.g. 0.01 mm)", m.noise.position.written);
    }
    let kind = match m.kind {
        KindConfig::Position => MeasurementKind::Position,
        KindConfig::Pose => MeasurementKind::Pose,
    };
    let orientation_rad = match (&m.noise.orientation, kind) {
        (Some(q), _) => {
            let v = q.get(
                Dimension::Angle,
                &format!("{cfg}: measurements.noise.orientation"),
            )?;
            if v <= 0.0 {
                bail!(
                    "{cfg}: measurements.noise.orientation must be positive, got {}",
                    q.written
                );
            }
            v
        }
        (None, MeasurementKind::Pose) => {
            bail!("{cfg}: measurements.noise.orientation is required for pose measurements")
        }
        (None, MeasurementKind::Position) => 1.0,
    };
    let setup = MeasurementSetup {
        kind,
        noise: Noise {
            position_m,
            orientation_rad,
        },
    };
    let mut frames = Frames::single_point(Vector3::new(point[0], point[1], point[2]));

    // Source: a simulation or a measurement file.
    let (sim, file_cfg) = match (&m.source.simulate, &m.source.file) {
        (Some(sim), None) => (Some(sim), None),
        (None, Some(f)) => (None, Some(f)),
        _ => bail!("{cfg}: measurements.source: give exactly one of `simulate:` or `file:`"),
    };
    let mut file_data = None;
    let spec = if let Some(sim) = sim {
        if let Some(f) = &sim.frame {
            let xyz = f
                .xyz
                .get(Dimension::Length, &format!("{cfg}: simulate.frame.xyz"))?;
            let rpy = f
                .rpy
                .get(Dimension::Angle, &format!("{cfg}: simulate.frame.rpy"))?;
            frames.frame = robocal_model::XyzRpy { xyz, rpy }.to_isometry();
        }
        if let Some(list) = &sim.markers {
            if list.is_empty() {
                bail!("{cfg}: simulate.markers: give at least one marker");
            }
            frames.markers = list
                .iter()
                .map(|v| {
                    let p = v.get(Dimension::Length, &format!("{cfg}: simulate.markers"))?;
                    Ok(Isometry3::translation(p[0], p[1], p[2]))
                })
                .collect::<anyhow::Result<_>>()?;
        }
        if sim.poses == 0 || sim.batches == 0 {
            bail!("{cfg}: measurements.source.simulate: poses and batches must be at least 1 (got {} poses, {} batches)", sim.poses, sim.batches);
        }
        let total = sim.poses.saturating_mul(sim.batches);
        if total > MAX_SIMULATED_POSES || sim.validation_poses > MAX_SIMULATED_POSES {
            bail!(
                "{cfg}: measurements.source.simulate: {} poses × {} batches and {} validation poses: at most {MAX_SIMULATED_POSES} of each",
                sim.poses, sim.batches, sim.validation_poses
            );
        }
        let mut deviations = Vec::new();
        for (id, q) in &sim.deviations {
            let p = nominal
                .param_by_id(id)
                .map_err(|e| anyhow!("{cfg}: measurements.source.simulate.deviations: {e}"))?;
            let dim = if p.is_angle() {
                Dimension::Angle
            } else {
                Dimension::Length
            };
            deviations.push((p, q.get(dim, &format!("{cfg}: deviation of {id}"))?));
        }
        let random = match &sim.random {
            Some(r) => {
                let params =
                    match &r.parameters {
                        Some(words) => {
                            let mut out = Vec::new();
                            for w in words {
                                out.extend(param_set(&nominal, w).map_err(|e| {
                                    anyhow!("{cfg}: simulate.random.parameters: {e}")
                                })?);
                            }
                            out
                        }
                        None => params.clone(),
                    };
                Some(RandomDeviations {
                    params,
                    length_m: r
                        .length
                        .get(Dimension::Length, &format!("{cfg}: simulate.random.length"))?,
                    angle_rad: r
                        .angle
                        .get(Dimension::Angle, &format!("{cfg}: simulate.random.angle"))?,
                })
            }
            None => None,
        };
        SimulationSpec {
            deviations,
            random,
            seed: sim.seed,
            noise_seed: None,
            batches: sim.batches,
            poses_per_batch: sim.poses,
            validation_poses: sim.validation_poses,
            outliers: match &sim.outliers {
                Some(o) => {
                    if !(0.0..=1.0).contains(&o.fraction) {
                        bail!(
                            "{cfg}: simulate.outliers.fraction must be between 0 and 1, got {}",
                            o.fraction
                        );
                    }
                    Some((
                        o.fraction,
                        o.size
                            .get(Dimension::Length, &format!("{cfg}: simulate.outliers.size"))?,
                    ))
                }
                None => None,
            },
        }
    } else {
        let f = file_cfg.ok_or_else(|| anyhow!("{cfg}: measurements.source: no source"))?;
        let data = read_measurement_file(
            &config_dir.join(&f.path),
            f,
            &chain,
            kind,
            &cfg.to_string(),
            &mut notes,
        )?;
        let spec = SimulationSpec {
            deviations: Vec::new(),
            random: None,
            seed: 0,
            noise_seed: None,
            batches: 1,
            poses_per_batch: data.observations.len(),
            validation_poses: 0,
            outliers: None,
        };
        file_data = Some(data);
        spec
    };
    let n_markers = file_data
        .as_ref()
        .map_or(frames.markers.len(), |d| d.markers.len());
    let estimate_frames = match m.frames {
        Some(config::FramesMode::Estimate) => true,
        Some(config::FramesMode::Known) => false,
        None => file_data.is_some(),
    };
    if estimate_frames && file_data.is_some() && m.point.is_some() {
        notes.push(
            "measurements.point is not used: with frames: estimate the marker offsets on the tip link are estimated from the data".into(),
        );
    }
    let frame_guess = match &m.frame_guess {
        Some(g) => {
            let xyz = g.xyz.get(
                Dimension::Length,
                &format!("{cfg}: measurements.frame_guess.xyz"),
            )?;
            let rpy = g.rpy.get(
                Dimension::Angle,
                &format!("{cfg}: measurements.frame_guess.rpy"),
            )?;
            Some(robocal_model::XyzRpy { xyz, rpy }.to_isometry())
        }
        None => None,
    };

    // Solver.
    let s = &config.solver;
    let mut options = IdentifyOptions {
        method: match s.method {
            config::MethodConfig::GaussNewton => Method::GaussNewton,
            config::MethodConfig::LevenbergMarquardt => Method::LevenbergMarquardt,
        },
        select: match s.select {
            config::SelectConfig::Auto => Select::Auto,
            config::SelectConfig::Strict => Select::Strict,
        },
        scheme: match sim.map_or(config::FitConfig::Cumulative, |s| s.fit) {
            config::FitConfig::Cumulative => Scheme::Cumulative,
            config::FitConfig::Newest => Scheme::Newest,
        },
        ..IdentifyOptions::default()
    };
    if let Some(r) = &s.robust {
        let scale = match r.scale.dimension {
            None => {
                if r.scale.si.is_nan() || r.scale.si <= 0.0 {
                    bail!("{cfg}: solver.robust.scale must be positive");
                }
                RobustScale::Median(r.scale.si)
            }
            Some(_) => {
                let l = r
                    .scale
                    .get(Dimension::Length, &format!("{cfg}: solver.robust.scale"))?;
                if l <= 0.0 {
                    bail!("{cfg}: solver.robust.scale must be positive");
                }
                RobustScale::Sigma(l / position_m)
            }
        };
        options.robust = Some(Robust {
            loss: match r.loss {
                config::LossConfig::Huber => Loss::Huber,
                config::LossConfig::Cauchy => Loss::Cauchy,
            },
            scale,
        });
    }
    if let Some(v) = s.max_iterations {
        if v == 0 || v > MAX_ITERATIONS {
            bail!("{cfg}: solver.max_iterations must be between 1 and {MAX_ITERATIONS}, got {v}");
        }
        options.max_iterations = v;
    }
    for (name, value, slot) in [
        ("tolerance", s.tolerance, &mut options.tolerance),
        (
            "rank_tolerance",
            s.rank_tolerance,
            &mut options.rank_tolerance,
        ),
        ("weak_ratio", s.weak_ratio, &mut options.weak_ratio),
    ] {
        if let Some(v) = value {
            if !(v.is_finite() && v > 0.0) {
                bail!("{cfg}: solver.{name} must be a positive number, got {v}");
            }
            if name == "rank_tolerance" && v >= 1.0 {
                bail!("{cfg}: solver.rank_tolerance is relative to the largest pivot and must be below 1 (default 1e-6), got {v}");
            }
            *slot = v;
        }
    }
    if let Some(e) = &s.expected {
        options.expected = ExpectedSize {
            length_m: e
                .length
                .get(Dimension::Length, &format!("{cfg}: solver.expected.length"))?,
            angle_rad: e
                .angle
                .get(Dimension::Angle, &format!("{cfg}: solver.expected.angle"))?,
        };
        if options.expected.length_m <= 0.0 || options.expected.angle_rad <= 0.0 {
            bail!("{cfg}: solver.expected sizes must be positive");
        }
    }
    if options.scheme == Scheme::Newest
        && spec.batches > 1
        && spec.poses_per_batch * kind.equations() < params.len()
    {
        bail!(
            "{cfg}: fit: newest uses one batch of {} poses ({} equations) for {} parameters: use at least {} poses per batch",
            spec.poses_per_batch,
            spec.poses_per_batch * kind.equations(),
            unknowns.len(),
            unknowns.len().div_ceil(kind.equations())
        );
    }
    let row_set = |kinds: &[RowParam]| -> Vec<Unknown> {
        unknowns
            .iter()
            .copied()
            .filter(|u| matches!(u, Unknown::Model(Param::Row(_, r)) if kinds.contains(r)))
            .collect()
    };
    let (candidates, selection) = match config.parameters.select_model {
        config::SelectModelConfig::None => (vec![unknowns.clone()], ModelSelection::None),
        config::SelectModelConfig::BicForward => (vec![unknowns.clone()], ModelSelection::Forward),
        sel @ (config::SelectModelConfig::Bic | config::SelectModelConfig::Cv) => {
            let mut sets = vec![
                Vec::new(),
                row_set(&[RowParam::Theta]),
                row_set(&[RowParam::Theta, RowParam::D, RowParam::A, RowParam::Beta]),
                unknowns.clone(),
            ];
            sets.dedup();
            let how = if sel == config::SelectModelConfig::Bic {
                ModelSelection::Bic
            } else {
                ModelSelection::Cv(5)
            };
            (sets, how)
        }
    };
    let plan = Plan {
        nominal: nominal.clone(),
        setup: setup.clone(),
        known_frames: (!estimate_frames).then(|| frames.clone()),
        frame_guess,
        markers: n_markers,
        candidates,
        selection,
        options: options.clone(),
    };
    let validation = match &config.validation {
        None => None,
        Some(v) => Some(validation_plan(
            v,
            &config_dir,
            &chain,
            kind,
            file_cfg,
            &cfg.to_string(),
            &mut notes,
        )?),
    };
    Ok(Run {
        plan,
        file_data,
        validation,
        config,
        config_dir,
        urdf_path,
        urdf_text,
        tree,
        chain,
        nominal,
        params: unknowns,
        notes,
        setup,
        frames,
        spec,
        options,
    })
}

impl Run {
    /// The identification problem: start at the nominal model and known frames.
    pub fn problem(&self) -> Problem {
        Problem {
            start: Estimate {
                model: self.nominal.clone(),
                frames: self.frames.clone(),
            },
            unknowns: self.params.clone(),
            setup: self.setup.clone(),
        }
    }

    /// The controlled point for compensation: the first marker.
    pub fn marker(&self) -> Isometry3<f64> {
        self.frames
            .markers
            .first()
            .copied()
            .unwrap_or_else(Isometry3::identity)
    }
}

/// Compensation targets and joints, resolved against the model.
fn compensation_plan(run: &Run, cfg: &str) -> anyhow::Result<(Vec<Target>, Vec<usize>)> {
    let Some(c) = &run.config.compensation else {
        return Ok((Vec::new(), Vec::new()));
    };
    let names = run.nominal.joint_names();
    let joints = match &c.joints {
        Some(list) => list
            .iter()
            .map(|j| {
                names.iter().position(|n| n == j).ok_or_else(|| {
                    anyhow!(
                        "{cfg}: compensation.joints: '{j}' is not a moving joint of the chain ({})",
                        names.join(", ")
                    )
                })
            })
            .collect::<anyhow::Result<Vec<_>>>()?,
        None => (0..names.len()).collect(),
    };
    let mut targets = Vec::new();
    for (i, t) in c.targets.iter().enumerate() {
        let p = t.position.get(
            Dimension::Length,
            &format!("{cfg}: compensation.targets[{i}].position"),
        )?;
        let p = Vector3::new(p[0], p[1], p[2]);
        targets.push(match &t.rpy {
            Some(rpy) => {
                let r = rpy.get(
                    Dimension::Angle,
                    &format!("{cfg}: compensation.targets[{i}].rpy"),
                )?;
                Target::Pose(Isometry3::from_parts(
                    Translation3::from(p),
                    UnitQuaternion::from_euler_angles(r[0], r[1], r[2]),
                ))
            }
            None => Target::Position(p),
        });
    }
    Ok((targets, joints))
}

/// One compensated target, with errors on the true robot.
pub struct TargetResult {
    /// The target.
    pub target: Target,
    /// Joint corrections (rad, m), every joint.
    pub correction: Vec<f64>,
    /// Error (m, rad) of the true robot at the nominal IK solution.
    pub before: (f64, f64),
    /// Error (m, rad) of the true robot at the corrected joints.
    pub after: (f64, f64),
    /// Remaining error (m) of the identified model.
    pub residual_m: f64,
}

/// Held-out errors of the configured validation.
pub struct ValidationResult {
    /// `loo`, `kfold`, `holdout`, `file` or `simulated`.
    pub kind: &'static str,
    /// Marker position errors (m) before calibration (frames fitted on nominal geometry).
    pub before_m: Vec<f64>,
    /// Marker position errors (m) after calibration.
    pub after_m: Vec<f64>,
    /// Candidate chosen in each fold (cross-validation with model selection).
    pub chosen: Vec<usize>,
}

/// What a run produced.
pub struct Outcome {
    /// The data fitted, batch by batch.
    pub batches: Vec<Vec<Observation>>,
    /// The true robot (simulations).
    pub truth: Option<KinematicModel>,
    /// Noise-free validation poses of the true robot (simulations).
    pub simulated_validation: Vec<Observation>,
    /// The chosen fit with its model-selection scores.
    pub fit: Fit,
    /// The calibration (the fit's).
    pub calibration: Calibration,
    /// Nominal geometry with the frames fitted (or known): the "before".
    pub baseline: Estimate,
    /// The configured validation, if any.
    pub validation: Option<ValidationResult>,
    /// Compensation results.
    pub compensation: Vec<TargetResult>,
    /// Joints used for compensation.
    pub compensation_joints: Vec<usize>,
    /// The calibrated URDF text.
    pub calibrated_urdf: String,
    /// Seconds spent identifying.
    pub identify_s: f64,
    /// The validation RMS (m) the covariance predicts
    /// ([`crate::report::predicted_validation_rms`]), computed once.
    pub predicted_validation_m: f64,
}

fn identify_failure(cfg: &str, e: robocal_solver::IdentifyError) -> Failure {
    match e {
        robocal_solver::IdentifyError::TooFewEquations { .. }
        | robocal_solver::IdentifyError::NoParameters => Failure::input(anyhow!("{cfg}: {e}")),
        e => Failure::calibration(anyhow!("{cfg}: calibration failed: {e}")),
    }
}

/// Measures (or reads), identifies, validates, compensates and exports.
pub fn execute(run: &Run, cfg: &str) -> Result<Outcome, Failure> {
    let (targets, joints) = compensation_plan(run, cfg).input()?;
    let (batches, truth, simulated_validation) = match &run.file_data {
        Some(data) => (vec![data.observations.clone()], None, Vec::new()),
        None => {
            let sim = simulate(&run.nominal, &run.frames, &run.setup, &run.spec);
            (sim.batches, Some(sim.truth), sim.validation)
        }
    };
    let t0 = Instant::now();
    let fit = run
        .plan
        .fit(&batches)
        .map_err(|e| identify_failure(cfg, e))?;
    let identify_s = t0.elapsed().as_secs_f64();
    let calibration = fit.calibration.clone();
    let all: Vec<Observation> = batches.iter().flatten().cloned().collect();
    let baseline = run
        .plan
        .baseline(&all)
        .map_err(|e| identify_failure(cfg, e))?;
    let validation = match &run.validation {
        None if truth.is_some() => {
            let after = &calibration.estimate;
            // The true robot is measured through the true frames; with
            // estimated frames the estimate's own frames are compared.
            Some(ValidationResult {
                kind: "simulated",
                before_m: position_errors(&baseline.model, &baseline.frames, &simulated_validation),
                after_m: position_errors(&after.model, &after.frames, &simulated_validation),
                chosen: Vec::new(),
            })
        }
        None => None,
        Some(Validation::File(_, obs)) => {
            let after = &calibration.estimate;
            Some(ValidationResult {
                kind: "file",
                before_m: position_errors(&baseline.model, &baseline.frames, obs),
                after_m: position_errors(&after.model, &after.frames, obs),
                chosen: Vec::new(),
            })
        }
        Some(v) => {
            if let Validation::Kfold { k, .. } = v {
                if *k > all.len() {
                    return Err(Failure::input(anyhow!(
                        "{cfg}: validation.kfold: {k} folds for {} poses; use at most one fold a pose (or loo: true)",
                        all.len()
                    )));
                }
            }
            let folds = v.folds(all.len());
            let CrossValidation {
                before_m,
                after_m,
                chosen,
            } = run
                .plan
                .cross_validate(&all, &folds)
                .map_err(|e| identify_failure(cfg, e))?;
            Some(ValidationResult {
                kind: v.kind(),
                before_m,
                after_m,
                chosen,
            })
        }
    };
    let marker = calibration
        .estimate
        .frames
        .markers
        .first()
        .copied()
        .unwrap_or_else(Isometry3::identity);
    let judge = truth
        .clone()
        .unwrap_or_else(|| calibration.estimate.model.clone());
    let mut compensation = Vec::new();
    for target in &targets {
        let c = compensate(
            &run.nominal,
            &calibration.estimate.model,
            &marker,
            target,
            &joints,
            &IkOptions::default(),
        )
        .map_err(|e| {
            let t = target.position() * 1e3;
            Failure::calibration(anyhow!(
                "{cfg}: compensation target ({:.3}, {:.3}, {:.3}) mm: {e}",
                t.x,
                t.y,
                t.z
            ))
        })?;
        compensation.push(TargetResult {
            target: *target,
            correction: c.correction(),
            before: target_error(&judge, &marker, target, &c.q_nominal),
            after: target_error(&judge, &marker, target, &c.q_corrected),
            residual_m: c.residual_m,
        });
    }
    let calibrated_urdf = calibrated_urdf(
        &run.urdf_text,
        &run.tree,
        &run.chain,
        &run.nominal,
        &calibration.estimate.model,
    )
    .map_err(|e| Failure::calibration(anyhow!("{}: {e}", run.urdf_path.display())))?;
    let mut outcome = Outcome {
        batches,
        truth,
        simulated_validation,
        fit,
        baseline,
        validation,
        calibration,
        compensation,
        compensation_joints: joints,
        calibrated_urdf,
        identify_s,
        predicted_validation_m: 0.0,
    };
    outcome.predicted_validation_m = crate::report::predicted_validation_rms(run, &outcome);
    Ok(outcome)
}

/// Runs `robocal run`.
pub fn run(args: &RunArgs) -> Result<(), Failure> {
    let t0 = Instant::now();
    let cfg = args.config.display().to_string();
    let run = prepare(&args.config).input()?;
    let out_dir = match (&args.out, &run.config.output.dir) {
        (Some(d), _) => d.clone(),
        (None, Some(d)) => run.config_dir.join(d),
        (None, None) => PathBuf::from("out").join(
            args.config
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "run".into()),
        ),
    };
    let report_path = out_dir.join(
        run.config
            .output
            .report
            .clone()
            .unwrap_or_else(|| "report.json".into()),
    );
    let urdf_name = run
        .config
        .output
        .urdf
        .clone()
        .unwrap_or_else(|| format!("{}_calibrated.urdf", run.chain.robot));
    let urdf_out = out_dir.join(urdf_name);
    let timing_path = report_path.with_file_name(crate::report::TIMING_FILE);
    let inputs = run.input_paths(&args.config);
    if out_dir.exists() && !out_dir.is_dir() {
        let what = if inputs.iter().any(|i| crate::files::same_file(i, &out_dir)) {
            "an input file"
        } else {
            "a file"
        };
        return Err(Failure::input(anyhow!(
            "the output folder {} is {what}, not a folder; choose another --out",
            out_dir.display()
        )));
    }
    crate::files::check_not_inputs(
        &[&report_path, &urdf_out, &timing_path],
        &inputs.iter().map(PathBuf::as_path).collect::<Vec<_>>(),
    )
    .input()?;
    // Fail before the computation, not after it: the files in the way.
    crate::files::check_writable(&[&urdf_out, &report_path, &timing_path], args.force).input()?;
    let outcome = execute(&run, &cfg)?;
    let problems = crate::quality::problems(&run, &outcome);
    let accepted = problems.is_empty() || args.allow_poor;
    let report = crate::report::report(
        &run,
        &outcome,
        accepted.then_some(urdf_out.as_path()),
        &problems,
    );
    let timing = crate::report::timing(&outcome, t0.elapsed().as_secs_f64());
    let pretty = |v: &serde_json::Value| -> Result<Vec<u8>, Failure> {
        let mut text =
            serde_json::to_string_pretty(v).map_err(|e| Failure::calibration(e.into()))?;
        text.push('\n');
        Ok(text.into_bytes())
    };
    let mut outputs = vec![
        (report_path.clone(), pretty(&report)?),
        (timing_path.clone(), pretty(&timing)?),
    ];
    if accepted {
        outputs.insert(
            0,
            (
                urdf_out.clone(),
                outcome.calibrated_urdf.clone().into_bytes(),
            ),
        );
    }
    let withdraw = if accepted {
        Vec::new()
    } else {
        vec![urdf_out.clone()]
    };
    let removed = crate::files::write_outputs(&outputs, &withdraw, args.force).input()?;
    let written: Vec<&Path> = outputs.iter().map(|(p, _)| p.as_path()).collect();
    print!("{}", crate::report::summary(&run, &outcome, &written));
    for r in &removed {
        println!(
            "removed {} (the previous run's, superseded by this poor one)",
            r.display()
        );
    }
    if problems.is_empty() {
        return Ok(());
    }
    let list: String = problems.iter().map(|p| format!("\n  - {p}")).collect();
    if args.allow_poor {
        eprintln!("warning: poor calibration, accepted by --allow-poor:{list}");
        return Ok(());
    }
    Err(Failure {
        code: crate::quality::POOR_EXIT_CODE,
        error: anyhow!(
            "{cfg}: poor calibration, so {} was not written:{list}\n\
             {} says more; --allow-poor accepts the calibration and writes the URDF",
            urdf_out.display(),
            report_path.display()
        ),
    })
}

/// Ids of parameters with `status`.
pub fn ids_with(run: &Run, cal: &Calibration, status: Status) -> Vec<String> {
    cal.params
        .iter()
        .zip(&cal.status)
        .filter(|(_, s)| **s == status)
        .map(|(&u, _)| u.id(&run.nominal))
        .collect()
}

/// Descriptions of unidentifiable parameters.
pub fn unidentified_details(run: &Run, cal: &Calibration) -> Vec<String> {
    cal.identifiability
        .unidentified
        .iter()
        .map(|u| describe_unidentified(&run.nominal, &cal.params, u))
        .collect()
}

/// Fit position errors (m): (before, after) on the fitted poses.
pub fn error_sets(run: &Run, outcome: &Outcome) -> [Vec<f64>; 2] {
    let fitted: Vec<_> = match run.options.scheme {
        Scheme::Cumulative => outcome.batches.iter().flatten().cloned().collect(),
        Scheme::Newest => outcome.batches.last().cloned().unwrap_or_default(),
    };
    let (b, a) = (&outcome.baseline, &outcome.calibration.estimate);
    [
        position_errors(&b.model, &b.frames, &fitted),
        position_errors(&a.model, &a.frames, &fitted),
    ]
}

/// The paper's stopping rule (dζ < tolerance in mm and mrad), applied to the
/// parameters that end identifiable and not weak.
pub struct PaperCheck {
    /// Largest step (mm or mrad) of those parameters, per iteration.
    pub steps: Vec<f64>,
    /// The tolerance (mm, mrad).
    pub tolerance: f64,
    /// First 1-based iteration whose step is below the tolerance.
    pub first_below: Option<usize>,
    /// Largest step at the last batch iteration.
    pub last_batch_step: f64,
}

/// The paper's rule, for multi-batch campaigns.
pub fn paper_check(run: &Run, cal: &Calibration) -> Option<PaperCheck> {
    let n = run.spec.batches;
    if n < 2 {
        return None;
    }
    let tolerance = run.config.solver.paper_tolerance.unwrap_or(0.01);
    let steps: Vec<f64> = cal
        .iterations
        .iter()
        .map(|it| {
            it.step
                .iter()
                .zip(&cal.status)
                .filter(|(_, s)| **s == Status::Identifiable)
                .map(|(d, _)| d.abs() * 1e3)
                .fold(0.0, f64::max)
        })
        .collect();
    let last_batch = cal.iterations.iter().rposition(|i| i.batch == Some(n))?;
    Some(PaperCheck {
        first_below: steps.iter().position(|&s| s < tolerance).map(|k| k + 1),
        last_batch_step: steps[last_batch],
        steps,
        tolerance,
    })
}

/// (RMS, max) of errors.
pub fn stats(errors: &[f64]) -> (f64, f64) {
    rms_max(errors)
}
