//! How far the held ball settles under gravity on compliant fingers (grasp stiffness, after
//! Cutkosky and Kao): the check that a grasp holds the ball *still*, which the wrench test of
//! [`super::holds`] does not make.
//!
//! Each finger is a position servo: its joints' stiffnesses `K` (the hand file's, the coupled
//! joint's folded in) make the semi-ball's material point at the contact a spring of stiffness
//! `(J_c K^-1 J_c^T)^-1` (3 x 3), `J_c = J_p + r [n]x J_w` the Jacobian of that point (the rolling
//! equation's). The grip presses each finger's feed-forward share along its inward normal. The
//! ball, displaced by `u = (dc, dtheta)`, moves its surface point at contact `i` by
//! `dc + dtheta x rho_i` (`rho_i` from the centre to the contact), and is held where the springs,
//! the grip and its weight balance: `K_g u = (sum f0_i + W, 0)` with `K_g = sum G_i K_i G_i^T`.
//! A contact that would pull is let go, one that would need more friction than it has slides
//! (its spring then acts along the normal only), and the balance is solved again. Where what is
//! left cannot balance at all (two contacts: the ball turns freely about the line through
//! them) or the ball settles farther than [`SETTLE_TOLERANCE_M`] / [`SETTLE_TOLERANCE_RAD`], the
//! grasp does not hold it still.

use glam::{DMat3, DVec3};

use super::holds::{folded_stiffness, HoldSetup};
use crate::finger::FingerJoints;
use crate::grasp::grip::balanced_grip;
use crate::hand::Hand;

/// How far (m) the ball may settle for the grasp to hold it still.
pub const SETTLE_TOLERANCE_M: f64 = 5e-4;

/// How far (rad) the ball may turn as it settles: 1 deg, what a plan's final pose may be off by.
pub const SETTLE_TOLERANCE_RAD: f64 = std::f64::consts::PI / 180.0;

/// What a contact does once the ball has settled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactState {
    /// Not touching (the finger is lifted or not in the grasp).
    Free,
    /// Touching, within its friction cone.
    Sticks,
    /// Touching, sliding: it would need more friction than it has.
    Slides,
    /// Let go: it would have to pull.
    Lost,
}

/// Where the ball settles.
#[derive(Debug, Clone, PartialEq)]
pub struct Settle {
    /// How far the centre moves (m); infinite where the contacts left cannot balance.
    pub displacement_m: f64,
    /// How far the ball turns (rad); infinite likewise.
    pub rotation_rad: f64,
    /// Per finger, its contact.
    pub contacts: Vec<ContactState>,
    /// Per finger, its normal force once settled (N).
    pub normal_n: Vec<f64>,
    /// Per finger, the force it applies to the ball once settled (N, palm frame).
    pub force_n: Vec<DVec3>,
}

impl Settle {
    /// The ball stays within the tolerances on the contacts that keep their load (a finger the
    /// grip leaves nothing to press may be let go).
    pub fn still(&self) -> bool {
        self.displacement_m <= SETTLE_TOLERANCE_M && self.rotation_rad <= SETTLE_TOLERANCE_RAD
    }

    /// Why the ball does not stay still (`None` when it does).
    pub fn why_not(&self) -> Option<String> {
        if self.still() {
            return None;
        }
        Some(if self.displacement_m.is_finite() {
            format!(
                "on its compliant fingers the ball settles {:.2} mm and {:.2} deg under gravity \
                 and the grip (at most {} mm and {} deg)",
                self.displacement_m * 1e3,
                self.rotation_rad.to_degrees(),
                SETTLE_TOLERANCE_M * 1e3,
                SETTLE_TOLERANCE_RAD.to_degrees()
            )
        } else {
            "the loaded contacts left cannot hold the ball still: it is free to turn or roll \
             (two contacts pinch it, or the rest slide or let go)"
                .to_string()
        })
    }
}

fn skew(v: DVec3) -> DMat3 {
    DMat3::from_cols(
        DVec3::new(0.0, v.z, -v.y),
        DVec3::new(-v.z, 0.0, v.x),
        DVec3::new(v.y, -v.x, 0.0),
    )
}

/// The 3 x 3 stiffness (N/m, palm frame) of finger `finger`'s material point at its contact on
/// the ball (`outward`: the ball's outward normal there), or `None` where its servos give none.
fn contact_stiffness(
    hand: &Hand,
    finger: usize,
    joints: &FingerJoints,
    outward: DVec3,
) -> Option<DMat3> {
    let mounted = &hand.fingers[finger];
    let g = mounted.finger.geometry();
    let folded = folded_stiffness(hand, finger)?;
    let rotation = DMat3::from_quat(mounted.palm_from_base.rotation);
    let n_base = mounted.palm_from_base.inverse_transform_vector(outward);
    let jc = rotation
        * (mounted.finger.jacobian(joints)
            + skew(g.tip_radius_m * n_base) * mounted.finger.angular_jacobian(joints));
    let compliance =
        jc * DMat3::from_diagonal(DVec3::new(
            1.0 / folded[0],
            1.0 / folded[1],
            1.0 / folded[2],
        )) * jc.transpose();
    let det = compliance.determinant();
    (det.is_finite() && det > 0.0).then(|| compliance.inverse())
}

/// Solves the symmetric 6 x 6 `a x = b` (Cholesky); `None` where `a` is not positive definite
/// to a relative tolerance (a free mode).
fn cholesky_solve(mut a: [[f64; 6]; 6], b: [f64; 6]) -> Option<[f64; 6]> {
    let scale = (0..6).map(|i| a[i][i]).fold(0.0, f64::max);
    if scale.is_nan() || scale <= 0.0 {
        return None;
    }
    let dot = |x: &[f64], y: &[f64]| -> f64 { x.iter().zip(y).map(|(p, q)| p * q).sum() };
    for j in 0..6 {
        let d = a[j][j] - dot(&a[j][..j], &a[j][..j]);
        if d.is_nan() || d <= 1e-9 * scale {
            return None;
        }
        let d = d.sqrt();
        a[j][j] = d;
        for i in j + 1..6 {
            let s = a[i][j] - dot(&a[i][..j], &a[j][..j]);
            a[i][j] = s / d;
        }
    }
    // L y = b, then L^T x = y.
    let mut y = [0.0; 6];
    for i in 0..6 {
        y[i] = (b[i] - dot(&a[i][..i], &y[..i])) / a[i][i];
    }
    let mut x = [0.0; 6];
    for i in (0..6).rev() {
        let later: f64 = (i + 1..6).map(|k| a[k][i] * x[k]).sum();
        x[i] = (y[i] - later) / a[i][i];
    }
    Some(x)
}

/// Where the ball held by the fingers at `joints` (`None`: not touching) settles under the
/// task's gravity and the grip (see the module's documentation).
pub fn settle(setup: &HoldSetup, hand: &Hand, joints: &[Option<FingerJoints>]) -> Settle {
    let inward = setup.inward(hand, joints);
    let pressing: Vec<f64> = inward
        .iter()
        .map(|u| if *u == DVec3::ZERO { 0.0 } else { 1.0 })
        .collect();
    let shares = balanced_grip(&inward, &pressing);
    let mut contacts: Vec<ContactState> = inward
        .iter()
        .map(|u| {
            if *u == DVec3::ZERO {
                ContactState::Free
            } else {
                ContactState::Sticks
            }
        })
        .collect();
    let springs: Vec<Option<DMat3>> = (0..joints.len())
        .map(|i| {
            let q = joints[i]?;
            contact_stiffness(hand, i, &q, -inward[i])
        })
        .collect();
    let preload: Vec<DVec3> = (0..joints.len())
        .map(|i| shares[i] * setup.grip_force_n * inward[i])
        .collect();
    // From the centre to each contact: one tip radius in from the semi-ball's centre, along
    // the inward normal (on a ball, `-R n`).
    let lever: Vec<DVec3> = (0..joints.len())
        .map(|i| {
            joints[i].map_or(DVec3::ZERO, |q| {
                let tip_radius = hand.fingers[i].finger.geometry().tip_radius_m;
                hand.tip_in_palm(i, &q) + tip_radius * inward[i] - setup.centre
            })
        })
        .collect();
    let unbalanced = |contacts: Vec<ContactState>| Settle {
        displacement_m: f64::INFINITY,
        rotation_rad: f64::INFINITY,
        contacts,
        normal_n: vec![0.0; joints.len()],
        force_n: vec![DVec3::ZERO; joints.len()],
    };
    // Each pass lets go of one contact or makes one slide: at most two per finger.
    for _ in 0..=2 * joints.len() {
        let mut stiffness = [[0.0; 6]; 6];
        let mut load = [0.0; 6];
        let weight = setup.weight_n();
        let mut force = weight;
        let mut spring_of = vec![DMat3::ZERO; joints.len()];
        for i in 0..joints.len() {
            let active = matches!(contacts[i], ContactState::Sticks | ContactState::Slides);
            let Some(k) = springs[i].filter(|_| active) else {
                continue;
            };
            force += preload[i];
            let n = inward[i];
            let k = match contacts[i] {
                // Sliding: the spring along the normal only, the friction it has left to slide.
                ContactState::Slides => {
                    let along = n.dot(k * n);
                    DMat3::from_cols(n * (along * n.x), n * (along * n.y), n * (along * n.z))
                }
                _ => k,
            };
            spring_of[i] = k;
            // G K G^T with G = [I; [rho]x]: blocks K, -K [rho]x, [rho]x K, -[rho]x K [rho]x.
            let r = skew(lever[i]);
            let blocks = [
                (0, 0, k),
                (0, 3, -(k * r)),
                (3, 0, r * k),
                (3, 3, -(r * k * r)),
            ];
            for (row0, col0, m) in blocks {
                for col in 0..3 {
                    let c = m.col(col);
                    for row in 0..3 {
                        stiffness[row0 + row][col0 + col] += c[row];
                    }
                }
            }
        }
        load[..3].copy_from_slice(&force.to_array());
        let active: Vec<bool> = contacts
            .iter()
            .map(|c| matches!(c, ContactState::Sticks | ContactState::Slides))
            .collect();
        let force_of = |u: &[f64; 6], i: usize| -> DVec3 {
            if !active[i] {
                return DVec3::ZERO;
            }
            let moved = DVec3::new(u[0], u[1], u[2]) + DVec3::new(u[3], u[4], u[5]).cross(lever[i]);
            preload[i] - spring_of[i] * moved
        };
        let normal_of = |u: &[f64; 6], i: usize| -> (f64, f64) {
            let f = force_of(u, i);
            let normal = f.dot(inward[i]);
            (normal, (f - normal * inward[i]).length())
        };
        let Some(u) = cholesky_solve(stiffness, load) else {
            return unbalanced(contacts);
        };
        let normals: Vec<(f64, f64)> = (0..joints.len()).map(|i| normal_of(&u, i)).collect();
        let force_n: Vec<DVec3> = (0..joints.len()).map(|i| force_of(&u, i)).collect();
        // The contact that would pull hardest is let go; else the one furthest outside its cone
        // slides.
        let pulling = (0..joints.len())
            .filter(|&i| active[i])
            .filter(|&i| normals[i].0 < 0.0)
            .min_by(|&a, &b| normals[a].0.total_cmp(&normals[b].0));
        if let Some(i) = pulling {
            contacts[i] = ContactState::Lost;
            continue;
        }
        let outside = (0..joints.len())
            .filter(|&i| contacts[i] == ContactState::Sticks)
            .map(|i| (i, normals[i].1 - setup.friction * normals[i].0))
            .filter(|&(_, excess)| excess > 0.0)
            .max_by(|a, b| a.1.total_cmp(&b.1));
        if let Some((i, _)) = outside {
            contacts[i] = ContactState::Slides;
            continue;
        }
        return Settle {
            displacement_m: DVec3::new(u[0], u[1], u[2]).length(),
            rotation_rad: DVec3::new(u[3], u[4], u[5]).length(),
            contacts,
            normal_n: normals.iter().map(|n| n.0.max(0.0)).collect(),
            force_n,
        };
    }
    unbalanced(contacts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grasp::holds::HoldSetup;
    use crate::task::Task;

    /// The demo's grasp (palm down, the task's default) and its joints.
    fn demo() -> (Hand, HoldSetup, Vec<Option<FingerJoints>>) {
        let hand = Hand::bh4();
        let task = Task::ball();
        let targets = crate::grasp::candidates(&hand, &task.object, &task.grasp, &[true; 4])
            .unwrap()
            .remove(0);
        let joints = targets
            .fingers
            .iter()
            .map(|f| f.map(|f| f.contact_joints))
            .collect();
        (hand, HoldSetup::of_task(&task), joints)
    }

    /// Four fingers hold the ball still, palm down: it settles a few hundredths of a millimetre,
    /// every contact sticks, and the settled forces balance the weight, force and torque about
    /// the centre (first principles, not the solver's own equations).
    #[test]
    fn the_demo_grasp_holds_the_ball_still_and_the_forces_balance() {
        let (hand, setup, joints) = demo();
        let s = settle(&setup, &hand, &joints);
        assert!(s.still(), "{s:?}");
        assert!(s.displacement_m < 1e-4 && s.rotation_rad < 1e-3, "{s:?}");
        assert!(
            s.contacts.iter().all(|c| *c == ContactState::Sticks),
            "{s:?}"
        );
        let force: DVec3 = s.force_n.iter().sum::<DVec3>() + setup.weight_n();
        assert!(force.length() < 1e-9, "{force}");
        let torque: DVec3 = (0..4)
            .map(|i| {
                let q = joints[i].unwrap();
                let tip = hand.tip_in_palm(i, &q);
                let r = hand.fingers[i].finger.geometry().tip_radius_m;
                let contact = tip + r * (setup.centre - tip).normalize();
                (contact - setup.centre).cross(s.force_n[i])
            })
            .sum();
        assert!(torque.length() < 1e-9, "{torque}");
        for (f, n) in s.force_n.iter().zip(&s.normal_n) {
            assert!(*n > 0.0 && (*f - *n * f.normalize()).length() <= setup.friction * n + 1e-12);
        }
    }

    /// Stiffer servos, the same contacts: the ball settles proportionally less (the model is
    /// linear while no contact changes state).
    #[test]
    fn stiffer_fingers_settle_proportionally_less() {
        let (hand, setup, joints) = demo();
        let soft = settle(&setup, &hand, &joints);
        let mut stiff_hand = hand.clone();
        for f in &mut stiff_hand.fingers {
            let mut geometry = f.finger.geometry().clone();
            geometry.drive.stiffness_nm_per_rad =
                geometry.drive.stiffness_nm_per_rad.map(|k| 2.0 * k);
            f.finger = crate::finger::Finger::new(f.finger.name(), geometry).unwrap();
        }
        let stiff = settle(&setup, &stiff_hand, &joints);
        assert_eq!(soft.contacts, stiff.contacts);
        assert!(
            (stiff.displacement_m * 2.0 - soft.displacement_m).abs()
                < 1e-9 * soft.displacement_m.max(1e-12) + 1e-15
        );
    }

    /// Two fingers facing each other (the thumb and the middle) pinch the ball: it is free to turn
    /// about the line through them, whatever the friction.
    #[test]
    fn a_pinch_leaves_the_ball_free_to_turn() {
        let (hand, setup, mut joints) = demo();
        joints[1] = None;
        joints[3] = None;
        let s = settle(&setup, &hand, &joints);
        assert!(!s.still() && s.rotation_rad.is_infinite(), "{s:?}");
        assert!(s.why_not().unwrap().contains("free to turn"));
    }
}
