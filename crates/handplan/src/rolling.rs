//! Rolling contact: a finger's semi-ball rolling without slipping on the held ball while the ball
//! follows its compound motion (the `rolling` contact model of `operate`).
//!
//! At the contact `x = c + R n` (ball centre `c`, radius `R`, outward unit normal `n` towards the
//! semi-ball's centre `p = c + (R + r) n`), the semi-ball's material point must move with the
//! ball's surface point:
//!
//! `J_p q' + r n x (J_w q') = v_c + w x (R n)`
//!
//! with `J_p` the tip-centre Jacobian and `J_w` link 4's angular Jacobian (both coupled, palm
//! frame), `v_c` and `w` the ball's velocity and angular velocity. The normal component keeps
//! `|p - c| = R + r` (the contact holds), the tangential ones forbid slip. Three equations for
//! three actuated joints: each finger's rates follow from the ball's motion alone.

use glam::{DMat3, DVec3};
use glamx::DPose3;

use crate::error::{Error, Result};
use crate::finger::{rcond, FingerJoints, SINGULAR_RCOND};
use crate::hand::Hand;

/// The largest rotation (rad) of one integration sub-step.
pub const MAX_SUBSTEP_ROTATION_RAD: f64 = 2e-3;

/// The largest translation (m) of one integration sub-step.
pub const MAX_SUBSTEP_TRANSLATION_M: f64 = 1e-4;

/// How far (m) a rolled semi-ball may end from the contact sphere before the posture is refused.
pub const CONTACT_TOLERANCE_M: f64 = 1e-9;

fn skew(v: DVec3) -> DMat3 {
    DMat3::from_cols(
        DVec3::new(0.0, v.z, -v.y),
        DVec3::new(-v.z, 0.0, v.x),
        DVec3::new(v.y, -v.x, 0.0),
    )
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
}

impl RollingFinger<'_> {
    fn palm_jacobians(&self, joints: &FingerJoints) -> (DMat3, DMat3) {
        let mounted = &self.hand.fingers[self.index];
        let to_palm = DMat3::from_quat(mounted.palm_from_base.rotation);
        (
            to_palm * mounted.finger.jacobian(joints),
            to_palm * mounted.finger.angular_jacobian(joints),
        )
    }

    fn coupled(&self, actuated: [f64; 3]) -> FingerJoints {
        self.hand.fingers[self.index].finger.coupled(actuated)
    }

    fn singular(&self, matrix: &DMat3) -> Option<Error> {
        let rc = rcond(matrix);
        (rc.is_nan() || rc < SINGULAR_RCOND).then(|| Error::NearSingular {
            finger: self.hand.fingers[self.index].finger.name().to_string(),
            rcond: rc,
        })
    }

    /// Joint increments for a small ball motion: centre displacement `dc`, rotation vector `dw`
    /// (palm frame), with the ball centre at `centre`.
    fn increment(
        &self,
        joints: &FingerJoints,
        centre: DVec3,
        dc: DVec3,
        dw: DVec3,
    ) -> Result<[f64; 3]> {
        let r_tip = self.hand.fingers[self.index].finger.geometry().tip_radius_m;
        let tip = self.hand.tip_in_palm(self.index, joints);
        let normal = (tip - centre).normalize();
        let (jp, jw) = self.palm_jacobians(joints);
        let contact = jp + r_tip * skew(normal) * jw;
        if let Some(e) = self.singular(&contact) {
            return Err(e);
        }
        let surface_step = dc + dw.cross(self.ball_radius_m * normal);
        Ok((contact.inverse() * surface_step).to_array())
    }

    /// The joints after the ball moves from the pose `from` to the pose `to` (palm frame; the
    /// ball's centre is each pose's translation), starting in contact at `joints`.
    ///
    /// Integrated with the midpoint rule in sub-steps of at most [`MAX_SUBSTEP_ROTATION_RAD`] and
    /// [`MAX_SUBSTEP_TRANSLATION_M`], then projected back onto the contact sphere
    /// `|p - c| = R + r` (the integration's drift from it is of second order in the sub-step).
    ///
    /// Errors: [`Error::NearSingular`] where the contact Jacobian cannot be inverted;
    /// [`Error::Infeasible`] (phase `operate`) where a joint leaves its range or the contact can
    /// no longer be kept (the ball moved out of the finger's reach).
    ///
    /// ```
    /// use handplan::{plan::plan, rolling::RollingFinger, task::Task, Hand};
    /// use handplan::glam::{DQuat, DVec3};
    /// use handplan::glamx::DPose3;
    /// let hand = Hand::bh4();
    /// let plan = plan(&Task::ball(), &hand).unwrap();
    /// let centre = plan.object.center();
    /// let grasped = plan.samples.iter().rfind(|s| s.t <= plan.phases[1].end_s).unwrap();
    /// let finger = RollingFinger { hand: &hand, index: 1, ball_radius_m: 0.035 };
    /// let from = DPose3::from_translation(centre);
    /// let to = DPose3::from_parts(centre, DQuat::from_rotation_z(0.05));
    /// let joints = finger.roll(&grasped.fingers[1].joints_rad, &from, &to).unwrap();
    /// let tip = hand.tip_in_palm(1, &joints);
    /// // Still in contact: R + r_tip from the centre.
    /// assert!(((tip - centre).length() - 0.047).abs() < 1e-9);
    /// ```
    pub fn roll(&self, joints: &FingerJoints, from: &DPose3, to: &DPose3) -> Result<FingerJoints> {
        let (axis, angle) = (to.rotation * from.rotation.inverse()).to_axis_angle();
        let travel = to.translation - from.translation;
        let steps = (angle.abs() / MAX_SUBSTEP_ROTATION_RAD)
            .max(travel.length() / MAX_SUBSTEP_TRANSLATION_M)
            .ceil()
            .clamp(1.0, 1e6) as usize;
        let dc = travel / steps as f64;
        let dw = axis * (angle / steps as f64);
        let mut centre = from.translation;
        let mut q = *joints;
        for _ in 0..steps {
            let k1 = self.increment(&q, centre, dc, dw)?;
            let half = self.coupled(std::array::from_fn(|j| q[j] + 0.5 * k1[j]));
            let k2 = self.increment(&half, centre + 0.5 * dc, dc, dw)?;
            q = self.coupled(std::array::from_fn(|j| q[j] + k2[j]));
            centre += dc;
        }
        let q = self.project(&q, to.translation)?;
        self.check(&q, to.translation)?;
        Ok(q)
    }

    /// The rolled posture must lie in the joint ranges and keep the contact.
    fn check(&self, joints: &FingerJoints, centre: DVec3) -> Result<()> {
        let finger = &self.hand.fingers[self.index].finger;
        let g = finger.geometry();
        let infeasible = |reason: String| Error::Infeasible {
            phase: "operate".into(),
            finger: finger.name().to_string(),
            time_s: 0.0,
            reason,
        };
        for (j, (q, range)) in joints.iter().zip(&g.joint_ranges_rad).enumerate() {
            if !q.is_finite() || !range.contains(*q) {
                return Err(infeasible(format!(
                    "rolling on the ball takes {} to {q} rad, outside its range [{}, {}] rad",
                    crate::finger::JOINT_NAMES[j],
                    range.min,
                    range.max
                )));
            }
        }
        let gap = (self.hand.tip_in_palm(self.index, joints) - centre).length()
            - (self.ball_radius_m + g.tip_radius_m);
        if gap.abs() > CONTACT_TOLERANCE_M {
            return Err(infeasible(format!(
                "the semi-ball cannot stay on the ball: {gap:e} m off its surface after rolling \
                 (the ball leaves the finger's reach)"
            )));
        }
        Ok(())
    }

    /// Newton steps that put the semi-ball centre back on the contact sphere around `centre`,
    /// along the current normal.
    fn project(&self, joints: &FingerJoints, centre: DVec3) -> Result<FingerJoints> {
        let r_tip = self.hand.fingers[self.index].finger.geometry().tip_radius_m;
        let mut q = *joints;
        for _ in 0..2 {
            let tip = self.hand.tip_in_palm(self.index, &q);
            let target = centre + (self.ball_radius_m + r_tip) * (tip - centre).normalize();
            let (jp, _) = self.palm_jacobians(&q);
            if let Some(e) = self.singular(&jp) {
                return Err(e);
            }
            let step = jp.inverse() * (target - tip);
            q = self.coupled(std::array::from_fn(|j| q[j] + step[j]));
        }
        Ok(q)
    }
}

#[cfg(test)]
mod tests;
