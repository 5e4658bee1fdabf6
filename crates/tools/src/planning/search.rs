//! The search of pose planning for the fewest poses whose plan meets a
//! target RMS.

use robocal_config::Setup;
use robocal_solver::design::{Candidates, Design, DesignError, Selection};

use super::plan_report::TargetReport;
use super::{plan_error, PlanError, PlanProblem, MAX_POSES};

/// The smallest K whose planned set's predicted validation RMS meets
/// `target` (m) over every unknown that the candidates identify (a K too
/// small to identify them all does not count, whatever its RMS over the
/// rest): K doubles from `least` (the fewest poses a run accepts: as many
/// equations as unknowns), up to the candidates or [`MAX_POSES`], until one meets
/// it, then a bisection (the predicted RMS falls with K: a planned set of
/// K + 1 poses is assumed no worse than one of K).
pub(crate) fn smallest_k(
    setup: &Setup,
    candidates: &Candidates,
    tolerance: f64,
    target: f64,
    least: usize,
) -> Result<(Design, Selection, TargetReport), PlanError> {
    let r = candidates.rows_per_pose;
    let cap = candidates.count.min(MAX_POSES);
    let full = candidates.identifiability(cap, tolerance).rank;
    let mut tried = Vec::new();
    let mut attempt = |k: usize| -> Result<Option<(Design, Selection, bool)>, PlanError> {
        match candidates.design(k, tolerance) {
            Ok(d) => {
                let sel = d.select();
                let rms = d.evaluate(&sel.chosen).predicted_rms_m;
                tried.push((k, rms));
                let meets = d.unknowns.len() == full && rms.is_some_and(|v| v <= target);
                Ok(Some((d, sel, meets)))
            }
            Err(DesignError::TooFewPoses { .. }) => Ok(None),
            Err(e) => Err(plan_error(setup, e.into())),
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
            setup,
            PlanProblem::NothingIdentifies { max: cap },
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
