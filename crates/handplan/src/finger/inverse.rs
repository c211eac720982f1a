//! Inverse kinematics (paper eqs. 4-7): every branch, or one.

use glam::DVec3;

use super::reach::{sin_cos, Theta3Root};
use super::{
    Branch, Finger, FingerJoints, IkSolution, AXIS_TOLERANCE_M, JOINT_NAMES, REACH_TOLERANCE_M,
};
use crate::error::{ensure_finite, Error, PointM, Result};

impl Finger {
    /// Inverse kinematics (eqs. 4-7): every posture inside the joint ranges whose semi-ball centre
    /// is `target` (base frame), ordered by distance to `reference` in `[theta1, theta2, theta3]`
    /// when one is given (so that a trajectory stays on its branch).
    ///
    /// Errors: [`Error::NonFinite`], [`Error::PointOutOfReach`] when no posture reaches that far,
    /// [`Error::JointLimit`] when the reaching postures all leave a joint range.
    pub fn inverse(
        &self,
        target: DVec3,
        reference: Option<&FingerJoints>,
    ) -> Result<Vec<IkSolution>> {
        let mut solutions = Vec::with_capacity(4);
        self.inverse_into(target, reference, &mut solutions)?;
        Ok(solutions)
    }

    /// [`Finger::inverse`] into a caller's buffer (cleared first), for hot loops.
    pub fn inverse_into(
        &self,
        target: DVec3,
        reference: Option<&FingerJoints>,
        solutions: &mut Vec<IkSolution>,
    ) -> Result<()> {
        self.solve_into(target, reference, None, solutions)
    }

    /// The solution on one branch only, nearest `reference`: what a trajectory that keeps its
    /// branch needs, at the cost of one piece and one sign instead of all.
    ///
    /// Errors as [`Finger::inverse`]; also when the branch does not reach the target while
    /// another would (a [`Error::JointLimit`] or [`Error::PointOutOfReach`] for that branch).
    pub fn inverse_on_branch(
        &self,
        target: DVec3,
        branch: Branch,
        reference: Option<&FingerJoints>,
        solutions: &mut Vec<IkSolution>,
    ) -> Result<IkSolution> {
        self.solve_into(target, reference, Some(branch), solutions)?;
        Ok(solutions[0])
    }

    /// Eqs. 4-7 over every branch, or the `only` one.
    fn solve_into(
        &self,
        target: DVec3,
        reference: Option<&FingerJoints>,
        only: Option<Branch>,
        solutions: &mut Vec<IkSolution>,
    ) -> Result<()> {
        solutions.clear();
        ensure_finite("point", &target.to_array())?;
        let distance = target.length();
        if !distance.is_finite() {
            // Finite coordinates around 1e300 overflow the squared length.
            return Err(self.out_of_reach(target, distance));
        }
        if distance > self.reach_max_m + REACH_TOLERANCE_M
            || distance < self.reach_min_m - REACH_TOLERANCE_M
        {
            return Err(self.out_of_reach(target, distance));
        }
        // sqrt(D) with D = (a2+a3+a4)^2 - |p|^2, factored to keep precision near full extension.
        let clamped = distance.clamp(self.reach_min_m, self.reach_max_m);
        let target_deficit = ((self.straight_reach_m - clamped)
            * (self.straight_reach_m + clamped))
            .max(0.0)
            .sqrt();
        let reach_tolerance = 1e-12 * self.straight_reach_m;
        // No overflow: |target| is finite here.
        let radial = (target.x * target.x + target.y * target.y).sqrt();
        // eq. 4 with a signed p_xy: atan2 once; the M = -1 branch is half a turn away.
        let theta1_positive = target.y.atan2(target.x);
        let ranges = &self.geometry.joint_ranges_rad;
        let mut least_violation: Option<(usize, f64, f64)> = None;
        let mut note_violation = |joint: usize, value: f64| {
            let amount = ranges[joint].violation(value);
            if least_violation.is_none_or(|(_, _, worst)| amount < worst) {
                least_violation = Some((joint, value, amount));
            }
        };

        for (piece_index, piece) in self.pieces.iter().enumerate() {
            if only.is_some_and(|b| usize::from(b.theta3_piece) != piece_index) {
                continue;
            }
            let Some(Theta3Root {
                theta3,
                sin_cos: (s3, c3),
                sin_cos_sum: (s34, c34),
            }) = piece.solve(&self.deficit, target_deficit, reach_tolerance)
            else {
                continue;
            };
            let theta4 = self.geometry.coupling * theta3;
            if !ranges[3].contains(theta4) {
                note_violation(3, theta4);
                continue;
            }
            let [a2, a3, a4] = self.geometry.link_lengths_m;
            // In the finger plane the tip is exp(i theta2) (c + i b) (eq. 7's B and C).
            let b = a4 * s34 + a3 * s3;
            let c = a4 * c34 + a3 * c3 + a2;
            for m in [1i8, -1] {
                let on_axis = radial <= AXIS_TOLERANCE_M;
                // On the axis both signs are one posture, found with M = +1.
                if only.is_some_and(|b| b.m != m && !on_axis) {
                    continue;
                }
                let theta1_raw = if on_axis {
                    // On the abduction axis theta1 is free: keep the reference's, or 0.
                    if m == -1 {
                        continue;
                    }
                    let wanted = reference.map_or(0.0, |r| r[0]);
                    wanted.clamp(ranges[0].min, ranges[0].max)
                } else if m == 1 {
                    theta1_positive
                } else if theta1_positive > 0.0 {
                    theta1_positive - std::f64::consts::PI
                } else {
                    theta1_positive + std::f64::consts::PI
                };
                let Some(theta1) = ranges[0].wrap_into(theta1_raw) else {
                    note_violation(0, theta1_raw);
                    continue;
                };
                // cos, sin of theta1 = atan2(M py, M px) are M (px, py) / p_xy to one rounding.
                let (s1, c1) = if on_axis {
                    sin_cos(theta1)
                } else {
                    let m = f64::from(m);
                    (m * target.y / radial, m * target.x / radial)
                };
                // The signed p_xy: the target's projection on the finger plane's radial axis.
                let signed_radial = if on_axis {
                    target.x * c1 + target.y * s1
                } else {
                    f64::from(m) * radial
                };
                // theta2 = atan2(pz, p_xy) - atan2(b, c), as one atan2.
                let theta2_raw =
                    (target.z * c - signed_radial * b).atan2(signed_radial * c + target.z * b);
                let Some(theta2) = ranges[1].wrap_into(theta2_raw) else {
                    note_violation(1, theta2_raw);
                    continue;
                };
                let joints = [theta1, theta2, theta3, theta4];
                let (s2, c2) = sin_cos(theta2);
                let in_plane = c * c2 - b * s2;
                let reached = DVec3::new(in_plane * c1, in_plane * s1, c * s2 + b * c2);
                let branch = Branch {
                    m,
                    theta3_piece: piece_index as u8,
                };
                let duplicate = solutions.iter().any(|s: &IkSolution| {
                    s.joints
                        .iter()
                        .zip(&joints)
                        .all(|(a, b)| (a - b).abs() <= 1e-12)
                });
                if !duplicate {
                    solutions.push(IkSolution {
                        joints,
                        branch,
                        error_m: (reached - target).length(),
                    });
                }
            }
        }

        if solutions.is_empty() {
            return Err(match least_violation {
                Some((joint, value, _)) => {
                    let range = ranges[joint];
                    Error::JointLimit {
                        finger: self.name.clone(),
                        point: PointM(target.to_array()),
                        joint: JOINT_NAMES[joint].to_string(),
                        value,
                        min: range.min,
                        max: range.max,
                    }
                }
                None => self.out_of_reach(target, distance),
            });
        }
        if let Some(reference) = reference {
            let distance_to = |s: &IkSolution| {
                (0..3)
                    .map(|i| (s.joints[i] - reference[i]).powi(2))
                    .sum::<f64>()
            };
            solutions.sort_by(|a, b| distance_to(a).total_cmp(&distance_to(b)));
        }
        Ok(())
    }

    /// The solution nearest to `reference` (see [`Finger::inverse`]).
    pub fn inverse_nearest(&self, target: DVec3, reference: &FingerJoints) -> Result<IkSolution> {
        let solutions = self.inverse(target, Some(reference))?;
        // inverse() never returns an empty list without an error.
        Ok(solutions[0])
    }
}
