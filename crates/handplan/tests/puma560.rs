//! The built-in PUMA560 against Peter Corke's Robotics Toolbox for Python (1.5.0,
//! `rtb.models.DH.Puma560()`): `tests/data/puma560_rtb.json`, made by
//! `tools/puma560_reference.py` (seeded; its docstring says how).

mod common {
    pub mod python;
}
use common::python::run_tool;

use handplan::arm::{Arm, ArmJoints};
use handplan::glam::{DMat3, DVec3};
use handplan::glamx::DPose3;
use serde_json::Value;

fn reference() -> Value {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/puma560_rtb.json");
    serde_json::from_str(&std::fs::read_to_string(path).expect("the reference file"))
        .expect("the reference parses")
}

fn joints(value: &Value) -> ArmJoints {
    let q: Vec<f64> = serde_json::from_value(value.clone()).expect("six angles");
    q.try_into().expect("six angles")
}

/// A 4x4 row-major pose as the toolbox prints it.
fn matrix(value: &Value) -> (DMat3, DVec3) {
    let rows: Vec<Vec<f64>> = serde_json::from_value(value.clone()).expect("a 4x4");
    let r = DMat3::from_cols(
        DVec3::new(rows[0][0], rows[1][0], rows[2][0]),
        DVec3::new(rows[0][1], rows[1][1], rows[2][1]),
        DVec3::new(rows[0][2], rows[1][2], rows[2][2]),
    );
    (r, DVec3::new(rows[0][3], rows[1][3], rows[2][3]))
}

fn assert_same_pose(ours: DPose3, theirs: (DMat3, DVec3), what: &str) {
    let rotation = DMat3::from_quat(ours.rotation);
    assert!(
        (ours.translation - theirs.1).abs().max_element() < 1e-12,
        "{what}: {} vs {}",
        ours.translation,
        theirs.1
    );
    assert!(rotation.abs_diff_eq(theirs.0, 1e-12), "{what}");
}

#[test]
fn forward_kinematics_equals_the_toolbox_on_named_and_random_postures() {
    let puma = Arm::puma560();
    let data = reference();
    let named = data["named"].as_object().expect("named postures");
    assert_eq!(named.len(), 4);
    for (name, entry) in named {
        assert_same_pose(
            puma.forward(&joints(&entry["q"])),
            matrix(&entry["pose"]),
            name,
        );
    }
    let random = data["fk"].as_array().expect("random postures");
    assert_eq!(random.len(), 200);
    for (k, entry) in random.iter().enumerate() {
        assert_same_pose(
            puma.forward(&joints(&entry["q"])),
            matrix(&entry["pose"]),
            &format!("posture {k}"),
        );
    }
}

/// Every configuration the toolbox finds for each pose of `cases` is found under its name, with
/// the same joints up to whole turns, and reproduces the pose to 1e-10 m / 1e-10 rad. Returns
/// how many solutions were compared.
fn compare_ik(cases: &[Value]) -> usize {
    let puma = Arm::puma560();
    let mut compared = 0;
    for (k, case) in cases.iter().enumerate() {
        let (rotation, translation) = matrix(&case["pose"]);
        let pose = DPose3::from_parts(translation, handplan::glam::DQuat::from_mat3(&rotation));
        let ours = puma.inverse(&pose).expect("a reachable pose");
        for (code, theirs) in case["solutions"].as_object().expect("configurations") {
            if theirs.is_null() {
                continue;
            }
            let theirs = joints(theirs);
            let mine = ours
                .iter()
                .find(|s| s.config.code() == *code)
                .unwrap_or_else(|| panic!("pose {k}: no `{code}` solution"));
            for (j, (a, b)) in mine.joints.iter().zip(&theirs).enumerate() {
                // Equal up to whole turns (ours are put into the joint ranges).
                let turns = (a - b) / std::f64::consts::TAU;
                assert!(
                    (turns - turns.round()).abs() * std::f64::consts::TAU < 1e-9,
                    "pose {k} `{code}` q{}: {a} vs {b}",
                    j + 1
                );
            }
            let reached = puma.forward(&mine.joints);
            assert!(
                (reached.translation - pose.translation).length() < 1e-10,
                "pose {k} `{code}`: {} m off",
                (reached.translation - pose.translation).length()
            );
            let angle = (reached.rotation * pose.rotation.inverse())
                .to_axis_angle()
                .1;
            let angle = angle.min(std::f64::consts::TAU - angle);
            assert!(angle < 1e-10, "pose {k} `{code}`: {angle} rad off");
            compared += 1;
        }
    }
    compared
}

#[test]
fn every_configuration_the_toolbox_finds_is_found_under_its_name() {
    let data = reference();
    let cases = data["ik"].as_array().expect("poses");
    assert_eq!(cases.len(), 300);
    assert_eq!(compare_ik(cases), 300 * 8);
}

/// The 10,000 poses, against the toolbox run live (`pip install
/// roboticstoolbox-python==1.5.0`; HANDPLAN_PYTHON names the interpreter): every configuration
/// `ikine_a` finds is found and reproduces the pose to 1e-10.
#[test]
#[ignore = "needs python3 with roboticstoolbox-python 1.5.0"]
fn every_configuration_the_toolbox_finds_is_found_for_10000_poses() {
    let data = run_tool(
        "puma560_reference.py",
        ["--ik-only", "10000", "--seed", "2"],
    );
    let cases = data["ik"].as_array().expect("poses");
    assert_eq!(cases.len(), 10_000);
    let compared = compare_ik(cases);
    println!("{compared} toolbox solutions found and checked");
    assert!(compared >= 10_000 * 8 * 9 / 10, "{compared}");
}
