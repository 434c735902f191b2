//! Ray packets: up to [`LANES`] rays traced through the BVH together, one ray per SIMD lane
//! (AVX-512 where the CPU has it, checked at run time). Every node and triangle is tested
//! against all the packet's rays at once, so the fixed work of a ray query (its set-up, the
//! node loads, the branches) is shared among them: this is the packet traversal of Wald et al.
//! 2001 ("Interactive rendering with coherent ray tracing"). It pays most for coherent rays
//! (camera rays, shadow rays towards a small light), and even for incoherent ones when the
//! tree is small enough that they visit the same nodes; on a large mesh incoherent packets
//! are a few per cent slower than single rays (`BENCHMARKS.md`).
//!
//! Each lane gives the closest hit of its ray: the same distance as [`Accel::intersect`], with
//! the same watertight triangle test lane for lane. Only where a ray meets two primitives at
//! exactly the same distance (an edge shared by two triangles) may the packet report the other
//! one, since it visits leaves in another order. Without AVX-512 the packet functions trace the
//! rays one at a time.

use super::accel::{ANALYTIC, Hit, PACKET};
use super::{Accel, Ray, Shape};

/// Rays per packet.
pub const LANES: usize = 16;

impl Accel {
    /// The closest hit of each of `rays` (at most [`LANES`]) within (0, tmax), into `hits`.
    pub fn intersect_packet(&self, shapes: &[Shape], rays: &[Ray], hits: &mut [Option<Hit>]) {
        assert!(rays.len() <= LANES && hits.len() == rays.len(), "a packet holds at most {LANES} rays");
        #[cfg(target_arch = "x86_64")]
        if avx512::available() {
            // SAFETY: the CPU has the features that `avx512::intersect` is compiled for.
            unsafe { avx512::intersect(self, shapes, rays, hits) };
            return;
        }
        for (ray, hit) in rays.iter().zip(hits) {
            *hit = self.intersect(shapes, ray);
        }
    }

    /// Which of `rays` (at most [`LANES`]) are blocked within (0, tmax): bit i for ray i.
    #[must_use]
    pub fn occluded_packet(&self, shapes: &[Shape], rays: &[Ray]) -> u32 {
        assert!(rays.len() <= LANES, "a packet holds at most {LANES} rays");
        #[cfg(target_arch = "x86_64")]
        if avx512::available() {
            // SAFETY: as above.
            return unsafe { avx512::occluded(self, shapes, rays) };
        }
        self.occluded_one_at_a_time(shapes, rays)
    }

    /// [`Accel::occluded_packet`] without SIMD (the fallback, and the reference for tests).
    #[must_use]
    pub fn occluded_one_at_a_time(&self, shapes: &[Shape], rays: &[Ray]) -> u32 {
        rays.iter().enumerate().filter(|(_, r)| self.occluded(shapes, r)).fold(0, |m, (i, _)| m | 1 << i)
    }
}

/// True when packets run on AVX-512 here (otherwise they trace one ray at a time).
#[must_use]
pub fn simd_packets() -> bool {
    #[cfg(target_arch = "x86_64")]
    return avx512::available();
    #[cfg(not(target_arch = "x86_64"))]
    false
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::super::bvh::{EMPTY, STACK};
    use super::super::triangle::Triangle4;
    use super::super::{Accel, Ray, Shape};
    use super::{ANALYTIC, Hit, LANES, PACKET};
    use crate::math::{Vec2, Vec3, Vec4};
    use std::arch::x86_64::*;
    use std::mem::MaybeUninit;

    /// AVX-512 F is all the kernels use.
    pub(super) fn available() -> bool {
        is_x86_feature_detected!("avx512f")
    }

    /// The packet's rays in structure-of-arrays form, with the constants of the slab test and
    /// of the watertight triangle test (see `triangle.rs`) per lane.
    struct Packet {
        o: [__m512; 3],
        /// 1/d, with zero components made tiny as in `Bvh::traverse`.
        inv: [__m512; 3],
        /// The permutation kx, ky, kz: the lanes where it is 1, and where it is 2 (else 0).
        k1: [__mmask16; 3],
        k2: [__mmask16; 3],
        /// The shear d[kx]/d[kz], d[ky]/d[kz] and 1/d[kz].
        s: [__m512; 3],
        /// The closest distance so far (ray.tmax at first).
        tmax: __m512,
        /// Lanes that hold a ray.
        lanes: __mmask16,
    }

    /// The per-lane record of the closest hit so far.
    struct Best {
        t: [f32; LANES],
        b1: [f32; LANES],
        b2: [f32; LANES],
        /// Leaf slot of the hit primitive, or u32::MAX.
        slot: [u32; LANES],
    }

    impl Best {
        fn none() -> Best {
            Best { t: [0.0; LANES], b1: [0.0; LANES], b2: [0.0; LANES], slot: [u32::MAX; LANES] }
        }
    }

    /// The packet of `rays` (1 to 16), gathered straight from the rays; each lane's constants
    /// are those of `safe_inverse` and `WatertightRay::new`, computed lane-parallel with the
    /// same operations.
    #[target_feature(enable = "avx512f")]
    fn packet(rays: &[Ray]) -> Packet {
        let lanes = if rays.len() >= LANES { 0xffff } else { (1u16 << rays.len()) - 1 };
        // Lane l reads ray l's float at `offset` bytes; missing lanes keep ray 0's.
        let stride = (size_of::<Ray>() / 4) as i32;
        let index = _mm512_mullo_epi32(
            _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15),
            _mm512_set1_epi32(stride),
        );
        let base = rays.as_ptr().cast::<f32>();
        let field = |offset: usize| {
            // SAFETY: `offset` is that of an f32 inside `Ray`; the masked lanes read rays
            // 0..rays.len() only.
            unsafe {
                let at = base.byte_add(offset);
                _mm512_mask_i32gather_ps::<4>(_mm512_set1_ps(*at), lanes, index, at)
            }
        };
        let (o, d, t) = (std::mem::offset_of!(Ray, o), std::mem::offset_of!(Ray, d), std::mem::offset_of!(Ray, tmax));
        let o = [field(o), field(o + 4), field(o + 8)];
        let d = [field(d), field(d + 4), field(d + 8)];
        // 1/d, a zero component made tiny with its sign (`safe_inverse`).
        let one = _mm512_set1_ps(1.0);
        let inv = d.map(|x| {
            let tiny = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(_mm512_abs_ps(x), _mm512_set1_ps(1e-30));
            let sign = _mm512_and_si512(_mm512_castps_si512(x), _mm512_set1_epi32(i32::MIN));
            let signed = _mm512_castsi512_ps(_mm512_or_si512(_mm512_castps_si512(_mm512_set1_ps(1e-30)), sign));
            _mm512_div_ps(one, _mm512_mask_blend_ps(tiny, x, signed))
        });
        // kz: the first axis of largest |d| (`Vec3::max_position`).
        let a = d.map(|x| _mm512_abs_ps(x));
        let y_wins = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(a[1], a[0]);
        let z_wins = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(a[2], _mm512_mask_blend_ps(y_wins, a[0], a[1]));
        let (kz1, kz2) = (y_wins & !z_wins, z_wins);
        let kz0 = !(kz1 | kz2);
        // kx, ky follow kz cyclically ((1, 2), (2, 0), (0, 1)), swapped where d[kz] < 0.
        let dz = select(d, kz1, kz2);
        let neg = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(dz, _mm512_setzero_ps());
        let (kx1, kx2, ky1, ky2) = (kz0, kz1, kz2, kz0);
        let swap = |keep: __mmask16, other: __mmask16| (neg & other) | (!neg & keep);
        let (kx1, kx2, ky1, ky2) = (swap(kx1, ky1), swap(kx2, ky2), swap(ky1, kx1), swap(ky2, kx2));
        let sz = _mm512_div_ps(one, dz);
        let s = [_mm512_mul_ps(select(d, kx1, kx2), sz), _mm512_mul_ps(select(d, ky1, ky2), sz), sz];
        Packet { o, inv, k1: [kx1, ky1, kz1], k2: [kx2, ky2, kz2], s, tmax: field(t), lanes }
    }

    /// Lanes of `p` (within `mask`) whose ray meets the box within (0, tmax), and each lane's
    /// entry distance: the slab test of `Bvh::traverse`, widened by γ(3) in the same way.
    #[target_feature(enable = "avx512f")]
    fn box_mask(p: &Packet, min: [f32; 3], max: [f32; 3], mask: __mmask16) -> (__mmask16, __m512) {
        let mut near = _mm512_setzero_ps();
        let mut far = p.tmax;
        for a in 0..3 {
            // (bound − o) · (1/d) for both planes; the nearer is the entry.
            let t0 = _mm512_mul_ps(_mm512_sub_ps(_mm512_set1_ps(min[a]), p.o[a]), p.inv[a]);
            let t1 = _mm512_mul_ps(_mm512_sub_ps(_mm512_set1_ps(max[a]), p.o[a]), p.inv[a]);
            near = _mm512_max_ps(near, _mm512_min_ps(t0, t1));
            far = _mm512_min_ps(far, _mm512_max_ps(t0, t1));
        }
        let widened = _mm512_mul_ps(far, _mm512_set1_ps(1.0 + 2.0 * 3.0 * f32::EPSILON));
        (_mm512_mask_cmp_ps_mask::<_CMP_LE_OQ>(mask, near, widened), near)
    }

    /// Per lane, component k ∈ {0, 1, 2} of (x, y, z), where `k1`/`k2` mark the lanes of 1 and 2.
    #[target_feature(enable = "avx512f")]
    fn select(v: [__m512; 3], k1: __mmask16, k2: __mmask16) -> __m512 {
        _mm512_mask_blend_ps(k2, _mm512_mask_blend_ps(k1, v[0], v[1]), v[2])
    }

    /// The watertight test of one triangle against the lanes `mask`, lane for lane the
    /// arithmetic of `intersect_triangle` (Woop et al. 2013); hits closer than the lane's
    /// current tmax update `best` and `p.tmax`; returns those lanes.
    #[target_feature(enable = "avx512f")]
    fn triangle(p: &mut Packet, best: &mut Best, tri: [crate::math::Vec3; 3], slot: u32, mask: __mmask16) -> __mmask16 {
        // Vertices relative to the origin, permuted and sheared (paper, Fig. 4).
        let rel = |v: crate::math::Vec3| {
            let r = [
                _mm512_sub_ps(_mm512_set1_ps(v.x), p.o[0]),
                _mm512_sub_ps(_mm512_set1_ps(v.y), p.o[1]),
                _mm512_sub_ps(_mm512_set1_ps(v.z), p.o[2]),
            ];
            let (x, y, z) = (select(r, p.k1[0], p.k2[0]), select(r, p.k1[1], p.k2[1]), select(r, p.k1[2], p.k2[2]));
            (_mm512_sub_ps(x, _mm512_mul_ps(p.s[0], z)), _mm512_sub_ps(y, _mm512_mul_ps(p.s[1], z)), z)
        };
        let ((ax, ay, az), (bx, by, bz), (cx, cy, cz)) = (rel(tri[0]), rel(tri[1]), rel(tri[2]));
        // Scaled barycentrics: 2D edge functions.
        let edge = |a, b, c, d| _mm512_sub_ps(_mm512_mul_ps(a, b), _mm512_mul_ps(c, d));
        let (mut u, mut v, mut w) = (edge(cx, by, cy, bx), edge(ax, cy, ay, cx), edge(bx, ay, by, ax));
        let zero = _mm512_setzero_ps();
        let is_zero = |x| _mm512_mask_cmp_ps_mask::<_CMP_EQ_OQ>(mask, x, zero);
        let zeros = is_zero(u) | is_zero(v) | is_zero(w);
        if zeros != 0 {
            // An edge function exactly zero: redo that lane in double precision (section 3.3).
            let arr = |x: __m512| {
                let mut a = [0.0f32; LANES];
                // SAFETY: 16 floats.
                unsafe { _mm512_storeu_ps(a.as_mut_ptr(), x) };
                a
            };
            let (axa, aya, bxa, bya, cxa, cya) = (arr(ax), arr(ay), arr(bx), arr(by), arr(cx), arr(cy));
            let (mut ua, mut va, mut wa) = (arr(u), arr(v), arr(w));
            for l in (0..LANES).filter(|&l| zeros & (1 << l) != 0) {
                let d = |x: &[f32; LANES]| f64::from(x[l]);
                let (axd, ayd, bxd, byd, cxd, cyd) = (d(&axa), d(&aya), d(&bxa), d(&bya), d(&cxa), d(&cya));
                ua[l] = (cxd * byd - cyd * bxd) as f32;
                va[l] = (axd * cyd - ayd * cxd) as f32;
                wa[l] = (bxd * ayd - byd * axd) as f32;
            }
            // SAFETY: 16 floats each.
            unsafe {
                (u, v, w) = (_mm512_loadu_ps(ua.as_ptr()), _mm512_loadu_ps(va.as_ptr()), _mm512_loadu_ps(wa.as_ptr()));
            }
        }
        let lt = |x| _mm512_cmp_ps_mask::<_CMP_LT_OQ>(x, zero);
        let gt = |x| _mm512_cmp_ps_mask::<_CMP_GT_OQ>(x, zero);
        let mixed = (lt(u) | lt(v) | lt(w)) & (gt(u) | gt(v) | gt(w));
        // Most lanes miss the triangle's projection: stop before the division when all do.
        let mask = mask & !mixed;
        if mask == 0 {
            return 0;
        }
        let det = _mm512_add_ps(_mm512_add_ps(u, v), w);
        // Scaled hit distance T = Σ (barycentric · z), compared against det · tmax without division.
        let sz = p.s[2];
        let t_scaled = _mm512_add_ps(
            _mm512_add_ps(_mm512_mul_ps(u, _mm512_mul_ps(sz, az)), _mm512_mul_ps(v, _mm512_mul_ps(sz, bz))),
            _mm512_mul_ps(w, _mm512_mul_ps(sz, cz)),
        );
        let det_tmax = _mm512_mul_ps(det, p.tmax);
        let neg = lt(det);
        let out_neg =
            _mm512_cmp_ps_mask::<_CMP_GE_OQ>(t_scaled, zero) | _mm512_cmp_ps_mask::<_CMP_LT_OQ>(t_scaled, det_tmax);
        let out_pos =
            _mm512_cmp_ps_mask::<_CMP_LE_OQ>(t_scaled, zero) | _mm512_cmp_ps_mask::<_CMP_GT_OQ>(t_scaled, det_tmax);
        let out = (neg & out_neg) | (!neg & out_pos);
        let det_zero = _mm512_cmp_ps_mask::<_CMP_EQ_OQ>(det, zero);
        let inv_det = _mm512_div_ps(_mm512_set1_ps(1.0), det);
        let t = _mm512_mul_ps(t_scaled, inv_det);
        let inside = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(t, zero) & _mm512_cmp_ps_mask::<_CMP_LT_OQ>(t, p.tmax);
        let hit = mask & !(det_zero | out) & inside;
        if hit == 0 {
            return 0;
        }
        p.tmax = _mm512_mask_blend_ps(hit, p.tmax, t);
        let (b1, b2) = (_mm512_mul_ps(v, inv_det), _mm512_mul_ps(w, inv_det));
        // SAFETY: 16 lanes each; masked stores write only the hit lanes.
        unsafe {
            _mm512_mask_storeu_ps(best.t.as_mut_ptr(), hit, t);
            _mm512_mask_storeu_ps(best.b1.as_mut_ptr(), hit, b1);
            _mm512_mask_storeu_ps(best.b2.as_mut_ptr(), hit, b2);
            _mm512_mask_storeu_epi32(best.slot.as_mut_ptr().cast(), hit, _mm512_set1_epi32(slot as i32));
        }
        hit
    }

    /// The triangle in `lane` of `t`, read one float at a time: left to itself, the compiler
    /// gathers the nine floats into a vector and spills it to the stack to broadcast them,
    /// which stalls the triangle test on the gather.
    #[inline(always)]
    fn vertices(t: &Triangle4, lane: usize) -> [Vec3; 3] {
        // SAFETY: reads of floats inside `t`.
        let read = |c: &Vec4| unsafe { std::ptr::read_volatile(&c.as_ref()[lane]) };
        let at = |p: &[Vec4; 3]| Vec3::new(read(&p[0]), read(&p[1]), read(&p[2]));
        [at(&t.p0), at(&t.p1), at(&t.p2)]
    }

    /// Tests the leaf of slots `first..first + count` against the lanes `mask`; returns the
    /// lanes that hit something in it.
    #[target_feature(enable = "avx512f")]
    fn leaf(
        accel: &Accel,
        shapes: &[Shape],
        rays: &[Ray],
        p: &mut Packet,
        best: &mut Best,
        (first, count): (u32, u32),
        mask: __mmask16,
    ) -> __mmask16 {
        let mut hits = 0;
        for slot in first..first + count {
            let (k, lane) = (slot as usize / PACKET, slot as usize % PACKET);
            if accel.analytic[k] & (1 << lane) == 0 {
                hits |= triangle(p, best, vertices(&accel.tris[k], lane), slot, mask);
                continue;
            }
            // Analytic shapes, lane by lane.
            let mut tmax = [0.0f32; LANES];
            // SAFETY: 16 floats.
            unsafe { _mm512_storeu_ps(tmax.as_mut_ptr(), p.tmax) };
            let mut m = mask;
            while m != 0 {
                let l = m.trailing_zeros() as usize;
                m &= m - 1;
                if let Some(h) = accel.intersect_analytic(shapes, &rays[l], slot as usize, tmax[l]) {
                    (tmax[l], best.t[l], best.slot[l]) = (h.t, h.t, slot);
                    hits |= 1 << l;
                }
            }
            // SAFETY: 16 floats.
            p.tmax = unsafe { _mm512_loadu_ps(tmax.as_ptr()) };
        }
        hits
    }

    /// Packet traversal: a stack of (node, lanes that entered it); each popped node tests its
    /// four children against those lanes, visits the leaves they reach at once and pushes
    /// the interior children, the nearest (by its lanes' nearest entry) on top. Any hit
    /// retires the lanes that found one.
    #[target_feature(enable = "avx512f")]
    fn traverse(accel: &Accel, shapes: &[Shape], rays: &[Ray], p: &mut Packet, best: &mut Best, any_hit: bool) -> u16 {
        let (nodes, root_leaf) = accel.bvh.nodes();
        let mut live = p.lanes;
        if nodes.is_empty() {
            if root_leaf > 0 {
                return leaf(accel, shapes, rays, p, best, (0, root_leaf), live);
            }
            return 0;
        }
        let mut done = 0u16;
        // Left uninitialised, as in `Bvh::traverse`: zeroing its 1.5 KB took a fifth of this
        // function's time.
        let mut stack = [MaybeUninit::<(u32, u16)>::uninit(); STACK];
        stack[0].write((0, live));
        let mut sp = 1usize;
        while sp > 0 {
            sp -= 1;
            // SAFETY: slots below the stack pointer were written before it grew past them
            // (as in `Bvh::traverse`).
            let (index, entered) = unsafe { stack[sp].assume_init() };
            let lanes = entered & live;
            if lanes == 0 {
                continue;
            }
            let node = &nodes[index as usize];
            let mut queued = [(0u32, 0u16, 0.0f32); 4];
            let mut nq = 0;
            for i in 0..4 {
                if node.child[i] == EMPTY {
                    break;
                }
                let min = [node.min_x[i], node.min_y[i], node.min_z[i]];
                let max = [node.max_x[i], node.max_y[i], node.max_z[i]];
                let (m, near) = box_mask(p, min, max, lanes & live);
                if m == 0 {
                    continue;
                }
                if node.count[i] > 0 {
                    let hit = leaf(accel, shapes, rays, p, best, (node.child[i], node.count[i]), m);
                    if any_hit && hit != 0 {
                        done |= hit;
                        live &= !hit;
                        if live == 0 {
                            return done;
                        }
                    }
                } else {
                    // The nearest entry among the child's lanes orders the stack (any hit
                    // needs no order).
                    let entry = if any_hit { 0.0 } else { _mm512_mask_reduce_min_ps(m, near) };
                    queued[nq] = (node.child[i], m, entry);
                    nq += 1;
                }
            }
            // Insertion sort, farthest first, so that the nearest is popped first.
            for a in if any_hit { nq } else { 1 }..nq {
                let mut b = a;
                while b > 0 && queued[b - 1].2 < queued[b].2 {
                    queued.swap(b - 1, b);
                    b -= 1;
                }
            }
            for &(child, m, _) in &queued[..nq] {
                stack[sp].write((child, m));
                sp += 1;
            }
        }
        if any_hit { done } else { 0 }
    }

    /// See [`Accel::intersect_packet`].
    #[target_feature(enable = "avx512f")]
    pub(super) fn intersect(accel: &Accel, shapes: &[Shape], rays: &[Ray], hits: &mut [Option<Hit>]) {
        if rays.is_empty() {
            return;
        }
        let mut p = packet(rays);
        let mut best = Best::none();
        traverse(accel, shapes, rays, &mut p, &mut best, false);
        for (l, hit) in hits.iter_mut().enumerate() {
            let slot = best.slot[l];
            *hit = (slot != u32::MAX).then(|| {
                let r = accel.prims[slot as usize];
                // Slots of analytic shapes carry the tag in their primitive's shape index.
                let is_triangle = r.shape & ANALYTIC == 0;
                Hit {
                    t: best.t[l],
                    shape: r.shape & !ANALYTIC,
                    prim: if is_triangle { r.index } else { 0 },
                    b: if is_triangle { Vec2::new(best.b1[l], best.b2[l]) } else { Vec2::ZERO },
                    slot,
                }
            });
        }
    }

    /// See [`Accel::occluded_packet`].
    #[target_feature(enable = "avx512f")]
    pub(super) fn occluded(accel: &Accel, shapes: &[Shape], rays: &[Ray]) -> u32 {
        if rays.is_empty() {
            return 0;
        }
        let mut p = packet(rays);
        let mut best = Best::none();
        u32::from(traverse(accel, shapes, rays, &mut p, &mut best, true))
    }
}
