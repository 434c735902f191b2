//! The scene's acceleration structure: one BVH over every triangle and analytic shape.

use super::triangle::{WatertightRay, intersect_triangle};
use super::{Aabb, Bvh, Ray, Shape, ShapeKind, SurfaceInteraction};
use crate::math::{Frame, Vec2, Vec3};

/// Marks an analytic primitive in [`PrimRef::shape`].
const ANALYTIC: u32 = 1 << 31;

#[derive(Clone, Copy, Debug)]
struct PrimRef {
    shape: u32,
    index: u32,
}

/// A closest hit: which primitive, where along the ray, and its barycentrics.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    /// Ray parameter.
    pub t: f32,
    /// Shape index.
    pub shape: u32,
    /// Triangle index within a mesh (0 for analytic shapes).
    pub prim: u32,
    /// Barycentric weights of vertices 1 and 2 (triangles only).
    pub b: Vec2,
    /// Leaf slot of the primitive in the BVH.
    pub slot: u32,
}

/// BVH plus the primitive data it indexes, laid out in leaf order.
#[derive(Clone, Debug, Default)]
pub struct Accel {
    bvh: Bvh,
    prims: Vec<PrimRef>,
    /// Triangle vertices by leaf slot (zero for analytic primitives): one fetch per test.
    tris: Vec<[Vec3; 3]>,
    /// Unit geometric normals (p1 − p0) × (p2 − p0) by leaf slot, before `flip_normals`.
    normals: Vec<Vec3>,
}

impl Accel {
    /// Builds the BVH over all primitives of `shapes`.
    #[must_use]
    pub fn build(shapes: &[Shape]) -> Accel {
        let mut refs = Vec::new();
        let mut bounds = Vec::new();
        for (s, shape) in shapes.iter().enumerate() {
            let tag = if matches!(shape.kind, ShapeKind::Mesh(_)) { 0 } else { ANALYTIC };
            for i in 0..shape.prim_count() {
                refs.push(PrimRef { shape: s as u32 | tag, index: i as u32 });
                bounds.push(shape.prim_bounds(i));
            }
        }
        let bvh = Bvh::build(&bounds);
        let prims: Vec<PrimRef> = bvh.prim_order.iter().map(|&i| refs[i as usize]).collect();
        let tris = prims
            .iter()
            .map(|r| match &shapes[(r.shape & !ANALYTIC) as usize].kind {
                ShapeKind::Mesh(m) if r.shape & ANALYTIC == 0 => m.triangle(r.index as usize),
                _ => [Vec3::ZERO; 3],
            })
            .collect::<Vec<[Vec3; 3]>>();
        let normals = tris.iter().map(|[p0, p1, p2]| (*p1 - *p0).cross(*p2 - *p0).normalize_or_zero()).collect();
        Accel { bvh, prims, tris, normals }
    }

    /// Bounds of the whole scene.
    #[must_use]
    pub fn bounds(&self) -> Aabb {
        self.bvh.bounds()
    }

    /// Bytes held by the BVH and its primitive arrays.
    #[must_use]
    pub fn memory_bytes(&self) -> usize {
        self.bvh.memory_bytes() + self.prims.len() * 8 + self.tris.len() * 48
    }

    /// The closest hit along `ray` within (0, ray.tmax).
    #[must_use]
    pub fn intersect(&self, shapes: &[Shape], ray: &Ray) -> Option<Hit> {
        let wr = WatertightRay::new(ray);
        let mut best: Option<Hit> = None;
        self.bvh.traverse(ray, false, |slot, tmax| {
            let h = self.intersect_slot(shapes, ray, &wr, slot, tmax)?;
            best = Some(h);
            Some(h.t)
        });
        best
    }

    /// True when anything blocks `ray` within (0, ray.tmax).
    #[must_use]
    pub fn occluded(&self, shapes: &[Shape], ray: &Ray) -> bool {
        let wr = WatertightRay::new(ray);
        self.bvh
            .traverse(ray, true, |slot, tmax| self.intersect_slot(shapes, ray, &wr, slot, tmax).map(|h| h.t))
            .is_some()
    }

    #[inline]
    fn intersect_slot(&self, shapes: &[Shape], ray: &Ray, wr: &WatertightRay, slot: u32, tmax: f32) -> Option<Hit> {
        let r = self.prims[slot as usize];
        if r.shape & ANALYTIC == 0 {
            let [p0, p1, p2] = self.tris[slot as usize];
            let h = intersect_triangle(wr, p0, p1, p2, tmax)?;
            return Some(Hit { t: h.t, shape: r.shape, prim: r.index, b: Vec2::new(h.b1, h.b2), slot });
        }
        let shape = (r.shape & !ANALYTIC) as usize;
        let t = match &shapes[shape].kind {
            ShapeKind::Sphere { center, radius } => intersect_sphere(ray, *center, *radius, tmax)?,
            ShapeKind::Disk { to_local, .. } => {
                let o = to_local.transform_point3(ray.o);
                let d = to_local.transform_vector3(ray.d);
                let t = -o.z / d.z;
                let p = o + d * t;
                (t > 0.0 && t < tmax && p.x * p.x + p.y * p.y <= 1.0).then_some(t)?
            }
            ShapeKind::Mesh(_) => unreachable!("meshes are not analytic"),
        };
        Some(Hit { t, shape: shape as u32, prim: 0, b: Vec2::ZERO, slot })
    }

    /// The surface interaction of `hit` (position, normals, shading frame).
    #[must_use]
    pub fn interaction(&self, shapes: &[Shape], ray: &Ray, hit: &Hit) -> SurfaceInteraction {
        let shape = &shapes[hit.shape as usize];
        let (p, ng, ns) = match &shape.kind {
            ShapeKind::Mesh(m) => {
                let i = hit.prim as usize;
                let [p0, p1, p2] = self.tris[hit.slot as usize];
                let (b1, b2) = (hit.b.x, hit.b.y);
                let b0 = 1.0 - b1 - b2;
                let p = p0 * b0 + p1 * b1 + p2 * b2;
                let ng = self.normals[hit.slot as usize];
                let ns = if m.normals.is_empty() {
                    ng
                } else {
                    let [n0, n1, n2] = m.indices[i].map(|k| m.normals[k as usize]);
                    (n0 * b0 + n1 * b1 + n2 * b2).try_normalize().unwrap_or(ng)
                };
                (p, ng, ns)
            }
            ShapeKind::Sphere { center, radius } => {
                let n = (ray.at(hit.t) - *center).normalize_or_zero();
                // Re-project onto the sphere to cancel the error of o + t d.
                let p = *center + n * *radius;
                (p, n, n)
            }
            ShapeKind::Disk { normal, .. } => (ray.at(hit.t), *normal, *normal),
        };
        let flip = if shape.flip_normals { -1.0 } else { 1.0 };
        SurfaceInteraction {
            p,
            t: hit.t,
            ng: ng * flip,
            frame: Frame::from_normal(ns * flip),
            wo: -ray.d,
            shape: hit.shape,
        }
    }
}

/// Ray/sphere intersection in double precision with the stable quadratic
/// (Haines et al., Ray Tracing Gems ch. 7): the nearest root in (0, tmax).
fn intersect_sphere(ray: &Ray, center: Vec3, radius: f32, tmax: f32) -> Option<f32> {
    let o = (ray.o - center).as_dvec3();
    let d = ray.d.as_dvec3();
    let r = f64::from(radius);
    let b = o.dot(d);
    let c = o.length_squared() - r * r;
    // Discriminant as r² − |o − (o·d) d|², which keeps precision far from the sphere.
    let disc = r * r - (o - d * b).length_squared();
    if disc < 0.0 {
        return None;
    }
    let q = -b - b.signum() * disc.sqrt();
    let (t0, t1) = if q == 0.0 { (0.0, 0.0) } else { (c / q, q) };
    let (near, far) = if t0 <= t1 { (t0, t1) } else { (t1, t0) };
    let tmax = f64::from(tmax);
    let t = if near > 0.0 { near } else { far };
    (t > 0.0 && t < tmax).then_some(t as f32)
}
