//! The hand: fingers placed on the palm (eqs. 8-9), the palm's shape, and the model data that the
//! hand file, the command line and the plan file share.
//!
//! Each finger's base frame `B_i` (the paper's `O_i0`) sits on the palm by `palm_from_base`, the
//! paper's `T_i^P` of eq. 8: `palm_from_base * p_base = p_palm`. Eq. 9 is its inverse.

use glam::{DMat3, DMat4, DQuat, DVec3};
use glamx::DPose3;
use serde::{Deserialize, Serialize};

use crate::error::{ensure_finite, shown, Error, PointM, Result};
use crate::finger::{Finger, FingerGeometry, FingerJoints, IkSolution, JointDrive};

mod file;
mod shapes;

pub use file::HAND_FORMAT;
pub use shapes::{LinkShape, ShapeModel};

/// The built-in BH-4 hand file, embedded in the library.
pub const BH4_TOML: &str = include_str!("../../../models/bh4.toml");

/// The palm's collision shape, in the palm frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum Palm {
    /// An axis-aligned box.
    Box {
        /// Half the box's size along x, y, z (m).
        half_extents_m: [f64; 3],
        /// The box centre (m).
        center_m: [f64; 3],
    },
}

/// A 4x4 homogeneous transform, row-major: `m[row][column]`.
pub type RowMajor4 = [[f64; 4]; 4];

/// A pose as a row-major 4x4 matrix.
pub fn pose_to_row_major(pose: &DPose3) -> RowMajor4 {
    pose.to_mat4().transpose().to_cols_array_2d()
}

/// A row-major 4x4 matrix as a pose, if it is a rigid transform (rotation part orthonormal with
/// determinant +1 to 1e-9, last row `[0, 0, 0, 1]`).
pub fn pose_from_row_major(rows: &RowMajor4) -> Option<DPose3> {
    if rows.iter().flatten().any(|v| !v.is_finite()) {
        return None;
    }
    let matrix = DMat4::from_cols_array_2d(rows).transpose();
    let rotation = DMat3::from_mat4(matrix);
    let orthonormal = (rotation.transpose() * rotation - DMat3::IDENTITY)
        .to_cols_array()
        .iter()
        .all(|v| v.abs() < 1e-9);
    let last_row_ok = rows[3] == [0.0, 0.0, 0.0, 1.0];
    if !orthonormal || (rotation.determinant() - 1.0).abs() > 1e-9 || !last_row_ok {
        return None;
    }
    Some(DPose3::from_parts(
        matrix.w_axis.truncate(),
        DQuat::from_mat3(&rotation).normalize(),
    ))
}

/// One finger as the model file and `handplan model --json` show it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FingerModel {
    /// Finger name.
    pub name: String,
    /// `[a2, a3, a4]` (m).
    pub link_lengths_m: [f64; 3],
    /// Semi-ball radius (m).
    pub tip_radius_m: f64,
    /// `theta4 / theta3`.
    pub coupling: f64,
    /// `[[min, max]; 4]` (rad).
    pub joint_ranges_rad: [[f64; 2]; 4],
    /// The paper's `T_i^P` (eq. 8), row-major.
    pub palm_from_base: RowMajor4,
    /// Collision capsule radii of links 2, 3, 4 (m).
    pub link_radii_m: [f64; 3],
    /// Joint servo stiffness of `theta1..theta4` (N m/rad); the default where a plan file written
    /// before this field lacks it.
    #[serde(default = "default_stiffness")]
    pub joint_stiffness_nm_per_rad: [f64; 4],
    /// Joint servo damping of `theta1..theta4` (N m s/rad); likewise.
    #[serde(default = "default_damping")]
    pub joint_damping_nms_per_rad: [f64; 4],
    /// The model's collision shapes on the finger's links, in place of the capsules of the
    /// links that have any (a hand built from a URDF or MJCF model; none for a hand file's).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub link_shapes: Vec<LinkShape>,
}

fn default_stiffness() -> [f64; 4] {
    JointDrive::default().stiffness_nm_per_rad
}

fn default_damping() -> [f64; 4] {
    JointDrive::default().damping_nms_per_rad
}

/// A hand as plain data: what `handplan model --json` prints and a plan file embeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HandModel {
    /// Hand name.
    pub name: String,
    /// The palm's shape.
    pub palm: Palm,
    /// The fingers, in order.
    pub fingers: Vec<FingerModel>,
}

/// A finger on the palm.
#[derive(Debug, Clone, PartialEq)]
pub struct MountedFinger {
    /// The finger's kinematics, in its base frame.
    pub finger: Finger,
    /// The paper's `T_i^P`: base frame to palm frame.
    pub palm_from_base: DPose3,
    /// The model's collision shapes on its links (see [`FingerModel::link_shapes`]).
    pub link_shapes: Vec<LinkShape>,
}

/// A validated hand.
///
/// ```
/// use handplan::hand::Hand;
/// let hand = Hand::bh4();
/// assert_eq!(hand.fingers.len(), 4);
/// let index = hand.finger_index("index").unwrap();
/// let joints = hand.fingers[index].finger.initial_joints();
/// let tip = hand.tip_in_palm(index, &joints);
/// let back = hand.inverse_in_palm(index, tip, Some(&joints)).unwrap();
/// assert!(back[0].error_m < 1e-12);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Hand {
    /// Hand name.
    pub name: String,
    /// What the hand is and where its numbers come from.
    pub description: String,
    /// The palm's shape.
    pub palm: Palm,
    /// The fingers, in order.
    pub fingers: Vec<MountedFinger>,
}

impl Hand {
    /// The built-in BH-4 hand (`models/bh4.toml`).
    pub fn bh4() -> Hand {
        // The embedded file is checked by this crate's tests; failing here is a build defect.
        Hand::from_toml_str(BH4_TOML, "built-in bh4").expect("the built-in BH-4 hand file is valid")
    }

    /// Parses and validates a hand file. `source_name` (a file name) is used in error messages,
    /// which give its line, the field and the reason.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Hand> {
        file::parse(text, source_name)
    }

    /// Builds a hand from plain data (e.g. the model embedded in a plan file), validating it.
    pub fn from_model(model: &HandModel, description: &str) -> Result<Hand> {
        let invalid = |field: String, reason: String| Error::InvalidHand {
            source_name: format!("hand model `{}`", model.name),
            line: None,
            field,
            reason,
        };
        validate_palm(&model.palm).map_err(|(field, reason)| invalid(field, reason))?;
        let mut fingers = Vec::with_capacity(model.fingers.len());
        for (i, f) in model.fingers.iter().enumerate() {
            let geometry = FingerGeometry {
                link_lengths_m: f.link_lengths_m,
                tip_radius_m: f.tip_radius_m,
                coupling: f.coupling,
                joint_ranges_rad: f.joint_ranges_rad.map(Into::into),
                link_radii_m: f.link_radii_m,
                drive: JointDrive {
                    stiffness_nm_per_rad: f.joint_stiffness_nm_per_rad,
                    damping_nms_per_rad: f.joint_damping_nms_per_rad,
                },
            };
            let finger = Finger::new(f.name.clone(), geometry).map_err(|e| match e {
                Error::InvalidHand { field, reason, .. } => {
                    invalid(format!("fingers[{i}].{field}"), reason)
                }
                other => other,
            })?;
            let palm_from_base = pose_from_row_major(&f.palm_from_base).ok_or_else(|| {
                invalid(
                    format!("fingers[{i}].palm_from_base"),
                    "not a rigid transform (rotation orthonormal with det +1, last row 0 0 0 1)"
                        .to_string(),
                )
            })?;
            for (k, shape) in f.link_shapes.iter().enumerate() {
                if let Some((field, reason)) = shape.check() {
                    return Err(invalid(
                        format!("fingers[{i}].link_shapes[{k}].{field}"),
                        reason,
                    ));
                }
            }
            fingers.push(MountedFinger {
                finger,
                palm_from_base,
                link_shapes: f.link_shapes.clone(),
            });
        }
        let hand = Hand {
            name: model.name.clone(),
            description: description.to_string(),
            palm: model.palm.clone(),
            fingers,
        };
        hand.validate_names()
            .map_err(|(field, reason)| invalid(field, reason))?;
        Ok(hand)
    }

    /// The hand as plain data.
    pub fn to_model(&self) -> HandModel {
        HandModel {
            name: self.name.clone(),
            palm: self.palm.clone(),
            fingers: self
                .fingers
                .iter()
                .map(|m| {
                    let g = m.finger.geometry();
                    FingerModel {
                        name: m.finger.name().to_string(),
                        link_lengths_m: g.link_lengths_m,
                        tip_radius_m: g.tip_radius_m,
                        coupling: g.coupling,
                        joint_ranges_rad: g.joint_ranges_rad.map(Into::into),
                        palm_from_base: pose_to_row_major(&m.palm_from_base),
                        link_radii_m: g.link_radii_m,
                        joint_stiffness_nm_per_rad: g.drive.stiffness_nm_per_rad,
                        joint_damping_nms_per_rad: g.drive.damping_nms_per_rad,
                        link_shapes: m.link_shapes.clone(),
                    }
                })
                .collect(),
        }
    }

    /// The index of a finger given by name or by 0-based index.
    pub fn finger_index(&self, name_or_index: &str) -> Result<usize> {
        let wanted = name_or_index.trim();
        if let Some(i) = self.fingers.iter().position(|m| m.finger.name() == wanted) {
            return Ok(i);
        }
        if let Ok(i) = wanted.parse::<usize>() {
            if i < self.fingers.len() {
                return Ok(i);
            }
        }
        Err(Error::UnknownFinger {
            given: name_or_index.to_string(),
            available: self
                .fingers
                .iter()
                .enumerate()
                .map(|(i, m)| format!("{i} = {}", m.finger.name()))
                .collect::<Vec<_>>()
                .join(", "),
        })
    }

    /// Eq. 9: a point given in the palm frame, in finger `index`'s base frame.
    pub fn palm_to_base(&self, index: usize, point_in_palm: DVec3) -> DVec3 {
        self.fingers[index]
            .palm_from_base
            .inverse_transform_point(point_in_palm)
    }

    /// Eq. 8: a point given in finger `index`'s base frame, in the palm frame.
    pub fn base_to_palm(&self, index: usize, point_in_base: DVec3) -> DVec3 {
        self.fingers[index].palm_from_base * point_in_base
    }

    /// The semi-ball centre of finger `index` in the palm frame.
    pub fn tip_in_palm(&self, index: usize, joints: &FingerJoints) -> DVec3 {
        self.base_to_palm(index, self.fingers[index].finger.forward(joints))
    }

    /// Inverse kinematics of finger `index` for a target in the palm frame (eq. 9, then eqs. 4-7).
    pub fn inverse_in_palm(
        &self,
        index: usize,
        target_in_palm: DVec3,
        reference: Option<&FingerJoints>,
    ) -> Result<Vec<IkSolution>> {
        ensure_finite("point", &target_in_palm.to_array())?;
        let in_base = self.palm_to_base(index, target_in_palm);
        self.fingers[index].finger.inverse(in_base, reference)
    }

    /// The initial pose of every finger (fully extended, vertical).
    pub fn initial_joints(&self) -> Vec<FingerJoints> {
        self.fingers
            .iter()
            .map(|m| m.finger.initial_joints())
            .collect()
    }

    fn validate_names(&self) -> std::result::Result<(), (String, String)> {
        if self.fingers.is_empty() {
            return Err((
                "fingers".to_string(),
                "a hand needs at least one finger".to_string(),
            ));
        }
        if self.name.chars().any(char::is_control) {
            return Err((
                "name".to_string(),
                format!(
                    "`{}` holds a control character; use printable characters",
                    shown(&self.name)
                ),
            ));
        }
        if self
            .description
            .chars()
            .any(|c| c.is_control() && c != '\n' && c != '\t')
        {
            return Err((
                "description".to_string(),
                "holds a control character (other than a newline or a tab); use printable text"
                    .to_string(),
            ));
        }
        for (i, m) in self.fingers.iter().enumerate() {
            let name = m.finger.name();
            if name.trim().is_empty() {
                return Err((
                    format!("fingers[{i}].name"),
                    "is empty; give each finger a name".to_string(),
                ));
            }
            if self.fingers[..i].iter().any(|o| o.finger.name() == name) {
                return Err((
                    format!("fingers[{i}].name"),
                    format!(
                        "`{}` is used twice; finger names must be unique",
                        shown(name)
                    ),
                ));
            }
            if let Some(reason) = name_fault(name) {
                return Err((
                    format!("fingers[{i}].name"),
                    format!("`{}` {reason}", shown(name)),
                ));
            }
            let translation = m.palm_from_base.translation;
            if !(translation.is_finite() && translation.abs().max_element() <= MAX_EXTENT_M) {
                return Err((
                    format!("fingers[{i}].base_xyz_m"),
                    format!(
                        "{} is not within {MAX_EXTENT_M} m of the palm centre on each axis",
                        PointM(translation.to_array())
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// The farthest (m) a finger base or the palm box may lie from the palm centre, and the largest
/// palm half extent: any hand fits; numbers like 1e308 do not reach the geometry.
pub const MAX_EXTENT_M: f64 = 10.0;

/// The longest finger name (characters).
pub const MAX_NAME_CHARS: usize = 64;

/// Why a finger name cannot be used, if it cannot: a name is printed in tables, used in file
/// names and model exports, and a number would be read as a finger index on the command line.
fn name_fault(name: &str) -> Option<String> {
    if name.chars().count() > MAX_NAME_CHARS {
        return Some(format!("is longer than {MAX_NAME_CHARS} characters"));
    }
    if name.chars().any(char::is_control) {
        return Some("holds a control character; use printable characters".to_string());
    }
    if name.trim() != name {
        return Some("starts or ends with a space".to_string());
    }
    if name.chars().all(|c| c.is_ascii_digit()) {
        return Some(
            "is a number, which the command line reads as a finger index; start it with a letter"
                .to_string(),
        );
    }
    None
}

fn validate_palm(palm: &Palm) -> std::result::Result<(), (String, String)> {
    match palm {
        Palm::Box {
            half_extents_m,
            center_m,
        } => {
            if half_extents_m
                .iter()
                .any(|h| !(h.is_finite() && *h > 0.0 && *h <= MAX_EXTENT_M))
            {
                return Err((
                    "palm.half_extents_m".to_string(),
                    format!(
                        "{}; each half extent must be finite, positive and at most \
                         {MAX_EXTENT_M} m",
                        PointM(*half_extents_m)
                    ),
                ));
            }
            if center_m
                .iter()
                .any(|c| !(c.is_finite() && c.abs() <= MAX_EXTENT_M))
            {
                return Err((
                    "palm.center_m".to_string(),
                    format!(
                        "{} is not within {MAX_EXTENT_M} m of the palm frame's origin",
                        PointM(*center_m)
                    ),
                ));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests;
