//! Programs that look written in the wrong unit: joint values in degrees
//! (or millimetres) read as radians (metres), target positions in
//! millimetres read as metres. The rows stay flagged as they are; the hint
//! names the option that reads the file in the unit it seems to be in.

use robocal_common::{Finding, FindingKind};
use robocal_model::units::{unit_slips, JointRange};
use robocal_model::JointKind;
use robocal_saved::Saved;
use robocal_solver::compensate::{reach_bound, TargetFrame};

use super::read::Read;
use super::InputUnits;

/// Farther than this many times the robot's reach, a target is far off.
const FAR: f64 = 3.0;

/// The hints for the rows `read` of a program in `units`, its targets in
/// `frame`.
pub(super) fn unit_hints(
    saved: &Saved,
    read: &[Read],
    units: InputUnits,
    frame: TargetFrame,
) -> Vec<Finding> {
    let mut out = joint_hints(saved, read, units);
    if units.length_m == 1.0 {
        out.extend(target_hint(saved, read, frame));
    }
    out
}

fn joint_hints(saved: &Saved, read: &[Read], units: InputUnits) -> Vec<Finding> {
    let model = &saved.calibrated.model;
    let ranges = JointRange::of_model(model);
    let joints: Vec<&[f64]> = read
        .iter()
        .filter_map(|r| r.content.as_ref().ok()?.1.as_deref())
        .collect();
    unit_slips(&ranges, joints.iter().copied())
        .into_iter()
        .filter(|s| match s.kind {
            JointKind::Revolute => units.angle_rad == 1.0,
            JointKind::Prismatic => units.length_m == 1.0,
        })
        .map(|s| {
            let (joint, value) = s.largest;
            FindingKind::ProgramUnit {
                values: "joint values".into(),
                read_as: s.read_as().into(),
                looks_like: s.looks_like().into(),
                option: match s.kind {
                    JointKind::Revolute => "--angle-unit deg".into(),
                    JointKind::Prismatic => "--length-unit mm".into(),
                },
                rows_outside: s.rows_outside,
                rows: s.rows,
                detail: format!(
                    "outside the URDF limits as read, up to {} = {value} {}, and within them in {}",
                    model.rows[joint].joint,
                    s.read_as(),
                    s.looks_like()
                ),
            }
            .into()
        })
        .collect()
}

/// Target positions that lie far beyond the robot's reach as read, and all
/// within it in millimetres.
fn target_hint(saved: &Saved, read: &[Read], frame: TargetFrame) -> Option<Finding> {
    let reach = reach_bound(&saved.calibrated.model);
    if !reach.is_finite() {
        return None;
    }
    let origin = match frame {
        TargetFrame::Base => nalgebra::Vector3::zeros(),
        TargetFrame::Measurement => {
            saved
                .calibrated
                .frames
                .measurement_from_base
                .translation
                .vector
        }
    };
    let points: Vec<nalgebra::Vector3<f64>> = read
        .iter()
        .filter_map(|r| Some(r.content.as_ref().ok()?.0.as_ref()?.position()))
        .collect();
    let far = points
        .iter()
        .filter(|p| (*p - origin).norm() > (FAR * reach).max(1.0))
        .count();
    let fits = points
        .iter()
        .all(|p| (p * 1e-3 - origin).norm() <= 1.5 * reach);
    let farthest = points
        .iter()
        .map(|p| (p - origin).norm())
        .fold(0.0, f64::max);
    (far > 0 && 2 * far >= points.len() && fits).then(|| {
        FindingKind::ProgramUnit {
            values: "target positions".into(),
            read_as: "m".into(),
            looks_like: "mm".into(),
            option: "--length-unit mm".into(),
            rows_outside: far,
            rows: points.len(),
            detail: format!(
                "up to {farthest:.1} m from the robot as read, which reaches {reach:.3} m, and all within its reach in mm"
            ),
        }
        .into()
    })
}
