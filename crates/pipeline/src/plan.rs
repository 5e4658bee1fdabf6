//! A run's plan: the configuration checked and resolved against the robot
//! and the data, before any computation.
//!
//! [`ConfigFile::read`] parses the YAML; [`RunPlan::new`] resolves every
//! value to SI, reads the URDF and the measurement files, chooses the
//! parameters and the candidate sets of model selection, and checks the
//! settings against each other. Every problem found is an [`Error`] naming
//! the file and key; legal but suspicious settings become notes.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use robocal_model::export::non_exportable;
use robocal_model::{urdf, KinematicModel, ModelError, Param, RobotTree, RowParam, SerialChain};
use robocal_solver::calibrate::{self, ModelSelection};
use robocal_solver::compensate::Target;
use robocal_solver::prior::{Prior, Sigma};
use robocal_solver::{
    ExpectedSize, Frames, IdentifyOptions, Loss, MeasurementKind, MeasurementSetup, Method, Noise,
    Robust, RobustScale, Scheme, Select, Unknown,
};

use crate::config::{self, Config, KindConfig};
use crate::error::Error;
use crate::exports::{Format, FORMATS};
use crate::inputs::{read_text, sha256_hex, tidy, InputText};
use crate::notes::Note;
use crate::params::{is_shorthand, param_set};
use crate::resolve::Resolver;
use crate::sources::{self, MeasuredFile, Simulated, Source};
use crate::units::Dimension;

/// Smallest instrument noise accepted, m or rad (1 nm, 1 nrad).
pub const MIN_NOISE: f64 = 1e-9;

/// The per-reading residuals written beside the report.
pub const RESIDUALS_FILE: &str = "residuals.csv";

/// The wall-clock timings written beside the report (kept out of it so
/// that the same configuration and seed give byte-identical reports).
pub const TIMING_FILE: &str = "timing.json";

/// The HTML page written beside the report.
pub const HTML_FILE: &str = "report.html";

/// Most iterations `solver.max_iterations` may ask for.
pub const MAX_ITERATIONS: usize = 10_000;

/// A configuration as read, before any check.
#[derive(Debug)]
pub struct ConfigFile {
    /// The file as given (for messages and the report).
    pub path: PathBuf,
    /// The folder the configuration's paths are relative to.
    pub dir: PathBuf,
    /// sha256 of its bytes.
    pub sha256: String,
    /// Its contents.
    pub config: Config,
}

impl ConfigFile {
    /// Reads and parses a configuration file; its paths are relative to its folder.
    pub fn read(path: &Path) -> Result<ConfigFile, Error> {
        let input = read_text(path, config::MAX_CONFIG_BYTES, None)?;
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        ConfigFile::parse(&input.text, path, &dir)
    }

    /// Parses configuration text; `path` names it in messages, `dir` is the
    /// folder its paths are relative to.
    pub fn parse(text: &str, path: &Path, dir: &Path) -> Result<ConfigFile, Error> {
        // A byte-order mark is not YAML's; editors on some systems add one.
        let yaml = text.strip_prefix('\u{feff}').unwrap_or(text);
        if let Some((line, depth)) = config::too_deep(yaml) {
            return Err(Error::TooDeep {
                path: path.to_path_buf(),
                line,
                depth,
            });
        }
        let config = config::parse(yaml).map_err(|cause| Error::Yaml {
            path: path.to_path_buf(),
            cause,
        })?;
        Ok(ConfigFile {
            path: path.to_path_buf(),
            dir: dir.to_path_buf(),
            sha256: sha256_hex(text.as_bytes()),
            config,
        })
    }
}

/// The robot: its URDF, the tree and the chain calibrated.
#[derive(Clone, Debug)]
pub struct Robot {
    /// The URDF as the configuration names it (relative to its folder).
    pub urdf_named: String,
    /// The URDF file, its text and hash.
    pub urdf: InputText,
    /// The parsed tree.
    pub tree: RobotTree,
    /// The chain calibrated.
    pub chain: SerialChain,
}

/// How the calibration is validated.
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
    /// One held-out random fraction of the poses.
    Holdout {
        /// Fraction held out.
        fraction: f64,
        /// Seed.
        seed: u64,
    },
    /// A separate measurement file.
    File(MeasuredFile),
}

impl Validation {
    /// Held-out index sets for `n` poses (empty for a file).
    pub fn folds(&self, n: usize) -> Vec<Vec<usize>> {
        match *self {
            Validation::Loo => calibrate::loo(n),
            Validation::Kfold { k, seed } => calibrate::kfold(n, k, seed),
            Validation::Holdout { fraction, seed } => calibrate::holdout(n, fraction, seed),
            Validation::File(..) => Vec::new(),
        }
    }
}

pub use robocal_solver::compensate::TargetFrame;

/// What to compensate.
#[derive(Clone, Debug)]
pub struct CompensationPlan {
    /// The targets of the first marker, in `frame`.
    pub targets: Vec<Target>,
    /// Indices of the joints the compensation may move.
    pub joints: Vec<usize>,
    /// The frame of the targets.
    pub frame: TargetFrame,
}

/// Everything a run decided before computing.
#[derive(Clone, Debug)]
pub struct RunPlan {
    /// The configuration file (path and hash; its output names).
    pub config_path: PathBuf,
    /// sha256 of the configuration's bytes.
    pub config_sha256: String,
    /// The robot.
    pub robot: Robot,
    /// The identification plan: nominal model, measurement setup, frames,
    /// candidate parameter sets, selection and solver options.
    pub identification: calibrate::Calibrator,
    /// Model selection, as the configuration says it.
    pub select_model: config::SelectModelConfig,
    /// The earlier calibration's report the prior mean comes from, if any.
    pub prior_mean: Option<PriorMean>,
    /// Where the measurements come from.
    pub source: Source,
    /// How to validate.
    pub validation: Option<Validation>,
    /// What to compensate.
    pub compensation: Option<CompensationPlan>,
    /// The paper's stopping rule, mm and mrad.
    pub paper_tolerance: f64,
    /// Output names from the configuration: folder, report, URDF.
    pub output: config::OutputConfig,
    /// The folder of the configuration file.
    pub config_dir: PathBuf,
    /// Notes for the user (parameters left out, suspicious values, ...).
    pub notes: Vec<Note>,
    /// The exports to write (`output.formats`), each once.
    pub formats: Vec<Format>,
    /// `plan:` as written, for `robocal plan` (checked and resolved by
    /// [`crate::planning::prepare`]; a run does not use it).
    pub planning: Option<config::PlanConfig>,
}

impl RunPlan {
    /// Checks and resolves a configuration (reading the files it names).
    pub fn new(file: ConfigFile) -> Result<RunPlan, Error> {
        let ConfigFile {
            path,
            dir,
            sha256,
            config,
        } = file;
        let mut r = Resolver::new(&path);
        check_output_names(&r, &config.output)?;
        let robot = load_robot(&mut r, &config, &dir)?;
        let nominal = KinematicModel::from_chain(&robot.chain);
        let params = select_parameters(&mut r, &config, &robot.chain, &nominal)?;
        let (setup, point) = measurement_setup(&mut r, &config)?;
        let source = measurement_source(
            &mut r, &config, &dir, &robot, &nominal, &setup, &params, point,
        )?;
        let estimate_frames = match config.measurements.frames {
            Some(config::FramesMode::Estimate) => true,
            Some(config::FramesMode::Known) => false,
            None => matches!(source, Source::File(_)),
        };
        let known_frames = known_frames(&r, &source, estimate_frames, point)?;
        if estimate_frames
            && matches!(source, Source::File(_))
            && config.measurements.point.is_some()
        {
            r.notes.push(Note::PointUnused);
        }
        let frame_guess = match &config.measurements.frame_guess {
            Some(g) => Some(sources::pose(&mut r, g, "measurements.frame_guess")?),
            None => None,
        };
        if config.measurements.frame_guess.is_some() && !estimate_frames {
            return Err(r.error(
                "measurements.frame_guess",
                "the frames are known (measurements.frames: known, the default for simulations): a guess would not be used; set frames: estimate or remove the guess",
            ));
        }
        unused_settings(&mut r, &config);
        let mut options = solver_options(&mut r, &config, setup.noise.position_m)?;
        let (prior, prior_mean) = prior(
            &mut r,
            &config,
            &dir,
            &robot.chain,
            &nominal,
            &params,
            options.expected,
        )?;
        options.prior = prior;
        check_newest(&r, &options, &source, setup.kind, params.len())?;
        let (candidates, selection) = candidates(config.parameters.select_model, &params);
        let identification = calibrate::Calibrator {
            nominal,
            setup,
            known_frames,
            frame_guess,
            markers: source.markers(),
            candidates,
            selection,
            options,
        };
        let validation = match &config.validation {
            None => None,
            Some(v) => Some(validation(
                &mut r,
                v,
                &dir,
                &robot.chain,
                &identification,
                &config,
                &source,
            )?),
        };
        crate::limits::check(&r, &identification, &source, validation.as_ref())?;
        let compensation = compensation(&mut r, &config, &identification, estimate_frames)?;
        let formats = formats(&r, &config.output, &robot.chain)?;
        Ok(RunPlan {
            formats,
            config_path: path,
            config_sha256: sha256,
            robot,
            identification,
            select_model: config.parameters.select_model,
            prior_mean,
            source,
            validation,
            compensation,
            paper_tolerance: paper_tolerance(&r, &config)?,
            output: config.output,
            config_dir: dir,
            notes: dedup(r.notes),
            planning: config.plan,
        })
    }

    /// The nominal model.
    pub fn nominal(&self) -> &KinematicModel {
        &self.identification.nominal
    }

    /// The measurement kind and noise.
    pub fn setup(&self) -> &MeasurementSetup {
        &self.identification.setup
    }

    /// The robot parameters the configuration identifies (all candidates'
    /// union: the last candidate), canonical order.
    pub fn parameters(&self) -> &[Unknown] {
        self.identification
            .candidates
            .last()
            .map_or(&[], Vec::as_slice)
    }

    /// Whether the measurement frame and the markers are estimated.
    pub fn frames_estimated(&self) -> bool {
        self.identification.known_frames.is_none()
    }

    /// The simulation, if the measurements are simulated.
    pub fn simulation(&self) -> Option<&Simulated> {
        match &self.source {
            Source::Simulated(s) => Some(s),
            Source::File(_) => None,
        }
    }

    /// The simulation, to change (say, its noise seed, for Monte Carlo runs).
    pub fn simulation_mut(&mut self) -> Option<&mut Simulated> {
        match &mut self.source {
            Source::Simulated(s) => Some(s),
            Source::File(_) => None,
        }
    }

    /// Every file the run reads: the configuration, the URDF, measurement files.
    pub fn input_paths(&self) -> Vec<PathBuf> {
        let mut paths = vec![self.config_path.clone(), self.robot.urdf.path.clone()];
        if let Source::File(f) = &self.source {
            paths.push(f.path.clone());
        }
        if let Some(f) = self.simulation().and_then(|s| s.poses_file.as_ref()) {
            paths.push(f.path.clone());
        }
        if let Some(f) = self.planning.as_ref().and_then(|p| p.candidates.as_ref()) {
            paths.push(crate::inputs::tidy(&self.config_dir.join(f)));
        }
        if let Some(Validation::File(f)) = &self.validation {
            paths.push(f.path.clone());
        }
        if let Some(m) = &self.prior_mean {
            paths.push(m.report.clone());
        }
        paths
    }

    /// The calibrated URDF's file name: `output.urdf`, else
    /// `<robot>_calibrated.urdf` (the robot's name with anything but
    /// letters, digits, `-`, `_` and `.` replaced by `_`, so that a URDF
    /// cannot name a path).
    pub fn urdf_name(&self) -> String {
        self.output.urdf.clone().unwrap_or_else(|| {
            let robot: String = self
                .robot
                .chain
                .robot
                .chars()
                .map(|c| {
                    if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                        c
                    } else {
                        '_'
                    }
                })
                .collect();
            let robot = robot.trim_start_matches('.');
            let robot = if robot.is_empty() { "robot" } else { robot };
            format!("{robot}_calibrated.urdf")
        })
    }

    /// The report's file name: `output.report`, else `report.json`.
    pub fn report_name(&self) -> String {
        self.output
            .report
            .clone()
            .unwrap_or_else(|| "report.json".into())
    }
}

/// `output.report` and `output.urdf` are plain file names inside the
/// output folder: a configuration cannot make robocal write elsewhere.
fn check_output_names(r: &Resolver, output: &config::OutputConfig) -> Result<(), Error> {
    let mut taken = vec![
        ("residuals", RESIDUALS_FILE.to_string()),
        ("timing", TIMING_FILE.to_string()),
        ("HTML report", HTML_FILE.to_string()),
    ];
    for f in FORMATS {
        for name in f.files() {
            taken.push((f.as_str(), name.to_string()));
        }
    }
    for (key, name) in [
        ("output.report", &output.report),
        ("output.urdf", &output.urdf),
    ] {
        let Some(name) = name else { continue };
        robocal_outputs::check_name(name).map_err(|e| r.error(key, e.to_string()))?;
        if let Some((other, _)) = taken.iter().find(|(_, n)| n == name) {
            return Err(r.error(key, format!(
                "'{name}' is also the {other} file's name: two outputs would both be written to it; give them different names"
            )));
        }
        taken.push((key, name.clone()));
    }
    Ok(())
}

/// `output.formats`, each known, applicable to the chain, and once.
fn formats(
    r: &Resolver,
    output: &config::OutputConfig,
    chain: &SerialChain,
) -> Result<Vec<Format>, Error> {
    let mut out = Vec::new();
    for name in &output.formats {
        let f = Format::parse(name).ok_or_else(|| {
            r.error(
                "output.formats",
                format!(
                    "unknown format '{name}' (known: {})",
                    FORMATS.map(Format::as_str).join(", ")
                ),
            )
        })?;
        f.applies_to(chain)
            .map_err(|e| r.error("output.formats", format!("{name}: {e}")))?;
        if !out.contains(&f) {
            out.push(f);
        }
    }
    Ok(out)
}

/// The notes in the order they arose, each once (a validation file that
/// is also the fit's would say everything twice).
fn dedup(notes: Vec<Note>) -> Vec<Note> {
    let mut out: Vec<Note> = Vec::new();
    for n in notes {
        if !out.contains(&n) {
            out.push(n);
        }
    }
    out
}

/// Reads the URDF and extracts the chain.
fn load_robot(r: &mut Resolver, config: &Config, dir: &Path) -> Result<Robot, Error> {
    let path = dir.join(&config.robot.urdf);
    let bytes = urdf::read_bytes(&path).map_err(|e| match e {
        ModelError::Io { path, source } => Error::Read {
            path,
            by: Some(format!("{}: robot.urdf", r.path.display())),
            cause: source,
        },
        cause => Error::Urdf {
            path: path.clone(),
            cause,
        },
    })?;
    let urdf_error = |cause| Error::Urdf {
        path: path.clone(),
        cause,
    };
    let tree = urdf::parse_bytes(&bytes).map_err(urdf_error)?;
    let chain = SerialChain::from_tree(
        &tree,
        config.robot.base.as_deref(),
        config.robot.tip.as_deref(),
    )
    .map_err(|e| match e {
        ModelError::AmbiguousTip { .. } => r.error("robot.tip", format!("{}: {e}", path.display())),
        e => urdf_error(e),
    })?;
    let reach = chain.reach();
    if reach > SerialChain::PLAUSIBLE_REACH_M {
        r.notes.push(Note::ImplausibleReach {
            urdf: tidy(&config.robot.urdf).display().to_string(),
            reach_m: reach,
        });
    }
    Ok(Robot {
        urdf_named: tidy(&config.robot.urdf).display().to_string(),
        urdf: InputText {
            path: tidy(&path),
            sha256: sha256_hex(&bytes),
            text: String::from_utf8_lossy(&bytes).into_owned(),
        },
        tree,
        chain,
    })
}

/// The union of `parameters.identify`, minus `exclude`, canonical order;
/// parameters the calibrated URDF could not hold are refused when named,
/// left out (with a note) when a shorthand brings them.
fn select_parameters(
    r: &mut Resolver,
    config: &Config,
    chain: &SerialChain,
    nominal: &KinematicModel,
) -> Result<Vec<Param>, Error> {
    let blocked: BTreeSet<Param> = non_exportable(chain, nominal).into_iter().collect();
    let mut chosen = BTreeSet::new();
    let mut left_out = BTreeSet::new();
    for word in &config.parameters.identify {
        let set = param_set(nominal, word).map_err(|e| r.error("parameters.identify", e))?;
        for p in set {
            if !blocked.contains(&p) {
                chosen.insert(p);
            } else if is_shorthand(word) {
                left_out.insert(p);
            } else {
                return Err(r.error("parameters.identify", format!(
                    "{} cannot be written to the calibrated URDF: the tip link '{}' is the child of moving joint '{}'; choose a tip link below a fixed joint",
                    nominal.param_id(p),
                    chain.tip_link,
                    chain.path.last().cloned().unwrap_or_default()
                )));
            }
        }
    }
    if !left_out.is_empty() {
        r.notes.push(Note::LeftOut {
            ids: left_out.iter().map(|&p| nominal.param_id(p)).collect(),
            tip_link: chain.tip_link.clone(),
        });
    }
    for word in &config.parameters.exclude {
        for p in param_set(nominal, word).map_err(|e| r.error("parameters.exclude", e))? {
            chosen.remove(&p);
        }
    }
    let params: Vec<Param> = nominal
        .parameters()
        .into_iter()
        .filter(|p| chosen.contains(p))
        .collect();
    if params.is_empty() && !left_out.is_empty() {
        return Err(r.error("parameters.identify", format!(
            "no parameter left to identify: the calibrated URDF could not hold {} (the tip link '{}' is the child of the last moving joint; choose a tip link below a fixed joint)",
            left_out.iter().map(|&p| nominal.param_id(p)).collect::<Vec<_>>().join(", "),
            chain.tip_link
        )));
    }
    if params.is_empty() {
        return Err(r.error("parameters.identify", "no parameter selected"));
    }
    Ok(params)
}

/// The measurement kind and noise, and `measurements.point` (m).
fn measurement_setup(
    r: &mut Resolver,
    config: &Config,
) -> Result<(MeasurementSetup, [f64; 3]), Error> {
    let m = &config.measurements;
    let point = match &m.point {
        Some(v) => r.vector(v, Dimension::Length, "measurements.point")?,
        None => [0.0; 3],
    };
    let position_m = r
        .positive(
            &m.noise.position,
            Dimension::Length,
            "measurements.noise.position",
        )
        .map_err(|e| match e {
            Error::Invalid { path, key, message } if message.starts_with("must be positive") => {
                Error::Invalid {
                    path,
                    key,
                    message: format!(
                        "{message} (a noise-free instrument does not exist; use e.g. 0.01 mm)"
                    ),
                }
            }
            e => e,
        })?;
    let kind = match m.kind {
        KindConfig::Position => MeasurementKind::Position,
        KindConfig::Pose => MeasurementKind::Pose,
    };
    let orientation_rad = match (&m.noise.orientation, kind) {
        (Some(q), _) => r.positive(q, Dimension::Angle, "measurements.noise.orientation")?,
        (None, MeasurementKind::Pose) => {
            return Err(r.error(
                "measurements.noise.orientation",
                "is required for pose measurements",
            ))
        }
        (None, MeasurementKind::Position) => 1.0,
    };
    // Instruments resolve micrometres and microradians at best; a noise far
    // below is a unit slip, and would make every column look enormous.
    for (key, v, unit) in [
        ("measurements.noise.position", position_m, "m"),
        ("measurements.noise.orientation", orientation_rad, "rad"),
    ] {
        if v < MIN_NOISE {
            return Err(r.error(
                key,
                format!("{v:e} {unit} is implausibly small (below {MIN_NOISE:e} {unit}): no instrument measures that finely; check the unit"),
            ));
        }
    }
    let setup = MeasurementSetup {
        kind,
        noise: Noise {
            position_m,
            orientation_rad,
        },
    };
    Ok((setup, point))
}

/// The simulation or the measurement file.
#[allow(clippy::too_many_arguments)]
fn measurement_source(
    r: &mut Resolver,
    config: &Config,
    dir: &Path,
    robot: &Robot,
    nominal: &KinematicModel,
    setup: &MeasurementSetup,
    params: &[Param],
    point: [f64; 3],
) -> Result<Source, Error> {
    let s = &config.measurements.source;
    match (&s.simulate, &s.file) {
        (Some(sim), None) => {
            let (spec, poses_file) =
                sources::simulation_spec(r, sim, dir, &robot.chain, nominal, params)?;
            Ok(Source::Simulated(Simulated {
                frames: sources::simulated_frames(r, sim, point)?,
                spec,
                poses_file,
            }))
        }
        (None, Some(f)) => Ok(Source::File(sources::read_measurement_file(
            r,
            &sources::FileRequest {
                dir,
                named: &f.path,
                config: f,
                chain: &robot.chain,
                kind: setup.kind,
                key: "measurements.source.file",
                robot_unknowns: params.len(),
                estimate_frames: config.measurements.frames != Some(config::FramesMode::Known),
            },
        )?)),
        _ => Err(r.error(
            "measurements.source",
            "give exactly one of `simulate:` or `file:`",
        )),
    }
}

/// The frames when they are known: a simulation's true frames, or the
/// identity frame and one marker at `point` for a file.
fn known_frames(
    r: &Resolver,
    source: &Source,
    estimate: bool,
    point: [f64; 3],
) -> Result<Option<Frames>, Error> {
    if estimate {
        return Ok(None);
    }
    match source {
        Source::Simulated(s) => Ok(Some(s.frames.clone())),
        Source::File(f) if f.data.markers.len() > 1 => Err(r.error(
            "measurements.frames",
            format!(
                "`known` describes one marker at measurements.point, but {} has markers {:?}: use `frames: estimate`, or choose one with measurements.source.file.markers",
                f.path.display(),
                f.data.markers
            ),
        )),
        Source::File(_) => Ok(Some(Frames::single_point(point.into()))),
    }
}

/// `solver.paper_tolerance`: positive, mm and mrad (default 0.01).
fn paper_tolerance(r: &Resolver, config: &Config) -> Result<f64, Error> {
    match config.solver.paper_tolerance {
        None => Ok(0.01),
        Some(v) if v.is_finite() && v > 0.0 => Ok(v),
        Some(v) => Err(r.error(
            "solver.paper_tolerance",
            format!("must be a positive number (mm and mrad, default 0.01), got {v}"),
        )),
    }
}

/// Notes for settings the run will not use.
fn unused_settings(r: &mut Resolver, config: &Config) {
    let m = &config.measurements;
    let mut unused = |key: &str, why: &str| {
        r.notes.push(Note::Unused {
            key: key.into(),
            why: why.into(),
        })
    };
    let sim = m.source.simulate.as_ref();
    if m.point.is_some() && sim.is_some_and(|s| s.markers.is_some()) {
        unused(
            "measurements.point",
            "measurements.source.simulate.markers places the markers",
        );
    }
    if let Some(v) = &config.validation {
        if v.seed.is_some() && (v.loo.is_some() || v.file.is_some()) {
            unused(
                "validation.seed",
                "only kfold and holdout draw their folds at random",
            );
        }
    }
}

/// The solver's options from `solver:` (and the simulation's `fit`).
fn solver_options(
    r: &mut Resolver,
    config: &Config,
    position_m: f64,
) -> Result<IdentifyOptions, Error> {
    let s = &config.solver;
    let fit = config
        .measurements
        .source
        .simulate
        .as_ref()
        .map_or(config::FitConfig::Cumulative, |s| s.fit);
    let mut options = IdentifyOptions {
        method: match s.method {
            config::MethodConfig::GaussNewton => Method::GaussNewton,
            config::MethodConfig::LevenbergMarquardt => Method::LevenbergMarquardt,
        },
        select: match s.select {
            config::SelectConfig::Auto => Select::Auto,
            config::SelectConfig::Strict => Select::Strict,
        },
        scheme: match fit {
            config::FitConfig::Cumulative => Scheme::Cumulative,
            config::FitConfig::Newest => Scheme::Newest,
        },
        ..IdentifyOptions::default()
    };
    if let Some(rc) = &s.robust {
        let scale = if rc.scale.unitless() {
            if rc.scale.si.is_nan() || rc.scale.si <= 0.0 {
                return Err(r.error("solver.robust.scale", "must be positive"));
            }
            RobustScale::Median(rc.scale.si)
        } else {
            RobustScale::Sigma(
                r.positive(&rc.scale, Dimension::Length, "solver.robust.scale")? / position_m,
            )
        };
        let loss = match rc.loss {
            config::LossConfig::Huber => Loss::Huber,
            config::LossConfig::Cauchy => Loss::Cauchy,
        };
        options.robust = Some(Robust { loss, scale });
    }
    if let Some(v) = s.max_iterations {
        if v == 0 || v > MAX_ITERATIONS {
            return Err(r.error(
                "solver.max_iterations",
                format!("must be between 1 and {MAX_ITERATIONS}, got {v}"),
            ));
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
        let Some(v) = value else { continue };
        let key = format!("solver.{name}");
        if !(v.is_finite() && v > 0.0) {
            return Err(r.error(&key, format!("must be a positive number, got {v}")));
        }
        if name == "rank_tolerance" && v >= 1.0 {
            return Err(r.error(
                &key,
                format!(
                    "is relative to the largest pivot and must be below 1 (default 1e-6), got {v}"
                ),
            ));
        }
        *slot = v;
    }
    if let Some(e) = &s.expected {
        options.expected = ExpectedSize {
            length_m: r.positive(&e.length, Dimension::Length, "solver.expected.length")?,
            angle_rad: r.positive(&e.angle, Dimension::Angle, "solver.expected.angle")?,
        };
    }
    Ok(options)
}

/// `parameters.prior`, resolved against the identified parameters `params`
/// (see [`robocal_solver::prior`]).
fn prior(
    r: &mut Resolver,
    config: &Config,
    dir: &Path,
    chain: &SerialChain,
    nominal: &KinematicModel,
    params: &[Param],
    expected: ExpectedSize,
) -> Result<(Option<Prior>, Option<PriorMean>), Error> {
    let Some(config::PriorSetting(p)) = &config.parameters.prior else {
        return Ok((None, None));
    };
    use config::SelectModelConfig as S;
    let select = config.parameters.select_model;
    if !matches!(select, S::None | S::Evidence) {
        return Err(r.error(
            "parameters.prior",
            format!(
                "select_model: {} compares models without priors; a prior works with select_model none (MAP of the whole set) or evidence (the complete model under the prior as one candidate)",
                select.as_str()
            ),
        ));
    }
    if config.solver.robust.is_some() {
        return Err(r.error(
            "parameters.prior",
            "a prior and solver.robust together are not supported: the noise and the evidence of a MAP fit assume Gaussian residuals; remove one of them",
        ));
    }
    // A σ far below the expected deviation fixes the parameter (leave it
    // out instead); far above it, the prior does nothing (or a unit is
    // missing: a bare number is m or rad).
    let declared = |r: &mut Resolver, q: &crate::units::Quantity, dim: Dimension, key: &str| {
        let v = r.positive(q, dim, key)?;
        let (size, unit) = match dim {
            Dimension::Angle => (expected.angle_rad, "rad"),
            Dimension::Length => (expected.length_m, "m"),
        };
        if !(1e-3 * size..=1e3 * size).contains(&v) {
            let bare = if q.unitless() {
                format!("; a number without a unit is in {unit}")
            } else {
                String::new()
            };
            return Err(r.error(
                key,
                format!(
                    "{v:e} {unit} is outside 0.001–1000 × the expected deviation size ({size} {unit}, solver.expected): a tighter prior fixes the parameter (leave it out of parameters.identify), a wider one does nothing{bare}"
                ),
            ));
        }
        Ok(v)
    };
    let mut sigma = |q: &Option<config::PriorSigma>, dim: Dimension, key: &str| match q {
        None => Ok(None),
        Some(config::PriorSigma::Empirical) => Ok(Some(Sigma::Empirical)),
        Some(config::PriorSigma::Value(q)) => {
            declared(r, q, dim, key).map(|v| Some(Sigma::Declared(v)))
        }
    };
    let length = sigma(&p.length, Dimension::Length, "parameters.prior.length")?;
    let angle = sigma(&p.angle, Dimension::Angle, "parameters.prior.angle")?;
    let mut sigmas = Vec::new();
    for (id, q) in &p.parameters {
        let key = format!("parameters.prior.parameters.{id}");
        if is_shorthand(id) {
            return Err(r.error(&key, "takes one parameter id (joint_2.a); for a whole kind, set parameters.prior.length or .angle"));
        }
        let param = match Unknown::from_id(id, nominal) {
            Ok(Unknown::Model(param)) if params.contains(&param) => param,
            Ok(Unknown::Model(_)) => {
                return Err(r.error(&key, "is not among the parameters identified (parameters.identify, less parameters.exclude)"))
            }
            Ok(_) => {
                return Err(r.error(&key, "the measurement frame and the markers take no prior: the prior is on the robot's own parameters"))
            }
            Err(e) => return Err(r.error(&key, e)),
        };
        let dim = if Unknown::Model(param).is_angle() {
            Dimension::Angle
        } else {
            Dimension::Length
        };
        let config::PriorSigma::Value(q) = q else {
            return Err(r.error(&key, "a parameter's own σ is declared (a quantity); `empirical` is for the kinds' scales, parameters.prior.length and .angle"));
        };
        sigmas.push((param, declared(r, q, dim, &key)?));
    }
    let penalised = |p: &Param| {
        let kind = if Unknown::Model(*p).is_angle() {
            &angle
        } else {
            &length
        };
        kind.is_some() || sigmas.iter().any(|(q, _)| q == p)
    };
    if (length.is_some() || angle.is_some() || !sigmas.is_empty()) && !params.iter().any(penalised)
    {
        return Err(r.error(
            "parameters.prior",
            "penalises none of the parameters identified: give a σ for their kind (length or angle)",
        ));
    }
    if length.is_none() && angle.is_none() && sigmas.is_empty() {
        return Err(r.error(
            "parameters.prior",
            "gives no σ: set length and angle (a quantity or `empirical`), or parameters with their own",
        ));
    }
    let (means, source) = match &p.mean {
        None => (Vec::new(), None),
        Some(m) if m.as_os_str().is_empty() => return Err(r.error(
            "parameters.prior.mean",
            "is empty: write `nominal`, or an earlier calibration's report.json or output folder",
        )),
        Some(m) if m.to_string_lossy().eq_ignore_ascii_case("nominal") => (Vec::new(), None),
        Some(m) => {
            let (means, source) = prior_means(r, m, dir, chain, nominal, params)?;
            (means, Some(source))
        }
    };
    let prior = Prior {
        length,
        angle,
        sigmas,
        means,
    };
    Ok((Some(prior), source))
}

/// The earlier calibration a prior mean comes from.
#[derive(Clone, Debug)]
pub struct PriorMean {
    /// `parameters.prior.mean` as written.
    pub written: PathBuf,
    /// Its report file, resolved (an input of the run: never written over).
    pub report: PathBuf,
    /// sha256 of the report's bytes.
    pub sha256: String,
}

/// The prior means from an earlier calibration's report (`written`: the
/// file or its folder, relative to `dir`): its estimates of `params`, for
/// the same chain, nominal model and an accepted calibration.
fn prior_means(
    r: &Resolver,
    written: &Path,
    dir: &Path,
    chain: &SerialChain,
    nominal: &KinematicModel,
    params: &[Param],
) -> Result<(Vec<(Param, f64)>, PriorMean), Error> {
    let key = "parameters.prior.mean";
    let path = crate::inputs::tidy(&dir.join(written));
    let saved = crate::saved::Saved::read(&path).map_err(|e| r.error(key, e.to_string()))?;
    if let Some(why) = saved.poor() {
        return Err(r.error(
            key,
            format!(
                "{} is a poor calibration ({why}): it cannot serve as a prior mean",
                saved.path.display()
            ),
        ));
    }
    if saved
        .chain
        .joints
        .iter()
        .map(|j| &j.name)
        .ne(chain.joints.iter().map(|j| &j.name))
    {
        return Err(r.error(
            key,
            format!(
                "{} calibrated another chain ({}): the prior mean must come from this robot's calibration",
                path.display(),
                saved.chain.path.join(" → ")
            ),
        ));
    }
    // The same nominal model too: a report of the calibrated URDF used as
    // nominal (or of another description of the arm) holds other values.
    let same = nominal.parameters().iter().all(|&p| {
        saved.nominal.model.param_index(p).is_some()
            && (saved.nominal.model.get(p) - nominal.get(p)).abs() <= 1e-9
    });
    if !same {
        return Err(r.error(
            key,
            format!(
                "{} was calibrated from another nominal model (a different URDF, or other base and tip links): the prior means are deviations from this robot's nominal values",
                path.display()
            ),
        ));
    }
    let mut means = Vec::new();
    for p in &saved.report.parameters {
        if let Ok(Unknown::Model(param)) = Unknown::from_id(&p.id, nominal) {
            if params.contains(&param) {
                means.push((param, p.estimate));
            }
        }
    }
    let bytes = std::fs::read(&saved.path)
        .map_err(|e| r.error(key, format!("{}: {e}", saved.path.display())))?;
    let source = PriorMean {
        written: written.to_path_buf(),
        report: saved.path.clone(),
        sha256: crate::inputs::sha256_hex(&bytes),
    };
    Ok((means, source))
}

/// `fit: newest` fits one batch at a time: each must have enough equations.
fn check_newest(
    r: &Resolver,
    options: &IdentifyOptions,
    source: &Source,
    kind: MeasurementKind,
    parameters: usize,
) -> Result<(), Error> {
    let Source::Simulated(sim) = source else {
        return Ok(());
    };
    let spec = &sim.spec;
    if options.scheme == Scheme::Newest
        && spec.batches > 1
        && spec.poses_per_batch * kind.equations() < parameters
    {
        return Err(r.error("measurements.source.simulate.fit", format!(
            "newest uses one batch of {} poses ({} equations) for {parameters} parameters: use at least {} poses per batch",
            spec.poses_per_batch,
            spec.poses_per_batch * kind.equations(),
            parameters.div_ceil(kind.equations())
        )));
    }
    Ok(())
}

/// The candidate parameter sets of model selection, smallest first.
fn candidates(
    select: config::SelectModelConfig,
    params: &[Param],
) -> (Vec<Vec<Unknown>>, ModelSelection) {
    let unknowns: Vec<Unknown> = params.iter().map(|&p| Unknown::Model(p)).collect();
    let rows = |kinds: &[RowParam]| -> Vec<Unknown> {
        unknowns
            .iter()
            .copied()
            .filter(|u| matches!(u, Unknown::Model(Param::Row(_, r)) if kinds.contains(r)))
            .collect()
    };
    match select {
        config::SelectModelConfig::None => (vec![unknowns.clone()], ModelSelection::None),
        config::SelectModelConfig::BicForward => (vec![unknowns.clone()], ModelSelection::Forward),
        config::SelectModelConfig::Evidence => (vec![unknowns.clone()], ModelSelection::Evidence),
        sel @ (config::SelectModelConfig::Bic | config::SelectModelConfig::Cv) => {
            let mut sets = vec![
                Vec::new(),
                rows(&[RowParam::Theta]),
                rows(&[RowParam::Theta, RowParam::D, RowParam::A, RowParam::Beta]),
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
    }
}

/// `validation:`, exactly one of its schemes.
fn validation(
    r: &mut Resolver,
    v: &config::ValidationConfig,
    dir: &Path,
    chain: &SerialChain,
    identification: &calibrate::Calibrator,
    config: &Config,
    source: &Source,
) -> Result<Validation, Error> {
    let given = [
        v.loo.is_some(),
        v.kfold.is_some(),
        v.holdout.is_some(),
        v.file.is_some(),
    ];
    if given.iter().filter(|&&b| b).count() != 1 {
        return Err(r.error(
            "validation",
            "give exactly one of loo, kfold, holdout, file",
        ));
    }
    let seed = v.seed.unwrap_or(0);
    let poses = match source {
        Source::Simulated(s) => s.spec.poses_per_batch.saturating_mul(s.spec.batches),
        Source::File(f) => f.data.observations.len(),
    };
    if let Some(loo) = v.loo {
        if !loo {
            return Err(r.error(
                "validation.loo",
                "write `loo: true` or leave validation out",
            ));
        }
        return Ok(Validation::Loo);
    }
    if let Some(k) = v.kfold {
        if k < 2 {
            return Err(r.error("validation.kfold", format!("must be at least 2, got {k}")));
        }
        if k > poses {
            return Err(r.error(
                "validation.kfold",
                format!("{k} folds for {poses} poses; use at most one fold a pose (or loo: true)"),
            ));
        }
        return Ok(Validation::Kfold { k, seed });
    }
    if let Some(fraction) = v.holdout {
        if !(fraction > 0.0 && fraction < 1.0) {
            return Err(r.error(
                "validation.holdout",
                format!("must be a fraction between 0 and 1, got {fraction}"),
            ));
        }
        return Ok(Validation::Holdout { fraction, seed });
    }
    let file = v
        .file
        .as_ref()
        .ok_or_else(|| r.error("validation", "nothing given"))?;
    let f = config.measurements.source.file.as_ref().ok_or_else(|| {
        r.error(
            "validation.file",
            "needs a file source (its layout options are reused)",
        )
    })?;
    // A validation file is predicted, not fitted: its size does not count.
    let data = sources::read_measurement_file(
        r,
        &sources::FileRequest {
            dir,
            named: file,
            config: f,
            chain,
            kind: identification.setup.kind,
            key: "validation.file",
            robot_unknowns: 0,
            estimate_frames: false,
        },
    )?;
    let measured = match source {
        Source::File(f) => f.data.markers.as_slice(),
        Source::Simulated(_) => &[],
    };
    if data.data.markers != measured {
        return Err(r.error(
            "validation.file",
            format!(
                "{} has markers {:?}, the measurements {measured:?}: they must be the same markers",
                data.path.display(),
                data.data.markers,
            ),
        ));
    }
    Ok(Validation::File(data))
}

/// Compensation targets and joints, resolved against the model.
fn compensation(
    r: &mut Resolver,
    config: &Config,
    identification: &calibrate::Calibrator,
    estimate_frames: bool,
) -> Result<Option<CompensationPlan>, Error> {
    let Some(c) = &config.compensation else {
        return Ok(None);
    };
    let nominal = &identification.nominal;
    let names = nominal.joint_names();
    let joints = match &c.joints {
        Some(list) => list
            .iter()
            .map(|j| {
                names.iter().position(|n| n == j).ok_or_else(|| {
                    r.error(
                        "compensation.joints",
                        format!(
                            "'{j}' is not a moving joint of the chain ({})",
                            names.join(", ")
                        ),
                    )
                })
            })
            .collect::<Result<Vec<_>, Error>>()?,
        None => (0..names.len()).collect(),
    };
    if joints.is_empty() {
        return Err(r.error(
            "compensation.joints",
            "name at least one joint to move (or leave the key out: all joints)",
        ));
    }
    if let Some(k) = (1..joints.len()).find(|&k| joints[..k].contains(&joints[k])) {
        return Err(r.error(
            "compensation.joints",
            format!("'{}' is named twice", names[joints[k]]),
        ));
    }
    let mut targets = Vec::new();
    for (i, t) in c.targets.iter().enumerate() {
        let key = format!("compensation.targets[{i}]");
        let p = r.vector(&t.position, Dimension::Length, &format!("{key}.position"))?;
        let p = Vector3::new(p[0], p[1], p[2]);
        targets.push(match &t.rpy {
            Some(rpy) => {
                let a = r.vector(rpy, Dimension::Angle, &format!("{key}.rpy"))?;
                if identification.setup.kind == MeasurementKind::Position {
                    r.notes.push(Note::PoseTargetPositionData { target: i });
                }
                Target::Pose(Isometry3::from_parts(
                    Translation3::from(p),
                    UnitQuaternion::from_euler_angles(a[0], a[1], a[2]),
                ))
            }
            None => Target::Position(p),
        });
    }
    Ok(Some(CompensationPlan {
        targets,
        joints,
        frame: if estimate_frames {
            TargetFrame::Measurement
        } else {
            TargetFrame::Base
        },
    }))
}
