//! Hostile flag values and usage errors.

use std::path::Path;

use crate::runner::{arg, file, folder, Case};

const BALL: &str = include_str!("../../../../tasks/ball.toml");

pub fn flag_cases(dir: &Path) -> Vec<Case> {
    let d = folder(dir, "flags");
    let task = file(&d, "ball.toml", BALL);
    let task = arg(&task);
    let big = "1".repeat(100_000);
    let mut cases = Vec::new();
    let mut add = |name: &str, args: &[&str], codes: &[i32], names: &str| {
        for json in [false, true] {
            let mut all: Vec<&str> = args.to_vec();
            if json {
                all.push("--json");
            }
            let mut case = Case::new(format!("flags: {name}"), &d, &all, codes);
            if !names.is_empty() {
                case = case.naming(names);
            }
            cases.push(case);
        }
    };
    // fk
    for (joints, codes, names) in [
        ("nan,1.5,0", &[2][..], "--joints"),
        ("inf,1.5,0", &[2], "--joints"),
        ("0,1.5", &[2], "--joints"),
        ("0,1.5,0,0", &[2], "--joints"),
        ("a,b,c", &[2], "--joints"),
        ("", &[2], "--joints"),
        (",,", &[2], "--joints"),
        ("1e308,1e308,1e308", &[0], ""),
        ("-0,-0,-0", &[0], ""),
        (big.as_str(), &[2], "--joints"),
    ] {
        add(
            &format!(
                "fk --joints {}",
                joints.chars().take(20).collect::<String>()
            ),
            &["fk", "--finger", "index", "--joints", joints],
            codes,
            names,
        );
    }
    for finger in ["99", "-1", "pinky", "th\u{1b}[31mumb", "", "1.5"] {
        add(
            &format!("fk --finger {finger:?}"),
            &["fk", "--finger", finger, "--joints", "0,1.5,0"],
            &[2],
            "unknown finger",
        );
    }
    add(
        "fk --finger 1 is the index",
        &["fk", "--finger", "1", "--joints", "0,1.5,0"],
        &[0],
        "",
    );
    add(
        "fk --frame bogus",
        &[
            "fk", "--finger", "0", "--joints", "0,1.5,0", "--frame", "bogus",
        ],
        &[2],
        "frame",
    );
    add(
        "fk without --joints",
        &["fk", "--finger", "0"],
        &[2],
        "joints",
    );
    // ik
    for (point, codes, names) in [
        ("nan,0,0", &[2][..], "--point"),
        ("1e308,0,0", &[1], "reach"),
        ("0,0", &[2], "--point"),
        ("x,y,z", &[2], "--point"),
        (big.as_str(), &[2], "--point"),
        ("0.3,0,0", &[1], "base frame"),
    ] {
        add(
            &format!("ik --point {}", point.chars().take(20).collect::<String>()),
            &["ik", "--finger", "thumb", "--point", point],
            codes,
            names,
        );
    }
    add(
        "ik --near nan",
        &[
            "ik",
            "--finger",
            "0",
            "--point",
            "0.02,0.03,0.12",
            "--near",
            "nan,0,0",
        ],
        &[2],
        "--near",
    );
    add(
        "ik --point and --points-file",
        &[
            "ik",
            "--finger",
            "0",
            "--point",
            "0,0,0",
            "--points-file",
            "p.csv",
        ],
        &[2],
        "",
    );
    add("ik without a point", &["ik", "--finger", "0"], &[2], "");
    // simulate
    for (flag, value, names) in [
        ("--step-ms", "1e9", "--step-ms"),
        ("--step-ms", "1e-6", "--step-ms"),
        ("--step-ms", "-1", "--step-ms"),
        ("--friction", "-1", "--friction"),
        ("--friction", "nan", "--friction"),
        ("--friction", "1e9", "--friction"),
        ("--grip", "-5", "--grip"),
        ("--grip", "1e308", "--grip"),
        ("--stiffness", "-1", "--stiffness"),
        ("--stiffness", "1e300", "--stiffness"),
        ("--ball-mass", "0", "--ball-mass"),
        ("--ball-mass", "1e308", "--ball-mass"),
        ("--palm", "diagonal", "palm"),
        ("--step-ms", "abc", "step-ms"),
        ("--friction", &"a".repeat(100_000), "friction"),
        ("--grip", &"9".repeat(400), "--grip"),
    ] {
        add(
            &format!("simulate {flag} {value}"),
            &["simulate", &task, flag, value],
            &[2],
            names,
        );
    }
    add(
        "simulate --update-plan with a task",
        &["simulate", &task, "--update-plan"],
        &[2],
        "--plan",
    );
    add(
        "simulate a task and a plan",
        &["simulate", &task, "--plan", "x.json"],
        &[2],
        "",
    );
    add("simulate nothing", &["simulate"], &[2], "");
    // usage
    add("no command", &[], &[2], "");
    add("unknown command", &["fly"], &[2], "fly");
    add("unknown flag", &["model", "--colour"], &[2], "colour");
    add("plan without -o", &["plan", &task], &[2], "output");
    add(
        "plan without a task",
        &["plan", "-o", "p.json"],
        &[2],
        "TASK",
    );
    add(
        "export --format sdf",
        &["export", "--format", "sdf", "-o", "m.sdf"],
        &[2],
        "sdf",
    );
    add(
        "export --hand and --task",
        &[
            "export", "--format", "mjcf", "--hand", "h.toml", "--task", &task, "-o", "m.xml",
        ],
        &[2],
        "",
    );
    add(
        "check a missing plan",
        &["check", "missing.json"],
        &[1],
        "missing.json",
    );
    add(
        "view a missing plan",
        &["view", "missing.json", "-o", "v.html"],
        &[1],
        "missing.json",
    );
    add(
        "plot to .gif",
        &["plot", "missing.json", "-o", "p.gif"],
        &[1],
        "",
    );
    add("demo into a file", &["demo", "--out", &task], &[1], "");
    // grasp (a hand of any fingers): the ball's place, size, mass and friction, and the hand
    let allegro = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/hands/allegro_hand/allegro.toml"
    );
    for (at, codes, names) in [
        ("nan,10,45", &[2][..], "--ball-at-mm"),
        ("inf,10,45", &[2], "--ball-at-mm"),
        ("50,10", &[2], "--ball-at-mm"),
        ("", &[2], "--ball-at-mm"),
        (big.as_str(), &[2], "--ball-at-mm"),
        ("1e308,0,0", &[1], "out of its reach"),
    ] {
        add(
            &format!(
                "grasp --ball-at-mm {}",
                at.chars().take(20).collect::<String>()
            ),
            &["grasp", allegro, "--ball-at-mm", at, "-o", "g.json"],
            codes,
            names,
        );
    }
    for (flag, value, code, names) in [
        ("--ball-radius-mm", "nan", 2, "--ball-radius-mm"),
        ("--ball-radius-mm", "-30", 2, "--ball-radius-mm"),
        ("--ball-radius-mm", "0", 2, "--ball-radius-mm"),
        ("--ball-radius-mm", "1e308", 1, "out of its reach"),
        ("--ball-radius-mm", "-1e308", 2, "--ball-radius-mm"),
        ("--mass-kg", "0", 2, "--mass-kg"),
        ("--mass-kg", "inf", 2, "--mass-kg"),
        ("--friction", "nan", 1, "friction"),
        ("--friction", "-1", 1, "friction"),
    ] {
        add(
            &format!("grasp {flag} {value}"),
            &[
                "grasp",
                allegro,
                "--ball-at-mm",
                "50,10,45",
                flag,
                value,
                "-o",
                "g.json",
            ],
            &[code],
            names,
        );
    }
    add(
        "grasp a missing hand file",
        &["grasp", "missing.toml", "--ball-at-mm", "0,0,0"],
        &[1],
        "missing.toml",
    );
    add(
        "grasp with a task for a hand",
        &["grasp", &task, "--ball-at-mm", "0,0,0"],
        &[1],
        "MJCF hand file",
    );
    cases
}
