//! The calibrated URDF is the input with only the joints whose kinematics
//! changed rewritten: a joint whose origin moved by less than
//! `robocal_model::export::UNCHANGED` in every element of its translation
//! and rotation matrix keeps its input bytes, a rewritten one keeps the rpy
//! branch it was written in, and the joint-origins export lists exactly the
//! rewritten joints. Checked on the shipped real-data calibrations and on a
//! simulation of every URDF under robots/ and tests/data/vendor with
//! deviations on one joint and only that joint's parameters identified.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

mod support;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use robocal_model::export::{non_exportable, UNCHANGED};
use robocal_model::urdf::{parse_str, RobotTree};
use robocal_model::{KinematicModel, Param};
use support::{repo, run_file};

/// Largest element difference of two origins' translations and rotation
/// matrices.
fn element_change(a: &nalgebra::Isometry3<f64>, b: &nalgebra::Isometry3<f64>) -> f64 {
    let dt = (a.translation.vector - b.translation.vector).amax();
    let ra = a.rotation.to_rotation_matrix().into_inner();
    let rb = b.rotation.to_rotation_matrix().into_inner();
    dt.max((ra - rb).amax())
}

/// The text of joint `name`'s element in `text` (parsed as `tree`).
fn element<'a>(text: &'a str, tree: &RobotTree, name: &str) -> &'a str {
    &text[tree.joint(name).unwrap().span.clone()]
}

/// `text` with every joint element cut out: what lies between them.
fn between_joints(text: &str, tree: &RobotTree, names: &[String]) -> String {
    let mut spans: Vec<_> = names
        .iter()
        .map(|n| tree.joint(n).unwrap().span.clone())
        .collect();
    spans.sort_by_key(|s| s.start);
    let mut out = String::new();
    let mut at = 0;
    for s in spans {
        out += &text[at..s.start];
        at = s.end;
    }
    out + &text[at..]
}

/// Checks `output` against `input`: every byte outside joint elements is
/// the same; a joint whose origin changed by at most [`UNCHANGED`] is
/// byte-identical; a rewritten joint keeps each written rpy angle within
/// π of its written value. Returns the rewritten joints.
fn rewritten(input: &str, output: &str) -> BTreeSet<String> {
    let (a, b) = (parse_str(input).unwrap(), parse_str(output).unwrap());
    let names: Vec<String> = a.joints.iter().map(|j| j.name.clone()).collect();
    assert_eq!(
        between_joints(input, &a, &names),
        between_joints(output, &b, &names),
        "bytes outside the joints changed"
    );
    let mut out = BTreeSet::new();
    for n in &names {
        let (ja, jb) = (a.joint(n).unwrap(), b.joint(n).unwrap());
        let change = element_change(&ja.origin, &jb.origin);
        if change <= UNCHANGED {
            assert_eq!(
                element(input, &a, n),
                element(output, &b, n),
                "joint {n} changed by {change:e} only, yet was rewritten"
            );
        } else if element(input, &a, n) != element(output, &b, n) {
            if ja.origin_span.is_some() {
                for (w, v) in ja.origin_xyz_rpy.rpy.iter().zip(&jb.origin_xyz_rpy.rpy) {
                    assert!(
                        (w - v).abs() <= std::f64::consts::PI + 1e-9,
                        "joint {n}: rpy {:?} rewritten as {:?}, another branch",
                        ja.origin_xyz_rpy.rpy,
                        jb.origin_xyz_rpy.rpy
                    );
                }
            }
            out.insert(n.clone());
        }
    }
    out
}

/// The joints the joint-origins export lists.
fn listed(joint_origins_yaml: &str) -> BTreeSet<String> {
    #[derive(serde::Deserialize)]
    struct File {
        joints: std::collections::BTreeMap<String, serde_json::Value>,
    }
    let f: File = serde_yaml::from_str(joint_origins_yaml).unwrap();
    f.joints.into_keys().collect()
}

/// The calibrated URDF and joint_origins.yaml of a run.
fn outputs(config: &Path) -> (String, String, String) {
    let run = run_file(config);
    assert!(run.problems.is_empty(), "{config:?}: {:?}", run.problems);
    let origins = run
        .exports
        .files
        .iter()
        .find(|(n, _)| n.ends_with("joint_origins.yaml"))
        .map(|(_, t)| t.clone())
        .expect("joint_origins.yaml");
    let urdf = std::fs::read_to_string(&run.setup.robot.urdf.path).unwrap();
    (urdf, run.calibrated_urdf, origins)
}

#[test]
fn real_data_calibrations_rewrite_only_the_joints_that_changed() {
    let dir = tempfile::tempdir().unwrap();
    for name in [
        "ur10-mocap.yaml",
        "tiago-mocap.yaml",
        "tiago-mocap-3markers.yaml",
    ] {
        let text = std::fs::read_to_string(repo().join("configs").join(name)).unwrap();
        let data = repo().join("tests/data/mocap");
        let text = text
            .replace("../tests/data/mocap", data.to_str().unwrap())
            // The calibration is what is checked; the folds add nothing here.
            .replace("validation:\n  loo: true", "")
            + "\noutput: {formats: [joint-origins]}\n";
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        let (input, output, origins) = outputs(&path);
        let changed = rewritten(&input, &output);
        assert!(!changed.is_empty(), "{name}: nothing calibrated");
        assert_eq!(listed(&origins), changed, "{name}");
        // (The UR10's chosen model is now every joint parameter under the
        // prior, which moves every joint from the shoulder lift on; the
        // frames-only case below keeps every byte.)
    }
    // Frames alone: the robot is the nominal one, and no joint is rewritten.
    let text = std::fs::read_to_string(repo().join("configs/ur10-mocap.yaml")).unwrap();
    let data = repo().join("tests/data/mocap");
    let text = text
        .replace("../tests/data/mocap", data.to_str().unwrap())
        .replace("validation:\n  loo: true", "")
        .replace("identify: [joints]", "identify: [frames]");
    let path = dir.path().join("frames.yaml");
    std::fs::write(&path, text).unwrap();
    let run = run_file(&path);
    let input = std::fs::read_to_string(&run.setup.robot.urdf.path).unwrap();
    assert!(rewritten(&input, &run.calibrated_urdf).is_empty());
}

/// Every URDF under robots/ (its own root and leaf) and tests/data/vendor
/// (manifest.csv's chains): (file, base, tip).
fn urdfs() -> Vec<(PathBuf, Option<String>, Option<String>)> {
    let mut out: Vec<_> = std::fs::read_dir(repo().join("robots"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "urdf"))
        .map(|p| (p, None, None))
        .collect();
    out.sort();
    let vendor = repo().join("tests/data/vendor");
    let manifest = std::fs::read_to_string(vendor.join("manifest.csv")).unwrap();
    for line in manifest.lines().skip(1) {
        let cells: Vec<&str> = line.split(',').collect();
        out.push((
            vendor.join(cells[1]),
            Some(cells[2].to_string()),
            Some(cells[3].to_string()),
        ));
    }
    out
}

#[test]
fn a_one_joint_calibration_of_every_shipped_urdf_rewrites_that_joint_only() {
    let dir = tempfile::tempdir().unwrap();
    let mut checked = 0;
    for (k, (urdf, base, tip)) in urdfs().into_iter().enumerate() {
        let chain = robocal_model::load_chain(&urdf, base.as_deref(), tip.as_deref()).unwrap();
        let model = KinematicModel::from_chain(&chain);
        let blocked = non_exportable(&chain, &model);
        // The middle moving joint: away from the base and the tool frames.
        let j = chain.dof() / 2;
        let ids: Vec<String> = model
            .parameters()
            .into_iter()
            .filter(|p| matches!(p, Param::Row(r, _) if *r == j) && !blocked.contains(p))
            .map(|p| model.param_id(p))
            .collect();
        assert!(!ids.is_empty(), "{urdf:?}");
        let deviations: Vec<String> = ids
            .iter()
            .map(|id| {
                let length = id.ends_with(".d") || id.ends_with(".a");
                format!("{id}: {}", if length { "0.4 mm" } else { "0.8 mrad" })
            })
            .collect();
        let robot = match (&base, &tip) {
            (Some(b), Some(t)) => format!("{{urdf: {}, base: {b}, tip: {t}}}", urdf.display()),
            _ => format!("{{urdf: {}}}", urdf.display()),
        };
        let config = format!(
            "robot: {robot}\nparameters: {{identify: [{}]}}\nmeasurements:\n  type: position\n  \
             point: 50 20 100 mm\n  noise: {{position: 0.01 mm}}\n  frames: known\n  source: \
             {{simulate: {{seed: 3, poses: 30, validation_poses: 0, deviations: {{{}}}}}}}\n\
             output: {{formats: [joint-origins]}}\n",
            ids.join(", "),
            deviations.join(", ")
        );
        let path = dir.path().join(format!("c{k}.yaml"));
        std::fs::write(&path, config).unwrap();
        let (input, output, origins) = outputs(&path);
        let changed = rewritten(&input, &output);
        // Row j's θ and d sit in joint j's origin, its a, α (β) in the next
        // joint of the path that moves, or the tool's fixed joint.
        let mut allowed = BTreeSet::from([chain.joints[j].name.clone()]);
        let at = chain
            .path
            .iter()
            .position(|n| *n == chain.joints[j].name)
            .unwrap();
        let next = chain.path[at + 1..]
            .iter()
            .find(|n| chain.joints.iter().any(|m| &m.name == *n))
            .or(chain.path.last());
        allowed.extend(next.cloned());
        assert!(
            changed.is_subset(&allowed) && !changed.is_empty(),
            "{urdf:?}: joint {} calibrated, rewrote {changed:?}",
            chain.joints[j].name
        );
        assert_eq!(listed(&origins), changed, "{urdf:?}");
        checked += 1;
    }
    assert!(checked >= 15, "{checked} URDFs");
}
