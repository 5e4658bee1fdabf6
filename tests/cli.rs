//! End-to-end tests: run the real `robocal` binary on files in temporary
//! directories and check its output against independent expectations.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

mod support;
use std::path::Path;
#[path = "support/binary.rs"]
mod binary;
use binary::{robocal, stderr, stdout};
use support::repo;

fn read_csv(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap_or_default()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split(',').map(|c| c.trim().parse().unwrap()).collect())
        .collect();
    (header, rows)
}

/// Position (m) and rotation (rad) distance between two x,y,z,qw,qx,qy,qz rows.
fn pose_gap(a: &[f64], b: &[f64]) -> (f64, f64) {
    let dp = (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt();
    let qa = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        a[3], a[4], a[5], a[6],
    ));
    let qb = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        b[3], b[4], b[5], b[6],
    ));
    let d = qa.inverse() * qb;
    let dr = 2.0
        * d.quaternion()
            .imag()
            .norm()
            .atan2(d.quaternion().scalar().abs());
    (dp, dr)
}

/// `robocal fk` on real vendor URDFs agrees with Pinocchio (an independent
/// implementation; tests/data/vendor/make_reference.py) for both models.
#[test]
fn fk_matches_independent_implementation_on_vendor_urdfs() {
    let dir = repo().join("tests/data/vendor");
    let manifest = std::fs::read_to_string(dir.join("manifest.csv")).unwrap();
    let mut checked = 0;
    for line in manifest.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let (name, file, base, tip) = (f[0], f[1], f[2], f[3]);
        let urdf = dir.join(file);
        let joints = dir.join(format!("{name}.joints.csv"));
        let reference = std::fs::read_to_string(dir.join(format!("{name}.fk.csv"))).unwrap();
        let (_, expected) = read_csv(&reference);
        for model in ["urdf", "dh"] {
            let out = robocal(&[
                "fk",
                urdf.to_str().unwrap(),
                "--base",
                base,
                "--tip",
                tip,
                "--joints",
                joints.to_str().unwrap(),
                "--model",
                model,
            ]);
            assert!(out.status.success(), "{name}: {}", stderr(&out));
            let (header, got) = read_csv(&stdout(&out));
            assert_eq!(header, ["x", "y", "z", "qw", "qx", "qy", "qz"]);
            assert_eq!(got.len(), expected.len(), "{name}");
            for (g, e) in got.iter().zip(&expected) {
                assert!(g[3] >= 0.0, "{name}: qw < 0");
                let (dp, dr) = pose_gap(g, e);
                assert!(
                    dp < 1e-9 && dr < 1e-9,
                    "{name} ({model}): {dp:e} m, {dr:e} rad off the reference"
                );
            }
            // The reference includes configurations outside the limits: warned, not refused.
            assert!(stderr(&out).contains("outside its limits"), "{name}");
        }
        checked += 1;
    }
    assert!(checked >= 10);
}

/// `robocal dh robots/puma560.urdf --json` gives the paper's table 1 in SI.
#[test]
fn dh_json_of_puma_is_the_paper_table() {
    use std::f64::consts::FRAC_PI_2;
    let out = robocal(&["dh", "robots/puma560.urdf", "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
    let alpha = [-FRAC_PI_2, 0.0, FRAC_PI_2, -FRAC_PI_2, FRAC_PI_2, 0.0];
    let a = [0.0, 0.6, 0.015, 0.0, 0.0, 0.0];
    let d = [0.0, 0.0, 0.2, 0.5, 0.0, 0.0];
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 6);
    for (i, row) in rows.iter().enumerate() {
        assert_eq!(row["joint"], format!("joint_{}", i + 1));
        assert_eq!(row["kind"], "revolute");
        assert_eq!(row["alpha"].as_f64().unwrap(), alpha[i]);
        assert_eq!(row["a"].as_f64().unwrap(), a[i]);
        assert_eq!(row["theta"].as_f64().unwrap(), 0.0);
        if i == 1 {
            // Joints 2 and 3 are parallel: Hayati row, β = 0 stands for table 1's d2 = 0.
            assert_eq!(row["convention"], "hayati");
            assert!(row["d"].is_null());
            assert_eq!(row["beta"].as_f64().unwrap(), 0.0);
        } else {
            assert_eq!(row["convention"], "dh");
            assert_eq!(row["d"].as_f64().unwrap(), d[i]);
            assert!(row["beta"].is_null());
        }
    }
    for frame in ["base", "tool"] {
        for key in ["xyz", "rpy"] {
            let values: Vec<f64> = v[frame][key]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            assert_eq!(values, [0.0, 0.0, 0.0], "{frame}.{key}");
        }
    }
    // The human table gives the same numbers in mm and deg.
    let out = robocal(&["dh", "robots/puma560.urdf"]);
    let table = stdout(&out);
    assert!(
        table.contains("600.0000") && table.contains("-90.0000"),
        "{table}"
    );
    assert!(table.contains("hayati") && table.contains("(mm)") && table.contains("(deg)"));
}

/// A URDF with the quirks of real description files, written with CRLF.
const QUIRKS: &str = r#"<?xml version="1.0"?>
<robot name="quirks" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <!-- a material with an empty texture, which strict parsers reject -->
  <material name="grey"><color rgba="0.5 0.5 0.5 1"/><texture/></material>
  <link name="base-link.0/root">
    <visual>
      <geometry><mesh filename="package://nonexistent_description/meshes/base.dae"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <geometry><mesh filename="file:///nonexistent/base.stl" scale="0.001 0.001 0.001"/></geometry>
    </collision>
    <inertial><mass value="4"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
  </link>
  <link name="shoulder"/>
  <joint name="shoulder" type="revolute">
    <origin xyz="  0   0    0.5 " rpy=" 0 0  0 "/>
    <parent link="base-link.0/root"/>
    <child link="shoulder"/>
    <axis xyz="0 0 2"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <link name="upper.arm"/>
  <joint name="elbow/joint-1" type="continuous">
    <origin xyz="0.4 -.884e-3 0"/>
    <parent link="shoulder"/>
    <child link="upper.arm"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="tool"/>
  <joint name="tool_fixed" type="fixed">
    <parent link="upper.arm"/>
    <child link="tool"/>
  </joint>
  <gazebo reference="shoulder"><material>Gazebo/Grey</material></gazebo>
  <transmission name="t">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="shoulder"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
  </transmission>
  <ros2_control name="r" type="system">
    <hardware><plugin>mock_components/GenericSystem</plugin></hardware>
    <joint name="shoulder"><command_interface name="position"/></joint>
  </ros2_control>
</robot>
"#;

fn write(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_string()
}

#[test]
fn real_file_quirks_still_load_with_exact_kinematics() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = write(dir.path(), "quirks.urdf", &QUIRKS.replace('\n', "\r\n"));
    let out = robocal(&["dh", &urdf, "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
    assert_eq!(v["base_link"], "base-link.0/root");
    assert_eq!(v["tip_link"], "tool");
    assert_eq!(v["rows"][0]["joint"], "shoulder");
    assert_eq!(v["rows"][0]["lower"].as_f64(), Some(-3.0));
    assert_eq!(v["rows"][0]["upper"].as_f64(), Some(3.0));
    assert_eq!(v["rows"][1]["joint"], "elbow/joint-1");
    assert!(v["rows"][1]["lower"].is_null() && v["rows"][1]["upper"].is_null());

    // Closed form: p = (0, 0, 0.5) + Rz(q1)·(0.4, −0.884e-3, 0), R = Rz(q1)·Ry(q2).
    let (q1, q2) = (0.3_f64, -0.7_f64);
    let joints = write(
        dir.path(),
        "q.csv",
        &format!("elbow/joint-1,shoulder\r\n{q2},{q1}\r\n"),
    );
    for model in ["urdf", "dh"] {
        let out = robocal(&["fk", &urdf, "--joints", &joints, "--model", model]);
        assert!(out.status.success(), "{}", stderr(&out));
        let (_, rows) = read_csv(&stdout(&out));
        let rz = nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, q1);
        let p = nalgebra::Vector3::new(0.0, 0.0, 0.5)
            + rz * nalgebra::Vector3::new(0.4, -0.884e-3, 0.0);
        let r = rz * nalgebra::UnitQuaternion::from_euler_angles(0.0, q2, 0.0);
        let q = r.quaternion();
        let sign = if q.w < 0.0 { -1.0 } else { 1.0 };
        let expected = [
            p.x,
            p.y,
            p.z,
            sign * q.w,
            sign * q.i,
            sign * q.j,
            sign * q.k,
        ];
        let (dp, dr) = pose_gap(&rows[0], &expected);
        assert!(dp < 1e-12 && dr < 1e-12, "{model}: {dp:e} m {dr:e} rad");
    }
}

/// A two-joint robot whose second joint is replaced by `second`.
fn small_robot(second: &str) -> String {
    format!(
        r#"<robot name="r">
  <link name="base"/><link name="l1"/><link name="l2"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  {second}
</robot>"#
    )
}

/// Runs `robocal` expecting failure; returns stderr.
fn fails(args: &[&str]) -> String {
    let out = robocal(args);
    assert_eq!(
        out.status.code(),
        Some(2),
        "expected exit 2 for {args:?}: {}",
        stderr(&out)
    );
    assert!(out.stdout.is_empty(), "nothing on stdout on failure");
    let err = stderr(&out);
    assert!(!err.contains("panicked"), "{err}");
    err
}

fn assert_has(haystack: &str, needles: &[&str]) {
    for n in needles {
        assert!(haystack.contains(n), "expected '{n}' in: {haystack}");
    }
}

#[test]
fn chain_errors_name_the_joint_link_or_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let revolute2 = r#"<joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#;

    let f = write(
        d,
        "mimic.urdf",
        &small_robot(
            r#"<joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <axis xyz="0 1 0"/><mimic joint="j1" multiplier="2"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#,
        ),
    );
    assert_has(
        &fails(&["dh", &f]),
        &["mimic.urdf", "j2", "mimics 'j1'", "line 5"],
    );

    let f = write(
        d,
        "floating.urdf",
        &small_robot(
            r#"<joint name="j2" type="floating"><parent link="l1"/><child link="l2"/></joint>"#,
        ),
    );
    assert_has(&fails(&["dh", &f]), &["j2", "floating"]);

    let f = write(
        d,
        "planar.urdf",
        &small_robot(
            r#"<joint name="j2" type="planar"><parent link="l1"/><child link="l2"/><axis xyz="0 0 1"/></joint>"#,
        ),
    );
    assert_has(&fails(&["dh", &f]), &["j2", "planar"]);

    let f = write(
        d,
        "zero.urdf",
        &small_robot(
            r#"<joint name="j2" type="prismatic"><parent link="l1"/><child link="l2"/><axis xyz="0 0 0"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint>"#,
        ),
    );
    assert_has(&fails(&["dh", &f]), &["j2", "zero-length axis"]);

    let ok = write(d, "ok.urdf", &small_robot(revolute2));
    assert_has(
        &fails(&["dh", &ok, "--base", "l2", "--tip", "l1"]),
        &["tip link 'l1' is not below base link 'l2'"],
    );
    assert_has(
        &fails(&["dh", &ok, "--tip", "no_such_link"]),
        &["unknown link 'no_such_link'", "base, l1, l2"],
    );
    assert_has(
        &fails(&["dh", &ok, "--base", "nope"]),
        &["unknown link 'nope'"],
    );
    // A chain of fixed joints only.
    assert_has(
        &fails(&["dh", &ok, "--base", "l2", "--tip", "l2"]),
        &["no moving joint"],
    );

    let branched = small_robot(&format!(
        "{revolute2}<link name=\"l3\"/><joint name=\"j3\" type=\"fixed\"><parent link=\"l1\"/><child link=\"l3\"/></joint>"
    ));
    let f = write(d, "branched.urdf", &branched);
    assert_has(&fails(&["dh", &f]), &["2 leaves", "--tip", "l2, l3"]);
    // With a tip the branch is fine.
    assert!(robocal(&["dh", &f, "--tip", "l3"]).status.success());

    let f = write(
        d,
        "bad.xml",
        "<robot name=\"r\">\n<link name=\"a\">\n</robot>\n",
    );
    assert_has(&fails(&["dh", &f]), &["bad.xml", "malformed XML", "line 3"]);
    let f = write(
        d,
        "xacro.urdf",
        &small_robot(r#"<xacro:arm prefix="left_"/>"#),
    );
    assert_has(&fails(&["dh", &f]), &["xacro", "line 5"]);
    assert_has(
        &fails(&["dh", "/no/such/file.urdf"]),
        &["/no/such/file.urdf", "cannot read"],
    );
}

#[test]
fn fk_joint_file_errors_name_the_file_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let urdf = repo().join("robots/puma560.urdf");
    let urdf = urdf.to_str().unwrap();
    let all = "joint_1,joint_2,joint_3,joint_4,joint_5,joint_6";
    let f = write(
        d,
        "missing.csv",
        "joint_1,joint_2,joint_3,joint_4,joint_5\n0,0,0,0,0\n",
    );
    assert_has(
        &fails(&["fk", urdf, "--joints", &f]),
        &["missing.csv", "no column for joint 'joint_6'"],
    );
    let f = write(d, "unknown.csv", &format!("{all},joint_7\n0,0,0,0,0,0,0\n"));
    assert_has(
        &fails(&["fk", urdf, "--joints", &f]),
        &["unknown.csv", "'joint_7'", "not a moving joint"],
    );
    let f = write(
        d,
        "nan.csv",
        &format!("{all}\n0,0,0,0,0,0\n0,NaN,0,0,0,0\n"),
    );
    assert_has(
        &fails(&["fk", urdf, "--joints", &f]),
        &["nan.csv", "line 3", "joint_2", "finite"],
    );
    let f = write(d, "ragged.csv", &format!("{all}\n0,0,0\n"));
    assert_has(
        &fails(&["fk", urdf, "--joints", &f]),
        &["ragged.csv", "line 2", "3 values"],
    );
    assert_has(
        &fails(&["fk", urdf, "--joints", "/no/such.csv"]),
        &["/no/such.csv"],
    );

    // Within and outside limits: poses for both, a warning for the second.
    let f = write(d, "q.csv", &format!("{all}\n0,0,0,0,0,0\n0,4.5,0,0,0,0\n"));
    let out = robocal(&["fk", urdf, "--joints", &f]);
    assert!(out.status.success());
    let (_, rows) = read_csv(&stdout(&out));
    assert_eq!(rows.len(), 2);
    // PUMA at zero (paper table 1): x = a2 + a3, y = d3, z = d4.
    let (dp, dr) = pose_gap(&rows[0], &[0.615, 0.2, 0.5, 1.0, 0.0, 0.0, 0.0]);
    assert!(dp < 1e-12 && dr < 1e-12);
    assert_has(&stderr(&out), &["q.csv:3", "joint_2", "outside its limits"]);
}

/// The keys a report.json of a simulated run with validation and
/// compensation holds.
fn assert_report_keys(report: &serde_json::Value) {
    for key in [
        "parameters",
        "identifiability",
        "iterations",
        "fit",
        "validation",
        "compensation",
        "termination",
        "outputs",
        "robocal_version",
        "inputs",
        "covariance",
        "residual_dof",
    ] {
        assert!(!report[key].is_null(), "report.{key}");
    }
    let p = &report["parameters"][0];
    for key in ["id", "nominal", "estimate", "std", "status", "truth"] {
        assert!(!p[key].is_null(), "parameters[0].{key}");
    }
    assert_eq!(p["id"], "joint_1.theta");
    for key in [
        "rank",
        "n_params",
        "condition_number",
        "unidentifiable",
        "weak",
    ] {
        assert!(
            !report["identifiability"][key].is_null(),
            "identifiability.{key}"
        );
    }
    for key in ["step_norm", "rms_m", "max_m"] {
        assert!(
            report["iterations"][0][key].is_number(),
            "iterations[0].{key}"
        );
    }
    for section in ["fit", "validation"] {
        for key in [
            "poses",
            "rms_before_m",
            "rms_after_m",
            "max_before_m",
            "max_after_m",
        ] {
            assert!(report[section][key].is_number(), "{section}.{key}");
        }
    }
    for key in [
        "target_m",
        "joint_correction",
        "predicted_error_m",
        "uncertainty_m",
        "true_error_before_m",
        "true_error_after_m",
    ] {
        assert!(
            !report["compensation"]["targets"][0][key].is_null(),
            "compensation.targets[0].{key}"
        );
    }
}

/// `robocal run` writes a report, a saved calibration and a calibrated
/// URDF, atomically, and can be repeated.
#[test]
fn run_writes_report_and_calibrated_urdf() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("out");
    let out_s = out_dir.to_str().unwrap();
    for _ in 0..2 {
        let out = robocal(&["run", "configs/puma.yaml", "--out", out_s]);
        assert!(out.status.success(), "{}", stderr(&out));
        let text = stdout(&out);
        assert_has(
            &text,
            &["mm", "mrad", "validation", "compensation", "report.json"],
        );
    }
    let mut names: Vec<String> = std::fs::read_dir(&out_dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            ".robocal-lock",
            ".robocal-manifest.json",
            "calibration.json",
            "puma560_calibrated.urdf",
            "report.html",
            "report.json",
            "residuals.csv",
            "timing.json"
        ],
        "no temporary files or journal left"
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("report.json")).unwrap())
            .unwrap();
    assert_report_keys(&report);
    // The saved calibration beside it: versioned, and listed by both.
    let calibration: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("calibration.json")).unwrap())
            .unwrap();
    assert_eq!(calibration["schema_version"], 1);
    assert_eq!(report["outputs"]["calibration"], "calibration.json");
    assert_eq!(calibration["outputs"], report["outputs"]);
    assert_eq!(calibration["models"], report["models"]);
    assert_eq!(report["compensation"]["frame"], "base");
    assert_eq!(report["termination"], "converged");
    let outputs = &report["outputs"];
    let timing: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("timing.json")).unwrap())
            .unwrap();
    assert!(Path::new(outputs["timing"].as_str().unwrap()).ends_with("timing.json"));
    assert!(timing["identify_s"].as_f64().unwrap() < 1.0);
    assert!(timing["total_s"].as_f64().unwrap() >= timing["identify_s"].as_f64().unwrap());
    let urdf_path = outputs["calibrated_urdf"].as_str().unwrap();
    assert!(Path::new(urdf_path).ends_with("puma560_calibrated.urdf"));
    assert!(Path::new(outputs["residuals"].as_str().unwrap()).ends_with("residuals.csv"));
}

fn run_fails(dir: &Path, config: &str, code: i32, needles: &[&str]) {
    let cfg = dir.join("bad.yaml");
    std::fs::write(&cfg, config).unwrap();
    let out_dir = dir.join("out");
    let out = robocal(&[
        "run",
        cfg.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(code), "{config}\n{}", stderr(&out));
    let err = stderr(&out);
    assert!(!err.contains("panicked"), "{err}");
    assert_has(&err, needles);
    assert!(!out_dir.exists(), "a failed run must leave no output");
}

/// A PUMA configuration with `measurements` and `extra` sections.
fn puma_config(measurements: &str, extra: &str) -> String {
    format!(
        "robot: {{urdf: {}}}\nparameters: {{identify: [joints.theta, joints.a]}}\nmeasurements:\n{measurements}\n{extra}",
        repo().join("robots/puma560.urdf").display()
    )
}

/// A simulated source with `body` in its braces.
fn sim(body: &str) -> String {
    format!("  type: position\n  noise: {{position: 0.01 mm}}\n  source:\n    simulate: {{{body}}}")
}

#[test]
fn bad_configs_fail_clearly_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let good = puma_config;
    // The baseline is fine: it must succeed.
    let ok = good(&sim("seed: 1, poses: 20"), "");
    std::fs::write(d.join("ok.yaml"), &ok).unwrap();
    let o = robocal(&[
        "run",
        d.join("ok.yaml").to_str().unwrap(),
        "--out",
        d.join("ok-out").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));

    run_fails(
        d,
        &ok.replace("robot: {", "robot: {colour: red, "),
        2,
        &["bad.yaml", "unknown field `colour`", "line 1"],
    );
    run_fails(
        d,
        &format!("{ok}\nextra_section: 1\n"),
        2,
        &["unknown field `extra_section`"],
    );
    run_fails(
        d,
        &ok.replace("[joints.theta, joints.a]", "[joints.theta, joint_9.theta]"),
        2,
        &["unknown parameter id 'joint_9.theta'", "joint_1, joint_2"],
    );
    run_fails(
        d,
        &ok.replace("[joints.theta, joints.a]", "[joint_2.d]"),
        2,
        &["joint_2.d", "hayati"],
    );
    run_fails(
        d,
        &good(
            &sim("seed: 1, poses: 20"),
            "compensation: {joints: [joint_7], targets: [{position: 0.8 0.3 -0.3}]}",
        ),
        2,
        &["compensation.joints", "'joint_7'"],
    );
    run_fails(
        d,
        &ok.replace("position: 0.01 mm", "position: -0.01 mm"),
        2,
        &["noise.position: must be positive"],
    );
    run_fails(
        d,
        &ok.replace("position: 0.01 mm", "position: 0 mm"),
        2,
        &["noise.position: must be positive"],
    );
    run_fails(
        d,
        &ok.replace("position: 0.01 mm", "position: 0.01 mrad"),
        2,
        &["noise.position", "expected a length"],
    );
}

#[test]
fn bad_config_values_fail_clearly_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let good = puma_config;
    let ok = good(&sim("seed: 1, poses: 20"), "");
    let urdf = repo().join("robots/puma560.urdf");
    run_fails(
        d,
        &good(&sim("seed: 1, poses: 0"), ""),
        2,
        &["poses and batches must be at least 1"],
    );
    run_fails(
        d,
        &good(&sim("seed: 1, poses: 3"), ""),
        2,
        &["9 equations", "12 parameters", "at least 4 poses"],
    );
    run_fails(
        d,
        &good(
            &sim("seed: 1, poses: 20, deviations: {joint_1.theta: 2 mm}"),
            "",
        ),
        2,
        &["joint_1.theta", "expected an angle"],
    );
    run_fails(
        d,
        &good(
            &sim("seed: 1, poses: 20, deviations: {joint_1.nope: 2 mm}"),
            "",
        ),
        2,
        &["joint_1.nope"],
    );
    run_fails(
        d,
        &good(&sim("seed: one, poses: 20"), ""),
        2,
        &["seed", "invalid type"],
    );
    run_fails(
        d,
        &ok.replace(&urdf.display().to_string(), "/no/such/robot.urdf"),
        2,
        &["/no/such/robot.urdf", "cannot read"],
    );
    run_fails(d, "robot: [", 2, &["bad.yaml"]);
    run_fails(d, "", 2, &["bad.yaml"]);
    // strict selection with a parameter that trades with another: exit 1, named.
    run_fails(
        d,
        &good(&sim("seed: 1, poses: 20"), "solver: {select: strict}")
            .replace("[joints.theta, joints.a]", "[joints.theta, base.rz]"),
        1,
        &["select: strict", "base.rz", "trades with joint_1.theta"],
    );
    let missing = robocal(&["run", "/no/such/config.yaml"]);
    assert_eq!(missing.status.code(), Some(2));
    assert_has(&stderr(&missing), &["/no/such/config.yaml"]);
}

#[test]
fn outputs_never_overwrite_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let robot_dir = dir.path().join("robot");
    std::fs::create_dir(&robot_dir).unwrap();
    let urdf = robot_dir.join("arm.urdf");
    std::fs::copy(repo().join("robots/puma560.urdf"), &urdf).unwrap();
    let cfg = dir.path().join("c.yaml");
    std::fs::write(
        &cfg,
        "robot: {urdf: robot/arm.urdf}\nparameters: {identify: [joints.a]}\nmeasurements:\n  type: position\n  noise: {position: 0.01 mm}\n  source: {simulate: {seed: 1, poses: 10}}\noutput: {urdf: arm.urdf}\n",
    )
    .unwrap();
    let before = std::fs::read(&urdf).unwrap();
    let out = robocal(&[
        "run",
        cfg.to_str().unwrap(),
        "--out",
        robot_dir.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert_has(&stderr(&out), &["input file"]);
    assert_eq!(std::fs::read(&urdf).unwrap(), before);
    assert!(!robot_dir.join("report.json").exists());
    // --out naming the input file itself.
    let out = robocal(&[
        "run",
        cfg.to_str().unwrap(),
        "--out",
        urdf.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert_has(
        &stderr(&out),
        &["arm.urdf", "is an input file, not a folder"],
    );
    assert_eq!(std::fs::read(&urdf).unwrap(), before);
}

/// A tip link that is the child of the last moving joint cannot carry a tool
/// change: naming tool parameters is refused, shorthands leave them out.
#[test]
fn tool_parameters_need_a_fixed_tip_joint() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = repo().join("tests/data/mocap/ur10_robot.urdf");
    let cfg = |identify: &str| {
        format!(
            "robot: {{urdf: {}, tip: wrist_3_link}}\nparameters: {{identify: [{identify}]}}\nmeasurements:\n  type: position\n  point: 0 0 0.1\n  noise: {{position: 0.01 mm}}\n  source: {{simulate: {{seed: 2, poses: 40, random: {{length: 1 mm, angle: 1 mrad}}}}}}\n",
            urdf.display()
        )
    };
    run_fails(
        dir.path(),
        &cfg("joints.theta, tool.x"),
        2,
        &["tool.x cannot be written", "wrist_3_link"],
    );
    let path = dir.path().join("ok.yaml");
    std::fs::write(&path, cfg("all")).unwrap();
    let out = robocal(&[
        "run",
        path.to_str().unwrap(),
        "--out",
        dir.path().join("o").to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_has(
        &stdout(&out),
        &["note: left out", "tool.x", "wrist_3_joint.a"],
    );
}

/// Measurement files in the shared datasets' layout; their errors name the file.
#[test]
fn measurement_file_errors_name_file_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let urdf = repo().join("tests/data/mocap/ur10_robot.urdf");
    let data =
        std::fs::read_to_string(repo().join("tests/data/mocap/ur10_measurements.csv")).unwrap();
    let cfg = |csv: &str| {
        format!(
            "robot: {{urdf: {}, base: world, tip: wrist_3_link}}\nparameters: {{identify: [joints.theta]}}\nmeasurements:\n  type: pose\n  noise: {{position: 2 mm, orientation: 10 mrad}}\n  source: {{file: {{path: {csv}}}}}\n",
            urdf.display()
        )
    };
    let write_csv = |name: &str, text: &str| {
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        p.display().to_string()
    };
    let no_joint = write_csv("nojoint.csv", &data.replace("elbow_joint", "elbow"));
    run_fails(
        d,
        &cfg(&no_joint),
        2,
        &["nojoint.csv", "no column for joint 'elbow_joint'"],
    );
    let mut lines: Vec<String> = data.lines().map(str::to_string).collect();
    lines[3] = lines[3].replacen("0.", "NaN", 1);
    let nan = write_csv("nan.csv", &(lines.join("\n") + "\n"));
    run_fails(d, &cfg(&nan), 2, &["nan.csv", "line 4"]);
    run_fails(d, &cfg("/no/such.csv"), 2, &["/no/such.csv", "cannot read"]);
    // The file as shipped loads and calibrates.
    let ok = d.join("ok.yaml");
    std::fs::write(
        &ok,
        cfg(&repo()
            .join("tests/data/mocap/ur10_measurements.csv")
            .display()
            .to_string()),
    )
    .unwrap();
    let out = robocal(&[
        "run",
        ok.to_str().unwrap(),
        "--out",
        d.join("o").to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_has(&stdout(&out), &["frames fitted", "noise estimated"]);
}

/// A configuration and a measurement file saved with a byte-order mark,
/// the file with a timestamp and a quoted label column that
/// `ignore_extra_columns` skips unparsed.
#[test]
fn a_bom_and_skipped_timestamp_columns_are_accepted() {
    let dir = tempfile::tempdir().unwrap();
    let data =
        std::fs::read_to_string(repo().join("tests/data/mocap/ur10_measurements.csv")).unwrap();
    let stamped: String = data
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 0 {
                format!("time,\"label\",{l}\n")
            } else {
                format!("2026-12-15T06:{i:02}:00Z,\"pose {i}, arm\",{l}\n")
            }
        })
        .collect();
    // Spreadsheet exports begin with a BOM too.
    std::fs::write(dir.path().join("m.csv"), format!("\u{feff}{stamped}")).unwrap();
    let text = std::fs::read_to_string(repo().join("configs/ur10-mocap.yaml"))
        .unwrap()
        .replace(
            "../tests/data/mocap/ur10_robot.urdf",
            repo()
                .join("tests/data/mocap/ur10_robot.urdf")
                .to_str()
                .unwrap(),
        )
        .replace("../tests/data/mocap/ur10_measurements.csv", "m.csv")
        .replace(
            "units: {length: m, angle: rad}",
            "units: {length: m, angle: rad}\n      ignore_extra_columns: true",
        )
        .replace("validation:\n  loo: true\n", "");
    std::fs::write(dir.path().join("c.yaml"), format!("\u{feff}{text}")).unwrap();
    let out = dir.path().join("o");
    let o = robocal(&[
        "run",
        dir.path().join("c.yaml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["measurement"]["source"]["rows"], 23);
}

/// The small frictions of a first session: each gets a message that says
/// what is expected, and exit 2 (bad input).
#[test]
fn first_session_slips_say_what_is_expected() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let code = |args: &[&str]| robocal(args).status.code();
    // A link-name typo: the nearest link is suggested.
    let puma = repo().join("robots/puma560.urdf").display().to_string();
    assert_has(
        &fails(&["dh", &puma, "--tip", "link6"]),
        &["unknown link 'link6' (did you mean 'link_6'?)"],
    );
    // `--joints` with values instead of a file.
    let o = robocal(&["fk", &puma, "--joints", "0,0,0,0,0,0"]);
    assert_eq!(o.status.code(), Some(2));
    assert_has(
        &stderr(&o),
        &[
            "no such file",
            "--joints takes a CSV file",
            "joint_1, joint_2",
        ],
    );
    // plan's usage names both ways to size a plan.
    let o = robocal(&["plan", "configs/puma.yaml"]);
    assert_eq!(o.status.code(), Some(2));
    assert_has(&stderr(&o), &["--poses <K>|--target-rms <LENGTH>"]);

    // `robocal report` takes the run's folder, as export and compensate do;
    // without its residuals.csv the report says the file is needed there.
    let out = d.join("run");
    binary::run_into("configs/puma.yaml", &out);
    let page = std::fs::read(out.join("report.html")).unwrap();
    std::fs::remove_file(out.join("report.html")).unwrap();
    assert_eq!(code(&["report", out.to_str().unwrap()]), Some(0));
    assert_eq!(std::fs::read(out.join("report.html")).unwrap(), page);
    let alone = d.join("alone");
    std::fs::create_dir(&alone).unwrap();
    std::fs::copy(out.join("report.json"), alone.join("report.json")).unwrap();
    let o = robocal(&["report", alone.join("report.json").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert_has(
        &stderr(&o),
        &["residuals.csv, which must sit beside it", "is missing"],
    );
    let o = robocal(&["report", d.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert_has(&stderr(&o), &["a folder without report.json"]);
    // A report.json an editor saved with a byte-order mark renders the same page.
    let bom = d.join("bom");
    std::fs::create_dir(&bom).unwrap();
    let mut text = b"\xef\xbb\xbf".to_vec();
    text.extend(std::fs::read(out.join("report.json")).unwrap());
    std::fs::write(bom.join("report.json"), text).unwrap();
    std::fs::copy(out.join("residuals.csv"), bom.join("residuals.csv")).unwrap();
    assert_eq!(code(&["report", bom.to_str().unwrap()]), Some(0));
    assert_eq!(std::fs::read(bom.join("report.html")).unwrap(), page);

    // An export format that does not fit the chain is a bad request.
    let o = robocal(&["export", out.to_str().unwrap(), "--format", "ur-kinematics"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_has(
        &stderr(&o),
        &["ur-kinematics is for a chain laid out as ur_description's"],
    );
}
