//! `handplan grasp`: a ball grasped by a hand of any fingers, here the Allegro (Wonik's URDF,
//! its real thumb), from the repository's MJCF hand file.

mod common;

use common::{handplan, json_of};

const ALLEGRO: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../examples/hands/allegro_hand/allegro.toml"
);

#[test]
fn the_allegro_grasps_a_ball_and_writes_a_plan_and_its_model() {
    let dir = tempfile::tempdir().unwrap();
    let plan = dir.path().join("plan.json");
    let model = dir.path().join("model.xml");
    let png = dir.path().join("grasp.png");
    let out = handplan()
        .args([
            "grasp",
            ALLEGRO,
            "--ball-at-mm",
            "50,10,45",
            "--simulate",
            "--json",
            "-o",
        ])
        .arg(&plan)
        .arg("--mjcf")
        .arg(&model)
        .arg("--picture")
        .arg(&png)
        .assert()
        .success();
    assert_eq!(&std::fs::read(&png).unwrap()[..4], b"\x89PNG");
    let summary = json_of(&out.get_output().stdout);
    assert_eq!(summary["checks"]["clean"], true);
    assert_eq!(summary["grasp"]["force_closure"], true);
    assert_eq!(summary["fingers"].as_array().unwrap().len(), 4);
    let physics = summary["physics"].as_array().unwrap();
    assert_eq!(physics.len(), 3);
    for run in physics {
        assert_eq!(run["report"]["held"], true, "{run}");
    }
    let text = std::fs::read_to_string(&plan).unwrap();
    let read = handplan::plan::chain::ChainPlan::from_json_str(&text, "plan.json").unwrap();
    assert_eq!(read.fingers[3].name, "thumb");
    assert_eq!(read.fingers[3].joints.len(), 4);
    // The plan file carries its hand: `check` and `simulate --plan` take it alone.
    let out = handplan().arg("check").arg(&plan).assert().success();
    assert!(String::from_utf8_lossy(&out.get_output().stdout).contains("clean"));
    let out = handplan()
        .args(["simulate", "--palm", "down", "--json", "--plan"])
        .arg(&plan)
        .assert()
        .success();
    assert_eq!(json_of(&out.get_output().stdout)["held"], true);
    let out = handplan()
        .args(["simulate", "--friction", "0.5", "--plan"])
        .arg(&plan)
        .assert()
        .code(2);
    assert!(String::from_utf8_lossy(&out.get_output().stderr).contains("chain plan"));
    // The model written is the hand's, every joint of the plan in it.
    let tree = handplan::tree::mjcf::from_mjcf_str(&std::fs::read_to_string(&model).unwrap(), "m")
        .unwrap();
    for name in &read.joint_names {
        assert!(tree.joint(name).is_some(), "{name}");
    }
}

#[test]
fn bad_grasp_input_is_refused_naming_it_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let plan = dir.path().join("plan.json");
    let refused = |args: &[&str], code: i32, says: &str| {
        let out = handplan()
            .arg("grasp")
            .args(args)
            .arg("-o")
            .arg(&plan)
            .assert()
            .code(code);
        let stderr = String::from_utf8_lossy(&out.get_output().stderr).to_string();
        assert!(stderr.contains(says), "{stderr}");
        assert!(!plan.exists());
    };
    refused(&[ALLEGRO, "--ball-at-mm", "50,10"], 2, "--ball-at-mm");
    refused(
        &[
            ALLEGRO,
            "--ball-at-mm",
            "50,10,45",
            "--ball-radius-mm",
            "-3",
        ],
        2,
        "--ball-radius-mm",
    );
    // Out of every finger's reach: which finger, and why.
    refused(&[ALLEGRO, "--ball-at-mm", "300,0,0"], 1, "out of its reach");
    // A hand file of the paper's kind is not an MJCF hand file.
    let bh4 = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/bh4.toml");
    refused(&[bh4, "--ball-at-mm", "0,0,115"], 1, "MJCF hand file");
    // The Shadow's hand file with a collision mesh missing or not a mesh: the body, the geom and
    // the file are named.
    let shadow = std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/hands/shadow_hand"
    ));
    for (mesh, says) in [
        (None, "cannot be read"),
        (Some("v 0 0 nan\n"), "not a finite coordinate"),
        (Some("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n"), "flat"),
    ] {
        let copy = dir.path().join("shadow");
        std::fs::create_dir_all(copy.join("assets")).unwrap();
        for file in ["shadow.toml", "right_hand.xml"] {
            std::fs::copy(shadow.join(file), copy.join(file)).unwrap();
        }
        for file in ["forearm_collision.obj", "th_distal_pst.obj"] {
            std::fs::copy(
                shadow.join("assets").join(file),
                copy.join("assets").join(file),
            )
            .unwrap();
        }
        let distal = copy.join("assets/f_distal_pst.obj");
        let _ = std::fs::remove_file(&distal);
        if let Some(text) = mesh {
            std::fs::write(&distal, text).unwrap();
        }
        let toml = copy.join("shadow.toml");
        refused(
            &[toml.to_str().unwrap(), "--ball-at-mm", "10,-50,100"],
            1,
            says,
        );
        let out = handplan()
            .args([
                "grasp",
                toml.to_str().unwrap(),
                "--ball-at-mm",
                "10,-50,100",
            ])
            .assert()
            .code(1);
        let stderr = String::from_utf8_lossy(&out.get_output().stderr).to_string();
        assert!(
            stderr.contains("rh_ffdistal") && stderr.contains("f_distal_pst.obj"),
            "{stderr}"
        );
    }
}

/// A collision mesh the hand was read with is an input like the hand file: no output may
/// overwrite it (here a picture named as the Shadow's distal mesh), and it is left as it was.
#[test]
fn an_output_never_overwrites_a_mesh_the_hand_was_read_with() {
    let dir = tempfile::tempdir().unwrap();
    let shadow = std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/hands/shadow_hand"
    ));
    let copy = dir.path().join("shadow");
    std::fs::create_dir_all(copy.join("assets")).unwrap();
    for file in ["shadow.toml", "right_hand.xml"] {
        std::fs::copy(shadow.join(file), copy.join(file)).unwrap();
    }
    for file in [
        "forearm_collision.obj",
        "th_distal_pst.obj",
        "f_distal_pst.obj",
    ] {
        std::fs::copy(
            shadow.join("assets").join(file),
            copy.join("assets").join(file),
        )
        .unwrap();
    }
    let mesh = copy.join("assets/f_distal_pst.obj");
    let before = std::fs::read(&mesh).unwrap();
    let out = handplan()
        .args([
            "grasp",
            copy.join("shadow.toml").to_str().unwrap(),
            "--ball-at-mm",
            "10,-50,100",
            "--picture",
        ])
        .arg(&mesh)
        .assert()
        .code(2);
    let stderr = String::from_utf8_lossy(&out.get_output().stderr).to_string();
    assert!(stderr.contains("is the input"), "{stderr}");
    assert_eq!(std::fs::read(&mesh).unwrap(), before);
}

/// A URDF alone is a hand: its fingertips are the end links' collision spheres, its palm the
/// link they all hang from, and the plan is the one its hand file gives (names aside). A model
/// whose tips are meshes (the Shadow's) is refused, naming its end bodies and the hand file it
/// needs.
#[test]
fn a_urdf_alone_finds_its_fingers_and_plans_as_its_hand_file_does() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/hands/allegro_hand/urdf/allegro_right_hand.urdf"
    );
    let plans: Vec<handplan::plan::chain::ChainPlan> = [ALLEGRO, urdf]
        .iter()
        .enumerate()
        .map(|(k, hand)| {
            let plan = dir.path().join(format!("plan{k}.json"));
            let out = handplan()
                .args(["grasp", hand, "--ball-at-mm", "50,10,45", "-o"])
                .arg(&plan)
                .assert()
                .success();
            let stderr = String::from_utf8_lossy(&out.get_output().stderr).to_string();
            assert_eq!(
                k == 1,
                stderr.contains("the palm is `palm_link`") && stderr.contains("`link_15.0_tip`"),
                "{stderr}"
            );
            let text = std::fs::read_to_string(&plan).unwrap();
            handplan::plan::chain::ChainPlan::from_json_str(&text, "plan.json").unwrap()
        })
        .collect();
    assert!(plans[1].checks.as_ref().unwrap().clean);
    assert_eq!(plans[1].fingers[0].name, "link_3.0");
    assert_eq!(plans[0].samples, plans[1].samples);
    assert_eq!(plans[0].palm_body, plans[1].palm_body);
    let shadow = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/hands/shadow_hand/right_hand.xml"
    );
    let out = handplan()
        .args(["grasp", shadow, "--ball-at-mm", "10,-50,100"])
        .assert()
        .code(1);
    let stderr = String::from_utf8_lossy(&out.get_output().stderr).to_string();
    assert!(
        stderr.contains("right_hand.xml")
            && stderr.contains("`rh_ffdistal`: not a fingertip")
            && stderr.contains("handplan.mjcf-hand/1"),
        "{stderr}"
    );
}

#[test]
fn the_picture_is_svg_unless_named_png() {
    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("grasp.svg");
    handplan()
        .args(["grasp", ALLEGRO, "--ball-at-mm", "50,10,45", "--picture"])
        .arg(&svg)
        .assert()
        .success();
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(
        text.starts_with("<svg") && text.contains("onto the palm"),
        "{}",
        &text[..80]
    );
    // Every finger's semi-ball and the ball drawn: at least 4 + 1 polygons beyond the links.
    assert!(text.matches("<polygon").count() > 5);
}

#[test]
fn without_a_place_the_ball_goes_where_the_fingertips_reach_it() {
    let out = handplan()
        .args(["grasp", ALLEGRO, "--json"])
        .assert()
        .success();
    let summary = json_of(&out.get_output().stdout);
    assert_eq!(summary["checks"]["clean"], true);
    let notes = summary["grasp"]["notes"].as_array().unwrap();
    assert!(
        notes[0].as_str().unwrap().contains("the ball placed at"),
        "{notes:?}"
    );
}

/// `--reach-axes`: how far the Allegro's grasp turns the ball with its fingers rolling, per
/// axis, with what stopped it; too many axes is a usage error.
#[test]
fn the_grasp_reports_how_far_its_fingers_can_roll_the_ball() {
    let out = handplan()
        .args([
            "grasp",
            ALLEGRO,
            "--ball-at-mm",
            "50,10,45",
            "--reach-axes",
            "12",
            "--json",
        ])
        .assert()
        .success();
    let summary = json_of(&out.get_output().stdout);
    let reach = summary["reach"].as_array().unwrap();
    assert_eq!(reach.len(), 12);
    for axis in reach {
        let angle = axis["angle_deg"].as_f64().unwrap();
        assert!(angle > 0.0 && angle <= 180.0, "{axis}");
        let kinds = ["joint_limit", "singular", "interference", "contact_lost"];
        assert!(
            axis["stop"].is_null() || kinds.contains(&axis["stop"]["kind"].as_str().unwrap()),
            "{axis}"
        );
    }
    let dir = tempfile::tempdir().unwrap();
    let map = dir.path().join("reach.svg");
    let out = handplan()
        .args([
            "grasp",
            ALLEGRO,
            "--ball-at-mm",
            "50,10,45",
            "--reach-axes",
            "6",
            "--reach-map",
        ])
        .arg(&map)
        .assert()
        .success();
    let text = String::from_utf8_lossy(&out.get_output().stdout).into_owned();
    assert!(
        text.contains("reach (fingers rolling, 6 axes)") && text.contains("the weakest axis"),
        "{text}"
    );
    // The map: one point per axis, under its caption.
    let svg = std::fs::read_to_string(&map).unwrap();
    assert!(svg.contains("Largest turn of the held ball"));
    assert_eq!(svg.matches("<circle").count(), 6, "{svg}");
    let out = handplan()
        .args(["grasp", ALLEGRO, "--reach-axes", "20000"])
        .assert()
        .code(2);
    let stderr = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    assert!(stderr.contains("--reach-axes 20000"), "{stderr}");
    let lonely = dir.path().join("lonely.svg");
    let out = handplan()
        .args(["grasp", ALLEGRO, "--reach-map"])
        .arg(&lonely)
        .assert()
        .code(2);
    let stderr = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    assert!(stderr.contains("--reach-axes"), "{stderr}");
    assert!(!lonely.exists());
}

/// `--turn`: the Allegro turns the ball 10 deg about the palm's y axis; the plan (version 2)
/// says so, `check` and `simulate --plan` take it; bad turns are clear errors.
#[test]
fn the_grasp_turns_the_ball_and_the_plan_carries_the_turn() {
    let dir = tempfile::tempdir().unwrap();
    let plan = dir.path().join("turn.json");
    let out = handplan()
        .args([
            "grasp",
            ALLEGRO,
            "--ball-at-mm",
            "50,10,45",
            "--turn",
            "0,1,0,10",
            "-o",
        ])
        .arg(&plan)
        .assert()
        .success();
    let stdout = String::from_utf8_lossy(&out.get_output().stdout).into_owned();
    assert!(stdout.contains("check: clean"), "{stdout}");
    let value: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    assert_eq!(value["format"], "handplan.chain-plan/2");
    assert!((value["turn"]["angle_rad"].as_f64().unwrap() - 10f64.to_radians()).abs() < 1e-12);
    assert!(value["phases"]
        .as_array()
        .unwrap()
        .iter()
        .any(|p| p["name"] == "turn"));
    handplan().arg("check").arg(&plan).assert().success();
    let out = handplan()
        .args(["simulate", "--json", "--plan"])
        .arg(&plan)
        .assert()
        .success();
    let report = json_of(&out.get_output().stdout);
    assert_eq!(report["held"], true, "{report}");
    assert!(
        report["turn_error_deg"].as_f64().unwrap() <= 1.0,
        "{report}"
    );
    // `plot` draws it: each finger's chain of joints against time with the phases, and the
    // semi-balls' paths with the contacts.
    let svg = dir.path().join("turn.svg");
    handplan()
        .arg("plot")
        .arg(&plan)
        .arg("-o")
        .arg(&svg)
        .assert()
        .success();
    let joints = std::fs::read_to_string(&svg).unwrap();
    for name in ["index", "thumb", "turn", "hold", "θ4"] {
        assert!(joints.contains(name), "{name}");
    }
    // `view` makes its page: the chain viewer's data, a pose per body per sample.
    let html = dir.path().join("turn.html");
    handplan()
        .arg("view")
        .arg(&plan)
        .arg("-o")
        .arg(&html)
        .assert()
        .success();
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(page.contains("handplan.chain-view/1") && page.contains("startChainViewer"));
    let tips = std::fs::read_to_string(dir.path().join("turn-tips.svg")).unwrap();
    assert!(tips.contains("contact target") && tips.contains("pre-grasp target"));
    // A version 1 file (no turn) is a chain plan too: `check` and `plot` read it.
    let mut old = value.clone();
    old["format"] = "handplan.chain-plan/1".into();
    old.as_object_mut().unwrap().remove("turn");
    let old_plan = dir.path().join("old.json");
    std::fs::write(&old_plan, old.to_string()).unwrap();
    handplan().arg("check").arg(&old_plan).assert().success();
    handplan()
        .arg("plot")
        .arg(&old_plan)
        .arg("-o")
        .arg(dir.path().join("old.svg"))
        .assert()
        .success();
    for (turn, code, says) in [
        ("0,1,0", 2, "--turn"),
        ("0,0,0,10", 1, "turn.axis"),
        ("0,0,1,60", 1, "cannot roll"),
    ] {
        let out = handplan()
            .args(["grasp", ALLEGRO, "--ball-at-mm", "50,10,45", "--turn", turn])
            .assert()
            .code(code);
        let stderr = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
        assert!(stderr.contains(says), "{turn}: {stderr}");
    }
}
