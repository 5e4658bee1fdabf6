//! URDF loading and DH conversion on arbitrary bytes. Oracles: the DH model
//! reproduces the URDF chain's forward kinematics, and an exported URDF
//! (nominal values) loads again and reproduces it too.
#![no_main]

use libfuzzer_sys::fuzz_target;
use robocal_model::frame::pose_distance;
use robocal_model::{chain_fk, export, tip_pose, urdf, KinematicModel, SerialChain, Workspace};

fuzz_target!(|data: &[u8]| {
    let Ok(tree) = urdf::parse_bytes(data) else {
        return;
    };
    let source = String::from_utf8_lossy(data);
    let root = tree.root().to_string();
    for tip in tree.leaves_below(&root).into_iter().take(4) {
        let Ok(chain) = SerialChain::from_tree(&tree, None, Some(tip)) else {
            continue;
        };
        let model = KinematicModel::from_chain(&chain);
        let q: Vec<f64> = (0..chain.dof()).map(|i| 0.7 * i as f64 - 1.1).collect();
        check_same_fk(&chain, &model, &q);
        if let Ok(text) = export::calibrated_urdf(&source, &tree, &chain, &model, &model) {
            let again = urdf::parse_str(&text).expect("exported URDF loads");
            let chain2 =
                SerialChain::from_tree(&again, Some(&model.base_link), Some(tip)).expect("chain");
            let (dp, dr) = pose_distance(&chain_fk(&chain, &q), &chain_fk(&chain2, &q));
            let scale = scale_of(&chain, &q);
            assert!(dp <= 1e-9 * scale && dr <= 1e-9, "export changed FK: {dp} m {dr} rad");
        }
    }
});

/// Sum of the joint frames' distances from the base (m), plus 1.
fn scale_of(chain: &SerialChain, q: &[f64]) -> f64 {
    1.0 + chain
        .joint_frames(q)
        .iter()
        .map(|f| f.translation.vector.norm())
        .sum::<f64>()
}

fn check_same_fk(chain: &SerialChain, model: &KinematicModel, q: &[f64]) {
    let mut ws = Workspace::new(model);
    let (dp, dr) = pose_distance(&chain_fk(chain, q), &tip_pose(model, q, &mut ws));
    let scale = scale_of(chain, q);
    assert!(
        dp <= 1e-9 * scale && dr <= 1e-9,
        "DH differs from URDF: {dp} m {dr} rad (scale {scale} m)"
    );
}
