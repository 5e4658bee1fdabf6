//! Why a configuration cannot be run: every variant names the file and,
//! where there is one, the key, line, joint, parameter or column; the
//! problem at a key is a [`Setting`] with its data, its message from
//! `Display`. [`ConfigError::is_bad_input`] is true of them all: they are
//! the files' or the settings' to fix.

use std::path::PathBuf;

use robocal_common::InputError;
use robocal_model::{ModelError, UnknownParam};
use robocal_saved::SavedError;
use robocal_solver::measurement_file::MeasurementFileError;
use robocal_solver::UnknownId;

use crate::params::ParamWordError;
use crate::units::QuantityError;

/// Everything that can stop a configuration from becoming a run's set-up.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// A file could not be read.
    #[error(transparent)]
    Input(#[from] InputError),
    /// The configuration is not YAML, or does not follow the schema.
    #[error("{}: {cause}", path.display())]
    Yaml {
        /// The configuration file.
        path: PathBuf,
        /// The parser's explanation: key, line and column.
        cause: serde_yaml::Error,
    },
    /// A configuration nested deeper than any real one.
    #[error("{} line {line}: nested {depth} levels deep, deeper than the {} a configuration may be", path.display(), crate::schema::MAX_DEPTH)]
    TooDeep {
        /// The configuration file.
        path: PathBuf,
        /// Where the limit was passed.
        line: usize,
        /// How deep it was there.
        depth: usize,
    },
    /// A run that would need more memory or time than robocal allows.
    #[error("{}: {resource}", path.display())]
    Resources {
        /// The configuration file.
        path: PathBuf,
        /// What is too large, its estimate and the limit.
        resource: Resource,
    },
    /// A configuration value that cannot be used.
    #[error("{}: {key}: {problem}", path.display())]
    Setting {
        /// The configuration file.
        path: PathBuf,
        /// The key, e.g. `measurements.noise.position`.
        key: String,
        /// What is wrong with it.
        problem: Box<Setting>,
    },
    /// The robot description is unusable.
    #[error("{}: {cause}", path.display())]
    Urdf {
        /// The URDF file.
        path: PathBuf,
        /// What is wrong, and where.
        cause: ModelError,
    },
    /// A measurement or configurations file is malformed.
    #[error("{}: {cause}", path.display())]
    Measurements {
        /// The file.
        path: PathBuf,
        /// What is wrong, and where.
        cause: MeasurementFileError,
    },
    /// A tracker-free campaign's folder or one of its files is unusable.
    #[error("{}: {cause}", path.display())]
    PointGroups {
        /// The folder or file.
        path: PathBuf,
        /// What is wrong, and where.
        cause: PointGroupProblem,
    },
    /// Measurements that contradict the robot or the configuration (units,
    /// joint limits).
    #[error("{}{problem}", located(path, *line))]
    Data {
        /// The file.
        path: PathBuf,
        /// The line, if one is to blame.
        line: Option<usize>,
        /// What is wrong.
        problem: Box<DataProblem>,
    },
}

/// What is wrong with a socket campaign's folder or files.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PointGroupProblem {
    /// A file's rows.
    #[error(transparent)]
    Rows(#[from] robocal_solver::point_groups::JointRowsError),
    /// No subfolder holds a socket file.
    #[error("no placement found: expected subfolders (one per placement of the block) holding {}", socket_files(*sockets))]
    NoPlacements {
        /// Sockets of the block.
        sockets: usize,
    },
    /// A placement without one of its socket files.
    #[error("placement {placement} has no {file} (each placement holds {})", socket_files(*sockets))]
    MissingSocket {
        /// The placement (subfolder).
        placement: String,
        /// The missing file.
        file: String,
        /// Sockets of the block.
        sockets: usize,
    },
}

/// `hole_0.csv, hole_1.csv` for 2 sockets.
fn socket_files(sockets: usize) -> String {
    (0..sockets)
        .map(|k| format!("hole_{k}.csv"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn located(path: &std::path::Path, line: Option<usize>) -> String {
    match line {
        Some(l) => format!("{} line {l}: ", path.display()),
        None => format!("{}: ", path.display()),
    }
}

impl ConfigError {
    /// Whether the input is to blame: always, for a configuration.
    pub fn is_bad_input(&self) -> bool {
        true
    }

    /// The operating system's reason when a file could not be read.
    pub fn io_error_kind(&self) -> Option<std::io::ErrorKind> {
        match self {
            ConfigError::Input(e) => e.io_error_kind(),
            ConfigError::Urdf {
                cause: ModelError::Io { source, .. },
                ..
            } => Some(source.kind()),
            _ => None,
        }
    }
}

/// A resource a run would exceed.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum Resource {
    /// Identification's working memory.
    Memory {
        /// The key of the measurement file whose lines bound the poses,
        /// when the estimate is made before it is parsed.
        file_key: Option<String>,
        /// Unknowns identified.
        unknowns: usize,
        /// Poses (an upper bound when from a file's lines).
        poses: usize,
        /// Markers a pose.
        markers: usize,
        /// The estimate, bytes.
        bytes: u64,
        /// The limit, bytes.
        limit: u64,
    },
    /// A residuals.csv larger than `robocal report` reads back.
    Residuals {
        /// Readings (fit and simulated validation).
        readings: usize,
        /// The estimate, bytes.
        bytes: u64,
        /// The limit, bytes.
        limit: u64,
    },
    /// More batches than a cumulative campaign may refit.
    Batches {
        /// The batches.
        batches: usize,
        /// The limit.
        limit: usize,
    },
    /// Leave-one-out over too many poses.
    LeaveOneOut {
        /// The poses.
        poses: usize,
        /// The limit.
        limit: usize,
    },
    /// Too many folds.
    Folds {
        /// The folds.
        folds: usize,
        /// The limit.
        limit: usize,
    },
}

fn gib(bytes: u64) -> String {
    format!("{:.2} GiB", bytes as f64 / f64::from(1u32 << 30))
}

impl std::fmt::Display for Resource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (what, estimate, limit, advice) = match self {
            Resource::Memory {
                file_key,
                unknowns,
                poses,
                markers,
                bytes,
                limit,
            } => (
                match file_key {
                    Some(key) => format!("{key}: identifying {unknowns} unknowns from up to {poses} poses of {markers} marker(s)"),
                    None => format!("identifying {unknowns} unknowns from {poses} poses of {markers} marker(s)"),
                },
                format!("about {} of working memory", gib(*bytes)),
                gib(*limit),
                "use fewer poses (a few hundred well spread poses identify every parameter), or fewer parameters",
            ),
            Resource::Residuals {
                readings,
                bytes,
                limit,
            } => (
                format!("{readings} readings"),
                format!("a residuals.csv of about {}", gib(*bytes)),
                gib(*limit),
                "use fewer poses or validation poses (a few hundred well spread poses identify every parameter)",
            ),
            Resource::Batches { batches, limit } => (
                format!("{batches} batches"),
                format!("{batches} iterations over growing data"),
                format!("{limit} batches"),
                "measure fewer, larger batches",
            ),
            Resource::LeaveOneOut { poses, limit } => (
                format!("leave-one-out over {poses} poses"),
                format!("{poses} refits of the whole calibration"),
                format!("{limit} poses"),
                "use validation: {kfold: 10} instead",
            ),
            Resource::Folds { folds, limit } => (
                format!("{folds}-fold validation"),
                format!("{folds} refits"),
                format!("{limit} folds"),
                "use fewer folds",
            ),
        };
        write!(
            f,
            "{what}: {estimate}, more than the {limit} robocal allows; {advice}"
        )
    }
}

/// What is wrong with a configuration value.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Setting {
    /// A quantity of the wrong dimension, not finite or implausibly large.
    #[error(transparent)]
    Quantity(#[from] QuantityError),
    /// A value that must be positive.
    #[error("must be positive, got {written}")]
    NotPositive {
        /// The value as written.
        written: f64,
    },
    /// A noise of zero.
    #[error("must be positive, got {written} (a noise-free instrument does not exist; use e.g. 0.01 mm)")]
    NoiseFree {
        /// The value as written.
        written: f64,
    },
    /// A value that must not be negative.
    #[error("must not be negative")]
    Negative,
    /// A number that must be positive (a plain number, no unit).
    #[error("must be a positive number, got {value}")]
    PositiveNumber {
        /// The value.
        value: f64,
    },
    /// The paper's tolerance, not positive.
    #[error("must be a positive number (mm and mrad, default 0.01), got {value}")]
    PaperTolerance {
        /// The value.
        value: f64,
    },
    /// The rank tolerance at or above 1.
    #[error("is relative to the largest pivot and must be below 1 (default 1e-6), got {value}")]
    RankTolerance {
        /// The value.
        value: f64,
    },
    /// A count outside its range.
    #[error("must be between {min} and {max}, got {value}")]
    Count {
        /// The value.
        value: usize,
        /// The least allowed.
        min: usize,
        /// The most allowed.
        max: usize,
    },
    /// A count below its least.
    #[error("must be at least {min}, got {value}")]
    AtLeast {
        /// The value.
        value: usize,
        /// The least allowed.
        min: usize,
    },
    /// A fraction outside (0, 1) or [0, 1].
    #[error("must be {} 0 and 1, got {value}", if *open { "a fraction between" } else { "between" })]
    Fraction {
        /// The value.
        value: f64,
        /// Whether 0 and 1 themselves are excluded.
        open: bool,
    },
    /// Options of which exactly one is given.
    #[error("give exactly one of {options}")]
    ExactlyOne {
        /// The options, as the configuration writes them.
        options: &'static str,
    },
    /// A noise implausibly small: a unit slip.
    #[error("{value:e} {unit} is implausibly small (below {min:e} {unit}): no instrument measures that finely; check the unit")]
    TooFine {
        /// The value, SI.
        value: f64,
        /// `m` or `rad`.
        unit: &'static str,
        /// The least accepted.
        min: f64,
    },
    /// The orientation noise of pose data left out.
    #[error("is required for pose measurements")]
    PoseNoise,
    /// `identify: frames` with the frames known: nothing to fit.
    #[error("`frames` fits the measurement frame and the markers alone, but the frames are known (measurements.frames: known, the default for simulations): set frames: estimate, or name robot parameters")]
    FramesOnlyKnown,
    /// A guess of known frames.
    #[error("the frames are known (measurements.frames: known, the default for simulations): a guess would not be used; set frames: estimate or remove the guess")]
    GuessOfKnownFrames,
    /// Known frames with several markers.
    #[error("`known` describes one marker at measurements.point, but {} has markers {markers:?}: use `frames: estimate`, or choose one with measurements.source.file.markers", file.display())]
    KnownFramesMarkers {
        /// The measurement file.
        file: PathBuf,
        /// Its markers.
        markers: Vec<usize>,
    },
    /// An output name that is not a plain name.
    #[error(transparent)]
    OutputName(#[from] robocal_outputs::Error),
    /// Two outputs under one name.
    #[error("'{name}' is also the {other} file's name: two outputs would both be written to it; give them different names")]
    OutputTaken {
        /// The name.
        name: String,
        /// The output that has it.
        other: String,
    },
    /// An export format robocal does not know.
    #[error("unknown format '{name}' (known: {known})")]
    UnknownFormat {
        /// The name written.
        name: String,
        /// The formats known.
        known: String,
    },
    /// An export format the chain cannot have.
    #[error("{name}: {cause}")]
    Format {
        /// The format.
        name: String,
        /// Why not.
        cause: robocal_common::format::NotUrChain,
    },
    /// A tip link that is not the only leaf.
    #[error("{}: {cause}", urdf.display())]
    Tip {
        /// The URDF.
        urdf: PathBuf,
        /// Which leaves there are.
        cause: ModelError,
    },
    /// A parameter word that names nothing.
    #[error(transparent)]
    ParamWord(#[from] ParamWordError),
    /// A parameter id that names nothing.
    #[error(transparent)]
    UnknownParam(#[from] UnknownParam),
    /// An id that names no unknown.
    #[error(transparent)]
    UnknownId(#[from] UnknownId),
    /// A parameter the calibrated URDF could not hold.
    #[error("{id} cannot be written to the calibrated URDF: the tip link '{tip_link}' is the child of moving joint '{joint}'; choose a tip link below a fixed joint")]
    NotExportable {
        /// The parameter.
        id: String,
        /// The tip link.
        tip_link: String,
        /// The last moving joint.
        joint: String,
    },
    /// Every parameter asked for left out.
    #[error("no parameter left to identify: the calibrated URDF could not hold {} (the tip link '{tip_link}' is the child of the last moving joint; choose a tip link below a fixed joint)", ids.join(", "))]
    AllLeftOut {
        /// The parameters left out.
        ids: Vec<String>,
        /// The tip link.
        tip_link: String,
    },
    /// No parameter asked for.
    #[error("no parameter selected")]
    NoParameter,
    /// `fit: newest` with batches too small.
    #[error("newest uses one batch of {poses} poses ({equations} equations) for {parameters} parameters: use at least {needed} poses per batch")]
    NewestBatch {
        /// Poses a batch.
        poses: usize,
        /// Equations a batch.
        equations: usize,
        /// Parameters identified.
        parameters: usize,
        /// Poses a batch needs.
        needed: usize,
    },
    /// `loo: false`.
    #[error("write `loo: true` or leave validation out")]
    LooFalse,
    /// More folds than poses.
    #[error("{folds} folds for {poses} poses; use at most one fold a pose (or loo: true)")]
    FoldsOverPoses {
        /// Folds.
        folds: usize,
        /// Poses.
        poses: usize,
    },
    /// A validation file too small to re-register fold by fold.
    #[error("{} has {poses} poses: re-registering {unknowns} frame and marker unknowns fold by fold (each fold's frames fitted to the others) needs at least {needed}", file.display())]
    ReregisterFewPoses {
        /// The validation file.
        file: PathBuf,
        /// Its poses.
        poses: usize,
        /// Unknowns re-fitted.
        unknowns: usize,
        /// Fewest poses that leave every fold more equations than unknowns.
        needed: usize,
    },
    /// A re-registration without a validation file.
    #[error("re-registers a validation file's frames: it needs validation.file (cross-validation folds share the calibration's frames)")]
    ReregisterNeedsFile,
    /// A validation file without a file source.
    #[error("needs a file source (its layout options are reused)")]
    ValidationNeedsFile,
    /// A validation file with other markers.
    #[error("{} has markers {found:?}, the measurements {expected:?}: they must be the same markers", file.display())]
    ValidationMarkers {
        /// The validation file.
        file: PathBuf,
        /// Its markers.
        found: Vec<usize>,
        /// The measurements'.
        expected: Vec<usize>,
    },
    /// A joint that is not the chain's.
    #[error("'{joint}' is not a moving joint of the chain ({})", chain.join(", "))]
    NotAJoint {
        /// The joint named.
        joint: String,
        /// The chain's joints.
        chain: Vec<String>,
    },
    /// An empty list of joints to move.
    #[error("name at least one joint to move (or leave the key out: all joints)")]
    NoJoints,
    /// A joint named twice.
    #[error("'{joint}' is named twice")]
    JointTwice {
        /// The joint.
        joint: String,
    },
    /// A prior with a model selection that compares models without priors.
    #[error("select_model: {select} compares models without priors; a prior works with select_model none (MAP of the whole set) or evidence (the complete model under the prior as one candidate)")]
    PriorSelection {
        /// The selection.
        select: &'static str,
    },
    /// A prior with a robust loss.
    #[error("a prior and solver.robust together are not supported: the noise and the evidence of a MAP fit assume Gaussian residuals; remove one of them")]
    PriorRobust,
    /// A prior σ far from the expected deviation size.
    #[error("{value:e} {unit} is outside 0.001–1000 × the expected deviation size ({size} {unit}, solver.expected): a tighter prior fixes the parameter (leave it out of parameters.identify), a wider one does nothing{}", if *unitless { format!("; a number without a unit is in {unit}") } else { String::new() })]
    PriorScale {
        /// The σ, SI.
        value: f64,
        /// `m` or `rad`.
        unit: &'static str,
        /// The expected size, SI.
        size: f64,
        /// Whether it was written without a unit.
        unitless: bool,
    },
    /// A shorthand where a prior takes one id.
    #[error("takes one parameter id (joint_2.a); for a whole kind, set parameters.prior.length or .angle")]
    PriorShorthand,
    /// A prior on a parameter not identified.
    #[error(
        "is not among the parameters identified (parameters.identify, less parameters.exclude)"
    )]
    PriorNotIdentified,
    /// A prior on the frame or a marker.
    #[error("the measurement frame and the markers take no prior: the prior is on the robot's own parameters")]
    PriorOnFrames,
    /// `empirical` for a parameter's own σ.
    #[error("a parameter's own σ is declared (a quantity); `empirical` is for the kinds' scales, parameters.prior.length and .angle")]
    PriorEmpiricalId,
    /// A prior that penalises nothing identified.
    #[error(
        "penalises none of the parameters identified: give a σ for their kind (length or angle)"
    )]
    PriorPenalisesNothing,
    /// A prior without any σ.
    #[error("gives no σ: set length and angle (a quantity or `empirical`), or parameters with their own")]
    PriorNoSigma,
    /// An empty prior mean.
    #[error("is empty: write `nominal`, or an earlier calibration's calibration.json, report.json or output folder")]
    PriorMeanEmpty,
    /// A prior mean that cannot be read.
    #[error(transparent)]
    PriorMean(Box<SavedError>),
    /// A poor calibration as a prior mean.
    #[error("{} is a poor calibration ({why}): it cannot serve as a prior mean", file.display())]
    PriorMeanPoor {
        /// Its file.
        file: PathBuf,
        /// Why it is poor.
        why: String,
    },
    /// A prior mean of another chain.
    #[error("{} calibrated another chain ({}): the prior mean must come from this robot's calibration", file.display(), chain.join(" → "))]
    PriorMeanChain {
        /// Its file.
        file: PathBuf,
        /// Its chain's path.
        chain: Vec<String>,
    },
    /// A prior mean of another nominal model.
    #[error("{} was calibrated from another nominal model (a different URDF, or other base and tip links): the prior means are deviations from this robot's nominal values", file.display())]
    PriorMeanNominal {
        /// Its file.
        file: PathBuf,
    },
    /// An empty marker list.
    #[error("give at least one marker")]
    NoMarker,
    /// Markers named twice, or none.
    #[error("{markers:?}: name each marker to use once, and at least one")]
    Markers {
        /// The list written.
        markers: Vec<usize>,
    },
    /// A file unit robocal does not know.
    #[error("unknown unit '{name}' (use {known})")]
    FileUnit {
        /// The unit written.
        name: String,
        /// The units known.
        known: &'static str,
    },
    /// A poses file with several batches.
    #[error("poses_file gives one batch of configurations; got batches: {batches} (leave it out, or split the file and use poses)")]
    PosesFileBatches {
        /// The batches asked for.
        batches: usize,
    },
    /// Both `poses` and `poses_file`.
    #[error("give `poses` (random configurations) or `poses_file`, not both")]
    PosesBoth,
    /// Neither `poses` nor `poses_file`.
    #[error("give `poses` (how many random configurations) or `poses_file` (a CSV of joint configurations)")]
    PosesNone,
    /// No poses or no batches.
    #[error("poses and batches must be at least 1 (got {poses} poses, {batches} batches)")]
    NoPoses {
        /// Poses a batch.
        poses: usize,
        /// Batches.
        batches: usize,
    },
    /// More simulated poses than robocal simulates.
    #[error("{poses} poses × {batches} batches and {validation} validation poses: at most {max} of each")]
    TooManyPoses {
        /// Poses a batch.
        poses: usize,
        /// Batches.
        batches: usize,
        /// Validation poses.
        validation: usize,
        /// The most of each.
        max: usize,
    },
    /// A box whose corners are not ordered.
    #[error("min {min:?} m must be below max {max:?} m on every axis")]
    Corners {
        /// The lowest corner written.
        min: [f64; 3],
        /// The highest.
        max: [f64; 3],
    },
    /// A pose-planning singularity bound that is not positive.
    #[error("must be a positive number (dimensionless: the linear rows are divided by the reach), got {value}")]
    SingularValue {
        /// The value.
        value: f64,
    },
    /// A joint margin that leaves no range.
    #[error("leaves no range of joint '{joint}' (limits [{lower}, {upper}] {unit})")]
    NoRange {
        /// The joint.
        joint: String,
        /// Its lower limit.
        lower: f64,
        /// Its upper limit.
        upper: f64,
        /// `rad` or `m`.
        unit: &'static str,
    },
}

/// What is wrong with the data of a measurement or configurations file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DataProblem {
    /// A file with a header and no rows.
    #[error("no measurements")]
    NoMeasurements,
    /// A joint value outside the URDF limits (`joint_limits: error`).
    #[error("{} (measurements.source.file.joint_limits: error; `warn` keeps such rows)", robocal_common::finding::outside_limits(joint, *value, unit, *lower, *upper))]
    OutsideLimits {
        /// The joint.
        joint: String,
        /// Its value.
        value: f64,
        /// `rad` or `m`.
        unit: &'static str,
        /// Its lower limit.
        lower: Option<f64>,
        /// Its upper limit.
        upper: Option<f64>,
    },
    /// A configuration outside the URDF limits.
    #[error("joint '{joint}' = {value} {unit} is outside its URDF limits [{}, {}] {unit}", lower.unwrap_or(f64::NEG_INFINITY), upper.unwrap_or(f64::INFINITY))]
    ConfigurationOutsideLimits {
        /// The joint.
        joint: String,
        /// Its value.
        value: f64,
        /// `rad` or `m`.
        unit: &'static str,
        /// Its lower limit.
        lower: Option<f64>,
        /// Its upper limit.
        upper: Option<f64>,
    },
    /// A configurations file column that is not a joint.
    #[error("column '{column}' is not a moving joint of the chain ({}); a configuration file holds the joint columns only", chain.join(", "))]
    NotAJointColumn {
        /// The column.
        column: String,
        /// The chain's joints.
        chain: Vec<String>,
    },
    /// More configurations than a file may hold.
    #[error("more than {limit} configurations")]
    TooManyConfigurations {
        /// The limit.
        limit: usize,
    },
    /// A configurations file with a header and no rows.
    #[error("no configurations (a header but no rows)")]
    NoConfigurations,
    /// Joint values that look like degrees (or millimetres) read as SI.
    #[error(
        "the joint values look like {looks_like}, not {read_as}: {rows_outside} of {rows} rows leave the URDF limits, up to {joint} = {value} {read_as}, and in {looks_like} every value is within them; set measurements.source.file.units.{key}: {looks_like} (or joint_limits: ignore if they really are {read_as})"
    )]
    JointUnit {
        /// The joint with the largest value.
        joint: String,
        /// That value as read.
        value: f64,
        /// `rad` or `m`.
        read_as: &'static str,
        /// `deg` or `mm`.
        looks_like: &'static str,
        /// The key under `measurements.source.file.units`: `angle` or `length`.
        key: &'static str,
        /// Rows with a value outside the limits as read.
        rows_outside: usize,
        /// Rows in the file.
        rows: usize,
    },
    /// Measured points that spread otherwise than the robot's tip moves.
    #[error("the measured points spread {ratio:.3e} times as far as the robot's tip moves{hint}")]
    Spread {
        /// The spread of the points over the tip's.
        ratio: f64,
        /// The units that would make them agree, or what else to check.
        hint: SpreadHint,
    },
}

/// What would make a file's points spread as the robot's tip moves.
#[derive(Clone, Debug, PartialEq)]
pub enum SpreadHint {
    /// The other angle unit.
    Angle {
        /// The unit the angles were read in.
        now: &'static str,
        /// The unit they agree in.
        alt: &'static str,
    },
    /// The other length unit.
    Length {
        /// The unit the lengths were read in.
        now: &'static str,
        /// The unit they agree in.
        alt: &'static str,
    },
    /// Both other units.
    Both {
        /// The length unit they agree in.
        length: &'static str,
        /// The angle unit they agree in.
        angle: &'static str,
    },
    /// A URDF in millimetres.
    UrdfInMm {
        /// Its links' sum, m.
        reach_m: f64,
    },
    /// No unit helps.
    NotThisRobot,
}

impl std::fmt::Display for SpreadHint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SpreadHint::Angle { now, alt } => write!(f, " with the joint angles read in {now}; in {alt} they agree: set measurements.source.file.units.angle: {alt}"),
            SpreadHint::Length { now, alt } => write!(f, "; the file's length unit is probably not {now} ({alt}?): set measurements.source.file.units.length"),
            SpreadHint::Both { length, angle } => write!(f, "; in {length} and {angle} they agree: set measurements.source.file.units to {{length: {length}, angle: {angle}}}"),
            SpreadHint::UrdfInMm { reach_m } => write!(f, ", and the URDF's links add up to {reach_m:.1} m: the URDF is probably written in millimetres (URDF lengths are metres)"),
            SpreadHint::NotThisRobot => write!(f, ", in any of the file's possible units: are these the measurements of this robot (robot.urdf, robot.base, robot.tip)?"),
        }
    }
}
