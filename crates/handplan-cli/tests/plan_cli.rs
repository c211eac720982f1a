//! `plan`, `demo`, `view` and `plot`, end to end.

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
fn plan_writes_a_versioned_plan_and_a_csv() {
    let dir = tempfile::tempdir().unwrap();
    let task = dir.path().join("ball.toml");
    std::fs::write(&task, ball_task()).unwrap();
    let (plan, csv) = (dir.path().join("plan.json"), dir.path().join("joints.csv"));
    let out = handplan()
        .arg("plan")
        .arg(&task)
        .arg("-o")
        .arg(&plan)
        .arg("--csv")
        .arg(&csv)
        .assert()
        .success();
    let stdout = String::from_utf8_lossy(&out.get_output().stdout);
    for phase in ["approach", "grasp", "operate", "return"] {
        assert!(stdout.contains(phase), "{stdout}");
    }
    assert!(stdout.contains("precision sphere") && stdout.contains("plan.json"));
    assert!(stdout.contains("(contacts rolling)"), "{stdout}");
    let value: Value = serde_json::from_slice(&std::fs::read(&plan).unwrap()).unwrap();
    assert_eq!(value["operation"]["contact"], "rolling");
    assert_eq!(value["physics"]["object_mass_kg"], 0.1);
    assert_eq!(value["format"], "handplan.plan/2");
    assert_eq!(value["rate_hz"], 100.0);
    let samples = value["samples"].as_array().unwrap();
    let times: Vec<f64> = samples.iter().map(|s| s["t"].as_f64().unwrap()).collect();
    assert!(times.windows(2).all(|w| (w[1] - w[0] - 0.01).abs() < 1e-9));
    assert_eq!(samples[0]["fingers"].as_array().unwrap().len(), 4);
    assert_eq!(samples[0]["object_pose"].as_array().unwrap().len(), 4);
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    assert!(
        header.starts_with("t,thumb.theta1,thumb.theta2,thumb.theta3,thumb.theta4,index.theta1")
    );
    assert_eq!(header.split(',').count(), 17);
    assert_eq!(lines.count(), samples.len());
}

#[test]
fn a_hand_file_next_to_the_task_is_used() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("myhand.toml"),
        handplan::hand::BH4_TOML.replace("name = \"bh4\"", "name = \"copy\""),
    )
    .unwrap();
    let task = dir.path().join("t.toml");
    std::fs::write(
        &task,
        ball_task().replace("hand = \"bh4\"", "hand = \"myhand.toml\""),
    )
    .unwrap();
    let plan = dir.path().join("p.json");
    handplan()
        .arg("plan")
        .arg(&task)
        .arg("-o")
        .arg(&plan)
        .assert()
        .success();
    let value: Value = serde_json::from_slice(&std::fs::read(&plan).unwrap()).unwrap();
    assert_eq!(value["hand"]["name"], "copy");
}

#[test]
fn infeasible_and_invalid_tasks_fail_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let plan = dir.path().join("plan.json");
    let cases = [
        (
            ball_task().replace("radius_m = 0.035", "radius_m = 0.2"),
            "cannot plan",
            "infeasible",
        ),
        (
            ball_task().replace("radius_m = 0.035", "radius_m = -1"),
            "object.radius_m",
            "invalid_task",
        ),
        (
            ball_task().replace("[timing]", "[timing]\nspeed = 3"),
            "speed",
            "invalid_task",
        ),
        (
            "format = \"handplan.task/1\"\n[object\n".to_string(),
            "t.toml:2",
            "invalid_task",
        ),
    ];
    for (text, expected, kind) in cases {
        let task = dir.path().join("t.toml");
        std::fs::write(&task, &text).unwrap();
        let out = handplan()
            .arg("plan")
            .arg(&task)
            .arg("-o")
            .arg(&plan)
            .arg("--json")
            .assert()
            .failure();
        let stderr = String::from_utf8_lossy(&out.get_output().stderr);
        assert!(stderr.contains(expected), "{stderr}");
        let body: Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
        assert_eq!(body["error"]["kind"], kind);
        assert!(!plan.exists(), "a failed plan wrote a file");
    }
}

#[test]
fn demo_writes_everything_and_the_plan_parses_back() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let run = handplan()
        .arg("demo")
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    let stdout = String::from_utf8_lossy(&run.get_output().stdout);
    for file in [
        "plan.json",
        "joints.csv",
        "plan.html",
        "joints.svg",
        "joints-tips.svg",
        "joints.png",
    ] {
        let path = out.join(file);
        assert!(
            path.exists() && std::fs::metadata(&path).unwrap().len() > 100,
            "{file}"
        );
        assert!(stdout.contains(file), "{stdout}");
    }
    let plan: handplan::plan::Plan =
        serde_json::from_slice(&std::fs::read(out.join("plan.json")).unwrap()).unwrap();
    assert_eq!(plan.phases.len(), 4);
    let html = std::fs::read_to_string(out.join("plan.html")).unwrap();
    assert!(html.contains("id=\"plan-data\"") && !html.contains("/*HANDPLAN_"));
    assert!(
        !html.contains("http://") && !html.contains("https://"),
        "the page must not reach the network"
    );
}

#[test]
fn view_and_plot_read_a_plan_and_refuse_other_files() {
    let dir = tempfile::tempdir().unwrap();
    let demo = dir.path().join("demo");
    handplan()
        .arg("demo")
        .arg("--out")
        .arg(&demo)
        .assert()
        .success();
    let page = dir.path().join("page.html");
    handplan()
        .arg("view")
        .arg(demo.join("plan.json"))
        .arg("-o")
        .arg(&page)
        .assert()
        .success();
    assert!(std::fs::read_to_string(&page)
        .unwrap()
        .contains("handplan.plan/2"));
    let svg = dir.path().join("j.svg");
    handplan()
        .arg("plot")
        .arg(demo.join("plan.json"))
        .arg("-o")
        .arg(&svg)
        .assert()
        .success();
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("thumb") && text.contains("time (s)"));

    let bogus = dir.path().join("bogus.json");
    std::fs::write(&bogus, "{\"format\": \"something/1\"}").unwrap();
    for command in ["view", "plot"] {
        let target = dir.path().join(format!(
            "x.{}",
            if command == "view" { "html" } else { "svg" }
        ));
        let out = handplan()
            .arg(command)
            .arg(&bogus)
            .arg("-o")
            .arg(&target)
            .assert()
            .failure();
        assert!(String::from_utf8_lossy(&out.get_output().stderr).contains("handplan.plan/1"));
        assert!(!target.exists());
    }
    let out = handplan()
        .arg("plot")
        .arg(demo.join("plan.json"))
        .arg("-o")
        .arg(dir.path().join("x.pdf"))
        .assert()
        .failure();
    assert!(String::from_utf8_lossy(&out.get_output().stderr).contains(".svg or .png"));
}

/// The turning demos: 90 deg about the palm normal in one stroke from a rolled-back grasp, 90 deg
/// about the palm's x axis and half a turn in gaits whose phases name every re-placement; all
/// clean under the check.
#[test]
fn the_turning_demo_tasks_plan_clean() {
    let dir = tempfile::tempdir().unwrap();
    for (name, gait) in [
        ("ball-turn-90", false),
        ("ball-turn-90-x", true),
        ("ball-turn", true),
    ] {
        let task = format!("{}/../../tasks/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        let plan = dir.path().join(format!("{name}.json"));
        let out = handplan()
            .arg("plan")
            .arg(&task)
            .arg("-o")
            .arg(&plan)
            .assert()
            .success();
        let stdout = String::from_utf8_lossy(&out.get_output().stdout);
        assert!(stdout.contains("grasp rolled back"), "{name}: {stdout}");
        assert!(
            stdout.contains("interference: none (clean)"),
            "{name}: {stdout}"
        );
        let value: Value = serde_json::from_slice(&std::fs::read(&plan).unwrap()).unwrap();
        assert!(value["grasp"]["rolled_back_deg"].as_f64().unwrap() > 0.0);
        let phases = value["phases"].as_array().unwrap();
        let replaced: Vec<&Value> = phases.iter().filter(|p| p["kind"] == "replace").collect();
        assert_eq!(!replaced.is_empty(), gait, "{name}: {phases:?}");
        for p in replaced {
            assert!(p["finger"].is_string() && p["note"].as_str().unwrap().contains("lifted"));
        }
    }
}

/// The box and cylinder demo tasks plan clean with the precision prismatic grasp, write the
/// object's shape into the plan, and `simulate` holds them; the reach map, which is of a rolling
/// ball, refuses them by name.
#[test]
fn the_box_and_cylinder_tasks_plan_clean_and_are_held() {
    let dir = tempfile::tempdir().unwrap();
    for (name, shape) in [("box", "box"), ("cylinder", "cylinder")] {
        let task = format!("{}/../../tasks/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        let plan = dir.path().join(format!("{name}.json"));
        let out = handplan()
            .arg("plan")
            .arg(&task)
            .arg("-o")
            .arg(&plan)
            .assert()
            .success();
        let stdout = String::from_utf8_lossy(&out.get_output().stdout);
        assert!(stdout.contains("thumb-3 finger"), "{name}: {stdout}");
        assert!(
            stdout.contains("interference: none (clean)"),
            "{name}: {stdout}"
        );
        assert!(
            stdout.contains(&format!("roll on the {shape}")),
            "{name}: {stdout}"
        );
        let value: Value = serde_json::from_slice(&std::fs::read(&plan).unwrap()).unwrap();
        assert_eq!(value["object"]["shape"], shape);
        handplan()
            .arg("simulate")
            .arg("--plan")
            .arg(&plan)
            .assert()
            .success()
            .stdout(predicates::str::contains("HELD"));
        let refused = handplan().arg("reach").arg(&task).assert().failure();
        let stderr = String::from_utf8_lossy(&refused.get_output().stderr);
        assert!(stderr.contains("object.shape"), "{stderr}");
    }
}

/// A URDF named directly (`--hand bh4.urdf`, a task's `hand = "bh4.urdf"`): the BH-4 exported
/// as URDF is its four fingers and plans the paper's task clean; a URDF whose palm has no box is
/// refused naming the palm link and the fix.
#[test]
fn a_urdf_alone_is_a_hand_everywhere() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = dir.path().join("bh4.urdf");
    handplan()
        .args(["export", "--format", "urdf", "-o"])
        .arg(&urdf)
        .assert()
        .success();
    let out = handplan()
        .args(["model", "--json", "--hand"])
        .arg(&urdf)
        .assert()
        .success();
    let model: Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    let names: Vec<&str> = model["fingers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["thumb", "index", "middle", "ring"]);
    let task_text = std::fs::read_to_string(format!(
        "{}/../../tasks/ball.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
    .replacen("hand = \"bh4\"", "hand = \"bh4.urdf\"", 1);
    let task = dir.path().join("task.toml");
    std::fs::write(&task, task_text).unwrap();
    let out = handplan()
        .arg("plan")
        .arg(&task)
        .arg("-o")
        .arg(dir.path().join("plan.json"))
        .assert()
        .success();
    let stdout = String::from_utf8_lossy(&out.get_output().stdout).into_owned();
    assert!(stdout.contains("interference: none (clean)"), "{stdout}");
    let text = std::fs::read_to_string(&urdf).unwrap();
    let boxless: String = text
        .lines()
        .filter(|l| !(l.contains("<collision>") && l.contains("<box")))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(&urdf, boxless).unwrap();
    let out = handplan()
        .args(["model", "--hand"])
        .arg(&urdf)
        .assert()
        .code(1);
    let stderr = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    assert!(
        stderr.contains("palm") && stderr.contains("collision box"),
        "{stderr}"
    );
}

/// A hand given as an MJCF model and a small MJCF hand file (`handplan.mjcf-hand/1`): the BH-4
/// exported, then read back through the file; `model` shows its four fingers and a task naming
/// it plans clean.
#[test]
fn an_mjcf_hand_file_is_a_hand_everywhere() {
    for (format, file) in [("mjcf", "bh4.xml"), ("urdf", "bh4.urdf")] {
        a_model_hand_file_is_a_hand_everywhere(format, file);
    }
}

/// The MJCF hand file of the BH-4 exported as `format` into `file`: its palm and fingers.
fn bh4_hand_file(format: &str, file: &str) -> String {
    let hand = handplan::Hand::bh4();
    let mut sidecar = String::from(
        &format!(
            "format = \"handplan.mjcf-hand/1\"\nname = \"bh4-from-mjcf\"\n{format} = \"{file}\"\npalm_body = \"palm\"\n\
             [palm]\nshape = \"box\"\nhalf_extents_m = [0.11, 0.11, 0.01]\ncenter_m = [0.0, 0.0, -0.01]\n"
        ),
    );
    for m in &hand.fingers {
        let g = m.finger.geometry();
        sidecar.push_str(&format!(
            "[[fingers]]\nname = \"{n}\"\ntip_body = \"{n}_link4\"\ntip_point_m = [{a4}, 0.0, 0.0]\n\
             tip_radius_m = {r}\nlink_radii_m = [{r2}, {r3}, {r4}]\n",
            n = m.finger.name(),
            a4 = g.link_lengths_m[2],
            r = g.tip_radius_m,
            r2 = g.link_radii_m[0],
            r3 = g.link_radii_m[1],
            r4 = g.link_radii_m[2],
        ));
    }
    sidecar
}

/// The BH-4 exported as `format` into `file`, read back through a hand file naming it.
fn a_model_hand_file_is_a_hand_everywhere(format: &str, file: &str) {
    let dir = tempfile::tempdir().unwrap();
    let xml = dir.path().join(file);
    handplan()
        .args(["export", "--format", format, "-o"])
        .arg(&xml)
        .assert()
        .success();
    let sidecar = bh4_hand_file(format, file);
    let side = dir.path().join("bh4-mjcf.toml");
    std::fs::write(&side, &sidecar).unwrap();
    let out = handplan()
        .args(["model", "--json", "--hand"])
        .arg(&side)
        .assert()
        .success();
    let model: Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    assert_eq!(model["name"], "bh4-from-mjcf");
    assert_eq!(model["fingers"].as_array().unwrap().len(), 4);
    let task_text = std::fs::read_to_string(format!(
        "{}/../../tasks/ball.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
    .replacen("hand = \"bh4\"", "hand = \"bh4-mjcf.toml\"", 1);
    assert!(task_text.contains("bh4-mjcf.toml"));
    let task = dir.path().join("task.toml");
    std::fs::write(&task, task_text).unwrap();
    let out = handplan()
        .arg("plan")
        .arg(&task)
        .arg("-o")
        .arg(dir.path().join("plan.json"))
        .assert()
        .success();
    let stdout = String::from_utf8_lossy(&out.get_output().stdout).into_owned();
    assert!(stdout.contains("interference: none (clean)"), "{stdout}");
    // The model it names is an input: exporting onto it is refused, and it stays as it was.
    let before = std::fs::read(&xml).unwrap();
    handplan()
        .args(["export", "--format", format, "--hand"])
        .arg(&side)
        .arg("-o")
        .arg(&xml)
        .assert()
        .code(2);
    assert_eq!(std::fs::read(&xml).unwrap(), before);
    // A tip body the model lacks is named.
    std::fs::write(&side, sidecar.replacen("thumb_link4", "thumb_link9", 1)).unwrap();
    let out = handplan()
        .args(["model", "--hand"])
        .arg(&side)
        .assert()
        .code(1);
    let stderr = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    assert!(stderr.contains("thumb_link9"), "{stderr}");
}

/// A model whose last two joints a fixed tendon drives (no joint equality): the hand file plans
/// each finger with the tendon's split, saying so, unless the finger gives its own coupling.
#[test]
fn a_tendon_in_the_model_gives_the_coupling_with_a_note() {
    let dir = tempfile::tempdir().unwrap();
    let xml = dir.path().join("bh4.xml");
    handplan()
        .args(["export", "--format", "mjcf", "-o"])
        .arg(&xml)
        .assert()
        .success();
    let text = std::fs::read_to_string(&xml).unwrap();
    let (start, end) = (
        text.find("  <equality>").unwrap(),
        text.find("</equality>\n").unwrap() + "</equality>\n".len(),
    );
    // theta3 + 1.5 theta4, shared equally: theta4 = 2/3 theta3, the BH-4's coupling.
    let mut tendons = String::from("  <tendon>\n");
    for f in ["thumb", "index", "middle", "ring"] {
        tendons.push_str(&format!(
            "    <fixed name=\"{f}_curl\"><joint joint=\"{f}_theta3\" coef=\"1\"/>\
             <joint joint=\"{f}_theta4\" coef=\"1.5\"/></fixed>\n"
        ));
    }
    tendons.push_str("  </tendon>\n");
    std::fs::write(&xml, format!("{}{tendons}{}", &text[..start], &text[end..])).unwrap();
    let sidecar = bh4_hand_file("mjcf", "bh4.xml");
    let side = dir.path().join("bh4-tendons.toml");
    std::fs::write(&side, &sidecar).unwrap();
    let out = handplan()
        .args(["model", "--json", "--hand"])
        .arg(&side)
        .assert()
        .success();
    let model = json_of(&out.get_output().stdout);
    let stderr = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    for (k, f) in ["thumb", "index", "middle", "ring"].iter().enumerate() {
        let c = model["fingers"][k]["coupling"].as_f64().unwrap();
        assert!((c - 2.0 / 3.0).abs() < 1e-15, "{c}");
        assert!(stderr.contains(&format!("tendon `{f}_curl`")), "{stderr}");
    }
    // The finger's own coupling wins, without a note.
    let own = sidecar.replacen(
        "name = \"index\"\n",
        "name = \"index\"\ncoupling = 0.5\n",
        1,
    );
    assert_ne!(own, sidecar);
    std::fs::write(&side, own).unwrap();
    let out = handplan()
        .args(["model", "--json", "--hand"])
        .arg(&side)
        .assert()
        .success();
    let model = json_of(&out.get_output().stdout);
    let stderr = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    assert_eq!(model["fingers"][1]["coupling"], 0.5);
    assert!(
        !stderr.contains("index_curl") && stderr.contains("thumb_curl"),
        "{stderr}"
    );
}

/// `tasks/ball-turn.toml` turned by `rotation_xyz_deg` with the palm at `palm_rpy_deg`, planned
/// through the CLI: its stdout and its plan file.
fn plan_turn(dir: &std::path::Path, rotation_xyz_deg: &str, palm_rpy_deg: &str) -> (String, Value) {
    let base = format!("{}/../../tasks/ball-turn.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(base)
        .unwrap()
        .replace(
            "rotation_xyz_deg = [0.0, 0.0, 180.0]",
            &format!("rotation_xyz_deg = {rotation_xyz_deg}"),
        )
        .replace(
            "palm_rpy_deg = [0.0, 0.0, 0.0]",
            &format!("palm_rpy_deg = {palm_rpy_deg}"),
        );
    let task = dir.join("turn.toml");
    std::fs::write(&task, text).unwrap();
    let plan = dir.join("turn.json");
    let out = handplan()
        .arg("plan")
        .arg(&task)
        .arg("-o")
        .arg(&plan)
        .assert()
        .success();
    let stdout = String::from_utf8_lossy(&out.get_output().stdout).into_owned();
    let value: Value = serde_json::from_slice(&std::fs::read(&plan).unwrap()).unwrap();
    (stdout, value)
}

/// A turn the synthesised grasp's gait cannot do (its thumb cannot be lifted: 90 deg about
/// [-0.75, 0.44, -0.49], palm up): the planner moves the thumb towards the axis, prints it and
/// records it in the plan file.
#[test]
fn plan_says_which_fingers_were_moved_towards_the_axis() {
    let dir = tempfile::tempdir().unwrap();
    let (stdout, value) = plan_turn(
        dir.path(),
        "[-76.0165, 4.1252, -55.5204]",
        "[0.0, 0.0, 0.0]",
    );
    assert!(
        stdout.contains("moved towards the operation's axis: thumb"),
        "{stdout}"
    );
    assert_eq!(
        value["grasp"]["moved_to_axis"][0], "thumb",
        "{}",
        value["grasp"]
    );
}

/// Palm down, a gait whose re-placements leave the ball free to turn between two fingers: `plan`
/// warns where it is not held still and the plan file records it (`unsettled`); the demo task
/// has no such warning.
#[test]
fn plan_warns_where_the_ball_is_not_held_still() {
    let dir = tempfile::tempdir().unwrap();
    let (stdout, value) = plan_turn(
        dir.path(),
        "[34.9795, -30.1455, -13.0223]",
        "[180.0, 0.0, 0.0]",
    );
    assert!(
        stdout.contains("warning: the ball is not held still at t = ")
            && stdout.contains("(re-place"),
        "{stdout}"
    );
    let first = &value["unsettled"][0];
    assert!(
        first["t"].as_f64().unwrap() > 0.0 && first["reason"].is_string(),
        "{first}"
    );
    let demo = format!("{}/../../tasks/ball.toml", env!("CARGO_MANIFEST_DIR"));
    let out = handplan()
        .arg("plan")
        .arg(&demo)
        .arg("-o")
        .arg(dir.path().join("demo.json"))
        .assert()
        .success();
    assert!(!String::from_utf8_lossy(&out.get_output().stdout).contains("warning"));
}

/// An MJCF hand file without `[palm]` takes the model's palm box; where the palm body has none,
/// the error says to give it.
#[test]
fn an_mjcf_hand_file_without_a_palm_takes_the_models_box() {
    let dir = tempfile::tempdir().unwrap();
    let xml = dir.path().join("bh4.xml");
    handplan()
        .args(["export", "--format", "mjcf", "-o"])
        .arg(&xml)
        .assert()
        .success();
    let sidecar = bh4_hand_file("mjcf", "bh4.xml");
    let start = sidecar.find("[palm]").unwrap();
    let end = sidecar.find("[[fingers]]").unwrap();
    let without = format!("{}{}", &sidecar[..start], &sidecar[end..]);
    let side = dir.path().join("no-palm.toml");
    std::fs::write(&side, &without).unwrap();
    let out = handplan()
        .args(["model", "--json", "--hand"])
        .arg(&side)
        .assert()
        .success();
    let model = json_of(&out.get_output().stdout);
    let bh4 = serde_json::to_value(handplan::Hand::bh4().to_model()).unwrap();
    assert_eq!(model["palm"], bh4["palm"]);
    // A palm body without a box: the file must give [palm].
    let text = std::fs::read_to_string(&xml).unwrap();
    let no_box = text.replacen(
        r#"<geom name="palm" type="box""#,
        r#"<geom name="palm" type="sphere""#,
        1,
    );
    assert_ne!(no_box, text);
    std::fs::write(&xml, no_box).unwrap();
    let out = handplan()
        .args(["model", "--hand"])
        .arg(&side)
        .assert()
        .code(1);
    let stderr = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    assert!(
        stderr.contains("palm") && stderr.contains("[palm]"),
        "{stderr}"
    );
}
