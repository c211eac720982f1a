//! The convex hull of points in six dimensions (wrench space): quickhull with simplicial facets.
//!
//! The output is triangulated like Qhull's `Qt`: every facet is a 5-simplex of six input points,
//! with a unit outward normal `n` and an offset `b` such that `n . x <= b` inside. A flat facet of
//! more than six points (a friction cone's polygon lies in a 2-flat, so they are common here) is
//! several coplanar simplices, each carrying (to rounding) the same hyperplane. Facets are not
//! merged, so a point on a flat face that was added before the corners around it stays a vertex
//! (Qhull would drop it); offsets and volume are unaffected.
//!
//! How it stays robust without exact arithmetic (wrench sets are full of exact coplanarities: a
//! friction polygon lies in a 2-flat, a Minkowski sum in many):
//!
//! * The points are scaled by a power of two (exact) so that their largest coordinate is in
//!   `(0.5, 1]`; every tolerance is relative to that extent, and big or tiny inputs cannot
//!   overflow.
//! * A point is outside a facet only beyond [`DISTANCE_TOLERANCE`]; points within it are taken
//!   as on the hull's boundary (Qhull's "coplanar" points) and dropped: the hull may miss a point
//!   by that distance.
//! * A new facet through a horizon ridge `R` and the apex `p` takes its normal from the two
//!   facets `V` (visible) and `N` (not) that meet at `R`: `n = (-d_N) n_V + d_V n_N`, normalised,
//!   with `d` the apex's distances. That is exactly the hyperplane through `R` and `p`, outward by
//!   construction, with no elimination; its offset is taken at the apex, a vertex, so offsets
//!   do not drift from facet to facet. Only the first simplex's facets are solved from their
//!   vertices.
//! * An apex within the tolerance beyond `N` is coplanar with it: the new facet takes `N`'s
//!   hyperplane unchanged, as if merged with it, so the simplices of a flat face agree to
//!   rounding and see later points alike. If that new facet would fold back over `N` (the
//!   apex is over `N` itself), the apex is retried with the facets it is coplanar with counted
//!   as visible, which re-triangulates the flat face around it.
//! * The new facets are paired along their ridges through the apex by a hash table, which also
//!   checks that the visible region's boundary is a closed manifold (every ridge met exactly
//!   twice). Where rounding breaks that, the apex is retried with other visibility thresholds
//!   (up to 1e-10) and, failing all, dropped as on the boundary rather than corrupting the hull.
//! * An apex barely beyond the facet that holds it (below 1e-9) is looked up in every facet and
//!   started from the one it is farthest beyond: near-coplanar facets would otherwise cut its
//!   visible region in two.
//! * The volume sums signed simplices over a consistently oriented surface, so that any
//!   rounding-level overlap of coplanar simplices cancels.
//! * Points spanning fewer than six dimensions (every point within [`FLAT_TOLERANCE`] of a
//!   5-flat) are reported as [`Hull::Degenerate`], with the dimension found.
//!
//! [`nearest_facet_offset`] runs the same machinery lazily, expanding only the facet nearest the
//! origin, for the epsilon of a hull known to contain the origin.

use crate::error::{ensure_finite, Result};

mod builder;
#[cfg(test)]
mod tests;

use builder::Builder;

/// The dimension of wrench space.
pub const DIM: usize = 6;

/// A point of wrench space.
pub type Point6 = [f64; DIM];

/// How far (relative to the points' largest absolute coordinate) a point must lie beyond a
/// facet's hyperplane to count as outside it: some 50 times the rounding of a distance.
pub const DISTANCE_TOLERANCE: f64 = 1e-13;

/// Points all within this distance (relative to their largest absolute coordinate) of a flat of
/// fewer than six dimensions span only that flat: their hull is [`Hull::Degenerate`].
pub const FLAT_TOLERANCE: f64 = 1e-10;

/// `6!`: a 6-simplex's volume is `|det| / 6!`.
const SIX_FACTORIAL: f64 = 720.0;

/// One facet of a hull: a 5-simplex of input points and its hyperplane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Facet {
    /// Indices of the six input points that span the facet, ordered so that the surface is
    /// consistently oriented: `det(v_0 - c, .., v_5 - c) > 0` for a point `c` inside.
    pub vertices: [usize; DIM],
    /// The unit outward normal.
    pub normal: Point6,
    /// The hyperplane's offset: `normal . x <= offset` inside, so it is the signed distance of
    /// the origin from the facet's hyperplane (positive when the origin is on its inner side).
    pub offset: f64,
}

/// The result of [`convex_hull`].
#[derive(Debug, Clone, PartialEq)]
pub enum Hull {
    /// The points span all six dimensions.
    Full(ConvexHull),
    /// The points lie (within [`FLAT_TOLERANCE`]) in a flat of `dimension < 6` dimensions: the
    /// hull has no interior, no facets and no volume.
    Degenerate {
        /// The affine dimension of the points (0 for one point or none).
        dimension: usize,
    },
}

/// A full-dimensional convex hull in six dimensions.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvexHull {
    facets: Vec<Facet>,
    /// The input, scaled by `1 / scale`.
    scaled: Vec<Point6>,
    scale: f64,
    /// A point strictly inside (scaled): the first simplex's centroid.
    interior: Point6,
}

impl ConvexHull {
    /// The facets, in no particular order.
    pub fn facets(&self) -> &[Facet] {
        &self.facets
    }

    /// The smallest facet offset: the radius of the largest origin-centred ball inside the hull
    /// when positive; zero or negative when the origin is on the boundary or outside (then its
    /// negation is the farthest the origin lies beyond any facet's hyperplane).
    pub fn min_offset(&self) -> f64 {
        self.facets
            .iter()
            .map(|f| f.offset)
            .fold(f64::INFINITY, f64::min)
    }

    /// The six-dimensional volume: the sum over facets of the signed simplex they make with an
    /// interior point (signed, so that where rounding has folded coplanar simplices over each
    /// other the overlap cancels). Computed on each call (one 6x6 determinant per facet); `+inf`
    /// if it overflows.
    pub fn volume(&self) -> f64 {
        let mut total = 0.0;
        for facet in &self.facets {
            let mut rows = [[0.0; DIM]; DIM];
            for (row, &v) in rows.iter_mut().zip(&facet.vertices) {
                *row = sub(&self.scaled[v], &self.interior);
            }
            total += determinant(rows);
        }
        total.max(0.0) / SIX_FACTORIAL * self.scale.powi(DIM as i32)
    }

    /// The indices of the input points that are vertices of some facet, ascending.
    pub fn vertices(&self) -> Vec<usize> {
        let mut vertices: Vec<usize> = self.facets.iter().flat_map(|f| f.vertices).collect();
        vertices.sort_unstable();
        vertices.dedup();
        vertices
    }
}

/// The convex hull of `points`.
///
/// Duplicated and coplanar points are allowed; points spanning fewer than six dimensions give
/// [`Hull::Degenerate`]. A non-finite coordinate is an [`Error::NonFinite`](crate::Error).
///
/// ```
/// use handplan::grasp::quality::hull::{convex_hull, Hull};
///
/// // The cross-polytope: +-e_i. Its facets are the 64 sign patterns, at 1/sqrt(6).
/// let mut points = Vec::new();
/// for axis in 0..6 {
///     for sign in [-1.0, 1.0] {
///         let mut p = [0.0; 6];
///         p[axis] = sign;
///         points.push(p);
///     }
/// }
/// let Hull::Full(hull) = convex_hull(&points)? else { panic!("full-dimensional") };
/// assert_eq!(hull.facets().len(), 64);
/// assert!((hull.min_offset() - 1.0 / 6f64.sqrt()).abs() < 1e-12);
/// assert!((hull.volume() - 64.0 / 720.0).abs() < 1e-12);
/// # Ok::<(), handplan::Error>(())
/// ```
pub fn convex_hull(points: &[Point6]) -> Result<Hull> {
    let (scaled, scale) = match prepare(points)? {
        Prepared::Scaled { points, scale } => (points, scale),
        Prepared::Degenerate(dimension) => return Ok(Hull::Degenerate { dimension }),
    };
    let simplex = match initial_simplex(&scaled) {
        Ok(simplex) => simplex,
        Err(dimension) => return Ok(Hull::Degenerate { dimension }),
    };
    let mut builder = Builder::new(scaled.len(), 40 * scaled.len() + 64);
    let Some(interior) = builder.start(&scaled, &simplex) else {
        return Ok(Hull::Degenerate { dimension: DIM - 1 });
    };
    builder.run_full(&scaled);
    let facets = builder
        .facets()
        .map(|(vertices, normal, offset)| Facet {
            vertices: vertices.map(|v| v as usize),
            normal,
            offset: offset * scale,
        })
        .collect();
    Ok(Hull::Full(ConvexHull {
        facets,
        scaled,
        scale,
        interior,
    }))
}

/// The smallest facet offset of the hull of `points`, for a hull **known to contain the origin
/// strictly** (a force-closure wrench set): the same as [`ConvexHull::min_offset`], but found by
/// always expanding the facet nearest the origin until no point lies beyond it, so that only the
/// part of the hull near the inscribed ball is built. `None` if the points are degenerate.
///
/// Why it is exact: the hull of any subset of the points has a smaller inscribed ball (or does
/// not contain the origin, offset <= 0), so its nearest facet is no farther than the true
/// epsilon; once no point lies beyond that facet, it is a facet of the full hull, no nearer
/// than the true epsilon either. If the origin is not strictly inside, the value returned is
/// meaningless (the subset argument fails): use [`convex_hull`] then.
pub fn nearest_facet_offset(points: &[Point6]) -> Result<Option<f64>> {
    let (scaled, scale) = match prepare(points)? {
        Prepared::Scaled { points, scale } => (points, scale),
        Prepared::Degenerate(_) => return Ok(None),
    };
    let Ok(simplex) = initial_simplex(&scaled) else {
        return Ok(None);
    };
    let mut builder = Builder::new(scaled.len(), 1024);
    if builder.start(&scaled, &simplex).is_none() {
        return Ok(None);
    }
    Ok(Some(builder.run_nearest(&scaled) * scale))
}

enum Prepared {
    Scaled { points: Vec<Point6>, scale: f64 },
    Degenerate(usize),
}

/// Checks the points and scales them by a power of two (exactly) into `[-1, 1]`.
fn prepare(points: &[Point6]) -> Result<Prepared> {
    if let Some(i) = points.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
        ensure_finite(&format!("points[{i}]"), &points[i])?;
    }
    let extent = points
        .iter()
        .flat_map(|p| p.iter())
        .fold(0.0f64, |m, c| m.max(c.abs()));
    if extent == 0.0 {
        return Ok(Prepared::Degenerate(0));
    }
    let scale = 2f64.powi(extent.log2().ceil() as i32);
    let inverse = 1.0 / scale;
    Ok(Prepared::Scaled {
        points: points.iter().map(|p| p.map(|c| c * inverse)).collect(),
        scale,
    })
}

/// Seven affinely independent points chosen greedily (each the farthest from the flat of those
/// before it), or the dimension of the flat that holds every point.
fn initial_simplex(points: &[Point6]) -> std::result::Result<[u32; DIM + 1], usize> {
    if points.is_empty() {
        return Err(0);
    }
    let mut mean = [0.0; DIM];
    for p in points {
        for (m, x) in mean.iter_mut().zip(p) {
            *m += x / points.len() as f64;
        }
    }
    let first = farthest(points.iter().map(|p| sub(p, &mean)));
    let origin = points[first];
    let mut residuals: Vec<Point6> = points.iter().map(|p| sub(p, &origin)).collect();
    let mut simplex = [first as u32; DIM + 1];
    let mut basis: Vec<Point6> = Vec::with_capacity(DIM);
    for (k, vertex) in simplex.iter_mut().enumerate().skip(1) {
        let best = farthest(residuals.iter().copied());
        let height = dot(&residuals[best], &residuals[best]).sqrt();
        if height <= FLAT_TOLERANCE {
            return Err(k - 1);
        }
        // Re-orthogonalised once more: the residual lost digits to cancellation.
        let mut direction = residuals[best];
        for b in &basis {
            let along = dot(&direction, b);
            direction = std::array::from_fn(|i| direction[i] - along * b[i]);
        }
        let length = dot(&direction, &direction).sqrt();
        direction = direction.map(|c| c / length);
        for r in residuals.iter_mut() {
            let along = dot(r, &direction);
            *r = std::array::from_fn(|i| r[i] - along * direction[i]);
        }
        basis.push(direction);
        *vertex = best as u32;
    }
    Ok(simplex)
}

fn farthest(vectors: impl Iterator<Item = Point6>) -> usize {
    let mut best = (0, f64::NEG_INFINITY);
    for (i, v) in vectors.enumerate() {
        let d = dot(&v, &v);
        if d > best.1 {
            best = (i, d);
        }
    }
    best.0
}

/// The unit normal (either orientation) and offset of the hyperplane through six points, by
/// Gaussian elimination with complete pivoting of their five differences; `None` if they are
/// affinely dependent.
pub(crate) fn hyperplane_through(corners: &[Point6; DIM]) -> Option<(Point6, f64)> {
    let mut rows = [[0.0; DIM]; DIM - 1];
    for (row, corner) in rows.iter_mut().zip(&corners[1..]) {
        *row = sub(corner, &corners[0]);
    }
    let mut columns: [usize; DIM] = std::array::from_fn(|i| i);
    for k in 0..DIM - 1 {
        let (mut pr, mut pc, mut best) = (k, k, 0.0);
        for (r, row) in rows.iter().enumerate().skip(k) {
            for c in k..DIM {
                if row[columns[c]].abs() > best {
                    (pr, pc, best) = (r, c, row[columns[c]].abs());
                }
            }
        }
        if best <= f64::MIN_POSITIVE {
            return None;
        }
        rows.swap(k, pr);
        columns.swap(k, pc);
        let pivot = rows[k][columns[k]];
        for r in k + 1..DIM - 1 {
            let factor = rows[r][columns[k]] / pivot;
            for &c in &columns[k..] {
                rows[r][c] -= factor * rows[k][c];
            }
        }
    }
    // The free unknown (last pivot column) is 1; back substitution gives the others.
    let mut normal = [0.0; DIM];
    normal[columns[DIM - 1]] = 1.0;
    for k in (0..DIM - 1).rev() {
        let sum: f64 = columns[k + 1..]
            .iter()
            .map(|&c| rows[k][c] * normal[c])
            .sum();
        normal[columns[k]] = -sum / rows[k][columns[k]];
    }
    let length = dot(&normal, &normal).sqrt();
    if !(length.is_finite() && length > 0.0) {
        return None;
    }
    let normal = normal.map(|c| c / length);
    let offset = corners.iter().map(|c| dot(&normal, c)).sum::<f64>() / DIM as f64;
    Some((normal, offset))
}

/// The determinant of a 6x6 matrix (rows), by Gaussian elimination with partial pivoting.
pub(crate) fn determinant(mut rows: [[f64; DIM]; DIM]) -> f64 {
    let mut det = 1.0;
    for k in 0..DIM {
        let pivot_row = (k..DIM)
            .max_by(|&a, &b| rows[a][k].abs().total_cmp(&rows[b][k].abs()))
            .unwrap_or(k);
        if rows[pivot_row][k] == 0.0 {
            return 0.0;
        }
        if pivot_row != k {
            rows.swap(k, pivot_row);
            det = -det;
        }
        let pivot_values = rows[k];
        det *= pivot_values[k];
        for row in rows.iter_mut().skip(k + 1) {
            let factor = row[k] / pivot_values[k];
            for (x, p) in row.iter_mut().zip(&pivot_values).skip(k + 1) {
                *x -= factor * p;
            }
        }
    }
    det
}

#[inline]
pub(crate) fn dot(a: &Point6, b: &Point6) -> f64 {
    // Three independent pairs summed as a tree: the hull's hottest line (a sequential sum makes
    // every add wait for the previous one).
    (a[0] * b[0] + a[1] * b[1]) + (a[2] * b[2] + a[3] * b[3]) + (a[4] * b[4] + a[5] * b[5])
}

pub(crate) fn sub(a: &Point6, b: &Point6) -> Point6 {
    std::array::from_fn(|i| a[i] - b[i])
}
