//! Ball-pose feedback: each stroke of the operation rolled from where the ball really is.
//!
//! A plan is open loop: every re-placement leaves the ball a fraction of a degree from its
//! planned pose (the servos' compliance as the grip is shared anew), the next finger lands on
//! the planned ball, and over a gait the errors add up. A hand that senses the ball's pose
//! (vision, or tactile contact locations) starts each stroke from the pose it measures: with
//! [`SimOptions::pose_feedback`](crate::SimOptions::pose_feedback), at the start of every
//! `operate` phase the simulation reads the ball's pose and the fingers' joints, puts each
//! holding finger's semi-ball exactly onto the measured ball (IK nearest the measured joints),
//! and rolls the fingers with handplan's rolling contact (as the planner does) so that the ball
//! goes from the measured pose to the stroke's planned end, the error taken out smoothly over
//! the stroke. The samples after the stroke that hold a finger where the stroke left it (the
//! fingers that stay while another is re-placed, the lifted one while it unloads) hold it where
//! the corrected stroke left it. Where the correction cannot be rolled (a joint range, a
//! singular posture, a measured tip off the ball) the stroke runs as planned.
//!
//! The same hand senses its contact forces (fingertip force sensors, or the motors' currents):
//! with feedback each finger's grip is regulated on its measured normal force ([`GripRegulator`]).
//! Open loop the grip is a feed-forward force on top of the position servo, and where the ball
//! drifts a few tenths of a millimetre from a finger's planned contact the servo's stiffness
//! takes the grip away (on the BH-4 about 4 N/mm at the tip against a 1-2 N grip): the finger
//! stops pressing, the two left pinch the ball, and it rolls out between them (seen in rapier in
//! long gaits and palm down).

use handplan::glam::{DQuat, DVec3};
use handplan::glamx::DPose3;
use handplan::hand::pose_from_row_major;
use handplan::plan::{PhaseKind, Plan};
use handplan::rolling::{RollState, RollingFinger};
use handplan::trajectory::quintic;
use handplan::Hand;

/// How far (m) a measured tip may be off the measured ball's surface for the stroke to be
/// rolled from it: the contact's compliance is a fraction of a millimetre; farther, the finger
/// is not touching and rolling from there would be a guess.
const MAX_TIP_GAP_M: f64 = 1e-3;

/// The most a joint (rad) of the corrected stroke's first sample may differ from the measured
/// posture: more means the IK put the finger on another branch.
const MAX_START_JUMP_RAD: f64 = 0.05;

/// How fast (1/s) the grip's correction follows a finger's normal force error: the force
/// error is integrated, so a lost grip comes back within about 10 ms.
pub const GRIP_FEEDBACK_RATE: f64 = 100.0;

/// Each finger's grip regulated on its measured normal force, one way: the commanded force is
/// the planned one plus the integral of the shortfall (what the plan asks less what the ball
/// feels), never less than planned and at most two grips more (a finger that lost its contact
/// does not wind up); reset whenever the plan asks that finger for no grip. Only a lost grip is
/// restored: a finger that feels more than its share is carrying the ball's weight, which the
/// planned shares (a squeeze balanced without gravity) leave out, and easing it off lets the ball
/// slide (tried: regulated both ways, rapier held 2 of 19 turns of 90 deg with the palm
/// sideways, 10 without the regulation, 11 one way). It integrates from the moment a finger's
/// grip comes on, before the finger touches, so a re-placed finger touches down pressing harder
/// than planned; waiting for the touch held fewer turns palm down (46 of the sweep's 83, not 49).
#[derive(Debug, Clone)]
pub(crate) struct GripRegulator {
    extra_n: Vec<f64>,
}

impl GripRegulator {
    pub(crate) fn new(fingers: usize) -> GripRegulator {
        GripRegulator {
            extra_n: vec![0.0; fingers],
        }
    }

    /// Corrects the planned grip `forces` (per finger, along its inward normal) by the normal
    /// forces `measured_n` of the step before, over a step of `dt_s`; `grip_n` is the grip of a
    /// fully pressing finger.
    pub(crate) fn regulate(
        &mut self,
        forces: &mut [DVec3],
        measured_n: &[f64],
        dt_s: f64,
        grip_n: f64,
    ) {
        for ((force, extra), measured) in forces
            .iter_mut()
            .zip(self.extra_n.iter_mut())
            .zip(measured_n)
        {
            let wanted = force.length();
            if wanted <= 0.0 {
                *extra = 0.0;
                continue;
            }
            *extra =
                (*extra + GRIP_FEEDBACK_RATE * (wanted - measured) * dt_s).clamp(0.0, 2.0 * grip_n);
            *force *= (wanted + *extra) / wanted;
        }
    }
}

/// Rolls operate phase `phase` of `executed` from the measured ball pose and joints, writing the
/// corrected joints into `executed`'s samples; `false` (and `executed` untouched) where it
/// cannot.
pub(crate) fn correct_stroke(
    executed: &mut Plan,
    hand: &Hand,
    phase: usize,
    measured_ball: DPose3,
    measured_joints: &[[f64; 4]],
) -> bool {
    let Some(corrected) = rolled_stroke(executed, hand, phase, measured_ball, measured_joints)
    else {
        return false;
    };
    let (start, end) = (executed.phases[phase].start_s, executed.phases[phase].end_s);
    let samples = &mut executed.samples;
    let first = samples.partition_point(|s| s.t <= start);
    let last = samples.partition_point(|s| s.t <= end + 1e-9);
    let planned_end: Vec<[f64; 4]> = samples[last - 1]
        .fingers
        .iter()
        .map(|f| f.joints_rad)
        .collect();
    for (k, joints) in (first..last).zip(&corrected) {
        for (i, q) in joints.iter().enumerate() {
            if let Some(q) = q {
                samples[k].fingers[i].joints_rad = *q;
                samples[k].fingers[i].tip_m = hand.tip_in_palm(i, q).to_array();
            }
        }
    }
    // After the stroke, a finger the plan holds where the stroke left it stays where the
    // corrected stroke left it, until the plan moves it.
    let Some(corrected_end) = corrected.last() else {
        return true;
    };
    for (i, q) in corrected_end.iter().enumerate() {
        let Some(q) = q else { continue };
        for sample in samples[last..].iter_mut() {
            let f = &mut sample.fingers[i];
            let unmoved = f
                .joints_rad
                .iter()
                .zip(&planned_end[i])
                .all(|(a, b)| (a - b).abs() <= 1e-12);
            if !unmoved {
                break;
            }
            f.joints_rad = *q;
            f.tip_m = hand.tip_in_palm(i, q).to_array();
        }
    }
    true
}

/// The corrected joints of phase `phase`'s samples (after its start), per holding finger
/// (`None` for the others).
fn rolled_stroke(
    plan: &Plan,
    hand: &Hand,
    phase: usize,
    measured_ball: DPose3,
    measured_joints: &[[f64; 4]],
) -> Option<Vec<Vec<Option<[f64; 4]>>>> {
    let p = plan.phases.get(phase)?;
    if p.kind != PhaseKind::Operate || measured_joints.len() != hand.fingers.len() {
        return None;
    }
    // Rolling is modelled on the ball only (other objects are moved by translations).
    let radius_m = plan.object.ball_radius_m()?;
    let samples = &plan.samples;
    let first = samples.partition_point(|s| s.t <= p.start_s);
    let last = samples.partition_point(|s| s.t <= p.end_s + 1e-9);
    if first == 0 || first >= last {
        return None;
    }
    let planned_start = pose_from_row_major(&samples[first - 1].object_pose)?;
    // The error in the ball's own frame, taken out over the stroke.
    let error = planned_start.inverse() * measured_ball;
    let (error_axis, error_angle) = error.rotation.to_axis_angle();
    let centre = measured_ball.translation;
    let mut states: Vec<Option<(RollingFinger, RollState)>> = Vec::new();
    for (i, mounted) in hand.fingers.iter().enumerate() {
        if !p.holding.get(i).copied().unwrap_or(false) {
            states.push(None);
            continue;
        }
        let measured = measured_joints[i];
        let tip = hand.tip_in_palm(i, &measured);
        let r_tip = mounted.finger.geometry().tip_radius_m;
        let out = tip - centre;
        if (out.length() - radius_m - r_tip).abs() > MAX_TIP_GAP_M {
            return None;
        }
        let on_ball = centre + out.normalize() * (radius_m + r_tip);
        let solutions = hand.inverse_in_palm(i, on_ball, Some(&measured)).ok()?;
        let start = solutions.first()?.joints;
        if start
            .iter()
            .zip(&measured)
            .any(|(a, b)| (a - b).abs() > MAX_START_JUMP_RAD)
        {
            return None;
        }
        let rolling = RollingFinger {
            hand,
            index: i,
            ball_radius_m: radius_m,
            shape: None,
        };
        states.push(Some((rolling, RollState::new(start, measured_ball))));
    }
    let span = (p.end_s - p.start_s).max(f64::EPSILON);
    let mut corrected = Vec::with_capacity(last - first);
    for sample in &samples[first..last] {
        let planned = pose_from_row_major(&sample.object_pose)?;
        let left = 1.0 - quintic((sample.t - p.start_s) / span);
        let remaining = DPose3::from_parts(
            error.translation * left,
            DQuat::from_axis_angle(error_axis, error_angle * left),
        );
        let target = planned * remaining;
        let mut row = Vec::with_capacity(states.len());
        for state in states.iter_mut() {
            row.push(match state {
                Some((rolling, state)) => {
                    rolling.advance(state, &target).ok()?;
                    Some(state.joints)
                }
                None => None,
            });
        }
        corrected.push(row);
    }
    Some(corrected)
}

#[cfg(test)]
mod tests {
    use super::*;
    use handplan::planner::plan;
    use handplan::task::Task;

    /// A finger that feels less than it is asked for presses harder, one that feels more
    /// presses as planned, within the bounds; a finger asked for nothing is reset.
    #[test]
    fn the_grip_follows_the_measured_force() {
        let mut regulator = GripRegulator::new(3);
        let planned = [DVec3::X, -DVec3::X, DVec3::ZERO];
        let mut forces = planned;
        // 10 ms at 1 kHz with the first finger feeling nothing and the second twice its grip.
        for _ in 0..10 {
            forces = planned;
            regulator.regulate(&mut forces, &[0.0, 2.0, 0.0], 1e-3, 1.0);
        }
        assert!((forces[0].x - 2.0).abs() < 1e-12, "{forces:?}");
        assert!((forces[1].x + 1.0).abs() < 1e-12, "{forces:?}");
        assert_eq!(forces[2], DVec3::ZERO);
        // Wound up no further than two grips more.
        for _ in 0..1000 {
            forces = planned;
            regulator.regulate(&mut forces, &[0.0, 2.0, 0.0], 1e-3, 1.0);
        }
        assert!((forces[0].x - 3.0).abs() < 1e-12, "{forces:?}");
        // Asked for nothing: reset.
        let mut off = [DVec3::ZERO; 3];
        regulator.regulate(&mut off, &[0.0; 3], 1e-3, 1.0);
        let mut on = planned;
        regulator.regulate(&mut on, &[1.0, 1.0, 0.0], 1e-3, 1.0);
        assert!((on[0].x - 1.0).abs() < 1e-12, "{on:?}");
    }

    /// The demo ball turned 90 deg about the palm normal (one stroke), the stroke's phase index,
    /// the planned ball pose and joints at its start.
    fn one_stroke() -> (Hand, Plan, usize, DPose3, Vec<[f64; 4]>) {
        let hand = Hand::bh4();
        let mut task = Task::ball();
        task.operation.translation_m = [0.0; 3];
        task.operation.rotation_xyz_rad = [0.0, 0.0, 90f64.to_radians()];
        let plan = plan(&task, &hand).expect("plans");
        let phase = plan
            .phases
            .iter()
            .position(|p| p.kind == PhaseKind::Operate)
            .expect("a stroke");
        let start = plan.phases[phase].start_s;
        let k = plan.samples.partition_point(|s| s.t <= start) - 1;
        let ball = pose_from_row_major(&plan.samples[k].object_pose).expect("a pose");
        let joints = plan.samples[k]
            .fingers
            .iter()
            .map(|f| f.joints_rad)
            .collect();
        (hand, plan, phase, ball, joints)
    }

    #[test]
    fn measured_as_planned_the_stroke_is_the_planned_one() {
        let (hand, planned, phase, ball, joints) = one_stroke();
        let mut executed = planned.clone();
        assert!(correct_stroke(&mut executed, &hand, phase, ball, &joints));
        let largest = executed
            .samples
            .iter()
            .zip(&planned.samples)
            .flat_map(|(a, b)| a.fingers.iter().zip(&b.fingers))
            .flat_map(|(a, b)| a.joints_rad.iter().zip(&b.joints_rad))
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(largest < 1e-6, "{largest} rad");
    }

    #[test]
    fn a_stroke_from_a_drifted_ball_ends_on_the_planned_ball_and_starts_where_the_fingers_are() {
        let (hand, planned, phase, ball, joints) = one_stroke();
        // The ball found 0.3 mm and 3 deg off (a sphere turned about its centre touches the
        // same points: the tips stay on it).
        let drifted = DPose3::from_parts(
            ball.translation + DVec3::new(0.0, 0.0003, 0.0),
            DQuat::from_rotation_x(3f64.to_radians()) * ball.rotation,
        );
        let mut executed = planned.clone();
        assert!(correct_stroke(
            &mut executed,
            &hand,
            phase,
            drifted,
            &joints
        ));
        let p = &planned.phases[phase];
        let first = planned.samples.partition_point(|s| s.t <= p.start_s);
        let last = planned.samples.partition_point(|s| s.t <= p.end_s + 1e-9) - 1;
        for (i, mounted) in hand.fingers.iter().enumerate() {
            let q = executed.samples[first].fingers[i].joints_rad;
            assert!(q.iter().zip(&joints[i]).all(|(a, b)| (a - b).abs() < 0.05));
            let end = executed.samples[last].fingers[i].joints_rad;
            assert!(mounted.finger.within_ranges(&end));
            let centre = pose_from_row_major(&planned.samples[last].object_pose)
                .expect("a pose")
                .translation;
            let gap = (hand.tip_in_palm(i, &end) - centre).length()
                - 0.035
                - mounted.finger.geometry().tip_radius_m;
            assert!(gap.abs() < 1e-6, "{}: {gap} m", mounted.finger.name());
            // Rolled another way than planned: the correction moved the fingers.
            let planned_end = planned.samples[last].fingers[i].joints_rad;
            assert!(end
                .iter()
                .zip(&planned_end)
                .any(|(a, b)| (a - b).abs() > 1e-4));
        }
    }

    #[test]
    fn a_finger_off_the_ball_leaves_the_stroke_as_planned() {
        let (hand, planned, phase, ball, mut joints) = one_stroke();
        joints[1] = hand.fingers[1].finger.initial_joints();
        let mut executed = planned.clone();
        assert!(!correct_stroke(&mut executed, &hand, phase, ball, &joints));
        assert_eq!(executed, planned);
    }
}
