//! Robot arms: a 6R serial arm in standard Denavit-Hartenberg form, with the PUMA560 built in
//! (the paper's last experiment mounts the BH-4 on one): forward kinematics of the flange (and
//! of a tool on it), the geometric Jacobian, and the analytic inverse kinematics of a PUMA-like
//! arm in all eight configurations ([`ik`]).
//!
//! Conventions: standard DH, link `i` moves frame `i-1` to frame `i` by
//! `Rz(q_i + offset_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`; frame 0 is the arm's base, placed in the
//! world by `world_from_base`; frame 6 is the flange, and `flange_from_tool` puts the tool (the
//! hand's palm, once mounted) on it. SI units (m, rad).

pub mod file;
pub mod ik;
mod model;
pub mod path;
pub mod pick;

use glam::{DMat3, DQuat, DVec3};
use glamx::DPose3;
use serde::{Deserialize, Serialize};

use crate::error::{num, Error, Result};
use crate::finger::{sin_cos, JointRange};

pub use ik::{ArmConfig, ArmIkSolution, Elbow, Shoulder, SingularityMargins, Wrist};
pub use model::{ArmBody, ArmModel, ARM_BODY_NAMES};

/// The six joint angles of an arm (rad).
pub type ArmJoints = [f64; 6];

/// One link in standard DH form.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DhLink {
    /// Link length `a` (m), along the new x axis.
    pub a_m: f64,
    /// Link twist `alpha` (rad), about the new x axis.
    pub alpha_rad: f64,
    /// Link offset `d` (m), along the old z axis.
    pub d_m: f64,
    /// Joint-angle offset (rad): the DH angle is `q + offset`.
    pub offset_rad: f64,
}

/// A 6R arm.
#[derive(Debug, Clone, PartialEq)]
pub struct Arm {
    name: String,
    links: [DhLink; 6],
    joint_ranges_rad: [JointRange; 6],
    world_from_base: DPose3,
    flange_from_tool: DPose3,
    /// The radius (m) of each of the arm's bodies ([`ARM_BODY_NAMES`]): capsules from each
    /// frame's origin to the next one's, the last from the flange to the tool.
    link_radii_m: [f64; 7],
    /// `(cos alpha, sin alpha)` of every link, computed once.
    twists: [(f64, f64); 6],
    /// Whether a mount is not the identity (else forward kinematics skips them).
    pub(crate) mounted: bool,
}

/// The radius (m) of an arm body a file gives none for.
pub const DEFAULT_LINK_RADIUS_M: f64 = 0.05;

/// The PUMA560's bodies as capsules on its DH frames (an assumption, from its published outline:
/// the pedestal about 0.2 m across, the upper arm 0.16 m, the forearm 0.1 m, the wrist and the
/// tool plate 0.08 m): pedestal, upper arm, elbow offset, forearm, wrist (two points), the flange
/// to the palm.
pub const PUMA560_LINK_RADII_M: [f64; 7] = [0.1, 0.08, 0.08, 0.05, 0.04, 0.04, 0.04];

/// The PUMA560 of Peter Corke's Robotics Toolbox (`rtb.models.DH.Puma560()`, standard DH; the
/// toolbox's joint limits): `(a, alpha, d)` per link and the ranges in degrees.
const PUMA560: [(f64, f64, f64, (f64, f64)); 6] = [
    (0.0, 90.0, 0.67183, (-160.0, 160.0)),
    (0.4318, 0.0, 0.0, (-45.0, 225.0)),
    (0.0203, -90.0, 0.15005, (-225.0, 45.0)),
    (0.0, 90.0, 0.4318, (-110.0, 170.0)),
    (0.0, -90.0, 0.0, (-100.0, 100.0)),
    (0.0, 0.0, 0.0, (-266.0, 266.0)),
];

/// Where the BH-4's palm sits on the PUMA560's flange (the built-in pairing, as in the paper's
/// last experiment): the palm frame 0.1 m out along the flange's z axis (the PUMA's 56 mm from
/// the wrist centre to its tool plate, then a 44 mm adapter), the palm normal (the side the
/// fingers extend to) along the flange's z, the palm's x along the flange's x. An assumption:
/// the paper does not give its mount.
///
/// ```
/// use handplan::arm::{bh4_on_puma560, Arm};
/// use handplan::glam::DVec3;
/// let arm = Arm::puma560().with_mounts(Default::default(), bh4_on_puma560());
/// let q = [0.1, 0.7, -2.0, 0.2, 0.9, 0.3];
/// let (flange, palm) = (Arm::puma560().forward(&q), arm.forward(&q));
/// // The palm normal is the flange's z, 0.1 m out.
/// let out = flange.rotation * DVec3::Z;
/// assert!((palm.translation - (flange.translation + 0.1 * out)).length() < 1e-12);
/// assert!((palm.rotation * DVec3::Z - out).length() < 1e-12);
/// ```
pub fn bh4_on_puma560() -> DPose3 {
    DPose3::from_translation(DVec3::new(0.0, 0.0, 0.1))
}

impl Arm {
    /// An arm from its DH table and joint ranges, validated (finite numbers, ranges with
    /// `min <= max`); `source_name` is where it came from, for errors.
    pub fn new(
        source_name: &str,
        name: &str,
        links: [DhLink; 6],
        joint_ranges_rad: [JointRange; 6],
    ) -> Result<Arm> {
        let invalid = |field: String, reason: String| Error::InvalidArm {
            source_name: source_name.to_string(),
            line: None,
            field,
            reason,
        };
        for (i, link) in links.iter().enumerate() {
            for (field, value) in [
                ("a_m", link.a_m),
                ("alpha_rad", link.alpha_rad),
                ("d_m", link.d_m),
                ("offset_rad", link.offset_rad),
            ] {
                if !value.is_finite() || value.abs() > 1e3 {
                    return Err(invalid(
                        format!("joints[{i}].{field}"),
                        format!("{} must be finite and at most 1000 in size", num(value)),
                    ));
                }
            }
        }
        for (i, range) in joint_ranges_rad.iter().enumerate() {
            if !(range.min.is_finite() && range.max.is_finite() && range.min <= range.max) {
                return Err(invalid(
                    format!("joints[{i}].range"),
                    format!(
                        "[{}, {}] must be finite with min <= max",
                        num(range.min),
                        num(range.max)
                    ),
                ));
            }
        }
        Ok(Arm {
            name: name.to_string(),
            twists: links.map(|l| (l.alpha_rad.cos(), l.alpha_rad.sin())),
            links,
            joint_ranges_rad,
            world_from_base: DPose3::IDENTITY,
            flange_from_tool: DPose3::IDENTITY,
            link_radii_m: [DEFAULT_LINK_RADIUS_M; 7],
            mounted: false,
        })
    }

    /// The built-in PUMA560: Robotics Toolbox's standard-DH model (base at the floor under the
    /// waist axis, the flange at the wrist centre), its joint limits, no tool.
    ///
    /// ```
    /// use handplan::arm::Arm;
    /// let puma = Arm::puma560();
    /// // The zero posture `qz`: the flange 0.4521 m forward, 0.15005 m to the side, 1.10363 m up.
    /// let flange = puma.forward(&[0.0; 6]);
    /// assert!((flange.translation - handplan::glam::DVec3::new(0.4521, -0.15005, 1.10363)).length() < 1e-12);
    /// ```
    pub fn puma560() -> Arm {
        let links = PUMA560.map(|(a, alpha, d, _)| DhLink {
            a_m: a,
            alpha_rad: f64::to_radians(alpha),
            d_m: d,
            offset_rad: 0.0,
        });
        let ranges = PUMA560.map(|(_, _, _, (min, max))| JointRange {
            min: min.to_radians(),
            max: max.to_radians(),
        });
        Arm::new("built-in puma560", "puma560", links, ranges)
            .and_then(|arm| arm.with_link_radii(PUMA560_LINK_RADII_M))
            .expect("the built-in arm is valid")
    }

    /// The arm with the radii (m) of its bodies ([`ARM_BODY_NAMES`]), each finite and in
    /// `[0, 1]`.
    pub fn with_link_radii(mut self, radii_m: [f64; 7]) -> Result<Arm> {
        if let Some((i, r)) = radii_m
            .iter()
            .enumerate()
            .find(|(_, r)| !(r.is_finite() && (0.0..=1.0).contains(*r)))
        {
            return Err(Error::InvalidArm {
                source_name: self.name.clone(),
                line: None,
                field: format!("link_radius_m of {}", ARM_BODY_NAMES[i]),
                reason: format!("{} m must be finite, between 0 and 1", num(*r)),
            });
        }
        self.link_radii_m = radii_m;
        Ok(self)
    }

    /// The radii (m) of the arm's bodies ([`ARM_BODY_NAMES`]).
    pub fn link_radii_m(&self) -> &[f64; 7] {
        &self.link_radii_m
    }

    /// The arm placed in the world and carrying a tool.
    pub fn with_mounts(mut self, world_from_base: DPose3, flange_from_tool: DPose3) -> Arm {
        self.world_from_base = world_from_base;
        self.flange_from_tool = flange_from_tool;
        self.mounted = world_from_base != DPose3::IDENTITY || flange_from_tool != DPose3::IDENTITY;
        self
    }

    /// The arm's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The DH table.
    pub fn links(&self) -> &[DhLink; 6] {
        &self.links
    }

    /// The joint ranges (rad).
    pub fn joint_ranges_rad(&self) -> &[JointRange; 6] {
        &self.joint_ranges_rad
    }

    /// The base's pose in the world.
    pub fn world_from_base(&self) -> DPose3 {
        self.world_from_base
    }

    /// The tool's pose on the flange.
    pub fn flange_from_tool(&self) -> DPose3 {
        self.flange_from_tool
    }

    /// Whether every joint is within its range.
    pub fn within_ranges(&self, joints: &ArmJoints) -> bool {
        joints
            .iter()
            .zip(&self.joint_ranges_rad)
            .all(|(q, r)| *q >= r.min && *q <= r.max)
    }

    /// Link `i`'s transform at joint angle `q` (frame `i` in frame `i-1`): rotation and origin.
    fn link(&self, i: usize, q: f64) -> (DMat3, DVec3) {
        let (st, ct) = sin_cos(q + self.links[i].offset_rad);
        self.link_at(i, st, ct)
    }

    /// Link `i`'s transform from the sine and cosine of its DH angle `q + offset`.
    pub(crate) fn link_at(&self, i: usize, st: f64, ct: f64) -> (DMat3, DVec3) {
        let DhLink { a_m, d_m, .. } = self.links[i];
        let (ca, sa) = self.twists[i];
        let rotation = DMat3::from_cols(
            DVec3::new(ct, st, 0.0),
            DVec3::new(-st * ca, ct * ca, sa),
            DVec3::new(st * sa, -ct * sa, ca),
        );
        (rotation, DVec3::new(a_m * ct, a_m * st, d_m))
    }

    /// Frames 0 (the base) to 6 (the flange) in the base frame: rotation and origin.
    pub(crate) fn frames_in_base(&self, joints: &ArmJoints) -> [(DMat3, DVec3); 7] {
        let mut frames = [(DMat3::IDENTITY, DVec3::ZERO); 7];
        for i in 0..6 {
            let (r, p) = self.link(i, joints[i]);
            let (rotation, origin) = frames[i];
            frames[i + 1] = (rotation * r, origin + rotation * p);
        }
        frames
    }

    /// The flange's pose in the base frame (no mounts): rotation and origin.
    pub(crate) fn flange_in_base(&self, joints: &ArmJoints) -> (DMat3, DVec3) {
        // Rz(theta) Tz(d) Tx(a) Rx(alpha) applied to the frame's axes in place: each factor
        // mixes two axes, about half the work of a general 3x3 product.
        let (mut x, mut y, mut z) = (DVec3::X, DVec3::Y, DVec3::Z);
        let mut origin = DVec3::ZERO;
        for (i, q) in joints.iter().enumerate() {
            let link = &self.links[i];
            let (st, ct) = sin_cos(q + link.offset_rad);
            let (ca, sa) = self.twists[i];
            let turned_x = ct * x + st * y;
            y = ct * y - st * x;
            x = turned_x;
            origin += link.d_m * z + link.a_m * x;
            let twisted_y = ca * y + sa * z;
            z = ca * z - sa * y;
            y = twisted_y;
        }
        (DMat3::from_cols(x, y, z), origin)
    }

    /// Forward kinematics: the tool's pose in the world (the flange's, without a tool).
    pub fn forward(&self, joints: &ArmJoints) -> DPose3 {
        let (rotation, origin) = self.flange_in_base(joints);
        let flange = DPose3::from_parts(origin, DQuat::from_mat3(&rotation));
        if self.mounted {
            self.world_from_base * flange * self.flange_from_tool
        } else {
            flange
        }
    }

    /// Every frame in the world: the base (0), each link's (1-5), the flange (6) and the tool
    /// (7), for drawing and collision checks.
    pub fn frames(&self, joints: &ArmJoints) -> [DPose3; 8] {
        let in_base = self.frames_in_base(joints);
        let mut out = [DPose3::IDENTITY; 8];
        for (o, (rotation, origin)) in out.iter_mut().zip(in_base) {
            *o = self.world_from_base * DPose3::from_parts(origin, DQuat::from_mat3(&rotation));
        }
        out[7] = out[6] * self.flange_from_tool;
        out
    }

    /// The geometric Jacobian at the tool point, in the world frame: rows `vx vy vz wx wy wz`
    /// (the tool point's velocity and the tool's angular velocity), one column per joint.
    ///
    /// ```
    /// use handplan::arm::Arm;
    /// let puma = Arm::puma560();
    /// let q = [0.1, 0.7, -1.9, 0.3, 0.8, -0.4];
    /// let j = puma.jacobian(&q);
    /// // The waist turns the tool about the world's z axis.
    /// assert_eq!([j[3][0], j[4][0], j[5][0]], [0.0, 0.0, 1.0]);
    /// ```
    pub fn jacobian(&self, joints: &ArmJoints) -> [[f64; 6]; 6] {
        let frames = self.frames_in_base(joints);
        let base = self.world_from_base;
        let (flange_rotation, flange_origin) = frames[6];
        let tool_in_base = flange_origin + flange_rotation * self.flange_from_tool.translation;
        let mut jacobian = [[0.0; 6]; 6];
        for (i, (rotation, origin)) in frames.iter().take(6).enumerate() {
            let axis = base.rotation * rotation.z_axis;
            let linear = axis.cross(base.rotation * (tool_in_base - *origin));
            for (row, value) in linear
                .to_array()
                .into_iter()
                .chain(axis.to_array())
                .enumerate()
            {
                jacobian[row][i] = value;
            }
        }
        jacobian
    }
}

/// The largest difference (rad) of two postures' joints, as they are (not modulo a turn): how
/// far a joint-space move between them turns a joint.
pub fn joint_distance(a: &ArmJoints, b: &ArmJoints) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// The angle (rad) of the rotation between two orientations, accurate near 0 (glam's
/// `angle_between` takes the arccosine of the quaternions' dot product, which cannot resolve
/// angles below about 3e-8 rad: a 1e-10 check needs this form).
///
/// ```
/// use handplan::glam::DQuat;
/// let a = DQuat::from_rotation_z(0.3);
/// assert!((handplan::arm::rotation_angle(a, DQuat::IDENTITY) - 0.3).abs() < 1e-15);
/// ```
pub fn rotation_angle(a: DQuat, b: DQuat) -> f64 {
    let d = a * b.conjugate();
    2.0 * d.xyz().length().atan2(d.w.abs())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random_joints(arm: &Arm, seed: &mut u64) -> ArmJoints {
        let mut next = || {
            *seed ^= *seed << 13;
            *seed ^= *seed >> 7;
            *seed ^= *seed << 17;
            (*seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let r = arm.joint_ranges_rad;
        std::array::from_fn(|j| r[j].min + next() * (r[j].max - r[j].min))
    }

    #[test]
    fn frames_are_rotations_and_chain_to_the_flange() {
        let arm = Arm::puma560().with_mounts(
            DPose3::from_parts(DVec3::new(0.1, -0.2, 0.3), DQuat::from_rotation_z(0.4)),
            DPose3::from_parts(DVec3::new(0.0, 0.0, 0.05), DQuat::from_rotation_x(0.2)),
        );
        let mut seed = 7;
        for _ in 0..100 {
            let q = random_joints(&arm, &mut seed);
            for (rotation, _) in arm.frames_in_base(&q) {
                let orthonormal = rotation.transpose() * rotation;
                assert!(orthonormal.abs_diff_eq(DMat3::IDENTITY, 1e-12));
                assert!((rotation.determinant() - 1.0).abs() < 1e-12);
            }
            let frames = arm.frames(&q);
            let tool = arm.forward(&q);
            assert!((frames[7].translation - tool.translation).length() < 1e-12);
            assert!(frames[7].rotation.dot(tool.rotation).abs() > 1.0 - 1e-12);
        }
    }

    #[test]
    fn the_jacobian_is_the_derivative_of_the_tool_pose() {
        let arm = Arm::puma560().with_mounts(
            DPose3::from_parts(DVec3::new(0.1, -0.2, 0.3), DQuat::from_rotation_y(0.3)),
            DPose3::from_parts(DVec3::new(0.02, 0.0, 0.08), DQuat::from_rotation_x(0.2)),
        );
        let mut seed = 11;
        let h = 1e-6;
        for _ in 0..50 {
            let q = random_joints(&arm, &mut seed);
            let j = arm.jacobian(&q);
            for col in 0..6 {
                let (mut plus, mut minus) = (q, q);
                plus[col] += h;
                minus[col] -= h;
                let (a, b) = (arm.forward(&plus), arm.forward(&minus));
                let velocity = (a.translation - b.translation) / (2.0 * h);
                // The angular velocity from the relative rotation's axis-angle.
                let (axis, angle) = (a.rotation * b.rotation.inverse()).to_axis_angle();
                let omega = axis * angle / (2.0 * h);
                for (row, expected) in velocity
                    .to_array()
                    .into_iter()
                    .chain(omega.to_array())
                    .enumerate()
                {
                    assert!(
                        (j[row][col] - expected).abs() < 1e-6,
                        "J[{row}][{col}] {} vs {expected}",
                        j[row][col]
                    );
                }
            }
        }
    }

    #[test]
    fn bad_tables_are_refused_naming_the_field() {
        let mut links = Arm::puma560().links;
        links[2].d_m = f64::NAN;
        let ranges = Arm::puma560().joint_ranges_rad;
        let e = Arm::new("arm.toml", "bad", links, ranges).unwrap_err();
        assert!(e.to_string().contains("joints[2].d_m"), "{e}");
        let mut ranges = Arm::puma560().joint_ranges_rad;
        ranges[4] = JointRange {
            min: 1.0,
            max: -1.0,
        };
        let e = Arm::new("arm.toml", "bad", Arm::puma560().links, ranges).unwrap_err();
        assert!(e.to_string().contains("joints[4].range"), "{e}");
    }
}
