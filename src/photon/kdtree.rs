//! A left-balanced kd-tree in one flat array (Jensen 2001, §6.4): node i (from 1) has its
//! children at 2i and 2i + 1, so no pointers are stored; each node keeps its split axis.
//!
//! Building: the points are split at the median on the axis of largest extent, recursively,
//! with `select_nth_unstable` (linear-time selection, no full sorts) and the two halves built in
//! parallel. The median index is chosen so that the tree is complete and left-balanced. The
//! recursion leaves the points in *in-order* sequence, from which one linear pass writes the
//! heap order.
//!
//! Querying: [`KdTree::knn`] keeps the k nearest points found so far in a max-heap and prunes
//! every subtree whose splitting plane lies farther than the current k-th distance (or the
//! maximum radius).

use crate::math::Vec3;
use std::cmp::Ordering;

/// A point the tree can hold: a position and room for the split axis.
pub trait KdPoint: Copy + Send + Sync {
    /// The position.
    fn pos(&self) -> [f32; 3];
    /// The split axis stored at this node (3 for a leaf).
    fn axis(&self) -> u8;
    /// Sets the split axis.
    fn set_axis(&mut self, axis: u8);
}

impl KdPoint for super::Photon {
    #[inline]
    fn pos(&self) -> [f32; 3] {
        self.p
    }
    #[inline]
    fn axis(&self) -> u8 {
        self.axis
    }
    #[inline]
    fn set_axis(&mut self, axis: u8) {
        self.axis = axis;
    }
}

/// A left-balanced kd-tree.
#[derive(Clone, Debug)]
pub struct KdTree<T> {
    /// Nodes in heap order; index 0 is unused (a copy of the root), node i at `nodes[i]`.
    nodes: Vec<T>,
}

/// Subtrees at least this large are built in parallel.
const PARALLEL_MIN: usize = 1 << 14;

/// Size of the left subtree of a complete, left-balanced tree of `n` nodes.
#[must_use]
pub fn left_size(n: usize) -> usize {
    if n <= 1 {
        return 0;
    }
    // Levels 0..h−1 are full (2^h − 1 nodes); the last level holds the rest, left first.
    let h = usize::BITS - 1 - n.leading_zeros();
    let full = (1usize << h) - 1;
    let half = 1usize << (h - 1);
    (full - 1) / 2 + (n - full).min(half)
}

impl<T: KdPoint> KdTree<T> {
    /// Balances `points` into a tree.
    #[must_use]
    pub fn build(mut points: Vec<T>) -> KdTree<T> {
        let Some(&first) = points.first() else { return KdTree { nodes: Vec::new() } };
        split(&mut points);
        let mut nodes = vec![first; points.len() + 1];
        to_heap(&points, &mut nodes, 1);
        nodes[0] = nodes[1];
        KdTree { nodes }
    }

    /// Number of points.
    #[must_use]
    pub fn len(&self) -> usize {
        self.nodes.len().saturating_sub(1)
    }

    /// True when the tree holds no point.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.nodes.len() <= 1
    }

    /// The points in heap order (node i at index i − 1).
    #[must_use]
    pub fn points(&self) -> &[T] {
        self.nodes.get(1..).unwrap_or(&[])
    }

    /// The node with heap index `i` (from 1).
    #[must_use]
    #[inline]
    pub fn node(&self, i: u32) -> &T {
        &self.nodes[i as usize]
    }

    /// The (up to) `k` nearest points to `x` within distance √`r2_max` that `accept` admits,
    /// into `out` as (squared distance, heap index), arranged as a max-heap on distance (the
    /// farthest first). Returns the squared distance of the farthest, or `r2_max` when fewer
    /// than `k` were found.
    pub fn knn(&self, x: Vec3, k: usize, r2_max: f32, accept: impl Fn(&T) -> bool, out: &mut Vec<(f32, u32)>) -> f32 {
        out.clear();
        let n = self.len();
        if n == 0 || k == 0 {
            return r2_max;
        }
        let x = x.to_array();
        let mut r2 = r2_max;
        // Far subtrees still to visit, with the squared distance to their splitting plane.
        let mut stack: [(u32, f32); 64] = [(0, 0.0); 64];
        let mut top = 0usize;
        let mut i = 1usize;
        loop {
            // Walk down from node i, nearer child first, pushing the farther one.
            loop {
                let node = &self.nodes[i];
                let p = node.pos();
                let d2 = (p[0] - x[0]).powi(2) + (p[1] - x[1]).powi(2) + (p[2] - x[2]).powi(2);
                if d2 < r2 && accept(node) {
                    r2 = heap_insert(out, k, d2, i as u32, r2);
                }
                let left = 2 * i;
                if left > n {
                    break;
                }
                let axis = node.axis() as usize;
                let delta = x[axis] - p[axis];
                let (near, far) = if delta < 0.0 { (left, left + 1) } else { (left + 1, left) };
                if far <= n && delta * delta < r2 {
                    stack[top] = (far as u32, delta * delta);
                    top += 1;
                }
                if near > n {
                    break;
                }
                i = near;
            }
            // Next far subtree that the current radius still reaches.
            loop {
                if top == 0 {
                    return r2;
                }
                top -= 1;
                let (j, plane2) = stack[top];
                if plane2 < r2 {
                    i = j as usize;
                    break;
                }
            }
        }
    }
}

/// Adds (d2, i) to the max-heap `h` of at most `k` entries; returns the new search radius².
#[inline]
fn heap_insert(h: &mut Vec<(f32, u32)>, k: usize, d2: f32, i: u32, r2: f32) -> f32 {
    if h.len() < k {
        // Sift up.
        h.push((d2, i));
        let mut c = h.len() - 1;
        while c > 0 {
            let parent = (c - 1) / 2;
            if h[parent].0 >= h[c].0 {
                break;
            }
            h.swap(parent, c);
            c = parent;
        }
        return if h.len() == k { h[0].0 } else { r2 };
    }
    // Replace the farthest and sift down.
    let len = h.len();
    let mut c = 0;
    loop {
        let l = 2 * c + 1;
        if l >= len {
            break;
        }
        let r = l + 1;
        let big = if r < len && h[r].0 > h[l].0 { r } else { l };
        if h[big].0 <= d2 {
            break;
        }
        h[c] = h[big];
        c = big;
    }
    h[c] = (d2, i);
    h[0].0
}

/// Partitions `pts` recursively so that each subtree's root sits at its in-order position
/// (index `left_size(len)` of its slice), with its split axis set.
fn split<T: KdPoint>(pts: &mut [T]) {
    let n = pts.len();
    if n <= 1 {
        if let Some(p) = pts.first_mut() {
            p.set_axis(3);
        }
        return;
    }
    // Axis of largest extent.
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for p in pts.iter() {
        let q = p.pos();
        for a in 0..3 {
            lo[a] = lo[a].min(q[a]);
            hi[a] = hi[a].max(q[a]);
        }
    }
    let ext = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    let axis = if ext[0] >= ext[1] && ext[0] >= ext[2] {
        0
    } else if ext[1] >= ext[2] {
        1
    } else {
        2
    };
    let m = left_size(n);
    pts.select_nth_unstable_by(m, |a, b| a.pos()[axis].partial_cmp(&b.pos()[axis]).unwrap_or(Ordering::Equal));
    pts[m].set_axis(axis as u8);
    let (left, rest) = pts.split_at_mut(m);
    let right = &mut rest[1..];
    if n >= PARALLEL_MIN {
        rayon::join(|| split(left), || split(right));
    } else {
        split(left);
        split(right);
    }
}

/// Writes the in-order subtree `pts` into `heap` with its root at heap index `i`.
fn to_heap<T: KdPoint>(pts: &[T], heap: &mut [T], i: usize) {
    if pts.is_empty() {
        return;
    }
    let m = left_size(pts.len());
    heap[i] = pts[m];
    to_heap(&pts[..m], heap, 2 * i);
    to_heap(&pts[m + 1..], heap, 2 * i + 1);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn left_sizes_make_complete_left_balanced_trees() {
        // Size of the subtree rooted at heap index i of an n-node heap, counted directly.
        fn count(i: usize, n: usize) -> usize {
            if i > n { 0 } else { 1 + count(2 * i, n) + count(2 * i + 1, n) }
        }
        for n in 1..2000 {
            assert_eq!(left_size(n), count(2, n), "n = {n}");
        }
    }
}
