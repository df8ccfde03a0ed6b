//! Small pose helpers shared by the modules: building poses from `xyz` + `rpy`, finiteness
//! checks, angle wrapping.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::error::{KinError, Result};

/// A rigid transform. Names in this crate say which frames it maps: `world_from_base` takes
/// coordinates in the base frame to coordinates in the world frame.
pub type Pose = Isometry3<f64>;

/// Pose from a translation (m) and URDF-style roll-pitch-yaw (rad, fixed axes X then Y then Z:
/// R = Rz(yaw)·Ry(pitch)·Rx(roll)).
pub fn pose_from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Pose {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

/// `Ok` if every number of the pose is finite and its rotation is a unit quaternion.
pub fn check_pose(pose: &Pose, what: &str) -> Result<()> {
    let t = &pose.translation.vector;
    let q = pose.rotation.quaternion();
    let all_finite = t.iter().chain(q.coords.iter()).all(|v| v.is_finite());
    if !all_finite {
        return Err(KinError::NonFinite {
            what: what.to_owned(),
        });
    }
    if (q.norm() - 1.0).abs() > 1e-6 {
        return Err(KinError::NonFinite {
            what: format!(
                "{what} (rotation is not a unit quaternion: norm {})",
                q.norm()
            ),
        });
    }
    Ok(())
}

/// `Ok` if every value is finite.
pub fn check_finite(values: &[f64], what: &str) -> Result<()> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(KinError::NonFinite {
            what: what.to_owned(),
        })
    }
}

/// Angle (rad) of the rotation taking `a` to `b`, accurate near zero (unlike `acos`).
pub fn rotation_angle_between(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    let d = a.inverse() * b;
    let q = d.quaternion();
    2.0 * q.imag().norm().atan2(q.scalar().abs())
}

/// Wraps an angle to (−π, π].
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let mut w = a % TAU;
    if w <= -PI {
        w += TAU;
    } else if w > PI {
        w -= TAU;
    }
    w
}

/// The rotation (as a pose without translation) whose z axis is `z` and whose x axis is the
/// projection of `x_hint` onto the plane normal to `z` (or any perpendicular if they are
/// parallel).
pub fn rotation_from_z_x(z: Vector3<f64>, x_hint: Vector3<f64>) -> UnitQuaternion<f64> {
    let z = z.normalize();
    let mut x = x_hint - z * z.dot(&x_hint);
    if x.norm() < 1e-9 {
        let other = if z.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        x = other - z * z.dot(&other);
    }
    let x = x.normalize();
    let y = z.cross(&x);
    let m = nalgebra::Matrix3::from_columns(&[x, y, z]);
    UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(m))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn wrap_angle_range() {
        for &a in &[0.0, PI, -PI, 3.0 * PI, -3.0 * PI, 7.0, -7.0, 1e-3, 2.0 * PI] {
            let w = wrap_angle(a);
            assert!(w > -PI - 1e-15 && w <= PI + 1e-15, "{a} -> {w}");
            assert!(
                ((a - w) / (2.0 * PI)).fract().abs() < 1e-9
                    || ((a - w) / (2.0 * PI)).fract().abs() > 1.0 - 1e-9
            );
        }
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
    }

    #[test]
    fn non_finite_pose_rejected() {
        let p = pose_from_xyz_rpy([f64::NAN, 0.0, 0.0], [0.0; 3]);
        assert!(matches!(
            check_pose(&p, "x"),
            Err(KinError::NonFinite { .. })
        ));
        let p = pose_from_xyz_rpy([0.0, 0.0, 0.0], [0.0, f64::INFINITY, 0.0]);
        assert!(check_pose(&p, "x").is_err());
        assert!(check_pose(&pose_from_xyz_rpy([1.0, 2.0, 3.0], [0.1, 0.2, 0.3]), "x").is_ok());
    }
}
