//! The run's report: report.json (SI units) and the human summary (mm, mrad).

use std::path::Path;

use serde_json::{json, Value};

use robocal_solver::compensate::Target;
use robocal_solver::{MeasurementKind, Status};

use crate::run_cmd::{
    error_sets, ids_with, paper_check, stats, unidentified_details, Outcome, Run,
};

/// The true value of an unknown in a simulation (relative to the start frames).
pub fn truth_of(run: &Run, outcome: &Outcome, u: robocal_solver::Unknown) -> Option<f64> {
    let truth = robocal_solver::Estimate {
        model: outcome.truth.clone()?,
        frames: run.frames.clone(),
    };
    Some(truth.value(u, &outcome.fit.start))
}

fn frame_json(t: &nalgebra::Isometry3<f64>) -> Value {
    let f = robocal_model::XyzRpy::from_isometry(t);
    json!({"xyz": f.xyz, "rpy": f.rpy})
}

/// Pairs of identifiable unknowns whose estimates correlate with |ρ| > 0.95.
pub fn strong_correlations(run: &Run, outcome: &Outcome) -> Vec<(String, String, f64)> {
    let cal = &outcome.calibration;
    let ids = &cal.identifiability.identifiable;
    let c = &cal.covariance;
    let mut out = Vec::new();
    for a in 0..ids.len() {
        for b in a + 1..ids.len() {
            let rho = c[(a, b)] / (c[(a, a)] * c[(b, b)]).sqrt();
            if rho.abs() > 0.95 {
                out.push((
                    cal.params[ids[a]].id(&run.nominal),
                    cal.params[ids[b]].id(&run.nominal),
                    rho,
                ));
            }
        }
    }
    out
}

/// The held-out marker position RMS (m) the covariance predicts: per reading,
/// 3·σ̂_p² (a new measurement's noise, σ̂_p the noise estimated from the
/// residuals) plus trace(J Σ Jᵀ) (the estimate's uncertainty propagated to
/// the predicted position), averaged over the validation readings (the
/// fitted ones for cross-validation).
pub fn predicted_validation_rms(run: &Run, outcome: &Outcome) -> f64 {
    let cal = &outcome.calibration;
    let ids = &cal.identifiability.identifiable;
    let unknowns: Vec<robocal_solver::Unknown> = ids.iter().map(|&j| cal.params[j]).collect();
    let data: Vec<robocal_solver::Observation> =
        match (&run.validation, outcome.simulated_validation.is_empty()) {
            (Some(crate::run_cmd::Validation::File(_, obs)), _) => obs.clone(),
            (None, false) => outcome.simulated_validation.clone(),
            _ => outcome.batches.iter().flatten().cloned().collect(),
        };
    let setup = robocal_solver::MeasurementSetup {
        kind: robocal_solver::MeasurementKind::Position,
        noise: robocal_solver::Noise {
            position_m: 1.0,
            orientation_rad: 1.0,
        },
    };
    let lin = robocal_solver::problem::linearize(&cal.estimate, &setup, &data, &unknowns, None);
    let j = &lin.jacobian;
    let readings = j.nrows() / 3;
    if readings == 0 {
        return 0.0;
    }
    let propagated = (j * &cal.covariance * j.transpose()).trace() / readings as f64;
    let noise = cal.sigma_hat * run.setup.noise.position_m;
    let new_noise = if outcome.simulated_validation.is_empty() || run.validation.is_some() {
        3.0 * noise * noise
    } else {
        0.0
    };
    (new_noise + propagated).sqrt()
}

/// Overfitting: the calibrated validation error exceeds the frames-only
/// (before) one, or 1.5 × the RMS the covariance predicts. Returns the reasons.
pub fn overfitting(outcome: &Outcome) -> Vec<String> {
    let Some(v) = &outcome.validation else {
        return Vec::new();
    };
    let (before, after) = (stats(&v.before_m).0, stats(&v.after_m).0);
    let mut out = Vec::new();
    if after > before {
        out.push(format!(
            "validation RMS {:.4} mm after calibration is worse than {:.4} mm before",
            after * 1e3,
            before * 1e3
        ));
    }
    out.extend(above_prediction(outcome));
    out
}

/// The validation RMS above 1.5 × the covariance's prediction, if it is:
/// the calibration generalises worse than its own uncertainty allows.
pub fn above_prediction(outcome: &Outcome) -> Option<String> {
    let v = outcome.validation.as_ref()?;
    let after = stats(&v.after_m).0;
    let predicted = outcome.predicted_validation_m;
    (after > 1.5 * predicted).then(|| {
        format!(
            "validation RMS {:.4} mm exceeds 1.5 × the {:.4} mm the covariance predicts",
            after * 1e3,
            predicted * 1e3
        )
    })
}

/// Orientation RMS (rad) of the fitted readings before and after, for pose data.
pub fn orientation_rms(run: &Run, outcome: &Outcome) -> Option<(f64, f64)> {
    if run.setup.kind != MeasurementKind::Pose {
        return None;
    }
    let data: Vec<robocal_solver::Observation> =
        outcome.batches.iter().flatten().cloned().collect();
    let (b, a) = (&outcome.baseline, &outcome.calibration.estimate);
    let before = robocal_solver::measurement::orientation_errors(&b.model, &b.frames, &data);
    let after = robocal_solver::measurement::orientation_errors(&a.model, &a.frames, &data);
    Some((stats(&before).0, stats(&after).0))
}

/// report.json, SI units throughout.
pub fn report(run: &Run, outcome: &Outcome, urdf_out: Option<&Path>, problems: &[String]) -> Value {
    let cal = &outcome.calibration;
    let model = &run.nominal;
    let parameters: Vec<Value> = cal
        .params
        .iter()
        .enumerate()
        .map(|(j, &u)| {
            json!({
                "id": u.id(model),
                "unit": if u.is_angle() { "rad" } else { "m" },
                "nominal": cal.nominal[j],
                "estimate": cal.estimate()[j],
                "std": cal.std[j],
                "status": cal.status[j].as_str(),
                "truth": truth_of(run, outcome, u),
            })
        })
        .collect();
    let unidentified: Vec<Value> = cal
        .identifiability
        .unidentified
        .iter()
        .map(|u| {
            json!({
                "id": cal.params[u.index].id(model),
                "no_effect": u.no_effect,
                "trades_with": u.trades_with.iter().map(|&(i, k)| json!({"id": cal.params[i].id(model), "factor": k})).collect::<Vec<_>>(),
            })
        })
        .collect();
    let iterations: Vec<Value> = cal
        .iterations
        .iter()
        .map(|it| {
            json!({
                "batch": it.batch,
                "poses": it.poses,
                "step_norm": it.step_norm,
                "rms_m": it.rms_m,
                "max_m": it.max_m,
                "lambda": it.lambda,
                "estimates": cal.params.iter().zip(&it.estimates).map(|(&u, v)| (u.id(model), json!(v))).collect::<serde_json::Map<_, _>>(),
                "pose_errors_m": it.pose_errors_m,
            })
        })
        .collect();
    let [fit_before, fit_after] = error_sets(run, outcome);
    let orientation = orientation_rms(run, outcome);
    let (fb, fbm) = stats(&fit_before);
    let (fa, fam) = stats(&fit_after);
    let validation = outcome.validation.as_ref().map(|v| {
        let (vb, vbm) = stats(&v.before_m);
        let (va, vam) = stats(&v.after_m);
        json!({"kind": v.kind, "poses": v.before_m.len(), "rms_before_m": vb, "rms_after_m": va, "max_before_m": vbm, "max_after_m": vam, "chosen_per_fold": v.chosen})
    });
    let est = &cal.estimate;
    let frames = json!({
        "estimated": run.plan.known_frames.is_none(),
        "base_in_measurement_frame": frame_json(&est.frames.frame),
        "measurement_frame_in_base": frame_json(&est.frames.frame.inverse()),
        "markers_in_tip": est.frames.markers.iter().map(frame_json).collect::<Vec<_>>(),
        "marker_numbers": run.file_data.as_ref().map_or(vec![1], |d| d.markers.clone()),
    });
    // Noise level per coordinate estimated from the residuals: σ̂ times the declared σ.
    let noise_estimate = json!({
        "position_m": cal.sigma_hat * run.setup.noise.position_m,
        "orientation_rad": (run.setup.kind == MeasurementKind::Pose).then_some(cal.sigma_hat * run.setup.noise.orientation_rad),
    });
    let fitted: Vec<&robocal_solver::Observation> = outcome.batches.iter().flatten().collect();
    let down_weighted: Vec<Value> = cal
        .weights
        .iter()
        .enumerate()
        .filter(|(_, &w)| w < 0.99)
        .map(|(i, &w)| json!({"pose": i, "line": fitted.get(i).and_then(|o| o.line), "weight": w}))
        .collect();
    let selection = json!({
        "method": format!("{:?}", run.plan.selection),
        "chosen": outcome.fit.chosen,
        "scores": outcome.fit.scores,
    });
    let compensation: Vec<Value> = outcome
        .compensation
        .iter()
        .map(|c| {
            let mut v = json!({
                "target_m": c.target.position().as_slice(),
                "joint_correction_rad": c.correction,
                "error_before_m": c.before.0,
                "error_after_m": c.after.0,
                "identified_residual_m": c.residual_m,
            });
            if let Target::Pose(t) = c.target {
                let (r, p, y) = t.rotation.euler_angles();
                v["target_rpy_rad"] = json!([r, p, y]);
                v["orientation_error_before_rad"] = json!(c.before.1);
                v["orientation_error_after_rad"] = json!(c.after.1);
            }
            v
        })
        .collect();
    let names = model.joint_names();
    json!({
        "robot": run.chain.robot,
        "chain": {"base_link": run.chain.base_link, "tip_link": run.chain.tip_link, "joints": names},
        "measurement": {
            "type": match run.setup.kind { MeasurementKind::Position => "position", MeasurementKind::Pose => "pose" },
            "point_m": run.marker().translation.vector.as_slice(),
            "noise_position_m": run.setup.noise.position_m,
            "noise_orientation_rad": (run.setup.kind == MeasurementKind::Pose).then_some(run.setup.noise.orientation_rad),
            "source": "simulate",
            "batches": run.spec.batches,
            "poses_per_batch": run.spec.poses_per_batch,
            "seed": run.spec.seed,
        },
        "notes": run.notes,
        "parameters": parameters,
        "identifiability": {
            "rank": cal.identifiability.rank,
            "n_params": cal.params.len(),
            "condition_number": cal.identifiability.condition_number,
            "unidentifiable": ids_with(run, cal, Status::Unidentifiable),
            "weak": ids_with(run, cal, Status::Weak),
            "unidentifiable_details": unidentified,
            "scaling": {"length_m": run.options.expected.length_m, "angle_rad": run.options.expected.angle_rad},
            "rank_tolerance": run.options.rank_tolerance,
            "weak_ratio": run.options.weak_ratio,
        },
        "sigma_hat": cal.sigma_hat,
        "dof": cal.dof,
        "iterations": iterations,
        "paper_check": paper_check(run, cal).map(|c| json!({
            "tolerance_mm_mrad": c.tolerance,
            "steps_mm_mrad": c.steps,
            "last_batch_step_mm_mrad": c.last_batch_step,
            "first_iteration_below": c.first_below,
            "met": c.first_below.is_some(),
        })),
        "fit": {
            "poses": fit_before.len(),
            "rms_before_m": fb, "rms_after_m": fa, "max_before_m": fbm, "max_after_m": fam,
            "orientation_rms_before_rad": orientation.map(|o| o.0),
            "orientation_rms_after_rad": orientation.map(|o| o.1),
        },
        "validation": validation,
        "frames": frames,
        "noise_estimate": noise_estimate,
        "model_selection": selection,
        "uncertainty": {
            "noise_position_m": cal.sigma_hat * run.setup.noise.position_m,
            "correlations_above_0_95": strong_correlations(run, outcome).iter().map(|(a, b, r)| json!({"a": a, "b": b, "rho": r})).collect::<Vec<_>>(),
            "predicted_validation_rms_m": outcome.predicted_validation_m,
        },
        "overfitting": overfitting(outcome),
        "robust": {"loss": run.options.robust.map(|r| format!("{:?}", r.loss)), "down_weighted": down_weighted},
        "compensation_joints": outcome.compensation_joints.iter().map(|&i| names[i]).collect::<Vec<_>>(),
        "compensation": compensation,
        "termination": cal.termination.as_str(),
        "timing_file": TIMING_FILE,
        "quality": {"poor": !problems.is_empty(), "problems": problems},
        "calibrated_urdf": urdf_out.map(|p| p.display().to_string()),
    })
}

/// Name of the timing file written beside the report. Timings live outside
/// report.json so that the same configuration and seed give a byte-identical
/// report on every run and machine.
pub const TIMING_FILE: &str = "timing.json";

/// The timing file's contents: identification and whole-run wall time (s).
pub fn timing(outcome: &Outcome, total_s: f64) -> Value {
    json!({"identify_s": outcome.identify_s, "total_s": total_s})
}

fn mm(v: f64) -> String {
    format!("{:.4}", v * 1e3)
}

/// A parameter value in display units: (value, unit) with mm or mrad for deviations.
fn dev(p: robocal_solver::Unknown, v: f64) -> String {
    format!(
        "{:>10.4} {:<4}",
        v * 1e3,
        if p.is_angle() { "mrad" } else { "mm" }
    )
}

fn fb_len(outcome: &Outcome) -> usize {
    outcome
        .batches
        .iter()
        .flatten()
        .map(|o| o.readings.len())
        .sum()
}

/// The human summary printed by `robocal run`.
pub fn summary(run: &Run, outcome: &Outcome, written: &[&Path]) -> String {
    let cal = &outcome.calibration;
    let model = &run.nominal;
    let mut s = String::new();
    s += &format!(
        "robot '{}': {} → {}, {} moving joints; {} parameters to identify\n",
        run.chain.robot,
        run.chain.base_link,
        run.chain.tip_link,
        model.dof(),
        cal.params.len()
    );
    let p = run.marker().translation.vector;
    s += &format!(
        "measured: {} of ({}, {}, {}) mm on {}, noise σ = {} mm{} per axis\n",
        match run.setup.kind {
            MeasurementKind::Position => "position",
            MeasurementKind::Pose => "pose",
        },
        mm(p.x),
        mm(p.y),
        mm(p.z),
        run.chain.tip_link,
        mm(run.setup.noise.position_m),
        if run.setup.kind == MeasurementKind::Pose {
            format!(", {} mrad", mm(run.setup.noise.orientation_rad))
        } else {
            String::new()
        }
    );
    s += &format!(
        "simulated: {} batch(es) of {} poses (seed {}), fit {}\n",
        run.spec.batches,
        run.spec.poses_per_batch,
        run.spec.seed,
        match run.options.scheme {
            robocal_solver::Scheme::Cumulative => "cumulative",
            robocal_solver::Scheme::Newest => "newest batch only",
        }
    );
    for note in &run.notes {
        s += &format!("note: {note}\n");
    }
    s += "\niterations\n   #  batch  poses   scaled step   rms (mm)   max (mm)\n";
    for (k, it) in cal.iterations.iter().enumerate() {
        s += &format!(
            "{:>4}  {:>5}  {:>5}  {:>12.3e}  {:>9}  {:>9}\n",
            k + 1,
            it.batch.map_or("-".to_string(), |b| b.to_string()),
            it.poses,
            it.step_norm,
            mm(it.rms_m),
            mm(it.max_m)
        );
    }
    s += &format!(
        "termination: {} after {} iterations; σ̂ = {:.3} (residual RMS in units of the declared noise)\n",
        cal.termination.as_str(),
        cal.iterations.len(),
        cal.sigma_hat
    );
    if let Some(c) = paper_check(run, cal) {
        s += &format!(
            "paper's rule (step of the identifiable, non-weak parameters < {} mm or mrad): {}; step at the last batch {:.4}\n",
            c.tolerance,
            match c.first_below {
                Some(k) => format!("met at iteration {k}"),
                None => "never met".to_string(),
            },
            c.last_batch_step
        );
    }
    s += &format!(
        "\nidentifiability: rank {} of {}, condition number {:.1} (columns scaled by {} mm, {} mrad)\n",
        cal.identifiability.rank,
        cal.params.len(),
        cal.identifiability.condition_number,
        mm(run.options.expected.length_m),
        mm(run.options.expected.angle_rad)
    );
    let width = cal
        .params
        .iter()
        .map(|&q| q.id(model).chars().count())
        .max()
        .unwrap_or(10)
        .max(10);
    s += &format!(
        "  {:<width$}  {:<14}  {:>15}  {:>15}  {:>15}  {:>9}\n",
        "parameter", "status", "estimate-nom.", "std", "truth-nom.", "error/std"
    );
    for (j, &q) in cal.params.iter().enumerate() {
        let truth = truth_of(run, outcome, q).map(|t| t - cal.nominal[j]);
        let est = cal.estimate()[j] - cal.nominal[j];
        let z = match (cal.std[j], truth) {
            (Some(sd), Some(t)) => format!("{:.2}", (est - t) / sd),
            _ => "-".to_string(),
        };
        s += &format!(
            "  {:<width$}  {:<14}  {}  {}  {}  {:>9}\n",
            q.id(model),
            cal.status[j].as_str(),
            dev(q, est),
            cal.std[j].map_or(format!("{:>15}", "-"), |sd| dev(q, sd)),
            truth.map_or(format!("{:>15}", "-"), |t| dev(q, t)),
            z
        );
    }
    for d in unidentified_details(run, cal) {
        s += &format!("warning: unidentifiable, kept nominal: {d}\n");
    }
    let weak = ids_with(run, cal, Status::Weak);
    if !weak.is_empty() {
        s += &format!(
            "warning: weak (std > {} × expected size): {}\n",
            run.options.weak_ratio,
            weak.join(", ")
        );
    }
    let [fb, fa] = error_sets(run, outcome);
    let (fb, fbm) = stats(&fb);
    let (fa, fam) = stats(&fa);
    let before_label = if run.plan.known_frames.is_some() {
        "nominal"
    } else {
        "nominal geometry, frames fitted"
    };
    s += &format!(
        "\nfit ({} marker readings): RMS {} mm ({before_label}) → {} mm, max {} mm → {} mm\n",
        fb_len(outcome),
        mm(fb),
        mm(fa),
        mm(fbm),
        mm(fam)
    );
    if let Some((b, a)) = orientation_rms(run, outcome) {
        s += &format!("fit orientation: RMS {} mrad → {} mrad\n", mm(b), mm(a));
    }
    if let Some(v) = &outcome.validation {
        let (vb, vbm) = stats(&v.before_m);
        let (va, vam) = stats(&v.after_m);
        let what = match v.kind {
            "simulated" => "fresh poses, true robot",
            "loo" => "leave-one-out, every choice re-made per fold",
            "kfold" => "k-fold cross-validation",
            "holdout" => "held-out poses",
            _ => "validation file",
        };
        s += &format!(
            "validation ({} readings, {what}): RMS {} mm → {} mm, max {} mm → {} mm\n",
            v.before_m.len(),
            mm(vb),
            mm(va),
            mm(vbm),
            mm(vam)
        );
    }
    for (a, b, r) in strong_correlations(run, outcome) {
        s += &format!("correlated: {a} and {b}, ρ = {r:.3}\n");
    }
    s += &format!(
        "validation RMS the covariance predicts: {} mm\n",
        mm(outcome.predicted_validation_m)
    );
    for reason in overfitting(outcome) {
        s += &format!("warning: overfitting? {reason}\n");
    }
    s += &format!(
        "noise estimated from the residuals: {} mm per coordinate{}\n",
        mm(cal.sigma_hat * run.setup.noise.position_m),
        if run.setup.kind == MeasurementKind::Pose {
            format!(
                ", {} mrad",
                mm(cal.sigma_hat * run.setup.noise.orientation_rad)
            )
        } else {
            String::new()
        }
    );
    if !outcome.compensation.is_empty() {
        let names = model.joint_names();
        let joints: Vec<&str> = outcome
            .compensation_joints
            .iter()
            .map(|&i| names[i])
            .collect();
        s += &format!("\ncompensation through {}\n", joints.join(", "));
        for c in &outcome.compensation {
            let t = c.target.position();
            let corr: Vec<String> = outcome
                .compensation_joints
                .iter()
                .map(|&i| format!("{:.4}", c.correction[i] * 1e3))
                .collect();
            s += &format!(
                "  target ({}, {}, {}) mm: correction [{}] mrad (mm for prismatic); error on the true robot {} mm → {} mm\n",
                mm(t.x),
                mm(t.y),
                mm(t.z),
                corr.join(", "),
                mm(c.before.0),
                mm(c.after.0)
            );
        }
    }
    s += &format!("\ntiming: identification {:.3} s\n", outcome.identify_s);
    for w in written {
        s += &format!("wrote {}\n", w.display());
    }
    s
}
