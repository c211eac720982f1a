//! A finger's collision shapes where its model has them (a URDF's or an MJCF's geoms on the
//! finger's links), in place of the capsules of its link radii.
//!
//! Each shape is fixed in one of the paper's links, in that link's frame
//! ([`Finger::link_frames`](crate::finger::Finger::link_frames)): link 1 turns with `theta1`
//! alone (the knuckle between the abduction and the first flexion), links 2, 3 and 4 with the
//! flexions (4 carries the semi-ball).

use glam::DVec3;
use glamx::DPose3;
use serde::{Deserialize, Serialize};

use super::{pose_from_row_major, RowMajor4};

/// A shape's geometry, in its own frame (capsules and cylinders along its `z`, centred).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum ShapeModel {
    /// A ball.
    Sphere {
        /// Radius (m).
        radius_m: f64,
    },
    /// A cylinder with hemispherical ends.
    Capsule {
        /// Radius (m).
        radius_m: f64,
        /// Half the length of the cylindrical part (m).
        half_length_m: f64,
    },
    /// A cylinder.
    Cylinder {
        /// Radius (m).
        radius_m: f64,
        /// Half its length (m).
        half_length_m: f64,
    },
    /// A box.
    Box {
        /// Half its extents (m).
        half_extents_m: [f64; 3],
    },
}

impl ShapeModel {
    /// The sizes, each of which must be finite and positive.
    fn sizes(&self) -> Vec<f64> {
        match *self {
            ShapeModel::Sphere { radius_m } => vec![radius_m],
            ShapeModel::Capsule {
                radius_m,
                half_length_m,
            }
            | ShapeModel::Cylinder {
                radius_m,
                half_length_m,
            } => vec![radius_m, half_length_m],
            ShapeModel::Box { half_extents_m } => half_extents_m.to_vec(),
        }
    }

    /// The radius of the smallest ball about the shape's origin that holds it (m).
    pub fn bounding_radius_m(&self) -> f64 {
        match *self {
            ShapeModel::Sphere { radius_m } => radius_m,
            ShapeModel::Capsule {
                radius_m,
                half_length_m,
            } => radius_m + half_length_m,
            ShapeModel::Cylinder {
                radius_m,
                half_length_m,
            } => radius_m.hypot(half_length_m),
            ShapeModel::Box { half_extents_m } => DVec3::from_array(half_extents_m).length(),
        }
    }
}

/// A shape fixed in one link of a finger.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkShape {
    /// The paper's link: 1 (turned by `theta1` alone), 2, 3 or 4.
    pub link: usize,
    /// Its geometry.
    pub shape: ShapeModel,
    /// Its frame in the link's, row-major.
    pub link_from_shape: RowMajor4,
}

impl LinkShape {
    /// The shape's frame in its link's (validated by [`LinkShape::check`]).
    pub fn pose(&self) -> DPose3 {
        pose_from_row_major(&self.link_from_shape).unwrap_or(DPose3::IDENTITY)
    }

    /// What is wrong with the shape, as (field, reason), if anything.
    pub(super) fn check(&self) -> Option<(String, String)> {
        if !(1..=4).contains(&self.link) {
            return Some((
                "link".into(),
                format!("is {}; give the paper's link, 1 to 4", self.link),
            ));
        }
        if let Some(v) = self
            .shape
            .sizes()
            .into_iter()
            .find(|v| !v.is_finite() || *v <= 0.0 || *v > 1.0)
        {
            return Some((
                "shape".into(),
                format!("has a size of {v} m; give sizes above 0 and at most 1 m"),
            ));
        }
        if pose_from_row_major(&self.link_from_shape).is_none() {
            return Some((
                "link_from_shape".into(),
                "is not a rigid transform (rotation orthonormal with det +1, last row 0 0 0 1)"
                    .into(),
            ));
        }
        let reach = self.pose().translation.length() + self.shape.bounding_radius_m();
        if reach > 1.0 {
            return Some((
                "link_from_shape".into(),
                format!(
                    "puts the shape {reach:.3} m from its link; a finger's shapes are within 1 m"
                ),
            ));
        }
        None
    }
}
