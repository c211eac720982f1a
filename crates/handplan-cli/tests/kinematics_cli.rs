//! The `model`, `fk` and `ik` commands, end to end.

mod common;

use common::*;
use serde_json::Value;

#[test]
fn model_json_has_the_documented_fields() {
    let out = handplan().args(["model", "--json"]).assert().success();
    let model = json_of(&out.get_output().stdout);
    assert_eq!(model["name"], "bh4");
    assert_eq!(model["palm"]["shape"], "box");
    let fingers = model["fingers"].as_array().unwrap();
    assert_eq!(fingers.len(), 4);
    for f in fingers {
        assert_eq!(f["link_lengths_m"].as_array().unwrap().len(), 3);
        assert_eq!(f["joint_ranges_rad"].as_array().unwrap().len(), 4);
        assert_eq!(f["palm_from_base"].as_array().unwrap().len(), 4);
        assert_eq!(f["link_radii_m"].as_array().unwrap().len(), 3);
        assert!(f["tip_radius_m"].as_f64().unwrap() > 0.0);
        assert!((f["coupling"].as_f64().unwrap() - 2.0 / 3.0).abs() < 1e-15);
    }
    handplan()
        .arg("model")
        .assert()
        .success()
        .stdout(predicates::str::contains("thumb"));
}

#[test]
fn fk_then_ik_round_trips_in_both_frames() {
    for frame in ["base", "palm"] {
        let out = handplan()
            .args([
                "fk",
                "--finger",
                "middle",
                "--joints",
                "0.1,2.2,0.7",
                "--frame",
                frame,
                "--json",
            ])
            .assert()
            .success();
        let fk = json_of(&out.get_output().stdout);
        assert_eq!(fk["finger"], "middle");
        assert_eq!(fk["frame"], frame);
        let joints: Vec<f64> = serde_json::from_value(fk["joints_rad"].clone()).unwrap();
        assert!((joints[3] - 0.7 * 2.0 / 3.0).abs() < 1e-15);
        let tip: Vec<f64> = serde_json::from_value(fk["tip_m"].clone()).unwrap();
        let point = format!("{:e},{:e},{:e}", tip[0], tip[1], tip[2]);
        let out = handplan()
            .args([
                "ik", "--finger", "2", "--point", &point, "--frame", frame, "--json",
            ])
            .assert()
            .success();
        let ik = json_of(&out.get_output().stdout);
        assert_eq!(ik["finger"], "middle");
        let solutions = ik["solutions"].as_array().unwrap();
        assert!(!solutions.is_empty());
        let found = solutions.iter().any(|s| {
            let j: Vec<f64> = serde_json::from_value(s["joints_rad"].clone()).unwrap();
            j.iter().zip(&joints).all(|(a, b)| (a - b).abs() < 1e-9)
        });
        assert!(found, "{ik}");
        for s in solutions {
            assert!(s["error_m"].as_f64().unwrap() < 1e-12);
            assert!(s["branch"]["m"].is_i64());
        }
    }
}

#[test]
fn fk_in_degrees_at_the_initial_pose() {
    let out = handplan()
        .args([
            "fk", "--finger", "thumb", "--joints", "0,90,0", "--deg", "--frame", "base", "--json",
        ])
        .assert()
        .success();
    let fk = json_of(&out.get_output().stdout);
    let tip: Vec<f64> = serde_json::from_value(fk["tip_m"].clone()).unwrap();
    assert!(
        tip[0].abs() < 1e-15 && (tip[2] - 0.1191).abs() < 1e-15,
        "{tip:?}"
    );
}

#[test]
fn unreachable_point_fails_with_an_error_object() {
    let out = handplan()
        .args(["ik", "--finger", "index", "--point", "0,0,0.5", "--json"])
        .assert()
        .failure()
        .code(1);
    let body = json_of(&out.get_output().stdout);
    assert_eq!(body["error"]["kind"], "point_out_of_reach");
    let stderr = String::from_utf8_lossy(&out.get_output().stderr);
    assert!(
        stderr.contains("index") && stderr.contains("reach"),
        "{stderr}"
    );
}

#[test]
fn bad_inputs_are_clear_errors() {
    let cases: &[(&[&str], &str)] = &[
        (
            &["ik", "--finger", "index", "--point", "nan,0,0.1"],
            "not finite",
        ),
        (
            &["ik", "--finger", "index", "--point", "0,0"],
            "has 2 values",
        ),
        (
            &["fk", "--finger", "pinky", "--joints", "0,1,0"],
            "unknown finger `pinky`",
        ),
        (
            &["fk", "--finger", "9", "--joints", "0,1,0"],
            "unknown finger `9`",
        ),
        (
            &["fk", "--finger", "0", "--joints", "a,1,0"],
            "`a` is not a number",
        ),
        (
            &["model", "--hand", "/nonexistent/hand.toml"],
            "cannot read hand file",
        ),
    ];
    for (args, expected) in cases {
        let out = handplan().args(*args).assert().failure();
        let stderr = String::from_utf8_lossy(&out.get_output().stderr);
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
    }
}

#[test]
fn malformed_hand_file_names_line_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("hand.toml");
    let text =
        handplan::hand::BH4_TOML.replacen("tip_radius_m = 0.012", "tip_radius_m = -0.012", 1);
    std::fs::write(&path, &text).unwrap();
    let line = text
        .lines()
        .position(|l| l.contains("tip_radius_m = -0.012"))
        .unwrap()
        + 1;
    let out = handplan()
        .args(["model", "--json", "--hand"])
        .arg(&path)
        .assert()
        .failure();
    let stderr = String::from_utf8_lossy(&out.get_output().stderr);
    assert!(
        stderr.contains(&format!(
            "hand.toml:{line}: field `fingers[0].tip_radius_m`"
        )),
        "{stderr}"
    );
    assert_eq!(
        json_of(&out.get_output().stdout)["error"]["kind"],
        "invalid_hand"
    );

    std::fs::write(&path, "format = \"handplan.hand/1\"\nname = \"x\"\n[palm\n").unwrap();
    let out = handplan()
        .args(["model", "--hand"])
        .arg(&path)
        .assert()
        .failure();
    let stderr = String::from_utf8_lossy(&out.get_output().stderr);
    assert!(stderr.contains("hand.toml:3"), "{stderr}");
}

#[test]
fn batch_ik_keeps_order_and_survives_broken_lines() {
    let dir = tempfile::tempdir().unwrap();
    let points = dir.path().join("points.csv");
    std::fs::write(
        &points,
        "x,y,z\n0.017,0.03,0.12\n0.017,0.03\nfoo,1,2\n0,0,0.5\n0.017,0.031,0.119\n",
    )
    .unwrap();
    let out_path = dir.path().join("out.jsonl");
    handplan()
        .args(["ik", "--finger", "index", "--points-file"])
        .arg(&points)
        .arg("-o")
        .arg(&out_path)
        .assert()
        .success();
    let text = std::fs::read_to_string(&out_path).unwrap();
    let lines: Vec<Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 5);
    let numbers: Vec<u64> = lines.iter().map(|l| l["line"].as_u64().unwrap()).collect();
    assert_eq!(numbers, [2, 3, 4, 5, 6]);
    assert!(!lines[0]["solutions"].as_array().unwrap().is_empty());
    assert_eq!(lines[1]["error"]["kind"], "parse");
    assert!(lines[1]["error"]["message"]
        .as_str()
        .unwrap()
        .contains("points.csv:3"));
    assert_eq!(lines[2]["error"]["kind"], "parse");
    assert_eq!(lines[3]["error"]["kind"], "point_out_of_reach");
    assert!(!lines[4]["solutions"].as_array().unwrap().is_empty());

    // To stdout, the same records.
    let out = handplan()
        .args(["ik", "--finger", "index", "--points-file"])
        .arg(&points)
        .assert()
        .success();
    assert_eq!(String::from_utf8_lossy(&out.get_output().stdout), text);
}

#[test]
fn help_explains_frames_and_units() {
    for args in [vec!["--help"], vec!["ik", "--help"], vec!["fk", "--help"]] {
        let out = handplan().args(&args).assert().success();
        let help = String::from_utf8_lossy(&out.get_output().stdout);
        assert!(help.contains("palm frame") && help.contains("SI"), "{help}");
    }
}
