//! The URDF cross-check: the BH-4 written as URDF, its links placed by handplan's URDF reader and
//! by Pinocchio (`tools/urdf_fk.py`) at random postures, agree to 1e-12 m.
//!
//! Needs `pip install -r tools/requirements-urdf.txt` (or HANDPLAN_PYTHON set to a python3 with
//! pinocchio). Run: `cargo test -p handplan --test urdf_pinocchio -- --ignored`.

use std::io::Write;
use std::process::{Command, Stdio};

use handplan::tree::urdf::{finger_names, from_urdf_str, hand_to_urdf};
use handplan::Hand;
use serde_json::{json, Value};

#[test]
#[ignore = "needs python3 with pinocchio (tools/requirements-urdf.txt)"]
fn pinocchio_places_the_exported_bh4_as_handplan_does() {
    let hand = Hand::bh4();
    let text = hand_to_urdf(&hand);
    let tree = from_urdf_str(&text, "bh4.urdf").unwrap();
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
    let mut seed = 11u64;
    let mut postures = Vec::new();
    let mut ours = Vec::new();
    for _ in 0..100 {
        let mut q: Vec<f64> = (0..tree.joints.len())
            .map(|_| {
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                (seed >> 11) as f64 / (1u64 << 53) as f64 * 3.0 - 1.5
            })
            .collect();
        tree.apply_couplings(&mut q);
        let poses = tree.body_poses(&q).unwrap();
        ours.push(
            frames
                .iter()
                .map(|f| poses[tree.body(f).unwrap()].translation)
                .collect::<Vec<_>>(),
        );
        let posture: serde_json::Map<String, Value> = tree
            .joints
            .iter()
            .zip(&q)
            .map(|(j, v)| (j.name.clone(), json!(v)))
            .collect();
        postures.push(Value::Object(posture));
    }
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
    let mut worst = 0.0f64;
    for (a, b) in ours.iter().zip(&theirs) {
        for (p, t) in a.iter().zip(b) {
            worst = worst.max((*p - handplan::glam::DVec3::from_array(*t)).length());
        }
    }
    println!("worst link-origin difference over 100 postures: {worst:e} m");
    assert!(worst < 1e-12, "{worst}");
    let _ = std::fs::remove_dir_all(&dir);
}
