//! robocal-solver: everything that uses measurements.
//!
//! [`measurement`] defines what was measured, [`problem`] the weighted
//! residuals and Jacobian, [`identifiability`] the rank analysis,
//! [`mod@identify`] the iterated least squares, [`simulate`] synthetic campaigns
//! and [`compensate`] inverse kinematics and joint-space compensation;
//! [`calibrate`] makes every choice of a whole calibration from the data
//! given (starting frames, model selection, cross-validation) and
//! [`uncertainty`] propagates the parameter covariance to predictions.
//! faer, which does the dense linear algebra, stays private to this crate.

pub mod calibrate;
pub mod compensate;
pub mod csv;
pub mod design;
pub mod identifiability;
pub mod identify;
mod linalg;
pub mod measurement;
pub mod measurement_file;
pub mod point_groups;
pub mod prior;
pub mod problem;
pub mod progress;
pub mod registration;
pub mod simulate;
pub mod uncertainty;

pub use csv::{NumericTable, TableError};
pub use identifiability::{ExpectedSize, Identifiability, Unidentified};
pub use identify::{
    identify, Calibration, Covariance, Dependence, IdentifyError, IdentifyOptions, Iteration, Loss,
    Method, ParameterEstimate, Robust, RobustScale, Scheme, Select, Status, Termination,
};
pub use measurement::{
    Frames, MarkerReading, MeasurementKind, MeasurementSetup, Noise, Observation,
};
pub use problem::{Estimate, Problem, Unit, Unknown, UnknownId};
pub use progress::{Progress, Silent};
