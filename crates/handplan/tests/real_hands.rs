//! The numerical IK of `handplan::tree` on the fingers of real hands nobody here wrote (in
//! `examples/hands`): the Menagerie's Shadow hand and the LEAP hand (MJCF) and the
//! Wonik Allegro hand (URDF). Issue 13's bar: at least 99.9 % of targets made by forward
//! kinematics of random postures are reached, to under 1e-9 m, within the joint ranges, each
//! finger's chain starting at its palm (the Shadow hand's wrist stays as given).
//!
//! Run: `cargo test -p handplan --test real_hands -- --ignored` (the hands are in `examples/hands`).

mod common {
    pub mod real_hands;
}

use common::real_hands::real_hand;
use handplan::glam::DVec3;
use handplan::tree::ik::TreeIkOptions;
use handplan::tree::mjcf::from_mjcf_str;
use handplan::tree::urdf::from_urdf_str;
use handplan::tree::KinematicTree;

fn next_unit(seed: &mut u64) -> f64 {
    *seed ^= *seed << 13;
    *seed ^= *seed >> 7;
    *seed ^= *seed << 17;
    (*seed >> 11) as f64 / (1u64 << 53) as f64
}

/// Of `trials` targets made by forward kinematics of random postures of the finger from `palm`
/// to the point `tip_point` of body `tip`, how many the IK reaches (starting from the middle
/// of the ranges); panics on a solution off its target or out of its ranges.
fn reached(tree: &KinematicTree, palm: &str, tip: &str, tip_point: DVec3, trials: usize) -> usize {
    let palm = tree.body(palm).unwrap_or_else(|| panic!("no body {palm}"));
    let tip = tree.body(tip).unwrap_or_else(|| panic!("no body {tip}"));
    let wrist: Vec<usize> = tree.chain_of(palm);
    let finger: Vec<usize> = tree
        .chain_of(tip)
        .into_iter()
        .filter(|j| !wrist.contains(j))
        .collect();
    assert!(finger.len() >= 3, "{finger:?}");
    let centre: Vec<f64> = tree
        .joints
        .iter()
        .map(|j| j.range_rad.map_or(0.0, |r| 0.5 * (r.min + r.max)))
        .collect();
    let options = TreeIkOptions {
        root_body: Some(palm),
        ..TreeIkOptions::default()
    };
    let mut seed = 0x5eed ^ tip as u64;
    let mut solved = 0;
    for _ in 0..trials {
        let mut q = centre.clone();
        for &j in wrist.iter().chain(&finger) {
            let r = tree.joints[j].range_rad.expect("a limited joint");
            q[j] = r.min + next_unit(&mut seed) * (r.max - r.min);
        }
        let target = tree.body_poses(&q).unwrap()[tip].transform_point(tip_point);
        // The wrist as in the target's posture, the finger from the middle of its ranges.
        let mut start = centre.clone();
        for &j in &wrist {
            start[j] = q[j];
        }
        let s = match tree.point_ik(tip, tip_point, target, &start, &options) {
            Ok(s) => s,
            Err(e) => {
                let posture: Vec<f64> = finger.iter().map(|&j| q[j]).collect();
                println!("missed: {e} (made by the finger's joints {posture:?})");
                continue;
            }
        };
        let at = tree.body_poses(&s.q).unwrap()[tip].transform_point(tip_point);
        assert!((at - target).length() < 1e-9, "{}", (at - target).length());
        for &j in &wrist {
            assert_eq!(s.q[j], q[j], "the wrist moved");
        }
        for &j in &finger {
            let r = tree.joints[j].range_rad.unwrap();
            assert!(s.q[j] >= r.min && s.q[j] <= r.max);
        }
        solved += 1;
    }
    solved
}

fn assert_reached(tree: &KinematicTree, palm: &str, fingers: &[(&str, DVec3)]) {
    let trials = 2000;
    for &(tip, point) in fingers {
        let solved = reached(tree, palm, tip, point, trials);
        println!("{tip}: {solved} of {trials}");
        assert!(solved * 1000 >= trials * 999, "{tip}: {solved} of {trials}");
    }
}

#[test]
#[ignore = "slow in a debug build; run by scripts/test-all (the real hands: examples/hands)"]
fn the_shadow_hands_fingers_reach_their_targets() {
    let path = real_hand("shadow_hand/right_hand.xml");
    let tree = from_mjcf_str(&std::fs::read_to_string(&path).unwrap(), "shadow").unwrap();
    // The distal phalanges' pads, 20 mm out along each (four joints per finger, five for the
    // little finger and the thumb).
    let pad = DVec3::new(0.0, 0.0, 0.02);
    let fingers: Vec<(&str, DVec3)> = ["ff", "mf", "rf", "lf", "th"]
        .iter()
        .map(|f| {
            (
                match *f {
                    "ff" => "rh_ffdistal",
                    "mf" => "rh_mfdistal",
                    "rf" => "rh_rfdistal",
                    "lf" => "rh_lfdistal",
                    _ => "rh_thdistal",
                },
                pad,
            )
        })
        .collect();
    assert_reached(&tree, "rh_palm", &fingers);
}

#[test]
#[ignore = "slow in a debug build; run by scripts/test-all (the real hands: examples/hands)"]
fn the_leap_hands_fingers_reach_their_targets() {
    let path = real_hand("leap_hand/leap_rh_mjx.xml");
    let tree = from_mjcf_str(&std::fs::read_to_string(&path).unwrap(), "leap").unwrap();
    let fingers: Vec<(&str, DVec3)> = ["if_tip", "mf_tip", "rf_tip", "th_tip"]
        .iter()
        .map(|name| {
            let site = tree.site(name).unwrap();
            (tree.bodies[site.body].name.as_str(), site.pos_m)
        })
        .collect();
    assert_reached(&tree, "palm", &fingers);
}

#[test]
#[ignore = "slow in a debug build; run by scripts/test-all (the real hands: examples/hands)"]
fn the_allegro_hands_fingers_reach_their_targets() {
    let path = real_hand("allegro_hand/urdf/allegro_right_hand.urdf");
    let tree = from_urdf_str(&std::fs::read_to_string(&path).unwrap(), "allegro").unwrap();
    let fingers: Vec<(&str, DVec3)> = [
        "link_3.0_tip",
        "link_7.0_tip",
        "link_11.0_tip",
        "link_15.0_tip",
    ]
    .iter()
    .map(|tip| (*tip, DVec3::ZERO))
    .collect();
    assert_reached(&tree, "palm_link", &fingers);
}

/// The Shadow hand's first, middle and ring fingers are the paper's finger, their J1 and J2
/// coupled by the J0 tendon (`J1 + J2`, its length shared equally: `theta4 = theta3`); its
/// little finger (five joints) and thumb are not, and say so. The hand built of the three puts
/// each tip where the model does at postures that keep the tendon's split.
#[test]
#[ignore = "slow in a debug build; run by scripts/test-all (the real hands: examples/hands)"]
fn the_shadow_hands_fingers_are_the_papers_coupled_by_their_tendons() {
    use handplan::tree::paper_finger::TreeFingerSpec;
    let path = real_hand("shadow_hand/right_hand.xml");
    let tree = from_mjcf_str(&std::fs::read_to_string(&path).unwrap(), "shadow").unwrap();
    let pad = DVec3::new(0.0, 0.0, 0.02);
    let spec = |name: &str| TreeFingerSpec {
        name: name.into(),
        tip_body: format!("rh_{name}distal"),
        tip_point_m: pad,
        tip_radius_m: 0.01,
        coupling: None,
        link_radii_m: [0.009; 3],
    };
    let palm = handplan::Hand::bh4().palm.clone();
    let specs: Vec<TreeFingerSpec> = ["ff", "mf", "rf"].iter().map(|f| spec(f)).collect();
    let (hand, found) = tree
        .paper_hand("shadow", "rh_palm", palm.clone(), &specs, 1e-6)
        .unwrap();
    for (f, name) in found.iter().zip(["FF", "MF", "RF"]) {
        assert_eq!(f.tendon_coupling, Some((format!("rh_{name}J0"), 1.0)));
    }
    for name in ["lf", "th"] {
        let e = tree
            .paper_hand("shadow", "rh_palm", palm.clone(), &[spec(name)], 1e-6)
            .unwrap_err();
        assert!(e.to_string().contains("hinges"), "{name}: {e}");
    }
    let palm_body = tree.body("rh_palm").unwrap();
    let mut seed = 3u64;
    for _ in 0..1000 {
        let mut q: Vec<f64> = tree
            .joints
            .iter()
            .map(|j| {
                let r = j.range_rad.unwrap();
                r.min + next_unit(&mut seed) * (r.max - r.min)
            })
            .collect();
        for (i, f) in found.iter().enumerate() {
            // The tendon's split: J1 = J2.
            q[f.joints[3]] = q[f.joints[2]];
            let theta = f.paper_angles(&tree, &q);
            assert!((theta[3] - theta[2]).abs() < 1e-12);
            let poses = tree.body_poses(&q).unwrap();
            let tip = tree.body(&specs[i].tip_body).unwrap();
            let model = poses[palm_body]
                .inverse()
                .transform_point(poses[tip].transform_point(pad));
            let ours = hand.tip_in_palm(i, &theta);
            assert!(
                (ours - model).length() < 1e-9,
                "{} m",
                (ours - model).length()
            );
        }
    }
}

/// A hand of the paper's fingers `fingers` (tip body, tip point, tip radius) of `tree`, and
/// the largest distance (m) and angle (rad) between where the hand puts its link shapes and
/// where the model puts the geoms they came from, over `count` random postures (theta4 set
/// by the hand's coupling), with how many shapes each finger has.
fn link_shapes_against_the_model(
    tree: &KinematicTree,
    palm: &str,
    fingers: &[(&str, DVec3, f64)],
    count: usize,
) -> (f64, f64, Vec<usize>) {
    use handplan::tree::paper_finger::TreeFingerSpec;
    let specs: Vec<TreeFingerSpec> = fingers
        .iter()
        .enumerate()
        .map(|(i, (tip, point, radius))| TreeFingerSpec {
            name: format!("f{i}"),
            tip_body: tip.to_string(),
            tip_point_m: *point,
            tip_radius_m: *radius,
            coupling: Some(1.0),
            link_radii_m: [0.008; 3],
        })
        .collect();
    let (hand, found) = tree
        .paper_hand(
            "real",
            palm,
            handplan::Hand::bh4().palm.clone(),
            &specs,
            1e-6,
        )
        .unwrap();
    let palm_body = tree.body(palm).unwrap();
    // The geoms, in the order the shapes were made: the colliding primitives the finger moves.
    let sources: Vec<Vec<&handplan::tree::TreeGeom>> = found
        .iter()
        .map(|f| {
            tree.geoms
                .iter()
                .filter(|g| {
                    let chain = tree.chain_of(g.body);
                    let below = chain
                        .get(tree.chain_of(palm_body).len()..)
                        .unwrap_or_default();
                    g.collides
                        && !matches!(
                            g.shape,
                            handplan::tree::GeomShape::Mesh { .. }
                                | handplan::tree::GeomShape::Ellipsoid { .. }
                        )
                        && !below.is_empty()
                        && below.len() <= 4
                        && below == &f.joints[..below.len()]
                })
                .collect()
        })
        .collect();
    let mut seed = 11u64;
    let (mut distance, mut angle) = (0.0f64, 0.0f64);
    for _ in 0..count {
        let mut q: Vec<f64> = tree
            .joints
            .iter()
            .map(|j| {
                let r = j.range_rad.unwrap();
                r.min + next_unit(&mut seed) * (r.max - r.min)
            })
            .collect();
        for (i, f) in found.iter().enumerate() {
            let mut theta = f.paper_angles(tree, &q);
            // theta4 from the hand's coupling, and the model's joint to match.
            theta[3] = hand.fingers[i].finger.geometry().coupling * theta[2];
            f.set_model_joints(tree, &theta, &mut q);
        }
        let poses_coupled = tree.body_poses(&q).unwrap();
        for (i, f) in found.iter().enumerate() {
            let m = &hand.fingers[i];
            let theta = f.paper_angles(tree, &q);
            let frames = m.finger.link_frames(&theta);
            // The semi-ball's own sphere is not a shape: the rest are the geoms, in order.
            let geoms: Vec<_> = sources[i]
                .iter()
                .filter(|g| {
                    let at = poses_coupled[palm_body].inverse()
                        * poses_coupled[g.body]
                        * g.body_from_geom;
                    let tip = m.palm_from_base.transform_point(m.finger.forward(&theta));
                    !(matches!(g.shape, handplan::tree::GeomShape::Sphere { radius_m } if (radius_m - fingers[i].2).abs() < 1e-6)
                        && (at.translation - tip).length() < 1e-6)
                })
                .collect();
            assert_eq!(geoms.len(), m.link_shapes.len(), "finger {i}");
            for (shape, geom) in m.link_shapes.iter().zip(geoms) {
                let ours = m.palm_from_base * frames[shape.link - 1] * shape.pose();
                let model = poses_coupled[palm_body].inverse()
                    * poses_coupled[geom.body]
                    * geom.body_from_geom;
                distance = distance.max((ours.translation - model.translation).length());
                let d = ours.rotation * model.rotation.conjugate();
                angle = angle.max(2.0 * d.xyz().length().atan2(d.w.abs()));
            }
        }
    }
    let counts = hand.fingers.iter().map(|m| m.link_shapes.len()).collect();
    (distance, angle, counts)
}

/// The Allegro's index, middle and ring (URDF boxes) and the Shadow's first, middle and ring
/// fingers (MJCF capsules, boxes, cylinders) as a hand of the paper's fingers: every link shape
/// the hand made from the model's collision geometry is where the model puts that geom, over
/// 1,000 postures (the semi-ball's sphere, on the Allegro, is the semi-ball).
#[test]
#[ignore = "slow in a debug build; run by scripts/test-all (the real hands: examples/hands)"]
fn the_real_hands_link_shapes_are_where_their_models_put_them() {
    let path = real_hand("allegro_hand/urdf/allegro_right_hand.urdf");
    let allegro = from_urdf_str(&std::fs::read_to_string(&path).unwrap(), "allegro").unwrap();
    let fingers: Vec<(&str, DVec3, f64)> = ["link_3.0_tip", "link_7.0_tip", "link_11.0_tip"]
        .iter()
        .map(|tip| (*tip, DVec3::ZERO, 0.012))
        .collect();
    let (distance, angle, counts) =
        link_shapes_against_the_model(&allegro, "palm_link", &fingers, 1000);
    println!("Allegro: shapes {counts:?}, worst {distance:e} m, {angle:e} rad");
    assert!(distance < 1e-9 && angle < 1e-9, "{distance} {angle}");
    assert!(counts.iter().all(|&c| c >= 3), "{counts:?}");
    let path = real_hand("shadow_hand/right_hand.xml");
    let shadow = from_mjcf_str(&std::fs::read_to_string(&path).unwrap(), "shadow").unwrap();
    let pad = DVec3::new(0.0, 0.0, 0.02);
    let fingers: Vec<(&str, DVec3, f64)> = ["rh_ffdistal", "rh_mfdistal", "rh_rfdistal"]
        .iter()
        .map(|tip| (*tip, pad, 0.01))
        .collect();
    let (distance, angle, counts) =
        link_shapes_against_the_model(&shadow, "rh_palm", &fingers, 1000);
    println!("Shadow: shapes {counts:?}, worst {distance:e} m, {angle:e} rad");
    assert!(distance < 1e-9 && angle < 1e-9, "{distance} {angle}");
    assert!(counts.iter().all(|&c| c >= 3), "{counts:?}");
}

/// Why the model's shapes matter: the Allegro's middle and ring fingers, flexed, turned towards
/// each other. With 8 mm capsules for their links the check finds them clear well past the
/// spread at which the model's own boxes meet; with the boxes (the hand built from the URDF) it
/// finds them meeting there.
#[test]
#[ignore = "slow in a debug build; run by scripts/test-all (the real hands: examples/hands)"]
fn the_allegro_boxes_collide_where_capsules_would_not() {
    use handplan::check::{check_posture, CheckOptions};
    use handplan::tree::paper_finger::TreeFingerSpec;
    let path = real_hand("allegro_hand/urdf/allegro_right_hand.urdf");
    let tree = from_urdf_str(&std::fs::read_to_string(&path).unwrap(), "allegro").unwrap();
    let specs: Vec<TreeFingerSpec> = ["link_7.0_tip", "link_11.0_tip"]
        .iter()
        .map(|tip| TreeFingerSpec {
            name: tip.to_string(),
            tip_body: tip.to_string(),
            tip_point_m: DVec3::ZERO,
            tip_radius_m: 0.012,
            coupling: Some(1.0),
            link_radii_m: [0.008; 3],
        })
        .collect();
    // The palm link's own collision box.
    let palm = handplan::hand::Palm::Box {
        half_extents_m: [0.0204, 0.0565, 0.0475],
        center_m: [-0.0093, 0.0, -0.0475],
    };
    let (boxes, _) = tree
        .paper_hand("allegro", "palm_link", palm, &specs, 1e-6)
        .unwrap();
    let mut model = boxes.to_model();
    for f in &mut model.fingers {
        f.link_shapes.clear();
    }
    let capsules = handplan::Hand::from_model(&model, "capsules").unwrap();
    let far = handplan::object::Object::Sphere {
        radius_m: 0.01,
        center_m: [1.0, 1.0, 1.0],
    };
    let options = CheckOptions::default();
    let depth = |hand: &handplan::Hand, spread: f64| {
        // Flexed forward (a finger straight up turns about itself), turned towards each
        // other by `spread`.
        let straight = |sign: f64| [sign * spread, 0.9, 0.5, 0.5];
        let joints = [straight(1.0), straight(-1.0)];
        check_posture(
            hand,
            &far,
            DVec3::from_array([1.0, 1.0, 1.0]),
            &joints,
            &[false, false],
            false,
            &options,
        )
        .map_or(0.0, |e| e.depth_m)
    };
    // Which way is "towards each other": the sign that makes the capsules meet first.
    let sign = if depth(&capsules, 0.47) > depth(&capsules, -0.47) {
        1.0
    } else {
        -1.0
    };
    // The least spread at which each model has the two fingers interfere.
    let onset = |hand: &handplan::Hand| {
        (0..=94)
            .map(|k| k as f64 * 0.005)
            .find(|&spread| depth(hand, sign * spread) > 0.0)
    };
    let (with_boxes, with_capsules) = (onset(&boxes), onset(&capsules));
    println!(
        "the fingers meet at {with_boxes:?} rad with the boxes, {with_capsules:?} with capsules"
    );
    let with_boxes = with_boxes.expect("the boxes meet within the range");
    assert!(
        with_capsules.is_none_or(|c| c > with_boxes + 0.1),
        "{with_capsules:?}"
    );
}
