//! `robocal plan`: the poses to measure, chosen from the model alone for
//! the calibration a configuration describes (the same robot, parameters,
//! measurement type and point, unknown frames and markers).
//!
//! Candidates are drawn uniformly within the joint limits (less
//! `plan.joint_margin`), or read from `plan.candidates`, and kept when they
//! satisfy the constraints of `plan:` (working volume, distance from
//! singularity, floor, keep-out boxes). [`robocal_solver::design`] then
//! chooses K of them: D-optimal by greedy start and DETMAX exchange, then
//! refined for the predicted validation error (I-criterion). The chosen set
//! is reported beside the median of [`RANDOM_SETS`] random sets of the same
//! size from the same candidates.
//!
//! What to expect (a numpy study of a UR5e complete model over 20 seeds,
//! and this crate's tests): K planned poses predict about the validation
//! error of 1.25–1.45·K random ones, never that of 2·K. Planning's larger
//! value is a guaranteed full rank and the right number of poses.
//!
//! The frames the Jacobians are taken at are the simulation's; for a file
//! configuration, the known frames or those its calibration would start
//! from (the registration of the nominal model to the file's data), with
//! `plan.frame` replacing the measurement frame if given. The design
//! depends on them only weakly. With model selection configured, the plan is for the largest
//! candidate model.
//!
//! robocal has no model of the robot's body: the floor and keep-out boxes
//! check the link origins and the measured points only. The poses must be
//! checked in the user's own planner or simulator before they are sent.

use std::path::Path;

use nalgebra::{DMatrix, Isometry3, Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robocal_model::{joint_jacobian, JointKind, KinematicModel, SerialChain, Workspace};
use robocal_solver::design::{median, Candidates, Criteria, Design, DesignError, Selection};
use robocal_solver::simulate::joint_range;
use robocal_solver::{Estimate, Frames, MeasurementKind, Unknown};
use serde::Serialize;

use crate::config::{BoxConfig, PlanConfig};
use crate::configurations::{self, ConfigurationFile};
use crate::error::Error;
use crate::html::mm;
use crate::plan::RunPlan;
use crate::resolve::Resolver;
use crate::sources::{pose, Source};
use crate::units::Dimension;

/// Random sets the plan is compared with.
pub const RANDOM_SETS: usize = 20;

/// Candidates drawn when neither `--candidates` nor `plan.candidates` says.
pub const DEFAULT_CANDIDATES: usize = 1000;

/// Most candidates `--candidates` may ask for.
pub const MAX_CANDIDATES: usize = 100_000;

/// Random configurations in the working range the I-criterion and the
/// predicted validation RMS average over.
pub const VALIDATION_POSES: usize = 1000;

/// Most poses a plan may have (the exchange costs grow with K·N).
pub const MAX_POSES: usize = 1000;

/// Most memory (bytes) the candidates' information may take.
pub const MAX_DESIGN_BYTES: f64 = 2.0 * 1024.0 * 1024.0 * 1024.0;

/// Draws per wanted configuration before giving up on the constraints.
const ATTEMPTS: usize = 100;

/// The note every plan carries.
pub const NO_BODY_MODEL: &str = "robocal has no model of the robot's body: the floor and keep-out boxes check link origins and measured points only. Check every pose for collisions and reachability in your own planner or simulator before sending it to the robot.";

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
    pub notes: Vec<String>,
}

fn cuboid(r: &mut Resolver, b: &BoxConfig, key: &str) -> Result<Cuboid, Error> {
    let min = r.vector(&b.min, Dimension::Length, &format!("{key}.min"))?;
    let max = r.vector(&b.max, Dimension::Length, &format!("{key}.max"))?;
    if (0..3).any(|k| min[k] >= max[k]) {
        return Err(r.error(
            key,
            format!("min {min:?} m must be below max {max:?} m on every axis"),
        ));
    }
    Ok(Cuboid {
        min: min.into(),
        max: max.into(),
    })
}

/// Resolves `plan:` (reading `plan.candidates`).
fn settings(
    r: &mut Resolver,
    c: &PlanConfig,
    dir: &Path,
    chain: &SerialChain,
) -> Result<PlanSettings, Error> {
    let non_negative = |r: &mut Resolver, q, dim, key: &str| -> Result<f64, Error> {
        let v = r.scalar(q, dim, key)?;
        if v < 0.0 {
            return Err(r.error(key, "must not be negative"));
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
        s.volume = Some(match (&v.cuboid, &v.sphere) {
            (Some(b), None) => Volume::Box(cuboid(r, b, "plan.volume.box")?),
            (None, Some(sp)) => Volume::Sphere {
                center: r
                    .vector(&sp.center, Dimension::Length, "plan.volume.sphere.center")?
                    .into(),
                radius: r.positive(&sp.radius, Dimension::Length, "plan.volume.sphere.radius")?,
            },
            _ => return Err(r.error("plan.volume", "give exactly one of `box:` or `sphere:`")),
        });
    }
    if let Some(v) = c.min_singular_value {
        if !(v.is_finite() && v > 0.0) {
            return Err(r.error(
                "plan.min_singular_value",
                format!("must be a positive number (dimensionless: the linear rows are divided by the reach), got {v}"),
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
    for (j, (lo, hi)) in chain
        .joints
        .iter()
        .map(|j| (j, (j.lower, j.upper)))
        .filter_map(|(j, l)| match l {
            (Some(lo), Some(hi)) => Some((j, (lo, hi))),
            _ => None,
        })
    {
        let m = match j.kind {
            JointKind::Revolute => s.joint_margin_rad,
            JointKind::Prismatic => s.prismatic_margin_m,
        };
        if hi - lo <= 2.0 * m && m > 0.0 {
            let key = match j.kind {
                JointKind::Revolute => "plan.joint_margin",
                JointKind::Prismatic => "plan.prismatic_margin",
            };
            return Err(r.error(
                key,
                format!(
                    "leaves no range of joint '{}' (limits [{lo}, {hi}] {})",
                    j.name,
                    if j.kind == JointKind::Revolute {
                        "rad"
                    } else {
                        "m"
                    }
                ),
            ));
        }
    }
    if let Some(named) = &c.candidates {
        let by = format!("{}: plan.candidates", r.path.display());
        s.candidates = Some(configurations::read(&dir.join(named), by, chain)?);
        s.candidates_named = Some(crate::inputs::tidy(named).display().to_string());
    }
    let has = |k: JointKind| chain.joints.iter().any(|j| j.kind == k);
    let mut unused = |key: &str, why: &str| {
        s.notes.push(format!("{key} has no effect: {why}"));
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

/// What `robocal plan` was asked.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanRequest {
    /// Poses to plan (K), or `None` with a target.
    pub poses: Option<usize>,
    /// The smallest K whose predicted validation RMS meets this (m).
    pub target_rms_m: Option<f64>,
    /// Candidates to draw (default [`DEFAULT_CANDIDATES`]).
    pub candidates: Option<usize>,
    /// Seed of the candidates, the validation poses and the random sets.
    pub seed: u64,
}

/// Why candidates were turned away, by the first constraint each failed.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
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

impl Rejections {
    fn total(&self) -> usize {
        self.joint_margin + self.volume + self.floor + self.keep_out + self.singular
    }
}

/// The constraints, ready to test configurations.
struct Feasibility<'a> {
    settings: &'a PlanSettings,
    chain: &'a SerialChain,
    model: &'a KinematicModel,
    frames: &'a Frames,
    reach: f64,
}

/// Which constraint a configuration fails.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Failed {
    Margin,
    Volume,
    Floor,
    KeepOut,
    Singular,
}

impl Feasibility<'_> {
    fn check(&self, q: &[f64], ws: &mut Workspace, jac: &mut DMatrix<f64>) -> Option<Failed> {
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

    fn count(rejected: &mut Rejections, f: Failed) {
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
    fn sample(&self, wanted: usize, seed: u64) -> (Vec<Vec<f64>>, Rejections, usize) {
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

/// One set's criteria, for plan.json.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SetReport {
    /// ln det of the scaled information matrix (D-criterion); `None` when singular.
    pub d_criterion: Option<f64>,
    /// Numerical rank of the scaled Jacobian over the identifiable unknowns.
    pub rank: usize,
    /// O1 (Borm–Menq): geometric mean of the singular values / √K.
    pub o1: f64,
    /// O2: inverse condition number σ_min/σ_max.
    pub o2: f64,
    /// O3: smallest singular value σ_min.
    pub o3: f64,
    /// O4 (noise amplification): σ_min²/σ_max.
    pub o4: f64,
    /// O5: 1/Σ(1/σ_i).
    pub o5: f64,
    /// Validation RMS (m) predicted on fresh random poses in the working
    /// range at the declared noise: the model error alone.
    pub predicted_validation_rms_m: Option<f64>,
}

impl SetReport {
    fn new(c: &Criteria) -> SetReport {
        SetReport {
            d_criterion: c.log_det.is_finite().then_some(c.log_det),
            rank: c.rank,
            o1: c.o[0],
            o2: c.o[1],
            o3: c.o[2],
            o4: c.o[3],
            o5: c.o[4],
            predicted_validation_rms_m: c.predicted_rms_m,
        }
    }

    /// The median of each figure over `sets` (a singular set counts as
    /// −∞ D-criterion and infinite RMS).
    fn median(sets: &[Criteria]) -> SetReport {
        let med = |f: &dyn Fn(&Criteria) -> f64| {
            let mut v: Vec<f64> = sets.iter().map(f).collect();
            median(&mut v).unwrap_or(f64::NAN)
        };
        let finite = |v: f64| v.is_finite().then_some(v);
        let mut ranks: Vec<usize> = sets.iter().map(|c| c.rank).collect();
        ranks.sort_unstable();
        SetReport {
            d_criterion: finite(med(&|c| c.log_det)),
            rank: ranks.get(ranks.len() / 2).copied().unwrap_or(0),
            o1: med(&|c| c.o[0]),
            o2: med(&|c| c.o[1]),
            o3: med(&|c| c.o[2]),
            o4: med(&|c| c.o[3]),
            o5: med(&|c| c.o[4]),
            predicted_validation_rms_m: finite(med(&|c| {
                c.predicted_rms_m.unwrap_or(f64::INFINITY)
            })),
        }
    }
}

/// A parameter's predicted σ.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ParameterPlan {
    /// Its id.
    pub id: String,
    /// `m` or `rad`.
    pub unit: &'static str,
    /// Predicted σ with the planned poses, at the declared noise (unit above).
    pub sigma_planned: Option<f64>,
    /// The median over the random sets (unit above).
    pub sigma_random_median: Option<f64>,
}

/// A parameter the candidates cannot identify.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Unidentifiable {
    /// Its id.
    pub id: String,
    /// Whether it has no effect at all on the measurements.
    pub no_effect: bool,
    /// What it trades with: a change δ of it looks like changes factor·δ of these.
    pub trades_with: Vec<Trade>,
}

/// One term of a trade.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Trade {
    /// The identifiable parameter.
    pub id: String,
    /// The factor, in `factor_unit`.
    pub factor: f64,
    /// Its unit: the identifiable parameter's unit per the other's (`1`,
    /// `m/rad` or `rad/m`).
    pub factor_unit: &'static str,
}

/// Where candidates come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CandidateSource {
    /// Drawn uniformly within the joint limits less the margins.
    Random,
    /// Read from `plan.candidates`.
    File,
}

impl CandidateSource {
    /// `random` or `file`.
    pub fn as_str(self) -> &'static str {
        match self {
            CandidateSource::Random => "random",
            CandidateSource::File => "file",
        }
    }
}

/// Where the candidates came from.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CandidatesReport {
    /// Drawn or read.
    pub source: CandidateSource,
    /// The file, as the configuration names it.
    pub file: Option<String>,
    /// Candidates offered (drawn, or the file's rows).
    pub offered: usize,
    /// Candidates that satisfied every constraint.
    pub feasible: usize,
    /// The others, by the first constraint they failed.
    pub rejected: Rejections,
    /// Random configurations in the working range behind the predicted RMS.
    pub validation_poses: usize,
}

/// How the selection went.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SelectionReport {
    /// D-criterion of the greedy start.
    pub greedy_d_criterion: Option<f64>,
    /// Swaps of the DETMAX exchange.
    pub d_swaps: usize,
    /// Swaps of the I-criterion refinement.
    pub i_swaps: usize,
    /// Exchange passes.
    pub passes: usize,
}

/// What `--target-rms` found.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TargetReport {
    /// The target, m.
    pub rms_m: f64,
    /// Whether the chosen K meets it (false: even the largest K tried does not).
    pub met: bool,
    /// The K tried and their predicted RMS (m), in order.
    pub tried: Vec<(usize, Option<f64>)>,
}

/// plan.json.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlanReport {
    /// robocal's version.
    pub robocal_version: String,
    /// The configuration, as given.
    pub config: String,
    /// sha256 of its bytes.
    pub config_sha256: String,
    /// The robot's name.
    pub robot: String,
    /// The moving joints, as poses.csv's columns.
    pub joints: Vec<String>,
    /// `position` or `pose`.
    pub measurement: MeasurementKind,
    /// Declared position noise, m per axis.
    pub noise_position_m: f64,
    /// Declared orientation noise, rad per axis (pose data).
    pub noise_orientation_rad: Option<f64>,
    /// Whether the measurement frame and markers are unknown (estimated).
    pub frames_estimated: bool,
    /// Poses planned (K).
    pub poses: usize,
    /// The seed.
    pub seed: u64,
    /// `--target-rms`, if given.
    pub target: Option<TargetReport>,
    /// The candidates.
    pub candidates: CandidatesReport,
    /// Unknowns of the calibration (robot parameters, frames, markers).
    pub unknowns: usize,
    /// Those K poses of the candidates can identify.
    pub identifiable: Vec<String>,
    /// The others, and what each trades with.
    pub unidentifiable: Vec<Unidentifiable>,
    /// The planned set.
    pub planned: SetReport,
    /// The median of the random sets of the same size.
    pub random_median: SetReport,
    /// How many random sets the median is of.
    pub random_sets: usize,
    /// The fewest random poses whose median predicted validation RMS is
    /// at most the planned set's (`None`: not reached with every candidate).
    pub random_poses_matching: Option<usize>,
    /// The predicted σ of every identifiable parameter.
    pub parameters: Vec<ParameterPlan>,
    /// How the selection went.
    pub selection: SelectionReport,
    /// The poses file, in the output folder.
    pub poses_file: String,
    /// Warnings and notes about the plan (settings without effect,
    /// candidates that span less than the working range).
    pub notes: Vec<String>,
    /// Read this before sending the poses.
    pub caution: &'static str,
}

impl PlanReport {
    /// plan.json's text.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default() + "\n"
    }
}

/// A finished plan.
#[derive(Clone, Debug)]
pub struct PosePlan {
    /// The chosen configurations, in the order chosen.
    pub configurations: Vec<Vec<f64>>,
    /// plan.json.
    pub report: PlanReport,
}

impl PosePlan {
    /// poses.csv's text.
    pub fn poses_csv(&self) -> String {
        let names: Vec<&str> = self.report.joints.iter().map(String::as_str).collect();
        configurations::csv(&names, &self.configurations)
    }
}

/// The poses file's name in the output folder.
pub const POSES_FILE: &str = "poses.csv";

/// The plan file's name in the output folder.
pub const PLAN_FILE: &str = "plan.json";

/// The frames the plan linearises at: a simulation's true ones; for a
/// file, the known frames, or those the calibration would start from (the
/// registration of the nominal model to the file's data, from
/// `measurements.frame_guess` if given); `plan.frame` replaces the
/// measurement frame.
fn plan_frames(run: &RunPlan, settings: &PlanSettings) -> Frames {
    let id = &run.identification;
    let mut frames = match (&run.source, &id.known_frames) {
        (Source::Simulated(s), _) => s.frames.clone(),
        (Source::File(_), Some(known)) => known.clone(),
        (Source::File(f), None) => robocal_solver::registration::initial_frames_from(
            &id.nominal,
            &f.data.observations,
            id.markers,
            id.frame_guess,
        ),
    };
    if let Some(f) = settings.frame {
        frames.measurement_from_base = f;
    }
    frames
}

fn design_error(run: &RunPlan) -> impl Fn(DesignError) -> Error + '_ {
    |cause| Error::Plan {
        path: run.config_path.clone(),
        message: cause.to_string(),
    }
}

/// The candidates, after the constraints.
struct Pool {
    offered: usize,
    feasible: Vec<Vec<f64>>,
    rejected: Rejections,
    source: CandidateSource,
    file: Option<String>,
}

fn plan_error(run: &RunPlan, message: String) -> Error {
    Error::Plan {
        path: run.config_path.clone(),
        message,
    }
}

/// The file's candidates or drawn ones, those the constraints keep.
fn pool(
    run: &RunPlan,
    settings: &PlanSettings,
    feasibility: &Feasibility<'_>,
    request: &PlanRequest,
) -> Result<Pool, Error> {
    let pool = match &settings.candidates {
        Some(f) => {
            if request.candidates.is_some() {
                return Err(plan_error(
                    run,
                    "a number of candidates to draw was given, but plan.candidates lists the candidates: use one or the other".into(),
                ));
            }
            let model = feasibility.model;
            let mut ws = Workspace::new(model);
            let mut jac = DMatrix::zeros(6, model.dof());
            let mut rejected = Rejections::default();
            let mut feasible = Vec::new();
            for q in &f.configurations {
                match feasibility.check(q, &mut ws, &mut jac) {
                    None => feasible.push(q.clone()),
                    Some(why) => Feasibility::count(&mut rejected, why),
                }
            }
            Pool {
                offered: f.configurations.len(),
                feasible,
                rejected,
                source: CandidateSource::File,
                file: settings.candidates_named.clone(),
            }
        }
        None => {
            let n = request.candidates.unwrap_or(DEFAULT_CANDIDATES);
            if n == 0 || n > MAX_CANDIDATES {
                return Err(plan_error(
                    run,
                    format!("the number of candidates to draw must be between 1 and {MAX_CANDIDATES}, got {n}"),
                ));
            }
            let (feasible, rejected, offered) = feasibility.sample(n, request.seed);
            Pool {
                offered,
                feasible,
                rejected,
                source: CandidateSource::Random,
                file: None,
            }
        }
    };
    if pool.feasible.is_empty() {
        let r = &pool.rejected;
        return Err(plan_error(run, format!(
            "no candidate satisfies the constraints of plan: ({} offered; rejected by joint margin {}, working volume {}, floor {}, keep-out boxes {}, singularity {})",
            pool.offered, r.joint_margin, r.volume, r.floor, r.keep_out, r.singular
        )));
    }
    Ok(pool)
}

/// The candidates of a plan, their information, and the random
/// configurations of the working range behind the predicted RMS: what
/// [`plan`] chooses from (public for tests and benchmarks).
pub struct Prepared {
    pool: Pool,
    /// The information of the feasible candidates.
    pub candidates: Candidates,
    /// The unknowns of the calibration.
    pub unknowns: Vec<Unknown>,
    /// Random configurations of the working range used for the predicted RMS.
    pub validation_poses: usize,
    /// Notes on the settings.
    pub notes: Vec<String>,
}

impl Prepared {
    /// The feasible candidate configurations, in the candidates' order.
    pub fn configurations(&self) -> &[Vec<f64>] {
        &self.pool.feasible
    }
}

/// Draws (or reads) the candidates, applies the constraints and computes
/// their information.
pub fn prepare(run: &RunPlan, request: &PlanRequest) -> Result<Prepared, Error> {
    let settings = match &run.planning {
        Some(c) => {
            let mut r = Resolver::new(&run.config_path);
            settings(&mut r, c, &run.config_dir, &run.robot.chain)?
        }
        None => PlanSettings::default(),
    };
    let settings = &settings;
    let frames = plan_frames(run, settings);
    let model = run.nominal();
    let chain = &run.robot.chain;
    let feasibility = Feasibility {
        settings,
        chain,
        model,
        frames: &frames,
        reach: chain.reach().max(1e-3),
    };
    let unknowns = run
        .identification
        .unknowns(run.identification.candidates.len().saturating_sub(1));
    let rows = run.setup().kind.equations() * frames.markers.len();
    let wanted = match &settings.candidates {
        Some(f) => f.configurations.len(),
        None => request.candidates.unwrap_or(DEFAULT_CANDIDATES),
    };
    // The candidates' rows are held about five times (weighted, scaled, the
    // identifiable columns, A·M⁻¹, A·H), 8 bytes a number.
    let bytes = 5.0 * 8.0 * (wanted * rows * unknowns.len()) as f64;
    if bytes > MAX_DESIGN_BYTES {
        return Err(plan_error(run, format!(
            "{wanted} candidates of {rows} rows and {} unknowns would take about {:.1} GB (at most {:.1} GB): use fewer candidates",
            unknowns.len(), bytes / 1e9, MAX_DESIGN_BYTES / 1e9
        )));
    }
    let pool = pool(run, settings, &feasibility, request)?;
    let (validation, _, _) = feasibility.sample(VALIDATION_POSES, request.seed ^ VALIDATION_STREAM);
    if validation.is_empty() {
        return Err(plan_error(run, "no random configuration of the working range satisfies the constraints of plan:, so none can stand for the validation poses".into()));
    }
    let estimate = Estimate {
        model: model.clone(),
        frames,
    };
    let candidates = Candidates::new(
        &estimate,
        run.setup(),
        &unknowns,
        &run.identification.options.expected,
        &pool.feasible,
        &validation,
    );
    let mut notes = settings.notes.clone();
    if run.identification.options.prior.is_some() {
        notes.push("parameters.prior has no effect: the poses are planned for least squares of the parameters, without the prior (which only adds information)".to_string());
    }
    Ok(Prepared {
        pool,
        candidates,
        unknowns,
        validation_poses: validation.len(),
        notes,
    })
}

/// Plans the poses `request` asks for.
pub fn plan(run: &RunPlan, request: &PlanRequest) -> Result<PosePlan, Error> {
    let Prepared {
        pool,
        candidates,
        unknowns,
        validation_poses,
        mut notes,
        ..
    } = prepare(run, request)?;
    let options = &run.identification.options;
    let tolerance = options.rank_tolerance;
    // A run refuses fewer equations than unknowns, identifiable or not.
    let least = unknowns.len().div_ceil(candidates.rows_per_pose.max(1));
    let (design, selection, target) = match (request.poses, request.target_rms_m) {
        (Some(k), None) if k < least => {
            return Err(plan_error(run, format!(
                "{k} poses give {} equations, but the calibration has {} unknowns and a run needs as many equations: plan at least {least} poses",
                k * candidates.rows_per_pose,
                unknowns.len()
            )))
        }
        (Some(k), None) if k > MAX_POSES => {
            return Err(plan_error(run, format!(
                "{k} poses asked for: robocal plans at most {MAX_POSES} (beyond a few hundred poses random ones do nearly as well)"
            )))
        }
        (Some(k), None) if k > pool.feasible.len() && pool.rejected.total() == 0 => {
            return Err(plan_error(run, format!(
                "{k} poses asked for, but only {} candidate configurations: offer at least {k}",
                pool.feasible.len()
            )))
        }
        (Some(k), None) if k > pool.feasible.len() => {
            let r = &pool.rejected;
            return Err(plan_error(run, format!(
                "{k} poses asked for, but only {} of the {} candidates satisfy the constraints of plan: (rejected by joint margin {}, working volume {}, floor {}, keep-out boxes {}, singularity {}); offer more candidates or relax the constraints",
                pool.feasible.len(), pool.offered, r.joint_margin, r.volume, r.floor, r.keep_out, r.singular
            )))
        }
        (Some(k), None) => {
            let d = candidates.design(k, tolerance).map_err(design_error(run))?;
            let sel = d.select();
            (d, sel, None)
        }
        (None, Some(target)) => {
            let (d, sel, report) = smallest_k(run, &candidates, tolerance, target, least)?;
            (d, sel, Some(report))
        }
        _ => {
            return Err(plan_error(
                run,
                "give a number of poses or a target RMS, exactly one".into(),
            ))
        }
    };
    // Candidates that span less than the working range identify less than
    // its random poses would, and the predicted RMS leaves the rest out.
    let reference = candidates.working_range_identifiability(design.poses, tolerance);
    let missing: Vec<String> = reference
        .identifiable
        .iter()
        .filter(|j| !design.columns.contains(j))
        .map(|&j| unknowns[j].id(run.nominal()))
        .collect();
    // Of redundant unknowns either may stand for the group: the ranks say
    // whether something is lost, the names only what it likely is.
    if design.unknowns.len() < reference.rank {
        notes.push(format!(
            "warning: the candidates identify {} unknowns, {} random poses of the working range {}; among those the candidates miss: {}. What they miss stays nominal in a calibration from these poses, and the predicted validation RMS leaves out its error: offer candidates that move every joint",
            design.unknowns.len(),
            design.poses,
            reference.rank,
            missing.join(", ")
        ));
    }
    let mut report = report(
        run,
        request,
        &pool,
        validation_poses,
        &unknowns,
        &design,
        &selection,
        target,
    );
    report.notes = notes;
    Ok(PosePlan {
        configurations: selection
            .chosen
            .iter()
            .map(|&i| pool.feasible[i].clone())
            .collect(),
        report,
    })
}

/// plan.json for the chosen set, beside the random sets.
#[allow(clippy::too_many_arguments)]
fn report(
    run: &RunPlan,
    request: &PlanRequest,
    pool: &Pool,
    validation_poses: usize,
    unknowns: &[Unknown],
    design: &Design,
    selection: &Selection,
    target: Option<TargetReport>,
) -> PlanReport {
    let model = run.nominal();
    let chain = &run.robot.chain;
    let k = design.poses;
    let planned = design.evaluate(&selection.chosen);
    let random: Vec<Criteria> = design
        .random_sets(k, RANDOM_SETS, request.seed ^ RANDOM_STREAM)
        .iter()
        .map(|s| design.evaluate(s))
        .collect();
    let matching = planned
        .predicted_rms_m
        .and_then(|x| random_poses_matching(design, x, k, request.seed));
    let id = |u: Unknown| u.id(model);
    let parameters = design
        .unknowns
        .iter()
        .enumerate()
        .map(|(j, &u)| {
            let mut r: Vec<f64> = random
                .iter()
                .map(|c| c.sigma.as_ref().map_or(f64::INFINITY, |s| s[j]))
                .collect();
            ParameterPlan {
                id: id(u),
                unit: if u.is_angle() { "rad" } else { "m" },
                sigma_planned: planned.sigma.as_ref().map(|s| s[j]),
                sigma_random_median: median(&mut r).filter(|v| v.is_finite()),
            }
        })
        .collect();
    let unidentifiable = design
        .identifiability
        .unidentified
        .iter()
        .map(|u| Unidentifiable {
            id: id(unknowns[u.index]),
            no_effect: u.no_effect,
            trades_with: u
                .trades_with
                .iter()
                .map(|&(i, factor)| Trade {
                    id: id(unknowns[i]),
                    factor,
                    factor_unit: match (unknowns[i].is_angle(), unknowns[u.index].is_angle()) {
                        (false, true) => "m/rad",
                        (true, false) => "rad/m",
                        _ => "1",
                    },
                })
                .collect(),
        })
        .collect();
    PlanReport {
        robocal_version: env!("CARGO_PKG_VERSION").into(),
        config: run.config_path.display().to_string(),
        config_sha256: run.config_sha256.clone(),
        robot: chain.robot.clone(),
        joints: chain.joint_names().iter().map(|s| s.to_string()).collect(),
        measurement: run.setup().kind,
        noise_position_m: run.setup().noise.position_m,
        noise_orientation_rad: (run.setup().kind == MeasurementKind::Pose)
            .then_some(run.setup().noise.orientation_rad),
        frames_estimated: run.frames_estimated(),
        poses: k,
        seed: request.seed,
        target,
        candidates: CandidatesReport {
            source: pool.source,
            file: pool.file.clone(),
            offered: pool.offered,
            feasible: pool.feasible.len(),
            rejected: pool.rejected.clone(),
            validation_poses,
        },
        unknowns: unknowns.len(),
        identifiable: design.unknowns.iter().map(|&u| id(u)).collect(),
        unidentifiable,
        planned: SetReport::new(&planned),
        random_median: SetReport::median(&random),
        random_sets: RANDOM_SETS,
        random_poses_matching: matching,
        parameters,
        selection: SelectionReport {
            greedy_d_criterion: selection
                .greedy_log_det
                .is_finite()
                .then_some(selection.greedy_log_det),
            d_swaps: selection.d_swaps,
            i_swaps: selection.i_swaps,
            passes: selection.passes,
        },
        poses_file: POSES_FILE.into(),
        notes: Vec::new(),
        caution: NO_BODY_MODEL,
    }
}

/// Seed streams (xor-ed with the seed): the validation poses, the random sets.
const VALIDATION_STREAM: u64 = 0x005E_ED0F_7A1D;
const RANDOM_STREAM: u64 = 0x0A1D_0C0F;

/// The smallest K whose planned set's predicted validation RMS meets
/// `target` (m) over every unknown that the candidates identify (a K too
/// small to identify them all does not count, whatever its RMS over the
/// rest): K doubles from `least` (the fewest poses a run accepts: as many
/// equations as unknowns), up to the candidates or [`MAX_POSES`], until one meets
/// it, then a bisection (the predicted RMS falls with K: a planned set of
/// K + 1 poses is assumed no worse than one of K).
fn smallest_k(
    run: &RunPlan,
    candidates: &Candidates,
    tolerance: f64,
    target: f64,
    least: usize,
) -> Result<(Design, Selection, TargetReport), Error> {
    let r = candidates.rows_per_pose;
    let cap = candidates.count.min(MAX_POSES);
    let full = candidates.identifiability(cap, tolerance).rank;
    let mut tried = Vec::new();
    let mut attempt = |k: usize| -> Result<Option<(Design, Selection, bool)>, Error> {
        match candidates.design(k, tolerance) {
            Ok(d) => {
                let sel = d.select();
                let rms = d.evaluate(&sel.chosen).predicted_rms_m;
                tried.push((k, rms));
                let meets = d.unknowns.len() == full && rms.is_some_and(|v| v <= target);
                Ok(Some((d, sel, meets)))
            }
            Err(DesignError::TooFewPoses { .. }) => Ok(None),
            Err(e) => Err(design_error(run)(e)),
        }
    };
    let mut k = full.div_ceil(r).max(least).clamp(1, cap);
    let mut failed_below = k - 1;
    let mut last = None;
    loop {
        match attempt(k)? {
            Some((d, sel, true)) => {
                last = Some((d, sel, true));
                break;
            }
            Some((d, sel, false)) => last = Some((d, sel, false)),
            None => {}
        }
        failed_below = k;
        if k == cap {
            break;
        }
        k = (k * 2).min(cap);
    }
    let Some((mut d, mut sel, met)) = last else {
        return Err(plan_error(
            run,
            format!("no number of poses up to {cap} identifies the unknowns"),
        ));
    };
    if met {
        let (mut lo, mut hi) = (failed_below + 1, d.poses);
        while lo < hi {
            let mid = (lo + hi) / 2;
            match attempt(mid)? {
                Some((dm, sm, true)) => {
                    (d, sel) = (dm, sm);
                    hi = mid;
                }
                _ => lo = mid + 1,
            }
        }
    }
    Ok((
        d,
        sel,
        TargetReport {
            rms_m: target,
            met,
            tried,
        },
    ))
}

/// The fewest random poses (median over [`RANDOM_SETS`] sets) whose
/// predicted validation RMS is at most `rms` (m), searched upward from `k`.
fn random_poses_matching(design: &Design, rms: f64, k: usize, seed: u64) -> Option<usize> {
    let n = design.candidates();
    let median_rms = |size: usize| {
        let mut v: Vec<f64> = design
            .random_sets(
                size,
                RANDOM_SETS,
                seed ^ (size as u64).wrapping_mul(0x9E37_79B9),
            )
            .iter()
            .map(|s| design.evaluate(s).predicted_rms_m.unwrap_or(f64::INFINITY))
            .collect();
        median(&mut v).unwrap_or(f64::INFINITY)
    };
    let (mut lo, mut hi) = (k, k);
    loop {
        if median_rms(hi) <= rms {
            break;
        }
        if hi >= n {
            return None;
        }
        lo = hi + 1;
        hi = (hi * 2).min(n);
    }
    while lo < hi {
        let mid = (lo + hi) / 2;
        if median_rms(mid) <= rms {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    Some(hi)
}

/// The summary's table: the plan beside the random sets' median.
fn comparison(s: &mut String, r: &PlanReport) {
    use std::fmt::Write;
    let _ = writeln!(
        s,
        "{:<34}{:>14}{:>22}",
        "",
        "planned",
        format!("random (median of {})", r.random_sets)
    );
    let row = |s: &mut String, name: &str, a: String, b: String| {
        let _ = writeln!(s, "{name:<34}{a:>14}{b:>22}");
    };
    let opt = |v: Option<f64>| v.map_or("singular".into(), |v| format!("{v:.2}"));
    let (p, q) = (&r.planned, &r.random_median);
    row(
        s,
        "predicted validation RMS, mm (3-D)",
        mm(p.predicted_validation_rms_m),
        mm(q.predicted_validation_rms_m),
    );
    row(
        s,
        "D-criterion (ln det)",
        opt(p.d_criterion),
        opt(q.d_criterion),
    );
    row(s, "rank", p.rank.to_string(), q.rank.to_string());
    for (name, a, b) in [
        ("O1 (Borm-Menq)", p.o1, q.o1),
        ("O2 (1/condition)", p.o2, q.o2),
        ("O3 (min singular value)", p.o3, q.o3),
        ("O4 (noise amplification)", p.o4, q.o4),
        ("O5 (Sun-Hollerbach)", p.o5, q.o5),
    ] {
        row(s, name, format!("{a:.4e}"), format!("{b:.4e}"));
    }
    let _ = writeln!(
        s,
        "(the predicted RMS is of the marker positions on fresh random poses of the working range, model error alone, at the declared noise; ln det and O1–O5 are dimensionless: the Jacobian in units of the noise σ per expected deviation size)"
    );
}

/// The plan's summary for a terminal (mm, mrad).
pub fn summary(r: &PlanReport) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "plan for {} ({} measurements, {} unknowns{}): {} poses from {} feasible candidates ({})",
        r.robot,
        r.measurement.as_str(),
        r.unknowns,
        if r.frames_estimated {
            ", frames estimated"
        } else {
            ""
        },
        r.poses,
        r.candidates.feasible,
        match r.candidates.source {
            CandidateSource::Random => format!(
                "drawn within the joint limits until as many satisfied the constraints: {} drawn",
                r.candidates.offered
            ),
            CandidateSource::File => format!(
                "{} rows of {}",
                r.candidates.offered,
                r.candidates.file.as_deref().unwrap_or("plan.candidates")
            ),
        }
    );
    let rej = &r.candidates.rejected;
    if rej.total() > 0 {
        let _ = writeln!(
            s,
            "rejected candidates: joint margin {}, working volume {}, floor {}, keep-out {}, singularity {}",
            rej.joint_margin, rej.volume, rej.floor, rej.keep_out, rej.singular
        );
    }
    let _ = writeln!(
        s,
        "identifiable: {} of {} unknowns",
        r.identifiable.len(),
        r.unknowns
    );
    for u in &r.unidentifiable {
        let with: Vec<String> = u
            .trades_with
            .iter()
            .map(|t| match t.factor_unit {
                "1" => format!("{:+.3}·{}", t.factor, t.id),
                unit => format!("{:+.3} {unit}·{}", t.factor, t.id),
            })
            .collect();
        let _ = writeln!(
            s,
            "  not identifiable: {}{}",
            u.id,
            if u.no_effect {
                " (no effect on the measurements)".to_string()
            } else {
                format!(" (trades with {})", with.join(" "))
            }
        );
    }
    comparison(&mut s, r);
    for n in &r.notes {
        if n.starts_with("warning:") {
            let _ = writeln!(s, "{n}");
        } else {
            let _ = writeln!(s, "note: {n}");
        }
    }
    match r.random_poses_matching {
        _ if r.planned.predicted_validation_rms_m.is_none() => {
            let _ = writeln!(
                s,
                "the planned set is singular: it cannot identify every identifiable unknown; plan more poses"
            );
        }
        Some(n) => {
            let _ = writeln!(
                s,
                "random poses needed for the same predicted RMS: {n} ({:.2}× the plan)",
                n as f64 / r.poses.max(1) as f64
            );
        }
        None => {
            let _ = writeln!(
                s,
                "random poses needed for the same predicted RMS: more than the {} candidates",
                r.candidates.feasible
            );
        }
    }
    if let Some(t) = &r.target {
        let _ = writeln!(
            s,
            "target {} mm: {}",
            mm(Some(t.rms_m)),
            if t.met {
                format!("met with {} poses (the fewest)", r.poses)
            } else {
                format!("not met even with {} poses", r.poses)
            }
        );
    }
    let _ = writeln!(
        s,
        "predicted σ at the declared noise, planned / random median:"
    );
    for p in &r.parameters {
        let unit = if p.unit == "rad" { "mrad" } else { "mm" };
        let _ = writeln!(
            s,
            "  {:<22}{:>12} {unit:<4}{:>12} {unit}",
            p.id,
            mm(p.sigma_planned),
            mm(p.sigma_random_median)
        );
    }
    let _ = writeln!(s, "caution: {}", r.caution);
    s
}
