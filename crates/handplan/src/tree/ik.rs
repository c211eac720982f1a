//! Numerical position IK of a point on a body of a kinematic tree: a fingertip put on a target
//! by the joints of its chain, for fingers that are not the paper's (which has its exact
//! solver).
//!
//! Levenberg-Marquardt on the position error with the joints clamped to their ranges after
//! every step: `(J^T J + lambda I) dq = J^T e`, `lambda` shrunk after a step that helps and grown
//! after one that does not. It starts from the given posture and, where that fails, from the
//! middle of the ranges, then from seeded postures spread over them (multi-start), and returns
//! the first solution it finds; a start that crawls (three steps in a row that do not halve the
//! error) gives way to the next. With more joints than the three the point needs, the damped steps move the joints as
//! little as they can from where they start: the redundancy is resolved by staying near the
//! start (the range centre when no start is given).

use glam::DVec3;

use super::KinematicTree;
use crate::error::{Error, Result};

/// How the solver works.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TreeIkOptions {
    /// Success: the point within this distance (m) of the target.
    pub tolerance_m: f64,
    /// Steps per start.
    pub max_iterations: usize,
    /// Starts: the given posture, then seeded ones.
    pub max_starts: usize,
}

impl Default for TreeIkOptions {
    fn default() -> Self {
        TreeIkOptions {
            tolerance_m: 1e-10,
            max_iterations: 60,
            max_starts: 24,
        }
    }
}

/// A solution.
#[derive(Debug, Clone, PartialEq)]
pub struct TreeIkSolution {
    /// The whole joint vector (the joints off the chain as given).
    pub q: Vec<f64>,
    /// How far the point ends from the target (m).
    pub error_m: f64,
    /// Which start found it (0: the given posture).
    pub start: usize,
    /// Steps taken in that start.
    pub iterations: usize,
}

impl KinematicTree {
    /// Puts `point_in_body` (m, in body `body`'s frame) at `target` (world frame) by the joints
    /// of the body's chain, from the posture `q0` (the whole joint vector).
    ///
    /// Errors: [`Error::Infeasible`] (phase `ik`) naming the body and how near the point came,
    /// when no start reaches the target within the ranges.
    ///
    /// ```
    /// use handplan::tree::{ik::TreeIkOptions, mjcf::from_mjcf_str};
    /// let tree = from_mjcf_str(r#"<mujoco><compiler angle="radian"/><worldbody>
    ///   <body name="a"><joint name="j1" axis="0 0 1" range="-1.5 1.5"/>
    ///     <body name="b" pos="0.05 0 0"><joint name="j2" axis="0 1 0" range="-1.5 1.5"/>
    ///       <body name="c" pos="0.04 0 0"><joint name="j3" axis="0 1 0" range="-1.5 1.5"/>
    ///         <body name="tip" pos="0.03 0 0"/></body></body></body>
    ///   </worldbody></mujoco>"#, "finger.xml").unwrap();
    /// let tip = tree.body("tip").unwrap();
    /// let target = tree.body_poses(&[0.3, 0.4, 0.5]).unwrap()[tip].translation;
    /// let s = tree.point_ik(tip, Default::default(), target, &[0.0; 3], &TreeIkOptions::default()).unwrap();
    /// let reached = tree.body_poses(&s.q).unwrap()[tip].translation;
    /// assert!((reached - target).length() < 1e-10);
    /// ```
    pub fn point_ik(
        &self,
        body: usize,
        point_in_body: DVec3,
        target: DVec3,
        q0: &[f64],
        options: &TreeIkOptions,
    ) -> Result<TreeIkSolution> {
        crate::error::ensure_finite("target point", &target.to_array())?;
        if body >= self.bodies.len() {
            return Err(Error::InvalidHand {
                source_name: "kinematic tree".into(),
                line: None,
                field: "body".into(),
                reason: format!("is {body}; the tree has {} bodies", self.bodies.len()),
            });
        }
        self.check_joint_vector("q0", q0)?;
        let chain = self.chain_of(body);
        let links = self.compile_chain(&self.path_to(body));
        let ranges: Vec<(f64, f64)> = chain
            .iter()
            .map(|&j| {
                self.joints[j]
                    .range_rad
                    .map_or((-std::f64::consts::PI, std::f64::consts::PI), |r| {
                        (r.min, r.max)
                    })
            })
            .collect();
        // The chain's own joint values, root first: the rest of q is never touched.
        let solution = |values: &[f64], error_m: f64, start: usize, iterations: usize| {
            let mut q = q0.to_vec();
            for (k, &j) in chain.iter().enumerate() {
                q[j] = values[k];
            }
            TreeIkSolution {
                q,
                error_m,
                start,
                iterations,
            }
        };
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut best = f64::INFINITY;
        let mut columns: Values<DVec3> = Values::new();
        let mut trial_columns: Values<DVec3> = Values::new();
        for start in 0..options.max_starts.max(1) {
            let mut values: Values<f64> = chain
                .iter()
                .enumerate()
                .map(|(k, &j)| {
                    let (lo, hi) = ranges[k];
                    // The given posture, then the middle of the ranges (a bent finger, away
                    // from the straight one's singularity), then seeded ones.
                    let v = match start {
                        0 => q0[j],
                        1 => 0.5 * (lo + hi),
                        _ => lo + next_unit(&mut seed) * (hi - lo),
                    };
                    v.clamp(lo, hi)
                })
                .collect();
            let mut point = chain_point(&links, &values, point_in_body, &mut columns);
            let mut error = target - point;
            let mut lambda = 1e-6;
            let mut slow = 0;
            for iteration in 0..options.max_iterations {
                let e = error.length();
                best = best.min(e);
                if e <= options.tolerance_m {
                    return Ok(solution(&values, e, start, iteration));
                }
                let Some(step) = damped_step(&columns, error, lambda) else {
                    break;
                };
                let trial: Values<f64> = values
                    .iter()
                    .zip(&step)
                    .zip(&ranges)
                    .map(|((v, d), (lo, hi))| (v + d).clamp(*lo, *hi))
                    .collect();
                let trial_point = chain_point(&links, &trial, point_in_body, &mut trial_columns);
                let trial_error = target - trial_point;
                if trial_error.length() < e {
                    // Crawling (a joint held at its limit, or a local minimum off the
                    // target): another start will do better than more steps here.
                    let crawling = trial_error.length() > 0.5 * e && e > 1e3 * options.tolerance_m;
                    slow = if crawling { slow + 1 } else { 0 };
                    values = trial;
                    point = trial_point;
                    std::mem::swap(&mut columns, &mut trial_columns);
                    error = trial_error;
                    lambda = (lambda / 3.0).max(1e-12);
                    if slow >= 3 {
                        break;
                    }
                } else {
                    lambda *= 8.0;
                    if lambda > 1e3 {
                        break;
                    }
                }
            }
            let e = (target - point).length();
            best = best.min(e);
            if e <= options.tolerance_m {
                return Ok(solution(&values, e, start, options.max_iterations));
            }
        }
        Err(Error::Infeasible {
            phase: "ik".into(),
            finger: self.bodies[body].name.clone(),
            time_s: 0.0,
            reason: format!(
                "no posture within the joint ranges puts the point at [{:.4}, {:.4}, {:.4}] m \
                 (world frame): the nearest of {} starts came {:.3e} m away; move the target \
                 into the chain's reach",
                target.x,
                target.y,
                target.z,
                options.max_starts.max(1),
                best
            ),
        })
    }
}

impl KinematicTree {
    /// The bodies from the root down to `body`.
    fn path_to(&self, body: usize) -> Vec<usize> {
        let mut path = Vec::new();
        let mut current = Some(body);
        while let Some(b) = current {
            path.push(b);
            current = self.bodies[b].parent;
        }
        path.reverse();
        path
    }

    /// The path's bodies and joints as the solver walks them: each body's fixed placement
    /// folded into the steps, one step per joint.
    fn compile_chain(&self, path: &[usize]) -> Vec<Link> {
        let mut links = Vec::new();
        let mut fixed = glamx::DPose3::IDENTITY;
        for &b in path {
            let body = &self.bodies[b];
            fixed *= body.parent_from_body;
            for &j in &body.joints {
                let joint = &self.joints[j];
                links.push(Link {
                    before: affine(&fixed),
                    axis: joint.axis,
                    anchor: joint.anchor_m,
                    reference: joint.reference_rad,
                });
                fixed = glamx::DPose3::IDENTITY;
            }
        }
        links.push(Link {
            before: affine(&fixed),
            axis: DVec3::ZERO,
            anchor: DVec3::ZERO,
            reference: 0.0,
        });
        links
    }
}

fn affine(pose: &glamx::DPose3) -> glam::DAffine3 {
    glam::DAffine3::from_rotation_translation(pose.rotation, pose.translation)
}

/// Up to this many chain joints live on the stack.
const STACK_JOINTS: usize = 8;

/// A chain's joint values, Jacobian columns or step.
type Values<T> = smallvec::SmallVec<[T; STACK_JOINTS]>;

/// One joint of a compiled chain: the fixed placement before it (as a matrix and a
/// translation: composing those needs no renormalisation, unlike quaternions), its axis and
/// anchor (in the frame after that placement) and its reference; the last link is only the
/// placement of the body carrying the point.
struct Link {
    before: glam::DAffine3,
    axis: DVec3,
    anchor: DVec3,
    reference: f64,
}

/// The point fixed in the chain's last body at the joint `values` (world frame), and its
/// Jacobian columns (the chain's joints, root first) into `columns`: forward kinematics along
/// the chain only.
fn chain_point(
    links: &[Link],
    values: &[f64],
    point_in_body: DVec3,
    columns: &mut Values<DVec3>,
) -> DVec3 {
    let mut frame = glam::DAffine3::IDENTITY;
    let mut axes: Values<(DVec3, DVec3)> = Values::new();
    let (last, joints) = links
        .split_last()
        .expect("a compiled chain ends in its body");
    for (link, &value) in joints.iter().zip(values) {
        frame *= link.before;
        // The joint turns the frame about its axis through its anchor, which stays put.
        let anchor = frame.transform_point3(link.anchor);
        axes.push((frame.matrix3 * link.axis, anchor));
        frame.matrix3 *= glam::DMat3::from_axis_angle(link.axis, value - link.reference);
        frame.translation = anchor - frame.matrix3 * link.anchor;
    }
    let point = (frame * last.before).transform_point3(point_in_body);
    columns.clear();
    columns.extend(
        axes.iter()
            .map(|(axis, anchor)| axis.cross(point - *anchor)),
    );
    point
}

/// `(J^T J + lambda (1 + diag)) dq = J^T e` for the chain's columns (Marquardt's scaling), by
/// Cholesky; `None` when it fails.
fn damped_step(columns: &[DVec3], error: DVec3, lambda: f64) -> Option<Values<f64>> {
    let n = columns.len();
    if let [c0, c1, c2] = columns {
        // The fingers' usual three joints: the 3 x 3 normal equations in closed form.
        let jacobian = glam::DMat3::from_cols(*c0, *c1, *c2);
        let mut normal = jacobian.transpose() * jacobian;
        for k in 0..3 {
            let d = normal.col(k)[k];
            normal.col_mut(k)[k] = d + lambda * (1.0 + d);
        }
        let determinant = normal.determinant();
        if !(determinant.is_finite() && determinant > 0.0) {
            return None;
        }
        let step = normal.inverse() * (jacobian.transpose() * error);
        return Some(step.to_array().into_iter().collect());
    }
    let mut a: smallvec::SmallVec<[f64; STACK_JOINTS * STACK_JOINTS]> =
        smallvec::smallvec![0.0; n * n];
    let mut y: Values<f64> = columns.iter().map(|c| c.dot(error)).collect();
    for i in 0..n {
        for k in 0..n {
            a[i * n + k] = columns[i].dot(columns[k]);
        }
        a[i * n + i] += lambda * (1.0 + a[i * n + i]);
    }
    // Cholesky in place (lower triangle).
    for i in 0..n {
        for k in 0..=i {
            let mut sum = a[i * n + k];
            for m in 0..k {
                sum -= a[i * n + m] * a[k * n + m];
            }
            if i == k {
                if sum <= 0.0 {
                    return None;
                }
                a[i * n + i] = sum.sqrt();
            } else {
                a[i * n + k] = sum / a[k * n + k];
            }
        }
    }
    // L y = b, then L^T x = y.
    for i in 0..n {
        for m in 0..i {
            y[i] -= a[i * n + m] * y[m];
        }
        y[i] /= a[i * n + i];
    }
    for i in (0..n).rev() {
        for m in i + 1..n {
            y[i] -= a[m * n + i] * y[m];
        }
        y[i] /= a[i * n + i];
    }
    Some(y)
}

fn next_unit(seed: &mut u64) -> f64 {
    *seed ^= *seed << 13;
    *seed ^= *seed >> 7;
    *seed ^= *seed << 17;
    (*seed >> 11) as f64 / (1u64 << 53) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    const FEATURES: &str = include_str!("../../tests/data/mjcf_features.xml");

    /// Targets made by forward kinematics of random postures within the ranges are reached
    /// (at least 99.9 %, the bar of issue 13), to 1e-10 m, by the feature model's two
    /// fingers: three joints (`a`), and three with an unlimited one (`b`).
    #[test]
    fn targets_from_random_postures_are_reached() {
        let tree = super::super::mjcf::from_mjcf_str(FEATURES, "features").unwrap();
        let mut seed = 42u64;
        for tip_name in ["a_tip", "b_tip"] {
            let tip = tree.body(tip_name).unwrap();
            let chain = tree.chain_of(tip);
            let (mut solved, trials) = (0, 2000);
            for _ in 0..trials {
                let mut q = vec![0.0; tree.joints.len()];
                for &j in &chain {
                    let (lo, hi) = tree.joints[j]
                        .range_rad
                        .map_or((-3.0, 3.0), |r| (r.min, r.max));
                    q[j] = lo + next_unit(&mut seed) * (hi - lo);
                }
                let target = tree.body_poses(&q).unwrap()[tip].translation;
                let start = vec![0.0; tree.joints.len()];
                if let Ok(s) =
                    tree.point_ik(tip, DVec3::ZERO, target, &start, &TreeIkOptions::default())
                {
                    let reached = tree.body_poses(&s.q).unwrap()[tip].translation;
                    assert!((reached - target).length() <= 1e-10);
                    for &j in &chain {
                        if let Some(r) = tree.joints[j].range_rad {
                            assert!(s.q[j] >= r.min && s.q[j] <= r.max);
                        }
                    }
                    solved += 1;
                }
            }
            println!("{tip_name}: {solved} of {trials}");
            assert!(
                solved * 1000 >= trials * 999,
                "{tip_name}: {solved} of {trials}"
            );
        }
    }

    #[test]
    fn a_start_of_the_wrong_length_is_an_error() {
        let tree = super::super::mjcf::from_mjcf_str(FEATURES, "features").unwrap();
        let tip = tree.body("a_tip").unwrap();
        let e = tree
            .point_ik(
                tip,
                DVec3::ZERO,
                DVec3::ZERO,
                &[0.0],
                &TreeIkOptions::default(),
            )
            .unwrap_err();
        assert!(e.to_string().contains("q0"), "{e}");
    }

    #[test]
    fn an_unreachable_target_names_the_body_and_the_gap() {
        let tree = super::super::mjcf::from_mjcf_str(FEATURES, "features").unwrap();
        let tip = tree.body("a_tip").unwrap();
        let far = DVec3::new(1.0, 1.0, 1.0);
        let e = tree
            .point_ik(
                tip,
                DVec3::ZERO,
                far,
                &vec![0.0; tree.joints.len()],
                &TreeIkOptions::default(),
            )
            .unwrap_err();
        let message = e.to_string();
        assert!(
            message.contains("a_tip") && message.contains("starts came"),
            "{message}"
        );
    }

    #[test]
    fn the_point_jacobian_is_the_derivative_of_the_point() {
        let tree = super::super::mjcf::from_mjcf_str(FEATURES, "features").unwrap();
        let tip = tree.body("b_tip").unwrap();
        let point = DVec3::new(0.003, -0.002, 0.01);
        let q: Vec<f64> = (0..tree.joints.len())
            .map(|j| 0.1 + 0.2 * j as f64)
            .collect();
        let (_, columns) = tree.point_jacobian(&q, tip, point).unwrap();
        let chain = tree.chain_of(tip);
        let h = 1e-6;
        for (k, &j) in chain.iter().enumerate() {
            let (mut plus, mut minus) = (q.clone(), q.clone());
            plus[j] += h;
            minus[j] -= h;
            let at = |q: &[f64]| tree.body_poses(q).unwrap()[tip].transform_point(point);
            let numeric = (at(&plus) - at(&minus)) / (2.0 * h);
            assert!((numeric - columns[k]).length() < 1e-8, "{j}");
        }
    }
}
