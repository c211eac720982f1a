//! A held ball turned by a chain hand's fingers rolling on it, and how far a grasp can turn it
//! ([`chain_reach`]): the paper's rolling contact for fingers of any joints.
//!
//! A semi-ball rolls on the ball without slipping when its material point at the contact moves
//! with the ball's: `J_c q' = R w x n`, `J_c` the Jacobian of the finger's material point at the
//! contact (the same as the paper finger's `(J_p + r [n]x J_w) q'`: the semi-ball's centre moves
//! and turns about it), `w` the ball's angular velocity about its centre, `n` the outward normal
//! at the contact, `R` the ball's radius. The centre then keeps its distance `R + r` to first
//! order; each step puts it back on that sphere exactly (the chain's IK from the posture reached).
//! A coupled joint moves with its leader (the chain rule); a finger with more free joints than
//! the three the contact fixes takes the least-norm rates.

use glam::DVec3;

use crate::check::chain::ChainScene;
use crate::error::Result;
use crate::grasp::surface::PAD_DEPTH_M;
use crate::tree::chain_hand::ChainHand;
use crate::tree::ik::TreeIkOptions;

/// The largest turn (rad) of one rolling step: 0.5 deg.
pub const ROLL_STEP_RAD: f64 = 0.5 * std::f64::consts::PI / 180.0;

/// How close (reciprocal condition number of the contact Jacobian, the smallest singular value
/// over the largest) a rolling finger may come to a singular posture.
pub const CHAIN_ROLL_SINGULAR_RCOND: f64 = 0.05;

/// How far (m) a step's semi-ball centre may have drifted off its sphere before it is put back:
/// more means the finger could not follow the contact.
const MAX_STEP_DRIFT_M: f64 = 1e-4;

/// Why a chain finger cannot roll the ball any farther.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ChainRollStop {
    /// A joint would leave its range.
    JointLimit {
        /// The finger.
        finger: String,
        /// The model's joint.
        joint: String,
        /// The value it would take (rad).
        value_rad: f64,
        /// The end of the range it passes (rad).
        limit_rad: f64,
    },
    /// The finger comes nearer than [`CHAIN_ROLL_SINGULAR_RCOND`] to a singular posture (a
    /// straight finger, or a joint axis through the contact): it cannot press in every
    /// direction, and the joint rates grow without bound.
    Singular {
        /// The finger.
        finger: String,
        /// The contact Jacobian's reciprocal condition number there.
        rcond: f64,
    },
    /// Two bodies come closer than the check allows (another finger, the palm; or a link other
    /// than the semi-ball reaches the ball).
    Interference {
        /// The two parts.
        a: String,
        /// The other.
        b: String,
        /// Their distance (m; negative: overlap).
        distance_m: f64,
    },
    /// The semi-ball cannot stay on the ball (the IK cannot put it back).
    ContactLost {
        /// The finger.
        finger: String,
    },
}

impl std::fmt::Display for ChainRollStop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ChainRollStop::JointLimit {
                finger,
                joint,
                value_rad,
                limit_rad,
            } => write!(
                f,
                "{finger}: joint `{joint}` would reach {value_rad:.3} rad, past the end of its \
                 range at {limit_rad:.3} rad"
            ),
            ChainRollStop::Singular { finger, rcond } => write!(
                f,
                "{finger}: the finger comes near a singular posture (contact Jacobian rcond \
                 {rcond:.3} < {CHAIN_ROLL_SINGULAR_RCOND}: straight, or a joint axis through the \
                 contact)"
            ),
            ChainRollStop::Interference { a, b, distance_m } if *distance_m <= 0.0 => {
                write!(f, "`{a}` touches `{b}` ({:.3} mm deep)", -distance_m * 1e3)
            }
            ChainRollStop::Interference { a, b, distance_m } => {
                write!(f, "`{a}` and `{b}` come {:.3} mm apart", distance_m * 1e3)
            }
            ChainRollStop::ContactLost { finger } => {
                write!(f, "{finger}: the semi-ball cannot stay on the ball")
            }
        }
    }
}

/// The ball a chain hand holds: its centre (palm frame, m) and radius (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeldBall {
    /// Centre (palm frame, m).
    pub center_m: DVec3,
    /// Radius (m).
    pub radius_m: f64,
}

/// What rolling needs: the hand, its scene with the ball ([`ChainScene::new`]) that watches the
/// bodies, the ball, and how near (m) two bodies may come.
#[derive(Debug, Clone, Copy)]
pub struct RollSetup<'a> {
    /// The hand.
    pub hand: &'a ChainHand,
    /// Its parts and the ball's.
    pub scene: &'a ChainScene<'a>,
    /// The ball.
    pub ball: HeldBall,
    /// How near two bodies may come (m; 0: touching stops).
    pub clearance_m: f64,
}

/// A roll's end: the posture, or why it stopped and the posture of the last step that did not.
pub type Rolled = std::result::Result<Vec<f64>, (ChainRollStop, Vec<f64>)>;

/// Rolls the ball held at posture `q` (every finger of `hand` touching it) about `axis` (palm
/// frame, through the ball's centre) by `angle_rad` (either sign), in whole steps of
/// [`ROLL_STEP_RAD`] and then the part left: the posture at the end, or why it stops (with the
/// posture of the last step that did not).
///
/// Errors: an axis that is not a finite non-zero vector, a posture of the wrong length.
pub fn roll_ball(setup: &RollSetup, q: &[f64], axis: DVec3, angle_rad: f64) -> Result<Rolled> {
    finite_angle("angle_rad", angle_rad, false)?;
    let axis = unit_axis(axis)? * angle_rad.signum();
    let (whole, part) = steps_of(angle_rad.abs());
    let mut q = q.to_vec();
    let turns = std::iter::repeat_n(ROLL_STEP_RAD, whole).chain((part > 0.0).then_some(part));
    for turn in turns {
        match roll_step(setup, &q, axis * turn)? {
            Ok(next) => q = next,
            Err(stop) => return Ok(Err((stop, q))),
        }
    }
    Ok(Ok(q))
}

/// An angle (rad, not negative) as whole [`ROLL_STEP_RAD`] steps and the part left.
fn steps_of(angle_rad: f64) -> (usize, f64) {
    // A hair under a whole number of steps is that number (the reach adds them up).
    let whole = (angle_rad / ROLL_STEP_RAD + 1e-9).floor() as usize;
    let part = (angle_rad - whole as f64 * ROLL_STEP_RAD).max(0.0);
    (whole, if part > 1e-12 { part } else { 0.0 })
}

/// How far the ball held at `q` turns about `axis` (one sense: `axis` and a positive angle)
/// before a finger stops ([`roll_ball`]), up to `max_rad`, to `resolution_rad`: the angle, and
/// what stopped it (`None`: it reached `max_rad`). Rolling by the angle reported succeeds and by
/// one resolution more does not (the steps are [`roll_ball`]'s: whole steps, then a part).
pub fn chain_reach(
    setup: &RollSetup,
    q: &[f64],
    axis: DVec3,
    max_rad: f64,
    resolution_rad: f64,
) -> Result<(f64, Option<ChainRollStop>)> {
    let axis = unit_axis(axis)?;
    finite_angle("max_rad", max_rad, false)?;
    finite_angle("resolution_rad", resolution_rad, true)?;
    let mut whole = 0;
    let mut q = q.to_vec();
    // Whole steps while they succeed.
    while (whole + 1) as f64 * ROLL_STEP_RAD <= max_rad {
        match roll_step(setup, &q, axis * ROLL_STEP_RAD)? {
            Ok(next) => {
                q = next;
                whole += 1;
            }
            Err(_) => break,
        }
    }
    let reached = whole as f64 * ROLL_STEP_RAD;
    // Then the part of the next step that still succeeds, by bisection.
    let (mut good, mut bad) = (0.0, (max_rad - reached).min(ROLL_STEP_RAD));
    let mut stop = match roll_step(setup, &q, axis * bad)? {
        Ok(_) => return Ok((reached + bad, None)),
        Err(stop) => stop,
    };
    while bad - good > resolution_rad {
        let mid = 0.5 * (good + bad);
        match roll_step(setup, &q, axis * mid)? {
            Ok(_) => good = mid,
            Err(why) => (bad, stop) = (mid, why),
        }
    }
    Ok((reached + good, Some(stop)))
}

/// A finite angle (and a positive one where `positive`), else an error naming `field`.
fn finite_angle(field: &str, angle_rad: f64, positive: bool) -> Result<()> {
    if angle_rad.is_finite() && (!positive || angle_rad > 0.0) {
        return Ok(());
    }
    Err(crate::error::Error::InvalidTask {
        source_name: "chain roll".into(),
        line: None,
        field: field.into(),
        reason: format!(
            "is {}; give a finite{} angle (rad)",
            crate::error::num(angle_rad),
            if positive { ", positive" } else { "" }
        ),
    })
}

fn unit_axis(axis: DVec3) -> Result<DVec3> {
    axis.try_normalize()
        .filter(|a| a.is_finite())
        .ok_or_else(|| crate::error::Error::InvalidTask {
            source_name: "chain roll".into(),
            line: None,
            field: "axis".into(),
            reason: format!("is {axis}; give a finite non-zero vector"),
        })
}

/// One rolling step: the ball turned by the rotation vector `turn` (palm frame, rad).
fn roll_step(
    setup: &RollSetup,
    q: &[f64],
    turn: DVec3,
) -> Result<std::result::Result<Vec<f64>, ChainRollStop>> {
    let RollSetup {
        hand,
        scene,
        ball,
        clearance_m,
    } = *setup;
    let tree = &hand.tree;
    let world = tree.body_poses(q)?;
    let palm_from_world = world[hand.palm_body].inverse();
    let mut next = q.to_vec();
    for finger in &hand.fingers {
        let centre = (palm_from_world * world[finger.tip_body]).transform_point(finger.tip_point_m);
        let Some(n) = (centre - ball.center_m).try_normalize() else {
            return Ok(Err(ChainRollStop::ContactLost {
                finger: finger.name.clone(),
            }));
        };
        // The finger's material point at the contact, in its body.
        let contact_in_palm = centre - finger.tip_radius_m * n;
        let contact_in_body = (world[finger.tip_body].inverse() * palm_from_world.inverse())
            .transform_point(contact_in_palm);
        let (_, world_columns) = tree.point_jacobian(q, finger.tip_body, contact_in_body)?;
        let chain = tree.chain_of(finger.tip_body);
        // Per free joint of the finger, its column (palm frame) with its followers' by the
        // chain rule; joints above the finger (and leaders elsewhere) do not move.
        let free: Vec<usize> = finger
            .joints()
            .iter()
            .copied()
            .filter(|j| !tree.couplings.iter().any(|c| c.follower == *j))
            .collect();
        let rates = follower_rates(hand, q, &free);
        let columns: Vec<DVec3> = free
            .iter()
            .enumerate()
            .map(|(k, _)| {
                chain
                    .iter()
                    .zip(&world_columns)
                    .map(|(j, c)| rates[k][*j] * (palm_from_world.rotation * *c))
                    .sum()
            })
            .collect();
        let wanted = ball.radius_m * turn.cross(n);
        let Some((dx, rcond)) = least_norm(&columns, wanted) else {
            return Ok(Err(ChainRollStop::Singular {
                finger: finger.name.clone(),
                rcond: 0.0,
            }));
        };
        if rcond < CHAIN_ROLL_SINGULAR_RCOND {
            return Ok(Err(ChainRollStop::Singular {
                finger: finger.name.clone(),
                rcond,
            }));
        }
        for (j, d) in free.iter().zip(&dx) {
            next[*j] += d;
        }
    }
    tree.apply_couplings(&mut next);
    // A joint past its range first: the IK below would clamp it and look for another posture.
    for finger in &hand.fingers {
        for &j in finger.joints() {
            let joint = &tree.joints[j];
            if let Some(range) = joint.range_rad {
                if !range.contains(next[j]) {
                    let limit = if next[j] < range.min {
                        range.min
                    } else {
                        range.max
                    };
                    return Ok(Err(ChainRollStop::JointLimit {
                        finger: finger.name.clone(),
                        joint: joint.name.clone(),
                        value_rad: next[j],
                        limit_rad: limit,
                    }));
                }
            }
        }
    }
    // Each semi-ball back on its sphere about the ball's centre, the chain's IK from there.
    let ik = TreeIkOptions {
        tolerance_m: 1e-10,
        max_starts: 1,
        ..TreeIkOptions::default()
    };
    for (f, finger) in hand.fingers.iter().enumerate() {
        let centre = hand.tip_in_palm(f, &next)?;
        let offset = centre - ball.center_m;
        let on_sphere = ball.center_m
            + (ball.radius_m + finger.tip_radius_m) * offset.try_normalize().unwrap_or(DVec3::Z);
        if (on_sphere - centre).length() > MAX_STEP_DRIFT_M {
            return Ok(Err(ChainRollStop::ContactLost {
                finger: finger.name.clone(),
            }));
        }
        match hand.solve_tip(f, on_sphere, &next, &ik) {
            Ok(solved) => next = solved,
            Err(_) => {
                return Ok(Err(ChainRollStop::ContactLost {
                    finger: finger.name.clone(),
                }))
            }
        }
    }
    let clearance = scene.posture(&next, ball.center_m, None);
    let ((a, b), distance_m) = if clearance.ball_distance_m < clearance.min_distance_m {
        (clearance.ball_pair, clearance.ball_distance_m)
    } else {
        (clearance.pair, clearance.min_distance_m)
    };
    if distance_m < clearance_m {
        return Ok(Err(ChainRollStop::Interference { a, b, distance_m }));
    }
    // A fingertip's own shape (its pad) reaching into the ball would meet it before the
    // semi-ball does.
    if clearance.contact_depth_m > PAD_DEPTH_M {
        return Ok(Err(ChainRollStop::Interference {
            a: "a fingertip's own shape".into(),
            b: "the ball".into(),
            distance_m: -clearance.contact_depth_m,
        }));
    }
    Ok(Ok(next))
}

/// Per free joint `free[k]`, every model joint's rate per unit rate of it: 1 for itself, its
/// followers' by the couplings' slopes at `q` (in the couplings' order, so that a follower of a
/// follower follows too).
fn follower_rates(hand: &ChainHand, q: &[f64], free: &[usize]) -> Vec<Vec<f64>> {
    let tree = &hand.tree;
    free.iter()
        .map(|&j| {
            let mut rates = vec![0.0; tree.joints.len()];
            rates[j] = 1.0;
            for c in &tree.couplings {
                let Some(leader) = c.leader else { continue };
                let x = q[leader] - tree.joints[leader].reference_rad;
                let [_, a1, a2, a3, a4] = c.polycoef;
                let slope = a1 + x * (2.0 * a2 + x * (3.0 * a3 + x * 4.0 * a4));
                rates[c.follower] = slope * rates[leader];
            }
            rates
        })
        .collect()
}

/// The least-norm `x` with `sum_k x_k columns_k = b`, and the columns' reciprocal condition
/// number (smallest singular value over the largest; 0 with fewer than three independent
/// columns); `None` where they span nothing.
fn least_norm(columns: &[DVec3], b: DVec3) -> Option<(Vec<f64>, f64)> {
    // J J^T y = b, x = J^T y.
    let mut gram = glam::DMat3::ZERO;
    for c in columns {
        gram += glam::DMat3::from_cols(*c * c.x, *c * c.y, *c * c.z);
    }
    let eigenvalues = symmetric_eigenvalues(gram);
    let (smallest, largest) = (eigenvalues[0].max(0.0), eigenvalues[2]);
    if largest <= 0.0 || !largest.is_finite() {
        return None;
    }
    let rcond = (smallest / largest).sqrt();
    if rcond < 1e-12 {
        return Some((vec![0.0; columns.len()], 0.0));
    }
    let y = gram.inverse() * b;
    Some((columns.iter().map(|c| c.dot(y)).collect(), rcond))
}

/// The eigenvalues of a symmetric 3x3 matrix, ascending (the trigonometric closed form).
fn symmetric_eigenvalues(a: glam::DMat3) -> [f64; 3] {
    let (a00, a11, a22) = (a.x_axis.x, a.y_axis.y, a.z_axis.z);
    let (a01, a02, a12) = (a.y_axis.x, a.z_axis.x, a.z_axis.y);
    let off = a01 * a01 + a02 * a02 + a12 * a12;
    if off == 0.0 {
        let mut d = [a00, a11, a22];
        d.sort_by(f64::total_cmp);
        return d;
    }
    let mean = (a00 + a11 + a22) / 3.0;
    let p = ((a00 - mean).powi(2) + (a11 - mean).powi(2) + (a22 - mean).powi(2) + 2.0 * off) / 6.0;
    let p = p.sqrt();
    let b = (a - glam::DMat3::from_diagonal(DVec3::splat(mean))) * (1.0 / p);
    let r = (b.determinant() / 2.0).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    let largest = mean + 2.0 * p * phi.cos();
    let smallest = mean + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos();
    [smallest, 3.0 * mean - largest - smallest, largest]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed form against a matrix of known eigenvalues, turned.
    #[test]
    fn the_eigenvalues_of_a_turned_diagonal_matrix_are_its_diagonal() {
        let turn = glam::DMat3::from_quat(glam::DQuat::from_axis_angle(
            DVec3::new(1.0, -2.0, 0.5).normalize(),
            0.7,
        ));
        let a = turn * glam::DMat3::from_diagonal(DVec3::new(3.0, 0.01, 7.5)) * turn.transpose();
        let e = symmetric_eigenvalues(a);
        for (got, want) in e.iter().zip([0.01, 3.0, 7.5]) {
            assert!((got - want).abs() < 1e-12, "{e:?}");
        }
        // Two equal ones, and a diagonal matrix as it is.
        let e = symmetric_eigenvalues(
            turn * glam::DMat3::from_diagonal(DVec3::new(2.0, 2.0, 5.0)) * turn.transpose(),
        );
        assert!(
            (e[0] - 2.0).abs() < 1e-9 && (e[1] - 2.0).abs() < 1e-9 && (e[2] - 5.0).abs() < 1e-12,
            "{e:?}"
        );
        assert_eq!(
            symmetric_eigenvalues(glam::DMat3::from_diagonal(DVec3::new(4.0, 1.0, 2.0))),
            [1.0, 2.0, 4.0]
        );
    }

    /// Four columns for three equations: the solution solves them with the least norm (no part
    /// in the columns' null space); two columns cannot span three directions.
    #[test]
    fn the_least_norm_rates_solve_the_contact_and_nothing_more() {
        let columns = [
            DVec3::new(1.0, 0.0, 0.2),
            DVec3::new(0.0, 1.0, 0.0),
            DVec3::new(0.3, 0.1, 1.0),
            DVec3::new(1.0, 1.0, 1.0),
        ];
        let b = DVec3::new(0.2, -0.4, 0.9);
        let (x, rcond) = least_norm(&columns, b).unwrap();
        let sum: DVec3 = columns.iter().zip(&x).map(|(c, x)| *c * *x).sum();
        assert!((sum - b).length() < 1e-12);
        assert!(rcond > 0.0 && rcond <= 1.0);
        // Least norm: x is a combination of the rows of J (x = J^T y), so it is orthogonal to
        // J's null space; a null vector of the 3x4 J:
        let m = glam::DMat3::from_cols(columns[0], columns[1], columns[2]);
        let head = m.inverse() * columns[3];
        let null = [head.x, head.y, head.z, -1.0];
        let dot: f64 = x.iter().zip(null).map(|(a, b)| a * b).sum();
        assert!(dot.abs() < 1e-12, "{dot}");
        let (_, rcond) = least_norm(&columns[..2], b).unwrap();
        assert!(rcond < 1e-6, "{rcond}");
        assert!(least_norm(&[DVec3::ZERO; 3], b).is_none());
    }
}
