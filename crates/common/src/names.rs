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

/// Most bytes of a report.json, calibration.json or residuals.csv read
/// back (768 MiB; a 100 000-pose run writes a residuals.csv of 24 MB and a
/// report of 3.3 MB, a 1 000 000-pose one about ten times that). Chosen so
/// that reading the largest is within [`MAX_WORKING_BYTES`]:
/// [`saved_read_bytes`] of a calibration, and `robocal report`'s
/// 3 × report + 2 × residuals.
pub const MAX_SAVED_BYTES: u64 = 768 << 20;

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
