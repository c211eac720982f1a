//! The arm as data (what a plan file stores, so that a plan read back can be checked and drawn
//! without the arm file) and its bodies as capsules on the DH frames, for the checks and the
//! viewer.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::{Arm, DhLink};
use crate::error::{Error, Result};
use crate::finger::JointRange;
use crate::hand::{pose_from_row_major, pose_to_row_major, RowMajor4};

/// The names of an arm's seven bodies: the capsule from frame `k`'s origin to frame `k + 1`'s
/// (moved by joints `1..=k+1`), the last from the flange to the tool (the palm).
pub const ARM_BODY_NAMES: [&str; 7] = [
    "pedestal", "link2", "link3", "link4", "link5", "link6", "tool",
];

/// One of an arm's bodies at one posture: a capsule in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmBody {
    /// The segment's ends (world frame, m).
    pub ends_m: [DVec3; 2],
    /// Its radius (m).
    pub radius_m: f64,
}

/// An arm as plain data: what the plan file keeps (`plan.arm.model`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmModel {
    /// The arm's name.
    pub name: String,
    /// The DH table.
    pub links: [DhLink; 6],
    /// Each joint's `[min, max]` (rad).
    pub ranges_rad: [[f64; 2]; 6],
    /// The radii of the bodies ([`ARM_BODY_NAMES`]) (m).
    pub link_radii_m: [f64; 7],
    /// The base in the world, row-major 4x4.
    pub world_from_base: RowMajor4,
    /// The tool (the palm) on the flange, row-major 4x4.
    pub flange_from_tool: RowMajor4,
}

impl Arm {
    /// The arm as data.
    pub fn to_model(&self) -> ArmModel {
        ArmModel {
            name: self.name.clone(),
            links: self.links,
            ranges_rad: self.joint_ranges_rad.map(|r| [r.min, r.max]),
            link_radii_m: self.link_radii_m,
            world_from_base: pose_to_row_major(&self.world_from_base),
            flange_from_tool: pose_to_row_major(&self.flange_from_tool),
        }
    }

    /// The arm from its data, validated as [`Arm::new`] does, the mounts rigid transforms.
    pub fn from_model(model: &ArmModel, source_name: &str) -> Result<Arm> {
        let pose = |rows: &RowMajor4, field: &str| {
            pose_from_row_major(rows).ok_or_else(|| Error::InvalidArm {
                source_name: source_name.to_string(),
                line: None,
                field: field.to_string(),
                reason: "is not a rigid transform (an orthonormal rotation, last row [0, 0, 0, 1])"
                    .into(),
            })
        };
        let world_from_base = pose(&model.world_from_base, "arm.model.world_from_base")?;
        let flange_from_tool = pose(&model.flange_from_tool, "arm.model.flange_from_tool")?;
        Ok(Arm::new(
            source_name,
            &model.name,
            model.links,
            model.ranges_rad.map(JointRange::from),
        )?
        .with_link_radii(model.link_radii_m)?
        .with_mounts(world_from_base, flange_from_tool))
    }

    /// The arm's bodies at the posture `joints` (world frame).
    ///
    /// ```
    /// use handplan::arm::Arm;
    /// let puma = Arm::puma560();
    /// let bodies = puma.bodies(&[0.0; 6]);
    /// // The pedestal stands on the base, up the waist axis to the shoulder.
    /// assert_eq!(bodies[0].ends_m[0], handplan::glam::DVec3::ZERO);
    /// assert!((bodies[0].ends_m[1].z - 0.67183).abs() < 1e-12);
    /// ```
    pub fn bodies(&self, joints: &[f64; 6]) -> [ArmBody; 7] {
        let frames = self.frames(joints);
        std::array::from_fn(|k| ArmBody {
            ends_m: [frames[k].translation, frames[k + 1].translation],
            radius_m: self.link_radii_m[k],
        })
    }

    /// For each joint `i`, the farthest (m) a point of body `k >= i` (`out[i][k]`) can be from
    /// joint `i`'s axis, with `carried_m` the radius of what the tool carries (the hand) added to
    /// the tool's body: how far such a point moves, at most, per radian of joint `i`.
    pub fn levers(&self, carried_m: f64) -> [[f64; 7]; 6] {
        let step = |m: usize| {
            if m < 6 {
                let l = self.links[m];
                l.a_m.hypot(l.d_m)
            } else {
                self.flange_from_tool.translation.length()
            }
        };
        let mut out = [[0.0; 7]; 6];
        for (i, row) in out.iter_mut().enumerate() {
            // Joint i turns about frame i's z axis, through frame i's origin.
            let mut reach = 0.0;
            for (k, lever) in row.iter_mut().enumerate().skip(i) {
                reach += step(k);
                let extra = if k == 6 { carried_m } else { 0.0 };
                *lever = reach + self.link_radii_m[k] + extra;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glamx::DPose3;

    #[test]
    fn the_model_round_trips_through_json() {
        let arm = Arm::puma560().with_mounts(
            DPose3::from_translation(DVec3::new(0.1, 0.2, 0.0)),
            super::super::bh4_on_puma560(),
        );
        let json = serde_json::to_string(&arm.to_model()).unwrap();
        let back: ArmModel = serde_json::from_str(&json).unwrap();
        let again = Arm::from_model(&back, "plan").unwrap();
        let q = [0.3, 0.5, -1.2, 0.4, 0.8, -0.2];
        assert!((again.forward(&q).translation - arm.forward(&q).translation).length() < 1e-12);
        assert_eq!(again.link_radii_m(), arm.link_radii_m());
        let mut bad = back.clone();
        bad.link_radii_m[3] = f64::NAN;
        let e = Arm::from_model(&bad, "plan").unwrap_err();
        assert!(e.to_string().contains("link4"), "{e}");
        bad = back;
        bad.flange_from_tool[0][0] = 2.0;
        let e = Arm::from_model(&bad, "plan").unwrap_err();
        assert!(e.to_string().contains("flange_from_tool"), "{e}");
    }

    /// No point of a body moves farther than its levers say when a joint turns a little.
    #[test]
    fn levers_bound_how_far_the_bodies_move() {
        let arm = Arm::puma560().with_mounts(DPose3::IDENTITY, super::super::bh4_on_puma560());
        let levers = arm.levers(0.0);
        let q = [0.3, 0.5, -1.2, 0.4, 0.8, -0.2];
        let h = 1e-3;
        for i in 0..6 {
            let mut moved = q;
            moved[i] += h;
            let (a, b) = (arm.bodies(&q), arm.bodies(&moved));
            for k in 0..7 {
                for e in 0..2 {
                    let travel = (a[k].ends_m[e] - b[k].ends_m[e]).length();
                    let bound = if k >= i { levers[i][k] * h } else { 0.0 };
                    assert!(
                        travel <= bound + 1e-12,
                        "joint {i} body {k}: {travel} > {bound}"
                    );
                }
            }
        }
    }
}
