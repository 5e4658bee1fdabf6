//! Resources a run may use, decided from its set-up before any work (the
//! check is the set-up's, [`crate::setup`]): the
//! memory of identification (what the data and the unknowns make), the
//! time of validation (leave-one-out fits once a pose), and the number of
//! batches (each iteration of a cumulative campaign refits everything so
//! far). A run beyond a limit is refused up front with the estimate; one
//! within them cannot run out of memory for its data, since the largest
//! working set is bounded by [`MAX_WORKING_BYTES`].

/// Most working memory identification may need, bytes (4 GiB, the limit
/// of every command).
pub const MAX_WORKING_BYTES: u64 = robocal_common::names::MAX_WORKING_BYTES;

/// Memory per pose, bytes: its joint values and readings and their copies
/// (training sets of validation), the file's text and parsed cells, its
/// rows of residuals.csv, its per-iteration errors in the report.
/// Identification streams the Jacobian (a few blocks of
/// [`robocal_solver::problem::BLOCK_ROWS`] rows at a time), so the Jacobian
/// is not part of it. Measured with `scripts/memory.sh` (README, "Resource
/// limits"): 1.2–1.6 kB a pose, whatever the unknowns.
pub const BYTES_PER_POSE: u64 = 2048;

/// Memory per residual row (a coordinate of a reading), bytes: the copies
/// of the residual vector a fit keeps (the linearisation's, the trial
/// step's, the weights', the errors').
pub const BYTES_PER_ROW: u64 = 64;

/// Blocks of rows a thread holds while it streams the Jacobian: the block,
/// its QR's workspace, the triangular factor carried over.
pub const STREAMED_BLOCKS: u64 = 4;

/// Threads the estimate allows for, whatever the machine: the same
/// configuration is accepted or refused alike on any number of threads
/// (the blocks in flight are a few MB a thread).
pub const ESTIMATE_THREADS: u64 = 8;

/// Memory of any run besides its data, bytes (64 MiB): the process, and
/// what the allocator keeps of freed blocks.
pub const BASE_BYTES: u64 = 64 << 20;

/// Most poses leave-one-out validation refits once each (its time grows
/// with the square of the poses; k-fold's does not).
pub const MAX_LOO_POSES: usize = 1000;

/// Most folds of k-fold validation.
pub const MAX_FOLDS: usize = 100;

/// Most batches of a simulated campaign.
pub const MAX_BATCHES: usize = 1000;

/// The working memory (bytes) identification of `poses` poses with
/// `markers` readings each needs, for `unknowns` unknowns: linear in the
/// data, and in the unknowns only through the streamed blocks of
/// [`ESTIMATE_THREADS`] worker threads.
pub fn working_bytes(poses: u64, markers: u64, equations: u64, unknowns: u64) -> u64 {
    let rows = poses.saturating_mul(markers).saturating_mul(equations);
    let block = (robocal_solver::problem::BLOCK_ROWS as u64)
        .saturating_add(unknowns)
        .saturating_mul(unknowns.saturating_add(1))
        .saturating_mul(8);
    poses
        .saturating_mul(BYTES_PER_POSE)
        .saturating_add(rows.saturating_mul(BYTES_PER_ROW))
        .saturating_add(block.saturating_mul(STREAMED_BLOCKS * ESTIMATE_THREADS))
        .saturating_add(BASE_BYTES)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn working_memory_grows_linearly_with_the_data() {
        let block = (robocal_solver::problem::BLOCK_ROWS as u64 + 45) * 46 * 8;
        let b = working_bytes(100_000, 1, 3, 45);
        assert_eq!(
            b,
            100_000 * BYTES_PER_POSE
                + 300_000 * BYTES_PER_ROW
                + STREAMED_BLOCKS * ESTIMATE_THREADS * block
                + BASE_BYTES
        );
        // The measured peaks of scripts/memory.sh (README): 154 MB for
        // 100 000 poses and 45 unknowns, 494 MB for 400 000 and 15.
        assert!(b > 154_000_000);
        assert!(working_bytes(400_000, 1, 3, 15) > 494_000_000);
        // Twice the poses, about twice the memory; twice the unknowns, less
        // than twice the poses.
        let (small, big) = (
            working_bytes(200_000, 1, 3, 45),
            working_bytes(400_000, 1, 3, 45),
        );
        assert!((big - BASE_BYTES) as f64 / ((small - BASE_BYTES) as f64) > 1.9);
        assert!(working_bytes(100_000, 1, 3, 90) - b < working_bytes(200_000, 1, 3, 45) - b);
        // Two million pose readings: beyond the limit.
        assert!(working_bytes(2_000_000, 1, 6, 42) > MAX_WORKING_BYTES);
        assert!(working_bytes(1_000_000, 1, 3, 45) < MAX_WORKING_BYTES);
        assert_eq!(working_bytes(u64::MAX, 9, 6, 99), u64::MAX);
    }
}
