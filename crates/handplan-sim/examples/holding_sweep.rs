//! Does the planner's holding test predict physics? Ball placements (height over the palm,
//! radius) and palm poses (down, up, sideways) and frictions: for each, the planner's grasp (the
//! holding test off, so that every grasp is planned), its predicted holding margin, and rapier's
//! verdict on the demo's operation. Prints every case and the confusion table.
//!
//! `cargo run --release -p handplan-sim --example holding_sweep`

use handplan::grasp::holds::{holding_alpha, HoldSetup};
use handplan::object::Object;
use handplan::planner::{plan_with, PlanOptions};
use handplan::task::Task;
use handplan::Hand;
use handplan_sim::{simulate, SimOptions, PALM_DOWN, PALM_SIDEWAYS, PALM_UP};

fn main() {
    let hand = Hand::bh4();
    let mut rows = Vec::new();
    let heights = [0.075, 0.085, 0.095, 0.105, 0.115];
    let radii = [0.03, 0.035, 0.04];
    let frictions = [0.3, 0.6, 1.0];
    let palms = [
        ("down", PALM_DOWN),
        ("up", PALM_UP),
        ("sideways", PALM_SIDEWAYS),
    ];
    println!("| height mm | radius mm | friction | palm | plane deg | alpha (no give) | alpha (0.25 mm) | alpha (0.5 mm) | predicted | rapier: in the hand | rapier: done | agree |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for &z in &heights {
        for &r in &radii {
            for &mu in &frictions {
                for (palm, world) in palms {
                    let mut task = Task::ball();
                    task.object = Object::Sphere {
                        radius_m: r,
                        center_m: [0.0, 0.0, z],
                    };
                    task.operation.base_point_m = [0.0, 0.0, z];
                    task.physics.object_friction = mu;
                    task.physics.world_from_palm = world;
                    // The grasp the planner would take without the holding test: the gravity
                    // turned off for the choice, put back for the prediction.
                    let mut choice = task.clone();
                    choice.physics.object_mass_kg = 1e-9;
                    let Ok(plan) = plan_with(&choice, &hand, &PlanOptions::default()) else {
                        continue;
                    };
                    let start = plan.manipulation_span().map_or(0.0, |s| s.0);
                    let Some(grasped) = plan.samples.iter().find(|s| s.t >= start) else {
                        continue;
                    };
                    let joints: Vec<_> =
                        grasped.fingers.iter().map(|f| Some(f.joints_rad)).collect();
                    let setup = HoldSetup::of_task(&task);
                    let alpha_with = |give_m: f64| {
                        holding_alpha(&HoldSetup { give_m, ..setup }, &hand, &joints).unwrap_or(0.0)
                    };
                    let (no_give, quarter) = (alpha_with(0.0), alpha_with(2.5e-4));
                    let alpha = alpha_with(setup.give_m);
                    let mut sim_plan = plan.clone();
                    sim_plan.physics = task.physics;
                    let options = SimOptions {
                        until_phase: "operate".into(),
                        keep_series: false,
                        ..SimOptions::for_plan(&sim_plan)
                    };
                    let Ok(report) = simulate(&sim_plan, &hand, &options) else {
                        continue;
                    };
                    let predicted = alpha >= handplan::planner::MIN_GRASP_ALPHA;
                    // Holding is the ball staying in the hand (not fallen, every tip on it);
                    // done is the whole verdict (also within 1 mm and 1 deg of the plan).
                    let dropped = report
                        .held_failures
                        .iter()
                        .any(|f| f.contains("fell") || f.contains("left the ball"));
                    let in_hand = !dropped;
                    let done = report.held && report.interference.is_empty();
                    println!(
                        "| {:.0} | {:.0} | {mu} | {palm} | {:.1} | {no_give:.2} | {quarter:.2} | {alpha:.2} | {} | {} | {} | {} |",
                        z * 1e3,
                        r * 1e3,
                        plan.grasp.plane_elevation_rad.to_degrees(),
                        if predicted { "holds" } else { "drops" },
                        if in_hand { "yes" } else { "dropped" },
                        if done { "yes" } else { "no" },
                        if predicted == in_hand { "yes" } else { "NO" }
                    );
                    rows.push((predicted, in_hand));
                }
            }
        }
    }
    let count = |p: bool, h: bool| rows.iter().filter(|&&r| r == (p, h)).count();
    let agree = count(true, true) + count(false, false);
    println!("\n| | rapier: in the hand | rapier: dropped |\n|---|---|---|");
    println!(
        "| predicted holds | {} | {} |",
        count(true, true),
        count(true, false)
    );
    println!(
        "| predicted drops | {} | {} |",
        count(false, true),
        count(false, false)
    );
    println!(
        "\n{agree} of {} agree ({:.1}%)",
        rows.len(),
        100.0 * agree as f64 / rows.len().max(1) as f64
    );
}
