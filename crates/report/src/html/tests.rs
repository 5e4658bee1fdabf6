//! The page's tests: the same bytes from memory and from files, numbers
//! against second formulas, and the scales its charts draw.

use super::*;
use crate::residuals::parse;
use robocal_config::{ConfigFile, Setup};
use robocal_run::Judged;
use robocal_solver::Silent;

/// A configuration file's set-up, run, and report.
struct Run {
    setup: Setup,
    judged: Judged,
    report: Report,
}

fn calibrate(path: &std::path::Path) -> Run {
    let setup = Setup::new(ConfigFile::read(path).unwrap()).unwrap();
    let judged = robocal_run::run(&setup, &Silent).unwrap();
    let report = Report::new(&setup, &judged);
    Run {
        setup,
        judged,
        report,
    }
}

/// The page of the PUMA run, from its report and from its residuals
/// read back from CSV: equal, complete, without any address.
#[test]
fn the_page_is_the_same_from_memory_and_from_files() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/puma.yaml");
    let run = calibrate(&path);
    let rows = crate::residuals::rows(&run.setup, &run.judged.outcome);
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
fn puma_run(name: &str, simulate: &str, rest: &str) -> Run {
    puma_run_with(name, "[joints.theta, joints.a]", simulate, rest)
}

/// The same with the parameters `identify` (a YAML list).
fn puma_run_with(name: &str, identify: &str, simulate: &str, rest: &str) -> Run {
    let dir = std::env::temp_dir().join(format!("robocal-html-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/puma560.urdf");
    let text = format!(
        "robot: {{urdf: {}}}\nparameters: {{identify: {identify}}}\nmeasurements:\n  type: position\n  point: 50 0 100 mm\n  noise: {{position: 0.01 mm}}\n  source:\n    simulate: {{{simulate}}}\n{rest}\n",
        urdf.display()
    );
    let path = dir.join(format!("{name}.yaml"));
    std::fs::write(&path, text).unwrap();
    let run = calibrate(&path);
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
    let rows = crate::residuals::rows(&run.setup, &run.judged.outcome);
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
        &crate::residuals::rows(&run.setup, &run.judged.outcome),
    );
    let errors =
        &page[page.find("id=\"errors\"").unwrap()..page.find("id=\"distribution\"").unwrap()];
    assert_eq!(errors.matches("<path d=").count(), marked);
    assert!(errors.contains("down-weighted"));
}

/// The `<svg>` element whose title is `title`.
fn chart<'a>(page: &'a str, title: &str) -> &'a str {
    let at = page
        .find(&format!("<title>{title}"))
        .unwrap_or_else(|| panic!("no chart titled {title}"));
    let start = page[..at].rfind("<svg").unwrap();
    let end = at + page[at..].find("</svg>").unwrap() + "</svg>".len();
    &page[start..end]
}

/// The numbers of attribute `name` of the first element that has it.
fn attribute(svg: &str, name: &str) -> Vec<f64> {
    let key = format!(" {name}=\"");
    let at = svg
        .find(&key)
        .unwrap_or_else(|| panic!("no {name} in {svg}"))
        + key.len();
    let end = at + svg[at..].find('"').unwrap();
    svg[at..end]
        .split_whitespace()
        .map(|v| v.parse().unwrap())
        .collect()
}

/// The x pixel of each element marked `class="{class}"` (lines' x1).
fn xs_of(svg: &str, class: &str) -> Vec<f64> {
    svg.match_indices(&format!("class=\"{class}\""))
        .map(|(i, _)| attribute(&svg[i..], "x1")[0])
        .collect()
}

/// A PUMA run asked for every joint parameter and the base: base.z and
/// joint_1.d move the point alike, so one singular value is at rounding
/// level (1e-13); 1 mm deviations under 0.01 mm noise put the identified
/// parameters hundreds of σ from nominal, the weak ones near 1 σ. The
/// charts must span what matters.
#[test]
fn the_charts_draw_scales_that_show_what_matters() {
    let run = puma_run_with(
        "scales",
        "[joints, base]",
        "seed: 2, poses: 40, random: {length: 1 mm, angle: 1 mrad}",
        "",
    );
    let rows = crate::residuals::rows(&run.setup, &run.judged.outcome);
    let page = render(&run.report, &rows);
    let id = &run.report.identifiability;

    // Singular values: the axis spans the identifiable ones and the
    // threshold (a decade below it), not the rounding-level ones.
    let sv = chart(&page, "Singular values");
    let y = attribute(sv, "data-y");
    let identifiable = &id.singular_values[..id.rank];
    let smallest = identifiable.iter().copied().fold(f64::INFINITY, f64::min);
    let least = id
        .singular_values
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    assert!(
        least < 1e-6,
        "the test needs a rounding-level value: {least}"
    );
    assert!(y[0] <= smallest && y[0] <= 0.01 && y[0] >= 1e-3, "{y:?}");
    assert!(y[1] >= identifiable[0], "{y:?}");
    assert!(sv.contains("data-y-scale=\"log\""));
    assert_eq!(attribute(sv, "data-value"), [sections::SV_THRESHOLD]);
    assert!(page.contains("below the axis"));
    // The index axis: 1..n, half a step of margin.
    let n = id.singular_values.len() as f64;
    assert_eq!(attribute(sv, "data-x"), [0.5, n + 0.5]);

    // Deviations in σ: a symmetric log axis reaching the largest, with the
    // ±2 guides well apart from zero and a legend of the two colours.
    let dev = chart(&page, "Deviation from nominal");
    let ratios: Vec<f64> = run
        .report
        .parameters
        .iter()
        .filter_map(|p| Some((p.estimate - p.nominal) / p.std.filter(|s| *s > 0.0)?))
        .collect();
    let largest = ratios.iter().map(|v| v.abs()).fold(0.0, f64::max);
    assert!(largest > 100.0, "{largest}");
    assert!(dev.contains("data-x-scale=\"symlog\""));
    let x = attribute(dev, "data-x");
    assert!(
        x[0] <= -largest && x[1] >= largest && x[1] <= 10.0 * largest,
        "{x:?}"
    );
    let guides = xs_of(dev, "guide");
    assert_eq!(guides.len(), 2);
    let centre = (guides[0] + guides[1]) / 2.0;
    // Plot 534 px wide: ±2 is at least 20 px from zero (a linear axis to
    // ±largest would put it within 534 · 2 / (2 · largest) px).
    assert!(guides[1] - centre > 20.0, "{guides:?}");
    assert_eq!(dev.matches("class=\"legend\"").count(), 2);
    assert!(dev.contains("beyond ±2") && dev.contains("within ±2"));

    // The per-pose chart: poses 1..n exactly.
    let poses = run.report.fit.poses as f64;
    assert_eq!(
        attribute(chart(&page, "Fitted poses"), "data-x"),
        [0.5, poses + 0.5]
    );

    // Numbers: no signed zero, twists in degrees, number cells unbroken.
    assert!(!page.contains("-0.0000"));
    assert!(page.contains("90.0000 deg") || page.contains("-90.0000 deg"));
    assert!(!page.contains("1570.7963 mrad"));
    assert!(page.contains("td:not(.l){white-space:nowrap}"));
}

/// Leave-one-out: the folds are the poses, shown once (the validation
/// chart of the errors section), not again as a fold chart.
#[test]
fn leave_one_out_folds_are_not_drawn_twice() {
    let run = puma_run(
        "loo",
        "seed: 2, poses: 16, random: {length: 1 mm, angle: 1 mrad}",
        "validation: {loo: true}",
    );
    let page = render(
        &run.report,
        &crate::residuals::rows(&run.setup, &run.judged.outcome),
    );
    assert!(!page.contains("<title>Error of each fold"));
    assert!(page.contains("each of the 16 folds holds out one pose"));
    assert_eq!(
        attribute(chart(&page, "Validation poses (loo)"), "data-x"),
        [0.5, 16.5]
    );
}
