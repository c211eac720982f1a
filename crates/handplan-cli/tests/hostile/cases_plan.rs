//! Hostile plan files: every command that reads a plan (check, simulate, view, plot) must refuse
//! what the others refuse, with the field named, before indexing or drawing it.

use std::path::Path;
use std::process::Command;

use serde_json::{json, Value};

use crate::runner::{arg, file, folder, Case};

const BALL: &str = include_str!("../../../../tasks/ball.toml");

/// A small valid plan (20 Hz) written by the real binary.
fn fixture(dir: &Path) -> Value {
    let task = file(
        dir,
        "small.toml",
        BALL.replace("rate_hz = 100", "rate_hz = 20"),
    );
    let out = dir.join("small.json");
    let status = Command::new(assert_cmd::cargo::cargo_bin("handplan"))
        .args(["plan", &arg(&task), "-o", &arg(&out)])
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap()
}

/// `(name, the plan's bytes, the field the message must name)`.
fn plan_mutations(good: &Value) -> Vec<(String, Vec<u8>, &'static str)> {
    let edit = |f: &dyn Fn(&mut Value)| {
        let mut p = good.clone();
        f(&mut p);
        p.to_string().into_bytes()
    };
    let text = good.to_string();
    let mut v: Vec<(String, Vec<u8>, &'static str)> = vec![
        (
            "null joints".into(),
            edit(&|p| p["samples"][2]["fingers"][0]["joints_rad"] = Value::Null),
            "samples[2].fingers[0].joints_rad",
        ),
        (
            "short joints".into(),
            edit(&|p| p["samples"][2]["fingers"][0]["joints_rad"] = json!([0.0, 1.5, 0.1])),
            "samples[2].fingers[0].joints_rad",
        ),
        (
            "joint 1e308".into(),
            edit(&|p| p["samples"][2]["fingers"][1]["joints_rad"][1] = json!(1e308)),
            "samples[2].fingers[1].joints_rad[1]",
        ),
        (
            "joint out of range".into(),
            edit(&|p| p["samples"][5]["fingers"][1]["joints_rad"][0] = json!(3.0)),
            "samples[5].fingers[1].joints_rad[0]",
        ),
        (
            "tip not the joints' FK".into(),
            edit(&|p| p["samples"][5]["fingers"][1]["tip_m"][0] = json!(0.3)),
            "samples[5].fingers[1].tip_m",
        ),
        (
            "tip null".into(),
            edit(&|p| p["samples"][5]["fingers"][1]["tip_m"] = Value::Null),
            "samples[5].fingers[1].tip_m",
        ),
        (
            "no samples".into(),
            edit(&|p| p["samples"] = json!([])),
            "samples",
        ),
        (
            "samples missing".into(),
            edit(&|p| {
                p.as_object_mut().unwrap().remove("samples");
            }),
            "samples",
        ),
        (
            "a finger too few".into(),
            edit(&|p| {
                p["samples"][3]["fingers"].as_array_mut().unwrap().pop();
            }),
            "samples[3].fingers",
        ),
        (
            "times decreasing".into(),
            edit(&|p| p["samples"][4]["t"] = json!(0.0)),
            "samples[4].t",
        ),
        (
            "time null".into(),
            edit(&|p| p["samples"][4]["t"] = Value::Null),
            "samples[4].t",
        ),
        (
            "time after the phases".into(),
            edit(&|p| {
                let n = p["samples"].as_array().unwrap().len();
                p["samples"][n - 1]["t"] = json!(1e308);
            }),
            "samples",
        ),
        (
            "object radius 0".into(),
            edit(&|p| p["object"]["radius_m"] = json!(0.0)),
            "object.radius_m",
        ),
        (
            "object radius negative".into(),
            edit(&|p| p["object"]["radius_m"] = json!(-0.035)),
            "object.radius_m",
        ),
        (
            "object radius 1e308".into(),
            edit(&|p| p["object"]["radius_m"] = json!(1e308)),
            "object.radius_m",
        ),
        (
            "object a cube".into(),
            edit(&|p| p["object"]["shape"] = json!("cube")),
            "object",
        ),
        (
            "rate -100".into(),
            edit(&|p| p["rate_hz"] = json!(-100.0)),
            "rate_hz",
        ),
        (
            "rate 0".into(),
            edit(&|p| p["rate_hz"] = json!(0.0)),
            "rate_hz",
        ),
        (
            "no phases".into(),
            edit(&|p| p["phases"] = json!([])),
            "phases",
        ),
        (
            "phase ends before it starts".into(),
            edit(&|p| p["phases"][1]["end_s"] = json!(0.0)),
            "phases[1]",
        ),
        (
            "gap between phases".into(),
            edit(&|p| p["phases"][2]["start_s"] = json!(1.7)),
            "phases[2].start_s",
        ),
        (
            "coupling 1e14".into(),
            edit(&|p| p["hand"]["fingers"][0]["coupling"] = json!(1e14)),
            "hand.fingers[0].coupling",
        ),
        (
            "link 1e308".into(),
            edit(&|p| p["hand"]["fingers"][0]["link_lengths_m"][0] = json!(1e308)),
            "hand.fingers[0].link_lengths_m",
        ),
        (
            "finger names twice".into(),
            edit(&|p| p["hand"]["fingers"][1]["name"] = json!("thumb")),
            "hand.fingers[1].name",
        ),
        (
            "base not rigid".into(),
            edit(&|p| p["hand"]["fingers"][1]["palm_from_base"][0][0] = json!(2.0)),
            "hand.fingers[1].palm_from_base",
        ),
        (
            "no fingers".into(),
            edit(&|p| p["hand"]["fingers"] = json!([])),
            "hand.fingers",
        ),
        (
            "contacts too few".into(),
            edit(&|p| {
                p["contacts_m"].as_array_mut().unwrap().pop();
            }),
            "contacts_m",
        ),
        (
            "contact 1e308".into(),
            edit(&|p| p["contacts_m"][0][0] = json!(1e308)),
            "contacts_m[0]",
        ),
        (
            "operation not rigid".into(),
            edit(&|p| p["operation"]["matrix"][0][1] = json!(5.0)),
            "operation.matrix",
        ),
        (
            "mass negative".into(),
            edit(&|p| p["physics"]["object_mass_kg"] = json!(-1.0)),
            "physics.object_mass_kg",
        ),
        (
            "world not rigid".into(),
            edit(&|p| p["physics"]["world_from_palm"][3][3] = json!(2.0)),
            "physics.world_from_palm",
        ),
        (
            "grasping finger unknown".into(),
            edit(&|p| p["grasp"]["fingers"][0] = json!("pinky")),
            "grasp.fingers[0]",
        ),
        (
            "format".into(),
            edit(&|p| p["format"] = json!("handplan.plan/0")),
            "format",
        ),
        (
            "format missing".into(),
            edit(&|p| {
                p.as_object_mut().unwrap().remove("format");
            }),
            "format",
        ),
        (
            "format a number".into(),
            edit(&|p| p["format"] = json!(1)),
            "format",
        ),
        (
            "a name with <!--<script>".into(),
            edit(&|p| p["hand"]["name"] = json!("<!--<script>")),
            "",
        ),
        ("an array".into(), b"[1, 2, 3]".to_vec(), "format"),
        ("not JSON".into(), b"plan = true".to_vec(), "JSON"),
        ("empty".into(), Vec::new(), "JSON"),
        ("binary".into(), vec![0xffu8, 0, 1, 2], "UTF-8"),
        (
            "deep nesting".into(),
            format!(
                "{{\"format\":\"handplan.plan/1\",\"x\":{}{}}}",
                "[".repeat(100_000),
                "]".repeat(100_000)
            )
            .into_bytes(),
            "plan",
        ),
        (
            "a 100 kB string".into(),
            edit(&|p| p["grasp"]["name"] = json!("x".repeat(100_000))),
            "",
        ),
    ];
    for share in [2, 3, 5, 7] {
        let cut = text.len() * share / 11;
        v.push((
            format!("truncated at {share}/11"),
            text.as_bytes()[..cut].to_vec(),
            "JSON",
        ));
    }
    v
}

/// Every command that reads a plan, on every bad plan.
pub fn plan_cases(dir: &Path) -> Vec<Case> {
    let d = folder(dir, "plans");
    let good = fixture(&d);
    let mut cases = Vec::new();
    for (k, (name, bytes, field)) in plan_mutations(&good).into_iter().enumerate() {
        let cd = folder(&d, &format!("p{k}"));
        let plan = file(&cd, "plan.json", &bytes);
        // The names with markup and the 100 kB string are valid plans: they must work, and the
        // page must carry them safely (the viewer's own test reads such a page).
        let valid = field.is_empty();
        let codes: &[i32] = if valid { &[0] } else { &[1] };
        // Each writer in a folder of its own: the leftover check must see only its own files.
        let (check_dir, view_dir, plot_dir) = (
            folder(&cd, "check"),
            folder(&cd, "view"),
            folder(&cd, "plot"),
        );
        let html = view_dir.join("v.html");
        let svg = plot_dir.join("p.svg");
        let runs: Vec<(Vec<String>, Option<&Path>, &Path)> = vec![
            (
                vec!["check".into(), arg(&plan), "--json".into()],
                None,
                check_dir.as_path(),
            ),
            (
                vec![
                    "view".into(),
                    arg(&plan),
                    "-o".into(),
                    arg(&html),
                    "--json".into(),
                ],
                Some(html.as_path()),
                view_dir.as_path(),
            ),
            (
                vec![
                    "plot".into(),
                    arg(&plan),
                    "-o".into(),
                    arg(&svg),
                    "--json".into(),
                ],
                Some(svg.as_path()),
                plot_dir.as_path(),
            ),
        ];
        for (args, output, cwd) in runs {
            let args: Vec<&str> = args.iter().map(String::as_str).collect();
            let mut case =
                Case::new(format!("plan file: {name}"), cwd, &args, codes).protecting(&plan);
            if !valid {
                case = case.naming(field);
                if let Some(out) = output {
                    case = case.leaving_absent(out);
                }
            }
            cases.push(case);
        }
        if !valid {
            let sim_dir = folder(&cd, "simulate");
            cases.push(
                Case::new(
                    format!("plan file (simulate): {name}"),
                    &sim_dir,
                    &["simulate", "--plan", &arg(&plan), "--json"],
                    &[1],
                )
                .naming(field)
                .protecting(&plan),
            );
            cases.push(
                Case::new(
                    format!("plan file (simulate --update-plan): {name}"),
                    &sim_dir,
                    &["simulate", "--plan", &arg(&plan), "--update-plan", "--json"],
                    &[1],
                )
                .naming(field)
                .protecting(&plan),
            );
        }
    }
    // Plans that are valid but that physics must refuse to run for ever or to call held.
    let cd = folder(&d, "sim-steps");
    let plan = file(&cd, "plan.json", good.to_string());
    for (step, flag_names) in [
        ("1e9", "--step-ms"),
        ("1e-6", "--step-ms"),
        ("0", "--step-ms"),
        ("-1", "--step-ms"),
        ("nan", "--step-ms"),
    ] {
        cases.push(
            Case::new(
                format!("simulate --step-ms {step}"),
                &cd,
                &[
                    "simulate",
                    "--plan",
                    &arg(&plan),
                    "--step-ms",
                    step,
                    "--json",
                ],
                &[2],
            )
            .naming(flag_names)
            .protecting(&plan),
        );
    }
    cases
}

/// Hostile chain plans (`handplan.chain-plan/2`, from `handplan grasp`): `check` and
/// `simulate --plan` refuse them naming the field, before they index or simulate anything.
pub fn chain_plan_cases(dir: &Path) -> Vec<Case> {
    let d = folder(dir, "chain-plans");
    let out = d.join("grasp.json");
    let allegro = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/hands/allegro_hand/allegro.toml"
    );
    let status = Command::new(assert_cmd::cargo::cargo_bin("handplan"))
        .args([
            "grasp",
            allegro,
            "--ball-at-mm",
            "50,10,45",
            "-o",
            &arg(&out),
        ])
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let good: Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let edit = |f: &dyn Fn(&mut Value)| {
        let mut p = good.clone();
        f(&mut p);
        p.to_string().into_bytes()
    };
    let mutations: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "a future format",
            edit(&|p| p["format"] = json!("handplan.chain-plan/9")),
            "format",
        ),
        (
            "a sample short of a joint",
            edit(&|p| {
                p["samples"][3]["q_rad"].as_array_mut().unwrap().pop();
            }),
            "samples[3]",
        ),
        (
            "a joint value that is not a number",
            edit(&|p| p["samples"][3]["q_rad"][0] = json!(null)),
            "line 1",
        ),
        (
            "time running backwards",
            edit(&|p| p["samples"][5]["t"] = json!(0.0)),
            "samples[5].t",
        ),
        (
            "a negative ball",
            edit(&|p| p["ball"]["radius_m"] = json!(-0.03)),
            "ball.radius_m",
        ),
        (
            "a turn about a zero axis",
            edit(&|p| p["turn"] = json!({"axis": [0.0, 0.0, 0.0], "angle_rad": 0.1})),
            "turn",
        ),
        (
            "a turn without its phase",
            edit(&|p| p["turn"] = json!({"axis": [0.0, 0.0, 1.0], "angle_rad": 0.1})),
            "turn",
        ),
        (
            "a zero palm normal",
            edit(&|p| p["palm_normal"] = json!([0.0, 0.0, 0.0])),
            "palm_normal",
        ),
        (
            "a phase ending before it starts",
            edit(&|p| p["phases"][1]["end_s"] = json!(-1.0)),
            "phases[1]",
        ),
        (
            "a model that is not MJCF",
            edit(&|p| p["model_mjcf"] = json!("<robot name=\"x\"/>")),
            "model_mjcf",
        ),
        (
            "a finger the model does not have",
            edit(&|p| p["fingers"][0]["tip_body"] = json!("no_such_link")),
            "tip_body",
        ),
    ];
    let mut cases = Vec::new();
    // A valid chain plan with flags physics must refuse (a step that would run for ever).
    let cd = folder(&d, "flags");
    let plan = file(&cd, "plan.json", good.to_string());
    for (flag, value) in [
        ("--step-ms", "1e-6"),
        ("--step-ms", "1e9"),
        ("--step-ms", "0"),
        ("--step-ms", "nan"),
        ("--stiffness", "-5"),
        ("--stiffness", "1e308"),
        ("--grip", "-1"),
    ] {
        cases.push(
            Case::new(
                format!("chain plan: simulate {flag} {value}"),
                &cd,
                &["simulate", "--plan", &arg(&plan), flag, value],
                &[2],
            )
            .naming(flag)
            .protecting(&plan),
        );
    }
    for (k, (name, bytes, field)) in mutations.into_iter().enumerate() {
        let cd = folder(&d, &format!("c{k}"));
        let plan = file(&cd, "plan.json", &bytes);
        for args in [
            vec!["check".to_string(), arg(&plan), "--json".into()],
            vec![
                "simulate".into(),
                "--plan".into(),
                arg(&plan),
                "--json".into(),
            ],
        ] {
            let args: Vec<&str> = args.iter().map(String::as_str).collect();
            cases.push(
                Case::new(format!("chain plan: {name}"), &cd, &args, &[1])
                    .naming(field)
                    .protecting(&plan),
            );
        }
    }
    cases
}
