//! A model's collision geoms as a paper hand's shapes: on a finger's links, the hand's link
//! shapes ([`crate::hand::LinkShape`]), what the check uses in place of the capsules; on the
//! palm, the palm's box.

use glam::{DQuat, DVec3};

use super::paper_finger::PaperFinger;
use super::{GeomShape, KinematicTree};
use crate::hand::{pose_to_row_major, LinkShape, MountedFinger, Palm, ShapeModel};

/// How close (m) a sphere must be to the semi-ball, centre and radius, to be taken for it.
const SEMI_BALL_TOLERANCE_M: f64 = 1e-6;

impl KinematicTree {
    /// The palm's shape from body `palm`'s colliding geoms: its largest box not turned in the
    /// body's frame (handplan's palm is one box in the palm frame); `None` where it has none.
    ///
    /// ```
    /// use handplan::tree::mjcf::from_mjcf_str;
    /// let tree = from_mjcf_str(r#"<mujoco><worldbody><body name="palm">
    ///     <geom type="box" size="0.01 0.01 0.01"/>
    ///     <geom type="box" size="0.05 0.04 0.01" pos="0 0 -0.01"/>
    ///   </body></worldbody></mujoco>"#, "palm.xml").unwrap();
    /// let handplan::hand::Palm::Box { half_extents_m, center_m } = tree.palm_box(0).unwrap();
    /// assert_eq!((half_extents_m, center_m), ([0.05, 0.04, 0.01], [0.0, 0.0, -0.01]));
    /// ```
    pub fn palm_box(&self, palm: usize) -> Option<Palm> {
        self.geoms
            .iter()
            .filter(|g| g.body == palm && g.collides)
            .filter(|g| g.body_from_geom.rotation.angle_between(DQuat::IDENTITY) < 1e-12)
            .filter_map(|g| match g.shape {
                GeomShape::Box { half_extents_m } => Some((half_extents_m, g.body_from_geom)),
                _ => None,
            })
            .max_by(|a, b| {
                let volume = |h: DVec3| h.x * h.y * h.z;
                volume(a.0).total_cmp(&volume(b.0))
            })
            .map(|(half, pose)| Palm::Box {
                half_extents_m: half.to_array(),
                center_m: pose.translation.to_array(),
            })
    }

    /// The colliding geoms of the bodies finger `found` moves (below body `palm`), in the frames
    /// of `mounted`'s links, and a note on what is left out (meshes, whose vertices are not
    /// read, ellipsoids, bodies moved by joints that are not the finger's). A sphere that is
    /// the semi-ball itself is not a link shape.
    pub fn finger_link_shapes(
        &self,
        palm: usize,
        found: &PaperFinger,
        mounted: &MountedFinger,
    ) -> (Vec<LinkShape>, Vec<String>) {
        let q: Vec<f64> = self.joints.iter().map(|j| j.reference_rad).collect();
        let Ok(poses) = self.body_poses(&q) else {
            return (Vec::new(), Vec::new());
        };
        let theta = found.paper_angles(self, &q);
        let frames = mounted.finger.link_frames(&theta);
        let geometry = mounted.finger.geometry();
        let semi_ball = DVec3::X * geometry.link_lengths_m[2];
        let above_palm = self.chain_of(palm).len();
        let (mut shapes, mut notes) = (Vec::new(), Vec::new());
        for geom in self.geoms.iter().filter(|g| g.collides) {
            let chain = self.chain_of(geom.body);
            let below = chain.get(above_palm..).unwrap_or_default();
            // Moved by the finger's first joints and by nothing else: rigid in link `k`.
            let k = below.len();
            let on_finger = chain.len() >= above_palm
                && chain[..above_palm] == self.chain_of(palm)[..]
                && (1..=4).contains(&k)
                && below == &found.joints[..k];
            if !on_finger {
                if below.first() == Some(&found.joints[0]) {
                    notes.push(format!(
                        "a geom of `{}` is not used: joints other than the finger's move it",
                        self.bodies[geom.body].name
                    ));
                }
                continue;
            }
            let Some(shape) = geom.shape.primitive() else {
                let kind = match geom.shape {
                    GeomShape::Mesh { .. } => "mesh (its vertices are not read)",
                    GeomShape::Hull { .. } => {
                        "mesh's convex hull (the paper's fingers carry primitive shapes only)"
                    }
                    _ => "ellipsoid",
                };
                notes.push(format!(
                    "a {kind} of `{}` is not used",
                    self.bodies[geom.body].name
                ));
                continue;
            };
            // The paper's link frame and the body's are fixed in the same link.
            let palm_from_body = poses[palm].inverse() * poses[geom.body];
            let link_from_palm = (mounted.palm_from_base * frames[k - 1]).inverse();
            let link_from_shape = link_from_palm * palm_from_body * geom.body_from_geom;
            if let ShapeModel::Sphere { radius_m } = shape {
                let centre = link_from_shape.translation;
                if k == 4
                    && (centre - semi_ball).length() < SEMI_BALL_TOLERANCE_M
                    && (radius_m - geometry.tip_radius_m).abs() < SEMI_BALL_TOLERANCE_M
                {
                    continue;
                }
            }
            shapes.push(LinkShape {
                link: k,
                shape,
                link_from_shape: pose_to_row_major(&link_from_shape),
            });
        }
        (shapes, notes)
    }
}
