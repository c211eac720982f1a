//! `handplan reach`: the reach map of the demo's grasp.

mod common;

use common::{handplan, json_of};

#[test]
fn reach_maps_every_axis_and_names_what_stops_it() {
    let dir = tempfile::tempdir().unwrap();
    let task = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tasks/ball.toml");
    let out = dir.path().join("reach.json");
    let svg = dir.path().join("reach.svg");
    let summary = handplan()
        .args([
            "reach",
            task,
            "--axes",
            "60",
            "--directions",
            "10",
            "--json",
            "-o",
        ])
        .arg(&out)
        .arg("--plot")
        .arg(&svg)
        .assert()
        .success();
    let summary = json_of(&summary.get_output().stdout);
    assert_eq!(summary["rotation_summary_deg"]["count"], 60);
    let file: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    assert_eq!(file["format"], "handplan.reach/1");
    let axes = file["rotation"].as_array().unwrap();
    assert_eq!(axes.len(), 60);
    for axis in axes {
        let angle = axis["max_angle_deg"].as_f64().unwrap();
        assert!(angle > 5.0 && angle < 180.0, "{axis}");
        // Every stop is named, a finger's with the finger.
        let stop = &axis["stop"];
        assert!(stop["kind"].is_string(), "{stop}");
        if stop["kind"] == "finger" {
            assert!(stop["finger"].is_string() && stop["stop"]["kind"].is_string());
        }
    }
    let min = summary["rotation_summary_deg"]["min"].as_f64().unwrap();
    let max = summary["rotation_summary_deg"]["max"].as_f64().unwrap();
    assert!(min <= max);
    assert!(std::fs::read_to_string(&svg).unwrap().starts_with("<svg"));
    // Text output names the weakest axis and its reason.
    let text = handplan()
        .args(["reach", task, "--axes", "20", "--directions", "4"])
        .assert()
        .success();
    let text = String::from_utf8_lossy(&text.get_output().stdout).into_owned();
    assert!(
        text.contains("weakest axis") && text.contains("stopped by"),
        "{text}"
    );
    // Bad counts are usage errors.
    handplan()
        .args(["reach", task, "--axes", "1"])
        .assert()
        .code(2);
}
