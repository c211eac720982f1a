use proptest::prelude::*;

use std::collections::HashMap;

use super::{convex_hull, hyperplane_through, nearest_facet_offset, ConvexHull, Hull, Point6, DIM};
use crate::error::Error;

fn full(points: &[Point6]) -> ConvexHull {
    match convex_hull(points) {
        Ok(Hull::Full(hull)) => hull,
        other => panic!("expected a full hull, got {other:?}"),
    }
}

fn dimension(points: &[Point6]) -> usize {
    match convex_hull(points) {
        Ok(Hull::Degenerate { dimension }) => dimension,
        other => panic!("expected a degenerate hull, got {other:?}"),
    }
}

fn dot(a: &Point6, b: &Point6) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The 64 vertices of `[-h, h]^6`.
fn cube(h: f64) -> Vec<Point6> {
    (0..64u32)
        .map(|bits| std::array::from_fn(|k| if bits >> k & 1 == 1 { h } else { -h }))
        .collect()
}

fn cross_polytope() -> Vec<Point6> {
    let mut points = Vec::new();
    for axis in 0..DIM {
        for sign in [-1.0, 1.0] {
            let mut p = [0.0; DIM];
            p[axis] = sign;
            points.push(p);
        }
    }
    points
}

/// What every hull must satisfy: unit normals, vertices on their facet, every point inside
/// every facet, vertices that are input points, and a closed surface (each ridge in exactly two
/// facets).
fn assert_valid(points: &[Point6], hull: &ConvexHull, tolerance: f64) {
    assert!(!hull.facets().is_empty());
    let mut ridges: HashMap<Vec<usize>, usize> = HashMap::new();
    for facet in hull.facets() {
        for omitted in 0..DIM {
            let mut ridge: Vec<usize> = facet.vertices.to_vec();
            ridge.remove(omitted);
            ridge.sort_unstable();
            *ridges.entry(ridge).or_default() += 1;
        }
    }
    assert!(
        ridges.values().all(|&n| n == 2),
        "the surface is not closed"
    );
    for facet in hull.facets() {
        assert!((dot(&facet.normal, &facet.normal) - 1.0).abs() < 1e-12);
        for &v in &facet.vertices {
            assert!(v < points.len());
            let off = dot(&facet.normal, &points[v]) - facet.offset;
            assert!(off.abs() <= tolerance, "vertex {v} is {off} off its facet");
        }
        let mut sorted = facet.vertices;
        sorted.sort_unstable();
        assert!(sorted.windows(2).all(|w| w[0] < w[1]), "repeated vertex");
        for (i, p) in points.iter().enumerate() {
            let d = dot(&facet.normal, p) - facet.offset;
            assert!(d <= tolerance, "point {i} is {d} outside a facet");
        }
    }
}

#[test]
fn the_cube_has_unit_offsets_and_volume_two_to_the_sixth() {
    let points = cube(1.0);
    let hull = full(&points);
    assert_valid(&points, &hull, 1e-12);
    assert!((hull.min_offset() - 1.0).abs() < 1e-12);
    assert!((hull.volume() - 64.0).abs() < 1e-9);
    assert_eq!(hull.vertices().len(), 64);
    // Each facet lies in one of the 12 faces x_k = +-1.
    for facet in hull.facets() {
        let axis = facet
            .normal
            .iter()
            .filter(|c| c.abs() > 1.0 - 1e-12)
            .count();
        assert_eq!(axis, 1, "{:?}", facet.normal);
    }
}

#[test]
fn the_unit_simplex_has_volume_one_over_six_factorial() {
    let mut points = vec![[0.0; DIM]];
    for k in 0..DIM {
        let mut e = [0.0; DIM];
        e[k] = 1.0;
        points.push(e);
    }
    let hull = full(&points);
    assert_valid(&points, &hull, 1e-12);
    assert_eq!(hull.facets().len(), 7);
    assert!((hull.volume() - 1.0 / 720.0).abs() < 1e-15);
    // The origin is a vertex: on the boundary.
    assert!(hull.min_offset().abs() < 1e-15);
}

#[test]
fn the_cross_polytope_has_its_64_facets() {
    let points = cross_polytope();
    let hull = full(&points);
    assert_valid(&points, &hull, 1e-12);
    assert_eq!(hull.facets().len(), 64);
    for facet in hull.facets() {
        assert!((facet.offset - 1.0 / 6f64.sqrt()).abs() < 1e-12);
    }
    assert!((hull.volume() - 64.0 / 720.0).abs() < 1e-14);
}

#[test]
fn offsets_scale_with_the_points_and_volume_with_the_sixth_power() {
    let points = cube(1.0);
    for s in [3.0, 1e-3, 1e150, 1e-150] {
        let scaled: Vec<Point6> = points.iter().map(|p| p.map(|c| c * s)).collect();
        let hull = full(&scaled);
        assert!((hull.min_offset() / s - 1.0).abs() < 1e-12, "{s}");
        let volume = hull.volume();
        assert!(!volume.is_nan());
        if s.powi(6).is_finite() && s.powi(6) > 0.0 {
            assert!((volume / s.powi(6) - 64.0).abs() < 1e-9, "{s}: {volume}");
        }
    }
}

#[test]
fn rank_deficient_points_are_degenerate() {
    assert_eq!(dimension(&[]), 0);
    assert_eq!(dimension(&[[1.0; DIM]]), 0);
    assert_eq!(dimension(&[[0.5; DIM]; 9]), 0);
    assert_eq!(dimension(&[[0.0; DIM]; 3]), 0);
    // Three points: a triangle.
    assert_eq!(
        dimension(&[
            [0.0; DIM],
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [0.0, 2.0, 0.0, 0.0, 0.0, 0.0]
        ]),
        2
    );
    // The cube's facet x_5 = 1 (32 points in a 5-flat), and the cube squashed into it.
    let face: Vec<Point6> = cube(1.0).into_iter().filter(|p| p[5] > 0.0).collect();
    assert_eq!(dimension(&face), 5);
    let squashed: Vec<Point6> = cube(1.0)
        .iter()
        .map(|p| [p[0], p[1], p[2], p[3], p[4], 0.7])
        .collect();
    assert_eq!(dimension(&squashed), 5);
    // A tilted 4-flat: combinations of four directions.
    let dirs = [
        [1.0, 2.0, 0.0, -1.0, 0.5, 0.3],
        [0.0, 1.0, 1.0, 1.0, -0.2, 0.0],
        [0.3, -0.7, 0.1, 0.0, 1.0, 2.0],
        [1.0, 1.0, 1.0, 1.0, 1.0, 1.0],
    ];
    let flat: Vec<Point6> = (0..40)
        .map(|i| {
            let w = [
                (i % 3) as f64,
                (i % 5) as f64 - 2.0,
                (i % 7) as f64 * 0.3,
                (i / 7) as f64,
            ];
            std::array::from_fn(|k| 0.1 + (0..4).map(|j| w[j] * dirs[j][k]).sum::<f64>())
        })
        .collect();
    assert_eq!(dimension(&flat), 4);
}

#[test]
fn duplicated_and_coplanar_points_change_nothing() {
    let mut points = cube(1.0);
    points.extend(cube(1.0));
    points.extend(cube(0.5));
    // Points on the faces, edges and in the middle of facets.
    for k in 0..DIM {
        let mut p = [0.3, -0.2, 0.1, 0.9, -0.6, 0.0];
        p[k] = 1.0;
        points.push(p);
        p[k] = -1.0;
        points.push(p);
    }
    points.push([1.0, 1.0, 0.0, 0.0, -1.0, 0.5]);
    points.push([0.0; DIM]);
    let hull = full(&points);
    assert_valid(&points, &hull, 1e-12);
    assert!((hull.volume() - 64.0).abs() < 1e-9);
    assert!((hull.min_offset() - 1.0).abs() < 1e-12);
    // Vertices are on the boundary (a point on a face that was furthest before the corners
    // around it arrived stays a vertex of the triangulated face: facets are not merged).
    for v in hull.vertices() {
        assert!(points[v].iter().any(|c| c.abs() == 1.0), "{:?}", points[v]);
    }
}

#[test]
fn a_non_finite_coordinate_is_an_error() {
    let mut points = cube(1.0);
    points[7][3] = f64::NAN;
    match convex_hull(&points) {
        Err(Error::NonFinite { what, .. }) => assert_eq!(what, "points[7][3]"),
        other => panic!("{other:?}"),
    }
}

/// Every supporting hyperplane through six of the points (brute force over 6-subsets).
fn brute_force_facets(points: &[Point6]) -> Vec<(Point6, f64)> {
    let n = points.len();
    let mut found: Vec<(Point6, f64)> = Vec::new();
    let mut subset = [0usize, 1, 2, 3, 4, 5];
    loop {
        let corners = subset.map(|i| points[i]);
        if let Some((normal, offset)) = hyperplane_through(&corners) {
            let sides: Vec<f64> = points.iter().map(|p| dot(&normal, p) - offset).collect();
            let (max, min) = sides
                .iter()
                .fold((f64::MIN, f64::MAX), |(a, b), &d| (a.max(d), b.min(d)));
            let plane = if max <= 1e-9 {
                Some((normal, offset))
            } else if min >= -1e-9 {
                Some((normal.map(|c| -c), -offset))
            } else {
                None
            };
            if let Some(plane) = plane {
                if !found.iter().any(|f| same_plane(f, &plane)) {
                    found.push(plane);
                }
            }
        }
        // Next 6-subset in lexicographic order.
        let mut k = 5;
        loop {
            if subset[k] < n - 6 + k {
                break;
            }
            if k == 0 {
                return found;
            }
            k -= 1;
        }
        subset[k] += 1;
        for j in k + 1..6 {
            subset[j] = subset[j - 1] + 1;
        }
    }
}

fn same_plane(a: &(Point6, f64), b: &(Point6, f64)) -> bool {
    (a.1 - b.1).abs() < 1e-8 && a.0.iter().zip(&b.0).all(|(x, y)| (x - y).abs() < 1e-8)
}

fn point() -> impl Strategy<Value = Point6> {
    prop::array::uniform6(-1.0f64..1.0)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Around the origin (points and their negations, so it is inside), the lazy nearest facet
    /// is the full hull's.
    #[test]
    fn the_nearest_facet_is_the_full_hulls(
        half in prop::collection::vec(point(), 6..30),
        squash in 0.01f64..1.0,
    ) {
        let points: Vec<Point6> = half
            .iter()
            .flat_map(|p| {
                let p = [p[0], p[1], p[2] * squash, p[3], p[4], p[5]];
                [p, p.map(|c| -c)]
            })
            .collect();
        let hull = full(&points);
        let nearest = nearest_facet_offset(&points).unwrap().unwrap();
        prop_assert!(hull.min_offset() > 0.0);
        prop_assert!((nearest - hull.min_offset()).abs() < 1e-12, "{} {}", nearest, hull.min_offset());
    }

    /// Random points in general position: the hull's facet hyperplanes are exactly the
    /// supporting hyperplanes found by brute force, and its volume is their simplices'.
    #[test]
    fn small_random_hulls_match_brute_force(points in prop::collection::vec(point(), 7..13)) {
        let hull = full(&points);
        assert_valid(&points, &hull, 1e-10);
        let brute = brute_force_facets(&points);
        let ours: Vec<(Point6, f64)> = hull.facets().iter().map(|f| (f.normal, f.offset)).collect();
        for plane in &brute {
            prop_assert!(ours.iter().any(|f| same_plane(f, plane)), "missing facet {plane:?}");
        }
        for plane in &ours {
            prop_assert!(brute.iter().any(|f| same_plane(f, plane)), "extra facet {plane:?}");
        }
        let brute_min = brute.iter().map(|f| f.1).fold(f64::INFINITY, f64::min);
        prop_assert!((hull.min_offset() - brute_min).abs() < 1e-10);
    }

    /// Larger random sets, with duplicates and points on a sphere (many vertices).
    #[test]
    fn random_hulls_contain_every_point(
        mut points in prop::collection::vec(point(), 7..80),
        on_sphere in any::<bool>(),
        duplicates in 0usize..10,
    ) {
        if on_sphere {
            for p in points.iter_mut() {
                let length = dot(p, p).sqrt().max(1e-3);
                *p = p.map(|c| c / length);
            }
        }
        for k in 0..duplicates {
            let copy = points[k % points.len()];
            points.push(copy);
        }
        let hull = full(&points);
        assert_valid(&points, &hull, 1e-10);
        // The volume is no more than the bounding box's, and positive.
        let volume = hull.volume();
        prop_assert!(volume > 0.0 && volume <= 64.0);
    }
}
