//! Sum tree: prefix-sum queries over per-slot priorities in O(log n).
//!
//! The tree is a complete binary tree over `capacity` leaves padded to the
//! next power of two, stored as an implicit heap (`nodes[1]` is the root,
//! node `i` has children `2i` and `2i + 1`, leaf `j` is node `P + j`). The
//! padding leaves are 0 and can never be returned (non-power-of-two
//! capacities). Node sums are f64 and each parent is always
//! recomputed as `left + right` from its children, never updated by deltas,
//! so sums cannot drift and a rebuild from the leaves gives identical bits.

/// Prefix-sum tree over non-negative f64 priorities.
///
/// Leaf `j` owns the interval `(prefix(j), prefix(j) + value(j)]` of
/// `[0, total]`; a query `u` returns the leaf whose interval contains it, and
/// never a leaf whose value is 0 — a query of 0 maps to the first non-zero
/// leaf, a query at or past `total` to the last non-zero one.
///
/// ```
/// use navrl::replay::SumTree;
/// let mut t = SumTree::new(3);
/// t.set(0, 0.1);
/// t.set(2, 0.1);
/// assert_eq!(t.find(0.1), 0);
/// assert_eq!(t.find(0.1 + 1e-6), 2);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct SumTree {
    capacity: usize,
    /// Number of leaves including padding: a power of two ≥ capacity.
    leaves: usize,
    /// `nodes[0]` unused; `nodes[1]` root; `nodes[leaves + j]` leaf j.
    nodes: Vec<f64>,
}

impl SumTree {
    /// A tree of `capacity` zero leaves (`capacity ≥ 1`).
    pub fn new(capacity: usize) -> SumTree {
        assert!(capacity >= 1, "SumTree capacity must be at least 1");
        let leaves = capacity.next_power_of_two();
        SumTree { capacity, leaves, nodes: vec![0.0; 2 * leaves] }
    }

    /// Number of usable leaves.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Sum of all leaves.
    pub fn total(&self) -> f64 {
        self.nodes[1]
    }

    /// Value of leaf `index`.
    pub fn get(&self, index: usize) -> f64 {
        assert!(index < self.capacity, "SumTree index {index} out of range {}", self.capacity);
        self.nodes[self.leaves + index]
    }

    /// The leaves in order (length `capacity`).
    pub fn leaf_values(&self) -> &[f64] {
        &self.nodes[self.leaves..self.leaves + self.capacity]
    }

    /// Sets leaf `index` to `value` (finite, ≥ 0) and updates its ancestors.
    pub fn set(&mut self, index: usize, value: f64) {
        assert!(index < self.capacity, "SumTree index {index} out of range {}", self.capacity);
        debug_assert!(value.is_finite() && value >= 0.0, "SumTree value {value}");
        let mut node = self.leaves + index;
        self.nodes[node] = value;
        while node > 1 {
            node /= 2;
            self.nodes[node] = self.nodes[2 * node] + self.nodes[2 * node + 1];
        }
    }

    /// Replaces every leaf and rebuilds the inner nodes bottom-up.
    ///
    /// Gives bit-identical nodes to setting the leaves one by one, because
    /// every parent is `left + right` of its current children either way.
    pub fn rebuild_from(&mut self, values: &[f64]) {
        assert_eq!(values.len(), self.capacity, "SumTree::rebuild_from length");
        self.nodes[self.leaves..self.leaves + self.capacity].copy_from_slice(values);
        self.nodes[self.leaves + self.capacity..].fill(0.0);
        for node in (1..self.leaves).rev() {
            self.nodes[node] = self.nodes[2 * node] + self.nodes[2 * node + 1];
        }
    }

    /// The leaf whose interval `(prefix, prefix + value]` contains `query`.
    ///
    /// Descends left when `query ≤ left sum` (and the left subtree is not
    /// empty), else subtracts the left sum and descends right — unless the
    /// right subtree is empty, which only rounding or a query ≥ total can
    /// cause; then it stays left. So a zero-value leaf is never returned while
    /// `total() > 0`. Returns 0 when the tree is empty.
    pub fn find(&self, query: f64) -> usize {
        let mut node = 1;
        let mut q = query;
        while node < self.leaves {
            let left = self.nodes[2 * node];
            let right = self.nodes[2 * node + 1];
            if (q <= left && left > 0.0) || right <= 0.0 {
                node *= 2;
            } else {
                q -= left;
                node = 2 * node + 1;
            }
        }
        (node - self.leaves).min(self.capacity - 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn total_tracks_sets_and_overwrites() {
        let mut t = SumTree::new(5);
        t.set(0, 1.0);
        t.set(4, 2.5);
        t.set(0, 0.5);
        assert_eq!(t.total(), 3.0);
        assert_eq!(t.get(4), 2.5);
    }

    #[test]
    fn rebuild_equals_incremental_bits() {
        let vals: Vec<f64> = (0..37).map(|i| ((i * 7919) % 101) as f64 * 0.013).collect();
        let mut a = SumTree::new(37);
        for (i, v) in vals.iter().enumerate() {
            a.set(i, *v);
        }
        let mut b = SumTree::new(37);
        b.rebuild_from(&vals);
        let bits = |t: &SumTree| t.nodes.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a), bits(&b));
    }
}
