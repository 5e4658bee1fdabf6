//! Rigid transforms in the URDF convention: a translation `xyz` (m) and a
//! roll-pitch-yaw rotation `rpy` (rad) with R = Rz(yaw) · Ry(pitch) · Rx(roll).

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// A rigid transform written as URDF `xyz` (m) and `rpy` (rad).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct XyzRpy {
    /// Translation, metres.
    pub xyz: [f64; 3],
    /// Roll, pitch, yaw, radians: R = Rz(yaw) · Ry(pitch) · Rx(roll).
    pub rpy: [f64; 3],
}

impl XyzRpy {
    /// The identity transform.
    pub const IDENTITY: XyzRpy = XyzRpy {
        xyz: [0.0; 3],
        rpy: [0.0; 3],
    };

    /// The transform as an isometry.
    pub fn to_isometry(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(self.xyz[0], self.xyz[1], self.xyz[2]),
            rpy_rotation(self.rpy),
        )
    }

    /// The `xyz`/`rpy` of an isometry (pitch in [-π/2, π/2]).
    pub fn from_isometry(pose: &Isometry3<f64>) -> XyzRpy {
        let t = pose.translation.vector;
        XyzRpy {
            xyz: [t.x, t.y, t.z],
            rpy: rotation_rpy(&pose.rotation),
        }
    }
}

/// Roll, pitch, yaw of a rotation, accurate to rounding even near the ±90°
/// pitch of gimbal lock: yaw = atan2(r10, r00) first, then pitch and roll
/// from Rz(yaw)ᵀ·R = Ry(pitch)·Rx(roll), whose entries are all O(1). (The
/// textbook pitch = asin(−r20) loses half the digits there, ~1e-8 rad.)
pub fn rotation_rpy(rotation: &UnitQuaternion<f64>) -> [f64; 3] {
    let r = rotation.to_rotation_matrix().into_inner();
    let yaw = r[(1, 0)].atan2(r[(0, 0)]);
    let (sy, cy) = yaw.sin_cos();
    // Rows of Rz(yaw)ᵀ·R that are needed.
    let m00 = cy * r[(0, 0)] + sy * r[(1, 0)];
    let m11 = -sy * r[(0, 1)] + cy * r[(1, 1)];
    let m12 = -sy * r[(0, 2)] + cy * r[(1, 2)];
    let pitch = (-r[(2, 0)]).atan2(m00);
    let roll = (-m12).atan2(m11);
    [roll, pitch, yaw]
}

/// The rotation of a URDF `rpy` triple.
pub fn rpy_rotation(rpy: [f64; 3]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2])
}

/// Rotation about x by `a` rad.
pub fn rot_x(a: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), a)
}

/// Rotation about y by `a` rad.
pub fn rot_y(a: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::y_axis(), a)
}

/// Rotation about z by `a` rad.
pub fn rot_z(a: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a)
}

/// A pure translation.
pub fn translation(x: f64, y: f64, z: f64) -> Isometry3<f64> {
    Isometry3::translation(x, y, z)
}

/// Position error (m) and orientation error (rad, angle of a⁻¹·b) between two poses.
///
/// The angle is computed as 2·atan2(|vector part|, |scalar part|), which stays
/// accurate for tiny angles (an acos of the scalar part loses half the digits).
pub fn pose_distance(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    let dp = (a.translation.vector - b.translation.vector).norm();
    (dp, rotation_distance(&a.rotation, &b.rotation))
}

/// Angle (rad) of the rotation a⁻¹·b, accurate for tiny angles.
pub fn rotation_distance(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    let d = a.inverse() * b;
    // q and −q are the same rotation: take the short way.
    2.0 * d
        .quaternion()
        .imag()
        .norm()
        .atan2(d.quaternion().scalar().abs())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rpy_round_trips_near_gimbal_lock() {
        for pitch in [
            std::f64::consts::FRAC_PI_2,
            -std::f64::consts::FRAC_PI_2,
            std::f64::consts::FRAC_PI_2 - 1e-9,
            -std::f64::consts::FRAC_PI_2 + 3e-7,
            0.3,
        ] {
            let q = rpy_rotation([0.7, pitch, -2.2]);
            let back = rpy_rotation(rotation_rpy(&q));
            assert!(rotation_distance(&q, &back) < 1e-15, "pitch {pitch}");
        }
    }

    #[test]
    fn rpy_matches_urdf_convention() {
        // Independent expectation: R = Rz(y) Ry(p) Rx(r) composed explicitly.
        let (r, p, y) = (0.3, -0.7, 2.1);
        let expected = rot_z(y) * rot_y(p) * rot_x(r);
        let got = rpy_rotation([r, p, y]);
        assert!(got.angle_to(&expected) < 1e-15);
        let back = XyzRpy::from_isometry(&Isometry3::from_parts(Translation3::identity(), got));
        assert!((back.rpy[0] - r).abs() < 1e-14);
        assert!((back.rpy[1] - p).abs() < 1e-14);
        assert!((back.rpy[2] - y).abs() < 1e-14);
    }
}
