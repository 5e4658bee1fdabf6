//! The `dh` export: the calibrated DH/Hayati table with base and tool as
//! YAML, JSON (`robocal dh --json`'s layout) and CSV, each read back into a
//! model and checked before it is written.

use robocal_common::text::{yaml_number, CsvText};
use robocal_common::Format;
use robocal_model::export::{check_fk, ExportError};
use robocal_model::tables::{DhTable, FrameTable, RowTable};
use robocal_model::{tip_pose, Convention, KinematicModel, Workspace, XyzRpy};

use super::{mismatch, quoted, Exportable};

fn yaml_frame(name: &str, f: &FrameTable) -> String {
    let n = |v: &[f64; 3]| {
        format!(
            "[{}, {}, {}]",
            yaml_number(v[0]),
            yaml_number(v[1]),
            yaml_number(v[2])
        )
    };
    format!("{name}:\n  xyz: {}\n  rpy: {}\n", n(&f.xyz), n(&f.rpy))
}

fn optional(v: Option<f64>) -> String {
    v.map_or("null".into(), yaml_number)
}

/// The DH table as YAML (the JSON's layout, with a header comment).
fn dh_yaml(t: &DhTable) -> String {
    let mut out = format!(
        "# robocal: calibrated DH/Hayati table of {}, {} -> {}; m, rad.\n\
         # pose(q) = base * A_1(q_1) * ... * A_n(q_n) * tool, base and tool as URDF xyz/rpy;\n\
         # dh rows:     A = Rz(theta + q) Tz(d) Tx(a) Rx(alpha)\n\
         # hayati rows: A = Rz(theta + q) Tx(a) Rx(alpha) Ry(beta) (no d)\n\
         # prismatic rows add q to d instead of theta.\n",
        t.robot, t.base_link, t.tip_link
    );
    out += &format!(
        "robot: {}\nbase_link: {}\ntip_link: {}\nunits: {}\n",
        quoted(&t.robot),
        quoted(&t.base_link),
        quoted(&t.tip_link),
        quoted(&t.units)
    );
    out += &yaml_frame("base", &t.base);
    out += "rows:\n";
    for r in &t.rows {
        out += &format!(
            "  - joint: {}\n    kind: {}\n    convention: {}\n    theta: {}\n    d: {}\n    a: {}\n    alpha: {}\n    beta: {}\n    lower: {}\n    upper: {}\n",
            quoted(&r.joint),
            r.kind,
            r.convention,
            yaml_number(r.theta),
            optional(r.d),
            yaml_number(r.a),
            yaml_number(r.alpha),
            optional(r.beta),
            optional(r.lower),
            optional(r.upper)
        );
    }
    out + &yaml_frame("tool", &t.tool)
}

/// The CSV columns of the DH table: a row per joint, then base and tool.
const DH_CSV_HEADER: &str = "frame,kind,convention,theta_rad,d_m,a_m,alpha_rad,beta_rad,lower_rad_or_m,upper_rad_or_m,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad";

/// The DH table as CSV: one row per joint (theta .. upper; the limits in
/// rad for revolute joints, m for prismatic ones), then a `base` and a
/// `tool` row (x .. yaw).
fn dh_csv(t: &DhTable) -> String {
    let comment = format!(
        "robocal: calibrated DH/Hayati table of {}, {} -> {}; see calibrated_dh.yaml for the row formulas",
        t.robot, t.base_link, t.tip_link
    );
    let mut out = CsvText::with_comments(&[&comment]);
    out.record(DH_CSV_HEADER.split(','));
    let o = |v: Option<f64>| v.map(yaml_number).unwrap_or_default();
    for r in &t.rows {
        let mut cells = vec![
            r.joint.clone(),
            r.kind.clone(),
            r.convention.clone(),
            yaml_number(r.theta),
            o(r.d),
            yaml_number(r.a),
            yaml_number(r.alpha),
            o(r.beta),
            o(r.lower),
            o(r.upper),
        ];
        cells.extend(std::iter::repeat_n(String::new(), 6));
        out.record(&cells);
    }
    for (name, f) in [("base", &t.base), ("tool", &t.tool)] {
        let mut cells = vec![name.to_string()];
        cells.extend(std::iter::repeat_n(String::new(), 9));
        cells.extend(f.xyz.iter().chain(&f.rpy).map(|&x| yaml_number(x)));
        out.record(&cells);
    }
    out.finish()
}

/// The DH table of a CSV written by [`dh_csv`] (robot and link names from `like`).
fn dh_from_csv(text: &str, like: &DhTable) -> Result<DhTable, String> {
    let mut table = robocal_solver::csv::Table::new(text).map_err(|e| e.to_string())?;
    let col = |name: &str| table.column(name).ok_or(format!("no column {name}"));
    let cols: Vec<usize> = DH_CSV_HEADER
        .split(',')
        .map(col)
        .collect::<Result<_, _>>()?;
    let mut t = DhTable {
        rows: Vec::new(),
        ..like.clone()
    };
    for row in table.rows() {
        let row = row.map_err(|e| e.to_string())?;
        let cell = |k: usize| row.text(cols[k]);
        let num = |k: usize| -> Result<Option<f64>, String> {
            let c = cell(k);
            if c.is_empty() {
                Ok(None)
            } else {
                c.parse()
                    .map(Some)
                    .map_err(|_| format!("line {}: {c}", row.line()))
            }
        };
        let need = |k: usize| num(k)?.ok_or(format!("line {}: column {} empty", row.line(), k + 1));
        match cell(0) {
            f @ ("base" | "tool") => {
                let frame = FrameTable {
                    xyz: [need(10)?, need(11)?, need(12)?],
                    rpy: [need(13)?, need(14)?, need(15)?],
                };
                if f == "base" {
                    t.base = frame;
                } else {
                    t.tool = frame;
                }
            }
            joint => t.rows.push(RowTable {
                joint: joint.into(),
                kind: cell(1).into(),
                convention: cell(2).into(),
                theta: need(3)?,
                d: num(4)?,
                a: need(5)?,
                alpha: need(6)?,
                beta: num(7)?,
                lower: num(8)?,
                upper: num(9)?,
            }),
        }
    }
    Ok(t)
}

/// The DH files.
pub(super) fn dh(x: &Exportable<'_>) -> Result<Vec<(String, String)>, ExportError> {
    let table = DhTable::of(x.calibrated);
    let json =
        serde_json::to_string_pretty(&table).map_err(|e| mismatch("calibrated_dh.json", e))? + "\n";
    let yaml = dh_yaml(&table);
    let csv = dh_csv(&table);
    let check = |t: DhTable, what: &str| -> Result<(), ExportError> {
        let model = t.to_model().map_err(|e| mismatch(what, e))?;
        let mut ws = Workspace::new(&model);
        check_fk(|q| tip_pose(&model, q, &mut ws), x.calibrated)
    };
    check(
        serde_json::from_str(&json).map_err(|e| mismatch("calibrated_dh.json", e))?,
        "calibrated_dh.json",
    )?;
    check(
        serde_yaml::from_str(&yaml).map_err(|e| mismatch("calibrated_dh.yaml", e))?,
        "calibrated_dh.yaml",
    )?;
    check(
        dh_from_csv(&csv, &table).map_err(|e| mismatch("calibrated_dh.csv", e))?,
        "calibrated_dh.csv",
    )?;
    let names = Format::Dh.files();
    Ok(vec![
        (names[0].into(), yaml),
        (names[1].into(), json),
        (names[2].into(), csv),
    ])
}

/// `v` with 4 decimals in `width` columns, never "-0.0000".
fn fixed(v: f64, width: usize) -> String {
    format!("{:>width$}", robocal_common::text::fixed(v, 4))
}

fn frame_line(name: &str, f: &XyzRpy) -> String {
    let mm = f.xyz.map(|v| fixed(v * 1e3, 10));
    let deg = f.rpy.map(|v| fixed(v.to_degrees(), 9));
    format!(
        "{name:<5} xyz = ({}, {}, {}) mm   rpy = ({}, {}, {}) deg",
        mm[0], mm[1], mm[2], deg[0], deg[1], deg[2]
    )
}

/// The model as `robocal dh` prints it: a table for people (mm, deg).
pub fn dh_text(model: &KinematicModel) -> String {
    let mut out = format!(
        "robot '{}': {} → {}, {} moving joints\n",
        model.robot,
        model.base_link,
        model.tip_link,
        model.dof()
    );
    out += &frame_line("base", &model.base);
    out += "\n";
    let width = model
        .rows
        .iter()
        .map(|r| r.joint.chars().count())
        .max()
        .unwrap_or(5)
        .max(5);
    out += &format!(
        " #  {:<width$}  {:<9}  {:<6}  {:>11}  {:>11}  {:>11}  {:>11}  {:>10}\n",
        "joint", "kind", "conv", "theta (deg)", "d (mm)", "a (mm)", "alpha (deg)", "beta (deg)"
    );
    for (i, r) in model.rows.iter().enumerate() {
        let d = match r.convention {
            Convention::Dh => fixed(r.d * 1e3, 11),
            Convention::Hayati => format!("{:>11}", "-"),
        };
        let beta = match r.convention {
            Convention::Hayati => fixed(r.beta.to_degrees(), 10),
            Convention::Dh => format!("{:>10}", "-"),
        };
        out += &format!(
            "{:>2}  {:<width$}  {:<9}  {:<6}  {}  {d}  {}  {}  {beta}\n",
            i + 1,
            r.joint,
            r.kind.as_str(),
            r.convention.as_str(),
            fixed(r.theta.to_degrees(), 11),
            fixed(r.a * 1e3, 11),
            fixed(r.alpha.to_degrees(), 11),
        );
    }
    out += &frame_line("tool", &model.tool);
    out += "\n\nrows: dh     A = Rz(theta + q) Tz(d) Tx(a) Rx(alpha)\n";
    out += "      hayati A = Rz(theta + q) Tx(a) Rx(alpha) Ry(beta), no d (axis parallel to the next)\n";
    out += "      prismatic joints add q to d instead of theta\n";
    out
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use super::*;
    use crate::exports::tests::{configurations, distance, Arm};

    /// The table of the PUMA with deviations of many digits, one row's
    /// limits removed, a tiny and a huge number.
    fn table() -> (Arm, robocal_model::KinematicModel, DhTable) {
        let arm = Arm::robot("puma560.urdf");
        let calibrated = arm.calibrated(&[
            ("joint_1.theta", 3.148_012_345_678_9e-3),
            ("joint_2.a", -1.234_567_890_123_4e-5),
            ("joint_3.theta", -3.109e-3),
            ("tool.z", 0.1),
        ]);
        let mut t = DhTable::of(&calibrated);
        t.rows[0].lower = None;
        t.rows[0].upper = None;
        t.rows[5].theta = 1.5e-12;
        t.base.xyz[0] = 2e21;
        (arm, calibrated, t)
    }

    #[test]
    fn the_table_has_both_conventions_to_write() {
        let (_, _, t) = table();
        // The PUMA's parallel joint 2 and 3 axes make a hayati row: both
        // optional columns are exercised below.
        assert!(t.rows.iter().any(|r| r.beta.is_some() && r.d.is_none()));
        assert!(t.rows.iter().any(|r| r.d.is_some() && r.beta.is_none()));
    }

    #[test]
    fn csv_yaml_and_json_read_back_bit_for_bit() {
        let (_, _, t) = table();
        assert_eq!(dh_from_csv(&dh_csv(&t), &t).unwrap(), t);
        let yaml: DhTable = serde_yaml::from_str(&dh_yaml(&t)).unwrap();
        assert_eq!(yaml, t);
        let json: DhTable = serde_json::from_str(&serde_json::to_string(&t).unwrap()).unwrap();
        assert_eq!(json, t);
    }

    #[test]
    fn every_yaml_number_has_a_decimal_point_and_a_signed_exponent() {
        // PyYAML (YAML 1.1) reads `1e-5` or `0` as no float.
        let (_, _, t) = table();
        let yaml = dh_yaml(&t);
        let mut numbers = 0;
        for line in yaml.lines().filter(|l| !l.trim_start().starts_with('#')) {
            let value = line.split_once(": ").map_or("", |(_, v)| v);
            for token in value.split(['[', ']', ',', ' ']).filter(|s| !s.is_empty()) {
                if token.parse::<f64>().is_err() {
                    continue;
                }
                numbers += 1;
                assert!(token.contains('.'), "{token} in {line}");
                if let Some((_, e)) = token.split_once('e') {
                    assert!(e.starts_with('+') || e.starts_with('-'), "{token}");
                }
            }
        }
        // Six rows of eight numeric fields at most, base and tool six each:
        // at least the always-present theta, a, alpha and the frames.
        assert!(numbers >= 6 * 3 + 12, "{numbers}");
        assert!(yaml.contains("theta: 1.5e-12\n"), "{yaml}");
        assert!(yaml.contains("xyz: [2.0e+21, 0.0, 0.0]"), "{yaml}");
    }

    #[test]
    fn the_files_carry_the_deviations_and_reproduce_the_model() {
        let (arm, calibrated, _) = table();
        let files = dh(&arm.exportable(&calibrated)).unwrap();
        let json: DhTable = serde_json::from_str(&files[1].1).unwrap();
        let yaml: DhTable = serde_yaml::from_str(&files[0].1).unwrap();
        let csv = dh_from_csv(&files[2].1, &json).unwrap();
        let nominal = DhTable::of(&arm.nominal);
        for t in [&json, &yaml, &csv] {
            assert_eq!(
                t.rows[0].theta,
                nominal.rows[0].theta + 3.148_012_345_678_9e-3
            );
            assert_eq!(t.rows[1].a, nominal.rows[1].a - 1.234_567_890_123_4e-5);
            assert_eq!(t.tool.xyz[2], nominal.tool.xyz[2] + 0.1);
            let model = t.to_model().unwrap();
            let mut ws = Workspace::new(&model);
            let mut ws_cal = Workspace::new(&calibrated);
            for q in configurations(6) {
                let (dp, dr) = distance(
                    &tip_pose(&model, &q, &mut ws),
                    &tip_pose(&calibrated, &q, &mut ws_cal),
                );
                assert!(dp < 1e-12 && dr < 1e-12, "{dp} m, {dr} rad");
            }
        }
    }
    #[test]
    fn a_csv_without_a_column_or_with_a_bad_cell_is_refused() {
        let (_, _, t) = table();
        let csv = dh_csv(&t);
        let no_beta = csv.replace("beta_rad", "bet");
        assert!(dh_from_csv(&no_beta, &t).unwrap_err().contains("beta_rad"));
        // The first data row (after the comment and the header) gets a bad theta.
        let mut lines: Vec<String> = csv.lines().map(String::from).collect();
        let row = lines
            .iter()
            .position(|l| l.starts_with("joint_1,"))
            .unwrap();
        let mut cells: Vec<String> = lines[row].split(',').map(String::from).collect();
        cells[3] = "abc".into();
        lines[row] = cells.join(",");
        let err = dh_from_csv(&lines.join("\n"), &t).unwrap_err();
        assert!(err.contains("abc"), "{err}");
        cells[3] = String::new();
        lines[row] = cells.join(",");
        let err = dh_from_csv(&lines.join("\n"), &t).unwrap_err();
        assert!(err.contains("column 4 empty"), "{err}");
    }
}
