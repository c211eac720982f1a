//! `check`, `simulate` and `export`, end to end.

mod common;

use common::*;
use serde_json::Value;

fn ball_task() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tasks/ball.toml"
    ))
    .unwrap()
}

#[test]
fn plan_carries_checks_and_check_agrees() {
    let dir = tempfile::tempdir().unwrap();
    let task = dir.path().join("t.toml");
    std::fs::write(&task, ball_task()).unwrap();
    let plan = dir.path().join("plan.json");
    let out = handplan()
        .arg("plan")
        .arg(&task)
        .arg("-o")
        .arg(&plan)
        .assert()
        .success();
    assert!(
        String::from_utf8_lossy(&out.get_output().stdout).contains("interference: none (clean)")
    );
    let value: Value = serde_json::from_slice(&std::fs::read(&plan).unwrap()).unwrap();
    let checks = &value["checks"];
    assert_eq!(checks["clean"], true);
    assert!(checks["min_clearance_m"].as_f64().unwrap() > 0.0);
    assert!(checks["pairs"]
        .as_array()
        .unwrap()
        .iter()
        .all(|p| p["a"].is_string() && p["phase"].is_string()));
    assert!(checks["interference"].as_array().unwrap().is_empty());

    let out = handplan()
        .arg("check")
        .arg(&plan)
        .arg("--json")
        .assert()
        .success();
    let report: Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    assert_eq!(report["clean"], true);
    // The same to rounding: the plan file holds the finger bases as matrices, the built-in hand
    // as quaternions, and the two differ in the last bit.
    let (read_back, in_process) = (
        report["min_clearance_m"].as_f64().unwrap(),
        checks["min_clearance_m"].as_f64().unwrap(),
    );
    assert!(
        (read_back - in_process).abs() < 1e-12,
        "{read_back} vs {in_process}"
    );
    let out = handplan().arg("check").arg(&plan).assert().success();
    assert!(String::from_utf8_lossy(&out.get_output().stdout).contains("min dist (m)"));

    // --no-check leaves the section out.
    let bare = dir.path().join("bare.json");
    handplan()
        .arg("plan")
        .arg(&task)
        .arg("-o")
        .arg(&bare)
        .arg("--no-check")
        .assert()
        .success();
    let value: Value = serde_json::from_slice(&std::fs::read(&bare).unwrap()).unwrap();
    assert!(value.get("checks").is_none());
}

#[test]
fn an_interfering_plan_fails_the_check_with_exit_3() {
    let dir = tempfile::tempdir().unwrap();
    let task = dir.path().join("t.toml");
    // Fingertips meet around an 11 mm ball; planned unchecked, then checked.
    std::fs::write(
        &task,
        ball_task().replace("radius_m = 0.035", "radius_m = 0.011"),
    )
    .unwrap();
    let plan = dir.path().join("plan.json");
    handplan()
        .arg("plan")
        .arg(&task)
        .arg("-o")
        .arg(&plan)
        .arg("--no-check")
        .assert()
        .success();
    let out = handplan()
        .arg("check")
        .arg(&plan)
        .arg("--json")
        .assert()
        .code(3);
    let report: Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    assert_eq!(report["clean"], false);
    let first = &report["interference"][0];
    assert!(
        first["depth_m"].as_f64().unwrap() > 0.0 && first["t"].is_f64(),
        "{first}"
    );
    // With the check on, planning the same task fails and writes nothing.
    let checked = dir.path().join("checked.json");
    let out = handplan()
        .arg("plan")
        .arg(&task)
        .arg("-o")
        .arg(&checked)
        .assert()
        .failure();
    assert!(String::from_utf8_lossy(&out.get_output().stderr).contains("interfere"));
    assert!(!checked.exists());
}

#[test]
fn simulate_reports_a_verdict_and_can_update_the_plan() {
    let dir = tempfile::tempdir().unwrap();
    let demo = dir.path().join("demo");
    handplan()
        .arg("demo")
        .arg("--out")
        .arg(&demo)
        .assert()
        .success();
    let plan = demo.join("plan.json");
    // The demo is held: exit 0.
    let out = handplan()
        .arg("simulate")
        .arg("--plan")
        .arg(&plan)
        .arg("--json")
        .arg("--update-plan")
        .assert()
        .success();
    let output = out.get_output();
    let report: Value = serde_json::from_slice(&output.stdout).unwrap();
    assert!(report["held"].as_bool().unwrap());
    assert!(report["final_position_error_mm"].as_f64().unwrap() < 3.0);
    assert!(report["verdict"].as_str().unwrap().len() > 10);
    assert!(report["interference"].as_array().unwrap().is_empty());
    let updated: Value = serde_json::from_slice(&std::fs::read(&plan).unwrap()).unwrap();
    assert_eq!(updated["checks"]["physics"]["verdict"], report["verdict"]);
    // With ball-pose feedback its one stroke is rolled from the measured ball, and still held.
    let out = handplan()
        .args(["simulate", "--feedback", "--json", "--plan"])
        .arg(&plan)
        .assert()
        .success();
    let fed: Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    assert!(fed["held"].as_bool().unwrap(), "{fed}");
    assert_eq!(fed["feedback_strokes"], 1);
    assert!(fed["verdict"]
        .as_str()
        .unwrap()
        .contains("ball-pose feedback: 1 stroke(s)"));
    assert_eq!(report["feedback_strokes"], 0);
    // The updated plan plots, with the simulated contact forces as a third figure.
    let figure = dir.path().join("figure.svg");
    handplan()
        .arg("plot")
        .arg(&plan)
        .arg("-o")
        .arg(&figure)
        .assert()
        .success();
    let forces = std::fs::read_to_string(dir.path().join("figure-forces.svg")).unwrap();
    assert!(forces.contains("thumb") && forces.contains("force"));

    // Held with the palm sideways too; not with almost no friction, nor without a grip.
    handplan()
        .args(["simulate", "--palm", "sideways", "--plan"])
        .arg(&plan)
        .assert()
        .success();
    for weak in [["--friction", "0.05"], ["--grip", "0"]] {
        let out = handplan()
            .arg("simulate")
            .args(weak)
            .arg("--plan")
            .arg(&plan)
            .assert()
            .code(3);
        assert!(String::from_utf8_lossy(&out.get_output().stdout).contains("NOT HELD"));
    }
    // A negative grip is refused, naming the option.
    let out = handplan()
        .args(["simulate", "--grip", "-1", "--plan"])
        .arg(&plan)
        .assert()
        .failure();
    let stderr = String::from_utf8_lossy(&out.get_output().stderr);
    assert!(
        stderr.contains("--grip") && stderr.contains("-1"),
        "{stderr}"
    );
}

/// The task's physics setup reaches the simulation: with friction 0.2 the grip (4 x 1 N) cannot
/// carry the weight with the palm down (the ball falls), while with the palm sideways (gravity
/// in the contact plane, taken by the normal forces) it stays in the hand but slips off its
/// planned pose (held means done: not held); a flag overrides the task.
#[test]
fn simulate_uses_the_tasks_material_and_palm_pose() {
    let dir = tempfile::tempdir().unwrap();
    let text = ball_task().replacen("friction = 1.0", "friction = 0.2", 1);
    assert!(text.contains("friction = 0.2"));
    let down = dir.path().join("down.toml");
    std::fs::write(&down, &text).unwrap();
    let out = handplan().arg("simulate").arg(&down).assert().code(3);
    let verdict = String::from_utf8_lossy(&out.get_output().stdout).into_owned();
    assert!(
        verdict.contains("NOT HELD") && verdict.contains("fell"),
        "{verdict}"
    );
    let sideways = dir.path().join("sideways.toml");
    let turned = text.replace(
        "palm_rpy_deg = [180.0, 0.0, 0.0]",
        "palm_rpy_deg = [0.0, 90.0, 0.0]",
    );
    assert_ne!(turned, text);
    std::fs::write(&sideways, turned).unwrap();
    let out = handplan().arg("simulate").arg(&sideways).assert().code(3);
    let verdict = String::from_utf8_lossy(&out.get_output().stdout).into_owned();
    assert!(
        !verdict.contains("fell") && verdict.contains("planned orientation"),
        "{verdict}"
    );
    handplan()
        .arg("simulate")
        .arg(&down)
        .args(["--friction", "1.0"])
        .assert()
        .success();
}

#[test]
fn export_mjcf_writes_a_model_with_the_coupling() {
    let dir = tempfile::tempdir().unwrap();
    let task = dir.path().join("t.toml");
    std::fs::write(&task, ball_task()).unwrap();
    let model = dir.path().join("model.xml");
    handplan()
        .args(["export", "--format", "mjcf", "--task"])
        .arg(&task)
        .arg("-o")
        .arg(&model)
        .assert()
        .success();
    let xml = std::fs::read_to_string(&model).unwrap();
    assert!(xml.starts_with("<mujoco"));
    assert_eq!(xml.matches("<equality>").count(), 1);
    assert_eq!(xml.matches("polycoef=").count(), 4);
    assert!(xml.contains("cone=\"elliptic\"") && xml.contains("impratio=\"10\""));
    assert!(xml.contains("freejoint") || xml.contains("<joint type=\"free\""));
    // URDF: the hand alone, the coupling as a mimic per finger.
    let urdf = dir.path().join("hand.urdf");
    handplan()
        .args(["export", "--format", "urdf", "-o"])
        .arg(&urdf)
        .assert()
        .success();
    let text = std::fs::read_to_string(&urdf).unwrap();
    assert!(text.contains("<robot") && !text.contains("ball"));
    assert_eq!(text.matches("<mimic").count(), 4);
    let bad = handplan()
        .args(["export", "--format", "sdf", "-o"])
        .arg(&model)
        .assert()
        .failure();
    let stderr = String::from_utf8_lossy(&bad.get_output().stderr).into_owned();
    assert!(
        stderr.contains("mjcf") && stderr.contains("urdf"),
        "{stderr}"
    );
}

#[test]
fn inconsistent_plan_files_are_refused_without_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let demo = dir.path().join("demo");
    handplan()
        .arg("demo")
        .arg("--out")
        .arg(&demo)
        .assert()
        .success();
    let mut plan: Value =
        serde_json::from_slice(&std::fs::read(demo.join("plan.json")).unwrap()).unwrap();
    plan["samples"][3]["fingers"].as_array_mut().unwrap().pop();
    let broken = dir.path().join("broken.json");
    std::fs::write(&broken, plan.to_string()).unwrap();
    for command in [vec!["check"], vec!["simulate", "--plan"]] {
        let out = handplan().args(&command).arg(&broken).assert().code(1);
        let stderr = String::from_utf8_lossy(&out.get_output().stderr);
        assert!(
            stderr.contains("`samples[3].fingers`: has 3 fingers for a hand of 4"),
            "{stderr}"
        );
    }
}
