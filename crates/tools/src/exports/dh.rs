//! The `dh` export: the calibrated DH/Hayati table with base and tool as
//! YAML, JSON (`robocal dh --json`'s layout) and CSV, each read back into a
//! model and checked before it is written.

use robocal_common::text::{yaml_number, CsvText};
use robocal_common::Format;
use robocal_model::export::{check_fk, ExportError};
use robocal_model::tables::{DhTable, FrameTable, RowTable};
use robocal_model::{tip_pose, Workspace};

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
