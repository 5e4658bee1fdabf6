//! The human summary of a report (mm, mrad; SI in the report itself).
//! Rendered from the [`Report`] alone, so a report read back from
//! report.json prints the same summary.

use std::fmt::Write;

use robocal_common::text::mm;
use robocal_common::{Finding, FindingKind, ValidationKind};
use robocal_saved::records::{PoseReport, SourceReport};
use robocal_solver::calibrate::Candidate;
use robocal_solver::compensate::TargetFrame;
use robocal_solver::identify::components::NoiseKind;
use robocal_solver::Unit;

use crate::report::{Criterion, ParameterRow, Report, ScaleReport};

/// A deviation in display units: mm or mrad.
fn dev(unit: Unit, v: f64) -> String {
    let u = match unit {
        Unit::Metre => "mm",
        Unit::Radian => "mrad",
    };
    format!("{:>10.4} {u:<4}", v * 1e3)
}

/// Where a finding is shown: beside the parameters, beside the
/// validation, or with the run's description.
#[derive(PartialEq)]
enum Place {
    Parameters,
    Validation,
    Header,
}

fn place(f: &Finding) -> Place {
    match f.kind {
        FindingKind::Unidentifiable { .. }
        | FindingKind::Combined { .. }
        | FindingKind::Weak { .. } => Place::Parameters,
        ref k if k.is_overfitting() => Place::Validation,
        _ => Place::Header,
    }
}

/// Each finding of `r` shown at `at`, as `note: …` or `warning: …` by its
/// severity (a report without findings, of an earlier release: its notes).
fn findings_at(s: &mut String, r: &Report, at: Place) {
    let all = if r.findings.is_empty() {
        &r.notes
    } else {
        &r.findings
    };
    for f in all.iter().filter(|f| place(f) == at) {
        let _ = match at {
            Place::Validation => writeln!(s, "{}: overfitting? {}", f.severity, f.message),
            _ => writeln!(s, "{f}"),
        };
    }
}

/// The whole summary.
pub fn render(r: &Report) -> String {
    let mut s = String::new();
    header(&mut s, r);
    iterations(&mut s, r);
    parameters(&mut s, r);
    prior(&mut s, r);
    selection(&mut s, r);
    errors(&mut s, r);
    compensation(&mut s, r);
    // Table cells pad their units; no line ends in spaces.
    s.lines().map(|l| l.trim_end().to_string() + "\n").collect()
}

fn header(s: &mut String, r: &Report) {
    let _ = writeln!(
        s,
        "robot '{}': {} → {}, {} moving joints; {} parameters to identify",
        r.robot,
        r.chain.base_link,
        r.chain.tip_link,
        r.chain.joints.len(),
        r.parameters.len()
    );
    match &r.measurement.source {
        SourceReport::Simulate {
            seed,
            batches,
            poses_per_batch,
            fit,
            validation_poses,
            poses_file,
            ..
        } => {
            let at = poses_file
                .as_ref()
                .map(|f| format!(" at the configurations of {f}"))
                .unwrap_or_default();
            let _ = writeln!(
                s,
                "simulated: {batches} batch(es) of {poses_per_batch} poses{at} (seed {seed}), fit {}; {validation_poses} noise-free validation poses",
                fit.as_str()
            );
        }
        SourceReport::File {
            path,
            sha256,
            rows,
            markers,
        } => {
            let _ = writeln!(
                s,
                "measured: {rows} poses read from {path} (sha256 {}…), marker(s) {}",
                &sha256[..sha256.len().min(12)],
                markers
                    .iter()
                    .map(|m| m.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
    }
    let m = &r.measurement;
    let what = match m.point_m {
        Some(p) => format!(
            "{} of ({}, {}, {}) mm on {}, frames known",
            m.kind.as_str(),
            mm(p[0]),
            mm(p[1]),
            mm(p[2]),
            r.chain.tip_link
        ),
        None => format!(
            "{} of the markers on {}, measurement frame and marker offsets estimated",
            m.kind.as_str(),
            r.chain.tip_link
        ),
    };
    let orientation = m
        .noise_orientation_rad
        .map_or(String::new(), |o| format!(", {} mrad", mm(o)));
    let _ = writeln!(
        s,
        "measured quantity: {what}; noise σ = {} mm{orientation} per axis",
        mm(m.noise_position_m)
    );
    findings_at(s, r, Place::Header);
}

fn iterations(s: &mut String, r: &Report) {
    s.push_str("\niterations\n   #  batch  poses   scaled step   rms (mm)   max (mm)\n");
    for (k, it) in r.iterations.iter().enumerate() {
        let _ = writeln!(
            s,
            "{:>4}  {:>5}  {:>5}  {:>12.3e}  {:>9}  {:>9}",
            k + 1,
            it.batch.map_or("-".to_string(), |b| b.to_string()),
            it.poses,
            it.step_norm,
            mm(it.rms_m),
            mm(it.max_m)
        );
    }
    let kinds = &r.noise_estimate.kinds;
    let sigma = if kinds.len() > 1 {
        // Each kind with its own σ̂ and degrees of freedom.
        let each: Vec<String> = kinds
            .iter()
            .map(|k| {
                format!(
                    "{} {} ({:.1} degrees of freedom)",
                    k.kind.as_str(),
                    k.ratio.map_or("-".to_string(), |v| format!("{v:.3}")),
                    k.residual_dof
                )
            })
            .collect();
        format!(
            "σ̂ per kind = {} (residual RMS in units of each kind's declared noise)",
            each.join(", ")
        )
    } else {
        format!(
            "σ̂ = {} (residual RMS in units of the declared noise; {} residual degrees of freedom)",
            r.sigma_hat.map_or("-".to_string(), |v| format!("{v:.3}")),
            r.residual_dof
        )
    };
    let _ = writeln!(
        s,
        "termination: {} after {} iterations; {sigma}",
        r.termination.as_str(),
        r.iterations.len(),
    );
    if let Some(c) = &r.paper_check {
        let _ = writeln!(
            s,
            "paper's rule (step of the identifiable parameters < {} mm or mrad): {}; step at the last batch {:.4} mm or mrad (the largest of either)",
            c.tolerance_mm_mrad,
            match c.first_iteration_below {
                Some(k) => format!("met at iteration {k}"),
                None => "never met".to_string(),
            },
            c.last_batch_step_mm_mrad
        );
    }
}

/// The truth column's value and error/std of one parameter.
fn truth_cells(p: &ParameterRow) -> (String, String) {
    let t = p
        .truth
        .map_or(format!("{:>15}", "-"), |t| dev(p.unit, t - p.nominal));
    let z = match (p.std, p.truth) {
        (Some(sd), Some(t)) => format!("{:.2}", (p.estimate - t) / sd),
        _ => "-".to_string(),
    };
    (t, z)
}

fn parameters(s: &mut String, r: &Report) {
    let id = &r.identifiability;
    let _ = writeln!(
        s,
        "\nidentifiability: rank {} of {}, condition number {} (columns scaled by {} mm, {} mrad)",
        id.rank,
        id.n_params,
        id.condition_number
            .map_or("-".to_string(), |c| format!("{c:.1}")),
        mm(id.scaling.length_m),
        mm(id.scaling.angle_rad)
    );
    let width = r
        .parameters
        .iter()
        .map(|p| p.id.chars().count())
        .max()
        .unwrap_or(10)
        .max(10);
    // Only simulations have a truth to compare with.
    let simulated = r.parameters.iter().any(|p| p.truth.is_some());
    let truth_head = if simulated {
        format!("  {:>15}  {:>9}", "truth-nom.", "error/std")
    } else {
        String::new()
    };
    // MAP runs: the prior σ beside the posterior's.
    let prior = r.parameters.iter().any(|p| p.prior_std.is_some());
    let prior_head = if prior {
        format!("  {:>15}", "prior std")
    } else {
        String::new()
    };
    let _ = writeln!(
        s,
        "  {:<width$}  {:<14}  {:>15}  {:>15}{prior_head}{truth_head}",
        "parameter", "status", "estimate-nom.", "std"
    );
    for p in &r.parameters {
        let truth = if simulated {
            let (t, z) = truth_cells(p);
            format!("  {t}  {z:>9}")
        } else {
            String::new()
        };
        let prior_cell = if prior {
            let cell = p
                .prior_std
                .map_or(format!("{:>15}", "-"), |sd| dev(p.unit, sd));
            format!("  {cell}")
        } else {
            String::new()
        };
        let _ = writeln!(
            s,
            "  {:<width$}  {:<14}  {}  {}{prior_cell}{truth}",
            p.id,
            p.status.as_str(),
            dev(p.unit, p.estimate - p.nominal),
            p.std.map_or(format!("{:>15}", "-"), |sd| dev(p.unit, sd)),
        );
    }
    if simulated {
        s.push_str("  (truth: for estimated parameters the equivalent truth, what the same set reaches on noise-free readings of the true robot at the same poses; for the others the true value)\n");
    }
    findings_at(s, r, Place::Parameters);
}

fn prior(s: &mut String, r: &Report) {
    let Some(p) = &r.prior else { return };
    let sizes = &r.identifiability.scaling;
    let scale = |v: Option<f64>, unit: Unit, empirical: bool| {
        v.map_or("unpenalised".to_string(), |v| {
            let size = match unit {
                Unit::Metre => sizes.length_m,
                Unit::Radian => sizes.angle_rad,
            };
            // The empirical scale's floor: the data show no deviation of the kind.
            let how = match (empirical, v <= 1.000_001e-3 * size) {
                (true, true) => "empirical, at its floor of 0.001 × the expected size: the data show no deviation of this kind",
                (true, false) => "empirical",
                _ => "declared",
            };
            format!("{} ({how})", dev(unit, v).trim())
        })
    };
    let _ = writeln!(
        s,
        "\nprior ({}): σ of lengths {}, of angles {}; mean {}; effective number of parameters {:.1}; ln evidence {:.2}",
        if p.empirical { "MAP, empirical Bayes" } else { "MAP, declared" },
        scale(p.length_m, Unit::Metre, p.length_empirical),
        scale(p.angle_rad, Unit::Radian, p.angle_empirical),
        p.mean,
        p.effective_parameters,
        p.log_evidence
    );
    if !p.prior_dominated.is_empty() {
        let _ = writeln!(
            s,
            "prior-dominated (posterior σ > 0.9 × prior σ: the data added little, the estimate is mostly the prior's): {}",
            p.prior_dominated.join(", ")
        );
    }
}

fn evidence(s: &mut String, r: &Report) {
    let m = &r.model_selection;
    let chosen = m.evidence.iter().find(|e| e.chosen);
    let _ = writeln!(
        s,
        "\nmodel selection (evidence, scores: ln evidence + ln model prior, higher is better): {} chosen, {} robot parameter(s)",
        chosen.map_or("none", |e| e.candidate.as_str()),
        m.chosen_parameters
    );
    for e in &m.evidence {
        let what = match e.candidate {
            Candidate::FramesOnly if r.frames.estimated => "frames only".to_string(),
            Candidate::FramesOnly => "nominal".to_string(),
            Candidate::Sparse => format!("sparse (BIC forward, {} parameters)", e.parameters),
            Candidate::Prior => {
                format!("complete under the prior ({} parameters)", e.parameters)
            }
            Candidate::LeastSquares => {
                format!("complete least squares ({} parameters)", e.parameters)
            }
        };
        let line = match (e.log_evidence, e.score) {
            (Some(l), Some(score)) => format!(
                "ln evidence {l:.2}, ln model prior {:.2}, score {score:.2}, effective parameters {:.1}",
                e.log_model_prior,
                e.effective_parameters.unwrap_or(0.0)
            ),
            _ => format!("failed ({})", e.failure.as_deref().unwrap_or("no score")),
        };
        let mark = if e.chosen { " (chosen)" } else { "" };
        let _ = writeln!(s, "  {what}: {line}{mark}");
    }
}

fn selection(s: &mut String, r: &Report) {
    let m = &r.model_selection;
    if !m.evidence.is_empty() {
        evidence(s, r);
    }
    if m.steps.is_empty() {
        return;
    }
    let list: Vec<String> = m
        .steps
        .iter()
        .map(|st| {
            let what = if st.added.is_empty() && r.frames.estimated {
                "frames only".to_string()
            } else if st.added.is_empty() {
                "nominal".to_string()
            } else {
                format!("+ {}", st.added.join(", "))
            };
            let failed = || format!("failed ({})", st.failure.as_deref().unwrap_or("no score"));
            let score = st.score.map_or_else(failed, |v| match m.criterion {
                Some(Criterion::CvRmsM) => format!("{} mm", mm(v)),
                _ => format!("{v:.2}"),
            });
            let kept = if st.in_model { "" } else { " (not kept)" };
            format!("  {what}: {score}{kept}\n")
        })
        .collect();
    let criterion = match m.criterion {
        Some(Criterion::CvRmsM) => "cross-validated RMS",
        _ => "BIC",
    };
    if m.evidence.is_empty() {
        let _ = write!(
            s,
            "\nmodel selection ({}, scores: {criterion}, lower is better): {} robot parameter(s) kept\n{}",
            m.method.as_str(),
            m.chosen_parameters,
            list.concat()
        );
    } else {
        let _ = write!(
            s,
            "the sparse candidate's forward path (scores: BIC, lower is better):\n{}",
            list.concat()
        );
    }
}

fn errors(s: &mut String, r: &Report) {
    let f = &r.fit;
    let _ = writeln!(
        s,
        "\nfit ({} marker readings): RMS {} mm ({}) → {} mm, max {} mm → {} mm",
        f.readings,
        mm(f.rms_before_m),
        f.before,
        mm(f.rms_after_m),
        mm(f.max_before_m),
        mm(f.max_after_m)
    );
    if let (Some(b), Some(a)) = (f.orientation_rms_before_rad, f.orientation_rms_after_rad) {
        let _ = writeln!(s, "fit orientation: RMS {} mrad → {} mrad", mm(b), mm(a));
    }
    if let Some(v) = &r.validation {
        let what = match v.kind {
            ValidationKind::Simulated => "fresh poses, true robot".to_string(),
            ValidationKind::Loo => "leave-one-out, every choice re-made per fold".to_string(),
            ValidationKind::Kfold => "k-fold cross-validation".to_string(),
            ValidationKind::Holdout => "held-out poses".to_string(),
            ValidationKind::File if v.reregistered.is_some() => format!(
                "validation file, its frames re-registered on its own poses: {} folds, each predicted through frames fitted to the others",
                v.poses.min(robocal_solver::calibrate::reregister::REREGISTER_FOLDS)
            ),
            ValidationKind::File => "validation file".to_string(),
        };
        let _ = writeln!(
            s,
            "validation ({} readings, {what}): RMS {} mm → {} mm, max {} mm → {} mm",
            v.readings,
            mm(v.rms_before_m),
            mm(v.rms_after_m),
            mm(v.max_before_m),
            mm(v.max_after_m)
        );
        if let (Some(rb), Some(ra), Some(mb), Some(ma)) = (
            v.orientation_rms_before_rad,
            v.orientation_rms_after_rad,
            v.orientation_max_before_rad,
            v.orientation_max_after_rad,
        ) {
            let _ = writeln!(
                s,
                "validation orientation: RMS {} mrad → {} mrad, max {} mrad → {} mrad",
                mm(rb),
                mm(ra),
                mm(mb),
                mm(ma)
            );
        }
        if !v.candidate_per_fold.is_empty() {
            let n = v.candidate_per_fold.len();
            let counts: Vec<String> = ["frames_only", "sparse", "prior"]
                .iter()
                .map(|w| {
                    let k = v
                        .candidate_per_fold
                        .iter()
                        .filter(|c| c.as_str() == *w)
                        .count();
                    format!("{w} in {k}")
                })
                .collect();
            let _ = writeln!(s, "evidence per fold: {} of {n} folds", counts.join(", "));
        }
    }
    for c in &r.uncertainty.correlations_above_0_95 {
        let _ = writeln!(s, "correlated: {} and {}, ρ = {:.3}", c.a, c.b, c.rho);
    }
    if let Some(p) = r.uncertainty.predicted_validation_rms_m {
        let declared = r
            .uncertainty
            .predicted_validation_rms_declared_m
            .map(|d| format!(" ({} mm at the declared noise)", mm(d)))
            .unwrap_or_default();
        let note = match &r.validation {
            Some(v) if v.reregistered.is_some() => "; without the re-registered frames' own error, so not compared with the validation above",
            _ => "",
        };
        let _ = writeln!(
            s,
            "validation RMS the covariance predicts: {} mm{declared}{note}",
            mm(p)
        );
    }
    if let Some(o) = r.uncertainty.predicted_validation_orientation_rms_rad {
        let _ = writeln!(
            s,
            "validation orientation RMS the covariance predicts: {} mrad",
            mm(o)
        );
    }
    findings_at(s, r, Place::Validation);
    robust(s, r);
    physical_frames(s, r);
    noise_levels(s, r);
}

/// Each measured kind's noise from its residuals, beside its declared value.
fn noise_levels(s: &mut String, r: &Report) {
    let levels: Vec<String> = r
        .noise_estimate
        .kinds
        .iter()
        .filter_map(|k| {
            let (estimated, ratio) = (k.estimated?, k.ratio?);
            let (what, unit) = match k.kind {
                NoiseKind::Position => ("mm per coordinate", "mm"),
                NoiseKind::Orientation => ("mrad per axis", "mrad"),
            };
            Some(format!(
                "{} {} {what} (declared {} {unit}, ×{ratio:.3}, {:.1} degrees of freedom)",
                k.kind.as_str(),
                mm(estimated),
                mm(k.declared),
                k.residual_dof
            ))
        })
        .collect();
    if !levels.is_empty() {
        let _ = writeln!(
            s,
            "noise estimated from the residuals: {}",
            levels.join("; ")
        );
    }
}

/// The physical frames, when identified `base.*`/`tool.*` parameters make
/// them differ from the parametrisation's frame and marker values.
fn physical_frames(s: &mut String, r: &Report) {
    let f = &r.frames;
    let differs = |a: &PoseReport, b: &PoseReport| {
        a.xyz_m
            .iter()
            .zip(&b.xyz_m)
            .any(|(x, y)| (x - y).abs() > 1e-9)
            || a.rpy_rad
                .iter()
                .zip(&b.rpy_rad)
                .any(|(x, y)| (x - y).abs() > 1e-9)
    };
    let pose = |p: &PoseReport| {
        format!(
            "xyz ({:.3}, {:.3}, {:.3}) mm, rpy ({:.3}, {:.3}, {:.3}) mrad",
            p.xyz_m[0] * 1e3,
            p.xyz_m[1] * 1e3,
            p.xyz_m[2] * 1e3,
            p.rpy_rad[0] * 1e3,
            p.rpy_rad[1] * 1e3,
            p.rpy_rad[2] * 1e3
        )
    };
    if let Some(b) = &f.physical_base_in_measurement_frame {
        if differs(b, &f.base_in_measurement_frame) {
            let _ = writeln!(
                s,
                "base link in the measurement frame, physical (frame and base.* composed): {}",
                pose(b)
            );
        }
    }
    for (k, (m, drawn)) in f
        .physical_markers_in_tip
        .iter()
        .zip(&f.markers_in_tip)
        .enumerate()
    {
        if differs(m, drawn) {
            let number = f.marker_numbers.get(k).copied().unwrap_or(k + 1);
            let d = (m.xyz_m.iter().map(|v| v * v).sum::<f64>()).sqrt();
            let _ = writeln!(
                s,
                "marker {number} on the drawn tip link, physical (tool.* and offset composed): {}, {:.3} mm from its origin",
                pose(m),
                d * 1e3
            );
        }
    }
}

fn robust(s: &mut String, r: &Report) {
    let rb = &r.robust;
    let Some(loss) = rb.loss else {
        return;
    };
    let scale = match &rb.scale {
        Some(ScaleReport::MedianMultiple { factor }) => {
            format!("{factor} × the median pose's RMS residual")
        }
        Some(ScaleReport::Absolute { scale_m }) => format!("{} mm", mm(*scale_m)),
        None => "-".into(),
    };
    let poses: Vec<String> = rb
        .down_weighted
        .iter()
        .map(|d| match d.line {
            Some(l) => format!("{} (line {l}, weight {:.2})", d.pose, d.weight),
            None => format!("{} (weight {:.2})", d.pose, d.weight),
        })
        .collect();
    let _ = writeln!(
        s,
        "robust loss {} (scale {scale}): {} pose(s) down-weighted{}",
        loss.as_str(),
        poses.len(),
        if poses.is_empty() {
            String::new()
        } else {
            format!(": {}", poses.join(", "))
        }
    );
}

fn compensation(s: &mut String, r: &Report) {
    let Some(c) = &r.compensation else {
        return;
    };
    let frame = match c.frame {
        TargetFrame::Base => "targets in the base link frame",
        TargetFrame::Measurement => {
            "targets in the measurement frame (the base link's placement is estimated with it)"
        }
    };
    let _ = writeln!(
        s,
        "\ncompensation of marker {} through {}; {frame}",
        c.marker,
        c.moved.join(", ")
    );
    let simulated = c.targets.iter().any(|t| t.true_error_after_m.is_some());
    let _ = writeln!(
        s,
        "  figures: the error the identified model predicts at the corrected joints ± its 1σ uncertainty from the parameter covariance{}",
        if simulated {
            "; the true robot's error before → after (simulation)"
        } else {
            " (no true robot: measured data)"
        }
    );
    for t in &c.targets {
        let corr: Vec<String> = c
            .joints
            .iter()
            .zip(&t.joint_correction)
            .filter(|(j, _)| c.moved.contains(&j.name))
            .map(|(j, v)| match j.unit {
                Unit::Radian => format!("{:.4} mrad", v * 1e3),
                Unit::Metre => format!("{:.4} mm", v * 1e3),
            })
            .collect();
        let turn = |b: Option<f64>, a: Option<f64>| match (b, a) {
            (Some(b), Some(a)) => format!(", {} mrad → {} mrad", mm(b), mm(a)),
            _ => String::new(),
        };
        let truth = match (t.true_error_before_m, t.true_error_after_m) {
            (Some(b), Some(a)) => format!(
                "; true robot {} mm → {} mm{}",
                mm(b),
                mm(a),
                turn(
                    t.true_orientation_error_before_rad,
                    t.true_orientation_error_after_rad
                )
            ),
            _ => String::new(),
        };
        let sigma = t.uncertainty_m.map_or(
            " (no uncertainty: the fit has no redundancy)".to_string(),
            |u| format!(" ± {} mm", mm(u)),
        ) + &t
            .orientation_uncertainty_rad
            .map_or(String::new(), |u| format!(", ± {} mrad", mm(u)));
        let _ = writeln!(
            s,
            "  target ({}, {}, {}) mm{}: correction [{}]; predicted {} mm{sigma}{truth}",
            mm(t.target_m[0]),
            mm(t.target_m[1]),
            mm(t.target_m[2]),
            t.target_rpy_rad.map_or(String::new(), |r| format!(
                ", rpy ({:.4}, {:.4}, {:.4}) deg",
                r[0].to_degrees() + 0.0,
                r[1].to_degrees() + 0.0,
                r[2].to_degrees() + 0.0
            )),
            corr.join(", "),
            mm(t.predicted_error_m),
        );
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use super::*;
    use crate::fixture::{puma_tool, ur10};

    fn report() -> Report {
        let (setup, judged) = puma_tool();
        Report::new(setup, judged)
    }

    /// The line of `text` holding `needle`, by number.
    fn line_of(text: &str, needle: &str) -> usize {
        text.lines()
            .position(|l| l.contains(needle))
            .unwrap_or_else(|| panic!("no {needle:?} in\n{text}"))
    }

    #[test]
    fn parameter_rows_are_in_mm_and_mrad() {
        let r = report();
        let text = render(&r);
        for p in &r.parameters {
            let line = text
                .lines()
                .find(|l| l.split_whitespace().next() == Some(p.id.as_str()))
                .unwrap_or_else(|| panic!("no row of {}", p.id));
            let cells: Vec<&str> = line.split_whitespace().collect();
            assert_eq!(cells[1], p.status.as_str(), "{line}");
            let shown: f64 = cells[2].parse().unwrap();
            assert!(
                (shown - (p.estimate - p.nominal) * 1e3).abs() <= 5e-5,
                "{line}"
            );
            let unit = if p.unit == Unit::Metre { "mm" } else { "mrad" };
            assert_eq!(cells[3], unit, "{line}");
            let sd: f64 = cells[4].parse().unwrap();
            assert!((sd - p.std.unwrap() * 1e3).abs() <= 5e-5, "{line}");
        }
    }

    #[test]
    fn findings_are_shown_where_their_kind_belongs() {
        let mut r = report();
        let header = Finding::from(FindingKind::PointUnused);
        let weak = Finding::from(FindingKind::Weak {
            ids: vec!["joint_3.theta".into()],
            weak_ratio: 0.1,
        });
        let above = Finding::from(FindingKind::AbovePrediction {
            validation_rms_m: 2e-5,
            predicted_rms_m: 1e-5,
        });
        r.findings = vec![above.clone(), weak.clone(), header.clone()];
        let text = render(&r);
        let (iterations, identifiability, fit) = (
            line_of(&text, "iterations"),
            line_of(&text, "identifiability: rank"),
            line_of(&text, "fit ("),
        );
        let at = line_of(&text, &header.to_string());
        assert!(at < iterations, "{text}");
        let at = line_of(&text, &weak.to_string());
        assert!(identifiability < at && at < fit, "{text}");
        let overfitting = format!("{}: overfitting? {}", above.severity, above.message);
        assert!(line_of(&text, &overfitting) > fit, "{text}");
        // Each once.
        for f in [&header, &weak] {
            assert_eq!(text.matches(&f.to_string()).count(), 1, "{text}");
        }
    }

    #[test]
    fn an_earlier_reports_notes_stand_in_for_its_findings() {
        let mut r = report();
        let note = Finding::from(FindingKind::PointUnused);
        r.findings.clear();
        r.notes = vec![note.clone()];
        assert_eq!(render(&r).matches(&note.to_string()).count(), 1);
    }

    #[test]
    fn a_report_read_back_renders_the_same_and_no_line_ends_in_spaces() {
        for (setup, judged) in [puma_tool(), ur10()] {
            let r = Report::new(setup, judged);
            let text = render(&r);
            let back: Report = serde_json::from_str(&r.to_json()).unwrap();
            assert_eq!(render(&back), text);
            assert!(text.lines().all(|l| l == l.trim_end()), "{text}");
            assert!(text.ends_with('\n'));
        }
        // Measured data say where they come from, with the file's hash.
        let (setup, judged) = ur10();
        let text = render(&Report::new(setup, judged));
        assert!(text.contains("measured: 23 poses read from"), "{text}");
        assert!(
            text.contains("measurement frame and marker offsets estimated"),
            "{text}"
        );
    }
}
