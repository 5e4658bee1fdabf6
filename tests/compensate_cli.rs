//! `robocal compensate` and `robocal export` through the real binary: bad
//! targets flagged row by row (or refused with a message), inputs never
//! touched; every export read back by an independent route (the
//! joint-origins YAML and UR's kinematics substituted into the original
//! URDF's text, the DH table rebuilt as a model) against the calibrated
//! URDF's forward kinematics.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

mod support;
use std::collections::BTreeMap;
use std::path::Path;
#[path = "support/binary.rs"]
mod binary;
use binary::{robocal, run_into, stderr, stdout};
use robocal_model::frame::pose_distance;
use robocal_model::tables::DhTable;
use robocal_model::urdf::parse_str;
use robocal_model::{chain_fk, tip_pose, SerialChain, Workspace};
use support::repo;

/// A temporary folder holding `config`'s run in its `cal` subfolder.
fn calibrated(config: &str) -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let cal = dir.path().join("cal");
    run_into(config, &cal);
    (dir, cal)
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap()
}

/// Rows of a CSV as maps from column to cell (quoted cells unquoted).
fn csv_rows(text: &str) -> Vec<BTreeMap<String, String>> {
    let split = |l: &str| -> Vec<String> {
        let (mut cells, mut cur, mut quoted) = (Vec::new(), String::new(), false);
        for c in l.chars() {
            match c {
                '"' => quoted = !quoted,
                ',' if !quoted => cells.push(std::mem::take(&mut cur)),
                c => cur.push(c),
            }
        }
        cells.push(cur);
        cells
    };
    let mut lines = text.lines();
    let header = split(lines.next().unwrap());
    lines
        .map(|l| header.iter().cloned().zip(split(l)).collect())
        .collect()
}

/// `robocal compensate --calibration CAL <input_flag> INPUT -o OUT`.
fn compensate(cal: &str, input_flag: &str, input: &str, out: &str) -> std::process::Output {
    robocal(&[
        "compensate",
        "--calibration",
        cal,
        input_flag,
        input,
        "-o",
        out,
    ])
}

/// The PUMA calibration, then a program with good rows and every kind of
/// bad one: each keeps its row, flagged with its reason; the exit code is
/// 3; the input file is unchanged.
#[test]
fn bad_targets_are_flagged_row_by_row() {
    let (dir, cal) = calibrated("configs/puma-tool.yaml");
    let targets = dir.path().join("targets.csv");
    let text = "id,x,y,z\n\
                a,0.5,0.1,0.2\n\
                b,nan,0.1,0.2\n\
                c,5,5,5\n\
                d,0.5,0.1\n\
                e,0.55,-0.1,0.1\n\
                f,0.5,abc,0.1\n";
    std::fs::write(&targets, text).unwrap();
    let out = dir.path().join("out.csv");
    let o = compensate(
        cal.to_str().unwrap(),
        "--targets",
        targets.to_str().unwrap(),
        out.to_str().unwrap(),
    );
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("4 of 6 rows"), "{}", stderr(&o));
    assert_eq!(read(&targets), text, "the input was changed");
    let rows = csv_rows(&read(&out));
    assert_eq!(rows.len(), 6);
    let flags: Vec<&str> = rows.iter().map(|r| r["flag"].as_str()).collect();
    assert_eq!(
        flags,
        ["", "invalid", "unreached", "invalid", "", "invalid"]
    );
    assert!(
        rows[1]["message"].contains("'x'") && rows[1]["message"].contains("not a finite number")
    );
    assert!(rows[2]["message"].contains("mm"), "{:?}", rows[2]);
    assert!(rows[3]["message"].contains("3 values, but the header has 4 columns"));
    assert!(rows[5]["message"].contains("abc") && rows[5]["message"].contains("is not a number"));
    for k in [0, 4] {
        let r = &rows[k];
        assert!(r["predicted_error_m"].parse::<f64>().unwrap() < 1e-9);
        let sigma: f64 = r["uncertainty_m"].parse().unwrap();
        assert!(sigma > 0.0 && sigma < 1e-4, "{sigma}");
        assert!(r["joint_1"].parse::<f64>().is_ok());
    }
    assert_eq!(rows[1]["joint_1"], "");
    assert!(
        stdout(&o).contains("rows flagged invalid"),
        "{}",
        stdout(&o)
    );
}

/// `text` written as `dir/name`; its path.
fn write_in(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

/// `robocal compensate --calibration CAL ARGS...`.
fn compensate_with(cal: &str, args: &[&str]) -> std::process::Output {
    let mut all = vec!["compensate", "--calibration", cal];
    all.extend_from_slice(args);
    robocal(&all)
}

/// Targets written in mm: the rows stay flagged (exit 3), none carries
/// joint values, the summary counts no usable row and a warning names the
/// option; with that option the same file compensates to the joints of the
/// program written in m.
#[test]
fn programs_in_the_wrong_unit_are_flagged_with_the_option_that_reads_them() {
    let (dir, cal) = calibrated("configs/puma-tool.yaml");
    let cal = cal.to_str().unwrap();
    let write = |name: &str, text: String| write_in(dir.path(), name, &text);
    let targets_m = [[0.5, 0.1, 0.2], [0.55, -0.1, 0.1], [0.45, 0.2, 0.3]];
    let table = |scale: f64, rows: &[[f64; 3]], header: &str| {
        let mut t = format!("{header}\n");
        for r in rows {
            let cells: Vec<String> = r.iter().map(|v| format!("{:?}", v * scale)).collect();
            t += &(cells.join(",") + "\n");
        }
        t
    };
    let in_mm = write("mm.csv", table(1e3, &targets_m, "x,y,z"));
    let in_m = write("m.csv", table(1.0, &targets_m, "x,y,z"));
    let run = |args: &[&str]| compensate_with(cal, args);
    let out = dir.path().join("out.csv").display().to_string();
    let o = run(&["--targets", &in_mm, "-o", &out]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("the target positions look like mm, not m")
            && err.contains("give --length-unit mm"),
        "{err}"
    );
    assert!(
        stdout(&o).contains("0 of 3 rows compensated"),
        "{}",
        stdout(&o)
    );
    let rows = csv_rows(&read(Path::new(&out)));
    assert!(rows.iter().all(|r| r["flag"] == "unreached"), "{rows:?}");
    for r in &rows {
        assert!(
            (1..=6).all(|k| r[&format!("joint_{k}")].is_empty()),
            "{r:?}"
        );
    }
    // Read in mm, the same targets are the SI program's, joint for joint.
    let (mm_out, m_out) = (
        dir.path().join("mm_out.csv").display().to_string(),
        dir.path().join("m_out.csv").display().to_string(),
    );
    let o = run(&["--targets", &in_mm, "--length-unit", "mm", "-o", &mm_out]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(!stderr(&o).contains("look like"), "{}", stderr(&o));
    assert_eq!(
        run(&["--targets", &in_m, "-o", &m_out]).status.code(),
        Some(0)
    );
    let (a, b) = (
        csv_rows(&read(Path::new(&mm_out))),
        csv_rows(&read(Path::new(&m_out))),
    );
    for (ra, rb) in a.iter().zip(&b) {
        for k in 1..=6 {
            let j = format!("joint_{k}");
            let (qa, qb): (f64, f64) = (ra[&j].parse().unwrap(), rb[&j].parse().unwrap());
            assert!((qa - qb).abs() < 1e-9, "{j}: {qa} {qb}");
        }
    }
}

/// A trajectory in degrees: rows outside the limits, no joint values, the
/// angle option named; read with it, corrected close to the SI program.
#[test]
fn trajectories_in_degrees_are_flagged_with_the_option_that_reads_them() {
    let (dir, cal) = calibrated("configs/puma-tool.yaml");
    let cal = cal.to_str().unwrap();
    let write = |name: &str, text: String| write_in(dir.path(), name, &text);
    let run = |args: &[&str]| compensate_with(cal, args);
    let q_rad = [
        [0.3, -0.5, 0.4, 0.2, 0.6, -0.3],
        [-0.4, -0.7, 0.5, -0.6, 0.3, 0.5],
        [1.0, -0.2, 0.1, 0.7, -0.5, 1.2],
    ];
    let header = "joint_1,joint_2,joint_3,joint_4,joint_5,joint_6";
    let deg_table = |scale: f64| {
        let mut t = format!("{header}\n");
        for r in &q_rad {
            let cells: Vec<String> = r.iter().map(|v| format!("{:?}", v * scale)).collect();
            t += &(cells.join(",") + "\n");
        }
        t
    };
    let deg = write("deg.csv", deg_table(180.0 / std::f64::consts::PI));
    let deg_out = dir.path().join("deg_out.csv").display().to_string();
    let o = run(&["--trajectory", &deg, "-o", &deg_out]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("the joint values look like deg, not rad")
            && stderr(&o).contains("give --angle-unit deg"),
        "{}",
        stderr(&o)
    );
    let rows = csv_rows(&read(Path::new(&deg_out)));
    assert!(
        rows.iter()
            .all(|r| r["flag"] == "limits" && r["joint_1"].is_empty()),
        "{rows:?}"
    );
    let o = run(&[
        "--trajectory",
        &deg,
        "--angle-unit",
        "deg",
        "-o",
        &deg_out,
        "--force",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let rows = csv_rows(&read(Path::new(&deg_out)));
    for (r, q) in rows.iter().zip(&q_rad) {
        // The corrected joints sit within a few mrad of the nominal ones.
        let q1: f64 = r["joint_1"].parse().unwrap();
        assert!((q1 - q[0]).abs() < 0.05, "{q1} {}", q[0]);
    }
}

/// Bad whole files and settings are refused with a message naming the
/// file, column or setting, exit code 2, and no output.
#[test]
fn bad_programs_and_settings_are_refused() {
    let (dir, cal) = calibrated("configs/puma-tool.yaml");
    let write = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let good = write("good.csv", "x,y,z\n0.5,0.1,0.2\n");
    let shown = |p: std::path::PathBuf| p.display().to_string();
    let targets = |p: std::path::PathBuf, more: &[&str]| {
        let mut v = vec!["--targets".to_string(), shown(p)];
        v.extend(more.iter().map(|s| s.to_string()));
        v
    };
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            targets(write("q.csv", "x,y,z,qw,qx,qy,qz\n0.5,0,0,1,0,0,0\n"), &[]),
            "measured positions only",
        ),
        (
            targets(write("part.csv", "x,y,z,qw\n0.5,0,0,1\n"), &[]),
            "missing: qx,qy,qz",
        ),
        (targets(write("nox.csv", "a,b,c\n1,2,3\n"), &[]), "x,y,z"),
        (
            targets(write("joints.csv", "x,y,z,joint_1\n0.5,0,0,0\n"), &[]),
            "missing: joint_2",
        ),
        (
            vec!["--trajectory".into(), shown(good.clone())],
            "a trajectory needs a column for every moving joint",
        ),
        (targets(dir.path().join("missing.csv"), &[]), "missing.csv"),
        (targets(good.clone(), &["--tool", "marker2"]), "marker 2"),
        (
            targets(good.clone(), &["--tool", "flange"]),
            "--tool flange",
        ),
        (
            targets(good.clone(), &["--joints", "joint_9"]),
            "'joint_9' is not a moving joint",
        ),
        (
            targets(good.clone(), &["--seed-joints", "0,1"]),
            "2 values given, but the chain has 6 joints",
        ),
    ];
    let out = dir.path().join("out.csv");
    for (args, expected) in cases {
        let mut all = vec![
            "compensate".to_string(),
            "--calibration".into(),
            cal.display().to_string(),
            "-o".into(),
            out.display().to_string(),
        ];
        all.extend(args.clone());
        let refs: Vec<&str> = all.iter().map(String::as_str).collect();
        let o = robocal(&refs);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(expected), "{args:?}: {}", stderr(&o));
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
}

/// A calibration that is not a report, one that is missing, and an output
/// that is an input: refused, exit code 2, the input untouched.
#[test]
fn bad_calibrations_and_outputs_are_refused() {
    let (dir, cal) = calibrated("configs/puma-tool.yaml");
    let write = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let good = write("good.csv", "x,y,z\n0.5,0.1,0.2\n");
    let out = dir.path().join("out.csv");
    // A calibration that is not a report, and one that is missing.
    let not_report = write("report.json", "{\"a\": 1}");
    for cal in [not_report, dir.path().join("nothing")] {
        let o = compensate(
            cal.to_str().unwrap(),
            "--targets",
            good.to_str().unwrap(),
            out.to_str().unwrap(),
        );
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains(cal.to_str().unwrap()), "{}", stderr(&o));
    }
    // The output may not be an input.
    let o = compensate(
        cal.to_str().unwrap(),
        "--targets",
        good.to_str().unwrap(),
        good.to_str().unwrap(),
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(read(&good), "x,y,z\n0.5,0.1,0.2\n");
}

/// `robocal run configs/puma.yaml` saves calibration.json (layout version
/// 1); `compensate --calibration DIR` and `export DIR` work from it with
/// report.json deleted and write the same bytes as with both files; a
/// folder holding only a report.json, as earlier releases wrote, still
/// works, with a note on stderr; a report.json that disagrees with the
/// calibration.json beside it is refused, naming it.
#[test]
fn compensate_and_export_work_from_calibration_json_alone() {
    let (dir, cal) = calibrated("configs/puma.yaml");
    let saved: serde_json::Value =
        serde_json::from_str(&read(&cal.join("calibration.json"))).unwrap();
    assert_eq!(saved["schema_version"], 1);
    assert_eq!(saved["robocal_version"], env!("CARGO_PKG_VERSION"));
    let targets = dir.path().join("t.csv");
    std::fs::write(&targets, "x,y,z\n0.5,0.1,0.2\n0.4,-0.2,0.3\n").unwrap();
    let report = read(&cal.join("report.json"));
    let calibration = read(&cal.join("calibration.json"));
    // Compensated rows and a DH export, from the folder as it is.
    let outputs = |tag: &str| -> (String, String) {
        let out = dir.path().join(format!("{tag}.csv"));
        let o = compensate(
            cal.to_str().unwrap(),
            "--targets",
            targets.to_str().unwrap(),
            out.to_str().unwrap(),
        );
        assert!(o.status.success(), "{tag}: {}", stderr(&o));
        let exported = dir.path().join(tag);
        let e = robocal(&[
            "export",
            cal.to_str().unwrap(),
            "--format",
            "dh",
            "--out",
            exported.to_str().unwrap(),
        ]);
        assert!(e.status.success(), "{tag}: {}", stderr(&e));
        let notes = format!("{}{}", stderr(&o), stderr(&e));
        (
            read(&out),
            read(&exported.join("calibrated_dh.yaml")) + &notes,
        )
    };
    let (rows_both, dh_both) = outputs("both");
    std::fs::remove_file(cal.join("report.json")).unwrap();
    let (rows_alone, dh_alone) = outputs("alone");
    assert_eq!(rows_alone, rows_both);
    assert_eq!(dh_alone, dh_both);
    assert!(!dh_alone.contains("report.json"), "{dh_alone}");

    std::fs::write(cal.join("report.json"), &report).unwrap();
    std::fs::remove_file(cal.join("calibration.json")).unwrap();
    let (rows_report, dh_report) = outputs("report");
    assert_eq!(rows_report, rows_both);
    assert!(dh_report.starts_with(&dh_both), "{dh_report}");
    assert!(dh_report.contains("read from a report.json"), "{dh_report}");

    // Both again, the report's first estimate moved by 1 µm: refused.
    std::fs::write(cal.join("calibration.json"), &calibration).unwrap();
    let mut moved: serde_json::Value = serde_json::from_str(&report).unwrap();
    let e = moved["parameters"][0]["estimate"].as_f64().unwrap();
    moved["parameters"][0]["estimate"] = (e + 1e-6).into();
    std::fs::write(cal.join("report.json"), moved.to_string()).unwrap();
    let out = dir.path().join("refused.csv");
    let o = compensate(
        cal.to_str().unwrap(),
        "--targets",
        targets.to_str().unwrap(),
        out.to_str().unwrap(),
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("report.json disagrees with"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
}

/// `<origin xyz=".." rpy=".."/>` of each joint in `origins` put into
/// `urdf`'s text in place of the joint's own (by byte span, back to front).
fn substitute(urdf: &str, origins: &BTreeMap<String, [f64; 6]>) -> String {
    let tree = parse_str(urdf).unwrap();
    let mut edits: Vec<(std::ops::Range<usize>, String)> = origins
        .iter()
        .map(|(name, o)| {
            let j = tree
                .joint(name)
                .unwrap_or_else(|| panic!("no joint {name}"));
            let text = format!(
                "<origin xyz=\"{} {} {}\" rpy=\"{} {} {}\"/>",
                o[0], o[1], o[2], o[3], o[4], o[5]
            );
            let span = j
                .origin_span
                .clone()
                .unwrap_or(j.start_tag.end..j.start_tag.end);
            (span, text)
        })
        .collect();
    edits.sort_by_key(|(s, _)| std::cmp::Reverse(s.start));
    let mut out = urdf.to_string();
    for (span, text) in edits {
        out.replace_range(span, &text);
    }
    out
}

/// The largest difference in position (m) and rotation (rad) between the
/// chains `base`→`tip` of two URDF texts at 50 configurations.
fn fk_difference(a: &str, b: &str, base: &str, tip: &str) -> (f64, f64) {
    let chain =
        |t: &str| SerialChain::from_tree(&parse_str(t).unwrap(), Some(base), Some(tip)).unwrap();
    let (ca, cb) = (chain(a), chain(b));
    let mut worst = (0.0_f64, 0.0_f64);
    for k in 0..50 {
        let q: Vec<f64> = (0..ca.dof())
            .map(|i| (0.7 * k as f64 + 1.3 * i as f64).sin() * 2.0)
            .collect();
        let (dp, dr) = pose_distance(&chain_fk(&ca, &q), &chain_fk(&cb, &q));
        worst = (worst.0.max(dp), worst.1.max(dr));
    }
    worst
}

fn origins_of(yaml: &serde_json::Value) -> BTreeMap<String, [f64; 6]> {
    yaml.as_object()
        .unwrap()
        .iter()
        .map(|(name, o)| {
            let v = |k: &str| o[k].as_f64().unwrap_or_else(|| panic!("{name}.{k}: {o}"));
            (
                name.clone(),
                [v("x"), v("y"), v("z"), v("roll"), v("pitch"), v("yaw")],
            )
        })
        .collect()
}

/// The UR10 real-data calibration exported in every format: the
/// joint-origins YAML and UR's kinematics, each substituted into the
/// original URDF's text, give the calibrated URDF's forward kinematics;
/// the DH table rebuilt as a model gives it too.
#[test]
fn every_export_reproduces_the_calibrated_urdf() {
    // The run writes every export (output.formats); `robocal export` of its
    // saved report writes the same bytes.
    let dir = tempfile::tempdir().unwrap();
    let config = read(&repo().join("configs/ur10-mocap.yaml"))
        .replace("../tests/", &format!("{}/tests/", repo().display()));
    let config_path = dir.path().join("ur10.yaml");
    std::fs::write(
        &config_path,
        format!("{config}\noutput:\n  formats: [dh, joint-origins, ur-kinematics]\n"),
    )
    .unwrap();
    let cal = dir.path().join("cal");
    let o = robocal(&[
        "run",
        config_path.to_str().unwrap(),
        "--out",
        cal.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let again = dir.path().join("again");
    let o = robocal(&[
        "export",
        cal.to_str().unwrap(),
        "--format",
        "dh,joint-origins,ur-kinematics",
        "--out",
        again.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for name in [
        "calibrated_dh.yaml",
        "calibrated_dh.json",
        "calibrated_dh.csv",
        "joint_origins.yaml",
        "ur_kinematics.yaml",
    ] {
        assert_eq!(read(&cal.join(name)), read(&again.join(name)), "{name}");
    }
    let original = read(&repo().join("tests/data/mocap/ur10_robot.urdf"));
    let calibrated = read(&cal.join("ur10e_calibrated.urdf"));
    let (base, tip) = ("world", "wrist_3_link");
    let before = fk_difference(&original, &calibrated, base, tip);
    assert!(
        before.0 > 1e-4,
        "the calibration changes nothing: {before:?}"
    );
    // joint-origins, read as xacro would (a YAML mapping).
    let yaml: serde_json::Value =
        serde_yaml_ng::from_str(&read(&cal.join("joint_origins.yaml"))).unwrap();
    let origins = origins_of(&yaml["joints"]);
    assert!(!origins.is_empty());
    let (dp, dr) = fk_difference(&substitute(&original, &origins), &calibrated, base, tip);
    assert!(dp < 1e-9 && dr < 1e-9, "joint-origins: {dp} m, {dr} rad");
    // UR's kinematics: each key is a joint's origin, as ur_description composes them.
    let ur: serde_json::Value =
        serde_yaml_ng::from_str(&read(&cal.join("ur_kinematics.yaml"))).unwrap();
    let k = &ur["kinematics"];
    assert!(k["hash"].as_str().unwrap().starts_with("calib_"));
    let mut kin = serde_json::Map::new();
    for (key, joint) in [
        ("shoulder", "shoulder_pan_joint"),
        ("upper_arm", "shoulder_lift_joint"),
        ("forearm", "elbow_joint"),
        ("wrist_1", "wrist_1_joint"),
        ("wrist_2", "wrist_2_joint"),
        ("wrist_3", "wrist_3_joint"),
    ] {
        kin.insert(joint.into(), k[key].clone());
    }
    let origins = origins_of(&serde_json::Value::Object(kin));
    let (dp, dr) = fk_difference(&substitute(&original, &origins), &calibrated, base, tip);
    assert!(dp < 1e-9 && dr < 1e-9, "ur-kinematics: {dp} m, {dr} rad");
    // The DH table, JSON and CSV alike, as a model.
    let table: DhTable = serde_json::from_str(&read(&cal.join("calibrated_dh.json"))).unwrap();
    let model = table.to_model().unwrap();
    let chain =
        SerialChain::from_tree(&parse_str(&calibrated).unwrap(), Some(base), Some(tip)).unwrap();
    let mut ws = Workspace::new(&model);
    for k in 0..20 {
        let q: Vec<f64> = (0..6)
            .map(|i| (0.9 * k as f64 + i as f64).cos() * 3.0)
            .collect();
        let (dp, dr) = pose_distance(&tip_pose(&model, &q, &mut ws), &chain_fk(&chain, &q));
        assert!(dp < 1e-9 && dr < 1e-9, "dh: {dp} m, {dr} rad");
    }
    let csv = csv_rows(
        &read(&cal.join("calibrated_dh.csv"))
            .lines()
            .filter(|l| !l.starts_with('#'))
            .collect::<Vec<_>>()
            .join("\n"),
    );
    assert_eq!(csv.len(), 8);
    for (row, r) in csv.iter().zip(&table.rows) {
        assert_eq!(row["frame"], r.joint);
        assert_eq!(row["a_m"].parse::<f64>().unwrap(), r.a);
        assert_eq!(row["theta_rad"].parse::<f64>().unwrap(), r.theta);
    }
}

/// ur-kinematics for an arm that is not laid out as UR's is refused as a
/// bad request (exit 2), by `export` (nothing written) and by a
/// configuration's `output.formats` (before any work); `output.formats: [dh]`
/// writes the table with the run, and a rerun without it withdraws it.
#[test]
fn exports_follow_the_configuration_and_refuse_what_they_cannot_express() {
    let (dir, cal) = calibrated("configs/puma-tool.yaml");
    let o = robocal(&["export", cal.to_str().unwrap(), "--format", "ur-kinematics"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("shoulder_pan_joint"), "{}", stderr(&o));
    assert!(!cal.join("ur_kinematics.yaml").exists());
    let o = robocal(&["export", cal.to_str().unwrap(), "--format", "stl"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("unknown (known: dh, joint-origins, ur-kinematics)"));
    let config = read(&repo().join("configs/puma-tool.yaml"))
        .replace("../robots/", &format!("{}/robots/", repo().display()));
    let with = |formats: &str| {
        let p = dir.path().join("c.yaml");
        std::fs::write(&p, format!("{config}\noutput:\n  formats: {formats}\n")).unwrap();
        p
    };
    let out = dir.path().join("run");
    let o = robocal(&[
        "run",
        with("[ur-kinematics]").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("output.formats: ur-kinematics"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
    let o = robocal(&[
        "run",
        with("[dh]").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let report: serde_json::Value = serde_json::from_str(&read(&out.join("report.json"))).unwrap();
    assert_eq!(report["outputs"]["exports"].as_array().unwrap().len(), 3);
    assert!(out.join("calibrated_dh.yaml").exists());
    let o = robocal(&[
        "run",
        with("[]").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        !out.join("calibrated_dh.yaml").exists(),
        "a stale export stayed"
    );
}

/// A UR5e joint trajectory through the binary: the time column is carried,
/// every row is corrected and unflagged, targets in the measurement frame.
#[test]
fn a_trajectory_through_the_binary() {
    let (dir, cal) = calibrated("configs/ur5e-sim.yaml");
    let traj = dir.path().join("traj.csv");
    let mut text = String::from("t,joint_1,joint_2,joint_3,joint_4,joint_5,joint_6\n");
    for k in 0..50 {
        let s = k as f64 / 49.0;
        text += &format!(
            "{s},{},{},{},{},{},{}\n",
            0.3 * s,
            -1.0 + 0.5 * s,
            1.2,
            -0.5,
            1.0 + s,
            0.2
        );
    }
    std::fs::write(&traj, &text).unwrap();
    let out = dir.path().join("corrected.csv");
    let o = compensate(
        cal.join("report.json").to_str().unwrap(),
        "--trajectory",
        traj.to_str().unwrap(),
        out.to_str().unwrap(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("in the measurement frame"),
        "{}",
        stdout(&o)
    );
    let rows = csv_rows(&read(&out));
    assert_eq!(rows.len(), 50);
    for (k, r) in rows.iter().enumerate() {
        assert_eq!(r["flag"], "", "{r:?}");
        assert_eq!(r["t"].parse::<f64>().unwrap(), k as f64 / 49.0);
        let c: f64 = r["correction_rad"].parse().unwrap();
        assert!(c > 1e-6 && c < 0.05, "row {k}: correction {c} rad");
    }
}
