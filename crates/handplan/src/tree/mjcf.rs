//! MJCF (MuJoCo's model format) in: the kinematic tree of a model's `<worldbody>`.
//!
//! Read: `<compiler angle eulerseq>`, `<default>` classes (nested, inherited; their `<joint>`
//! and `<geom>` attributes), bodies with `pos` and any one of `quat`, `axisangle`, `euler`,
//! `xyaxes`, `zaxis`, `childclass`, hinge joints (`class`, `axis`, `pos`, `range`, `limited`,
//! `ref`), geoms (`type` sphere, capsule, cylinder, box, ellipsoid or mesh by name, `size` or
//! `fromto`, `pos`, orientation, `contype`/`conaffinity`: whether it collides), mesh assets
//! (`<asset><mesh>`: `file` under the compiler's `meshdir`, `scale`, its own or its class's; an
//! inline `vertex` list becomes its convex hull at once, files are read by
//! [`super::mesh::resolve_meshes`]), joint
//! equalities (`<equality><joint joint1 joint2 polycoef>`: couplings; other equalities are not
//! read), fixed tendons (`<tendon><fixed><joint joint coef>`: not couplings, see
//! [`KinematicTree::tendon_coupling`]; spatial tendons are not read), and named sites (their
//! positions: fingertip points). Inertials, actuators and the rest do not move bodies and are
//! skipped. Refused with the element, its line and what to change: `<include>`
//! (give one file), `<frame>`, slide, ball and free joints (a hand's fingers turn), malformed or
//! non-finite numbers, zero axes, geoms without the size their type needs.

use std::collections::HashMap;

use glam::{DMat3, DQuat, DVec3};
use glamx::DPose3;
use roxmltree::{Document, Node};

use super::{KinematicTree, TreeBody, TreeJoint};
use crate::error::{Error, Result};
use crate::finger::JointRange;

/// Parses the kinematic tree of an MJCF model; `source_name` (a path) names it in errors.
pub fn from_mjcf_str(text: &str, source_name: &str) -> Result<KinematicTree> {
    let doc = parse_document(text, source_name)?;
    let cx = Context {
        doc: &doc,
        source_name,
    };
    let root = doc.root_element();
    if root.tag_name().name() != "mujoco" {
        return Err(cx.error(
            root,
            "(document)",
            format!(
                "the root element is <{}>; an MJCF model's is <mujoco>",
                root.tag_name().name()
            ),
        ));
    }
    let mut compiler = Compiler::default();
    let mut classes = Classes::default();
    for node in root.descendants().filter(Node::is_element) {
        match node.tag_name().name() {
            "include" => {
                return Err(cx.error(
                    node,
                    "include",
                    "includes other files; give the model as one file".into(),
                ))
            }
            "compiler" => compiler.read(&cx, node)?,
            _ => {}
        }
    }
    for node in root.children().filter(|n| n.has_tag_name("default")) {
        classes.read(&cx, node, None)?;
    }
    for asset in root.children().filter(|n| n.has_tag_name("asset")) {
        for node in asset.children().filter(|n| n.has_tag_name("mesh")) {
            let (name, mesh) = read_mesh_asset(&cx, &classes, node)?;
            compiler.meshes.insert(name, mesh);
        }
    }
    let mut tree = KinematicTree::default();
    for world in root.children().filter(|n| n.has_tag_name("worldbody")) {
        for child in world.children().filter(Node::is_element) {
            read_element(&cx, &compiler, &classes, child, None, None, &mut tree)?;
        }
    }
    for equality in root.children().filter(|n| n.has_tag_name("equality")) {
        for node in equality.children().filter(|n| n.has_tag_name("joint")) {
            let coupling = read_coupling(&cx, &compiler, node, &tree)?;
            tree.couplings.push(coupling);
        }
    }
    // Body by body, as MuJoCo orders them (a body's geoms may follow its child bodies).
    tree.geoms.sort_by_key(|g| g.body);
    for tendon in root.children().filter(|n| n.has_tag_name("tendon")) {
        for node in tendon.children().filter(|n| n.has_tag_name("fixed")) {
            let fixed = read_fixed_tendon(&cx, node, &tree)?;
            tree.tendons.push(fixed);
        }
    }
    Ok(tree)
}

/// An XML robot model's document; `source_name` names it in errors. The XML parser recurses on
/// nesting, so a hostile depth is refused before it runs.
pub(super) fn parse_document<'input>(
    text: &'input str,
    source_name: &str,
) -> Result<Document<'input>> {
    if let Some(at) = too_deep(text) {
        return Err(Error::InvalidHand {
            source_name: source_name.to_string(),
            line: Some(crate::toml_path::line_of(text, at)),
            field: "(document)".into(),
            reason: format!("elements are nested more than {MAX_DEPTH} deep; no robot model is"),
        });
    }
    Document::parse(text).map_err(|e| Error::InvalidHand {
        source_name: source_name.to_string(),
        line: Some(e.pos().row as usize),
        field: "(document)".into(),
        reason: format!("not well-formed XML: {e}"),
    })
}

/// The deepest element nesting read.
const MAX_DEPTH: usize = 200;

/// Where the element nesting of `text` first passes [`MAX_DEPTH`] (a byte offset), by a scan of
/// its tags (comments, declarations and processing instructions skipped; an estimate that never
/// undercounts well-formed XML).
fn too_deep(text: &str) -> Option<usize> {
    let bytes = text.as_bytes();
    let mut depth = 0usize;
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] != b'<' {
            i += 1;
            continue;
        }
        match bytes.get(i + 1) {
            Some(b'/') => depth = depth.saturating_sub(1),
            Some(b'!') | Some(b'?') => {}
            Some(_) => {
                // An opening tag: self-closing when its `>` follows a `/`.
                let end = bytes[i..].iter().position(|&b| b == b'>').map(|e| i + e);
                let closes = end.is_some_and(|e| e > 0 && bytes[e - 1] == b'/');
                if !closes {
                    depth += 1;
                    if depth > MAX_DEPTH {
                        return Some(i);
                    }
                }
            }
            None => {}
        }
        i += 1;
    }
    None
}

pub(super) struct Context<'a, 'input> {
    pub(super) doc: &'a Document<'input>,
    pub(super) source_name: &'a str,
}

impl Context<'_, '_> {
    pub(super) fn error(&self, node: Node<'_, '_>, field: &str, reason: String) -> Error {
        let what = match node.attribute("name") {
            Some(name) => format!("<{} name=\"{name}\">", node.tag_name().name()),
            None => format!("<{}>", node.tag_name().name()),
        };
        Error::InvalidHand {
            source_name: self.source_name.to_string(),
            line: Some(self.doc.text_pos_at(node.range().start).row as usize),
            field: if field.is_empty() {
                what
            } else {
                format!("{what} {field}")
            },
            reason,
        }
    }

    /// `count` finite numbers from attribute `attr` of `node`, if present.
    pub(super) fn numbers<const N: usize>(
        &self,
        node: Node<'_, '_>,
        attr: &str,
    ) -> Result<Option<[f64; N]>> {
        let Some(text) = node.attribute(attr) else {
            return Ok(None);
        };
        parse_numbers::<N>(text)
            .map(Some)
            .map_err(|reason| self.error(node, attr, reason))
    }
}

pub(super) fn parse_numbers<const N: usize>(text: &str) -> std::result::Result<[f64; N], String> {
    let parts: Vec<&str> = text.split_whitespace().collect();
    if parts.len() != N {
        return Err(format!(
            "`{}` has {} numbers; give {N}",
            shown(text),
            parts.len()
        ));
    }
    let mut out = [0.0; N];
    for (slot, part) in out.iter_mut().zip(&parts) {
        let value: f64 = part
            .parse()
            .map_err(|_| format!("`{}` is not a number", shown(part)))?;
        if !value.is_finite() || value.abs() > 1e6 {
            return Err(format!(
                "`{}` is not a finite number of sensible size",
                shown(part)
            ));
        }
        *slot = value;
    }
    Ok(out)
}

fn shown(text: &str) -> String {
    let mut s: String = text.chars().filter(|c| !c.is_control()).take(60).collect();
    if text.chars().count() > 60 {
        s.push_str("...");
    }
    s
}

/// What `<compiler>` says about angles.
struct Compiler {
    /// Angles in degrees (MuJoCo's default) or radians.
    degrees: bool,
    /// `eulerseq`: the axes and whether each turns with the frame (lower case).
    euler_sequence: [(DVec3, bool); 3],
    /// `meshdir` (else `assetdir`): where mesh files are, relative to the model file.
    mesh_dir: Option<String>,
    /// The `<asset><mesh>` elements by name.
    meshes: HashMap<String, MeshAsset>,
}

/// An `<asset><mesh>`: its file (under the mesh directory) or its inline vertices, and scale.
struct MeshAsset {
    file: Option<String>,
    vertices: Option<Vec<DVec3>>,
    scale: DVec3,
}

impl Default for Compiler {
    fn default() -> Self {
        Compiler {
            degrees: true,
            euler_sequence: [(DVec3::X, true), (DVec3::Y, true), (DVec3::Z, true)],
            mesh_dir: None,
            meshes: HashMap::new(),
        }
    }
}

impl Compiler {
    fn read(&mut self, cx: &Context<'_, '_>, node: Node<'_, '_>) -> Result<()> {
        if let Some(dir) = node.attribute("meshdir").or(node.attribute("assetdir")) {
            self.mesh_dir = Some(dir.to_string());
        }
        match node.attribute("angle") {
            None => {}
            Some("degree") => self.degrees = true,
            Some("radian") => self.degrees = false,
            Some(other) => {
                return Err(cx.error(
                    node,
                    "angle",
                    format!("is `{}`; give `degree` or `radian`", shown(other)),
                ))
            }
        }
        if let Some(sequence) = node.attribute("eulerseq") {
            let axes: Vec<(DVec3, bool)> = sequence
                .chars()
                .filter_map(|c| {
                    let axis = match c.to_ascii_lowercase() {
                        'x' => DVec3::X,
                        'y' => DVec3::Y,
                        'z' => DVec3::Z,
                        _ => return None,
                    };
                    Some((axis, c.is_ascii_lowercase()))
                })
                .collect();
            if axes.len() != 3 || sequence.chars().count() != 3 {
                return Err(cx.error(
                    node,
                    "eulerseq",
                    format!(
                        "is `{}`; give three of x, y, z (lower case: about the turning frame)",
                        shown(sequence)
                    ),
                ));
            }
            self.euler_sequence = [axes[0], axes[1], axes[2]];
        }
        Ok(())
    }

    fn angle(&self, value: f64) -> f64 {
        if self.degrees {
            value.to_radians()
        } else {
            value
        }
    }
}

/// The elements whose `<default>` attributes are read.
#[derive(Clone, Copy)]
enum Kind {
    Joint,
    Geom,
    Mesh,
}

/// One `<default>` class: its parent and its `<joint>` and `<geom>` attributes.
struct Class {
    parent: Option<String>,
    joint: HashMap<String, String>,
    geom: HashMap<String, String>,
    mesh: HashMap<String, String>,
}

/// The `<default>` classes.
#[derive(Default)]
struct Classes {
    classes: HashMap<String, Class>,
}

impl Classes {
    fn read(
        &mut self,
        cx: &Context<'_, '_>,
        node: Node<'_, '_>,
        parent: Option<&str>,
    ) -> Result<()> {
        let name = match (node.attribute("class"), parent) {
            (Some(name), _) => name.to_string(),
            (None, None) => "main".to_string(),
            (None, Some(_)) => {
                return Err(cx.error(
                    node,
                    "class",
                    "a nested <default> needs a class name".into(),
                ))
            }
        };
        let attributes = |tag: &str| -> HashMap<String, String> {
            node.children()
                .filter(|n| n.has_tag_name(tag))
                .flat_map(|n| {
                    n.attributes()
                        .map(|a| (a.name().to_string(), a.value().to_string()))
                })
                .collect()
        };
        let class = Class {
            parent: parent.map(str::to_string),
            joint: attributes("joint"),
            geom: attributes("geom"),
            mesh: attributes("mesh"),
        };
        self.classes.insert(name.clone(), class);
        for child in node.children().filter(|n| n.has_tag_name("default")) {
            self.read(cx, child, Some(&name))?;
        }
        Ok(())
    }

    /// Attribute `attr` of the element `node` (a `kind`) of class `class`: its own, else its
    /// class's (and that class's parents').
    fn attribute<'a>(
        &'a self,
        node: Node<'a, '_>,
        class: &str,
        kind: Kind,
        attr: &str,
    ) -> Option<&'a str> {
        if let Some(value) = node.attribute(attr) {
            return Some(value);
        }
        self.class_attribute(class, kind, attr)
    }

    /// Attribute `attr` of a `kind` in class `class` (or its parents').
    fn class_attribute<'a>(&'a self, class: &str, kind: Kind, attr: &str) -> Option<&'a str> {
        let mut current = Some(class);
        let mut guard = 0;
        while let Some(name) = current {
            let c = self.classes.get(name)?;
            let attrs = match kind {
                Kind::Joint => &c.joint,
                Kind::Geom => &c.geom,
                Kind::Mesh => &c.mesh,
            };
            if let Some(value) = attrs.get(attr) {
                return Some(value.as_str());
            }
            current = c.parent.as_deref();
            guard += 1;
            if guard > 64 {
                return None;
            }
        }
        None
    }
}

/// An `<asset><mesh>`: its name (else its file's name without directory and extension) and
/// what it holds (`file`, or inline `vertex`; `scale`, its own or its class's).
fn read_mesh_asset(
    cx: &Context<'_, '_>,
    classes: &Classes,
    node: Node<'_, '_>,
) -> Result<(String, MeshAsset)> {
    let class = node.attribute("class").unwrap_or("main");
    if node.attribute("class").is_some() && !classes.classes.contains_key(class) {
        return Err(cx.error(
            node,
            "class",
            format!("is `{}`, which no <default> defines", shown(class)),
        ));
    }
    let attribute = |attr: &str| classes.attribute(node, class, Kind::Mesh, attr);
    let scale = match attribute("scale") {
        Some(text) => {
            let values = parse_numbers::<3>(text).map_err(|r| cx.error(node, "scale", r))?;
            DVec3::from_array(values)
        }
        None => DVec3::ONE,
    };
    let file = node.attribute("file").map(str::to_string);
    let vertices = match node.attribute("vertex") {
        None => None,
        Some(text) => {
            let words: Vec<&str> = text.split_whitespace().collect();
            if words.len() % 3 != 0 || words.is_empty() {
                return Err(cx.error(
                    node,
                    "vertex",
                    format!("has {} numbers; give three per vertex", words.len()),
                ));
            }
            let mut points = Vec::with_capacity(words.len() / 3);
            for xyz in words.chunks_exact(3) {
                let p =
                    parse_numbers::<3>(&xyz.join(" ")).map_err(|r| cx.error(node, "vertex", r))?;
                points.push(DVec3::from_array(p));
            }
            Some(points)
        }
    };
    let name = match (node.attribute("name"), &file) {
        (Some(name), _) => name.to_string(),
        (None, Some(file)) => std::path::Path::new(file)
            .file_stem()
            .map_or_else(|| file.clone(), |s| s.to_string_lossy().into_owned()),
        (None, None) => {
            return Err(cx.error(
                node,
                "",
                "has neither a name nor a file; give one of them".into(),
            ))
        }
    };
    Ok((
        name,
        MeshAsset {
            file,
            vertices,
            scale,
        },
    ))
}

/// Reads `node` (a child of the world or of body `parent`) into the tree.
fn read_element(
    cx: &Context<'_, '_>,
    compiler: &Compiler,
    classes: &Classes,
    node: Node<'_, '_>,
    parent: Option<usize>,
    childclass: Option<&str>,
    tree: &mut KinematicTree,
) -> Result<()> {
    match node.tag_name().name() {
        "body" => {}
        "frame" => {
            return Err(cx.error(
                node,
                "",
                "<frame> is not read yet; put its pos and orientation on its bodies".into(),
            ))
        }
        "freejoint" => {
            return Err(cx.error(
                node,
                "",
                "a free joint moves a whole body; a hand's model is fixed to its base".into(),
            ))
        }
        _ => return Ok(()),
    }
    let index = tree.bodies.len();
    let name = node
        .attribute("name")
        .map_or_else(|| format!("body{index}"), str::to_string);
    let position = cx
        .numbers::<3>(node, "pos")?
        .map_or(DVec3::ZERO, DVec3::from_array);
    let rotation = orientation(cx, compiler, node, &|a| node.attribute(a))?;
    let childclass = node.attribute("childclass").or(childclass);
    tree.bodies.push(TreeBody {
        name,
        parent,
        parent_from_body: DPose3::from_parts(position, rotation),
        joints: Vec::new(),
    });
    for child in node.children().filter(Node::is_element) {
        match child.tag_name().name() {
            "joint" => {
                let joint = read_joint(cx, compiler, classes, child, index, childclass, tree)?;
                tree.bodies[index].joints.push(tree.joints.len());
                tree.joints.push(joint);
            }
            "body" | "frame" | "freejoint" => {
                read_element(cx, compiler, classes, child, Some(index), childclass, tree)?
            }
            "geom" => {
                if let Some(geom) = read_geom(cx, compiler, classes, child, index, childclass)? {
                    tree.geoms.push(geom);
                }
            }
            "site" => {
                if let Some(name) = child.attribute("name") {
                    let pos_m = cx
                        .numbers::<3>(child, "pos")?
                        .map_or(DVec3::ZERO, DVec3::from_array);
                    tree.sites.push(super::TreeSite {
                        name: name.to_string(),
                        body: index,
                        pos_m,
                    });
                }
            }
            _ => {}
        }
    }
    Ok(())
}

/// The class of an element: its own, else its body's `childclass`, else `main`.
fn element_class<'a>(
    cx: &Context<'_, '_>,
    classes: &Classes,
    node: Node<'a, '_>,
    childclass: Option<&'a str>,
) -> Result<&'a str> {
    let class = node.attribute("class").or(childclass).unwrap_or("main");
    if node.attribute("class").is_some() && !classes.classes.contains_key(class) {
        return Err(cx.error(
            node,
            "class",
            format!(
                "names the class `{}`, which no <default> defines",
                shown(class)
            ),
        ));
    }
    Ok(class)
}

/// A `<geom>` of body `body`: its shape (MuJoCo's `size` for its type, or `fromto`), its frame
/// in the body's and whether it collides (`contype`/`conaffinity`); each attribute its own or its
/// class's (an orientation given on the geom replaces its class's).
fn read_geom(
    cx: &Context<'_, '_>,
    compiler: &Compiler,
    classes: &Classes,
    node: Node<'_, '_>,
    body: usize,
    childclass: Option<&str>,
) -> Result<Option<super::TreeGeom>> {
    use super::GeomShape;
    let class = element_class(cx, classes, node, childclass)?;
    let attribute = |attr: &str| classes.attribute(node, class, Kind::Geom, attr);
    // A floor or a terrain is not a hand's: a scene's planes, height fields and SDFs are passed.
    if matches!(attribute("type"), Some("plane" | "hfield" | "sdf")) {
        return Ok(None);
    }
    let numbers = |attr: &str| -> Result<Option<Vec<f64>>> {
        let Some(text) = attribute(attr) else {
            return Ok(None);
        };
        let count = text.split_whitespace().count();
        let parsed = match (attr, count) {
            ("size", 1) => parse_numbers::<1>(text).map(|v| v.to_vec()),
            ("size", 2) => parse_numbers::<2>(text).map(|v| v.to_vec()),
            ("fromto", _) => parse_numbers::<6>(text).map(|v| v.to_vec()),
            _ => parse_numbers::<3>(text).map(|v| v.to_vec()),
        };
        parsed
            .map(Some)
            .map_err(|reason| cx.error(node, attr, reason))
    };
    let kind = attribute("type").unwrap_or("sphere");
    let size = numbers("size")?.unwrap_or_default();
    let needs = |n: usize| -> Result<&[f64]> {
        if size.len() < n || size[..n].iter().any(|v| *v <= 0.0) {
            return Err(cx.error(
                node,
                "size",
                format!(
                    "gives {} positive numbers; a {kind} needs {n}",
                    size.iter().filter(|v| **v > 0.0).count()
                ),
            ));
        }
        Ok(&size[..n])
    };
    let mut position = numbers("pos")?.map_or(DVec3::ZERO, |v| DVec3::new(v[0], v[1], v[2]));
    let own_orientation = ORIENTATIONS.iter().any(|a| node.attribute(*a).is_some());
    let mut rotation = if own_orientation {
        orientation(cx, compiler, node, &|a| node.attribute(a))?
    } else {
        orientation(cx, compiler, node, &|a| {
            classes.class_attribute(class, Kind::Geom, a)
        })?
    };
    // fromto: centred between the two points, the geom's z axis along them; MuJoCo turns it
    // to point from the second to the first (its `quatZ2Vec` of from - to), and a box's or an
    // ellipsoid's x and y half sizes are then both its first size.
    let mut half_length = None;
    if let Some(v) = numbers("fromto")? {
        if matches!(kind, "capsule" | "cylinder" | "box" | "ellipsoid") {
            let (from, to) = (DVec3::new(v[0], v[1], v[2]), DVec3::new(v[3], v[4], v[5]));
            let axis = (to - from)
                .try_normalize()
                .ok_or_else(|| cx.error(node, "fromto", "has no length; give two points".into()))?;
            position = (from + to) / 2.0;
            rotation = if axis.z > 1.0 - 1e-14 {
                // Straight down: MuJoCo's half turn is about x.
                DQuat::from_xyzw(1.0, 0.0, 0.0, 0.0)
            } else {
                DQuat::from_rotation_arc(DVec3::Z, -axis)
            };
            half_length = Some((to - from).length() / 2.0);
        }
    }
    let shape = match kind {
        "sphere" => GeomShape::Sphere {
            radius_m: needs(1)?[0],
        },
        "capsule" | "cylinder" => {
            let (radius_m, half_length_m) = match half_length {
                Some(h) => (needs(1)?[0], h),
                None => {
                    let s = needs(2)?;
                    (s[0], s[1])
                }
            };
            if kind == "capsule" {
                GeomShape::Capsule {
                    radius_m,
                    half_length_m,
                }
            } else {
                GeomShape::Cylinder {
                    radius_m,
                    half_length_m,
                }
            }
        }
        "box" | "ellipsoid" => {
            let half = match half_length {
                Some(h) => {
                    let s = needs(1)?;
                    DVec3::new(s[0], s[0], h)
                }
                None => DVec3::from_slice(needs(3)?),
            };
            if kind == "box" {
                GeomShape::Box {
                    half_extents_m: half,
                }
            } else {
                GeomShape::Ellipsoid { radii_m: half }
            }
        }
        "mesh" => {
            let name = attribute("mesh").unwrap_or_default().to_string();
            match compiler.meshes.get(&name) {
                Some(MeshAsset {
                    vertices: Some(vertices),
                    scale,
                    ..
                }) => {
                    let scaled: Vec<DVec3> = vertices.iter().map(|v| *v * *scale).collect();
                    let hull = super::mesh::hull_vertices(&scaled)
                        .map_err(|reason| cx.error(node, "mesh", format!("`{name}` {reason}")))?;
                    GeomShape::Hull {
                        name,
                        points_m: hull.into(),
                    }
                }
                Some(asset) => GeomShape::Mesh {
                    scale: asset.scale,
                    file: asset.file.as_ref().map(|file| match &compiler.mesh_dir {
                        Some(dir) if !file.starts_with('/') => format!("{dir}/{file}"),
                        _ => file.clone(),
                    }),
                    name,
                },
                None => GeomShape::Mesh {
                    name,
                    scale: DVec3::ONE,
                    file: None,
                },
            }
        }
        other => {
            return Err(cx.error(
                node,
                "type",
                format!(
                    "is `{}`; give sphere, capsule, cylinder, box, ellipsoid or mesh (planes, \
                     height fields and SDFs are passed over)",
                    shown(other)
                ),
            ))
        }
    };
    let flag = |attr: &str| -> Result<i64> {
        match attribute(attr) {
            None => Ok(1),
            Some(text) => text
                .trim()
                .parse()
                .map_err(|_| cx.error(node, attr, format!("`{}` is not an integer", shown(text)))),
        }
    };
    let collides = flag("contype")? != 0 || flag("conaffinity")? != 0;
    Ok(Some(super::TreeGeom {
        name: node.attribute("name").unwrap_or_default().to_string(),
        body,
        body_from_geom: DPose3::from_parts(position, rotation),
        shape,
        collides,
    }))
}

fn read_joint(
    cx: &Context<'_, '_>,
    compiler: &Compiler,
    classes: &Classes,
    node: Node<'_, '_>,
    body: usize,
    childclass: Option<&str>,
    tree: &KinematicTree,
) -> Result<TreeJoint> {
    let class = element_class(cx, classes, node, childclass)?;
    let attribute = |attr: &str| classes.attribute(node, class, Kind::Joint, attr);
    match attribute("type").unwrap_or("hinge") {
        "hinge" => {}
        other => {
            return Err(cx.error(
                node,
                "type",
                format!(
                    "is `{}`; a finger's joints are hinges (slide, ball and free joints are not \
                     read)",
                    shown(other)
                ),
            ))
        }
    }
    let numbers = |attr: &str| -> Result<Option<Vec<f64>>> {
        attribute(attr)
            .map(|text| {
                let n = if attr == "range" { 2 } else { 3 };
                let parsed = if n == 2 {
                    parse_numbers::<2>(text).map(|v| v.to_vec())
                } else {
                    parse_numbers::<3>(text).map(|v| v.to_vec())
                };
                parsed.map_err(|reason| cx.error(node, attr, reason))
            })
            .transpose()
    };
    let axis = numbers("axis")?.map_or(DVec3::Z, |v| DVec3::new(v[0], v[1], v[2]));
    if axis.length() < 1e-9 {
        return Err(cx.error(node, "axis", "has no length; give a direction".into()));
    }
    let anchor = numbers("pos")?.map_or(DVec3::ZERO, |v| DVec3::new(v[0], v[1], v[2]));
    let limited = match attribute("limited").unwrap_or("auto") {
        "true" => true,
        "false" => false,
        // MuJoCo's autolimits (the default since 2.3.3): limited where a range is given.
        _ => attribute("range").is_some(),
    };
    let range_rad = match numbers("range")? {
        Some(r) if limited => {
            let (min, max) = (compiler.angle(r[0]), compiler.angle(r[1]));
            if min > max {
                return Err(cx.error(
                    node,
                    "range",
                    "has its lower end above its upper end".into(),
                ));
            }
            Some(JointRange { min, max })
        }
        None if limited => {
            return Err(cx.error(node, "range", "is missing on a limited joint".into()))
        }
        _ => None,
    };
    let reference_rad = match attribute("ref") {
        Some(text) => compiler
            .angle(parse_numbers::<1>(text).map_err(|reason| cx.error(node, "ref", reason))?[0]),
        None => 0.0,
    };
    Ok(TreeJoint {
        name: node
            .attribute("name")
            .map_or_else(|| format!("joint{}", tree.joints.len()), str::to_string),
        body,
        axis: axis.normalize(),
        anchor_m: anchor,
        range_rad,
        reference_rad,
    })
}

/// A fixed tendon: its joints and their coefficients (MuJoCo requires both attributes).
fn read_fixed_tendon(
    cx: &Context<'_, '_>,
    node: Node<'_, '_>,
    tree: &KinematicTree,
) -> Result<super::FixedTendon> {
    let name = node
        .attribute("name")
        .map_or_else(|| format!("tendon{}", tree.tendons.len()), str::to_string);
    let mut joints = Vec::new();
    for part in node.children().filter(|n| n.has_tag_name("joint")) {
        let joint_name = part.attribute("joint").ok_or_else(|| {
            cx.error(
                part,
                "joint",
                "is missing; name the joint the tendon runs over".into(),
            )
        })?;
        let joint = tree.joint(joint_name).ok_or_else(|| {
            cx.error(
                part,
                "joint",
                format!(
                    "names the joint `{}`, which the model does not have",
                    shown(joint_name)
                ),
            )
        })?;
        let [coef] = cx.numbers::<1>(part, "coef")?.ok_or_else(|| {
            cx.error(
                part,
                "coef",
                "is missing; give the joint's coefficient in the tendon's length".into(),
            )
        })?;
        joints.push((joint, coef));
    }
    Ok(super::FixedTendon { name, joints })
}

/// A joint equality: `joint1` follows `joint2` by `polycoef`.
fn read_coupling(
    cx: &Context<'_, '_>,
    compiler: &Compiler,
    node: Node<'_, '_>,
    tree: &KinematicTree,
) -> Result<super::JointCoupling> {
    let joint = |attr: &str| -> Result<Option<usize>> {
        match node.attribute(attr) {
            None => Ok(None),
            Some(name) => tree.joint(name).map(Some).ok_or_else(|| {
                cx.error(
                    node,
                    attr,
                    format!(
                        "names the joint `{}`, which the model does not have",
                        shown(name)
                    ),
                )
            }),
        }
    };
    let follower = joint("joint1")?.ok_or_else(|| {
        cx.error(
            node,
            "joint1",
            "is missing; name the joint that follows".into(),
        )
    })?;
    let leader = joint("joint2")?;
    let polycoef = cx
        .numbers::<5>(node, "polycoef")?
        .unwrap_or([0.0, 1.0, 0.0, 0.0, 0.0]);
    if compiler.degrees && (polycoef[0] != 0.0 || polycoef[2..].iter().any(|a| *a != 0.0)) {
        return Err(cx.error(
            node,
            "polycoef",
            "has an offset or non-linear terms in a model whose angles are in degrees, which \
             MuJoCo applies in radians; give <compiler angle=\"radian\"> and the terms in radians"
                .into(),
        ));
    }
    Ok(super::JointCoupling {
        follower,
        leader,
        polycoef,
    })
}

/// A body's orientation from whichever one of MuJoCo's five forms it gives.
/// MuJoCo's orientation attributes.
const ORIENTATIONS: [&str; 5] = ["quat", "axisangle", "euler", "xyaxes", "zaxis"];

/// The orientation of `node` from whichever one of MuJoCo's five forms `get` gives (the node's
/// own attributes, or its class's).
fn orientation<'a>(
    cx: &Context<'_, '_>,
    compiler: &Compiler,
    node: Node<'_, '_>,
    get: &dyn Fn(&str) -> Option<&'a str>,
) -> Result<DQuat> {
    let given: Vec<&str> = ORIENTATIONS
        .into_iter()
        .filter(|a| get(a).is_some())
        .collect();
    let numbers = |attr: &str| -> Result<Option<Vec<f64>>> {
        let Some(text) = get(attr) else {
            return Ok(None);
        };
        let parsed = match attr {
            "quat" | "axisangle" => parse_numbers::<4>(text).map(|v| v.to_vec()),
            "xyaxes" => parse_numbers::<6>(text).map(|v| v.to_vec()),
            _ => parse_numbers::<3>(text).map(|v| v.to_vec()),
        };
        parsed
            .map(Some)
            .map_err(|reason| cx.error(node, attr, reason))
    };
    if given.len() > 1 {
        return Err(cx.error(
            node,
            given[1],
            format!("is given with `{}`; give one orientation", given[0]),
        ));
    }
    let degenerate = |attr: &str| cx.error(node, attr, "has no length; give a direction".into());
    if let Some(v) = numbers("quat")? {
        let q = DQuat::from_xyzw(v[1], v[2], v[3], v[0]);
        if q.length() < 1e-9 {
            return Err(degenerate("quat"));
        }
        return Ok(q.normalize());
    }
    if let Some(v) = numbers("axisangle")? {
        let (axis, angle) = (DVec3::new(v[0], v[1], v[2]), v[3]);
        if axis.length() < 1e-9 {
            return Err(degenerate("axisangle"));
        }
        return Ok(DQuat::from_axis_angle(
            axis.normalize(),
            compiler.angle(angle),
        ));
    }
    if let Some(angles) = numbers("euler")? {
        let mut q = DQuat::IDENTITY;
        for ((axis, turning), angle) in compiler.euler_sequence.iter().zip(angles) {
            let r = DQuat::from_axis_angle(*axis, compiler.angle(angle));
            q = if *turning { q * r } else { r * q };
        }
        return Ok(q.normalize());
    }
    if let Some(v) = numbers("xyaxes")? {
        let x = DVec3::new(v[0], v[1], v[2]);
        let y = DVec3::new(v[3], v[4], v[5]);
        let x = x.try_normalize().ok_or_else(|| degenerate("xyaxes"))?;
        let y = (y - y.dot(x) * x)
            .try_normalize()
            .ok_or_else(|| degenerate("xyaxes"))?;
        return Ok(DQuat::from_mat3(&DMat3::from_cols(x, y, x.cross(y))).normalize());
    }
    if let Some(v) = numbers("zaxis")? {
        let z = DVec3::new(v[0], v[1], v[2])
            .try_normalize()
            .ok_or_else(|| degenerate("zaxis"))?;
        return Ok(DQuat::from_rotation_arc(DVec3::Z, z));
    }
    Ok(DQuat::IDENTITY)
}

#[cfg(test)]
mod tests {
    use super::*;

    const FEATURES: &str = include_str!("../../tests/data/mjcf_features.xml");

    #[test]
    fn defaults_childclass_and_every_orientation_form_are_read() {
        let tree = from_mjcf_str(FEATURES, "mjcf_features.xml").unwrap();
        let j = &tree.joints[tree.joint("a_spread").unwrap()];
        // From the nested class `spread` (axis) inside `finger` (range, in degrees here).
        assert!((j.axis - DVec3::new(0.0, 0.0, 1.0)).length() < 1e-12);
        let r = j.range_rad.unwrap();
        assert!(
            (r.min + 30f64.to_radians()).abs() < 1e-12
                && (r.max - 30f64.to_radians()).abs() < 1e-12
        );
        // The childclass `finger` gives a_flex its axis.
        let flex = &tree.joints[tree.joint("a_flex").unwrap()];
        assert!((flex.axis - DVec3::Y).length() < 1e-12);
        // Its own anchor.
        assert!((flex.anchor_m - DVec3::new(0.0, 0.0, 0.01)).length() < 1e-12);
        // An unlimited joint.
        assert!(tree.joints[tree.joint("b_free_turn").unwrap()]
            .range_rad
            .is_none());
        // Every orientation form gives a rotation.
        for body in &tree.bodies {
            assert!((body.parent_from_body.rotation.length() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn joint_equalities_are_couplings() {
        let text = r#"<mujoco><compiler angle="radian"/><worldbody>
            <body name="a"><joint name="j3" axis="0 1 0" ref="0.1"/>
              <body name="b" pos="0 0 0.03"><joint name="j4" axis="0 1 0"/></body></body>
          </worldbody>
          <equality><joint joint1="j4" joint2="j3" polycoef="0.05 0.6666666666666666 0 0 0"/></equality>
        </mujoco>"#;
        let tree = from_mjcf_str(text, "coupled.xml").unwrap();
        assert_eq!(tree.free_joints(), vec![0]);
        let mut q = vec![0.4, 99.0];
        tree.apply_couplings(&mut q);
        // j4 - 0 = 0.05 + 2/3 (0.4 - 0.1)
        assert!((q[1] - (0.05 + 0.2)).abs() < 1e-15, "{q:?}");
        let unknown = text.replace("joint2=\"j3\"", "joint2=\"j9\"");
        let e = from_mjcf_str(&unknown, "coupled.xml").unwrap_err();
        assert!(
            e.to_string().contains("joint2") && e.to_string().contains("j9"),
            "{e}"
        );
        // An offset in a degree model is ambiguous: refused.
        let degrees = text.replace("<compiler angle=\"radian\"/>", "");
        let e = from_mjcf_str(&degrees, "coupled.xml").unwrap_err();
        assert!(e.to_string().contains("polycoef"), "{e}");
    }

    #[test]
    fn geoms_are_read_with_their_classes_and_bad_ones_refused() {
        use crate::tree::GeomShape;
        let model = |geom: &str| {
            format!(
                r#"<mujoco><compiler angle="radian"/><default>
                  <default class="visual"><geom type="mesh" contype="0" conaffinity="0"/></default>
                  <default class="pad"><geom type="box" size="0.01 0.02 0.03" pos="0 0 0.04" euler="0 0 1.5707963267948966"/></default>
                </default><worldbody><body name="a"><body name="b" childclass="pad">
                  <geom class="visual" mesh="shell"/>{geom}<geom type="sphere" size="0.005"/>
                </body></body></worldbody></mujoco>"#
            )
        };
        // A floor is passed over.
        let floor = from_mjcf_str(&model(r#"<geom type="plane" size="1 1 0.1"/>"#), "g.xml");
        assert_eq!(floor.unwrap().geoms.len(), 2);
        let tree = from_mjcf_str(&model(r#"<geom name="g"/>"#), "g.xml").unwrap();
        let [visual, pad, ball] = &tree.geoms[..] else {
            panic!("{:?}", tree.geoms)
        };
        assert_eq!(visual.body, 1);
        assert!(!visual.collides);
        assert!(matches!(&visual.shape, GeomShape::Mesh { name, .. } if name == "shell"));
        // The body's childclass gives the box its size, position and orientation.
        assert_eq!(pad.name, "g");
        assert!(pad.collides);
        assert_eq!(
            pad.shape,
            GeomShape::Box {
                half_extents_m: DVec3::new(0.01, 0.02, 0.03)
            }
        );
        assert_eq!(pad.body_from_geom.translation, DVec3::new(0.0, 0.0, 0.04));
        assert!((pad.body_from_geom.rotation * DVec3::X - DVec3::Y).length() < 1e-12);
        // Without an orientation of its own, the class gives it one.
        assert_eq!(ball.shape, GeomShape::Sphere { radius_m: 0.005 });
        assert!((ball.body_from_geom.rotation * DVec3::X - DVec3::Y).length() < 1e-12);
        // Its own orientation replaces its class's; the class's position stays (as MuJoCo).
        let own = from_mjcf_str(&model(r#"<geom quat="1 0 0 0"/>"#), "g.xml").unwrap();
        assert_eq!(own.geoms[1].body_from_geom.rotation, DQuat::IDENTITY);
        assert_eq!(
            own.geoms[1].body_from_geom.translation,
            DVec3::new(0.0, 0.0, 0.04)
        );
        // fromto: between the points, z from the second to the first (as MuJoCo).
        let capsule = from_mjcf_str(
            &model(r#"<geom type="capsule" size="0.01" fromto="0 0 0 0 0.06 0"/>"#),
            "g.xml",
        )
        .unwrap();
        let c = &capsule.geoms[1];
        assert_eq!(
            c.shape,
            GeomShape::Capsule {
                radius_m: 0.01,
                half_length_m: 0.03
            }
        );
        assert!((c.body_from_geom.translation - DVec3::new(0.0, 0.03, 0.0)).length() < 1e-15);
        assert!((c.body_from_geom.rotation * DVec3::Z + DVec3::Y).length() < 1e-12);
        for (geom, expect) in [
            (r#"<geom type="capsule" size="0.01"/>"#, "needs 2"),
            (r#"<geom type="sphere" size="-0.01"/>"#, "needs 1"),
            (r#"<geom type="capsul" size="0.01 0.02"/>"#, "capsul"),
            (r#"<geom size="0.01 0.02 0.03 0.04"/>"#, "size"),
            (
                r#"<geom type="capsule" size="0.01" fromto="0 0 0 0 0 0"/>"#,
                "fromto",
            ),
            (r#"<geom contype="one"/>"#, "contype"),
            (r#"<geom class="nowhere"/>"#, "nowhere"),
            (r#"<geom pos="0 nan 0"/>"#, "pos"),
        ] {
            let e = from_mjcf_str(&model(geom), "g.xml")
                .unwrap_err()
                .to_string();
            assert!(e.contains(expect) && e.contains("g.xml:"), "{geom}: {e}");
        }
    }

    #[test]
    fn fixed_tendons_are_read_and_bad_ones_refused() {
        let model = |joint: &str, coef: &str| {
            format!(
                r#"<mujoco><worldbody><body name="a"><joint name="j2"/><body name="b">
                <joint name="j1"/></body></body></worldbody>
                <tendon><spatial name="ignored"/><fixed name="j0"><joint joint="j2" coef="1"/>
                <joint joint="{joint}" {coef}/></fixed></tendon></mujoco>"#
            )
        };
        let tree = from_mjcf_str(&model("j1", r#"coef="0.5""#), "t.xml").unwrap();
        assert_eq!(tree.tendons.len(), 1);
        assert_eq!(tree.tendons[0].name, "j0");
        assert_eq!(tree.tendons[0].joints, vec![(0, 1.0), (1, 0.5)]);
        assert!(tree.couplings.is_empty(), "a tendon is not a coupling");
        for (text, what) in [
            (model("j9", r#"coef="1""#), "`j9`"),
            (model("j1", ""), "coef"),
            (model("j1", r#"coef="nan""#), "coef"),
        ] {
            let e = from_mjcf_str(&text, "t.xml").unwrap_err().to_string();
            assert!(e.contains(what) && e.contains("t.xml:"), "{e}");
        }
    }

    #[test]
    fn bad_models_are_refused_with_the_element_and_line() {
        let deep = format!(
            "<mujoco><worldbody>{}{}</worldbody></mujoco>",
            "<body>".repeat(5000),
            "</body>".repeat(5000)
        );
        let cases = [
            (
                "<mujoco><worldbody><body><joint type=\"slide\"/></body></worldbody></mujoco>",
                "type",
            ),
            (
                "<mujoco><worldbody><body quat=\"0 0 0 0\"/></worldbody></mujoco>",
                "quat",
            ),
            (
                "<mujoco><worldbody><body pos=\"1 nan 0\"/></worldbody></mujoco>",
                "pos",
            ),
            (
                "<mujoco><worldbody><body pos=\"1 0\"/></worldbody></mujoco>",
                "pos",
            ),
            (
                "<mujoco><worldbody><body quat=\"1 0 0 0\" euler=\"0 0 0\"/></worldbody></mujoco>",
                "euler",
            ),
            ("<mujoco><include file=\"x.xml\"/></mujoco>", "include"),
            (
                "<mujoco><worldbody><body><joint axis=\"0 0 0\"/></body></worldbody></mujoco>",
                "axis",
            ),
            (
                "<mujoco><worldbody><body><joint class=\"nope\"/></body></worldbody></mujoco>",
                "class",
            ),
            (
                "<mujoco><worldbody><body><freejoint/></body></worldbody></mujoco>",
                "freejoint",
            ),
            ("<robot/>", "(document)"),
            (&deep, "nested"),
            ("<mujoco><worldbody>", "(document)"),
        ];
        for (text, field) in cases {
            let e = from_mjcf_str(text, "hand.xml").unwrap_err();
            let message = e.to_string();
            assert!(message.starts_with("hand.xml:1"), "{message}");
            assert!(message.contains(field), "{field}: {message}");
        }
    }
}
