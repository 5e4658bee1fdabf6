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
/// back (a 100 000-pose run writes a report of about 60 MB).
pub const MAX_SAVED_BYTES: u64 = 4 * 1024 * 1024 * 1024;
