//! The fingers a model shows by itself (`handplan grasp hand.urdf`, no hand file): a fingertip is
//! a body that ends a chain (no body hangs from it) and carries a colliding sphere, which
//! becomes the fingertip's semi-ball; the palm is the deepest body every fingertip hangs from. A
//! model whose tips are meshes or boxes (the Shadow's, the LEAP's) needs an MJCF hand file
//! ([`super::sidecar`]) to say where its semi-balls are.

use super::paper_finger::TreeFingerSpec;
use super::{GeomShape, KinematicTree};
use crate::error::{Error, Result};

/// A hand found on a model: its palm body and its fingers, with what was passed over.
#[derive(Debug, Clone, PartialEq)]
pub struct FoundHand {
    /// The palm body's name.
    pub palm_body: String,
    /// The fingers, in the model's order of their tips.
    pub fingers: Vec<TreeFingerSpec>,
    /// Per end body that is not a fingertip, why; and what was taken for the fingers.
    pub notes: Vec<String>,
}

/// The fingers of `tree` found as [the module](self) says; `source_name` names the model in
/// errors. A finger's name is its tip body's, without a trailing `_tip`.
///
/// Errors ([`Error::InvalidHand`]): fewer than two fingertips (with each end body and why it is
/// not one), or fingertips that share no body to be the palm.
///
/// ```
/// use handplan::tree::{found_hand::find_fingers, mjcf::from_mjcf_str};
/// let tree = from_mjcf_str(r#"<mujoco><worldbody><body name="palm">
///   <body name="a"><joint name="ja" axis="0 1 0"/><body name="a_tip" pos="0 0 0.05">
///     <geom type="sphere" size="0.01"/></body></body>
///   <body name="b" pos="0.03 0 0"><joint name="jb" axis="0 1 0"/><body name="b_tip" pos="0 0 0.05">
///     <geom type="sphere" size="0.01"/></body></body>
///   </body></worldbody></mujoco>"#, "two.xml").unwrap();
/// let found = find_fingers(&tree, "two.xml").unwrap();
/// assert_eq!(found.palm_body, "palm");
/// let names: Vec<_> = found.fingers.iter().map(|f| f.name.as_str()).collect();
/// assert_eq!(names, ["a", "b"]);
/// ```
pub fn find_fingers(tree: &KinematicTree, source_name: &str) -> Result<FoundHand> {
    let refuse = |reason: String| Error::InvalidHand {
        source_name: source_name.to_string(),
        line: None,
        field: "(fingers)".into(),
        reason,
    };
    let has_child: Vec<bool> = (0..tree.bodies.len())
        .map(|b| tree.bodies.iter().any(|c| c.parent == Some(b)))
        .collect();
    let mut tips = Vec::new();
    let mut notes = Vec::new();
    for (b, body) in tree.bodies.iter().enumerate() {
        if has_child[b] {
            continue;
        }
        let sphere = tree.geoms.iter().find_map(|g| match g.shape {
            GeomShape::Sphere { radius_m } if g.body == b && g.collides => {
                Some((g.body_from_geom.translation, radius_m))
            }
            _ => None,
        });
        let moves = !tree.chain_of(b).is_empty();
        match sphere {
            Some(_) if !moves => notes.push(format!(
                "`{}`: not a fingertip: no joint moves it",
                body.name
            )),
            Some((point, radius)) => tips.push((b, point, radius)),
            None => notes.push(format!(
                "`{}`: not a fingertip: it carries no colliding sphere",
                body.name
            )),
        }
    }
    let hint = "give an MJCF hand file (format = \"handplan.mjcf-hand/1\", `urdf` or `mjcf` = the \
                model) naming the palm body and each fingertip's body, point and radius (see \
                examples/hands/shadow_hand/shadow.toml)";
    if tips.len() < 2 {
        return Err(refuse(format!(
            "has {} fingertip(s) (an end body with a colliding sphere), a hand needs two: {}; {hint}",
            tips.len(),
            if notes.is_empty() {
                "no end bodies".to_string()
            } else {
                notes.join("; ")
            }
        )));
    }
    // The palm: the deepest body on every tip's chain from the root.
    let chains: Vec<Vec<usize>> = tips.iter().map(|&(b, ..)| bodies_above(tree, b)).collect();
    let shared = (0..)
        .take_while(|&k| chains.iter().all(|c| c.len() > k && c[k] == chains[0][k]))
        .count();
    if shared == 0 {
        return Err(refuse(format!(
            "its fingertips {} hang from no common body to be the palm; {hint}",
            tips.iter()
                .map(|&(b, ..)| format!("`{}`", tree.bodies[b].name))
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    let palm = chains[0][shared - 1];
    let fingers: Vec<TreeFingerSpec> = tips
        .iter()
        .map(|&(b, point, radius)| {
            let body = &tree.bodies[b].name;
            let name = body
                .strip_suffix("_tip")
                .filter(|n| !n.is_empty())
                .unwrap_or(body);
            TreeFingerSpec {
                name: name.to_string(),
                tip_body: body.clone(),
                tip_point_m: point,
                tip_radius_m: radius,
                coupling: None,
                link_radii_m: [radius; 3],
            }
        })
        .collect();
    notes.push(format!(
        "the palm is `{}` and the fingers are the chains to the end bodies that carry a sphere: \
         {} (give an MJCF hand file to choose others)",
        tree.bodies[palm].name,
        fingers
            .iter()
            .map(|f| format!("`{}`", f.tip_body))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    Ok(FoundHand {
        palm_body: tree.bodies[palm].name.clone(),
        fingers,
        notes,
    })
}

/// The bodies from the root down to `body`, itself last.
fn bodies_above(tree: &KinematicTree, body: usize) -> Vec<usize> {
    let mut chain = vec![body];
    while let Some(parent) = tree.bodies[chain[chain.len() - 1]].parent {
        chain.push(parent);
    }
    chain.reverse();
    chain
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tree::mjcf::from_mjcf_str;

    fn tree(fingers: &str) -> KinematicTree {
        from_mjcf_str(
            &format!(
                r#"<mujoco><worldbody><body name="palm">{fingers}</body></worldbody></mujoco>"#
            ),
            "t.xml",
        )
        .unwrap()
    }

    const FINGER: &str = r#"<body name="NAME"><joint name="jNAME" axis="0 1 0"/>
        <body name="NAME_tip" pos="0 0 0.05"><geom type="sphere" size="0.01" pos="0 0 0.002"/></body></body>"#;

    #[test]
    fn tips_are_end_bodies_with_a_sphere_and_the_palm_their_deepest_common_body() {
        let t = tree(&format!(
            "{}{}<body name=\"bump\"><geom type=\"box\" size=\"0.01 0.01 0.01\"/></body>",
            FINGER.replace("NAME", "index"),
            FINGER.replace("NAME", "thumb")
        ));
        let found = find_fingers(&t, "t.xml").unwrap();
        assert_eq!(found.palm_body, "palm");
        assert_eq!(found.fingers.len(), 2);
        assert_eq!(found.fingers[0].name, "index");
        assert_eq!(found.fingers[0].tip_body, "index_tip");
        assert_eq!(found.fingers[0].tip_point_m.z, 0.002);
        assert_eq!(found.fingers[1].tip_radius_m, 0.01);
        assert!(
            found.notes.iter().any(|n| n.contains("`bump`")),
            "{:?}",
            found.notes
        );
    }

    #[test]
    fn a_model_without_two_fingertips_is_refused_naming_its_end_bodies_and_the_fix() {
        let t = tree(&format!(
            "{}<body name=\"pad\"><joint name=\"jp\" axis=\"1 0 0\"/><geom type=\"box\" size=\"0.01 0.01 0.01\"/></body>",
            FINGER.replace("NAME", "index")
        ));
        let e = find_fingers(&t, "t.xml").unwrap_err().to_string();
        assert!(
            e.contains("t.xml") && e.contains("`pad`") && e.contains("mjcf-hand"),
            "{e}"
        );
        // A sphere no joint moves is not a fingertip.
        let t = tree(&format!(
            "{}<body name=\"knob\"><geom type=\"sphere\" size=\"0.01\"/></body>",
            FINGER.replace("NAME", "index")
        ));
        let e = find_fingers(&t, "t.xml").unwrap_err().to_string();
        assert!(
            e.contains("`knob`: not a fingertip: no joint moves it"),
            "{e}"
        );
    }
}
