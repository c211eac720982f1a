//! Pairing the new facets of a cone along their ridges through the apex: a hash table keyed
//! by the ridge's other four vertices, which also checks that every such ridge is met exactly
//! twice (the visible region's boundary is a closed manifold).

use super::DIM;

const NONE: u32 = u32::MAX;

/// A ridge through the apex: its four vertices besides the apex (in no order) and their
/// order-free hash.
#[derive(Clone, Copy, Default)]
pub(super) struct Ridge {
    key: u64,
    vertices: [u32; 4],
}

impl Ridge {
    fn same(&self, other: &Ridge) -> bool {
        self.key == other.key && self.vertices.iter().all(|v| other.vertices.contains(v))
    }
}

/// A vertex index scrambled so that sums of four rarely collide (collisions are resolved by
/// comparing the vertices).
fn scramble(v: u32) -> u64 {
    let x = (u64::from(v) + 1).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    x ^ (x >> 29)
}

/// The five ridges through the apex (at `slot`) of a new facet: for each other slot `i`, the
/// ridge opposite `vertices[i]`, and `i`.
pub(super) fn apex_ridges(vertices: &[u32; DIM], slot: usize) -> [(Ridge, usize); DIM - 1] {
    let mut others = [(0u32, 0usize); DIM - 1];
    for (k, j) in (0..DIM).filter(|&j| j != slot).enumerate() {
        others[k] = (vertices[j], j);
    }
    let total = others
        .iter()
        .fold(0u64, |t, &(v, _)| t.wrapping_add(scramble(v)));
    std::array::from_fn(|omit| {
        let mut four = [0u32; 4];
        for (slot, (_, &(v, _))) in four
            .iter_mut()
            .zip(others.iter().enumerate().filter(|&(k, _)| k != omit))
        {
            *slot = v;
        }
        let ridge = Ridge {
            key: total.wrapping_sub(scramble(others[omit].0)),
            vertices: four,
        };
        (ridge, others[omit].1)
    })
}

/// What [`RidgeTable::insert`] found.
pub(super) enum Paired {
    /// The ridge is new: stored.
    First,
    /// The ridge's other facet, and the slot it is across in that facet.
    With(u32, usize),
}

/// A hash table of the ridges of one cone, each met twice (two cone facets share it): the first
/// time it is stored, the second it is paired. Entries are stamped so that a reset is O(1).
#[derive(Default)]
pub(super) struct RidgeTable {
    entries: Vec<Entry>,
    stamp: u32,
    /// Ridges met once so far.
    pub(super) unpaired: usize,
}

#[derive(Clone, Copy, Default)]
struct Entry {
    ridge: Ridge,
    /// The facet that met the ridge first (`NONE` once paired), and the slot it is across.
    facet: u32,
    slot: u32,
    stamp: u32,
}

impl RidgeTable {
    /// Empties the table and makes room for `ridges` insertions (at most half as many keys).
    pub(super) fn reset(&mut self, ridges: usize) {
        let size = ridges.next_power_of_two().max(16);
        self.stamp = self.stamp.wrapping_add(1);
        if self.entries.len() < size || self.stamp == 0 {
            self.entries = vec![Entry::default(); size];
            self.stamp = 1;
        }
        self.unpaired = 0;
    }

    /// Stores `ridge` of `facet` (across its `slot`), or pairs it with the facet that met it
    /// first. `None` when it is met a third time (the cone is not a manifold).
    pub(super) fn insert(&mut self, ridge: Ridge, facet: u32, slot: usize) -> Option<Paired> {
        let mask = self.entries.len() - 1;
        let mut i = (ridge.key ^ (ridge.key >> 32)) as usize & mask;
        loop {
            let entry = &mut self.entries[i];
            if entry.stamp != self.stamp {
                *entry = Entry {
                    ridge,
                    facet,
                    slot: slot as u32,
                    stamp: self.stamp,
                };
                self.unpaired += 1;
                return Some(Paired::First);
            }
            if entry.ridge.same(&ridge) {
                if entry.facet == NONE {
                    return None;
                }
                let first = Paired::With(entry.facet, entry.slot as usize);
                entry.facet = NONE;
                self.unpaired -= 1;
                return Some(first);
            }
            i = (i + 1) & mask;
        }
    }
}
