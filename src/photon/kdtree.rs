//! A left-balanced kd-tree in one flat array (Jensen 2001, §6.4): node i (from 1) has its
//! children at 2i and 2i + 1, so no pointers are stored. The array holds the points in the
//! tree's *in-order* (each node after its left subtree and before its right), where heap node
//! i sits at a position with a closed form (`InOrder`); Jensen stores them in heap order
//! instead. This layout is what the median splits leave behind, so the build writes no second
//! array, and each subtree is a contiguous run. The split axes of the split nodes (a sixteenth
//! of them, below) are kept in a byte array by heap index.
//!
//! Building: the points are split at the median on the axis of largest extent of the node's
//! points, recursively, with `select_nth_unstable` (linear-time selection, no full sorts) and
//! the two halves built in parallel. The median index is chosen so that the tree is complete
//! and left-balanced, which leaves each subtree's root at its in-order position. Each node
//! measures its children's bounding boxes right after its selection, in one pass with four
//! independent min/max accumulators (the single-accumulator loop was a long dependency chain),
//! and hands them down; a child of more than [`NARROW_MIN`] points gets its parent's box cut by
//! the splitting plane instead, as in Jensen's balancing.
//!
//! Buckets: queries scan the subtrees of the last `SCAN_LEVELS` levels whole instead of
//! descending into them (below), so the build does not split them: a node deeper than that
//! gets its subtree's points in whatever order the selection above left them, and split axis
//! 3. That saves the four levels where nodes are smallest and selection costs the most per
//! point. On one thread the build takes about 0.9 of the `kd-tree` crate's time on the same
//! photons, 1 M or 10 M of them (kd-tree cycles axes without measuring them; BENCHMARKS.md).
//!
//! Storage: the points themselves and one byte per split node, so a photon map takes about
//! 24 bytes per photon. Queries walk the points directly: a bucket is one run of the array, and
//! a separate heap-order array of positions made them no faster (BENCHMARKS.md).
//!
//! Querying: [`KdTree::knn`] keeps the k nearest points found so far in a max-heap and prunes
//! every subtree whose cell lies farther than the current k-th distance (or the maximum
//! radius), the cell distance kept incrementally (Arya & Mount 1993). Subtrees of the last few
//! levels are scanned whole, as runs of the in-order.

use crate::math::Vec3;
use std::sync::atomic::{AtomicU8, Ordering};

/// A point the tree can hold.
pub trait KdPoint: Copy + Send + Sync {
    /// The position.
    fn pos(&self) -> [f32; 3];

    /// The position in lanes 0–2, lane 3 anything (the build ignores it). A point whose
    /// position is followed by four more bytes returns those, so that it loads in one piece.
    #[inline]
    fn pos4(&self) -> [f32; 4] {
        let p = self.pos();
        [p[0], p[1], p[2], p[2]]
    }
}

/// A left-balanced kd-tree.
#[derive(Clone, Debug)]
pub struct KdTree<T> {
    /// The points in in-order (each split node after its left subtree, before its right).
    items: Vec<T>,
    /// Split axes of the split nodes by heap index (index 0 unused).
    axes: Vec<u8>,
    /// Heap index → in-order position.
    order: InOrder,
}

/// The most points a tree holds (queries name points by `u32`; 2³⁰ photons would take 24 GiB).
pub const MAX_POINTS: usize = (1 << 30) - 1;

/// A child of more points than this chooses its split axis from its parent's box cut by the
/// splitting plane (Jensen's balancing), not from its own: near the root of a large tree the
/// two hardly differ, and measuring it is one more pass through memory per level that misses
/// every cache (BENCHMARKS.md). Smaller children measure their points, which keeps the splits
/// of points on planes from running along a plane's normal.
pub const NARROW_MIN: usize = 1 << 18;

/// Subtrees at least this large are built in parallel.
const PARALLEL_MIN: usize = 1 << 14;

/// Subtrees of at most this many levels are searched by scanning all their nodes (a run of the
/// in-order), instead of by descending. At least 2, so that every node descended through has
/// both children.
const SCAN_LEVELS: u32 = 4;

/// The last heap index of a split node in a tree of `n`: past it, subtrees have at most
/// `SCAN_LEVELS` levels (i·2^L > n), which queries scan and the build leaves unsplit.
fn scan_from(n: usize) -> usize {
    n >> SCAN_LEVELS
}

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

/// A far subtree still to visit: its root, the squared distance from the query to its cell
/// (`rd`), and the squared per-axis distances to the cell that make up `rd`.
#[derive(Clone, Copy, Default)]
struct Pending {
    node: u32,
    rd: f32,
    off2: [f32; 3],
}

impl<T: KdPoint> KdTree<T> {
    /// Balances `points` into a tree. Points with a non-finite coordinate are left out (the
    /// selection's comparison assumes finite positions).
    ///
    /// # Panics
    /// With more than [`MAX_POINTS`] points.
    #[must_use]
    pub fn build(mut points: Vec<T>) -> KdTree<T> {
        // The box, and in the same pass whether every coordinate is finite; only if not do the
        // non-finite points go.
        let (mut bounds, finite) = Bounds::of_finite(&points);
        if !finite {
            points.retain(|p| p.pos().iter().all(|x| x.is_finite()));
            bounds = Bounds::of(&points);
        }
        let n = points.len();
        if n == 0 {
            return KdTree { items: Vec::new(), axes: Vec::new(), order: InOrder::new(1) };
        }
        assert!(n <= MAX_POINTS, "too many points for a kd-tree: {n} (at most {MAX_POINTS})");
        let scan_from = scan_from(n);
        // The split nodes' axes, by heap index (the recursion's halves write disjoint entries).
        let axes: Vec<AtomicU8> = (0..=scan_from).map(|_| AtomicU8::new(3)).collect();
        split(&mut points, bounds, 1, scan_from, &axes);
        let axes = axes.into_iter().map(AtomicU8::into_inner).collect();
        KdTree { items: points, axes, order: InOrder::new(n) }
    }

    /// The points, in the tree's order, to be reused.
    #[must_use]
    pub fn into_points(self) -> Vec<T> {
        self.items
    }

    /// Number of points.
    #[must_use]
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// True when the tree holds no point.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// The points in the tree's in-order: node i at index [`KdTree::position`]`(i)`.
    #[must_use]
    pub fn points(&self) -> &[T] {
        &self.items
    }

    /// Point `i` of [`KdTree::points`] (as [`KdTree::knn`] names them).
    #[must_use]
    #[inline]
    pub fn point(&self, i: u32) -> &T {
        &self.items[i as usize]
    }

    /// The index in [`KdTree::points`] of the node with heap index `i` (from 1).
    #[must_use]
    #[inline]
    pub fn position(&self, i: u32) -> usize {
        self.order.of(i as usize)
    }

    /// The split axis of node `i`: 0, 1 or 2 where [`KdTree::is_split`], else 3.
    #[must_use]
    pub fn axis(&self, i: u32) -> u8 {
        self.axes.get(i as usize).copied().unwrap_or(3)
    }

    /// Whether node `i` splits its subtree by a plane that queries descend through. The other
    /// nodes lie in buckets: subtrees of at most `SCAN_LEVELS` levels that queries scan whole,
    /// whose points are in no particular order (split axis 3).
    #[must_use]
    pub fn is_split(&self, i: u32) -> bool {
        i as usize <= scan_from(self.len())
    }

    /// The node with heap index `i` (from 1).
    #[must_use]
    #[inline]
    pub fn node(&self, i: u32) -> &T {
        &self.items[self.position(i)]
    }

    /// The (up to) `k` nearest points to `x` within distance √`r2_max` that `accept` admits,
    /// into `out` as (squared distance, index in [`KdTree::points`]), arranged as a max-heap on
    /// distance (the farthest first). Returns the squared distance of the farthest, or `r2_max`
    /// when fewer than `k` were found.
    pub fn knn(&self, x: Vec3, k: usize, r2_max: f32, accept: impl Fn(&T) -> bool, out: &mut Vec<(f32, u32)>) -> f32 {
        out.clear();
        let n = self.len();
        if n == 0 || k == 0 {
            return r2_max;
        }
        out.reserve(k.min(n));
        let (items, order) = (&self.items[..], self.order);
        let x = x.to_array();
        let mut r2 = r2_max;
        // Offers point j (in-order) to the heap. (A function, not a closure: the compiler
        // left the closure out of line, a call per point.)
        #[inline(always)]
        fn offer<T: KdPoint>(
            (items, x, k): (&[T], [f32; 3], usize),
            accept: &impl Fn(&T) -> bool,
            out: &mut Vec<(f32, u32)>,
            j: usize,
            r2: f32,
        ) -> f32 {
            let p = items[j].pos();
            let d2 = (p[0] - x[0]).powi(2) + (p[1] - x[1]).powi(2) + (p[2] - x[2]).powi(2);
            if d2 < r2 && accept(&items[j]) { heap_insert(out, k, d2, j as u32, r2) } else { r2 }
        }
        let query = (items, x, k);
        // Nodes past this index are scanned whole.
        let scan_from = scan_from(n);
        let axes = &self.axes[..=scan_from];
        // Far subtrees still to visit; their depths increase up the stack, so 32 suffice.
        let mut stack = [Pending::default(); 32];
        let mut top = 0usize;
        let (mut i, mut rd, mut off2) = (1usize, 0.0f32, [0.0f32; 3]);
        loop {
            // Walk down from node i, nearer child first, pushing the farther one. The cell of
            // the nearer child is as far from x as its parent's; the farther one's is as far,
            // with the distance along the split axis replaced by that to the plane (Arya &
            // Mount 1993): rd' = rd − off²[a] + δ².
            while i <= scan_from {
                let j = order.of(i);
                r2 = offer(query, &accept, out, j, r2);
                // Below 3 at a split node; `% 3` spares the bounds checks.
                let a = usize::from(axes[i]) % 3;
                let delta = x[a] - items[j].pos()[a];
                let (near, far) = if delta < 0.0 { (2 * i, 2 * i + 1) } else { (2 * i + 1, 2 * i) };
                let rd_far = rd - off2[a] + delta * delta;
                if rd_far < r2 {
                    let mut o = off2;
                    o[a] = delta * delta;
                    stack[top] = Pending { node: far as u32, rd: rd_far, off2: o };
                    top += 1;
                }
                i = near;
            }
            // A bucket: its points are a run of the in-order, from its leftmost node to its
            // rightmost.
            let (mut first, mut last) = (i, i);
            while 2 * first <= n {
                first *= 2;
            }
            while 2 * last < n {
                last = 2 * last + 1;
            }
            for j in order.of(first)..=order.of(last) {
                r2 = offer(query, &accept, out, j, r2);
            }
            // Next far subtree whose cell the current radius still reaches.
            loop {
                if top == 0 {
                    return r2;
                }
                top -= 1;
                let e = stack[top];
                if e.rd < r2 {
                    (i, rd, off2) = (e.node as usize, e.rd, e.off2);
                    break;
                }
            }
        }
    }
}

impl<T: KdPoint> KdTree<T> {
    /// Calls `each(point, d²)` for every point closer to `x` than √`r2`, in an order that
    /// depends only on the tree and `x` (the descent of [`KdTree::knn`] with a fixed radius).
    pub fn within(&self, x: Vec3, r2: f32, mut each: impl FnMut(&T, f32)) {
        let n = self.len();
        if n == 0 {
            return;
        }
        let (items, order) = (&self.items[..], self.order);
        let x = x.to_array();
        let mut offer = |j: usize| {
            let p = items[j].pos();
            let d2 = (p[0] - x[0]).powi(2) + (p[1] - x[1]).powi(2) + (p[2] - x[2]).powi(2);
            if d2 < r2 {
                each(&items[j], d2);
            }
        };
        let scan_from = scan_from(n);
        let axes = &self.axes[..=scan_from];
        let mut stack = [Pending::default(); 32];
        let mut top = 0usize;
        let (mut i, mut rd, mut off2) = (1usize, 0.0f32, [0.0f32; 3]);
        loop {
            // Down from node i, nearer child first; a farther child whose cell lies within
            // the radius waits on the stack (rd' = rd − off²[a] + δ², as in `knn`).
            while i <= scan_from {
                let j = order.of(i);
                offer(j);
                let a = usize::from(axes[i]) % 3;
                let delta = x[a] - items[j].pos()[a];
                let (near, far) = if delta < 0.0 { (2 * i, 2 * i + 1) } else { (2 * i + 1, 2 * i) };
                let rd_far = rd - off2[a] + delta * delta;
                if rd_far < r2 {
                    let mut o = off2;
                    o[a] = delta * delta;
                    stack[top] = Pending { node: far as u32, rd: rd_far, off2: o };
                    top += 1;
                }
                i = near;
            }
            // A bucket: a run of the in-order.
            let (mut first, mut last) = (i, i);
            while 2 * first <= n {
                first *= 2;
            }
            while 2 * last < n {
                last = 2 * last + 1;
            }
            for j in order.of(first)..=order.of(last) {
                offer(j);
            }
            let Some(e) = stack[..top].last().copied() else { return };
            top -= 1;
            (i, rd, off2) = (e.node as usize, e.rd, e.off2);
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
            if h[parent].0 >= d2 {
                break;
            }
            h[c] = h[parent];
            c = parent;
        }
        h[c] = (d2, i);
        return if h.len() == k { h[0].0 } else { r2 };
    }
    // Replace the farthest and sift down.
    let h = h.as_mut_slice();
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

/// The bounding box of some points in lanes 0–2; lane 3 means nothing (four lanes make the
/// loops SIMD-friendly).
#[derive(Clone, Copy)]
struct Bounds {
    lo: [f32; 4],
    hi: [f32; 4],
}

impl Bounds {
    const EMPTY: Bounds = Bounds { lo: [f32::INFINITY; 4], hi: [f32::NEG_INFINITY; 4] };

    /// Grows the box to hold `p`. (`if` rather than f32::min/max: plain minps/maxps, no NaN
    /// logic; positions are finite.)
    #[inline]
    fn add(&mut self, p: [f32; 4]) {
        for ((lo, hi), &x) in self.lo.iter_mut().zip(&mut self.hi).zip(&p) {
            *lo = if x < *lo { x } else { *lo };
            *hi = if x > *hi { x } else { *hi };
        }
    }

    /// The box of `pts`, with four independent accumulators so that the min/max chains overlap.
    fn of<T: KdPoint>(pts: &[T]) -> Bounds {
        Bounds::accumulate(pts, T::pos4, |_| {})
    }

    /// [`Bounds::of`], and whether all coordinates are finite: 0 · x is NaN for an infinite or
    /// NaN x, and a sum with a NaN stays NaN.
    fn of_finite<T: KdPoint>(pts: &[T]) -> (Bounds, bool) {
        let mut zero = [0.0f32; 4];
        let lanes = |t: &T| {
            let p = t.pos();
            [p[0], p[1], p[2], p[2]]
        };
        let b = Bounds::accumulate(pts, lanes, |p| {
            for (z, x) in zero.iter_mut().zip(p) {
                *z += 0.0 * x;
            }
        });
        (b, zero.iter().all(|z| *z == 0.0))
    }

    /// The box of `lanes` of each point, each also handed to `each`.
    #[inline]
    fn accumulate<T>(pts: &[T], lanes: impl Fn(&T) -> [f32; 4], mut each: impl FnMut([f32; 4])) -> Bounds {
        let mut acc = [Bounds::EMPTY; 4];
        let mut add = |a: &mut Bounds, p: [f32; 4]| {
            a.add(p);
            each(p);
        };
        let mut chunks = pts.chunks_exact(4);
        for c in &mut chunks {
            for j in 0..4 {
                add(&mut acc[j], lanes(&c[j]));
            }
        }
        for k in chunks.remainder() {
            add(&mut acc[0], lanes(k));
        }
        let [a, b, c, d] = acc;
        a.union(&b).union(&c.union(&d))
    }

    /// The two halves of this box on either side of the plane at `x` on `axis`.
    fn cut(self, axis: usize, x: f32) -> (Bounds, Bounds) {
        let (mut left, mut right) = (self, self);
        left.hi[axis] = x;
        right.lo[axis] = x;
        (left, right)
    }

    /// The box holding both (an empty box holds nothing: its corners are ±∞).
    fn union(mut self, o: &Bounds) -> Bounds {
        for ((lo, hi), (&olo, &ohi)) in self.lo.iter_mut().zip(&mut self.hi).zip(o.lo.iter().zip(&o.hi)) {
            *lo = if olo < *lo { olo } else { *lo };
            *hi = if ohi > *hi { ohi } else { *hi };
        }
        self
    }

    /// The axis of largest extent (the first of equals).
    fn widest(&self) -> usize {
        let e = [self.hi[0] - self.lo[0], self.hi[1] - self.lo[1], self.hi[2] - self.lo[2]];
        if e[0] >= e[1] && e[0] >= e[2] {
            0
        } else if e[1] >= e[2] {
            1
        } else {
            2
        }
    }
}

/// Partitions `pts` (whose box is `bounds`), the subtree of heap node `h`,
/// recursively so that each subtree's root sits at its in-order position (index
/// `left_size(len)` of its slice), its split axis in `axes[h]`. Subtrees of nodes past
/// `scan_from` are buckets: queries scan them whole, so their points stay in any order.
fn split<T: KdPoint>(pts: &mut [T], bounds: Bounds, h: usize, scan_from: usize, axes: &[AtomicU8]) {
    let n = pts.len();
    if h > scan_from {
        return;
    }
    let axis = bounds.widest();
    let m = left_size(n);
    // Median selection, with the axis a constant in each instance of the comparison.
    match axis {
        0 => select::<T, 0>(pts, m),
        1 => select::<T, 1>(pts, m),
        _ => select::<T, 2>(pts, m),
    }
    axes[h].store(axis as u8, Ordering::Relaxed);
    let plane = pts[m].pos()[axis];
    let (left, rest) = pts.split_at_mut(m);
    let right = &mut rest[1..];
    // A bucket needs no box; a child of more than NARROW_MIN points takes this box cut by the
    // splitting plane (Jensen's rule), a smaller one its own.
    let (cut_left, cut_right) = bounds.cut(axis, plane);
    let of = |pts: &[T], h: usize, cut: Bounds| {
        if h > scan_from {
            Bounds::EMPTY
        } else if pts.len() > NARROW_MIN {
            cut
        } else {
            Bounds::of(pts)
        }
    };
    let (lb, rb) = (of(left, 2 * h, cut_left), of(right, 2 * h + 1, cut_right));
    if n >= PARALLEL_MIN {
        rayon::join(|| split(left, lb, 2 * h, scan_from, axes), || split(right, rb, 2 * h + 1, scan_from, axes));
    } else {
        split(left, lb, 2 * h, scan_from, axes);
        split(right, rb, 2 * h + 1, scan_from, axes);
    }
}

/// Puts the m-th smallest on axis `A` at index m, the smaller (or equal) before, the larger
/// after. (A plain three-way comparison, a little faster than `total_cmp`: positions are finite,
/// as photons and irradiance points come from ray hits.)
fn select<T: KdPoint, const A: usize>(pts: &mut [T], m: usize) {
    pts.select_nth_unstable_by(m, |a, b| {
        let (a, b) = (a.pos()[A], b.pos()[A]);
        if a < b {
            std::cmp::Ordering::Less
        } else if b < a {
            std::cmp::Ordering::Greater
        } else {
            std::cmp::Ordering::Equal
        }
    });
}

/// In-order positions (from 0) of the heap nodes (from 1) of a left-balanced tree of `n` nodes.
#[derive(Clone, Copy, Debug)]
struct InOrder {
    /// The last level.
    last: u32,
    /// The nodes of the last level.
    rest: usize,
}

impl InOrder {
    fn new(n: usize) -> InOrder {
        let last = usize::BITS - 1 - n.leading_zeros();
        InOrder { last, rest: n + 1 - (1 << last) }
    }

    /// The in-order position of heap node `h`.
    fn of(self, h: usize) -> usize {
        let d = usize::BITS - 1 - h.leading_zeros();
        let j = h - (1 << d);
        if d == self.last {
            // After j nodes of the last level and the j nodes between them.
            return 2 * j;
        }
        // In the full tree of `last` levels, node (d, j) follows (2j + 1)·2^(last−1−d) − 1
        // nodes; below it, the last level would have (2j + 1)·2^(last−1−d) slots before it, of
        // which the first `rest` are filled.
        let before = (2 * j + 1) << (self.last - 1 - d);
        before - 1 + before.min(self.rest)
    }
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

    #[test]
    fn in_order_positions_match_the_recursive_layout() {
        // In-order position of each heap node, from the recursive definition (root of a slice
        // of `len` at `start + left_size(len)`).
        fn walk(start: usize, len: usize, h: usize, pos: &mut [usize]) {
            if len > 0 {
                let m = left_size(len);
                pos[h] = start + m;
                walk(start, m, 2 * h, pos);
                walk(start + m + 1, len - m - 1, 2 * h + 1, pos);
            }
        }
        for n in 1..2000 {
            let mut pos = vec![0; n + 1];
            walk(0, n, 1, &mut pos);
            for (h, &p) in pos.iter().enumerate().skip(1) {
                assert_eq!(InOrder::new(n).of(h), p, "n = {n}, h = {h}");
            }
        }
    }
}
