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

use nalgebra::DMatrix;
use robocal_common::FindingKind;
use robocal_config::pose_planning::{self, PlanSettings};
use robocal_config::sources::Source;
use robocal_config::Setup;
use robocal_model::Workspace;
use robocal_solver::design::{Candidates, Design, Selection};
use robocal_solver::{Estimate, Frames, Unknown};

mod error;
mod feasibility;
mod plan_report;
mod search;
mod summary;

pub use error::{PlanError, PlanProblem};
use feasibility::Feasibility;
pub use feasibility::Rejections;
use plan_report::{report, Chosen};
pub use plan_report::{
    CandidateSource, CandidatesReport, ParameterPlan, PlanReport, PosePlan, SelectionReport,
    SetReport, TargetReport, Trade, Unidentifiable,
};
use search::smallest_k;
pub use summary::summary;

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

/// Longest a plan may be estimated to take, s (15 min on the reference
/// machine: 2 cores).
pub const MAX_PLAN_SECONDS: f64 = 900.0;

/// Time of a plan per candidate and chosen pose, s, for p unknowns:
/// (5 + 0.27·p) µs on 2 cores, above the 7.2 µs (p = 12), 14.5 µs (p = 45)
/// and 17.8 µs (p = 49, 7 joints) measured per candidate × pose on whole
/// plans (`scripts/resources.sh`), which took 8–11 exchange passes. It is a
/// typical time, not a bound: a plan needing more passes (at most 50, then
/// 50 of refinement) takes longer in proportion.
pub fn swap_seconds(unknowns: usize) -> f64 {
    (5.0 + 0.27 * unknowns as f64) * 1e-6
}

/// What a plan is estimated to take before any work.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanEstimate {
    /// Candidates.
    pub candidates: usize,
    /// Poses, or the most a --target-rms search tries.
    pub poses: usize,
    /// Unknowns.
    pub unknowns: usize,
    /// Wall time, s.
    pub seconds: f64,
    /// Memory of the candidates' information, bytes.
    pub bytes: f64,
}

/// The estimate of `request` on `setup`: candidates × poses ×
/// [`swap_seconds`] (typical, see there; a --target-rms search tries K doubling
/// up to min(candidates, [`MAX_POSES`]) then bisects: at most 2 + log₂ of
/// that many times its largest K), and the candidates' rows held about
/// five times (weighted, scaled, the identifiable columns, A·M⁻¹, A·H), 8
/// bytes a number.
pub fn estimate(setup: &Setup, request: &PlanRequest) -> Result<PlanEstimate, PlanError> {
    if let PlanSize::Poses(k) = request.size {
        if k > MAX_POSES {
            return Err(plan_error(
                setup,
                PlanProblem::TooManyPoses {
                    poses: k,
                    max: MAX_POSES,
                },
            ));
        }
    }
    Ok(estimate_with(
        setup,
        &pose_planning::settings(setup)?,
        request,
    ))
}

fn estimate_with(setup: &Setup, settings: &PlanSettings, request: &PlanRequest) -> PlanEstimate {
    let unknowns = setup
        .calibrator
        .unknowns(setup.calibrator.candidates.len().saturating_sub(1))
        .len();
    // The same rows as the plan's candidates: a row a coordinate of each
    // marker the frames carry.
    let rows = setup.setup().kind.equations() * setup.calibrator.markers.max(1);
    let candidates = match &settings.candidates {
        Some(f) => f.configurations.len(),
        None => request.candidates.unwrap_or(DEFAULT_CANDIDATES),
    };
    let (poses, tries) = match request.size {
        PlanSize::Poses(k) => (k, 1.0),
        PlanSize::TargetRms(_) => {
            let cap = candidates.clamp(1, MAX_POSES);
            (cap, 2.0 + (cap as f64).log2())
        }
    };
    PlanEstimate {
        candidates,
        poses,
        unknowns,
        seconds: candidates as f64 * poses as f64 * tries * swap_seconds(unknowns),
        bytes: 5.0 * 8.0 * (candidates * rows * unknowns) as f64,
    }
}

/// Most memory (bytes) the candidates' information may take.
pub const MAX_DESIGN_BYTES: f64 = 2.0 * 1024.0 * 1024.0 * 1024.0;

/// The note every plan carries.
pub const NO_BODY_MODEL: &str = "robocal has no model of the robot's body: the floor and keep-out boxes check link origins and measured points only. Check every pose for collisions and reachability in your own planner or simulator before sending it to the robot.";

/// Seed streams (xor-ed with the seed): the validation poses, the random sets.
const VALIDATION_STREAM: u64 = 0x005E_ED0F_7A1D;
const RANDOM_STREAM: u64 = 0x0A1D_0C0F;

/// How many poses to plan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PlanSize {
    /// Exactly this many (K).
    Poses(usize),
    /// The fewest whose predicted validation RMS meets this, m.
    TargetRms(f64),
}

/// What `robocal plan` was asked.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanRequest {
    /// How many poses.
    pub size: PlanSize,
    /// Candidates to draw (default [`DEFAULT_CANDIDATES`]).
    pub candidates: Option<usize>,
    /// Seed of the candidates, the validation poses and the random sets.
    pub seed: u64,
}

/// The frames the plan linearises at: a simulation's true ones; for a
/// file, the known frames, or those the calibration would start from (the
/// registration of the nominal model to the file's data, from
/// `measurements.frame_guess` if given); `plan.frame` replaces the
/// measurement frame.
fn plan_frames(setup: &Setup, settings: &PlanSettings) -> Frames {
    let id = &setup.calibrator;
    let mut frames = match (&setup.source, &id.known_frames) {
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

/// The candidates, after the constraints.
pub(crate) struct Pool {
    offered: usize,
    feasible: Vec<Vec<f64>>,
    rejected: Rejections,
    source: CandidateSource,
    file: Option<String>,
}

/// A plan that cannot be made, for `setup`'s configuration.
pub(crate) fn plan_error(setup: &Setup, problem: PlanProblem) -> PlanError {
    PlanError::Request {
        path: setup.config_path.clone(),
        problem: Box::new(problem),
    }
}

/// The file's candidates or drawn ones, those the constraints keep.
fn pool(
    setup: &Setup,
    settings: &PlanSettings,
    feasibility: &Feasibility<'_>,
    request: &PlanRequest,
) -> Result<Pool, PlanError> {
    let pool = match &settings.candidates {
        Some(f) => {
            if request.candidates.is_some() {
                return Err(plan_error(setup, PlanProblem::CandidatesTwice));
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
            check_candidates(setup, n)?;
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
        return Err(plan_error(
            setup,
            PlanProblem::NoFeasible {
                offered: pool.offered,
                rejected: pool.rejected.clone(),
            },
        ));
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
    /// What the settings' resolution noticed.
    pub findings: Vec<robocal_common::Finding>,
}

impl Prepared {
    /// The feasible candidate configurations, in the candidates' order.
    pub fn configurations(&self) -> &[Vec<f64>] {
        &self.pool.feasible
    }
}

/// Draws (or reads) the candidates, applies the constraints and computes
/// their information.
pub fn prepare(setup: &Setup, request: &PlanRequest) -> Result<Prepared, PlanError> {
    let settings = pose_planning::settings(setup)?;
    let settings = &settings;
    let frames = plan_frames(setup, settings);
    let model = setup.nominal();
    let chain = &setup.robot.chain;
    let feasibility = Feasibility {
        settings,
        chain,
        model,
        frames: &frames,
        reach: chain.reach().max(1e-3),
    };
    let unknowns = setup
        .calibrator
        .unknowns(setup.calibrator.candidates.len().saturating_sub(1));
    let rows = setup.setup().kind.equations() * frames.markers.len();
    let est = estimate_with(setup, settings, request);
    if est.bytes > MAX_DESIGN_BYTES {
        return Err(plan_error(
            setup,
            PlanProblem::Memory {
                candidates: est.candidates,
                rows,
                unknowns: unknowns.len(),
                bytes: est.bytes,
                max: MAX_DESIGN_BYTES,
            },
        ));
    }
    if est.seconds > MAX_PLAN_SECONDS {
        return Err(plan_error(
            setup,
            PlanProblem::Time {
                candidates: est.candidates,
                poses: est.poses,
                unknowns: est.unknowns,
                seconds: est.seconds,
                max: MAX_PLAN_SECONDS,
            },
        ));
    }
    let pool = pool(setup, settings, &feasibility, request)?;
    let (validation, _, _) = feasibility.sample(VALIDATION_POSES, request.seed ^ VALIDATION_STREAM);
    if validation.is_empty() {
        return Err(plan_error(setup, PlanProblem::NoValidationPoses));
    }
    let estimate = Estimate {
        model: model.clone(),
        frames,
    };
    let candidates = Candidates::new(
        &estimate,
        setup.setup(),
        &unknowns,
        &setup.calibrator.options.expected,
        &pool.feasible,
        &validation,
    );
    // Under a prior, the poses are planned for the posterior.
    let options = &setup.calibrator.options;
    let candidates = match &options.prior {
        Some(prior) => candidates.with_prior(&robocal_solver::prior::prior_sigmas(
            prior,
            &unknowns,
            &estimate,
            &options.expected,
        )),
        None => candidates,
    };
    let findings = settings.findings.clone();
    Ok(Prepared {
        pool,
        candidates,
        unknowns,
        validation_poses: validation.len(),
        findings,
    })
}

/// A number of candidates to draw, checked against [`MAX_CANDIDATES`].
pub fn check_candidates(setup: &Setup, count: usize) -> Result<(), PlanError> {
    if count == 0 || count > MAX_CANDIDATES {
        return Err(plan_error(
            setup,
            PlanProblem::CandidateCount {
                count,
                max: MAX_CANDIDATES,
            },
        ));
    }
    Ok(())
}

/// The design of the size `request` asks for, its selection, and what a
/// target RMS found.
fn design_of(
    setup: &Setup,
    request: &PlanRequest,
    prepared: &Prepared,
) -> Result<(Design, Selection, Option<TargetReport>), PlanError> {
    let (pool, candidates, unknowns) = (&prepared.pool, &prepared.candidates, &prepared.unknowns);
    let tolerance = setup.calibrator.options.rank_tolerance;
    // A run refuses fewer equations than unknowns, identifiable or not.
    let least = unknowns.len().div_ceil(candidates.rows_per_pose.max(1));
    let k = match request.size {
        PlanSize::TargetRms(target) => {
            let (d, sel, report) = smallest_k(setup, candidates, tolerance, target, least)?;
            return Ok((d, sel, Some(report)));
        }
        PlanSize::Poses(k) => k,
    };
    let refuse = |problem| Err(plan_error(setup, problem));
    if k < least {
        return refuse(PlanProblem::TooFewPoses {
            poses: k,
            equations: k * candidates.rows_per_pose,
            unknowns: unknowns.len(),
            least,
        });
    }
    if k > MAX_POSES {
        return refuse(PlanProblem::TooManyPoses {
            poses: k,
            max: MAX_POSES,
        });
    }
    if k > pool.feasible.len() && pool.rejected.total() == 0 {
        return refuse(PlanProblem::FewCandidates {
            poses: k,
            candidates: pool.feasible.len(),
        });
    }
    if k > pool.feasible.len() {
        return refuse(PlanProblem::FewFeasible {
            poses: k,
            feasible: pool.feasible.len(),
            offered: pool.offered,
            rejected: pool.rejected.clone(),
        });
    }
    let d = candidates
        .design(k, tolerance)
        .map_err(|e| plan_error(setup, e.into()))?;
    let sel = d.select();
    Ok((d, sel, None))
}

/// Plans the poses `request` asks for.
pub fn plan(setup: &Setup, request: &PlanRequest) -> Result<PosePlan, PlanError> {
    let prepared = prepare(setup, request)?;
    let (design, selection, target) = design_of(setup, request, &prepared)?;
    let Prepared {
        pool,
        candidates,
        unknowns,
        validation_poses,
        mut findings,
    } = prepared;
    let tolerance = setup.calibrator.options.rank_tolerance;
    // Candidates that span less than the working range identify less than
    // its random poses would, and the predicted RMS leaves the rest out.
    let reference = candidates.working_range_identifiability(design.poses, tolerance);
    let missing: Vec<String> = reference
        .identifiable
        .iter()
        .filter(|j| !design.columns.contains(j))
        .map(|&j| unknowns[j].id(setup.nominal()))
        .collect();
    // Of redundant unknowns either may stand for the group: the ranks say
    // whether something is lost, the names only what it likely is.
    if design.unknowns.len() < reference.rank {
        findings.push(
            FindingKind::CandidatesMiss {
                identified: design.unknowns.len(),
                poses: design.poses,
                reference: reference.rank,
                missing,
            }
            .into(),
        );
    }
    let chosen = Chosen {
        pool: &pool,
        validation_poses,
        unknowns: &unknowns,
        design: &design,
        selection: &selection,
        target,
    };
    let mut report = report(setup, request, chosen);
    report.findings = findings;
    Ok(PosePlan {
        configurations: selection
            .chosen
            .iter()
            .map(|&i| pool.feasible[i].clone())
            .collect(),
        report,
    })
}

#[cfg(test)]
mod tests;
