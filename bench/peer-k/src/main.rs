//! Peer benchmark: handplan's closed-form finger IK against the `k` crate.
//!
//! `cargo run --release --manifest-path bench/peer-k/Cargo.toml` (from the repo root). Solves the
//! same 10,000 reachable targets as `crates/handplan/benches/kinematics.rs` (same fixed-seed LCG)
//! with
//!   - handplan `Finger::inverse_into` (every in-range solution, closed form);
//!   - (a) k's `JacobianIkSolver` with its default parameters on the URDF chain `finger.urdf`
//!     (joint4 a `<mimic>` of joint3), position-only constraints, from the initial pose;
//!   - (b) a hand-written damped-least-squares loop on k's `jacobian` times the coupling matrix;
//!
//! and prints the success rates, the median time per solve and handplan's speed-up, and writes the
//! same to `RESULTS.md`.

use std::f64::consts::FRAC_PI_2;
use std::fmt::Write as _;
use std::hint::black_box;
use std::time::Instant;

use handplan::glam::DVec3;
use handplan::{Finger, Hand};
use k::nalgebra as na;
use k::InverseKinematicsSolver;

/// theta4 = COUPLING * theta3.
const COUPLING: f64 = 0.6666666666666666;
/// Link lengths a2, a3, a4 (m), as in `finger.urdf`.
const LINKS: [f64; 3] = [0.054, 0.0384, 0.0267];
/// Joint ranges (rad) of theta1..theta4, as in `finger.urdf`.
const RANGES: [[f64; 2]; 4] = [
    [-0.47, 0.47],
    [1.3748, 3.1808],
    [-0.174, 1.709],
    [-0.227, 1.618],
];

/// Success thresholds.
const HANDPLAN_JOINT_TOL_RAD: f64 = 1e-9;
const HANDPLAN_TIP_TOL_M: f64 = 1e-12;
const K_TIP_TOL_M: f64 = 1e-7;
const COUPLING_TOL_RAD: f64 = 1e-9;

/// Method (b): damping (m), iteration cap, stopping tolerance (m), start pose [t1, t2, t3].
const DLS_LAMBDA_M: f64 = 1e-3;
const DLS_MAX_ITERATIONS: usize = 100;
const DLS_STOP_M: f64 = 1e-10;
const DLS_START: [f64; 3] = [0.0, FRAC_PI_2, 0.3];

/// Method (a): the finger's initial pose (extended, vertical).
const K_START: [f64; 4] = [0.0, FRAC_PI_2, 0.0, 0.0];

/// Timed passes over the 10,000 targets.
const PASSES_HANDPLAN: usize = 20;
const PASSES_K: usize = 5;

#[path = "../../../crates/handplan/benches/targets.rs"]
mod targets;
use targets::targets;

/// The paper's forward kinematics (eqs. 1-3), written out independently of both libraries.
fn paper_tip(j: &[f64; 4]) -> [f64; 3] {
    let [a2, a3, a4] = LINKS;
    let [t1, t2, t3, t4] = *j;
    let r = a4 * (t2 + t3 + t4).cos() + a3 * (t2 + t3).cos() + a2 * t2.cos();
    [
        r * t1.cos(),
        r * t1.sin(),
        a4 * (t2 + t3 + t4).sin() + a3 * (t2 + t3).sin() + a2 * t2.sin(),
    ]
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn k_tip(arm: &k::SerialChain<f64>) -> [f64; 3] {
    let v = arm.end_transform().translation.vector;
    [v.x, v.y, v.z]
}

/// Strictly inside the ranges (no tolerance).
fn in_ranges(q: &[f64]) -> bool {
    q.iter()
        .zip(RANGES)
        .all(|(&a, [lo, hi])| a >= lo && a <= hi)
}

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let n = values.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

/// Timing of one method: every solve timed alone, over several passes.
struct Timing {
    samples_ns: Vec<f64>,
}

impl Timing {
    fn new() -> Self {
        Timing {
            samples_ns: Vec::new(),
        }
    }
    fn median_ns(&self) -> f64 {
        median(&mut self.samples_ns.clone())
    }
    fn mean_ns(&self) -> f64 {
        self.samples_ns.iter().sum::<f64>() / self.samples_ns.len() as f64
    }
}

struct Row {
    name: &'static str,
    success: usize,
    total: usize,
    median_ns: f64,
    mean_ns: f64,
}

fn fmt_time(ns: f64) -> String {
    if ns < 1e3 {
        format!("{:.3} us", ns / 1e3)
    } else if ns < 1e6 {
        format!("{:.2} us", ns / 1e3)
    } else {
        format!("{:.2} ms", ns / 1e6)
    }
}

fn main() {
    let hand = Hand::bh4();
    let finger: &Finger = &hand.fingers[1].finger;
    let cases = targets(&hand);
    let n = cases.len();
    let mut report = String::new();
    // Everything printed also goes to RESULTS.md.
    macro_rules! out {
        ($($arg:tt)*) => {{
            let line = format!($($arg)*);
            println!("{line}");
            report.push_str(&line);
            report.push('\n');
        }};
    }

    // ---- The model: handplan's geometry is the one in finger.urdf -------------------------------
    let g = finger.geometry();
    assert_eq!(
        g.link_lengths_m, LINKS,
        "handplan's index finger differs from finger.urdf"
    );
    assert_eq!(g.coupling, COUPLING);
    for (r, [lo, hi]) in g.joint_ranges_rad.iter().zip(RANGES) {
        assert_eq!(
            (r.min, r.max),
            (lo, hi),
            "joint range differs from finger.urdf"
        );
    }

    let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/finger.urdf");
    let chain = k::Chain::<f64>::from_urdf_file(urdf).expect("finger.urdf loads");
    let arm = k::SerialChain::from_end(chain.find("tip_joint").expect("tip_joint"));
    let names: Vec<String> = arm.iter_joints().map(|j| j.name.clone()).collect();
    println!("k chain: dof {} (movable joints {:?})", arm.dof(), names);

    // ---- FK check: k's chain == the paper's formula == handplan's forward -----------------------
    let mut fk_mimic = 0.0f64; // coupled postures set through k's mimic (q4 given is ignored)
    let mut fk_free = 0.0f64; // arbitrary 4 joints set without the mimic
    let mut fk_handplan = 0.0f64;
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut uniform = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for (joints, tip) in &cases {
        arm.set_joint_positions(&[joints[0], joints[1], joints[2], 123.0])
            .unwrap();
        let q = arm.joint_positions();
        assert!(
            (q[3] - COUPLING * q[2]).abs() < 1e-15,
            "mimic not applied: {q:?}"
        );
        fk_mimic = fk_mimic.max(dist(k_tip(&arm), paper_tip(joints)));
        fk_handplan = fk_handplan.max(dist(tip.to_array(), paper_tip(joints)));
        let free: [f64; 4] =
            std::array::from_fn(|i| RANGES[i][0] + uniform() * (RANGES[i][1] - RANGES[i][0]));
        arm.set_joint_positions_unchecked(&free);
        fk_free = fk_free.max(dist(k_tip(&arm), paper_tip(&free)));
    }
    out!("FK check over {n} random postures (max |difference|):");
    out!("  k chain (coupled, set through the mimic) vs paper formula: {fk_mimic:.2e} m");
    out!("  k chain (4 independent joints)           vs paper formula: {fk_free:.2e} m");
    out!("  handplan Finger::forward                 vs paper formula: {fk_handplan:.2e} m");
    assert!(
        fk_mimic < 1e-12 && fk_free < 1e-12 && fk_handplan < 1e-12,
        "FK check failed"
    );
    out!("  -> FK agrees to 1e-12 m: the URDF is the paper's finger.");
    out!("");

    // Cost of the timer itself (included in every per-solve sample below).
    let mut overhead: Vec<f64> = (0..100_000)
        .map(|_| {
            let t = Instant::now();
            black_box(());
            t.elapsed().as_nanos() as f64
        })
        .collect();
    let timer_ns = median(&mut overhead);

    let mut rows = Vec::new();

    // ---- handplan -------------------------------------------------------------------------------
    let mut buffer = Vec::with_capacity(4);
    let mut success = 0;
    let mut worst_error = 0.0f64;
    let mut solutions_total = 0;
    for (joints, tip) in &cases {
        finger
            .inverse_into(*tip, None, &mut buffer)
            .expect("reachable");
        solutions_total += buffer.len();
        worst_error = buffer.iter().fold(worst_error, |w, s| w.max(s.error_m));
        let ok = buffer.iter().any(|s| {
            s.error_m < HANDPLAN_TIP_TOL_M
                && s.joints
                    .iter()
                    .zip(joints)
                    .all(|(a, b)| (a - b).abs() < HANDPLAN_JOINT_TOL_RAD)
        });
        success += usize::from(ok);
    }
    let mut timing = Timing::new();
    for _ in 0..PASSES_HANDPLAN {
        for (_, tip) in &cases {
            let t = Instant::now();
            finger
                .inverse_into(black_box(*tip), None, &mut buffer)
                .expect("reachable");
            black_box(&buffer);
            timing.samples_ns.push(t.elapsed().as_nanos() as f64);
        }
    }
    // The same without a timer per call (criterion's figure in benches/kinematics.rs).
    let mut loop_ns = f64::INFINITY;
    for _ in 0..PASSES_HANDPLAN {
        let t = Instant::now();
        for (_, tip) in &cases {
            finger
                .inverse_into(black_box(*tip), None, &mut buffer)
                .expect("reachable");
            black_box(&buffer);
        }
        loop_ns = loop_ns.min(t.elapsed().as_nanos() as f64 / n as f64);
    }
    let handplan_notes = format!(
        "handplan: {success}/{n} with the original joints among the solutions (1e-9 rad, error_m < 1e-12 m); \
         {:.2} solutions per target on average; worst error_m {worst_error:.1e} m; \
         tight loop without a per-call timer: {} per solve",
        solutions_total as f64 / n as f64,
        fmt_time(loop_ns)
    );
    rows.push(Row {
        name: "handplan inverse_into",
        success,
        total: n,
        median_ns: timing.median_ns(),
        mean_ns: timing.mean_ns(),
    });

    // ---- (a) k's JacobianIkSolver ---------------------------------------------------------------
    let position_only = k::Constraints {
        rotation_x: false,
        rotation_y: false,
        rotation_z: false,
        ..Default::default()
    };
    let target_of = |tip: DVec3| {
        na::Isometry3::from_parts(
            na::Translation3::new(tip.x, tip.y, tip.z),
            na::UnitQuaternion::identity(),
        )
    };
    let mut a_notes = Vec::new();
    {
        // The plain call, with the default (full 6-D pose) constraints.
        arm.set_joint_positions(&K_START).unwrap();
        let plain = k::JacobianIkSolver::<f64>::default().solve(&arm, &target_of(cases[0].1));
        a_notes.push(format!(
            "`JacobianIkSolver::default().solve(..)` (full pose): {:?} -- so position-only `Constraints` \
             (rotation_x/y/z = false) are used below",
            plain.map_err(|e| e.to_string())
        ));
    }
    let variants: [(&'static str, k::JacobianIkSolver<f64>); 2] = [
        ("k JacobianIkSolver", k::JacobianIkSolver::default()),
        (
            "k JacobianIkSolver tight*",
            k::JacobianIkSolver::new(1e-10, 0.005, 0.5, 100),
        ),
    ];
    for (name, solver) in &variants {
        let mut returned_ok = 0;
        let mut tip_ok = 0;
        let mut coupling_ok = 0;
        let mut range_ok = 0;
        let mut success = 0;
        let mut tip_errors = Vec::with_capacity(n);
        let mut coupling_errors = Vec::with_capacity(n);
        let mut timing = Timing::new();
        for pass in 0..PASSES_K {
            for (_, tip) in &cases {
                let target = target_of(*tip);
                arm.set_joint_positions(&K_START).unwrap();
                let t = Instant::now();
                let result = solver.solve_with_constraints(&arm, &target, &position_only);
                timing.samples_ns.push(t.elapsed().as_nanos() as f64);
                if pass == 0 {
                    let q = arm.joint_positions();
                    let error = dist(k_tip(&arm), tip.to_array());
                    let coupling = (q[3] - COUPLING * q[2]).abs();
                    let (t_ok, c_ok, r_ok) = (
                        error < K_TIP_TOL_M,
                        coupling < COUPLING_TOL_RAD,
                        in_ranges(&q),
                    );
                    returned_ok += usize::from(result.is_ok());
                    tip_ok += usize::from(t_ok);
                    coupling_ok += usize::from(c_ok);
                    range_ok += usize::from(r_ok);
                    success += usize::from(t_ok && c_ok && r_ok);
                    tip_errors.push(error);
                    coupling_errors.push(coupling);
                }
            }
        }
        a_notes.push(format!(
            "{name}: solver returned Ok {returned_ok}/{n}; tip < 1e-7 m {tip_ok}/{n}; \
             |q4 - 2/3 q3| < 1e-9 {coupling_ok}/{n}; in range {range_ok}/{n}; all three {success}/{n}; \
             median tip error {:.2e} m, median |q4 - 2/3 q3| {:.2e} rad",
            median(&mut tip_errors),
            median(&mut coupling_errors)
        ));
        rows.push(Row {
            name,
            success,
            total: n,
            median_ns: timing.median_ns(),
            mean_ns: timing.mean_ns(),
        });
    }

    // ---- (b) damped least squares on k's Jacobian times the coupling matrix ---------------------
    let c_matrix = na::Matrix4x3::new(
        1.0, 0.0, 0.0, //
        0.0, 1.0, 0.0, //
        0.0, 0.0, 1.0, //
        0.0, 0.0, COUPLING,
    );
    let lambda2 = na::Matrix3::identity() * (DLS_LAMBDA_M * DLS_LAMBDA_M);
    // Returns the final actuated joints, tip error (m) and iterations taken. `clamp`: project the
    // actuated joints into their ranges after every step (not part of the requested method).
    let dls = |target: [f64; 3], clamp: bool| -> ([f64; 3], f64, usize) {
        let target = na::Vector3::from(target);
        let mut q = na::Vector3::from(DLS_START);
        let mut iterations = 0;
        loop {
            arm.set_joint_positions_unchecked(&[q[0], q[1], q[2], COUPLING * q[2]]);
            let e = target - arm.end_transform().translation.vector;
            let error = e.norm();
            if error < DLS_STOP_M || iterations == DLS_MAX_ITERATIONS {
                return ([q[0], q[1], q[2]], error, iterations);
            }
            let j = k::jacobian(&arm); // 6 x 4
            let j_pos = na::Matrix3x4::from_fn(|r, c| j[(r, c)]);
            let j_a = j_pos * c_matrix; // 3 x 3
            let dq = match (j_a * j_a.transpose() + lambda2).cholesky() {
                Some(ch) => j_a.transpose() * ch.solve(&e),
                None => return ([q[0], q[1], q[2]], error, iterations),
            };
            q += dq;
            if clamp {
                for i in 0..3 {
                    q[i] = q[i].clamp(RANGES[i][0], RANGES[i][1]);
                }
            }
            iterations += 1;
        }
    };
    let mut b_notes = Vec::new();
    for (name, clamp) in [
        ("k Jacobian DLS (coupled)", false),
        ("k Jacobian DLS clamped*", true),
    ] {
        let mut success = 0;
        let mut converged = 0;
        let mut converged_out_of_range = 0;
        let mut wrapped_in_range = 0;
        let mut same_posture = 0;
        let mut out_joint = [0usize; 4];
        let mut iterations_ok = Vec::new();
        let mut timing = Timing::new();
        for pass in 0..PASSES_K {
            for (joints, tip) in &cases {
                let t = Instant::now();
                let (q, error, iterations) = dls(black_box(tip.to_array()), clamp);
                timing.samples_ns.push(t.elapsed().as_nanos() as f64);
                if pass != 0 {
                    continue;
                }
                let full = [q[0], q[1], q[2], COUPLING * q[2]];
                let (t_ok, r_ok) = (error < K_TIP_TOL_M, in_ranges(&full));
                converged += usize::from(t_ok);
                if t_ok && r_ok {
                    success += 1;
                    iterations_ok.push(iterations as f64);
                    same_posture +=
                        usize::from(full.iter().zip(joints).all(|(a, b)| (a - b).abs() < 1e-6));
                } else if t_ok {
                    converged_out_of_range += 1;
                    for (i, (&a, [lo, hi])) in full.iter().zip(RANGES).enumerate() {
                        out_joint[i] += usize::from(a < lo || a > hi);
                    }
                    // theta1 and theta2 are plain revolute angles: +-2 pi n is the same posture.
                    // theta3 is not (theta4 = 2/3 theta3 would move by 4 pi n / 3).
                    let wrap = |a: f64, i: usize| {
                        let r = handplan::JointRange {
                            min: RANGES[i][0],
                            max: RANGES[i][1],
                        };
                        r.wrap_into(a).unwrap_or(a)
                    };
                    let w = [wrap(full[0], 0), wrap(full[1], 1), full[2], full[3]];
                    wrapped_in_range += usize::from(in_ranges(&w));
                }
            }
        }
        b_notes.push(format!(
            "{name}: tip < 1e-7 m {converged}/{n}; converged but out of range {converged_out_of_range} \
             (by joint t1..t4: {out_joint:?}; {wrapped_in_range} of them in range once t1, t2 are wrapped by 2 pi); \
             successes {success}/{n} (median {} iterations; {same_posture} of them the original posture to 1e-6 rad, \
             the rest another valid branch)",
            median(&mut iterations_ok)
        ));
        rows.push(Row {
            name,
            success,
            total: n,
            median_ns: timing.median_ns(),
            mean_ns: timing.mean_ns(),
        });
    }
    b_notes.insert(
        0,
        "DLS loops: start [t1, t2, t3] = [0, pi/2, 0.3] rad (mildly bent: [0, pi/2, 0] is the straight, singular \
         pose), lambda = 1e-3 m, at most 100 iterations, stop at 1e-10 m; the requested loop has no clamping"
            .to_string(),
    );
    // ---- The table ------------------------------------------------------------------------------
    let base = rows[0].median_ns;
    out!("{} targets (joints uniform in the ranges, the LCG of benches/kinematics.rs); every solve timed alone", n);
    out!("with std::time::Instant, {PASSES_HANDPLAN} passes (handplan) / {PASSES_K} passes (k); timer overhead ~{timer_ns:.0} ns per sample, included.");
    out!("");
    out!("| method                     | success  | median/solve | mean/solve | handplan speed-up (median) |");
    out!("|----------------------------|----------|--------------|------------|----------------------------|");
    for r in &rows {
        out!(
            "| {:<26} | {:>7.2}% | {:>12} | {:>10} | {:>26} |",
            r.name,
            100.0 * r.success as f64 / r.total as f64,
            fmt_time(r.median_ns),
            fmt_time(r.mean_ns),
            format!("{:.0}x", r.median_ns / base)
        );
    }
    out!("");
    out!("Details:");
    out!("- {handplan_notes}");
    for note in &a_notes {
        out!("- {note}");
    }
    out!("- Why (a) fails: k counts the mimic joint4 as a free DoF (dof 4, a 4-column Jacobian, so a minimum-norm SVD step");
    out!("  for 3 position rows), and JacobianIkSolver writes each step through `set_joint_positions_clamped`, which sets");
    out!("  every joint directly and bypasses the mimic (only `Node::set_joint_position` propagates it). So q4 leaves");
    out!("  2/3 q3. The few results that honour the coupling are the unconverged solves, which k resets to the start pose.");
    out!("  With the defaults it also stops at 1 mm (allowable_target_distance 1e-3, 10 tries).");
    for note in &b_notes {
        out!("- {note}");
    }
    out!("- Rows marked * are not among the requested methods, added to explain the others: `tight` is k's JacobianIkSolver");
    out!("  with allowable_target_distance 1e-10 m and num_max_try 100 instead of the defaults (1e-3 m, 10 tries), to separate");
    out!("  the tolerance from the coupling problem; `clamped` is loop (b) with the actuated joints clamped into their ranges");
    out!("  after every step (as k's own solver does).");

    write_results(&report);
}

fn write_results(body: &str) {
    let run = |cmd: &str, args: &[&str]| {
        std::process::Command::new(cmd)
            .args(args)
            .output()
            .ok()
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
            .unwrap_or_else(|| "?".into())
    };
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "?".into());
    let nproc = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(0);
    let lock = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/Cargo.lock"))
        .unwrap_or_default();
    let version = |name: &str| {
        let key = format!("name = \"{name}\"\nversion = \"");
        lock.find(&key)
            .map(|i| {
                lock[i + key.len()..]
                    .split('"')
                    .next()
                    .unwrap_or("?")
                    .to_string()
            })
            .unwrap_or_else(|| "?".into())
    };
    let mut text = String::new();
    let _ = writeln!(
        text,
        "# Peer benchmark: handplan vs the `k` crate (BH-4 finger IK)\n"
    );
    let _ = writeln!(text, "Reproduce (from the repo root):\n");
    let _ = writeln!(text, "```\nCARGO_BUILD_JOBS=1 cargo run --release --manifest-path bench/peer-k/Cargo.toml --target-dir bench/peer-k/target\n```\n");
    let _ = writeln!(
        text,
        "- date: {}",
        run("date", &["-u", "+%Y-%m-%d %H:%M UTC"])
    );
    let _ = writeln!(
        text,
        "- machine: nproc {nproc}, CPU `{cpu}` (shared with another build while measured)"
    );
    let _ = writeln!(text, "- {}", run("rustc", &["--version"]));
    let _ = writeln!(
        text,
        "- k {}, nalgebra {}, urdf-rs {}; handplan from this repo (path dependency)",
        version("k"),
        version("nalgebra"),
        version("urdf-rs")
    );
    let head = run(
        "git",
        &[
            "-C",
            env!("CARGO_MANIFEST_DIR"),
            "rev-parse",
            "--short",
            "HEAD",
        ],
    );
    let dirty = run(
        "git",
        &[
            "-C",
            env!("CARGO_MANIFEST_DIR"),
            "status",
            "--porcelain",
            "--",
            "../../crates/handplan",
        ],
    );
    let _ = writeln!(
        text,
        "- handplan measured: the work tree at commit {head}{}\n",
        if dirty.is_empty() {
            ""
        } else {
            ", with uncommitted changes in crates/handplan"
        }
    );
    let _ = writeln!(text, "Output of the run:\n\n{body}");
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/RESULTS.md");
    std::fs::write(path, text).expect("write RESULTS.md");
    println!("\n(written to {path})");
}
