//! Kinematic trees out: any [`KinematicTree`] (read from an MJCF or a URDF model) written as a
//! URDF model, its couplings as `<mimic>`, or as an MJCF model, its couplings as joint
//! equalities. Read back with [`from_urdf_str`](super::urdf::from_urdf_str) or
//! [`from_mjcf_str`](super::mjcf::from_mjcf_str), every body (and, from the MJCF, every site)
//! is where it was, to rounding, at the same joint values: a converter between the two formats
//! for the kinematics and the geoms. Inertia is not part of a tree and is not written; fixed
//! tendons are written to MJCF, and not to URDF, which has none; geoms are written to MJCF
//! (meshes, whose vertices are not read, as comments) and the colliding ones to URDF as
//! `<collision>` (see [`urdf_collisions`]).
//!
//! URDF has no joint anchor off the link's origin, no joint reference value and no sites, so
//! the URDF writer: gives a hinge whose anchor is off its body's origin a link at the anchor and
//! a fixed joint back to the body's frame; gives a body moved by several hinges a link per hinge
//! (`body__joint`); measures each joint from its reference (the URDF's value is `q - ref`, its
//! limits and mimic offsets shifted to match); writes each site as a link on a fixed joint; and
//! roots the model at a link `world` (named apart from the tree's own names) that the world
//! bodies hang from.
//!
//! ```
//! use handplan::tree::mjcf::from_mjcf_str;
//! use handplan::tree::urdf::from_urdf_str;
//! let tree = from_mjcf_str(r#"<mujoco><worldbody>
//!     <body name="link" pos="0 0 0.1"><joint name="j" axis="0 0 1" pos="0.01 0 0"/>
//!       <body name="tip" pos="0.05 0 0"/></body>
//!   </worldbody></mujoco>"#, "two.xml").unwrap();
//! let urdf = tree.to_urdf("two").unwrap();
//! let back = from_urdf_str(&urdf, "two.urdf").unwrap();
//! let q = [0.7];
//! let (a, b) = (tree.body_poses(&q).unwrap(), back.body_poses(&q).unwrap());
//! let tip = |t: &handplan::tree::KinematicTree, p: &[handplan::glamx::DPose3]| {
//!     p[t.body("tip").unwrap()].translation
//! };
//! assert!((tip(&tree, &a) - tip(&back, &b)).length() < 1e-15);
//! ```

use std::collections::HashSet;
use std::fmt::Write;

use glam::{DMat3, DQuat, DVec3};
use glamx::DPose3;

use super::{GeomShape, KinematicTree, TreeGeom};
use crate::error::{Error, Result};
use crate::hand::ShapeModel;

/// `text` safe inside a double-quoted XML attribute.
fn attribute(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            _ => out.push(c),
        }
    }
    out
}

/// Shortest text that reads back to the same `f64`.
fn number(v: f64) -> String {
    format!("{v:?}")
}

fn triple(v: DVec3) -> String {
    format!("{} {} {}", number(v.x), number(v.y), number(v.z))
}

/// URDF's `rpy` of a rotation (`R = Rz(yaw) Ry(pitch) Rx(roll)`), accurate to rounding at
/// every pitch: yaw from the first column, pitch from its height, and roll from what is left
/// once yaw and pitch are taken out (so that near pitch = +-90 deg, where yaw and roll turn
/// about nearly the same axis, an uncertain yaw is made up for by the roll).
pub fn rpy(rotation: DQuat) -> [f64; 3] {
    let m = DMat3::from_quat(rotation);
    let first = m.x_axis;
    let yaw = first.y.atan2(first.x);
    let pitch = (-first.z).atan2(first.x.hypot(first.y));
    let rest = DMat3::from_rotation_y(-pitch) * DMat3::from_rotation_z(-yaw) * m;
    // rest = Rx(roll): [[1, 0, 0], [0, c, -s], [0, s, c]] (columns y and z).
    let roll = (rest.y_axis.z - rest.z_axis.y).atan2(rest.y_axis.y + rest.z_axis.z);
    [roll, pitch, yaw]
}

/// Unique names: each asked-for name as it is where it is free, else with `_2`, `_3`, ...
#[derive(Default)]
struct Names(HashSet<String>);

impl Names {
    fn take(&mut self, wanted: &str) -> String {
        let mut name = wanted.to_string();
        let mut k = 2;
        while name.is_empty() || !self.0.insert(name.clone()) {
            name = format!("{wanted}_{k}");
            k += 1;
        }
        name
    }
}

impl KinematicTree {
    /// The tree as a URDF model named `robot_name`: links for its bodies (and its sites),
    /// revolute joints with their limits (continuous where unlimited), couplings as `<mimic>`
    /// (see the [module](self) for how anchors, reference values and sites are written).
    ///
    /// Convex hulls (read meshes) are left out: URDF names meshes by file; see
    /// [`KinematicTree::to_urdf_with_hulls`].
    ///
    /// Errors: a coupling URDF cannot say (a polynomial one, or a joint held at a value
    /// without a leader), named with what to change.
    pub fn to_urdf(&self, robot_name: &str) -> Result<String> {
        Ok(self.urdf_model(robot_name, None)?.urdf)
    }

    /// [`KinematicTree::to_urdf`] with the convex hulls too: each as a `<mesh filename>` of a
    /// Wavefront OBJ file `{hull_prefix}_hull_{K}.obj` (K the geom's index), relative to the
    /// URDF's folder, whose text is returned beside the URDF's for the caller to write there.
    ///
    /// ```
    /// use handplan::tree::mjcf::from_mjcf_str;
    /// let tree = from_mjcf_str(r#"<mujoco><asset>
    ///     <mesh name="tet" vertex="0 0 0  0.01 0 0  0 0.01 0  0 0 0.01"/></asset>
    ///   <worldbody><body name="link"><geom type="mesh" mesh="tet"/></body></worldbody>
    ///   </mujoco>"#, "tet.xml").unwrap();
    /// let model = tree.to_urdf_with_hulls("tet", "tet").unwrap();
    /// assert_eq!(model.hull_meshes.len(), 1);
    /// assert_eq!(model.hull_meshes[0].file_name, "tet_hull_0.obj");
    /// assert!(model.urdf.contains(r#"<mesh filename="tet_hull_0.obj"/>"#));
    /// ```
    pub fn to_urdf_with_hulls(&self, robot_name: &str, hull_prefix: &str) -> Result<UrdfModel> {
        self.urdf_model(robot_name, Some(hull_prefix))
    }

    fn urdf_model(&self, robot_name: &str, hull_prefix: Option<&str>) -> Result<UrdfModel> {
        let mut couplings = Vec::with_capacity(self.couplings.len());
        for c in &self.couplings {
            let follower = &self.joints[c.follower];
            let Some(leader) = c.leader else {
                return Err(not_writable(
                    &follower.name,
                    "is held at a value by a joint equality with no second joint; URDF's \
                     <mimic> needs a leader: make the joint fixed in the model",
                ));
            };
            if c.polycoef[2..].iter().any(|a| *a != 0.0) {
                return Err(not_writable(
                    &follower.name,
                    "follows its leader by a polynomial (polycoef beyond the first two); URDF's \
                     <mimic> is linear: use polycoef=\"a0 a1 0 0 0\"",
                ));
            }
            couplings.push((c.follower, leader, c.polycoef[0], c.polycoef[1]));
        }
        let mut links = Names::default();
        let mut joint_names = Names::default();
        // The tree's own names first, so that added links and joints are the ones renamed.
        let body_links: Vec<String> = self.bodies.iter().map(|b| links.take(&b.name)).collect();
        let joint_urdf: Vec<String> = self
            .joints
            .iter()
            .map(|j| joint_names.take(&j.name))
            .collect();
        let root = links.take("world");
        let mut x = String::new();
        let _ = writeln!(x, r#"<?xml version="1.0"?>"#);
        let _ = writeln!(x, r#"<robot name="{}">"#, attribute(robot_name));
        let _ = writeln!(
            x,
            "  <!-- Written by handplan (KinematicTree::to_urdf): kinematics and collision geometry, no inertia. -->"
        );
        let _ = writeln!(x, r#"  <link name="{}"/>"#, attribute(&root));
        let fixed = |x: &mut String, name: &str, parent: &str, child: &str, origin: DPose3| {
            let _ = writeln!(
                x,
                r#"  <joint name="{}" type="fixed"><parent link="{}"/><child link="{}"/>"#,
                attribute(name),
                attribute(parent),
                attribute(child)
            );
            let _ = writeln!(x, "    {}", origin_element(origin));
            let _ = writeln!(x, "  </joint>");
        };
        for (b, body) in self.bodies.iter().enumerate() {
            let parent_link = body.parent.map_or(&root, |p| &body_links[p]);
            let mut parent_link = parent_link.clone();
            // Where the next joint's origin is, in the current parent link's frame.
            let mut origin = body.parent_from_body;
            let last = body.joints.len();
            for (k, &j) in body.joints.iter().enumerate() {
                let joint = &self.joints[j];
                origin *= DPose3::from_translation(joint.anchor_m);
                let back_at_origin = joint.anchor_m == DVec3::ZERO;
                let child = if k + 1 == last && back_at_origin {
                    body_links[b].clone()
                } else {
                    links.take(&format!("{}__{}", body.name, joint.name))
                };
                let own = (child == body_links[b]).then_some(b);
                self.urdf_link(&mut x, &child, own, hull_prefix);
                let kind = if joint.range_rad.is_some() {
                    "revolute"
                } else {
                    "continuous"
                };
                let _ = writeln!(
                    x,
                    r#"  <joint name="{}" type="{kind}"><parent link="{}"/><child link="{}"/>"#,
                    attribute(&joint_urdf[j]),
                    attribute(&parent_link),
                    attribute(&child)
                );
                let _ = writeln!(x, "    {}", origin_element(origin));
                let _ = writeln!(x, r#"    <axis xyz="{}"/>"#, triple(joint.axis));
                if let Some(r) = joint.range_rad {
                    let _ = writeln!(
                        x,
                        r#"    <limit lower="{}" upper="{}" effort="1" velocity="10"/>"#,
                        number(r.min - joint.reference_rad),
                        number(r.max - joint.reference_rad)
                    );
                }
                if let Some(&(_, leader, a0, a1)) = couplings.iter().find(|c| c.0 == j) {
                    // follower - ref_f = a0 + a1 (leader - ref_l): in URDF values directly.
                    let _ = writeln!(
                        x,
                        r#"    <mimic joint="{}" multiplier="{}" offset="{}"/>"#,
                        attribute(&joint_urdf[leader]),
                        number(a1),
                        number(a0)
                    );
                }
                let _ = writeln!(x, "  </joint>");
                parent_link = child;
                origin = DPose3::from_translation(-joint.anchor_m);
            }
            if parent_link != body_links[b] {
                self.urdf_link(&mut x, &body_links[b], Some(b), hull_prefix);
                let name = joint_names.take(&format!("{}_fixed", body.name));
                fixed(&mut x, &name, &parent_link, &body_links[b], origin);
            }
        }
        for site in &self.sites {
            let link = links.take(&site.name);
            let _ = writeln!(x, r#"  <link name="{}"/>"#, attribute(&link));
            let name = joint_names.take(&format!("{}_site", site.name));
            fixed(
                &mut x,
                &name,
                &body_links[site.body],
                &link,
                DPose3::from_translation(site.pos_m),
            );
        }
        let _ = writeln!(x, "</robot>");
        let hull_meshes = self
            .geoms
            .iter()
            .enumerate()
            .filter(|(_, g)| g.collides)
            .filter_map(|(k, g)| match (&g.shape, hull_prefix) {
                (GeomShape::Hull { points_m, .. }, Some(prefix)) => Some(HullMesh {
                    file_name: hull_file_name(prefix, k),
                    obj: super::mesh::hull_obj(points_m),
                }),
                _ => None,
            })
            .collect();
        Ok(UrdfModel {
            urdf: x,
            hull_meshes,
        })
    }

    /// A URDF `<link>` named `name`, with the collision geometry of body `body` when it is
    /// that body's own link.
    fn urdf_link(
        &self,
        x: &mut String,
        name: &str,
        body: Option<usize>,
        hull_prefix: Option<&str>,
    ) {
        let collisions: Vec<(String, DPose3)> = body
            .map(|b| {
                self.geoms
                    .iter()
                    .enumerate()
                    .filter(|(_, g)| g.body == b && g.collides)
                    .flat_map(|(k, g)| {
                        let hull_file = hull_prefix.map(|p| hull_file_name(p, k));
                        urdf_collisions(g, hull_file.as_deref())
                    })
                    .collect()
            })
            .unwrap_or_default();
        if collisions.is_empty() {
            let _ = writeln!(x, r#"  <link name="{}"/>"#, attribute(name));
            return;
        }
        let _ = writeln!(x, r#"  <link name="{}">"#, attribute(name));
        for (geometry, pose) in collisions {
            let _ = writeln!(
                x,
                "    <collision>{}<geometry>{geometry}</geometry></collision>",
                origin_element(pose)
            );
        }
        let _ = writeln!(x, "  </link>");
    }

    /// The tree as an MJCF model named `model_name`: nested bodies with their `pos` and `quat`,
    /// hinge joints with their axes, anchors, ranges and reference values, sites, and couplings
    /// as `<equality><joint polycoef>`, fixed tendons, geoms (convex hulls as inline meshes,
    /// meshes whose vertices were not read as comments); angles in
    /// radians. Its bodies have no inertia of their own: `boundmass` and `boundinertia` let
    /// MuJoCo compile the bodies without geoms. A
    /// jointless root body `world` at the origin (a URDF's root link `world`) is MuJoCo's world
    /// body; another body named `world` is written as `world_2`, as MuJoCo reserves the name.
    pub fn to_mjcf(&self, model_name: &str) -> String {
        // MuJoCo's world body is `world`: a jointless root body of that name at the origin (the
        // root link a URDF names `world`) is that body, and any other body of that name is
        // renamed, as MuJoCo refuses a repeated name.
        let folded = |b: usize| {
            let body = &self.bodies[b];
            body.parent.is_none()
                && body.name == "world"
                && body.joints.is_empty()
                && body.parent_from_body == DPose3::IDENTITY
        };
        let mut body_names = Names::default();
        body_names.take("world");
        let body_mjcf: Vec<String> = self
            .bodies
            .iter()
            .enumerate()
            .map(|(b, body)| {
                if folded(b) {
                    "world".to_string()
                } else {
                    body_names.take(&body.name)
                }
            })
            .collect();
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); self.bodies.len()];
        let mut world = Vec::new();
        for (b, body) in self.bodies.iter().enumerate() {
            match body.parent {
                Some(p) if !folded(p) => children[p].push(b),
                _ if folded(b) => {}
                _ => world.push(b),
            }
        }
        let site_element = |x: &mut String, pad: &str, site: &super::TreeSite| {
            let _ = writeln!(
                x,
                r#"{pad}<site name="{}" pos="{}"/>"#,
                attribute(&site.name),
                triple(site.pos_m)
            );
        };
        let mut x = String::new();
        let _ = writeln!(x, r#"<mujoco model="{}">"#, attribute(model_name));
        let _ = writeln!(
            x,
            "  <!-- Written by handplan (KinematicTree::to_mjcf): kinematics and geoms, no inertia. -->"
        );
        let _ = writeln!(
            x,
            r#"  <compiler angle="radian" boundmass="1e-6" boundinertia="1e-12"/>"#
        );
        // Convex hulls as inline meshes (MuJoCo collides with a mesh's hull).
        let hulls: Vec<(usize, &[DVec3])> = self
            .geoms
            .iter()
            .enumerate()
            .filter_map(|(k, g)| match &g.shape {
                GeomShape::Hull { points_m, .. } => Some((k, &points_m[..])),
                _ => None,
            })
            .collect();
        if !hulls.is_empty() {
            let _ = writeln!(x, "  <asset>");
            for (k, points) in hulls {
                let vertex: Vec<String> = points.iter().map(|p| triple(*p)).collect();
                let _ = writeln!(
                    x,
                    r#"    <mesh name="{}" vertex="{}"/>"#,
                    hull_name(k),
                    vertex.join(" ")
                );
            }
            let _ = writeln!(x, "  </asset>");
        }
        let _ = writeln!(x, "  <worldbody>");
        for (k, geom) in self
            .geoms
            .iter()
            .enumerate()
            .filter(|(_, g)| folded(g.body))
        {
            let _ = writeln!(x, "    {}", mjcf_geom(k, geom));
        }
        for site in self.sites.iter().filter(|s| folded(s.body)) {
            site_element(&mut x, "    ", site);
        }
        // Depth first, parents before children, without recursion (a tree may be deep).
        let mut stack: Vec<(usize, bool)> = world.iter().rev().map(|&b| (b, true)).collect();
        let mut depth = 2;
        while let Some((b, opening)) = stack.pop() {
            if !opening {
                depth -= 1;
                let _ = writeln!(x, "{}</body>", "  ".repeat(depth));
                continue;
            }
            let body = &self.bodies[b];
            let pad = "  ".repeat(depth);
            let q = body.parent_from_body.rotation;
            let _ = writeln!(
                x,
                r#"{pad}<body name="{}" pos="{}" quat="{} {} {} {}">"#,
                attribute(&body_mjcf[b]),
                triple(body.parent_from_body.translation),
                number(q.w),
                number(q.x),
                number(q.y),
                number(q.z)
            );
            for &j in &body.joints {
                let joint = &self.joints[j];
                let range = joint.range_rad.map_or_else(
                    || r#" limited="false""#.to_string(),
                    |r| {
                        format!(
                            r#" limited="true" range="{} {}""#,
                            number(r.min),
                            number(r.max)
                        )
                    },
                );
                let _ = writeln!(
                    x,
                    r#"{pad}  <joint name="{}" type="hinge" axis="{}" pos="{}" ref="{}"{range}/>"#,
                    attribute(&joint.name),
                    triple(joint.axis),
                    triple(joint.anchor_m),
                    number(joint.reference_rad)
                );
            }
            for (k, geom) in self.geoms.iter().enumerate().filter(|(_, g)| g.body == b) {
                let _ = writeln!(x, "{pad}  {}", mjcf_geom(k, geom));
            }
            for site in self.sites.iter().filter(|s| s.body == b) {
                site_element(&mut x, &format!("{pad}  "), site);
            }
            stack.push((b, false));
            stack.extend(children[b].iter().rev().map(|&c| (c, true)));
            depth += 1;
        }
        let _ = writeln!(x, "  </worldbody>");
        if !self.couplings.is_empty() {
            let _ = writeln!(x, "  <equality>");
            for c in &self.couplings {
                let leader = c.leader.map_or_else(String::new, |l| {
                    format!(r#" joint2="{}""#, attribute(&self.joints[l].name))
                });
                let coefficients: Vec<String> = c.polycoef.iter().map(|a| number(*a)).collect();
                let _ = writeln!(
                    x,
                    r#"    <joint joint1="{}"{leader} polycoef="{}"/>"#,
                    attribute(&self.joints[c.follower].name),
                    coefficients.join(" ")
                );
            }
            let _ = writeln!(x, "  </equality>");
        }
        if !self.tendons.is_empty() {
            let _ = writeln!(x, "  <tendon>");
            for t in &self.tendons {
                let _ = writeln!(x, r#"    <fixed name="{}">"#, attribute(&t.name));
                for (j, coef) in &t.joints {
                    let _ = writeln!(
                        x,
                        r#"      <joint joint="{}" coef="{}"/>"#,
                        attribute(&self.joints[*j].name),
                        number(*coef)
                    );
                }
                let _ = writeln!(x, "    </fixed>");
            }
            let _ = writeln!(x, "  </tendon>");
        }
        let _ = writeln!(x, "</mujoco>");
        x
    }
}

/// The inline mesh asset of geom `k`'s convex hull.
fn hull_name(k: usize) -> String {
    format!("handplan_hull_{k}")
}

/// Geom `k` as an MJCF `<geom>` (a convex hull as its inline mesh asset; a mesh whose vertices
/// were not read, as a comment).
fn mjcf_geom(k: usize, geom: &TreeGeom) -> String {
    let q = geom.body_from_geom.rotation;
    let (kind, size) = match (&geom.shape, geom.shape.primitive()) {
        (_, Some(primitive)) => mjcf_shape(&primitive),
        (GeomShape::Ellipsoid { radii_m }, None) => ("ellipsoid", triple(*radii_m)),
        (GeomShape::Hull { .. }, None) => ("mesh", String::new()),
        (shape, None) => {
            let name = match shape {
                GeomShape::Mesh { name, .. } => name.as_str(),
                _ => "",
            };
            return format!(
                "<!-- mesh geom `{}` not written: its vertices are not read -->",
                name.replace("--", "- -")
            );
        }
    };
    let name = if geom.name.is_empty() {
        String::new()
    } else {
        format!(r#" name="{}""#, attribute(&geom.name))
    };
    let collides = if geom.collides {
        ""
    } else {
        r#" contype="0" conaffinity="0""#
    };
    let size = if kind == "mesh" {
        format!(r#"mesh="{}""#, hull_name(k))
    } else {
        format!(r#"size="{size}""#)
    };
    format!(
        r#"<geom{name} type="{kind}" {size} pos="{}" quat="{} {} {} {}"{collides}/>"#,
        triple(geom.body_from_geom.translation),
        number(q.w),
        number(q.x),
        number(q.y),
        number(q.z)
    )
}

/// MuJoCo's `type` and `size` of a primitive shape (its radius, half length, half extents).
pub fn mjcf_shape(shape: &ShapeModel) -> (&'static str, String) {
    match *shape {
        ShapeModel::Sphere { radius_m } => ("sphere", number(radius_m)),
        ShapeModel::Capsule {
            radius_m,
            half_length_m,
        } => (
            "capsule",
            format!("{} {}", number(radius_m), number(half_length_m)),
        ),
        ShapeModel::Cylinder {
            radius_m,
            half_length_m,
        } => (
            "cylinder",
            format!("{} {}", number(radius_m), number(half_length_m)),
        ),
        ShapeModel::Box { half_extents_m } => ("box", triple(DVec3::from_array(half_extents_m))),
    }
}

/// A URDF model and the mesh files it names ([`KinematicTree::to_urdf_with_hulls`]).
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfModel {
    /// The URDF's text.
    pub urdf: String,
    /// The convex hulls' OBJ files, to be written beside it.
    pub hull_meshes: Vec<HullMesh>,
}

/// One convex hull's mesh file.
#[derive(Debug, Clone, PartialEq)]
pub struct HullMesh {
    /// Its file name, as the URDF names it (relative to the URDF's folder).
    pub file_name: String,
    /// Its Wavefront OBJ text ([`super::mesh::hull_obj`]).
    pub obj: String,
}

/// The file geom `k`'s hull is written to.
fn hull_file_name(prefix: &str, k: usize) -> String {
    format!("{prefix}_hull_{k}.obj")
}

/// A geom as URDF `<geometry>` contents and their frames in the link's: a capsule (which URDF
/// lacks) as its cylinder and its two end balls, exactly its volume; a convex hull as a mesh of
/// the file `hull_file` (not written without one); an ellipsoid (which URDF lacks) and a mesh
/// not named by a file (an MJCF asset) are not written.
pub fn urdf_collisions(geom: &TreeGeom, hull_file: Option<&str>) -> Vec<(String, DPose3)> {
    let pose = geom.body_from_geom;
    match geom.shape {
        GeomShape::Sphere { radius_m } => {
            vec![(format!(r#"<sphere radius="{}"/>"#, number(radius_m)), pose)]
        }
        GeomShape::Cylinder {
            radius_m,
            half_length_m,
        } => vec![(
            format!(
                r#"<cylinder radius="{}" length="{}"/>"#,
                number(radius_m),
                number(2.0 * half_length_m)
            ),
            pose,
        )],
        GeomShape::Capsule {
            radius_m,
            half_length_m,
        } => {
            let ball = format!(r#"<sphere radius="{}"/>"#, number(radius_m));
            let end =
                |sign: f64| pose * DPose3::from_translation(DVec3::Z * (sign * half_length_m));
            vec![
                (
                    format!(
                        r#"<cylinder radius="{}" length="{}"/>"#,
                        number(radius_m),
                        number(2.0 * half_length_m)
                    ),
                    pose,
                ),
                (ball.clone(), end(1.0)),
                (ball, end(-1.0)),
            ]
        }
        GeomShape::Box { half_extents_m } => vec![(
            format!(r#"<box size="{}"/>"#, triple(2.0 * half_extents_m)),
            pose,
        )],
        GeomShape::Ellipsoid { .. } => Vec::new(),
        // URDF has no inline meshes: the hull is written to a file of its own.
        GeomShape::Hull { .. } => hull_file
            .map(|file| (format!(r#"<mesh filename="{}"/>"#, attribute(file)), pose))
            .into_iter()
            .collect(),
        GeomShape::Mesh {
            ref name, scale, ..
        } => {
            let is_file = std::path::Path::new(name).extension().is_some();
            if !is_file {
                return Vec::new();
            }
            vec![(
                format!(
                    r#"<mesh filename="{}" scale="{}"/>"#,
                    attribute(name),
                    triple(scale)
                ),
                pose,
            )]
        }
    }
}

/// A URDF `<origin>` element for `pose`.
fn origin_element(pose: DPose3) -> String {
    let [roll, pitch, yaw] = rpy(pose.rotation);
    format!(
        r#"<origin xyz="{}" rpy="{} {} {}"/>"#,
        triple(pose.translation),
        number(roll),
        number(pitch),
        number(yaw)
    )
}

fn not_writable(joint: &str, reason: &str) -> Error {
    Error::InvalidHand {
        source_name: "URDF export".into(),
        line: None,
        field: format!("joint `{}`", crate::error::shown(joint)),
        reason: reason.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tree::mjcf::from_mjcf_str;
    use crate::tree::urdf::from_urdf_str;

    /// Anchors off the body's origin, two hinges on one body, reference values, an unlimited
    /// joint, a site, a coupling with an offset, a tendon, and names XML must escape.
    const FEATURES: &str = r#"<mujoco><compiler angle="radian"/><worldbody>
        <body name="base &amp; &quot;mount&quot;" pos="0.1 0 0.2" quat="0.9 0.1 0.3 -0.2">
          <body name="knuckle" pos="0 0.02 0" euler="0.3 -0.2 1.1">
            <joint name="spread" axis="0 0 1" pos="0.004 0 0" range="-0.5 0.6" ref="0.2"/>
            <joint name="flex" axis="0 1 1" pos="0 0 0.003" range="-0.1 1.5"/>
            <body name="middle" pos="0.04 0 0">
              <joint name="bend" axis="0 1 0" range="0 1.2" ref="-0.3"/>
              <body name="distal" pos="0.03 0 0">
                <joint name="curl" axis="0 1 0" pos="0.001 0 0"/>
                <site name="tip" pos="0.02 0 0.001"/>
              </body>
            </body>
          </body>
        </body>
        <body name="world" pos="0 -0.1 0"/>
      </worldbody>
      <equality><joint joint1="curl" joint2="bend" polycoef="0.05 0.6666 0 0 0"/></equality>
      <tendon><fixed name="flex &amp; bend"><joint joint="flex" coef="1"/>
        <joint joint="bend" coef="-0.5"/></fixed></tendon>
    </mujoco>"#;

    fn features() -> KinematicTree {
        from_mjcf_str(FEATURES, "features.xml").unwrap()
    }

    fn postures(tree: &KinematicTree, count: usize) -> Vec<Vec<f64>> {
        let mut seed = 17u64;
        (0..count)
            .map(|_| {
                let mut q: Vec<f64> = tree
                    .joints
                    .iter()
                    .map(|_| {
                        seed ^= seed << 13;
                        seed ^= seed >> 7;
                        seed ^= seed << 17;
                        (seed >> 11) as f64 / (1u64 << 53) as f64 * 4.0 - 2.0
                    })
                    .collect();
                tree.apply_couplings(&mut q);
                q
            })
            .collect()
    }

    /// The largest distance between where `a` and `b` put every body of `a` (by name) and every
    /// site of `a` (a site of `a` may be a site or a body of `b`), `b`'s joints (by name)
    /// measured from `a`'s reference values when `b` has none (URDF).
    fn worst_difference(a: &KinematicTree, b: &KinematicTree) -> f64 {
        worst_difference_renamed(a, b, &|name| name.to_string())
    }

    /// [`worst_difference`] where `b` calls some of `a`'s bodies by other names.
    fn worst_difference_renamed(
        a: &KinematicTree,
        b: &KinematicTree,
        renamed: &dyn Fn(&str) -> String,
    ) -> f64 {
        let mut worst = 0.0f64;
        for q in postures(a, 200) {
            let mut q_b = vec![0.0; b.joints.len()];
            for (j, joint) in a.joints.iter().enumerate() {
                let k = b.joint(&joint.name).expect("every joint comes back");
                q_b[k] = q[j] - joint.reference_rad + b.joints[k].reference_rad;
            }
            let mut coupled = q_b.clone();
            b.apply_couplings(&mut coupled);
            for (x, y) in coupled.iter().zip(&q_b) {
                worst = worst.max((x - y).abs());
            }
            let (pa, pb) = (a.body_poses(&q).unwrap(), b.body_poses(&q_b).unwrap());
            for (k, body) in a.bodies.iter().enumerate() {
                // A URDF's root `world` folded into MJCF's world body is the origin.
                let there = match b.body(&renamed(&body.name)) {
                    Some(k) => pb[k],
                    None if body.name == "world" => DPose3::IDENTITY,
                    None => panic!("body `{}` does not come back", body.name),
                };
                worst = worst.max((pa[k].translation - there.translation).length());
                let d = pa[k].rotation * there.rotation.conjugate();
                worst = worst.max(2.0 * d.xyz().length().atan2(d.w.abs()));
            }
            for site in &a.sites {
                let here = pa[site.body].transform_point(site.pos_m);
                let there = match b.site(&site.name) {
                    Some(s) => pb[s.body].transform_point(s.pos_m),
                    None => pb[b.body(&site.name).expect("the site comes back")].translation,
                };
                worst = worst.max((here - there).length());
            }
        }
        worst
    }

    #[test]
    fn rpy_is_the_rotation_at_every_pitch() {
        let compose = |[roll, pitch, yaw]: [f64; 3]| {
            DQuat::from_rotation_z(yaw)
                * DQuat::from_rotation_y(pitch)
                * DQuat::from_rotation_x(roll)
        };
        let half_pi = std::f64::consts::FRAC_PI_2;
        let mut rotations = vec![
            DQuat::IDENTITY,
            DQuat::from_rotation_y(half_pi),
            DQuat::from_rotation_y(-half_pi),
            compose([0.3, half_pi, 1.2]),
            compose([0.3, half_pi - 1e-9, 1.2]),
            compose([-2.0, -half_pi + 1e-12, 0.4]),
            DQuat::from_xyzw(0.5, 0.5, -0.5, 0.5),
            DQuat::from_xyzw(0.0, 1.0, 0.0, 1.0).normalize(),
        ];
        let mut seed = 5u64;
        for _ in 0..2000 {
            let mut next = || {
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
            };
            rotations.push(DQuat::from_xyzw(next(), next(), next(), next()).normalize());
        }
        for r in rotations {
            let back = compose(rpy(r));
            assert!(1.0 - back.dot(r).abs() < 1e-15, "{r:?} -> {back:?}");
        }
    }

    #[test]
    fn the_urdf_puts_every_body_and_site_where_the_tree_does() {
        let tree = features();
        let urdf = tree.to_urdf("features").unwrap();
        let back = from_urdf_str(&urdf, "features.urdf").unwrap();
        assert!(worst_difference(&tree, &back) < 1e-14);
        // The coupling is a <mimic> again, its offset measured from the references.
        let [c] = &back.couplings[..] else {
            panic!("{:?}", back.couplings)
        };
        assert_eq!(back.joints[c.follower].name, "curl");
        assert_eq!(back.joints[c.leader.unwrap()].name, "bend");
        assert_eq!(c.polycoef, [0.05, 0.6666, 0.0, 0.0, 0.0]);
        // Ranges measured from the reference; the unlimited joint is continuous.
        let spread = &back.joints[back.joint("spread").unwrap()];
        let r = spread.range_rad.unwrap();
        assert!(
            (r.min + 0.7).abs() < 1e-15 && (r.max - 0.4).abs() < 1e-15,
            "{r:?}"
        );
        assert!(back.joints[back.joint("curl").unwrap()].range_rad.is_none());
        // The tree's names are kept; the added root link is named apart from its `world`.
        assert!(back.body("base & \"mount\"").is_some() && back.body("world").is_some());
        assert_eq!(back.bodies[0].name, "world_2");
        // Written again from what was read, the same model.
        let again = from_urdf_str(&back.to_urdf("features").unwrap(), "again.urdf").unwrap();
        assert!(worst_difference(&back, &again) < 1e-14);
    }

    #[test]
    fn the_mjcf_is_the_tree_again() {
        let tree = features();
        let mjcf = tree.to_mjcf("features");
        // MuJoCo reserves `world`: the tree's body of that name is written as `world_2`.
        assert!(!mjcf.contains(r#"name="world""#));
        let back = from_mjcf_str(&mjcf, "features.xml").unwrap();
        let world_2 = |name: &str| match name {
            "world" => "world_2".to_string(),
            _ => name.to_string(),
        };
        assert!(worst_difference_renamed(&tree, &back, &world_2) < 1e-14);
        assert_eq!(back.couplings, tree.couplings);
        assert_eq!(back.tendons, tree.tendons);
        assert_eq!(back.sites.len(), 1);
        // The reader normalises each axis again, which may move its last bit.
        for (a, b) in tree.joints.iter().zip(&back.joints) {
            assert!(a.axis.abs_diff_eq(b.axis, 1e-15), "{a:?} {b:?}");
            assert_eq!(
                (&a.name, a.body, a.anchor_m, a.range_rad, a.reference_rad),
                (&b.name, b.body, b.anchor_m, b.range_rad, b.reference_rad)
            );
        }
        // And from a URDF: the converter's other way.
        // (Its root link is `world_2` there, so the tree's `world` is `world_3` here.)
        let urdf = from_urdf_str(&tree.to_urdf("features").unwrap(), "features.urdf").unwrap();
        let mjcf = from_mjcf_str(&urdf.to_mjcf("features"), "features.xml").unwrap();
        let world_3 = |name: &str| match name {
            "world" => "world_3".to_string(),
            _ => name.to_string(),
        };
        assert!(worst_difference_renamed(&urdf, &mjcf, &world_3) < 1e-14);
        // A URDF's root link `world` is MuJoCo's world body.
        let mut alone = features();
        let world = alone.body("world").unwrap();
        assert_eq!(world, alone.bodies.len() - 1, "a leaf: no index moves");
        alone.bodies.remove(world);
        let urdf = from_urdf_str(&alone.to_urdf("alone").unwrap(), "alone.urdf").unwrap();
        assert_eq!(urdf.bodies[0].name, "world");
        let text = urdf.to_mjcf("alone");
        assert!(!text.contains(r#"name="world""#), "{text}");
        let mjcf = from_mjcf_str(&text, "alone.xml").unwrap();
        assert_eq!(mjcf.bodies.len() + 1, urdf.bodies.len());
        assert!(worst_difference(&urdf, &mjcf) < 1e-14);
    }

    #[test]
    fn a_coupling_urdf_cannot_say_is_refused_naming_the_joint() {
        let mut tree = features();
        tree.couplings[0].polycoef[2] = 0.1;
        let e = tree.to_urdf("features").unwrap_err().to_string();
        assert!(e.contains("curl") && e.contains("polynomial"), "{e}");
        tree.couplings[0].leader = None;
        let e = tree.to_urdf("features").unwrap_err().to_string();
        assert!(e.contains("curl") && e.contains("leader"), "{e}");
        // MJCF says both.
        let back = from_mjcf_str(&tree.to_mjcf("features"), "features.xml").unwrap();
        assert_eq!(back.couplings, tree.couplings);
    }
}
