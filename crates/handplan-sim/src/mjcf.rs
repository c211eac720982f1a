//! MJCF export: the hand (and a ball) as a MuJoCo model, for the cross-check of
//! `tools/mujoco_replay.py`.
//!
//! The MuJoCo world frame is the palm frame. Gravity is along palm +z ([`export`]: the palm faces
//! down, as [`crate::SimOptions::default`]) or as given ([`export_with_gravity`]).
//!
//! Per finger `F`: bodies `F_base` (the paper's `T_i^P`), `F_link1` (abduction, no geometry),
//! `F_link2..4` (capsules along local x), the semi-ball as a sphere geom `F_tip` at the end of link 4;
//! hinge joints `F_theta1` (axis z) and `F_theta2..4` (axis -y: positive angles turn +x towards +z,
//! as in the paper) with their ranges, the drives' damping and an armature of [`ARMATURE_KG_M2`];
//! position actuators `F_theta1..3` (`kp` = the drives' stiffness, control range = the joint
//! range); `theta4` follows `theta3` through
//! `<equality><joint joint1="F_theta4" joint2="F_theta3" polycoef="0 COUPLING 0 0 0"
//! solref="0.005 1"/>` (so `theta4`'s own stiffness is not used: the equality is the coupling).
//!
//! Why the armature: MuJoCo's soft constraints are scaled by the effective inertia they act on.
//! The links alone weigh ~1e-6 kg m^2 about their joints, so the coupling equality was a spring
//! of ~0.01 N m/rad against 0.1 N m s/rad of joint damping: `theta4` lagged `theta3` by 70% and
//! the tips trailed the plan by 4-7 mm. A small servo's reflected rotor inertia (1e-4 kg m^2) on
//! every hinge and a 5 ms equality time constant keep `theta4` within 1% of `coupling * theta3`.

use std::fmt::Write;

use handplan::hand::Palm;
use handplan::object::Object;
use handplan::{Hand, JointDrive};

/// The armature (reflected rotor inertia, kg m^2) of every hinge in the export; see the module
/// documentation.
pub const ARMATURE_KG_M2: f64 = 1e-4;

/// The object of [`export`] (ball, cylinder or box, at its initial pose in the palm frame), its
/// mass (kg) and friction. The body is named `ball` whatever its shape (the replay's name).
pub type BallSpec = (Object, f64, f64);

/// The hand (and the ball) as MJCF, gravity along palm +z (palm facing down). `drives`: one per
/// finger, as [`crate::SimOptions::drives`] gives them (the hand file's, with overrides).
pub fn export(hand: &Hand, ball: Option<BallSpec>, drives: &[JointDrive]) -> String {
    export_with_gravity(hand, ball, drives, [0.0, 0.0, 9.81])
}

fn f(v: f64) -> String {
    // Shortest round-trip representation, as MuJoCo parses doubles.
    let s = format!("{v}");
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

fn v3(v: [f64; 3]) -> String {
    format!("{} {} {}", f(v[0]), f(v[1]), f(v[2]))
}

fn xml_name(name: &str) -> String {
    handplan::tree::urdf::xml_name(name)
}

/// Every finger's name in the model: XML-safe, and unique even where two names become one
/// (`a b` and `a_b`): a later finger whose safe name is taken gets its index appended.
pub fn finger_names(hand: &Hand) -> Vec<String> {
    handplan::tree::urdf::finger_names(hand)
}

/// [`export`] with gravity given in the palm frame (m/s^2).
pub fn export_with_gravity(
    hand: &Hand,
    ball: Option<BallSpec>,
    drives: &[JointDrive],
    gravity_in_palm: [f64; 3],
) -> String {
    export_with_world(hand, ball, drives, gravity_in_palm, &[])
}

/// [`export_with_gravity`] with the world's boxes of a plan of a hand on an arm (`plan.world`):
/// each a mocap body `world_NAME` with a box geom `world_NAME`, which the replay moves along the
/// inverse of the palm's path (the model's frame is the palm's).
pub fn export_with_world(
    hand: &Hand,
    ball: Option<BallSpec>,
    drives: &[JointDrive],
    gravity_in_palm: [f64; 3],
    world: &[handplan::world::WorldBox],
) -> String {
    let mut x = String::new();
    let model = xml_name(&hand.name);
    let names = finger_names(hand);
    let _ = writeln!(x, r#"<mujoco model="{model}">"#);
    let _ = writeln!(
        x,
        "  <!-- Written by handplan-sim::mjcf::export. World frame = palm frame. -->"
    );
    let _ = writeln!(x, r#"  <compiler angle="radian" autolimits="true"/>"#);
    // noslip: MuJoCo's soft friction lets a held ball creep under a steady tangential load (held
    // by two fingers while a third is re-placed it slid 0.5 mm/s and fell); the no-slip
    // iterations make friction a hard constraint, as rapier's.
    let _ = writeln!(
        x,
        r#"  <option timestep="0.001" cone="elliptic" impratio="10" noslip_iterations="20" gravity="{}" integrator="implicitfast"/>"#,
        v3(gravity_in_palm)
    );
    let _ = writeln!(x, "  <default>");
    let _ = writeln!(
        x,
        r#"    <geom condim="3" density="1000" friction="1 0.005 0.0001" solref="0.004 1"/>"#
    );
    let _ = writeln!(x, "  </default>");
    let _ = writeln!(x, "  <worldbody>");
    let Palm::Box {
        half_extents_m,
        center_m,
    } = hand.palm;
    let _ = writeln!(x, r#"    <body name="palm">"#);
    let _ = writeln!(
        x,
        r#"      <geom name="palm" type="box" size="{}" pos="{}"/>"#,
        v3(half_extents_m),
        v3(center_m)
    );
    for (i, m) in hand.fingers.iter().enumerate() {
        let drive = drives.get(i).copied().unwrap_or_default();
        let n = &names[i];
        let g = m.finger.geometry();
        let t = m.palm_from_base.translation;
        let q = m.palm_from_base.rotation;
        let range = |j: usize| {
            format!(
                "{} {}",
                f(g.joint_ranges_rad[j].min),
                f(g.joint_ranges_rad[j].max)
            )
        };
        let [a2, a3, a4] = g.link_lengths_m;
        let [r2, r3, r4] = g.link_radii_m;
        // A link's geoms: its capsule, or the model's shapes in its place (the bodies' frames
        // are the links' frames of `Finger::link_frames`).
        let link_geoms = |link: usize, a: f64, r: f64| {
            let name = format!("{n}_link{link}");
            let shapes: Vec<String> = m
                .link_shapes
                .iter()
                .filter(|s| s.link == link)
                .enumerate()
                .map(|(k, s)| shape_geom(&format!("{name}_shape{}", k + 1), s))
                .collect();
            if !shapes.is_empty() {
                return shapes.join(" ");
            }
            format!(
                r#"<geom name="{name}" type="capsule" fromto="0 0 0 {} 0 0" size="{}"/>"#,
                f(a),
                f(r.max(1e-4))
            )
        };
        let joint = |j: usize, axis: &str| {
            format!(
                r#"<joint name="{n}_theta{}" type="hinge" axis="{axis}" range="{}" damping="{}" armature="{}"/>"#,
                j + 1,
                range(j),
                f(drive.damping_nms_per_rad[j]),
                f(ARMATURE_KG_M2)
            )
        };
        let _ = writeln!(
            x,
            r#"      <body name="{n}_base" pos="{}" quat="{} {} {} {}">"#,
            v3(t.to_array()),
            f(q.w),
            f(q.x),
            f(q.y),
            f(q.z)
        );
        let _ = writeln!(x, r#"        <body name="{n}_link1">"#);
        let _ = writeln!(x, "          {}", joint(0, "0 0 1"));
        let _ = writeln!(
            x,
            r#"          <inertial pos="0 0 0" mass="0.01" diaginertia="1e-6 1e-6 1e-6"/>"#
        );
        for (k, s) in m.link_shapes.iter().filter(|s| s.link == 1).enumerate() {
            let name = format!("{n}_link1_shape{}", k + 1);
            let _ = writeln!(x, "          {}", shape_geom(&name, s));
        }
        let _ = writeln!(x, r#"          <body name="{n}_link2">"#);
        let _ = writeln!(x, "            {}", joint(1, "0 -1 0"));
        let _ = writeln!(x, "            {}", link_geoms(2, a2, r2));
        let _ = writeln!(
            x,
            r#"            <body name="{n}_link3" pos="{} 0 0">"#,
            f(a2)
        );
        let _ = writeln!(x, "              {}", joint(2, "0 -1 0"));
        let _ = writeln!(x, "              {}", link_geoms(3, a3, r3));
        let _ = writeln!(
            x,
            r#"              <body name="{n}_link4" pos="{} 0 0">"#,
            f(a3)
        );
        let _ = writeln!(x, "                {}", joint(3, "0 -1 0"));
        let _ = writeln!(x, "                {}", link_geoms(4, a4, r4));
        let _ = writeln!(
            x,
            r#"                <geom name="{n}_tip" type="sphere" size="{}" pos="{} 0 0"/>"#,
            f(g.tip_radius_m.max(1e-4)),
            f(a4)
        );
        let _ = writeln!(
            x,
            r#"                <site name="{n}_tip" pos="{} 0 0" size="0.001"/>"#,
            f(a4)
        );
        let _ = writeln!(x, "              </body>");
        let _ = writeln!(x, "            </body>");
        let _ = writeln!(x, "          </body>");
        let _ = writeln!(x, "        </body>");
        let _ = writeln!(x, "      </body>");
    }
    let _ = writeln!(x, "    </body>");
    if let Some((object, mass, friction)) = ball {
        let center = object.center().to_array();
        let _ = writeln!(x, r#"    <body name="ball" pos="{}">"#, v3(center));
        let _ = writeln!(x, r#"      <freejoint name="ball"/>"#);
        // MuJoCo's sizes: a sphere's radius, a cylinder's radius and half length (along the
        // geom's z, as the object's axis), a box's half edges. The geom carries the object's
        // own orientation, so that the body's frame is the plan's `object_pose`.
        let (kind, size) = match object {
            Object::Sphere { radius_m, .. } => ("sphere", f(radius_m)),
            Object::Cylinder {
                radius_m, length_m, ..
            } => ("cylinder", format!("{} {}", f(radius_m), f(length_m / 2.0))),
            Object::Box { size_m, .. } => ("box", v3(size_m.map(|s| s / 2.0))),
        };
        let q = object.orientation();
        let _ = writeln!(
            x,
            // priority: the ball's friction governs its contacts, as the smaller coefficient does
            // in handplan-sim (MuJoCo would otherwise mix by the larger).
            r#"      <geom name="ball" type="{kind}" size="{size}" quat="{} {} {} {}" mass="{}" friction="{} 0.005 0.0001" priority="1"/>"#,
            f(q.w),
            f(q.x),
            f(q.y),
            f(q.z),
            f(mass),
            f(friction)
        );
        let _ = writeln!(x, "    </body>");
    }
    for b in world {
        let name = xml_name(&b.name);
        let _ = writeln!(
            x,
            r#"    <body name="world_{name}" mocap="true" pos="{}">"#,
            v3(b.center_m)
        );
        let _ = writeln!(
            x,
            r#"      <geom name="world_{name}" type="box" size="{}"/>"#,
            v3(b.size_m.map(|s| s / 2.0))
        );
        let _ = writeln!(x, "    </body>");
    }
    let _ = writeln!(x, "  </worldbody>");
    // Same-finger pairs that are not parent and child (MuJoCo already excludes those).
    let _ = writeln!(x, "  <contact>");
    for n in &names {
        let _ = writeln!(x, r#"    <exclude body1="{n}_link2" body2="{n}_link4"/>"#);
        let _ = writeln!(x, r#"    <exclude body1="palm" body2="{n}_link2"/>"#);
    }
    let _ = writeln!(x, "  </contact>");
    let _ = writeln!(x, "  <equality>");
    for (m, n) in hand.fingers.iter().zip(&names) {
        let _ = writeln!(
            x,
            r#"    <joint name="{n}_coupling" joint1="{n}_theta4" joint2="{n}_theta3" polycoef="0 {} 0 0 0" solref="0.005 1"/>"#,
            f(m.finger.geometry().coupling)
        );
    }
    let _ = writeln!(x, "  </equality>");
    let _ = writeln!(x, "  <actuator>");
    for (i, m) in hand.fingers.iter().enumerate() {
        let drive = drives.get(i).copied().unwrap_or_default();
        let n = &names[i];
        let g = m.finger.geometry();
        for j in 0..3 {
            let r = g.joint_ranges_rad[j];
            let _ = writeln!(
                x,
                r#"    <position name="{n}_theta{}" joint="{n}_theta{}" kp="{}" ctrlrange="{} {}"/>"#,
                j + 1,
                j + 1,
                f(drive.stiffness_nm_per_rad[j]),
                f(r.min),
                f(r.max)
            );
        }
    }
    let _ = writeln!(x, "  </actuator>");
    let _ = writeln!(x, "</mujoco>");
    x
}

/// A model shape as a geom named `name` at its place in its link's body.
fn shape_geom(name: &str, shape: &handplan::hand::LinkShape) -> String {
    let (kind, size) = handplan::tree::write::mjcf_shape(&shape.shape);
    let (t, q) = (shape.pose().translation, shape.pose().rotation);
    format!(
        r#"<geom name="{name}" type="{kind}" size="{size}" pos="{}" quat="{} {} {} {}"/>"#,
        v3(t.to_array()),
        f(q.w),
        f(q.x),
        f(q.y),
        f(q.z)
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::SimOptions;

    /// A minimal well-formedness check: every tag closes in order, attributes are quoted.
    fn check_well_formed(xml: &str) -> Result<Vec<String>, String> {
        let mut stack: Vec<String> = Vec::new();
        let mut seen = Vec::new();
        let mut rest = xml;
        while let Some(open) = rest.find('<') {
            let close = rest[open..].find('>').ok_or("unclosed <")? + open;
            let tag = &rest[open + 1..close];
            rest = &rest[close + 1..];
            if tag.starts_with("!--") {
                if !tag.ends_with("--") {
                    return Err("comment".into());
                }
                continue;
            }
            if tag.matches('"').count() % 2 != 0 {
                return Err(format!("unbalanced quotes in <{tag}>"));
            }
            if let Some(name) = tag.strip_prefix('/') {
                let top = stack.pop().ok_or(format!("stray </{name}>"))?;
                if top != name.trim() {
                    return Err(format!("</{name}> closes <{top}>"));
                }
            } else {
                let name = tag
                    .split(|c: char| c.is_whitespace() || c == '/')
                    .next()
                    .unwrap()
                    .to_string();
                seen.push(name.clone());
                if !tag.ends_with('/') {
                    stack.push(name);
                }
            }
        }
        if !stack.is_empty() {
            return Err(format!("unclosed {stack:?}"));
        }
        Ok(seen)
    }

    #[test]
    fn export_is_well_formed_with_the_expected_elements() {
        let hand = Hand::bh4();
        let mut drives = SimOptions::default().drives(&hand);
        drives[1].stiffness_nm_per_rad[1] = 12.5;
        let xml = export(
            &hand,
            Some((
                Object::Sphere {
                    radius_m: 0.035,
                    center_m: [0.0, 0.0, 0.115],
                },
                0.1,
                1.0,
            )),
            &drives,
        );
        let tags = check_well_formed(&xml).unwrap();
        let count = |t: &str| tags.iter().filter(|x| *x == t).count();
        assert_eq!(count("mujoco"), 1);
        assert_eq!(count("joint"), 4 * 4 + 4); // 16 hinges + 4 equalities
        assert_eq!(count("position"), 12);
        assert_eq!(count("freejoint"), 1);
        assert_eq!(count("body"), 1 + 4 * 5 + 1);
        assert_eq!(count("geom"), 1 + 1 + 4 * 4 + 1); // default, palm, fingers, ball
        assert!(xml
            .contains(r#"timestep="0.001" cone="elliptic" impratio="10" noslip_iterations="20""#));
        assert!(xml.contains(r#"gravity="0 0 9.81""#));
        assert!(xml.contains(
            r#"<joint name="thumb_coupling" joint1="thumb_theta4" joint2="thumb_theta3" polycoef="0 0.6666666666666666 0 0 0" solref="0.005 1"/>"#
        ));
        assert!(xml.contains(r#"<position name="index_theta2" joint="index_theta2" kp="12.5""#));
        assert!(xml.contains(r#"<position name="index_theta3" joint="index_theta3" kp="10""#));
        assert!(xml.contains(r#"damping="0.1" armature="0.0001""#));
        assert!(xml.contains(r#"range="-0.47 0.47""#));
        assert!(xml.contains(r#"<geom name="ring_tip" type="sphere" size="0.012""#));
        // The ball's friction governs its contacts (MuJoCo mixes by the larger otherwise).
        assert!(xml.contains(r#"friction="1 0.005 0.0001" priority="1"/>"#));
        // Without a ball: no free body.
        let xml = export(&hand, None, &drives);
        assert!(!check_well_formed(&xml)
            .unwrap()
            .contains(&"freejoint".to_string()));
    }
}
