//! The URDF cross-check: handplan's URDF reader against Pinocchio (`tools/urdf_fk.py`): the
//! link origins of the BH-4 written as URDF, and of the Wonik Allegro hand's own URDF (in
//! `examples/hands`), at random postures.
//!
//! Needs `pip install -r tools/requirements-urdf.txt` (or HANDPLAN_PYTHON set to a python3 with
//! pinocchio). Run: `cargo test -p handplan --test urdf_pinocchio -- --ignored`.

mod common {
    pub mod real_hands;
}

use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};

use common::real_hands::real_hand;
use handplan::tree::urdf::{finger_names, from_urdf_str, hand_to_urdf};
use handplan::tree::KinematicTree;
use handplan::Hand;
use serde_json::{json, Value};

/// `count` postures of the tree's joints, each uniform in its range (in [-1.5, 1.5] rad where it
/// has none), the couplings applied.
fn random_postures(tree: &KinematicTree, count: usize, mut seed: u64) -> Vec<Vec<f64>> {
    (0..count)
        .map(|_| {
            let mut q: Vec<f64> = tree
                .joints
                .iter()
                .map(|joint| {
                    seed ^= seed << 13;
                    seed ^= seed >> 7;
                    seed ^= seed << 17;
                    let u = (seed >> 11) as f64 / (1u64 << 53) as f64;
                    let (lo, hi) = joint.range_rad.map_or((-1.5, 1.5), |r| (r.min, r.max));
                    lo + u * (hi - lo)
                })
                .collect();
            tree.apply_couplings(&mut q);
            q
        })
        .collect()
}

/// The largest distance (m) between where handplan and Pinocchio put the origins of `frames` (link
/// names) of the URDF at `path`, over `count` random postures.
fn worst_difference_from_pinocchio(path: &Path, frames: &[String], count: usize) -> f64 {
    let tree = from_urdf_str(
        &std::fs::read_to_string(path).unwrap(),
        &path.display().to_string(),
    )
    .expect("handplan reads it");
    let postures = random_postures(&tree, count, 11);
    let ours: Vec<Vec<handplan::glam::DVec3>> = postures
        .iter()
        .map(|q| {
            let poses = tree.body_poses(q).unwrap();
            frames
                .iter()
                .map(|f| poses[tree.body(f).unwrap_or_else(|| panic!("no link {f}"))].translation)
                .collect()
        })
        .collect();
    let postures: Vec<Value> = postures
        .iter()
        .map(|q| {
            Value::Object(
                tree.joints
                    .iter()
                    .zip(q)
                    .map(|(j, v)| (j.name.clone(), json!(v)))
                    .collect(),
            )
        })
        .collect();
    let request = json!({ "urdf": path, "frames": frames, "postures": postures });
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tools/urdf_fk.py");
    let python = std::env::var("HANDPLAN_PYTHON").unwrap_or_else(|_| "python3".into());
    let mut child = Command::new(python)
        .arg(script)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run python3");
    child
        .stdin
        .take()
        .unwrap()
        .write_all(request.to_string().as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let theirs: Vec<Vec<[f64; 3]>> = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(theirs.len(), ours.len());
    let mut worst = 0.0f64;
    for (a, b) in ours.iter().zip(&theirs) {
        for (p, t) in a.iter().zip(b) {
            worst = worst.max((*p - handplan::glam::DVec3::from_array(*t)).length());
        }
    }
    worst
}

#[test]
#[ignore = "needs python3 with pinocchio (tools/requirements-urdf.txt)"]
fn pinocchio_places_the_exported_bh4_as_handplan_does() {
    let hand = Hand::bh4();
    let text = hand_to_urdf(&hand);
    let dir = std::env::temp_dir().join(format!("handplan-urdf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bh4.urdf");
    std::fs::write(&path, &text).unwrap();
    let mut frames: Vec<String> = Vec::new();
    for n in finger_names(&hand) {
        for link in ["link2", "link3", "link4", "tip"] {
            frames.push(format!("{n}_{link}"));
        }
    }
    let worst = worst_difference_from_pinocchio(&path, &frames, 100);
    println!("worst link-origin difference over 100 postures: {worst:e} m");
    assert!(worst < 1e-12, "{worst}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The Allegro hand's own URDF (Wonik's, not written here): every link where Pinocchio puts it,
/// over 1,000 postures.
#[test]
#[ignore = "needs python3 with pinocchio (tools/requirements-urdf.txt)"]
fn pinocchio_places_the_allegro_hand_as_handplan_does() {
    let path = real_hand("allegro_hand/urdf/allegro_right_hand.urdf");
    let tree = from_urdf_str(&std::fs::read_to_string(&path).unwrap(), "allegro").unwrap();
    let frames: Vec<String> = tree.bodies.iter().map(|b| b.name.clone()).collect();
    assert!(frames.len() > 16, "{frames:?}");
    let worst = worst_difference_from_pinocchio(&path, &frames, 1000);
    println!("Allegro: worst link-origin difference over 1,000 postures: {worst:e} m");
    assert!(worst < 1e-9, "{worst}");
}

/// The Menagerie's Shadow hand (MJCF, not written here) converted by `KinematicTree::to_urdf`:
/// Pinocchio puts every link of the written URDF where handplan's URDF reader does, over 1,000
/// postures (`tests/mjcf_fk.rs` checks the written URDF against the original and MuJoCo).
#[test]
#[ignore = "needs python3 with pinocchio (tools/requirements-urdf.txt)"]
fn pinocchio_places_the_shadow_hand_written_as_urdf_as_handplan_does() {
    let path = real_hand("shadow_hand/right_hand.xml");
    let tree =
        handplan::tree::mjcf::from_mjcf_str(&std::fs::read_to_string(&path).unwrap(), "shadow")
            .unwrap();
    let dir = std::env::temp_dir().join(format!("handplan-urdf-shadow-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = dir.join("shadow.urdf");
    std::fs::write(&urdf, tree.to_urdf("shadow").unwrap()).unwrap();
    let back = from_urdf_str(&std::fs::read_to_string(&urdf).unwrap(), "shadow.urdf").unwrap();
    let frames: Vec<String> = back.bodies.iter().map(|b| b.name.clone()).collect();
    assert!(frames.len() > tree.bodies.len(), "{frames:?}");
    let worst = worst_difference_from_pinocchio(&urdf, &frames, 1000);
    println!("Shadow as URDF: worst link-origin difference over 1,000 postures: {worst:e} m");
    assert!(worst < 1e-12, "{worst}");
    let _ = std::fs::remove_dir_all(&dir);
}
