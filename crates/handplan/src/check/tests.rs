use super::scene::segment_box_distance;
use super::*;
use crate::planner::plan;
use crate::task::{Task, BALL_TASK_TOML};
use proptest::prelude::*;
use std::sync::LazyLock;

static HAND: LazyLock<Hand> = LazyLock::new(Hand::bh4);

fn demo_plan(rate_hz: f64) -> Plan {
    let mut task = Task::ball();
    task.timing.rate_hz = rate_hz;
    plan(&task, &HAND).unwrap()
}

/// Closest distance of two segments, by the textbook clamped projection (independent of parry).
fn segment_distance(p1: DVec3, q1: DVec3, p2: DVec3, q2: DVec3) -> f64 {
    let (d1, d2, r) = (q1 - p1, q2 - p2, p1 - p2);
    let (a, e, f) = (d1.dot(d1), d2.dot(d2), d2.dot(r));
    let c = d1.dot(r);
    let b = d1.dot(d2);
    if e <= 1e-18 {
        // The second segment is a point.
        let s = (-c / a).clamp(0.0, 1.0);
        return ((p1 + d1 * s) - p2).length();
    }
    let denom = a * e - b * b;
    let mut s = if denom > 1e-18 {
        ((b * f - c * e) / denom).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let mut t = (b * s + f) / e;
    if t < 0.0 {
        t = 0.0;
        s = (-c / a).clamp(0.0, 1.0);
    } else if t > 1.0 {
        t = 1.0;
        s = ((b - c) / a).clamp(0.0, 1.0);
    }
    ((p1 + d1 * s) - (p2 + d2 * t)).length()
}

/// The body's axis segment (a ball is a zero-length segment) and radius, at a sample.
fn axis_of(name: &str, sample: &Sample, plan: &Plan) -> Option<(DVec3, DVec3, f64)> {
    if name == "object" {
        let Object::Sphere { radius_m, .. } = plan.object else {
            panic!("a ball")
        };
        let p = &sample.object_pose;
        let centre = DVec3::new(p[0][3], p[1][3], p[2][3]);
        return Some((centre, centre, radius_m));
    }
    let (finger, part) = name.split_once('.')?;
    let i = HAND.finger_index(finger).ok()?;
    let m = &HAND.fingers[i];
    let g = m.finger.geometry();
    let points = m
        .finger
        .joint_points(&sample.fingers[i].joints_rad)
        .map(|p| m.palm_from_base * p);
    match part {
        "tip" => Some((points[3], points[3], g.tip_radius_m)),
        link => {
            let k: usize = link.strip_prefix("link")?.parse::<usize>().ok()? - 2;
            Some((points[k], points[k + 1], g.link_radii_m[k]))
        }
    }
}

#[test]
fn the_demo_is_clean_and_its_clearances_agree_with_segment_geometry() {
    let plan = demo_plan(1000.0);
    let report = check_plan(&plan, &HAND, &CheckOptions::default());
    assert!(report.clean, "{:?}", report.interference);
    assert!(report.min_clearance_m > 1e-3, "{}", report.min_clearance_m);
    assert!(
        report.max_contact_depth_m < 1e-9,
        "{}",
        report.max_contact_depth_m
    );
    let mut checked = 0;
    for pair in &report.pairs {
        // A minimum found inside a refined interval is not at a sample: compare those at samples.
        let Some(sample) = plan.samples.iter().find(|s| (s.t - pair.t).abs() < 1e-9) else {
            continue;
        };
        let (Some((p1, q1, r1)), Some((p2, q2, r2))) = (
            axis_of(&pair.a, sample, &plan),
            axis_of(&pair.b, sample, &plan),
        ) else {
            continue;
        };
        let independent = segment_distance(p1, q1, p2, q2) - r1 - r2;
        assert!(
            (independent - pair.min_distance_m).abs() < 1e-9,
            "{pair:?}: {independent}"
        );
        checked += 1;
    }
    assert!(checked >= 3, "too few pairs to compare ({checked})");
}

#[test]
fn coarse_sampling_is_refined_to_the_same_answer() {
    let fine = check_plan(&demo_plan(1000.0), &HAND, &CheckOptions::default());
    let coarse = check_plan(&demo_plan(20.0), &HAND, &CheckOptions::default());
    assert!(coarse.refinements > 0);
    assert!(coarse.clean);
    // The coarse check may not find a smaller minimum than the true one by more than the
    // resolution, and it finds the same closest pair to within it.
    assert!(
        (coarse.min_clearance_m - fine.min_clearance_m).abs() < 2e-4,
        "{} vs {}",
        coarse.min_clearance_m,
        fine.min_clearance_m
    );
}

#[test]
fn tangent_shapes_touch_without_interfering() {
    let a = Geometry::Ball(DVec3::ZERO, 0.01);
    let b = Geometry::Ball(DVec3::new(0.02, 0.0, 0.0), 0.01);
    let d = signed_distance(&a, &b, 1e-3).unwrap();
    assert!(d.abs() < 1e-15);
    let options = CheckOptions::default();
    assert!(d >= -options.tolerance_m);
    let c = Geometry::Capsule(
        DVec3::new(0.0, -0.05, 0.0),
        DVec3::new(0.0, 0.05, 0.0),
        0.005,
    );
    let e = Geometry::Box(DVec3::new(0.015, 0.0, 0.0), DVec3::splat(0.01));
    assert!(signed_distance(&c, &e, 1e-3).unwrap().abs() < 1e-12);
    let overlap = Geometry::Ball(DVec3::new(0.019, 0.0, 0.0), 0.01);
    assert!((signed_distance(&a, &overlap, 1e-3).unwrap() + 0.001).abs() < 1e-12);
}

#[test]
fn a_ball_through_the_palm_interferes_with_pair_time_and_depth() {
    let task = Task::from_toml_str(
        &BALL_TASK_TOML.replace("[0.0, 0.0, 0.115]", "[0.0, 0.0, 0.03]"),
        "t",
    )
    .unwrap();
    // Plan kinematically (the synthesis may still find a grasp), then check.
    if let Ok(plan) = crate::planner::plan_with(
        &task,
        &HAND,
        &crate::planner::PlanOptions {
            check: None,
            ..Default::default()
        },
    ) {
        let report = check_plan(&plan, &HAND, &CheckOptions::default());
        assert!(!report.clean);
        assert!(report
            .interference
            .iter()
            .all(|e| e.depth_m > 0.0 && e.t >= e.first_t));
    }
}

/// parry's answer for two capsules or balls, for the closed form to be held against.
fn parry_distance(a: &Geometry, b: &Geometry) -> Option<f64> {
    use parry3d_f64::query;
    use parry3d_f64::shape::{Ball, Capsule};
    let shape = |g: &Geometry| -> (glamx::DPose3, Box<dyn parry3d_f64::shape::Shape>) {
        match *g {
            Geometry::Capsule(p, q, r) => {
                (glamx::DPose3::IDENTITY, Box::new(Capsule::new(p, q, r)))
            }
            Geometry::Ball(c, r) => (glamx::DPose3::from_translation(c), Box::new(Ball::new(r))),
            _ => unreachable!("capsules and balls only"),
        }
    };
    let ((pa, sa), (pb, sb)) = (shape(a), shape(b));
    query::contact(&pa, sa.as_ref(), &pb, sb.as_ref(), 1.0)
        .ok()
        .flatten()
        .map(|c| c.dist)
}

fn core_shape() -> impl Strategy<Value = Geometry> {
    let point = || {
        (-0.05..0.05f64, -0.05..0.05f64, -0.05..0.05f64).prop_map(|(x, y, z)| DVec3::new(x, y, z))
    };
    (point(), point(), 0.001..0.015f64, 0u8..4).prop_map(|(p, q, r, kind)| match kind {
        0 => Geometry::Ball(p, r),
        // A capsule whose core is nearly a point, and parallel ones, as well as any.
        1 => Geometry::Capsule(p, p + (q - p) * 1e-7, r),
        _ => Geometry::Capsule(p, q, r),
    })
}

proptest! {
    /// The closed form of capsule and ball distances is parry's GJK/EPA answer (separated,
    /// touching and overlapping alike), and the distance of parallel cores is exact too.
    #[test]
    fn capsule_and_ball_distances_are_parrys(a in core_shape(), b in core_shape(), shift in -0.03..0.03f64) {
        let ours = signed_distance(&a, &b, 1.0).unwrap();
        // parry's GJK stops at its own tolerance (up to a few 1e-5 m here).
        let theirs = parry_distance(&a, &b).unwrap();
        prop_assert!((ours - theirs).abs() < 1e-4, "{a:?} {b:?}: {ours} vs {theirs}");
        // Exact: a ternary search of the convex distance along one core, the nearest point of
        // the other in closed form.
        let core = |g: &Geometry| match *g {
            Geometry::Capsule(p, q, r) => (p, q, r),
            Geometry::Ball(c, r) => (c, c, r),
            _ => unreachable!(),
        };
        let ((p1, q1, r1), (p2, q2, r2)) = (core(&a), core(&b));
        let to_second = |x: DVec3| {
            let d = q2 - p2;
            let t = if d.length_squared() > 0.0 { ((x - p2).dot(d) / d.length_squared()).clamp(0.0, 1.0) } else { 0.0 };
            (x - (p2 + d * t)).length()
        };
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        for _ in 0..200 {
            let (m1, m2) = (lo + (hi - lo) / 3.0, hi - (hi - lo) / 3.0);
            if to_second(p1.lerp(q1, m1)) <= to_second(p1.lerp(q1, m2)) { hi = m2 } else { lo = m1 }
        }
        let exact = to_second(p1.lerp(q1, 0.5 * (lo + hi))) - r1 - r2;
        prop_assert!((ours - exact).abs() < 1e-12, "{a:?} {b:?}: {ours} vs {exact}");
        // Parallel: the same capsule moved across its axis.
        if let Geometry::Capsule(p, q, r) = a {
            let across = (q - p).normalize_or(DVec3::X).any_orthonormal_vector() * shift;
            let moved = Geometry::Capsule(p + across, q + across, r);
            let d = signed_distance(&a, &moved, 1.0).unwrap();
            prop_assert!((d - (shift.abs() - 2.0 * r)).abs() < 1e-9, "{d} {shift}");
        }
    }
}

proptest! {
    /// A capsule or ball and a box: the core's distance in closed form is a ternary search's
    /// (exactly), and the signed distance parry's (to its GJK tolerance) where they are apart;
    /// where the core reaches into the box the closed form says 0 and parry's depth is used.
    #[test]
    fn capsule_and_box_distances_are_parrys(a in core_shape(), cx in -0.03..0.03f64, hx in 0.002..0.04f64, hy in 0.002..0.04f64, hz in 0.002..0.04f64) {
        let centre = DVec3::new(cx, -cx / 2.0, 0.01);
        let half = DVec3::new(hx, hy, hz);
        let (p, q, r) = match a {
            Geometry::Capsule(p, q, r) => (p, q, r),
            Geometry::Ball(c, r) => (c, c, r),
            _ => unreachable!(),
        };
        let core = segment_box_distance(p - centre, q - centre, half);
        let point_box = |x: DVec3| ((x - centre).abs() - half).max(DVec3::ZERO).length();
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        for _ in 0..200 {
            let (m1, m2) = (lo + (hi - lo) / 3.0, hi - (hi - lo) / 3.0);
            if point_box(p.lerp(q, m1)) <= point_box(p.lerp(q, m2)) { hi = m2 } else { lo = m1 }
        }
        let exact = point_box(p.lerp(q, 0.5 * (lo + hi)));
        prop_assert!((core - exact).abs() < 1e-12, "{core} vs {exact}");
        let ours = signed_distance(&a, &Geometry::Box(centre, half), 1.0).unwrap();
        let boxed = Geometry::Box(centre, half);
        let theirs = boxed.with_shape(|pb, sb| {
            let (pa, sa): (glamx::DPose3, Box<dyn parry3d_f64::shape::Shape>) = match a {
                Geometry::Capsule(p, q, r) => (glamx::DPose3::IDENTITY, Box::new(parry3d_f64::shape::Capsule::new(p, q, r))),
                Geometry::Ball(c, r) => (glamx::DPose3::from_translation(c), Box::new(parry3d_f64::shape::Ball::new(r))),
                _ => unreachable!(),
            };
            parry3d_f64::query::contact(&pa, sa.as_ref(), pb, sb, 1.0).ok().flatten().map(|c| c.dist)
        }).unwrap();
        // Separated, or the core inside (parry's depth is then ours). A shallow overlap is
        // `core - r` exactly (the core's distance is 1-Lipschitz in a translation), where
        // parry's EPA can be off on a core lying along a face.
        if core == 0.0 || core > r {
            prop_assert!((ours - theirs).abs() < 1e-4, "{a:?}: {ours} vs {theirs}");
        }
        if core > 0.0 {
            prop_assert!((ours - (core - r)).abs() < 1e-15);
        }
    }
}

/// The BH-4 with `shapes` as model shapes on finger `finger`.
fn hand_with_shapes(finger: usize, shapes: Vec<crate::hand::LinkShape>) -> Hand {
    let mut model = HAND.to_model();
    model.fingers[finger].link_shapes = shapes;
    Hand::from_model(&model, "with shapes").unwrap()
}

/// A capsule along link `k` (2, 3, 4) of the BH-4's finger, from one joint point to the next,
/// as a model shape.
fn link_capsule(k: usize) -> crate::hand::LinkShape {
    let g = HAND.fingers[1].finger.geometry();
    let length = g.link_lengths_m[k - 2];
    let pose = glamx::DPose3::from_parts(
        DVec3::new(length / 2.0, 0.0, 0.0),
        glam::DQuat::from_rotation_y(std::f64::consts::FRAC_PI_2),
    );
    crate::hand::LinkShape {
        link: k,
        shape: crate::hand::ShapeModel::Capsule {
            radius_m: g.link_radii_m[k - 2],
            half_length_m: length / 2.0,
        },
        link_from_shape: crate::hand::pose_to_row_major(&pose),
    }
}

#[test]
fn model_shapes_replace_the_capsules_of_their_links() {
    let plan = demo_plan(500.0);
    let options = CheckOptions::default();
    let capsules = check_plan(&plan, &HAND, &options);
    // The index's own capsules given as model shapes: the same clearances, pair by pair.
    let same = hand_with_shapes(1, (2..=4).map(link_capsule).collect());
    let shaped = check_plan(&plan, &same, &options);
    assert!(shaped.clean);
    let renamed = |name: &str| {
        name.replace("index.link2#1", "index.link2")
            .replace("index.link3#1", "index.link3")
            .replace("index.link4#1", "index.link4")
    };
    assert_eq!(capsules.pairs.len(), shaped.pairs.len());
    let mut compared = 0;
    for pair in &shaped.pairs {
        let (a, b) = (renamed(&pair.a), renamed(&pair.b));
        let twin = capsules
            .pairs
            .iter()
            .find(|p| (p.a == a && p.b == b) || (p.a == b && p.b == a))
            .unwrap_or_else(|| panic!("no pair {a} - {b}"));
        assert!(
            (twin.min_distance_m - pair.min_distance_m).abs() < 1e-9,
            "{a} - {b}: {} vs {}",
            twin.min_distance_m,
            pair.min_distance_m
        );
        compared += usize::from(a.starts_with("index.link") || b.starts_with("index.link"));
    }
    // (The report keeps the pairs that come within its watch range: two of the index's.)
    assert!(compared >= 2, "{compared}");
    // A plate across the index's distal link, 2 cm to either side in the finger's plane: it
    // reaches into the ball the semi-ball holds, which the link's capsule does not.
    let a4 = HAND.fingers[1].finger.geometry().link_lengths_m[2];
    let plate = crate::hand::LinkShape {
        link: 4,
        shape: crate::hand::ShapeModel::Box {
            half_extents_m: [a4 / 2.0, 0.004, 0.02],
        },
        link_from_shape: crate::hand::pose_to_row_major(&glamx::DPose3::from_translation(
            DVec3::new(a4 / 2.0, 0.0, 0.0),
        )),
    };
    let wide = hand_with_shapes(1, vec![plate]);
    let report = check_plan(&plan, &wide, &options);
    assert!(!report.clean);
    assert!(
        report.interference.iter().any(|e| {
            let pair = format!("{} {}", e.a, e.b);
            pair.contains("index.link4#1") && pair.contains("object")
        }),
        "{:?}",
        report.interference
    );
}

#[test]
fn bad_model_shapes_are_refused_naming_the_field() {
    let mut model = HAND.to_model();
    let mut shape = link_capsule(3);
    shape.link = 5;
    model.fingers[0].link_shapes = vec![shape.clone()];
    let e = Hand::from_model(&model, "bad").unwrap_err().to_string();
    assert!(e.contains("fingers[0].link_shapes[0].link"), "{e}");
    shape.link = 3;
    shape.shape = crate::hand::ShapeModel::Sphere { radius_m: -0.01 };
    model.fingers[0].link_shapes = vec![shape.clone()];
    let e = Hand::from_model(&model, "bad").unwrap_err().to_string();
    assert!(
        e.contains("link_shapes[0].shape") && e.contains("-0.01"),
        "{e}"
    );
    shape.shape = crate::hand::ShapeModel::Sphere { radius_m: 0.01 };
    shape.link_from_shape[0][0] = 2.0;
    model.fingers[0].link_shapes = vec![shape];
    let e = Hand::from_model(&model, "bad").unwrap_err().to_string();
    assert!(e.contains("link_from_shape") && e.contains("rigid"), "{e}");
}

#[test]
fn a_plan_keeps_its_hands_model_shapes() {
    let shaped = hand_with_shapes(1, (2..=4).map(link_capsule).collect());
    let mut plan = demo_plan(200.0);
    plan.hand = shaped.to_model();
    let text = serde_json::to_string(&plan).unwrap();
    let back: Plan = serde_json::from_str(&text).unwrap();
    assert_eq!(back.hand, plan.hand);
    assert_eq!(back.hand.fingers[1].link_shapes.len(), 3);
    // A hand without shapes writes none (plan files of the built-in hand are as before).
    let plain = serde_json::to_string(&HAND.to_model()).unwrap();
    assert!(!plain.contains("link_shapes"));
}
