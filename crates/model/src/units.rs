//! Joint values that look like the wrong unit: angles logged in degrees,
//! or prismatic travel in millimetres, read as radians and metres.
//!
//! The evidence is the joints' own range. Values read as SI that leave the
//! URDF's limits in many rows, go beyond what the unit allows (more than a
//! full turn; more than a metre of travel), and all fall inside the limits
//! once converted, were written in the other unit. A revolute joint
//! without limits counts ±2π (one turn each way) as its range; a prismatic
//! joint without limits is not judged.

use crate::chain::JointKind;

/// Fewest rows, as a fraction of all, that must leave the limits.
pub const OUTSIDE_FRACTION: f64 = 0.25;

/// Slack for limits written in degrees and read back in radians.
const SLACK: f64 = 1e-9;

/// A joint's kind and limits, as the check needs them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointRange {
    /// Revolute (rad) or prismatic (m).
    pub kind: JointKind,
    /// Lower limit, rad or m.
    pub lower: Option<f64>,
    /// Upper limit, rad or m.
    pub upper: Option<f64>,
}

/// The unit joint values of one kind seem to have been written in.
#[derive(Clone, Debug, PartialEq)]
pub struct UnitSlip {
    /// The joints' kind: revolute values look like degrees, prismatic like
    /// millimetres.
    pub kind: JointKind,
    /// Rows with a joint of that kind outside its range as read.
    pub rows_outside: usize,
    /// Rows judged.
    pub rows: usize,
    /// The joint (index into the ranges) with the largest value, and that
    /// value as read (rad or m).
    pub largest: (usize, f64),
}

impl UnitSlip {
    /// The unit the values look like: `deg` or `mm`.
    pub fn looks_like(&self) -> &'static str {
        match self.kind {
            JointKind::Revolute => "deg",
            JointKind::Prismatic => "mm",
        }
    }

    /// The unit they were read in: `rad` or `m`.
    pub fn read_as(&self) -> &'static str {
        match self.kind {
            JointKind::Revolute => "rad",
            JointKind::Prismatic => "m",
        }
    }
}

impl JointRange {
    /// Each joint's range, as a model's rows hold them.
    pub fn of_model(model: &crate::KinematicModel) -> Vec<JointRange> {
        model
            .rows
            .iter()
            .map(|r| JointRange {
                kind: r.kind,
                lower: r.lower,
                upper: r.upper,
            })
            .collect()
    }

    /// Each moving joint's range, as a chain's joints hold them.
    pub fn of_chain(chain: &crate::SerialChain) -> Vec<JointRange> {
        chain
            .joints
            .iter()
            .map(|j| JointRange {
                kind: j.kind,
                lower: j.lower,
                upper: j.upper,
            })
            .collect()
    }

    /// The range the check holds values to: the limits, or ±2π for a
    /// revolute joint without them (`None`: not judged).
    fn bounds(&self) -> Option<(f64, f64)> {
        let turn = std::f64::consts::TAU;
        match (self.kind, self.lower, self.upper) {
            (_, Some(lo), Some(hi)) => Some((lo, hi)),
            (JointKind::Revolute, lo, hi) => Some((lo.unwrap_or(-turn), hi.unwrap_or(turn))),
            (JointKind::Prismatic, Some(lo), None) => Some((lo, f64::INFINITY)),
            (JointKind::Prismatic, None, Some(hi)) => Some((f64::NEG_INFINITY, hi)),
            (JointKind::Prismatic, None, None) => None,
        }
    }

    fn within(&self, v: f64) -> bool {
        self.bounds()
            .is_none_or(|(lo, hi)| v >= lo - SLACK && v <= hi + SLACK)
    }
}

/// Joint values (one row per configuration, in the ranges' order, read as
/// rad and m) that look like degrees (revolute joints) or millimetres
/// (prismatic joints): one [`UnitSlip`] per kind that does.
pub fn unit_slips<'a>(
    ranges: &[JointRange],
    rows: impl IntoIterator<Item = &'a [f64]> + Clone,
) -> Vec<UnitSlip> {
    [JointKind::Revolute, JointKind::Prismatic]
        .into_iter()
        .filter_map(|kind| slip_of(kind, ranges, rows.clone()))
        .collect()
}

fn slip_of<'a>(
    kind: JointKind,
    ranges: &[JointRange],
    rows: impl IntoIterator<Item = &'a [f64]>,
) -> Option<UnitSlip> {
    let (factor, beyond) = match kind {
        // More than a full turn; more than a metre of travel.
        JointKind::Revolute => (std::f64::consts::PI / 180.0, std::f64::consts::TAU),
        JointKind::Prismatic => (1e-3, 1.0),
    };
    let judged: Vec<usize> = (0..ranges.len())
        .filter(|&j| ranges[j].kind == kind && ranges[j].bounds().is_some())
        .collect();
    if judged.is_empty() {
        return None;
    }
    let (mut n, mut outside, mut converts) = (0, 0, true);
    let mut largest = (judged[0], 0.0_f64);
    for row in rows {
        n += 1;
        let mut out = false;
        for &j in &judged {
            let Some(&v) = row.get(j) else { continue };
            if !v.is_finite() {
                continue;
            }
            out |= !ranges[j].within(v);
            converts &= ranges[j].within(v * factor);
            if v.abs() > largest.1.abs() {
                largest = (j, v);
            }
        }
        outside += usize::from(out);
    }
    let many = outside as f64 >= (OUTSIDE_FRACTION * n as f64).max(1.0);
    (many && converts && largest.1.abs() > beyond).then_some(UnitSlip {
        kind,
        rows_outside: outside,
        rows: n,
        largest,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn revolute(limit: Option<f64>) -> JointRange {
        JointRange {
            kind: JointKind::Revolute,
            lower: limit.map(|l| -l),
            upper: limit,
        }
    }

    fn slips(ranges: &[JointRange], rows: &[Vec<f64>]) -> Vec<UnitSlip> {
        unit_slips(ranges, rows.iter().map(Vec::as_slice))
    }

    /// Rows of a 2-joint arm: the same angles in `unit` (deg or rad).
    fn rows(degrees: bool) -> Vec<Vec<f64>> {
        let f = if degrees {
            1.0
        } else {
            std::f64::consts::PI / 180.0
        };
        (0..20)
            .map(|k| vec![(-150.0 + 15.0 * k as f64) * f, 40.0 * f])
            .collect()
    }

    #[test]
    fn degrees_read_as_radians_are_named_and_radians_are_not() {
        // Limits ±160°: every degree value converts inside them.
        let ranges = [revolute(Some(160f64.to_radians())), revolute(None)];
        let s = slips(&ranges, &rows(true));
        assert_eq!(s.len(), 1);
        assert_eq!(s[0].looks_like(), "deg");
        assert_eq!(s[0].read_as(), "rad");
        // Joint 1 at 40 "rad" leaves the limits in every row; the largest
        // value is joint 0's -150.
        assert_eq!((s[0].rows_outside, s[0].rows), (20, 20));
        assert_eq!(s[0].largest, (0, -150.0));
        assert!(slips(&ranges, &rows(false)).is_empty());
    }

    #[test]
    fn radians_a_little_outside_their_limits_are_bad_rows_not_degrees() {
        // Every row outside ±0.5 rad, but no value beyond a turn: not degrees.
        let ranges = [revolute(Some(0.5))];
        let data: Vec<Vec<f64>> = (0..10).map(|k| vec![0.6 + 0.1 * k as f64]).collect();
        assert!(slips(&ranges, &data).is_empty());
        // Degrees that do not fit the limits once converted: not degrees
        // either (the data are of another robot, or wrong otherwise).
        let data: Vec<Vec<f64>> = (0..10).map(|k| vec![100.0 + k as f64]).collect();
        assert!(slips(&ranges, &data).is_empty());
        // A few outliers among many good rows are not a unit.
        let ranges = [revolute(Some(3.0))];
        let mut data: Vec<Vec<f64>> = (0..10).map(|_| vec![1.0]).collect();
        data.push(vec![20.0]);
        assert!(slips(&ranges, &data).is_empty());
    }

    #[test]
    fn millimetres_of_travel_are_named_for_prismatic_joints() {
        let ranges = [
            revolute(Some(3.0)),
            JointRange {
                kind: JointKind::Prismatic,
                lower: Some(0.0),
                upper: Some(0.4),
            },
        ];
        let data: Vec<Vec<f64>> = (0..8).map(|k| vec![0.1, 50.0 * k as f64]).collect();
        let s = slips(&ranges, &data);
        assert_eq!(s.len(), 1);
        assert_eq!((s[0].looks_like(), s[0].read_as()), ("mm", "m"));
        // Row 0 (0 mm) is inside the limits: 7 of 8 rows outside.
        assert_eq!((s[0].rows_outside, s[0].largest), (7, (1, 350.0)));
        // Without limits a prismatic joint is not judged.
        let free = [JointRange {
            kind: JointKind::Prismatic,
            lower: None,
            upper: None,
        }];
        assert!(slips(&free, &[vec![350.0]]).is_empty());
    }
}
