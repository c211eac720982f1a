//! Grasps chosen for the operation: a grasp rolled back along the operation's axis.
//!
//! A grasp can roll the ball some way about an axis in either sense before a finger reaches a
//! joint limit or full extension. The planner's grasp is synthesised on the contact plane; an
//! operation that turns the ball further than the grasp reaches forwards, but not further than
//! it reaches both ways together, is done in one stroke from the same grasp rolled back first:
//! the fingers take the ball where the grasp would have rolled it by `-s` about the axis (a
//! ball's grasp does not depend on its orientation, so this is a grasp of the ball as it lies),
//! then roll it the whole angle, through the synthesised grasp to `+(angle - s)`. `s` is chosen
//! so that the margins left at both ends are equal.

use glam::{DQuat, DVec3};
use glamx::DPose3;

use crate::finger::{Branch, FingerJoints};
use crate::grasp::{joint_margin, FingerTargets, GraspTargets};
use crate::hand::Hand;
use crate::object::Object;
use crate::rolling::RollingFinger;

/// A grasp rolled back by `back_deg` about `axis`.
pub(crate) struct PreRolled {
    pub targets: GraspTargets,
    pub back_deg: f64,
}

/// How far (deg) to roll the grasp back so that one stroke of `angle_deg` keeps equal margins
/// to the grasp's reach forwards (`reach_plus_deg`) and backwards (`reach_minus_deg`): `None`
/// when the grasp reaches the angle forwards already, or cannot reach it both ways together
/// with `margin_deg` to spare.
pub(crate) fn roll_back_for(
    angle_deg: f64,
    reach_plus_deg: f64,
    reach_minus_deg: f64,
    margin_deg: f64,
) -> Option<f64> {
    if reach_plus_deg >= angle_deg + margin_deg
        || reach_plus_deg + reach_minus_deg < angle_deg + 2.0 * margin_deg
    {
        return None;
    }
    Some(0.5 * (angle_deg + reach_minus_deg - reach_plus_deg))
}

/// `targets` rolled back by `back_deg` about `axis` through the ball's centre: each finger's
/// contact joints rolled (no slip) with the ball turned by `-back_deg`, its contact and normal
/// where its tip then is, its pre-grasp `clearance_m` out along that normal on the same IK
/// branch (or tilted from it, [`PREGRASP_TILTS_DEG`], where the normal is out of reach). `None`
/// when a finger cannot roll so far or reach a pre-grasp.
pub(crate) fn pre_rolled(
    hand: &Hand,
    object: &Object,
    targets: &GraspTargets,
    axis: DVec3,
    back_deg: f64,
    clearance_m: f64,
) -> Option<PreRolled> {
    object.ball_radius_m()?;
    let mut margin = f64::INFINITY;
    let mut fingers = Vec::with_capacity(targets.fingers.len());
    for (i, finger) in targets.fingers.iter().enumerate() {
        let Some(f) = finger else {
            fingers.push(None);
            continue;
        };
        let rolled = finger_rolled_back(hand, object, i, f, axis, back_deg, clearance_m)?;
        margin = margin
            .min(joint_margin(hand, i, &rolled.contact_joints))
            .min(joint_margin(hand, i, &rolled.pregrasp_joints));
        fingers.push(Some(rolled));
    }
    Some(PreRolled {
        targets: GraspTargets {
            fingers,
            joint_margin_rad: margin,
            ..*targets
        },
        back_deg,
    })
}

/// One finger's targets `at` rolled back by `back_deg` about `axis` through the ball's centre:
/// its contact joints rolled (no slip) with the ball turned by `-back_deg`, its contact and
/// normal where its tip then is, a pre-grasp `clearance_m` out on the same branch
/// ([`pregrasp_for`]). `None` when it cannot roll so far or reach a pre-grasp.
pub(crate) fn finger_rolled_back(
    hand: &Hand,
    object: &Object,
    finger: usize,
    at: &FingerTargets,
    axis: DVec3,
    back_deg: f64,
    clearance_m: f64,
) -> Option<FingerTargets> {
    let centre = object.center();
    let rolling = RollingFinger {
        hand,
        index: finger,
        ball_radius_m: object.ball_radius_m()?,
        shape: None,
    };
    let from = DPose3::from_translation(centre);
    let to = DPose3::from_parts(centre, DQuat::from_axis_angle(axis, -back_deg.to_radians()));
    let contact_joints = rolling.roll(&at.contact_joints, &from, &to).ok()?;
    let contact = hand.tip_in_palm(finger, &contact_joints);
    let normal = (contact - centre).normalize();
    let (pregrasp, pregrasp_joints) = pregrasp_for(
        hand,
        finger,
        contact,
        normal,
        &contact_joints,
        at.branch,
        clearance_m,
    )?;
    Some(FingerTargets {
        contact,
        pregrasp,
        normal,
        contact_joints,
        pregrasp_joints,
        branch: at.branch,
    })
}

/// How far (deg) from the contact normal a rolled-back grasp's pre-grasp may lie, tried in turn
/// when the normal itself is out of the finger's reach: the straight line from any of them to
/// the contact keeps off the ball (it leaves the contact on the ball's outer side).
const PREGRASP_TILTS_DEG: [f64; 4] = [0.0, 20.0, 40.0, 60.0];

/// Directions about the normal tried at each tilt.
const PREGRASP_HEADINGS: usize = 8;

/// The pre-grasp `clearance_m` from `contact`: along the normal where the finger reaches it on
/// `branch`, else tilted from it (the least tilt, then the most joint margin).
pub(crate) fn pregrasp_for(
    hand: &Hand,
    finger: usize,
    contact: DVec3,
    normal: DVec3,
    contact_joints: &FingerJoints,
    branch: Branch,
    clearance_m: f64,
) -> Option<(DVec3, FingerJoints)> {
    let (u, v) = normal.any_orthonormal_pair();
    for tilt in PREGRASP_TILTS_DEG {
        let (st, ct) = tilt.to_radians().sin_cos();
        let headings = if tilt == 0.0 { 1 } else { PREGRASP_HEADINGS };
        let mut best: Option<(f64, DVec3, FingerJoints)> = None;
        for k in 0..headings {
            let (sh, ch) = (k as f64 * std::f64::consts::TAU / headings as f64).sin_cos();
            let direction = ct * normal + st * (ch * u + sh * v);
            let point = contact + clearance_m * direction;
            let Ok(solutions) = hand.inverse_in_palm(finger, point, Some(contact_joints)) else {
                continue;
            };
            let Some(s) = solutions.into_iter().find(|s| s.branch == branch) else {
                continue;
            };
            let m = joint_margin(hand, finger, &s.joints);
            if best.as_ref().is_none_or(|(bm, _, _)| m > *bm) {
                best = Some((m, point, s.joints));
            }
        }
        if let Some((_, point, joints)) = best {
            return Some((point, joints));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_roll_back_leaves_equal_margins_or_none() {
        // 48 forwards, 30 backwards, 60 wanted: back 21, forwards 39; margins 9 and 9.
        let s = roll_back_for(60.0, 48.0, 30.0, 0.1).unwrap();
        assert!((s - 21.0).abs() < 1e-12);
        assert!(((48.0 - (60.0 - s)) - (30.0 - s)).abs() < 1e-12);
        // Reached forwards already; not reached both ways.
        assert_eq!(roll_back_for(40.0, 48.0, 30.0, 0.1), None);
        assert_eq!(roll_back_for(78.0, 48.0, 30.0, 0.1), None);
    }

    #[test]
    fn a_rolled_back_grasp_touches_the_ball_and_rolls_forward_to_the_synthesised_one() {
        let hand = Hand::bh4();
        let task = crate::task::Task::ball();
        let targets =
            crate::grasp::candidates(&hand, &task.object, &task.grasp, &[true, true, true, true])
                .unwrap()
                .remove(0);
        let axis = DVec3::Z;
        let back =
            pre_rolled(&hand, &task.object, &targets, axis, 20.0, 0.015).expect("rolls back");
        let radius_m = task.object.ball_radius_m().unwrap();
        let centre = task.object.center();
        for (i, (a, b)) in back
            .targets
            .fingers
            .iter()
            .zip(&targets.fingers)
            .enumerate()
        {
            let (a, b) = (a.unwrap(), b.unwrap());
            let tip = hand.fingers[i].finger.geometry().tip_radius_m;
            // On the ball, the pre-grasp out along the normal, and not where it was.
            assert!(((a.contact - centre).length() - radius_m - tip).abs() < 1e-6);
            assert!((hand.tip_in_palm(i, &a.pregrasp_joints) - a.pregrasp).length() < 1e-9);
            assert!((a.contact - b.contact).length() > 1e-3);
            // Rolling forwards by as much comes back to the synthesised grasp (only the ball's
            // turn matters, not its orientation).
            let rolling = RollingFinger {
                hand: &hand,
                index: i,
                ball_radius_m: radius_m,
                shape: None,
            };
            let turned =
                DPose3::from_parts(centre, DQuat::from_axis_angle(axis, 20f64.to_radians()));
            let forward = rolling
                .roll(
                    &a.contact_joints,
                    &DPose3::from_translation(centre),
                    &turned,
                )
                .unwrap();
            let ahead = hand.tip_in_palm(i, &forward);
            assert!(
                (ahead - b.contact).length() < 1e-6,
                "{i}: {ahead} {}",
                b.contact
            );
        }
    }
}
