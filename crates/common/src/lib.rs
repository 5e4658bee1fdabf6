//! robocal-common: the words the pipeline's layers share, so that no layer
//! has to borrow them from another (the configuration from the exports, the
//! planner from the report page).
//!
//! ```text
//! model, solver ──▶ common ──▶ saved ──▶ config ──▶ run ──▶ report ──▶ tools ──▶ pipeline
//! ```
//!
//! - [`finding`]: what a run, a pose plan, a compensation or an export
//!   noticed, each with a severity and a kind;
//! - [`verdict`]: why a calibration is poor;
//! - [`input`]: input files read with a size limit, UTF-8 checked, with the
//!   sha256 of their bytes;
//! - [`names`]: the files robocal writes, and the limits of what it reads back;
//! - [`mod@format`]: the export formats;
//! - [`validation`]: the kinds of validation;
//! - [`text`]: CSV and numbers as robocal writes them (shortest round-trip
//!   digits, quoting by the csv crate), and display in mm.

pub mod finding;
pub mod format;
pub mod input;
pub mod names;
pub mod text;
pub mod validation;
pub mod verdict;

pub use finding::{Finding, FindingKind, Severity};
pub use format::{Format, FORMATS};
pub use input::{folder_of, read_text, same_file, sha256_hex, tidy, InputError, InputText};
pub use validation::ValidationKind;
pub use verdict::{IterationCap, Problem, Said, Verdict};
