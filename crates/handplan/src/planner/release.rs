//! Letting go of the ball: how a finger in contact leaves it.
//!
//! The paper's release backs each semi-ball off along its contact normal by the pre-grasp
//! clearance, a straight tip line. A finger that rolled to near full extension cannot: backing
//! off radially would extend it past its range. Then the finger escapes in joint space instead,
//! along the steepest ascent of its tip's distance from the ball's centre (`J^T n`, kept inside
//! the joint ranges), which moves the tip off the surface as directly as the finger allows and
//! never towards the ball.

use glam::DVec3;

use crate::error::{Error, Result};
use crate::finger::{Finger, FingerJoints};

/// How a finger leaves the ball.
#[derive(Debug, Clone, PartialEq)]
pub enum Release {
    /// The tip backs off along a straight line (palm frame): from, to.
    Line(DVec3, DVec3),
    /// The joints follow a path (postures from the contact to the released one), parametrised
    /// by its joint-space length.
    Path(Vec<FingerJoints>),
}

/// The joint step of the escape (rad): small enough that the polyline is smooth at any control
/// rate, large enough that an escape takes some hundred steps.
const ESCAPE_STEP_RAD: f64 = 2e-3;

/// The most escape steps before the finger is declared stuck.
const ESCAPE_MAX_STEPS: usize = 5_000;

/// The joint-space escape of `finger` (base frame quantities) from the contact posture `start`
/// until its tip centre is `clearance` farther from the ball's `centre` than it was: steepest
/// ascent of the distance, projected onto the joint ranges. Errors when the ranges leave no
/// direction that moves the tip away.
pub fn escape(
    finger: &Finger,
    start: &FingerJoints,
    centre: DVec3,
    clearance: f64,
) -> Result<Vec<FingerJoints>> {
    let target = (finger.forward(start) - centre).length() + clearance;
    let ranges = finger.geometry().joint_ranges_rad;
    let mut path = vec![*start];
    let mut q = *start;
    for _ in 0..ESCAPE_MAX_STEPS {
        let tip = finger.forward(&q);
        let away = tip - centre;
        if away.length() >= target {
            return Ok(path);
        }
        let gradient = finger.jacobian(&q).transpose() * away.normalize();
        // Project onto the ranges: a joint at a limit does not move past it.
        let mut step = gradient.to_array();
        for (j, s) in step.iter_mut().enumerate() {
            let at_min = q[j] <= ranges[j].min + 1e-12 && *s < 0.0;
            let at_max = q[j] >= ranges[j].max - 1e-12 && *s > 0.0;
            if at_min || at_max {
                *s = 0.0;
            }
        }
        let norm = step.iter().map(|s| s * s).sum::<f64>().sqrt();
        if norm < 1e-12 {
            break;
        }
        let actuated: [f64; 3] = std::array::from_fn(|j| {
            (q[j] + ESCAPE_STEP_RAD * step[j] / norm).clamp(ranges[j].min, ranges[j].max)
        });
        q = finger.coupled(actuated);
        if !finger.within_ranges(&q) {
            break;
        }
        path.push(q);
    }
    Err(Error::Infeasible {
        phase: "return".into(),
        finger: finger.name().to_string(),
        time_s: 0.0,
        reason: format!(
            "the finger cannot leave the ball: its joint ranges leave no way to move the tip \
             {:.1} mm away from the surface",
            clearance * 1e3
        ),
    })
}

/// The joint-space (Euclidean) distance between two postures.
pub fn joint_distance(a: &FingerJoints, b: &FingerJoints) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (y - x) * (y - x))
        .sum::<f64>()
        .sqrt()
}

/// The posture a fraction `s` in `[0, 1]` along a joint path, by joint-space length.
pub fn along(path: &[FingerJoints], s: f64) -> FingerJoints {
    let lengths: Vec<f64> = path
        .windows(2)
        .map(|w| joint_distance(&w[0], &w[1]))
        .collect();
    let total: f64 = lengths.iter().sum();
    if path.len() < 2 || total <= 0.0 {
        return path[0];
    }
    let mut remaining = s.clamp(0.0, 1.0) * total;
    for (k, &l) in lengths.iter().enumerate() {
        if remaining <= l || k == lengths.len() - 1 {
            let w = if l > 0.0 {
                (remaining / l).min(1.0)
            } else {
                1.0
            };
            return crate::trajectory::lerp4(&path[k], &path[k + 1], w);
        }
        remaining -= l;
    }
    path[path.len() - 1]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hand::Hand;

    #[test]
    fn a_nearly_straight_finger_escapes_the_ball_without_leaving_its_ranges() {
        use crate::grasp::reach::{rotation_reach, Grasped, ReachOptions};
        use crate::rolling::{RollState, RollingFinger};
        // The demo's grasp rolled about x to just short of its reach: the index nearly straight,
        // where backing off along the normal would take theta2 out of its range.
        let hand = Hand::bh4();
        let plan = crate::planner::plan(&crate::task::Task::ball(), &hand).unwrap();
        let grasped = Grasped::at_start_of(&plan).unwrap();
        let centre = plan.object.center();
        let reach = rotation_reach(
            &hand,
            &plan.object,
            &grasped,
            DVec3::X,
            &ReachOptions::default(),
        );
        let to = glamx::DPose3::from_parts(
            centre,
            glam::DQuat::from_rotation_x((reach.max_angle_deg - 0.1).to_radians()),
        );
        let mut state = RollState::new(grasped.joints[1], glamx::DPose3::from_translation(centre));
        let rolling = RollingFinger {
            hand: &hand,
            index: 1,
            ball_radius_m: 0.035,
            shape: None,
        };
        rolling.advance(&mut state, &to).unwrap();
        let finger = &hand.fingers[1].finger;
        let q = state.joints;
        let centre = hand.palm_to_base(1, centre);
        let path = escape(finger, &q, centre, 0.015).unwrap();
        assert!(path.iter().all(|q| finger.within_ranges(q)));
        // The distance from the centre never falls, and ends 15 mm farther.
        let distance = |q: &FingerJoints| (finger.forward(q) - centre).length();
        assert!(path
            .windows(2)
            .all(|w| distance(&w[1]) >= distance(&w[0]) - 1e-12));
        let last = path.last().unwrap();
        assert!(distance(last) >= distance(&q) + 0.015 - 1e-9);
        // The path is walked by length: its ends at 0 and 1.
        assert_eq!(along(&path, 0.0), q);
        assert_eq!(along(&path, 1.0), *last);
    }
}
