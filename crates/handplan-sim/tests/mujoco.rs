//! The MuJoCo cross-check: export the demo plan and model, run tools/mujoco_replay.py, compare.
//!
//! Needs `pip install -r tools/requirements-mujoco.txt` (python3 with mujoco, numpy; or set
//! HANDPLAN_PYTHON to that interpreter). Run: `cargo test --release -p handplan-sim --test mujoco
//! -- --ignored --nocapture`.

#[path = "../../handplan/tests/common/python.rs"]
mod python;
use python::run_tool;

use std::path::Path;

use handplan::motion::ContactModel;
use handplan::plan::Plan;
use handplan::{planner::plan, task::Task, Hand};
use handplan_sim::{mjcf, simulate, SimOptions, SimReport};
use serde_json::Value;

fn options(friction: f64) -> SimOptions {
    SimOptions {
        until_phase: "operate".into(),
        keep_series: false,
        ball_friction: friction,
        ..Default::default()
    }
}

/// MuJoCo's report of `plan` (and rapier's) with the ball's friction `friction`, through files
/// in `dir`.
fn both_engines(
    hand: &Hand,
    plan: &Plan,
    friction: f64,
    dir: &Path,
    name: &str,
) -> (Value, SimReport) {
    let o = options(friction);
    let plan_path = dir.join(format!("{name}.json"));
    let model_path = dir.join("model.xml");
    std::fs::write(&plan_path, serde_json::to_string(plan).unwrap()).unwrap();
    let xml = mjcf::export(
        hand,
        Some((plan.object, o.ball_mass_kg, o.ball_friction)),
        &o.drives(hand),
    );
    std::fs::write(&model_path, xml).unwrap();
    let mj = run_tool(
        "mujoco_replay.py",
        [
            model_path.as_os_str(),
            plan_path.as_os_str(),
            "--grip-force".as_ref(),
            o.grip_force_n.to_string().as_ref(),
        ],
    );
    let rapier = simulate(plan, hand, &o).unwrap();
    println!(
        "[{name}] mujoco: held {} final {:.2} mm rotation {:.2} deg; rapier: {}",
        mj["held"], mj["final_position_error_mm"], mj["rotation"]["achieved_deg"], rapier.verdict
    );
    (mj, rapier)
}

/// The engines agree on the outcome, the pose (1 mm, 1 deg) and the grip (30% per finger).
fn assert_agree(name: &str, mj: &Value, rapier: &SimReport) {
    assert_eq!(mj["held"].as_bool(), Some(rapier.held), "[{name}] held");
    let position = mj["final_position_error_mm"].as_f64().unwrap();
    assert!(
        (position - rapier.final_position_error_mm).abs() <= 1.0,
        "[{name}] final position error: mujoco {position} mm, rapier {} mm",
        rapier.final_position_error_mm
    );
    let turned = mj["rotation"]["achieved_deg"].as_f64().unwrap();
    let rapier_turned = rapier.rotation.as_ref().unwrap().achieved_deg;
    assert!(
        (turned - rapier_turned).abs() <= 1.0,
        "[{name}] rotation: mujoco {turned} deg, rapier {rapier_turned} deg"
    );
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
            "[{name}] {}: mujoco {mn:.3} N, rapier {:.3} N ({:.0}%)",
            r.finger,
            r.normal_n,
            rel * 100.0
        );
        assert!(rel <= 0.3, "[{name}] {}: {rel}", r.finger);
    }
}

#[test]
#[ignore = "needs python3 with the mujoco package (tools/requirements-mujoco.txt)"]
fn mujoco_replay_agrees_with_rapier() {
    let hand = Hand::bh4();
    let dir = std::env::temp_dir().join(format!("handplan-sim-mujoco-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();

    // The demo (rolling contacts): both engines hold the ball and turn it as commanded.
    let rolling = plan(&Task::ball(), &hand).unwrap();
    let (mj, rapier) = both_engines(&hand, &rolling, 1.0, &dir, "rolling");
    assert!(rapier.held, "{}", rapier.verdict);
    assert_agree("rolling", &mj, &rapier);
    let commanded = rapier.rotation.as_ref().unwrap().commanded_deg;
    assert!((mj["rotation"]["achieved_deg"].as_f64().unwrap() - commanded).abs() < 0.5);

    // The paper's fixed contacts: both engines turn the ball too far, by the same amount.
    let mut task = Task::ball();
    task.contact = ContactModel::Fixed;
    let fixed = plan(&task, &hand).unwrap();
    let (mj, rapier) = both_engines(&hand, &fixed, 1.0, &dir, "fixed");
    assert_agree("fixed", &mj, &rapier);
    assert!(mj["rotation"]["achieved_deg"].as_f64().unwrap() > commanded + 2.0);

    // The negative control: friction 0.05 drops the ball in both.
    let (mj, rapier) = both_engines(&hand, &rolling, 0.05, &dir, "slippery");
    assert!(!rapier.held, "{}", rapier.verdict);
    assert_eq!(mj["held"].as_bool(), Some(false), "{mj}");
    let failures = mj["held_failures"].to_string();
    assert!(failures.contains("fell"), "{failures}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// MuJoCo's and rapier's reports of the plan of a task file (the task's own physics: palm pose,
/// ball), with the hand exported under the task's gravity.
fn both_engines_for_task(name: &str, dir: &Path) -> (Value, SimReport) {
    let path = format!("{}/../../tasks/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let task = Task::from_toml_str(&std::fs::read_to_string(&path).unwrap(), &path).unwrap();
    let hand = Hand::bh4();
    let plan = plan(&task, &hand).unwrap();
    let o = SimOptions::for_plan(&plan);
    let palm_from_world = handplan::hand::pose_from_row_major(&o.world_from_palm)
        .unwrap()
        .inverse();
    let gravity = palm_from_world.transform_vector(handplan::glam::DVec3::new(0.0, 0.0, -9.81));
    let xml = mjcf::export_with_gravity(
        &hand,
        Some((plan.object, o.ball_mass_kg, o.ball_friction)),
        &o.drives(&hand),
        gravity.to_array(),
    );
    let (plan_path, model_path) = (
        dir.join(format!("{name}.json")),
        dir.join(format!("{name}.xml")),
    );
    std::fs::write(&plan_path, serde_json::to_string(&plan).unwrap()).unwrap();
    std::fs::write(&model_path, xml).unwrap();
    let mj = run_tool("mujoco_replay.py", [&model_path, &plan_path]);
    let rapier = simulate(&plan, &hand, &o).unwrap();
    println!(
        "[{name}] mujoco: held {} final {:.2} mm {:.2} deg; rapier: {}",
        mj["held"], mj["final_position_error_mm"], mj["final_rotation_error_deg"], rapier.verdict
    );
    (mj, rapier)
}

/// The turning demos, palm up: 90 deg about the palm normal in one stroke and 90 deg about its
/// x axis in a gait are held by both engines, which end within 2 deg of each other; the half
/// turn's gait is called not held by both (each ends several
/// degrees off the commanded orientation: rapier 13 deg, MuJoCo 4 deg, not within 2 deg).
#[test]
#[ignore = "needs python3 with the mujoco package (tools/requirements-mujoco.txt)"]
fn mujoco_agrees_on_the_turning_demos() {
    let dir = std::env::temp_dir().join(format!("handplan-sim-mujoco-turn-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for held in ["ball-turn-90", "ball-turn-90-x"] {
        let (mj, rapier) = both_engines_for_task(held, &dir);
        assert!(rapier.held, "{held}: {}", rapier.verdict);
        assert_eq!(mj["held"].as_bool(), Some(true), "{held}: {mj}");
        let mj_deg = mj["final_rotation_error_deg"].as_f64().unwrap();
        assert!(
            (mj_deg - rapier.final_rotation_error_deg).abs() <= 2.0,
            "{held}"
        );
    }

    let (mj, rapier) = both_engines_for_task("ball-turn", &dir);
    assert_eq!(mj["held"].as_bool(), Some(rapier.held), "{mj}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The box and the cylinder demos (palm down, the semi-balls rolling on their faces while they
/// are lifted and shifted): both engines hold them and end within 1 mm of the planned pose and
/// within 1 mm of each other.
#[test]
#[ignore = "needs python3 with the mujoco package (tools/requirements-mujoco.txt)"]
fn mujoco_agrees_on_the_box_and_the_cylinder() {
    let dir =
        std::env::temp_dir().join(format!("handplan-sim-mujoco-shapes-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for name in ["box", "cylinder"] {
        let (mj, rapier) = both_engines_for_task(name, &dir);
        assert!(rapier.held, "{name}: {}", rapier.verdict);
        assert_eq!(mj["held"].as_bool(), Some(true), "{name}: {mj}");
        let mj_mm = mj["final_position_error_mm"].as_f64().unwrap();
        assert!(mj_mm < 1.0, "{name}: mujoco ends {mj_mm} mm off");
        assert!(
            (mj_mm - rapier.final_position_error_mm).abs() <= 1.0,
            "{name}: mujoco {mj_mm} mm, rapier {} mm",
            rapier.final_position_error_mm
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The hand on the arm (`tasks/pick-place.toml`): both engines, in the palm's frame (the table a
/// kinematic body in rapier, a mocap body in MuJoCo, gravity less the palm's acceleration),
/// agree that the ball is held through the carry and put down, within 2 mm of each other and of
/// the place point, and on the turn in the hand to 2 deg.
#[test]
#[ignore = "needs python3 with the mujoco package (tools/requirements-mujoco.txt)"]
fn mujoco_agrees_on_the_pick_and_place() {
    let dir = std::env::temp_dir().join(format!("handplan-sim-mujoco-arm-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let hand = Hand::bh4();
    let plan = handplan::planner::arm::plan_on_arm(
        &Task::pick_place(),
        &hand,
        &handplan::arm::Arm::puma560(),
        &handplan::planner::PlanOptions::default(),
    )
    .unwrap();
    let o = SimOptions::for_plan(&plan);
    let plan_path = dir.join("pick-place.json");
    let model_path = dir.join("pick-place.xml");
    std::fs::write(&plan_path, serde_json::to_string(&plan).unwrap()).unwrap();
    let xml = mjcf::export_with_world(
        &hand,
        Some((plan.object, o.ball_mass_kg, o.ball_friction)),
        &o.drives(&hand),
        [0.0, 0.0, 9.81],
        &plan.world,
    );
    std::fs::write(&model_path, xml).unwrap();
    let mj = run_tool(
        "mujoco_replay.py",
        [
            model_path.as_os_str(),
            plan_path.as_os_str(),
            "--until".as_ref(),
            "return".as_ref(),
            "--grip-force".as_ref(),
            o.grip_force_n.to_string().as_ref(),
        ],
    );
    let rapier = simulate(&plan, &hand, &o).unwrap();
    println!(
        "mujoco: held {} placed {} mm, failures {}; rapier: {}",
        mj["held"], mj["placement_error_mm"], mj["held_failures"], rapier.verdict
    );
    assert_eq!(mj["held"].as_bool(), Some(rapier.held), "held");
    assert!(rapier.held, "{}", rapier.verdict);
    let mj_placed = mj["placement_error_mm"].as_f64().unwrap();
    let placed = rapier.placement_error_mm.unwrap();
    assert!(
        mj_placed < 2.0 && (mj_placed - placed).abs() < 2.0,
        "{mj_placed} vs {placed}"
    );
    let turned = mj["rotation"]["achieved_deg"].as_f64().unwrap();
    let rapier_turned = rapier.rotation.as_ref().unwrap().achieved_deg;
    assert!(
        (turned - rapier_turned).abs() <= 2.0,
        "{turned} vs {rapier_turned}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
