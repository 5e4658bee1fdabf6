//! The plan's summary for a terminal (mm, mrad; SI in plan.json).

use robocal_common::text::mm_or_dash as mm;

use super::plan_report::{CandidateSource, PlanReport};

/// The summary's table: the plan beside the random sets' median.
fn comparison(s: &mut String, r: &PlanReport) {
    use std::fmt::Write;
    let _ = writeln!(
        s,
        "{:<34}{:>14}{:>22}",
        "",
        "planned",
        format!("random (median of {})", r.random_sets)
    );
    let row = |s: &mut String, name: &str, a: String, b: String| {
        let _ = writeln!(s, "{name:<34}{a:>14}{b:>22}");
    };
    let opt = |v: Option<f64>| v.map_or("singular".into(), |v| format!("{v:.2}"));
    let (p, q) = (&r.planned, &r.random_median);
    row(
        s,
        "predicted validation RMS, mm (3-D)",
        mm(p.predicted_validation_rms_m),
        mm(q.predicted_validation_rms_m),
    );
    row(
        s,
        "D-criterion (ln det)",
        opt(p.d_criterion),
        opt(q.d_criterion),
    );
    row(s, "rank", p.rank.to_string(), q.rank.to_string());
    for (name, a, b) in [
        ("O1 (Borm-Menq)", p.o1, q.o1),
        ("O2 (1/condition)", p.o2, q.o2),
        ("O3 (min singular value)", p.o3, q.o3),
        ("O4 (noise amplification)", p.o4, q.o4),
        ("O5 (Sun-Hollerbach)", p.o5, q.o5),
    ] {
        row(s, name, format!("{a:.4e}"), format!("{b:.4e}"));
    }
    let _ = writeln!(
        s,
        "(the predicted RMS is of the marker positions on fresh random poses of the working range, model error alone, at the declared noise; ln det and O1–O5 are dimensionless: the Jacobian in units of the noise σ per expected deviation size)"
    );
}

/// The summary's head: what was planned from which candidates, and what
/// they identify.
fn head(s: &mut String, r: &PlanReport) {
    use std::fmt::Write;
    let _ = writeln!(
        s,
        "plan for {} ({} measurements, {} unknowns{}): {} poses from {} feasible candidates ({})",
        r.robot,
        r.measurement.as_str(),
        r.unknowns,
        if r.frames_estimated {
            ", frames estimated"
        } else {
            ""
        },
        r.poses,
        r.candidates.feasible,
        match r.candidates.source {
            CandidateSource::Random => format!(
                "drawn within the joint limits until as many satisfied the constraints: {} drawn",
                r.candidates.offered
            ),
            CandidateSource::File => format!(
                "{} rows of {}",
                r.candidates.offered,
                r.candidates.file.as_deref().unwrap_or("plan.candidates")
            ),
        }
    );
    if let Some(p) = &r.prior {
        let scale = |v: Option<f64>, unit: &str| {
            v.map_or("unpenalised".to_string(), |v| {
                format!("σ {:.4} {unit}", v * 1e3)
            })
        };
        let _ = writeln!(
            s,
            "planned for the posterior under parameters.prior (lengths {}, angles {}{}{}): the prior's information added to the poses'",
            scale(p.length_m, "mm"),
            scale(p.angle_rad, "mrad"),
            if p.empirical {
                "; empirical scales taken at the expected sizes"
            } else {
                ""
            },
            if p.own_sigmas > 0 {
                format!("; {} parameters with their own σ", p.own_sigmas)
            } else {
                String::new()
            }
        );
    }
    let rej = &r.candidates.rejected;
    if rej.total() > 0 {
        let _ = writeln!(
            s,
            "rejected candidates: joint margin {}, working volume {}, floor {}, keep-out {}, singularity {}",
            rej.joint_margin, rej.volume, rej.floor, rej.keep_out, rej.singular
        );
    }
    let _ = writeln!(
        s,
        "identifiable: {} of {} unknowns",
        r.identifiable.len(),
        r.unknowns
    );
    for u in &r.unidentifiable {
        let with: Vec<String> = u
            .trades_with
            .iter()
            .map(|t| match t.factor_unit {
                "1" => format!("{:+.3}·{}", t.factor, t.id),
                unit => format!("{:+.3} {unit}·{}", t.factor, t.id),
            })
            .collect();
        let _ = writeln!(
            s,
            "  not identifiable: {}{}",
            u.id,
            if u.no_effect {
                " (no effect on the measurements)".to_string()
            } else {
                format!(" (trades with {})", with.join(" "))
            }
        );
    }
}

/// The plan's summary for a terminal (mm, mrad).
pub fn summary(r: &PlanReport) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    head(&mut s, r);
    comparison(&mut s, r);
    for f in &r.findings {
        let _ = writeln!(s, "{f}");
    }
    match r.random_poses_matching {
        _ if r.planned.predicted_validation_rms_m.is_none() => {
            let _ = writeln!(
                s,
                "the planned set is singular: it cannot identify every identifiable unknown; plan more poses"
            );
        }
        Some(n) => {
            let _ = writeln!(
                s,
                "random poses needed for the same predicted RMS: {n} ({:.2}× the plan)",
                n as f64 / r.poses.max(1) as f64
            );
        }
        None => {
            let _ = writeln!(
                s,
                "random poses needed for the same predicted RMS: more than the {} candidates",
                r.candidates.feasible
            );
        }
    }
    if let Some(t) = &r.target {
        let _ = writeln!(
            s,
            "target {} mm: {}",
            mm(Some(t.rms_m)),
            if t.met {
                format!("met with {} poses (the fewest)", r.poses)
            } else {
                format!("not met even with {} poses", r.poses)
            }
        );
    }
    let _ = writeln!(
        s,
        "predicted σ at the declared noise, planned / random median:"
    );
    for p in &r.parameters {
        let unit = if p.unit == "rad" { "mrad" } else { "mm" };
        let _ = writeln!(
            s,
            "  {:<22}{:>12} {unit:<4}{:>12} {unit}",
            p.id,
            mm(p.sigma_planned),
            mm(p.sigma_random_median)
        );
    }
    let _ = writeln!(s, "caution: {}", r.caution);
    s
}
