//! Watertight ray/triangle intersection (Woop, Benthin, Wald 2013, "Watertight Ray/Triangle
//! Intersection", JCGT 2(1)). Rays through a shared edge or vertex hit at least one of the
//! triangles sharing it: no ray slips through a mesh. The renderer uses [`intersect_triangle4`],
//! which runs the same arithmetic on four triangles at once in SIMD lanes; the one-triangle
//! [`intersect_triangle`] is the readable form, and the reference it is tested to equal bitwise.

use super::Ray;
use glam::{Vec3, Vec4};

/// The per-ray constants of the watertight test: the permutation that makes z the dominant
/// axis of the direction, and the shear that maps the direction onto +z.
#[derive(Clone, Copy, Debug)]
pub struct WatertightRay {
    o: [f32; 3],
    kx: usize,
    ky: usize,
    kz: usize,
    sx: f32,
    sy: f32,
    sz: f32,
}

impl WatertightRay {
    /// Precomputes the constants for `ray` (paper, Fig. 4, first part).
    #[must_use]
    pub fn new(ray: &Ray) -> WatertightRay {
        let d = ray.d.to_array();
        let kz = ray.d.abs().max_position();
        // kx, ky follow kz cyclically, swapped when d[kz] < 0 to keep the winding.
        const NEXT: [(usize, usize); 3] = [(1, 2), (2, 0), (0, 1)];
        let (mut kx, mut ky) = NEXT[kz];
        if d[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        let sz = 1.0 / d[kz];
        WatertightRay { o: ray.o.to_array(), kx, ky, kz, sx: d[kx] * sz, sy: d[ky] * sz, sz }
    }
}

/// A hit on a triangle: the ray parameter and the barycentrics of p1 and p2.
#[derive(Clone, Copy, Debug)]
pub struct TriangleHit {
    /// Ray parameter.
    pub t: f32,
    /// Barycentric weight of vertex 1.
    pub b1: f32,
    /// Barycentric weight of vertex 2.
    pub b2: f32,
}

/// Intersects the triangle (p0, p1, p2) with the ray in (0, `tmax`); either side counts.
#[must_use]
#[inline]
pub fn intersect_triangle(r: &WatertightRay, p0: Vec3, p1: Vec3, p2: Vec3, tmax: f32) -> Option<TriangleHit> {
    // Vertices relative to the origin, permuted and sheared (paper, Fig. 4).
    let o = Vec3::from_array(r.o);
    let (a, b, c) = ((p0 - o).to_array(), (p1 - o).to_array(), (p2 - o).to_array());
    let ax = a[r.kx] - r.sx * a[r.kz];
    let ay = a[r.ky] - r.sy * a[r.kz];
    let bx = b[r.kx] - r.sx * b[r.kz];
    let by = b[r.ky] - r.sy * b[r.kz];
    let cx = c[r.kx] - r.sx * c[r.kz];
    let cy = c[r.ky] - r.sy * c[r.kz];
    // Scaled barycentrics: 2D edge functions.
    let mut u = cx * by - cy * bx;
    let mut v = ax * cy - ay * cx;
    let mut w = bx * ay - by * ax;
    // An edge function exactly zero: redo it in double precision (paper, section 3.3).
    if u == 0.0 || v == 0.0 || w == 0.0 {
        let (axd, ayd, bxd, byd, cxd, cyd) =
            (f64::from(ax), f64::from(ay), f64::from(bx), f64::from(by), f64::from(cx), f64::from(cy));
        u = (cxd * byd - cyd * bxd) as f32;
        v = (axd * cyd - ayd * cxd) as f32;
        w = (bxd * ayd - byd * axd) as f32;
    }
    if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
        return None;
    }
    let det = u + v + w;
    if det == 0.0 {
        return None;
    }
    // Scaled hit distance T = Σ (barycentric · z), compared against det · tmax without division.
    let az = r.sz * a[r.kz];
    let bz = r.sz * b[r.kz];
    let cz = r.sz * c[r.kz];
    let t_scaled = u * az + v * bz + w * cz;
    if det < 0.0 {
        if t_scaled >= 0.0 || t_scaled < tmax * det {
            return None;
        }
    } else if t_scaled <= 0.0 || t_scaled > tmax * det {
        return None;
    }
    let inv_det = 1.0 / det;
    let t = t_scaled * inv_det;
    if !(t > 0.0 && t < tmax) {
        return None;
    }
    Some(TriangleHit { t, b1: v * inv_det, b2: w * inv_det })
}

/// Four triangles in structure-of-arrays form: `p0[axis]` holds the four first vertices'
/// coordinates on `axis`. A lane that holds no triangle has NaN vertices, which no ray hits.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(16))]
pub struct Triangle4 {
    /// First vertices.
    pub p0: [Vec4; 3],
    /// Second vertices.
    pub p1: [Vec4; 3],
    /// Third vertices.
    pub p2: [Vec4; 3],
}

impl Triangle4 {
    /// Four lanes that hold no triangle.
    pub const EMPTY: Triangle4 = Triangle4 { p0: [Vec4::NAN; 3], p1: [Vec4::NAN; 3], p2: [Vec4::NAN; 3] };

    /// Puts triangle (p0, p1, p2) in `lane`.
    pub fn set(&mut self, lane: usize, [p0, p1, p2]: [Vec3; 3]) {
        for axis in 0..3 {
            self.p0[axis][lane] = p0[axis];
            self.p1[axis][lane] = p1[axis];
            self.p2[axis][lane] = p2[axis];
        }
    }

    /// The triangle in `lane`.
    #[must_use]
    pub fn get(&self, lane: usize) -> [Vec3; 3] {
        let at = |p: &[Vec4; 3]| Vec3::new(p[0][lane], p[1][lane], p[2][lane]);
        [at(&self.p0), at(&self.p1), at(&self.p2)]
    }
}

/// The hits of a ray on four triangles: which lanes hit (bit i for lane i), and per lane the
/// ray parameter and the barycentrics of p1 and p2.
#[derive(Clone, Copy, Debug)]
pub struct TriangleHit4 {
    /// Lanes hit.
    pub mask: u32,
    /// Ray parameters.
    pub t: Vec4,
    /// Barycentric weights of vertex 1.
    pub b1: Vec4,
    /// Barycentric weights of vertex 2.
    pub b2: Vec4,
}

/// [`intersect_triangle`] on four triangles at once, lane for lane the same arithmetic, so
/// each lane's result is bitwise that of the one-triangle test.
#[must_use]
#[inline]
pub fn intersect_triangle4(r: &WatertightRay, tri: &Triangle4, tmax: f32) -> TriangleHit4 {
    let (kx, ky, kz) = (r.kx, r.ky, r.kz);
    let (ox, oy, oz) = (Vec4::splat(r.o[kx]), Vec4::splat(r.o[ky]), Vec4::splat(r.o[kz]));
    let (sx, sy, sz) = (Vec4::splat(r.sx), Vec4::splat(r.sy), Vec4::splat(r.sz));
    // Vertices relative to the origin, permuted and sheared (paper, Fig. 4).
    let rel = |p: &[Vec4; 3]| (p[kx] - ox, p[ky] - oy, p[kz] - oz);
    let ((a0, a1, a2), (b0, b1, b2), (c0, c1, c2)) = (rel(&tri.p0), rel(&tri.p1), rel(&tri.p2));
    let (ax, ay) = (a0 - sx * a2, a1 - sy * a2);
    let (bx, by) = (b0 - sx * b2, b1 - sy * b2);
    let (cx, cy) = (c0 - sx * c2, c1 - sy * c2);
    // Scaled barycentrics: 2D edge functions.
    let mut u = cx * by - cy * bx;
    let mut v = ax * cy - ay * cx;
    let mut w = bx * ay - by * ax;
    // An edge function exactly zero: redo that lane in double precision (paper, section 3.3).
    let zero = u.cmpeq(Vec4::ZERO) | v.cmpeq(Vec4::ZERO) | w.cmpeq(Vec4::ZERO);
    if zero.any() {
        let (mut ua, mut va, mut wa) = (u.to_array(), v.to_array(), w.to_array());
        for i in (0..4).filter(|&i| zero.bitmask() & (1 << i) != 0) {
            let d = |x: Vec4| f64::from(x[i]);
            let (axd, ayd, bxd, byd, cxd, cyd) = (d(ax), d(ay), d(bx), d(by), d(cx), d(cy));
            ua[i] = (cxd * byd - cyd * bxd) as f32;
            va[i] = (axd * cyd - ayd * cxd) as f32;
            wa[i] = (bxd * ayd - byd * axd) as f32;
        }
        (u, v, w) = (Vec4::from_array(ua), Vec4::from_array(va), Vec4::from_array(wa));
    }
    let z = Vec4::ZERO;
    let mixed = (u.cmplt(z) | v.cmplt(z) | w.cmplt(z)) & (u.cmpgt(z) | v.cmpgt(z) | w.cmpgt(z));
    let det = u + v + w;
    // Scaled hit distance T = Σ (barycentric · z), compared against det · tmax without division.
    let t_scaled = u * (sz * a2) + v * (sz * b2) + w * (sz * c2);
    let det_tmax = det * Vec4::splat(tmax);
    let neg = det.cmplt(z);
    let out_neg = t_scaled.cmpge(z) | t_scaled.cmplt(det_tmax);
    let out_pos = t_scaled.cmple(z) | t_scaled.cmpgt(det_tmax);
    let out = (neg & out_neg) | (!neg & out_pos);
    let inv_det = Vec4::ONE / det;
    let t = t_scaled * inv_det;
    let hit = !(mixed | det.cmpeq(z) | out) & t.cmpgt(z) & t.cmplt(Vec4::splat(tmax));
    TriangleHit4 { mask: hit.bitmask(), t, b1: v * inv_det, b2: w * inv_det }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampler::Sampler;

    #[test]
    fn four_at_a_time_is_bitwise_one_at_a_time() {
        // Random triangles on a small integer grid (so that rays through grid points meet
        // vertices and edges exactly, where the edge functions are 0 and the f64 path runs),
        // degenerate ones, and empty lanes; rays from random points at random grid points.
        let mut s = Sampler::new(5, 0, 0);
        let grid = |s: &mut Sampler| Vec3::new((s.next_1d() * 4.0).floor(), (s.next_1d() * 4.0).floor(), 0.0);
        let (mut hits, mut zero_lanes) = (0, 0);
        for case in 0..20_000 {
            let mut tri = Triangle4::EMPTY;
            let mut ones = [None; 4];
            for (lane, one) in ones.iter_mut().enumerate() {
                if case % 7 == lane {
                    continue; // an empty lane
                }
                let mut t = [grid(&mut s), grid(&mut s), grid(&mut s)];
                if case % 2 == 1 {
                    for p in &mut t {
                        p.z = (s.next_1d() * 2.0).floor();
                    }
                }
                tri.set(lane, t);
                *one = Some(t);
            }
            // Even cases: flat triangles at z = 0 and a vertical ray through a grid point or an
            // edge midpoint, where the edge functions are exactly 0. Odd: anything.
            let ray = if case % 2 == 0 {
                let target = (grid(&mut s) + grid(&mut s)) * 0.5;
                Ray::new(target + Vec3::new(0.0, 0.0, 3.0), Vec3::NEG_Z)
            } else {
                let target = grid(&mut s) + Vec3::new(0.0, 0.0, s.next_1d());
                let o = Vec3::new(s.next_1d() * 8.0 - 2.0, s.next_1d() * 8.0 - 2.0, 3.0 + s.next_1d());
                Ray::new(o, (target - o).normalize())
            };
            let wr = WatertightRay::new(&ray);
            let tmax = if case % 3 == 0 { f32::INFINITY } else { 3.0 + s.next_1d() * 2.0 };
            let four = intersect_triangle4(&wr, &tri, tmax);
            for (lane, t) in ones.iter().enumerate() {
                let one = t.and_then(|[a, b, c]| intersect_triangle(&wr, a, b, c, tmax));
                assert_eq!(four.mask & (1 << lane) != 0, one.is_some(), "case {case}, lane {lane}");
                if let Some(h) = one {
                    hits += 1;
                    let bits = |x: f32| x.to_bits();
                    assert_eq!(bits(four.t[lane]), bits(h.t), "case {case}, lane {lane}: t");
                    assert_eq!(bits(four.b1[lane]), bits(h.b1), "case {case}, lane {lane}: b1");
                    assert_eq!(bits(four.b2[lane]), bits(h.b2), "case {case}, lane {lane}: b2");
                    zero_lanes += usize::from(h.b1 == 0.0 || h.b2 == 0.0 || h.b1 + h.b2 == 1.0);
                }
            }
        }
        assert!(hits > 5_000 && zero_lanes > 1_000, "{hits} hits, {zero_lanes} on edges: too few to test");
    }

    #[test]
    fn hits_inside_and_misses_outside() {
        let (p0, p1, p2) = (Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, 1.0, 0.0));
        let ray = Ray::new(Vec3::new(0.25, 0.25, 1.0), Vec3::NEG_Z);
        let h = intersect_triangle(&WatertightRay::new(&ray), p0, p1, p2, f32::INFINITY).unwrap();
        assert!((h.t - 1.0).abs() < 1e-6);
        assert!((h.b1 - 0.25).abs() < 1e-6 && (h.b2 - 0.25).abs() < 1e-6);
        let miss = Ray::new(Vec3::new(0.75, 0.75, 1.0), Vec3::NEG_Z);
        assert!(intersect_triangle(&WatertightRay::new(&miss), p0, p1, p2, f32::INFINITY).is_none());
        // Behind the origin and beyond tmax.
        let back = Ray::new(Vec3::new(0.25, 0.25, -1.0), Vec3::NEG_Z);
        assert!(intersect_triangle(&WatertightRay::new(&back), p0, p1, p2, f32::INFINITY).is_none());
        assert!(intersect_triangle(&WatertightRay::new(&ray), p0, p1, p2, 0.5).is_none());
    }
}
