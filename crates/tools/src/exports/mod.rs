//! The calibration in the forms other tools read (`robocal export`, and
//! `robocal run` with `output.formats`), and the calibrated URDF:
//!
//! - `dh`: the calibrated DH/Hayati table with base and tool, as YAML,
//!   JSON and CSV (calibrated_dh.*; SI units; the JSON is `robocal dh
//!   --json`'s layout).
//! - `joint-origins`: joint_origins.yaml, the new `<origin>` (x, y, z in m;
//!   roll, pitch, yaw in rad, URDF's R = Rz(yaw)·Ry(pitch)·Rx(roll)) of
//!   every joint of the chain whose origin the calibration changes, by
//!   joint name, for a xacro to read with `xacro.load_yaml`. The values are
//!   those the calibrated URDF writes (see robocal_model::export).
//! - `ur-kinematics`: ur_kinematics.yaml, Universal Robots' `kinematics:`
//!   file (`shoulder`, `upper_arm`, `forearm`, `wrist_1`..`wrist_3`, each x
//!   y z roll pitch yaw), which ur_description's xacro writes into the
//!   origins of shoulder_pan_joint .. wrist_3_joint. Only for a chain laid
//!   out as ur_description does (those six joints, any common prefix), and
//!   only when the calibration changes no other joint's origin.
//!
//! Every file is read back before it is written, the way its reader would
//! read it (the DH table into a model; the origins substituted into the
//! chain's URDF joints, which are then parsed as a URDF), and its forward
//! kinematics compared with the identified model's at 16 configurations:
//! more than 1e-9 m or 1e-9 rad apart, and nothing is written.
//!
//! Numbers are written in shortest round-trip form (ryu's: `0.000015`,
//! `1.5e-12`), always with a decimal point and, where there is an
//! exponent, a signed one (`2.0e+21`), so that PyYAML (which xacro uses,
//! and which reads `1e-5` as a string) reads them as floats.

use robocal_common::{Finding, FindingKind, Format};
use robocal_config::Setup;
use robocal_model::export::{calibrated_urdf, ExportError};
use robocal_model::urdf::RobotTree;
use robocal_model::{KinematicModel, SerialChain};

use crate::error::ExportFailure;

mod dh;
pub use dh::dh_text;
mod origins;

/// What an export is made from.
#[derive(Clone, Copy, Debug)]
pub struct Exportable<'a> {
    /// The URDF tree the chain comes from.
    pub tree: &'a RobotTree,
    /// The chain.
    pub chain: &'a SerialChain,
    /// The nominal model.
    pub nominal: &'a KinematicModel,
    /// The identified model.
    pub calibrated: &'a KinematicModel,
}

/// The files of an export (name, text), each checked, and what writing
/// them noticed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Export {
    /// File name and text.
    pub files: Vec<(String, String)>,
    /// What is worth a word about them.
    pub findings: Vec<Finding>,
}

/// A YAML string scalar, double-quoted.
pub(super) fn quoted(s: &str) -> String {
    serde_json::to_string(s).unwrap_or_default()
}

pub(super) fn mismatch(what: &str, why: impl std::fmt::Display) -> ExportError {
    ExportError::Unreadable {
        what: what.to_string(),
        reason: why.to_string(),
    }
}

/// The files of `format`, each checked.
pub fn export(x: &Exportable<'_>, format: Format) -> Result<Export, ExportError> {
    let mut findings: Vec<Finding> = Vec::new();
    let files = match format {
        Format::Dh => dh::dh(x)?,
        Format::JointOrigins => {
            let text = origins::joint_origins(x)?;
            if text.contains("joints: {}") {
                findings.push(FindingKind::NoOriginChanged.into());
            }
            vec![(format.files()[0].into(), text)]
        }
        Format::UrKinematics => {
            findings.push(FindingKind::UrHash.into());
            vec![(format.files()[0].into(), origins::ur_kinematics(x)?)]
        }
    };
    Ok(Export { files, findings })
}

/// What a run writes from its calibrated model: the calibrated URDF and the
/// exports its configuration asks for (`output.formats`).
#[derive(Clone, Debug, PartialEq)]
pub struct RunExports {
    /// The calibrated URDF: the URDF's text with the changed joint origins
    /// rewritten in place.
    pub calibrated_urdf: String,
    /// The exports.
    pub export: Export,
}

/// The calibrated URDF of `setup` with the identified model `calibrated`,
/// and the exports its configuration asks for, each checked.
pub fn of_run(setup: &Setup, calibrated: &KinematicModel) -> Result<RunExports, ExportFailure> {
    let robot = &setup.robot;
    let failure = |what, cause| ExportFailure {
        path: robot.urdf.path.clone(),
        what,
        cause,
    };
    let text = calibrated_urdf(
        &robot.urdf.text,
        &robot.tree,
        &robot.chain,
        setup.nominal(),
        calibrated,
    )
    .map_err(|cause| failure(None, cause))?;
    let exportable = Exportable {
        tree: &robot.tree,
        chain: &robot.chain,
        nominal: setup.nominal(),
        calibrated,
    };
    let mut all = Export::default();
    for &format in &setup.formats {
        let e = export(&exportable, format).map_err(|cause| failure(Some(format), cause))?;
        all.files.extend(e.files);
        all.findings.extend(e.findings);
    }
    Ok(RunExports {
        calibrated_urdf: text,
        export: all,
    })
}

#[cfg(test)]
mod tests;
