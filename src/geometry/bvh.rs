//! An 8-wide BVH over primitive bounding boxes: built as a binary tree by binned SAH (Wald
//! 2007), then collapsed so that each node holds the boxes of up to eight children in SIMD
//! layout (Dammertz et al. 2008, "Shallow bounding volume hierarchies"); one ray is tested
//! against all eight boxes at once with AVX2, four at a time without ([`BoxTest`]). Trees too big for the caches store their boxes quantised
//! ([`node`]). It knows nothing of primitives: traversal calls a closure for each leaf it
//! reaches, so triangles and analytic shapes share one tree. Leaves can be packed so that none
//! straddles a multiple of four slots ([`Bvh::pack_leaves`]), and `Accel` stores and tests
//! their triangles four at a time.

pub(super) mod node;

use super::pages::HugeArray;
use super::{Aabb, Ray};
use crate::simd;
pub(super) use crate::simd::prefetch;
use glam::{Vec3, Vec4};
use std::mem::MaybeUninit;

use node::{EMPTY, ExactNode, QuantisedNode, WIDTH, WideNode};

/// A slot of `prim_order` that holds no primitive (see [`Bvh::pack_leaves`]).
pub const PADDING: u32 = u32::MAX;

/// The nodes of a tree, root first, in one of the two layouts of [`node`]. A tree of one leaf
/// has none, as `Exact` (see `Default`).
#[derive(Clone, Debug)]
pub(super) enum Nodes {
    Exact(HugeArray<ExactNode>),
    Quantised(HugeArray<QuantisedNode>),
}

impl Nodes {
    /// Each node's links and child boxes, in node order. For tests.
    fn children(&self) -> Vec<(node::Links, [Aabb; WIDTH])> {
        fn of<N: WideNode>(nodes: &[N]) -> Vec<(node::Links, [Aabb; WIDTH])> {
            nodes.iter().map(|n| (*n.links(), std::array::from_fn(|i| n.child_box(i)))).collect()
        }
        match self {
            Nodes::Exact(n) => of(n),
            Nodes::Quantised(n) => of(n),
        }
    }
}

/// Which node layout (with its leaf sizes) a tree is built with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// Quantised nodes for trees of at least 2¹⁸ primitives, exact ones below.
    Auto,
    /// Exact boxes, leaves of up to 3 primitives (6 where the SAH says so).
    Exact,
    /// Quantised boxes, leaves of up to 4 primitives.
    Quantised,
}

impl Default for Nodes {
    fn default() -> Nodes {
        Nodes::Exact(HugeArray::default())
    }
}

/// The tree: nodes and the primitive order that leaves index into.
#[derive(Clone, Debug, Default)]
pub struct Bvh {
    nodes: Nodes,
    /// Bounds of everything.
    bounds: Aabb,
    /// A tree of one leaf (fewer primitives than a node can split): its primitive count.
    root_leaf: u32,
    /// Leaf slot → original primitive index.
    pub prim_order: Vec<u32>,
}

const BINS: usize = 16;
/// Deepest level of the binary tree that the SAH splits: below it, lists are halved down to
/// leaves, which takes fewer than 32 more levels.
const MAX_DEPTH: usize = 64;
/// Traversal stack size: WIDTH − 1 pushes per level of the binary tree (so also of the wide
/// one) plus the root.
pub(super) const STACK: usize = (WIDTH - 1) * (MAX_DEPTH + 32) + 2;
/// How leaves are made: at most `max` primitives, or up to `sah_max` where the SAH finds a leaf
/// cheaper than a split (a traversal step costing one primitive test).
#[derive(Clone, Copy)]
struct Leaves {
    max: usize,
    sah_max: usize,
}

/// With [`Layout::Auto`], trees of at least this many primitives are quantised ([`node`]) and
/// have leaves of [`BIG_LEAVES`]; smaller ones stay in the caches, where exact boxes and
/// smaller leaves cull more (`BENCHMARKS.md`: the Cornell boxes, and the bumpy sphere of
/// 10⁵–10⁷ triangles).
const COMPACT_FROM: usize = 1 << 18;
/// Leaves of small trees: up to 3, or 6 where the SAH says so.
const SMALL_LEAVES: Leaves = Leaves { max: 3, sah_max: 6 };
/// Leaves of big trees: one block of four triangle tests.
const BIG_LEAVES: Leaves = Leaves { max: 4, sah_max: 4 };
/// A box is met when its entry distance is at most its exit distance (or the closest hit)
/// times this: the slab distances are rounded, so the comparison is widened by pbrt's γ(3).
pub(super) const WIDEN: f32 = 1.0 + 2.0 * 3.0 * f32::EPSILON;
/// Subtrees larger than this are built in parallel.
const PARALLEL_THRESHOLD: usize = 32 * 1024;

enum BuildNode {
    Leaf { bounds: Aabb, start: usize, count: usize },
    Interior { bounds: Aabb, children: Box<[BuildNode; 2]> },
}

struct PrimInfo<'a> {
    bounds: &'a [Aabb],
    centroids: &'a [Vec3],
    leaves: Leaves,
}

impl Bvh {
    /// Builds the tree over `bounds` (one box per primitive) in the layout that suits its size
    /// (see [`Layout::Auto`]). Empty boxes are kept out of it.
    #[must_use]
    pub fn build(bounds: &[Aabb]) -> Bvh {
        Bvh::build_with(bounds, Layout::Auto)
    }

    /// [`Bvh::build`] in the given layout.
    #[must_use]
    pub fn build_with(bounds: &[Aabb], layout: Layout) -> Bvh {
        let centroids: Vec<Vec3> = bounds.iter().map(Aabb::center).collect();
        let mut order: Vec<u32> = (0..bounds.len() as u32).filter(|&i| !bounds[i as usize].is_empty()).collect();
        if order.is_empty() {
            return Bvh::default();
        }
        let compact = match layout {
            Layout::Auto => order.len() >= COMPACT_FROM,
            Layout::Exact => false,
            Layout::Quantised => true,
        };
        let leaves = if compact { BIG_LEAVES } else { SMALL_LEAVES };
        let info = PrimInfo { bounds, centroids: &centroids, leaves };
        let root = build_recursive(&info, &mut order, 0, 0);
        let bounds = root.bounds();
        let (nodes, root_leaf) = match &root {
            BuildNode::Leaf { count, .. } => (Nodes::default(), *count as u32),
            BuildNode::Interior { .. } if compact => {
                (Nodes::Quantised(HugeArray::new(collapse_all(&root, order.len()))), 0)
            }
            BuildNode::Interior { .. } => (Nodes::Exact(HugeArray::new(collapse_all(&root, order.len()))), 0),
        };
        Bvh { nodes, bounds, root_leaf, prim_order: order }
    }

    /// Bounds of everything in the tree.
    #[must_use]
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    /// The wide nodes (root first; none for a tree of one leaf) and the primitive count of
    /// a tree of one leaf.
    pub(super) fn nodes(&self) -> (&Nodes, u32) {
        (&self.nodes, self.root_leaf)
    }

    /// Bytes used by the nodes and the primitive order.
    #[must_use]
    pub fn memory_bytes(&self) -> usize {
        let nodes = match &self.nodes {
            Nodes::Exact(n) => size_of_val(&**n),
            Nodes::Quantised(n) => size_of_val(&**n),
        };
        nodes + self.prim_order.len() * 4
    }

    /// Visits leaves near to far: `hit(first, count, tmax)` returns the closest distance below
    /// `tmax` at which one of the primitives in slots `first..first + count` (indices into
    /// `prim_order`) is hit. With `any_hit`, stops at the first hit. Returns the closest
    /// distance found below `ray.tmax`. `prefetch_leaf(first, count)` may ask the cache for
    /// a leaf's primitives a little before `hit` reads them. `boxes` meets the nodes' boxes
    /// (every [`BoxTest`] finds the same boxes).
    #[inline(always)]
    pub(super) fn traverse(
        &self,
        ray: &Ray,
        any_hit: bool,
        boxes: impl BoxTest,
        prefetch_leaf: impl Fn(u32, u32),
        mut hit: impl FnMut(u32, u32, f32) -> Option<f32>,
    ) -> Option<f32> {
        match &self.nodes {
            Nodes::Exact(nodes) if nodes.is_empty() => {
                if self.root_leaf > 0 {
                    hit(0, self.root_leaf, ray.tmax)
                } else {
                    None
                }
            }
            Nodes::Exact(nodes) => traverse(nodes, ray, any_hit, boxes, prefetch_leaf, hit),
            Nodes::Quantised(nodes) => traverse(nodes, ray, any_hit, boxes, prefetch_leaf, hit),
        }
    }

    /// Renumbers the slots so that no leaf of at most `packet` primitives straddles a multiple
    /// of `packet` (larger leaves start at one), so that a leaf's primitives can be stored and
    /// tested in packets of `packet`. Leaves fill each packet in node order (near their parents
    /// in memory) while they fit; the slots left over are padding, where `prim_order` holds
    /// `PADDING`. Leaf counts do not change.
    pub fn pack_leaves(&mut self, packet: u32) {
        let packet = packet as usize;
        let mut order = Vec::with_capacity(self.prim_order.len() + self.prim_order.len() / 2);
        let links: Vec<&mut node::Links> = match &mut self.nodes {
            Nodes::Exact(n) => n.iter_mut().map(WideNode::links_mut).collect(),
            Nodes::Quantised(n) => n.iter_mut().map(WideNode::links_mut).collect(),
        };
        if links.is_empty() {
            order.clone_from(&self.prim_order);
        }
        for node in links {
            for i in 0..WIDTH {
                let (first, count) = (node.child[i] as usize, usize::from(node.count[i]));
                if node.child[i] == EMPTY || count == 0 {
                    continue;
                }
                let used = order.len() % packet;
                if used > 0 && (count > packet || used + count > packet) {
                    order.resize(order.len().next_multiple_of(packet), PADDING);
                }
                node.child[i] = order.len() as u32;
                order.extend_from_slice(&self.prim_order[first..first + count]);
            }
        }
        order.resize(order.len().next_multiple_of(packet), PADDING);
        self.prim_order = order;
    }

    /// Checks the tree's invariants: every primitive in exactly one leaf, and inside every
    /// box on the way to it from the root. For tests.
    pub fn validate(&self, bounds: &[Aabb]) -> Result<(), String> {
        let mut seen = vec![false; bounds.len()];
        let leaf = |first: u32, count: u32, within: Aabb, seen: &mut Vec<bool>| -> Result<(), String> {
            for s in first..first + count {
                let p = self.prim_order[s as usize] as usize;
                if p == PADDING as usize {
                    return Err(format!("padding in the leaf at slot {first}"));
                }
                if std::mem::replace(&mut seen[p], true) {
                    return Err(format!("primitive {p} in two leaves"));
                }
                if within.union(bounds[p]) != within {
                    return Err(format!("primitive {p} outside a box above it"));
                }
            }
            Ok(())
        };
        let nodes = self.nodes.children();
        if nodes.is_empty() {
            leaf(0, self.root_leaf, self.bounds, &mut seen)?;
        } else {
            // (node, the intersection of the boxes above it)
            let mut stack = vec![(0usize, self.bounds)];
            while let Some((n, above)) = stack.pop() {
                let (links, boxes) = &nodes[n];
                for (i, b) in boxes.iter().enumerate() {
                    let within = Aabb { min: above.min.max(b.min), max: above.max.min(b.max) };
                    match (links.child[i], u32::from(links.count[i])) {
                        (EMPTY, _) => {}
                        (c, 0) => stack.push((c as usize, within)),
                        (first, count) => leaf(first, count, within, &mut seen)?,
                    }
                }
            }
        }
        match seen.iter().zip(bounds).position(|(&s, b)| !s && !b.is_empty()) {
            Some(p) => Err(format!("primitive {p} missing")),
            None => Ok(()),
        }
    }
}

/// A ray's constants for the slab test of a node's boxes.
pub(super) struct Slabs {
    o: Vec3,
    /// 1 / d ([`safe_inverse`]).
    inv: Vec3,
    /// Per axis, whether d points down it (so the near plane is the upper one).
    neg: [bool; 3],
}

impl Slabs {
    fn new(ray: &Ray) -> Slabs {
        let inv = safe_inverse(ray.d);
        Slabs { o: ray.o, inv, neg: [inv.x < 0.0, inv.y < 0.0, inv.z < 0.0] }
    }
}

/// How a ray meets the boxes of a node: [`FourWide`] anywhere, [`EightWide`] where the CPU has
/// AVX2. Both compute every box's distances with the same operations, so they meet the same
/// boxes at the same entry distances and a render does not depend on which one ran.
pub(super) trait BoxTest: Copy {
    /// The mask of `node`'s children whose boxes the ray meets before `tmax` (bit i for
    /// child i), each child's entry distance written to `near`: the slab test, t = (bound −
    /// o) / d per axis with the near plane chosen by the direction's sign (so an inverted,
    /// empty box stays empty), entry = max of nears and 0, exit = min of fars and `tmax`.
    fn meet<N: WideNode>(self, node: &N, ray: &Slabs, tmax: f32, near: &mut [f32; WIDTH]) -> u32;
}

/// Four boxes at a time, in 128-bit vectors.
#[derive(Clone, Copy)]
pub(super) struct FourWide;

impl BoxTest for FourWide {
    #[inline(always)]
    fn meet<N: WideNode>(self, node: &N, ray: &Slabs, tmax: f32, near: &mut [f32; WIDTH]) -> u32 {
        let (ix, iy, iz) = (Vec4::splat(ray.inv.x), Vec4::splat(ray.inv.y), Vec4::splat(ray.inv.z));
        let (ox, oy, oz) = (Vec4::splat(ray.o.x), Vec4::splat(ray.o.y), Vec4::splat(ray.o.z));
        let mut mask = 0;
        for q in 0..WIDTH / 4 {
            let planes = |axis: usize| {
                let (lo, hi) = node.planes4(axis, q);
                if ray.neg[axis] { (hi, lo) } else { (lo, hi) }
            };
            let ((nx, fx), (ny, fy), (nz, fz)) = (planes(0), planes(1), planes(2));
            // (bound − o) · (1/d), subtracting first: b/d − o/d would cancel catastrophically
            // where d is small and let rays slip past boxes that touch at shared vertices.
            let n = ((nx - ox) * ix).max((ny - oy) * iy).max((nz - oz) * iz).max(Vec4::ZERO);
            let f = ((fx - ox) * ix).min((fy - oy) * iy).min((fz - oz) * iz).min(Vec4::splat(tmax));
            mask |= n.cmple(f * WIDEN).bitmask() << (4 * q);
            n.write_to_slice(&mut near[4 * q..]);
        }
        mask
    }
}

/// All eight boxes at once, in 256-bit vectors: the operations of [`FourWide`], in the same
/// order. Only made where the CPU has AVX2.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub(super) struct EightWide(());

#[cfg(target_arch = "x86_64")]
impl EightWide {
    /// The test, where this CPU has AVX2 and `FOTON_SIMD` allows it ([`simd::level`]).
    #[inline]
    pub(super) fn new() -> Option<EightWide> {
        (simd::level() >= simd::Level::Avx2 && is_x86_feature_detected!("avx2")).then_some(EightWide(()))
    }
}

#[cfg(target_arch = "x86_64")]
impl BoxTest for EightWide {
    #[inline(always)]
    fn meet<N: WideNode>(self, node: &N, ray: &Slabs, tmax: f32, near: &mut [f32; WIDTH]) -> u32 {
        // SAFETY: an `EightWide` exists only where the CPU has AVX2.
        unsafe { meet8(node, ray, tmax, near) }
    }
}

/// [`EightWide::meet`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn meet8<N: WideNode>(node: &N, ray: &Slabs, tmax: f32, near: &mut [f32; WIDTH]) -> u32 {
    use std::arch::x86_64::{
        __m256, _CMP_LE_OS, _mm_loadl_epi64, _mm256_add_ps, _mm256_cmp_ps, _mm256_cvtepi32_ps, _mm256_cvtepu8_epi32,
        _mm256_loadu_ps, _mm256_max_ps, _mm256_min_ps, _mm256_movemask_ps, _mm256_mul_ps, _mm256_set1_ps,
        _mm256_setzero_ps, _mm256_storeu_ps, _mm256_sub_ps,
    };
    let planes = |axis: usize| -> (__m256, __m256) {
        let (lo, hi) = match node.planes_of(axis) {
            // SAFETY (both loads): each reads the eight values of one array of eight.
            node::Planes::Exact(lo, hi) => unsafe { (_mm256_loadu_ps(lo.as_ptr()), _mm256_loadu_ps(hi.as_ptr())) },
            node::Planes::Quantised { origin, step, lo, hi } => {
                // origin + q · step, as `node::dequantise`.
                let plane = |q: &[u8; WIDTH]| {
                    // SAFETY: reads the eight bytes of `q`.
                    let q = unsafe { _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(_mm_loadl_epi64(q.as_ptr().cast()))) };
                    _mm256_add_ps(_mm256_set1_ps(origin), _mm256_mul_ps(q, _mm256_set1_ps(step)))
                };
                (plane(lo), plane(hi))
            }
        };
        if ray.neg[axis] { (hi, lo) } else { (lo, hi) }
    };
    let t = |plane: __m256, axis: usize| {
        _mm256_mul_ps(_mm256_sub_ps(plane, _mm256_set1_ps(ray.o[axis])), _mm256_set1_ps(ray.inv[axis]))
    };
    let ((nx, fx), (ny, fy), (nz, fz)) = (planes(0), planes(1), planes(2));
    let n = _mm256_max_ps(_mm256_max_ps(_mm256_max_ps(t(nx, 0), t(ny, 1)), t(nz, 2)), _mm256_setzero_ps());
    let f = _mm256_min_ps(_mm256_min_ps(_mm256_min_ps(t(fx, 0), t(fy, 1)), t(fz, 2)), _mm256_set1_ps(tmax));
    let met = _mm256_cmp_ps::<_CMP_LE_OS>(n, _mm256_mul_ps(f, _mm256_set1_ps(WIDEN)));
    // SAFETY: writes the eight values of `near`.
    unsafe { _mm256_storeu_ps(near.as_mut_ptr(), n) };
    _mm256_movemask_ps(met) as u32
}

/// [`Bvh::traverse`] on `nodes` (not empty).
#[inline(always)]
fn traverse<N: WideNode>(
    nodes: &[N],
    ray: &Ray,
    any_hit: bool,
    boxes: impl BoxTest,
    prefetch_leaf: impl Fn(u32, u32),
    mut hit: impl FnMut(u32, u32, f32) -> Option<f32>,
) -> Option<f32> {
    let mut tmax = ray.tmax;
    let mut found = None;
    let slabs = Slabs::new(ray);
    // Stack of (child, primitive count (0 for an interior node), entry distance), left
    // uninitialised: zeroing it cost 5 % of a render (`cargo bench --bench accel`). The
    // tree is less than MAX_DEPTH + 32 deep and each node pushes at most WIDTH − 1 more than it
    // pops, so STACK entries always suffice.
    let mut stack = [MaybeUninit::<(u32, u32, f32)>::uninit(); STACK];
    let mut sp = 0usize;
    // The node or leaf being visited: the root first, then the nearest child met, then what
    // the stack gives.
    let (mut index, mut count) = (0u32, 0u32);
    loop {
        if count > 0 {
            if let Some(t) = hit(index, count, tmax) {
                tmax = t;
                found = Some(t);
                if any_hit {
                    return found;
                }
            }
        } else {
            let node = &nodes[index as usize];
            let mut near = [0.0f32; WIDTH];
            let links = node.links();
            let mut mask = boxes.meet(node, &slabs, tmax, &mut near) & u32::from(links.used);
            // Gather the children met and ask for their cache lines now, so that their misses
            // overlap with each other and with the work until they are visited.
            let (mut met, mut nm) = ([(0u32, 0u32, 0.0f32); WIDTH], 0);
            while mask != 0 {
                let i = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                let (child, count) = (links.child[i], u32::from(links.count[i]));
                if count > 0 {
                    prefetch_leaf(child, count);
                } else {
                    prefetch(&nodes[child as usize]);
                }
                met[nm] = (child, count, near[i]);
                nm += 1;
            }
            if nm > 0 {
                // Farthest first, so that the nearest is visited now and the others are
                // popped nearest first. Any hit needs no order.
                if !any_hit {
                    insertion_sort(&mut met[..nm], |a, b| a.2 < b.2);
                }
                for m in &met[..nm - 1] {
                    stack[sp].write(*m);
                    sp += 1;
                }
                // Its entry is below tmax · WIDEN: the box test compared it with tmax.
                (index, count, _) = met[nm - 1];
                continue;
            }
        }
        // The next child on the stack that is not beyond the closest hit.
        loop {
            if sp == 0 {
                return found;
            }
            sp -= 1;
            // SAFETY: slots 0..sp (before the decrement) were each written before sp grew
            // past them, so slot sp holds an initialised value.
            let (i, c, entry) = unsafe { stack[sp].assume_init() };
            if entry <= tmax * WIDEN {
                (index, count) = (i, c);
                break;
            }
        }
    }
}

/// Sorts a few elements so that no two neighbours `a, b` are `out_of_order(a, b)`.
#[inline(always)]
fn insertion_sort<T: Copy>(v: &mut [T], out_of_order: impl Fn(&T, &T) -> bool) {
    for a in 1..v.len() {
        let mut b = a;
        while b > 0 && out_of_order(&v[b - 1], &v[b]) {
            v.swap(b - 1, b);
            b -= 1;
        }
    }
}

/// 1/d per component, a zero component first made tiny, so that 0 · ∞ never makes a NaN in
/// the slab test.
pub(super) fn safe_inverse(d: Vec3) -> Vec3 {
    let safe = |d: f32| if d.abs() < 1e-30 { 1e-30f32.copysign(d) } else { d };
    Vec3::new(1.0 / safe(d.x), 1.0 / safe(d.y), 1.0 / safe(d.z))
}

fn bounds_of(info: &PrimInfo, prims: &[u32]) -> (Aabb, Aabb) {
    let mut b = Aabb::EMPTY;
    let mut cb = Aabb::EMPTY;
    for &p in prims {
        b = b.union(info.bounds[p as usize]);
        cb = cb.with_point(info.centroids[p as usize]);
    }
    (b, cb)
}

fn build_recursive(info: &PrimInfo, prims: &mut [u32], start: usize, depth: usize) -> BuildNode {
    let (bounds, cbounds) = bounds_of(info, prims);
    let n = prims.len();
    let axis = cbounds.largest_axis();
    let extent = cbounds.extent()[axis];
    if n <= info.leaves.max {
        return BuildNode::Leaf { bounds, start, count: n };
    }
    if depth >= MAX_DEPTH || extent <= 0.0 || !extent.is_finite() {
        // Too deep, or coincident centroids: split in the middle of the list.
        return interior(info, prims, start, n / 2, bounds, depth);
    }
    // Binned SAH: histogram of centroids, then sweep both ways for the cheapest plane.
    let lo = cbounds.min[axis];
    let scale = BINS as f32 / extent;
    let bin_of = |p: u32| (((info.centroids[p as usize][axis] - lo) * scale) as usize).min(BINS - 1);
    let mut bin_bounds = [Aabb::EMPTY; BINS];
    let mut bin_count = [0usize; BINS];
    for &p in prims.iter() {
        let b = bin_of(p);
        bin_bounds[b] = bin_bounds[b].union(info.bounds[p as usize]);
        bin_count[b] += 1;
    }
    let mut left_area = [0.0f32; BINS];
    let mut left_count = [0usize; BINS];
    let (mut acc, mut cnt) = (Aabb::EMPTY, 0);
    for i in 0..BINS {
        acc = acc.union(bin_bounds[i]);
        cnt += bin_count[i];
        left_area[i] = acc.surface_area();
        left_count[i] = cnt;
    }
    let (mut best, mut best_cost) = (0usize, f32::INFINITY);
    let (mut acc, mut cnt) = (Aabb::EMPTY, 0);
    for i in (1..BINS).rev() {
        acc = acc.union(bin_bounds[i]);
        cnt += bin_count[i];
        // SAH (MacDonald & Booth 1990): C = A_L N_L + A_R N_R, relative to the parent's area.
        let cost = left_area[i - 1] * left_count[i - 1] as f32 + acc.surface_area() * cnt as f32;
        if cost < best_cost {
            best_cost = cost;
            best = i;
        }
    }
    // A leaf costs its primitive tests; a split, one traversal step and its children's tests
    // weighted by the chance of entering them (the area ratio).
    if n <= info.leaves.sah_max && n as f32 <= 1.0 + best_cost / bounds.surface_area().max(f32::MIN_POSITIVE) {
        return BuildNode::Leaf { bounds, start, count: n };
    }
    let mid = partition(prims, |p| bin_of(p) < best);
    let mid = if mid == 0 || mid == n { n / 2 } else { mid };
    interior(info, prims, start, mid, bounds, depth)
}

fn interior(info: &PrimInfo, prims: &mut [u32], start: usize, mid: usize, bounds: Aabb, depth: usize) -> BuildNode {
    let (l, r) = prims.split_at_mut(mid);
    let (a, b) = if l.len() + r.len() > PARALLEL_THRESHOLD {
        rayon::join(|| build_recursive(info, l, start, depth + 1), || build_recursive(info, r, start + mid, depth + 1))
    } else {
        (build_recursive(info, l, start, depth + 1), build_recursive(info, r, start + mid, depth + 1))
    };
    BuildNode::Interior { bounds, children: Box::new([a, b]) }
}

fn partition(v: &mut [u32], pred: impl Fn(u32) -> bool) -> usize {
    let mut i = 0;
    for j in 0..v.len() {
        if pred(v[j]) {
            v.swap(i, j);
            i += 1;
        }
    }
    i
}

impl BuildNode {
    fn bounds(&self) -> Aabb {
        match self {
            BuildNode::Leaf { bounds, .. } | BuildNode::Interior { bounds, .. } => *bounds,
        }
    }
}

/// The wide nodes of the binary tree `root` (an interior node over `prims` primitives).
fn collapse_all<N: WideNode>(root: &BuildNode, prims: usize) -> Vec<N> {
    // Each node has up to WIDTH children, and leaves hold about two primitives or more.
    let mut nodes = Vec::with_capacity(prims / WIDTH + 1);
    collapse(root, &mut nodes);
    nodes
}

/// Writes the wide node for the binary subtree `node` (an interior node) and its descendants;
/// returns its index. Children are gathered by opening the interior child of largest surface
/// area until there are [`WIDTH`] (the SAH's choice of what to flatten).
fn collapse<N: WideNode>(node: &BuildNode, nodes: &mut Vec<N>) -> u32 {
    let BuildNode::Interior { children, .. } = node else { unreachable!("collapse starts at interior nodes") };
    let mut kids: Vec<&BuildNode> = vec![&children[0], &children[1]];
    while kids.len() < WIDTH {
        let open = kids
            .iter()
            .enumerate()
            .filter(|(_, k)| matches!(k, BuildNode::Interior { .. }))
            .max_by(|a, b| a.1.bounds().surface_area().total_cmp(&b.1.bounds().surface_area()))
            .map(|(i, _)| i);
        let Some(i) = open else { break };
        let BuildNode::Interior { children, .. } = kids.swap_remove(i) else { unreachable!() };
        kids.push(&children[0]);
        kids.push(&children[1]);
    }
    // The node's place comes before its descendants'; it is written once their indices are known.
    let at = nodes.len();
    nodes.push(N::new(&[]));
    let boxes: Vec<(Aabb, u32, u32)> = kids
        .iter()
        .map(|k| match k {
            BuildNode::Leaf { bounds, start, count } => (*bounds, *start as u32, *count as u32),
            BuildNode::Interior { bounds, .. } => (*bounds, collapse(k, nodes), 0),
        })
        .collect();
    nodes[at] = N::new(&boxes);
    at as u32
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampler::Sampler;

    fn random_boxes(n: usize, seed: u64) -> Vec<Aabb> {
        let mut s = Sampler::new(seed, 0, 0);
        (0..n)
            .map(|_| {
                let c = Vec3::new(s.next_1d(), s.next_1d(), s.next_1d()) * 10.0;
                let e = Vec3::new(s.next_1d(), s.next_1d(), s.next_1d()) * 0.3;
                Aabb { min: c - e, max: c + e }
            })
            .collect()
    }

    #[test]
    fn valid_on_random_degenerate_and_empty_inputs() {
        for boxes in [
            random_boxes(1, 1),
            random_boxes(1000, 2),
            vec![Aabb::from_point(Vec3::ONE); 100],
            vec![Aabb::EMPTY; 3],
            vec![],
        ] {
            for layout in [Layout::Exact, Layout::Quantised] {
                let mut bvh = Bvh::build_with(&boxes, layout);
                bvh.validate(&boxes).unwrap();
                // Packed for packets of 4: still valid, and no leaf of ≤ 4 straddles a packet.
                bvh.pack_leaves(4);
                bvh.validate(&boxes).unwrap();
                assert_eq!(bvh.prim_order.len() % 4, 0);
                for (node, _) in bvh.nodes.children() {
                    for i in 0..WIDTH {
                        let (first, count) = (node.child[i], u32::from(node.count[i]));
                        if first != EMPTY && count > 0 {
                            let straddles = first / 4 != (first + count - 1) / 4;
                            assert!(!straddles || (count > 4 && first % 4 == 0), "leaf {first}+{count}");
                        }
                    }
                }
            }
        }
    }

    /// The closest `entry` of the primitives in the leaves that `ray` reaches, by `test`.
    fn closest(bvh: &Bvh, ray: &Ray, test: impl BoxTest, entry: &dyn Fn(u32) -> Option<f32>) -> f32 {
        let leaf = |first: u32, count: u32, tmax: f32| {
            (first..first + count)
                .filter_map(|slot| entry(bvh.prim_order[slot as usize]))
                .filter(|&t| t < tmax)
                .reduce(f32::min)
        };
        bvh.traverse(ray, false, test, |_, _| {}, leaf).unwrap_or(f32::INFINITY)
    }

    #[test]
    fn traversal_finds_the_same_boxes_as_brute_force() {
        let boxes = random_boxes(500, 3);
        for layout in [Layout::Exact, Layout::Quantised] {
            let mut bvh = Bvh::build_with(&boxes, layout);
            bvh.pack_leaves(4);
            let mut s = Sampler::new(9, 0, 0);
            for _ in 0..200 {
                let o = Vec3::new(s.next_1d(), s.next_1d(), s.next_1d()) * 12.0 - Vec3::ONE;
                let d = crate::math::warp::square_to_uniform_sphere(s.next_2d());
                let ray = Ray::new(o, d);
                // "Hit" = the box's entry distance; compare the closest with a linear scan.
                // Scalar slab test: the entry distance of a box, if the ray meets it.
                let entry = |b: &Aabb| {
                    let (a, c) = ((b.min - o) / d, (b.max - o) / d);
                    let t0 = a.min(c).max_element().max(0.0);
                    let t1 = a.max(c).min_element();
                    (t0 <= t1).then_some(t0)
                };
                let brute = boxes.iter().filter_map(entry).fold(f32::INFINITY, f32::min);
                assert_eq!(closest(&bvh, &ray, FourWide, &|slot| entry(&boxes[slot as usize])), brute);
                #[cfg(target_arch = "x86_64")]
                if let Some(eight) = EightWide::new() {
                    assert_eq!(closest(&bvh, &ray, eight, &|slot| entry(&boxes[slot as usize])), brute);
                }
            }
        }
    }

    /// How many of `node`'s boxes the ray meets, checking that both tests find the same mask
    /// and entry distances, bit for bit.
    #[cfg(target_arch = "x86_64")]
    fn same_boxes<N: WideNode>(name: &str, case: usize, node: &N, eight: EightWide, ray: &Slabs, tmax: f32) -> u32 {
        let (mut n4, mut n8) = ([0.0f32; WIDTH], [0.0f32; WIDTH]);
        let (m4, m8) = (FourWide.meet(node, ray, tmax, &mut n4), eight.meet(node, ray, tmax, &mut n8));
        assert_eq!(m4, m8, "{name} node, case {case}: masks");
        assert_eq!(n4.map(f32::to_bits), n8.map(f32::to_bits), "{name} node, case {case}: entries");
        m4.count_ones()
    }

    /// Both box tests give the same mask and the same entry distances, bit for bit, on nodes
    /// of both layouts with empty, flat and tiny children, for rays along and off the axes.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn eight_boxes_at_once_meet_as_four_at_a_time() {
        let Some(eight) = EightWide::new() else {
            eprintln!("skipped: this CPU has no AVX2");
            return;
        };
        let mut s = Sampler::new(11, 0, 0);
        let mut met = 0;
        for case in 0..4000 {
            let scale = [1e-3f32, 1.0, 1e3][case % 3];
            let n = 1 + case % WIDTH;
            let boxes: Vec<(Aabb, u32, u32)> = (0..n)
                .map(|i| {
                    let c = Vec3::new(s.next_1d(), s.next_1d(), s.next_1d()) * scale;
                    let e = Vec3::new(s.next_1d(), s.next_1d(), s.next_1d()) * 0.3 * scale;
                    let e = if i % 3 == 0 { e * Vec3::new(1.0, 0.0, 1.0) } else { e };
                    (Aabb { min: c - e, max: c + e }, i as u32, 0)
                })
                .collect();
            let o = (Vec3::new(s.next_1d(), s.next_1d(), s.next_1d()) * 3.0 - Vec3::ONE) * scale;
            // Towards one of the boxes or a corner of one (where rounding can put the entry
            // past the exit), or along an axis or in an axis plane.
            let aim = &boxes[case % n].0;
            let mut d = if case % 2 == 0 { aim.center() } else { aim.max } - o;
            if case % 5 == 0 {
                d[case % 3] = 0.0;
            }
            if case % 7 == 0 {
                d = Vec3::ZERO;
                d[case % 3] = if case % 2 == 0 { 1.0 } else { -1.0 };
            }
            let ray = Ray::new(o, d.normalize());
            let slabs = Slabs::new(&ray);
            let tmax = if case % 4 == 0 { f32::INFINITY } else { s.next_1d() * 2.0 * scale };
            met += same_boxes("exact", case, &ExactNode::new(&boxes), eight, &slabs, tmax);
            met += same_boxes("quantised", case, &QuantisedNode::new(&boxes), eight, &slabs, tmax);
        }
        // Boxes met and missed are both common (of 2 · Σ n = 36 000 children).
        assert!(met > 1800 && met < 18_000, "{met} boxes met");
    }
}
