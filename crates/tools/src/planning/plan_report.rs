//! plan.json: what a pose plan chose and what it is worth, beside the
//! median of random sets of the same size from the same candidates.

use robocal_common::Finding;
use robocal_config::Setup;
use robocal_model::KinematicModel;
use robocal_solver::design::{median, Criteria, Design, Selection};
use robocal_solver::{MeasurementKind, Unknown};
use schemars::JsonSchema;
use serde::Serialize;

use super::feasibility::Rejections;
use super::{PlanRequest, Pool, NO_BODY_MODEL, RANDOM_SETS, RANDOM_STREAM};
use robocal_common::names::POSES_FILE;

/// One set's criteria, for plan.json.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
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
    pub(crate) fn new(c: &Criteria) -> SetReport {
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
    pub(crate) fn median(sets: &[Criteria]) -> SetReport {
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
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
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
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct Unidentifiable {
    /// Its id.
    pub id: String,
    /// Whether it has no effect at all on the measurements.
    pub no_effect: bool,
    /// What it trades with: a change δ of it looks like changes factor·δ of these.
    pub trades_with: Vec<Trade>,
}

/// One term of a trade.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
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
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, JsonSchema)]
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
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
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
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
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
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct TargetReport {
    /// The target, m.
    pub rms_m: f64,
    /// Whether the chosen K meets it (false: even the largest K tried does not).
    pub met: bool,
    /// The K tried and their predicted RMS (m), in order.
    pub tried: Vec<(usize, Option<f64>)>,
}

/// The prior a plan was made under (plan.json's `prior`).
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct PlanPrior {
    /// Whether a kind's scale is empirical (then taken at the expected
    /// size of its kind, the scale before any data).
    pub empirical: bool,
    /// σ of the lengths without their own, m (`None`: unpenalised).
    pub length_m: Option<f64>,
    /// σ of the angles without their own, rad (`None`: unpenalised).
    pub angle_rad: Option<f64>,
    /// Parameters with a σ of their own.
    pub own_sigmas: usize,
}

/// The prior of `setup` as the plan uses it, if any.
fn plan_prior(setup: &Setup) -> Option<PlanPrior> {
    use robocal_solver::prior::Sigma;
    let options = &setup.calibrator.options;
    let prior = options.prior.as_ref()?;
    let sigma = |s: Option<Sigma>, expected: f64| match s? {
        Sigma::Declared(v) => Some(v),
        Sigma::Empirical => Some(expected),
    };
    Some(PlanPrior {
        empirical: [prior.length, prior.angle].contains(&Some(Sigma::Empirical)),
        length_m: sigma(prior.length, options.expected.length_m),
        angle_rad: sigma(prior.angle, options.expected.angle_rad),
        own_sigmas: prior.sigmas.len(),
    })
}

/// plan.json.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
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
    /// The prior the poses were planned under (for the posterior's
    /// information); `None`: planned for least squares.
    pub prior: Option<PlanPrior>,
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
    /// What planning noticed, each with its severity and kind (settings
    /// without effect, candidates that span less than the working range).
    pub findings: Vec<Finding>,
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
        robocal_config::joint_files::csv(&names, &self.configurations)
    }
}

/// What the plan chose, and from what.
pub(crate) struct Chosen<'a> {
    /// The candidates.
    pub pool: &'a Pool,
    /// Random configurations of the working range behind the predicted RMS.
    pub validation_poses: usize,
    /// The unknowns of the calibration.
    pub unknowns: &'a [Unknown],
    /// The design of the chosen size.
    pub design: &'a Design,
    /// The poses chosen.
    pub selection: &'a Selection,
    /// What `--target-rms` found, if it was given.
    pub target: Option<TargetReport>,
}

/// The unknowns the design cannot identify, and what each trades with.
fn unidentifiable(
    design: &Design,
    unknowns: &[Unknown],
    model: &KinematicModel,
) -> Vec<Unidentifiable> {
    let id = |u: Unknown| u.id(model);
    design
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
        .collect()
}

/// plan.json for the chosen set, beside the random sets.
pub(crate) fn report(setup: &Setup, request: &PlanRequest, chosen: Chosen<'_>) -> PlanReport {
    let Chosen {
        pool,
        validation_poses,
        unknowns,
        design,
        selection,
        target,
    } = chosen;
    let model = setup.nominal();
    let chain = &setup.robot.chain;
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
    let unidentifiable = unidentifiable(design, unknowns, model);
    PlanReport {
        robocal_version: env!("CARGO_PKG_VERSION").into(),
        config: setup.config_path.display().to_string(),
        config_sha256: setup.config_sha256.clone(),
        robot: chain.robot.clone(),
        joints: chain.joint_names().iter().map(|s| s.to_string()).collect(),
        measurement: setup.setup().kind,
        noise_position_m: setup.setup().noise.position_m,
        noise_orientation_rad: (setup.setup().kind == MeasurementKind::Pose)
            .then_some(setup.setup().noise.orientation_rad),
        frames_estimated: setup.frames_estimated(),
        prior: plan_prior(setup),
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
        findings: Vec::new(),
        caution: NO_BODY_MODEL,
    }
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
