//! Rolling contact: a finger's semi-ball rolling without slipping on the held ball while the ball
//! follows its compound motion (the `rolling` contact model of `operate`).
//!
//! At the contact `x = c + R n` (ball centre `c`, radius `R`, outward unit normal `n` towards the
//! semi-ball's centre `p = c + (R + r) n`), the semi-ball's material point must move with the
//! ball's surface point:
//!
//! `J_p q' + r n x (J_w q') = v_c + w x (R n)`
//!
//! with `J_p` the tip-centre Jacobian and `J_w` link 4's angular Jacobian (both coupled; any one
//! frame serves, the finger's base frame is used), `v_c` and `w` the ball's velocity and angular
//! velocity. The normal component keeps
//! `|p - c| = R + r` (the contact holds), the tangential ones forbid slip. Three equations for
//! three actuated joints: each finger's rates follow from the ball's motion alone.

use glam::{DMat3, DVec3};
use glamx::DPose3;

use crate::error::{Error, Result};
use crate::finger::{inverse_with_rcond, FingerJoints, SINGULAR_RCOND};
use crate::hand::Hand;
use crate::object::Object;

/// The largest rotation (rad) of one integration sub-step.
pub const MAX_SUBSTEP_ROTATION_RAD: f64 = 2e-3;

/// The largest translation (m) of one integration sub-step.
pub const MAX_SUBSTEP_TRANSLATION_M: f64 = 1e-4;

/// How far (m) the integration may drift off the contact sphere before the posture is refused:
/// far above the third-order drift of a sub-step (~1e-12 m), reached only where the finger
/// cannot follow the ball.
pub const CONTACT_TOLERANCE_M: f64 = 1e-7;

fn skew(v: DVec3) -> DMat3 {
    DMat3::from_cols(
        DVec3::new(0.0, v.z, -v.y),
        DVec3::new(-v.z, 0.0, v.x),
        DVec3::new(v.y, -v.x, 0.0),
    )
}

/// Where a rolling finger is: its joints, the ball pose they touch, and what the last sub-step
/// learnt (its inverse contact Jacobian, the predictor of the next, and the semi-ball centre;
/// nothing at the start).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RollState {
    /// The finger's joints, in contact with the ball.
    pub joints: FingerJoints,
    /// The ball's pose (palm frame) those joints touch.
    pub ball: DPose3,
    /// The inverse contact Jacobian and the semi-ball centre (base frame) of the last sub-step.
    last: Option<(DMat3, DVec3)>,
}

impl RollState {
    /// A finger at `joints` touching the ball at `ball`.
    pub fn new(joints: FingerJoints, ball: DPose3) -> RollState {
        RollState {
            joints,
            ball,
            last: None,
        }
    }
}

/// One finger of a hand rolling on a ball.
#[derive(Debug, Clone, Copy)]
pub struct RollingFinger<'a> {
    /// The hand.
    pub hand: &'a Hand,
    /// The finger's index in the hand.
    pub index: usize,
    /// The ball's radius (m).
    pub ball_radius_m: f64,
    /// `None`: the ball of `ball_radius_m`. A cylinder or a box (at its initial orientation,
    /// [`Object::orientation`]): the semi-ball rolls on its surface while it is translated (the
    /// same equation with the surface's normal at the contact and `w = 0`; a rotation is refused).
    pub shape: Option<Object>,
}

impl RollingFinger<'_> {
    fn coupled(&self, actuated: [f64; 3]) -> FingerJoints {
        self.hand.fingers[self.index].finger.coupled(actuated)
    }

    /// The inverse of `matrix`, refused as [`Error::NearSingular`] below [`SINGULAR_RCOND`].
    fn inverse(&self, matrix: &DMat3) -> Result<DMat3> {
        match inverse_with_rcond(matrix) {
            (Some(inverse), rc) if rc >= SINGULAR_RCOND => Ok(inverse),
            (_, rc) => Err(Error::NearSingular {
                finger: self.hand.fingers[self.index].finger.name().to_string(),
                rcond: rc,
            }),
        }
    }

    /// The midpoint sub-step's evaluation at `joints` (base frame): the joint increment for the
    /// ball motion `dc`, `dw` about `centre`, the inverse contact Jacobian, the semi-ball centre
    /// and its Jacobian.
    fn evaluate(
        &self,
        joints: &FingerJoints,
        centre: DVec3,
        dc: DVec3,
        dw: DVec3,
    ) -> Result<(DVec3, DMat3, DVec3, DMat3)> {
        let finger = &self.hand.fingers[self.index].finger;
        let r_tip = finger.geometry().tip_radius_m;
        let (tip, jp, jw) = finger.tip_and_jacobians(joints);
        let normal = self.normal(tip, centre);
        let contact = jp + r_tip * skew(normal) * jw;
        let inverse = self.inverse(&contact)?;
        Ok((
            inverse * self.surface_step(tip, centre, dc, dw),
            inverse,
            tip,
            jp,
        ))
    }

    /// The ball surface point's displacement at the contact under the semi-ball at `tip`.
    fn surface_step(&self, tip: DVec3, centre: DVec3, dc: DVec3, dw: DVec3) -> DVec3 {
        match self.shape {
            None => dc + dw.cross(self.ball_radius_m * (tip - centre).normalize()),
            // Translated only (`advance` refuses a rotation).
            Some(_) => dc,
        }
    }

    /// The object's outward normal (base frame) nearest the semi-ball centre `tip`, the object
    /// centred at `centre` (base frame).
    #[inline]
    fn normal(&self, tip: DVec3, centre: DVec3) -> DVec3 {
        match &self.shape {
            None => (tip - centre).normalize(),
            Some(object) => {
                let palm_from_base = self.hand.fingers[self.index].palm_from_base;
                let pose = DPose3::from_translation(palm_from_base * centre);
                palm_from_base
                    .inverse()
                    .transform_vector(object.surface_normal(&pose, palm_from_base * tip))
            }
        }
    }

    /// How far (m) the semi-ball centre `tip` is off the surface it rolls on, less its radius
    /// (base frame, the object centred at `centre`): zero in contact.
    fn contact_gap(&self, tip: DVec3, centre: DVec3, r_tip: f64) -> f64 {
        match &self.shape {
            None => (tip - centre).length() - (self.ball_radius_m + r_tip),
            Some(object) => {
                let palm_from_base = self.hand.fingers[self.index].palm_from_base;
                let pose = DPose3::from_translation(palm_from_base * centre);
                object.surface_distance(&pose, palm_from_base * tip) - r_tip
            }
        }
    }

    /// The joints after the ball moves from the pose `from` to the pose `to` (palm frame; the
    /// ball's centre is each pose's translation), starting in contact at `joints`.
    ///
    /// Integrated with the midpoint rule in sub-steps of at most [`MAX_SUBSTEP_ROTATION_RAD`] and
    /// [`MAX_SUBSTEP_TRANSLATION_M`], then put back onto the contact sphere `|p - c| = R + r`
    /// (the integration's drift from it is of third order in the sub-step). Along a path, keep a
    /// [`RollState`] and call [`RollingFinger::advance`] instead: the same method with one
    /// evaluation of the finger per sub-step instead of two.
    ///
    /// Errors: [`Error::NearSingular`] where the contact Jacobian cannot be inverted;
    /// [`Error::Infeasible`] (phase `operate`) where a joint leaves its range or the contact can
    /// no longer be kept (the ball moved out of the finger's reach).
    ///
    /// ```
    /// use handplan::{planner::plan, rolling::RollingFinger, task::Task, Hand};
    /// use handplan::glam::{DQuat, DVec3};
    /// use handplan::glamx::DPose3;
    /// let hand = Hand::bh4();
    /// let plan = plan(&Task::ball(), &hand).unwrap();
    /// let centre = plan.object.center();
    /// let finger = RollingFinger { hand: &hand, index: 1, ball_radius_m: 0.035, shape: None };
    /// let from = DPose3::from_translation(centre);
    /// let to = DPose3::from_parts(centre, DQuat::from_rotation_z(0.05));
    /// let grasped = plan.contacts_m[1].unwrap();
    /// let start = hand.inverse_in_palm(1, DVec3::from_array(grasped), None).unwrap()[0].joints;
    /// let joints = finger.roll(&start, &from, &to).unwrap();
    /// let tip = hand.tip_in_palm(1, &joints);
    /// // Still in contact: R + r_tip from the centre.
    /// assert!(((tip - centre).length() - 0.047).abs() < 1e-9);
    /// ```
    pub fn roll(&self, joints: &FingerJoints, from: &DPose3, to: &DPose3) -> Result<FingerJoints> {
        let mut state = RollState::new(*joints, *from);
        self.advance(&mut state, to)?;
        Ok(state.joints)
    }

    /// Rolls from `state` (in contact with the ball at `state.ball`) while the ball moves to
    /// `to`; returns the semi-ball centre (palm frame) at the new joints.
    ///
    /// The midpoint's first half-step comes from the previous sub-step's inverse contact Jacobian
    /// (evaluated half a sub-step back) applied at the current normal: an error of second order
    /// in the half-step, which keeps the method's local error of third order, with one
    /// evaluation of the finger per sub-step.
    ///
    /// Errors: as [`RollingFinger::roll`].
    pub fn advance(&self, state: &mut RollState, to: &DPose3) -> Result<DVec3> {
        let mounted = &self.hand.fingers[self.index];
        let palm_from_base = mounted.palm_from_base;
        let base_from_palm = palm_from_base.inverse();
        // The ball's motion in the finger's base frame.
        let (axis, angle) = (to.rotation * state.ball.rotation.inverse()).to_axis_angle();
        let axis = base_from_palm.transform_vector(axis);
        let start = base_from_palm * state.ball.translation;
        let end = base_from_palm * to.translation;
        let travel = end - start;
        if self.shape.is_some() && angle.abs() > 1e-12 {
            return Err(Error::Infeasible {
                phase: "operate".into(),
                finger: mounted.finger.name().to_string(),
                time_s: 0.0,
                reason: format!(
                    "the object turns by {:.3} deg; rolling on a cylinder or a box is modelled \
                     for translations only",
                    angle.to_degrees()
                ),
            });
        }
        let steps = (angle.abs() / MAX_SUBSTEP_ROTATION_RAD)
            .max(travel.length() / MAX_SUBSTEP_TRANSLATION_M)
            .ceil()
            .clamp(1.0, 1e6) as usize;
        let dc = travel / steps as f64;
        let dw = axis * (angle / steps as f64);
        let mut centre = start;
        let mut q = state.joints;
        let mut contact_inverse = DMat3::IDENTITY;
        for _ in 0..steps {
            let first_half = match state.last {
                Some((inverse, tip)) => inverse * self.surface_step(tip, centre, dc, dw),
                None => self.evaluate(&q, centre, dc, dw)?.0,
            };
            let half = self.coupled(std::array::from_fn(|j| q[j] + 0.5 * first_half[j]));
            let (k, inverse, tip_half, jp) = self.evaluate(&half, centre + 0.5 * dc, dc, dw)?;
            let new = self.coupled(std::array::from_fn(|j| q[j] + k[j]));
            // The tip at the new joints, to first order from the midpoint (for the next normal).
            let moved = DVec3::from_array(std::array::from_fn(|j| new[j] - half[j]));
            q = new;
            contact_inverse = inverse;
            state.last = Some((inverse, tip_half + jp * moved));
            centre += dc;
        }
        // Back onto the contact sphere along the normal, without slip: the contact Jacobian's
        // normal row is the tip's, so its inverse (the last midpoint's) turns a normal offset into
        // the joint step. The drift is of third order in the sub-step, so the step is tiny and
        // the Jacobian's age (half a sub-step) leaves a second-order error.
        let r_tip = mounted.finger.geometry().tip_radius_m;
        let (tip, tip_jacobian, _, link4_axis) = mounted.finger.tip_jacobians_and_axis(&q);
        let normal = self.normal(tip, end);
        let drift = self.contact_gap(tip, end, r_tip);
        let step = contact_inverse * (-drift * normal);
        let q = self.coupled(std::array::from_fn(|j| q[j] + step[j]));
        // The step also turns the semi-ball about the contact, so its centre moves by J_p step,
        // with J_p at these joints: exact to second order in the step (~1e-15 m).
        let tip = tip + tip_jacobian * step;
        // The stop tests take the kinematics before the step (off by the step, ~1e-12 rad: far
        // below any margin they test) instead of evaluating the finger again.
        let at = Kinematics {
            tip,
            jacobian: tip_jacobian,
            link4_axis,
        };
        self.check(&q, &at, -normal, drift)?;
        state.joints = q;
        state.ball = *to;
        state.last = Some((contact_inverse, tip));
        Ok(palm_from_base * tip)
    }

    /// The rolled posture must lie in the joint ranges, stay clear of singular postures, touch
    /// the ball with the semi-ball's face and keep the contact; `centre` is the ball's centre in
    /// the base frame.
    fn check(
        &self,
        joints: &FingerJoints,
        at: &Kinematics,
        inward: DVec3,
        drift: f64,
    ) -> Result<()> {
        let finger = &self.hand.fingers[self.index].finger;
        let stopped = |stop: RollStop| Error::RollStopped {
            finger: finger.name().to_string(),
            stop,
        };
        if let Some(stop) = roll_stop_at(finger, joints, at, inward) {
            return Err(stopped(stop));
        }
        if drift.is_nan() || drift.abs() > CONTACT_TOLERANCE_M {
            return Err(stopped(RollStop::ContactLost { drift_m: drift }));
        }
        Ok(())
    }
}

pub mod stop;
pub use stop::{RollStop, ROLL_RIM_ANGLE_DEG, ROLL_SINGULAR_RCOND};

/// Why a finger at `joints`, touching a ball centred at `centre` (base frame), cannot roll there,
/// if it cannot: a joint out of range, too near a singular posture, the contact on the rim.
pub fn roll_stop(
    finger: &crate::finger::Finger,
    joints: &FingerJoints,
    centre: DVec3,
) -> Option<RollStop> {
    let inward = (centre - finger.forward(joints)).normalize();
    roll_stop_inward(finger, joints, inward)
}

/// [`roll_stop`] on any surface: `inward` is the surface's inward unit normal at the contact
/// (base frame).
pub fn roll_stop_inward(
    finger: &crate::finger::Finger,
    joints: &FingerJoints,
    inward: DVec3,
) -> Option<RollStop> {
    let (tip, jacobian, _, link4_axis) = finger.tip_jacobians_and_axis(joints);
    let at = Kinematics {
        tip,
        jacobian,
        link4_axis,
    };
    roll_stop_at(finger, joints, &at, inward)
}

/// What the stop tests need of a finger's posture (base frame): the semi-ball centre, the tip
/// Jacobian and link 4's unit axis.
struct Kinematics {
    tip: DVec3,
    jacobian: DMat3,
    link4_axis: DVec3,
}

/// [`roll_stop_inward`] with the posture's kinematics already evaluated.
fn roll_stop_at(
    finger: &crate::finger::Finger,
    joints: &FingerJoints,
    at: &Kinematics,
    inward: DVec3,
) -> Option<RollStop> {
    let g = finger.geometry();
    for (j, (q, range)) in joints.iter().zip(&g.joint_ranges_rad).enumerate() {
        if !q.is_finite() || !range.contains(*q) {
            let limit_rad = if *q < range.min { range.min } else { range.max };
            return Some(RollStop::JointLimit {
                joint: j,
                value_rad: *q,
                limit_rad,
            });
        }
    }
    let rcond = crate::finger::rcond(&at.jacobian);
    if rcond.is_nan() || rcond < ROLL_SINGULAR_RCOND {
        let radial = at.tip.truncate().length();
        // Which singular posture: the straight finger, or the tip over the abduction axis.
        let extended = joints[2].abs() < 0.2 || radial > 0.25 * g.link_lengths_m[0];
        return Some(if extended {
            RollStop::FullExtension {
                theta3_rad: joints[2],
                rcond,
            }
        } else {
            RollStop::TipOverAxis {
                radial_m: radial,
                rcond,
            }
        });
    }
    // The rim test on the cosine (the angle only for the report).
    let cosine = at.link4_axis.dot(inward);
    if cosine.is_nan() || cosine < ROLL_RIM_ANGLE_DEG.to_radians().cos() {
        let angle_deg = cosine.clamp(-1.0, 1.0).acos().to_degrees();
        return Some(RollStop::Rim { angle_deg });
    }
    None
}

#[cfg(test)]
mod tests;
