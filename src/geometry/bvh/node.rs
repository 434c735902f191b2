//! The two layouts of a wide node: exact boxes in `f32` (four cache lines), and boxes
//! quantised to 8 bits per plane on a grid of the node's own (two cache lines; Ylitie, Karras
//! & Laine 2017, "Efficient incoherent ray traversal on GPUs through compressed wide BVHs").
//! Quantised boxes are looser, so they cost box and leaf tests; they pay where the tree is too
//! big for the caches and a ray's time goes to fetching nodes (`BENCHMARKS.md`).

use super::super::Aabb;
use glam::{Vec3, Vec4};

/// Children per node.
pub(in crate::geometry) const WIDTH: usize = 8;
/// The `child` of an empty slot.
pub(in crate::geometry) const EMPTY: u32 = u32::MAX;

/// Where a node's children are: child `i` is a leaf of `count[i] > 0` primitives starting at
/// slot `child[i]`, an interior node `child[i]` when `count[i] == 0`, or empty when
/// `child[i] == EMPTY` (bit `i` of `used` clear). Children are filled in order, empty last.
#[derive(Clone, Copy, Debug)]
pub(in crate::geometry) struct Links {
    pub(in crate::geometry) child: [u32; WIDTH],
    pub(in crate::geometry) count: [u8; WIDTH],
    /// Bit `i` set where child `i` exists.
    pub(in crate::geometry) used: u8,
}

impl Links {
    fn of(boxes: &[(Aabb, u32, u32)]) -> Links {
        let mut links = Links { child: [EMPTY; WIDTH], count: [0; WIDTH], used: 0 };
        for (i, &(_, child, count)) in boxes.iter().enumerate() {
            debug_assert!(count <= u32::from(u8::MAX), "a leaf of {count} primitives");
            links.child[i] = child;
            links.count[i] = count as u8;
            links.used |= 1 << i;
        }
        links
    }
}

/// A node's planes along one axis as it stores them, for a box test that reads all
/// [`WIDTH`] children at once.
pub(in crate::geometry) enum Planes<'a> {
    /// Lower and upper planes.
    Exact(&'a [f32; WIDTH], &'a [f32; WIDTH]),
    /// Planes `origin + q · step`, by `q` of the lower and upper planes.
    Quantised { origin: f32, step: f32, lo: &'a [u8; WIDTH], hi: &'a [u8; WIDTH] },
}

/// A node of up to [`WIDTH`] children's boxes.
pub(in crate::geometry) trait WideNode: Copy {
    /// The node over `boxes` (at most [`WIDTH`]), each with its child and primitive count as
    /// in [`Links`]; every child's box holds the given one.
    fn new(boxes: &[(Aabb, u32, u32)]) -> Self;
    fn links(&self) -> &Links;
    fn links_mut(&mut self) -> &mut Links;
    /// The lower and upper planes along `axis` of children `4q..4q + 4`.
    fn planes4(&self, axis: usize, q: usize) -> (Vec4, Vec4);
    /// Every child's lower and upper planes, by axis and child.
    fn planes(&self) -> ([[f32; WIDTH]; 3], [[f32; WIDTH]; 3]);
    /// The children's lower and upper planes along `axis`, as stored.
    fn planes_of(&self, axis: usize) -> Planes<'_>;

    /// Child `i`'s box.
    fn child_box(&self, i: usize) -> Aabb {
        let (lo, hi) = self.planes();
        Aabb { min: Vec3::new(lo[0][i], lo[1][i], lo[2][i]), max: Vec3::new(hi[0][i], hi[1][i], hi[2][i]) }
    }
}

/// Exact boxes in structure-of-arrays form: `min[axis][i]`, `max[axis][i]` (inverted, so never
/// hit, for empty children).
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub(in crate::geometry) struct ExactNode {
    min: [[f32; WIDTH]; 3],
    max: [[f32; WIDTH]; 3],
    links: Links,
}

impl WideNode for ExactNode {
    fn new(boxes: &[(Aabb, u32, u32)]) -> ExactNode {
        let mut node = ExactNode {
            min: [[f32::INFINITY; WIDTH]; 3],
            max: [[f32::NEG_INFINITY; WIDTH]; 3],
            links: Links::of(boxes),
        };
        for (i, (b, _, _)) in boxes.iter().enumerate() {
            for axis in 0..3 {
                node.min[axis][i] = b.min[axis];
                node.max[axis][i] = b.max[axis];
            }
        }
        node
    }

    #[inline(always)]
    fn links(&self) -> &Links {
        &self.links
    }

    fn links_mut(&mut self) -> &mut Links {
        &mut self.links
    }

    #[inline(always)]
    fn planes4(&self, axis: usize, q: usize) -> (Vec4, Vec4) {
        (Vec4::from_slice(&self.min[axis][4 * q..]), Vec4::from_slice(&self.max[axis][4 * q..]))
    }

    #[inline(always)]
    fn planes(&self) -> ([[f32; WIDTH]; 3], [[f32; WIDTH]; 3]) {
        (self.min, self.max)
    }

    #[inline(always)]
    fn planes_of(&self, axis: usize) -> Planes<'_> {
        Planes::Exact(&self.min[axis], &self.max[axis])
    }
}

/// Boxes on a grid: child `i`'s planes along an axis are `origin + q · step` with
/// `q = qmin[axis][i]` and `qmax[axis][i]`. `step` is a power of two, so `q · step` is exact
/// and a plane is rounded once, the same wherever it is computed; the build checks that
/// rounded value against the true plane, so every child's box holds the true one.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub(in crate::geometry) struct QuantisedNode {
    origin: [f32; 3],
    step: [f32; 3],
    qmin: [[u8; WIDTH]; 3],
    qmax: [[u8; WIDTH]; 3],
    links: Links,
}

/// The largest grid step: 2¹²⁷, the largest finite power of two.
const MAX_STEP: f32 = f32::from_bits(254 << 23);

/// Plane `q` of a grid: `origin + q · step`, exact but for the one rounding of the sum.
#[inline(always)]
fn dequantise(origin: f32, step: f32, q: u8) -> f32 {
    origin + f32::from(q) * step
}

/// Four bytes as four floats.
#[inline(always)]
fn widen4(q: &[u8]) -> Vec4 {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{
            _mm_cvtepi32_ps, _mm_cvtsi32_si128, _mm_setzero_si128, _mm_unpacklo_epi8, _mm_unpacklo_epi16,
        };
        let word = i32::from_le_bytes([q[0], q[1], q[2], q[3]]);
        // SAFETY: SSE2 is part of x86_64; the intrinsics only compute.
        unsafe {
            let zero = _mm_setzero_si128();
            Vec4::from(_mm_cvtepi32_ps(_mm_unpacklo_epi16(_mm_unpacklo_epi8(_mm_cvtsi32_si128(word), zero), zero)))
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        Vec4::new(f32::from(q[0]), f32::from(q[1]), f32::from(q[2]), f32::from(q[3]))
    }
}

impl WideNode for QuantisedNode {
    /// The grid starts at the union's lower corner, with the smallest power-of-two step whose
    /// plane 255 reaches the union's upper corner; lower planes round down and upper planes up.
    fn new(boxes: &[(Aabb, u32, u32)]) -> QuantisedNode {
        let union = boxes.iter().fold(Aabb::EMPTY, |u, b| u.union(b.0));
        let mut node = QuantisedNode {
            origin: union.min.to_array(),
            step: [0.0; 3],
            qmin: [[0; WIDTH]; 3],
            qmax: [[0; WIDTH]; 3],
            links: Links::of(boxes),
        };
        for axis in 0..3 {
            let (origin, extent) = (union.min[axis], union.max[axis] - union.min[axis]);
            // 2^⌈log2(extent / 255)⌉, then doubled while rounding leaves plane 255 short.
            let e = (extent / 255.0).log2().ceil();
            let mut step = if e.is_finite() { 2f32.powi(e.clamp(-126.0, 127.0) as i32) } else { f32::MIN_POSITIVE };
            while step < MAX_STEP && dequantise(origin, step, 255) < union.max[axis] {
                step *= 2.0;
            }
            node.step[axis] = step;
            for (i, (b, _, _)) in boxes.iter().enumerate() {
                let mut lo = ((b.min[axis] - origin) / step).floor().clamp(0.0, 255.0) as u8;
                while lo > 0 && dequantise(origin, step, lo) > b.min[axis] {
                    lo -= 1;
                }
                let mut hi = ((b.max[axis] - origin) / step).ceil().clamp(0.0, 255.0) as u8;
                while hi < 255 && dequantise(origin, step, hi) < b.max[axis] {
                    hi += 1;
                }
                node.qmin[axis][i] = lo;
                node.qmax[axis][i] = hi;
            }
        }
        node
    }

    #[inline(always)]
    fn links(&self) -> &Links {
        &self.links
    }

    fn links_mut(&mut self) -> &mut Links {
        &mut self.links
    }

    #[inline(always)]
    fn planes4(&self, axis: usize, q: usize) -> (Vec4, Vec4) {
        let (origin, step) = (Vec4::splat(self.origin[axis]), Vec4::splat(self.step[axis]));
        (origin + widen4(&self.qmin[axis][4 * q..]) * step, origin + widen4(&self.qmax[axis][4 * q..]) * step)
    }

    #[inline(always)]
    fn planes(&self) -> ([[f32; WIDTH]; 3], [[f32; WIDTH]; 3]) {
        let mut planes = ([[0.0; WIDTH]; 3], [[0.0; WIDTH]; 3]);
        for axis in 0..3 {
            for i in 0..WIDTH {
                planes.0[axis][i] = dequantise(self.origin[axis], self.step[axis], self.qmin[axis][i]);
                planes.1[axis][i] = dequantise(self.origin[axis], self.step[axis], self.qmax[axis][i]);
            }
        }
        planes
    }

    #[inline(always)]
    fn planes_of(&self, axis: usize) -> Planes<'_> {
        Planes::Quantised {
            origin: self.origin[axis],
            step: self.step[axis],
            lo: &self.qmin[axis],
            hi: &self.qmax[axis],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampler::Sampler;

    #[test]
    fn quantised_boxes_hold_the_true_ones() {
        let mut s = Sampler::new(5, 0, 0);
        for scale in [1e-30f32, 1e-3, 1.0, 1e4, 1e30] {
            for _ in 0..2000 {
                let n = 1 + (s.next_1d() * WIDTH as f32) as usize % WIDTH;
                let boxes: Vec<(Aabb, u32, u32)> = (0..n)
                    .map(|i| {
                        let c = (Vec3::new(s.next_1d(), s.next_1d(), s.next_1d()) - 0.5) * scale + 7.0 * scale;
                        let e = Vec3::new(s.next_1d(), s.next_1d(), s.next_1d()) * s.next_1d() * 0.2 * scale;
                        // Some boxes flat along one axis, as a wall's.
                        let e = if i % 3 == 0 { e * Vec3::new(1.0, 0.0, 1.0) } else { e };
                        (Aabb { min: c - e, max: c + e }, i as u32, 1)
                    })
                    .collect();
                let node = QuantisedNode::new(&boxes);
                let union = boxes.iter().fold(Aabb::EMPTY, |u, b| u.union(b.0));
                for (i, (b, _, _)) in boxes.iter().enumerate() {
                    let q = node.child_box(i);
                    assert_eq!(q.union(*b), q, "box {i} of {n} at scale {scale}: {b:?} not in {q:?}");
                    // Each plane moves by less than two steps, and a step is below 2/255 of
                    // the union's extent (or the float spacing where that is finer).
                    let slack = union.extent() * (4.0 / 255.0) + Vec3::splat(f32::EPSILON * 16.0 * scale);
                    assert!((b.min - q.min).cmple(slack).all() && (q.max - b.max).cmple(slack).all(), "{b:?} in {q:?}");
                    let four = node.planes4(0, i / 4);
                    assert_eq!((four.0[i % 4], four.1[i % 4]), (q.min.x, q.max.x));
                }
            }
        }
    }
}
