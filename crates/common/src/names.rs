//! The files robocal writes into an output folder, by name, and the limits
//! of what it reads back: one definition each, for every command that
//! writes or reads them.

/// The report of a run, unless the configuration names another.
pub const REPORT_FILE: &str = "report.json";

/// The saved calibration of a run: what later tools (`robocal compensate`,
/// `robocal export`, a prior mean, Python) read.
pub const CALIBRATION_FILE: &str = "calibration.json";

/// The per-reading residuals written beside the report.
pub const RESIDUALS_FILE: &str = "residuals.csv";

/// The wall-clock timings written beside the report (kept out of it so
/// that the same configuration and seed give byte-identical reports).
pub const TIMING_FILE: &str = "timing.json";

/// The HTML page written beside the report.
pub const HTML_FILE: &str = "report.html";

/// The poses file of `robocal plan`.
pub const POSES_FILE: &str = "poses.csv";

/// The plan file of `robocal plan`.
pub const PLAN_FILE: &str = "plan.json";

/// Most bytes of a report.json or calibration.json read back (512 MiB; a
/// 100 000-pose run writes a report of 3.3 MB and a calibration of 54 kB,
/// and the report's per-reading lists are summarised beyond 100 000).
/// With [`MAX_RESIDUALS_BYTES`] chosen so that reading the largest stays
/// within [`MAX_WORKING_BYTES`]: [`saved_read_bytes`] of a calibration
/// (2.5 GiB), and `robocal report`'s 3 × report + 2 × residuals (3.5 GiB).
pub const MAX_SAVED_BYTES: u64 = 512 << 20;

/// Most bytes of a residuals.csv read back (1 GiB). A run whose
/// residuals.csv would be larger ([`RESIDUAL_ROW_BYTES`] a reading) is
/// refused before any work, so `robocal report` reads every run's.
pub const MAX_RESIDUALS_BYTES: u64 = 1 << 30;

/// Bytes of residuals.csv a reading writes, at most (about 240 measured on
/// position data, more with the orientation columns of pose data).
pub const RESIDUAL_ROW_BYTES: u64 = 320;

/// Most working memory any command may be estimated to need, bytes
/// (4 GiB): a command beyond it is refused before any work, with its
/// estimate and the setting to change.
pub const MAX_WORKING_BYTES: u64 = 4 << 30;

/// Memory of a command besides its data, bytes (16 MiB): the process, its
/// code and the allocator's retained blocks (`robocal report`, `export`
/// and `compensate` measured at 6–16 MB with small inputs).
pub const COMMAND_BASE_BYTES: u64 = 16 << 20;

/// Working memory of reading a saved calibration of `bytes` bytes: its
/// text, the parse tree the unknown-key check walks and the typed copy
/// (5 bytes a byte of text, above the 1–2 measured on a 3.3 MB report).
pub fn saved_read_bytes(bytes: u64) -> u64 {
    5 * bytes
}
