//! `handplan arm fk` and `handplan arm ik`: the PUMA560's kinematics from the command line.

mod common;

use common::{handplan, json_of};

const PUMA_FILE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/puma560.toml");

#[test]
fn fk_of_the_zero_posture_is_the_toolbox_pose() {
    for extra in [vec![], vec!["--arm", PUMA_FILE]] {
        let out = handplan()
            .args(["arm", "fk", "--joints", "0,0,0,0,0,0", "--json"])
            .args(&extra)
            .assert()
            .success();
        let v = json_of(&out.get_output().stdout);
        let p: Vec<f64> = serde_json::from_value(v["position_m"].clone()).unwrap();
        for (a, b) in p.iter().zip([0.4521, -0.15005, 1.10363]) {
            assert!((a - b).abs() < 1e-12, "{p:?}");
        }
        assert_eq!(v["within_ranges"], true);
        assert_eq!(v["arm"], "puma560");
    }
}

#[test]
fn ik_finds_every_configuration_and_the_posture_that_made_the_pose() {
    let q = [0.3, 0.9, -2.1, 0.4, 0.7, -0.2];
    let joints = q.map(|v| v.to_string()).join(",");
    let fk = handplan()
        .args(["arm", "fk", "--joints", &joints, "--json"])
        .assert()
        .success();
    let v = json_of(&fk.get_output().stdout);
    let p: Vec<f64> = serde_json::from_value(v["position_m"].clone()).unwrap();
    let rpy: Vec<f64> = serde_json::from_value(v["rpy_rad"].clone()).unwrap();
    let pose = p
        .iter()
        .chain(&rpy)
        .map(|x| format!("{x:e}"))
        .collect::<Vec<_>>()
        .join(",");
    let ik = handplan()
        .args(["arm", "ik", "--pose", &pose, "--json"])
        .assert()
        .success();
    let v = json_of(&ik.get_output().stdout);
    let solutions = v["solutions"].as_array().unwrap();
    assert_eq!(solutions.len(), 8);
    let codes: Vec<&str> = solutions
        .iter()
        .map(|s| s["config"].as_str().unwrap())
        .collect();
    assert_eq!(
        codes,
        ["lun", "luf", "ldn", "ldf", "run", "ruf", "rdn", "rdf"]
    );
    let found = solutions.iter().any(|s| {
        let got: Vec<f64> = serde_json::from_value(s["joints_rad"].clone()).unwrap();
        got.iter().zip(&q).all(|(a, b)| (a - b).abs() < 1e-9)
    });
    assert!(found, "{v}");
    // The text form names each configuration and says which are within the ranges.
    let text = handplan()
        .args(["arm", "ik", "--pose", &pose])
        .assert()
        .success();
    let text = String::from_utf8_lossy(&text.get_output().stdout).into_owned();
    assert!(text.contains("8 configuration(s)") && text.contains("shoulder left, elbow up"));
}

#[test]
fn bad_arm_input_gets_a_named_error_and_exit_code() {
    // Out of reach: exit 1, the reason in the JSON error.
    let out = handplan()
        .args(["arm", "ik", "--pose", "3,0,0,0,0,0", "--json"])
        .assert()
        .code(1);
    let v = json_of(&out.get_output().stdout);
    assert_eq!(v["error"]["kind"], "pose_out_of_reach");
    assert!(v["error"]["message"]
        .as_str()
        .unwrap()
        .contains("outside the arm's reach"));
    // Three joints for six: a usage error naming the flag.
    let out = handplan()
        .args(["arm", "fk", "--joints", "0,0,0"])
        .assert()
        .code(2);
    assert!(String::from_utf8_lossy(&out.get_output().stderr).contains("--joints"));
    // A broken arm file: its path, line and field.
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("arm.toml");
    let text = std::fs::read_to_string(PUMA_FILE).unwrap();
    std::fs::write(&bad, text.replacen("d_m = 0.4318", "d_m = inf", 1)).unwrap();
    let out = handplan()
        .args(["arm", "fk", "--joints", "0,0,0,0,0,0", "--arm"])
        .arg(&bad)
        .assert()
        .code(1);
    let stderr = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    assert!(
        stderr.contains("arm.toml:") && stderr.contains("joints[3].d_m"),
        "{stderr}"
    );
}
