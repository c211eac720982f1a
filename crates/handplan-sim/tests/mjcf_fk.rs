//! handplan's MJCF reader against MuJoCo: the forward kinematics of every body of a model, read
//! by `handplan::tree::mjcf` and by MuJoCo (`tools/mjcf_fk.py`, `mj_kinematics`), over 1,000
//! random joint vectors, to 1e-9 m and rad: a feature model, the exported BH-4, and real hands.
//!
//! Needs python3 with mujoco (as tests/mujoco.rs; HANDPLAN_PYTHON names another interpreter).
//! Run: `cargo test -p handplan-sim --test mjcf_fk -- --ignored`.

#[path = "../../handplan/tests/common/python.rs"]
mod python;
#[path = "../../handplan/tests/common/real_hands.rs"]
mod real_hands;
use python::run_tool;
use real_hands::real_hand;

use std::path::Path;

use handplan::glam::{DQuat, DVec3};
use handplan::glamx::DPose3;
use handplan::tree::mjcf::from_mjcf_str;
use handplan::tree::urdf::from_urdf_str;
use handplan::tree::GeomShape;
use handplan::tree::KinematicTree;
use handplan::Hand;
use handplan_sim::{mjcf, SimOptions};

/// MuJoCo's body poses of the model at `path` over `count` random joint vectors, against ours
/// (read from MJCF).
fn agree_with_mujoco(path: &Path, count: usize) -> usize {
    let text = std::fs::read_to_string(path).unwrap();
    let tree = from_mjcf_str(&text, &path.display().to_string()).expect("handplan reads it");
    tree_agrees_with_mujoco(&tree, path, count)
}

/// MuJoCo's body poses of the model at `path` (MJCF or URDF) over `count` random joint vectors,
/// against `tree`'s, joints matched by name: how many body poses were compared. For an MJCF
/// model also its geoms (all but meshes, which the tool drops): their bodies, types and sizes,
/// and their poses at the first 100 postures.
fn tree_agrees_with_mujoco(tree: &KinematicTree, path: &Path, count: usize) -> usize {
    let reference = run_tool("mjcf_fk.py", [path.as_os_str(), count.to_string().as_ref()]);
    let ours: Vec<usize> = reference["joints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| {
            let n = n.as_str().unwrap();
            tree.joint(n)
                .unwrap_or_else(|| panic!("MuJoCo's joint `{n}` is not ours"))
        })
        .collect();
    assert_eq!(ours.len(), tree.joints.len(), "MuJoCo has other joints");
    // MuJoCo's geoms are an MJCF model's, less its meshes (a URDF's are fused by MuJoCo's
    // importer where its links are).
    let is_mjcf = path.extension().is_some_and(|e| e == "xml");
    let geoms: Vec<&handplan::tree::TreeGeom> = tree
        .geoms
        .iter()
        .filter(|g| !matches!(g.shape, GeomShape::Mesh { .. } | GeomShape::Hull { .. }))
        .collect();
    if is_mjcf {
        let theirs = reference["geoms"].as_array().unwrap();
        assert_eq!(theirs.len(), geoms.len(), "MuJoCo has other geoms");
        for (ours, theirs) in geoms.iter().zip(theirs) {
            assert_eq!(theirs["body"], tree.bodies[ours.body].name.as_str());
            let (kind, size) = mujoco_size(&ours.shape);
            assert_eq!(theirs["type"], kind);
            let their_size: Vec<f64> = serde_json::from_value(theirs["size"].clone()).unwrap();
            for (a, b) in size.iter().zip(&their_size) {
                assert!(
                    (a - b).abs() < 1e-12,
                    "{kind} size {size:?} vs {their_size:?}"
                );
            }
        }
    }
    let mut compared = 0;
    for sample in reference["samples"].as_array().unwrap() {
        let theirs_q: Vec<f64> = serde_json::from_value(sample["q"].clone()).unwrap();
        let mut q = vec![0.0; tree.joints.len()];
        for (&j, v) in ours.iter().zip(&theirs_q) {
            q[j] = *v;
        }
        let poses = tree.body_poses(&q).unwrap();
        if let (true, Some(theirs)) = (is_mjcf, sample["geoms"].as_array()) {
            for (geom, v) in geoms.iter().zip(theirs) {
                let v: Vec<f64> = serde_json::from_value(v.clone()).unwrap();
                let ours = poses[geom.body] * geom.body_from_geom;
                let position =
                    (ours.translation - handplan::glam::DVec3::new(v[0], v[1], v[2])).length();
                assert!(
                    position < 1e-9,
                    "a geom of {}: {position} m",
                    tree.bodies[geom.body].name
                );
                let theirs = DQuat::from_xyzw(v[4], v[5], v[6], v[3]);
                let angle = match geom.shape {
                    GeomShape::Sphere { .. } => 0.0,
                    // Turning about its own axis does not change it.
                    GeomShape::Capsule { .. } | GeomShape::Cylinder { .. } => {
                        let (a, b) = (ours.rotation * DVec3::Z, theirs * DVec3::Z);
                        a.cross(b).length().atan2(a.dot(b))
                    }
                    _ => {
                        let d = ours.rotation * theirs.conjugate();
                        2.0 * d.xyz().length().atan2(d.w.abs())
                    }
                };
                assert!(
                    angle < 1e-9,
                    "a geom of {}: {angle} rad",
                    tree.bodies[geom.body].name
                );
            }
        }
        for (name, pose) in sample["bodies"].as_object().unwrap() {
            let v: Vec<f64> = serde_json::from_value(pose.clone()).unwrap();
            let body = tree
                .body(name)
                .unwrap_or_else(|| panic!("no body `{name}`"));
            let ours = poses[body];
            let position =
                (ours.translation - handplan::glam::DVec3::new(v[0], v[1], v[2])).length();
            let theirs = DQuat::from_xyzw(v[4], v[5], v[6], v[3]);
            let d = ours.rotation * theirs.conjugate();
            let angle = 2.0 * d.xyz().length().atan2(d.w.abs());
            assert!(position < 1e-9, "{name} at q {q:?}: {position} m");
            assert!(angle < 1e-9, "{name} at q {q:?}: {angle} rad");
            compared += 1;
        }
    }
    compared
}

/// What a geom is written as: in MJCF itself (a mesh, whose vertices are not read, not at all);
/// in URDF a colliding one as itself, a capsule as its cylinder and two end balls, an ellipsoid
/// and a mesh not named by a file not at all.
fn written_as(geom: &handplan::tree::TreeGeom, urdf: bool) -> Vec<(GeomShape, DPose3)> {
    let pose = geom.body_from_geom;
    match (&geom.shape, urdf) {
        (GeomShape::Mesh { .. }, false) => vec![],
        (_, false) => vec![(geom.shape.clone(), pose)],
        _ if !geom.collides => vec![],
        (GeomShape::Ellipsoid { .. }, true) => vec![],
        (GeomShape::Mesh { name, .. }, true) if !name.contains('.') => vec![],
        (
            &GeomShape::Capsule {
                radius_m,
                half_length_m,
            },
            true,
        ) => {
            let end = |z: f64| pose * DPose3::from_translation(DVec3::new(0.0, 0.0, z));
            vec![
                (
                    GeomShape::Cylinder {
                        radius_m,
                        half_length_m,
                    },
                    pose,
                ),
                (GeomShape::Sphere { radius_m }, end(half_length_m)),
                (GeomShape::Sphere { radius_m }, end(-half_length_m)),
            ]
        }
        (shape, true) => vec![(shape.clone(), pose)],
    }
}

/// Two shapes the same to rounding.
fn same_shape(a: &GeomShape, b: &GeomShape) -> bool {
    let (ka, sa) = mujoco_size(a);
    let (kb, sb) = mujoco_size(b);
    ka == kb && sa.iter().zip(&sb).all(|(x, y)| (x - y).abs() < 1e-12)
}

/// MuJoCo's type name and `size` of a shape.
fn mujoco_size(shape: &GeomShape) -> (&'static str, [f64; 3]) {
    match *shape {
        GeomShape::Sphere { radius_m } => ("sphere", [radius_m, 0.0, 0.0]),
        GeomShape::Capsule {
            radius_m,
            half_length_m,
        } => ("capsule", [radius_m, half_length_m, 0.0]),
        GeomShape::Cylinder {
            radius_m,
            half_length_m,
        } => ("cylinder", [radius_m, half_length_m, 0.0]),
        GeomShape::Box { half_extents_m } => ("box", half_extents_m.to_array()),
        GeomShape::Ellipsoid { radii_m } => ("ellipsoid", radii_m.to_array()),
        GeomShape::Mesh { .. } | GeomShape::Hull { .. } => ("mesh", [0.0; 3]),
    }
}

/// The real hands nobody here wrote (`examples/hands`): the Menagerie's Shadow hand and
/// the LEAP hand read from their MJCF, the Allegro hand from its URDF (MuJoCo reads it too, and
/// fuses its fixed tip links into their parents: those are not compared), every body over 1,000
/// postures.
#[test]
#[ignore = "needs python3 with the mujoco package (tools/requirements-mujoco.txt)"]
fn every_body_of_the_real_hands_is_where_mujoco_puts_it() {
    for (model, bodies) in [
        ("shadow_hand/right_hand.xml", 25),
        ("leap_hand/leap_rh_mjx.xml", 18),
    ] {
        let compared = agree_with_mujoco(&real_hand(model), 1000);
        println!("{model}: {compared} body poses agree");
        assert_eq!(compared, bodies * 1000, "{model}");
    }
    let path = real_hand("allegro_hand/urdf/allegro_right_hand.urdf");
    let tree = from_urdf_str(&std::fs::read_to_string(&path).unwrap(), "allegro").unwrap();
    let compared = tree_agrees_with_mujoco(&tree, &path, 1000);
    println!("allegro_right_hand.urdf: {compared} body poses agree");
    assert_eq!(compared, 16 * 1000);
}

#[test]
#[ignore = "needs python3 with the mujoco package (tools/requirements-mujoco.txt)"]
fn every_body_of_the_feature_model_is_where_mujoco_puts_it() {
    let path = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../handplan/tests/data/mjcf_features.xml"
    ));
    // 7 named bodies, 1,000 postures.
    assert_eq!(agree_with_mujoco(path, 1000), 7000);
}

#[test]
#[ignore = "needs python3 with the mujoco package (tools/requirements-mujoco.txt)"]
fn every_body_of_the_exported_bh4_is_where_mujoco_puts_it() {
    let hand = Hand::bh4();
    let xml = mjcf::export(&hand, None, &SimOptions::default().drives(&hand));
    let dir = std::env::temp_dir().join(format!("handplan-mjcf-fk-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bh4.xml");
    std::fs::write(&path, xml).unwrap();
    let compared = agree_with_mujoco(&path, 1000);
    // Its couplings are the hand's: theta4 follows theta3 by the coupling, finger by finger.
    let tree = from_mjcf_str(&std::fs::read_to_string(&path).unwrap(), "bh4.xml").unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    assert!(compared >= 1000 * 17, "{compared}");
    assert_eq!(tree.couplings.len(), hand.fingers.len());
    for (c, mounted) in tree.couplings.iter().zip(&hand.fingers) {
        let (follower, leader) = (
            &tree.joints[c.follower].name,
            &tree.joints[c.leader.unwrap()].name,
        );
        assert!(
            follower.ends_with("theta4") && leader.ends_with("theta3"),
            "{follower} {leader}"
        );
        assert!((c.polycoef[1] - mounted.finger.geometry().coupling).abs() < 1e-15);
    }
}

/// Any models you have (`HANDPLAN_MJCF_MODELS=a.xml:b.xml`, e.g. the MuJoCo Menagerie's hands,
/// with their meshes beside them), checked the same way; nothing to check when unset.
#[test]
#[ignore = "needs python3 with mujoco, and HANDPLAN_MJCF_MODELS"]
fn every_body_of_your_models_is_where_mujoco_puts_it() {
    let Ok(models) = std::env::var("HANDPLAN_MJCF_MODELS") else {
        println!("HANDPLAN_MJCF_MODELS is not set: no models to check");
        return;
    };
    for model in models.split(':').filter(|m| !m.is_empty()) {
        let compared = agree_with_mujoco(Path::new(model), 1000);
        println!("{model}: {compared} body poses agree");
        assert!(compared > 0);
    }
}

/// The BH-4 written out as MJCF and read back: every finger is found to be the paper's, with
/// the hand's link lengths, base placement, ranges and coupling, and the paper's forward
/// kinematics of the mapped angles puts the tip where the tree does.
#[test]
fn the_exported_bh4_comes_back_as_the_papers_fingers() {
    let hand = Hand::bh4();
    let xml = mjcf::export(&hand, None, &SimOptions::default().drives(&hand));
    let tree = from_mjcf_str(&xml, "bh4.xml").unwrap();
    let palm = tree.body("palm").unwrap();
    let names = mjcf::finger_names(&hand);
    let mut seed = 3u64;
    for (mounted, name) in hand.fingers.iter().zip(&names) {
        let g = mounted.finger.geometry();
        let tip = tree.site(&format!("{name}_tip")).unwrap();
        let found = tree.paper_finger(palm, tip.body, tip.pos_m, 1e-9).unwrap();
        for (a, b) in found.link_lengths_m.iter().zip(&g.link_lengths_m) {
            assert!((a - b).abs() < 1e-12, "{name}: {:?}", found.link_lengths_m);
        }
        let expected = mounted.palm_from_base;
        assert!((found.palm_from_base.translation - expected.translation).length() < 1e-12);
        assert!(found.palm_from_base.rotation.dot(expected.rotation).abs() > 1.0 - 1e-12);
        assert_eq!(found.signs, [1.0; 4]);
        assert!(
            found.offsets_rad.iter().all(|o| o.abs() < 1e-12),
            "{:?}",
            found.offsets_rad
        );
        for (r, e) in found.joint_ranges_rad.iter().zip(&g.joint_ranges_rad) {
            assert!((r.min - e.min).abs() < 1e-12 && (r.max - e.max).abs() < 1e-12);
        }
        assert!((found.coupling.unwrap() - g.coupling).abs() < 1e-15);
        // Forward kinematics both ways, at random model postures.
        for _ in 0..200 {
            let mut q: Vec<f64> = (0..tree.joints.len())
                .map(|_| {
                    seed ^= seed << 13;
                    seed ^= seed >> 7;
                    seed ^= seed << 17;
                    (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
                })
                .collect();
            tree.apply_couplings(&mut q);
            let theta = found.paper_angles(&tree, &q);
            let ours = mounted.finger.forward(&theta);
            let ours = found.palm_from_base.transform_point(ours);
            let theirs = tree.body_poses(&q).unwrap()[tip.body].transform_point(tip.pos_m);
            assert!((ours - theirs).length() < 1e-12, "{name}");
        }
    }
}

/// The Wonik Allegro hand's own URDF (`examples/hands`): its index, middle and ring
/// fingers are the paper's, with the link lengths the BH-4 borrowed from it; its thumb is not
/// (a joint before the abduction), and the error says why.
#[test]
#[ignore = "slow in a debug build; run by scripts/test-all (the real hands: examples/hands)"]
fn the_allegro_fingers_are_the_papers_and_its_thumb_is_not() {
    let path = real_hand("allegro_hand/urdf/allegro_right_hand.urdf");
    let tree = from_urdf_str(&std::fs::read_to_string(&path).unwrap(), "allegro").unwrap();
    let palm = tree.body("palm_link").unwrap();
    for finger in ["link_3.0_tip", "link_7.0_tip", "link_11.0_tip"] {
        let tip = tree.body(finger).unwrap();
        let found = tree
            .paper_finger(palm, tip, handplan::glam::DVec3::ZERO, 1e-6)
            .unwrap();
        println!(
            "{finger}: links {:?} m, offsets {:?} rad, signs {:?}, base at {:?}",
            found.link_lengths_m, found.offsets_rad, found.signs, found.palm_from_base.translation
        );
        for (a, b) in found.link_lengths_m.iter().zip([0.054, 0.0384, 0.0267]) {
            assert!((a - b).abs() < 1e-9, "{finger}: {:?}", found.link_lengths_m);
        }
    }
    let thumb = tree.body("link_15.0_tip").unwrap();
    let e = tree
        .paper_finger(palm, thumb, handplan::glam::DVec3::ZERO, 1e-6)
        .unwrap_err();
    println!("thumb: {e}");
    assert!(e.to_string().contains("link_15.0_tip"), "{e}");
}

/// The BH-4 built back from its MJCF export (the palm body, the tips, their radii and capsule
/// radii given, the coupling read from the model) is the built-in hand, and plans the paper's
/// task to the same joints.
#[test]
fn a_hand_built_from_the_exported_bh4_plans_as_the_bh4() {
    use handplan::tree::paper_finger::TreeFingerSpec;
    let hand = Hand::bh4();
    let xml = mjcf::export(&hand, None, &SimOptions::default().drives(&hand));
    let tree = from_mjcf_str(&xml, "bh4.xml").unwrap();
    let specs: Vec<TreeFingerSpec> = hand
        .fingers
        .iter()
        .zip(mjcf::finger_names(&hand))
        .map(|(m, n)| {
            let g = m.finger.geometry();
            TreeFingerSpec {
                name: m.finger.name().to_string(),
                tip_body: format!("{n}_link4"),
                tip_point_m: handplan::glam::DVec3::new(g.link_lengths_m[2], 0.0, 0.0),
                tip_radius_m: g.tip_radius_m,
                coupling: None,
                link_radii_m: g.link_radii_m,
            }
        })
        .collect();
    let (built, _) = tree
        .paper_hand(&hand.name, "palm", hand.palm.clone(), &specs, 1e-9)
        .unwrap();
    let (a, b) = (built.to_model(), hand.to_model());
    for (x, y) in a.fingers.iter().zip(&b.fingers) {
        assert_eq!(x.name, y.name);
        assert!((x.coupling - y.coupling).abs() < 1e-15);
        for (p, q) in x.link_lengths_m.iter().zip(&y.link_lengths_m) {
            assert!((p - q).abs() < 1e-12);
        }
        for (r, s) in x
            .palm_from_base
            .iter()
            .flatten()
            .zip(y.palm_from_base.iter().flatten())
        {
            assert!((r - s).abs() < 1e-12);
        }
    }
    // The export's link capsules come back as the links' shapes, the capsules they were (the
    // semi-ball's sphere is not one): the same clearances, the same plan, clean.
    for (m, original) in built.fingers.iter().zip(&hand.fingers) {
        let links: Vec<usize> = m.link_shapes.iter().map(|s| s.link).collect();
        assert_eq!(links, [2, 3, 4], "{:?}", m.link_shapes);
        for shape in &m.link_shapes {
            let k = shape.link - 2;
            let g = original.finger.geometry();
            let handplan::hand::ShapeModel::Capsule {
                radius_m,
                half_length_m,
            } = shape.shape
            else {
                panic!("{shape:?}")
            };
            assert!((radius_m - g.link_radii_m[k]).abs() < 1e-15);
            assert!((2.0 * half_length_m - g.link_lengths_m[k]).abs() < 1e-12);
            let centre = shape.pose().translation;
            assert!(
                (centre - DVec3::X * half_length_m).length() < 1e-12,
                "{centre}"
            );
        }
    }
    let task = handplan::task::Task::ball();
    let (ours, theirs) = (
        handplan::planner::plan(&task, &built).unwrap(),
        handplan::planner::plan(&task, &hand).unwrap(),
    );
    let options = handplan::check::CheckOptions::default();
    let (checked, reference) = (
        handplan::check::check_plan(&ours, &built, &options),
        handplan::check::check_plan(&theirs, &hand, &options),
    );
    assert!(checked.clean, "{:?}", checked.interference);
    assert_eq!(checked.pairs.len(), reference.pairs.len());
    for pair in &checked.pairs {
        let name = |n: &str| n.replace("#1", "");
        let (a, b) = (name(&pair.a), name(&pair.b));
        let twin = reference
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
    }
    assert_eq!(ours.samples.len(), theirs.samples.len());
    for (s, t) in ours.samples.iter().zip(&theirs.samples) {
        for (f, g) in s.fingers.iter().zip(&t.fingers) {
            for (p, q) in f.joints_rad.iter().zip(&g.joints_rad) {
                assert!((p - q).abs() < 1e-9, "t = {}", s.t);
            }
        }
    }
    // In rapier the shapes hold the ball as the capsules do.
    let (held, reference) = (
        handplan_sim::simulate(&ours, &built, &SimOptions::for_plan(&ours)).unwrap(),
        handplan_sim::simulate(&theirs, &hand, &SimOptions::for_plan(&theirs)).unwrap(),
    );
    println!("shapes: {}\ncapsules: {}", held.verdict, reference.verdict);
    assert!(held.held && reference.held, "{}", held.verdict);
    assert!(
        (held.final_position_error_mm - reference.final_position_error_mm).abs() < 0.05
            && (held.final_rotation_error_deg - reference.final_rotation_error_deg).abs() < 0.05,
        "{} / {}",
        held.verdict,
        reference.verdict
    );
    // A finger whose model leaves theta4 free needs the coupling given.
    let free = xml
        .replace("<equality>", "<!--")
        .replace("</equality>", "-->");
    let tree = from_mjcf_str(&free, "free.xml").unwrap();
    let e = tree
        .paper_hand(&hand.name, "palm", hand.palm.clone(), &specs, 1e-9)
        .unwrap_err();
    assert!(e.to_string().contains("coupling"), "{e}");
}

/// The largest distance (m, and rad between orientations) between where
/// `original` and `back` (its export read back) put every body and site of `original` (by
/// name; a site may come back as a link) over `count` random postures in the ranges, `back`'s
/// joints measured from `original`'s reference values where it has none (URDF).
fn worst_round_trip(
    original: &KinematicTree,
    back: &KinematicTree,
    urdf: bool,
    count: usize,
) -> f64 {
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let mut uniform = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut worst = 0.0f64;
    for _ in 0..count {
        let mut q: Vec<f64> = original
            .joints
            .iter()
            .map(|j| {
                let r = j.range_rad.map_or((-3.0, 3.0), |r| (r.min, r.max));
                r.0 + (r.1 - r.0) * uniform()
            })
            .collect();
        original.apply_couplings(&mut q);
        let mut q_back = vec![0.0; back.joints.len()];
        for (j, joint) in original.joints.iter().enumerate() {
            let k = back.joint(&joint.name).expect("every joint comes back");
            q_back[k] = q[j] - joint.reference_rad + back.joints[k].reference_rad;
        }
        let (here, there) = (
            original.body_poses(&q).unwrap(),
            back.body_poses(&q_back).unwrap(),
        );
        for (b, body) in original.bodies.iter().enumerate() {
            let k = back
                .body(&body.name)
                .unwrap_or_else(|| panic!("body `{}` does not come back", body.name));
            worst = worst.max((here[b].translation - there[k].translation).length());
            let d = here[b].rotation * there[k].rotation.conjugate();
            worst = worst.max(2.0 * d.xyz().length().atan2(d.w.abs()));
        }
        for (b, body) in original.bodies.iter().enumerate() {
            let k = back.body(&body.name).unwrap();
            let expected: Vec<(GeomShape, DPose3)> = original
                .geoms
                .iter()
                .filter(|g| g.body == b)
                .flat_map(|g| written_as(g, urdf))
                .collect();
            let got: Vec<&handplan::tree::TreeGeom> =
                back.geoms.iter().filter(|g| g.body == k).collect();
            assert_eq!(got.len(), expected.len(), "the geoms of {}", body.name);
            for ((shape, pose), geom) in expected.iter().zip(got) {
                assert!(same_shape(shape, &geom.shape), "{shape:?} {:?}", geom.shape);
                let (a, b) = (here[b] * *pose, there[k] * geom.body_from_geom);
                worst = worst.max((a.translation - b.translation).length());
                let d = a.rotation * b.rotation.conjugate();
                worst = worst.max(2.0 * d.xyz().length().atan2(d.w.abs()));
            }
        }
        for site in &original.sites {
            let at = here[site.body].transform_point(site.pos_m);
            let back_at = match back.site(&site.name) {
                Some(s) => there[s.body].transform_point(s.pos_m),
                None => there[back.body(&site.name).expect("the site comes back")].translation,
            };
            worst = worst.max((at - back_at).length());
        }
    }
    worst
}

/// The real hands converted by `KinematicTree::to_mjcf` and `to_urdf` (what `handplan export
/// --model` writes) and read back: every body, site and geom where the original puts it to
/// 1e-12 m over 1,000 postures, and MuJoCo, loading the written files, agrees with what was
/// read back (and, on the MJCF, places its geoms there too).
#[test]
#[ignore = "needs python3 with the mujoco package (tools/requirements-mujoco.txt)"]
fn the_real_hands_written_as_mjcf_and_urdf_are_the_same_hands() {
    let dir = std::env::temp_dir().join(format!("handplan-export-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for model in [
        "shadow_hand/right_hand.xml",
        "leap_hand/leap_rh_mjx.xml",
        "allegro_hand/urdf/allegro_right_hand.urdf",
    ] {
        let path = real_hand(model);
        let text = std::fs::read_to_string(&path).unwrap();
        let original = if model.ends_with(".urdf") {
            from_urdf_str(&text, model).unwrap()
        } else {
            from_mjcf_str(&text, model).unwrap()
        };
        let stem = path.file_stem().unwrap().to_str().unwrap().to_string();
        let mjcf_path = dir.join(format!("{stem}.xml"));
        std::fs::write(&mjcf_path, original.to_mjcf(&stem)).unwrap();
        let urdf_path = dir.join(format!("{stem}.urdf"));
        std::fs::write(&urdf_path, original.to_urdf(&stem).expect("URDF says it")).unwrap();
        for (written, back) in [
            (
                &mjcf_path,
                from_mjcf_str(&std::fs::read_to_string(&mjcf_path).unwrap(), "x"),
            ),
            (
                &urdf_path,
                from_urdf_str(&std::fs::read_to_string(&urdf_path).unwrap(), "x"),
            ),
        ] {
            let back = back.unwrap();
            let urdf = written.extension().is_some_and(|e| e == "urdf");
            let worst = worst_round_trip(&original, &back, urdf, 1000);
            println!("{model} -> {}: worst {worst:e}", written.display());
            assert!(worst < 1e-12, "{model} -> {}: {worst}", written.display());
            assert_eq!(back.couplings.len(), original.couplings.len(), "{model}");
            let compared = tree_agrees_with_mujoco(&back, written, 1000);
            assert!(compared >= original.bodies.len() * 1000 / 2, "{compared}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The BH-4 with model shapes on its index (a box, a cylinder, a sphere, a capsule; links 1-4)
/// exported as MJCF: each shape's geom is where the check puts the shape (the MJCF reader's
/// forward kinematics of the export, 200 postures), and MuJoCo puts every geom there too.
#[test]
#[ignore = "needs python3 with the mujoco package (tools/requirements-mujoco.txt)"]
fn the_exported_shapes_are_where_the_check_puts_them() {
    use handplan::hand::{pose_to_row_major, LinkShape, ShapeModel};
    let turned = |x: f64, y: f64, z: f64, about: DVec3| {
        pose_to_row_major(&DPose3::from_parts(
            DVec3::new(x, y, z),
            DQuat::from_axis_angle(about.normalize(), 0.7),
        ))
    };
    let shapes = vec![
        LinkShape {
            link: 1,
            shape: ShapeModel::Box {
                half_extents_m: [0.005, 0.006, 0.004],
            },
            link_from_shape: turned(0.0, 0.0, 0.005, DVec3::X),
        },
        LinkShape {
            link: 2,
            shape: ShapeModel::Cylinder {
                radius_m: 0.008,
                half_length_m: 0.02,
            },
            link_from_shape: turned(0.027, 0.001, -0.002, DVec3::new(1.0, 2.0, 0.5)),
        },
        LinkShape {
            link: 3,
            shape: ShapeModel::Sphere { radius_m: 0.009 },
            link_from_shape: turned(0.02, 0.0, 0.0, DVec3::Z),
        },
        LinkShape {
            link: 4,
            shape: ShapeModel::Capsule {
                radius_m: 0.007,
                half_length_m: 0.01,
            },
            link_from_shape: turned(0.012, 0.0, 0.003, DVec3::Y),
        },
    ];
    let mut model = Hand::bh4().to_model();
    model.fingers[1].link_shapes = shapes;
    let hand = Hand::from_model(&model, "shaped").unwrap();
    let xml = mjcf::export(&hand, None, &SimOptions::default().drives(&hand));
    let tree = from_mjcf_str(&xml, "shaped.xml").unwrap();
    let index = &hand.fingers[1];
    let name = &mjcf::finger_names(&hand)[1];
    let palm = tree.body("palm").unwrap();
    let mut seed = 3u64;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..200 {
        let theta: [f64; 4] = std::array::from_fn(|j| {
            let r = index.finger.geometry().joint_ranges_rad[j];
            r.min + next() * (r.max - r.min)
        });
        let mut q = vec![0.0; tree.joints.len()];
        for (j, t) in theta.iter().enumerate() {
            q[tree.joint(&format!("{name}_theta{}", j + 1)).unwrap()] = *t;
        }
        let poses = tree.body_poses(&q).unwrap();
        let frames = index.finger.link_frames(&theta);
        for (k, shape) in index.link_shapes.iter().enumerate() {
            let geom_name = format!("{name}_link{}_shape1", shape.link);
            let geom = tree
                .geoms
                .iter()
                .find(|g| g.name == geom_name)
                .unwrap_or_else(|| panic!("no geom {geom_name} ({k})"));
            let exported = poses[palm].inverse() * poses[geom.body] * geom.body_from_geom;
            let ours = index.palm_from_base * frames[shape.link - 1] * shape.pose();
            assert!((exported.translation - ours.translation).length() < 1e-12);
            let d = exported.rotation * ours.rotation.conjugate();
            assert!(2.0 * d.xyz().length().atan2(d.w.abs()) < 1e-12);
        }
    }
    let dir = std::env::temp_dir().join(format!("handplan-shapes-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("shaped.xml");
    std::fs::write(&path, &xml).unwrap();
    let compared = tree_agrees_with_mujoco(&tree, &path, 200);
    let _ = std::fs::remove_dir_all(&dir);
    assert!(compared > 0);
}

/// The largest difference of two point sets' support functions over 200 directions: 0 when
/// their convex hulls are the same.
fn hull_difference(ours: &[DVec3], theirs: &[DVec3]) -> f64 {
    let support = |points: &[DVec3], d: DVec3| {
        points
            .iter()
            .map(|p| p.dot(d))
            .fold(f64::NEG_INFINITY, f64::max)
    };
    (0..200)
        .map(|k| {
            // A Fibonacci sphere of directions.
            let z = 1.0 - (2 * k + 1) as f64 / 200.0;
            let turn = k as f64 * std::f64::consts::PI * (3.0 - 5f64.sqrt());
            let r = (1.0 - z * z).sqrt();
            let d = DVec3::new(r * turn.cos(), r * turn.sin(), z);
            (support(ours, d) - support(theirs, d)).abs()
        })
        .fold(0.0, f64::max)
}

/// The colliding meshes of `tree` (hulls) where MuJoCo puts the meshes of the model at `path`,
/// at one random posture: how many compared.
fn hulls_agree_with_mujoco(tree: &KinematicTree, path: &Path) -> usize {
    let reference = run_tool("mujoco_hulls.py", [path.as_os_str()]);
    let mut q = vec![0.0; tree.joints.len()];
    for (name, value) in reference["joints"]
        .as_array()
        .unwrap()
        .iter()
        .zip(reference["q"].as_array().unwrap())
    {
        q[tree.joint(name.as_str().unwrap()).unwrap()] = value.as_f64().unwrap();
    }
    let poses = tree.body_poses(&q).unwrap();
    let hulls: Vec<&handplan::tree::TreeGeom> = tree
        .geoms
        .iter()
        .filter(|g| matches!(g.shape, GeomShape::Hull { .. }))
        .collect();
    let theirs = reference["geoms"].as_array().unwrap();
    assert_eq!(hulls.len(), theirs.len(), "colliding meshes");
    for (geom, mj) in hulls.iter().zip(theirs) {
        let body = &tree.bodies[geom.body].name;
        assert_eq!(mj["body"].as_str().unwrap(), body);
        let GeomShape::Hull { points_m, .. } = &geom.shape else {
            unreachable!()
        };
        let pose = poses[geom.body] * geom.body_from_geom;
        let ours: Vec<DVec3> = points_m.iter().map(|p| pose.transform_point(*p)).collect();
        let mj: Vec<DVec3> = mj["vertices"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| {
                let v: Vec<f64> = v
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect();
                DVec3::new(v[0], v[1], v[2])
            })
            .collect();
        // MuJoCo keeps mesh vertices in single precision (mesh_vert is float32): a few 1e-9 m
        // at the forearm's 0.2 m from its centre.
        let off = hull_difference(&ours, &mj);
        assert!(off < 1e-7, "{body}: hulls {off:e} m apart");
    }
    hulls.len()
}

/// The Shadow hand's collision meshes (its distal phalanges and forearm), read as convex hulls,
/// are where MuJoCo puts them, read from the model's files and written back as handplan's inline
/// hulls.
#[test]
#[ignore = "needs python3 with the mujoco package (tools/requirements-mujoco.txt)"]
fn the_shadow_hands_collision_hulls_are_where_mujoco_puts_its_meshes() {
    let path = real_hand("shadow_hand/right_hand.xml");
    let mut tree = from_mjcf_str(&std::fs::read_to_string(&path).unwrap(), "right_hand.xml")
        .expect("handplan reads it");
    handplan::tree::mesh::resolve_meshes(&mut tree, path.parent().unwrap(), "right_hand.xml")
        .expect("its collision meshes are carried");
    assert_eq!(hulls_agree_with_mujoco(&tree, &path), 6);
    let dir = std::env::temp_dir().join(format!("handplan-hulls-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let written = dir.join("shadow_hulls.xml");
    std::fs::write(&written, tree.to_mjcf("shadow")).unwrap();
    let back = from_mjcf_str(&std::fs::read_to_string(&written).unwrap(), "back.xml").unwrap();
    let compared = hulls_agree_with_mujoco(&back, &written);
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(compared, 6);
}
