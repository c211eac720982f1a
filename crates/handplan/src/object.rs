//! The objects a hand grasps.

use glam::DVec3;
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
}

impl Object {
    /// The object's reference point (its centre), palm frame.
    pub fn center(&self) -> DVec3 {
        match self {
            Object::Sphere { center_m, .. } => DVec3::from_array(*center_m),
        }
    }

    /// Cutkosky's shape class.
    pub fn shape_class(&self) -> ShapeClass {
        match self {
            Object::Sphere { .. } => ShapeClass::Circular,
        }
    }

    /// The largest dimension (m).
    pub fn size_m(&self) -> f64 {
        match self {
            Object::Sphere { radius_m, .. } => 2.0 * radius_m,
        }
    }

    /// The signed distance (m) from `point` (object frame, centre at the origin) to the surface:
    /// negative inside.
    pub fn signed_distance(&self, point_in_object: DVec3) -> f64 {
        match self {
            Object::Sphere { radius_m, .. } => point_in_object.length() - radius_m,
        }
    }
}
