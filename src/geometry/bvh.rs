//! A binary BVH over primitive bounding boxes, built by binned SAH (Wald 2007) and stored
//! flat: an interior node's children are adjacent. It knows nothing of primitives: traversal
//! calls a closure for each candidate, so triangles and analytic shapes share one tree.

use super::{Aabb, Ray};
use glam::Vec3;

/// A node: its box, and either (first primitive, count > 0) or (left child, count = 0).
#[derive(Clone, Copy, Debug)]
#[repr(C)]
struct Node {
    min: [f32; 3],
    first_or_left: u32,
    max: [f32; 3],
    count: u32,
}

/// The tree: nodes and the primitive order that leaves index into.
#[derive(Clone, Debug, Default)]
pub struct Bvh {
    nodes: Vec<Node>,
    /// Leaf slot → original primitive index.
    pub prim_order: Vec<u32>,
}

const BINS: usize = 16;
const MAX_LEAF: usize = 2;
/// Subtrees larger than this are built in parallel.
const PARALLEL_THRESHOLD: usize = 32 * 1024;
/// SAH cost of one traversal step relative to one primitive test.
const TRAVERSAL_COST: f32 = 1.0;

enum BuildNode {
    Leaf { bounds: Aabb, start: usize, count: usize },
    Interior { bounds: Aabb, children: Box<[BuildNode; 2]> },
}

struct PrimInfo<'a> {
    bounds: &'a [Aabb],
    centroids: &'a [Vec3],
}

impl Bvh {
    /// Builds the tree over `bounds` (one box per primitive). Empty boxes are kept out of it.
    #[must_use]
    pub fn build(bounds: &[Aabb]) -> Bvh {
        let centroids: Vec<Vec3> = bounds.iter().map(Aabb::center).collect();
        let mut order: Vec<u32> =
            (0..bounds.len() as u32).filter(|&i| !bounds[i as usize].is_empty()).collect();
        if order.is_empty() {
            return Bvh::default();
        }
        let info = PrimInfo { bounds, centroids: &centroids };
        let root = build_recursive(&info, &mut order, 0);
        let mut nodes = Vec::with_capacity(2 * order.len() / MAX_LEAF.max(1) + 1);
        nodes.push(Node { min: [0.0; 3], first_or_left: 0, max: [0.0; 3], count: 0 });
        flatten(&root, 0, &mut nodes);
        Bvh { nodes, prim_order: order }
    }

    /// Bounds of everything in the tree.
    #[must_use]
    pub fn bounds(&self) -> Aabb {
        self.nodes.first().map_or(Aabb::EMPTY, |n| Aabb { min: n.min.into(), max: n.max.into() })
    }

    /// Bytes used by the nodes and the primitive order.
    #[must_use]
    pub fn memory_bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<Node>() + self.prim_order.len() * 4
    }

    /// Visits leaf primitives near to far: `hit(slot, tmax)` returns a closer distance if the
    /// primitive in `slot` (an index into `prim_order`) is hit. With `any_hit`, stops at the
    /// first hit. Returns the closest distance found below `tmax`.
    #[inline]
    pub fn traverse(&self, ray: &Ray, any_hit: bool, mut hit: impl FnMut(u32, f32) -> Option<f32>) -> Option<f32> {
        if self.nodes.is_empty() {
            return None;
        }
        let inv_d = (Vec3::ONE / ray.d).to_array();
        let o = ray.o.to_array();
        let mut tmax = ray.tmax;
        let mut found = None;
        let mut stack = [0u32; 64];
        let mut sp = 0usize;
        let mut node = &self.nodes[0];
        if slab(node, o, inv_d, tmax).is_none() {
            return None;
        }
        loop {
            if node.count > 0 {
                let first = node.first_or_left;
                for slot in first..first + node.count {
                    if let Some(t) = hit(slot, tmax) {
                        tmax = t;
                        found = Some(t);
                        if any_hit {
                            return found;
                        }
                    }
                }
            } else {
                let l = node.first_or_left as usize;
                let (a, b) = (&self.nodes[l], &self.nodes[l + 1]);
                let ta = slab(a, o, inv_d, tmax);
                let tb = slab(b, o, inv_d, tmax);
                match (ta, tb) {
                    (Some(ta), Some(tb)) => {
                        let (near, far) = if ta <= tb { (l, l + 1) } else { (l + 1, l) };
                        stack[sp] = far as u32;
                        sp += 1;
                        node = &self.nodes[near];
                        continue;
                    }
                    (Some(_), None) => {
                        node = a;
                        continue;
                    }
                    (None, Some(_)) => {
                        node = b;
                        continue;
                    }
                    (None, None) => {}
                }
            }
            if sp == 0 {
                return found;
            }
            sp -= 1;
            node = &self.nodes[stack[sp] as usize];
        }
    }

    /// Checks the tree's invariants: every primitive in exactly one leaf, boxes nested.
    /// For tests.
    pub fn validate(&self, bounds: &[Aabb]) -> Result<(), String> {
        let mut seen = vec![false; bounds.len()];
        for n in &self.nodes {
            let nb = Aabb { min: n.min.into(), max: n.max.into() };
            if n.count > 0 {
                for s in n.first_or_left..n.first_or_left + n.count {
                    let p = self.prim_order[s as usize] as usize;
                    if std::mem::replace(&mut seen[p], true) {
                        return Err(format!("primitive {p} in two leaves"));
                    }
                    if nb.union(bounds[p]) != nb {
                        return Err(format!("primitive {p} outside its leaf"));
                    }
                }
            } else {
                for c in [n.first_or_left as usize, n.first_or_left as usize + 1] {
                    let cb = Aabb { min: self.nodes[c].min.into(), max: self.nodes[c].max.into() };
                    if nb.union(cb) != nb {
                        return Err(format!("child {c} outside its parent"));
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

/// Ray/box slab test (Kay & Kajiya 1986); the entry distance when the box is hit within
/// (0, tmax). Branch-free: min/max per axis, and `f32::min`/`max` drop the NaN of 0 · ∞.
#[inline(always)]
fn slab(n: &Node, o: [f32; 3], inv_d: [f32; 3], tmax: f32) -> Option<f32> {
    let (mut t0, mut t1) = (0.0f32, tmax);
    for k in 0..3 {
        let a = (n.min[k] - o[k]) * inv_d[k];
        let b = (n.max[k] - o[k]) * inv_d[k];
        t0 = t0.max(a.min(b));
        t1 = t1.min(a.max(b));
    }
    // Conservative: the slab distances are rounded, so widen by pbrt's γ(3).
    (t0 <= t1 * (1.0 + 2.0 * 3.0 * f32::EPSILON)).then_some(t0)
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

fn build_recursive(info: &PrimInfo, prims: &mut [u32], start: usize) -> BuildNode {
    let (bounds, cbounds) = bounds_of(info, prims);
    let n = prims.len();
    let axis = cbounds.largest_axis();
    let extent = cbounds.extent()[axis];
    if n <= MAX_LEAF || extent <= 0.0 || !extent.is_finite() {
        if n <= 8 {
            return BuildNode::Leaf { bounds, start, count: n };
        }
        // Coincident centroids: split in the middle of the list.
        let mid = n / 2;
        return interior(info, prims, start, mid, bounds);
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
    let leaf_cost = n as f32;
    let split_cost = TRAVERSAL_COST + best_cost / bounds.surface_area().max(f32::MIN_POSITIVE);
    if n <= 2 * MAX_LEAF && leaf_cost <= split_cost {
        return BuildNode::Leaf { bounds, start, count: n };
    }
    let mid = partition(prims, |p| bin_of(p) < best);
    let mid = if mid == 0 || mid == n { n / 2 } else { mid };
    interior(info, prims, start, mid, bounds)
}

fn interior(info: &PrimInfo, prims: &mut [u32], start: usize, mid: usize, bounds: Aabb) -> BuildNode {
    let (l, r) = prims.split_at_mut(mid);
    let (a, b) = if l.len() + r.len() > PARALLEL_THRESHOLD {
        rayon::join(|| build_recursive(info, l, start), || build_recursive(info, r, start + mid))
    } else {
        (build_recursive(info, l, start), build_recursive(info, r, start + mid))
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

fn flatten(node: &BuildNode, at: usize, nodes: &mut Vec<Node>) {
    match node {
        BuildNode::Leaf { bounds, start, count } => {
            nodes[at] = Node {
                min: bounds.min.into(),
                first_or_left: *start as u32,
                max: bounds.max.into(),
                count: *count as u32,
            };
        }
        BuildNode::Interior { bounds, children } => {
            let left = nodes.len();
            let blank = Node { min: [0.0; 3], first_or_left: 0, max: [0.0; 3], count: 0 };
            nodes.push(blank);
            nodes.push(blank);
            nodes[at] = Node { min: bounds.min.into(), first_or_left: left as u32, max: bounds.max.into(), count: 0 };
            flatten(&children[0], left, nodes);
            flatten(&children[1], left + 1, nodes);
        }
    }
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
            Bvh::build(&boxes).validate(&boxes).unwrap();
        }
    }

    #[test]
    fn traversal_finds_the_same_boxes_as_brute_force() {
        let boxes = random_boxes(500, 3);
        let bvh = Bvh::build(&boxes);
        let mut s = Sampler::new(9, 0, 0);
        for _ in 0..200 {
            let o = Vec3::new(s.next_1d(), s.next_1d(), s.next_1d()) * 12.0 - Vec3::ONE;
            let d = crate::math::warp::square_to_uniform_sphere(s.next_2d());
            let ray = Ray::new(o, d);
            // "Hit" = the box's entry distance; compare the closest with a linear scan.
            let entry = |b: &Aabb| {
                let n = Node { min: b.min.into(), first_or_left: 0, max: b.max.into(), count: 1 };
                slab(&n, o.to_array(), (Vec3::ONE / d).to_array(), f32::INFINITY)
            };
            let brute = boxes.iter().filter_map(entry).fold(f32::INFINITY, f32::min);
            let got = bvh
                .traverse(&ray, false, |slot, tmax| {
                    entry(&boxes[bvh.prim_order[slot as usize] as usize]).filter(|&t| t < tmax)
                })
                .unwrap_or(f32::INFINITY);
            assert_eq!(got, brute);
        }
    }
}
