//! The configuration schema of a run (documented key by key in
//! configs/README.md): serde types that mirror the YAML, with unknown keys
//! refused. Values are checked and converted to SI later, by
//! [`crate::setup`]. Paths are relative to the configuration file.

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::Deserialize;

use crate::units::{Quantity, Vector3Q};

/// A whole configuration file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// The robot description and chain.
    pub robot: RobotConfig,
    /// Which parameters to identify.
    pub parameters: ParametersConfig,
    /// What is measured and where the measurements come from.
    pub measurements: MeasurementsConfig,
    /// Identification settings.
    #[serde(default)]
    pub solver: SolverConfig,
    /// Joint-space compensation targets.
    #[serde(default)]
    pub compensation: Option<CompensationConfig>,
    /// Output file names.
    #[serde(default)]
    pub output: OutputConfig,
    /// How to validate the calibration.
    #[serde(default)]
    pub validation: Option<ValidationConfig>,
    /// How `robocal plan` chooses poses (a run parses it, refusing unknown
    /// keys, but does not use it).
    #[serde(default)]
    pub plan: Option<PlanConfig>,
}

/// `plan:` the constraints and candidates of `robocal plan`.
#[derive(Clone, Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct PlanConfig {
    /// A CSV of candidate joint configurations (default: drawn at random
    /// within the joint limits).
    #[serde(default)]
    pub candidates: Option<PathBuf>,
    /// The base link's pose in the measurement frame, as far as it is known
    /// before measuring (default: the simulation's frame; for a file, its
    /// known frame or the registration of the nominal model to its data).
    #[serde(default)]
    pub frame: Option<PoseConfig>,
    /// Margin kept from each revolute joint's limits (an angle).
    #[serde(default)]
    pub joint_margin: Option<Quantity>,
    /// Margin kept from each prismatic joint's limits (a length).
    #[serde(default)]
    pub prismatic_margin: Option<Quantity>,
    /// The instrument's working volume, in the measurement frame: the
    /// measured points must lie inside.
    #[serde(default)]
    pub volume: Option<VolumeConfig>,
    /// Least smallest singular value of the joint Jacobian at the measured
    /// point, its linear rows divided by the chain's reach (dimensionless).
    #[serde(default)]
    pub min_singular_value: Option<f64>,
    /// Height (z) of the floor in the base link frame.
    #[serde(default)]
    pub floor: Option<Quantity>,
    /// Boxes in the base link frame that no link origin nor measured point
    /// may enter.
    #[serde(default)]
    pub keep_out: Vec<BoxConfig>,
    /// Clearance kept from the floor and the keep-out boxes (default 0).
    #[serde(default)]
    pub clearance: Option<Quantity>,
}

/// `plan.volume:` a box or a sphere.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VolumeConfig {
    /// An axis-aligned box.
    #[serde(default, rename = "box")]
    pub cuboid: Option<BoxConfig>,
    /// A sphere.
    #[serde(default)]
    pub sphere: Option<SphereConfig>,
}

/// An axis-aligned box by its corners.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxConfig {
    /// The lowest corner.
    pub min: Vector3Q,
    /// The highest corner.
    pub max: Vector3Q,
}

/// A sphere.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SphereConfig {
    /// Its centre.
    pub center: Vector3Q,
    /// Its radius.
    pub radius: Quantity,
}

/// `validation:` exactly one of its keys.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ValidationConfig {
    /// Leave-one-out cross-validation.
    #[serde(default)]
    pub loo: Option<bool>,
    /// K-fold cross-validation.
    #[serde(default)]
    pub kfold: Option<usize>,
    /// Hold out this fraction of the poses.
    #[serde(default)]
    pub holdout: Option<f64>,
    /// Seed of the kfold/holdout split.
    #[serde(default)]
    pub seed: Option<u64>,
    /// A separate measurement file (same layout and options as the source file).
    #[serde(default)]
    pub file: Option<PathBuf>,
    /// A validation file recorded with the instrument moved: re-fit its
    /// measurement frame (`frame`), or the frame and the markers
    /// (`frame_and_markers`), on its own data, the robot kept as calibrated.
    #[serde(default)]
    pub reregister: Option<ReregisterConfig>,
}

/// What a validation file's re-registration re-fits.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ReregisterConfig {
    /// The measurement frame.
    Frame,
    /// The measurement frame and the markers' offsets.
    FrameAndMarkers,
}

/// Model selection among nested parameter sets (the report repeats the
/// configuration's word).
#[derive(
    Debug, Deserialize, serde::Serialize, schemars::JsonSchema, Clone, Copy, PartialEq, Eq, Default,
)]
#[serde(rename_all = "kebab-case")]
pub enum SelectModelConfig {
    /// Identify the whole configured set.
    #[default]
    None,
    /// Nested sets (offsets → + lengths → all), by BIC.
    Bic,
    /// Single parameters added one at a time while the BIC falls.
    BicForward,
    /// Nested sets by 5-fold cross-validation.
    Cv,
    /// Frames only, the BIC forward model, or the complete model under the
    /// prior (empirical Bayes unless `prior` says otherwise), by their log evidence.
    Evidence,
}

impl SelectModelConfig {
    /// The configuration's word: `none`, `bic`, `bic-forward`, `cv` or `evidence`.
    pub fn as_str(self) -> &'static str {
        match self {
            SelectModelConfig::None => "none",
            SelectModelConfig::Bic => "bic",
            SelectModelConfig::BicForward => "bic-forward",
            SelectModelConfig::Cv => "cv",
            SelectModelConfig::Evidence => "evidence",
        }
    }
}

/// `robot:`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    /// URDF file.
    pub urdf: PathBuf,
    /// Base link (default: the root).
    #[serde(default)]
    pub base: Option<String>,
    /// Tip link (default: the only leaf).
    #[serde(default)]
    pub tip: Option<String>,
}

/// `parameters:`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParametersConfig {
    /// Parameter ids and shorthands to identify.
    pub identify: Vec<String>,
    /// Ids and shorthands removed from that list.
    #[serde(default)]
    pub exclude: Vec<String>,
    /// Choose among nested subsets of them.
    #[serde(default)]
    pub select_model: SelectModelConfig,
    /// A prior on the robot's parameters (MAP identification).
    #[serde(default)]
    pub prior: Option<PriorSetting>,
}

/// `parameters.prior`: `empirical`, or a table.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PriorConfig {
    /// σ of the lengths without their own: a length or `empirical`
    /// (default: lengths unpenalised).
    #[serde(default)]
    pub length: Option<PriorSigma>,
    /// σ of the angles without their own: an angle or `empirical`
    /// (default: angles unpenalised).
    #[serde(default)]
    pub angle: Option<PriorSigma>,
    /// Parameters with their own σ, by id (`joint_2.a: 0.5 mm`); an id
    /// written twice is refused.
    #[serde(default, deserialize_with = "unique_ids")]
    pub parameters: BTreeMap<String, PriorSigma>,
    /// The prior mean: `nominal` (default) or an earlier calibration's
    /// report.json or output folder.
    #[serde(default)]
    pub mean: Option<PathBuf>,
}

impl PriorConfig {
    /// `prior: empirical`: one empirical scale per kind, nominal mean.
    pub fn empirical() -> PriorConfig {
        PriorConfig {
            length: Some(PriorSigma::Empirical),
            angle: Some(PriorSigma::Empirical),
            parameters: BTreeMap::new(),
            mean: None,
        }
    }
}

/// A map of ids that refuses an id written twice (YAML parsers keep the last).
fn unique_ids<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<BTreeMap<String, PriorSigma>, D::Error> {
    struct V;
    impl<'de> serde::de::Visitor<'de> for V {
        type Value = BTreeMap<String, PriorSigma>;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a table of parameter ids and their σ")
        }
        fn visit_map<A: serde::de::MapAccess<'de>>(
            self,
            mut map: A,
        ) -> Result<Self::Value, A::Error> {
            let mut out = BTreeMap::new();
            while let Some((id, sigma)) = map.next_entry::<String, PriorSigma>()? {
                if out.contains_key(&id) {
                    return Err(serde::de::Error::custom(format!("`{id}` is given twice")));
                }
                out.insert(id, sigma);
            }
            Ok(out)
        }
    }
    d.deserialize_map(V)
}

/// A prior σ: a quantity, or `empirical`.
#[derive(Debug, Clone, Copy)]
pub enum PriorSigma {
    /// Declared.
    Value(Quantity),
    /// Estimated from the data.
    Empirical,
}

impl<'de> Deserialize<'de> for PriorSigma {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::IntoDeserializer;
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = PriorSigma;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("`empirical`, a number (SI: m or rad) or a string \"value unit\" such as \"0.5 mm\"")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<PriorSigma, E> {
                if v.trim() == "empirical" {
                    return Ok(PriorSigma::Empirical);
                }
                Quantity::deserialize(v.into_deserializer()).map(PriorSigma::Value)
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<PriorSigma, E> {
                Quantity::deserialize(v.into_deserializer()).map(PriorSigma::Value)
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<PriorSigma, E> {
                self.visit_f64(v as f64)
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<PriorSigma, E> {
                self.visit_f64(v as f64)
            }
        }
        d.deserialize_any(V)
    }
}

/// `parameters.prior` as written: the word `empirical` or a table.
#[derive(Debug, Clone)]
pub struct PriorSetting(pub PriorConfig);

impl<'de> Deserialize<'de> for PriorSetting {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = PriorSetting;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("`empirical`, or a table of length, angle, parameters and mean")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<PriorSetting, E> {
                if v.trim() == "empirical" {
                    Ok(PriorSetting(PriorConfig::empirical()))
                } else {
                    Err(E::custom(format!("`{v}`: write `empirical`, or a table of length, angle, parameters and mean")))
                }
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                map: A,
            ) -> Result<PriorSetting, A::Error> {
                PriorConfig::deserialize(serde::de::value::MapAccessDeserializer::new(map))
                    .map(PriorSetting)
            }
        }
        d.deserialize_any(V)
    }
}

/// Position or pose measurements.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum KindConfig {
    /// Position of a point on the tip link.
    Position,
    /// Position and orientation of a frame on the tip link.
    Pose,
}

/// `measurements:`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeasurementsConfig {
    /// `position` or `pose`.
    #[serde(rename = "type")]
    pub kind: KindConfig,
    /// The measured point on the tip link, tip link frame (default: its origin).
    #[serde(default)]
    pub point: Option<Vector3Q>,
    /// Instrument noise (σ per axis).
    pub noise: NoiseConfig,
    /// Where the measurements come from.
    pub source: SourceConfig,
    /// `estimate` the measurement frame and marker offsets, or take them as
    /// `known` (default: estimate for files, known for simulations).
    #[serde(default)]
    pub frames: Option<FramesMode>,
    /// Starting guess of the base link's pose in the measurement frame.
    #[serde(default)]
    pub frame_guess: Option<PoseConfig>,
}

/// Whether the frames are estimated.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum FramesMode {
    /// Estimated with the robot's parameters.
    Estimate,
    /// Known: identity measurement frame, the marker at `point`.
    Known,
}

/// A pose as xyz and rpy.
#[derive(Debug, Deserialize, Clone, Copy)]
#[serde(deny_unknown_fields)]
pub struct PoseConfig {
    /// Translation.
    pub xyz: Vector3Q,
    /// Roll, pitch, yaw.
    pub rpy: Vector3Q,
}

/// `measurements.source.file:`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FileConfig {
    /// The CSV file.
    pub path: PathBuf,
    /// Units of the file's numbers (default m and rad).
    #[serde(default)]
    pub units: Option<UnitsConfig>,
    /// Marker numbers to use (default: all in the file).
    #[serde(default)]
    pub markers: Option<Vec<usize>>,
    /// Skip columns that are neither joints nor markers (default: error).
    #[serde(default)]
    pub ignore_extra_columns: bool,
    /// Rows whose joint values lie outside the URDF limits: `warn`
    /// (default: a note naming them), `error`, or `ignore`.
    #[serde(default)]
    pub joint_limits: JointLimitsConfig,
}

/// What to do with joint values outside the URDF's limits.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum JointLimitsConfig {
    /// Keep the rows, and say which they are.
    #[default]
    Warn,
    /// Refuse the file, naming the first such row.
    Error,
    /// Keep the rows silently.
    Ignore,
}

/// `units:`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnitsConfig {
    /// `m` or `mm`.
    #[serde(default)]
    pub length: Option<String>,
    /// `rad` or `deg`.
    #[serde(default)]
    pub angle: Option<String>,
}

/// `measurements.noise:`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseConfig {
    /// Position σ per axis.
    pub position: Quantity,
    /// Orientation σ per axis (pose data).
    #[serde(default)]
    pub orientation: Option<Quantity>,
}

/// `measurements.source:` exactly one of its keys.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SourceConfig {
    /// A simulated campaign.
    #[serde(default)]
    pub simulate: Option<SimulateConfig>,
    /// A measurement file.
    #[serde(default)]
    pub file: Option<FileConfig>,
}

/// Use of the batches of a multi-batch campaign.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum FitConfig {
    /// Each iteration fits all poses so far.
    #[default]
    Cumulative,
    /// Each iteration fits its newest batch only.
    Newest,
}

/// `measurements.source.simulate:`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulateConfig {
    /// Seed of every random stream.
    pub seed: u64,
    /// Deviations of the true robot from nominal, by parameter id.
    #[serde(default)]
    pub deviations: BTreeMap<String, Quantity>,
    /// Random deviations on top.
    #[serde(default)]
    pub random: Option<RandomConfig>,
    /// Poses per batch (per iteration); or give `poses_file`.
    #[serde(default)]
    pub poses: Option<usize>,
    /// A CSV of joint configurations to measure at (one batch), e.g. a
    /// planned poses.csv, in place of `poses` random ones.
    #[serde(default)]
    pub poses_file: Option<PathBuf>,
    /// Number of batches; iteration k measures batch k (default 1).
    #[serde(default = "one")]
    pub batches: usize,
    /// How iterations use the batches.
    #[serde(default)]
    pub fit: FitConfig,
    /// Fresh noise-free validation poses on the true robot.
    #[serde(default = "hundred")]
    pub validation_poses: usize,
    /// Gross outliers to add.
    #[serde(default)]
    pub outliers: Option<OutliersConfig>,
    /// True pose of the base link in the measurement frame (default identity).
    #[serde(default)]
    pub frame: Option<PoseConfig>,
    /// True marker positions on the tip link (default: `measurements.point`).
    #[serde(default)]
    pub markers: Option<Vec<Vector3Q>>,
}

/// `simulate.outliers:`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutliersConfig {
    /// Fraction of poses that are outliers.
    pub fraction: f64,
    /// Size of the gross error.
    pub size: Quantity,
}

/// `solver.robust:`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobustConfig {
    /// `huber` or `cauchy`.
    pub loss: LossConfig,
    /// A number: multiple of the median pose's RMS residual; a length: absolute.
    pub scale: Quantity,
}

/// Robust loss.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum LossConfig {
    /// Huber.
    Huber,
    /// Cauchy.
    Cauchy,
}

fn one() -> usize {
    1
}

fn hundred() -> usize {
    100
}

/// `simulate.random:`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomConfig {
    /// σ of length deviations.
    pub length: Quantity,
    /// σ of angle deviations.
    pub angle: Quantity,
    /// Parameters that deviate (default: those identified).
    #[serde(default)]
    pub parameters: Option<Vec<String>>,
}

/// Step rule.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum MethodConfig {
    /// Gauss–Newton with Levenberg–Marquardt fallback.
    #[default]
    GaussNewton,
    /// Levenberg–Marquardt.
    LevenbergMarquardt,
}

/// Selection of identifiable parameters.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum SelectConfig {
    /// Estimate the identifiable, warn about the rest.
    #[default]
    Auto,
    /// Fail if any is unidentifiable.
    Strict,
}

/// `solver.expected:`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExpectedConfig {
    /// Expected size of length deviations.
    pub length: Quantity,
    /// Expected size of angle deviations.
    pub angle: Quantity,
}

/// `solver:`
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct SolverConfig {
    /// `gauss-newton` or `levenberg-marquardt`.
    #[serde(default)]
    pub method: MethodConfig,
    /// Iteration limit (default 50).
    #[serde(default)]
    pub max_iterations: Option<usize>,
    /// Convergence tolerance on the scaled step (default 1e-6).
    #[serde(default)]
    pub tolerance: Option<f64>,
    /// Relative pivot tolerance of the rank decision (default 1e-6).
    #[serde(default)]
    pub rank_tolerance: Option<f64>,
    /// Weak when std > weak_ratio × expected size (default 0.1).
    #[serde(default)]
    pub weak_ratio: Option<f64>,
    /// Expected deviation sizes (default 1 mm, 1 mrad).
    #[serde(default)]
    pub expected: Option<ExpectedConfig>,
    /// `auto` or `strict`.
    #[serde(default)]
    pub select: SelectConfig,
    /// The paper's stopping rule, reported: last batch step < this, in mm
    /// and mrad (default 0.01).
    #[serde(default)]
    pub paper_tolerance: Option<f64>,
    /// Robust loss (iteratively reweighted least squares).
    #[serde(default)]
    pub robust: Option<RobustConfig>,
}

/// `compensation:`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompensationConfig {
    /// Joints that may move (default: all).
    #[serde(default)]
    pub joints: Option<Vec<String>>,
    /// Targets to reach.
    pub targets: Vec<TargetConfig>,
}

/// One compensation target.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetConfig {
    /// Target position of marker 1: base link frame with known frames,
    /// measurement frame when they are estimated.
    pub position: Vector3Q,
    /// Target orientation (roll, pitch, yaw), for a pose target.
    #[serde(default)]
    pub rpy: Option<Vector3Q>,
}

/// `output:`
#[derive(Clone, Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct OutputConfig {
    /// Output folder (relative to the config file); `--out` overrides it.
    #[serde(default)]
    pub dir: Option<PathBuf>,
    /// Report file name (default report.json).
    #[serde(default)]
    pub report: Option<String>,
    /// Calibrated URDF file name (default `<robot>_calibrated.urdf`).
    #[serde(default)]
    pub urdf: Option<String>,
    /// Exports to write beside it: `dh`, `joint-origins`, `ur-kinematics`.
    #[serde(default)]
    pub formats: Vec<String>,
}

/// Largest configuration file accepted (no real one comes near it).
pub const MAX_CONFIG_BYTES: u64 = 4 * 1024 * 1024;

/// Deepest nesting a configuration may have (its schema needs 5).
pub const MAX_DEPTH: usize = 64;

/// The first line where `text` nests deeper than [`MAX_DEPTH`], and how
/// deep, found in one linear pass before the YAML parser (whose cost grows
/// with the square of the depth) sees it. Block nesting counts indentation
/// levels and sequence dashes; flow nesting counts open brackets and
/// braces outside quotes and comments.
pub fn too_deep(text: &str) -> Option<(usize, usize)> {
    let mut indents: Vec<usize> = Vec::new();
    let mut flow = 0usize;
    for (i, line) in text.lines().enumerate() {
        let body = line.trim_start_matches(' ');
        if flow == 0 && !body.is_empty() && !body.starts_with('#') {
            let indent = line.len() - body.len();
            while indents.last().is_some_and(|&top| top >= indent) {
                indents.pop();
            }
            indents.push(indent);
        }
        let dashes = body
            .split_inclusive(' ')
            .take_while(|w| w.trim() == "-")
            .count();
        let (mut quote, mut deepest) = (None, flow);
        for c in body.chars() {
            match (quote, c) {
                (None, '#') => break,
                (None, '"' | '\'') => quote = Some(c),
                (Some(q), c) if c == q => quote = None,
                (None, '[' | '{') => {
                    flow += 1;
                    deepest = deepest.max(flow);
                }
                (None, ']' | '}') => flow = flow.saturating_sub(1),
                _ => {}
            }
        }
        let depth = indents.len() + dashes + deepest;
        if depth > MAX_DEPTH {
            return Some((i + 1, depth));
        }
    }
    None
}

/// Parses the text of a configuration (YAML, or JSON, which is YAML too);
/// no file is read. The parser's errors name the key (`measurements.point:
/// ...`), line and column.
pub fn parse(text: &str) -> Result<Config, serde_yaml::Error> {
    serde_yaml::from_str(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nesting_depth_is_measured_before_parsing() {
        // Every shipped configuration is shallow.
        for entry in
            std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs")).unwrap()
        {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "yaml") {
                let text = std::fs::read_to_string(&path).unwrap();
                assert_eq!(too_deep(&text), None, "{}", path.display());
            }
        }
        // Flow and block nesting, each just past the limit.
        let flow = format!(
            "a: {}{}",
            "[".repeat(MAX_DEPTH + 1),
            "]".repeat(MAX_DEPTH + 1)
        );
        assert_eq!(too_deep(&flow).map(|(l, _)| l), Some(1));
        let block: String = (0..=MAX_DEPTH)
            .map(|k| format!("{}k{k}:\n", " ".repeat(k)))
            .collect();
        assert_eq!(too_deep(&block).map(|(l, _)| l), Some(MAX_DEPTH + 1));
        // Brackets in quotes and comments do not count.
        let quoted = format!("a: \"{}\" # {}", "[".repeat(100), "{".repeat(100));
        assert_eq!(too_deep(&quoted), None);
        let dashes = format!("a:\n{}x\n", "- ".repeat(MAX_DEPTH + 1));
        assert!(too_deep(&dashes).is_some());
    }
}
