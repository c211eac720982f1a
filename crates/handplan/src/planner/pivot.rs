//! Grasps chosen for a gait: a finger that cannot be lifted moved towards the operation's axis.
//!
//! A gait re-places fingers one at a time while the others hold the ball. A finger whose lift
//! leaves the others unable to hold (on the BH-4 the thumb: the three fingers facing it cannot
//! balance their grip without it) must roll through the whole turn instead. Rolling, its contact
//! goes round a circle about the axis of radius `R sin(phi)`, `phi` its angle from the axis, so
//! the nearer the axis it touches the farther it rolls; on the axis the ball spins under it and
//! the finger does not move at all. So the grasp is synthesised again with that finger's contact
//! at the reachable point nearest the axis (on the axis's end on its side of the ball), the
//! others where they were.

use glam::DVec3;

use super::gait::{interval_alone, GAIT_MARGIN};
use super::preroll::{finger_rolled_back, pregrasp_for};
use crate::grasp::{joint_margin, FingerTargets, GraspTargets, MIN_FACING_COS};
use crate::hand::Hand;
use crate::object::Object;

/// The step (deg) in the contact's angle from the axis, searched from the axis outwards.
pub const AXIS_STEP_DEG: f64 = 2.5;

/// What a retry of a grasp whose gait could not lift a finger starts from.
pub(crate) struct Retry<'a> {
    pub hand: &'a Hand,
    pub object: &'a Object,
    pub targets: &'a GraspTargets,
    /// The fingers moved towards the axis already.
    pub moved: &'a [usize],
    /// The finger the gait could not lift.
    pub stuck: usize,
    pub axis: DVec3,
    pub total_deg: f64,
    pub clearance_m: f64,
}

/// The most fingers one grasp may have moved towards the axis.
pub const MAX_MOVED: usize = 2;

/// The next finger to move towards the axis, and the grasp so moved: the finger that could not
/// be lifted, so that it need not be; where it cannot be moved (or was already), the other finger
/// that comes nearest the axis, so that it holds the ball on the axis while the stuck one lifts
/// (two fingers at the axis's two ends pinch the ball along it, and each rolls through). `None`
/// when no finger can be moved so.
pub(crate) fn next_move(retry: &Retry<'_>) -> Option<(usize, GraspTargets)> {
    if retry.moved.len() >= MAX_MOVED {
        return None;
    }
    let move_one = |finger: usize| {
        toward_axis(
            retry.hand,
            retry.object,
            retry.targets,
            finger,
            retry.axis,
            retry.total_deg,
            retry.clearance_m,
        )
    };
    if !retry.moved.contains(&retry.stuck) {
        if let Some((targets, _)) = move_one(retry.stuck) {
            return Some((retry.stuck, targets));
        }
    }
    (0..retry.targets.fingers.len())
        .filter(|&k| k != retry.stuck && !retry.moved.contains(&k))
        .filter(|&k| retry.targets.fingers[k].is_some())
        .filter_map(|k| move_one(k).map(|(targets, off_axis)| (k, targets, off_axis)))
        .min_by(|a, b| a.2.total_cmp(&b.2))
        .map(|(k, targets, _)| (k, targets))
}

/// How many reachable contacts nearer the axis are tried, nearest first.
pub const AXIS_TRIES: usize = 8;

/// `targets` with finger `finger`'s contact moved towards `axis` (through the ball's centre), so
/// that the finger alone rolls through a turn of `total_deg` (with the gait's margin): on the
/// great circle from the axis's end on the finger's side to its grasp contact, the reachable
/// point nearest the axis from which it does (the semi-ball facing the ball, a pre-grasp
/// `clearance_m` out, along the normal or tilted from it), rolled back along the axis where its
/// interval covers the turn only so; and the angle (rad) of that point from the axis. `None`
/// when no such point is found among the [`AXIS_TRIES`] nearest, or the contact is on the axis
/// already.
pub(crate) fn toward_axis(
    hand: &Hand,
    object: &Object,
    targets: &GraspTargets,
    finger: usize,
    axis: DVec3,
    total_deg: f64,
    clearance_m: f64,
) -> Option<(GraspTargets, f64)> {
    let radius_m = object.ball_radius_m()?;
    let centre = object.center();
    let grasp = targets.fingers.get(finger)?.as_ref()?;
    let out = grasp.normal;
    let pole = if out.dot(axis) >= 0.0 { axis } else { -axis };
    let from_pole = out.dot(pole).clamp(-1.0, 1.0).acos();
    let across = (out - out.dot(pole) * pole).normalize_or_zero();
    if across == DVec3::ZERO {
        return None;
    }
    let tip = hand.fingers[finger].finger.geometry().tip_radius_m;
    let step = AXIS_STEP_DEG.to_radians();
    let mut joints: Vec<_> = targets
        .fingers
        .iter()
        .zip(hand.initial_joints())
        .map(|(f, rest)| f.as_ref().map_or(rest, |f| f.contact_joints))
        .collect();
    let (mut phi, mut tries): (f64, usize) = (0.0, 0);
    while phi < from_pole - 0.5 * step && tries < AXIS_TRIES {
        let off_axis = phi;
        let normal = phi.cos() * pole + phi.sin() * across;
        phi += step;
        let contact = centre + (radius_m + tip) * normal;
        let Some(moved) = reach_contact(hand, finger, contact, normal, clearance_m) else {
            continue;
        };
        tries += 1;
        joints[finger] = moved.contact_joints;
        let (lo, hi) = interval_alone(hand, object, &joints, finger, axis, total_deg);
        let moved = if hi >= total_deg {
            moved
        } else if hi - lo >= total_deg {
            // Started where the turn leaves equal room at both ends of the finger's reach (the
            // interval's ends are the margin's share of it).
            let back_deg = 0.5 * (total_deg - hi - lo) / GAIT_MARGIN;
            let Some(rolled) =
                finger_rolled_back(hand, object, finger, &moved, axis, back_deg, clearance_m)
            else {
                continue;
            };
            rolled
        } else {
            continue;
        };
        let mut fingers = targets.fingers.clone();
        fingers[finger] = Some(moved);
        let joint_margin_rad = fingers
            .iter()
            .enumerate()
            .filter_map(|(i, f)| f.as_ref().map(|f| (i, f)))
            .map(|(i, f)| {
                joint_margin(hand, i, &f.contact_joints).min(joint_margin(
                    hand,
                    i,
                    &f.pregrasp_joints,
                ))
            })
            .fold(f64::INFINITY, f64::min);
        return Some((
            GraspTargets {
                fingers,
                joint_margin_rad,
                ..*targets
            },
            off_axis,
        ));
    }
    None
}

/// The finger's targets with its semi-ball's centre at `contact` (outward normal `normal`): the
/// IK solution facing the ball with the most joint margin that also reaches a pre-grasp.
fn reach_contact(
    hand: &Hand,
    finger: usize,
    contact: DVec3,
    normal: DVec3,
    clearance_m: f64,
) -> Option<FingerTargets> {
    let mounted = &hand.fingers[finger];
    let solutions = hand.inverse_in_palm(finger, contact, None).ok()?;
    let mut best: Option<(f64, FingerTargets)> = None;
    for s in &solutions {
        let points = mounted.finger.joint_points(&s.joints);
        let link4 = mounted
            .palm_from_base
            .transform_vector((points[3] - points[2]).normalize());
        if link4.dot(-normal) < MIN_FACING_COS {
            continue;
        }
        let Some((pregrasp, pregrasp_joints)) = pregrasp_for(
            hand,
            finger,
            contact,
            normal,
            &s.joints,
            s.branch,
            clearance_m,
        ) else {
            continue;
        };
        let margin =
            joint_margin(hand, finger, &s.joints).min(joint_margin(hand, finger, &pregrasp_joints));
        if best.as_ref().is_none_or(|(m, _)| margin > *m) {
            best = Some((
                margin,
                FingerTargets {
                    contact,
                    pregrasp,
                    normal,
                    contact_joints: s.joints,
                    pregrasp_joints,
                    branch: s.branch,
                },
            ));
        }
    }
    best.map(|(_, t)| t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::task::Task;

    /// The demo grasp's thumb moved towards the palm's x axis: nearer the axis than its grasp
    /// contact, on the ball, facing it, the other fingers unchanged.
    #[test]
    fn the_thumb_moves_towards_the_axis_and_the_rest_stay() {
        let hand = Hand::bh4();
        let task = Task::ball();
        let used = vec![true; 4];
        let targets =
            crate::grasp::candidates(&hand, &task.object, &task.grasp, &used).unwrap()[0].clone();
        let axis = DVec3::new(1.0, 0.3, 0.2).normalize();
        let (moved, _) = toward_axis(&hand, &task.object, &targets, 0, axis, 180.0, 0.015).unwrap();
        let before = targets.fingers[0].unwrap();
        let after = moved.fingers[0].unwrap();
        let off_axis = |n: DVec3| n.dot(-axis).clamp(-1.0, 1.0).acos();
        assert!(off_axis(after.normal) < off_axis(before.normal) - 1e-3);
        let centre = task.object.center();
        let tip = hand.fingers[0].finger.geometry().tip_radius_m;
        let r = task.object.ball_radius_m().unwrap();
        assert!((after.contact.distance(centre) - (r + tip)).abs() < 1e-12);
        assert!(
            hand.tip_in_palm(0, &after.contact_joints)
                .distance(after.contact)
                < 1e-9
        );
        assert_eq!(moved.fingers[1..], targets.fingers[1..]);
    }
}
