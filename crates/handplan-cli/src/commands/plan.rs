//! `plan` and `demo`: tasks to plan files, joint CSVs and a terminal summary.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use handplan::plan::{plan_with, Plan, PlanOptions};
use handplan::task::{HandSource, Task, BALL_TASK_TOML};
use handplan::Hand;

use crate::output::{write_file, CommandResult, Failure};

/// Reads a task file and the hand it names (a hand path is relative to the task file's folder).
pub fn load_task(path: &Path, json: bool) -> Result<(Task, Hand), Failure> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        Failure::new(
            "io",
            format!("cannot read task file {}: {e}", path.display()),
            json,
        )
    })?;
    let task = Task::from_toml_str(&text, &path.display().to_string())
        .map_err(|e| Failure::from_error(&e, json))?;
    let folder = path.parent().unwrap_or(Path::new("."));
    let hand = hand_for(&task, folder, json)?;
    Ok((task, hand))
}

fn hand_for(task: &Task, folder: &Path, json: bool) -> Result<Hand, Failure> {
    match &task.hand {
        HandSource::Builtin(name) if name == "bh4" => Ok(Hand::bh4()),
        HandSource::Builtin(name) => Err(Failure::new(
            "invalid_task",
            format!("hand `{name}` is not built in; give `bh4` or a hand file path"),
            json,
        )),
        HandSource::File(file) => {
            let path = folder.join(file);
            crate::output::load_hand(Some(&path), json)
        }
    }
}

/// Plans (with the interference check and re-planning when `check`); the core's error becomes
/// a failure.
pub fn make_plan(task: &Task, hand: &Hand, json: bool, check: bool) -> Result<Plan, Failure> {
    let options = if check {
        PlanOptions::default()
    } else {
        PlanOptions { check: None }
    };
    plan_with(task, hand, &options).map_err(|e| Failure::from_error(&e, json))
}

/// The plan file's bytes.
pub fn plan_json(plan: &Plan) -> Result<Vec<u8>, Failure> {
    serde_json::to_vec(plan)
        .map_err(|e| Failure::new("io", format!("cannot encode the plan: {e}"), false))
}

/// One row per sample: `t` and one column per joint named `FINGER.thetaK`.
pub fn joints_csv(plan: &Plan) -> String {
    let mut out = String::from("t");
    for f in &plan.hand.fingers {
        for k in 1..=4 {
            let _ = write!(out, ",{}.theta{k}", f.name);
        }
    }
    out.push('\n');
    for s in &plan.samples {
        let _ = write!(out, "{}", s.t);
        for f in &s.fingers {
            for q in f.joints_rad {
                let _ = write!(out, ",{q}");
            }
        }
        out.push('\n');
    }
    out
}

/// The terminal summary: grasp, phases, files.
pub fn summary_text(plan: &Plan, written: &[PathBuf]) -> String {
    let mut out = String::new();
    let g = &plan.grasp;
    let _ = writeln!(
        out,
        "grasp: Cutkosky #{} {} ({}), fingers {}, contact plane at z = {:.4} m ({:.1} deg above the ball's equator)",
        g.id,
        g.name,
        g.chosen_by,
        g.fingers.join(", "),
        g.plane_height_m,
        g.plane_elevation_rad.to_degrees()
    );
    let _ = writeln!(
        out,
        "operate: {} (contacts {})",
        match plan.operation.contact {
            handplan::motion::ContactModel::Rolling => "the semi-balls roll on the ball",
            handplan::motion::ContactModel::Fixed =>
                "the semi-balls move rigidly with the ball (eq. 11)",
        },
        plan.operation.contact.name()
    );
    let _ = writeln!(
        out,
        "{:<10} {:>10} {:>22} {:>24}",
        "phase", "duration", "max joint speed", "min margin to limits"
    );
    for s in &plan.summary {
        let _ = writeln!(
            out,
            "{:<10} {:>8.3} s {:>16.3} rad/s {:>20.3} rad",
            s.name, s.duration_s, s.max_joint_speed_rad_s, s.min_joint_margin_rad
        );
    }
    let _ = writeln!(out, "{} samples at {} Hz", plan.samples.len(), plan.rate_hz);
    match &plan.checks {
        None => {
            let _ = writeln!(out, "interference: not checked (--no-check)");
        }
        Some(checks) => {
            out.push_str(&crate::commands::checks::check_table(&checks.interference));
            if checks.replanning.len() > 1 {
                let _ = writeln!(out, "re-planning:");
                for note in &checks.replanning {
                    let _ = writeln!(out, "  {note}");
                }
            }
        }
    }
    for path in written {
        let _ = writeln!(out, "wrote {}", path.display());
    }
    out
}

/// `handplan plan`.
pub fn run(
    task_path: &Path,
    output: &Path,
    csv: Option<&Path>,
    check: bool,
    json: bool,
) -> CommandResult {
    let (task, hand) = load_task(task_path, json)?;
    let plan = make_plan(&task, &hand, json, check)?;
    // Everything is computed before anything is written, so that a failure writes nothing.
    let bytes = plan_json(&plan)?;
    let csv_text = csv.map(|_| joints_csv(&plan));
    write_file(output, &bytes, json)?;
    let mut written = vec![output.to_path_buf()];
    if let (Some(path), Some(text)) = (csv, csv_text) {
        write_file(path, text.as_bytes(), json)?;
        written.push(path.to_path_buf());
    }
    print_summary(&plan, &written, json);
    Ok(())
}

fn print_summary(plan: &Plan, written: &[PathBuf], json: bool) {
    if json {
        let value = serde_json::json!({
            "grasp": plan.grasp,
            "summary": plan.summary,
            "checks": plan.checks,
            "samples": plan.samples.len(),
            "rate_hz": plan.rate_hz,
            "files": written,
        });
        println!("{value}");
    } else {
        print!("{}", summary_text(plan, written));
    }
}

/// `handplan demo`: the paper's ball task on the built-in BH-4, everything into `out`.
///
/// The plan is also simulated (handplan-sim, the task's conditions: palm down, 0.1 kg ball): the
/// report goes into `checks.physics` (the viewer shows its verdict) and its verdict is printed;
/// exit 3 when the ball is not held.
pub fn demo(out: &Path, json: bool) -> Result<std::process::ExitCode, Failure> {
    let task = Task::from_toml_str(BALL_TASK_TOML, "tasks/ball.toml")
        .map_err(|e| Failure::from_error(&e, json))?;
    let hand = Hand::bh4();
    let mut plan = make_plan(&task, &hand, json, true)?;
    let physics = handplan_sim::simulate(&plan, &hand, &handplan_sim::SimOptions::for_plan(&plan))
        .map_err(|e| Failure::new("simulation", e.to_string(), json))?;
    let held = physics.held && physics.interference.is_empty();
    if let Some(checks) = plan.checks.as_mut() {
        checks.physics = Some(
            serde_json::to_value(&physics)
                .map_err(|e| Failure::new("io", format!("cannot encode the report: {e}"), json))?,
        );
    }
    std::fs::create_dir_all(out).map_err(|e| {
        Failure::new(
            "io",
            format!("cannot create the demo folder {}: {e}", out.display()),
            json,
        )
    })?;
    let plan_bytes = plan_json(&plan)?;
    let plan_path = out.join("plan.json");
    let csv_path = out.join("joints.csv");
    let html_path = out.join("plan.html");
    let plan_value: serde_json::Value = serde_json::from_slice(&plan_bytes)
        .map_err(|e| Failure::new("io", format!("cannot re-read the plan: {e}"), json))?;
    let html = crate::commands::view::page(&plan_value);
    write_file(&plan_path, &plan_bytes, json)?;
    write_file(&csv_path, joints_csv(&plan).as_bytes(), json)?;
    write_file(&html_path, html.as_bytes(), json)?;
    let mut written = vec![plan_path, csv_path, html_path];
    for figure in ["joints.svg", "joints.png"] {
        let plots = crate::commands::plot::plot_plan(&plan_value, &out.join(figure))
            .map_err(|reason| Failure::new("io", reason, json))?;
        written.extend(plots);
    }
    print_summary(&plan, &written, json);
    if !json {
        println!("physics: {}", physics.verdict);
        println!(
            "open {} in a browser to watch the plan",
            out.join("plan.html").display()
        );
    }
    Ok(if held {
        std::process::ExitCode::SUCCESS
    } else {
        std::process::ExitCode::from(crate::commands::checks::FAILED_CHECK)
    })
}
