//! Eq. 6 solved fast and without losing roots: the reach function of `theta3`, split into monotone
//! pieces and tabulated once per finger.
//!
//! Eq. 6 says that the distance `d` of the semi-ball centre from the base depends on `theta3`
//! alone. Written as the deficit `D(theta3) = (a2+a3+a4)^2 - d^2
//! = 4 [a2 a3 sin^2(theta3/2) + a3 a4 sin^2(k theta3/2) + a2 a4 sin^2((1+k) theta3/2)]`, it keeps
//! full precision near the extended pose, and `v = sqrt(D)` is close to linear in `|theta3|` there,
//! where eq. 6 itself is flat and plain Newton fails. Each piece of the `theta3` range on which `D`
//! is monotone holds at most one root; a table uniform in `v` gives a cubic first guess, and a
//! safeguarded Newton step inside the table's cell finishes it.

use crate::finger::JointRange;

/// Nodes of each piece's table.
const TABLE_CELLS: usize = 64;

/// `sin` and `cos` with one shared argument reduction (std's `sin_cos` computes them apart).
#[inline]
pub(crate) fn sin_cos(angle: f64) -> (f64, f64) {
    libm::sincos(angle)
}

/// The reach deficit of one finger as a function of `theta3`.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Deficit {
    /// `a2 a3`, `a3 a4`, `a2 a4`.
    weights: [f64; 3],
    /// `1`, `k`, `1 + k`.
    multiples: [f64; 3],
    /// `dv/d theta3` at `theta3 = 0+`.
    slope_at_zero: f64,
}

impl Deficit {
    pub(super) fn new(link_lengths: [f64; 3], coupling: f64) -> Deficit {
        let [a2, a3, a4] = link_lengths;
        let weights = [a2 * a3, a3 * a4, a2 * a4];
        let multiples = [1.0, coupling, 1.0 + coupling];
        let slope_at_zero = weights
            .iter()
            .zip(&multiples)
            .map(|(w, m)| w * m * m)
            .sum::<f64>()
            .sqrt();
        Deficit {
            weights,
            multiples,
            slope_at_zero,
        }
    }

    /// `D(theta3)` and `dD/d theta3`.
    #[inline]
    pub(super) fn squared(&self, theta3: f64) -> (f64, f64) {
        let mut value = 0.0;
        let mut slope = 0.0;
        for (w, m) in self.weights.iter().zip(&self.multiples) {
            let (s, c) = sin_cos(0.5 * m * theta3);
            value += w * s * s;
            slope += w * m * s * c;
        }
        (4.0 * value, 4.0 * slope)
    }

    /// `v = sqrt(D(theta3))` and `dv/d theta3` (its one-sided limit at 0).
    #[inline]
    pub(super) fn root(&self, theta3: f64) -> (f64, f64) {
        let e = self.evaluate(theta3);
        (e.v, e.dv)
    }

    /// `v`, `dv/d theta3`, and the sines and cosines of the half angles behind them.
    #[inline]
    fn evaluate(&self, theta3: f64) -> Evaluation {
        // (1 + k) theta3 / 2 is the sum of the other two half angles: one sin_cos saved.
        let (s1, c1) = sin_cos(0.5 * theta3);
        let (sk, ck) = sin_cos(0.5 * self.multiples[1] * theta3);
        let half = [(s1, c1), (sk, ck), (s1 * ck + c1 * sk, c1 * ck - s1 * sk)];
        let mut value = 0.0;
        let mut slope = 0.0;
        for ((w, m), (s, c)) in self.weights.iter().zip(&self.multiples).zip(&half) {
            value += w * s * s;
            slope += w * m * s * c;
        }
        let root = (4.0 * value).sqrt();
        let dv = if root > 0.0 {
            2.0 * slope / root
        } else if theta3 < 0.0 {
            -self.slope_at_zero
        } else {
            self.slope_at_zero
        };
        Evaluation {
            theta3,
            v: root,
            dv,
            half,
        }
    }
}

/// The deficit at one `theta3`, with the trigonometry that produced it.
struct Evaluation {
    theta3: f64,
    v: f64,
    dv: f64,
    /// `(sin, cos)` of `m theta3 / 2` for the multiples `1`, `k`, `1 + k`.
    half: [(f64, f64); 3],
}

/// A root of eq. 6 with the sines and cosines that eq. 7 needs next.
#[derive(Debug, Clone, Copy)]
pub(super) struct Theta3Root {
    /// `theta3`.
    pub theta3: f64,
    /// `(sin, cos)` of `theta3`.
    pub sin_cos: (f64, f64),
    /// `(sin, cos)` of `theta3 + theta4 = (1 + k) theta3`.
    pub sin_cos_sum: (f64, f64),
}

impl Theta3Root {
    /// From the last evaluation at `e.theta3` and the final Newton correction: double angles, then
    /// a rotation by the (tiny) correction, which saves two `sin_cos` calls per solution.
    fn from_evaluation(e: &Evaluation, theta3: f64, coupled_multiple: f64) -> Theta3Root {
        let delta = theta3 - e.theta3;
        if delta.abs() > 1e-6 {
            return Theta3Root::fresh(theta3, coupled_multiple);
        }
        let double = |(s, c): (f64, f64)| (2.0 * s * c, (c - s) * (c + s));
        let rotate = |(s, c): (f64, f64), by: f64| {
            // Taylor series of sin and cos, exact in double precision for |by| <= 1e-6.
            let (sb, cb) = (by - by * by * by / 6.0, 1.0 - 0.5 * by * by);
            (s * cb + c * sb, c * cb - s * sb)
        };
        Theta3Root {
            theta3,
            sin_cos: rotate(double(e.half[0]), delta),
            sin_cos_sum: rotate(double(e.half[2]), coupled_multiple * delta),
        }
    }

    fn fresh(theta3: f64, coupled_multiple: f64) -> Theta3Root {
        Theta3Root {
            theta3,
            sin_cos: sin_cos(theta3),
            sin_cos_sum: sin_cos(coupled_multiple * theta3),
        }
    }
}

/// One piece of the `theta3` range on which the deficit is monotone, tabulated uniformly in `v`.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct ReachPiece {
    /// `v` at node 0 and the (signed) spacing of the nodes.
    v_start: f64,
    v_step: f64,
    /// `theta3` at the nodes (monotone).
    theta: Vec<f64>,
    /// `d theta3 / dv` at the nodes (the secant where the true slope is infinite).
    slope: Vec<f64>,
}

impl ReachPiece {
    /// The interval of `v` the piece covers.
    pub(super) fn v_range(&self) -> (f64, f64) {
        let end = self.v_start + self.v_step * TABLE_CELLS as f64;
        (self.v_start.min(end), self.v_start.max(end))
    }

    /// The `theta3` of this piece whose deficit root is `target`, if the piece reaches it.
    #[inline]
    pub(super) fn solve(
        &self,
        deficit: &Deficit,
        target: f64,
        tolerance: f64,
    ) -> Option<Theta3Root> {
        let coupled = deficit.multiples[2];
        let (lo, hi) = self.v_range();
        if target < lo - tolerance || target > hi + tolerance {
            return None;
        }
        if self.v_step == 0.0 {
            return Some(Theta3Root::fresh(self.theta[0], coupled));
        }
        let position = ((target - self.v_start) / self.v_step).clamp(0.0, TABLE_CELLS as f64);
        let cell = (position as usize).min(TABLE_CELLS - 1);
        let s = position - cell as f64;
        let (t0, t1) = (self.theta[cell], self.theta[cell + 1]);
        if s == 0.0 {
            // A node: the table holds the root to full precision.
            return Some(Theta3Root::fresh(t0, coupled));
        }
        if s == 1.0 {
            return Some(Theta3Root::fresh(t1, coupled));
        }
        // Cubic Hermite first guess, kept inside the cell.
        let (s2, s3) = (s * s, s * s * s);
        let guess = (2.0 * s3 - 3.0 * s2 + 1.0) * t0
            + (s3 - 2.0 * s2 + s) * self.v_step * self.slope[cell]
            + (-2.0 * s3 + 3.0 * s2) * t1
            + (s3 - s2) * self.v_step * self.slope[cell + 1];
        let (mut left, mut right) = if t0 < t1 { (t0, t1) } else { (t1, t0) };
        let mut theta = guess.clamp(left, right);
        // v increases with theta3 on this piece iff the nodes do both.
        let rising = (t1 > t0) == (self.v_step > 0.0);
        let mut last = deficit.evaluate(theta);
        for _ in 0..60 {
            let (v, dv) = (last.v, last.dv);
            let residual = v - target;
            if residual == 0.0 {
                return Some(Theta3Root::from_evaluation(&last, theta, coupled));
            }
            if (residual < 0.0) == rising {
                left = theta;
            } else {
                right = theta;
            }
            let newton = theta - residual / dv;
            let next = if dv != 0.0 && newton >= left && newton <= right {
                newton
            } else {
                0.5 * (left + right)
            };
            let moved = (next - theta).abs();
            theta = next;
            // From a step of 1e-7 rad the next error is ~1e-14 rad (quadratic convergence).
            if moved <= 1e-7 || right - left <= 4.0 * f64::EPSILON * (1.0 + theta.abs()) {
                break;
            }
            last = deficit.evaluate(theta);
        }
        Some(Theta3Root::from_evaluation(&last, theta, coupled))
    }
}

/// Splits the `theta3` range into pieces on which the deficit is monotone, and tabulates each.
pub(super) fn build_pieces(deficit: &Deficit, range: JointRange) -> Vec<ReachPiece> {
    if range.width() == 0.0 {
        return vec![ReachPiece {
            v_start: deficit.root(range.min).0,
            v_step: 0.0,
            theta: vec![range.min; TABLE_CELLS + 1],
            slope: vec![0.0; TABLE_CELLS + 1],
        }];
    }
    let mut cuts = vec![range.min, range.max];
    // D is even in theta3 with its maximum at 0: a cut there, then wherever dD changes sign
    // (found on a fine grid, refined by bisection).
    if range.min < 0.0 && range.max > 0.0 {
        cuts.push(0.0);
    }
    const GRID: usize = 4096;
    let slope = |t: f64| deficit.squared(t).1;
    let step = range.width() / GRID as f64;
    let mut previous = (range.min, slope(range.min));
    for i in 1..=GRID {
        let t = if i == GRID {
            range.max
        } else {
            range.min + step * i as f64
        };
        let current = (t, slope(t));
        if previous.1 * current.1 < 0.0 {
            cuts.push(bisect(slope, previous.0, current.0));
        }
        previous = current;
    }
    cuts.sort_by(f64::total_cmp);
    cuts.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    cuts.windows(2)
        .map(|w| tabulate(deficit, w[0], w[1]))
        .collect()
}

fn tabulate(deficit: &Deficit, theta_a: f64, theta_b: f64) -> ReachPiece {
    let v_a = deficit.root(theta_a).0;
    let v_b = deficit.root(theta_b).0;
    let v_step = (v_b - v_a) / TABLE_CELLS as f64;
    let theta: Vec<f64> = (0..=TABLE_CELLS)
        .map(|j| match j {
            0 => theta_a,
            TABLE_CELLS => theta_b,
            _ => {
                let v = v_a + v_step * j as f64;
                bisect(|t| deficit.root(t).0 - v, theta_a, theta_b)
            }
        })
        .collect();
    let slope = (0..=TABLE_CELLS)
        .map(|j| {
            let dv = deficit.root(theta[j]).1;
            // Where dv/dtheta vanishes (an interior extremum of D) use the cell's secant.
            if dv.abs() > 1e-9 {
                1.0 / dv
            } else {
                let (a, b) = if j == TABLE_CELLS {
                    (j - 1, j)
                } else {
                    (j, j + 1)
                };
                (theta[b] - theta[a]) / v_step
            }
        })
        .collect();
    ReachPiece {
        v_start: v_a,
        v_step,
        theta,
        slope,
    }
}

/// A root of `f` between `a` and `b` (where `f` changes sign or vanishes), to full precision.
fn bisect(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    let fa = f(a);
    if fa == 0.0 {
        return a;
    }
    for _ in 0..200 {
        let mid = 0.5 * (a + b);
        if mid <= a.min(b) || mid >= a.max(b) {
            break;
        }
        let fm = f(mid);
        if fm == 0.0 {
            return mid;
        }
        if (fm > 0.0) == (fa > 0.0) {
            a = mid;
        } else {
            b = mid;
        }
    }
    0.5 * (a + b)
}
