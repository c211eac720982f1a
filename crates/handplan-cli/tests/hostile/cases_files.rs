//! Hostile hand, task and points files.

use std::path::Path;

use crate::runner::{arg, file, folder, mutate, Case};

const BH4: &str = include_str!("../../../../models/bh4.toml");
const BALL: &str = include_str!("../../../../tasks/ball.toml");

/// `(name, mutated hand file, the field the message must name)`.
fn hand_mutations() -> Vec<(String, String, &'static str)> {
    let m = |from: &str, to: &str| mutate(BH4, from, to);
    let defaults_coupling = "coupling = 0.6666666666666666";
    let links = "link_lengths_m = [0.054, 0.0384, 0.0267]";
    let tip = "tip_radius_m = 0.012";
    let radii = "link_radii_m = [0.0095, 0.0095, 0.0095]";
    let stiff = "joint_stiffness_nm_per_rad = [10.0, 10.0, 10.0, 10.0]";
    let damp = "joint_damping_nms_per_rad = [0.1, 0.1, 0.1, 0.1]";
    let theta2 = "[1.3748, 3.1808]";
    let palm_half = "half_extents_m = [0.11, 0.11, 0.01]";
    let palm_centre = "center_m = [0.0, 0.0, -0.01]";
    let thumb_name = "name = \"thumb\"";
    let thumb_base = "base_xyz_m = [-0.09, 0.0, 0.015]";
    let thumb_rpy = "base_rpy_deg = [0.0, 0.0, 180.0]";
    let mut v: Vec<(String, String, &'static str)> = vec![
        (
            "coupling 1e14".into(),
            m(defaults_coupling, "coupling = 1e14"),
            "coupling",
        ),
        (
            "coupling 1e8".into(),
            m(defaults_coupling, "coupling = 1e8"),
            "coupling",
        ),
        (
            "coupling nan".into(),
            m(defaults_coupling, "coupling = nan"),
            "coupling",
        ),
        (
            "coupling -inf".into(),
            m(defaults_coupling, "coupling = -inf"),
            "coupling",
        ),
        (
            "coupling string".into(),
            m(defaults_coupling, "coupling = \"2/3\""),
            "finger_defaults.coupling",
        ),
        (
            "coupling boolean".into(),
            m(defaults_coupling, "coupling = true"),
            "finger_defaults.coupling",
        ),
        (
            "links 1e308".into(),
            m(links, "link_lengths_m = [1e308, 0.0384, 0.0267]"),
            "link_lengths_m",
        ),
        (
            "links zero".into(),
            m(links, "link_lengths_m = [0.0, 0.0384, 0.0267]"),
            "link_lengths_m",
        ),
        (
            "links negative".into(),
            m(links, "link_lengths_m = [0.054, -0.0384, 0.0267]"),
            "link_lengths_m",
        ),
        (
            "links short".into(),
            m(links, "link_lengths_m = [0.054, 0.0384]"),
            "finger_defaults.link_lengths_m",
        ),
        (
            "links long".into(),
            m(links, "link_lengths_m = [0.054, 0.0384, 0.0267, 0.01]"),
            "finger_defaults.link_lengths_m",
        ),
        (
            "links strings".into(),
            m(links, "link_lengths_m = [\"a\", 0.0384, 0.0267]"),
            "finger_defaults.link_lengths_m",
        ),
        (
            "links nan".into(),
            m(links, "link_lengths_m = [nan, 0.0384, 0.0267]"),
            "link_lengths_m",
        ),
        (
            "links 11 m".into(),
            m(links, "link_lengths_m = [11.0, 0.0384, 0.0267]"),
            "link_lengths_m",
        ),
        (
            "tip negative".into(),
            m(tip, "tip_radius_m = -0.012"),
            "tip_radius_m",
        ),
        (
            "tip 1e9".into(),
            m(tip, "tip_radius_m = 1e9"),
            "tip_radius_m",
        ),
        (
            "tip table".into(),
            m(tip, "tip_radius_m = { r = 1 }"),
            "finger_defaults.tip_radius_m",
        ),
        (
            "radii negative".into(),
            m(radii, "link_radii_m = [-0.0095, 0.0095, 0.0095]"),
            "link_radii_m",
        ),
        (
            "radii inf".into(),
            m(radii, "link_radii_m = [inf, 0.0095, 0.0095]"),
            "link_radii_m",
        ),
        (
            "stiffness negative".into(),
            m(
                stiff,
                "joint_stiffness_nm_per_rad = [-10.0, 10.0, 10.0, 10.0]",
            ),
            "joint_stiffness_nm_per_rad",
        ),
        (
            "stiffness 1e300".into(),
            m(
                stiff,
                "joint_stiffness_nm_per_rad = [1e300, 10.0, 10.0, 10.0]",
            ),
            "joint_stiffness_nm_per_rad",
        ),
        (
            "damping nan".into(),
            m(damp, "joint_damping_nms_per_rad = [nan, 0.1, 0.1, 0.1]"),
            "joint_damping_nms_per_rad",
        ),
        (
            "damping short".into(),
            m(damp, "joint_damping_nms_per_rad = [0.1, 0.1]"),
            "finger_defaults.joint_damping_nms_per_rad",
        ),
        (
            "range reversed".into(),
            m(theta2, "[3.1808, 1.3748]"),
            "joint_ranges_rad",
        ),
        (
            "range nan".into(),
            m(theta2, "[nan, 3.1808]"),
            "joint_ranges_rad",
        ),
        (
            "range inf".into(),
            m(theta2, "[1.3748, inf]"),
            "joint_ranges_rad",
        ),
        (
            "range three turns".into(),
            m(theta2, "[-9.0, 9.0]"),
            "joint_ranges_rad",
        ),
        (
            "range one number".into(),
            m(theta2, "[1.3748]"),
            "finger_defaults.joint_ranges_rad",
        ),
        (
            "ranges both units".into(),
            m(
                radii,
                &format!("{radii}\njoint_ranges_deg = [[0, 1], [0, 1], [0, 1], [0, 1]]"),
            ),
            "joint_ranges_deg",
        ),
        (
            "palm half extents negative".into(),
            m(palm_half, "half_extents_m = [-0.11, 0.11, 0.01]"),
            "palm.half_extents_m",
        ),
        (
            "palm half extents 1e308".into(),
            m(palm_half, "half_extents_m = [1e308, 0.11, 0.01]"),
            "palm.half_extents_m",
        ),
        (
            "palm centre nan".into(),
            m(palm_centre, "center_m = [nan, 0.0, -0.01]"),
            "palm.center_m",
        ),
        (
            "palm shape".into(),
            m("shape = \"box\"", "shape = \"sphere\""),
            "palm",
        ),
        (
            "finger name empty".into(),
            m(thumb_name, "name = \"\""),
            "fingers[0].name",
        ),
        (
            "finger name twice".into(),
            m(thumb_name, "name = \"index\""),
            "fingers[1].name",
        ),
        (
            "finger name a number".into(),
            m(thumb_name, "name = \"1\""),
            "fingers[0].name",
        ),
        (
            "finger name ESC".into(),
            m(thumb_name, "name = \"th\\u001b[31mumb\""),
            "fingers[0].name",
        ),
        (
            "finger name 200 chars".into(),
            m(thumb_name, &format!("name = \"{}\"", "t".repeat(200))),
            "fingers[0].name",
        ),
        (
            "finger name spaces".into(),
            m(thumb_name, "name = \" thumb\""),
            "fingers[0].name",
        ),
        (
            "base 1e308".into(),
            m(thumb_base, "base_xyz_m = [1e308, 0.0, 0.015]"),
            "fingers[0].base_xyz_m",
        ),
        (
            "base nan".into(),
            m(thumb_base, "base_xyz_m = [nan, 0.0, 0.015]"),
            "fingers[0].base_xyz_m",
        ),
        ("base missing".into(), m(thumb_base, ""), "base_xyz_m"),
        (
            "rpy nan".into(),
            m(thumb_rpy, "base_rpy_deg = [nan, 0.0, 180.0]"),
            "fingers[0].base_rpy",
        ),
        (
            "rpy both units".into(),
            m(
                thumb_rpy,
                "base_rpy_deg = [0.0, 0.0, 180.0]\nbase_rpy_rad = [0.0, 0.0, 3.14]",
            ),
            "fingers[0].base_rpy_deg",
        ),
        (
            "format".into(),
            m("handplan.hand/1", "handplan.hand/9"),
            "format",
        ),
        (
            "format missing".into(),
            m("format = \"handplan.hand/1\"", ""),
            "format",
        ),
        ("name missing".into(), m("name = \"bh4\"", ""), "name"),
        (
            "duplicate key".into(),
            m(tip, "tip_radius_m = 0.012\ntip_radius_m = 0.013"),
            "finger_defaults.tip_radius_m",
        ),
        (
            "unknown key".into(),
            m(tip, "tip_radius_m = 0.012\ntip_raduis_m = 0.01"),
            "finger_defaults.tip_raduis_m",
        ),
        (
            "no fingers".into(),
            BH4.split("[[fingers]]").next().unwrap().to_string() + "fingers = []\n",
            "fingers",
        ),
        ("empty file".into(), String::new(), "format"),
        (
            "not TOML".into(),
            "{\"format\": \"handplan.hand/1\"}".into(),
            "TOML",
        ),
        (
            "deep nesting".into(),
            format!(
                "format = \"handplan.hand/1\"\nx = {}{}\n",
                "[".repeat(5000),
                "]".repeat(5000)
            ),
            "hand",
        ),
    ];
    // Truncations at several points: a typed error (or, where the cut is harmless, a hand).
    for cut in [10, 100, 700, 1500, 2000, 2600, 3000] {
        if cut < BH4.len() {
            v.push((
                format!("truncated at byte {cut}"),
                BH4[..cut].to_string(),
                "",
            ));
        }
    }
    v
}

/// Bad hand files through every command that loads a hand.
pub fn hand_cases(dir: &Path) -> Vec<Case> {
    let mut cases = Vec::new();
    for (k, (name, text, field)) in hand_mutations().into_iter().enumerate() {
        let d = folder(dir, &format!("hand{k}"));
        let hand = file(&d, "hand.toml", &text);
        // Each run in a folder of its own: the leftover check must see only its own files.
        let out = folder(&d, "export");
        let codes: &[i32] = if name.starts_with("truncated") {
            &[0, 1]
        } else {
            &[1]
        };
        let runs: Vec<Vec<String>> = vec![
            vec!["model".into(), "--hand".into(), arg(&hand), "--json".into()],
            vec![
                "fk".into(),
                "--finger".into(),
                "0".into(),
                "--joints".into(),
                "0,1.57,0".into(),
                "--hand".into(),
                arg(&hand),
                "--json".into(),
            ],
            vec![
                "export".into(),
                "--format".into(),
                "mjcf".into(),
                "--hand".into(),
                arg(&hand),
                "-o".into(),
                arg(&out.join("m.xml")),
            ],
        ];
        for (r, args) in runs.into_iter().enumerate() {
            let args: Vec<&str> = args.iter().map(String::as_str).collect();
            let cwd = if r == 2 { out.clone() } else { d.clone() };
            let mut case =
                Case::new(format!("hand file: {name}"), &cwd, &args, codes).protecting(&hand);
            if r == 2 && codes == [1] {
                case = case.leaving_absent(&out.join("m.xml"));
            }
            if !field.is_empty() {
                case = case.naming(field);
            }
            cases.push(case);
        }
    }
    // Not a file, not UTF-8, too large.
    let d = folder(dir, "hand-special");
    let binary = file(&d, "binary.toml", [0xffu8, 0xfe, 0x00, 0x01, b'\n', 0x80]);
    let big = file(&d, "big.toml", vec![b'#'; 17 << 20]);
    for (name, path, names) in [
        ("a folder", d.join("sub"), "folder"),
        ("missing", d.join("nope.toml"), "nope.toml"),
        ("binary", binary, "UTF-8"),
        ("17 MB", big, "larger than"),
    ] {
        std::fs::create_dir_all(d.join("sub")).unwrap();
        cases.push(
            Case::new(
                format!("hand file: {name}"),
                &d,
                &["model", "--hand", &arg(&path), "--json"],
                &[1],
            )
            .naming(names),
        );
    }
    cases
}

/// `(name, mutated task file, the field the message must name, exit codes)`.
fn task_mutations() -> Vec<(String, String, &'static str, Vec<i32>)> {
    let m = |from: &str, to: &str| mutate(BALL, from, to);
    let bad = vec![1];
    let radius = "radius_m = 0.035";
    let centre = "center_m = [0.0, 0.0, 0.115]";
    let kind = "type = \"auto\"";
    let clearance = "pregrasp_clearance_m = 0.015";
    let rotation = "rotation_xyz_deg = [0.0, 0.0, 10.0]";
    let translation = "translation_m = [0.0, 0.0, 0.005]";
    let rate = "rate_hz = 100";
    let mut v = vec![
        ("radius 0", m(radius, "radius_m = 0.0"), "object.radius_m"),
        ("radius negative", m(radius, "radius_m = -0.035"), "object.radius_m"),
        ("radius 1e308", m(radius, "radius_m = 1e308"), "object.radius_m"),
        ("radius nan", m(radius, "radius_m = nan"), "object.radius_m"),
        ("radius string", m(radius, "radius_m = \"big\""), "object.radius_m"),
        ("radius missing", m(radius, ""), "object.radius_m"),
        ("centre nan", m(centre, "center_m = [nan, 0.0, 0.115]"), "object.center_m"),
        ("centre short", m(centre, "center_m = [0.0, 0.115]"), "object.center_m"),
        ("centre 1e308", m(centre, "center_m = [1e308, 0.0, 0.115]"), "object.center_m"),
        ("shape cube", m("shape = \"sphere\"", "shape = \"cube\""), "object.shape"),
        ("grasp type 13.5", m(kind, "type = 13.5"), "grasp.type"),
        ("grasp type 99", m(kind, "type = 99"), "grasp.type"),
        ("grasp type -1", m(kind, "type = -1"), "grasp.type"),
        ("grasp type bogus", m(kind, "type = \"bogus\""), "grasp.type"),
        ("grasp type array", m(kind, "type = [13]"), "grasp.type"),
        ("grasp type ESC", m(kind, "type = \"\\u001b[2J\""), "grasp.type"),
        ("clearance negative", m(clearance, "pregrasp_clearance_m = -0.015"), "grasp.pregrasp_clearance_m"),
        ("clearance 1 m", m(clearance, "pregrasp_clearance_m = 1.0"), "grasp.pregrasp_clearance_m"),
        ("plane height 1e308", m(clearance, "pregrasp_clearance_m = 0.015\nplane_height_m = 1e308"), "plane_height_m"),
        ("azimuths nan", m(clearance, "pregrasp_clearance_m = 0.015\nfinger_azimuths_deg = [nan, 60, 0, -60]"), "finger_azimuths_deg"),
        ("azimuths both units", m(clearance, "pregrasp_clearance_m = 0.015\nfinger_azimuths_deg = [180, 60, 0, -60]\nfinger_azimuths_rad = [3, 1, 0, -1]"), "finger_azimuths_deg"),
        ("azimuths too few", m(clearance, "pregrasp_clearance_m = 0.015\nfinger_azimuths_deg = [180, 60]"), "azimuths"),
        ("rotation 1e308", m(rotation, "rotation_xyz_deg = [0.0, 0.0, 1e308]"), "operation.rotation_xyz"),
        ("rotation nan", m(rotation, "rotation_xyz_deg = [0.0, nan, 10.0]"), "operation.rotation_xyz_deg"),
        ("rotation 200 deg", m(rotation, "rotation_xyz_deg = [0.0, 0.0, 200.0]"), "operation.rotation_xyz"),
        ("rotation both units", m(rotation, "rotation_xyz_deg = [0.0, 0.0, 10.0]\nrotation_xyz_rad = [0.0, 0.0, 0.1]"), "operation.rotation_xyz_deg"),
        ("translation 1e308", m(translation, "translation_m = [1e308, 0.0, 0.0]"), "operation"),
        ("translation 1 m", m(translation, "translation_m = [1.0, 0.0, 0.0]"), "operate"),
        ("contact sliding", m("contact = \"rolling\"", "contact = \"sliding\""), "operation.contact"),
        ("base point nan", m(rotation, "rotation_xyz_deg = [0.0, 0.0, 10.0]\nbase_point_m = [nan, 0, 0]"), "operation.base_point_m"),
        ("approach 0", m("approach_s = 1.0", "approach_s = 0.0"), "timing.approach_s"),
        ("grasp -1", m("grasp_s = 0.5", "grasp_s = -1.0"), "timing.grasp_s"),
        ("operate 1e308", m("operate_s = 1.5", "operate_s = 1e308"), "timing.operate_s"),
        ("rate -100", m(rate, "rate_hz = -100"), "timing.rate_hz"),
        ("rate 0", m(rate, "rate_hz = 0"), "timing.rate_hz"),
        ("rate 1e9", m(rate, "rate_hz = 1e9"), "timing.rate_hz"),
        ("rate nan", m(rate, "rate_hz = nan"), "timing.rate_hz"),
        ("too many samples", m(rate, "rate_hz = 100000").replace("return_s = 1.0", "return_s = 600.0"), "timing.rate_hz"),
        ("speed 0", m("max_joint_speed_rad_s = 4.0", "max_joint_speed_rad_s = 0.0"), "timing.max_joint_speed_rad_s"),
        ("speed tiny", m("max_joint_speed_rad_s = 4.0", "max_joint_speed_rad_s = 1e-9"), "max_joint_speed"),
        ("palm rpy nan", m("palm_rpy_deg = [180.0, 0.0, 0.0]", "palm_rpy_deg = [nan, 0.0, 0.0]"), "world.palm_rpy_deg"),
        ("palm xyz 1e308", m("palm_xyz_m = [0.0, 0.0, 0.0]", "palm_xyz_m = [1e308, 0.0, 0.0]"), "world.palm_xyz_m"),
        ("palm rpy both", m("palm_rpy_deg = [180.0, 0.0, 0.0]", "palm_rpy_deg = [180.0, 0.0, 0.0]\npalm_rpy_rad = [3.1, 0, 0]"), "world.palm_rpy_deg"),
        ("mass 0", m("mass_kg = 0.1", "mass_kg = 0.0"), "object.mass_kg"),
        ("mass 1e308", m("mass_kg = 0.1", "mass_kg = 1e308"), "object.mass_kg"),
        ("friction negative", m("friction = 1.0", "friction = -1.0"), "object.friction"),
        ("friction 100", m("friction = 1.0", "friction = 100.0"), "object.friction"),
        ("restitution 2", m("restitution = 0.0", "restitution = 2.0"), "object.restitution"),
        ("hand empty", m("hand = \"bh4\"", "hand = \"\""), "hand"),
        ("hand missing file", m("hand = \"bh4\"", "hand = \"no-such-hand.toml\""), "no-such-hand.toml"),
        ("hand bh5", m("hand = \"bh4\"", "hand = \"bh5.toml\""), "bh5.toml"),
        ("hand a folder", m("hand = \"bh4\"", "hand = \".\""), "folder"),
        ("format", m("handplan.task/1", "handplan.task/0"), "format"),
        ("object missing", BALL.replace("[object]", "[thing]"), "thing"),
        ("unknown section", m("[world]", "[universe]"), "universe"),
        ("duplicate key", m(radius, "radius_m = 0.035\nradius_m = 0.04"), "object.radius_m"),
        ("syntax", m(radius, "radius_m = "), "object.radius_m"),
        ("empty", String::new(), "format"),
    ]
    .into_iter()
    .map(|(n, t, f)| (n.to_string(), t, f, bad.clone()))
    .collect::<Vec<_>>();
    for cut in [50, 400, 900, 1400, 2000] {
        if cut < BALL.len() {
            v.push((
                format!("truncated at {cut}"),
                BALL[..cut].to_string(),
                "",
                vec![0, 1],
            ));
        }
    }
    v
}

/// Bad task files through `plan` and `export --task`.
pub fn task_cases(dir: &Path) -> Vec<Case> {
    let mut cases = Vec::new();
    for (k, (name, text, field, codes)) in task_mutations().into_iter().enumerate() {
        let d = folder(dir, &format!("task{k}"));
        let task = file(&d, "task.toml", &text);
        let plan_dir = folder(&d, "plan");
        let export_dir = folder(&d, "export");
        let out = plan_dir.join("plan.json");
        let mut plan = Case::new(
            format!("task file: {name}"),
            &plan_dir,
            &[
                "plan",
                &arg(&task),
                "-o",
                &arg(&out),
                "--no-check",
                "--json",
            ],
            &codes,
        )
        .protecting(&task);
        if codes == [1] {
            plan = plan.leaving_absent(&out);
        }
        let model = export_dir.join("m.xml");
        let mut export = Case::new(
            format!("task file (export): {name}"),
            &export_dir,
            &[
                "export",
                "--format",
                "mjcf",
                "--task",
                &arg(&task),
                "-o",
                &arg(&model),
            ],
            &[0, 1],
        )
        .protecting(&task);
        if !field.is_empty() {
            plan = plan.naming(field);
        }
        if codes == [1]
            && !field.is_empty()
            && !name.contains("translation")
            && !name.contains("azimuths too few")
            && !name.contains("speed tiny")
        {
            // Whatever the planner would say, these are refused when the task is read.
            export = export.naming(field).leaving_absent(&model);
            export.codes = vec![1];
        }
        cases.push(plan);
        cases.push(export);
    }
    cases
}

/// Bad points files for batch IK.
pub fn points_cases(dir: &Path) -> Vec<Case> {
    let d = folder(dir, "points");
    let inputs: Vec<(&str, Vec<u8>)> = vec![
        (
            "not UTF-8 on line 2",
            b"0.02,0.03,0.12\n\xff\xfe,0,0\n0.02,0.03,0.12\n".to_vec(),
        ),
        ("nan first", b"nan,0,0\n0.02,0.03,0.12\n".to_vec()),
        ("inf first", b"inf,0,0\n".to_vec()),
        ("empty", Vec::new()),
        ("header only", b"x,y,z\n".to_vec()),
        ("CRLF", b"x,y,z\r\n0.02,0.03,0.12\r\n".to_vec()),
        ("NUL bytes", vec![0u8; 4096]),
        ("one 2 MB line", vec![b'1'; 2 << 20]),
        (
            "junk",
            b"a,b,c\n1,2\n1,2,3,4\n,,\n1e400,0,0\n-0,-0,-0\n".to_vec(),
        ),
        ("huge numbers", b"1e308,1e308,1e308\n".to_vec()),
    ];
    let mut cases = Vec::new();
    for (k, (name, bytes)) in inputs.into_iter().enumerate() {
        let points = file(&d, &format!("p{k}.csv"), bytes);
        for json in [false, true] {
            let mut args = vec![
                "ik".to_string(),
                "--finger".into(),
                "index".into(),
                "--points-file".into(),
                arg(&points),
            ];
            if json {
                args.push("--json".into());
            }
            let args: Vec<&str> = args.iter().map(String::as_str).collect();
            cases.push(
                Case::new(format!("points file: {name}"), &d, &args, &[0]).protecting(&points),
            );
        }
    }
    let points = file(&d, "good.csv", b"0.02,0.03,0.12\n");
    cases.push(
        Case::new(
            "points file: missing",
            &d,
            &[
                "ik",
                "--finger",
                "index",
                "--points-file",
                &arg(&d.join("none.csv")),
                "--json",
            ],
            &[1],
        )
        .naming("none.csv"),
    );
    cases.push(
        Case::new(
            "points file: output in a missing folder",
            &d,
            &[
                "ik",
                "--finger",
                "index",
                "--points-file",
                &arg(&points),
                "-o",
                &arg(&d.join("no/dir/out.jsonl")),
                "--json",
            ],
            &[1],
        )
        .naming("out.jsonl"),
    );
    cases.push(
        Case::new(
            "points file: output onto its input",
            &d,
            &[
                "ik",
                "--finger",
                "index",
                "--points-file",
                &arg(&points),
                "-o",
                &arg(&points),
                "--json",
            ],
            &[2],
        )
        .protecting(&points),
    );
    cases
}
