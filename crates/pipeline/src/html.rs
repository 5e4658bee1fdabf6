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

use crate::report::{ParameterReport, Report, SourceReport, Unit};
use crate::residuals::{Residual, Set};
use crate::svg::{escape, hbars, heat_map, Axis, Chart, COLOURS};

/// Most bars a per-pose chart draws (more poses are grouped).
pub const MAX_BARS: usize = 400;

/// Most points a distribution curve draws.
const MAX_POINTS: usize = 400;

/// Most parameters the correlation heat map shows (the estimated ones).
const MAX_HEAT: usize = 60;

const CSS: &str = "body{font-family:system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;margin:24px auto;max-width:1100px;color:#222;line-height:1.4}\
h1{font-size:22px;margin-bottom:4px}h2{font-size:17px;border-bottom:1px solid #ccc;padding-bottom:3px;margin-top:28px}\
table{border-collapse:collapse;font-size:13px;margin:8px 0}td,th{border:1px solid #ddd;padding:3px 7px;text-align:right}\
th{background:#f3f3f3}td.l,th.l{text-align:left}.poor{color:#b00;font-weight:bold}.good{color:#070;font-weight:bold}\
.note{color:#555;font-size:13px}svg.chart{display:block;margin:10px 0;max-width:100%;height:auto;font-family:inherit}";

/// A length in mm (4 decimals), or "—" (also mm and mrad of an angle).
pub(crate) fn mm(v: Option<f64>) -> String {
    v.filter(|v| v.is_finite())
        .map_or("—".into(), |v| format!("{:.4}", v * 1e3))
}

/// A parameter value in mm or mrad, with its unit.
fn value(v: Option<f64>, unit: Unit) -> String {
    match (v.filter(|v| v.is_finite()), unit) {
        (Some(v), Unit::Metre) => format!("{:.4} mm", v * 1e3),
        (Some(v), Unit::Radian) => format!("{:.4} mrad", v * 1e3),
        (None, _) => "—".into(),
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
    let row = |s: &mut String, k: &str, v: String| {
        let _ = write!(
            s,
            "<tr><th class=\"l\">{}</th><td class=\"l\">{v}</td></tr>",
            escape(k)
        );
    };
    row(
        s,
        "chain",
        escape(&format!(
            "{} → {} ({} joints)",
            r.chain.base_link,
            r.chain.tip_link,
            r.chain.joints.len()
        )),
    );
    row(
        s,
        "measurements",
        escape(&format!(
            "{} of {} marker(s), noise {} mm per axis",
            r.measurement.kind.as_str(),
            r.frames.markers_in_tip.len(),
            mm(Some(r.measurement.noise_position_m))
        )),
    );
    row(
        s,
        "parameters",
        format!(
            "{} in the model (robot, frames, markers), {} estimated, rank {}",
            r.parameters.len(),
            estimated,
            r.identifiability.rank
        ),
    );
    row(
        s,
        "fit",
        format!(
            "{} poses: RMS {} → {} mm, max {} → {} mm",
            r.fit.poses,
            mm(Some(r.fit.rms_before_m)),
            mm(Some(r.fit.rms_after_m)),
            mm(Some(r.fit.max_before_m)),
            mm(Some(r.fit.max_after_m))
        ),
    );
    if let (Some(b), Some(a)) = (
        r.fit.orientation_rms_before_rad,
        r.fit.orientation_rms_after_rad,
    ) {
        row(
            s,
            "fit orientation",
            format!("RMS {:.4} → {:.4} mrad", b * 1e3, a * 1e3),
        );
    }
    if let Some(v) = &r.validation {
        row(
            s,
            "validation",
            format!(
                "{} ({} poses): RMS {} → {} mm, max {} → {} mm",
                v.kind.as_str(),
                v.poses,
                mm(Some(v.rms_before_m)),
                mm(Some(v.rms_after_m)),
                mm(Some(v.max_before_m)),
                mm(Some(v.max_after_m))
            ),
        );
    }
    row(s, "termination", escape(r.termination.as_str()));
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
    row(s, "quality", verdict);
    s.push_str("</table>");
    for n in &r.notes {
        let _ = write!(s, "<p class=\"note\">note: {}</p>", escape(&n.message));
    }
    s.push_str("</section>\n");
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
    let x = Axis::fit(
        &x_title,
        bins.iter()
            .map(|b| b.0)
            .chain([0.0])
            .chain(bins.last().map(|b| b.0 + group as f64)),
        false,
        false,
    );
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

fn deviation(p: &ParameterReport) -> f64 {
    p.estimate - p.nominal
}

fn parameters(s: &mut String, r: &Report) {
    let truth = r.parameters.iter().any(|p| p.truth.is_some());
    s.push_str("<section id=\"parameters\"><h2>Parameters</h2><table><tr><th class=\"l\">id</th><th>nominal</th><th>estimate</th><th>deviation</th><th>±σ</th><th class=\"l\">status</th><th class=\"l\">absorbs / trades with</th>");
    if truth {
        s.push_str("<th>truth (equivalent)</th>");
    }
    s.push_str("</tr>");
    for p in &r.parameters {
        let terms = if !p.absorbs.is_empty() {
            &p.absorbs
        } else {
            &p.trades_with
        };
        let terms: Vec<String> = terms
            .iter()
            .map(|t| format!("{:+.3}·{}", t.factor, t.id))
            .collect();
        let _ = write!(
            s,
            "<tr><td class=\"l\">{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"l\">{}</td><td class=\"l\">{}</td>",
            escape(&p.id),
            value(Some(p.nominal), p.unit),
            value(Some(p.estimate), p.unit),
            value(Some(deviation(p)), p.unit),
            value(p.std, p.unit),
            p.status.as_str(),
            escape(&terms.join(" "))
        );
        if truth {
            let _ = write!(s, "<td>{}</td>", value(p.truth, p.unit));
        }
        s.push_str("</tr>");
    }
    s.push_str("</table>");
    let with_std: Vec<&ParameterReport> = r
        .parameters
        .iter()
        .filter(|p| p.std.is_some_and(|v| v > 0.0))
        .collect();
    if with_std.is_empty() {
        s.push_str("<p class=\"note\">no standard deviations (no redundancy in the fit)</p>");
    } else {
        let labels: Vec<String> = with_std.iter().map(|p| p.id.clone()).collect();
        let values: Vec<f64> = with_std
            .iter()
            .map(|p| deviation(p) / p.std.unwrap_or(f64::NAN))
            .collect();
        s.push_str(&hbars(
            "Deviation from nominal in units of its σ",
            "deviation / σ (dimensionless; dashed: ±2)",
            &labels,
            &values,
            Some(2.0),
        ));
    }
    s.push_str("<p class=\"note\">Lengths in mm, angles in mrad. Frame and marker rotations are relative to their start.");
    if truth {
        s.push_str(" Truth: a simulation's equivalent truth, the value the same set takes fitted to noise-free readings of the true robot.");
    }
    s.push_str("</p></section>\n");
}

fn identifiability(s: &mut String, r: &Report) {
    let id = &r.identifiability;
    let _ = write!(
        s,
        "<section id=\"identifiability\"><h2>Identifiability</h2><p>rank {} of {} unknowns; condition number of the identifiable columns {}</p>",
        id.rank,
        id.n_params,
        id.condition_number.map_or("—".into(), |c| format!("{c:.1}"))
    );
    let sv: Vec<(f64, f64)> = id
        .singular_values
        .iter()
        .enumerate()
        .map(|(k, &v)| ((k + 1) as f64, v))
        .collect();
    if sv.is_empty() {
        s.push_str("<p class=\"note\">no singular values in this report</p>");
    } else {
        let x = Axis::fit(
            "index",
            [0.0, sv.len() as f64 + 1.0].into_iter(),
            false,
            false,
        );
        let y = Axis::fit(
            "singular value (σ units per expected size, log)",
            sv.iter().map(|p| p.1).chain([0.1]),
            false,
            true,
        );
        let mut c = Chart::new(
            "Singular values of the scaled identification Jacobian",
            x,
            y,
        );
        c.line(&sv, COLOURS[1], true);
        s.push_str(&c.render());
        let zeros = sv.iter().filter(|p| p.1 <= 0.0).count();
        let _ = write!(
            s,
            "<p class=\"note\">Every unknown asked for, frozen ones included{}. The rank is decided on the pivots of the column-pivoted QR (a pivot above 10⁻⁶ of the largest and above 0.1 σ), not on these values: a singular value can be small while every pivot passes.</p>",
            if zeros > 0 { format!("; {zeros} exactly zero, not drawn on the log axis") } else { String::new() }
        );
    }
    match &r.covariance {
        Some(cov)
            if !cov.ids.is_empty()
                && cov.matrix.len() == cov.ids.len()
                && cov.matrix.iter().all(|row| row.len() == cov.ids.len()) =>
        {
            let n = cov.ids.len().min(MAX_HEAT);
            let rho: Vec<Vec<f64>> = (0..n)
                .map(|i| {
                    (0..n)
                        .map(|j| cov.matrix[i][j] / (cov.matrix[i][i] * cov.matrix[j][j]).sqrt())
                        .collect()
                })
                .collect();
            s.push_str(&heat_map(
                "Correlations of the estimated parameters",
                &cov.ids[..n],
                &rho,
            ));
            if cov.ids.len() > n {
                let _ = write!(
                    s,
                    "<p class=\"note\">the first {n} of {} estimated parameters</p>",
                    cov.ids.len()
                );
            }
        }
        _ => s.push_str("<p class=\"note\">no covariance (no redundancy in the fit)</p>"),
    }
    let pairs = &r.uncertainty.correlations_above_0_95;
    if pairs.is_empty() {
        s.push_str("<p class=\"note\">no pair of estimates correlated with |ρ| above 0.95</p>");
    } else {
        s.push_str("<table><tr><th class=\"l\">strongly correlated pair</th><th>ρ</th></tr>");
        for c in pairs {
            let _ = write!(
                s,
                "<tr><td class=\"l\">{} · {}</td><td>{:.3}</td></tr>",
                escape(&c.a),
                escape(&c.b),
                c.rho
            );
        }
        s.push_str("</table>");
    }
    s.push_str("</section>\n");
}

fn cross_validation(s: &mut String, r: &Report) {
    s.push_str("<section id=\"cross-validation\"><h2>Cross-validation and model selection</h2>");
    let folds = r
        .validation
        .as_ref()
        .filter(|v| !v.fold_rms_after_m.is_empty());
    match folds {
        Some(v) => {
            let n = v.fold_rms_after_m.len();
            // Past MAX_BARS folds (leave-one-out of many poses), the RMS of
            // groups of consecutive folds (equal weights: folds of equal size).
            let group = n.div_ceil(MAX_BARS).max(1);
            let grouped = |e: &[f64], shift: f64| -> Vec<(f64, f64)> {
                e.chunks(group)
                    .enumerate()
                    .map(|(k, c)| {
                        (
                            (k * group + 1) as f64
                                + (group as f64 - 1.0) / 2.0
                                + shift * group as f64,
                            rms(c) * 1e3,
                        )
                    })
                    .collect()
            };
            let b = grouped(&v.fold_rms_before_m, -0.2);
            let a = grouped(&v.fold_rms_after_m, 0.2);
            let x_title = if group > 1 {
                format!("fold (RMS of groups of {group})")
            } else {
                "fold".into()
            };
            let x = Axis::fit(&x_title, [0.0, n as f64 + 1.0].into_iter(), false, false);
            let y = Axis::fit(
                "held-out position RMS (mm)",
                b.iter().chain(&a).map(|p| p.1),
                true,
                false,
            );
            let mut c = Chart::new(&format!("Error of each fold ({})", v.kind.as_str()), x, y);
            let width = 0.4 * group as f64;
            c.bars(&b, width, COLOURS[0]);
            c.bars(&a, width, COLOURS[1]);
            c.legend("frames only", COLOURS[0]);
            c.legend("calibrated", COLOURS[1]);
            s.push_str(&c.render());
        }
        None => s.push_str("<p class=\"note\">no cross-validation in this run</p>"),
    }
    let ms = &r.model_selection;
    evidence(s, r);
    let path: Vec<(f64, f64)> = ms
        .steps
        .iter()
        .filter_map(|st| Some((st.parameters as f64, st.score?)))
        .collect();
    if path.is_empty() {
        s.push_str("<p class=\"note\">no model selection in this run</p>");
    } else {
        let (unit, scale) = match ms.criterion {
            Some(crate::report::Criterion::CvRmsM) => ("cross-validated RMS (mm)", 1e3),
            Some(crate::report::Criterion::Bic) | None => {
                ("BIC (dimensionless, lower is better)", 1.0)
            }
        };
        let pts: Vec<(f64, f64)> = path.iter().map(|&(k, v)| (k, v * scale)).collect();
        let x = Axis::fit(
            "robot parameters in the model",
            pts.iter().map(|p| p.0),
            true,
            false,
        );
        let y = Axis::fit(unit, pts.iter().map(|p| p.1), false, false);
        let mut c = Chart::new(
            &match ms.evidence.iter().find(|e| e.chosen) {
                Some(e) => format!(
                    "The sparse candidate's forward path (evidence chose: {}, {} parameters)",
                    e.candidate.as_str(),
                    ms.chosen_parameters
                ),
                None => format!(
                    "Model selection path ({}; chosen: {} parameters)",
                    ms.method.as_str(),
                    ms.chosen_parameters
                ),
            },
            x,
            y,
        );
        c.line(&pts, COLOURS[2], true);
        s.push_str(&c.render());
    }
    s.push_str("</section>\n");
}

/// `select_model: evidence`'s candidates and the prior of a MAP identification.
fn evidence(s: &mut String, r: &Report) {
    let ms = &r.model_selection;
    if !ms.evidence.is_empty() {
        s.push_str("<table><tr><th class=\"l\">evidence candidate</th><th>robot parameters</th><th>effective parameters</th><th>ln evidence</th><th>ln model prior</th><th>score (higher is better)</th><th class=\"l\"></th></tr>");
        for e in &ms.evidence {
            let num = |v: Option<f64>, digits: usize| {
                v.map_or("–".to_string(), |v| format!("{v:.digits$}"))
            };
            let _ = write!(
                s,
                "<tr><td class=\"l\">{}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.2}</td><td>{}</td><td class=\"l\">{}</td></tr>",
                e.candidate.as_str(),
                e.parameters,
                num(e.effective_parameters, 1),
                num(e.log_evidence, 2),
                e.log_model_prior,
                num(e.score, 2),
                if e.chosen {
                    "chosen".to_string()
                } else {
                    crate::svg::escape(e.failure.as_deref().unwrap_or(""))
                }
            );
        }
        s.push_str("</table>");
    }
    if let Some(p) = &r.prior {
        let sigma = |v: Option<f64>, unit: &str, empirical: bool| {
            v.map_or("unpenalised".to_string(), |v| {
                let how = if empirical { "empirical" } else { "declared" };
                format!("{:.4} {unit} ({how})", v * 1e3)
            })
        };
        let _ = write!(
            s,
            "<p>MAP identification ({}): σ of lengths {}, of angles {}; mean {}; {:.1} effective parameters; ln evidence {:.2}. Prior-dominated (posterior σ above 0.9 × prior σ): {}.</p>",
            if p.empirical { "empirical Bayes" } else { "declared" },
            sigma(p.length_m, "mm", p.length_empirical),
            sigma(p.angle_rad, "mrad", p.angle_empirical),
            crate::svg::escape(&p.mean),
            p.effective_parameters,
            p.log_evidence,
            if p.prior_dominated.is_empty() { "none".to_string() } else { crate::svg::escape(&p.prior_dominated.join(", ")) }
        );
    }
}

fn compensation(s: &mut String, r: &Report) {
    s.push_str("<section id=\"compensation\"><h2>Compensation</h2>");
    let Some(c) = &r.compensation else {
        s.push_str("<p class=\"note\">no compensation targets in this run</p></section>\n");
        return;
    };
    let truth = c.targets.iter().any(|t| t.true_error_after_m.is_some());
    s.push_str("<table><tr><th class=\"l\">target (mm)</th><th class=\"l\">joint corrections (mrad or mm)</th><th>predicted error (mm)</th><th>±1σ (mm)</th>");
    if truth {
        s.push_str("<th>true error before → after (mm)</th>");
    }
    s.push_str("</tr>");
    for t in &c.targets {
        let target: Vec<String> = t
            .target_m
            .iter()
            .map(|v| format!("{:.1}", v * 1e3))
            .collect();
        let corr: Vec<String> = t
            .joint_correction
            .iter()
            .map(|v| format!("{:+.4}", v * 1e3))
            .collect();
        let _ = write!(
            s,
            "<tr><td class=\"l\">{}</td><td class=\"l\">{}</td><td>{}</td><td>{}</td>",
            target.join(" "),
            corr.join(" "),
            mm(Some(t.predicted_error_m)),
            mm(t.uncertainty_m)
        );
        if truth {
            let _ = write!(
                s,
                "<td>{} → {}</td>",
                mm(t.true_error_before_m),
                mm(t.true_error_after_m)
            );
        }
        s.push_str("</tr>");
    }
    let joints: Vec<String> = c.joints.iter().map(|j| j.name.clone()).collect();
    let _ = writeln!(s, "</table><p class=\"note\">joints: {} (corrections of revolute joints in mrad, prismatic in mm)</p></section>", escape(&joints.join(", ")));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::residuals::parse;

    /// The page of the PUMA run, from its report and from its residuals
    /// read back from CSV: equal, complete, without any address.
    #[test]
    fn the_page_is_the_same_from_memory_and_from_files() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/puma.yaml");
        let run = crate::calibrate(&path, &crate::Silent).unwrap();
        let rows = crate::residuals::rows(&run.plan, &run.outcome);
        let page = render(&run.report, &rows);
        let back = parse(&crate::residuals::csv(&rows)).unwrap();
        assert_eq!(back, rows, "residuals.csv reads back exactly");
        let report: Report = serde_json::from_str(&run.report.to_json()).unwrap();
        assert!(render(&report, &back) == page);
        assert!(page.matches("<svg").count() >= 5);
        assert!(!page.contains("//") && !page.contains("NaN"));
        assert!(page.contains("truth (equivalent)"));
    }

    /// The PUMA's paper parameters, an off-axis point, simulated with
    /// `simulate` (its keys), and the configuration's `rest`.
    fn puma_run(name: &str, simulate: &str, rest: &str) -> crate::Run {
        let dir = std::env::temp_dir().join(format!("robocal-html-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let urdf =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/puma560.urdf");
        let text = format!(
            "robot: {{urdf: {}}}\nparameters: {{identify: [joints.theta, joints.a]}}\nmeasurements:\n  type: position\n  point: 50 0 100 mm\n  noise: {{position: 0.01 mm}}\n  source:\n    simulate: {{{simulate}}}\n{rest}\n",
            urdf.display()
        );
        let path = dir.join(format!("{name}.yaml"));
        std::fs::write(&path, text).unwrap();
        let run = crate::calibrate(&path, &crate::Silent).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        run
    }

    /// The page's numbers against second formulas, on a 5-fold
    /// cross-validated run: the folds' RMS pooled (by their readings) is the
    /// validation RMS; each correlation heat map's diagonal is ρ = 1 (pure
    /// red); the distribution ends at the largest error.
    #[test]
    fn the_page_numbers_agree_with_second_formulas() {
        let run = puma_run(
            "cv",
            "seed: 2, poses: 40, random: {length: 1 mm, angle: 1 mrad}",
            "validation: {kfold: 5, seed: 3}",
        );
        let v = run.report.validation.as_ref().unwrap();
        assert_eq!(v.fold_rms_after_m.len(), 5);
        // 40 poses in 5 folds of 8: equal weights.
        let pooled = (v.fold_rms_after_m.iter().map(|e| e * e).sum::<f64>() / 5.0).sqrt();
        assert!(
            (pooled - v.rms_after_m).abs() < 1e-12 * v.rms_after_m,
            "{pooled} vs {}",
            v.rms_after_m
        );
        let rows = crate::residuals::rows(&run.plan, &run.outcome);
        let page = render(&run.report, &rows);
        let n = run.report.covariance.as_ref().unwrap().ids.len();
        let heat = &page[page.find("Correlations of").unwrap()..];
        assert!(
            heat.matches("fill=\"rgb(255,0,0)\"").count() >= n,
            "the diagonal"
        );
        let biggest = rows
            .iter()
            .filter(|r| r.set == Set::Validation)
            .map(|r| r.error_after())
            .fold(0.0, f64::max);
        assert!((biggest - v.max_after_m).abs() < 1e-15);
        let last = cdf(rows
            .iter()
            .filter(|r| r.set == Set::Validation)
            .map(|r| r.error_after())
            .collect());
        assert_eq!(last.last().copied(), Some((biggest * 1e3, 1.0)));
    }

    /// Poses the robust loss down-weighted are marked, one triangle each.
    #[test]
    fn down_weighted_poses_are_marked() {
        let run = puma_run(
            "robust",
            "seed: 4, poses: 80, random: {length: 1 mm, angle: 1 mrad}, outliers: {fraction: 0.05, size: 5 mm}",
            "solver: {robust: {loss: huber, scale: 3}}",
        );
        let marked = run.report.robust.down_weighted.len();
        assert!(marked > 0);
        let page = render(
            &run.report,
            &crate::residuals::rows(&run.plan, &run.outcome),
        );
        let errors =
            &page[page.find("id=\"errors\"").unwrap()..page.find("id=\"distribution\"").unwrap()];
        assert_eq!(errors.matches("<path d=").count(), marked);
        assert!(errors.contains("down-weighted"));
    }
}
