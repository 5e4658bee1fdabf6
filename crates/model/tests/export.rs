//! The calibrated URDF: FK of the re-parsed file equals the calibrated
//! model's, only joint origins change, and a joint-zero offset becomes a
//! rotation about that joint's own axis.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

mod common;

use common::{random_q, random_relations, random_urdf};
use nalgebra::{Isometry3, UnitQuaternion};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robocal_model::export::{calibrated_urdf, non_exportable};
use robocal_model::frame::pose_distance;
use robocal_model::{
    chain_fk, tip_pose, urdf, KinematicModel, Param, RowParam, SerialChain, Workspace,
};

/// Text outside every joint's `<origin>` element (and whitespace before an
/// inserted one), which calibration must leave byte for byte.
fn outside_origins(text: &str) -> String {
    let tree = urdf::parse_str(text).unwrap();
    let mut spans: Vec<_> = tree
        .joints
        .iter()
        .filter_map(|j| j.origin_span.clone())
        .collect();
    spans.sort_by_key(|s| s.start);
    let mut rest = String::new();
    let mut at = 0;
    for s in spans {
        rest.push_str(text[at..s.start].trim_end());
        at = s.end;
    }
    rest.push_str(&text[at..]);
    rest
}

fn perturbed(
    model: &KinematicModel,
    blocked: &[Param],
    rng: &mut impl Rng,
    size: f64,
) -> KinematicModel {
    let mut m = model.clone();
    for p in model.parameters() {
        if !blocked.contains(&p) {
            m.set(p, m.get(p) + size * rng.random_range(-1.0..1.0));
        }
    }
    m
}

fn check_export(
    text: &str,
    chain: &SerialChain,
    calibrated: &KinematicModel,
    rng: &mut impl Rng,
    what: &str,
) -> String {
    let model = KinematicModel::from_chain(chain);
    let tree = urdf::parse_str(text).unwrap();
    let out = calibrated_urdf(text, &tree, chain, &model, calibrated)
        .unwrap_or_else(|e| panic!("{what}: {e}"));
    let again = SerialChain::from_tree(
        &urdf::parse_str(&out).unwrap(),
        Some(&chain.base_link),
        Some(&chain.tip_link),
    )
    .unwrap();
    let mut ws = Workspace::new(calibrated);
    for _ in 0..20 {
        let q = random_q(rng, calibrated);
        let (dp, dr) = pose_distance(&chain_fk(&again, &q), &tip_pose(calibrated, &q, &mut ws));
        assert!(dp < 1e-9 && dr < 1e-9, "{what}: {dp:e} m {dr:e} rad");
    }
    // Joint axes are never rewritten.
    for (a, b) in chain.joints.iter().zip(&again.joints) {
        assert!(
            (a.axis.into_inner() - b.axis.into_inner()).norm() < 1e-15,
            "{what}: axis of {}",
            a.name
        );
    }
    assert_eq!(
        outside_origins(text),
        outside_origins(&out),
        "{what}: bytes outside origins changed"
    );
    out
}

#[test]
fn random_chains_export_exactly() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for case in 0..300 {
        let n = rng.random_range(1..=8);
        let relations = random_relations(&mut rng, n);
        let text = random_urdf(&mut rng, &relations, 0.25);
        let chain = SerialChain::from_tree(&urdf::parse_str(&text).unwrap(), None, None).unwrap();
        let model = KinematicModel::from_chain(&chain);
        let blocked = non_exportable(&chain, &model);
        let calibrated = perturbed(&model, &blocked, &mut rng, 0.01);
        check_export(
            &text,
            &chain,
            &calibrated,
            &mut rng,
            &format!("case {case}"),
        );
    }
}

#[test]
fn vendor_urdfs_export_exactly() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/vendor");
    let manifest = std::fs::read_to_string(dir.join("manifest.csv")).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    for line in manifest.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let text = std::fs::read_to_string(dir.join(f[1])).unwrap();
        let chain =
            SerialChain::from_tree(&urdf::parse_str(&text).unwrap(), Some(f[2]), Some(f[3]))
                .unwrap();
        let model = KinematicModel::from_chain(&chain);
        let blocked = non_exportable(&chain, &model);
        let calibrated = perturbed(&model, &blocked, &mut rng, 2e-3);
        check_export(&text, &chain, &calibrated, &mut rng, f[0]);
    }
}

/// Changing only joint k's zero offset by δ rewrites only joint k's origin,
/// as origin · Rot(axis_k, δ) (right-handed about the URDF axis).
#[test]
fn joint_zero_offset_is_a_rotation_about_the_joint_axis() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/vendor");
    let text = std::fs::read_to_string(dir.join("panda.urdf")).unwrap();
    let tree = urdf::parse_str(&text).unwrap();
    let chain = SerialChain::from_tree(&tree, Some("panda_link0"), Some("panda_hand_tcp")).unwrap();
    let model = KinematicModel::from_chain(&chain);
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    for k in 0..chain.dof() {
        let delta = 0.01;
        let mut calibrated = model.clone();
        calibrated.set(Param::Row(k, RowParam::Theta), model.rows[k].theta + delta);
        let out = check_export(&text, &chain, &calibrated, &mut rng, "panda");
        let new_tree = urdf::parse_str(&out).unwrap();
        for joint in &tree.joints {
            let new = new_tree.joint(&joint.name).unwrap();
            let (dp, dr) = pose_distance(&joint.origin, &new.origin);
            if joint.name == chain.joints[k].name {
                let axis = chain.joints[k].axis;
                let expected = joint.origin
                    * Isometry3::from_parts(
                        Default::default(),
                        UnitQuaternion::from_axis_angle(&axis, delta),
                    );
                let (ep, er) = pose_distance(&expected, &new.origin);
                assert!(
                    ep < 1e-15 && er < 1e-15,
                    "joint {}: {ep:e} m {er:e} rad",
                    joint.name
                );
            } else {
                assert!(dp == 0.0 && dr == 0.0, "joint {} changed", joint.name);
            }
        }
    }
}
