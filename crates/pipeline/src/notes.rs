//! What a plan noticed that is legal but worth a word: each note an enum
//! variant with its data, its message from `Display`. Notes never stop a
//! run; they travel in the report and the summary (and on stderr when the
//! summary is not printed), so a suspicious setting cannot pass unseen.

use std::fmt;

/// A note about the configuration or the data.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Note {
    /// The chain's links add up to more than an arm's reach (a URDF in mm?).
    ImplausibleReach {
        /// The URDF file.
        urdf: String,
        /// Sum of the link lengths, m.
        reach_m: f64,
    },
    /// Parameters a shorthand named that the calibrated URDF could not hold.
    LeftOut {
        /// Their ids.
        ids: Vec<String>,
        /// The tip link, child of the last moving joint.
        tip_link: String,
    },
    /// `measurements.point` given while the marker offsets are estimated.
    PointUnused,
    /// Measurement rows with joint values outside the URDF limits, kept.
    OutsideLimits {
        /// The measurement file.
        file: String,
        /// Line of the first such row.
        line: usize,
        /// Its joint.
        joint: String,
        /// Its value (rad or m, per `unit`).
        value: f64,
        /// `rad` or `m`.
        unit: String,
        /// The joint's lower limit.
        lower: Option<f64>,
        /// The joint's upper limit.
        upper: Option<f64>,
        /// How many more values lie outside.
        more: usize,
    },
    /// A pose target while only positions were measured: the orientation
    /// of the compensated frame rests on the model alone.
    PoseTargetPositionData {
        /// 0-based index in `compensation.targets`.
        target: usize,
    },
    /// Per-iteration details left out of the report to bound its size.
    Summarised {
        /// What was left out.
        what: String,
        /// The limit, in numbers written.
        limit: usize,
    },
    /// A setting the run does not use.
    Unused {
        /// The configuration key.
        key: String,
        /// Why it is not used.
        why: String,
    },
    /// An angle above a full turn written without a unit: read as rad.
    UnitlessAngle {
        /// The configuration key.
        key: String,
        /// The values as written.
        values: Vec<f64>,
    },
}

/// "joint 'j' = v unit is outside its URDF limits [lo, hi] unit".
pub(crate) fn outside_limits(
    joint: &str,
    value: f64,
    unit: &str,
    lower: Option<f64>,
    upper: Option<f64>,
) -> String {
    let bound = |b: Option<f64>| b.map_or("-".to_string(), |v| format!("{v:.4}"));
    format!(
        "joint '{joint}' = {value:.4} {unit} is outside its URDF limits [{}, {}] {unit}",
        bound(lower),
        bound(upper)
    )
}

impl fmt::Display for Note {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Note::ImplausibleReach { urdf, reach_m } => write!(
                f,
                "{urdf}: the chain's links add up to {reach_m:.1} m, implausible for an arm: URDF lengths are metres; is this file written in millimetres?"
            ),
            Note::LeftOut { ids, tip_link } => write!(
                f,
                "left out {}: the tip link '{tip_link}' is the child of the last moving joint, so the calibrated URDF could not hold them",
                ids.join(", ")
            ),
            Note::PointUnused => write!(
                f,
                "measurements.point is not used: with frames: estimate the marker offsets on the tip link are estimated from the data"
            ),
            Note::OutsideLimits {
                file,
                line,
                joint,
                value,
                unit,
                lower,
                upper,
                more,
            } => write!(
                f,
                "{file} line {line}: {}{}; the rows are used (measurements.source.file.joint_limits: warn)",
                outside_limits(joint, *value, unit, *lower, *upper),
                if *more > 0 { format!(" (and {more} more)") } else { String::new() }
            ),
            Note::PoseTargetPositionData { target } => write!(
                f,
                "compensation.targets[{target}] has an orientation, but only positions were measured: its orientation error rests on the model alone, unchecked by the data"
            ),
            Note::Unused { key, why } => write!(f, "{key} is not used: {why}"),
            Note::Summarised { what, limit } => write!(
                f,
                "{what} are given for the last iteration only: all of them would pass the report's {limit} numbers (residuals.csv has every reading)"
            ),
            Note::UnitlessAngle { key, values } => {
                let list: Vec<String> = values.iter().map(|v| v.to_string()).collect();
                write!(
                    f,
                    "{key}: {} written without a unit, read as rad (more than a full turn); write e.g. `{} deg` if degrees were meant",
                    list.join(", "),
                    list.first().map_or("", String::as_str)
                )
            }
        }
    }
}
