//! report.html: one self-contained page (inline CSS and SVG, no script,
//! font, image or address loaded from anywhere) drawn from a [`Report`] and
//! its residuals, so that `robocal report` renders a saved run exactly as
//! `robocal run` did.
//!
//! Sections (each an element with an id, in this order): `summary`,
//! `errors` (error per pose, fit and validation, before and after; poses
//! the robust loss down-weighted marked), `distribution` (cumulative
//! distribution of the validation errors, else the fit's), `parameters`
//! (table and a chart of each deviation in σ), `identifiability` (singular
//! values of the scaled Jacobian, the correlation heat map and the strongly
//! correlated pairs), `cross-validation` (error per fold, model-selection
//! path) and `compensation`. A section without data says so. With more
//! than [`MAX_BARS`] poses in a set, the per-pose chart shows the RMS of
//! consecutive groups of poses.

use std::fmt::Write;

use robocal_solver::calibrate::rms;

use robocal_common::text::fixed;
use robocal_common::text::mm_or_dash as mm;
use robocal_saved::records::SourceReport;
use robocal_solver::Unit;

use crate::report::Report;
use crate::residuals::{Residual, Set};
use crate::svg::{escape, Axis, Chart, COLOURS};

mod sections;

use sections::{compensation, cross_validation, identifiability, parameters};

/// Most bars a per-pose chart draws (more poses are grouped).
pub const MAX_BARS: usize = 400;

/// Most points a distribution curve draws.
const MAX_POINTS: usize = 400;

/// Most parameters the correlation heat map shows (the estimated ones).
pub(crate) const MAX_HEAT: usize = 60;

const CSS: &str = "body{font-family:system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;margin:24px auto;max-width:1100px;color:#222;line-height:1.4}\
h1{font-size:22px;margin-bottom:4px}h2{font-size:17px;border-bottom:1px solid #ccc;padding-bottom:3px;margin-top:28px}\
table{border-collapse:collapse;font-size:13px;margin:8px 0}td,th{border:1px solid #ddd;padding:3px 7px;text-align:right}\
th{background:#f3f3f3}td.l,th.l{text-align:left}.poor{color:#b00;font-weight:bold}.good{color:#070;font-weight:bold}\
.note{color:#555;font-size:13px}td:not(.l){white-space:nowrap}.warning{color:#a50;font-size:13px}svg.chart{display:block;margin:10px 0;max-width:100%;height:auto;font-family:inherit}";

/// A parameter value in mm or mrad, with its unit.
pub(crate) fn value(v: Option<f64>, unit: Unit) -> String {
    match (v.filter(|v| v.is_finite()), unit) {
        (Some(v), Unit::Metre) => format!("{} mm", fixed(v * 1e3, 4)),
        (Some(v), Unit::Radian) => format!("{} mrad", fixed(v * 1e3, 4)),
        (None, _) => "—".into(),
    }
}

/// A parameter's own value (nominal, estimate, truth): lengths in mm,
/// angles in deg (a twist of π/2 reads 90.0000 deg, not 1570.7963 mrad).
pub(crate) fn absolute(v: Option<f64>, unit: Unit) -> String {
    match (v.filter(|v| v.is_finite()), unit) {
        (Some(v), Unit::Radian) => format!("{} deg", fixed(v.to_degrees(), 4)),
        (v, unit) => value(v, unit),
    }
}

/// The page.
pub fn render(report: &Report, residuals: &[Residual]) -> String {
    let mut s = String::new();
    let _ = write!(
        s,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><meta name=\"viewport\" content=\"width=device-width,initial-scale=1\"><title>robocal report: {}</title><style>{CSS}</style></head><body>\n",
        escape(&report.robot)
    );
    summary(&mut s, report);
    errors(&mut s, report, residuals);
    distribution(&mut s, residuals);
    parameters(&mut s, report);
    identifiability(&mut s, report);
    cross_validation(&mut s, report);
    compensation(&mut s, report);
    s.push_str("</body></html>\n");
    s
}

fn summary(s: &mut String, r: &Report) {
    let source = match &r.measurement.source {
        SourceReport::Simulate {
            seed,
            batches,
            poses_per_batch,
            ..
        } => format!("simulated: {batches} batch(es) of {poses_per_batch} poses, seed {seed}"),
        SourceReport::File { path, rows, .. } => format!("{rows} poses from {path}"),
    };
    let estimated = r
        .parameters
        .iter()
        .filter(|p| p.status.is_estimated())
        .count();
    let _ = write!(
        s,
        "<section id=\"summary\"><h1>Calibration of {}</h1><p class=\"note\">robocal {} · configuration {} · {}</p><table>",
        escape(&r.robot),
        escape(&r.robocal_version),
        escape(&r.inputs.config.path),
        escape(&source)
    );
    for (k, v) in summary_rows(r, estimated) {
        let _ = write!(
            s,
            "<tr><th class=\"l\">{}</th><td class=\"l\">{v}</td></tr>",
            escape(k)
        );
    }
    s.push_str("</table>");
    let findings = if r.findings.is_empty() {
        &r.notes
    } else {
        &r.findings
    };
    for f in findings {
        let _ = write!(
            s,
            "<p class=\"{}\">{}: {}</p>",
            f.severity,
            f.severity,
            escape(&f.message)
        );
    }
    s.push_str("</section>\n");
}

/// The summary table's rows: a heading and its HTML cell.
fn summary_rows(r: &Report, estimated: usize) -> Vec<(&'static str, String)> {
    let mut rows = vec![
        (
            "chain",
            escape(&format!(
                "{} → {} ({} joints)",
                r.chain.base_link,
                r.chain.tip_link,
                r.chain.joints.len()
            )),
        ),
        (
            "measurements",
            escape(&format!(
                "{} of {} marker(s), noise {} mm per axis",
                r.measurement.kind.as_str(),
                r.frames.markers_in_tip.len(),
                mm(Some(r.measurement.noise_position_m))
            )),
        ),
        (
            "noise estimated",
            escape(
                &r.noise_estimate
                    .kinds
                    .iter()
                    .filter_map(|k| {
                        let (scale, unit) = match k.unit.as_str() {
                            "rad" => (1e3, "mrad"),
                            _ => (1e3, "mm"),
                        };
                        Some(format!(
                            "{} {:.4} {unit} (declared {:.4} {unit}, ×{:.2})",
                            k.kind.as_str(),
                            k.estimated? * scale,
                            k.declared * scale,
                            k.ratio?
                        ))
                    })
                    .collect::<Vec<_>>()
                    .join("; "),
            ),
        ),
        (
            "parameters",
            format!(
                "{} in the model (robot, frames, markers), {} estimated, rank {}",
                r.parameters.len(),
                estimated,
                r.identifiability.rank
            ),
        ),
        (
            "fit",
            format!(
                "{} poses: RMS {} → {} mm, max {} → {} mm",
                r.fit.poses,
                mm(Some(r.fit.rms_before_m)),
                mm(Some(r.fit.rms_after_m)),
                mm(Some(r.fit.max_before_m)),
                mm(Some(r.fit.max_after_m))
            ),
        ),
    ];
    if let (Some(b), Some(a)) = (
        r.fit.orientation_rms_before_rad,
        r.fit.orientation_rms_after_rad,
    ) {
        rows.push((
            "fit orientation",
            format!("RMS {:.4} → {:.4} mrad", b * 1e3, a * 1e3),
        ));
    }
    if let Some(v) = &r.validation {
        validation_rows(&mut rows, r, v);
    }
    rows.push(("termination", escape(r.termination.as_str())));
    let verdict = if r.quality.poor {
        let list: Vec<String> = r
            .quality
            .problems
            .iter()
            .map(|p| escape(&p.message))
            .collect();
        format!("<span class=\"poor\">poor</span>: {}", list.join("; "))
    } else {
        "<span class=\"good\">good</span>".into()
    };
    rows.push(("quality", verdict));
    rows
}

/// The summary's validation rows: position, and orientation for pose data,
/// each with the RMS the covariance predicts.
fn validation_rows(
    rows: &mut Vec<(&'static str, String)>,
    r: &Report,
    v: &crate::report::ValidationReport,
) {
    let predicted = r
        .uncertainty
        .predicted_validation_rms_m
        .map(|p| format!(" (predicted {} mm)", mm(Some(p))))
        .unwrap_or_default();
    rows.push((
        "validation",
        format!(
            "{} ({} poses): RMS {} → {} mm{predicted}, max {} → {} mm",
            v.kind.as_str(),
            v.poses,
            mm(Some(v.rms_before_m)),
            mm(Some(v.rms_after_m)),
            mm(Some(v.max_before_m)),
            mm(Some(v.max_after_m))
        ),
    ));
    if let (Some(rb), Some(ra), Some(mb), Some(ma)) = (
        v.orientation_rms_before_rad,
        v.orientation_rms_after_rad,
        v.orientation_max_before_rad,
        v.orientation_max_after_rad,
    ) {
        let predicted = r
            .uncertainty
            .predicted_validation_orientation_rms_rad
            .map(|p| format!(" (predicted {:.4} mrad)", p * 1e3))
            .unwrap_or_default();
        rows.push((
            "validation orientation",
            format!(
                "RMS {:.4} → {:.4} mrad{predicted}, max {:.4} → {:.4} mrad",
                rb * 1e3,
                ra * 1e3,
                mb * 1e3,
                ma * 1e3
            ),
        ));
    }
}

/// Whether `after` is so much smaller than `before` (by more than 20×
/// at their largest) that a linear axis would hide it: a log axis then.
fn wide(before: impl Iterator<Item = f64>, after: impl Iterator<Item = f64>) -> bool {
    let top = |v: &mut dyn Iterator<Item = f64>| v.filter(|x| x.is_finite()).fold(0.0, f64::max);
    let (b, a) = (top(&mut { before }), top(&mut { after }));
    a > 0.0 && b > 20.0 * a
}

/// Per-pose RMS (over the pose's markers) of `set`'s readings: (pose,
/// before, after), in pose order.
fn per_pose(residuals: &[Residual], set: Set) -> Vec<(usize, f64, f64)> {
    let mut map: std::collections::BTreeMap<usize, (Vec<f64>, Vec<f64>)> = Default::default();
    for r in residuals.iter().filter(|r| r.set == set) {
        let e = map.entry(r.pose).or_default();
        e.0.push(r.error_before());
        e.1.push(r.error_after());
    }
    map.into_iter()
        .map(|(p, (b, a))| (p, rms(&b), rms(&a)))
        .collect()
}

fn pose_chart(title: &str, poses: &[(usize, f64, f64)], marked: &[usize]) -> String {
    // Groups of consecutive poses past MAX_BARS.
    let group = poses.len().div_ceil(MAX_BARS).max(1);
    // (centre pose, before RMS mm, after RMS mm, any pose marked).
    let bins: Vec<(f64, f64, f64, bool)> = poses
        .chunks(group)
        .map(|c| {
            let b: Vec<f64> = c.iter().map(|p| p.1).collect();
            let a: Vec<f64> = c.iter().map(|p| p.2).collect();
            let centre = c.iter().map(|p| p.0 as f64).sum::<f64>() / c.len() as f64;
            let marked = c.iter().any(|p| marked.binary_search(&p.0).is_ok());
            (centre, rms(&b) * 1e3, rms(&a) * 1e3, marked)
        })
        .collect();
    let x_title = if group > 1 {
        format!("pose (RMS of groups of {group})")
    } else {
        "pose".into()
    };
    // Poses 1..n: the axis runs from half a pose before the first to half
    // after the last (a group's centre ± half its size).
    let first = poses.first().map_or(1.0, |p| p.0 as f64);
    let last = poses.last().map_or(1.0, |p| p.0 as f64);
    let x = Axis::exact(&x_title, first - 0.5, last + 0.5);
    let log = wide(bins.iter().map(|b| b.1), bins.iter().map(|b| b.2));
    let y_title = if log {
        "position error (mm, log)"
    } else {
        "position error (mm)"
    };
    let y = Axis::fit(y_title, bins.iter().flat_map(|b| [b.1, b.2]), true, log);
    let mut c = Chart::new(title, x, y);
    let w = 0.4 * group as f64;
    c.bars(
        &bins
            .iter()
            .map(|b| (b.0 - w / 2.0, b.1))
            .collect::<Vec<_>>(),
        w,
        COLOURS[0],
    );
    c.bars(
        &bins
            .iter()
            .map(|b| (b.0 + w / 2.0, b.2))
            .collect::<Vec<_>>(),
        w,
        COLOURS[1],
    );
    c.legend("before", COLOURS[0]);
    c.legend("after", COLOURS[1]);
    if !marked.is_empty() {
        let pts: Vec<(f64, f64)> = bins
            .iter()
            .filter(|b| b.3)
            .map(|b| (b.0, b.1.max(b.2)))
            .collect();
        c.marks(&pts, "#000");
        c.legend("down-weighted", "#000");
    }
    c.render()
}

fn errors(s: &mut String, r: &Report, residuals: &[Residual]) {
    s.push_str("<section id=\"errors\"><h2>Error at every pose</h2>");
    let mut marked: Vec<usize> = r.robust.down_weighted.iter().map(|d| d.pose).collect();
    marked.sort_unstable();
    let fit = per_pose(residuals, Set::Fit);
    if fit.is_empty() {
        s.push_str("<p class=\"note\">no residuals</p>");
    } else {
        s.push_str(&pose_chart("Fitted poses: position error", &fit, &marked));
    }
    let validation = per_pose(residuals, Set::Validation);
    if !validation.is_empty() {
        let kind = r
            .validation
            .as_ref()
            .map_or("validation", |v| v.kind.as_str());
        s.push_str(&pose_chart(
            &format!("Validation poses ({kind}): position error"),
            &validation,
            &[],
        ));
    }
    s.push_str("<p class=\"note\">Per pose, the 3-D position error (RMS over its markers); before: the nominal model (frames fitted when they are estimated); after: the calibrated model. For cross-validation each pose is predicted by the fit that held it out.");
    if !marked.is_empty() {
        let _ = write!(
            s,
            " Triangles mark the {} poses the robust loss down-weighted.",
            marked.len()
        );
    }
    s.push_str("</p></section>\n");
}

/// (error mm, cumulative fraction) of `errors`, at most MAX_POINTS.
fn cdf(mut errors: Vec<f64>) -> Vec<(f64, f64)> {
    errors.retain(|v| v.is_finite());
    errors.sort_by(f64::total_cmp);
    let n = errors.len();
    let step = n.div_ceil(MAX_POINTS).max(1);
    let mut out: Vec<(f64, f64)> = (0..n)
        .step_by(step)
        .map(|i| (errors[i] * 1e3, (i + 1) as f64 / n as f64))
        .collect();
    if let Some(&last) = errors.last() {
        out.push((last * 1e3, 1.0));
    }
    out
}

fn distribution(s: &mut String, residuals: &[Residual]) {
    s.push_str("<section id=\"distribution\"><h2>Distribution of the errors</h2>");
    let validation: Vec<&Residual> = residuals
        .iter()
        .filter(|r| r.set == Set::Validation)
        .collect();
    let (rows, which) = if validation.is_empty() {
        (
            residuals.iter().collect::<Vec<_>>(),
            "fitted readings (no validation)",
        )
    } else {
        (validation, "validation readings")
    };
    if rows.is_empty() {
        s.push_str("<p class=\"note\">no residuals</p></section>\n");
        return;
    }
    let before = cdf(rows.iter().map(|r| r.error_before()).collect());
    let after = cdf(rows.iter().map(|r| r.error_after()).collect());
    let log = wide(before.iter().map(|p| p.0), after.iter().map(|p| p.0));
    let x_title = if log {
        "position error (mm, log)"
    } else {
        "position error (mm)"
    };
    let x = Axis::fit(x_title, before.iter().chain(&after).map(|p| p.0), !log, log);
    let y = Axis::fit(
        "fraction of readings at most this error",
        [0.0, 1.0].into_iter(),
        true,
        false,
    );
    let mut c = Chart::new(&format!("Cumulative distribution, {which}"), x, y);
    c.line(&before, COLOURS[0], false);
    c.line(&after, COLOURS[1], false);
    c.legend("before", COLOURS[0]);
    c.legend("after", COLOURS[1]);
    s.push_str(&c.render());
    let _ = writeln!(
        s,
        "<p class=\"note\">{} readings.</p></section>",
        rows.len()
    );
}

#[cfg(test)]
mod tests;
