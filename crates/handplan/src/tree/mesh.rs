//! Collision meshes as their convex hulls: what MuJoCo collides with (it always takes a mesh
//! geom's convex hull) and what rapier's `convex_hull` collider and parry's queries take.
//!
//! The models name meshes by file (MJCF `<mesh file>` under the compiler's `meshdir`, URDF
//! `<mesh filename>`, relative to the model file or `package://`); [`resolve_meshes`] reads the
//! colliding ones (Wavefront OBJ, binary or ASCII STL), scales them and keeps their hulls'
//! vertices, so that a [`GeomShape::Mesh`] becomes a [`GeomShape::Hull`]. Meshes that do not
//! collide (MJCF's visual geoms) are not read, and need not exist.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::DVec3;
use parry3d_f64::shape::ConvexPolyhedron;

use super::{GeomShape, KinematicTree};
use crate::error::{Error, Result};

/// The largest mesh file read (bytes): a hand's collision mesh is well under a megabyte.
pub const MAX_MESH_BYTES: u64 = 64 << 20;

/// The most vertices a mesh may have.
pub const MAX_MESH_VERTICES: usize = 2_000_000;

/// The largest coordinate read (in the file's units, before scaling).
const MAX_COORDINATE: f64 = 1e6;

fn mesh_error(source_name: &str, field: String, reason: String) -> Error {
    Error::InvalidHand {
        source_name: source_name.to_string(),
        line: None,
        field,
        reason,
    }
}

/// The vertices of a mesh file's text or bytes: OBJ (`v x y z` lines) by the name's extension
/// `.obj`, else STL (binary, or ASCII when it is not a whole binary file and begins `solid`).
/// `file` names it in errors.
///
/// ```
/// use handplan::tree::mesh::mesh_vertices;
/// let obj = b"# a tetrahedron\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\n";
/// let points = mesh_vertices(obj, "tet.obj").unwrap();
/// assert_eq!(points.len(), 4);
/// assert!(mesh_vertices(b"v 0 0 nan\n", "bad.obj").is_err());
/// ```
pub fn mesh_vertices(bytes: &[u8], file: &str) -> Result<Vec<DVec3>> {
    let fail = |reason: String| mesh_error(file, "(mesh)".into(), reason);
    let lower = file.to_ascii_lowercase();
    let points = if lower.ends_with(".obj") {
        obj_vertices(bytes).map_err(fail)?
    } else if lower.ends_with(".stl") {
        stl_vertices(bytes).map_err(fail)?
    } else {
        return Err(fail(
            "is neither an OBJ nor an STL file (by its extension); convert the mesh to one of \
             those"
                .into(),
        ));
    };
    if points.len() > MAX_MESH_VERTICES {
        return Err(fail(format!(
            "has {} vertices, more than the {MAX_MESH_VERTICES} read; give a collision mesh",
            points.len()
        )));
    }
    Ok(points)
}

fn coordinate(text: &str) -> std::result::Result<f64, String> {
    let value: f64 = text.parse().map_err(|_| {
        format!(
            "`{}` is not a number",
            text.chars().take(40).collect::<String>()
        )
    })?;
    if !value.is_finite() || value.abs() > MAX_COORDINATE {
        return Err(format!(
            "`{value}` is not a finite coordinate of sensible size"
        ));
    }
    Ok(value)
}

fn obj_vertices(bytes: &[u8]) -> std::result::Result<Vec<DVec3>, String> {
    let text = std::str::from_utf8(bytes).map_err(|e| format!("is not UTF-8 text: {e}"))?;
    let mut points = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        if words.next() != Some("v") {
            continue;
        }
        let values: Vec<&str> = words.collect();
        if values.len() < 3 {
            return Err(format!("line {}: a vertex needs three coordinates", k + 1));
        }
        let mut xyz = [0.0; 3];
        for (slot, word) in xyz.iter_mut().zip(&values) {
            *slot = coordinate(word).map_err(|e| format!("line {}: {e}", k + 1))?;
        }
        points.push(DVec3::from_array(xyz));
    }
    Ok(points)
}

fn stl_vertices(bytes: &[u8]) -> std::result::Result<Vec<DVec3>, String> {
    let binary_size = |n: usize| n.checked_mul(50).and_then(|b| b.checked_add(84));
    if bytes.len() >= 84 {
        let count = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        if binary_size(count) == Some(bytes.len()) {
            let mut points = Vec::with_capacity(3 * count);
            for triangle in bytes[84..].chunks_exact(50) {
                // 12 bytes of normal, then three vertices of three little-endian f32.
                for v in 0..3 {
                    let mut xyz = [0.0; 3];
                    for (c, slot) in xyz.iter_mut().enumerate() {
                        let at = 12 + 12 * v + 4 * c;
                        let raw = [
                            triangle[at],
                            triangle[at + 1],
                            triangle[at + 2],
                            triangle[at + 3],
                        ];
                        let value = f64::from(f32::from_le_bytes(raw));
                        if !value.is_finite() || value.abs() > MAX_COORDINATE {
                            return Err(format!(
                                "a vertex coordinate is `{value}`: not finite or of no sensible \
                                 size"
                            ));
                        }
                        *slot = value;
                    }
                    points.push(DVec3::from_array(xyz));
                }
            }
            return Ok(points);
        }
    }
    let text = std::str::from_utf8(bytes).map_err(|_| {
        "is neither a binary STL (its size does not match its triangle count) nor ASCII text"
            .to_string()
    })?;
    if !text.trim_start().starts_with("solid") {
        return Err(
            "is neither a binary STL (its size does not match its triangle count) nor an ASCII \
             one (which begins `solid`)"
                .into(),
        );
    }
    let mut points = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        if words.next() != Some("vertex") {
            continue;
        }
        let values: Vec<&str> = words.collect();
        if values.len() != 3 {
            return Err(format!("line {}: a vertex needs three coordinates", k + 1));
        }
        let mut xyz = [0.0; 3];
        for (slot, word) in xyz.iter_mut().zip(&values) {
            *slot = coordinate(word).map_err(|e| format!("line {}: {e}", k + 1))?;
        }
        points.push(DVec3::from_array(xyz));
    }
    Ok(points)
}

/// The vertices of the convex hull of `points`, or why there is none (fewer than four points, or
/// all in a plane).
///
/// ```
/// use handplan::glam::DVec3;
/// use handplan::tree::mesh::hull_vertices;
/// // A cube's corners and its centre: the hull keeps the eight corners.
/// let mut points: Vec<DVec3> = (0..8)
///     .map(|k| DVec3::new((k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64))
///     .collect();
/// points.push(DVec3::splat(0.5));
/// assert_eq!(hull_vertices(&points).unwrap().len(), 8);
/// ```
pub fn hull_vertices(points: &[DVec3]) -> std::result::Result<Vec<DVec3>, String> {
    if points.len() < 4 {
        return Err(format!(
            "has {} vertices; a solid's hull needs at least four",
            points.len()
        ));
    }
    let flat = || {
        "is flat (its vertices lie in a plane or on a line, or nearly: thinner than a \
         millionth of its size): no solid hull"
            .to_string()
    };
    // parry drops the vertices of a sliver within its tolerance: the hull it gives is checked
    // as the points are.
    let solid =
        |points: &[DVec3]| points.len() >= 4 && thickness(points) > MIN_THICKNESS * extent(points);
    if !solid(points) {
        return Err(flat());
    }
    let hull = ConvexPolyhedron::from_convex_hull(points).ok_or_else(flat)?;
    let vertices = hull.points().to_vec();
    if !solid(&vertices) {
        return Err(flat());
    }
    Ok(vertices)
}

/// A convex hull as a Wavefront OBJ mesh: its vertices (m, `v` lines, full precision) and the
/// triangles of its faces (`f` lines, wound outwards), for a model format that names meshes by
/// file (URDF). Read back with [`mesh_vertices`], its hull is `points`' again.
///
/// ```
/// use handplan::glam::DVec3;
/// use handplan::tree::mesh::{hull_obj, hull_vertices, mesh_vertices};
/// let corners: Vec<DVec3> = (0..8)
///     .map(|k| DVec3::new((k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64) * 0.01)
///     .collect();
/// let obj = hull_obj(&corners);
/// assert_eq!(obj.lines().filter(|l| l.starts_with("f ")).count(), 12);
/// let back = hull_vertices(&mesh_vertices(obj.as_bytes(), "cube.obj").unwrap()).unwrap();
/// assert_eq!(back.len(), 8);
/// ```
pub fn hull_obj(points: &[DVec3]) -> String {
    use std::fmt::Write;
    let (vertices, triangles) = parry3d_f64::transformation::convex_hull(points);
    let mut obj = String::from("# a convex hull, written by handplan (m)\n");
    for v in &vertices {
        // `{:?}` of an f64 is the shortest text that reads back to the same number.
        let _ = writeln!(obj, "v {:?} {:?} {:?}", v.x, v.y, v.z);
    }
    for [a, b, c] in &triangles {
        let _ = writeln!(obj, "f {} {} {}", a + 1, b + 1, c + 1);
    }
    obj
}

/// The thinnest a hull may be, relative to its size.
const MIN_THICKNESS: f64 = 1e-6;

/// The largest distance of any point from the first.
fn extent(points: &[DVec3]) -> f64 {
    points
        .iter()
        .map(|p| p.distance(points[0]))
        .fold(0.0, f64::max)
}

/// How far the points reach out of the plane through three of them spread far apart: zero when
/// they are flat (parry's hull of a flat set is not a solid).
fn thickness(points: &[DVec3]) -> f64 {
    let a = points[0];
    let farthest = |score: &dyn Fn(DVec3) -> f64| {
        points
            .iter()
            .copied()
            .max_by(|p, q| score(*p).total_cmp(&score(*q)))
            .unwrap_or(a)
    };
    let b = farthest(&|p| p.distance(a));
    let Some(line) = (b - a).try_normalize() else {
        return 0.0;
    };
    let c = farthest(&|p| (p - a).cross(line).length());
    let Some(normal) = (b - a).cross(c - a).try_normalize() else {
        return 0.0;
    };
    points
        .iter()
        .map(|p| (*p - a).dot(normal).abs())
        .fold(0.0, f64::max)
}

/// Where a model's mesh file `name` is, for the model file in `model_dir`: a relative path
/// from there; an absolute one as it is; `package://PKG/REST` at `REST` under the nearest
/// ancestor directory named `PKG`, else under the nearest ancestor where `REST` exists.
pub fn mesh_path(model_dir: &Path, name: &str) -> PathBuf {
    if let Some(rest) = name.strip_prefix("package://") {
        let (package, inner) = rest.split_once('/').unwrap_or((rest, ""));
        for ancestor in model_dir.ancestors() {
            if ancestor.file_name().is_some_and(|n| n == package) {
                return ancestor.join(inner);
            }
        }
        for ancestor in model_dir.ancestors() {
            if ancestor.join(inner).is_file() {
                return ancestor.join(inner);
            }
        }
        return model_dir.join(inner);
    }
    let name = name.strip_prefix("file://").unwrap_or(name);
    model_dir.join(name)
}

/// Reads every colliding mesh geom of `tree` (a model read from a file in `model_dir`, named
/// `source_name` in errors) and puts its convex hull in its place, each file read once and each
/// hull (a file at a scale) computed once. Returns the files read (inputs a command must not
/// overwrite), in the order first read.
/// Errors: a file that is missing, too large, malformed, or flat, naming the geom's body and
/// the file.
pub fn resolve_meshes(
    tree: &mut KinematicTree,
    model_dir: &Path,
    source_name: &str,
) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    let mut read: HashMap<PathBuf, Arc<[DVec3]>> = HashMap::new();
    let mut hulls: HashMap<(PathBuf, [u64; 3]), Arc<[DVec3]>> = HashMap::new();
    for k in 0..tree.geoms.len() {
        let geom = &tree.geoms[k];
        let GeomShape::Mesh { name, scale, file } = &geom.shape else {
            continue;
        };
        if !geom.collides {
            continue;
        }
        let body = &tree.bodies[geom.body].name;
        let field = format!("<geom mesh=\"{name}\"> of body \"{body}\"");
        let Some(file) = file else {
            return Err(mesh_error(
                source_name,
                field,
                format!(
                    "names the mesh `{name}`, which no <asset><mesh> of the model defines; \
                     define it (file or vertex), or give the geom a primitive shape"
                ),
            ));
        };
        let path = mesh_path(model_dir, file);
        let fail = |reason: String| {
            mesh_error(
                source_name,
                field.clone(),
                format!("its file {}: {reason}", path.display()),
            )
        };
        let raw = match read.get(&path) {
            Some(points) => points.clone(),
            None => {
                let size = std::fs::metadata(&path)
                    .map_err(|e| {
                        fail(format!(
                            "cannot be read ({e}); put the mesh there, or give the geom a \
                             primitive shape (capsule, box, sphere)"
                        ))
                    })?
                    .len();
                if size > MAX_MESH_BYTES {
                    return Err(fail(format!(
                        "is {size} bytes, more than the {MAX_MESH_BYTES} read; give a \
                         collision mesh"
                    )));
                }
                let bytes =
                    std::fs::read(&path).map_err(|e| fail(format!("cannot be read ({e})")))?;
                let points =
                    mesh_vertices(&bytes, &path.display().to_string()).map_err(|e| match e {
                        Error::InvalidHand { reason, .. } => fail(reason),
                        other => other,
                    })?;
                let points: Arc<[DVec3]> = points.into();
                read.insert(path.clone(), points.clone());
                files.push(path.clone());
                points
            }
        };
        // Geoms of one mesh at one scale (the Shadow's four finger phalanges) share its hull.
        let key = (path.clone(), scale.to_array().map(f64::to_bits));
        let hull = match hulls.get(&key) {
            Some(hull) => hull.clone(),
            None => {
                let scaled: Vec<DVec3> = raw.iter().map(|p| *p * *scale).collect();
                let hull: Arc<[DVec3]> = hull_vertices(&scaled).map_err(fail)?.into();
                hulls.insert(key, hull.clone());
                hull
            }
        };
        let name = name.clone();
        tree.geoms[k].shape = GeomShape::Hull {
            name,
            points_m: hull,
        };
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn binary_stl(triangles: &[[[f32; 3]; 3]]) -> Vec<u8> {
        let mut bytes = vec![0u8; 80];
        bytes.extend((triangles.len() as u32).to_le_bytes());
        for t in triangles {
            bytes.extend([0u8; 12]);
            for v in t {
                for c in v {
                    bytes.extend(c.to_le_bytes());
                }
            }
            bytes.extend([0u8; 2]);
        }
        bytes
    }

    const TET: [[[f32; 3]; 3]; 4] = [
        [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]],
        [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]],
    ];

    #[test]
    fn binary_and_ascii_stl_give_the_same_hull() {
        let binary = mesh_vertices(&binary_stl(&TET), "t.stl").unwrap();
        assert_eq!(binary.len(), 12);
        let mut ascii = String::from("solid t\n");
        for t in TET {
            ascii.push_str(" facet normal 0 0 0\n  outer loop\n");
            for v in t {
                ascii.push_str(&format!("   vertex {} {} {}\n", v[0], v[1], v[2]));
            }
            ascii.push_str("  endloop\n endfacet\n");
        }
        ascii.push_str("endsolid t\n");
        let text = mesh_vertices(ascii.as_bytes(), "t.STL").unwrap();
        assert_eq!(binary, text);
        let hull = hull_vertices(&binary).unwrap();
        assert_eq!(hull.len(), 4);
    }

    #[test]
    fn bad_meshes_are_refused_naming_what() {
        let cases: [(&[u8], &str, &str); 6] = [
            (b"v 0 0\n", "a.obj", "three coordinates"),
            (b"v 0 0 1e300\n", "a.obj", "sensible size"),
            (b"\xff\xfe", "a.obj", "UTF-8"),
            (b"garbage", "a.stl", "neither a binary STL"),
            (b"v 0 0 0\n", "a.ply", "neither an OBJ nor an STL"),
            (b"solid x\n vertex 1 2\n", "a.stl", "three coordinates"),
        ];
        for (bytes, name, wanted) in cases {
            let e = mesh_vertices(bytes, name).unwrap_err().to_string();
            assert!(e.contains(wanted) && e.contains(name), "{name}: {e}");
        }
        let flat = [DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::new(1.0, 1.0, 0.0)];
        assert!(hull_vertices(&flat).unwrap_err().contains("flat"));
        // A sliver whose fourth vertex parry's hull drops (found by the loaders' property test).
        let sliver = [
            DVec3::ZERO,
            DVec3::X * -10.0,
            DVec3::Y * 0.01,
            DVec3::Z * 0.01,
        ];
        assert!(hull_vertices(&sliver).unwrap_err().contains("flat"));
        assert!(hull_vertices(&flat[..3]).unwrap_err().contains("four"));
    }

    #[test]
    fn a_truncated_binary_stl_is_not_read_as_one() {
        let mut bytes = binary_stl(&TET);
        bytes.pop();
        let e = mesh_vertices(&bytes, "t.stl").unwrap_err().to_string();
        assert!(e.contains("neither a binary STL"), "{e}");
    }

    /// A model with a collision mesh under its `meshdir`, scaled by its class (as the
    /// Menagerie's Shadow hand is), and a visual mesh whose file is missing.
    const MODEL: &str = r#"<mujoco><compiler meshdir="parts"/>
      <default><default class="hand"><mesh scale="0.001 0.001 0.001"/></default></default>
      <asset><mesh class="hand" file="cube.obj"/><mesh name="shell" file="missing.obj"/></asset>
      <worldbody><body name="link" pos="0 0 0.1">
        <geom type="mesh" mesh="cube" pos="0 0 0.01"/>
        <geom type="mesh" mesh="shell" contype="0" conaffinity="0"/>
      </body></worldbody></mujoco>"#;

    fn model_dir(tag: &str, with_cube: bool) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("handplan-mesh-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("parts")).unwrap();
        if with_cube {
            let mut obj = String::from("# a 20 mm cube and its centre\nv 0 0 0\n");
            for k in 0..8 {
                let c = |bit: usize| if k >> bit & 1 == 1 { 10 } else { -10 };
                obj.push_str(&format!("v {} {} {}\n", c(0), c(1), c(2)));
            }
            std::fs::write(dir.join("parts/cube.obj"), obj).unwrap();
        }
        dir
    }

    #[test]
    fn a_models_collision_mesh_becomes_its_scaled_hull_and_round_trips() {
        let dir = model_dir("ok", true);
        let mut tree = crate::tree::mjcf::from_mjcf_str(MODEL, "model.xml").unwrap();
        assert!(matches!(
            &tree.geoms[0].shape,
            GeomShape::Mesh { file: Some(f), scale, .. } if f == "parts/cube.obj" && scale.x == 0.001
        ));
        resolve_meshes(&mut tree, &dir, "model.xml").unwrap();
        let GeomShape::Hull { points_m, .. } = &tree.geoms[0].shape else {
            panic!("{:?}", tree.geoms[0].shape)
        };
        // The centre is inside: the hull is the eight corners, in metres.
        assert_eq!(points_m.len(), 8);
        assert!(points_m
            .iter()
            .all(|p| (p.abs() - DVec3::splat(0.01)).length() < 1e-15));
        // The visual mesh is not read.
        assert!(matches!(tree.geoms[1].shape, GeomShape::Mesh { .. }));
        // Written as an inline mesh and read back: the same hull.
        let back = crate::tree::mjcf::from_mjcf_str(&tree.to_mjcf("m"), "back.xml").unwrap();
        let GeomShape::Hull {
            points_m: again, ..
        } = &back.geoms[0].shape
        else {
            panic!("{:?}", back.geoms[0].shape)
        };
        assert_eq!(again.len(), 8);
        for p in again.iter() {
            assert!(points_m.iter().any(|q| (*p - *q).length() < 1e-15), "{p}");
        }
        assert_eq!(back.geoms[0].body_from_geom, tree.geoms[0].body_from_geom);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A hull written to URDF goes to an OBJ file of its own, wound outwards; the URDF and the
    /// file read back give the same hull in the same place.
    #[test]
    fn a_hull_goes_to_urdf_as_an_obj_file_and_back() {
        let dir = model_dir("urdf", true);
        let mut tree = crate::tree::mjcf::from_mjcf_str(MODEL, "model.xml").unwrap();
        resolve_meshes(&mut tree, &dir, "model.xml").unwrap();
        let GeomShape::Hull { points_m, .. } = &tree.geoms[0].shape else {
            panic!("{:?}", tree.geoms[0].shape)
        };
        let model = tree.to_urdf_with_hulls("m", "out").unwrap();
        assert_eq!(model.hull_meshes.len(), 1);
        let mesh = &model.hull_meshes[0];
        // Every triangle faces away from the hull's centre.
        let vertices = mesh_vertices(mesh.obj.as_bytes(), "out_hull_0.obj").unwrap();
        let centre = vertices.iter().copied().sum::<DVec3>() / vertices.len() as f64;
        let triangles: Vec<[usize; 3]> = mesh
            .obj
            .lines()
            .filter_map(|l| l.strip_prefix("f "))
            .map(|l| {
                let k: Vec<usize> = l
                    .split(' ')
                    .map(|w| w.parse::<usize>().unwrap() - 1)
                    .collect();
                [k[0], k[1], k[2]]
            })
            .collect();
        assert_eq!(triangles.len(), 12);
        for [a, b, c] in triangles {
            let (a, b, c) = (vertices[a], vertices[b], vertices[c]);
            assert!((b - a).cross(c - a).dot(a - centre) > 0.0);
        }
        // Without the files the hull is left out, as before.
        assert!(!tree.to_urdf("m").unwrap().contains("<mesh"));
        std::fs::write(dir.join(&mesh.file_name), &mesh.obj).unwrap();
        let mut back = crate::tree::urdf::from_urdf_str(&model.urdf, "out.urdf").unwrap();
        resolve_meshes(&mut back, &dir, "out.urdf").unwrap();
        let hulls: Vec<_> = back
            .geoms
            .iter()
            .filter_map(|g| match &g.shape {
                GeomShape::Hull { points_m, .. } => Some((g, points_m)),
                _ => None,
            })
            .collect();
        assert_eq!(hulls.len(), 1);
        let (geom, again) = hulls[0];
        assert_eq!(
            back.bodies[geom.body].name,
            tree.bodies[tree.geoms[0].body].name
        );
        let place = |pose: glamx::DPose3, p: DVec3| pose.transform_point(p);
        for p in again.iter() {
            let p = place(geom.body_from_geom, *p);
            assert!(
                points_m
                    .iter()
                    .any(|q| (place(tree.geoms[0].body_from_geom, *q) - p).length() < 1e-15),
                "{p}"
            );
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_missing_collision_mesh_names_the_body_and_the_file() {
        let dir = model_dir("missing", false);
        let mut tree = crate::tree::mjcf::from_mjcf_str(MODEL, "model.xml").unwrap();
        let e = resolve_meshes(&mut tree, &dir, "model.xml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("model.xml") && e.contains("body \"link\"") && e.contains("cube.obj"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_colliding_geom_of_an_undefined_mesh_is_refused() {
        let xml = r#"<mujoco><worldbody><body name="b"><geom type="mesh" mesh="nowhere"/>
            </body></worldbody></mujoco>"#;
        let mut tree = crate::tree::mjcf::from_mjcf_str(xml, "m.xml").unwrap();
        let e = resolve_meshes(&mut tree, Path::new("."), "m.xml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("nowhere") && e.contains("no <asset><mesh>"),
            "{e}"
        );
    }

    #[test]
    fn bad_inline_meshes_are_refused_with_their_line() {
        for (mesh, wanted) in [
            (r#"<mesh name="m" vertex="0 0 0 1 0"/>"#, "three per vertex"),
            (
                r#"<mesh name="m" vertex="0 0 0 1 0 0 0 1 0 1 1 0"/>"#,
                "flat",
            ),
            (
                r#"<mesh name="m" vertex="0 0 0 1 0 0 0 1 0 0 0 nan"/>"#,
                "finite",
            ),
            (r#"<mesh class="nope" file="a.obj"/>"#, "no <default>"),
            (r#"<mesh/>"#, "neither a name nor a file"),
        ] {
            let xml = format!(
                "<mujoco><asset>{mesh}</asset><worldbody><body name=\"b\">\
                 <geom type=\"mesh\" mesh=\"m\"/></body></worldbody></mujoco>"
            );
            let e = crate::tree::mjcf::from_mjcf_str(&xml, "bad.xml")
                .unwrap_err()
                .to_string();
            assert!(e.contains(wanted) && e.contains("bad.xml:1"), "{mesh}: {e}");
        }
    }

    #[test]
    fn package_paths_find_the_package_directory() {
        let dir = std::env::temp_dir().join(format!("handplan-mesh-{}", std::process::id()));
        let urdf_dir = dir.join("my_hand").join("urdf");
        std::fs::create_dir_all(&urdf_dir).unwrap();
        assert_eq!(
            mesh_path(&urdf_dir, "package://my_hand/meshes/a.stl"),
            dir.join("my_hand").join("meshes/a.stl")
        );
        assert_eq!(
            mesh_path(&urdf_dir, "../meshes/a.stl"),
            urdf_dir.join("../meshes/a.stl")
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
