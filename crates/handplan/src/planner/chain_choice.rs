//! The grasp chosen for a turn (issue 12, "grasps chosen for the operation"): of the grasps the
//! synthesis proves ([`ball_grasps`](crate::grasp::surface::ball_grasps)), the one whose rolling
//! fingers turn the ball farthest about the turn's axis ([`chain_reach`]), measured up to
//! [`TURN_MARGIN_RAD`] past the commanded angle; among grasps that reach as far, the
//! least-pushing first (the synthesis' own order).

use glam::DVec3;

use crate::check::chain::ChainScene;
use crate::error::Result;
use crate::grasp::surface::BallGrasp;
use crate::planner::chain_roll::{chain_reach, ChainRollStop, HeldBall, RollSetup};
use crate::tree::chain_hand::ChainHand;

/// How far (rad) past the commanded angle a grasp's reach is measured: a grasp that turns the
/// ball this much farther than asked is as good as any (5 deg): among those the least-pushing is
/// taken, which holds the ball best.
pub const TURN_MARGIN_RAD: f64 = 5.0 * std::f64::consts::PI / 180.0;

/// The resolution (rad) of the reach measured for the choice (0.05 deg).
pub const REACH_RESOLUTION_RAD: f64 = 0.05 * std::f64::consts::PI / 180.0;

/// A grasp and how far it turns the ball.
#[derive(Debug, Clone)]
pub struct TurnChoice {
    /// The grasp.
    pub grasp: BallGrasp,
    /// Its rank in the synthesis' order (0: the least-pushing).
    pub pushing_rank: usize,
    /// How far (rad) its fingers roll the ball about the axis, up to the angle and the margin.
    pub reach_rad: f64,
    /// What stops them there (`None`: the measure's end).
    pub stop: Option<ChainRollStop>,
}

/// The grasps `grasps` (the synthesis' order) of the ball `ball` by `hand`, ranked by how far
/// each turns the ball about the unit `axis` (the sense of the turn), measured up to
/// `angle_rad` (positive) plus [`TURN_MARGIN_RAD`] (at most half a turn): the farthest first,
/// ties in the synthesis' order. Both cores measure.
///
/// Errors: an `angle_rad` that is not finite and non-negative, or an `axis` that is not a
/// finite non-zero vector ([`crate::error::Error::InvalidTask`]).
pub fn rank_for_turn(
    hand: &ChainHand,
    ball: HeldBall,
    grasps: Vec<BallGrasp>,
    axis: DVec3,
    angle_rad: f64,
) -> Result<Vec<TurnChoice>> {
    if !(angle_rad.is_finite() && angle_rad >= 0.0) {
        return Err(crate::error::Error::InvalidTask {
            source_name: "turn".into(),
            line: None,
            field: "angle_rad".into(),
            reason: format!(
                "is {}; give the turn's size (>= 0; its sense is the axis')",
                crate::error::num(angle_rad)
            ),
        });
    }
    let scene = ChainScene::new(hand, ball.radius_m);
    let setup = RollSetup {
        hand,
        scene: &scene,
        ball,
        // As the turn itself rolls (planner::chain): bodies may come as near as touching.
        clearance_m: 0.0,
    };
    let max_rad = (angle_rad + TURN_MARGIN_RAD).min(std::f64::consts::PI);
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get().min(grasps.len()));
    let chunk = grasps.len().div_ceil(threads.max(1)).max(1);
    let reaches: Vec<Result<(f64, Option<ChainRollStop>)>> = std::thread::scope(|s| {
        let jobs: Vec<_> = grasps
            .chunks(chunk)
            .map(|part| {
                let setup = &setup;
                s.spawn(move || {
                    part.iter()
                        .map(|g| chain_reach(setup, &g.q, axis, max_rad, REACH_RESOLUTION_RAD))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        jobs.into_iter()
            .flat_map(|j| {
                j.join().unwrap_or_else(|_| {
                    vec![Err(crate::error::Error::Infeasible {
                        phase: "turn".into(),
                        finger: "all".into(),
                        time_s: 0.0,
                        reason: "measuring a grasp's reach failed".into(),
                    })]
                })
            })
            .collect()
    });
    let mut choices = grasps
        .into_iter()
        .zip(reaches)
        .enumerate()
        .map(|(rank, (grasp, reach))| {
            reach.map(|(reach_rad, stop)| TurnChoice {
                grasp,
                pushing_rank: rank,
                reach_rad,
                stop,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    // Stable: equal reaches (every one that reaches the measure's end) keep the synthesis' order.
    choices.sort_by(|a, b| b.reach_rad.total_cmp(&a.reach_rad));
    Ok(choices)
}

/// Says how far `choice` turns the ball, and why it stopped there.
pub fn reach_words(choice: &TurnChoice) -> String {
    match &choice.stop {
        Some(stop) => format!("{:.2} deg before {stop}", choice.reach_rad.to_degrees()),
        None => format!(
            "{:.2} deg and more (measured no farther)",
            choice.reach_rad.to_degrees()
        ),
    }
}
