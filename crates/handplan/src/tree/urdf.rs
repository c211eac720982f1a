//! URDF in: the kinematic tree of a robot description.
//!
//! Read: `<link name>`; `<joint name type>` with `<parent link>`, `<child link>`, `<origin xyz
//! rpy>` (the child's frame in the parent's at `q = 0`; `R = Rz(y) Ry(p) Rx(r)`), `<axis xyz>`
//! (in the child's frame, through its origin; default x), `<limit lower upper>`, and `<mimic
//! joint multiplier offset>` (a coupling `follower = offset + multiplier * leader`). Revolute
//! and continuous joints are hinges, fixed joints join links rigidly. `<collision>` geometry
//! (box, cylinder, sphere, capsule, mesh by file name) becomes the tree's geoms; visuals,
//! inertia, transmissions and the rest do not move links and are skipped. Refused with the element, its
//! line and what to change: prismatic, floating and planar joints (a hand's fingers turn), a
//! link with two parents, more than one root link, a cycle, a joint naming a link that is not
//! there, malformed or non-finite numbers, zero axes, a mimic of a joint that is not a hinge.
//!
//! ```
//! use handplan::tree::urdf::from_urdf_str;
//! let tree = from_urdf_str(r#"<robot name="two">
//!     <link name="base"/><link name="link"/><link name="tip"/>
//!     <joint name="j" type="revolute">
//!       <parent link="base"/><child link="link"/>
//!       <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-1" upper="1"/>
//!     </joint>
//!     <joint name="end" type="fixed">
//!       <parent link="link"/><child link="tip"/><origin xyz="0.05 0 0"/>
//!     </joint>
//!   </robot>"#, "two.urdf").unwrap();
//! let poses = tree.body_poses(&[std::f64::consts::FRAC_PI_2]).unwrap();
//! let tip = poses[tree.body("tip").unwrap()].translation;
//! assert!((tip - handplan::glam::DVec3::new(0.0, 0.05, 0.1)).length() < 1e-15);
//! ```

use std::collections::HashMap;

use glam::{DQuat, DVec3, EulerRot};
use glamx::DPose3;
use roxmltree::Node;

use super::mjcf::{parse_document, Context};
use super::{JointCoupling, KinematicTree, TreeBody, TreeJoint};
use crate::error::{Error, Result};
use crate::finger::JointRange;
use crate::hand::{Hand, Palm};

/// One `<joint>` as read.
struct UrdfJoint<'a, 'input> {
    node: Node<'a, 'input>,
    name: String,
    hinge: bool,
    parent: usize,
    child: usize,
    origin: DPose3,
    axis: DVec3,
    range: Option<JointRange>,
    /// `(leader's name, multiplier, offset)`.
    mimic: Option<(String, f64, f64)>,
}

/// Parses the kinematic tree of a URDF model; `source_name` (a path) names it in errors.
pub fn from_urdf_str(text: &str, source_name: &str) -> Result<KinematicTree> {
    let doc = parse_document(text, source_name)?;
    tree_of(&Context {
        doc: &doc,
        source_name,
    })
}

/// The kinematic tree of a parsed URDF document.
fn tree_of(cx: &Context<'_, '_>) -> Result<KinematicTree> {
    let doc = cx.doc;
    let root = doc.root_element();
    if root.tag_name().name() != "robot" {
        return Err(cx.error(
            root,
            "(document)",
            format!(
                "the root element is <{}>; a URDF model's is <robot>",
                root.tag_name().name()
            ),
        ));
    }
    let mut links: Vec<(String, Node)> = Vec::new();
    let mut link_index: HashMap<String, usize> = HashMap::new();
    for node in root.children().filter(|n| n.has_tag_name("link")) {
        let name = required(cx, node, "name")?.to_string();
        if link_index.insert(name.clone(), links.len()).is_some() {
            return Err(cx.error(
                node,
                "name",
                format!("a second link is named `{name}`; give every link its own name"),
            ));
        }
        links.push((name, node));
    }
    if links.is_empty() {
        return Err(cx.error(
            root,
            "(document)",
            "has no <link>; a URDF model has at least one".to_string(),
        ));
    }
    let mut joints: Vec<UrdfJoint> = Vec::new();
    for node in root.children().filter(|n| n.has_tag_name("joint")) {
        joints.push(read_joint(cx, node, &link_index)?);
    }
    // Every link but the root has exactly one parent joint.
    let mut parent_joint: Vec<Option<usize>> = vec![None; links.len()];
    for (k, j) in joints.iter().enumerate() {
        if let Some(first) = parent_joint[j.child] {
            return Err(cx.error(
                j.node,
                "child",
                format!(
                    "link `{}` is already the child of joint `{}`; a link has one parent",
                    links[j.child].0, joints[first].name
                ),
            ));
        }
        parent_joint[j.child] = Some(k);
    }
    let roots: Vec<usize> = (0..links.len())
        .filter(|&l| parent_joint[l].is_none())
        .collect();
    let [root_link] = roots[..] else {
        let names: Vec<&str> = roots.iter().map(|&l| links[l].0.as_str()).collect();
        return Err(cx.error(
            root,
            "(document)",
            if names.is_empty() {
                "every link has a parent: the joints form a cycle".to_string()
            } else {
                format!(
                    "has {} root links ({}); a URDF model is one tree: join them by joints",
                    names.len(),
                    names.join(", ")
                )
            },
        ));
    };
    // Bodies parents first: a walk from the root (links in document order under each parent).
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); links.len()];
    for (k, j) in joints.iter().enumerate() {
        children[j.parent].push(k);
    }
    let mut tree = KinematicTree::default();
    let mut body_of_link: Vec<Option<usize>> = vec![None; links.len()];
    let mut joint_of: HashMap<String, usize> = HashMap::new();
    let mut stack = vec![(root_link, None::<usize>)];
    body_of_link[root_link] = Some(0);
    tree.bodies.push(TreeBody {
        name: links[root_link].0.clone(),
        parent: None,
        parent_from_body: DPose3::IDENTITY,
        joints: Vec::new(),
    });
    while let Some((link, _)) = stack.pop() {
        let body = body_of_link[link].unwrap_or(0);
        for &k in children[link].iter().rev() {
            let j = &joints[k];
            let index = tree.bodies.len();
            body_of_link[j.child] = Some(index);
            let mut moved_by = Vec::new();
            if j.hinge {
                joint_of.insert(j.name.clone(), tree.joints.len());
                moved_by.push(tree.joints.len());
                tree.joints.push(TreeJoint {
                    name: j.name.clone(),
                    body: index,
                    axis: j.axis,
                    anchor_m: DVec3::ZERO,
                    range_rad: j.range,
                    reference_rad: 0.0,
                });
            }
            tree.bodies.push(TreeBody {
                name: links[j.child].0.clone(),
                parent: Some(body),
                parent_from_body: j.origin,
                joints: moved_by,
            });
            stack.push((j.child, Some(index)));
        }
    }
    if let Some(unreached) = (0..links.len()).find(|&l| body_of_link[l].is_none()) {
        return Err(cx.error(
            links[unreached].1,
            "",
            "is on a cycle of joints, not reached from the root link".to_string(),
        ));
    }
    for (link, (_, node)) in links.iter().enumerate() {
        let body = body_of_link[link].unwrap_or(0);
        for collision in node.children().filter(|n| n.has_tag_name("collision")) {
            if let Some(geom) = read_collision(cx, collision, body)? {
                tree.geoms.push(geom);
            }
        }
    }
    tree.geoms.sort_by_key(|g| g.body);
    // Mimics become couplings, leaders' before their followers' (a leader may itself mimic).
    let mut couplings: Vec<(usize, JointCoupling, Node)> = Vec::new();
    for j in &joints {
        let Some((leader, multiplier, offset)) = &j.mimic else {
            continue;
        };
        if !j.hinge {
            return Err(cx.error(
                j.node,
                "mimic",
                "a fixed joint cannot mimic another; remove the <mimic>".to_string(),
            ));
        }
        let Some(&leader_index) = joint_of.get(leader) else {
            return Err(cx.error(
                j.node,
                "mimic joint",
                format!(
                    "names `{leader}`, which is not a revolute or continuous joint of the model"
                ),
            ));
        };
        let follower = joint_of[&j.name];
        couplings.push((
            follower,
            JointCoupling {
                follower,
                leader: Some(leader_index),
                polycoef: [*offset, *multiplier, 0.0, 0.0, 0.0],
            },
            j.node,
        ));
    }
    let mut ordered: Vec<JointCoupling> = Vec::new();
    while !couplings.is_empty() {
        let before = couplings.len();
        let mut k = 0;
        while k < couplings.len() {
            let leader = couplings[k].1.leader;
            let leader_pending = couplings.iter().any(|(f, _, _)| Some(*f) == leader);
            if leader_pending {
                k += 1;
            } else {
                ordered.push(couplings.remove(k).1);
            }
        }
        if couplings.len() == before {
            return Err(cx.error(
                couplings[0].2,
                "mimic",
                "the mimics form a cycle (a joint that, through others, follows itself)"
                    .to_string(),
            ));
        }
    }
    tree.couplings = ordered;
    Ok(tree)
}

/// A `<collision>` of the link that is body `body`: its `<origin>` and its `<geometry>` (box,
/// cylinder, sphere, mesh; `None` without a geometry).
fn read_collision(
    cx: &Context<'_, '_>,
    collision: Node<'_, '_>,
    body: usize,
) -> Result<Option<super::TreeGeom>> {
    use super::GeomShape;
    let origin = match collision.children().find(|n| n.has_tag_name("origin")) {
        Some(o) => {
            let xyz = cx.numbers::<3>(o, "xyz")?.unwrap_or([0.0; 3]);
            let [roll, pitch, yaw] = cx.numbers::<3>(o, "rpy")?.unwrap_or([0.0; 3]);
            DPose3::from_parts(
                DVec3::from_array(xyz),
                DQuat::from_euler(EulerRot::ZYX, yaw, pitch, roll),
            )
        }
        None => DPose3::IDENTITY,
    };
    let Some(geometry) = collision.children().find(|n| n.has_tag_name("geometry")) else {
        return Ok(None);
    };
    let Some(shape) = geometry.children().find(Node::is_element) else {
        return Ok(None);
    };
    let positive = |attr: &str| -> Result<f64> {
        match cx.numbers::<1>(shape, attr)? {
            Some([v]) if v > 0.0 => Ok(v),
            _ => Err(cx.error(
                shape,
                attr,
                "is missing or not positive; give the size in metres".into(),
            )),
        }
    };
    let shape = match shape.tag_name().name() {
        "box" => {
            let size = cx.numbers::<3>(shape, "size")?.unwrap_or([0.0; 3]);
            if size.iter().any(|v| *v <= 0.0) {
                return Err(cx.error(
                    shape,
                    "size",
                    "is missing or not positive; give the box's three extents in metres".into(),
                ));
            }
            GeomShape::Box {
                half_extents_m: DVec3::from_array(size) / 2.0,
            }
        }
        "sphere" => GeomShape::Sphere {
            radius_m: positive("radius")?,
        },
        "cylinder" => GeomShape::Cylinder {
            radius_m: positive("radius")?,
            half_length_m: positive("length")? / 2.0,
        },
        // Not in the URDF specification, but read by several tools (and written by some).
        "capsule" => GeomShape::Capsule {
            radius_m: positive("radius")?,
            half_length_m: positive("length")? / 2.0,
        },
        "mesh" => {
            let file = required(cx, shape, "filename")?.to_string();
            GeomShape::Mesh {
                name: file.clone(),
                scale: cx
                    .numbers::<3>(shape, "scale")?
                    .map_or(DVec3::ONE, DVec3::from_array),
                file: Some(file),
            }
        }
        other => {
            return Err(cx.error(
                shape,
                "",
                format!("<{other}> is not a URDF geometry; give a box, cylinder, sphere or mesh"),
            ))
        }
    };
    Ok(Some(super::TreeGeom {
        name: collision.attribute("name").unwrap_or_default().to_string(),
        body,
        body_from_geom: origin,
        shape,
        collides: true,
    }))
}

fn required<'a>(cx: &Context<'_, '_>, node: Node<'a, '_>, attr: &str) -> Result<&'a str> {
    node.attribute(attr)
        .filter(|s| !s.trim().is_empty())
        .ok_or_else(|| cx.error(node, attr, format!("is missing; give the {attr}")))
}

fn read_joint<'a, 'input>(
    cx: &Context<'_, '_>,
    node: Node<'a, 'input>,
    link_index: &HashMap<String, usize>,
) -> Result<UrdfJoint<'a, 'input>> {
    let name = required(cx, node, "name")?.to_string();
    let kind = required(cx, node, "type")?;
    let hinge = match kind {
        "revolute" | "continuous" => true,
        "fixed" => false,
        other => {
            return Err(cx.error(
                node,
                "type",
                format!(
                    "is `{other}`; handplan reads revolute, continuous and fixed joints (a hand's \
                     fingers turn)"
                ),
            ))
        }
    };
    let element = |tag: &str| node.children().find(|n| n.has_tag_name(tag));
    let link_of = |tag: &str| -> Result<usize> {
        let e = element(tag).ok_or_else(|| {
            cx.error(node, tag, format!("is missing; give <{tag} link=\"...\"/>"))
        })?;
        let link = required(cx, e, "link")?;
        link_index.get(link).copied().ok_or_else(|| {
            cx.error(
                e,
                "link",
                format!("names `{link}`, which is not a <link> of the model"),
            )
        })
    };
    let parent = link_of("parent")?;
    let child = link_of("child")?;
    if parent == child {
        return Err(cx.error(
            node,
            "child",
            "is its own parent; a joint joins two links".to_string(),
        ));
    }
    let origin = match element("origin") {
        None => DPose3::IDENTITY,
        Some(o) => {
            let xyz = cx.numbers::<3>(o, "xyz")?.unwrap_or([0.0; 3]);
            let [roll, pitch, yaw] = cx.numbers::<3>(o, "rpy")?.unwrap_or([0.0; 3]);
            DPose3::from_parts(
                DVec3::from_array(xyz),
                DQuat::from_euler(EulerRot::ZYX, yaw, pitch, roll),
            )
        }
    };
    let axis = match element("axis") {
        None => DVec3::X,
        Some(a) => {
            let v = DVec3::from_array(cx.numbers::<3>(a, "xyz")?.unwrap_or([1.0, 0.0, 0.0]));
            if v.length() < 1e-9 {
                return Err(cx.error(
                    a,
                    "xyz",
                    "is a zero vector; give the joint's axis".to_string(),
                ));
            }
            v.normalize()
        }
    };
    let range = match (kind, element("limit")) {
        ("revolute", Some(l)) => {
            let bound = |attr: &str| -> Result<f64> {
                let Some(text) = l.attribute(attr) else {
                    return Ok(0.0); // URDF's default
                };
                let [v] = super::mjcf::parse_numbers::<1>(text)
                    .map_err(|reason| cx.error(l, attr, reason))?;
                Ok(v)
            };
            let (lower, upper) = (bound("lower")?, bound("upper")?);
            if lower > upper {
                return Err(cx.error(
                    l,
                    "lower",
                    format!("is {lower}, above upper = {upper}; give lower <= upper"),
                ));
            }
            Some(JointRange {
                min: lower,
                max: upper,
            })
        }
        _ => None,
    };
    let mimic = match element("mimic") {
        None => None,
        Some(m) => {
            let leader = required(cx, m, "joint")?.to_string();
            let scalar = |attr: &str, default: f64| -> Result<f64> {
                match m.attribute(attr) {
                    None => Ok(default),
                    Some(text) => super::mjcf::parse_numbers::<1>(text)
                        .map(|[v]| v)
                        .map_err(|reason| cx.error(m, attr, reason)),
                }
            };
            Some((leader, scalar("multiplier", 1.0)?, scalar("offset", 0.0)?))
        }
    };
    Ok(UrdfJoint {
        node,
        name,
        hinge,
        parent,
        child,
        origin,
        axis,
        range,
        mimic,
    })
}

/// `name` with every character but ASCII letters, digits, `_` and `-` made `_` (safe in XML
/// attributes and as link names).
pub fn xml_name(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Every finger's name in an exported model: XML-safe, and unique even where two names become
/// one (`a b` and `a_b`): a later finger whose safe name is taken gets its index appended. (The
/// palm and the object are named `palm` and `ball`.)
pub fn finger_names(hand: &Hand) -> Vec<String> {
    let mut names: Vec<String> = Vec::with_capacity(hand.fingers.len());
    for (i, m) in hand.fingers.iter().enumerate() {
        let mut name = xml_name(m.finger.name());
        while name.is_empty() || name == "palm" || name == "ball" || names.contains(&name) {
            name = format!("{name}_{i}");
        }
        names.push(name);
    }
    names
}

fn number(v: f64) -> String {
    // Shortest text that reads back to the same f64.
    format!("{v:?}")
}

fn triple(v: [f64; 3]) -> String {
    format!("{} {} {}", number(v[0]), number(v[1]), number(v[2]))
}

/// The hand as a URDF model: link `palm` (a box), and per finger `F`: `F_base` (fixed at the
/// paper's `T_i^P`), `F_link1` .. `F_link4` moved by revolute joints `F_theta1` (axis z) and
/// `F_theta2..4` (axis -y: positive angles turn +x towards +z, as in the paper) with their
/// ranges, `F_theta4` a `<mimic>` of `F_theta3` (multiplier: the coupling), and `F_tip` fixed at
/// the semi-ball's centre. Collision and visual geometry: cylinders along the links (URDF has no
/// capsule), a sphere at the tip, the palm's box. Read back with [`from_urdf_str`], the fingers
/// are the paper's again (the forward kinematics agree to rounding).
pub fn hand_to_urdf(hand: &Hand) -> String {
    use std::fmt::Write;
    let mut x = String::new();
    let names = finger_names(hand);
    let _ = writeln!(x, r#"<?xml version="1.0"?>"#);
    let _ = writeln!(x, r#"<robot name="{}">"#, xml_name(&hand.name));
    let _ = writeln!(
        x,
        "  <!-- Written by handplan (tree::urdf::hand_to_urdf). Base link = palm frame. -->"
    );
    let geometry = |x: &mut String, name: &str, origin: &str, shape: &str| {
        let _ = writeln!(x, r#"  <link name="{name}">"#);
        for kind in ["visual", "collision"] {
            let _ = writeln!(
                x,
                r#"    <{kind}><origin {origin}/><geometry>{shape}</geometry></{kind}>"#
            );
        }
        let _ = writeln!(x, "  </link>");
    };
    let Palm::Box {
        half_extents_m,
        center_m,
    } = hand.palm;
    geometry(
        &mut x,
        "palm",
        &format!(r#"xyz="{}" rpy="0 0 0""#, triple(center_m)),
        &format!(
            r#"<box size="{}"/>"#,
            triple(half_extents_m.map(|h| 2.0 * h))
        ),
    );
    let joint = |x: &mut String,
                 name: &str,
                 kind: &str,
                 parent: &str,
                 child: &str,
                 xyz: [f64; 3],
                 rpy: [f64; 3],
                 extra: &str| {
        let _ = writeln!(x, r#"  <joint name="{name}" type="{kind}">"#);
        let _ = writeln!(x, r#"    <parent link="{parent}"/><child link="{child}"/>"#);
        let _ = writeln!(
            x,
            r#"    <origin xyz="{}" rpy="{}"/>"#,
            triple(xyz),
            triple(rpy)
        );
        if !extra.is_empty() {
            let _ = writeln!(x, "    {extra}");
        }
        let _ = writeln!(x, "  </joint>");
    };
    for (m, n) in hand.fingers.iter().zip(&names) {
        let g = m.finger.geometry();
        let _ = writeln!(x, r#"  <link name="{n}_base"/>"#);
        joint(
            &mut x,
            &format!("{n}_base"),
            "fixed",
            "palm",
            &format!("{n}_base"),
            m.palm_from_base.translation.to_array(),
            super::write::rpy(m.palm_from_base.rotation),
            "",
        );
        let _ = writeln!(x, r#"  <link name="{n}_link1"/>"#);
        let [a2, a3, a4] = g.link_lengths_m;
        let lengths = [0.0, a2, a3];
        let limit = |j: usize| {
            let r = g.joint_ranges_rad[j];
            format!(
                r#"<limit lower="{}" upper="{}" effort="1" velocity="10"/>"#,
                number(r.min),
                number(r.max)
            )
        };
        joint(
            &mut x,
            &format!("{n}_theta1"),
            "revolute",
            &format!("{n}_base"),
            &format!("{n}_link1"),
            [0.0; 3],
            [0.0; 3],
            &format!(r#"<axis xyz="0 0 1"/>{}"#, limit(0)),
        );
        for (k, &a) in [a2, a3, a4].iter().enumerate() {
            let link = format!("{n}_link{}", k + 2);
            let radius = g.link_radii_m[k].max(1e-4);
            geometry(
                &mut x,
                &link,
                // A URDF cylinder stands along its z: turned onto the link's x.
                &format!(
                    r#"xyz="{} 0 0" rpy="0 {} 0""#,
                    number(a / 2.0),
                    number(std::f64::consts::FRAC_PI_2)
                ),
                &format!(
                    r#"<cylinder radius="{}" length="{}"/>"#,
                    number(radius),
                    number(a)
                ),
            );
            let parent = format!("{n}_link{}", k + 1);
            let mut extra = format!(r#"<axis xyz="0 -1 0"/>{}"#, limit(k + 1));
            if k == 2 {
                let _ = write!(
                    extra,
                    r#"<mimic joint="{n}_theta3" multiplier="{}" offset="0"/>"#,
                    number(g.coupling)
                );
            }
            joint(
                &mut x,
                &format!("{n}_theta{}", k + 2),
                "revolute",
                &parent,
                &link,
                [lengths[k], 0.0, 0.0],
                [0.0; 3],
                &extra,
            );
        }
        geometry(
            &mut x,
            &format!("{n}_tip"),
            r#"xyz="0 0 0" rpy="0 0 0""#,
            &format!(r#"<sphere radius="{}"/>"#, number(g.tip_radius_m.max(1e-4))),
        );
        joint(
            &mut x,
            &format!("{n}_tip"),
            "fixed",
            &format!("{n}_link4"),
            &format!("{n}_tip"),
            [a4, 0.0, 0.0],
            [0.0; 3],
            "",
        );
    }
    let _ = writeln!(x, "</robot>");
    x
}

/// The collision shapes of one link that a hand is read from: its first sphere (centre in the
/// link frame, radius) and its largest cylinder radius.
#[derive(Debug, Clone, Copy, Default)]
struct LinkShapes {
    sphere: Option<(DVec3, f64)>,
    cylinder_radius: Option<f64>,
}

/// The shapes of the link that is body `body`, from the tree's collision geoms.
fn link_shapes(tree: &KinematicTree, body: usize) -> LinkShapes {
    use super::GeomShape;
    let mut shapes = LinkShapes::default();
    for geom in tree.geoms.iter().filter(|g| g.body == body && g.collides) {
        let pose = geom.body_from_geom;
        match geom.shape {
            GeomShape::Sphere { radius_m } if shapes.sphere.is_none() => {
                shapes.sphere = Some((pose.translation, radius_m));
            }
            GeomShape::Cylinder { radius_m, .. } => {
                shapes.cylinder_radius =
                    Some(shapes.cylinder_radius.map_or(radius_m, |m| m.max(radius_m)));
            }
            _ => {}
        }
    }
    shapes
}

/// A hand read from a URDF model alone (`--hand hand.urdf`): the fingers are the chains from
/// the palm to the leaf links, the palm the deepest link all of them hang from. A leaf whose
/// chain is the paper's finger (see [`KinematicTree::paper_finger`], within `tolerance`) and
/// that carries a collision sphere is a finger: its semi-ball is that sphere, its links' radii
/// the cylinders of the three links before it (the sphere's radius where a link has none), its
/// name the leaf's without a trailing `_tip`, its coupling the model's `<mimic>`. The palm's
/// shape is its link's largest unrotated collision box ([`KinematicTree::palm_box`]); the fingers' links' collision geometry becomes
/// their link shapes (see [`KinematicTree::finger_link_shapes`]). Returns the hand and notes: a
/// note per leaf that is not a finger, with the reason, and per geometry a finger does not use.
/// A model that leaves any of this out needs an MJCF hand file
/// (`urdf = "..."`, [`super::sidecar`]): the errors say what is missing.
pub fn hand_from_urdf_str(
    text: &str,
    source_name: &str,
    tolerance: f64,
) -> Result<(Hand, Vec<String>)> {
    let doc = parse_document(text, source_name)?;
    let cx = Context {
        doc: &doc,
        source_name,
    };
    let tree = tree_of(&cx)?;
    let shapes: HashMap<&str, LinkShapes> = tree
        .bodies
        .iter()
        .enumerate()
        .map(|(b, body)| (body.name.as_str(), link_shapes(&tree, b)))
        .collect();
    let invalid = |field: &str, reason: String| Error::InvalidHand {
        source_name: source_name.to_string(),
        line: None,
        field: field.to_string(),
        reason,
    };
    let has_children: Vec<bool> = (0..tree.bodies.len())
        .map(|b| tree.bodies.iter().any(|c| c.parent == Some(b)))
        .collect();
    let leaves: Vec<usize> = (0..tree.bodies.len())
        .filter(|&b| !has_children[b])
        .collect();
    let ancestors = |mut b: usize| {
        let mut chain = vec![b];
        while let Some(p) = tree.bodies[b].parent {
            chain.push(p);
            b = p;
        }
        chain.reverse();
        chain
    };
    let chains: Vec<Vec<usize>> = leaves.iter().map(|&l| ancestors(l)).collect();
    let common = (0..)
        .take_while(|&k| chains.iter().all(|c| c.len() > k && c[k] == chains[0][k]))
        .count();
    if leaves.len() < 2 || common == 0 {
        return Err(invalid(
            "(document)",
            format!(
                "has {} leaf link(s); a hand has fingers branching from a palm",
                leaves.len()
            ),
        ));
    }
    let palm_body = chains[0][common - 1];
    let palm_name = tree.bodies[palm_body].name.clone();
    let Some(palm) = tree.palm_box(palm_body) else {
        return Err(invalid(
            &format!("<link name=\"{palm_name}\">"),
            "the palm link has no (unrotated) collision box, which handplan takes as the palm's \
             shape; add one, or give an MJCF hand file (urdf = \"...\") with its [palm]"
                .into(),
        ));
    };
    let mut specs = Vec::new();
    let mut skipped = Vec::new();
    for (&leaf, chain) in leaves.iter().zip(&chains) {
        let leaf_name = &tree.bodies[leaf].name;
        let Some((tip_point, tip_radius)) = shapes.get(leaf_name.as_str()).and_then(|s| s.sphere)
        else {
            skipped.push(format!(
                "`{leaf_name}`: not a finger: no collision sphere for the fingertip"
            ));
            continue;
        };
        if let Err(e) = tree.paper_finger(palm_body, leaf, tip_point, tolerance) {
            skipped.push(format!(
                "`{leaf_name}`: not a finger: not the paper's finger: {e}"
            ));
            continue;
        }
        // The three moving links before the tip: link 4, 3, 2.
        let moving: Vec<usize> = chain
            .iter()
            .rev()
            .copied()
            .filter(|&b| !tree.bodies[b].joints.is_empty())
            .take(3)
            .collect();
        let radius_of = |k: usize| {
            moving
                .get(k)
                .and_then(|&b| shapes.get(tree.bodies[b].name.as_str()))
                .and_then(|s| s.cylinder_radius)
                .unwrap_or(tip_radius)
        };
        let name = leaf_name
            .strip_suffix("_tip")
            .filter(|n| !n.is_empty())
            .unwrap_or(leaf_name)
            .to_string();
        specs.push(super::paper_finger::TreeFingerSpec {
            name,
            tip_body: leaf_name.clone(),
            tip_point_m: tip_point,
            tip_radius_m: tip_radius,
            coupling: None,
            link_radii_m: [radius_of(2), radius_of(1), radius_of(0)],
        });
    }
    if specs.is_empty() {
        return Err(invalid(
            "(document)",
            format!(
                "no leaf link is a fingertip of the paper's finger: {}",
                skipped.join("; ")
            ),
        ));
    }
    let name = doc
        .root_element()
        .attribute("name")
        .unwrap_or("urdf-hand")
        .to_string();
    let (hand, found) = tree.paper_hand(&name, &palm_name, palm, &specs, tolerance)?;
    for (spec, finger) in specs.iter().zip(&found) {
        for note in &finger.shape_notes {
            skipped.push(format!("finger `{}`: {note}", spec.name));
        }
    }
    Ok((hand, skipped))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The BH-4 written out as URDF and read back: every finger is the paper's again, with the
    /// hand's link lengths, base placement, ranges and coupling (the `<mimic>`), and the paper's
    /// forward kinematics of the mapped angles puts the tip where the tree does (1e-12 m).
    #[test]
    fn the_bh4_round_trips_through_urdf() {
        let hand = Hand::bh4();
        let text = hand_to_urdf(&hand);
        let tree = from_urdf_str(&text, "bh4.urdf").unwrap();
        assert_eq!(tree.joints.len(), 16);
        assert_eq!(tree.couplings.len(), 4);
        let palm = tree.body("palm").unwrap();
        let mut seed = 7u64;
        for (mounted, name) in hand.fingers.iter().zip(finger_names(&hand)) {
            let g = mounted.finger.geometry();
            let tip = tree.body(&format!("{name}_tip")).unwrap();
            let found = tree.paper_finger(palm, tip, DVec3::ZERO, 1e-9).unwrap();
            for (a, b) in found.link_lengths_m.iter().zip(&g.link_lengths_m) {
                assert!((a - b).abs() < 1e-12, "{name}: {:?}", found.link_lengths_m);
            }
            let expected = mounted.palm_from_base;
            assert!((found.palm_from_base.translation - expected.translation).length() < 1e-12);
            assert!(found.palm_from_base.rotation.dot(expected.rotation).abs() > 1.0 - 1e-12);
            for (r, e) in found.joint_ranges_rad.iter().zip(&g.joint_ranges_rad) {
                assert!((r.min - e.min).abs() < 1e-12 && (r.max - e.max).abs() < 1e-12);
            }
            assert!((found.coupling.unwrap() - g.coupling).abs() < 1e-15);
            for _ in 0..200 {
                let mut q: Vec<f64> = (0..tree.joints.len())
                    .map(|_| {
                        seed ^= seed << 13;
                        seed ^= seed >> 7;
                        seed ^= seed << 17;
                        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
                    })
                    .collect();
                tree.apply_couplings(&mut q);
                let theta = found.paper_angles(&tree, &q);
                let ours = found
                    .palm_from_base
                    .transform_point(mounted.finger.forward(&theta));
                let theirs = tree.body_poses(&q).unwrap()[tip].translation;
                assert!((ours - theirs).length() < 1e-12, "{name}");
            }
        }
    }

    #[test]
    fn mimics_of_mimics_are_ordered_leaders_first() {
        let tree = from_urdf_str(
            r#"<robot name="r"><link name="a"/><link name="b"/><link name="c"/><link name="d"/>
              <joint name="late" type="continuous"><parent link="c"/><child link="d"/>
                <mimic joint="middle" multiplier="2" offset="0.1"/></joint>
              <joint name="first" type="continuous"><parent link="a"/><child link="b"/></joint>
              <joint name="middle" type="continuous"><parent link="b"/><child link="c"/>
                <mimic joint="first" multiplier="0.5"/></joint>
            </robot>"#,
            "m.urdf",
        )
        .unwrap();
        let mut q = vec![0.0; 3];
        q[tree.joint("first").unwrap()] = 1.0;
        tree.apply_couplings(&mut q);
        assert!((q[tree.joint("middle").unwrap()] - 0.5).abs() < 1e-15);
        assert!((q[tree.joint("late").unwrap()] - 1.1).abs() < 1e-15);
        assert_eq!(tree.free_joints(), vec![tree.joint("first").unwrap()]);
    }

    #[test]
    fn collision_geometry_is_read_and_bad_geometry_refused() {
        use crate::tree::GeomShape;
        let model = |geometry: &str| {
            format!(
                r#"<robot name="r"><link name="a"><visual><geometry><box size="1 1 1"/></geometry></visual>
                <collision name="pad"><origin xyz="0 0 0.1" rpy="0 1.5707963267948966 0"/>
                <geometry>{geometry}</geometry></collision>
                <collision><geometry><sphere radius="0.01"/></geometry></collision></link>
                <link name="b"/><joint name="j" type="continuous"><parent link="a"/><child link="b"/></joint></robot>"#
            )
        };
        let tree = from_urdf_str(&model(r#"<box size="0.02 0.04 0.06"/>"#), "g.urdf").unwrap();
        // Visuals are not collision geometry; each collision is, on its link.
        assert_eq!(tree.geoms.len(), 2);
        let pad = &tree.geoms[0];
        assert_eq!(
            (pad.name.as_str(), pad.body, pad.collides),
            ("pad", 0, true)
        );
        assert_eq!(
            pad.shape,
            GeomShape::Box {
                half_extents_m: DVec3::new(0.01, 0.02, 0.03)
            }
        );
        // rpy turns the box's z onto the link's x.
        assert!((pad.body_from_geom.rotation * DVec3::Z - DVec3::X).length() < 1e-12);
        assert_eq!(pad.body_from_geom.translation, DVec3::new(0.0, 0.0, 0.1));
        let cylinder = from_urdf_str(
            &model(r#"<cylinder radius="0.01" length="0.04"/>"#),
            "g.urdf",
        )
        .unwrap();
        assert_eq!(
            cylinder.geoms[0].shape,
            GeomShape::Cylinder {
                radius_m: 0.01,
                half_length_m: 0.02
            }
        );
        let mesh = from_urdf_str(
            &model(r#"<mesh filename="package://hand/link.stl" scale="0.001 0.001 0.001"/>"#),
            "g.urdf",
        )
        .unwrap();
        assert!(
            matches!(&mesh.geoms[0].shape, GeomShape::Mesh { name, scale, .. } if name.ends_with("link.stl") && scale.x == 0.001)
        );
        for (geometry, expect) in [
            (r#"<box size="0.02 0 0.06"/>"#, "size"),
            (r#"<sphere/>"#, "radius"),
            (r#"<cylinder radius="0.01"/>"#, "length"),
            (r#"<cylinder radius="-0.01" length="0.04"/>"#, "radius"),
            (r#"<mesh/>"#, "filename"),
            (r#"<cone radius="0.01"/>"#, "cone"),
            (r#"<box size="0.02 inf 0.06"/>"#, "finite"),
        ] {
            let e = from_urdf_str(&model(geometry), "g.urdf")
                .unwrap_err()
                .to_string();
            assert!(
                e.contains(expect) && e.contains("g.urdf:"),
                "{geometry}: {e}"
            );
        }
    }

    #[test]
    fn bad_models_are_refused_with_the_element_and_line() {
        let two = |joints: &str| {
            format!(
                r#"<robot name="r"><link name="a"/><link name="b"/><link name="c"/>{joints}</robot>"#
            )
        };
        let j = |name: &str, kind: &str, parent: &str, child: &str, extra: &str| {
            format!(
                r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>{extra}</joint>"#
            )
        };
        let ok = j("j1", "revolute", "a", "b", "") + &j("j2", "fixed", "b", "c", "");
        assert!(from_urdf_str(&two(&ok), "ok.urdf").is_ok());
        for (text, expect) in [
            (
                two(&(j("j1", "prismatic", "a", "b", "") + &j("j2", "fixed", "b", "c", ""))),
                "prismatic",
            ),
            (two(&j("j1", "revolute", "a", "b", "")), "root links"),
            (
                two(&(j("j1", "revolute", "a", "b", "") + &j("j2", "fixed", "a", "b", ""))),
                "one parent",
            ),
            (
                two(&(j("j1", "revolute", "a", "x", "") + &j("j2", "fixed", "b", "c", ""))),
                "`x`",
            ),
            (
                two(&(j("j1", "revolute", "a", "b", r#"<axis xyz="0 0 0"/>"#)
                    + &j("j2", "fixed", "b", "c", ""))),
                "zero vector",
            ),
            (
                two(
                    &(j("j1", "revolute", "a", "b", r#"<origin xyz="0 nan 0"/>"#)
                        + &j("j2", "fixed", "b", "c", "")),
                ),
                "finite",
            ),
            (
                two(&(j(
                    "j1",
                    "revolute",
                    "a",
                    "b",
                    r#"<limit lower="1" upper="0"/>"#,
                ) + &j("j2", "fixed", "b", "c", ""))),
                "lower",
            ),
            (
                two(&(j("j1", "revolute", "a", "b", r#"<mimic joint="nope"/>"#)
                    + &j("j2", "fixed", "b", "c", ""))),
                "nope",
            ),
            (
                two(&(j("j1", "revolute", "b", "c", "") + &j("j2", "fixed", "c", "b", ""))),
                "cycle",
            ),
            ("<mujoco/>".to_string(), "<robot>"),
            (
                "<robot name=\"r\"><link name=\"a\"/>".to_string(),
                "well-formed",
            ),
        ] {
            let e = from_urdf_str(&text, "bad.urdf").unwrap_err().to_string();
            assert!(
                e.contains(expect) && e.contains("bad.urdf"),
                "{expect}: {e}"
            );
        }
    }

    /// The exported BH-4 read as a URDF alone: the same four fingers, palm and radii as the
    /// built-in hand; a model without the palm's box says so.
    #[test]
    fn a_urdf_alone_is_a_hand() {
        let hand = Hand::bh4();
        let text = hand_to_urdf(&hand);
        let (read, skipped) = hand_from_urdf_str(&text, "bh4.urdf", 1e-9).unwrap();
        assert!(skipped.is_empty(), "{skipped:?}");
        assert_eq!(read.palm, hand.palm);
        assert_eq!(read.fingers.len(), 4);
        for (a, b) in read.fingers.iter().zip(&hand.fingers) {
            assert_eq!(a.finger.name(), b.finger.name());
            let (ga, gb) = (a.finger.geometry(), b.finger.geometry());
            assert!((ga.tip_radius_m - gb.tip_radius_m).abs() < 1e-15);
            assert!((ga.coupling - gb.coupling).abs() < 1e-15);
            for k in 0..3 {
                assert!((ga.link_lengths_m[k] - gb.link_lengths_m[k]).abs() < 1e-12);
                assert!((ga.link_radii_m[k] - gb.link_radii_m[k]).abs() < 1e-15);
            }
            assert!((a.palm_from_base.translation - b.palm_from_base.translation).length() < 1e-12);
        }
        let boxless: String = text
            .lines()
            .filter(|l| !(l.contains("<collision>") && l.contains("<box")))
            .map(|l| format!("{l}\n"))
            .collect();
        let e = hand_from_urdf_str(&boxless, "boxless.urdf", 1e-9)
            .map(|_| ())
            .unwrap_err()
            .to_string();
        assert!(e.contains("collision box") && e.contains("palm"), "{e}");
    }
}
