//! Why poses cannot be planned: `plan:` that cannot be resolved, or a
//! request the candidates cannot meet.

use std::path::PathBuf;

use robocal_config::ConfigError;
use robocal_solver::design::DesignError;

use super::feasibility::Rejections;

/// Why poses cannot be planned.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlanError {
    /// `plan:` cannot be resolved.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The plan asked for cannot be made.
    #[error("{}: plan: {problem}", path.display())]
    Request {
        /// The configuration file.
        path: PathBuf,
        /// Why.
        problem: Box<PlanProblem>,
    },
}

impl PlanError {
    /// Whether the input is to blame: always, for a plan.
    pub fn is_bad_input(&self) -> bool {
        true
    }
}

/// What is wrong with a plan's request.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlanProblem {
    /// A count of candidates to draw beside a file of them.
    #[error("a number of candidates to draw was given, but plan.candidates lists the candidates: use one or the other")]
    CandidatesTwice,
    /// A count of candidates out of range.
    #[error("the number of candidates to draw must be between 1 and {max}, got {count}")]
    CandidateCount {
        /// The count.
        count: usize,
        /// The most allowed.
        max: usize,
    },
    /// No candidate satisfies the constraints.
    #[error("no candidate satisfies the constraints of plan: ({offered} offered; rejected by {rejected})")]
    NoFeasible {
        /// Candidates offered.
        offered: usize,
        /// Why they were turned away.
        rejected: Rejections,
    },
    /// A plan estimated to take longer than allowed.
    #[error("choosing {poses} poses from {candidates} candidates with {unknowns} unknowns is estimated at {:.0} min (at most {:.0} min): ask for fewer candidates or poses", *seconds / 60.0, *max / 60.0)]
    Time {
        /// Candidates.
        candidates: usize,
        /// Poses (the most a --target-rms search tries).
        poses: usize,
        /// Unknowns.
        unknowns: usize,
        /// The estimate, s.
        seconds: f64,
        /// The limit, s.
        max: f64,
    },
    /// Candidates whose information would not fit in memory.
    #[error("{candidates} candidates of {rows} rows and {unknowns} unknowns would take about {:.1} GB (at most {:.1} GB): use fewer candidates", *bytes / 1e9, *max / 1e9)]
    Memory {
        /// Candidates.
        candidates: usize,
        /// Rows a candidate.
        rows: usize,
        /// Unknowns.
        unknowns: usize,
        /// The estimate, bytes.
        bytes: f64,
        /// The limit, bytes.
        max: f64,
    },
    /// No configuration of the working range satisfies the constraints.
    #[error("no random configuration of the working range satisfies the constraints of plan:, so none can stand for the validation poses")]
    NoValidationPoses,
    /// Fewer poses than a run needs.
    #[error("{poses} poses give {equations} equations, but the calibration has {unknowns} unknowns and a run needs as many equations: plan at least {least} poses")]
    TooFewPoses {
        /// Poses asked for.
        poses: usize,
        /// Their equations.
        equations: usize,
        /// Unknowns.
        unknowns: usize,
        /// The fewest poses a run accepts.
        least: usize,
    },
    /// More poses than robocal plans.
    #[error("{poses} poses asked for: robocal plans at most {max} (beyond a few hundred poses random ones do nearly as well)")]
    TooManyPoses {
        /// Poses asked for.
        poses: usize,
        /// The most.
        max: usize,
    },
    /// Fewer candidates than poses asked for.
    #[error("{poses} poses asked for, but only {candidates} candidate configurations: offer at least {poses}")]
    FewCandidates {
        /// Poses asked for.
        poses: usize,
        /// Candidates offered.
        candidates: usize,
    },
    /// Fewer feasible candidates than poses asked for.
    #[error("{poses} poses asked for, but only {feasible} of the {offered} candidates satisfy the constraints of plan: (rejected by {rejected}); offer more candidates or relax the constraints")]
    FewFeasible {
        /// Poses asked for.
        poses: usize,
        /// Feasible candidates.
        feasible: usize,
        /// Candidates offered.
        offered: usize,
        /// Why the others were turned away.
        rejected: Rejections,
    },
    /// No number of poses identifies the unknowns.
    #[error("no number of poses up to {max} identifies the unknowns")]
    NothingIdentifies {
        /// The most poses tried.
        max: usize,
    },
    /// The design cannot be made.
    #[error(transparent)]
    Design(#[from] DesignError),
}
