//! Property tests: the DH/Hayati model reproduces the URDF's forward
//! kinematics exactly, and the analytic Jacobians equal finite differences.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

mod common;

use common::{random_q, random_relations, random_urdf, Relation, RELATIONS};
use nalgebra::{DMatrix, Isometry3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robocal_model::frame::{pose_distance, rotation_distance};
use robocal_model::{
    chain_fk, joint_jacobian, parameter_jacobian, tip_pose, urdf, Convention, JointKind,
    KinematicModel, SerialChain, Workspace,
};

const TOL: f64 = 1e-12;

fn model_of(text: &str) -> (SerialChain, KinematicModel) {
    let tree = urdf::parse_str(text).unwrap_or_else(|e| panic!("{e}\n{text}"));
    let chain = SerialChain::from_tree(&tree, None, None).unwrap();
    let model = KinematicModel::from_chain(&chain);
    (chain, model)
}

fn assert_same_fk(chain: &SerialChain, model: &KinematicModel, q: &[f64], what: &str) {
    let mut ws = Workspace::new(model);
    let a = chain_fk(chain, q);
    let b = tip_pose(model, q, &mut ws);
    let (dp, dr) = pose_distance(&a, &b);
    assert!(
        dp < TOL && dr < TOL,
        "{what}: URDF and DH FK differ by {dp:e} m, {dr:e} rad at q = {q:?}\n{model:#?}"
    );
}

#[test]
fn random_chains_dh_fk_equals_urdf_fk() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut seen = std::collections::HashSet::new();
    let (mut hayati, mut dh, mut prismatic) = (0, 0, 0);
    let mut max_d: f64 = 0.0;
    for case in 0..1500 {
        let n = rng.random_range(1..=9);
        let relations = random_relations(&mut rng, n);
        seen.extend(relations.iter().skip(1).map(|r| format!("{r:?}")));
        let text = random_urdf(&mut rng, &relations, 0.25);
        let (chain, model) = model_of(&text);
        assert_eq!(model.dof(), n);
        for row in &model.rows {
            match row.convention {
                Convention::Hayati => hayati += 1,
                Convention::Dh => dh += 1,
            }
            if row.kind == JointKind::Prismatic {
                prismatic += 1;
            }
            max_d = max_d.max(row.d.abs());
        }
        assert_same_fk(
            &chain,
            &model,
            &vec![0.0; n],
            &format!("case {case} at zero"),
        );
        for _ in 0..4 {
            let q = random_q(&mut rng, &model);
            assert_same_fk(&chain, &model, &q, &format!("case {case}"));
        }
    }
    // The generator did exercise every case.
    assert_eq!(seen.len(), RELATIONS.len(), "{seen:?}");
    assert!(
        hayati > 500 && dh > 500 && prismatic > 500,
        "{hayati} {dh} {prismatic}"
    );
    // No parameter blows up: offsets are at most 0.6 m and near-parallel rows are
    // hayati, so d stays within a few metres (sin ≥ 0.1 bounds it by ~10×).
    assert!(max_d < 20.0, "max |d| = {max_d}");
}

#[test]
fn near_parallel_axes_never_blow_up_d() {
    // Axes 1e-7 .. 0.2 rad from parallel with a 0.3 m offset: standard DH would
    // put d near 0.3 / sin(angle), up to 3e6 m.
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for _ in 0..200 {
        let relations = [
            Relation::Skew,
            Relation::NearParallel,
            Relation::NearParallel,
        ];
        let (chain, model) = model_of(&random_urdf(&mut rng, &relations, 0.0));
        for row in &model.rows {
            assert!(row.d.abs() < 10.0, "{row:?}");
            assert!(row.beta.abs() < 0.11, "{row:?}");
        }
        let q = random_q(&mut rng, &model);
        assert_same_fk(&chain, &model, &q, "near-parallel");
    }
}

/// Every URDF under robots/, at random configurations within limits.
#[test]
fn robots_directory_dh_fk_equals_urdf_fk() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots");
    let mut count = 0;
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("urdf") {
            continue;
        }
        let chain = robocal_model::load_chain(&path, None, None)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let model = KinematicModel::from_chain(&chain);
        for _ in 0..200 {
            let q: Vec<f64> = chain
                .joints
                .iter()
                .map(|j| rng.random_range(j.lower.unwrap_or(-3.1)..=j.upper.unwrap_or(3.1)))
                .collect();
            assert_same_fk(&chain, &model, &q, &path.display().to_string());
        }
        count += 1;
    }
    assert!(count >= 1);
}

/// The PUMA 560 of the paper's table 1 comes back exactly.
#[test]
fn puma560_urdf_gives_paper_table() {
    use std::f64::consts::FRAC_PI_2;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/puma560.urdf");
    let chain = robocal_model::load_chain(&path, None, None).unwrap();
    let model = KinematicModel::from_chain(&chain);
    let alpha = [-FRAC_PI_2, 0.0, FRAC_PI_2, -FRAC_PI_2, FRAC_PI_2, 0.0];
    let a = [0.0, 0.6, 0.015, 0.0, 0.0, 0.0];
    let d = [0.0, 0.0, 0.2, 0.5, 0.0, 0.0];
    assert_eq!(model.dof(), 6);
    for (i, row) in model.rows.iter().enumerate() {
        assert_eq!(row.joint, format!("joint_{}", i + 1));
        assert_eq!(row.alpha, alpha[i], "alpha{}", i + 1);
        assert_eq!(row.a, a[i], "a{}", i + 1);
        assert_eq!(row.d, d[i], "d{}", i + 1);
        assert_eq!(row.theta, 0.0, "theta{}", i + 1);
        assert_eq!(row.beta, 0.0, "beta{}", i + 1);
        let expected = if i == 1 {
            Convention::Hayati
        } else {
            Convention::Dh
        };
        assert_eq!(row.convention, expected, "row {}", i + 1);
    }
    assert_eq!(model.base, robocal_model::XyzRpy::IDENTITY);
    assert_eq!(model.tool, robocal_model::XyzRpy::IDENTITY);
    // And it is the model written from the table directly.
    let reference = robocal_model::reference::puma560();
    let mut ws = Workspace::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for _ in 0..100 {
        let q = random_q(&mut rng, &model);
        let (dp, dr) = pose_distance(
            &tip_pose(&model, &q, &mut ws),
            &tip_pose(&reference, &q, &mut ws),
        );
        assert!(dp < TOL && dr < TOL);
    }
}

/// Central difference of the tip point (position, angular) w.r.t. a scalar.
fn central_difference(
    plus: &Isometry3<f64>,
    minus: &Isometry3<f64>,
    point: &Vector3<f64>,
    h: f64,
) -> [f64; 6] {
    let pp = plus * nalgebra::Point3::from(*point);
    let pm = minus * nalgebra::Point3::from(*point);
    let lin = (pp - pm) / (2.0 * h);
    let ang = (plus.rotation * minus.rotation.inverse()).scaled_axis() / (2.0 * h);
    [lin.x, lin.y, lin.z, ang.x, ang.y, ang.z]
}

fn assert_column_matches(analytic: &DMatrix<f64>, c: usize, fd: &[f64; 6], what: &str) {
    let col: Vec<f64> = (0..6).map(|r| analytic[(r, c)]).collect();
    let diff: f64 = col
        .iter()
        .zip(fd)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    let norm: f64 = col.iter().map(|a| a * a).sum::<f64>().sqrt();
    assert!(norm > 1e-9, "{what}: column {c} is zero");
    assert!(
        diff / norm < 1e-6,
        "{what}: column {c}: analytic {col:?} vs finite difference {fd:?} (relative {:e})",
        diff / norm
    );
}

#[test]
fn parameter_jacobian_equals_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let h = 1e-6;
    for case in 0..300 {
        let n = rng.random_range(1..=8);
        let relations = random_relations(&mut rng, n);
        let (_, mut model) = model_of(&random_urdf(&mut rng, &relations, 0.25));
        // Random base and tool so that their columns are exercised in general position.
        for c in 0..3 {
            model.base.xyz[c] += rng.random_range(-0.5..0.5);
            model.base.rpy[c] += rng.random_range(-1.0..1.0);
            model.tool.xyz[c] += rng.random_range(-0.3..0.3);
            model.tool.rpy[c] += rng.random_range(-1.0..1.0);
        }
        let q = random_q(&mut rng, &model);
        let point = Vector3::new(
            rng.random_range(-0.2..0.2),
            rng.random_range(-0.2..0.2),
            rng.random_range(-0.2..0.2),
        );
        let mut ws = Workspace::new(&model);
        let mut jac = DMatrix::zeros(6, model.n_params());
        parameter_jacobian(&model, &q, &point, &mut ws, &mut jac);
        for (c, param) in model.parameters().into_iter().enumerate() {
            let value = model.get(param);
            let mut m = model.clone();
            m.set(param, value + h);
            let plus = tip_pose(&m, &q, &mut ws);
            m.set(param, value - h);
            let minus = tip_pose(&m, &q, &mut ws);
            let fd = central_difference(&plus, &minus, &point, h);
            assert_column_matches(
                &jac,
                c,
                &fd,
                &format!("case {case} {}", model.param_id(param)),
            );
        }
    }
}

#[test]
fn joint_jacobian_equals_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let h = 1e-6;
    for case in 0..300 {
        let n = rng.random_range(1..=8);
        let relations = random_relations(&mut rng, n);
        let (_, model) = model_of(&random_urdf(&mut rng, &relations, 0.3));
        let q = random_q(&mut rng, &model);
        let point = Vector3::new(0.1, -0.05, 0.2);
        let mut ws = Workspace::new(&model);
        let mut jac = DMatrix::zeros(6, n);
        joint_jacobian(&model, &q, &point, &mut ws, &mut jac);
        for c in 0..n {
            let mut qp = q.clone();
            qp[c] += h;
            let plus = tip_pose(&model, &qp, &mut ws);
            qp[c] -= 2.0 * h;
            let minus = tip_pose(&model, &qp, &mut ws);
            let fd = central_difference(&plus, &minus, &point, h);
            assert_column_matches(&jac, c, &fd, &format!("case {case} joint {c}"));
        }
    }
}

#[test]
fn rotation_distance_is_accurate_for_tiny_angles() {
    let a = nalgebra::UnitQuaternion::from_euler_angles(0.3, 0.2, 0.1);
    let b = a * nalgebra::UnitQuaternion::from_euler_angles(1e-13, 0.0, 0.0);
    let d = rotation_distance(&a, &b);
    assert!((d - 1e-13).abs() < 1e-16, "{d:e}");
}
