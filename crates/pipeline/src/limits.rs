//! Resources a run may use, decided from its plan before any work: the
//! memory of identification (what the data and the unknowns make), the
//! time of validation (leave-one-out fits once a pose), and the number of
//! batches (each iteration of a cumulative campaign refits everything so
//! far). A run beyond a limit is refused up front with the estimate; one
//! within them cannot run out of memory for its data, since the largest
//! working set is bounded by [`MAX_WORKING_BYTES`].

use robocal_solver::calibrate;

use crate::error::Error;
use crate::plan::Validation;
use crate::resolve::Resolver;
use crate::sources::Source;

/// Most working memory identification may need, bytes (4 GiB).
pub const MAX_WORKING_BYTES: u64 = 4 << 30;

/// Working copies of the identification Jacobian at the peak of a fit
/// (linearisation, scaled copy, identifiable columns, the QR's copy and its
/// workspace, the damped system): measured, a 20 000-pose UR5e campaign of
/// 45 unknowns peaks at 192 MB for a 21.6 MB Jacobian, 8.9 copies.
pub const JACOBIAN_COPIES: u64 = 10;

/// Memory per pose besides the Jacobian, bytes: its joint values and
/// readings and their working copies, the residuals, the parsed file.
pub const BYTES_PER_POSE: u64 = 2048;

/// Memory of any run besides its poses, bytes (256 MiB): the process, and
/// what the allocator keeps of freed blocks. glibc returns blocks above its
/// mmap threshold (at most 32 MB) to the system but keeps smaller ones, so
/// a fit whose Jacobian is a few MB to 32 MB stays resident at up to twice
/// its heap peak. Measured with `scripts/memory.sh` (README, "Resource
/// limits"): the estimate bounds the peak resident memory in every case.
pub const BASE_BYTES: u64 = 256 << 20;

/// Most poses leave-one-out validation refits once each (its time grows
/// with the square of the poses; k-fold's does not).
pub const MAX_LOO_POSES: usize = 1000;

/// Most folds of k-fold validation.
pub const MAX_FOLDS: usize = 100;

/// Most batches of a simulated campaign.
pub const MAX_BATCHES: usize = 1000;

/// The working memory (bytes) identification of `poses` poses with
/// `markers` readings each needs, for `unknowns` unknowns.
pub fn working_bytes(poses: u64, markers: u64, equations: u64, unknowns: u64) -> u64 {
    let rows = poses.saturating_mul(markers).saturating_mul(equations);
    rows.saturating_mul(unknowns)
        .saturating_mul(8 * JACOBIAN_COPIES)
        .saturating_add(poses.saturating_mul(BYTES_PER_POSE))
        .saturating_add(BASE_BYTES)
}

fn gib(bytes: u64) -> String {
    format!("{:.2} GiB", bytes as f64 / f64::from(1u32 << 30))
}

/// Refuses, before any work, a plan whose memory or time exceeds the limits.
pub(crate) fn check(
    r: &Resolver,
    identification: &calibrate::Plan,
    source: &Source,
    validation: Option<&Validation>,
) -> Result<(), Error> {
    let refuse = |what: String, estimate: String, limit: String, advice: &str| Error::Resources {
        path: r.path.clone(),
        what,
        estimate,
        limit,
        advice: advice.to_string(),
    };
    let (poses, batches) = match source {
        Source::Simulated(s) => (
            s.spec.poses_per_batch.saturating_mul(s.spec.batches),
            s.spec.batches,
        ),
        Source::File(f) => (f.data.observations.len(), 1),
    };
    if batches > MAX_BATCHES {
        return Err(refuse(
            format!("{batches} batches"),
            format!("{batches} iterations over growing data"),
            format!("{MAX_BATCHES} batches"),
            "measure fewer, larger batches",
        ));
    }
    let unknowns = identification
        .unknowns(identification.candidates.len().saturating_sub(1))
        .len();
    let bytes = working_bytes(
        poses as u64,
        identification.markers as u64,
        identification.setup.kind.equations() as u64,
        unknowns as u64,
    );
    if bytes > MAX_WORKING_BYTES {
        return Err(refuse(
            format!(
                "identifying {unknowns} unknowns from {poses} poses of {} marker(s)",
                identification.markers
            ),
            format!("about {} of working memory", gib(bytes)),
            gib(MAX_WORKING_BYTES),
            "use fewer poses (a few hundred well spread poses identify every parameter), or fewer parameters",
        ));
    }
    match validation {
        Some(Validation::Loo) if poses > MAX_LOO_POSES => Err(refuse(
            format!("leave-one-out over {poses} poses"),
            format!("{poses} refits of the whole calibration"),
            format!("{MAX_LOO_POSES} poses"),
            "use validation: {kfold: 10} instead",
        )),
        Some(Validation::Kfold { k, .. }) if *k > MAX_FOLDS => Err(refuse(
            format!("{k}-fold validation"),
            format!("{k} refits"),
            format!("{MAX_FOLDS} folds"),
            "use fewer folds",
        )),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn working_memory_grows_with_rows_times_unknowns() {
        // The measured case of the constants' documentation: 20 000 poses,
        // one marker, position data, 45 unknowns: 21.6 MB a Jacobian.
        let b = working_bytes(20_000, 1, 3, 45);
        assert_eq!(
            b,
            20_000 * 3 * 45 * 8 * JACOBIAN_COPIES + 20_000 * BYTES_PER_POSE + BASE_BYTES
        );
        assert!(b > 192_000_000, "the estimate covers the measured peak");
        // Two million pose readings of 42 unknowns: far beyond the limit.
        assert!(working_bytes(2_000_000, 1, 6, 42) > MAX_WORKING_BYTES);
        assert!(working_bytes(100_000, 1, 3, 45) < MAX_WORKING_BYTES);
        assert_eq!(working_bytes(u64::MAX, 9, 6, 99), u64::MAX);
    }
}
