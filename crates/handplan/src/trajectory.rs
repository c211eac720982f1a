//! Time laws and sampling.
//!
//! Every phase runs along a path parameter `s(tau)`, `tau = (t - t0) / duration` in `[0, 1]`,
//! given by the quintic `10 tau^3 - 15 tau^4 + 6 tau^5`: zero velocity and acceleration at both
//! ends, so that phases join smoothly and the fingers start and stop at rest.

/// The quintic time law `s(tau)` on `[0, 1]` (clamped outside).
pub fn quintic(tau: f64) -> f64 {
    let t = tau.clamp(0.0, 1.0);
    t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
}

/// `ds/dtau` of [`quintic`].
pub fn quintic_rate(tau: f64) -> f64 {
    let t = tau.clamp(0.0, 1.0);
    30.0 * t * t * (1.0 - t) * (1.0 - t)
}

/// The largest `ds/dtau` of [`quintic`] (at `tau = 1/2`).
pub const QUINTIC_PEAK_RATE: f64 = 1.875;

/// The largest `d^2 s / dtau^2` of [`quintic`] (at `tau = 1/2 -+ sqrt(3)/6`).
pub const QUINTIC_PEAK_ACCELERATION: f64 = 5.773_502_691_896_258;

/// Linear interpolation of two joint vectors.
pub fn lerp4(a: &[f64; 4], b: &[f64; 4], s: f64) -> [f64; 4] {
    std::array::from_fn(|i| a[i] + (b[i] - a[i]) * s)
}

/// The sample times of a phase `[start, end)` at `rate_hz`, continuing the global grid
/// `k / rate_hz` (the last phase also takes its end time).
pub fn sample_times(start: f64, end: f64, rate_hz: f64, include_end: bool) -> Vec<f64> {
    let first = (start * rate_hz - 1e-9).ceil().max(0.0) as u64;
    let mut times = Vec::new();
    let mut k = first;
    loop {
        let t = k as f64 / rate_hz;
        if t > end + 1e-12 || (!include_end && t >= end - 1e-12) {
            break;
        }
        times.push(t);
        k += 1;
    }
    times
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quintic_ends_at_rest() {
        assert_eq!(quintic(0.0), 0.0);
        assert_eq!(quintic(1.0), 1.0);
        assert_eq!(quintic_rate(0.0), 0.0);
        assert_eq!(quintic_rate(1.0), 0.0);
        assert!((quintic_rate(0.5) - QUINTIC_PEAK_RATE).abs() < 1e-15);
        let h = 1e-6;
        for tau in [0.1, 0.3, 0.7] {
            let numeric = (quintic(tau + h) - quintic(tau - h)) / (2.0 * h);
            assert!((numeric - quintic_rate(tau)).abs() < 1e-8);
        }
        // Acceleration at the ends: second differences vanish to O(h).
        let acc0 = (quintic(2.0 * h) - 2.0 * quintic(h) + quintic(0.0)) / (h * h);
        assert!(acc0.abs() < 1e-3);
        let tau = 0.5 - 3f64.sqrt() / 6.0;
        let peak = (quintic(tau + h) - 2.0 * quintic(tau) + quintic(tau - h)) / (h * h);
        assert!((peak - QUINTIC_PEAK_ACCELERATION).abs() < 1e-3);
    }

    #[test]
    fn sample_times_follow_one_grid() {
        let a = sample_times(0.0, 1.0, 100.0, false);
        let b = sample_times(1.0, 1.5, 100.0, true);
        assert_eq!(a.len(), 100);
        assert_eq!(b.len(), 51);
        assert_eq!(b[0], 1.0);
        assert_eq!(*b.last().unwrap(), 1.5);
    }
}
