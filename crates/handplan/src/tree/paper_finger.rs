//! The paper's finger found on a chain of a kinematic tree, so that a finger read from a model
//! file can use the exact solver of eqs. 1-7.
//!
//! The paper's finger (IMECE2007-41683 eqs. 1-3) is an abduction hinge followed by three
//! flexion hinges whose axes are parallel, perpendicular to the abduction axis and the first of
//! them crossing it, the links between them and the fingertip point all in the plane
//! perpendicular to the flexion axes. A chain that is that, within a tolerance, is read as: the
//! base frame `B` (origin where the abduction and first flexion axes cross, `z` the abduction
//! axis, `y` against the flexion axis, so that `theta2` turns about `-y` as in the paper), the
//! link lengths, and how the model's joint values map to the paper's angles:
//! `theta_i = sign_i (q_i - ref_i) + offset_i` (the offsets are the angles the model's links make
//! at its zero posture, e.g. a finger modelled straight along `z` has `theta2 = 90 deg` there).

use glam::{DMat3, DQuat, DVec3};
use glamx::DPose3;

use super::KinematicTree;
use crate::error::{Error, Result};
use crate::finger::JointRange;

/// A chain with the paper's structure.
#[derive(Debug, Clone, PartialEq)]
pub struct PaperFinger {
    /// The tree's joints for `theta1..theta4`.
    pub joints: [usize; 4],
    /// The base frame `B` in the palm body's frame.
    pub palm_from_base: DPose3,
    /// `[a2, a3, a4]` (m): first flexion axis to second, second to third, third to the tip.
    pub link_lengths_m: [f64; 3],
    /// `theta_i = sign_i (q_i - ref_i) + offset_i`: the signs.
    pub signs: [f64; 4],
    /// ... and the offsets (rad).
    pub offsets_rad: [f64; 4],
    /// The ranges of `theta1..theta4` (rad), from the model's (unlimited joints: a full turn
    /// about the zero posture).
    pub joint_ranges_rad: [JointRange; 4],
    /// `theta4 = coupling * theta3` where the model couples the last two joints that way.
    pub coupling: Option<f64>,
    /// Where the model does not couple them and the hand's spec does not either, but a fixed
    /// tendon runs over just those two joints: the tendon and the coupling it gives
    /// ([`KinematicTree::tendon_coupling`]: its length shared equally), which the hand plans
    /// with ([`KinematicTree::paper_hand`] fills it in).
    pub tendon_coupling: Option<(String, f64)>,
    /// What of the model's collision geometry on the finger a hand built by
    /// [`KinematicTree::paper_hand`] does not use, and why.
    pub shape_notes: Vec<String>,
}

impl PaperFinger {
    /// The paper's angles of the model's joint vector `q`.
    pub fn paper_angles(&self, tree: &KinematicTree, q: &[f64]) -> [f64; 4] {
        std::array::from_fn(|i| {
            let j = self.joints[i];
            self.signs[i] * (q[j] - tree.joints[j].reference_rad) + self.offsets_rad[i]
        })
    }

    /// The model's joint values of the paper's angles, written into `q`.
    pub fn set_model_joints(&self, tree: &KinematicTree, theta: &[f64; 4], q: &mut [f64]) {
        for (i, &j) in self.joints.iter().enumerate() {
            q[j] = (theta[i] - self.offsets_rad[i]) / self.signs[i] + tree.joints[j].reference_rad;
        }
    }
}

/// One finger of a hand built from a tree: where its tip is and what the model does not say.
#[derive(Debug, Clone, PartialEq)]
pub struct TreeFingerSpec {
    /// The finger's name in the hand.
    pub name: String,
    /// The body its fingertip point is fixed in.
    pub tip_body: String,
    /// The semi-ball centre in that body's frame (m).
    pub tip_point_m: DVec3,
    /// The semi-ball's radius (m).
    pub tip_radius_m: f64,
    /// `theta4 = coupling * theta3` for planning where the model leaves the last two joints
    /// free (the paper's finger is coupled; the BH-4's is 2/3).
    pub coupling: Option<f64>,
    /// Radii of the collision capsules of links 2, 3, 4 (m).
    pub link_radii_m: [f64; 3],
}

impl KinematicTree {
    /// A hand of the paper's fingers found on this tree: the palm body `palm_body` (its frame
    /// is the palm frame), its shape `palm`, and the fingers `fingers`; with each finger's map
    /// from the model's joints. Default joint drives (10 N m/rad, 0.1 N m s/rad). The model's
    /// colliding geoms on each finger's links become its link shapes
    /// ([`KinematicTree::finger_link_shapes`]), in place of the capsules of those links.
    ///
    /// A finger's planning coupling is the model's (a joint equality, a `<mimic>`), else the
    /// spec's, else a fixed tendon's over its last two joints (see
    /// [`PaperFinger::tendon_coupling`]).
    ///
    /// Errors: a body that does not exist, a chain that is not the paper's finger (why), a
    /// finger whose model has no coupling and whose spec and tendons give none, and whatever
    /// [`Hand::from_model`](crate::hand::Hand::from_model) refuses.
    pub fn paper_hand(
        &self,
        name: &str,
        palm_body: &str,
        palm: crate::hand::Palm,
        fingers: &[TreeFingerSpec],
        tolerance: f64,
    ) -> Result<(crate::hand::Hand, Vec<PaperFinger>)> {
        let missing = |what: &str, body: &str| Error::InvalidHand {
            source_name: format!("hand `{name}`"),
            line: None,
            field: what.to_string(),
            reason: format!("names the body `{body}`, which the model does not have"),
        };
        let palm_index = self
            .body(palm_body)
            .ok_or_else(|| missing("palm_body", palm_body))?;
        let mut found = Vec::with_capacity(fingers.len());
        let mut models = Vec::with_capacity(fingers.len());
        for (i, spec) in fingers.iter().enumerate() {
            let tip = self
                .body(&spec.tip_body)
                .ok_or_else(|| missing(&format!("fingers[{i}].tip_body"), &spec.tip_body))?;
            let mut finger = self.paper_finger(palm_index, tip, spec.tip_point_m, tolerance)?;
            if finger.coupling.is_none() && spec.coupling.is_none() {
                finger.tendon_coupling = self
                    .tendon_coupling(finger.joints[3], finger.joints[2])
                    .and_then(|(t, c)| {
                        Some((t.name.clone(), finger.paper_coupling(&c, tolerance)?))
                    })
                    .and_then(|(t, k)| k.ok().map(|k| (t, k)));
            }
            let coupling = finger
                .coupling
                .or(spec.coupling)
                .or(finger.tendon_coupling.as_ref().map(|(_, k)| *k))
                .ok_or_else(|| Error::InvalidHand {
                    source_name: format!("hand `{name}`"),
                    line: None,
                    field: format!("fingers[{i}].coupling"),
                    reason:
                        "the model leaves theta4 free of theta3; give the coupling to plan with \
                         (2/3 on the BH-4)"
                            .into(),
                })?;
            let drive = crate::finger::JointDrive::default();
            models.push(crate::hand::FingerModel {
                name: spec.name.clone(),
                link_lengths_m: finger.link_lengths_m,
                tip_radius_m: spec.tip_radius_m,
                coupling,
                joint_ranges_rad: finger.joint_ranges_rad.map(Into::into),
                palm_from_base: crate::hand::pose_to_row_major(&finger.palm_from_base),
                link_radii_m: spec.link_radii_m,
                joint_stiffness_nm_per_rad: drive.stiffness_nm_per_rad,
                joint_damping_nms_per_rad: drive.damping_nms_per_rad,
                link_shapes: Vec::new(),
            });
            found.push(finger);
        }
        let model = crate::hand::HandModel {
            name: name.to_string(),
            palm,
            fingers: models,
        };
        let hand = crate::hand::Hand::from_model(&model, "built from a kinematic tree")?;
        // The model's collision geoms on the fingers' links, in place of their capsules.
        let mut model = model;
        for (i, finger) in found.iter_mut().enumerate() {
            let (shapes, notes) = self.finger_link_shapes(palm_index, finger, &hand.fingers[i]);
            model.fingers[i].link_shapes = shapes;
            finger.shape_notes = notes;
        }
        let hand = crate::hand::Hand::from_model(&model, "built from a kinematic tree")?;
        Ok((hand, found))
    }

    /// The paper's finger on the chain from body `palm` to the point `tip_in_body` of body
    /// `tip` (exactly four hinges between them), within `tolerance` (m for distances, and as
    /// the sine of an angle for directions). Errors say which condition fails, by how much.
    pub fn paper_finger(
        &self,
        palm: usize,
        tip: usize,
        tip_in_body: DVec3,
        tolerance: f64,
    ) -> Result<PaperFinger> {
        let name = self.bodies[tip].name.clone();
        let refuse = |reason: String| Error::InvalidHand {
            source_name: "kinematic tree".into(),
            line: None,
            field: format!("finger to `{name}`"),
            reason,
        };
        // The joints between the palm and the tip.
        let below_palm = |mut b: usize| loop {
            if b == palm {
                return true;
            }
            match self.bodies[b].parent {
                Some(p) => b = p,
                None => return false,
            }
        };
        if !below_palm(tip) {
            return Err(refuse(format!(
                "`{name}` is not below the palm body `{}`",
                self.bodies[palm].name
            )));
        }
        let chain: Vec<usize> = self
            .chain_of(tip)
            .into_iter()
            .filter(|&j| self.joints[j].body != palm && below_palm(self.joints[j].body))
            .collect();
        let Ok(joints) = <[usize; 4]>::try_from(chain.as_slice()) else {
            return Err(refuse(format!(
                "has {} hinges between the palm and the tip; the paper's finger has 4",
                chain.len()
            )));
        };
        let q: Vec<f64> = self.joints.iter().map(|j| j.reference_rad).collect();
        let (poses, axes) = self.frames(&q)?;
        let palm_from_world = poses[palm].inverse();
        let axis = |k: usize| palm_from_world.rotation * axes[joints[k]].0;
        let anchor = |k: usize| palm_from_world.transform_point(axes[joints[k]].1);
        let tip_point = palm_from_world.transform_point(poses[tip].transform_point(tip_in_body));
        let (a0, flex) = (axis(0), axis(1));
        if a0.dot(flex).abs() > tolerance {
            return Err(refuse(format!(
                "the first flexion axis is not perpendicular to the abduction axis (cosine {:.2e})",
                a0.dot(flex)
            )));
        }
        let mut signs = [1.0; 4];
        for (k, sign) in signs.iter_mut().enumerate().skip(2) {
            let a = axis(k);
            if a.cross(flex).length() > tolerance {
                return Err(refuse(format!(
                    "flexion axis {k} is not parallel to the first (sine {:.2e})",
                    a.cross(flex).length()
                )));
            }
            *sign = a.dot(flex).signum();
        }
        // Where the abduction axis and the first flexion axis cross (or come nearest).
        let (p0, p1) = (anchor(0), anchor(1));
        let normal = a0.cross(flex).normalize();
        let gap = (p1 - p0).dot(normal);
        if gap.abs() > tolerance {
            return Err(refuse(format!(
                "the first flexion axis passes {:.2e} m from the abduction axis; they must cross",
                gap.abs()
            )));
        }
        // The crossing: p0 + t a0 = p1 + s flex, dotted with a0 and with flex.
        let d = p1 - p0;
        let origin =
            p0 + a0 * (d.dot(a0) - d.dot(flex) * flex.dot(a0)) / (1.0 - flex.dot(a0).powi(2));
        // The flexion plane through the origin: each later axis met there, and the tip in it.
        let in_plane = |p: DVec3| p - flex * (p - origin).dot(flex);
        let (e2, e3) = (in_plane(anchor(2)), in_plane(anchor(3)));
        let off_plane = (tip_point - origin).dot(flex);
        if off_plane.abs() > tolerance {
            return Err(refuse(format!(
                "the tip is {:.2e} m out of the plane of the flexion",
                off_plane.abs()
            )));
        }
        let link_lengths_m = [
            (e2 - origin).length(),
            (e3 - e2).length(),
            (tip_point - e3).length(),
        ];
        if link_lengths_m.iter().any(|l| *l < 1e-6) {
            return Err(refuse(format!(
                "a link has no length ({link_lengths_m:?} m); the flexion axes and the tip must \
                 be apart"
            )));
        }
        // The base frame: z the abduction axis, y against the first flexion axis.
        let z0 = a0;
        let y0 = -flex;
        let x0 = y0.cross(z0);
        let rotation = DQuat::from_mat3(&DMat3::from_cols(x0, y0, z0)).normalize();
        let palm_from_base = DPose3::from_parts(origin, rotation);
        // At the model's zero posture: each link's direction in the (x0, z0) plane, the paper's
        // angle of link k being theta2 + ... + theta(k).
        let direction = |from: DVec3, to: DVec3| {
            let v = to - from;
            v.dot(z0).atan2(v.dot(x0))
        };
        let absolute = [
            direction(origin, e2),
            direction(e2, e3),
            direction(e3, tip_point),
        ];
        let offsets_rad = [
            0.0,
            absolute[0],
            wrap(absolute[1] - absolute[0]),
            wrap(absolute[2] - absolute[1]),
        ];
        let ranges = std::array::from_fn(|i| {
            let joint = &self.joints[joints[i]];
            let (lo, hi) = joint.range_rad.map_or(
                (
                    joint.reference_rad - std::f64::consts::PI,
                    joint.reference_rad + std::f64::consts::PI,
                ),
                |r| (r.min, r.max),
            );
            let ends = [lo, hi].map(|v| signs[i] * (v - joint.reference_rad) + offsets_rad[i]);
            JointRange {
                min: ends[0].min(ends[1]),
                max: ends[0].max(ends[1]),
            }
        });
        let mut finger = PaperFinger {
            joints,
            palm_from_base,
            link_lengths_m,
            signs,
            offsets_rad,
            joint_ranges_rad: ranges,
            coupling: None,
            tendon_coupling: None,
            shape_notes: Vec::new(),
        };
        finger.coupling = self
            .couplings
            .iter()
            .find_map(|c| finger.paper_coupling(c, tolerance))
            .transpose()
            .map_err(|c| {
                refuse(format!(
                    "the model couples theta4 to theta3 by {c}, but its zero posture is not in \
                     that proportion (theta3 {:.4}, theta4 {:.4} rad)",
                    offsets_rad[2], offsets_rad[3]
                ))
            })?;
        Ok(finger)
    }
}

impl PaperFinger {
    /// `theta4 = k theta3` of `c`, where `c` couples the finger's last two joints linearly
    /// (`None` otherwise); `Err(k)` where the zero posture is not in that proportion (both
    /// offsets in it).
    fn paper_coupling(
        &self,
        c: &super::JointCoupling,
        tolerance: f64,
    ) -> Option<std::result::Result<f64, f64>> {
        let linear = c.polycoef[0] == 0.0 && c.polycoef[2..].iter().all(|a| *a == 0.0);
        if c.follower != self.joints[3] || c.leader != Some(self.joints[2]) || !linear {
            return None;
        }
        let k = self.signs[3] * c.polycoef[1] / self.signs[2];
        let off = (self.offsets_rad[3] - k * self.offsets_rad[2]).abs() > tolerance;
        Some(if off { Err(k) } else { Ok(k) })
    }
}

fn wrap(angle: f64) -> f64 {
    (angle + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::finger::{Finger, FingerGeometry};

    /// A finger modelled as the Allegro's are: straight up along its abduction axis at the zero
    /// posture, flexing about +y, the last joint's axis reversed, a reference angle on one
    /// joint; placed on the palm turned and shifted.
    const FINGER: &str = r#"<mujoco><compiler angle="radian"/><worldbody>
      <body name="palm" pos="0.1 -0.2 0.3" quat="0.9 0.1 -0.3 0.2">
        <body name="base" pos="0.01 0.04 0.002" quat="0.99 -0.04 0 0">
          <joint name="j0" axis="0 0 1" range="-0.47 0.47"/>
          <body name="proximal" pos="0 0 0.0164">
            <joint name="j1" axis="0 1 0" range="-0.196 1.61" ref="0.1"/>
            <body name="medial" pos="0 0 0.054">
              <joint name="j2" axis="0 1 0" range="-0.174 1.709"/>
              <body name="distal" pos="0 0 0.0384">
                <joint name="j3" axis="0 -1 0" range="-1.6 0.2"/>
                <body name="tip"/>
              </body>
            </body>
          </body>
        </body>
      </body></worldbody></mujoco>"#;

    #[test]
    fn an_allegro_style_finger_is_the_papers_with_offsets_and_signs() {
        let tree = super::super::mjcf::from_mjcf_str(FINGER, "finger.xml").unwrap();
        let (palm, tip) = (tree.body("palm").unwrap(), tree.body("tip").unwrap());
        let tip_point = DVec3::new(0.0, 0.0, 0.0267);
        let found = tree.paper_finger(palm, tip, tip_point, 1e-9).unwrap();
        for (a, b) in found.link_lengths_m.iter().zip([0.054, 0.0384, 0.0267]) {
            assert!((a - b).abs() < 1e-12, "{:?}", found.link_lengths_m);
        }
        // Straight up at the zero posture: theta2 = 90 deg there; the reversed last axis.
        assert!((found.offsets_rad[1] - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(found.signs, [1.0, 1.0, 1.0, -1.0]);
        assert!(found.coupling.is_none());
        let finger = Finger::new(
            "index",
            FingerGeometry {
                link_lengths_m: found.link_lengths_m,
                tip_radius_m: 0.012,
                coupling: 1.0,
                joint_ranges_rad: found.joint_ranges_rad,
                link_radii_m: [0.008; 3],
                drive: Default::default(),
            },
        )
        .unwrap();
        let mut seed = 5u64;
        for _ in 0..500 {
            let q: Vec<f64> = tree
                .joints
                .iter()
                .map(|j| {
                    let r = j.range_rad.unwrap();
                    seed ^= seed << 13;
                    seed ^= seed >> 7;
                    seed ^= seed << 17;
                    r.min + (seed >> 11) as f64 / (1u64 << 53) as f64 * (r.max - r.min)
                })
                .collect();
            let theta = found.paper_angles(&tree, &q);
            // The mapped angles are in the mapped ranges, and map back.
            for (t, r) in theta.iter().zip(&found.joint_ranges_rad) {
                assert!(*t >= r.min - 1e-12 && *t <= r.max + 1e-12);
            }
            let mut back = vec![0.0; q.len()];
            found.set_model_joints(&tree, &theta, &mut back);
            assert!(back.iter().zip(&q).all(|(a, b)| (a - b).abs() < 1e-12));
            // The paper's FK in the base frame, placed on the palm, is the tree's tip.
            let poses = tree.body_poses(&q).unwrap();
            let in_palm = poses[palm]
                .inverse()
                .transform_point(poses[tip].transform_point(tip_point));
            let ours = found.palm_from_base.transform_point(finger.forward(&theta));
            assert!(
                (ours - in_palm).length() < 1e-12,
                "{} m",
                (ours - in_palm).length()
            );
        }
    }

    #[test]
    fn a_tendon_over_the_last_two_joints_gives_the_coupling_the_spec_does_not() {
        // The last joint's axis is reversed, so the tendon that curls both has coef -1 on it.
        let tendon = FINGER.replace(
            "</worldbody></mujoco>",
            r#"</worldbody><tendon><fixed name="curl"><joint joint="j2" coef="1"/>
               <joint joint="j3" coef="-1"/></fixed></tendon></mujoco>"#,
        );
        let spec = |coupling| TreeFingerSpec {
            name: "index".into(),
            tip_body: "tip".into(),
            tip_point_m: DVec3::new(0.0, 0.0, 0.0267),
            tip_radius_m: 0.012,
            coupling,
            link_radii_m: [0.008; 3],
        };
        let palm = crate::Hand::bh4().palm.clone();
        let tree = super::super::mjcf::from_mjcf_str(&tendon, "tendon.xml").unwrap();
        let (hand, found) = tree
            .paper_hand("t", "palm", palm.clone(), &[spec(None)], 1e-9)
            .unwrap();
        assert_eq!(found[0].tendon_coupling, Some(("curl".to_string(), 1.0)));
        assert!(found[0].coupling.is_none());
        assert_eq!(hand.fingers[0].finger.geometry().coupling, 1.0);
        // theta4 = theta3 is the tendon's equal split: coef_3 q_3 = coef_4 q_4.
        let (_, c) = tree.tendon_coupling(3, 2).unwrap();
        assert_eq!(c.polycoef, [0.0, -1.0, 0.0, 0.0, 0.0]);
        // The spec's coupling is the user's word: it wins.
        let (hand, found) = tree
            .paper_hand("t", "palm", palm.clone(), &[spec(Some(0.6667))], 1e-9)
            .unwrap();
        assert!(found[0].tendon_coupling.is_none());
        assert_eq!(hand.fingers[0].finger.geometry().coupling, 0.6667);
        // Without the tendon, the spec must give it.
        let plain = super::super::mjcf::from_mjcf_str(FINGER, "finger.xml").unwrap();
        let e = plain
            .paper_hand("t", "palm", palm, &[spec(None)], 1e-9)
            .unwrap_err();
        assert!(e.to_string().contains("coupling"), "{e}");
    }

    #[test]
    fn chains_that_are_not_the_papers_say_why() {
        let tree = super::super::mjcf::from_mjcf_str(FINGER, "finger.xml").unwrap();
        let (palm, tip) = (tree.body("palm").unwrap(), tree.body("tip").unwrap());
        // The tip off the flexion plane.
        let e = tree
            .paper_finger(palm, tip, DVec3::new(0.0, 0.01, 0.0267), 1e-9)
            .unwrap_err();
        assert!(e.to_string().contains("out of the plane"), "{e}");
        // Two hinges only below the proximal body (its own moves it, not the finger on it).
        let proximal = tree.body("proximal").unwrap();
        let e = tree
            .paper_finger(proximal, tip, DVec3::ZERO, 1e-9)
            .unwrap_err();
        assert!(e.to_string().contains("has 2 hinges"), "{e}");
        // A flexion axis turned.
        let bent = FINGER.replace(
            r#"<joint name="j2" axis="0 1 0""#,
            r#"<joint name="j2" axis="0.2 1 0""#,
        );
        let tree = super::super::mjcf::from_mjcf_str(&bent, "bent.xml").unwrap();
        let e = tree.paper_finger(palm, tip, DVec3::ZERO, 1e-9).unwrap_err();
        assert!(e.to_string().contains("not parallel"), "{e}");
    }
}
