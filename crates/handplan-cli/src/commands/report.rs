//! Tables for the terminal.

use std::fmt::Write as _;

use handplan::check::CheckReport;

/// The closest-pairs table of an interference report.
pub fn check_table(report: &CheckReport) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "interference: {}; min clearance {:.4} m; deepest expected contact {:.2e} m",
        if report.clean {
            "none (clean)"
        } else {
            "FOUND"
        },
        report.min_clearance_m,
        report.max_contact_depth_m
    );
    if !report.pairs.is_empty() {
        let _ = writeln!(
            out,
            "{:<14} {:<14} {:>12} {:>9}  phase",
            "a", "b", "min dist (m)", "t (s)"
        );
        for p in &report.pairs {
            let _ = writeln!(
                out,
                "{:<14} {:<14} {:>12.5} {:>9.3}  {}",
                p.a, p.b, p.min_distance_m, p.t, p.phase
            );
        }
    }
    for e in &report.interference {
        let _ = writeln!(
            out,
            "INTERFERENCE {} - {}: {:.5} m deep at t = {:.3} s ({}), from t = {:.3} s",
            e.a, e.b, e.depth_m, e.t, e.phase, e.first_t
        );
    }
    out
}
