//! The objects a hand grasps: a ball (the paper's example), a cylinder and a box.
//!
//! Each object has a frame `O` at its centre, placed in the palm frame by `center_m` and (for
//! the cylinder and the box) `rpy_rad` (`R = Rz(yaw) Ry(pitch) Rx(roll)`, as the hand file's
//! bases). A cylinder's axis is `O`'s z; a box's edges lie along `O`'s axes.
//!
//! What each shape supports: the ball is grasped and operated with rolling or rigidly carried
//! contacts (any rotation and translation). The cylinder and the box are grasped and moved by
//! translations, the semi-balls rolling on their surfaces (the fingers' last links turn as they
//! follow, so contacts carried rigidly, eq. 11, would slip); rolling while the object turns is
//! modelled on the ball only, so a task that asks a cylinder or a box to turn is refused with
//! that reason.

use glam::{DQuat, DVec3, EulerRot};
use glamx::DPose3;
use serde::{Deserialize, Serialize};

use crate::taxonomy::ShapeClass;

/// An object, in the palm frame at its initial pose.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum Object {
    /// A ball: the paper's example.
    Sphere {
        /// Radius (m).
        radius_m: f64,
        /// Centre (m), palm frame.
        center_m: [f64; 3],
    },
    /// A solid circular cylinder, its axis along the object frame's z.
    Cylinder {
        /// Radius (m).
        radius_m: f64,
        /// Length along the axis (m), end face to end face.
        length_m: f64,
        /// Centre (m), palm frame.
        center_m: [f64; 3],
        /// Orientation in the palm frame: roll, pitch, yaw (rad), `Rz(yaw) Ry(pitch) Rx(roll)`.
        rpy_rad: [f64; 3],
    },
    /// A box, its edges along the object frame's axes.
    Box {
        /// Edge lengths along the object frame's x, y, z (m).
        size_m: [f64; 3],
        /// Centre (m), palm frame.
        center_m: [f64; 3],
        /// Orientation in the palm frame: roll, pitch, yaw (rad), `Rz(yaw) Ry(pitch) Rx(roll)`.
        rpy_rad: [f64; 3],
    },
}

impl Object {
    /// The object's reference point (its centre), palm frame.
    pub fn center(&self) -> DVec3 {
        match self {
            Object::Sphere { center_m, .. }
            | Object::Cylinder { center_m, .. }
            | Object::Box { center_m, .. } => DVec3::from_array(*center_m),
        }
    }

    /// The object frame's orientation in the palm frame (identity for the ball).
    pub fn orientation(&self) -> DQuat {
        match self {
            Object::Sphere { .. } => DQuat::IDENTITY,
            Object::Cylinder { rpy_rad, .. } | Object::Box { rpy_rad, .. } => {
                let [roll, pitch, yaw] = *rpy_rad;
                DQuat::from_euler(EulerRot::ZYX, yaw, pitch, roll)
            }
        }
    }

    /// The object frame in the palm frame at the initial pose.
    pub fn palm_from_object(&self) -> DPose3 {
        DPose3::from_parts(self.center(), self.orientation())
    }

    /// Whether the object is the ball (rolling contacts and rotations are modelled on it only).
    pub fn is_sphere(&self) -> bool {
        matches!(self, Object::Sphere { .. })
    }

    /// The ball's radius (m); `None` for the other shapes.
    pub fn ball_radius_m(&self) -> Option<f64> {
        match self {
            Object::Sphere { radius_m, .. } => Some(*radius_m),
            _ => None,
        }
    }

    /// The shape's name as the task file spells it.
    pub fn shape_name(&self) -> &'static str {
        match self {
            Object::Sphere { .. } => "sphere",
            Object::Cylinder { .. } => "cylinder",
            Object::Box { .. } => "box",
        }
    }

    /// Cutkosky's shape class: circular for the ball, prismatic for the cylinder and the box
    /// (the thumb opposing the fingers across them).
    pub fn shape_class(&self) -> ShapeClass {
        match self {
            Object::Sphere { .. } => ShapeClass::Circular,
            Object::Cylinder { .. } | Object::Box { .. } => ShapeClass::Prismatic,
        }
    }

    /// The largest dimension (m).
    pub fn size_m(&self) -> f64 {
        match self {
            Object::Sphere { radius_m, .. } => 2.0 * radius_m,
            Object::Cylinder {
                radius_m, length_m, ..
            } => (2.0 * radius_m).max(*length_m),
            Object::Box { size_m, .. } => size_m.iter().fold(0.0, |m: f64, &s| m.max(s)),
        }
    }

    /// The radius (m) of the smallest ball about the centre that holds the object.
    pub fn bounding_radius_m(&self) -> f64 {
        match self {
            Object::Sphere { radius_m, .. } => *radius_m,
            Object::Cylinder {
                radius_m, length_m, ..
            } => radius_m.hypot(length_m / 2.0),
            Object::Box { size_m, .. } => DVec3::from_array(*size_m).length() / 2.0,
        }
    }

    /// The signed distance (m) from `point` (object frame, centre at the origin) to the surface:
    /// negative inside. Exact (Euclidean) for all three shapes, inside and out.
    pub fn signed_distance(&self, point_in_object: DVec3) -> f64 {
        match self {
            Object::Sphere { radius_m, .. } => point_in_object.length() - radius_m,
            Object::Cylinder {
                radius_m, length_m, ..
            } => {
                let p = point_in_object;
                let q = glam::DVec2::new(p.x.hypot(p.y) - radius_m, p.z.abs() - length_m / 2.0);
                q.max(glam::DVec2::ZERO).length() + q.x.max(q.y).min(0.0)
            }
            Object::Box { size_m, .. } => {
                let q = point_in_object.abs() - DVec3::from_array(*size_m) / 2.0;
                q.max(DVec3::ZERO).length() + q.max_element().min(0.0)
            }
        }
    }

    /// The signed distance (m) of `point` (palm frame) from the surface of the object displaced
    /// by `pose`: a plan sample's `object_pose`, which starts at the identity rotation (the
    /// object's own orientation, [`Object::orientation`], comes on top of it).
    pub fn surface_distance(&self, pose: &DPose3, point: DVec3) -> f64 {
        let in_object = self.orientation().inverse() * pose.inverse_transform_point(point);
        self.signed_distance(in_object)
    }

    /// The outward unit normal (palm frame) of the surface nearest `point` (palm frame) on the
    /// object displaced by `pose`, as in [`Object::surface_distance`].
    pub fn surface_normal(&self, pose: &DPose3, point: DVec3) -> DVec3 {
        let own = self.orientation();
        let in_object = own.inverse() * pose.inverse_transform_point(point);
        pose.rotation * (own * self.outward_normal(in_object))
    }

    /// The outward unit normal of the surface nearest `point` (object frame): the gradient of
    /// [`Object::signed_distance`] (on an edge or inside at equal depths, one of the faces').
    pub fn outward_normal(&self, point_in_object: DVec3) -> DVec3 {
        let p = point_in_object;
        match self {
            Object::Sphere { .. } => p.normalize_or(DVec3::Z),
            Object::Cylinder {
                radius_m, length_m, ..
            } => {
                let rho = p.x.hypot(p.y);
                let radial = if rho > 0.0 {
                    DVec3::new(p.x / rho, p.y / rho, 0.0)
                } else {
                    DVec3::X
                };
                let axial = DVec3::new(0.0, 0.0, p.z.signum());
                let (dr, dz) = (rho - radius_m, p.z.abs() - length_m / 2.0);
                if dr > 0.0 && dz > 0.0 {
                    (dr * radial + dz * axial).normalize()
                } else if dr >= dz {
                    radial
                } else {
                    axial
                }
            }
            Object::Box { size_m, .. } => {
                let q = p.abs() - DVec3::from_array(*size_m) / 2.0;
                let sign = DVec3::new(p.x.signum(), p.y.signum(), p.z.signum());
                if q.max_element() > 0.0 {
                    (q.max(DVec3::ZERO) * sign).normalize()
                } else {
                    let axis = if q.x >= q.y && q.x >= q.z {
                        DVec3::X
                    } else if q.y >= q.z {
                        DVec3::Y
                    } else {
                        DVec3::Z
                    };
                    axis * sign
                }
            }
        }
    }

    /// Where the ray from `origin` (object frame, inside the object) along the unit `direction`
    /// leaves the surface: the distance along it (m), found by bisection on the signed distance
    /// (the objects are convex, so the ray crosses the surface once). `None` when `origin` is
    /// not inside.
    pub fn ray_exit(&self, origin: DVec3, direction: DVec3) -> Option<f64> {
        if self.signed_distance(origin) >= 0.0 {
            return None;
        }
        let (mut inside, mut outside) = (0.0, 2.0 * self.bounding_radius_m() + origin.length());
        for _ in 0..100 {
            let mid = 0.5 * (inside + outside);
            if self.signed_distance(origin + mid * direction) < 0.0 {
                inside = mid;
            } else {
                outside = mid;
            }
            if outside - inside < 1e-13 {
                break;
            }
        }
        Some(0.5 * (inside + outside))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn cylinder() -> Object {
        Object::Cylinder {
            radius_m: 0.02,
            length_m: 0.1,
            center_m: [0.0, 0.0, 0.1],
            rpy_rad: [std::f64::consts::FRAC_PI_2, 0.0, 0.0],
        }
    }

    fn cuboid() -> Object {
        Object::Box {
            size_m: [0.06, 0.04, 0.03],
            center_m: [0.0, 0.0, 0.1],
            rpy_rad: [0.0, 0.0, 0.3],
        }
    }

    #[test]
    fn signed_distances_of_known_points() {
        let c = cylinder();
        assert!((c.signed_distance(DVec3::new(0.03, 0.0, 0.0)) - 0.01).abs() < 1e-15);
        assert!((c.signed_distance(DVec3::new(0.0, 0.0, 0.06)) - 0.01).abs() < 1e-15);
        assert!((c.signed_distance(DVec3::ZERO) + 0.02).abs() < 1e-15);
        // Beyond the rim: the distance to the circle edge.
        let rim = c.signed_distance(DVec3::new(0.023, 0.0, 0.054));
        assert!((rim - 0.005).abs() < 1e-12, "{rim}");
        let b = cuboid();
        assert!((b.signed_distance(DVec3::new(0.04, 0.0, 0.0)) - 0.01).abs() < 1e-15);
        assert!((b.signed_distance(DVec3::ZERO) + 0.015).abs() < 1e-15);
        let corner = b.signed_distance(DVec3::new(0.033, 0.024, 0.0));
        assert!((corner - 0.005).abs() < 1e-12, "{corner}");
        assert_eq!(b.size_m(), 0.06);
        assert_eq!(c.size_m(), 0.1);
    }

    #[test]
    fn the_cylinder_lies_along_the_palm_y_axis_when_rolled_a_quarter_turn() {
        let axis = cylinder().orientation() * DVec3::Z;
        assert!((axis - DVec3::new(0.0, -1.0, 0.0)).length() < 1e-15);
    }

    fn point() -> impl Strategy<Value = DVec3> {
        (-0.08..0.08f64, -0.08..0.08f64, -0.08..0.08f64).prop_map(|(x, y, z)| DVec3::new(x, y, z))
    }

    proptest! {
        /// The normal is the signed distance's gradient (central differences) away from edges,
        /// and stepping back along it by the distance lands on the surface.
        #[test]
        fn normals_are_the_gradient_and_lead_to_the_surface(p in point(), which in 0..3usize) {
            let object = [cylinder(), cuboid(), Object::Sphere { radius_m: 0.03, center_m: [0.0; 3] }][which];
            let n = object.outward_normal(p);
            prop_assert!((n.length() - 1.0).abs() < 1e-12);
            let d = object.signed_distance(p);
            let foot = p - d * n;
            prop_assert!(object.signed_distance(foot).abs() < 1e-12, "{p} {d} {foot}");
            let h = 1e-7;
            let gradient = DVec3::new(
                object.signed_distance(p + h * DVec3::X) - object.signed_distance(p - h * DVec3::X),
                object.signed_distance(p + h * DVec3::Y) - object.signed_distance(p - h * DVec3::Y),
                object.signed_distance(p + h * DVec3::Z) - object.signed_distance(p - h * DVec3::Z),
            ) / (2.0 * h);
            // Where the gradient is smooth (central differences agree with one-sided ones).
            if (gradient.length() - 1.0).abs() < 1e-6 {
                prop_assert!((gradient - n).length() < 1e-5, "{p}: {gradient} vs {n}");
            }
        }

        /// The ray's exit point is on the surface, and the points before it inside.
        #[test]
        fn ray_exits_lie_on_the_surface(a in 0.0..std::f64::consts::TAU, z in -0.01..0.01f64, which in 0..2usize) {
            let object = [cylinder(), cuboid()][which];
            let origin = DVec3::new(0.0, 0.0, z);
            let direction = DVec3::new(a.cos(), a.sin(), 0.0);
            let t = object.ray_exit(origin, direction).unwrap();
            prop_assert!(object.signed_distance(origin + t * direction).abs() < 1e-12);
            prop_assert!(object.signed_distance(origin + 0.99 * t * direction) < 0.0);
        }
    }

    #[test]
    fn a_ray_from_outside_has_no_exit() {
        assert!(cuboid()
            .ray_exit(DVec3::new(0.1, 0.0, 0.0), DVec3::X)
            .is_none());
    }
}
