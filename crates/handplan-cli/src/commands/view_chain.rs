//! What the viewer draws of a chain plan (`handplan grasp`'s): the model's colliding shapes as
//! outline points in their bodies' frames (a hull's vertices; the viewer fills each one's
//! projected convex hull, as `grasp --picture` does), every body's pose in the palm frame at
//! every sample, the semi-balls, the ball and how far it has turned. The browser has no
//! kinematics of the model: the poses are computed here, by the hand the plan rebuilds.

use std::collections::BTreeMap;

use handplan::glam::DVec3;
use handplan::plan::chain::ChainPlan;
use handplan::tree::chain_hand::ChainHand;
use serde_json::{json, Value};

use super::grasp_picture::geom_points;

/// The `format` of the viewer's data for a chain plan.
pub const CHAIN_VIEW_FORMAT: &str = "handplan.chain-view/1";

/// Coordinates are kept to 0.1 um (and rotations to 1e-7): finer is invisible and doubles the
/// page.
fn round(x: f64) -> f64 {
    (x * 1e7).round() / 1e7
}

fn point(p: DVec3) -> [f64; 3] {
    [round(p.x), round(p.y), round(p.z)]
}

/// The viewer's data for `plan`, whose hand is `hand` ([`ChainPlan::with_hand`]).
pub fn chain_view(plan: &ChainPlan, hand: &ChainHand) -> Result<Value, String> {
    // The bodies drawn: those with a shape, and the fingertips'; in the model's order.
    let mut parts = Vec::new();
    let mut body_slot: BTreeMap<usize, usize> = BTreeMap::new();
    for geom in hand.tree.geoms.iter().filter(|g| g.collides) {
        let Some(local) = geom_points(&geom.shape) else {
            continue;
        };
        body_slot.insert(geom.body, 0);
        let in_body: Vec<[f64; 3]> = local
            .into_iter()
            .map(|p| point(geom.body_from_geom.transform_point(p)))
            .collect();
        parts.push((geom.body, hand.owner[geom.body], geom.name.clone(), in_body));
    }
    for finger in &hand.fingers {
        body_slot.insert(finger.tip_body, 0);
    }
    let bodies: Vec<usize> = body_slot.keys().copied().collect();
    for (slot, body) in bodies.iter().enumerate() {
        body_slot.insert(*body, slot);
    }
    let turn = plan.turn.as_ref().and_then(|turn| {
        let phase = plan.phases.iter().find(|p| p.name == "turn")?;
        Some((turn, phase.start_s, phase.end_s))
    });
    let mut samples = Vec::with_capacity(plan.samples.len());
    for sample in &plan.samples {
        let poses = hand
            .body_poses_in_palm(&sample.q_rad)
            .map_err(|e| format!("t = {} s: {e}", sample.t))?;
        let mut flat = Vec::with_capacity(12 * bodies.len());
        for &body in &bodies {
            let pose = poses[body];
            let rotation = handplan::glam::DMat3::from_quat(pose.rotation);
            // Row-major rotation, then the translation.
            for row in 0..3 {
                flat.extend(rotation.row(row).to_array().map(round));
            }
            flat.extend(point(pose.translation));
        }
        let joints: Vec<Vec<f64>> = (0..hand.fingers.len())
            .map(|f| hand.finger_values(f, &sample.q_rad))
            .collect();
        // The ball's turn so far: the planner's own time law over the `turn` phase.
        let turned = turn.map_or(0.0, |(turn, start, end)| {
            turn.angle_rad * handplan::trajectory::quintic((sample.t - start) / (end - start))
        });
        samples.push(json!({
            "t": sample.t,
            "poses": flat,
            "joints_rad": joints,
            "ball_turn_rad": round(turned),
        }));
    }
    let names: Vec<String> = hand.fingers.iter().map(|f| f.name.clone()).collect();
    Ok(json!({
        "format": CHAIN_VIEW_FORMAT,
        "hand": plan.hand,
        "palm_normal": plan.palm_normal,
        "bodies": bodies.iter().map(|&b| hand.tree.bodies[b].name.clone()).collect::<Vec<_>>(),
        "fingers": hand.fingers.iter().map(|f| json!({
            "name": f.name,
            "joints": f.joints().iter().map(|&j| hand.tree.joints[j].name.clone()).collect::<Vec<_>>(),
            "tip_body": body_slot[&f.tip_body],
            "tip_point_m": point(f.tip_point_m),
            "tip_radius_m": f.tip_radius_m,
        })).collect::<Vec<_>>(),
        "parts": parts.iter().map(|(body, owner, name, points)| json!({
            "name": name,
            "body": body_slot[body],
            "finger": owner.map_or(-1, |f| f as i64),
            "points_m": points,
        })).collect::<Vec<_>>(),
        "ball": plan.ball,
        "turn": plan.turn,
        "phases": plan.phases.iter().map(|p| json!({
            "name": p.name,
            "kind": p.kind,
            "start_s": p.start_s,
            "end_s": p.end_s,
            "note": p.note,
        })).collect::<Vec<_>>(),
        "samples": samples,
        "checks": plan.checks,
        "notes": plan.grasp.notes,
        "finger_names": names,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Allegro read from Wonik's URDF alone and a grasp of it, by the library's planner.
    fn planned() -> (ChainPlan, ChainHand) {
        let file = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../examples/hands/allegro_hand/urdf/allegro_right_hand.urdf"
        );
        let text = std::fs::read_to_string(file).unwrap();
        let tree = handplan::tree::urdf::from_urdf_str(&text, "allegro").unwrap();
        let found = handplan::tree::found_hand::find_fingers(&tree, "allegro").unwrap();
        let hand = ChainHand::new(tree, "allegro", &found.palm_body, &found.fingers).unwrap();
        let plan = handplan::planner::chain::plan_chain_grasp(
            &hand,
            handplan::plan::chain::ChainBall {
                center_m: [0.05, 0.01, 0.045],
                radius_m: 0.03,
                mass_kg: 0.1,
                friction: 1.0,
            },
            &Default::default(),
            &Default::default(),
        )
        .unwrap();
        (plan, hand)
    }

    #[test]
    fn the_view_puts_every_semi_ball_where_the_plan_does() {
        let (plan, hand) = planned();
        let view = chain_view(&plan, &hand).unwrap();
        assert_eq!(view["format"], CHAIN_VIEW_FORMAT);
        let samples = view["samples"].as_array().unwrap();
        assert_eq!(samples.len(), plan.samples.len());
        let bodies = view["bodies"].as_array().unwrap().len();
        for (k, sample) in samples.iter().enumerate().step_by(37) {
            let poses: Vec<f64> = sample["poses"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            assert_eq!(poses.len(), 12 * bodies);
            for (f, finger) in view["fingers"].as_array().unwrap().iter().enumerate() {
                // The semi-ball's centre from the view's pose, as the viewer computes it.
                let slot = finger["tip_body"].as_u64().unwrap() as usize;
                let m = &poses[12 * slot..12 * slot + 12];
                let p: Vec<f64> = finger["tip_point_m"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect();
                let centre = [0, 1, 2].map(|r| {
                    m[3 * r] * p[0] + m[3 * r + 1] * p[1] + m[3 * r + 2] * p[2] + m[9 + r]
                });
                let planned = plan.samples[k].tips_m[f];
                for a in 0..3 {
                    assert!((centre[a] - planned[a]).abs() < 1e-6, "{k} {f} {centre:?}");
                }
            }
        }
        // Every drawn part has outline points, in a body the view moves.
        for part in view["parts"].as_array().unwrap() {
            assert!(part["body"].as_u64().unwrap() < bodies as u64);
            assert!(part["points_m"].as_array().unwrap().len() >= 8);
        }
    }
}
