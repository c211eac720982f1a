//! Hostile output paths: nothing lost, nothing half written, nothing left behind.

use std::os::unix::fs::PermissionsExt;
use std::path::Path;

use crate::runner::{arg, file, folder, Case};

const BALL: &str = include_str!("../../../../tasks/ball.toml");

pub fn output_cases(dir: &Path) -> Vec<Case> {
    let mut cases = Vec::new();
    let small = BALL.replace("rate_hz = 100", "rate_hz = 20");

    // A later output that cannot be written: the first one must not be replaced.
    let d = folder(dir, "out-csv");
    let task = file(&d, "t.toml", &small);
    let old = file(&d, "p.json", "the old plan");
    cases.push(
        Case::new(
            "plan: CSV into a missing folder",
            &d,
            &[
                "plan",
                &arg(&task),
                "-o",
                &arg(&old),
                "--csv",
                &arg(&d.join("nodir/j.csv")),
                "--json",
            ],
            &[1],
        )
        .protecting(&old)
        .naming("j.csv"),
    );

    // plot: the second figure's path is a folder.
    let d = folder(dir, "out-plot");
    let task = file(&d, "t.toml", &small);
    let plan = d.join("p.json");
    let made = std::process::Command::new(assert_cmd::cargo::cargo_bin("handplan"))
        .args(["plan", &arg(&task), "-o", &arg(&plan)])
        .output()
        .unwrap();
    assert!(made.status.success());
    let old_svg = file(&d, "j.svg", "the old figure");
    folder(&d, "j-tips.svg");
    cases.push(
        Case::new(
            "plot: the tips figure's path is a folder",
            &d,
            &["plot", &arg(&plan), "-o", &arg(&old_svg), "--json"],
            &[1],
        )
        .protecting(&old_svg)
        .protecting(&plan),
    );

    // demo: plan.html is a folder; plan.json and joints.csv must stay as they were.
    let d = folder(dir, "out-demo");
    let demo = folder(&d, "demo");
    let old_plan = file(&demo, "plan.json", "old");
    let old_csv = file(&demo, "joints.csv", "old");
    folder(&demo, "plan.html");
    let mut demo_case = Case::new(
        "demo: plan.html is a folder",
        &d,
        &["demo", "--out", &arg(&demo), "--json"],
        &[1],
    )
    .protecting(&old_plan)
    .protecting(&old_csv);
    demo_case.timeout = std::time::Duration::from_secs(120);
    cases.push(demo_case);

    // Read-only targets are refused, not replaced.
    let d = folder(dir, "out-readonly");
    let task = file(&d, "t.toml", &small);
    let locked = file(&d, "locked.json", "keep me");
    std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o444)).unwrap();
    cases.push(
        Case::new(
            "plan: onto a read-only file",
            &d,
            &[
                "plan",
                &arg(&task),
                "-o",
                &arg(&locked),
                "--no-check",
                "--json",
            ],
            &[1],
        )
        .protecting(&locked)
        .naming("read-only"),
    );

    // An output onto an input.
    let d = folder(dir, "out-input");
    let task = file(&d, "t.toml", &small);
    cases.push(
        Case::new(
            "plan: onto its own task",
            &d,
            &["plan", &arg(&task), "-o", &arg(&task), "--json"],
            &[2],
        )
        .protecting(&task)
        .naming("input"),
    );
    let hand_text = include_str!("../../../../models/bh4.toml");
    let hand = file(&d, "hand.toml", hand_text);
    cases.push(
        Case::new(
            "export: onto its own hand",
            &d,
            &[
                "export",
                "--format",
                "mjcf",
                "--hand",
                &arg(&hand),
                "-o",
                &arg(&hand),
                "--json",
            ],
            &[2],
        )
        .protecting(&hand),
    );
    let plan_d = folder(dir, "out-view-input");
    let task = file(&plan_d, "t.toml", &small);
    let plan = plan_d.join("p.json");
    let made = std::process::Command::new(assert_cmd::cargo::cargo_bin("handplan"))
        .args(["plan", &arg(&task), "-o", &arg(&plan)])
        .output()
        .unwrap();
    assert!(made.status.success());
    for command in ["view", "plot"] {
        let out = if command == "plot" {
            plan_d.join("p.svg")
        } else {
            plan.clone()
        };
        if command == "plot" {
            continue;
        }
        cases.push(
            Case::new(
                format!("{command}: onto its own plan"),
                &plan_d,
                &[command, &arg(&plan), "-o", &arg(&out), "--json"],
                &[2],
            )
            .protecting(&plan),
        );
    }
    // Two outputs onto one path.
    cases.push(
        Case::new(
            "plan: -o and --csv the same file",
            &plan_d,
            &[
                "plan",
                &arg(&task),
                "-o",
                "same.out",
                "--csv",
                "same.out",
                "--json",
            ],
            &[2],
        )
        .leaving_absent(&plan_d.join("same.out")),
    );

    // A folder as the output.
    let d = folder(dir, "out-folder");
    let task = file(&d, "t.toml", &small);
    let sub = folder(&d, "sub");
    cases.push(
        Case::new(
            "plan: -o a folder",
            &d,
            &[
                "plan",
                &arg(&task),
                "-o",
                &arg(&sub),
                "--no-check",
                "--json",
            ],
            &[1],
        )
        .naming("folder"),
    );

    // Devices are written to: /dev/null works for every writer.
    let d = folder(dir, "out-null");
    let task = file(&d, "t.toml", &small);
    let points = file(&d, "p.csv", "0.02,0.03,0.12\n");
    for args in [
        vec![
            "plan".to_string(),
            arg(&task),
            "-o".into(),
            "/dev/null".into(),
            "--no-check".into(),
        ],
        vec![
            "plan".to_string(),
            arg(&task),
            "-o".into(),
            arg(&d.join("p.json")),
            "--csv".into(),
            "/dev/null".into(),
            "--no-check".into(),
        ],
        vec![
            "export".to_string(),
            "--format".into(),
            "mjcf".into(),
            "-o".into(),
            "/dev/null".into(),
        ],
        vec![
            "ik".to_string(),
            "--finger".into(),
            "index".into(),
            "--points-file".into(),
            arg(&points),
            "-o".into(),
            "/dev/null".into(),
        ],
        vec![
            "ik".to_string(),
            "--finger".into(),
            "index".into(),
            "--point".into(),
            "0.02,0.03,0.12".into(),
            "-o".into(),
            "/dev/null".into(),
        ],
    ] {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        cases.push(Case::new("output: /dev/null", &d, &args, &[0]).protecting(&task));
    }
    cases
}
