//! The arm along a straight Cartesian line: the tool's position on the segment and its
//! orientation slerped, the joints from the analytic IK in the configuration the arm starts in,
//! refused where the line runs near a singularity, out of a joint's range or out of reach (no
//! silent stop, jump or change of configuration).

use glamx::DPose3;

use super::{Arm, ArmConfig, ArmJoints};
use crate::error::{Error, Result};

/// The least singularity margins a Cartesian line may come to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineLimits {
    /// Wrist: `|sin q5|` at least this (0.05: q5 at least 2.9 deg from 0).
    pub wrist: f64,
    /// Elbow: `|sin|` of the elbow angle at least this.
    pub elbow: f64,
    /// Shoulder: the wrist centre at least this far (m) from the waist axis.
    pub shoulder_m: f64,
    /// The largest step (m) of the tool between two solved poses.
    pub max_step_m: f64,
    /// The largest step (rad) of the tool's orientation between two solved poses.
    pub max_step_rad: f64,
}

impl Default for LineLimits {
    fn default() -> Self {
        LineLimits {
            wrist: 0.05,
            elbow: 0.05,
            shoulder_m: 0.05,
            max_step_m: 0.005,
            max_step_rad: 0.02,
        }
    }
}

/// The joints along a straight line of the tool.
#[derive(Debug, Clone, PartialEq)]
pub struct CartesianLine {
    /// The configuration kept throughout.
    pub config: ArmConfig,
    /// The joints at evenly spaced fractions `k / (n - 1)` of the line, the first the start.
    pub joints: Vec<ArmJoints>,
}

impl Arm {
    /// The configuration of the posture `joints` (the IK solution of its own pose that is it).
    pub fn config_of(&self, joints: &ArmJoints) -> Result<ArmConfig> {
        let solutions = self.inverse(&self.forward(joints))?;
        solutions
            .iter()
            .min_by(|a, b| distance(&a.joints, joints).total_cmp(&distance(&b.joints, joints)))
            .map(|s| s.config)
            .ok_or_else(|| self.blocked(0.0, "its start posture has no IK solution".into()))
    }

    /// The tool from the arm's posture `start` in a straight line to the pose `to` (world
    /// frame), in steps no longer than the limits' `max_step_m` and `max_step_rad`, in the
    /// configuration `start` is in.
    ///
    /// Errors ([`Error::ArmPathBlocked`], with the fraction of the line where it happens): a
    /// pose on the line out of reach, nearer a singularity than `limits`, a joint out of its
    /// range, or a step that moves a joint more than a tenth of a radian (a jump through a
    /// singularity the margins did not catch).
    ///
    /// ```
    /// use handplan::arm::{path::LineLimits, Arm};
    /// use handplan::glam::DVec3;
    /// let puma = Arm::puma560();
    /// let start = [0.2, 0.8, -2.2, 0.3, 0.9, 0.1];
    /// let mut to = puma.forward(&start);
    /// to.translation += DVec3::new(0.0, 0.1, -0.05);
    /// let line = puma.cartesian_line(&start, &to, &LineLimits::default()).unwrap();
    /// let end = puma.forward(line.joints.last().unwrap());
    /// assert!((end.translation - to.translation).length() < 1e-9);
    /// ```
    pub fn cartesian_line(
        &self,
        start: &ArmJoints,
        to: &DPose3,
        limits: &LineLimits,
    ) -> Result<CartesianLine> {
        let config = self.config_of(start)?;
        let from = self.forward(start);
        let length = (to.translation - from.translation).length();
        let turn = super::rotation_angle(from.rotation, to.rotation);
        let steps = ((length / limits.max_step_m).max(turn / limits.max_step_rad))
            .ceil()
            .max(1.0);
        if !steps.is_finite() || steps > 1e6 {
            return Err(self.blocked(0.0, "the line is too long for its step limits".into()));
        }
        let steps = steps as usize;
        let mut joints = Vec::with_capacity(steps + 1);
        joints.push(*start);
        for k in 1..=steps {
            let s = k as f64 / steps as f64;
            let pose = DPose3::from_parts(
                from.translation.lerp(to.translation, s),
                from.rotation.slerp(to.rotation, s),
            );
            let solutions = self
                .inverse(&pose)
                .map_err(|e| self.blocked(s, format!("out of reach: {e}")))?;
            let Some(solution) = solutions.iter().find(|x| x.config == config) else {
                return Err(self.blocked(s, format!("no solution in configuration {config}")));
            };
            let m = solution.margins;
            let near = [
                ("the wrist singularity (q5 near 0)", m.wrist, limits.wrist),
                (
                    "the elbow singularity (arm stretched)",
                    m.elbow,
                    limits.elbow,
                ),
                (
                    "the shoulder singularity (wrist centre on the waist axis)",
                    m.shoulder_m,
                    limits.shoulder_m,
                ),
            ];
            if let Some((what, margin, least)) = near.iter().find(|(_, m, least)| m < least) {
                return Err(self.blocked(
                    s,
                    format!("it comes to {what}: margin {margin:.4}, less than {least}"),
                ));
            }
            let previous = joints[joints.len() - 1];
            // Whole turns do not count: the IK puts each joint into its range its own way.
            let mut q = solution.joints;
            for (qj, pj) in q.iter_mut().zip(&previous) {
                *qj = pj + super::ik::wrap(*qj - pj);
            }
            if let Some(j) = (0..6).find(|&j| (q[j] - previous[j]).abs() > MAX_JOINT_STEP_RAD) {
                return Err(self.blocked(
                    s,
                    format!(
                        "q{} jumps {:.3} rad in one step",
                        j + 1,
                        (q[j] - previous[j]).abs()
                    ),
                ));
            }
            if let Some(j) = (0..6).find(|&j| {
                let r = self.joint_ranges_rad()[j];
                q[j] < r.min || q[j] > r.max
            }) {
                let r = self.joint_ranges_rad()[j];
                return Err(self.blocked(
                    s,
                    format!(
                        "q{} = {:.4} rad leaves its range [{:.4}, {:.4}]",
                        j + 1,
                        q[j],
                        r.min,
                        r.max
                    ),
                ));
            }
            joints.push(q);
        }
        Ok(CartesianLine { config, joints })
    }

    fn blocked(&self, fraction: f64, reason: String) -> Error {
        Error::ArmPathBlocked {
            arm: self.name().to_string(),
            fraction,
            reason,
        }
    }
}

/// The most a joint may move between two solved poses of a line (rad).
const MAX_JOINT_STEP_RAD: f64 = 0.1;

fn distance(a: &ArmJoints, b: &ArmJoints) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| super::ik::wrap(x - y).abs())
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    #[test]
    fn a_line_keeps_the_tool_on_it_and_the_joints_continuous() {
        let puma = Arm::puma560();
        let start = [0.2, 0.8, -2.2, 0.3, 0.9, 0.1];
        let from = puma.forward(&start);
        let to = DPose3::from_parts(
            from.translation + DVec3::new(0.05, 0.15, -0.1),
            glam::DQuat::from_rotation_z(0.3) * from.rotation,
        );
        let line = puma
            .cartesian_line(&start, &to, &LineLimits::default())
            .unwrap();
        let n = line.joints.len() - 1;
        assert!(n >= 36, "{n} steps");
        for (k, q) in line.joints.iter().enumerate() {
            let s = k as f64 / n as f64;
            let pose = puma.forward(q);
            let on_line = from.translation.lerp(to.translation, s);
            assert!((pose.translation - on_line).length() < 1e-9);
            assert!(puma.within_ranges(q));
            assert_eq!(puma.config_of(q).unwrap(), line.config);
        }
        for w in line.joints.windows(2) {
            assert!(w[0].iter().zip(&w[1]).all(|(a, b)| (a - b).abs() < 0.05));
        }
    }

    #[test]
    fn a_line_through_the_wrist_singularity_is_refused_where_it_gets_there() {
        let puma = Arm::puma560();
        // q5 = 0.3 rad; lowering the tool along its own axis at this posture swings q5 through 0
        // on the way to the mirror posture.
        let start = [0.0, 0.6, -2.4, 0.0, 0.3, 0.0];
        let mirror = [0.0, 0.6, -2.4, 0.0, -0.3, 0.0];
        let to = puma.forward(&mirror);
        let e = puma
            .cartesian_line(&start, &to, &LineLimits::default())
            .unwrap_err();
        let message = e.to_string();
        assert!(message.contains("wrist singularity"), "{message}");
        match e {
            Error::ArmPathBlocked { fraction, .. } => {
                assert!(fraction > 0.3 && fraction < 0.7, "{fraction}")
            }
            other => panic!("{other}"),
        }
    }

    #[test]
    fn a_line_out_of_reach_is_refused() {
        let puma = Arm::puma560();
        let start = [0.2, 0.8, -2.2, 0.3, 0.9, 0.1];
        let mut to = puma.forward(&start);
        to.translation += DVec3::new(1.5, 0.0, 0.0);
        let e = puma
            .cartesian_line(&start, &to, &LineLimits::default())
            .unwrap_err();
        assert!(
            e.to_string().contains("out of reach") || e.to_string().contains("elbow"),
            "{e}"
        );
    }
}
