//! robocal-model: the geometry of one robot arm.
//!
//! A URDF file becomes a [`RobotTree`] ([`urdf`]), a path through it a
//! [`SerialChain`] ([`chain`]), and the chain an exact
//! Denavit–Hartenberg/Hayati [`KinematicModel`] ([`dh`]) with base and tool
//! transforms. [`kinematics`] evaluates poses and Jacobians on the model.
//! Everything is SI: metres and radians.
//!
//! ```
//! use robocal_model::{urdf, KinematicModel, SerialChain};
//! let text = r#"<robot name="r">
//!   <link name="a"/><link name="b"/>
//!   <joint name="j" type="continuous"><parent link="a"/><child link="b"/>
//!     <origin xyz="0 0 0.5"/><axis xyz="0 0 1"/></joint>
//! </robot>"#;
//! let tree = urdf::parse_str(text)?;
//! let chain = SerialChain::from_tree(&tree, None, None)?;
//! let model = KinematicModel::from_chain(&chain);
//! assert_eq!(model.dof(), 1);
//! # Ok::<(), robocal_model::ModelError>(())
//! ```

pub mod chain;
pub mod dh;
pub mod error;
pub mod export;
pub mod frame;
pub mod kinematics;
pub mod params;
pub mod reference;
pub mod suggest;
pub mod tables;
pub mod tree;
mod trig;
pub mod units;
pub mod urdf;

pub use chain::{chain_fk, ChainJoint, JointKind, SerialChain};
pub use dh::{Convention, DhRow, KinematicModel, PARALLEL_SIN_THRESHOLD};
pub use error::ModelError;
pub use frame::XyzRpy;
pub use kinematics::{
    all_frames, joint_jacobian, parameter_jacobian, point_position, tip_pose, Workspace,
};
pub use params::{FrameCoord, Param, RowParam, UnknownParam};
pub use urdf::RobotTree;

/// Reads a URDF file and extracts the chain from `base` to `tip`
/// (defaults: the root, and the unique leaf below it).
pub fn load_chain(
    path: &std::path::Path,
    base: Option<&str>,
    tip: Option<&str>,
) -> Result<SerialChain, ModelError> {
    let tree = urdf::read_file(path)?;
    SerialChain::from_tree(&tree, base, tip)
}
