//! `plan` and `demo`: tasks to plan files, joint CSVs and a terminal summary.

use std::fmt::Write as _;
use std::io::Write;
use std::path::{Path, PathBuf};

use handplan::plan::Plan;
use handplan::planner::{plan_with, PlanOptions};
use handplan::task::{Task, BALL_TASK_TOML, PICK_PLACE_TASK_TOML};

use crate::input::load_task;
use handplan::Hand;

use crate::output::{CommandResult, Failure, Outputs};

/// Plans (with the interference check and re-planning when `check`), on the arm when the task
/// has one; the core's error becomes a failure.
pub fn make_plan(
    task: &Task,
    hand: &Hand,
    arm: Option<&handplan::arm::Arm>,
    json: bool,
    check: bool,
) -> Result<Plan, Failure> {
    let options = if check {
        PlanOptions::default()
    } else {
        PlanOptions {
            check: None,
            ..Default::default()
        }
    };
    match (arm, &task.arm) {
        (Some(arm), Some(_)) => handplan::planner::arm::plan_on_arm(task, hand, arm, &options),
        _ => plan_with(task, hand, &options),
    }
    .map_err(|e| Failure::from_error(&e, json))
}

/// Writes the plan file's JSON to `out`, streamed (a plan of a million samples is never held
/// as text).
pub fn write_plan_json(out: &mut dyn Write, plan: &Plan, json: bool) -> Result<(), Failure> {
    serde_json::to_writer(out, plan)
        .map_err(|e| Failure::new("io", format!("cannot write the plan: {e}"), json))
}

/// Writes one row per sample: `t` and one column per joint named `FINGER.thetaK`, then, for a
/// hand on an arm, `ARM.qK` (rad).
pub fn write_joints_csv(out: &mut dyn Write, plan: &Plan, json: bool) -> Result<(), Failure> {
    let mut rows = || -> std::io::Result<()> {
        write!(out, "t")?;
        for f in &plan.hand.fingers {
            for k in 1..=4 {
                write!(out, ",{}.theta{k}", f.name)?;
            }
        }
        if let Some(arm) = &plan.arm {
            for k in 1..=6 {
                write!(out, ",{}.q{k}", arm.model.name)?;
            }
        }
        writeln!(out)?;
        for s in &plan.samples {
            write!(out, "{}", s.t)?;
            for f in &s.fingers {
                for q in f.joints_rad {
                    write!(out, ",{q}")?;
                }
            }
            if let Some(q) = s.arm_rad.filter(|_| plan.arm.is_some()) {
                for x in q {
                    write!(out, ",{x}")?;
                }
            }
            writeln!(out)?;
        }
        Ok(())
    };
    rows().map_err(|e| Failure::new("io", format!("cannot write the joint CSV: {e}"), json))
}

/// The terminal summary: grasp, phases, files.
pub fn summary_text(plan: &Plan, written: &[PathBuf]) -> String {
    let mut out = String::new();
    let g = &plan.grasp;
    let plane = if plan.object.is_sphere() {
        format!(
            " ({:.1} deg above the ball's equator)",
            g.plane_elevation_rad.to_degrees()
        )
    } else {
        format!(
            " ({:+.1} mm from the {}'s centre)",
            (g.plane_height_m - plan.object.center().z) * 1e3,
            plan.object.shape_name()
        )
    };
    let _ = writeln!(
        out,
        "grasp: Cutkosky #{} {} ({}), fingers {}, contact plane at z = {:.4} m{plane}",
        g.id,
        g.name,
        g.chosen_by,
        g.fingers.join(", "),
        g.plane_height_m,
    );
    if let Some(q) = &g.quality {
        let _ = writeln!(
            out,
            "grasp quality: holds {:.2} times the object's weight under the task's gravity (least \
             friction {}), epsilon {:.3}, {}force closure; grip {} N",
            q.holding_alpha,
            q.least_friction
                .map_or("> 10".to_string(), |mu| format!("{mu:.2}")),
            q.epsilon_l1,
            if q.force_closure { "" } else { "not " },
            q.grip_n
                .iter()
                .map(|f| format!("{f:.2}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let replacements = plan
        .phases
        .iter()
        .filter(|p| p.kind == handplan::plan::PhaseKind::Replace)
        .count();
    if let Some(back) = g.rolled_back_deg {
        let _ = writeln!(
            out,
            "grasp rolled back {back:.1} deg about the operation's axis first: one stroke reaches \
             {:.1} deg",
            g.reach_deg.unwrap_or(0.0)
        );
    }
    if !g.moved_to_axis.is_empty() {
        let _ = writeln!(
            out,
            "moved towards the operation's axis: {} (a finger the gait could not lift, or one \
             that holds the ball on the axis while it lifts; there each rolls through the whole \
             turn)",
            g.moved_to_axis.join(", ")
        );
    }
    for u in &plan.unsettled {
        let _ = writeln!(
            out,
            "warning: the ball is not held still at t = {:.3} s ({}): {}; in physics it drifts \
             and may fall (turn the palm, grip harder, or turn the ball less)",
            u.t, u.phase, u.reason
        );
    }
    if replacements > 0 {
        let strokes = plan
            .phases
            .iter()
            .filter(|p| p.kind == handplan::plan::PhaseKind::Operate)
            .count();
        let _ = writeln!(
            out,
            "gait: {strokes} strokes and {replacements} finger re-placements (one grasp reaches \
             {:.1} deg of the rotation)",
            g.reach_deg.unwrap_or(0.0)
        );
    }
    let _ = writeln!(
        out,
        "operate: the semi-balls {} the {} (contacts {})",
        match plan.operation.contact {
            handplan::motion::ContactModel::Rolling => "roll on",
            handplan::motion::ContactModel::Fixed => "move rigidly (eq. 11) with",
        },
        if plan.object.is_sphere() {
            "ball"
        } else {
            plan.object.shape_name()
        },
        plan.operation.contact.name()
    );
    if let Some(arm) = &plan.arm {
        let [px, py, pz] = arm.pick_m;
        let [qx, qy, qz] = arm.place_m;
        let _ = writeln!(
            out,
            "arm: {} picks the {} up at ({px:.3}, {py:.3}, {pz:.3}) m and puts it down at \
             ({qx:.3}, {qy:.3}, {qz:.3}) m (world frame); configuration {} at palm yaw {:.0} deg, \
             joint margin {:.3} rad{}",
            arm.model.name,
            plan.object.shape_name(),
            arm.config,
            arm.yaw_rad.to_degrees(),
            arm.joint_margin_rad,
            if plan.world.is_empty() {
                String::new()
            } else {
                format!(
                    "; world: {}",
                    plan.world
                        .iter()
                        .map(|b| b.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            }
        );
    }
    // The arm's phases and a gait's have longer names than the paper's four.
    let width = plan
        .summary
        .iter()
        .map(|s| s.name.chars().count())
        .fold(10, usize::max);
    let _ = writeln!(
        out,
        "{:<width$} {:>10} {:>22} {:>24}",
        "phase", "duration", "max joint speed", "min margin to limits"
    );
    for s in &plan.summary {
        let _ = writeln!(
            out,
            "{:<width$} {:>8.3} s {:>16.3} rad/s {:>20.3} rad",
            s.name, s.duration_s, s.max_joint_speed_rad_s, s.min_joint_margin_rad
        );
    }
    let _ = writeln!(out, "{} samples at {} Hz", plan.samples.len(), plan.rate_hz);
    match &plan.checks {
        None => {
            let _ = writeln!(out, "interference: not checked (--no-check)");
        }
        Some(checks) => {
            out.push_str(&crate::commands::report::check_table(&checks.interference));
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
    let loaded = load_task(task_path, json)?;
    let mut outputs = Outputs::new(json);
    for input in &loaded.inputs {
        outputs.input(input);
    }
    let plan = make_plan(&loaded.task, &loaded.hand, loaded.arm.as_ref(), json, check)?;
    // Everything is staged before anything is put in place, so that a failure writes nothing.
    outputs.stage(output, |w| write_plan_json(w, &plan, json))?;
    if let Some(path) = csv {
        outputs.stage(path, |w| write_joints_csv(w, &plan, json))?;
    }
    let written = outputs.commit()?;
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
///
/// With `arm`, the pick-and-place of the BH-4 on the PUMA560 (`tasks/pick-place.toml`) instead.
pub fn demo(out: &Path, arm: bool, json: bool) -> Result<std::process::ExitCode, Failure> {
    let (text, name) = if arm {
        (PICK_PLACE_TASK_TOML, "tasks/pick-place.toml")
    } else {
        (BALL_TASK_TOML, "tasks/ball.toml")
    };
    let task = Task::from_toml_str(text, name).map_err(|e| Failure::from_error(&e, json))?;
    let hand = Hand::bh4();
    let puma = arm.then(handplan::arm::Arm::puma560);
    let mut plan = make_plan(&task, &hand, puma.as_ref(), json, true)?;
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
    let plan_value = serde_json::to_value(&plan)
        .map_err(|e| Failure::new("io", format!("cannot encode the plan: {e}"), json))?;
    let mut outputs = Outputs::new(json);
    outputs.stage(&out.join("plan.json"), |w| write_plan_json(w, &plan, json))?;
    outputs.stage(&out.join("joints.csv"), |w| {
        write_joints_csv(w, &plan, json)
    })?;
    let html = crate::commands::view::page(&plan_value);
    outputs.stage_bytes(&out.join("plan.html"), html.as_bytes())?;
    for figure in ["joints.svg", "joints.png"] {
        let plots = crate::commands::plot::render_plan(&plan_value, &out.join(figure))
            .map_err(|reason| Failure::new("io", reason, json))?;
        for (path, bytes) in plots {
            outputs.stage_bytes(&path, &bytes)?;
        }
    }
    let written = outputs.commit()?;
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
        std::process::ExitCode::from(crate::output::FAILED_CHECK)
    })
}
