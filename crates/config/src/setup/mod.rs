//! A run's set-up: the configuration checked and resolved against the
//! robot and the data, before any computation.
//!
//! [`ConfigFile::read`] parses the YAML; [`Setup::new`] resolves every
//! value to SI, reads the URDF and the measurement files, chooses the
//! parameters and the candidate sets of model selection, and checks the
//! settings against each other. Every problem found is a [`ConfigError`]
//! naming the file and key; legal but suspicious settings become findings.
//!
//! The parts (private modules): `robot` (the URDF, the chain, the
//! parameters), `measurement` (what is measured, the simulation or the
//! file, known frames), `solver` (the solver's options, model selection),
//! `prior` (priors and their means from an earlier calibration), `checks`
//! (outputs, validation, compensation targets, unused settings).

use std::path::{Path, PathBuf};

use robocal_common::finding::dedup;
use robocal_common::input::{read_text, sha256_hex, tidy, InputText};
use robocal_common::{Finding, FindingKind, Format};
use robocal_model::{KinematicModel, RobotTree, SerialChain};
use robocal_solver::calibrate::{self, Calibrator};
use robocal_solver::compensate::{Target, TargetFrame};
use robocal_solver::{MeasurementSetup, Unknown};

use crate::error::ConfigError;
use crate::resolve::Resolver;
use crate::schema::{self, Config};
use crate::sources::{self, MeasuredFile, Simulated, Source};

mod checks;
mod measurement;
mod prior;
mod robot;
mod solver;

/// Smallest instrument noise accepted, m or rad (1 nm, 1 nrad).
pub const MIN_NOISE: f64 = 1e-9;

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
    pub fn read(path: &Path) -> Result<ConfigFile, ConfigError> {
        let input = read_text(path, schema::MAX_CONFIG_BYTES, None)?;
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        ConfigFile::parse(&input.text, path, &dir)
    }

    /// Parses configuration text; `path` names it in messages, `dir` is the
    /// folder its paths are relative to.
    pub fn parse(text: &str, path: &Path, dir: &Path) -> Result<ConfigFile, ConfigError> {
        // A byte-order mark is not YAML's; editors on some systems add one.
        let yaml = text.strip_prefix('\u{feff}').unwrap_or(text);
        if let Some((line, depth)) = schema::too_deep(yaml) {
            return Err(ConfigError::TooDeep {
                path: path.to_path_buf(),
                line,
                depth,
            });
        }
        let config = schema::parse(yaml).map_err(|cause| ConfigError::Yaml {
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

/// The configured compensation targets, resolved.
#[derive(Clone, Debug)]
pub struct CompensationTargets {
    /// The targets of the first marker, in `frame`.
    pub targets: Vec<Target>,
    /// Indices of the joints the compensation may move.
    pub joints: Vec<usize>,
    /// The frame of the targets.
    pub frame: TargetFrame,
}

/// Everything a run decided before computing.
#[derive(Clone, Debug)]
pub struct Setup {
    /// The configuration file (path and hash; its output names).
    pub config_path: PathBuf,
    /// sha256 of the configuration's bytes.
    pub config_sha256: String,
    /// The robot.
    pub robot: Robot,
    /// The calibrator: nominal model, measurement setup, frames, candidate
    /// parameter sets, selection and solver options.
    pub calibrator: Calibrator,
    /// Model selection, as the configuration says it.
    pub select_model: schema::SelectModelConfig,
    /// The earlier calibration the prior mean comes from, if any.
    pub prior_mean: Option<PriorMean>,
    /// Where the measurements come from.
    pub source: Source,
    /// How to validate.
    pub validation: Option<Validation>,
    /// What a validation file's re-registration re-fits, if asked.
    pub reregister: Option<calibrate::reregister::Reregister>,
    /// What to compensate.
    pub compensation: Option<CompensationTargets>,
    /// The paper's stopping rule, mm and mrad.
    pub paper_tolerance: f64,
    /// Output names from the configuration: folder, report, URDF.
    pub output: schema::OutputConfig,
    /// The folder of the configuration file.
    pub config_dir: PathBuf,
    /// What the set-up noticed (parameters left out, suspicious values, ...).
    pub findings: Vec<Finding>,
    /// The exports to write (`output.formats`), each once.
    pub formats: Vec<Format>,
    /// `plan:` as written, for pose planning (resolved by
    /// [`crate::pose_planning::settings`]; a run does not use it).
    pub planning: Option<schema::PlanConfig>,
    /// Which noise levels were written without a unit (and read as m, rad).
    pub unitless_noise: UnitlessNoise,
}

/// Which of `measurements.noise` was written as a bare number.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct UnitlessNoise {
    /// `measurements.noise.position` (read as m).
    pub position: bool,
    /// `measurements.noise.orientation` (read as rad).
    pub orientation: bool,
}

impl UnitlessNoise {
    /// Which of `noise` is a bare number.
    fn of(noise: &schema::NoiseConfig) -> UnitlessNoise {
        UnitlessNoise {
            position: noise.position.unitless(),
            orientation: noise.orientation.as_ref().is_some_and(|q| q.unitless()),
        }
    }
}

/// `measurements.frame_guess`, refused when the frames are known.
fn frame_guess(
    r: &mut Resolver,
    config: &schema::Config,
    estimate_frames: bool,
) -> Result<Option<nalgebra::Isometry3<f64>>, ConfigError> {
    let Some(g) = &config.measurements.frame_guess else {
        return Ok(None);
    };
    if !estimate_frames {
        return Err(r.error(
            "measurements.frame_guess",
            crate::error::Setting::GuessOfKnownFrames,
        ));
    }
    Ok(Some(sources::pose(r, g, "measurements.frame_guess")?))
}

impl Setup {
    /// Checks and resolves a configuration (reading the files it names).
    pub fn new(file: ConfigFile) -> Result<Setup, ConfigError> {
        let ConfigFile {
            path,
            dir,
            sha256,
            config,
        } = file;
        let mut r = Resolver::new(&path);
        checks::output_names(&r, &config.output)?;
        let robot = robot::load(&mut r, &config, &dir)?;
        let nominal = KinematicModel::from_chain(&robot.chain);
        let params = robot::parameters(&mut r, &config, &robot.chain, &nominal)?;
        let (setup, point) = measurement::setup(&mut r, &config)?;
        let source = measurement::source(
            &mut r, &config, &dir, &robot, &nominal, &setup, &params, point,
        )?;
        let estimate_frames = match config.measurements.frames {
            Some(schema::FramesMode::Estimate) => true,
            Some(schema::FramesMode::Known) => false,
            None => matches!(source, Source::File(_)),
        };
        let known_frames = measurement::known_frames(&r, &source, estimate_frames, point)?;
        if estimate_frames
            && matches!(source, Source::File(_))
            && config.measurements.point.is_some()
        {
            r.note(FindingKind::PointUnused);
        }
        let frame_guess = frame_guess(&mut r, &config, estimate_frames)?;
        checks::unused_settings(&mut r, &config);
        let mut options = solver::options(&mut r, &config, setup.noise.position_m)?;
        let (prior, prior_mean) = prior::prior(
            &mut r,
            &config,
            &dir,
            &robot.chain,
            &nominal,
            &params,
            options.expected,
        )?;
        options.prior = prior;
        solver::check_newest(&r, &options, &source, setup.kind, params.len())?;
        let (candidates, selection) = solver::candidates_of(
            &mut r,
            config.parameters.select_model,
            &params,
            estimate_frames,
            options.prior.is_some(),
        )?;
        let calibrator = Calibrator {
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
            Some(v) => Some(checks::validation(
                &mut r,
                v,
                &dir,
                &robot.chain,
                &calibrator,
                &config,
                &source,
            )?),
        };
        let reregister = checks::reregister(
            &r,
            config.validation.as_ref(),
            validation.as_ref(),
            &calibrator,
        )?;
        checks::resources(&r, &calibrator, &source, validation.as_ref())?;
        let compensation = checks::compensation(&mut r, &config, &calibrator, estimate_frames)?;
        let formats = checks::formats(&r, &config.output, &robot.chain)?;
        Ok(Setup {
            formats,
            config_path: path,
            config_sha256: sha256,
            robot,
            calibrator,
            select_model: config.parameters.select_model,
            prior_mean,
            source,
            validation,
            reregister,
            compensation,
            paper_tolerance: checks::paper_tolerance(&r, &config)?,
            output: config.output,
            config_dir: dir,
            findings: dedup(r.findings),
            planning: config.plan,
            unitless_noise: UnitlessNoise::of(&config.measurements.noise),
        })
    }

    /// The nominal model.
    pub fn nominal(&self) -> &KinematicModel {
        &self.calibrator.nominal
    }

    /// The measurement kind and noise.
    pub fn setup(&self) -> &MeasurementSetup {
        &self.calibrator.setup
    }

    /// The robot parameters the configuration identifies (all candidates'
    /// union: the last candidate), canonical order.
    pub fn parameters(&self) -> &[Unknown] {
        self.calibrator.candidates.last().map_or(&[], Vec::as_slice)
    }

    /// Whether the measurement frame and the markers are estimated.
    pub fn frames_estimated(&self) -> bool {
        self.calibrator.known_frames.is_none()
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
            paths.push(tidy(&self.config_dir.join(f)));
        }
        if let Some(Validation::File(f)) = &self.validation {
            paths.push(f.path.clone());
        }
        if let Some(m) = &self.prior_mean {
            paths.extend(m.read.iter().cloned());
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
            .unwrap_or_else(|| robocal_common::names::REPORT_FILE.into())
    }
}

/// The earlier calibration a prior mean comes from.
#[derive(Clone, Debug)]
pub struct PriorMean {
    /// `parameters.prior.mean` as written.
    pub written: PathBuf,
    /// The file its calibration was read from, resolved.
    pub file: PathBuf,
    /// sha256 of that file's bytes.
    pub sha256: String,
    /// Every file read for it (the calibration, and the report beside it):
    /// inputs of the run, never written over.
    pub read: Vec<PathBuf>,
}

#[cfg(test)]
mod tests;
