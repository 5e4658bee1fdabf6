//! robocal-solver: everything that uses measurements.
//!
//! For now: reading numeric tables (joint configurations, measurement files)
//! with errors that name the line and column. Identification and
//! compensation build on it.

pub mod table;

pub use table::{NumericTable, TableError};
