//! `check`, `simulate` and `export`: interference, physics and models for other simulators.

use std::fmt::Write as _;
use std::path::Path;
use std::process::ExitCode;

use clap::{Args, ValueEnum};
use handplan::check::{check_plan, CheckOptions};
use handplan::tree::write::urdf_collisions;
use handplan::tree::GeomShape;
use handplan_sim::{simulate, SimOptions, SimReport, PALM_DOWN, PALM_SIDEWAYS, PALM_UP};

use crate::commands::report::check_table;
use crate::input::read_typed_plan;
use crate::output::{Failure, Outputs, FAILED_CHECK};

/// `handplan check`.
pub fn check(plan_path: &Path, json: bool) -> Result<ExitCode, Failure> {
    let report = match crate::input::read_chain_hand_plan(plan_path, json)? {
        Some((plan, hand)) => {
            handplan::check::chain::check_chain_plan(&plan, &hand, &CheckOptions::default())
        }
        None => {
            let (plan, hand) = read_typed_plan(plan_path, json)?;
            check_plan(&plan, &hand, &CheckOptions::default())
        }
    };
    if json {
        println!("{}", serde_json::to_string(&report).unwrap_or_default());
    } else {
        print!("{}", check_table(&report));
    }
    Ok(if report.clean {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(FAILED_CHECK)
    })
}

/// `simulate --plan` of a chain plan: rapier on the plan's own model, the palm as `--palm`
/// says (down when not given: the ball must be held against falling out).
fn simulate_chain_plan(
    args: &SimulateArgs,
    plan: &handplan::plan::chain::ChainPlan,
    hand: &handplan::tree::chain_hand::ChainHand,
) -> Result<ExitCode, Failure> {
    use handplan_sim::chain::{simulate_chain, ChainSimOptions, PalmFacing as Facing};
    let json = args.json;
    if args.update_plan || args.feedback || args.friction.is_some() || args.ball_mass.is_some() {
        return Err(Failure::new(
            "usage",
            "a chain plan (handplan grasp) is simulated with --palm, --grip, --stiffness and \
             --step-ms only; its ball's mass and friction are the plan's",
            json,
        ));
    }
    let defaults = ChainSimOptions::default();
    let options = ChainSimOptions {
        palm: match args.palm.unwrap_or(PalmFacing::Down) {
            PalmFacing::Down => Facing::Down,
            PalmFacing::Up => Facing::Up,
            PalmFacing::Sideways => Facing::Sideways,
        },
        grip_n: args.grip.unwrap_or(defaults.grip_n),
        kp_nm_per_rad: args.stiffness.unwrap_or(defaults.kp_nm_per_rad),
        dt_s: args.step_ms * 1e-3,
        ..defaults
    };
    for (flag, value) in [
        ("--grip", options.grip_n),
        ("--stiffness", options.kp_nm_per_rad),
        ("--step-ms", options.dt_s),
    ] {
        if !(value.is_finite() && value >= 0.0) || (flag != "--grip" && value == 0.0) {
            return Err(Failure::new(
                "usage",
                format!(
                    "invalid {flag}: {} is not a positive number",
                    handplan::error::num(value)
                ),
                json,
            ));
        }
    }
    let report = simulate_chain(plan, hand, &options).map_err(|e| match e {
        // Name the flag the user typed.
        handplan_sim::SimError::InvalidOption { field, reason } => Failure::new(
            "usage",
            format!(
                "invalid {} (`{field}`): {reason}",
                match field.as_str() {
                    "dt_s" => "--step-ms (converted to s)",
                    "grip_n" => "--grip",
                    _ => "--stiffness",
                }
            ),
            json,
        ),
        other => Failure::new("simulation", other.to_string(), json),
    })?;
    if json {
        println!("{}", serde_json::to_string(&report).unwrap_or_default());
    } else if report.held {
        println!(
            "held (rapier, palm {}): the ball {:.2} mm off its place at most, {:.2} mm at the \
             end of hold, turned {:.2} deg; fingertips {:.2} mm from the plan",
            options.palm.name(),
            report.max_offset_mm,
            report.final_offset_mm,
            report.turn_deg,
            report.tip_error_mm
        );
    } else {
        println!(
            "dropped (rapier, palm {}): {}",
            options.palm.name(),
            report.why
        );
    }
    Ok(if report.held {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(FAILED_CHECK)
    })
}

/// Which way the palm faces in the world during the simulation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PalmFacing {
    /// Palm normal along world -z: gravity pulls the ball out of the hand.
    Down,
    /// Palm normal along world +z: the ball rests towards the palm.
    Up,
    /// Palm normal along world +x: gravity along the palm's -x, across the grasp.
    Sideways,
}

/// Arguments of `handplan simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// A task file to plan and then simulate.
    #[arg(conflicts_with = "plan", required_unless_present = "plan")]
    task: Option<std::path::PathBuf>,
    /// Simulate an existing plan file instead.
    #[arg(long, value_name = "plan.json")]
    plan: Option<std::path::PathBuf>,
    /// Write the report into the plan file's `checks.physics` (with `--plan`).
    #[arg(long, requires = "plan")]
    update_plan: bool,
    /// Physics step (ms).
    #[arg(
        long,
        default_value_t = 1.0,
        value_name = "MS",
        allow_negative_numbers = true
    )]
    step_ms: f64,
    /// Friction coefficient of the ball and the fingers; default: the task's `object.friction`
    /// (1.0).
    #[arg(long, allow_negative_numbers = true)]
    friction: Option<f64>,
    /// Ball mass (kg); default: the task's `object.mass_kg` (0.1).
    #[arg(long, value_name = "KG", allow_negative_numbers = true)]
    ball_mass: Option<f64>,
    /// Joint stiffness of the position motors (N m/rad), for every joint; default: the hand
    /// file's `joint_stiffness_nm_per_rad` (10 on the BH-4).
    #[arg(long, value_name = "NM_PER_RAD", allow_negative_numbers = true)]
    stiffness: Option<f64>,
    /// Mean grip force of a pressing finger (N), pushed towards the planned ball centre on top of
    /// the position servo; default: the plan's (the task's `grasp.grip_force_n`, 1.0).
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    grip: Option<f64>,
    /// Which way the palm faces (gravity is world -z); default: the task's `[world]` pose
    /// (palm down).
    #[arg(long, value_enum)]
    palm: Option<PalmFacing>,
    /// Feedback: start every stroke of the operation from the ball's measured pose (the
    /// fingers rolled from where it is to where the stroke ends) and regulate each finger's
    /// grip on its measured contact force, as a hand that senses both would; without it the
    /// plan runs open loop.
    #[arg(long)]
    feedback: bool,
    /// The full report as JSON on stdout.
    #[arg(long)]
    json: bool,
}

fn report_text(report: &SimReport) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "{}", report.verdict);
    let _ = writeln!(
        out,
        "ball: final position error {:.2} mm, final rotation error {:.2} deg; max {:.2} mm, {:.2} deg",
        report.final_position_error_mm,
        report.final_rotation_error_deg,
        report.max_position_error_mm,
        report.max_rotation_error_deg
    );
    if let Some(r) = &report.rotation {
        let _ = writeln!(
            out,
            "rotation over operate: commanded {:.2} deg, achieved {:.2} deg (gap {:.2} deg)",
            r.commanded_deg, r.achieved_deg, r.gap_deg
        );
    }
    for phase in &report.forces {
        let _ = writeln!(out, "{} (steady, median of the last 80%):", phase.phase);
        for f in &phase.fingers {
            let _ = writeln!(
                out,
                "  {:<8} normal {:>7.3} N  friction {:>7.3} N",
                f.finger, f.normal_n, f.friction_n
            );
        }
    }
    for i in &report.interference {
        let _ = writeln!(out, "INTERFERENCE {:?}", i);
    }
    for why in &report.held_failures {
        let _ = writeln!(out, "not held: {why}");
    }
    let _ = writeln!(
        out,
        "simulated {:.2} s in {:.2} s wall ({} steps)",
        report.simulated_s, report.wall_time_s, report.steps
    );
    out
}

/// `handplan simulate`.
pub fn run_simulate(args: &SimulateArgs) -> Result<ExitCode, Failure> {
    let json = args.json;
    if args.update_plan && args.plan.is_none() {
        return Err(Failure::new(
            "usage",
            "--update-plan writes the report into the plan file given with --plan; give --plan \
             plan.json (a task file is planned afresh and has no plan file to update)",
            json,
        ));
    }
    if let Some(path) = &args.plan {
        if let Some((plan, hand)) = crate::input::read_chain_hand_plan(path, json)? {
            return simulate_chain_plan(args, &plan, &hand);
        }
    }
    let (mut plan, hand) = match (&args.task, &args.plan) {
        (_, Some(path)) => read_typed_plan(path, json)?,
        (Some(task), None) => {
            let loaded = crate::input::load_task(task, json)?;
            (
                crate::commands::plan::make_plan(
                    &loaded.task,
                    &loaded.hand,
                    loaded.arm.as_ref(),
                    json,
                    true,
                )?,
                loaded.hand,
            )
        }
        (None, None) => return Err(Failure::new("usage", "give a task file or --plan", json)),
    };
    // The plan's own conditions (its task's), then what the flags change.
    let mut options = SimOptions {
        dt_s: args.step_ms * 1e-3,
        stiffness_nm_per_rad: args.stiffness,
        pose_feedback: args.feedback,
        grip_feedback: args.feedback,
        ..SimOptions::for_plan(&plan)
    };
    if let Some(grip) = args.grip {
        options.grip_force_n = grip;
    }
    if let Some(friction) = args.friction {
        options.ball_friction = friction;
        options.finger_friction = friction;
    }
    if let Some(mass) = args.ball_mass {
        options.ball_mass_kg = mass;
    }
    if let Some(palm) = args.palm {
        options.world_from_palm = match palm {
            PalmFacing::Down => PALM_DOWN,
            PalmFacing::Up => PALM_UP,
            PalmFacing::Sideways => PALM_SIDEWAYS,
        };
    }
    if args.update_plan && plan.checks.is_none() {
        return Err(Failure::new(
            "invalid_plan",
            "the plan file has no `checks` section to add physics to; plan it with checks on",
            json,
        ));
    }
    let report = simulate(&plan, &hand, &options).map_err(|e| match e {
        // Name the flag the user typed, not the library's field.
        handplan_sim::SimError::InvalidOption { field, reason } => {
            let flag = match field.as_str() {
                "dt_s" => "--step-ms (converted to s)",
                "ball_friction" | "finger_friction" => "--friction",
                "ball_mass_kg" => "--ball-mass",
                "stiffness_nm_per_rad" => "--stiffness",
                "grip_force_n" => "--grip",
                _ => "an option",
            };
            Failure::new(
                "usage",
                format!("invalid {flag} (`{field}`): {reason}"),
                json,
            )
        }
        other => Failure::new("simulation", other.to_string(), json),
    })?;
    let value = serde_json::to_value(&report)
        .map_err(|e| Failure::new("io", format!("cannot encode the report: {e}"), json))?;
    if let (true, Some(path), Some(checks)) = (args.update_plan, &args.plan, plan.checks.as_mut()) {
        checks.physics = Some(value.clone());
        // The one command that rewrites its input, on purpose: not registered as an input.
        let mut outputs = Outputs::new(json);
        outputs.stage(path, |w| {
            crate::commands::plan::write_plan_json(w, &plan, json)
        })?;
        outputs.commit()?;
    }
    if json {
        // The wall time is this run's, so it is printed but never written into a file.
        let mut printed = value;
        printed["wall_time_s"] = serde_json::json!(report.wall_time_s);
        println!("{printed}");
    } else {
        // The planner's own warnings hold for the gravity it planned under.
        if args.palm.is_none() {
            for u in &plan.unsettled {
                println!(
                    "the planner warned: the ball is not held still at t = {:.3} s ({}): {}",
                    u.t, u.phase, u.reason
                );
            }
        }
        print!("{}", report_text(&report));
    }
    Ok(if report.held && report.interference.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(FAILED_CHECK)
    })
}

/// Model formats `export` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ExportFormat {
    /// MuJoCo's MJCF: the hand, the ball as a free body, position actuators, the coupling as a
    /// joint equality.
    Mjcf,
    /// URDF: the hand's links and revolute joints (the coupling as a `<mimic>`), cylinders and
    /// spheres for its collision geometry; the object is not part of it.
    Urdf,
}

/// `handplan export --model`: any MJCF or URDF model's kinematic tree in the other format (or
/// the same one, normalised).
pub fn export_model(
    format: ExportFormat,
    model: &Path,
    output: &Path,
    json: bool,
) -> Result<ExitCode, Failure> {
    let mut outputs = Outputs::new(json);
    let (tree, inputs) = crate::input::load_model_tree(model, json)?;
    for input in &inputs {
        outputs.input(input);
    }
    let name = model
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("model");
    // The hulls' OBJ files go beside a URDF, named after it (URDF names meshes by file).
    let hull_prefix = output
        .file_stem()
        .and_then(|s| s.to_str())
        .filter(|s| !s.is_empty())
        .unwrap_or(name);
    let mut hull_meshes = Vec::new();
    let text = match format {
        ExportFormat::Mjcf => tree.to_mjcf(name),
        ExportFormat::Urdf => {
            if !tree.tendons.is_empty() {
                let names: Vec<&str> = tree.tendons.iter().map(|t| t.name.as_str()).collect();
                eprintln!(
                    "note: {}: its fixed tendons ({}) are not written: URDF has none",
                    model.display(),
                    names.join(", ")
                );
            }
            let model = tree
                .to_urdf_with_hulls(name, hull_prefix)
                .map_err(|e| Failure::from_error(&e, json))?;
            hull_meshes = model.hull_meshes;
            model.urdf
        }
    };
    // What of the geometry the format cannot carry, said once.
    let left_out: Vec<&str> = tree
        .geoms
        .iter()
        .filter(|g| match format {
            ExportFormat::Mjcf => matches!(g.shape, GeomShape::Mesh { .. }),
            ExportFormat::Urdf => g.collides && urdf_collisions(g, Some("hull.obj")).is_empty(),
        })
        .map(|g| match &g.shape {
            GeomShape::Mesh { .. } => "mesh",
            _ => "ellipsoid",
        })
        .collect();
    let written = tree
        .geoms
        .iter()
        .filter(|g| match format {
            ExportFormat::Mjcf => !matches!(g.shape, GeomShape::Mesh { .. }),
            ExportFormat::Urdf => g.collides && !urdf_collisions(g, Some("hull.obj")).is_empty(),
        })
        .count();
    if !left_out.is_empty() {
        let meshes = left_out.iter().filter(|k| **k == "mesh").count();
        eprintln!(
            "note: {}: {meshes} mesh geom(s) (their vertices are not read) and {} ellipsoid(s) \
             (URDF has none) are not written",
            model.display(),
            left_out.len() - meshes
        );
    }
    let streamed = std::fs::metadata(output).is_ok_and(|m| !m.is_file());
    if streamed && !hull_meshes.is_empty() {
        return Err(Failure::new(
            "usage",
            format!(
                "{}: the URDF names {} convex hull mesh file(s), written beside it, and the \
                 output {} is not a file; give a file path for -o",
                model.display(),
                hull_meshes.len(),
                output.display()
            ),
            json,
        ));
    }
    outputs.stage_bytes(output, text.as_bytes())?;
    let folder = output.parent().unwrap_or(Path::new(""));
    for mesh in &hull_meshes {
        outputs.stage_bytes(&folder.join(&mesh.file_name), mesh.obj.as_bytes())?;
    }
    outputs.commit()?;
    let (bodies, joints, couplings) = (tree.bodies.len(), tree.joints.len(), tree.couplings.len());
    if json {
        println!(
            "{}",
            serde_json::json!({
                "model": output,
                "bodies": bodies,
                "joints": joints,
                "couplings": couplings,
                "sites": tree.sites.len(),
                "geoms_written": written,
                "geoms_not_written": left_out.len(),
                "hull_meshes": hull_meshes
                    .iter()
                    .map(|m| folder.join(&m.file_name))
                    .collect::<Vec<_>>(),
            })
        );
    } else {
        println!(
            "wrote {}: {bodies} bodies, {joints} joints, {couplings} couplings, {} sites, {} \
             geoms (no inertia)",
            output.display(),
            tree.sites.len(),
            written
        );
        if !hull_meshes.is_empty() {
            println!(
                "wrote {} convex hull mesh(es) beside it: {}_hull_K.obj",
                hull_meshes.len(),
                folder.join(hull_prefix).display()
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `handplan export`.
pub fn export(
    format: ExportFormat,
    hand_path: Option<&Path>,
    task_path: Option<&Path>,
    output: &Path,
    json: bool,
) -> Result<ExitCode, Failure> {
    let mut outputs = Outputs::new(json);
    let (hand, ball, setup) = match task_path {
        Some(task_path) => {
            let crate::input::LoadedTask {
                task, hand, inputs, ..
            } = crate::input::load_task(task_path, json)?;
            for input in &inputs {
                outputs.input(input);
            }
            let setup = task.physics;
            let ball = (task.object, setup.object_mass_kg, setup.object_friction);
            (hand, Some(ball), setup)
        }
        None => {
            let hand = match hand_path {
                Some(path) => {
                    let (hand, read) = crate::input::load_hand_file(path, json)?;
                    for input in &read {
                        outputs.input(input);
                    }
                    hand
                }
                None => handplan::Hand::bh4(),
            };
            (hand, None, handplan::task::PhysicsSetup::default())
        }
    };
    // MuJoCo's world is the palm frame here: gravity turned into it from the task's palm pose.
    let palm_from_world = handplan::hand::pose_from_row_major(&setup.world_from_palm)
        .map(|p| p.inverse())
        .ok_or_else(|| Failure::new("invalid_task", "world.palm pose is not rigid", json))?;
    let gravity = palm_from_world.transform_vector(handplan::glam::DVec3::new(0.0, 0.0, -9.81));
    let drives = SimOptions::default().drives(&hand);
    let text = match format {
        ExportFormat::Mjcf => {
            handplan_sim::mjcf::export_with_gravity(&hand, ball, &drives, gravity.to_array())
        }
        ExportFormat::Urdf => handplan::tree::urdf::hand_to_urdf(&hand),
    };
    outputs.stage_bytes(output, text.as_bytes())?;
    outputs.commit()?;
    if json {
        println!("{}", serde_json::json!({ "model": output }));
    } else {
        println!("wrote {}", output.display());
    }
    Ok(ExitCode::SUCCESS)
}
