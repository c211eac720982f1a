use super::figures::decimate;
use super::*;
// The `png` crate, not the sibling `png` module that `super::*` brings in.
use ::png;
use serde_json::json;
use std::process::Command;

/// A plan from `tools/viewer-test/make_plan.py` (the workspace's synthetic plan generator).
fn make_plan(args: &[&str]) -> Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tools/viewer-test/make_plan.py");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("plan.json");
    let status = Command::new("python3")
        .arg(&script)
        .arg(&out)
        .args(args)
        .status()
        .unwrap_or_else(|e| panic!("python3 {} did not run: {e}", script.display()));
    assert!(status.success(), "make_plan.py failed");
    serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap()
}

/// Adds `checks.physics.force_series`: one entry per finger, a ramp with a one-sample spike.
fn with_forces(mut plan: Value) -> Value {
    let t: Vec<f64> = plan["samples"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["t"].as_f64().unwrap())
        .collect();
    let n = t.len();
    let names: Vec<String> = plan["hand"]["fingers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["name"].as_str().unwrap().to_owned())
        .collect();
    let forces: Vec<Value> = names
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let normal: Vec<f64> = (0..n)
                .map(|i| {
                    let s = i as f64 / (n - 1).max(1) as f64;
                    let base =
                        2.0 * (std::f64::consts::PI * s).sin().max(0.0) * (1.0 + 0.1 * k as f64);
                    if i == n / 2 {
                        base + 5.0
                    } else {
                        base
                    }
                })
                .collect();
            let friction: Vec<f64> = normal.iter().map(|x| 0.3 * x).collect();
            json!({"finger": name, "t": t, "normal_n": normal, "friction_n": friction})
        })
        .collect();
    plan["checks"]["physics"]["force_series"] = Value::Array(forces);
    plan
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// The trimmed contents of every `<text>` element.
fn svg_texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .filter_map(|t| {
            let body = &t[t.find('>')? + 1..];
            Some(body[..body.find("</text>")?].trim().to_owned())
        })
        .collect()
}

fn decode_png(path: &Path) -> (u32, u32, Vec<u8>) {
    let bytes = std::fs::read(path).unwrap();
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

#[test]
fn svg_figures_carry_the_names_and_labels() {
    let plan = with_forces(make_plan(&["--duration", "4", "--rate", "100"]));
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("plan.svg");
    let written = plot_plan(&plan, &out).unwrap();
    let expect = ["plan.svg", "plan-tips.svg", "plan-forces.svg"].map(|n| dir.path().join(n));
    assert_eq!(written, expect);
    // Nothing else in the folder: no temp file left behind.
    assert_eq!(
        files_in(dir.path()),
        ["plan-forces.svg", "plan-tips.svg", "plan.svg"]
    );

    let read = |p: &Path| {
        let svg = std::fs::read_to_string(p).unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert!(svg.contains(r#"width="1200""#) && svg.contains(r#"height="900""#));
        svg_texts(&svg)
    };
    let (joints, tips, forces) = (read(&expect[0]), read(&expect[1]), read(&expect[2]));
    for finger in ["thumb", "index", "middle", "ring"] {
        let has = |texts: &[String]| texts.iter().any(|t| t == finger);
        assert!(has(&joints), "joint figure lacks {finger}");
        assert!(has(&tips), "tips figure lacks {finger}");
        assert!(has(&forces), "force figure lacks {finger}");
    }
    for phase in ["approach", "grasp", "operate", "return"] {
        // Once per panel.
        let count = |texts: &[String]| texts.iter().filter(|t| *t == phase).count();
        assert_eq!(count(&joints), 4, "joint figure: phase {phase}");
        assert_eq!(count(&forces), 4, "force figure: phase {phase}");
    }
    for label in ["time (s)", "angle (rad)", "θ1", "θ4", "Joint angles — bh4"] {
        assert!(
            joints.iter().any(|t| t == label),
            "joint figure lacks {label}"
        );
    }
    for label in [
        "x (m)",
        "y (m)",
        "z (m)",
        "top view (x–y)",
        "side view (x–z)",
        "contact target",
        "pre-grasp target",
    ] {
        assert!(tips.iter().any(|t| t == label), "tips figure lacks {label}");
    }
    for label in ["time (s)", "force (N)", "normal", "friction"] {
        assert!(
            forces.iter().any(|t| t == label),
            "force figure lacks {label}"
        );
    }
}

#[test]
fn png_figures_decode_at_full_size_with_text() {
    let plan = make_plan(&["--duration", "4", "--rate", "100"]);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p.PNG");
    let written = plot_plan(&plan, &out).unwrap();
    // No forces in this plan: two figures, the extension kept as given.
    assert_eq!(
        written,
        [dir.path().join("p.PNG"), dir.path().join("p-tips.PNG")]
    );
    assert_eq!(files_in(dir.path()), ["p-tips.PNG", "p.PNG"]);
    for path in &written {
        let (w, h, rgb) = decode_png(path);
        assert_eq!((w, h), SIZE);
        let first = &rgb[..3];
        assert!(
            rgb.chunks(3).any(|px| px != first),
            "{} is one colour",
            path.display()
        );
        // The title band (above the legend) holds only the title: dark pixels there are text.
        let band = &rgb[(12 * w * 3) as usize..(44 * w * 3) as usize];
        let dark = band
            .chunks(3)
            .filter(|px| px.iter().all(|&c| c < 100))
            .count();
        assert!(
            dark > 200,
            "{}: no title text drawn ({dark} dark pixels)",
            path.display()
        );
        // Several colours: the finger/joint palette is in use.
        for c in &PALETTE[..4] {
            let hits = rgb.chunks(3).filter(|px| px == &[c.0, c.1, c.2]).count();
            assert!(
                hits > 50,
                "{}: colour {c:?} barely used ({hits} px)",
                path.display()
            );
        }
    }
    std::fs::copy(
        &written[0],
        std::env::temp_dir().join("handplan-plot-sample.png"),
    )
    .ok();
    std::fs::copy(
        &written[1],
        std::env::temp_dir().join("handplan-plot-sample-tips.png"),
    )
    .ok();
}

#[test]
fn png_forces_figure() {
    let plan = with_forces(make_plan(&["--duration", "4", "--rate", "100"]));
    let dir = tempfile::tempdir().unwrap();
    let written = plot_plan(&plan, &dir.path().join("f.png")).unwrap();
    assert_eq!(written.len(), 3);
    let (w, h, rgb) = decode_png(&written[2]);
    assert_eq!((w, h), SIZE);
    assert!(rgb.chunks(3).any(|px| px != [255, 255, 255]));
    std::fs::copy(
        &written[2],
        std::env::temp_dir().join("handplan-plot-sample-forces.png"),
    )
    .ok();
}

#[test]
fn a_long_plan_is_decimated_to_a_bounded_size() {
    let plan = with_forces(make_plan(&["--duration", "20", "--rate", "1000"]));
    assert_eq!(plan["samples"].as_array().unwrap().len(), 20_001);
    let dir = tempfile::tempdir().unwrap();
    let written = plot_plan(&plan, &dir.path().join("big.svg")).unwrap();
    assert_eq!(written.len(), 3);
    for p in &written {
        let len = std::fs::metadata(p).unwrap().len();
        assert!(len < 3_000_000, "{} is {len} bytes", p.display());
        assert!(len > 10_000, "{} is only {len} bytes", p.display());
    }
    // The one-sample force spike at the middle survives decimation: its peak (>= 5 N above
    // the ramp) sets the force axis, so a tick label of at least 6 N is drawn.
    let forces = svg_texts(&std::fs::read_to_string(&written[2]).unwrap());
    let top = forces
        .iter()
        .filter_map(|t| t.parse::<f64>().ok())
        .fold(0.0, f64::max);
    assert!(top >= 6.0, "force axis tops at {top} N: the spike was lost");
    let written = plot_plan(&plan, &dir.path().join("big.png")).unwrap();
    assert_eq!(written.len(), 3);
}

#[test]
fn decimation_keeps_spikes_and_bounds_points() {
    let n = 20_001;
    let mut y = vec![0.0; n];
    y[12_345] = 9.0;
    y[777] = -4.0;
    let keep = decimate(n, MAX_POINTS, &[&y]);
    assert!(keep.len() <= MAX_POINTS + 2, "{} points", keep.len());
    assert!(keep.windows(2).all(|w| w[0] < w[1]));
    assert_eq!((keep[0], *keep.last().unwrap()), (0, n - 1));
    assert!(keep.contains(&12_345) && keep.contains(&777));
    // Two series per bucket: still bounded.
    let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
    let keep = decimate(n, MAX_POINTS, &[&x, &y]);
    assert!(keep.len() <= MAX_POINTS + 2 && keep.contains(&12_345));
    // Short series untouched.
    assert_eq!(decimate(5, MAX_POINTS, &[&y[..5]]), vec![0, 1, 2, 3, 4]);
    assert_eq!(decimate(1, MAX_POINTS, &[&y[..1]]), vec![0]);
}

/// A small hand-made plan: 2 fingers, 3 samples.
fn tiny() -> Value {
    let f = |a: f64| json!({"joints_rad": [0.0, a, 0.1, 0.2], "tip_m": [0.05, 0.0, a / 10.0]});
    json!({
        "format": "handplan.plan/1",
        "hand": {"name": "toy", "fingers": [{"name": "alpha"}, {"name": "beta"}]},
        "contacts_m": [[0.0, 0.0, 0.1], [0.01, 0.0, 0.1]],
        "pregrasp_m": [[0.0, 0.01, 0.1], [0.01, 0.01, 0.1]],
        "phases": [{"name": "approach", "start_s": 0.0, "end_s": 0.01}, {"name": "grasp", "start_s": 0.01, "end_s": 0.02}],
        "rate_hz": 100,
        "samples": [
            {"t": 0.0, "fingers": [f(1.0), f(1.1)]},
            {"t": 0.01, "fingers": [f(1.2), f(1.3)]},
            {"t": 0.02, "fingers": [f(1.4), f(1.5)]},
        ]
    })
}

/// `plot_plan` fails with a message containing `want`, and writes nothing.
fn fails(plan: &Value, file: &str, want: &str) {
    let dir = tempfile::tempdir().unwrap();
    let err = plot_plan(plan, &dir.path().join(file)).unwrap_err();
    assert!(err.contains(want), "error {err:?} lacks {want:?}");
    assert!(
        files_in(dir.path()).is_empty(),
        "files left: {:?}",
        files_in(dir.path())
    );
}

#[test]
fn a_tiny_plan_and_a_single_sample_plot() {
    let dir = tempfile::tempdir().unwrap();
    let written = plot_plan(&tiny(), &dir.path().join("t.svg")).unwrap();
    assert_eq!(written.len(), 2);
    let mut one = tiny();
    one["samples"].as_array_mut().unwrap().truncate(1);
    one.as_object_mut().unwrap().remove("phases");
    one.as_object_mut().unwrap().remove("contacts_m");
    let written = plot_plan(&one, &dir.path().join("one.png")).unwrap();
    assert_eq!(written.len(), 2);
    // Output in the current folder: a bare file name has an empty parent.
    assert_eq!(sibling(Path::new("x.svg"), "tips"), Path::new("x-tips.svg"));
}

#[test]
fn an_existing_file_is_replaced_whole() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o.svg");
    std::fs::write(&out, "old").unwrap();
    plot_plan(&tiny(), &out).unwrap();
    assert!(std::fs::read_to_string(&out).unwrap().starts_with("<svg"));
    // Ordinary permissions, not the temp file's private 0600.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let plain = dir.path().join("plain");
        std::fs::write(&plain, "x").unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&dir.path().join("o-tips.svg")), mode(&plain));
    }
}

#[test]
fn bad_inputs_name_the_field_and_the_fix() {
    fails(&tiny(), "out.pdf", "--output must end in .svg or .png");
    fails(&tiny(), "out", "--output must end in .svg or .png");

    let mut p = tiny();
    p.as_object_mut().unwrap().remove("samples");
    fails(
        &p,
        "o.svg",
        "plan file: field `samples` is missing; give a plan file written by `handplan plan`",
    );

    let mut p = tiny();
    p["samples"] = json!([]);
    fails(&p, "o.svg", "plan file: field `samples` is empty");

    fails(&json!([1, 2]), "o.svg", "plan file: must be a JSON object");

    let mut p = tiny();
    p["format"] = json!("handplan.plan/9");
    fails(
        &p,
        "o.svg",
        "field `format` is `handplan.plan/9`, not `handplan.plan/2` or `handplan.plan/3` or `handplan.plan/1`",
    );

    let mut p = tiny();
    p.as_object_mut().unwrap().remove("format");
    fails(&p, "o.svg", "field `format` is missing");

    let mut p = tiny();
    p["hand"].as_object_mut().unwrap().remove("fingers");
    fails(&p, "o.svg", "field `hand.fingers` is missing");

    let mut p = tiny();
    p["samples"][1]["fingers"][1]["joints_rad"] = json!("fast");
    fails(
        &p,
        "o.svg",
        "field `samples[1].fingers[1].joints_rad` must be an array, not a string",
    );

    let mut p = tiny();
    p["samples"][2]["fingers"][0]["tip_m"] = json!([0.0, 1.0]);
    fails(
        &p,
        "o.svg",
        "field `samples[2].fingers[0].tip_m` must be [x, y, z] in m",
    );

    let mut p = tiny();
    p["samples"][2]["fingers"][0]
        .as_object_mut()
        .unwrap()
        .remove("tip_m");
    fails(
        &p,
        "o.svg",
        "field `samples[2].fingers[0].tip_m` is missing",
    );

    let mut p = tiny();
    p["samples"][2]["fingers"] = json!([p["samples"][2]["fingers"][0]]);
    fails(
        &p,
        "o.svg",
        "field `samples[2].fingers` has 1 entries but `hand.fingers` has 2",
    );

    let mut p = tiny();
    p["samples"][2]["t"] = json!(0.005);
    fails(
        &p,
        "o.svg",
        "field `samples[2].t` (0.005 s) is before the previous sample's",
    );

    let mut p = tiny();
    p["samples"][0]["t"] = json!("zero");
    fails(
        &p,
        "o.svg",
        "field `samples[0].t` must be a number, not a string",
    );

    let mut p = tiny();
    p["contacts_m"] = json!([[0.0, 0.0, 0.0]]);
    fails(
        &p,
        "o.svg",
        "field `contacts_m` has 1 points but `hand.fingers` has 2 fingers",
    );

    let mut p = tiny();
    p["phases"][1]["end_s"] = json!(0.0);
    fails(&p, "o.svg", "field `phases[1]` ends (0 s) before it starts");

    let mut p = tiny();
    p["checks"] = json!({"physics": {"force_series": [{"finger": "alpha", "t": [0.0, 0.01], "normal_n": [1.0]}]}});
    fails(&p, "o.png", "field `checks.physics.force_series[0].normal_n` has 1 values but `checks.physics.force_series[0].t` has 2");

    let mut p = tiny();
    p["checks"] = json!({"physics": {"force_series": {"alpha": 1}}});
    fails(
        &p,
        "o.png",
        "field `checks.physics.force_series` must be an array, not an object",
    );

    fails(&tiny(), "no/such/dir/o.svg", "cannot write");
}

#[test]
fn forces_without_entries_or_friction() {
    let dir = tempfile::tempdir().unwrap();
    let mut p = tiny();
    p["checks"] = json!({"physics": {"force_series": []}});
    assert_eq!(plot_plan(&p, &dir.path().join("a.svg")).unwrap().len(), 2);
    p["checks"] = json!({"physics": {"force_series": [{"finger": "beta", "t": [0.0, 0.02], "normal_n": [0.0, 1.5]}]}});
    let written = plot_plan(&p, &dir.path().join("b.svg")).unwrap();
    assert_eq!(written.len(), 3);
    let texts = svg_texts(&std::fs::read_to_string(&written[2]).unwrap());
    let has = |s: &str| texts.iter().any(|t| t == s);
    assert!(
        has("beta") && has("normal") && !has("friction"),
        "{texts:?}"
    );
}
