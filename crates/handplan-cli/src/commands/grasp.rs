//! `handplan grasp`: a ball grasped, held and let go by a hand of any fingers (a URDF or MJCF
//! model, or an MJCF hand file over one), the contacts found over the ball's surface, the motion
//! checked on the model's own collision shapes.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use handplan::grasp::surface::BallGraspOptions;
use handplan::plan::chain::ChainBall;
use handplan::planner::chain::{plan_chain_grasp, plan_chain_turn, ChainTiming};

use crate::input::load_chain_hand;
use crate::output::files::Outputs;
use crate::output::{parse_numbers, Failure};

/// Arguments of `handplan grasp`.
#[derive(Debug, Args)]
pub struct GraspArgs {
    /// The hand: a URDF or MJCF model whose fingertips are colliding spheres on the chains' end
    /// bodies (found by themselves), or an MJCF hand file (`format = "handplan.mjcf-hand/1"`,
    /// naming an MJCF or URDF model, its palm body and its fingertips). Its fingers may be any
    /// chains of hinges.
    hand: PathBuf,
    /// The ball's centre in the palm body's frame (mm), `X,Y,Z`; without it the ball is placed
    /// where the fingertips' workspaces overlap best, trying the best places in turn.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    ball_at_mm: Option<String>,
    /// The ball's radius (mm).
    #[arg(
        long,
        default_value_t = 30.0,
        value_name = "MM",
        allow_hyphen_values = true
    )]
    ball_radius_mm: f64,
    /// The ball's mass (kg).
    #[arg(
        long,
        default_value_t = 0.1,
        value_name = "KG",
        allow_hyphen_values = true
    )]
    mass_kg: f64,
    /// The Coulomb coefficient of the fingertips on the ball.
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    friction: f64,
    /// Write the plan (`handplan.chain-plan/2`, JSON).
    #[arg(short = 'o', long, value_name = "plan.json")]
    output: Option<PathBuf>,
    /// Write the hand's model as MJCF (for `tools/mujoco_chain_hold.py`).
    #[arg(long, value_name = "model.xml")]
    mjcf: Option<PathBuf>,
    /// Draw the hand and the ball at the middle of the hold, from the model's collision shapes
    /// (PNG when the name ends in `.png`, else SVG).
    #[arg(long, value_name = "grasp.png")]
    picture: Option<PathBuf>,
    /// Replay the plan in rapier with the palm up, down and sideways: is the ball held? Exit
    /// code 3 when it is dropped.
    #[arg(long)]
    simulate: bool,
    /// Turn the ball in the hand once grasped: about the axis `X,Y,Z` (palm frame, through
    /// its centre) by `DEG` degrees, every fingertip rolling on it; then hold it and let go.
    #[arg(long, value_name = "X,Y,Z,DEG", allow_hyphen_values = true)]
    turn: Option<String>,
    /// How long the turn takes (s).
    #[arg(long, default_value_t = 1.0, value_name = "S")]
    turn_s: f64,
    /// How far the grasp can turn the ball with its fingers rolling, along N axes spread evenly
    /// over the sphere (both senses are points of it): the largest turn about each before a
    /// joint leaves its range, a finger comes near a singular posture, a body touches another
    /// or the ball, or a semi-ball cannot stay on the ball (to 0.05 deg, up to 180 deg).
    #[arg(long, value_name = "N", default_value_t = 0)]
    reach_axes: usize,
    /// Draw the reach of `--reach-axes` as a map over the sphere of axes (SVG): each axis at its
    /// azimuth about the palm normal and elevation from the palm plane, coloured by the largest
    /// turn about it.
    #[arg(long, value_name = "reach.svg")]
    reach_map: Option<PathBuf>,
    /// Machine-readable summary on stdout.
    #[arg(long)]
    json: bool,
}

/// The most axes `--reach-axes` takes.
const MAX_REACH_AXES: usize = 10_000;

/// One axis of `--reach-axes`.
#[derive(Debug, serde::Serialize)]
struct AxisReach {
    /// The axis (palm frame, unit).
    axis: [f64; 3],
    /// The largest turn about it that rolls (deg).
    angle_deg: f64,
    /// What stopped it (`null`: it reached 180 deg).
    stop: Option<handplan::planner::chain_roll::ChainRollStop>,
}

/// The reach of the plan's grasp posture along `axes` even axes, on both cores.
fn reach(
    hand: &handplan::tree::chain_hand::ChainHand,
    plan: &handplan::plan::chain::ChainPlan,
    axes: usize,
    json: bool,
) -> Result<Vec<AxisReach>, Failure> {
    use handplan::planner::chain_roll::{chain_reach, HeldBall, RollSetup};
    use rayon::prelude::*;
    // From the grasp as it closes on the ball: the start of the turn, or of the hold.
    let grasped = plan
        .phases
        .iter()
        .find(|p| p.name == "turn" || p.name == "hold");
    let q = grasped
        .and_then(|h| plan.samples.iter().find(|s| s.t >= h.start_s))
        .map(|s| s.q_rad.clone())
        .ok_or_else(|| Failure::new("infeasible", "the plan has no hold to turn from", json))?;
    let ball = HeldBall {
        center_m: handplan::glam::DVec3::from_array(plan.ball.center_m),
        radius_m: plan.ball.radius_m,
    };
    let scene = handplan::check::chain::ChainScene::new(hand, ball.radius_m);
    let setup = RollSetup {
        hand,
        scene: &scene,
        ball,
        clearance_m: 0.0,
    };
    // On a terminal: a bar (the default 200 axes take a fraction of a second, 10,000 seconds).
    let progress = if json {
        indicatif::ProgressBar::hidden()
    } else {
        crate::commands::reach::progress_bar(axes as u64)
    };
    let reached = handplan::grasp::reach::fibonacci_sphere(axes)
        .par_iter()
        .map(|&axis| {
            let (angle, stop) =
                chain_reach(&setup, &q, axis, std::f64::consts::PI, 0.05f64.to_radians())
                    .map_err(|e| Failure::from_error(&e, json))?;
            progress.inc(1);
            Ok(AxisReach {
                axis: axis.to_array(),
                angle_deg: angle.to_degrees(),
                stop,
            })
        })
        .collect();
    progress.finish_and_clear();
    reached
}

/// The reach's summary: min / median / max and what stopped the axes.
fn reach_summary(reach: &[AxisReach]) -> String {
    use handplan::planner::chain_roll::ChainRollStop;
    let mut angles: Vec<f64> = reach.iter().map(|r| r.angle_deg).collect();
    angles.sort_by(f64::total_cmp);
    let Some((&lo, &hi)) = angles.first().zip(angles.last()) else {
        return String::new();
    };
    let median = angles[angles.len() / 2];
    let count = |pick: &dyn Fn(&ChainRollStop) -> bool| {
        reach
            .iter()
            .filter(|r| r.stop.as_ref().is_some_and(pick))
            .count()
    };
    let weakest = reach
        .iter()
        .min_by(|a, b| a.angle_deg.total_cmp(&b.angle_deg))
        .and_then(|r| r.stop.as_ref().map(|s| (r.axis, s)));
    let mut out = format!(
        "reach (fingers rolling, {} axes): {lo:.1} / {median:.1} / {hi:.1} deg (min / median / \
         max); stopped by a joint limit {}, a singular posture {}, a body touching {}, a lost \
         contact {}, none (180 deg) {}\n",
        reach.len(),
        count(&|s| matches!(s, ChainRollStop::JointLimit { .. })),
        count(&|s| matches!(s, ChainRollStop::Singular { .. })),
        count(&|s| matches!(s, ChainRollStop::Interference { .. })),
        count(&|s| matches!(s, ChainRollStop::ContactLost { .. })),
        reach.iter().filter(|r| r.stop.is_none()).count(),
    );
    if let Some((axis, stop)) = weakest {
        out.push_str(&format!(
            "  the weakest axis, [{:.2}, {:.2}, {:.2}] (palm frame): {stop}\n",
            axis[0], axis[1], axis[2]
        ));
    }
    out
}

/// Plans, checks, writes (and with `--simulate` replays in rapier); exit 3 when the motion
/// interferes at every clearance tried or the ball is dropped.
pub fn run(args: &GraspArgs) -> Result<ExitCode, Failure> {
    let json = args.json;
    let at = match &args.ball_at_mm {
        Some(text) => Some(parse_numbers::<3>("--ball-at-mm", text, json)?),
        None => None,
    };
    for (flag, value) in [
        ("--ball-radius-mm", args.ball_radius_mm),
        ("--mass-kg", args.mass_kg),
    ] {
        if !(value.is_finite() && value > 0.0) {
            return Err(Failure::new(
                "usage",
                format!(
                    "{flag} {}: give a positive number",
                    handplan::error::num(value)
                ),
                json,
            ));
        }
    }
    if args.reach_map.is_some() && args.reach_axes == 0 {
        return Err(Failure::new(
            "usage",
            "--reach-map draws the reach of --reach-axes: give --reach-axes N (200, say)",
            json,
        ));
    }
    if args.reach_axes > MAX_REACH_AXES {
        return Err(Failure::new(
            "usage",
            format!(
                "--reach-axes {}: give at most {MAX_REACH_AXES}",
                args.reach_axes
            ),
            json,
        ));
    }
    let turn = match &args.turn {
        Some(text) => {
            let [x, y, z, deg] = parse_numbers::<4>("--turn", text, json)?;
            Some(handplan::plan::chain::ChainTurn {
                axis: [x, y, z],
                angle_rad: deg.to_radians(),
            })
        }
        None => None,
    };
    let (hand, inputs) = load_chain_hand(&args.hand, json)?;
    let ball_at = |center_m: [f64; 3]| ChainBall {
        center_m,
        radius_m: args.ball_radius_mm * 1e-3,
        mass_kg: args.mass_kg,
        friction: args.friction,
    };
    let plan_at = |center_m: [f64; 3]| match turn {
        Some(turn) => plan_chain_turn(
            &hand,
            ball_at(center_m),
            &BallGraspOptions::default(),
            &ChainTiming::default(),
            turn,
            args.turn_s,
        ),
        None => plan_chain_grasp(
            &hand,
            ball_at(center_m),
            &BallGraspOptions::default(),
            &ChainTiming::default(),
        ),
    };
    let plan = match at {
        Some([x, y, z]) => {
            plan_at([x * 1e-3, y * 1e-3, z * 1e-3]).map_err(|e| Failure::from_error(&e, json))?
        }
        None => place_and_plan(&hand, args, &plan_at)?,
    };
    let reached = if args.reach_axes > 0 {
        reach(&hand, &plan, args.reach_axes, json)?
    } else {
        Vec::new()
    };
    let mut outputs = Outputs::new(json);
    for input in &inputs {
        outputs.input(input);
    }
    if let Some(path) = &args.output {
        outputs.stage(path, |w| {
            serde_json::to_writer(w, &plan)
                .map_err(|e| Failure::new("io", format!("cannot write the plan: {e}"), json))
        })?;
    }
    if let Some(path) = &args.picture {
        let bytes = crate::commands::grasp_picture::picture(&plan, &hand, path)
            .map_err(|e| Failure::new("io", format!("cannot draw the picture: {e}"), json))?;
        outputs.stage_bytes(path, &bytes)?;
    }
    if let Some(path) = &args.mjcf {
        outputs.stage_bytes(path, hand.tree.to_mjcf(&hand.name).as_bytes())?;
    }
    if let Some(path) = &args.reach_map {
        // The map's pole is the palm's normal, its azimuth 0 the palm frame's x (y where x is
        // the normal) projected on the palm plane.
        use handplan::glam::DVec3;
        let normal = DVec3::from_array(plan.palm_normal).normalize_or(DVec3::Z);
        let across = [DVec3::X, DVec3::Y]
            .into_iter()
            .map(|a| a - normal * normal.dot(a))
            .find(|a| a.length() > 0.1)
            .unwrap_or(DVec3::X)
            .normalize();
        let third = normal.cross(across);
        let points: Vec<([f64; 3], f64)> = reached
            .iter()
            .map(|r| {
                let a = DVec3::from_array(r.axis);
                ([a.dot(across), a.dot(third), a.dot(normal)], r.angle_deg)
            })
            .collect();
        let caption = format!(
            "Largest turn of the held ball about each axis (deg), {}, {:.0} mm ball; azimuth 0 \
             along [{:.2}, {:.2}, {:.2}]",
            plan.hand,
            plan.ball.radius_m * 2e3,
            across.x,
            across.y,
            across.z
        );
        let svg = crate::commands::reach::axis_map(&points, &caption)
            .map_err(|e| Failure::new("io", format!("cannot draw the reach map: {e}"), json))?;
        outputs.stage_bytes(path, svg.as_bytes())?;
    }
    let written = outputs.commit()?;
    let clean = plan.checks.as_ref().is_some_and(|c| c.clean);
    let mut physics = Vec::new();
    if args.simulate {
        use handplan_sim::chain::{simulate_chain, ChainSimOptions, PalmFacing};
        for palm in [PalmFacing::Up, PalmFacing::Down, PalmFacing::Sideways] {
            let options = ChainSimOptions {
                palm,
                ..Default::default()
            };
            let report = simulate_chain(&plan, &hand, &options)
                .map_err(|e| Failure::new("simulation", e.to_string(), json))?;
            physics.push((palm, report));
        }
    }
    let held = physics.iter().all(|(_, r)| r.held);
    if json {
        let value = serde_json::json!({
            "format": plan.format,
            "hand": plan.hand,
            "fingers": plan.fingers,
            "grasp": plan.grasp,
            "checks": plan.checks,
            "physics": physics
                .iter()
                .map(|(palm, r)| serde_json::json!({"palm": palm, "report": r}))
                .collect::<Vec<_>>(),
            "files": written,
            "reach": reached,
        });
        println!("{value}");
    } else {
        print!("{}", summary(&plan, &written));
        print!("{}", reach_summary(&reached));
        for (palm, r) in &physics {
            let verdict = if r.held {
                "held".to_string()
            } else {
                format!("dropped: {}", r.why)
            };
            let turned = match r.turn_error_deg {
                Some(error) => format!("ended {error:.2} deg from the turn asked for"),
                None => format!("turned {:.2} deg", r.turn_deg),
            };
            println!(
                "physics (rapier), palm {}: {verdict}; the ball {:.2} mm off its place at \
                 most, {turned}; {:.2} s wall per simulated second",
                palm.name(),
                r.max_offset_mm,
                r.real_time_factor
            );
        }
    }
    Ok(if clean && held {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(3)
    })
}

/// Places tried when the ball's centre is not given.
const PLACES: usize = 6;

/// The ball placed where the fingertips' workspaces overlap best: the best places in turn until
/// one plans clean.
fn place_and_plan(
    hand: &handplan::tree::chain_hand::ChainHand,
    args: &GraspArgs,
    plan_at: &dyn Fn([f64; 3]) -> handplan::Result<handplan::plan::chain::ChainPlan>,
) -> Result<handplan::plan::chain::ChainPlan, Failure> {
    let radius = args.ball_radius_mm * 1e-3;
    let places = handplan::grasp::placement::ball_places(hand, radius, PLACES, 1500, 0.01);
    let mut tried = Vec::new();
    for (n, place) in places.iter().enumerate() {
        let c = place.center_m;
        match plan_at(c.to_array()) {
            Ok(mut plan) if plan.checks.as_ref().is_some_and(|k| k.clean) => {
                plan.grasp.notes.insert(
                    0,
                    format!(
                        "the ball placed at [{:.0}, {:.0}, {:.0}] mm, the {} of {} places where \
                         the fingertips' workspaces overlap best (give --ball-at-mm to choose)",
                        c.x * 1e3,
                        c.y * 1e3,
                        c.z * 1e3,
                        ordinal(n + 1),
                        places.len()
                    ),
                );
                return Ok(plan);
            }
            Ok(_) => tried.push(format!(
                "[{:.0}, {:.0}, {:.0}] mm: the motion interferes",
                c.x * 1e3,
                c.y * 1e3,
                c.z * 1e3
            )),
            Err(e) => tried.push(format!(
                "[{:.0}, {:.0}, {:.0}] mm: {e}",
                c.x * 1e3,
                c.y * 1e3,
                c.z * 1e3
            )),
        }
    }
    Err(Failure::new(
        "infeasible",
        if tried.is_empty() {
            format!(
                "no place for a {} mm ball is in reach of every finger; give a smaller \
                 --ball-radius-mm or --ball-at-mm",
                handplan::error::num(args.ball_radius_mm)
            )
        } else {
            format!(
                "no place tried plans clean; give --ball-at-mm. Tried: {}",
                tried.join("; ")
            )
        },
        args.json,
    ))
}

fn ordinal(n: usize) -> String {
    match n {
        1 => "best".into(),
        2 => "2nd".into(),
        3 => "3rd".into(),
        _ => format!("{n}th"),
    }
}

fn summary(plan: &handplan::plan::chain::ChainPlan, written: &[PathBuf]) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let c = plan.ball.center_m;
    let _ = writeln!(
        out,
        "{}: a {:.1} mm ball at [{:.1}, {:.1}, {:.1}] mm (palm frame), {} fingers",
        plan.hand,
        plan.ball.radius_m * 1e3,
        c[0] * 1e3,
        c[1] * 1e3,
        c[2] * 1e3,
        plan.fingers.len()
    );
    for (f, share) in plan.fingers.iter().zip(&plan.grasp.grip_shares) {
        let n = f.contact_normal;
        let _ = writeln!(
            out,
            "  {:<8} contact at [{:+.2}, {:+.2}, {:+.2}] from the centre, joint margin {:.2}, \
             grip share {share:.2} ({} joints)",
            f.name,
            n[0],
            n[1],
            n[2],
            f.joint_margin,
            f.joints.len()
        );
    }
    let g = &plan.grasp;
    let _ = writeln!(
        out,
        "grasp: force closure {}, epsilon {:.3}, holds {:.1} x its weight from any direction at \
         {:.1} N a finger",
        g.force_closure, g.epsilon_l1, g.holding_alpha, g.grip_n
    );
    for note in &g.notes {
        let _ = writeln!(out, "  {note}");
    }
    if let Some(checks) = &plan.checks {
        if checks.clean {
            let _ = writeln!(
                out,
                "check: clean over {} samples, closest {:.2} mm ({})",
                plan.samples.len(),
                checks.min_clearance_m * 1e3,
                checks
                    .pairs
                    .first()
                    .map_or(String::new(), |p| format!("{} - {}", p.a, p.b))
            );
        } else {
            for e in &checks.interference {
                let _ = writeln!(
                    out,
                    "check: {} and {} interfere by {:.2} mm at t = {:.3} s ({})",
                    e.a,
                    e.b,
                    e.depth_m * 1e3,
                    e.t,
                    e.phase
                );
            }
        }
    }
    for path in written {
        let _ = writeln!(out, "wrote {}", path.display());
    }
    out
}
