use glam::{DQuat, DVec3};
use glamx::DPose3;
use proptest::prelude::*;

use super::RollingFinger;
use crate::finger::FingerJoints;
use crate::hand::Hand;
use crate::planner::plan;
use crate::task::Task;

const RADIUS: f64 = 0.035;

/// The demo's grasped state: joints of every finger in contact with the ball.
fn grasped() -> (Hand, DVec3, Vec<FingerJoints>) {
    let hand = Hand::bh4();
    let plan = plan(&Task::ball(), &hand).expect("demo plan");
    let end = plan.phases[1].end_s;
    let s = plan.samples.iter().rfind(|s| s.t <= end + 1e-12).unwrap();
    let joints = s.fingers.iter().map(|f| f.joints_rad).collect();
    (hand, plan.object.center(), joints)
}

/// Link 4's orientation in the palm frame (x along the link): `Rz(theta1) R(-y, theta2+3+4)`.
fn link4_rotation(hand: &Hand, index: usize, q: &FingerJoints) -> DQuat {
    hand.fingers[index].palm_from_base.rotation
        * DQuat::from_rotation_z(q[0])
        * DQuat::from_axis_angle(-DVec3::Y, q[1] + q[2] + q[3])
}

#[test]
fn link4_rotation_matches_the_joint_points() {
    let (hand, _, joints) = grasped();
    for (i, q) in joints.iter().enumerate() {
        let p = hand.fingers[i].finger.joint_points(q);
        let along = hand.fingers[i]
            .palm_from_base
            .transform_vector((p[3] - p[2]).normalize());
        assert!((link4_rotation(&hand, i, q) * DVec3::X - along).length() < 1e-12);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// No slip: over a small ball motion, the semi-ball's material point at the contact moves
    /// with the ball's surface point (to second order in the step), and the contact holds.
    #[test]
    fn the_contact_point_moves_with_the_ball(
        finger in 0usize..4,
        dc in prop::array::uniform3(-1.0f64..1.0),
        dw in prop::array::uniform3(-1.0f64..1.0),
    ) {
        let (hand, centre, joints) = grasped();
        let q0 = joints[finger];
        let r_tip = hand.fingers[finger].finger.geometry().tip_radius_m;
        let rolling = RollingFinger { hand: &hand, index: finger, ball_radius_m: RADIUS, shape: None };
        let (dc, dw) = (DVec3::from_array(dc) * 1e-6, DVec3::from_array(dw) * 1e-5);
        let from = DPose3::from_translation(centre);
        let turn = DQuat::from_scaled_axis(dw);
        let to = DPose3::from_parts(centre + dc, turn);
        let q1 = rolling.roll(&q0, &from, &to).unwrap();

        let p0 = hand.tip_in_palm(finger, &q0);
        let n0 = (p0 - centre).normalize();
        let contact = centre + RADIUS * n0;
        let p1 = hand.tip_in_palm(finger, &q1);
        let finger_point = p1
            + link4_rotation(&hand, finger, &q1)
                * link4_rotation(&hand, finger, &q0).inverse()
                * (contact - p0);
        let ball_point = centre + dc + turn * (contact - centre);
        // First-order motion is ~1e-6 m (a slipping model is off by ~1e-7 m); the mismatch of
        // rolling is second order.
        prop_assert!((finger_point - ball_point).length() < 1e-10, "{}", (finger_point - ball_point).length());
        prop_assert!(((p1 - (centre + dc)).length() - (RADIUS + r_tip)).abs() < 1e-12);
    }

    /// Rolling is reversible: the reversed motion brings the finger back.
    #[test]
    fn rolling_back_returns(finger in 0usize..4, angle in -0.2f64..0.2, lift in -0.005f64..0.005) {
        let (hand, centre, joints) = grasped();
        let rolling = RollingFinger { hand: &hand, index: finger, ball_radius_m: RADIUS, shape: None };
        let from = DPose3::from_translation(centre);
        let to = DPose3::from_parts(centre + DVec3::new(0.0, 0.0, lift), DQuat::from_rotation_z(angle));
        let there = rolling.roll(&joints[finger], &from, &to).unwrap();
        let back = rolling.roll(&there, &to, &from).unwrap();
        for j in 0..4 {
            prop_assert!((back[j] - joints[finger][j]).abs() < 1e-7, "joint {j}: {} vs {}", back[j], joints[finger][j]);
        }
    }
}

/// The contact travels: turning the ball about the palm normal moves the contact over the ball by
/// less than the rigid carry would (the tip rolls), and the contact holds.
#[test]
fn rolling_differs_from_the_rigid_carry() {
    let (hand, centre, joints) = grasped();
    let rolling = RollingFinger {
        hand: &hand,
        index: 1,
        ball_radius_m: RADIUS,
        shape: None,
    };
    let from = DPose3::from_translation(centre);
    let turn = DQuat::from_rotation_z(10f64.to_radians());
    let to = DPose3::from_parts(centre, turn);
    let rolled = hand.tip_in_palm(1, &rolling.roll(&joints[1], &from, &to).unwrap());
    let start = hand.tip_in_palm(1, &joints[1]);
    let carried = centre + turn * (start - centre);
    let r_tip = hand.fingers[1].finger.geometry().tip_radius_m;
    assert!(((rolled - centre).length() - (RADIUS + r_tip)).abs() < 1e-12);
    assert!(
        (rolled - carried).length() > 1e-4,
        "{}",
        (rolled - carried).length()
    );
}

/// Every kind of stop is found where it must be, and only there.
#[test]
fn roll_stops_are_named() {
    use super::{roll_stop, RollStop};
    let hand = Hand::bh4();
    let finger = &hand.fingers[1].finger;
    // A comfortable grasped posture: no stop.
    let (_, centre_palm, joints) = grasped();
    let centre = hand.palm_to_base(1, centre_palm);
    assert_eq!(roll_stop(finger, &joints[1], centre), None);
    // theta1 past its range.
    let mut q = joints[1];
    q[0] = 0.5;
    assert!(matches!(
        roll_stop(finger, &q, centre),
        Some(RollStop::JointLimit { joint: 0, .. })
    ));
    // Nearly straight: full extension.
    let straight = finger.coupled([0.0, 1.9, 0.02]);
    let tip = finger.forward(&straight);
    let inward_centre = tip
        + 0.047
            * (finger.joint_points(&straight)[3] - finger.joint_points(&straight)[2]).normalize();
    assert!(matches!(
        roll_stop(finger, &straight, inward_centre),
        Some(RollStop::FullExtension { .. })
    ));
    // Curled until the tip is over the abduction axis.
    // The signed radial distance changes sign along theta2 (theta3 = 0.25): bisect to it.
    let radial = |t2: f64| {
        let q = finger.coupled([0.0, t2, 0.25]);
        let tip = finger.forward(&q);
        tip.x
    };
    let (mut lo, mut hi) = (1.38, 2.0);
    assert!(
        radial(lo) * radial(hi) < 0.0,
        "{} {}",
        radial(lo),
        radial(hi)
    );
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if radial(lo) * radial(mid) <= 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let over_axis = finger.coupled([0.0, lo, 0.25]);
    assert!(finger.forward(&over_axis).truncate().length() < 1e-3);
    let points = finger.joint_points(&over_axis);
    let ahead = points[3] + 0.047 * (points[3] - points[2]).normalize();
    assert!(matches!(
        roll_stop(finger, &over_axis, ahead),
        Some(RollStop::TipOverAxis { .. })
    ));
    // The ball beside the semi-ball, not ahead of it: the rim.
    let p = finger.joint_points(&joints[1]);
    let along = (p[3] - p[2]).normalize();
    let side = along.cross(DVec3::Z).normalize();
    let beside = p[3] + 0.047 * (0.1 * along + side).normalize();
    assert!(matches!(
        roll_stop(finger, &joints[1], beside),
        Some(RollStop::Rim { angle_deg }) if angle_deg > 80.0
    ));
}
