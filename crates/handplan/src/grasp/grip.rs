//! The grip: how hard each finger presses, so that the grip squeezes the object without pushing
//! it (a feed-forward force along each finger's inward normal, on top of its position servo).

use glam::DVec3;

/// Each finger's share of the grip, the closest to its `target` that balances: the inward normals
/// weighted by the shares sum to zero in the palm's x-y plane (the contact plane of handplan's
/// planar grasps). Equal shares push the ball sideways wherever the fingers are not evenly
/// spread (the BH-4's thumb faces three fingers 60 deg apart, so equal grips add up to one
/// finger's worth towards the ring-middle-index side). The shares are the closest to the targets
/// that balance (least squares), never negative, scaled so that they sum to the targets' sum;
/// where no non-negative balance exists (fingers all on one side) the clamped shares leave the
/// rest to friction. The normal components along the palm's z cannot balance in a planar grasp
/// off the equator; friction carries them.
///
/// `inward`: per finger, the unit inward normal (zero for a finger that does not press);
/// `targets`: per finger, the share wanted (1 for a pressing finger, 0 for one lifted, between
/// while it is unloaded or loaded). A finger with a zero normal or a zero target gets 0.
///
/// ```
/// use handplan::grasp::grip::balanced_grip;
/// use handplan::glam::DVec3;
/// // Three fingers 120 deg apart: equal shares already balance.
/// let inward: Vec<DVec3> = [0.0f64, 120.0, 240.0]
///     .iter()
///     .map(|a| -DVec3::new(a.to_radians().cos(), a.to_radians().sin(), 0.0))
///     .collect();
/// let shares = balanced_grip(&inward, &[1.0, 1.0, 1.0]);
/// assert!(shares.iter().all(|s| (s - 1.0).abs() < 1e-9));
/// ```
pub fn balanced_grip(inward: &[DVec3], targets: &[f64]) -> Vec<f64> {
    let weight = |i: usize| -> f64 {
        let target = targets.get(i).copied().unwrap_or(0.0);
        if inward[i] == DVec3::ZERO || !target.is_finite() || target <= 0.0 {
            0.0
        } else {
            target
        }
    };
    let wanted: Vec<f64> = (0..inward.len()).map(weight).collect();
    let total_wanted: f64 = wanted.iter().sum();
    if total_wanted <= 0.0 {
        return vec![0.0; inward.len()];
    }
    // Minimise |a - w|^2 subject to N a = 0 over the pressing fingers, N the 2 x n in-plane
    // components: a = w - N^T (N N^T)^-1 N w, regularised so that collinear fingers (N N^T
    // singular) still solve.
    let (mut nnt, mut nw) = ([[0.0f64; 2]; 2], [0.0f64; 2]);
    for (u, &w) in inward.iter().zip(&wanted) {
        if w == 0.0 {
            continue;
        }
        let c = [u.x, u.y];
        for r in 0..2 {
            nw[r] += c[r] * w;
            for col in 0..2 {
                nnt[r][col] += c[r] * c[col];
            }
        }
    }
    let epsilon = 1e-9 * (nnt[0][0] + nnt[1][1]).max(1e-12);
    let (p, q, r) = (nnt[0][0] + epsilon, nnt[0][1], nnt[1][1] + epsilon);
    let det = p * r - q * q;
    let lambda = [(r * nw[0] - q * nw[1]) / det, (p * nw[1] - q * nw[0]) / det];
    let mut shares: Vec<f64> = inward
        .iter()
        .zip(&wanted)
        .map(|(u, &w)| {
            if w == 0.0 {
                0.0
            } else {
                (w - (u.x * lambda[0] + u.y * lambda[1])).max(0.0)
            }
        })
        .collect();
    let total: f64 = shares.iter().sum();
    if total > 0.0 {
        let scale = total_wanted / total;
        shares.iter_mut().for_each(|a| *a *= scale);
    }
    shares
}

/// How much of the grip the fingers cannot balance among themselves in the palm's x-y plane:
/// `|sum_i a_i u_i| / sum_i a_i |u_i|` over the in-plane parts of the inward normals `u_i`
/// weighted by the shares `a_i` (0: the grip squeezes without pushing; 1: every finger pushes the
/// same way). What is left pushes the ball against friction alone, which a position-servoed hand
/// does not hold still: the ball moves until the fingers' compliance takes it up.
///
/// ```
/// use handplan::grasp::grip::{balanced_grip, grip_imbalance};
/// use handplan::glam::DVec3;
/// let at = |a: f64| -DVec3::new(a.to_radians().cos(), a.to_radians().sin(), 0.0);
/// // Three fingers on one side (the BH-4's index, middle and ring without the thumb).
/// let one_side = [at(60.0), at(0.0), at(-60.0)];
/// let shares = balanced_grip(&one_side, &[1.0; 3]);
/// assert!(grip_imbalance(&one_side, &shares) > 0.5);
/// // Spread over more than a half circle they balance.
/// let spread = [at(120.0), at(0.0), at(-120.0)];
/// assert!(grip_imbalance(&spread, &balanced_grip(&spread, &[1.0; 3])) < 1e-9);
/// ```
pub fn grip_imbalance(inward: &[DVec3], shares: &[f64]) -> f64 {
    let (mut net, mut total) = (glam::DVec2::ZERO, 0.0);
    for (u, &a) in inward.iter().zip(shares) {
        let in_plane = u.truncate();
        net += a * in_plane;
        total += a * in_plane.length();
    }
    if total > 0.0 {
        net.length() / total
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inward(azimuths_deg: &[f64], elevation_deg: f64) -> Vec<DVec3> {
        let e = elevation_deg.to_radians();
        azimuths_deg
            .iter()
            .map(|a| {
                let a = a.to_radians();
                -DVec3::new(e.cos() * a.cos(), e.cos() * a.sin(), e.sin())
            })
            .collect()
    }

    fn in_plane_sum(u: &[DVec3], a: &[f64]) -> f64 {
        let s: DVec3 = u.iter().zip(a).map(|(u, a)| *u * *a).sum();
        s.truncate().length()
    }

    /// The BH-4 layout: equal grips push the ball (one finger's worth); the balanced shares do
    /// not, keep a mean of 1 and give the thumb, which faces three fingers, the most.
    #[test]
    fn balanced_grip_squeezes_without_pushing() {
        let u = inward(&[180.0, 60.0, 0.0, -60.0], 7.5);
        let equal = vec![1.0; 4];
        assert!(in_plane_sum(&u, &equal) > 0.9);
        let a = balanced_grip(&u, &equal);
        assert!(in_plane_sum(&u, &a) < 1e-6, "{a:?}");
        assert!((a.iter().sum::<f64>() - 4.0).abs() < 1e-12);
        assert!(a.iter().all(|&x| x > 0.0));
        assert!(a[0] > a[1] && a[0] > a[2] && a[0] > a[3], "{a:?}");
        // Evenly spread fingers keep equal shares.
        let even = balanced_grip(&inward(&[0.0, 120.0, 240.0], 0.0), &[1.0; 3]);
        assert!(even.iter().all(|x| (x - 1.0).abs() < 1e-6), "{even:?}");
        // A finger that does not grasp gets nothing; two opposed fingers balance equally.
        let mut pair = inward(&[0.0, 90.0, 180.0], 0.0);
        pair[1] = DVec3::ZERO;
        let a = balanced_grip(&pair, &[1.0; 3]);
        assert_eq!(a[1], 0.0);
        assert!(
            (a[0] - 1.0).abs() < 1e-6 && (a[2] - 1.0).abs() < 1e-6,
            "{a:?}"
        );
    }

    #[test]
    fn an_unloaded_finger_takes_nothing_and_the_rest_rebalance() {
        let u = inward(&[180.0, 60.0, 0.0, -60.0], 0.0);
        // The index lifted: thumb, middle, ring balance among themselves.
        let a = balanced_grip(&u, &[1.0, 0.0, 1.0, 1.0]);
        assert_eq!(a[1], 0.0);
        let net: DVec3 = u.iter().zip(&a).map(|(u, a)| *u * *a).sum();
        assert!(net.truncate().length() < 1e-6, "{net} {a:?}");
        // Half unloaded: between the two.
        let half = balanced_grip(&u, &[1.0, 0.5, 1.0, 1.0]);
        assert!(half[1] > 0.0 && half[1] < 1.0, "{half:?}");
    }

    #[test]
    fn fingers_all_on_one_side_get_clamped_shares() {
        let u = inward(&[0.0, 10.0], 0.0);
        let a = balanced_grip(&u, &[1.0, 1.0]);
        assert!(a.iter().all(|s| *s >= 0.0 && s.is_finite()));
        assert_eq!(
            balanced_grip(&[DVec3::ZERO; 2], &[1.0, 1.0]),
            vec![0.0, 0.0]
        );
    }
}
