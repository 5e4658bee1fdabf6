//! Random serial chains written as URDF text, covering every relation
//! between consecutive joint axes that DH conversion must handle.
#![allow(dead_code)]
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::Rng;
use std::fmt::Write;

/// How a joint axis relates to the previous one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Relation {
    Skew,
    Intersecting,
    Parallel,
    AntiParallel,
    Coincident,
    AntiCoincident,
    NearParallel,
    PerpendicularIntersecting,
    SameFrame,
}

pub const RELATIONS: [Relation; 9] = [
    Relation::Skew,
    Relation::Intersecting,
    Relation::Parallel,
    Relation::AntiParallel,
    Relation::Coincident,
    Relation::AntiCoincident,
    Relation::NearParallel,
    Relation::PerpendicularIntersecting,
    Relation::SameFrame,
];

fn unit(rng: &mut impl Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        if v.norm() > 0.1 && v.norm() < 1.0 {
            return v.normalize();
        }
    }
}

fn perpendicular(u: &Vector3<f64>, rng: &mut impl Rng) -> Vector3<f64> {
    loop {
        let v = unit(rng);
        let p = v - u * u.dot(&v);
        if p.norm() > 0.1 {
            return p.normalize();
        }
    }
}

fn random_rotation(rng: &mut impl Rng) -> UnitQuaternion<f64> {
    match rng.random_range(0..4) {
        // Axis-aligned rotations, as hand-written URDFs have them.
        0 => {
            let quarter = std::f64::consts::FRAC_PI_2;
            UnitQuaternion::from_euler_angles(
                quarter * rng.random_range(-2..=2) as f64,
                quarter * rng.random_range(-1..=1) as f64,
                quarter * rng.random_range(-2..=2) as f64,
            )
        }
        1 => UnitQuaternion::identity(),
        _ => UnitQuaternion::from_scaled_axis(unit(rng) * rng.random_range(0.0..3.1)),
    }
}

fn vec3(v: &Vector3<f64>) -> String {
    // Extra spaces on purpose: real files have them.
    format!("{:e}  {:e} {:e}", v.x, v.y, v.z)
}

fn origin(t: &Isometry3<f64>, out: &mut String) {
    let (r, p, y) = t.rotation.euler_angles();
    let _ = write!(
        out,
        "\n    <origin xyz=\"{}\" rpy=\"{}\"/>",
        vec3(&t.translation.vector),
        vec3(&Vector3::new(r, p, y))
    );
}

/// Appends 0–2 fixed joints with random transforms below the last link.
fn add_fixed(
    rng: &mut impl Rng,
    parent_world: &mut Isometry3<f64>,
    links: &mut Vec<String>,
    joints: &mut String,
    counter: &mut usize,
) {
    for _ in 0..rng.random_range(0..3) {
        *counter += 1;
        let t = Isometry3::from_parts(
            Translation3::from(unit(rng) * rng.random_range(0.0..0.3)),
            random_rotation(rng),
        );
        let child = format!("fixed.link-{counter}");
        let _ = write!(joints, "  <joint name=\"fixed/{counter}\" type=\"fixed\">");
        origin(&t, joints);
        let _ = write!(
            joints,
            "\n    <parent link=\"{}\"/>\n    <child link=\"{child}\"/>\n  </joint>\n",
            links.last().map(String::as_str).unwrap_or("base")
        );
        links.push(child);
        *parent_world *= t;
    }
}

/// A random chain whose k-th moving joint relates to the previous one by
/// `relations[k]` (the first is free), as a URDF document. Prismatic joints
/// appear with probability `prismatic`.
pub fn random_urdf(rng: &mut impl Rng, relations: &[Relation], prismatic: f64) -> String {
    let mut xml = String::from("<?xml version=\"1.0\"?>\n<robot name=\"random\">\n");
    let mut links = vec!["base".to_string()];
    let mut joints = String::new();
    let mut parent_world = Isometry3::identity();
    let mut prev: Option<(Isometry3<f64>, Vector3<f64>)> = None;
    let mut counter = 0;
    for (k, relation) in relations.iter().enumerate() {
        add_fixed(
            rng,
            &mut parent_world,
            &mut links,
            &mut joints,
            &mut counter,
        );
        let (world, dir) = match prev {
            None => (
                Isometry3::from_parts(
                    Translation3::from(unit(rng) * rng.random_range(0.0..0.5)),
                    random_rotation(rng),
                ),
                unit(rng),
            ),
            Some((frame, u)) => {
                let p = frame.translation.vector;
                let offset = unit(rng) * rng.random_range(0.05..0.6);
                let on_line = p + u * rng.random_range(-0.5..0.5);
                let (point, dir) = match relation {
                    Relation::Skew => (p + offset, unit(rng)),
                    Relation::Intersecting => (on_line, unit(rng)),
                    Relation::Parallel => (p + offset, u),
                    Relation::AntiParallel => (p + offset, -u),
                    Relation::Coincident => (on_line, u),
                    Relation::AntiCoincident => (on_line, -u),
                    Relation::NearParallel => {
                        let angle = 10f64.powf(rng.random_range(-7.0..-0.7));
                        let tilt = UnitQuaternion::from_scaled_axis(perpendicular(&u, rng) * angle);
                        (p + offset, tilt * u)
                    }
                    Relation::PerpendicularIntersecting => (on_line, perpendicular(&u, rng)),
                    Relation::SameFrame => (p, u),
                };
                if *relation == Relation::SameFrame {
                    (frame, u)
                } else {
                    (
                        Isometry3::from_parts(Translation3::from(point), random_rotation(rng)),
                        dir,
                    )
                }
            }
        };
        let local = parent_world.inverse() * world;
        counter += 1;
        let kind = if rng.random_bool(prismatic) {
            "prismatic"
        } else if rng.random_bool(0.2) {
            "continuous"
        } else {
            "revolute"
        };
        let child = format!("link-{counter}.{k}");
        let _ = write!(joints, "  <joint name=\"j{k}\" type=\"{kind}\">");
        if local.translation.vector.norm() > 0.0 || local.rotation.angle() > 0.0 {
            origin(&local, &mut joints);
        }
        // Axis in the joint frame, at a random length (not unit).
        let axis = world.rotation.inverse() * dir * rng.random_range(0.2..3.0);
        let _ = write!(
            joints,
            "\n    <parent link=\"{}\"/>\n    <child link=\"{child}\"/>\n    <axis xyz=\"{}\"/>",
            links.last().map(String::as_str).unwrap_or("base"),
            vec3(&axis)
        );
        if kind != "continuous" {
            joints.push_str(
                "\n    <limit lower=\"-3.1\" upper=\"3.1\" effort=\"1\" velocity=\"1\"/>",
            );
        }
        joints.push_str("\n  </joint>\n");
        links.push(child);
        parent_world = world;
        prev = Some((world, dir));
    }
    add_fixed(
        rng,
        &mut parent_world,
        &mut links,
        &mut joints,
        &mut counter,
    );
    for link in &links {
        let _ = writeln!(xml, "  <link name=\"{link}\"/>");
    }
    xml.push_str(&joints);
    xml.push_str("</robot>\n");
    xml
}

/// Random relations for a chain of `n` joints, every kind equally likely.
pub fn random_relations(rng: &mut impl Rng, n: usize) -> Vec<Relation> {
    (0..n)
        .map(|_| RELATIONS[rng.random_range(0..RELATIONS.len())])
        .collect()
}

/// Random joint values: revolute within ±π, prismatic within ±0.5 m.
pub fn random_q(rng: &mut impl Rng, model: &robocal_model::KinematicModel) -> Vec<f64> {
    model
        .rows
        .iter()
        .map(|r| match r.kind {
            robocal_model::JointKind::Revolute => {
                rng.random_range(-std::f64::consts::PI..std::f64::consts::PI)
            }
            robocal_model::JointKind::Prismatic => rng.random_range(-0.5..0.5),
        })
        .collect()
}
