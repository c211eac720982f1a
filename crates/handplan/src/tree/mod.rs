//! A kinematic tree: bodies, each placed in its parent by a fixed transform and moved by hinge
//! joints, as MuJoCo's MJCF (and URDF) describe a robot; forward kinematics of every body for
//! any tree, a first step towards hands that are not the paper's finger (issue 13).
//!
//! MuJoCo's semantics: a body's frame is its parent's times `parent_from_body` (the body's `pos`
//! and orientation); each of its hinges, in order, then turns the frame by `q - ref` about the
//! joint's axis through the joint's anchor (both in the body's frame).

pub mod chain_hand;
mod finger_shapes;
pub mod found_hand;
pub mod ik;
pub mod mesh;
pub mod mjcf;
pub mod paper_finger;
pub mod sidecar;
pub mod urdf;
pub mod write;

use glam::{DQuat, DVec3};
use glamx::DPose3;

use crate::error::{Error, Result};
use crate::finger::JointRange;

/// One body of the tree.
#[derive(Debug, Clone, PartialEq)]
pub struct TreeBody {
    /// Its name (MJCF's `name`; `body<k>` when it has none).
    pub name: String,
    /// Its parent's index; `None` for a body of the world.
    pub parent: Option<usize>,
    /// Its frame in the parent's (the world's for a body of the world) with every joint at its
    /// reference value.
    pub parent_from_body: DPose3,
    /// Its joints (indices into [`KinematicTree::joints`]), applied in this order.
    pub joints: Vec<usize>,
}

/// A hinge joint.
#[derive(Debug, Clone, PartialEq)]
pub struct TreeJoint {
    /// Its name.
    pub name: String,
    /// The body it moves.
    pub body: usize,
    /// Its axis (unit), in the body's frame.
    pub axis: DVec3,
    /// The point the axis passes through (m), in the body's frame.
    pub anchor_m: DVec3,
    /// Its range (rad), when limited.
    pub range_rad: Option<JointRange>,
    /// The joint value (rad) at which the body sits at `parent_from_body` (MJCF's `ref`).
    pub reference_rad: f64,
}

/// A named point fixed in a body (MJCF's `<site>`): where a fingertip is, for instance.
#[derive(Debug, Clone, PartialEq)]
pub struct TreeSite {
    /// Its name.
    pub name: String,
    /// The body it is fixed in.
    pub body: usize,
    /// Where, in the body's frame (m).
    pub pos_m: DVec3,
}

/// A joint that follows another: MuJoCo's joint equality, `follower - ref_f = a0 + a1 (leader -
/// ref_l) + ... + a4 (leader - ref_l)^4` (URDF's `<mimic>` is `a0 + a1 x`).
#[derive(Debug, Clone, PartialEq)]
pub struct JointCoupling {
    /// The joint that follows (MJCF `joint1`).
    pub follower: usize,
    /// The joint it follows (MJCF `joint2`); `None`: held at `a0`.
    pub leader: Option<usize>,
    /// `a0 .. a4` (rad, rad/rad, ...).
    pub polycoef: [f64; 5],
}

/// MJCF's fixed tendon: a length that is a weighted sum of joint values, `sum coef_i q_i`
/// (an actuator on it drives several joints at once, as the Shadow hand's J0 drives its J1 and
/// J2). It does not tie the joints to each other: [`KinematicTree::tendon_coupling`] is the
/// coupling it gives under a stated assumption.
#[derive(Debug, Clone, PartialEq)]
pub struct FixedTendon {
    /// Its name.
    pub name: String,
    /// Its joints and their coefficients.
    pub joints: Vec<(usize, f64)>,
}

/// The shape of a geom (MJCF `<geom>`, URDF `<collision>`), in its own frame: capsules and
/// cylinders along its `z` axis, centred on its origin.
#[derive(Debug, Clone, PartialEq)]
pub enum GeomShape {
    /// A ball.
    Sphere {
        /// Radius (m).
        radius_m: f64,
    },
    /// A cylinder with hemispherical ends.
    Capsule {
        /// Radius (m).
        radius_m: f64,
        /// Half the length of its cylindrical part (m).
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
        /// Half its extents along its axes (m).
        half_extents_m: DVec3,
    },
    /// An ellipsoid (MJCF).
    Ellipsoid {
        /// Its radii along its axes (m).
        radii_m: DVec3,
    },
    /// A mesh not (yet) read: MJCF's mesh asset name or URDF's file name, its scale and the
    /// file its vertices are in ([`mesh::resolve_meshes`] reads the colliding ones).
    Mesh {
        /// What names it.
        name: String,
        /// Its scale (URDF's `scale`, MJCF's mesh asset's; 1 where not given).
        scale: DVec3,
        /// Its file as the model names it (MJCF: under the compiler's `meshdir`); `None`
        /// where the model gives none.
        file: Option<String>,
    },
    /// A mesh's convex hull (what MuJoCo collides with): the hull's vertices, scaled, in the
    /// geom's frame.
    Hull {
        /// The mesh it is the hull of.
        name: String,
        /// The hull's vertices (m).
        points_m: std::sync::Arc<[DVec3]>,
    },
}

impl GeomShape {
    /// The shape as a hand's link shape, where it is one of those primitives (not an
    /// ellipsoid or a mesh).
    pub fn primitive(&self) -> Option<crate::hand::ShapeModel> {
        use crate::hand::ShapeModel;
        Some(match *self {
            GeomShape::Sphere { radius_m } => ShapeModel::Sphere { radius_m },
            GeomShape::Capsule {
                radius_m,
                half_length_m,
            } => ShapeModel::Capsule {
                radius_m,
                half_length_m,
            },
            GeomShape::Cylinder {
                radius_m,
                half_length_m,
            } => ShapeModel::Cylinder {
                radius_m,
                half_length_m,
            },
            GeomShape::Box { half_extents_m } => ShapeModel::Box {
                half_extents_m: half_extents_m.to_array(),
            },
            GeomShape::Ellipsoid { .. } | GeomShape::Mesh { .. } | GeomShape::Hull { .. } => {
                return None
            }
        })
    }
}

/// A shape fixed in a body: its collision geometry (or, in MJCF, a geom that does not collide:
/// `collides` false).
#[derive(Debug, Clone, PartialEq)]
pub struct TreeGeom {
    /// Its name (MJCF's `name`, URDF's `<collision name>`), empty when it has none.
    pub name: String,
    /// The body it is fixed in.
    pub body: usize,
    /// Its frame in the body's.
    pub body_from_geom: DPose3,
    /// Its shape.
    pub shape: GeomShape,
    /// Whether it collides (MJCF: `contype` or `conaffinity` not 0; URDF: every `<collision>`).
    pub collides: bool,
}

/// A joint's axis (unit) and a point on it (m), both in the world frame.
pub type JointAxis = (DVec3, DVec3);

/// Bodies and hinges, parents before children (document order).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct KinematicTree {
    /// The bodies.
    pub bodies: Vec<TreeBody>,
    /// The joints, in the order of the joint vector `q`.
    pub joints: Vec<TreeJoint>,
    /// The joints that follow others.
    pub couplings: Vec<JointCoupling>,
    /// The named points.
    pub sites: Vec<TreeSite>,
    /// The fixed tendons (MJCF); not couplings.
    pub tendons: Vec<FixedTendon>,
    /// The geoms, body by body (in the bodies' order, each body's in document order).
    pub geoms: Vec<TreeGeom>,
}

impl KinematicTree {
    /// The index of the body named `name`.
    pub fn body(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.name == name)
    }

    /// Sets every following joint of `q` from the joint it follows (in the order the couplings
    /// are given, so a follower of a follower is right when given after it).
    pub fn apply_couplings(&self, q: &mut [f64]) {
        for c in &self.couplings {
            let x = c
                .leader
                .map_or(0.0, |l| q[l] - self.joints[l].reference_rad);
            let [a0, a1, a2, a3, a4] = c.polycoef;
            q[c.follower] = self.joints[c.follower].reference_rad
                + a0
                + x * (a1 + x * (a2 + x * (a3 + x * a4)));
        }
    }

    /// The joints no coupling drives: the ones a planner chooses.
    pub fn free_joints(&self) -> Vec<usize> {
        (0..self.joints.len())
            .filter(|j| !self.couplings.iter().any(|c| c.follower == *j))
            .collect()
    }

    /// The site named `name`.
    pub fn site(&self, name: &str) -> Option<&TreeSite> {
        self.sites.iter().find(|s| s.name == name)
    }

    /// The index of the joint named `name`.
    pub fn joint(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// The coupling of `follower` to `leader` that a fixed tendon of exactly those two joints
    /// gives, with the tendon: assumed that the tendon's length is shared equally between them
    /// (`coef_f q_f = coef_l q_l`; on the Shadow hand, whose J0 tendon is `J1 + J2`, `J1 = J2`,
    /// the fingers' unloaded curl; under load the real hand's J1 lags). `None` where no such
    /// tendon is.
    ///
    /// ```
    /// use handplan::tree::mjcf::from_mjcf_str;
    /// let tree = from_mjcf_str(r#"<mujoco><worldbody><body name="a"><joint name="j2"/>
    ///     <body name="b"><joint name="j1"/></body></body></worldbody>
    ///   <tendon><fixed name="j0"><joint joint="j2" coef="1"/><joint joint="j1" coef="2"/></fixed>
    ///   </tendon></mujoco>"#, "t.xml").unwrap();
    /// let (tendon, coupling) = tree.tendon_coupling(1, 0).unwrap();
    /// assert_eq!((tendon.name.as_str(), coupling.polycoef[1]), ("j0", 0.5));
    /// ```
    pub fn tendon_coupling(
        &self,
        follower: usize,
        leader: usize,
    ) -> Option<(&FixedTendon, JointCoupling)> {
        self.tendons.iter().find_map(|t| {
            let [(a, coef_a), (b, coef_b)] = t.joints[..] else {
                return None;
            };
            let (coef_f, coef_l) = match (a, b) {
                _ if (a, b) == (follower, leader) => (coef_a, coef_b),
                _ if (b, a) == (follower, leader) => (coef_b, coef_a),
                _ => return None,
            };
            if coef_f == 0.0 || coef_l == 0.0 {
                return None;
            }
            // q_f = r q_l, measured from the references as JointCoupling is.
            let ratio = coef_l / coef_f;
            let (ref_f, ref_l) = (
                self.joints[follower].reference_rad,
                self.joints[leader].reference_rad,
            );
            let coupling = JointCoupling {
                follower,
                leader: Some(leader),
                polycoef: [ratio * ref_l - ref_f, ratio, 0.0, 0.0, 0.0],
            };
            Some((t, coupling))
        })
    }

    /// Forward kinematics: every body's frame in the world at the joint values `q` (rad, one per
    /// joint in [`KinematicTree::joints`]' order).
    ///
    /// ```
    /// use handplan::tree::mjcf::from_mjcf_str;
    /// let tree = from_mjcf_str(r#"<mujoco><worldbody>
    ///     <body name="link" pos="0 0 0.1"><joint name="j" axis="0 0 1"/>
    ///       <body name="tip" pos="0.05 0 0"/></body>
    ///   </worldbody></mujoco>"#, "two.xml").unwrap();
    /// let poses = tree.body_poses(&[std::f64::consts::FRAC_PI_2]).unwrap();
    /// let tip = poses[tree.body("tip").unwrap()].translation;
    /// assert!((tip - handplan::glam::DVec3::new(0.0, 0.05, 0.1)).length() < 1e-15);
    /// ```
    pub fn body_poses(&self, q: &[f64]) -> Result<Vec<DPose3>> {
        Ok(self.frames(q)?.0)
    }

    /// Every body's frame in the world, and every joint's axis and anchor in the world (where
    /// it turns its body), at `q`.
    pub fn frames(&self, q: &[f64]) -> Result<(Vec<DPose3>, Vec<JointAxis>)> {
        self.check_joint_vector("q", q)?;
        let mut poses: Vec<DPose3> = Vec::with_capacity(self.bodies.len());
        let mut axes = vec![(DVec3::Z, DVec3::ZERO); self.joints.len()];
        for body in &self.bodies {
            let parent = body.parent.map_or(DPose3::IDENTITY, |p| poses[p]);
            let mut frame = parent * body.parent_from_body;
            for &j in &body.joints {
                let joint = &self.joints[j];
                // The axis and anchor do not move under their own turn.
                axes[j] = (
                    frame.rotation * joint.axis,
                    frame.transform_point(joint.anchor_m),
                );
                let turn = DQuat::from_axis_angle(joint.axis, q[j] - joint.reference_rad);
                // About the axis through the anchor: T(anchor) R T(-anchor).
                let about_anchor = DPose3::from_parts(joint.anchor_m - turn * joint.anchor_m, turn);
                frame *= about_anchor;
            }
            poses.push(frame);
        }
        Ok((poses, axes))
    }

    /// That `q` (named `what` in the error) is one finite value per joint.
    pub(crate) fn check_joint_vector(&self, what: &str, q: &[f64]) -> Result<()> {
        if q.len() != self.joints.len() {
            return Err(Error::InvalidHand {
                source_name: "kinematic tree".into(),
                line: None,
                field: what.into(),
                reason: format!(
                    "has {} values; the tree has {} joints",
                    q.len(),
                    self.joints.len()
                ),
            });
        }
        crate::error::ensure_finite(what, q)
    }

    /// The joints that move body `body`: its own and its ancestors', root first.
    pub fn chain_of(&self, body: usize) -> Vec<usize> {
        let mut chain = Vec::new();
        let mut current = Some(body);
        while let Some(b) = current {
            chain.extend(self.bodies[b].joints.iter().rev());
            current = self.bodies[b].parent;
        }
        chain.reverse();
        chain
    }

    /// A point fixed in body `body` (`point_in_body`, m): where it is in the world at `q`, and
    /// its Jacobian, one column (m/rad, world frame) per joint of [`KinematicTree::chain_of`].
    ///
    /// ```
    /// use handplan::tree::mjcf::from_mjcf_str;
    /// let tree = from_mjcf_str(r#"<mujoco><worldbody>
    ///     <body name="link"><joint name="j" axis="0 0 1"/><body name="tip" pos="0.05 0 0"/></body>
    ///   </worldbody></mujoco>"#, "one.xml").unwrap();
    /// let tip = tree.body("tip").unwrap();
    /// let (p, jacobian) = tree.point_jacobian(&[0.0], tip, Default::default()).unwrap();
    /// // Turning about z moves the tip along y at 0.05 m/rad.
    /// assert!((jacobian[0] - handplan::glam::DVec3::new(0.0, 0.05, 0.0)).length() < 1e-15);
    /// # let _ = p;
    /// ```
    pub fn point_jacobian(
        &self,
        q: &[f64],
        body: usize,
        point_in_body: DVec3,
    ) -> Result<(DVec3, Vec<DVec3>)> {
        let (poses, axes) = self.frames(q)?;
        let point = poses[body].transform_point(point_in_body);
        let columns = self
            .chain_of(body)
            .iter()
            .map(|&j| {
                let (axis, anchor) = axes[j];
                axis.cross(point - anchor)
            })
            .collect();
        Ok((point, columns))
    }
}
