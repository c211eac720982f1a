//! The quickhull machinery behind [`super::convex_hull`] and [`super::nearest_facet_offset`]:
//! facets with neighbours and outside sets, the visible region of an apex, the cone over its
//! horizon (its facets paired by walking around the faces they share), and the repartition of
//! outside points. No allocation per facet: facets live in one
//! vector (dead ones recycled), outside sets are lists threaded through one per-point array,
//! and the scratch lists are kept between insertions.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use super::{determinant, dot, hyperplane_through, sub, Point6, DIM, DISTANCE_TOLERANCE};

/// The visibility thresholds tried in turn while the cone of an apex cannot be built (a new
/// facet folds over a coplanar neighbour, or the visible region's boundary is not a closed
/// manifold): the tolerance; minus the tolerance (the facets the apex is coplanar with count as
/// visible); then larger ones, above the rounding of nearly coplanar facets.
const VISIBILITY_TOLERANCES: [f64; 5] =
    [DISTANCE_TOLERANCE, -DISTANCE_TOLERANCE, 1e-12, 1e-11, 1e-10];

/// An apex less than this (relative) beyond the facet whose outside set holds it is looked up
/// in every facet: see [`Builder::deepest_facet`].
const MARGINAL_REACH: f64 = 1e-9;

const NONE: u32 = u32::MAX;

/// A facet under construction, with its neighbours (`neighbours[j]` across the ridge opposite
/// `vertices[j]`) and its outside set (a list threaded through `Builder::next_outside`).
#[derive(Debug, Clone, Copy)]
struct Node {
    vertices: [u32; DIM],
    neighbours: [u32; DIM],
    normal: Point6,
    offset: f64,
    outside: u32,
    furthest: u32,
    furthest_distance: f64,
    /// The apex being added when `apex_distance` and `visible` were last set.
    stamp: u32,
    apex_distance: f64,
    visible: bool,
    alive: bool,
    /// The stamp of the insertion that created this facet (0: the first simplex).
    cone: u32,
    /// Whether `det(v_0 - c, .., v_5 - c) > 0` for an interior `c`: the surface is oriented
    /// consistently (a new facet inherits it from the visible facet it replaces a vertex of).
    positive: bool,
}

pub(super) struct Builder {
    /// The first simplex's centroid: inside every hull to come.
    interior: Point6,
    facets: Vec<Node>,
    free: Vec<u32>,
    /// Per point: the next point of the same outside set, and the facet whose set it joined.
    next_outside: Vec<u32>,
    owner: Vec<u32>,
    /// Facets that were given outside points (some since emptied or dead).
    pending: Vec<u32>,
    stamp: u32,
    visible: Vec<u32>,
    horizon: Vec<(u32, usize)>,
    created: Vec<u32>,
    /// Per visible facet (by id, valid for the current insertion): the new facet built on each
    /// of its horizon ridges (by slot).
    cone_child: Vec<[u32; DIM]>,
    /// Facets by offset, nearest the origin first (the lazy mode only).
    nearest: BinaryHeap<ByOffset>,
}

impl Builder {
    pub(super) fn new(points: usize, facets: usize) -> Builder {
        Builder {
            interior: [0.0; DIM],
            facets: Vec::with_capacity(facets),
            free: Vec::new(),
            next_outside: vec![NONE; points],
            owner: vec![NONE; points],
            pending: Vec::new(),
            stamp: 0,
            visible: Vec::with_capacity(256),
            horizon: Vec::with_capacity(256),
            created: Vec::with_capacity(256),
            cone_child: Vec::new(),
            nearest: BinaryHeap::new(),
        }
    }

    /// The alive facets: vertices (ordered positively, see [`Node::positive`]), normal, offset
    /// (scaled units).
    pub(super) fn facets(&self) -> impl Iterator<Item = ([u32; DIM], Point6, f64)> + '_ {
        self.facets.iter().filter(|f| f.alive).map(|f| {
            let mut vertices = f.vertices;
            if !f.positive {
                vertices.swap(0, 1);
            }
            (vertices, f.normal, f.offset)
        })
    }

    /// The first simplex's seven facets, and every other point in the outside set of the first
    /// facet it is outside of. Returns the simplex's centroid (`None`: a flat simplex).
    pub(super) fn start(&mut self, points: &[Point6], simplex: &[u32; DIM + 1]) -> Option<Point6> {
        let mut centroid = [0.0; DIM];
        for &v in simplex {
            for (c, x) in centroid.iter_mut().zip(&points[v as usize]) {
                *c += x / (DIM + 1) as f64;
            }
        }
        for omitted in 0..=DIM {
            let mut vertices = [0u32; DIM];
            let mut neighbours = [0u32; DIM];
            let mut slot = 0;
            for (j, &v) in simplex.iter().enumerate() {
                if j != omitted {
                    vertices[slot] = v;
                    // The facet across the ridge opposite v is the one that omits v.
                    neighbours[slot] = j as u32;
                    slot += 1;
                }
            }
            let corners = vertices.map(|v| points[v as usize]);
            let (mut normal, mut offset) = hyperplane_through(&corners)?;
            let positive = determinant(corners.map(|x| sub(&x, &centroid))) > 0.0;
            if dot(&normal, &points[simplex[omitted] as usize]) > offset {
                normal = normal.map(|c| -c);
                offset = -offset;
            }
            self.facets.push(Node {
                vertices,
                neighbours,
                normal,
                offset,
                outside: NONE,
                furthest: NONE,
                furthest_distance: 0.0,
                stamp: 0,
                apex_distance: 0.0,
                visible: false,
                alive: true,
                cone: 0,
                positive,
            });
        }
        self.interior = centroid;
        for (i, p) in points.iter().enumerate() {
            if simplex.contains(&(i as u32)) {
                continue;
            }
            for f in 0..=DIM {
                let d = distance(&self.facets[f], p);
                if d > DISTANCE_TOLERANCE {
                    self.assign(i as u32, f as u32, d);
                    break;
                }
            }
        }
        Some(centroid)
    }

    /// Adds furthest points until no facet has an outside set. Each round removes one point from
    /// the outside sets for good (added or dropped), so there are fewer rounds than points.
    pub(super) fn run_full(&mut self, points: &[Point6]) {
        while let Some(f) = self.pending.pop() {
            let node = &self.facets[f as usize];
            if !node.alive || node.outside == NONE {
                continue;
            }
            let (apex, reach) = (node.furthest, node.furthest_distance);
            if !self.insert(points, apex, f, reach) {
                self.drop_outside(points, f, apex);
            }
        }
    }

    /// Expands the facet nearest the origin (adding its furthest outside point, or any point
    /// beyond it) until none lies beyond it, and returns its offset. Rounds are bounded as in
    /// [`Builder::run_full`].
    pub(super) fn run_nearest(&mut self, points: &[Point6]) -> f64 {
        for f in 0..self.facets.len() as u32 {
            self.push_nearest(f);
        }
        while let Some(entry) = self.nearest.pop() {
            let f = entry.facet;
            let node = self.facets[f as usize];
            if !node.alive || node.cone != entry.cone {
                continue;
            }
            let (apex, reach) = if node.outside != NONE {
                (node.furthest, node.furthest_distance)
            } else {
                match self.beyond(points, f) {
                    Some(found) => found,
                    None => return node.offset,
                }
            };
            if self.insert(points, apex, f, reach) {
                for k in 0..self.created.len() {
                    self.push_nearest(self.created[k]);
                }
            } else {
                let owner = self.owner[apex as usize];
                if owner != NONE {
                    self.drop_outside(points, owner, apex);
                }
                self.push_nearest(f);
            }
        }
        // Not reached (every alive facet has an entry); the nearest alive facet.
        self.facets()
            .map(|(_, _, offset)| offset)
            .fold(f64::INFINITY, f64::min)
    }

    fn push_nearest(&mut self, facet: u32) {
        let node = &self.facets[facet as usize];
        self.nearest.push(ByOffset {
            offset: node.offset,
            facet,
            cone: node.cone,
        });
    }

    /// The outstanding point (in any outside set) farthest beyond `facet`, if one is.
    fn beyond(&mut self, points: &[Point6], facet: u32) -> Option<(u32, f64)> {
        let facets = &self.facets;
        self.pending
            .retain(|&g| facets[g as usize].alive && facets[g as usize].outside != NONE);
        let node = &self.facets[facet as usize];
        let mut best: Option<(u32, f64)> = None;
        for &g in &self.pending {
            let mut q = self.facets[g as usize].outside;
            while q != NONE {
                let d = distance(node, &points[q as usize]);
                if d > DISTANCE_TOLERANCE && best.is_none_or(|(_, bd)| d > bd) {
                    best = Some((q, d));
                }
                q = self.next_outside[q as usize];
            }
        }
        best
    }

    /// Adds `apex` (at `reach` beyond the visible facet `start`), raising the visibility
    /// threshold while the cone cannot be built. False if it never could.
    fn insert(&mut self, points: &[Point6], apex: u32, start: u32, reach: f64) -> bool {
        let (start, reach) = if reach < MARGINAL_REACH {
            self.deepest_facet(&points[apex as usize], start, reach)
        } else {
            (start, reach)
        };
        let added = VISIBILITY_TOLERANCES
            .iter()
            .take_while(|&&t| t < reach)
            .any(|&t| self.add_point(points, apex, start, t));
        if added {
            // The apex may sit in the outside set of a facet it did not see (lazy mode).
            let owner = self.owner[apex as usize];
            if owner != NONE && self.facets[owner as usize].alive {
                self.drop_outside(points, owner, apex);
            }
        }
        added
    }

    /// The alive facet `p` is farthest beyond (`start` at `reach` unless one is farther). An
    /// apex barely beyond its facet may be nearly coplanar with it and far beyond facets
    /// elsewhere, with only rounding-level distances between: the visible region, grown from
    /// the facet it barely sees, would miss those.
    fn deepest_facet(&self, p: &Point6, start: u32, reach: f64) -> (u32, f64) {
        let mut best = (start, reach);
        for (f, node) in self.facets.iter().enumerate() {
            if node.alive {
                let d = distance(node, p);
                if d > best.1 {
                    best = (f as u32, d);
                }
            }
        }
        best
    }

    fn assign(&mut self, point: u32, facet: u32, distance: f64) {
        let node = &mut self.facets[facet as usize];
        if node.outside == NONE {
            node.furthest_distance = f64::NEG_INFINITY;
            self.pending.push(facet);
        }
        self.next_outside[point as usize] = node.outside;
        self.owner[point as usize] = facet;
        node.outside = point;
        if distance > node.furthest_distance {
            node.furthest = point;
            node.furthest_distance = distance;
        }
    }

    /// Removes `point` from `facet`'s outside set, if there.
    fn drop_outside(&mut self, points: &[Point6], facet: u32, point: u32) {
        let mut kept = NONE;
        let mut q = self.facets[facet as usize].outside;
        while q != NONE {
            let next = self.next_outside[q as usize];
            if q != point {
                self.next_outside[q as usize] = kept;
                kept = q;
            }
            q = next;
        }
        self.owner[point as usize] = NONE;
        let node = &mut self.facets[facet as usize];
        node.outside = kept;
        node.furthest = NONE;
        node.furthest_distance = f64::NEG_INFINITY;
        let mut q = kept;
        while q != NONE {
            let d = distance(node, &points[q as usize]);
            if d > node.furthest_distance {
                node.furthest = q;
                node.furthest_distance = d;
            }
            q = self.next_outside[q as usize];
        }
        if kept != NONE {
            self.pending.push(facet);
        }
    }

    /// Replaces the facets `apex` sees (beyond `tolerance`) by the cone from `apex` to their
    /// horizon. Returns false, with the hull untouched, where rounding leaves no consistent cone.
    fn add_point(&mut self, points: &[Point6], apex: u32, start: u32, tolerance: f64) -> bool {
        let p = points[apex as usize];
        // Stamps start at 1: 0 is the first simplex's cone.
        self.stamp = self.stamp.checked_add(1).unwrap_or(1);
        let stamp = self.stamp;
        self.find_visible(&p, start, tolerance, stamp);
        if !self.build_cone(points, apex, stamp) {
            self.release_created();
            return false;
        }
        for h in 0..self.horizon.len() {
            let (v, slot) = self.horizon[h];
            let created = self.created[h];
            let across = self.facets[created as usize].neighbours[slot];
            let beyond = &mut self.facets[across as usize];
            if let Some(s) = beyond.neighbours.iter().position(|&x| x == v) {
                beyond.neighbours[s] = created;
            }
        }
        self.repartition(points, apex);
        true
    }

    /// The facets `p` is beyond `tolerance` of, connected to `start` (into `visible`, marked
    /// with `stamp`), and the horizon ridges `(visible facet, slot)` across which a facet is not.
    fn find_visible(&mut self, p: &Point6, start: u32, tolerance: f64, stamp: u32) {
        self.visible.clear();
        self.horizon.clear();
        let node = &mut self.facets[start as usize];
        node.stamp = stamp;
        node.apex_distance = distance(node, p);
        node.visible = true;
        self.visible.push(start);
        let mut head = 0;
        while head < self.visible.len() {
            let v = self.visible[head];
            head += 1;
            for slot in 0..DIM {
                let n = self.facets[v as usize].neighbours[slot];
                let node = &mut self.facets[n as usize];
                if node.stamp != stamp {
                    node.stamp = stamp;
                    node.apex_distance = distance(node, p);
                    node.visible = node.apex_distance > tolerance;
                    if node.visible {
                        self.visible.push(n);
                    }
                }
                if !node.visible {
                    self.horizon.push((v, slot));
                }
            }
        }
    }

    /// One new facet per horizon ridge (`created[h]` for `horizon[h]`), linked to its horizon
    /// neighbour and to the other new facets. False if a hyperplane cannot be formed or the
    /// ridges through the apex do not pair up.
    fn build_cone(&mut self, points: &[Point6], apex: u32, stamp: u32) -> bool {
        let p = &points[apex as usize];
        self.created.clear();
        for h in 0..self.horizon.len() {
            let (v, slot) = self.horizon[h];
            let visible = &self.facets[v as usize];
            let across = visible.neighbours[slot];
            let beyond = &self.facets[across as usize];
            let coplanar = beyond.apex_distance > 0.0;
            let (normal, offset) = if coplanar {
                // The apex is within the tolerance beyond N: coplanar with it. The new facet
                // takes N's hyperplane as it is, as if merged with N (a negative weight below
                // would tilt it over N; raising the plane to the apex would let such raises add
                // up from facet to facet).
                (beyond.normal, beyond.offset)
            } else {
                // The hyperplane through the ridge (on both facets) and the apex. A visible
                // facet within the tolerance (inclusive visibility) counts as through the apex.
                let a = -beyond.apex_distance;
                let b = visible.apex_distance.max(0.0);
                let normal: Point6 =
                    std::array::from_fn(|k| a * visible.normal[k] + b * beyond.normal[k]);
                let length = dot(&normal, &normal).sqrt();
                if length.is_nan() || length <= 1e-12 * (a + b) {
                    return false;
                }
                let inverse = 1.0 / length;
                let normal = normal.map(|c| c * inverse);
                // Offset at the apex, a vertex, so that offsets do not drift parent to child.
                (normal, dot(&normal, p))
            };
            let visible_positive = visible.positive;
            let visible_normal = visible.normal;
            let mut vertices = visible.vertices;
            vertices[slot] = apex;
            let mut neighbours = [NONE; DIM];
            neighbours[slot] = across;
            let id = self.allocate(Node {
                vertices,
                neighbours,
                normal,
                offset,
                outside: NONE,
                furthest: NONE,
                furthest_distance: 0.0,
                stamp: 0,
                apex_distance: 0.0,
                visible: false,
                alive: true,
                cone: stamp,
                positive: visible_positive,
            });
            self.created.push(id);
            // Only a coplanar pair can fold far enough to matter (elsewhere the apex beyond V is
            // across the ridge from N), so the determinant is spent there alone.
            if coplanar
                && dot(&visible_normal, &normal) > 1.0 - 1e-9
                && self.folded(points, &vertices, visible_positive)
            {
                return false;
            }
        }
        self.pair_cone(stamp)
    }

    /// Links the new facets to each other across their ridges through the apex. The ridge of
    /// the facet built on horizon ridge `(v, s)` opposite `v[i]` holds the apex and the four
    /// vertices `R = v \ {v[s], v[i]}`; the facets around `R` form a cycle, the visible ones an
    /// arc whose two ends are horizon ridges. Walking the arc from `v` (across the ridge
    /// opposite `v[i]`, then on around `R` through visible facets) finds the other end, and the
    /// facet built there is the neighbour. False where a walk does not end on a horizon ridge
    /// (a visible region whose boundary is not a manifold).
    fn pair_cone(&mut self, stamp: u32) -> bool {
        if self.cone_child.len() < self.facets.len() {
            self.cone_child.resize(self.facets.len(), [NONE; DIM]);
        }
        for h in 0..self.horizon.len() {
            let (v, slot) = self.horizon[h];
            self.cone_child[v as usize][slot] = self.created[h];
        }
        let limit = self.visible.len() + 2;
        for h in 0..self.horizon.len() {
            let (v, s) = self.horizon[h];
            let child = self.created[h];
            for i in 0..DIM {
                if i == s || self.facets[child as usize].neighbours[i] != NONE {
                    continue;
                }
                let start = &self.facets[v as usize];
                let (mut c, mut leave, mut other) = (v, start.vertices[i], start.vertices[s]);
                let mut found = None;
                for _ in 0..limit {
                    let facet = &self.facets[c as usize];
                    let Some(at) = facet.vertices.iter().position(|&x| x == leave) else {
                        return false;
                    };
                    let next = facet.neighbours[at];
                    let n = &self.facets[next as usize];
                    if !(n.stamp == stamp && n.visible) {
                        let Some(back) = facet.vertices.iter().position(|&x| x == other) else {
                            return false;
                        };
                        found = Some((self.cone_child[c as usize][at], back));
                        break;
                    }
                    let Some(k) = n.neighbours.iter().position(|&x| x == c) else {
                        return false;
                    };
                    let d = n.vertices[k];
                    (c, leave, other) = (next, other, d);
                }
                let Some((partner, back)) = found else {
                    return false;
                };
                if partner == NONE || partner == child {
                    return false;
                }
                self.facets[child as usize].neighbours[i] = partner;
                let across = &mut self.facets[partner as usize].neighbours[back];
                if *across != NONE && *across != child {
                    return false;
                }
                *across = child;
            }
        }
        true
    }

    /// Whether the simplex `vertices` (orientation `positive`) is turned inside out as seen from
    /// the interior point: a new facet coplanar with its horizon neighbour folded back over it
    /// (the apex is over the neighbour, not beyond the ridge).
    fn folded(&self, points: &[Point6], vertices: &[u32; DIM], positive: bool) -> bool {
        let mut rows = vertices.map(|v| sub(&points[v as usize], &self.interior));
        if !positive {
            rows.swap(0, 1);
        }
        let size: f64 = rows.iter().map(|r| dot(r, r).sqrt()).product();
        determinant(rows) < -1e-12 * size
    }

    /// Moves the outside points of the visible facets (but the apex) to the first new facet
    /// they are outside of, or drops them (now inside), and frees the visible facets.
    fn repartition(&mut self, points: &[Point6], apex: u32) {
        for k in 0..self.visible.len() {
            let v = self.visible[k];
            let mut q = self.facets[v as usize].outside;
            while q != NONE {
                let next = self.next_outside[q as usize];
                if q != apex {
                    self.owner[q as usize] = NONE;
                    let x = &points[q as usize];
                    for c in 0..self.created.len() {
                        let f = self.created[c];
                        let d = distance(&self.facets[f as usize], x);
                        if d > DISTANCE_TOLERANCE {
                            self.assign(q, f, d);
                            break;
                        }
                    }
                }
                q = next;
            }
            let node = &mut self.facets[v as usize];
            node.alive = false;
            node.outside = NONE;
            self.free.push(v);
        }
    }

    fn allocate(&mut self, node: Node) -> u32 {
        match self.free.pop() {
            Some(id) => {
                self.facets[id as usize] = node;
                id
            }
            None => {
                self.facets.push(node);
                (self.facets.len() - 1) as u32
            }
        }
    }

    fn release_created(&mut self) {
        for k in 0..self.created.len() {
            let id = self.created[k];
            self.facets[id as usize].alive = false;
            self.free.push(id);
        }
        self.created.clear();
    }
}

fn distance(facet: &Node, x: &Point6) -> f64 {
    dot(&facet.normal, x) - facet.offset
}

/// A facet in the lazy mode's heap: the nearest the origin (smallest offset) pops first.
/// `cone` tells a stale entry (its slot since recycled) from a live one.
struct ByOffset {
    offset: f64,
    facet: u32,
    cone: u32,
}

impl Ord for ByOffset {
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .offset
            .total_cmp(&self.offset)
            .then(other.facet.cmp(&self.facet))
    }
}

impl PartialOrd for ByOffset {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl PartialEq for ByOffset {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for ByOffset {}
