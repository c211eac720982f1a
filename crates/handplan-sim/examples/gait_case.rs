//! One gait in physics, phase by phase: where the ball's pose leaves the plan.
//!
//! `cargo run --release -p handplan-sim --example gait_case -- AX AY AZ DEG [up|down|sideways]`
//! (`HANDPLAN_FEEDBACK=1`: with ball-pose and grip force feedback).

use handplan::glam::{DQuat, DVec3, EulerRot};
use handplan::planner::plan;
use handplan::task::Task;
use handplan::Hand;
use handplan_sim::{simulate, SimOptions, PALM_DOWN, PALM_SIDEWAYS, PALM_UP};

fn main() {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .take(4)
        .filter_map(|a| a.parse().ok())
        .collect();
    let palm = std::env::args().nth(5).unwrap_or_else(|| "up".into());
    let [ax, ay, az, deg] = [args[0], args[1], args[2], args[3]];
    let axis = DVec3::new(ax, ay, az).normalize();
    let hand = Hand::bh4();
    let mut task = Task::ball();
    task.operation.translation_m = [0.0; 3];
    let (z, y, x) = DQuat::from_axis_angle(axis, deg.to_radians()).to_euler(EulerRot::ZYX);
    task.operation.rotation_xyz_rad = [x, y, z];
    task.physics.world_from_palm = match palm.as_str() {
        "down" => PALM_DOWN,
        "sideways" => PALM_SIDEWAYS,
        _ => PALM_UP,
    };
    let p = plan(&task, &hand).expect("plans");
    let options = SimOptions {
        until_phase: "operate".into(),
        keep_series: true,
        // HANDPLAN_FEEDBACK=1: with ball-pose and grip force feedback.
        pose_feedback: std::env::var("HANDPLAN_FEEDBACK").is_ok_and(|v| v == "1"),
        grip_feedback: std::env::var("HANDPLAN_FEEDBACK").is_ok_and(|v| v == "1"),
        ..SimOptions::for_plan(&p)
    };
    let r = simulate(&p, &hand, &options).expect("simulates");
    for phase in &p.phases {
        let errors: Vec<_> = r
            .pose_error
            .iter()
            .filter(|e| e.t >= phase.start_s && e.t < phase.end_s)
            .collect();
        let max_mm = errors.iter().map(|e| e.position_mm).fold(0.0, f64::max);
        let max_deg = errors.iter().map(|e| e.rotation_deg).fold(0.0, f64::max);
        let end = errors.last();
        println!(
            "{:<18} {:>6.2}-{:>6.2} s  max {:>7.2} mm {:>7.2} deg  end {:>7.2} mm {:>7.2} deg  {}",
            phase.name,
            phase.start_s,
            phase.end_s,
            max_mm,
            max_deg,
            end.map_or(f64::NAN, |e| e.position_mm),
            end.map_or(f64::NAN, |e| e.rotation_deg),
            phase.note
        );
    }
    println!("{}", r.verdict);
    println!(
        "final tip gaps {:.2?} mm, tip tracking {:.2?} mm",
        r.final_tip_gaps_mm, r.final_tip_tracking_mm
    );
    // HANDPLAN_TRACE=FROM,TO prints the series between two times.
    if let Some((from, to)) = std::env::var("HANDPLAN_TRACE").ok().and_then(|v| {
        let (a, b) = v.split_once(',')?;
        Some((a.parse::<f64>().ok()?, b.parse::<f64>().ok()?))
    }) {
        for (k, e) in r.pose_error.iter().enumerate() {
            if e.t < from || e.t > to || k % 5 != 0 {
                continue;
            }
            let weights = p.grip.weights_at(e.t, 4);
            let sample = &p.samples[p
                .samples
                .partition_point(|x| x.t < e.t)
                .min(p.samples.len() - 1)];
            let centre = DVec3::new(
                sample.object_pose[0][3],
                sample.object_pose[1][3],
                sample.object_pose[2][3],
            );
            let inward: Vec<DVec3> = sample
                .fingers
                .iter()
                .zip(&weights)
                .map(|(f, &w)| {
                    if w > 0.0 {
                        (centre - DVec3::from_array(f.tip_m)).normalize()
                    } else {
                        DVec3::ZERO
                    }
                })
                .collect();
            let shares = handplan::grasp::grip::balanced_grip(&inward, &weights);
            let weights: Vec<f64> = shares;
            let normals: Vec<String> = r
                .force_series
                .iter()
                .map(|f| {
                    let j =
                        f.t.partition_point(|&x| x < e.t)
                            .min(f.t.len().saturating_sub(1));
                    format!(
                        "{:.2}/{:.2}",
                        f.normal_n.get(j).copied().unwrap_or(f64::NAN),
                        f.friction_n.get(j).copied().unwrap_or(f64::NAN)
                    )
                })
                .collect();
            println!(
                "t {:>6.2}  {:>6.2} mm {:>6.2} deg  w {:?}  N/F {}",
                e.t,
                e.position_mm,
                e.rotation_deg,
                weights
                    .iter()
                    .map(|w| (w * 100.0).round() / 100.0)
                    .collect::<Vec<_>>(),
                normals.join(" ")
            );
        }
    }
}
