//! End-to-end tests: run the real `robocal` binary on files in temporary
//! directories and check its output against independent expectations.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn robocal(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_robocal"))
        .args(args)
        .current_dir(repo())
        .output()
        .expect("run robocal")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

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
