//! A hand of any fingers: each finger the chain of hinges from the palm body down to the body
//! that carries its fingertip, whatever its joints' axes and offsets (the Allegro's thumb, the
//! Shadow's thumb and little finger, the LEAP's fingers), solved by the numerical position IK of
//! [`ChainIk`]. The paper's finger ([`KinematicTree::paper_hand`]) is the special case with the
//! exact solver; this is the general one (issue 13).
//!
//! Frames: the palm frame is the palm body's frame. Every posture is the tree's whole joint
//! vector `q` ([`KinematicTree::joints`]' order): the fingers' chains set, every other joint (a
//! wrist, a finger the hand does not use) at the rest posture.

use glam::DVec3;
use glamx::DPose3;

use super::ik::{ChainIk, TreeIkOptions};
use super::paper_finger::TreeFingerSpec;
use super::KinematicTree;
use crate::error::{num, Error, Result};

/// One finger: a chain of the tree and its fingertip's semi-ball.
#[derive(Debug, Clone)]
pub struct ChainFinger {
    /// The finger's name.
    pub name: String,
    /// The body its semi-ball is fixed in.
    pub tip_body: usize,
    /// The semi-ball's centre in that body's frame (m).
    pub tip_point_m: DVec3,
    /// The semi-ball's radius (m).
    pub tip_radius_m: f64,
    /// The first body below the palm on the finger's chain: it and every body below it are the
    /// finger's.
    pub first_body: usize,
    /// The IK of the semi-ball's centre, targets in the palm frame.
    pub ik: ChainIk,
}

impl ChainFinger {
    /// The chain's joints (indices into the tree's), root first, followers included.
    pub fn joints(&self) -> &[usize] {
        self.ik.joints()
    }
}

/// A hand whose fingers are any chains of a kinematic tree.
#[derive(Debug, Clone)]
pub struct ChainHand {
    /// The hand's name.
    pub name: String,
    /// The model.
    pub tree: KinematicTree,
    /// The palm body: its frame is the palm frame.
    pub palm_body: usize,
    /// The fingers, in the hand file's order.
    pub fingers: Vec<ChainFinger>,
    /// The posture the hand starts from and returns to: every joint at its reference value
    /// (the model's zero posture, an open hand on the models we know), clamped into its range,
    /// and couplings applied.
    pub rest_q: Vec<f64>,
    /// Which finger each body belongs to (`None`: the palm and everything that does not move
    /// with a finger of the hand).
    pub owner: Vec<Option<usize>>,
    /// What the hand assumes that the model does not say (a tendon's split as a coupling).
    pub notes: Vec<String>,
    /// The palm's normal (palm frame, unit) where the hand file gives it; `None`: the planner
    /// takes the thinnest axis of the palm body's largest box.
    pub palm_normal: Option<DVec3>,
}

impl ChainHand {
    /// The hand of the fingers `fingers` on `tree` below the body `palm_body`. A fixed tendon
    /// over exactly two joints of one finger, neither coupled by the model, couples them with
    /// its length shared equally ([`KinematicTree::tendon_coupling`]; the Shadow's `J1 = J2`),
    /// said in [`ChainHand::notes`].
    ///
    /// Errors: a palm or tip body the model does not have, a tip body not below the palm, two
    /// fingers sharing a body below the palm, a tip radius that is not finite and positive.
    ///
    /// ```
    /// use handplan::tree::{chain_hand::ChainHand, mjcf::from_mjcf_str, paper_finger::TreeFingerSpec};
    /// let tree = from_mjcf_str(r#"<mujoco><compiler angle="radian"/><worldbody>
    ///   <body name="palm"><body name="a" pos="0.02 0 0"><joint name="j1" axis="1 0 0" range="-1 1"/>
    ///     <body name="b" pos="0 0 0.04"><joint name="j2" axis="0 1 0" range="-1.5 1.5"/>
    ///       <body name="tip" pos="0 0 0.03"/></body></body></body>
    ///   </worldbody></mujoco>"#, "finger.xml").unwrap();
    /// let spec = TreeFingerSpec { name: "f".into(), tip_body: "tip".into(),
    ///     tip_point_m: Default::default(), tip_radius_m: 0.01, coupling: None, link_radii_m: [0.008; 3] };
    /// let hand = ChainHand::new(tree, "two-joint", "palm", &[spec]).unwrap();
    /// let tip = hand.tip_in_palm(0, &hand.rest_q).unwrap();
    /// assert!((tip - handplan::glam::DVec3::new(0.02, 0.0, 0.07)).length() < 1e-15);
    /// ```
    pub fn new(
        tree: KinematicTree,
        name: &str,
        palm_body: &str,
        fingers: &[TreeFingerSpec],
    ) -> Result<ChainHand> {
        let refuse = |field: String, reason: String| Error::InvalidHand {
            source_name: format!("hand `{name}`"),
            line: None,
            field,
            reason,
        };
        let palm = tree.body(palm_body).ok_or_else(|| {
            refuse(
                "palm_body".into(),
                format!("names the body `{palm_body}`, which the model does not have"),
            )
        })?;
        // A fixed tendon over two joints of one finger, neither coupled by the model (the
        // Shadow's J0 tendon is J1 + J2), plans with its length shared equally, as the paper's
        // fingers do ([`KinematicTree::tendon_coupling`]).
        let mut tree = tree;
        let palm_chain = tree.chain_of(palm).len();
        let mut notes = Vec::new();
        for spec in fingers {
            let Some(tip) = tree.body(&spec.tip_body) else {
                continue;
            };
            let chain: Vec<usize> = tree
                .chain_of(tip)
                .get(palm_chain..)
                .unwrap_or_default()
                .to_vec();
            let free =
                |j: usize, tree: &KinematicTree| !tree.couplings.iter().any(|c| c.follower == j);
            let pairs: Vec<(usize, usize)> = tree
                .tendons
                .iter()
                .filter_map(|t| match t.joints[..] {
                    [(a, _), (b, _)] => {
                        let (ia, ib) = (
                            chain.iter().position(|&j| j == a)?,
                            chain.iter().position(|&j| j == b)?,
                        );
                        Some(if ia < ib { (a, b) } else { (b, a) })
                    }
                    _ => None,
                })
                .collect();
            for (leader, follower) in pairs {
                if !(free(leader, &tree) && free(follower, &tree)) {
                    continue;
                }
                if let Some((tendon, coupling)) = tree.tendon_coupling(follower, leader) {
                    notes.push(format!(
                        "finger `{}` plans with `{}` = {} x `{}` from the tendon `{}` (its length \
                         shared equally by the two joints)",
                        spec.name,
                        tree.joints[follower].name,
                        num(coupling.polycoef[1]),
                        tree.joints[leader].name,
                        tendon.name
                    ));
                    tree.couplings.push(coupling);
                }
            }
        }
        let mut rest_q: Vec<f64> = tree
            .joints
            .iter()
            .map(|j| {
                j.range_rad
                    .map_or(j.reference_rad, |r| j.reference_rad.clamp(r.min, r.max))
            })
            .collect();
        tree.apply_couplings(&mut rest_q);
        let mut owner: Vec<Option<usize>> = vec![None; tree.bodies.len()];
        let mut chain_fingers = Vec::with_capacity(fingers.len());
        for (i, spec) in fingers.iter().enumerate() {
            let tip = tree.body(&spec.tip_body).ok_or_else(|| {
                refuse(
                    format!("fingers[{i}].tip_body"),
                    format!(
                        "names the body `{}`, which the model does not have",
                        spec.tip_body
                    ),
                )
            })?;
            if !(spec.tip_radius_m.is_finite() && spec.tip_radius_m > 0.0) {
                return Err(refuse(
                    format!("fingers[{i}].tip_radius_m"),
                    format!(
                        "is {}; give the fingertip's radius in metres (> 0)",
                        spec.tip_radius_m
                    ),
                ));
            }
            let path = tree.path_to(tip);
            let below = path.iter().position(|&b| b == palm).ok_or_else(|| {
                refuse(
                    format!("fingers[{i}].tip_body"),
                    format!(
                        "`{}` is not below the palm body `{palm_body}`; name a body of the \
                         finger",
                        spec.tip_body
                    ),
                )
            })?;
            let first_body = *path.get(below + 1).ok_or_else(|| {
                refuse(
                    format!("fingers[{i}].tip_body"),
                    "is the palm body itself; name the finger's last body".into(),
                )
            })?;
            for (b, owned) in owner.iter_mut().enumerate() {
                if tree.path_to(b).contains(&first_body) {
                    if let Some(other) = *owned {
                        return Err(refuse(
                            format!("fingers[{i}].tip_body"),
                            format!(
                                "`{}` is on the finger `{}`'s chain; each finger needs its own",
                                spec.tip_body, fingers[other].name
                            ),
                        ));
                    }
                    *owned = Some(i);
                }
            }
            let ik = tree.chain_ik(Some(palm), tip, spec.tip_point_m, &rest_q)?;
            chain_fingers.push(ChainFinger {
                name: spec.name.clone(),
                tip_body: tip,
                tip_point_m: spec.tip_point_m,
                tip_radius_m: spec.tip_radius_m,
                first_body,
                ik,
            });
        }
        Ok(ChainHand {
            name: name.to_string(),
            tree,
            palm_body: palm,
            fingers: chain_fingers,
            rest_q,
            owner,
            notes,
            palm_normal: None,
        })
    }

    /// Every body's frame in the palm frame at the posture `q`.
    pub fn body_poses_in_palm(&self, q: &[f64]) -> Result<Vec<DPose3>> {
        let world = self.tree.body_poses(q)?;
        let palm_from_world = world[self.palm_body].inverse();
        Ok(world.into_iter().map(|p| palm_from_world * p).collect())
    }

    /// Finger `finger`'s semi-ball centre in the palm frame at `q`.
    pub fn tip_in_palm(&self, finger: usize, q: &[f64]) -> Result<DVec3> {
        let f = &self.fingers[finger];
        Ok(self.body_poses_in_palm(q)?[f.tip_body].transform_point(f.tip_point_m))
    }

    /// The finger's chain values in `q`.
    pub fn finger_values(&self, finger: usize, q: &[f64]) -> Vec<f64> {
        self.fingers[finger]
            .joints()
            .iter()
            .map(|&j| q[j])
            .collect()
    }

    /// `q` with the finger's chain set to `values`.
    pub fn set_finger_values(&self, finger: usize, values: &[f64], q: &mut [f64]) {
        for (&j, &v) in self.fingers[finger].joints().iter().zip(values) {
            q[j] = v;
        }
    }

    /// Puts finger `finger`'s semi-ball centre at `target_in_palm` from the posture `q`
    /// (the finger's chain as the start), returning the posture with the chain solved.
    ///
    /// Errors: [`Error::Infeasible`] (phase `ik`) when no start reaches the target within the
    /// joint ranges.
    pub fn solve_tip(
        &self,
        finger: usize,
        target_in_palm: DVec3,
        q: &[f64],
        options: &TreeIkOptions,
    ) -> Result<Vec<f64>> {
        let start = self.finger_values(finger, q);
        let found = self.fingers[finger]
            .ik
            .solve(target_in_palm, &start, options)?;
        let mut out = q.to_vec();
        self.set_finger_values(finger, &found.values, &mut out);
        Ok(out)
    }

    /// How far the finger's joints are inside their ranges at `q`: the smallest distance to a
    /// limit over the chain's joints, as a share of that joint's range (0.5: all at the centre;
    /// 0: one at a limit). Unlimited joints count 0.5.
    pub fn joint_margin(&self, finger: usize, q: &[f64]) -> f64 {
        self.fingers[finger]
            .joints()
            .iter()
            .map(|&j| {
                self.tree.joints[j].range_rad.map_or(0.5, |r| {
                    let width = (r.max - r.min).max(f64::MIN_POSITIVE);
                    ((q[j] - r.min).min(r.max - q[j]) / width).max(0.0)
                })
            })
            .fold(0.5, f64::min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tree::mjcf::from_mjcf_str;

    fn spec(tip: &str) -> TreeFingerSpec {
        TreeFingerSpec {
            name: tip.into(),
            tip_body: tip.into(),
            tip_point_m: DVec3::ZERO,
            tip_radius_m: 0.01,
            coupling: None,
            link_radii_m: [0.008; 3],
        }
    }

    const TWO_FINGERS: &str = r#"<mujoco><compiler angle="radian"/><worldbody>
      <body name="palm" pos="0 0 0.1">
        <body name="a1" pos="0.02 0 0"><joint name="a_j1" axis="1 0 0" range="-1 1"/>
          <body name="a2" pos="0 0 0.04"><joint name="a_j2" axis="0 1 0" range="-1.5 1.5"/>
            <body name="a_tip" pos="0 0 0.03"/></body></body>
        <body name="b1" pos="-0.02 0 0"><joint name="b_j1" axis="0 1 0" range="0.2 1"/>
          <body name="b_tip" pos="0 0 0.05"/></body>
      </body></worldbody></mujoco>"#;

    #[test]
    fn fingers_own_their_bodies_and_solve_in_the_palm_frame() {
        let tree = from_mjcf_str(TWO_FINGERS, "two.xml").unwrap();
        let hand = ChainHand::new(tree, "t", "palm", &[spec("a_tip"), spec("b_tip")]).unwrap();
        let names: Vec<_> = hand.tree.bodies.iter().map(|b| b.name.as_str()).collect();
        let owner = |n: &str| hand.owner[names.iter().position(|m| *m == n).unwrap()];
        assert_eq!(owner("a2"), Some(0));
        assert_eq!(owner("b_tip"), Some(1));
        assert_eq!(owner("palm"), None);
        // b_j1's reference 0 is outside [0.2, 1]: the rest posture clamps it.
        assert_eq!(hand.rest_q[2], 0.2);
        let mut q = hand.rest_q.clone();
        q[0] = 0.3;
        q[1] = -0.7;
        let target = hand.tip_in_palm(0, &q).unwrap();
        let solved = hand
            .solve_tip(0, target, &hand.rest_q, &TreeIkOptions::default())
            .unwrap();
        assert!((hand.tip_in_palm(0, &solved).unwrap() - target).length() < 1e-9);
        assert_eq!(solved[2], hand.rest_q[2], "the other finger stays");
        assert!((hand.joint_margin(1, &hand.rest_q)).abs() < 1e-15);
    }

    #[test]
    fn a_two_joint_tendon_couples_its_joints_equally() {
        let with_tendon = TWO_FINGERS.replace(
            "</worldbody>",
            "</worldbody><tendon><fixed name=\"a_j0\"><joint joint=\"a_j1\" coef=\"1\"/>\
             <joint joint=\"a_j2\" coef=\"1\"/></fixed></tendon>",
        );
        let tree = from_mjcf_str(&with_tendon, "tendon.xml").unwrap();
        let hand = ChainHand::new(tree, "t", "palm", &[spec("a_tip")]).unwrap();
        assert_eq!(hand.notes.len(), 1, "{:?}", hand.notes);
        assert!(
            hand.notes[0].contains("`a_j2` = 1 x `a_j1`"),
            "{}",
            hand.notes[0]
        );
        // The IK moves a_j2 with a_j1: one free joint left for a point, solved where it can be.
        let mut q = hand.rest_q.clone();
        q[0] = 0.4;
        hand.tree.apply_couplings(&mut q);
        assert_eq!(q[1], 0.4);
        let target = hand.tip_in_palm(0, &q).unwrap();
        let solved = hand
            .solve_tip(0, target, &hand.rest_q, &TreeIkOptions::default())
            .unwrap();
        assert!((solved[0] - solved[1]).abs() < 1e-12);
        assert!((hand.tip_in_palm(0, &solved).unwrap() - target).length() < 1e-9);
    }

    #[test]
    fn bad_fingers_are_refused_naming_the_field() {
        let tree = from_mjcf_str(TWO_FINGERS, "two.xml").unwrap();
        let err = |fingers: &[TreeFingerSpec], palm: &str| {
            ChainHand::new(tree.clone(), "t", palm, fingers)
                .unwrap_err()
                .to_string()
        };
        assert!(err(&[spec("nope")], "palm").contains("fingers[0].tip_body"));
        assert!(err(&[spec("a_tip")], "nope").contains("palm_body"));
        assert!(err(&[spec("a_tip")], "b1").contains("not below the palm body"));
        assert!(err(&[spec("a_tip"), spec("a2")], "palm").contains("own"));
        let mut thin = spec("a_tip");
        thin.tip_radius_m = -1.0;
        assert!(err(&[thin], "palm").contains("tip_radius_m"));
    }
}
