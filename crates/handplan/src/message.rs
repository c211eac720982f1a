//! How numbers are written in messages (errors, stop reasons): a leaf every module may use.

use std::fmt;

/// A number for a message: as written (shortest round trip) in the everyday range, in exponent
/// form beyond it, so that `1e308` is not printed as 309 digits.
pub fn num(value: f64) -> impl fmt::Display {
    struct Compact(f64);
    impl fmt::Display for Compact {
        fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            let v = self.0;
            if v == 0.0 || !v.is_finite() || (1e-4..1e7).contains(&v.abs()) {
                write!(f, "{v}")
            } else {
                write!(f, "{v:e}")
            }
        }
    }
    Compact(value)
}
