//! The hand on an arm from the command line: `plan` of `tasks/pick-place.toml`, the plan file
//! read back by `check`, `view` and `plot`, the joint CSV with the arm's joints, `demo --arm`,
//! and bad arm and world input refused by name with nothing written.

mod common;

use common::{handplan, json_of};

const TASK: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tasks/pick-place.toml");
const PUMA_FILE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/puma560.toml");

fn task_text() -> String {
    std::fs::read_to_string(TASK).unwrap()
}

#[test]
fn a_pick_and_place_plans_checks_and_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let plan = dir.path().join("plan.json");
    let csv = dir.path().join("joints.csv");
    let out = handplan()
        .arg("plan")
        .arg(TASK)
        .arg("-o")
        .arg(&plan)
        .arg("--csv")
        .arg(&csv)
        .assert()
        .success();
    let text = String::from_utf8_lossy(&out.get_output().stdout).into_owned();
    assert!(
        text.contains("arm: puma560 picks the sphere up at (0.450, -0.250, 0.235) m"),
        "{text}"
    );
    assert!(text.contains("world: table"), "{text}");
    for phase in [
        "arm to pre-grasp",
        "lift",
        "carry",
        "lower",
        "unload",
        "retract",
    ] {
        assert!(text.contains(phase), "{phase}: {text}");
    }
    assert!(text.contains("interference: none (clean)"), "{text}");
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    assert_eq!(written["format"], "handplan.plan/3");
    assert_eq!(written["world"][0]["name"], "table");
    assert_eq!(written["arm"]["model"]["name"], "puma560");
    // The CSV: finger joints, then the arm's six.
    let rows = std::fs::read_to_string(&csv).unwrap();
    let header = rows.lines().next().unwrap();
    assert!(header.ends_with(",puma560.q5,puma560.q6"), "{header}");
    assert_eq!(header.split(',').count(), 1 + 16 + 6);
    let first: Vec<&str> = rows.lines().nth(1).unwrap().split(',').collect();
    assert_eq!(first.len(), 1 + 16 + 6);
    // `check` reads it back and checks the whole system again.
    let out = handplan()
        .arg("check")
        .arg(&plan)
        .arg("--json")
        .assert()
        .success();
    let report = json_of(&out.get_output().stdout);
    assert_eq!(report["clean"], true);
    // `view` and `plot` read it.
    let html = dir.path().join("plan.html");
    handplan()
        .arg("view")
        .arg(&plan)
        .arg("-o")
        .arg(&html)
        .assert()
        .success();
    assert!(std::fs::read_to_string(&html)
        .unwrap()
        .contains("handplan.plan/3"));
    let svg = dir.path().join("joints.svg");
    handplan()
        .arg("plot")
        .arg(&plan)
        .arg("-o")
        .arg(&svg)
        .assert()
        .success();
    assert!(std::fs::read_to_string(&svg)
        .unwrap()
        .contains("puma560 (arm)"));
}

/// An obstacle the arm carries the ball into: a named interference, exit 1, no plan written.
#[test]
fn a_wall_across_the_carry_is_refused_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let task = dir.path().join("walled.toml");
    let wall = "\n[[world.boxes]]\nname = \"wall\"\ncenter_m = [0.45, -0.02, 0.33]\nsize_m = [0.3, 0.02, 0.08]\n";
    std::fs::write(&task, format!("{}{wall}", task_text())).unwrap();
    let plan = dir.path().join("plan.json");
    let out = handplan()
        .arg("plan")
        .arg(&task)
        .arg("-o")
        .arg(&plan)
        .arg("--json")
        .assert()
        .code(1);
    let v = json_of(&out.get_output().stdout);
    assert_eq!(v["error"]["kind"], "interference");
    assert!(
        v["error"]["message"].as_str().unwrap().contains("wall"),
        "{v}"
    );
    assert!(!plan.exists());
}

/// Bad arm and world input: each error names its field, exit 1, nothing written.
#[test]
fn bad_arm_and_world_input_is_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let text = task_text();
    // An arm file beside the task, with a broken DH table.
    let broken_arm = dir.path().join("arm.toml");
    let puma = std::fs::read_to_string(PUMA_FILE).unwrap();
    std::fs::write(&broken_arm, puma.replacen("d_m = 0.4318", "d_m = nan", 1)).unwrap();
    let cases = [
        (
            text.replace(
                "pick_m = [0.45, -0.25, 0.235]",
                "pick_m = [0.45, -0.25, 0.3]",
            ),
            "arm.pick_m",
        ),
        (
            text.replace(
                "place_m = [0.45, 0.2, 0.235]",
                "place_m = [3.0, 0.0, 0.235]",
            ),
            "place",
        ),
        (
            text.replace("center_m = [0.5, 0.0, 0.1]", "center_m = [0.0, 0.0, 0.1]"),
            "pedestal",
        ),
        (
            text.replace("model = \"puma560\"", "model = \"arm.toml\""),
            "joints[3].d_m",
        ),
        (
            text.replace("model = \"puma560\"", "model = \"kuka\""),
            "kuka",
        ),
    ];
    for (bad, needle) in cases {
        let task = dir.path().join("task.toml");
        std::fs::write(&task, bad).unwrap();
        let plan = dir.path().join("plan.json");
        let out = handplan()
            .arg("plan")
            .arg(&task)
            .arg("-o")
            .arg(&plan)
            .assert()
            .code(1);
        let stderr = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
        assert!(stderr.contains(needle), "{needle}: {stderr}");
        assert!(!plan.exists(), "{needle}: a plan was written");
    }
}

/// `demo --arm`: plans, checks and simulates the pick-and-place; the ball is held and put down.
#[test]
fn demo_arm_picks_turns_and_places_the_ball() {
    let dir = tempfile::tempdir().unwrap();
    let out = handplan()
        .args(["demo", "--arm", "--out"])
        .arg(dir.path())
        .assert()
        .success();
    let text = String::from_utf8_lossy(&out.get_output().stdout).into_owned();
    assert!(text.contains("physics: HELD"), "{text}");
    assert!(text.contains("from the place point"), "{text}");
    for file in ["plan.json", "plan.html", "joints.csv", "joints.svg"] {
        assert!(dir.path().join(file).exists(), "{file}");
    }
}

/// A carry that runs the wrist through its singularity (palm down, the forearm comes to point
/// straight down, q5 = 0, about 0.34 m from the waist axis at the lift's height), and one that runs
/// the wrist centre over the base (the shoulder singularity): every yaw and configuration is
/// refused, and the error says which line, how far along and which singularity.
#[test]
fn a_carry_through_a_singularity_is_refused_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let wrist = task_text()
        .replace(
            "pick_m = [0.45, -0.25, 0.235]",
            "pick_m = [0.6, 0.0, 0.235]",
        )
        .replace(
            "place_m = [0.45, 0.2, 0.235]",
            "place_m = [0.2, 0.0, 0.235]",
        )
        .replace(
            "center_m = [0.5, 0.0, 0.1]\nsize_m = [0.4, 0.9, 0.2]",
            "center_m = [0.45, 0.0, 0.1]\nsize_m = [0.7, 0.9, 0.2]",
        );
    let shoulder = task_text()
        .replace("pick_m = [0.45, -0.25, 0.235]", "pick_m = [0.2, 0.2, 0.0]")
        .replace("place_m = [0.45, 0.2, 0.235]", "place_m = [-0.2, -0.2, 0.0]")
        .replace(
            "name = \"table\"\ncenter_m = [0.5, 0.0, 0.1]\nsize_m = [0.4, 0.9, 0.2]",
            "name = \"near\"\ncenter_m = [0.2, 0.2, -0.135]\nsize_m = [0.1, 0.1, 0.2]\n\n\
             [[world.boxes]]\nname = \"far\"\ncenter_m = [-0.2, -0.2, -0.135]\nsize_m = [0.1, 0.1, 0.2]",
        );
    assert!(wrist.contains("[0.7, 0.9, 0.2]") && shoulder.contains("name = \"far\""));
    for (text, singularity) in [
        (wrist, "wrist singularity"),
        (shoulder, "shoulder singularity"),
    ] {
        let task = dir.path().join("across.toml");
        std::fs::write(&task, text).unwrap();
        let plan = dir.path().join("plan.json");
        let out = handplan()
            .arg("plan")
            .arg(&task)
            .arg("-o")
            .arg(&plan)
            .arg("--json")
            .assert()
            .code(1);
        let v = json_of(&out.get_output().stdout);
        assert_eq!(v["error"]["kind"], "arm_path_blocked", "{v}");
        let message = v["error"]["message"].as_str().unwrap();
        assert!(
            message.contains("carry")
                && message.contains(singularity)
                && message.contains("% of the way"),
            "{singularity}: {message}"
        );
        assert!(!plan.exists());
    }
}
