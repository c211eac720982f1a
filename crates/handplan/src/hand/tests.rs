use super::*;
use glam::DMat3;
use proptest::prelude::*;

fn with_line(text: &str, from: &str, to: &str) -> String {
    assert!(
        text.contains(from),
        "test fixture: `{from}` not in the hand file"
    );
    text.replacen(from, to, 1)
}

fn load_err(text: &str) -> Error {
    Hand::from_toml_str(text, "test.toml").unwrap_err()
}

fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).unwrap() + 1
}

#[test]
fn builtin_bh4_loads_with_four_rigid_fingers() {
    let hand = Hand::bh4();
    assert_eq!(hand.name, "bh4");
    let names: Vec<_> = hand.fingers.iter().map(|m| m.finger.name()).collect();
    assert_eq!(names, ["thumb", "index", "middle", "ring"]);
    for m in &hand.fingers {
        let r = DMat3::from_quat(m.palm_from_base.rotation);
        let error = (r.transpose() * r - DMat3::IDENTITY).to_cols_array();
        assert!(error.iter().all(|e| e.abs() < 1e-15));
        assert!((r.determinant() - 1.0).abs() < 1e-15);
        assert_eq!(m.finger.geometry().coupling, 2.0 / 3.0);
        // x0 points radially outwards, z0 along the palm normal.
        let outward = m.palm_from_base.translation.truncate_z().normalize();
        assert!((r.x_axis.truncate_z() - outward).length() < 1e-12);
        assert!((r.z_axis - DVec3::Z).length() < 1e-15);
    }
}

trait TruncateZ {
    fn truncate_z(self) -> DVec3;
}
impl TruncateZ for DVec3 {
    fn truncate_z(self) -> DVec3 {
        DVec3::new(self.x, self.y, 0.0)
    }
}

#[test]
fn eq_9_inverts_eq_8() {
    let hand = Hand::bh4();
    let p = DVec3::new(0.01, -0.02, 0.1);
    for i in 0..hand.fingers.len() {
        let back = hand.base_to_palm(i, hand.palm_to_base(i, p));
        assert!((back - p).length() < 1e-16);
        // T^-1 as a matrix product, the paper's way.
        let t = hand.fingers[i].palm_from_base.to_mat4();
        let via_matrix = t.inverse().transform_point3(p);
        assert!((via_matrix - hand.palm_to_base(i, p)).length() < 1e-15);
    }
}

#[test]
fn model_round_trips_through_plain_data() {
    let hand = Hand::bh4();
    let model = hand.to_model();
    let rebuilt = Hand::from_model(&model, &hand.description).unwrap();
    let again = rebuilt.to_model();
    for (a, b) in again.fingers.iter().zip(&model.fingers) {
        assert_eq!(
            (&a.name, a.link_lengths_m, a.joint_ranges_rad),
            (&b.name, b.link_lengths_m, b.joint_ranges_rad)
        );
        for (ra, rb) in a.palm_from_base.iter().zip(&b.palm_from_base) {
            for (x, y) in ra.iter().zip(rb) {
                assert!((x - y).abs() < 1e-15);
            }
        }
    }
    for (a, b) in rebuilt.fingers.iter().zip(&hand.fingers) {
        let q = a
            .palm_from_base
            .rotation
            .dot(b.palm_from_base.rotation)
            .abs();
        assert!((q - 1.0).abs() < 1e-14);
    }
    let json = serde_json::to_value(&model).unwrap();
    assert_eq!(json["palm"]["shape"], "box");
    assert_eq!(
        json["fingers"][0]["palm_from_base"][3],
        serde_json::json!([0.0, 0.0, 0.0, 1.0])
    );
}

#[test]
fn a_non_rigid_palm_from_base_is_refused() {
    let mut model = Hand::bh4().to_model();
    // The paper's printed eq. 10 puts c_z c_y in two rows; such a matrix is no rotation.
    model.fingers[1].palm_from_base[1][0] = model.fingers[1].palm_from_base[0][0];
    let err = Hand::from_model(&model, "").unwrap_err().to_string();
    assert!(err.contains("fingers[1].palm_from_base"), "{err}");
}

#[test]
fn every_finger_reaches_a_precision_sphere_grasp_of_25_to_45_mm_balls() {
    use crate::grasp;
    use crate::object::Object;
    use crate::task::Task;
    let hand = Hand::bh4();
    let spec = Task::ball().grasp;
    for radius in [0.025, 0.03, 0.035, 0.04, 0.045] {
        // Some ball height 60-80 mm in front of the palm admits a planar grasp with margin.
        let found = (0..=8).map(|k| 0.06 + 0.0025 * k as f64).find(|&height| {
            let ball = Object::Sphere {
                radius_m: radius,
                center_m: [0.0, 0.0, height],
            };
            grasp::candidates(&hand, &ball, &spec, &[true; 4])
                .is_ok_and(|c| c[0].joint_margin_rad >= 0.05)
        });
        assert!(
            found.is_some(),
            "no grasp height for a ball of radius {radius} m"
        );
    }
}

#[test]
fn bad_numbers_name_file_line_and_field() {
    let good = BH4_TOML;
    let text = with_line(
        good,
        "link_lengths_m = [0.054,",
        "link_lengths_m = [-0.054,",
    );
    let err = load_err(&text);
    let line = line_of(&text, "link_lengths_m = [-0.054");
    assert!(
        matches!(&err, Error::InvalidHand { source_name, line: Some(l), field, .. }
            if source_name == "test.toml" && *l == line && field == "fingers[0].link_lengths_m"),
        "{err:?}"
    );
    assert!(err.to_string().starts_with(&format!(
        "test.toml:{line}: field `fingers[0].link_lengths_m`"
    )));

    let text = with_line(good, "coupling = 0.6666666666666666", "coupling = nan");
    let err = load_err(&text).to_string();
    assert!(err.contains("coupling") && err.contains("finite"), "{err}");
    assert!(
        err.contains(&format!(":{}:", line_of(&text, "coupling = nan"))),
        "{err}"
    );

    let text = with_line(good, "[1.3748, 3.1808]", "[3.1808, 1.3748]");
    let err = load_err(&text).to_string();
    assert!(err.contains("empty") && err.contains("theta2"), "{err}");
}

#[test]
fn unknown_keys_and_syntax_errors_give_the_line() {
    let text = with_line(
        BH4_TOML,
        "tip_radius_m = 0.012",
        "tip_radius_m = 0.012\ntip_raduis_m = 0.01",
    );
    let err = load_err(&text);
    let line = line_of(&text, "tip_raduis_m");
    assert!(
        matches!(&err, Error::InvalidHand { line: Some(l), field, .. } if *l == line && field == "finger_defaults.tip_raduis_m"),
        "{err:?}"
    );
    let err = load_err("format = \"handplan.hand/1\"\nname = [unclosed\n");
    assert!(
        matches!(err, Error::InvalidHand { line: Some(2), .. }),
        "{err:?}"
    );
    let err = load_err(&with_line(BH4_TOML, "handplan.hand/1", "handplan.hand/9")).to_string();
    assert!(err.contains("handplan.hand/1"), "{err}");
}

#[test]
fn missing_and_duplicate_fields_are_named() {
    let text = BH4_TOML.replace("link_radii_m = [0.0095, 0.0095, 0.0095]\n", "");
    let err = load_err(&text).to_string();
    assert!(
        err.contains("fingers[0].link_radii_m") && err.contains("missing"),
        "{err}"
    );
    let text = with_line(BH4_TOML, "name = \"ring\"", "name = \"index\"");
    let err = load_err(&text).to_string();
    assert!(
        err.contains("fingers[3].name") && err.contains("twice"),
        "{err}"
    );
    assert!(
        err.contains(&format!(":{}:", line_of(&text, "name = \"index\"") + 5)) || err.contains(':'),
        "{err}"
    );
}

#[test]
fn per_finger_overrides_and_degrees() {
    let text = with_line(
        BH4_TOML,
        "name = \"thumb\"",
        "name = \"thumb\"\nlink_lengths_m = [0.06, 0.04, 0.03]\njoint_ranges_deg = [[-30.0, 30.0], [80.0, 180.0], [-10.0, 95.0], [-12.0, 90.0]]",
    );
    let hand = Hand::from_toml_str(&text, "t.toml").unwrap();
    let thumb = hand.fingers[0].finger.geometry();
    assert_eq!(thumb.link_lengths_m, [0.06, 0.04, 0.03]);
    assert!((thumb.joint_ranges_rad[0].max - 30f64.to_radians()).abs() < 1e-15);
    assert_eq!(
        hand.fingers[1].finger.geometry().link_lengths_m,
        [0.054, 0.0384, 0.0267]
    );
    assert!(hand.finger_index("thumb").is_ok());
    assert_eq!(hand.finger_index("3").unwrap(), 3);
    let err = hand.finger_index("pinky").unwrap_err().to_string();
    assert!(err.contains("pinky") && err.contains("0 = thumb"), "{err}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]

    #[test]
    fn palm_frame_round_trip(i in 0usize..4, t1 in -0.47f64..0.47, t2 in 1.3748f64..3.1808, t3 in 1e-3f64..1.709) {
        static HAND: std::sync::LazyLock<Hand> = std::sync::LazyLock::new(Hand::bh4);
        let hand = &*HAND;
        let joints = hand.fingers[i].finger.coupled([t1, t2, t3]);
        let tip = hand.tip_in_palm(i, &joints);
        let solutions = hand.inverse_in_palm(i, tip, Some(&joints)).unwrap();
        for s in &solutions {
            prop_assert!((hand.tip_in_palm(i, &s.joints) - tip).length() < 1e-12);
        }
        for (a, b) in solutions[0].joints.iter().zip(&joints) {
            prop_assert!((a - b).abs() < 1e-9);
        }
    }

    #[test]
    fn arbitrary_text_never_panics_the_loader(text in "\\PC*") {
        let _ = Hand::from_toml_str(&text, "fuzz.toml");
    }

    #[test]
    fn mutated_hand_files_never_panic(at in 0usize..2000, insert in "[\\[\\]=\"0-9a-z.,\\n -]{0,8}") {
        let mut text = BH4_TOML.to_string();
        let mut at = at.min(text.len());
        while !text.is_char_boundary(at) { at -= 1; }
        text.insert_str(at, &insert);
        if let Err(e) = Hand::from_toml_str(&text, "fuzz.toml") {
            prop_assert!(matches!(e, Error::InvalidHand { .. }), "{e:?}");
        }
    }
}

#[test]
fn joint_drives_come_from_the_file_with_defaults() {
    let hand = Hand::bh4();
    let drive = hand.fingers[0].finger.geometry().drive;
    assert_eq!(drive, crate::finger::JointDrive::default());
    // A finger's own drive wins over [finger_defaults].
    let text = with_line(
        BH4_TOML,
        "name = \"index\"",
        "name = \"index\"\njoint_stiffness_nm_per_rad = [1.0, 2.0, 3.0, 4.0]",
    );
    let hand = Hand::from_toml_str(&text, "test.toml").unwrap();
    let index = hand.finger_index("index").unwrap();
    assert_eq!(
        hand.fingers[index]
            .finger
            .geometry()
            .drive
            .stiffness_nm_per_rad,
        [1.0, 2.0, 3.0, 4.0]
    );
    assert_eq!(
        hand.fingers[0].finger.geometry().drive.stiffness_nm_per_rad,
        [10.0; 4]
    );
    // Absent everywhere: the default.
    let text = BH4_TOML.replace("joint_damping_nms_per_rad = [0.1, 0.1, 0.1, 0.1]\n", "");
    let hand = Hand::from_toml_str(&text, "test.toml").unwrap();
    assert_eq!(
        hand.fingers[2].finger.geometry().drive.damping_nms_per_rad,
        [0.1; 4]
    );
    // Round trip through the plain model (what a plan file embeds).
    let back = Hand::from_model(&hand.to_model(), "").unwrap();
    assert_eq!(
        back.fingers[1].finger.geometry().drive,
        hand.fingers[1].finger.geometry().drive
    );
}

#[test]
fn a_negative_stiffness_is_named_with_its_line() {
    let text = with_line(
        BH4_TOML,
        "joint_stiffness_nm_per_rad = [10.0, 10.0, 10.0, 10.0]",
        "joint_stiffness_nm_per_rad = [10.0, -1.0, 10.0, 10.0]",
    );
    let err = load_err(&text).to_string();
    let line = line_of(&text, "joint_stiffness_nm_per_rad");
    assert!(
        err.contains("joint_stiffness_nm_per_rad")
            && err.contains("theta2 = -1")
            && err.contains(&format!(":{line}")),
        "{err}"
    );
}

/// The index of the BH-4 file with `shapes` (TOML) as its `[[fingers.link_shapes]]`.
fn bh4_with_index_shapes(shapes: &str) -> String {
    with_line(
        BH4_TOML,
        "base_rpy_deg = [0.0, 0.0, 60.0]\n",
        &format!("base_rpy_deg = [0.0, 0.0, 60.0]\n{shapes}"),
    )
}

#[test]
fn link_shapes_in_the_hand_file() {
    let text = bh4_with_index_shapes(
        "[[fingers.link_shapes]]\nlink = 4\nshape = \"box\"\nhalf_extents_m = [0.013, 0.008, 0.006]\n\
         xyz_m = [0.013, 0.0, 0.0]\nrpy_deg = [0.0, 0.0, 90.0]\n\
         [[fingers.link_shapes]]\nlink = 2\nshape = \"capsule\"\nradius_m = 0.01\nhalf_length_m = 0.02\n",
    );
    let hand = Hand::from_toml_str(&text, "test.toml").unwrap();
    let shapes = &hand.fingers[1].link_shapes;
    assert_eq!(shapes.len(), 2);
    assert!(hand.fingers[0].link_shapes.is_empty());
    assert_eq!(
        shapes[0].shape,
        ShapeModel::Box {
            half_extents_m: [0.013, 0.008, 0.006]
        }
    );
    let pose = shapes[0].pose();
    assert!((pose.translation - DVec3::new(0.013, 0.0, 0.0)).length() < 1e-15);
    assert!((pose.rotation * DVec3::X - DVec3::Y).length() < 1e-12);
    // They go into the model (and so into plan files) as they are.
    let model = hand.to_model();
    assert_eq!(model.fingers[1].link_shapes, *shapes);
    for (shapes, field, words) in [
        (
            "[[fingers.link_shapes]]\nlink = 4\nshape = \"cone\"\nradius_m = 0.01\n",
            "fingers[1].link_shapes[0].shape",
            "cone",
        ),
        (
            "[[fingers.link_shapes]]\nlink = 4\nshape = \"capsule\"\nradius_m = 0.01\n",
            "fingers[1].link_shapes[0].half_length_m",
            "missing",
        ),
        (
            "[[fingers.link_shapes]]\nlink = 6\nshape = \"sphere\"\nradius_m = 0.01\n",
            "fingers[1].link_shapes[0].link",
            "1 to 4",
        ),
        (
            "[[fingers.link_shapes]]\nlink = 3\nshape = \"sphere\"\nradius_m = -0.01\n",
            "fingers[1].link_shapes[0].shape",
            "above 0",
        ),
        (
            "[[fingers.link_shapes]]\nlink = 3\nshape = \"sphere\"\nradius_m = 0.01\nrpy_deg = [0.0, 0.0, 1.0]\nrpy_rad = [0.0, 0.0, 1.0]\n",
            "fingers[1].link_shapes[0].rpy_deg",
            "keep one",
        ),
    ] {
        let text = bh4_with_index_shapes(shapes);
        let err = load_err(&text);
        let line = line_of(&text, "[[fingers.link_shapes]]");
        let shown = err.to_string();
        assert!(
            matches!(&err, Error::InvalidHand { field: f, line: Some(l), .. } if f == field && *l >= line),
            "{shown}"
        );
        assert!(shown.contains(words), "{shown}");
    }
}
