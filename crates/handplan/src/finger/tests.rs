use super::*;
use proptest::prelude::*;
use std::f64::consts::{FRAC_PI_2, PI};

/// The BH-4 finger of `models/bh4.toml` (built once: its tables take a moment in debug builds).
fn bh4_finger() -> &'static Finger {
    static FINGER: std::sync::LazyLock<Finger> = std::sync::LazyLock::new(make_bh4_finger);
    &FINGER
}

fn make_bh4_finger() -> Finger {
    Finger::new(
        "index",
        FingerGeometry {
            link_lengths_m: [0.054, 0.0384, 0.0267],
            tip_radius_m: 0.012,
            coupling: 2.0 / 3.0,
            joint_ranges_rad: [
                JointRange {
                    min: -0.47,
                    max: 0.47,
                },
                JointRange {
                    min: 1.3748,
                    max: 3.1808,
                },
                JointRange {
                    min: -0.174,
                    max: 1.709,
                },
                JointRange {
                    min: -0.227,
                    max: 1.618,
                },
            ],
            link_radii_m: [0.0095; 3],
            drive: Default::default(),
        },
    )
    .unwrap()
}

/// A finger whose ranges admit all four branches (both M, both theta3 signs).
fn wide_finger() -> &'static Finger {
    static FINGER: std::sync::LazyLock<Finger> = std::sync::LazyLock::new(make_wide_finger);
    &FINGER
}

fn make_wide_finger() -> Finger {
    Finger::new(
        "wide",
        FingerGeometry {
            link_lengths_m: [0.05, 0.04, 0.03],
            tip_radius_m: 0.01,
            coupling: 2.0 / 3.0,
            joint_ranges_rad: [
                JointRange { min: -PI, max: PI },
                JointRange { min: -PI, max: PI },
                JointRange {
                    min: -1.5,
                    max: 1.5,
                },
                JointRange {
                    min: -1.0,
                    max: 1.0,
                },
            ],
            link_radii_m: [0.005; 3],
            drive: Default::default(),
        },
    )
    .unwrap()
}

fn assert_hits(finger: &Finger, target: DVec3, solutions: &[IkSolution]) {
    assert!(!solutions.is_empty());
    for s in solutions {
        let reached = finger.forward(&s.joints);
        let miss = (reached - target).length();
        assert!(miss < 1e-12, "solution {s:?} misses {target} by {miss:e} m");
        assert!((s.error_m - miss).abs() < 1e-15);
        assert!(finger.within_ranges(&s.joints), "{s:?} outside ranges");
        assert_eq!(s.joints[3], finger.geometry().coupling * s.joints[2]);
    }
}

#[test]
fn extended_vertical_pose_points_along_z0() {
    let f = bh4_finger();
    let tip = f.forward(&[0.3, FRAC_PI_2, 0.0, 0.0]);
    let reach = 0.054 + 0.0384 + 0.0267;
    assert!((tip - DVec3::new(0.0, 0.0, reach)).length() < 1e-15);
    assert_eq!(f.initial_joints(), [0.0, FRAC_PI_2, 0.0, 0.0]);
}

#[test]
fn forward_matches_chained_joint_points() {
    let f = bh4_finger();
    let joints = f.coupled([0.2, 2.1, 0.9]);
    let points = f.joint_points(&joints);
    assert!((points[3] - f.forward(&joints)).length() < 1e-16);
    let lengths = [0.054, 0.0384, 0.0267];
    for i in 0..3 {
        assert!(((points[i + 1] - points[i]).length() - lengths[i]).abs() < 1e-15);
    }
}

#[test]
fn reach_interval_is_the_theta3_extremes() {
    let f = bh4_finger();
    let (lo, hi) = f.reach_m();
    assert!((hi - 0.1191).abs() < 1e-15);
    let at_max_flex = f.forward(&f.coupled([0.0, 2.0, 1.709])).length();
    assert!((lo - at_max_flex).abs() < 1e-12, "{lo} vs {at_max_flex}");
}

#[test]
fn all_four_branches_on_a_wide_finger() {
    let f = wide_finger();
    let joints = f.coupled([0.4, 1.0, 0.8]);
    let target = f.forward(&joints);
    let solutions = f.inverse(target, None).unwrap();
    assert_hits(f, target, &solutions);
    assert_eq!(solutions.len(), 4, "{solutions:?}");
    let mut branches: Vec<_> = solutions
        .iter()
        .map(|s| (s.branch.m, s.branch.theta3_piece))
        .collect();
    branches.sort();
    assert_eq!(branches, vec![(-1, 0), (-1, 1), (1, 0), (1, 1)]);
    for s in &solutions {
        assert!((s.joints[2].abs() - 0.8).abs() < 1e-12);
    }
}

#[test]
fn one_branch_alone_gives_that_branch_solution() {
    let f = wide_finger();
    let target = f.forward(&f.coupled([0.4, 1.0, 0.8]));
    let all = f.inverse(target, None).unwrap();
    let mut buffer = Vec::new();
    for s in &all {
        let alone = f
            .inverse_on_branch(target, s.branch, None, &mut buffer)
            .unwrap();
        assert_eq!(alone.branch, s.branch);
        assert_eq!(alone.joints, s.joints);
    }
    // On the BH-4 the hyperextended piece cannot reach a strongly curled target.
    let b = bh4_finger();
    let curled = b.forward(&b.coupled([0.0, 2.2, 1.2]));
    let flexed = b.inverse(curled, None).unwrap()[0].branch;
    let hyper = Branch {
        theta3_piece: 0,
        ..flexed
    };
    assert!(b
        .inverse_on_branch(curled, hyper, None, &mut buffer)
        .is_err());
}

#[test]
fn reference_orders_solutions() {
    let f = wide_finger();
    let joints = f.coupled([-0.3, 0.7, -0.6]);
    let target = f.forward(&joints);
    let first = f.inverse(target, Some(&joints)).unwrap()[0];
    for (a, b) in first.joints.iter().zip(&joints) {
        assert!((a - b).abs() < 1e-12);
    }
}

#[test]
fn tip_behind_the_base_axis_uses_negative_p_xy() {
    // Curled towards -x0 with theta1 = 0.1: the tip is at p_x < 0, so arctg(py/px) alone would
    // give theta1 = 0.1 - pi, outside the range; the signed p_xy branch (M = -1) gives 0.1.
    let f = bh4_finger();
    let joints = f.coupled([0.1, 2.4, 0.9]);
    let target = f.forward(&joints);
    assert!(target.x < 0.0);
    let solutions = f.inverse(target, None).unwrap();
    assert_hits(f, target, &solutions);
    assert_eq!(solutions.len(), 1);
    assert_eq!(solutions[0].branch.m, -1);
    assert!((solutions[0].joints[0] - 0.1).abs() < 1e-12);
    assert!((solutions[0].joints[1] - 2.4).abs() < 1e-12);
}

#[test]
fn targets_within_micrometres_of_the_axis() {
    let f = bh4_finger();
    for theta3 in [0.02f64, 0.1, 0.2] {
        // The posture whose tip is on the z0 axis: theta2 = atan2(c, b) in eq. 7's terms.
        let (a2, a3, a4) = (0.054, 0.0384, 0.0267);
        let b = a3 * theta3.sin() + a4 * (theta3 * 5.0 / 3.0).sin();
        let c = a2 + a3 * theta3.cos() + a4 * (theta3 * 5.0 / 3.0).cos();
        let on_axis = f.forward(&f.coupled([0.0, c.atan2(b), theta3]));
        assert!(on_axis.x.abs() < 1e-15 && on_axis.y.abs() < 1e-15);
        for offset in [1e-6, -1e-6, 1e-9, -1e-9, 3e-7] {
            let target = on_axis + DVec3::new(offset, 0.25 * offset, 0.0);
            let solutions = f.inverse(target, None).unwrap();
            assert_hits(f, target, &solutions);
        }
    }
    // Exactly on the axis theta1 is free; the reference's is kept.
    let target = DVec3::new(0.0, 0.0, f.forward(&f.coupled([0.0, 1.5, 0.2])).length());
    let reference = f.coupled([0.2, 2.0, 0.5]);
    let solutions = f.inverse(target, Some(&reference)).unwrap();
    assert_hits(f, target, &solutions);
    assert!((solutions[0].joints[0] - 0.2).abs() < 1e-15);
}

#[test]
fn rounding_off_the_axis_does_not_pick_a_wild_theta1() {
    // The initial pose seen through a palm transform: the tip is on z0 up to 1e-17 m.
    let f = bh4_finger();
    let target = DVec3::new(3.5e-18, -6.0e-18, 0.1191);
    let solutions = f.inverse(target, None).unwrap();
    assert_hits(f, target, &solutions);
    assert_eq!(solutions[0].joints[0], 0.0);
    let reference = f.coupled([0.3, FRAC_PI_2, 0.0]);
    let near = f.inverse(target, Some(&reference)).unwrap();
    assert_eq!(near[0].joints[0], 0.3);
}

#[test]
fn full_extension_and_near_it() {
    let f = bh4_finger();
    let straight = f.forward(&f.initial_joints());
    let solutions = f.inverse(straight, None).unwrap();
    assert_hits(f, straight, &solutions);
    // theta3 is fixed by the tip only to second order here: sqrt(rounding) ~ 1e-8 rad.
    assert!(
        solutions.iter().all(|s| s.joints[2].abs() < 1e-7),
        "{solutions:?}"
    );
    for theta3 in [1e-12, 1e-9, 1e-7, 1e-5, 1e-3, -1e-3, -1e-7] {
        let joints = f.coupled([0.05, 1.8, theta3]);
        let target = f.forward(&joints);
        let solutions = f.inverse(target, Some(&joints)).unwrap();
        assert_hits(f, target, &solutions);
    }
}

#[test]
fn joint_limits_are_honoured_exactly_at_the_ends() {
    let f = bh4_finger();
    for t1 in [-0.47, 0.47] {
        for t3 in [-0.174, 1.709] {
            let joints = f.coupled([t1, 2.0, t3]);
            let target = f.forward(&joints);
            let s = f.inverse(target, Some(&joints)).unwrap();
            assert_hits(f, target, &s);
            assert!((s[0].joints[0] - t1).abs() < 1e-12);
            assert!((s[0].joints[2] - t3).abs() < 1e-9);
        }
    }
}

#[test]
fn out_of_reach_names_the_reach_interval() {
    let f = bh4_finger();
    let (lo, hi) = f.reach_m();
    for target in [
        DVec3::new(0.0, 0.0, hi + 1e-6),
        DVec3::new(0.0, 0.0, 0.2 * lo),
    ] {
        match f.inverse(target, None) {
            Err(Error::PointOutOfReach {
                finger,
                distance_m,
                reach_min_m,
                reach_max_m,
                ..
            }) => {
                assert_eq!(finger, "index");
                assert!((distance_m - target.length()).abs() < 1e-15);
                assert_eq!((reach_min_m, reach_max_m), (lo, hi));
            }
            other => panic!("expected out of reach, got {other:?}"),
        }
    }
    let message = f
        .inverse(DVec3::new(0.5, 0.0, 0.0), None)
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("index") && message.contains("reach"),
        "{message}"
    );
}

#[test]
fn joint_limit_error_names_the_joint() {
    let f = bh4_finger();
    // Abducted by 1 rad: reachable distance, theta1 out of its +-0.47 range.
    let target = f.forward(&f.coupled([1.0, 2.0, 0.5]));
    match f.inverse(target, None) {
        Err(Error::JointLimit {
            joint, value, max, ..
        }) => {
            assert_eq!(joint, "theta1");
            assert!((value - 1.0).abs() < 1e-9);
            assert_eq!(max, 0.47);
        }
        other => panic!("expected a joint-limit error, got {other:?}"),
    }
    // Below the palm plane, bent backwards: theta2 out of range.
    let target = DVec3::new(0.05, 0.0, -0.05);
    let err = f.inverse(target, None).unwrap_err();
    assert!(matches!(err, Error::JointLimit { .. }), "{err:?}");
}

#[test]
fn non_finite_and_huge_inputs_are_errors() {
    let f = bh4_finger();
    let err = f.inverse(DVec3::new(f64::NAN, 0.0, 0.1), None).unwrap_err();
    assert!(matches!(err, Error::NonFinite { ref what, .. } if what == "point.x"));
    let err = f.inverse(DVec3::new(1e300, 1e300, 0.0), None).unwrap_err();
    assert!(matches!(err, Error::PointOutOfReach { .. }), "{err:?}");
    let err = f
        .increment(&f.initial_joints(), DVec3::new(0.0, f64::INFINITY, 0.0))
        .unwrap_err();
    assert!(matches!(err, Error::NonFinite { .. }));
}

#[test]
fn invalid_geometry_is_rejected_with_the_field() {
    let mut g = bh4_finger().geometry().clone();
    g.link_lengths_m[1] = -0.01;
    let err = Finger::new("bad", g).unwrap_err().to_string();
    assert!(
        err.contains("link_lengths_m") && err.contains("a3"),
        "{err}"
    );
    let mut g = bh4_finger().geometry().clone();
    g.coupling = f64::NAN;
    assert!(Finger::new("bad", g)
        .unwrap_err()
        .to_string()
        .contains("coupling"));
    let mut g = bh4_finger().geometry().clone();
    g.joint_ranges_rad[1] = JointRange { min: 2.0, max: 1.0 };
    assert!(Finger::new("bad", g)
        .unwrap_err()
        .to_string()
        .contains("empty"));
}

#[test]
fn jacobian_is_singular_at_full_extension() {
    let f = bh4_finger();
    let err = f
        .increment(&f.initial_joints(), DVec3::new(1e-4, 0.0, 0.0))
        .unwrap_err();
    assert!(matches!(err, Error::NearSingular { .. }), "{err:?}");
}

fn central_difference(f: &Finger, actuated: [f64; 3]) -> DMat3 {
    let h = 1e-6;
    let column = |j: usize| {
        let mut plus = actuated;
        let mut minus = actuated;
        plus[j] += h;
        minus[j] -= h;
        (f.forward(&f.coupled(plus)) - f.forward(&f.coupled(minus))) / (2.0 * h)
    };
    DMat3::from_cols(column(0), column(1), column(2))
}

fn joint_strategy() -> impl Strategy<Value = [f64; 3]> {
    (-0.47f64..=0.47, 1.3748f64..=3.1808, -0.174f64..=1.709).prop_map(|(a, b, c)| [a, b, c])
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn ik_of_fk_recovers_the_joints(actuated in joint_strategy()) {
        let f = bh4_finger();
        let joints = f.coupled(actuated);
        let target = f.forward(&joints);
        let solutions = f.inverse(target, Some(&joints)).unwrap();
        assert_hits(f, target, &solutions);
        // theta3 is determined only to second order by the tip at full extension (the Jacobian
        // is singular there), so joint recovery to 1e-9 rad holds from |theta3| >= 1e-4 on; the
        // tip is hit to 1e-12 m everywhere (assert_hits).
        if actuated[2].abs() >= 1e-4 {
            for (a, b) in solutions[0].joints.iter().zip(&joints) {
                prop_assert!((a - b).abs() < 1e-9, "{:?} vs {:?}", solutions[0].joints, joints);
            }
        }
    }

    #[test]
    fn every_solution_of_a_wide_finger_hits(t1 in -PI..PI, t2 in -PI..PI, t3 in -1.5f64..1.5) {
        let f = wide_finger();
        let joints = f.coupled([t1, t2, t3]);
        let target = f.forward(&joints);
        let solutions = f.inverse(target, None).unwrap();
        assert_hits(f, target, &solutions);
        prop_assert!(solutions.iter().any(|s| s.joints.iter().zip(&joints).all(|(a, b)| (a - b).abs() < 1e-6)));
    }

    #[test]
    fn near_the_reach_boundary(t1 in -0.47f64..0.47, t2 in 1.3748f64..3.1808, t3 in prop_oneof![0.0f64..1e-6, 1.709f64 - 1e-6..=1.709]) {
        let f = bh4_finger();
        let joints = f.coupled([t1, t2, t3]);
        let target = f.forward(&joints);
        let solutions = f.inverse(target, Some(&joints)).unwrap();
        assert_hits(f, target, &solutions);
    }

    #[test]
    fn points_beyond_reach_are_refused(direction in prop::array::uniform3(-1.0f64..1.0), extra in 1e-9f64..1.0) {
        let f = bh4_finger();
        let d = DVec3::from_array(direction);
        prop_assume!(d.length() > 1e-3);
        let target = d.normalize() * (f.reach_m().1 + extra);
        let is_out_of_reach = matches!(f.inverse(target, None), Err(Error::PointOutOfReach { .. }));
        prop_assert!(is_out_of_reach);
    }

    #[test]
    fn jacobian_matches_central_differences(actuated in joint_strategy()) {
        let f = bh4_finger();
        let analytic = f.jacobian(&f.coupled(actuated));
        let numeric = central_difference(f, actuated);
        let difference = (analytic - numeric).to_cols_array();
        prop_assert!(difference.iter().all(|d| d.abs() < 1e-9), "{analytic} vs {numeric}");
    }

    /// d(link-4 direction)/d theta_j = omega_j x direction, from central differences of FK.
    #[test]
    fn angular_jacobian_turns_link_4_as_fk_does(actuated in joint_strategy()) {
        let f = bh4_finger();
        let direction = |a: [f64; 3]| {
            let p = f.joint_points(&f.coupled(a));
            (p[3] - p[2]).normalize()
        };
        let w = f.angular_jacobian(&f.coupled(actuated));
        let d = direction(actuated);
        let h = 1e-6;
        for j in 0..3 {
            let (mut plus, mut minus) = (actuated, actuated);
            plus[j] += h;
            minus[j] -= h;
            let numeric = (direction(plus) - direction(minus)) / (2.0 * h);
            let analytic = w.col(j).cross(d);
            prop_assert!((numeric - analytic).length() < 1e-8, "joint {j}: {numeric} vs {analytic}");
        }
    }

    #[test]
    fn increment_agrees_with_exact_ik(actuated in joint_strategy(), step in prop::array::uniform3(-1.0f64..1.0)) {
        let f = bh4_finger();
        let joints = f.coupled(actuated);
        prop_assume!(f.jacobian_rcond(&joints) > 5e-2);
        let step = DVec3::from_array(step) * 1e-7;
        let tip = f.forward(&joints);
        let Ok(exact) = f.inverse(tip + step, Some(&joints)) else { return Ok(()); };
        let delta = f.increment(&joints, step).unwrap();
        // At a joint limit the step can leave the range: the nearest in-range exact solution is
        // then another posture (another branch), not the increment's.
        let stepped = f.coupled(std::array::from_fn(|j| actuated[j] + delta[j]));
        prop_assume!(f.within_ranges(&stepped));
        for j in 0..3 {
            let exact_delta = exact[0].joints[j] - joints[j];
            // First-order agreement: the step is 1e-7 m, second-order terms stay below 1e-9 rad.
            // Agreement to first order: second-order terms grow near the singular extended pose.
            let scale = delta.iter().fold(0.0f64, |m, d| m.max(d.abs()));
            prop_assert!((exact_delta - delta[j]).abs() <= 1e-3 * scale + 1e-13, "joint {j}: {exact_delta} vs {}", delta[j]);
        }
    }

    #[test]
    fn arbitrary_floats_never_panic(x in any::<f64>(), y in any::<f64>(), z in any::<f64>()) {
        let f = bh4_finger();
        let _ = f.forward(&[x, y, z, x]);
        match f.inverse(DVec3::new(x, y, z), Some(&[y, z, x, y])) {
            Ok(solutions) => assert_hits(f, DVec3::new(x, y, z), &solutions),
            Err(Error::NonFinite { .. } | Error::PointOutOfReach { .. } | Error::JointLimit { .. }) => {}
            Err(other) => prop_assert!(false, "unexpected error {other:?}"),
        }
        let _ = f.increment(&[x, y, z, x], DVec3::new(z, y, x));
        let _ = f.jacobian_rcond(&[x, y, z, x]);
    }

    #[test]
    fn special_floats_never_panic(x in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(-f64::INFINITY), Just(1e300), Just(-1e300), Just(f64::MIN_POSITIVE / 4.0), Just(0.0), Just(-0.0)], y in -0.2f64..0.2) {
        let f = bh4_finger();
        for target in [DVec3::new(x, y, 0.1), DVec3::new(y, x, 0.1), DVec3::new(0.01, y, x)] {
            if let Ok(solutions) = f.inverse(target, None) {
                assert_hits(f, target, &solutions);
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]

    /// Each link's frame starts at its joint point with `x` along the link, the flexion links
    /// share `y` (against the flexion axis), and turning a flexion joint turns the links after
    /// it about `-y` through the joint: the derivative of a point fixed in link 4 by `theta3`
    /// is `-y x (p - O2)`.
    #[test]
    fn link_frames_follow_the_links(actuated in joint_strategy()) {
        let f = bh4_finger();
        let q = f.coupled(actuated);
        let (frames, points) = (f.link_frames(&q), f.joint_points(&q));
        let lengths = f.geometry().link_lengths_m;
        for k in 1..4 {
            prop_assert!((frames[k].translation - points[k - 1]).length() < 1e-15);
            let end = frames[k].transform_point(DVec3::X * lengths[k - 1]);
            prop_assert!((end - points[k]).length() < 1e-15);
            prop_assert!((frames[k].rotation * DVec3::Y - frames[1].rotation * DVec3::Y).length() < 1e-15);
        }
        prop_assert!((frames[0].rotation * DVec3::Z - DVec3::Z).length() < 1e-15);
        let fixed = DVec3::new(0.004, -0.003, 0.002);
        let h = 1e-6;
        let (mut up, mut down) = (q, q);
        up[2] += h;
        down[2] -= h;
        let derivative = (f.link_frames(&up)[3].transform_point(fixed)
            - f.link_frames(&down)[3].transform_point(fixed))
            / (2.0 * h);
        let axis = -(frames[1].rotation * DVec3::Y);
        let expected = axis.cross(frames[3].transform_point(fixed) - points[1]);
        prop_assert!((derivative - expected).length() < 1e-8, "{derivative} {expected}");
    }
}
