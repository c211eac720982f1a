//! Every loader of the files users give (hand, task, plan, arm, MJCF) on mutations of the built-in files:
//! a typed error or a valid value, never a panic; and what loads is sane.
//!
//! Mutations: a byte span deleted or duplicated, a number swapped for a hostile one (`1e308`,
//! `-0`, `nan`, `inf`, `-1`, a huge integer, a string), a line deleted, a byte overwritten with
//! a structural character.

use handplan::plan::Plan;
use handplan::planner::{plan_with, PlanOptions};
use handplan::task::{Task, BALL_TASK_TOML};
use handplan::{Hand, HandModel};
use proptest::prelude::*;

const HOSTILE_NUMBERS: [&str; 10] = [
    "1e308",
    "-1e308",
    "-0",
    "nan",
    "inf",
    "-1",
    "0",
    "123456789012345678901234567890",
    "1e-320",
    "\"1\"",
];

/// A mutation of `text`: its kind, where, how long, and which replacement.
fn mutate(text: &str, kind: u8, at: usize, len: usize, pick: usize) -> String {
    let bytes = text.as_bytes();
    let at = at % bytes.len().max(1);
    let end = (at + len).min(bytes.len());
    let mut out: Vec<u8> = Vec::with_capacity(bytes.len() + 64);
    match kind % 5 {
        // Delete a span.
        0 => {
            out.extend_from_slice(&bytes[..at]);
            out.extend_from_slice(&bytes[end..]);
        }
        // Duplicate a span.
        1 => {
            out.extend_from_slice(&bytes[..end]);
            out.extend_from_slice(&bytes[at..end]);
            out.extend_from_slice(&bytes[end..]);
        }
        // Replace the number starting at or after `at` with a hostile one.
        2 => {
            let start = (at..bytes.len())
                .find(|&i| {
                    bytes[i].is_ascii_digit() && (i == 0 || !bytes[i - 1].is_ascii_alphanumeric())
                })
                .unwrap_or(at);
            let stop = (start..bytes.len())
                .find(|&i| !(bytes[i].is_ascii_digit() || b".eE-+".contains(&bytes[i])))
                .unwrap_or(bytes.len());
            out.extend_from_slice(&bytes[..start]);
            out.extend_from_slice(HOSTILE_NUMBERS[pick % HOSTILE_NUMBERS.len()].as_bytes());
            out.extend_from_slice(&bytes[stop..]);
        }
        // Delete a whole line.
        3 => {
            let lines: Vec<&str> = text.lines().collect();
            let k = pick % lines.len().max(1);
            let kept: Vec<&str> = lines
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != k)
                .map(|(_, l)| *l)
                .collect();
            out.extend_from_slice(kept.join("\n").as_bytes());
        }
        // Overwrite a byte with a structural character.
        _ => {
            out.extend_from_slice(bytes);
            if !out.is_empty() {
                out[at] = b"[]{}=\",#\n\0"[pick % 10];
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

fn assert_sane_hand(hand: &Hand) {
    assert!(!hand.fingers.is_empty());
    for m in &hand.fingers {
        let g = m.finger.geometry();
        assert!(g.link_lengths_m.iter().all(|a| a.is_finite() && *a > 0.0));
        assert!(g.coupling.is_finite());
        assert!(m.palm_from_base.translation.is_finite());
        let rest = m.finger.initial_joints();
        assert!(m.finger.forward(&rest).is_finite());
    }
}

fn demo_plan_json() -> String {
    let mut task = Task::ball();
    task.timing.rate_hz = 10.0;
    let plan = plan_with(
        &task,
        &Hand::bh4(),
        &PlanOptions {
            check: None,
            ..Default::default()
        },
    )
    .unwrap();
    serde_json::to_string(&plan).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn mutated_hand_files_load_or_fail_typed(
        kind in 0u8..5, at in 0usize..4000, len in 1usize..40, pick in 0usize..100,
    ) {
        let text = mutate(handplan::hand::BH4_TOML, kind, at, len, pick);
        if let Ok(hand) = Hand::from_toml_str(&text, "mutated.toml") {
            assert_sane_hand(&hand);
            // What loads also goes through the plan file's model and back.
            let model: HandModel = hand.to_model();
            prop_assert!(Hand::from_model(&model, "round trip").is_ok());
        }
    }

    #[test]
    fn mutated_task_files_load_or_fail_typed(
        kind in 0u8..5, at in 0usize..3000, len in 1usize..40, pick in 0usize..100,
    ) {
        let text = mutate(BALL_TASK_TOML, kind, at, len, pick);
        if let Ok(task) = Task::from_toml_str(&text, "mutated.toml") {
            prop_assert!(task.timing.rate_hz.is_finite() && task.timing.rate_hz > 0.0);
            prop_assert!(task.object.size_m() > 0.0 && task.object.center().is_finite());
            // A loaded task plans or fails with a typed error (kinematically, to stay quick).
            let mut quick = task.clone();
            quick.timing.rate_hz = quick.timing.rate_hz.min(20.0);
            let _ = plan_with(&quick, &Hand::bh4(), &PlanOptions { check: None, ..Default::default() });
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn mutated_plan_files_load_or_fail_typed(
        kind in 0u8..5, at in 0usize..200_000, len in 1usize..40, pick in 0usize..100,
    ) {
        thread_local! {
            static GOOD: String = demo_plan_json();
        }
        let text = GOOD.with(|g| mutate(g, kind, at, len, pick));
        if let Ok((plan, hand)) = Plan::from_json_str(&text, "mutated.json") {
            // What loads is consistent: every sample indexes the hand, times increase.
            prop_assert!(plan.samples.iter().all(|s| s.fingers.len() == hand.fingers.len()));
            prop_assert!(plan.samples.windows(2).all(|w| w[0].t < w[1].t));
            assert_sane_hand(&hand);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    /// The arm file: what loads has finite FK, and its IK either solves its own FK or says why.
    #[test]
    fn mutated_arm_files_load_or_fail_typed(
        kind in 0u8..5, at in 0usize..2500, len in 1usize..40, pick in 0usize..100,
    ) {
        let text = mutate(
            include_str!("../../../models/puma560.toml"), kind, at, len, pick,
        );
        if let Ok(arm) = handplan::arm::Arm::from_toml_str(&text, "mutated.toml") {
            let q = [0.1, 0.5, -1.5, 0.2, 0.7, 0.3];
            let pose = arm.forward(&q);
            prop_assert!(pose.translation.is_finite() && pose.rotation.is_finite());
            let _ = arm.inverse(&pose);
        }
    }

    /// MJCF: what loads has finite forward kinematics at any joint vector.
    #[test]
    fn mutated_mjcf_models_load_or_fail_typed(
        kind in 0u8..5, at in 0usize..3000, len in 1usize..40, pick in 0usize..100,
    ) {
        let text = mutate(include_str!("data/mjcf_features.xml"), kind, at, len, pick);
        if let Ok(tree) = handplan::tree::mjcf::from_mjcf_str(&text, "mutated.xml") {
            let mut q = vec![0.3; tree.joints.len()];
            tree.apply_couplings(&mut q);
            let poses = tree.body_poses(&q).unwrap();
            prop_assert!(poses.iter().all(|p| p.translation.is_finite() && p.rotation.is_finite()));
        }
    }

    /// URDF (the BH-4 written out): what loads has finite forward kinematics at any joint vector.
    #[test]
    fn mutated_urdf_models_load_or_fail_typed(
        kind in 0u8..5, at in 0usize..12000, len in 1usize..40, pick in 0usize..100,
    ) {
        let original = handplan::tree::urdf::hand_to_urdf(&Hand::bh4());
        let text = mutate(&original, kind, at, len, pick);
        if let Ok(tree) = handplan::tree::urdf::from_urdf_str(&text, "mutated.urdf") {
            let mut q = vec![0.3; tree.joints.len()];
            tree.apply_couplings(&mut q);
            let poses = tree.body_poses(&q).unwrap();
            prop_assert!(poses.iter().all(|p| p.translation.is_finite() && p.rotation.is_finite()));
        }
    }

    /// Mesh files (the Shadow's forearm collision mesh as OBJ, and as binary STL): what loads
    /// is finite, and its hull, where it has one, is finite too.
    #[test]
    fn mutated_mesh_files_load_or_fail_typed(
        kind in 0u8..5, at in 0usize..27000, len in 1usize..40, pick in 0usize..100,
        binary in any::<bool>(),
    ) {
        let obj = include_str!("../../../examples/hands/shadow_hand/assets/forearm_collision.obj");
        let (bytes, name) = if binary {
            let original = binary_stl_of(obj);
            let at = at % original.len();
            let mut bytes = original.clone();
            // Binary: a span cut, or bytes overwritten with hostile floats (NaN, infinities).
            match kind % 3 {
                0 => {
                    bytes.drain(at..(at + len).min(original.len()));
                }
                1 => {
                    let hostile = [f32::NAN, f32::INFINITY, -1e38, 0.0][pick % 4].to_le_bytes();
                    for (k, b) in bytes.iter_mut().skip(at).take(len).enumerate() {
                        *b = hostile[k % 4];
                    }
                }
                _ => bytes[at] ^= 0xff,
            }
            (bytes, "mutated.stl")
        } else {
            (mutate(obj, kind, at, len, pick).into_bytes(), "mutated.obj")
        };
        if let Ok(points) = handplan::tree::mesh::mesh_vertices(&bytes, name) {
            prop_assert!(points.iter().all(|p| p.is_finite()));
            if let Ok(hull) = handplan::tree::mesh::hull_vertices(&points) {
                prop_assert!(hull.len() >= 4 && hull.iter().all(|p| p.is_finite()));
            }
        }
    }

    /// MJCF with mesh assets (an inline hull, a class's scale): what loads has finite hulls.
    #[test]
    fn mutated_mjcf_meshes_load_or_fail_typed(
        kind in 0u8..5, at in 0usize..700, len in 1usize..40, pick in 0usize..100,
    ) {
        let text = mutate(MESH_MODEL, kind, at, len, pick);
        if let Ok(tree) = handplan::tree::mjcf::from_mjcf_str(&text, "mutated.xml") {
            for geom in &tree.geoms {
                if let handplan::tree::GeomShape::Hull { points_m, .. } = &geom.shape {
                    prop_assert!(points_m.len() >= 4 && points_m.iter().all(|p| p.is_finite()));
                }
            }
        }
    }
}

/// A model with an inline mesh, scaled by its class, and a mesh named by file.
const MESH_MODEL: &str = r#"<mujoco><compiler meshdir="assets"/>
  <default><default class="hand"><mesh scale="0.001 0.001 0.001"/></default></default>
  <asset>
    <mesh name="tet" class="hand" vertex="0 0 0 10 0 0 0 10 0 0 0 10 2 2 2"/>
    <mesh file="pad.obj" scale="1 1 2"/>
  </asset>
  <worldbody><body name="b" pos="0 0 0.1"><joint name="j" axis="0 1 0"/>
    <geom type="mesh" mesh="tet" pos="0 0 0.01"/><geom type="mesh" mesh="pad"/>
  </body></worldbody></mujoco>"#;

/// The OBJ's vertices as a binary STL of triangles of consecutive vertices.
fn binary_stl_of(obj: &str) -> Vec<u8> {
    let vertices: Vec<[f32; 3]> = obj
        .lines()
        .filter_map(|l| l.strip_prefix("v "))
        .map(|l| {
            let v: Vec<f32> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect();
    let triangles: Vec<&[[f32; 3]]> = vertices.chunks_exact(3).collect();
    let mut bytes = vec![0u8; 80];
    bytes.extend((triangles.len() as u32).to_le_bytes());
    for t in triangles {
        bytes.extend([0u8; 12]);
        for v in t {
            for c in v {
                bytes.extend(c.to_le_bytes());
            }
        }
        bytes.extend([0u8; 2]);
    }
    bytes
}
