//! Cutkosky's grasp taxonomy (IEEE Trans. Robotics and Automation 5(3), 1989) as data, and the
//! "experience method" that chooses a grasp from the object, the hand and the task.
//!
//! Numbering follows Cutkosky's Fig. 4. The paper (IMECE2007-41683) says it adopts "the 14th
//! grasping type of the Precision grasping model" for a ball held by all four fingertips in one
//! plane; in Cutkosky's numbering that grasp is #13, precision sphere, while #14 is the tripod
//! (thumb and two fingers). Both are selectable: `auto` picks #13 for a ball and a hand of four or
//! more fingers, and #14 when the hand has three.

use serde::{Deserialize, Serialize};

/// Power or precision (Cutkosky's first split).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GraspClass {
    /// Stability and security first: the palm and the inner finger surfaces hold the object.
    Power,
    /// Dexterity and sensitivity first: the fingertips hold the object.
    Precision,
}

/// The object shape a grasp type is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShapeClass {
    /// Long objects (handles, rods).
    Prismatic,
    /// Discs and spheres.
    Circular,
    /// Flat or thin objects (lateral pinch).
    Flat,
    /// Pushing or hooking without enclosing.
    NonPrehensile,
}

/// One grasp type of the taxonomy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct GraspType {
    /// Cutkosky's number (1-16).
    pub id: u8,
    /// Cutkosky's name.
    pub name: &'static str,
    /// Power or precision.
    pub class: GraspClass,
    /// The object shape it is for.
    pub shape: ShapeClass,
    /// Fingers in contact, the thumb included (0 when the palm or the whole hand does the work).
    pub fingers: u8,
}

/// Cutkosky's sixteen grasp types.
pub const TAXONOMY: [GraspType; 16] = [
    grasp(
        1,
        "large diameter",
        GraspClass::Power,
        ShapeClass::Prismatic,
        0,
    ),
    grasp(
        2,
        "small diameter",
        GraspClass::Power,
        ShapeClass::Prismatic,
        0,
    ),
    grasp(
        3,
        "medium wrap",
        GraspClass::Power,
        ShapeClass::Prismatic,
        0,
    ),
    grasp(
        4,
        "adducted thumb",
        GraspClass::Power,
        ShapeClass::Prismatic,
        0,
    ),
    grasp(5, "light tool", GraspClass::Power, ShapeClass::Prismatic, 0),
    grasp(
        6,
        "thumb-4 finger",
        GraspClass::Precision,
        ShapeClass::Prismatic,
        5,
    ),
    grasp(
        7,
        "thumb-3 finger",
        GraspClass::Precision,
        ShapeClass::Prismatic,
        4,
    ),
    grasp(
        8,
        "thumb-2 finger",
        GraspClass::Precision,
        ShapeClass::Prismatic,
        3,
    ),
    grasp(
        9,
        "thumb-index finger",
        GraspClass::Precision,
        ShapeClass::Prismatic,
        2,
    ),
    grasp(10, "power disk", GraspClass::Power, ShapeClass::Circular, 0),
    grasp(
        11,
        "power sphere",
        GraspClass::Power,
        ShapeClass::Circular,
        0,
    ),
    grasp(
        12,
        "precision disk",
        GraspClass::Precision,
        ShapeClass::Circular,
        0,
    ),
    grasp(
        13,
        "precision sphere",
        GraspClass::Precision,
        ShapeClass::Circular,
        0,
    ),
    grasp(14, "tripod", GraspClass::Precision, ShapeClass::Circular, 3),
    grasp(
        15,
        "platform",
        GraspClass::Power,
        ShapeClass::NonPrehensile,
        0,
    ),
    grasp(16, "lateral pinch", GraspClass::Power, ShapeClass::Flat, 2),
];

const fn grasp(
    id: u8,
    name: &'static str,
    class: GraspClass,
    shape: ShapeClass,
    fingers: u8,
) -> GraspType {
    GraspType {
        id,
        name,
        class,
        shape,
        fingers,
    }
}

/// A grasp type by number or by name (case and `-`/`_`/space insensitive).
pub fn find(key: &str) -> Option<GraspType> {
    let normal = |s: &str| {
        s.to_ascii_lowercase()
            .replace(['-', '_'], " ")
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ")
    };
    let key = key.trim();
    if let Ok(id) = key.parse::<u8>() {
        return TAXONOMY.iter().copied().find(|g| g.id == id);
    }
    let wanted = normal(key);
    TAXONOMY.iter().copied().find(|g| normal(g.name) == wanted)
}

/// What the experience method looks at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspRequest {
    /// The object's shape class.
    pub shape: ShapeClass,
    /// The object's largest dimension (m).
    pub size_m: f64,
    /// The hand's finger count.
    pub hand_fingers: usize,
    /// The task moves the object in the hand (asks for dexterity: a precision grasp).
    pub in_hand_motion: bool,
}

/// The experience method: Cutkosky's tree walked from the task's needs.
///
/// Dexterity (an in-hand operation) or an object small against the hand asks for a precision
/// grasp; a circular object then gets the precision sphere with four or more fingers and the
/// tripod with three.
pub fn choose(request: &GraspRequest) -> Result<GraspType, String> {
    let precision = request.in_hand_motion || request.size_m < 0.12;
    if !precision {
        return Err(format!(
            "a {:.0} mm object held still asks for a power grasp, which handplan does not plan \
             (it plans fingertip grasps); choose a precision type or add an operation",
            request.size_m * 1e3
        ));
    }
    match request.shape {
        ShapeClass::Circular if request.hand_fingers >= 4 => Ok(TAXONOMY[12]),
        ShapeClass::Circular if request.hand_fingers == 3 => Ok(TAXONOMY[13]),
        ShapeClass::Circular => Err(format!(
            "a precision grasp of a sphere needs at least 3 fingers; the hand has {}",
            request.hand_fingers
        )),
        // Precision prismatic: the thumb opposing four, three, two fingers or the index alone
        // (#6-#9), as many as the hand has.
        ShapeClass::Prismatic if request.hand_fingers >= 2 => {
            Ok(TAXONOMY[10 - request.hand_fingers.min(5)])
        }
        ShapeClass::Prismatic => Err(format!(
            "a precision prismatic grasp needs the thumb and at least one finger; the hand has {}",
            request.hand_fingers
        )),
        other => Err(format!(
            "grasps of {other:?} objects are not planned yet; handplan plans spheres, cylinders \
             and boxes"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cylinders_and_boxes_get_the_precision_prismatic_type_for_the_hand() {
        for (fingers, id) in [(5, 6), (6, 6), (4, 7), (3, 8), (2, 9)] {
            let request = GraspRequest {
                shape: ShapeClass::Prismatic,
                size_m: 0.1,
                hand_fingers: fingers,
                in_hand_motion: true,
            };
            let g = choose(&request).unwrap();
            assert_eq!(g.id, id, "{fingers} fingers");
            assert_eq!(g.fingers as usize, fingers.min(5));
        }
    }

    #[test]
    fn sixteen_types_numbered_in_order() {
        for (i, g) in TAXONOMY.iter().enumerate() {
            assert_eq!(g.id as usize, i + 1);
        }
        assert_eq!(find("13").unwrap().name, "precision sphere");
        assert_eq!(find("Precision_Sphere").unwrap().id, 13);
        assert_eq!(find("tripod").unwrap().id, 14);
        assert!(find("17").is_none() && find("pinch grip").is_none());
    }

    #[test]
    fn a_ball_to_be_turned_in_a_four_finger_hand_is_a_precision_sphere() {
        let request = GraspRequest {
            shape: ShapeClass::Circular,
            size_m: 0.07,
            hand_fingers: 4,
            in_hand_motion: true,
        };
        assert_eq!(choose(&request).unwrap().id, 13);
        let three = GraspRequest {
            hand_fingers: 3,
            ..request
        };
        assert_eq!(choose(&three).unwrap().id, 14);
        let heavy = GraspRequest {
            size_m: 0.2,
            in_hand_motion: false,
            ..request
        };
        assert!(choose(&heavy).unwrap_err().contains("power grasp"));
    }
}
