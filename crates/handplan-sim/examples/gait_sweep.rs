//! The dexterity sweep: the demo ball turned 45, 90 and 180 deg about random axes (and 180 about
//! x, y and z of the palm), planned (with the interference check) and simulated in rapier with
//! the palm up; a table of what plans, what is held and how far off it ends.
//!
//! `cargo run --release -p handplan-sim --example gait_sweep [-- AXES [PALM] [--no-physics]
//! [--feedback] [--angles A,B,..]]` (AXES random axes per angle, default 20; PALM up, down or
//! sideways, default up; `--feedback` simulates with ball-pose and grip force feedback). The
//! `warned` column is the planner's own warning (`plan.unsettled`) that the ball is not held
//! still somewhere.

use std::time::Instant;

use handplan::glam::{DQuat, DVec3, EulerRot};
use handplan::planner::plan;
use handplan::task::Task;
use handplan::Hand;
use handplan_sim::{simulate, SimOptions, PALM_DOWN, PALM_SIDEWAYS, PALM_UP};

/// A reproducible random unit vector (xorshift).
fn axis(seed: &mut u64) -> DVec3 {
    let mut next = || {
        *seed ^= *seed << 13;
        *seed ^= *seed >> 7;
        *seed ^= *seed << 17;
        (*seed >> 11) as f64 / (1u64 << 53) as f64
    };
    loop {
        let v = DVec3::new(2.0 * next() - 1.0, 2.0 * next() - 1.0, 2.0 * next() - 1.0);
        if v.length() > 0.1 && v.length() <= 1.0 {
            return v.normalize();
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let per_angle: usize = args.first().and_then(|a| a.parse().ok()).unwrap_or(20);
    let palm = args.get(1).map(String::as_str).unwrap_or("up");
    let physics = !args.iter().any(|a| a == "--no-physics");
    let pose_feedback = args.iter().any(|a| a == "--feedback");
    let world = match palm {
        "down" => PALM_DOWN,
        "sideways" => PALM_SIDEWAYS,
        _ => PALM_UP,
    };
    let hand = Hand::bh4();
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let mut cases: Vec<(String, DVec3, f64)> = Vec::new();
    // --angles A,B,..: the angles of the random-axis sets (default 45, 90, 180).
    let angles: Vec<f64> = args
        .iter()
        .position(|a| a == "--angles")
        .and_then(|k| args.get(k + 1))
        .map(|list| list.split(',').filter_map(|a| a.parse().ok()).collect())
        .unwrap_or_else(|| vec![45.0, 90.0, 180.0]);
    for &angle in &angles {
        for k in 0..per_angle {
            cases.push((format!("{angle} deg, axis {k}"), axis(&mut seed), angle));
        }
    }
    for (name, a) in [("x", DVec3::X), ("y", DVec3::Y), ("z", DVec3::Z)] {
        cases.push((format!("180 deg about {name}"), a, 180.0));
    }
    println!("| case | axis | plans | plan ms | strokes | re-placements | warned | held | final mm | final deg | why not |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    let (mut planned, mut held_count, mut unwarned_falls) = (0, 0, 0);
    // Per set (an angle's random axes, or one named axis): cases, planned, held, dropped
    // without the planner's warning.
    let mut sets: Vec<(String, usize, usize, usize, usize)> = Vec::new();
    for (name, a, angle) in &cases {
        let set = name.split(", axis").next().unwrap_or(name).to_string();
        if sets.last().is_none_or(|s| s.0 != set) {
            sets.push((set, 0, 0, 0, 0));
        }
        let tally = sets.last_mut().expect("pushed above");
        tally.1 += 1;
        let (planned_before, held_before, unwarned_before) = (planned, held_count, unwarned_falls);
        let mut task = Task::ball();
        task.operation.translation_m = [0.0; 3];
        let (z, y, x) = DQuat::from_axis_angle(*a, angle.to_radians()).to_euler(EulerRot::ZYX);
        task.operation.rotation_xyz_rad = [x, y, z];
        task.physics.world_from_palm = world;
        let started = Instant::now();
        let result = plan(&task, &hand);
        let ms = started.elapsed().as_secs_f64() * 1e3;
        let axis_text = format!("[{:.2}, {:.2}, {:.2}]", a.x, a.y, a.z);
        match result {
            Err(e) => {
                let why = e.to_string();
                println!(
                    "| {name} | {axis_text} | no | {ms:.0} | | | | | | | {} |",
                    why.chars().take(160).collect::<String>()
                );
            }
            Ok(p) => {
                planned += 1;
                let strokes = p
                    .phases
                    .iter()
                    .filter(|ph| ph.kind == handplan::plan::PhaseKind::Operate)
                    .count();
                let replacements = p
                    .phases
                    .iter()
                    .filter(|ph| ph.kind == handplan::plan::PhaseKind::Replace)
                    .count();
                // The planner's warning that the ball is not held still somewhere.
                let warned = if p.unsettled.is_empty() {
                    "-"
                } else {
                    "warned"
                };
                if !physics {
                    println!("| {name} | {axis_text} | yes | {ms:.0} | {strokes} | {replacements} | {warned} | | | | |");
                    sets.last_mut().expect("pushed above").2 += 1;
                    continue;
                }
                let options = SimOptions {
                    until_phase: "operate".into(),
                    keep_series: false,
                    pose_feedback,
                    grip_feedback: pose_feedback,
                    ..SimOptions::for_plan(&p)
                };
                match simulate(&p, &hand, &options) {
                    Ok(r) => {
                        let held = r.held && r.interference.is_empty();
                        held_count += usize::from(held);
                        let fell = r.held_failures.iter().any(|f| f.contains("fell"));
                        if fell && p.unsettled.is_empty() {
                            unwarned_falls += 1;
                        }
                        println!(
                            "| {name} | {axis_text} | yes | {ms:.0} | {strokes} | {replacements} | {warned} | {} | {:.2} | {:.2} | {} |",
                            if held { "yes" } else { "NO" },
                            r.final_position_error_mm,
                            r.final_rotation_error_deg,
                            r.held_failures.join("; ").chars().take(160).collect::<String>()
                        );
                    }
                    Err(e) => println!("| {name} | {axis_text} | yes | {ms:.0} | {strokes} | {replacements} | {warned} | error | | | {e} |"),
                }
            }
        }
        let tally = sets.last_mut().expect("pushed above");
        tally.2 += planned - planned_before;
        tally.3 += held_count - held_before;
        tally.4 += unwarned_falls - unwarned_before;
    }
    let mode = if pose_feedback {
        ", pose and grip feedback"
    } else {
        ""
    };
    println!(
        "\n| rotation | cases | plan | held (palm {palm}{mode}) | dropped unwarned |\n|---|---|---|---|---|"
    );
    for (set, n, p, h, u) in &sets {
        let (h, u) = if physics {
            (h.to_string(), u.to_string())
        } else {
            ("-".into(), "-".into())
        };
        println!("| {set} | {n} | {p} | {h} | {u} |");
    }
    println!(
        "\n{planned} of {} plan; {held_count} held ({palm}); {unwarned_falls} dropped without the \
         planner's warning",
        cases.len()
    );
}
