//! The report page's sections about the estimate: parameters,
//! identifiability, cross-validation and model selection, compensation.

use std::fmt::Write;

use robocal_solver::calibrate::rms;

use super::{absolute, value, MAX_BARS, MAX_HEAT};
use crate::report::{ParameterRow, Report};
use crate::svg::{escape, hbars, heat_map, Axis, Chart, COLOURS};
use robocal_common::text::mm_or_dash as mm;

/// The singular-value chart's threshold line, in its units (σ per expected
/// size): the 0.1 σ below which the rank analysis identifies nothing.
pub(crate) const SV_THRESHOLD: f64 = 0.1;

fn deviation(p: &ParameterRow) -> f64 {
    p.estimate - p.nominal
}

pub(super) fn parameters(s: &mut String, r: &Report) {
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
            absolute(Some(p.nominal), p.unit),
            absolute(Some(p.estimate), p.unit),
            value(Some(deviation(p)), p.unit),
            value(p.std, p.unit),
            p.status.as_str(),
            escape(&terms.join(" "))
        );
        if truth {
            let _ = write!(s, "<td>{}</td>", absolute(p.truth, p.unit));
        }
        s.push_str("</tr>");
    }
    s.push_str("</table>");
    let with_std: Vec<&ParameterRow> = r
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
    s.push_str("<p class=\"note\">Lengths in mm; nominal, estimate and truth angles in deg, deviations and σ of angles in mrad. Frame and marker rotations are relative to their start. The chart's bars: |deviation| beyond 2σ, or within.");
    if truth {
        s.push_str(" Truth: a simulation's equivalent truth, the value the same set takes fitted to noise-free readings of the true robot.");
    }
    s.push_str("</p></section>\n");
}

/// The singular values (index, value) with the threshold line; the first
/// `rank` of them are identifiable.
fn singular_value_chart(s: &mut String, rank: usize, sv: &[(f64, f64)]) {
    if sv.is_empty() {
        s.push_str("<p class=\"note\">no singular values in this report</p>");
    } else {
        let x = Axis::exact("index", 0.5, sv.len() as f64 + 0.5);
        // The axis spans the identifiable values (the largest `rank`) and
        // the threshold, down to a decade below it; smaller values, down to
        // rounding (1e-13), would squash them, and sit at its foot.
        let floor = SV_THRESHOLD / 10.0;
        let shown = sv
            .iter()
            .take(rank.max(1))
            .map(|p| p.1)
            .chain(sv.iter().map(|p| p.1).filter(|v| *v >= floor))
            .chain([SV_THRESHOLD, floor]);
        let y = Axis::fit(
            "singular value (σ units per expected size, log)",
            shown,
            false,
            true,
        );
        let below: Vec<f64> = sv.iter().map(|p| p.1).filter(|v| *v < y.lo).collect();
        let mut c = Chart::new(
            "Singular values of the scaled identification Jacobian",
            x,
            y,
        );
        c.hline(SV_THRESHOLD, COLOURS[0], "0.1 σ: identification threshold");
        c.line(sv, COLOURS[1], true);
        s.push_str(&c.render());
        let zeros = below.iter().filter(|v| **v <= 0.0).count();
        let small: Vec<f64> = below.iter().copied().filter(|v| *v > 0.0).collect();
        let mut foot = String::new();
        if !small.is_empty() {
            let least = small.iter().copied().fold(f64::INFINITY, f64::min);
            let _ = write!(
                foot,
                "; {} below the axis (down to {least:.1e}) drawn at its foot",
                small.len()
            );
        }
        if zeros > 0 {
            let _ = write!(foot, "; {zeros} exactly zero, not drawn on the log axis");
        }
        let _ = write!(
            s,
            "<p class=\"note\">Every unknown asked for, frozen ones included{foot}. Dashed: 0.1 σ, below which nothing is identified. The rank is decided on the pivots of the column-pivoted QR (a pivot above 10⁻⁶ of the largest and above 0.1 σ), not on these values: a singular value can be small while every pivot passes.</p>"
        );
    }
}

pub(super) fn identifiability(s: &mut String, r: &Report) {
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
    singular_value_chart(s, id.rank, &sv);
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

pub(super) fn cross_validation(s: &mut String, r: &Report) {
    s.push_str("<section id=\"cross-validation\"><h2>Cross-validation and model selection</h2>");
    let folds = r
        .validation
        .as_ref()
        .filter(|v| !v.fold_rms_after_m.is_empty());
    match folds {
        // Leave-one-out: each fold is one pose, which the validation chart
        // of the errors section already shows pose by pose.
        Some(v) if v.kind == robocal_common::ValidationKind::Loo => {
            let _ = write!(
                s,
                "<p class=\"note\">leave-one-out: each of the {} folds holds out one pose; the validation chart under “Error at every pose” shows each fold's held-out error</p>",
                v.fold_rms_after_m.len()
            );
        }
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
            let x = Axis::exact(&x_title, 0.5, n as f64 + 0.5);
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
                    escape(e.failure.as_deref().unwrap_or(""))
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
            escape(&p.mean),
            p.effective_parameters,
            p.log_evidence,
            if p.prior_dominated.is_empty() { "none".to_string() } else { escape(&p.prior_dominated.join(", ")) }
        );
    }
}

pub(super) fn compensation(s: &mut String, r: &Report) {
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
