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

/// A finger as MJCF: an anchor off its body's origin, a reference value, a site, and a coupling
/// with an offset (`POLY` is replaced by the coupling's higher coefficients).
const MODEL: &str = r#"<mujoco model="finger"><compiler angle="radian"/><worldbody>
  <body name="palm" pos="0 0 0.05" quat="0.9 0.1 0.3 -0.2">
    <body name="proximal" pos="0 0.02 0">
      <joint name="spread" axis="0 0 1" pos="0.004 0 0" range="-0.5 0.6" ref="0.2"/>
      <body name="middle" pos="0.04 0 0">
        <joint name="bend" axis="0 1 0" range="0 1.2"/>
        <body name="distal" pos="0.03 0 0">
          <joint name="curl" axis="0 1 0" range="0 1"/>
          <site name="tip" pos="0.02 0 0.001"/>
        </body>
      </body>
    </body>
  </body></worldbody>
  <equality><joint joint1="curl" joint2="bend" polycoef="0.05 0.6666 POLY"/></equality>
</mujoco>"#;

#[test]
fn export_model_converts_mjcf_to_urdf_and_back_with_the_same_kinematics() {
    use handplan::tree::{mjcf::from_mjcf_str, urdf::from_urdf_str};
    let dir = tempfile::tempdir().unwrap();
    let mjcf = dir.path().join("finger.xml");
    std::fs::write(&mjcf, MODEL.replace("POLY", "0 0 0")).unwrap();
    let urdf = dir.path().join("finger.urdf");
    let out = handplan()
        .args(["export", "--json", "--format", "urdf", "--model"])
        .arg(&mjcf)
        .arg("-o")
        .arg(&urdf)
        .assert()
        .success();
    let report = json_of(&out.get_output().stdout);
    assert_eq!(
        (report["bodies"].as_u64(), report["joints"].as_u64()),
        (Some(4), Some(3))
    );
    assert_eq!(report["couplings"], 1);
    let text = std::fs::read_to_string(&urdf).unwrap();
    assert!(text.contains(r#"<mimic joint="bend" multiplier="0.6666" offset="0.05"/>"#));
    // And back to MJCF, from the URDF the command wrote.
    let again = dir.path().join("again.xml");
    handplan()
        .args(["export", "--format", "mjcf", "--model"])
        .arg(&urdf)
        .arg("-o")
        .arg(&again)
        .assert()
        .success()
        .stdout(predicates::str::contains("couplings"));
    let original = from_mjcf_str(&std::fs::read_to_string(&mjcf).unwrap(), "o").unwrap();
    let via_urdf = from_urdf_str(&text, "u").unwrap();
    let back = from_mjcf_str(&std::fs::read_to_string(&again).unwrap(), "b").unwrap();
    for (spread, bend) in [(0.0, 0.0), (-0.3, 0.9), (0.5, 1.1)] {
        // The original's spread is measured from its reference; the URDF's from zero.
        let at = |tree: &handplan::tree::KinematicTree, spread_ref: f64| {
            let mut q = vec![0.0; tree.joints.len()];
            q[tree.joint("spread").unwrap()] = spread + spread_ref;
            q[tree.joint("bend").unwrap()] = bend;
            tree.apply_couplings(&mut q);
            let poses = tree.body_poses(&q).unwrap();
            let distal = poses[tree.body("distal").unwrap()];
            distal.transform_point(handplan::glam::DVec3::new(0.02, 0.0, 0.001))
        };
        let expected = at(&original, 0.2);
        for tree in [&via_urdf, &back] {
            assert!((at(tree, 0.0) - expected).length() < 1e-14);
        }
    }
    assert_eq!(
        original.site("tip").map(|s| s.body),
        original.body("distal")
    );
}

#[test]
fn export_model_refuses_what_urdf_cannot_say_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let mjcf = dir.path().join("finger.xml");
    std::fs::write(&mjcf, MODEL.replace("POLY", "0.1 0 0")).unwrap();
    let urdf = dir.path().join("finger.urdf");
    let out = handplan()
        .args(["export", "--format", "urdf", "--model"])
        .arg(&mjcf)
        .arg("-o")
        .arg(&urdf)
        .assert()
        .failure();
    let stderr = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    assert!(
        stderr.contains("curl") && stderr.contains("polynomial"),
        "{stderr}"
    );
    assert!(!urdf.exists());
    // MJCF says it.
    let xml = dir.path().join("again.xml");
    handplan()
        .args(["export", "--format", "mjcf", "--model"])
        .arg(&mjcf)
        .arg("-o")
        .arg(&xml)
        .assert()
        .success();
    assert!(std::fs::read_to_string(&xml)
        .unwrap()
        .contains(r#"polycoef="0.05 0.6666 0.1 0.0 0.0""#));
    // A model is not also a hand, and is not overwritten.
    for args in [vec!["--hand", "h.toml"], vec![]] {
        let out = handplan()
            .args(["export", "--format", "mjcf", "--model"])
            .arg(&mjcf)
            .args(&args)
            .arg("-o")
            .arg(&mjcf)
            .assert()
            .failure();
        let stderr = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
        assert!(
            stderr.contains("--hand") || stderr.contains("finger.xml"),
            "{stderr}"
        );
    }
    assert!(std::fs::read_to_string(&mjcf).unwrap().contains("0.1 0 0"));
}

/// The Shadow hand's MJCF, its collision meshes read as convex hulls, exported to URDF: each
/// hull goes to an OBJ file beside the URDF, and the URDF read back (through the files) has the
/// same hulls in the same places as the MJCF.
#[test]
fn export_model_writes_the_hulls_beside_a_urdf() {
    use handplan::glam::DVec3;
    use handplan::tree::{mesh::resolve_meshes, GeomShape, KinematicTree};
    let shadow = std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/hands/shadow_hand/right_hand.xml"
    ));
    let dir = tempfile::tempdir().unwrap();
    let urdf = dir.path().join("shadow.urdf");
    let out = handplan()
        .args(["export", "--json", "--format", "urdf", "--model"])
        .arg(shadow)
        .arg("-o")
        .arg(&urdf)
        .assert()
        .success();
    let report = json_of(&out.get_output().stdout);
    let meshes = report["hull_meshes"].as_array().unwrap();
    // Four finger tips, the thumb's and the forearm.
    assert_eq!(meshes.len(), 6, "{report}");
    for mesh in meshes {
        let path = std::path::Path::new(mesh.as_str().unwrap());
        assert!(path.starts_with(dir.path()) && path.exists(), "{path:?}");
        let name = path.file_name().unwrap().to_string_lossy();
        assert!(name.starts_with("shadow_hull_") && name.ends_with(".obj"));
    }
    // A stream cannot have files beside it: refused, nothing written.
    let out = handplan()
        .args(["export", "--format", "urdf", "--model"])
        .arg(shadow)
        .args(["-o", "/dev/null"])
        .assert()
        .code(2);
    let stderr = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    assert!(stderr.contains("not a file"), "{stderr}");
    // World-frame hulls at the zero posture, per body.
    let hulls = |tree: &KinematicTree| -> Vec<(String, Vec<DVec3>)> {
        let poses = tree.body_poses(&vec![0.0; tree.joints.len()]).unwrap();
        let mut hulls: Vec<(String, Vec<DVec3>)> = tree
            .geoms
            .iter()
            .filter_map(|g| match &g.shape {
                GeomShape::Hull { points_m, .. } if g.collides => Some((
                    tree.bodies[g.body].name.clone(),
                    points_m
                        .iter()
                        .map(|p| (poses[g.body] * g.body_from_geom).transform_point(*p))
                        .collect(),
                )),
                _ => None,
            })
            .collect();
        hulls.sort_by(|a, b| a.0.cmp(&b.0));
        hulls
    };
    let mut original =
        handplan::tree::mjcf::from_mjcf_str(&std::fs::read_to_string(shadow).unwrap(), "s")
            .unwrap();
    resolve_meshes(&mut original, shadow.parent().unwrap(), "s").unwrap();
    let mut back =
        handplan::tree::urdf::from_urdf_str(&std::fs::read_to_string(&urdf).unwrap(), "u").unwrap();
    resolve_meshes(&mut back, dir.path(), "u").unwrap();
    let (a, b) = (hulls(&original), hulls(&back));
    assert_eq!(a.len(), 6);
    assert_eq!(
        a.iter().map(|h| &h.0).collect::<Vec<_>>(),
        b.iter().map(|h| &h.0).collect::<Vec<_>>()
    );
    // The same support in every direction: the same convex set.
    for ((_, p), (_, q)) in a.iter().zip(&b) {
        for k in 0..100 {
            let (z, phi) = (1.0 - (2 * k + 1) as f64 / 100.0, k as f64 * 2.399963);
            let r = (1.0 - z * z).sqrt();
            let d = DVec3::new(r * phi.cos(), r * phi.sin(), z);
            let support =
                |points: &[DVec3]| points.iter().map(|x| x.dot(d)).fold(f64::MIN, f64::max);
            assert!((support(p) - support(q)).abs() < 1e-12);
        }
    }
}
