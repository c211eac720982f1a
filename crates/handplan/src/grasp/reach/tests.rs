use std::collections::BTreeMap;
use std::sync::LazyLock;

use super::*;
use crate::plan::Plan;
use crate::planner::plan;
use crate::task::Task;

static HAND: LazyLock<Hand> = LazyLock::new(Hand::bh4);

fn demo() -> &'static (Plan, Grasped) {
    static DEMO: LazyLock<(Plan, Grasped)> = LazyLock::new(|| {
        let plan = plan(&Task::ball(), &HAND).unwrap();
        let grasped = Grasped::at_start_of(&plan).unwrap();
        (plan, grasped)
    });
    &DEMO
}

#[test]
fn the_sphere_lattice_is_even() {
    let points = fibonacci_sphere(200);
    assert!(points.iter().all(|p| (p.length() - 1.0).abs() < 1e-12));
    // Every direction (and its opposite) has a lattice point within 12 deg.
    for probe in fibonacci_sphere(997) {
        let nearest = points.iter().map(|p| p.dot(probe)).fold(-1.0, f64::max);
        assert!(nearest > 12f64.to_radians().cos(), "{probe}");
    }
}

/// The reported angle rolls; a resolution beyond it does not, for the reason given.
#[test]
fn the_reach_is_the_largest_angle_that_rolls() {
    let (plan, grasped) = demo();
    let options = ReachOptions::default();
    for axis in fibonacci_sphere(12) {
        let reach = rotation_reach(&HAND, &plan.object, grasped, axis, &options);
        if reach.stop == ReachStop::SearchLimit {
            continue;
        }
        let one = ReachOptions {
            step_deg: reach.max_angle_deg,
            max_angle_deg: reach.max_angle_deg,
            ..options
        };
        let at = rotation_reach(&HAND, &plan.object, grasped, axis, &one);
        assert_eq!(at.stop, ReachStop::SearchLimit, "{axis}: {at:?}");
        let beyond = ReachOptions {
            step_deg: reach.max_angle_deg + options.resolution_deg,
            resolution_deg: 1e9,
            ..options
        };
        let past = rotation_reach(&HAND, &plan.object, grasped, axis, &beyond);
        assert_eq!(past.max_angle_deg, 0.0, "{axis}: {past:?}");
        assert_eq!(past.stop.kind(), reach.stop.kind(), "{axis}");
    }
}

/// The planner's operate agrees: with the demo's grasp, the reported rotation plans, one a
/// little beyond does not, and the error names the same stop.
#[test]
fn the_planner_plans_the_reach_and_refuses_beyond_it() {
    let (plan, grasped) = demo();
    let mut kinematic = Task::ball();
    kinematic.operation.translation_m = [0.0; 3];
    // The demo's grasp, as the planner took it (the re-planner would try others).
    let used = vec![true; 4];
    let azimuths = crate::grasp::azimuths(&HAND, plan.object.center(), &kinematic.grasp).unwrap();
    let mut spec = kinematic.grasp.clone();
    spec.finger_azimuths_rad = Some(azimuths);
    let targets = crate::grasp::candidates(&HAND, &plan.object, &spec, &used)
        .unwrap()
        .into_iter()
        .find(|t| (t.elevation_rad - plan.grasp.plane_elevation_rad).abs() < 1e-12)
        .unwrap();
    for axis in [DVec3::X, DVec3::new(0.3, -0.5, 0.8).normalize(), DVec3::Z] {
        let reach = rotation_reach(&HAND, &plan.object, grasped, axis, &ReachOptions::default());
        let with_angle = |deg: f64| {
            let mut task = kinematic.clone();
            let q = DQuat::from_axis_angle(axis, deg.to_radians());
            let (z, y, x) = q.to_euler(glam::EulerRot::ZYX);
            // Trans(d) Rot(z) Rot(y) Rot(x): the Euler angles of R = Rz Ry Rx.
            task.operation.rotation_xyz_rad = [x, y, z];
            crate::planner::sample_plan(&task, &HAND, &targets).map(|_| ())
        };
        if let Err(e) = with_angle(reach.max_angle_deg - 0.1) {
            panic!("{axis}: {e}");
        }
        let past = match with_angle(reach.max_angle_deg + 0.3) {
            Ok(()) => panic!("{axis}: {:.2} deg plans", reach.max_angle_deg + 0.3),
            Err(e) => e.to_string(),
        };
        let expected = match &reach.stop {
            ReachStop::Finger { stop, .. } => match stop {
                RollStop::JointLimit { .. } => "past the end of its range",
                RollStop::FullExtension { .. } => "full extension",
                RollStop::TipOverAxis { .. } => "abduction axis",
                RollStop::Rim { .. } => "rim",
                RollStop::ContactLost { .. } => "cannot follow",
            },
            other => panic!("{axis}: stopped by {other}"),
        };
        assert!(
            past.contains(expected),
            "{axis}: {past} (reach: {})",
            reach.stop
        );
    }
}

/// Every kind of stop a grasp of the BH-4 meets shows in a reach map: the demo's grasp (115 mm
/// over the palm, fingers nearly straight) stops at full extension on every axis; a grasp nearer
/// the palm, fingers curled, stops at the rims of the semi-balls and at joint limits; a contact
/// tolerance stricter than the grasp's own touch stops at once by interference.
#[test]
fn the_reach_map_names_what_stops_each_axis() {
    let kinds_of = |object: &Object, grasped: &Grasped, options: &ReachOptions| {
        let mut kinds: BTreeMap<&'static str, usize> = BTreeMap::new();
        for axis in fibonacci_sphere(200) {
            let reach = rotation_reach(&HAND, object, grasped, axis, options);
            *kinds.entry(reach.stop.kind()).or_default() += 1;
        }
        kinds
    };
    let (plan, grasped) = demo();
    let demo_kinds = kinds_of(&plan.object, grasped, &ReachOptions::default());
    assert_eq!(
        demo_kinds.get("full_extension"),
        Some(&200),
        "{demo_kinds:?}"
    );

    let mut near = Task::ball();
    near.object = Object::Sphere {
        radius_m: 0.045,
        center_m: [0.0, 0.0, 0.08],
    };
    near.operation.base_point_m = [0.0, 0.0, 0.08];
    near.operation.rotation_xyz_rad = [0.0; 3];
    near.operation.translation_m = [0.0; 3];
    let near_plan = crate::planner::plan(&near, &HAND).unwrap();
    let near_grasped = Grasped::at_start_of(&near_plan).unwrap();
    let near_kinds = kinds_of(&near_plan.object, &near_grasped, &ReachOptions::default());
    assert!(
        near_kinds.contains_key("rim") && near_kinds.contains_key("joint_limit"),
        "{near_kinds:?}"
    );

    let strict = ReachOptions {
        check: Some(CheckOptions {
            contact_depth_m: -1e-3,
            ..CheckOptions::default()
        }),
        ..ReachOptions::default()
    };
    let reach = rotation_reach(&HAND, &plan.object, grasped, DVec3::Z, &strict);
    assert_eq!(reach.stop.kind(), "interference", "{reach:?}");
    assert_eq!(reach.max_angle_deg, 0.0);
}

/// A search limit below the reach is reported as such; translations have a reach too.
#[test]
fn search_limits_and_translations() {
    let (plan, grasped) = demo();
    let short = ReachOptions {
        max_angle_deg: 2.0,
        ..ReachOptions::default()
    };
    let reach = rotation_reach(&HAND, &plan.object, grasped, DVec3::Z, &short);
    assert_eq!(
        (reach.max_angle_deg, reach.stop),
        (2.0, ReachStop::SearchLimit)
    );
    let away = translation_reach(
        &HAND,
        &plan.object,
        grasped,
        DVec3::Z,
        &ReachOptions::default(),
    );
    assert!(
        away.max_translation_m > 1e-3 && away.max_translation_m < 0.05,
        "{away:?}"
    );
    assert_ne!(away.stop, ReachStop::SearchLimit);
}
