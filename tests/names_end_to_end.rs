//! Names that mean something to a CSV, YAML or JSON reader (delimiters,
//! quotes, comment markers, YAML indicators, unicode, inner white space),
//! given to every joint and link of a UR5e, through every command: each
//! output robocal writes reads back with a standard parser (the `csv`
//! crate, serde_yaml_ng, serde_json) with the names exactly as in the URDF,
//! and each is accepted as input by the next command (residuals.csv by
//! `robocal report`, poses.csv by a run's `poses_file` and by `robocal
//! compensate --trajectory`). Fixed hostile prefixes and seeded random ones.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

#[path = "support/binary.rs"]
mod binary;
mod support;
use binary::{robocal, stderr};
use rand::{Rng, SeedableRng};
use std::collections::BTreeSet;
use std::path::Path;
use support::repo;

const UR_JOINTS: [&str; 6] = [
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
];

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
        .replace('\'', "&apos;")
}

/// The UR5e with every joint and link name given `prefix`, the joints
/// renamed as ur_description's (so that every export applies).
fn urdf(prefix: &str) -> String {
    let mut text = std::fs::read_to_string(repo().join("robots/ur5e.urdf")).unwrap();
    for (k, j) in UR_JOINTS.iter().enumerate() {
        text = text.replace(&format!("\"joint_{}\"", k + 1), &format!("\"{j}\""));
    }
    let p = xml_escape(prefix);
    // Every joint and link name, and every reference to a link; the
    // robot's own name (which names the calibrated URDF file) stays.
    text.replace("name=\"", &format!("name=\"{p}"))
        .replace(&format!("<robot name=\"{p}"), "<robot name=\"")
        .replace("link=\"", &format!("link=\"{p}"))
}

/// Every string (keys and values) in a YAML or JSON document.
fn strings(v: &serde_json::Value, out: &mut BTreeSet<String>) {
    match v {
        serde_json::Value::String(s) => {
            out.insert(s.clone());
        }
        serde_json::Value::Array(a) => a.iter().for_each(|x| strings(x, out)),
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                out.insert(k.clone());
                strings(x, out);
            }
        }
        _ => {}
    }
}

fn yaml(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap();
    let v: serde_yaml_ng::Value = serde_yaml_ng::from_str(&text)
        .unwrap_or_else(|e| panic!("{}: not YAML: {e}", path.display()));
    serde_json::to_value(v).unwrap()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap())
        .unwrap_or_else(|e| panic!("{}: not JSON: {e}", path.display()))
}

/// A CSV file's header and rows through the `csv` crate (`#` lines are
/// comments, as robocal reads them).
fn csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .from_path(path)
        .unwrap();
    let header = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|x| x.unwrap().iter().map(String::from).collect())
        .collect();
    (header, rows)
}

fn ok(args: &[&str], what: &str) {
    let o = robocal(args);
    assert!(o.status.success(), "{what}: {args:?}: {}", stderr(&o));
}

/// Every export of the run in `run`: parsed, each joint named exactly.
fn exports_read_back(dir: &Path, run: &str, names: &[String], what: &str) {
    // Every export: parsed, each joint named exactly.
    ok(
        &["export", run, "-f", "dh,joint-origins,ur-kinematics"],
        what,
    );
    for (file, holds_names) in [
        ("calibrated_dh.yaml", true),
        ("calibrated_dh.json", true),
        ("joint_origins.yaml", true),
        ("ur_kinematics.yaml", false),
    ] {
        let p = dir.join("run").join(file);
        let v = if file.ends_with(".json") {
            json(&p)
        } else {
            yaml(&p)
        };
        let mut found = BTreeSet::new();
        strings(&v, &mut found);
        if file == "joint_origins.yaml" {
            // The joints whose origin changed: names of the chain, exactly.
            let listed: Vec<&String> = v["joints"].as_object().unwrap().keys().collect();
            assert!(listed.len() >= 4, "{what}: {listed:?}");
            for n in listed {
                assert!(names.contains(n), "{what}: {file} names {n:?}");
            }
        } else if holds_names {
            for n in names {
                assert!(found.contains(n), "{what}: {file} lacks {n:?}: {found:?}");
            }
        }
    }
    let (header, rows) = csv(&dir.join("run/calibrated_dh.csv"));
    let column = header
        .iter()
        .position(|h| h == "frame")
        .expect("frame column");
    let in_csv: Vec<&String> = rows.iter().map(|r| &r[column]).collect();
    for n in names {
        assert!(
            in_csv.contains(&n),
            "{what}: calibrated_dh.csv lacks {n:?}: {in_csv:?}"
        );
    }
}

/// One prefix through every command.
fn through_everything(dir: &Path, prefix: &str) {
    let names: Vec<String> = UR_JOINTS.iter().map(|j| format!("{prefix}{j}")).collect();
    std::fs::write(dir.join("robot.urdf"), urdf(prefix)).unwrap();
    let config = |source: &str| {
        format!(
            "robot: {{urdf: robot.urdf}}\nparameters: {{identify: [joints.theta, joints.a]}}\n\
             measurements:\n  type: position\n  noise: {{position: 0.02 mm}}\n  frames: estimate\n  \
             source: {{simulate: {{seed: 7, {source} validation_poses: 50, \
             random: {{length: 0.5 mm, angle: 0.5 mrad, parameters: [joints.theta, joints.a]}}, \
             frame: {{xyz: 2100 -500 300 mm, rpy: 0 0 150 deg}}, markers: [30 -20 80 mm]}}}}\n"
        )
    };
    let cfg = dir.join("c.yaml");
    std::fs::write(&cfg, config("poses: 30,")).unwrap();
    let d = |n: &str| dir.join(n).to_str().unwrap().to_string();
    let what = format!("prefix {prefix:?}");
    ok(
        &["run", cfg.to_str().unwrap(), "--out", &d("run"), "-q"],
        &what,
    );
    // residuals.csv read back by robocal report, and by the csv crate.
    ok(&["report", &d("run")], &what);
    let (_, residuals) = csv(&dir.join("run/residuals.csv"));
    assert_eq!(residuals.len(), 30 + 50, "{what}: residuals.csv rows");
    exports_read_back(dir, &d("run"), &names, &what);
    // The plan: poses.csv's header is the joints; plan.json names them.
    ok(
        &[
            "plan",
            cfg.to_str().unwrap(),
            "--poses",
            "10",
            "--candidates",
            "200",
            "--out",
            &d("plan"),
        ],
        &what,
    );
    let (header, poses) = csv(&dir.join("plan/poses.csv"));
    assert_eq!(
        header.iter().collect::<BTreeSet<_>>(),
        names.iter().collect::<BTreeSet<_>>(),
        "{what}: poses.csv header"
    );
    assert_eq!(poses.len(), 10);
    let mut found = BTreeSet::new();
    strings(&json(&dir.join("plan/plan.json")), &mut found);
    for n in &names {
        assert!(found.contains(n), "{what}: plan.json lacks {n:?}");
    }
    // poses.csv as the next run's poses, and as a trajectory to compensate.
    let planned = dir.join("planned.yaml");
    std::fs::write(&planned, config("poses_file: plan/poses.csv,")).unwrap();
    // (Ten poses: a statistical verdict is not the point here.)
    ok(
        &[
            "run",
            planned.to_str().unwrap(),
            "--out",
            &d("planned"),
            "-q",
            "--allow-poor",
        ],
        &what,
    );
    let out = dir.join("program/compensated.csv");
    ok(
        &[
            "compensate",
            "--calibration",
            &d("run"),
            "--trajectory",
            &d("plan/poses.csv"),
            "-o",
            out.to_str().unwrap(),
            "-q",
        ],
        &what,
    );
    let (header, rows) = csv(&out);
    for n in &names {
        assert!(
            header.contains(n),
            "{what}: compensated.csv header lacks {n:?}: {header:?}"
        );
    }
    assert_eq!(rows.len(), 10, "{what}: compensated rows");
    let flag = header.iter().position(|h| h == "flag").unwrap();
    assert!(
        rows.iter()
            .all(|r| r[flag].is_empty() || r[flag] == "singular"),
        "{what}: {rows:?}"
    );
}

#[test]
fn hostile_names_round_trip_through_every_command() {
    let fixed = [
        "a,b\"c ",
        "x#y: ",
        "- [{}]&*!|>'%@`",
        "ü 日本 ",
        "'q'\"",
        "=1+2;",
        "1e3 ",
        "? ~ null ",
    ];
    // Seeded random prefixes from the same alphabet, and letters.
    let alphabet: Vec<char> = ",;\"'#:-[]{}&*!|>%@`?~= \\/üß日本ⓐ".chars().collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(24);
    let random: Vec<String> = (0..4)
        .map(|_| {
            let n = rng.random_range(2..8);
            let mut s: String = (0..n)
                .map(|_| alphabet[rng.random_range(0..alphabet.len())])
                .collect();
            // A name may not begin with white space or '#' (refused at load).
            s.insert(0, 'p');
            s
        })
        .collect();
    for (k, prefix) in fixed
        .iter()
        .map(|s| s.to_string())
        .chain(random)
        .enumerate()
    {
        let dir = tempfile::tempdir().unwrap();
        let _ = k;
        through_everything(dir.path(), &prefix);
    }
}
