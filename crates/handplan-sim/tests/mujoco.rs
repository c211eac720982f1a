//! The MuJoCo cross-check: export the demo plan and model, run tools/mujoco_replay.py, compare.
//!
//! Needs `pip install -r tools/requirements-mujoco.txt` (python3 with mujoco, numpy; or set
//! HANDPLAN_PYTHON to that interpreter). Run: `cargo test --release -p handplan-sim --test mujoco
//! -- --ignored --nocapture`.

use std::process::Command;

use handplan::object::Object;
use handplan::{plan::plan, task::Task, Hand};
use handplan_sim::{mjcf, simulate, SimOptions};

#[test]
#[ignore = "needs python3 with the mujoco package (tools/requirements-mujoco.txt)"]
fn mujoco_replay_runs_and_agrees_on_the_grip() {
    let hand = Hand::bh4();
    let plan = plan(&Task::ball(), &hand).unwrap();
    let o = SimOptions {
        until_phase: "operate".into(),
        keep_series: false,
        ..Default::default()
    };
    let Object::Sphere { radius_m, center_m } = plan.object;
    let dir = std::env::temp_dir().join(format!("handplan-sim-mujoco-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let plan_path = dir.join("plan.json");
    let model_path = dir.join("model.xml");
    std::fs::write(&plan_path, serde_json::to_string(&plan).unwrap()).unwrap();
    let xml = mjcf::export(
        &hand,
        Some((radius_m, center_m, o.ball_mass_kg, o.ball_friction)),
        o.stiffness_nm_per_rad,
        o.damping_nms_per_rad,
    );
    std::fs::write(&model_path, xml).unwrap();
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tools/mujoco_replay.py");
    let python = std::env::var("HANDPLAN_PYTHON").unwrap_or_else(|_| "python3".into());
    let out = Command::new(python)
        .arg(script)
        .arg(&model_path)
        .arg(&plan_path)
        .output()
        .expect("run python3");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mj: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rapier = simulate(&plan, &hand, &o).unwrap();
    println!("mujoco: {}", serde_json::to_string_pretty(&mj).unwrap());
    println!("rapier: {}", rapier.verdict);
    // Grip: per grasping finger, operate normal force within 30% (measured: 1-13%).
    let mj_op = mj["forces"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["phase"] == "operate")
        .unwrap();
    let rapier_op = rapier.forces.iter().find(|p| p.phase == "operate").unwrap();
    for (m, r) in mj_op["fingers"]
        .as_array()
        .unwrap()
        .iter()
        .zip(&rapier_op.fingers)
    {
        let mn = m["normal_n"].as_f64().unwrap();
        let rel = (mn - r.normal_n).abs() / r.normal_n.max(1e-9);
        println!(
            "{}: mujoco {mn:.3} N, rapier {:.3} N ({:.0}%)",
            r.finger,
            r.normal_n,
            rel * 100.0
        );
        assert!(rel <= 0.3, "{}: {rel}", r.finger);
    }
    // Not asserted (they disagree, see the report): the final position error, mujoco ~14 mm vs
    // rapier ~4 mm.
    let _ = std::fs::remove_dir_all(&dir);
}
