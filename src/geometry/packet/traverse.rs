//! The packet traversal, generic over the 16-lane floats of [`crate::simd`] and compiled per
//! backend by [`simd_entry`]: every function is `#[inline(always)]`, so that it is compiled
//! into its backend's `#[target_feature]` entry point.

use super::super::bvh::node::{EMPTY, WIDTH, WideNode};
use super::super::bvh::{Nodes, STACK, WIDEN};
use super::super::triangle::Triangle4;
use super::super::{Accel, Ray, Shape, ShapeKind};
use super::{ANALYTIC, Hit, LANES, PACKET};
use crate::lane::{Int, select};
use crate::math::{Vec2, Vec3, Vec4};
use crate::simd::vector::first;
use crate::simd::{Wide, WideInt, WideMask, simd_entry};
use std::mem::MaybeUninit;

/// The packet's rays in structure-of-arrays form, with the constants of the slab test and
/// of the watertight triangle test (see `triangle.rs`) per lane.
struct Packet<F: Wide> {
    o: [F; 3],
    d: [F; 3],
    /// 1/d, with zero components made tiny as in `Bvh::traverse`.
    inv: [F; 3],
    /// The permutation kx, ky, kz: the lanes where it is 1, and where it is 2 (else 0).
    k1: [F::Mask; 3],
    k2: [F::Mask; 3],
    /// The permutation (kx, ky, kz) where every lane has the same one.
    uniform: Option<[usize; 3]>,
    /// The shear d[kx]/d[kz], d[ky]/d[kz] and 1/d[kz].
    s: [F; 3],
    /// The closest distance so far (ray.tmax at first).
    tmax: F,
    /// Lanes that hold a ray.
    lanes: u16,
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
    #[inline(always)]
    fn none() -> Best {
        Best { t: [0.0; LANES], b1: [0.0; LANES], b2: [0.0; LANES], slot: [u32::MAX; LANES] }
    }
}

/// The packet of `rays` (1 to 16), gathered straight from the rays; each lane's constants
/// are those of `safe_inverse` and `WatertightRay::new`, computed lane-parallel with the
/// same operations.
#[inline(always)]
fn packet<F: Wide>(rays: &[Ray]) -> Packet<F> {
    let live = first::<F::Mask>(rays.len());
    let lanes = live.bits();
    // Lane l reads ray l's float at `offset` bytes; missing lanes keep ray 0's.
    let index = F::Int::iota() * F::Int::splat((size_of::<Ray>() / 4) as i32);
    let (o, d, t) = (std::mem::offset_of!(Ray, o), std::mem::offset_of!(Ray, d), std::mem::offset_of!(Ray, tmax));
    let o = [field(rays, o, index, live), field(rays, o + 4, index, live), field(rays, o + 8, index, live)];
    let d = [field(rays, d, index, live), field(rays, d + 4, index, live), field(rays, d + 8, index, live)];
    // 1/d, a zero component made tiny with its sign (`safe_inverse`).
    let one = F::splat(1.0);
    let inv = [one / safe(d[0]), one / safe(d[1]), one / safe(d[2])];
    // kz: the first axis of largest |d| (`Vec3::max_position`).
    let a = [d[0].abs(), d[1].abs(), d[2].abs()];
    let y_wins = a[1].gt(a[0]);
    let z_wins = a[2].gt(select(y_wins, a[1], a[0]));
    let (kz1, kz2) = (y_wins & !z_wins, z_wins);
    let kz0 = !(kz1 | kz2);
    // kx, ky follow kz cyclically ((1, 2), (2, 0), (0, 1)), swapped where d[kz] < 0.
    let dz = select3(d, kz1, kz2);
    let neg = dz.lt(F::splat(0.0));
    let (kx1, kx2, ky1, ky2) = (kz0, kz1, kz2, kz0);
    let (kx1, kx2, ky1, ky2) = (pick(neg, ky1, kx1), pick(neg, ky2, kx2), pick(neg, kx1, ky1), pick(neg, kx2, ky2));
    let sz = one / dz;
    let s = [select3(d, kx1, kx2) * sz, select3(d, ky1, ky2) * sz, sz];
    let (k1, k2) = ([kx1, ky1, kz1], [kx2, ky2, kz2]);
    Packet { o, d, inv, k1, k2, uniform: uniform(k1, k2, lanes), s, tmax: field(rays, t, index, live), lanes }
}

/// The float at `offset` bytes into each ray of `rays` (lane l: ray l, at `index` floats
/// from ray 0) where `live`, else ray 0's.
///
/// (This file has no closures around SIMD operations: a closure is compiled without the
/// entry point's target features, and the intrinsics inside it would stay calls.)
#[inline(always)]
fn field<F: Wide>(rays: &[Ray], offset: usize, index: F::Int, live: F::Mask) -> F {
    // SAFETY: `offset` is that of an f32 inside `Ray`; the lanes of `live` read rays
    // 0..rays.len() only.
    unsafe {
        let at = rays.as_ptr().cast::<f32>().byte_add(offset);
        F::gather(at, index, live, F::splat(*at))
    }
}

/// `x`, its zero components made tiny with their sign (`safe_inverse`).
#[inline(always)]
fn safe<F: Wide>(x: F) -> F {
    let tiny = F::splat(1e-30);
    select(x.abs().lt(tiny), tiny.copysign(x), x)
}

/// The permutation of the lanes `lanes` where they all have the same one (the lanes of 1
/// are `k1`, of 2 `k2`, per component).
#[inline(always)]
fn uniform<M: WideMask>(k1: [M; 3], k2: [M; 3], lanes: u16) -> Option<[usize; 3]> {
    let mut k = [0; 3];
    for a in 0..3 {
        let (one, two) = (k1[a].bits() & lanes, k2[a].bits() & lanes);
        k[a] = match (one, two) {
            (0, 0) => 0,
            (one, 0) if one == lanes => 1,
            (0, two) if two == lanes => 2,
            _ => return None,
        };
    }
    Some(k)
}

/// `a` where `m`, else `b`, for flags.
#[inline(always)]
fn pick<M: WideMask>(m: M, a: M, b: M) -> M {
    (m & a) | (!m & b)
}

/// Lanes of `p` (within `mask`) whose ray meets the box within (0, tmax), and each lane's
/// entry distance: the slab test of `Bvh::traverse`, widened by γ(3) in the same way.
#[inline(always)]
fn box_mask<F: Wide>(p: &Packet<F>, min: [f32; 3], max: [f32; 3], mask: F::Mask) -> (F::Mask, F) {
    let mut near = F::splat(0.0);
    let mut far = p.tmax;
    for a in 0..3 {
        // (bound − o) · (1/d) for both planes; the nearer is the entry.
        let t0 = (F::splat(min[a]) - p.o[a]) * p.inv[a];
        let t1 = (F::splat(max[a]) - p.o[a]) * p.inv[a];
        near = near.max(t0.min(t1));
        far = far.min(t0.max(t1));
    }
    let widened = far * F::splat(WIDEN);
    (mask & near.le(widened), near)
}

/// Per lane, component k ∈ {0, 1, 2} of (x, y, z), where `k1`/`k2` mark the lanes of 1 and 2.
#[inline(always)]
fn select3<F: Wide>(v: [F; 3], k1: F::Mask, k2: F::Mask) -> F {
    select(k2, v[2], select(k1, v[1], v[0]))
}

/// The vertex `v` relative to the rays' origins, permuted and sheared (paper, Fig. 4): the
/// lanes' (x, y, z).
#[inline(always)]
fn relative<F: Wide>(p: &Packet<F>, v: Vec3) -> (F, F, F) {
    let r = [F::splat(v.x) - p.o[0], F::splat(v.y) - p.o[1], F::splat(v.z) - p.o[2]];
    let (x, y, z) = match p.uniform {
        Some([kx, ky, kz]) => (r[kx], r[ky], r[kz]),
        None => (select3(r, p.k1[0], p.k2[0]), select3(r, p.k1[1], p.k2[1]), select3(r, p.k1[2], p.k2[2])),
    };
    (x - p.s[0] * z, y - p.s[1] * z, z)
}

/// The watertight test of one triangle against the lanes `mask`, lane for lane the
/// arithmetic of `intersect_triangle` (Woop et al. 2013); hits closer than the lane's
/// current tmax update `best` and `p.tmax`; returns those lanes.
#[inline(always)]
fn triangle<F: Wide>(p: &mut Packet<F>, best: &mut Best, tri: [Vec3; 3], slot: u32, mask: F::Mask) -> u16 {
    let ((ax, ay, az), (bx, by, bz), (cx, cy, cz)) = (relative(p, tri[0]), relative(p, tri[1]), relative(p, tri[2]));
    // Scaled barycentrics: 2D edge functions.
    let (mut u, mut v, mut w) = (cx * by - cy * bx, ax * cy - ay * cx, bx * ay - by * ax);
    let zero = F::splat(0.0);
    let zeros = (mask & (u.eq(zero) | v.eq(zero) | w.eq(zero))).bits();
    if zeros != 0 {
        // An edge function exactly zero: redo that lane in double precision (section 3.3).
        let (axa, aya, bxa, bya, cxa, cya) = (ax.array(), ay.array(), bx.array(), by.array(), cx.array(), cy.array());
        let (mut ua, mut va, mut wa) = (u.array(), v.array(), w.array());
        for l in (0..LANES).filter(|&l| zeros & (1 << l) != 0) {
            let d = |x: &[f32; LANES]| f64::from(x[l]);
            let (axd, ayd, bxd, byd, cxd, cyd) = (d(&axa), d(&aya), d(&bxa), d(&bya), d(&cxa), d(&cya));
            ua[l] = (cxd * byd - cyd * bxd) as f32;
            va[l] = (axd * cyd - ayd * cxd) as f32;
            wa[l] = (bxd * ayd - byd * axd) as f32;
        }
        (u, v, w) = (F::load(&ua), F::load(&va), F::load(&wa));
    }
    let mixed = (u.lt(zero) | v.lt(zero) | w.lt(zero)) & (u.gt(zero) | v.gt(zero) | w.gt(zero));
    // Most lanes miss the triangle's projection: stop before the division when all do.
    let mask = mask & !mixed;
    if mask.bits() == 0 {
        return 0;
    }
    let det = u + v + w;
    // Scaled hit distance T = Σ (barycentric · z), compared against det · tmax without division.
    let sz = p.s[2];
    let t_scaled = u * (sz * az) + v * (sz * bz) + w * (sz * cz);
    let det_tmax = det * p.tmax;
    let neg = det.lt(zero);
    let out_neg = t_scaled.ge(zero) | t_scaled.lt(det_tmax);
    let out_pos = t_scaled.le(zero) | t_scaled.gt(det_tmax);
    let out = (neg & out_neg) | (!neg & out_pos);
    let det_zero = det.eq(zero);
    let inv_det = F::splat(1.0) / det;
    let t = t_scaled * inv_det;
    let inside = t.gt(zero) & t.lt(p.tmax);
    let hit = mask & !(det_zero | out) & inside;
    if hit.bits() == 0 {
        return 0;
    }
    p.tmax = select(hit, t, p.tmax);
    t.store_masked(&mut best.t, hit);
    (v * inv_det).store_masked(&mut best.b1, hit);
    (w * inv_det).store_masked(&mut best.b2, hit);
    F::Int::splat(slot as i32).store_masked(&mut best.slot, hit);
    hit.bits()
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
#[inline(always)]
fn leaf<F: Wide>(
    accel: &Accel,
    shapes: &[Shape],
    rays: &[Ray],
    p: &mut Packet<F>,
    best: &mut Best,
    (first, count): (u32, u32),
    mask: u16,
) -> u16 {
    let mut hits = 0;
    let lanes = F::Mask::from_bits(mask);
    for slot in first..first + count {
        let (k, lane) = (slot as usize / PACKET, slot as usize % PACKET);
        let block = &accel.blocks[k];
        if block.analytic & (1 << lane) == 0 {
            hits |= triangle(p, best, vertices(&block.tris, lane), slot, lanes);
            continue;
        }
        // Analytic shapes, lane by lane; of a sphere, only the lanes that may meet it.
        let mut tmax = [0.0f32; LANES];
        p.tmax.store(&mut tmax);
        let mut m = mask;
        if let ShapeKind::Sphere { center, radius } = shapes[accel.analytic_shape(slot as usize)].kind {
            m &= may_meet_sphere(p, center, radius).bits();
        }
        while m != 0 {
            let l = m.trailing_zeros() as usize;
            m &= m - 1;
            if let Some(h) = accel.intersect_analytic(shapes, &rays[l], slot as usize, tmax[l]) {
                (tmax[l], best.t[l], best.slot[l]) = (h.t, h.t, slot);
                hits |= 1 << l;
            }
        }
        p.tmax = F::load(&tmax);
    }
    hits
}

/// The lanes of `p` whose ray's line may come within `radius` of `center`: all those for which
/// the sphere test (`intersect_sphere`, in f64 on the same o − c and d) finds a discriminant of
/// at least 0. The same discriminant r² − |o − c − b d|², b = (o − c)·d, in f32 is within about
/// 20 ε (|o − c|² + r²) of it (ε = 2⁻²⁴, for unit d); a lane is dropped only where it is below
/// −10⁻⁴ (|o − c|² + r²), some 80 times that, so that the f64 test would have missed too.
#[inline(always)]
fn may_meet_sphere<F: Wide>(p: &Packet<F>, center: Vec3, radius: f32) -> F::Mask {
    let o = [p.o[0] - F::splat(center.x), p.o[1] - F::splat(center.y), p.o[2] - F::splat(center.z)];
    let b = o[0] * p.d[0] + o[1] * p.d[1] + o[2] * p.d[2];
    let f = [o[0] - p.d[0] * b, o[1] - p.d[1] * b, o[2] - p.d[2] * b];
    let (f2, o2, r2) =
        (f[0] * f[0] + f[1] * f[1] + f[2] * f[2], o[0] * o[0] + o[1] * o[1] + o[2] * o[2], F::splat(radius * radius));
    (r2 - f2).ge(F::splat(-1e-4) * (o2 + r2))
}

/// Packet traversal: a stack of (node, lanes that entered it); each popped node tests its
/// children against those lanes, visits the leaves they reach at once and pushes
/// the interior children, the nearest (by its lanes' nearest entry) on top. Any hit
/// retires the lanes that found one.
#[inline(always)]
fn traverse<F: Wide>(
    accel: &Accel,
    shapes: &[Shape],
    rays: &[Ray],
    p: &mut Packet<F>,
    best: &mut Best,
    any_hit: bool,
) -> u16 {
    match accel.bvh.nodes() {
        (Nodes::Exact(nodes), root_leaf) if nodes.is_empty() => {
            if root_leaf > 0 {
                leaf(accel, shapes, rays, p, best, (0, root_leaf), p.lanes)
            } else {
                0
            }
        }
        (Nodes::Exact(nodes), _) => walk(nodes, accel, shapes, rays, p, best, any_hit),
        (Nodes::Quantised(nodes), _) => walk(nodes, accel, shapes, rays, p, best, any_hit),
    }
}

/// [`traverse`] on `nodes` (not empty).
#[inline(always)]
fn walk<F: Wide, N: WideNode>(
    nodes: &[N],
    accel: &Accel,
    shapes: &[Shape],
    rays: &[Ray],
    p: &mut Packet<F>,
    best: &mut Best,
    any_hit: bool,
) -> u16 {
    let mut live = p.lanes;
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
        let (planes, links) = (node.planes(), node.links());
        let mut queued = [(0u32, 0u16, 0.0f32); WIDTH];
        let mut nq = 0;
        for i in 0..WIDTH {
            if links.child[i] == EMPTY {
                break;
            }
            let min = [planes.0[0][i], planes.0[1][i], planes.0[2][i]];
            let max = [planes.1[0][i], planes.1[1][i], planes.1[2][i]];
            let (m, near) = box_mask(p, min, max, F::Mask::from_bits(lanes & live));
            let bits = m.bits();
            if bits == 0 {
                continue;
            }
            if links.count[i] > 0 {
                let hit = leaf(accel, shapes, rays, p, best, (links.child[i], u32::from(links.count[i])), bits);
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
                let entry = if any_hit { 0.0 } else { near.reduce_min(m) };
                queued[nq] = (links.child[i], bits, entry);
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

simd_entry! {
    /// See [`Accel::intersect_packet`].
    pub(super) fn intersect(accel: &Accel, shapes: &[Shape], rays: &[Ray], hits: &mut [Option<Hit>]) = intersect_lanes;
}

simd_entry! {
    /// See [`Accel::occluded_packet`].
    pub(super) fn occluded(accel: &Accel, shapes: &[Shape], rays: &[Ray]) -> u32 = occluded_lanes;
}

/// [`intersect`] on the lanes of `F`.
#[inline(always)]
fn intersect_lanes<F: Wide>(accel: &Accel, shapes: &[Shape], rays: &[Ray], hits: &mut [Option<Hit>]) {
    if rays.is_empty() {
        return;
    }
    let mut p = packet::<F>(rays);
    let mut best = Best::none();
    traverse(accel, shapes, rays, &mut p, &mut best, false);
    for (l, hit) in hits.iter_mut().enumerate() {
        let slot = best.slot[l];
        *hit = (slot != u32::MAX).then(|| {
            let r = accel.prim(slot as usize);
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

/// [`occluded`] on the lanes of `F`.
#[inline(always)]
fn occluded_lanes<F: Wide>(accel: &Accel, shapes: &[Shape], rays: &[Ray]) -> u32 {
    if rays.is_empty() {
        return 0;
    }
    let mut p = packet::<F>(rays);
    let mut best = Best::none();
    u32::from(traverse(accel, shapes, rays, &mut p, &mut best, true))
}
