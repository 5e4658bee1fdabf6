//! Reference models written straight from published tables, for examples and
//! tests that need a model without a URDF.

use std::f64::consts::FRAC_PI_2;

use crate::chain::JointKind;
use crate::dh::{Convention, DhRow, KinematicModel};
use crate::frame::XyzRpy;

/// The PUMA 560 of Dadashzadeh & Khaleghian (2015), table 1, in SI units.
///
/// Row 2 is written as a hayati row (β = 0, no d) because joints 2 and 3
/// are parallel; its d of table 1 is 0, so the kinematics are the same.
pub fn puma560() -> KinematicModel {
    let table = [
        (-FRAC_PI_2, 0.0, 0.0),
        (0.0, 0.6, 0.0),
        (FRAC_PI_2, 0.015, 0.2),
        (-FRAC_PI_2, 0.0, 0.5),
        (FRAC_PI_2, 0.0, 0.0),
        (0.0, 0.0, 0.0),
    ];
    let rows = table
        .iter()
        .enumerate()
        .map(|(i, &(alpha, a, d))| DhRow {
            joint: format!("joint_{}", i + 1),
            kind: JointKind::Revolute,
            convention: if i == 1 {
                Convention::Hayati
            } else {
                Convention::Dh
            },
            theta: 0.0,
            d,
            a,
            alpha,
            beta: 0.0,
            lower: None,
            upper: None,
        })
        .collect();
    KinematicModel {
        robot: "puma560".into(),
        base_link: "base_link".into(),
        tip_link: "flange".into(),
        base: XyzRpy::IDENTITY,
        rows,
        tool: XyzRpy::IDENTITY,
    }
}
