//! What a run, a pose plan, a compensation or an export noticed that is
//! legal but worth a word: a [`Finding`], with a [`Severity`] and a kind
//! carrying its data ([`FindingKind`]); its message comes from `Display`.
//!
//! Findings never stop the work. They travel in the files robocal writes
//! (report.json's `findings` and `notes`, plan.json's `findings`), and every
//! front end decides from the severity alone where a finding goes: the
//! summary shows each as `note:` or `warning:`, and a command that prints no
//! summary (`-q`, `--json`) sends them to stderr. A *warning* says that the
//! result is weaker than it looks (a parameter kept nominal, a validation
//! worse than before); a *note* explains a choice or a setting.

use std::fmt;

use robocal_solver::identify::{describe_terms, Dependence};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// How much a finding matters.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize, JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum Severity {
    /// Worth knowing: a choice made, a setting without effect.
    Note,
    /// The result is weaker than it looks.
    Warning,
}

impl fmt::Display for Severity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Severity::Note => "note",
            Severity::Warning => "warning",
        })
    }
}

/// A term of a dependence, named by the other parameter's id.
pub type Term = Dependence<()>;

/// What was noticed, with its data (SI units, the unit in each field's name
/// where it has one).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[non_exhaustive]
pub enum FindingKind {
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
    /// A parameter the data cannot identify, kept at its start.
    Unidentifiable {
        /// Its id.
        id: String,
        /// Whether it has no effect at all on the measurements.
        no_effect: bool,
        /// The estimated parameters it trades with (empty when it depends on
        /// the others in no simple way).
        trades_with: Vec<Term>,
    },
    /// An estimate that stands for a group: it also carries parameters kept
    /// at their start.
    Combined {
        /// Its id.
        id: String,
        /// The parameters whose effect it carries.
        absorbs: Vec<Term>,
    },
    /// Estimated parameters whose σ is large against their expected size.
    Weak {
        /// Their ids.
        ids: Vec<String>,
        /// The weak rule: σ above this × the expected size.
        weak_ratio: f64,
    },
    /// The calibrated validation error exceeds the uncalibrated one.
    WorseThanBefore {
        /// Validation RMS before calibration, m.
        before_rms_m: f64,
        /// After, m.
        after_rms_m: f64,
    },
    /// The validation error exceeds 1.5 × what the covariance predicts.
    AbovePrediction {
        /// Validation RMS, m.
        validation_rms_m: f64,
        /// The RMS the covariance predicts, m.
        predicted_rms_m: f64,
    },
    /// A validation file's error far above the prediction, through the
    /// calibration's frames: the instrument may have moved since.
    InstrumentMoved {
        /// Validation RMS, m.
        validation_rms_m: f64,
        /// The RMS the covariance predicts, m.
        predicted_rms_m: f64,
    },
    /// A setting of pose planning that changes nothing.
    NoEffect {
        /// The configuration key.
        key: String,
        /// Why it changes nothing.
        why: String,
    },
    /// Candidates for pose planning that identify fewer unknowns than random
    /// poses of the working range would.
    CandidatesMiss {
        /// Unknowns the candidates identify.
        identified: usize,
        /// Poses planned.
        poses: usize,
        /// Unknowns that many random poses of the working range identify.
        reference: usize,
        /// The unknowns they likely miss.
        missing: Vec<String>,
    },
    /// A program column carried unchanged that looks like an orientation.
    OrientationColumn {
        /// The column.
        column: String,
    },
    /// A program column carried unchanged whose name is close to a joint's.
    NearJointName {
        /// The column.
        column: String,
        /// The joint.
        joint: String,
    },
    /// Program values that look written in another unit than they are read in.
    ProgramUnit {
        /// What: `joint values` or `target positions`.
        values: String,
        /// The unit they were read in (`rad`, `m`).
        read_as: String,
        /// The unit they look like (`deg`, `mm`).
        looks_like: String,
        /// The option that reads them so (`--angle-unit deg`).
        option: String,
        /// Rows that are off as read.
        rows_outside: usize,
        /// Rows judged.
        rows: usize,
        /// The evidence, in words.
        detail: String,
    },
    /// An estimated measurement frame fixed by few distinct measured points,
    /// or by points on one line.
    FewPoints {
        /// Distinct measured points (readings within 10σ count once),
        /// counted up to 4.
        distinct: usize,
        /// Readings.
        readings: usize,
        /// Whether the points lie on one line.
        collinear: bool,
    },
    /// Targets in the base link frame of a calibration that estimated the
    /// measurement frame.
    BaseFrameEstimated,
    /// A calibration read from a report.json (no calibration.json beside it).
    ReadFromReport {
        /// The report.
        report: String,
    },
    /// The UR kinematics file's hash is robocal's, not the controller's.
    UrHash,
    /// A joint-origins export that lists no joint.
    NoOriginChanged,
}

/// "joint 'j' = v unit is outside its URDF limits [lo, hi] unit".
pub fn outside_limits(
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

impl FindingKind {
    /// How much it matters.
    pub fn severity(&self) -> Severity {
        use FindingKind as K;
        match self {
            K::Unidentifiable { .. }
            | K::Weak { .. }
            | K::WorseThanBefore { .. }
            | K::AbovePrediction { .. }
            | K::InstrumentMoved { .. }
            | K::CandidatesMiss { .. }
            | K::FewPoints { .. }
            | K::ProgramUnit { .. } => Severity::Warning,
            _ => Severity::Note,
        }
    }

    /// Whether it is a sign of overfitting in the validation.
    pub fn is_overfitting(&self) -> bool {
        matches!(
            self,
            FindingKind::WorseThanBefore { .. } | FindingKind::AbovePrediction { .. }
        )
    }
}

impl fmt::Display for FindingKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use FindingKind as K;
        match self {
            K::Unidentifiable { .. }
            | K::Combined { .. }
            | K::Weak { .. }
            | K::WorseThanBefore { .. }
            | K::AbovePrediction { .. }
            | K::InstrumentMoved { .. } => self.fmt_result(f),
            K::NoEffect { .. }
            | K::CandidatesMiss { .. }
            | K::OrientationColumn { .. }
            | K::NearJointName { .. }
            | K::ProgramUnit { .. }
            | K::BaseFrameEstimated
            | K::ReadFromReport { .. }
            | K::UrHash
            | K::NoOriginChanged => self.fmt_tool(f),
            _ => self.fmt_setup(f),
        }
    }
}

impl FindingKind {
    /// The message of a finding of a run's set-up.
    fn fmt_setup(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use FindingKind as K;
        match self {
            K::ImplausibleReach { urdf, reach_m } => write!(
                f,
                "{urdf}: the chain's links add up to {reach_m:.1} m, implausible for an arm: URDF lengths are metres; is this file written in millimetres?"
            ),
            K::LeftOut { ids, tip_link } => write!(
                f,
                "left out {}: the tip link '{tip_link}' is the child of the last moving joint, so the calibrated URDF could not hold them",
                ids.join(", ")
            ),
            K::PointUnused => write!(
                f,
                "measurements.point is not used: with frames: estimate the marker offsets on the tip link are estimated from the data"
            ),
            K::OutsideLimits {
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
            K::PoseTargetPositionData { target } => write!(
                f,
                "compensation.targets[{target}] has an orientation, but only positions were measured: its orientation error rests on the model alone, unchecked by the data"
            ),
            K::Unused { key, why } => write!(f, "{key} is not used: {why}"),
            K::FewPoints {
                distinct,
                readings,
                collinear,
            } => {
                let what = if *distinct < 4 {
                    format!("only {distinct} distinct measured points (of {readings} readings)")
                } else {
                    format!("measured points that all lie on one line ({readings} readings)")
                };
                write!(
                    f,
                    "the measurement frame is estimated from {what}{}: it rests on too little, and the parameters that trade with it are poorly fixed; measure points spread over the workspace, at least 4 and not on one line",
                    if *collinear && *distinct < 4 { ", on one line" } else { "" }
                )
            }
            K::Summarised { what, limit } => write!(
                f,
                "{what} are given for the last iteration only: all of them would pass the report's {limit} numbers (residuals.csv has every reading)"
            ),
            K::UnitlessAngle { key, values } => {
                let list: Vec<String> = values.iter().map(|v| v.to_string()).collect();
                write!(
                    f,
                    "{key}: {} written without a unit, read as rad (more than a full turn); write e.g. `{} deg` if degrees were meant",
                    list.join(", "),
                    list.first().map_or("", String::as_str)
                )
            }
            _ => Ok(()),
        }
    }

    /// The message of a finding about a run's result.
    fn fmt_result(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use FindingKind as K;
        match self {
            K::Unidentifiable {
                id,
                no_effect,
                trades_with,
            } => {
                let why = if *no_effect {
                    "no effect on the measurements".to_string()
                } else if trades_with.is_empty() {
                    "dependent on the others".to_string()
                } else {
                    format!("trades with {}", describe_terms(trades_with))
                };
                write!(f, "unidentifiable, kept nominal: {id} ({why})")
            }
            K::Combined { id, absorbs } => write!(
                f,
                "{id} stands for a group: its estimate also carries {} (kept at their start)",
                describe_terms(absorbs)
            ),
            K::Weak { ids, weak_ratio } => write!(
                f,
                "weak (std > {weak_ratio} × expected size): {}",
                ids.join(", ")
            ),
            K::WorseThanBefore {
                before_rms_m,
                after_rms_m,
            } => write!(
                f,
                "validation RMS {:.4} mm after calibration is worse than {:.4} mm before",
                after_rms_m * 1e3,
                before_rms_m * 1e3
            ),
            K::AbovePrediction {
                validation_rms_m,
                predicted_rms_m,
            } => crate::verdict::above_prediction(f, *validation_rms_m, *predicted_rms_m),
            K::InstrumentMoved {
                validation_rms_m,
                predicted_rms_m,
            } => write!(
                f,
                "the validation file's RMS {:.4} mm is {:.0}× the {:.4} mm the covariance \
                 predicts: if the tracker (or capture rig) was moved, or the markers re-glued, \
                 since the calibration's campaign, re-register it: `validation: {{file: ..., \
                 reregister: frame}}` (or `frame_and_markers`) re-fits its frames on its own \
                 data, the robot kept as calibrated",
                validation_rms_m * 1e3,
                validation_rms_m / predicted_rms_m.max(f64::MIN_POSITIVE),
                predicted_rms_m * 1e3
            ),
            _ => Ok(()),
        }
    }

    /// The message of a finding of a tool that uses a calibration.
    fn fmt_tool(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use FindingKind as K;
        match self {
            K::NoEffect { key, why } => write!(f, "{key} has no effect: {why}"),
            K::CandidatesMiss {
                identified,
                poses,
                reference,
                missing,
            } => write!(
                f,
                "the candidates identify {identified} unknowns, {poses} random poses of the working range {reference}; among those the candidates miss: {}. What they miss stays nominal in a calibration from these poses, and the predicted validation RMS leaves out its error: offer candidates that move every joint",
                missing.join(", ")
            ),
            K::OrientationColumn { column } => write!(
                f,
                "column '{column}' is carried unchanged, not read: orientations are qw,qx,qy,qz (a unit quaternion), and only for pose calibrations"
            ),
            K::NearJointName { column, joint } => write!(
                f,
                "column '{column}' is carried unchanged, not read as joint '{joint}': a joint column's name is the joint's, exactly, and every joint needs one"
            ),
            K::ProgramUnit {
                values,
                read_as,
                looks_like,
                option,
                rows_outside,
                rows,
                detail,
            } => write!(
                f,
                "the {values} look like {looks_like}, not {read_as}: {rows_outside} of {rows} rows are {detail}; give {option} to read them so (the output is in m and rad either way)"
            ),
            K::BaseFrameEstimated => write!(
                f,
                "targets in the base link frame, but the calibration estimated the measurement frame: the base link's placement is not observable, so base-frame positions carry its unknown offset, which the uncertainties leave out"
            ),
            K::ReadFromReport { report } => write!(
                f,
                "{report}: the calibration is read from a report.json (no calibration.json beside it, as runs before this release wrote); run `robocal run` again to save it on its own"
            ),
            K::UrHash => write!(
                f,
                "ur_kinematics.yaml's hash is robocal's own, not the controller's: ur_robot_driver will report that it does not match the robot's calibration, which is expected and harmless here"
            ),
            K::NoOriginChanged => write!(
                f,
                "joint_origins.yaml lists no joint: the calibration changes no joint's origin"
            ),
            _ => Ok(()),
        }
    }
}

/// A finding: its severity, its kind with the kind's data, and its message.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Finding {
    /// `note` or `warning`.
    pub severity: Severity,
    /// What was noticed (the `kind` field names it), with its data.
    #[serde(flatten)]
    pub kind: FindingKind,
    /// What it means, in words.
    pub message: String,
}

impl From<FindingKind> for Finding {
    fn from(kind: FindingKind) -> Finding {
        Finding {
            severity: kind.severity(),
            message: kind.to_string(),
            kind,
        }
    }
}

impl fmt::Display for Finding {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.severity, self.message)
    }
}

/// The findings in the order they arose, each once (a validation file that
/// is also the fit's would say everything twice).
pub fn dedup(findings: Vec<Finding>) -> Vec<Finding> {
    let mut out: Vec<Finding> = Vec::new();
    for f in findings {
        if !out.contains(&f) {
            out.push(f);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_finding_carries_its_severity_kind_and_message_in_json() {
        let f = Finding::from(FindingKind::Unused {
            key: "validation.seed".into(),
            why: "only kfold and holdout draw their folds at random".into(),
        });
        assert_eq!(f.severity, Severity::Note);
        let json = serde_json::to_value(&f).unwrap();
        assert_eq!(json["severity"], "note");
        assert_eq!(json["kind"], "unused");
        assert_eq!(json["key"], "validation.seed");
        assert_eq!(
            json["message"],
            "validation.seed is not used: only kfold and holdout draw their folds at random"
        );
        let back: Finding = serde_json::from_value(json).unwrap();
        assert_eq!(back, f);
        assert_eq!(f.to_string(), format!("{}: {}", f.severity, f.message));
        let w = Finding::from(FindingKind::Unidentifiable {
            id: "joint_6.d".into(),
            no_effect: false,
            trades_with: vec![Term {
                unknown: (),
                id: "tool.z".into(),
                factor: 1.0,
            }],
        });
        assert_eq!(w.severity, Severity::Warning);
        assert_eq!(
            w.message,
            "unidentifiable, kept nominal: joint_6.d (trades with tool.z ×1.0000)"
        );
        assert!(Severity::Warning > Severity::Note);
    }
}
