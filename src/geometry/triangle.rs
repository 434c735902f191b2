//! Watertight ray/triangle intersection (Woop, Benthin, Wald 2013, "Watertight Ray/Triangle
//! Intersection", JCGT 2(1)). Rays through a shared edge or vertex hit at least one of the
//! triangles sharing it: no ray slips through a mesh.

use super::Ray;
use glam::Vec3;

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

#[cfg(test)]
mod tests {
    use super::*;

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
