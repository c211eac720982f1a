//! Does a grasp hold the ball where the task puts the palm? The fingertips on the ball become
//! point contacts with friction ([`super::quality`]); gravity pulls the ball along the world's
//! -z, turned into the palm frame by the task's palm pose. The grasp holds when the contacts
//! balance at least the ball's weight: [`holding_alpha`] `>= 1`.
//!
//! How hard a finger can press: its share of the task's grip ([`super::grip::balanced_grip`]
//! times `grasp.grip_force_n`, the feed-forward a grasp controller applies), plus what its
//! position servo gives when the ball pushes it back by [`HOLD_DISPLACEMENT_M`]: the finger's
//! stiffness along the contact normal (`1 / (n^T J K^-1 J^T n)`, `K` the joint servos of the
//! hand file, the coupled joint's folded into `theta3`'s) times that displacement. A ball that
//! needs more than that to be held moves farther than the plan allows.
//!
//! A contact's friction is the smaller of the ball's (`object.friction`) and the fingers'
//! ([`FINGER_FRICTION`], the simulation's).

use glam::DVec3;

use super::grip::{balanced_grip, grip_imbalance};
use super::quality::{holding, least_friction, quality, Contact, WrenchSpaceOptions};
use crate::error::Result;
use crate::finger::FingerJoints;
use crate::hand::pose_from_row_major;
use crate::hand::Hand;
use crate::object::Object;
use crate::plan::GraspQuality;
use crate::task::Task;

/// The fingertips' Coulomb coefficient (the simulation's finger friction).
pub const FINGER_FRICTION: f64 = 1.0;

/// How far (m) the held ball may be pushed into a finger for its servo to press harder: half the
/// millimetre a plan's final pose may be off by in physics.
pub const HOLD_DISPLACEMENT_M: f64 = 5e-4;

/// The most of the grip the fingers that stay while one is lifted may leave unbalanced
/// ([`grip_imbalance`]): beyond it the rest pushes the ball against friction alone, and in
/// physics it rolls off the fingers that are left.
pub const MAX_GRIP_IMBALANCE: f64 = 0.05;

/// Standard gravity (m/s^2).
pub const GRAVITY_M_S2: f64 = 9.81;

/// What the holding test needs of a task.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoldSetup {
    /// The object's centre (palm frame, m).
    pub centre: DVec3,
    /// The torque scale (m): the ball's radius; for another object the radius of its bounding
    /// ball about the centre (GraspIt!'s convention: the object's largest radius).
    pub radius_m: f64,
    /// The object's shape and orientation (its centre is `centre`): where the fingertips touch
    /// a cylinder or a box, and the surface normal there.
    pub object: Object,
    /// The contacts' Coulomb coefficient.
    pub friction: f64,
    /// The mean grip force of a pressing finger (N).
    pub grip_force_n: f64,
    /// Gravity in the palm frame (m/s^2).
    pub gravity_m_s2: DVec3,
    /// The ball's mass (kg).
    pub mass_kg: f64,
    /// How far (m) the ball may push a finger back for its servo to press harder
    /// ([`HOLD_DISPLACEMENT_M`]).
    pub give_m: f64,
}

impl HoldSetup {
    /// The task's ball, friction, grip and gravity (the palm's pose from `[world]`).
    pub fn of_task(task: &Task) -> HoldSetup {
        let radius_m = task
            .object
            .ball_radius_m()
            .unwrap_or_else(|| task.object.bounding_radius_m());
        let palm_from_world = pose_from_row_major(&task.physics.world_from_palm)
            .map_or(glamx::DPose3::IDENTITY, |p| p.inverse());
        let gravity = palm_from_world.transform_vector(DVec3::new(0.0, 0.0, -GRAVITY_M_S2));
        HoldSetup {
            centre: task.object.center(),
            radius_m,
            object: task.object,
            friction: task.physics.object_friction.min(FINGER_FRICTION),
            grip_force_n: task.grasp.grip_force_n,
            gravity_m_s2: gravity,
            mass_kg: task.physics.object_mass_kg,
            give_m: HOLD_DISPLACEMENT_M,
        }
    }

    /// The ball's weight in the palm frame (N).
    pub fn weight_n(&self) -> DVec3 {
        self.mass_kg * self.gravity_m_s2
    }

    /// The contacts of the fingers at `joints` (`None`: not touching) and how hard each can
    /// press (N): its grip share and its servo's give. The third list is the finger of each
    /// contact; the fourth each finger's grip share alone.
    fn contacts(
        &self,
        hand: &Hand,
        joints: &[Option<FingerJoints>],
    ) -> (Vec<Contact>, Vec<f64>, Vec<usize>, Vec<f64>) {
        let inward = self.inward(hand, joints);
        let targets: Vec<f64> = inward
            .iter()
            .map(|u| if *u == DVec3::ZERO { 0.0 } else { 1.0 })
            .collect();
        let shares = balanced_grip(&inward, &targets);
        let mut contacts = Vec::new();
        let mut most = Vec::new();
        let mut fingers = Vec::new();
        let mut grips = vec![0.0; joints.len()];
        for (i, (u, share)) in inward.iter().zip(&shares).enumerate() {
            let Some(q) = joints[i] else { continue };
            if *u == DVec3::ZERO {
                continue;
            }
            let point = match self.object {
                Object::Sphere { .. } => self.centre - self.radius_m * *u,
                // The semi-ball touches the surface one tip radius in from its centre.
                _ => hand.tip_in_palm(i, &q) + hand.fingers[i].finger.geometry().tip_radius_m * *u,
            };
            contacts.push(Contact::point(point, *u, self.friction));
            grips[i] = share * self.grip_force_n;
            most.push(grips[i] + normal_stiffness(hand, i, &q, *u) * self.give_m);
            fingers.push(i);
        }
        (contacts, most, fingers, grips)
    }

    /// Every finger's unit inward normal (zero for a finger not touching).
    pub(crate) fn inward(&self, hand: &Hand, joints: &[Option<FingerJoints>]) -> Vec<DVec3> {
        joints
            .iter()
            .enumerate()
            .map(|(i, q)| {
                q.map_or(DVec3::ZERO, |q| {
                    let tip = hand.tip_in_palm(i, &q);
                    match self.object {
                        Object::Sphere { .. } => (self.centre - tip).normalize_or_zero(),
                        // Against the outward surface normal nearest the tip.
                        _ => {
                            let orientation = self.object.orientation();
                            let local = orientation.inverse() * (tip - self.centre);
                            -(orientation * self.object.outward_normal(local))
                        }
                    }
                })
            })
            .collect()
    }

    fn options(&self) -> WrenchSpaceOptions {
        WrenchSpaceOptions::new(self.centre, self.radius_m)
    }
}

/// A finger's stiffness (N/m) along the unit `normal` (palm frame) at `joints`: how much harder
/// its position servos press when its tip is pushed back along the normal, `1 / (n^T J K^-1 J^T
/// n)` with `K` the hand file's joint stiffnesses (the coupled `theta4`'s folded into
/// `theta3`'s: `k3 + c^2 k4`). Zero where the servos give no stiffness.
pub fn normal_stiffness(hand: &Hand, finger: usize, joints: &FingerJoints, normal: DVec3) -> f64 {
    let mounted = &hand.fingers[finger];
    let Some(folded) = folded_stiffness(hand, finger) else {
        return 0.0;
    };
    let n = mounted.palm_from_base.inverse_transform_vector(normal);
    let jt_n = mounted.finger.jacobian(joints).transpose() * n;
    let compliance: f64 = (0..3).map(|j| jt_n[j] * jt_n[j] / folded[j]).sum();
    if compliance > 0.0 {
        1.0 / compliance
    } else {
        0.0
    }
}

/// Finger `finger`'s servo stiffness (N m/rad) on its three actuated joints, the coupled
/// `theta4`'s folded into `theta3`'s (`k3 + c^2 k4`); `None` where one gives none.
pub(crate) fn folded_stiffness(hand: &Hand, finger: usize) -> Option<[f64; 3]> {
    let g = hand.fingers[finger].finger.geometry();
    let k = g.drive.stiffness_nm_per_rad;
    let folded = [k[0], k[1], k[2] + g.coupling * g.coupling * k[3]];
    folded.iter().all(|&s| s > 0.0).then_some(folded)
}

/// The largest multiple of the ball's weight the fingers at `joints` (`None`: not touching)
/// hold (0 when they cannot hold any of it, or when fewer than two touch).
///
/// ```
/// use handplan::grasp::holds::{holding_alpha, HoldSetup};
/// use handplan::{planner::plan, task::Task, Hand};
/// let (task, hand) = (Task::ball(), Hand::bh4());
/// let plan = plan(&task, &hand).unwrap();
/// let start = plan.manipulation_span().unwrap().0;
/// let grasped = plan.samples.iter().find(|s| s.t >= start).unwrap();
/// let joints: Vec<_> = grasped.fingers.iter().map(|f| Some(f.joints_rad)).collect();
/// // The demo's friction grip holds the ball several times over, palm down.
/// assert!(holding_alpha(&HoldSetup::of_task(&task), &hand, &joints).unwrap() > 2.0);
/// ```
pub fn holding_alpha(
    setup: &HoldSetup,
    hand: &Hand,
    joints: &[Option<FingerJoints>],
) -> Result<f64> {
    let (contacts, most, _, _) = setup.contacts(hand, joints);
    if contacts.len() < 2 {
        return Ok(0.0);
    }
    Ok(holding(&contacts, &most, setup.weight_n(), &setup.options())?.alpha)
}

/// The holding test for the fingers that stay while another is lifted: [`holding_alpha`], or 0
/// where their grip cannot balance among themselves without friction ([`grip_imbalance`] above
/// [`MAX_GRIP_IMBALANCE`]). The wrench test alone lets friction carry an unbalanced grip (three
/// fingers on one side of the ball, friction cones reaching past the half circle), but a
/// position-servoed hand does not hold such a ball still: the grip pushes it until it rolls off
/// the weakest contact (seen in rapier when the BH-4's thumb lifts before the index and the
/// ring spread around the ball).
///
/// ```
/// use handplan::grasp::holds::{lift_holding_alpha, HoldSetup};
/// use handplan::{planner::plan, task::Task, Hand};
/// let (task, hand) = (Task::ball(), Hand::bh4());
/// let plan = plan(&task, &hand).unwrap();
/// let start = plan.manipulation_span().unwrap().0;
/// let grasped = plan.samples.iter().find(|s| s.t >= start).unwrap();
/// let mut joints: Vec<_> = grasped.fingers.iter().map(|f| Some(f.joints_rad)).collect();
/// let setup = HoldSetup::of_task(&task);
/// // The thumb lifted: index, middle and ring are on one side of the ball.
/// joints[0] = None;
/// assert_eq!(lift_holding_alpha(&setup, &hand, &joints).unwrap(), 0.0);
/// ```
pub fn lift_holding_alpha(
    setup: &HoldSetup,
    hand: &Hand,
    joints: &[Option<FingerJoints>],
) -> Result<f64> {
    let inward = setup.inward(hand, joints);
    let pressing: Vec<f64> = inward
        .iter()
        .map(|u| if *u == DVec3::ZERO { 0.0 } else { 1.0 })
        .collect();
    if grip_imbalance(&inward, &balanced_grip(&inward, &pressing)) > MAX_GRIP_IMBALANCE {
        return Ok(0.0);
    }
    holding_alpha(setup, hand, joints)
}

/// The quality of the grasp with the fingers at `joints`: epsilon, volume, force closure, and
/// the holding test (alpha, the least friction, each finger's force).
pub fn grasp_quality(
    setup: &HoldSetup,
    hand: &Hand,
    joints: &[Option<FingerJoints>],
) -> Result<GraspQuality> {
    let (contacts, most, fingers, grip_n) = setup.contacts(hand, joints);
    let mut normal_forces_n = vec![0.0; joints.len()];
    let gravity_in_palm = setup.gravity_m_s2.to_array();
    if contacts.len() < 2 {
        return Ok(GraspQuality {
            epsilon_l1: 0.0,
            volume_l1: 0.0,
            force_closure: false,
            holding_alpha: 0.0,
            least_friction: None,
            normal_forces_n,
            grip_n,
            gravity_in_palm,
        });
    }
    let options = setup.options();
    let metrics = quality(&contacts, &options, false)?;
    let held = holding(&contacts, &most, setup.weight_n(), &options)?;
    for (k, &i) in fingers.iter().enumerate() {
        normal_forces_n[i] = held.forces.get(k).map_or(0.0, |f| f.normal_n);
    }
    Ok(GraspQuality {
        epsilon_l1: metrics.epsilon_l1,
        volume_l1: metrics.volume_l1,
        force_closure: metrics.force_closure,
        holding_alpha: held.alpha,
        least_friction: least_friction(&contacts, &most, setup.weight_n(), &options)?,
        normal_forces_n,
        grip_n,
        gravity_in_palm,
    })
}
