//! The object's compound motion (paper eqs. 10-11).
//!
//! The operation is a translation `d = [dx, dy, dz]` along the palm axes and a rotation about the
//! palm axes taken in the order x, then y, then z, about the object's base point `B`:
//! `T = Trans(d) Rot(z, theta_z) Rot(y, theta_y) Rot(x, theta_x)`. The paper's printed matrix of
//! eq. 10 is not that product (its second row repeats `c_z c_y` where `s_z c_y` belongs, and other
//! entries are transposed), so `T` is built here as the product itself and tested against an
//! independent composition and for orthonormality. Eq. 11 moves every contact rigidly with it.

use glam::{DMat3, DQuat, DVec3, EulerRot};
use glamx::DPose3;
use serde::{Deserialize, Serialize};

/// How the fingertips follow the object during `operate`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ContactModel {
    /// The semi-balls roll on the object without slipping: each finger's joint rates make the
    /// semi-ball's material point at the contact move with the object's surface point there. The
    /// contacts travel over both surfaces, and the object turns as commanded when friction holds
    /// it, which is what a physics engine (and a real hand) does with round tips.
    #[default]
    Rolling,
    /// The paper's eq. 11: the semi-ball centres move rigidly with the object ("the position of
    /// the contact point ... is supposed to be unchanged"), valid for small motions only; round
    /// tips then roll or slip, and the object turns by a different angle.
    Fixed,
}

impl ContactModel {
    /// The name used in task files: `rolling` or `fixed`.
    pub fn name(self) -> &'static str {
        match self {
            ContactModel::Rolling => "rolling",
            ContactModel::Fixed => "fixed",
        }
    }
}

/// A compound motion of the held object, in the palm frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CompoundMotion {
    /// `[dx, dy, dz]` (m): the displacement of the base point.
    pub translation_m: [f64; 3],
    /// `[theta_x, theta_y, theta_z]` (rad), applied about x first, then y, then z.
    pub rotation_xyz_rad: [f64; 3],
    /// The base point `B` (m, palm frame) the rotation is about.
    pub base_point_m: [f64; 3],
}

impl CompoundMotion {
    /// The rotation `Rot(z) Rot(y) Rot(x)`.
    pub fn rotation(&self) -> DQuat {
        let [x, y, z] = self.rotation_xyz_rad;
        // EulerRot::ZYX composes R = Rz(a) Ry(b) Rx(c), i.e. x is applied first.
        DQuat::from_euler(EulerRot::ZYX, z, y, x)
    }

    /// Eq. 10 about the base point: `p -> B + d + R (p - B)`, as the pose `moved_from_held`.
    pub fn transform(&self) -> DPose3 {
        self.transform_at(1.0)
    }

    /// The motion a fraction `s` of the way, as one rigid motion: the base point moves by `s d`
    /// and the rotation turns by `s` of its angle about its fixed axis (the geodesic), so that
    /// every point of the object (and every contact) moves rigidly and the distances between
    /// contacts never change.
    pub fn transform_at(&self, s: f64) -> DPose3 {
        let base = DVec3::from_array(self.base_point_m);
        let rotation = DQuat::IDENTITY.slerp(self.rotation(), s);
        let translation = base + s * DVec3::from_array(self.translation_m) - rotation * base;
        DPose3::from_parts(translation, rotation)
    }

    /// The largest angle (rad) the object turns through.
    pub fn rotation_angle(&self) -> f64 {
        self.rotation().to_axis_angle().1
    }
}

/// The rotation part of eq. 10 written out entry by entry from the elementary matrices (used by
/// tests as the independent composition; the printed eq. 10 has errors).
pub fn eq10_rotation_matrix(theta_x: f64, theta_y: f64, theta_z: f64) -> DMat3 {
    let (sx, cx) = theta_x.sin_cos();
    let (sy, cy) = theta_y.sin_cos();
    let (sz, cz) = theta_z.sin_cos();
    // Rows of Rz Ry Rx.
    DMat3::from_cols_array(&[
        cz * cy,
        sz * cy,
        -sy,
        cz * sy * sx - sz * cx,
        sz * sy * sx + cz * cx,
        cy * sx,
        cz * sy * cx + sz * sx,
        sz * sy * cx - cz * sx,
        cy * cx,
    ])
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn elementary(axis: DVec3, angle: f64) -> DMat3 {
        DMat3::from_axis_angle(axis, angle)
    }

    proptest! {
        #[test]
        fn eq10_is_the_product_of_elementary_rotations(x in -3.0f64..3.0, y in -1.5f64..1.5, z in -3.0f64..3.0) {
            let product = elementary(DVec3::Z, z) * elementary(DVec3::Y, y) * elementary(DVec3::X, x);
            let written = eq10_rotation_matrix(x, y, z);
            let motion = CompoundMotion { translation_m: [0.0; 3], rotation_xyz_rad: [x, y, z], base_point_m: [0.0; 3] };
            let from_quat = DMat3::from_quat(motion.rotation());
            for (a, b) in product.to_cols_array().iter().zip(written.to_cols_array()) {
                prop_assert!((a - b).abs() < 1e-14);
            }
            for (a, b) in product.to_cols_array().iter().zip(from_quat.to_cols_array()) {
                prop_assert!((a - b).abs() < 1e-14);
            }
            let gram = written.transpose() * written - DMat3::IDENTITY;
            prop_assert!(gram.to_cols_array().iter().all(|e| e.abs() < 1e-14));
            prop_assert!((written.determinant() - 1.0).abs() < 1e-14);
        }

        #[test]
        fn interpolated_motion_is_rigid(s in 0.0f64..1.0, rot in prop::array::uniform3(-0.6f64..0.6), d in prop::array::uniform3(-0.02f64..0.02)) {
            let motion = CompoundMotion { translation_m: d, rotation_xyz_rad: rot, base_point_m: [0.0, 0.01, 0.12] };
            let a = DVec3::new(0.04, 0.0, 0.12);
            let b = DVec3::new(-0.03, 0.02, 0.13);
            let t = motion.transform_at(s);
            prop_assert!(((t * a - t * b).length() - (a - b).length()).abs() < 1e-15);
        }
    }

    #[test]
    fn the_printed_eq_10_is_not_a_rotation() {
        // As printed: rows 1 and 2 both start with c_z c_y, and row 3 ends with c_y c_x, c_y s_x
        // in swapped places. Its rows are not orthonormal for general angles.
        let (x, y, z) = (0.3f64, 0.2f64, 0.4f64);
        let (sx, cx, sy, cy, sz, cz) = (x.sin(), x.cos(), y.sin(), y.cos(), z.sin(), z.cos());
        let printed = DMat3::from_cols_array(&[
            cz * cy,
            cz * cy,
            -sy,
            -sz * cx - cz * sy * sx,
            cz * cx - sz * sy * sx,
            cy * cx,
            -sz * sx + cz * sy * cx,
            cz * sx + sz * sy * cx,
            cy * sx,
        ]);
        let gram = printed.transpose() * printed - DMat3::IDENTITY;
        assert!(gram.to_cols_array().iter().any(|e| e.abs() > 1e-3));
    }

    #[test]
    fn base_point_stays_put_under_pure_rotation() {
        let motion = CompoundMotion {
            translation_m: [0.0; 3],
            rotation_xyz_rad: [0.1, -0.2, 0.3],
            base_point_m: [0.0, 0.0, 0.12],
        };
        let b = DVec3::new(0.0, 0.0, 0.12);
        assert!((motion.transform() * b - b).length() < 1e-16);
        let shifted = CompoundMotion {
            translation_m: [0.01, 0.0, -0.005],
            ..motion
        };
        assert!((shifted.transform() * b - (b + DVec3::new(0.01, 0.0, -0.005))).length() < 1e-16);
        assert!(shifted.transform_at(0.0).translation.length() < 1e-16);
    }
}
