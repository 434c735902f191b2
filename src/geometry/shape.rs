//! Shapes as the scene holds them: triangle meshes and the analytic sphere, disk and
//! cylinder, all in world space, each with its BSDF, optional area light and orientation.
//! Each primitive (a triangle, or a whole analytic shape) is one entry of the scene's BVH.
//! The plugins that make them (`obj`, `ply`, `serialized`, `rectangle`, `cube`, `sphere`,
//! `disk`, `cylinder`, `shapegroup` and `instance`) are in `crate::shape`.
//!
//! ```xml
//! <shape type="obj">
//!     <string name="filename" value="meshes/bunny.obj"/>
//!     <boolean name="face_normals" value="false"/>   <!-- default: smooth normals -->
//!     <boolean name="flip_normals" value="false"/>
//!     <transform name="to_world"> <scale value="2"/> </transform>
//!     <ref id="white"/>                              <!-- or a nested <bsdf> -->
//! </shape>
//! <shape type="shapegroup" id="tree"> <shape type="ply"> ... </shape> </shape>
//! <shape type="instance"> <ref id="tree"/> <transform name="to_world"> <translate x="3"/> </transform> </shape>
//! ```

use super::Aabb;
use crate::lane::{Float, Mask, V3};
use crate::math::{Distribution1D, Mat4, Vec2, Vec3, warp};

/// A triangle mesh in world space.
#[derive(Clone, Debug, Default)]
pub struct TriangleMesh {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Vertex normals (shading normals), empty for flat shading.
    pub normals: Vec<Vec3>,
    /// Vertex texture coordinates, possibly empty.
    pub uvs: Vec<Vec2>,
    /// Triangles as vertex indices; the geometric normal is (p1 − p0) × (p2 − p0).
    pub indices: Vec<[u32; 3]>,
}

impl TriangleMesh {
    /// The three vertex positions of triangle `i`.
    #[must_use]
    #[inline]
    pub fn triangle(&self, i: usize) -> [Vec3; 3] {
        let [a, b, c] = self.indices[i];
        [self.positions[a as usize], self.positions[b as usize], self.positions[c as usize]]
    }

    /// The texture coordinates at barycentrics (`b1`, `b2`) of triangle `i`: its vertices'
    /// interpolated, or (b1, b2) where the mesh has none (as Mitsuba).
    #[must_use]
    #[inline]
    pub fn uv_at(&self, i: usize, b1: f32, b2: f32) -> Vec2 {
        if self.uvs.is_empty() {
            return Vec2::new(b1, b2);
        }
        let [t0, t1, t2] = self.indices[i].map(|k| self.uvs[k as usize]);
        t0 * (1.0 - b1 - b2) + t1 * b1 + t2 * b2
    }

    /// Area of triangle `i`.
    #[must_use]
    pub fn triangle_area(&self, i: usize) -> f32 {
        let [p0, p1, p2] = self.triangle(i);
        0.5 * (p1 - p0).cross(p2 - p0).length()
    }

    /// Applies an affine transform to positions (and its inverse transpose to normals).
    pub fn transform(&mut self, m: &Mat4) {
        for p in &mut self.positions {
            *p = m.transform_point3(*p);
        }
        let nm = m.inverse().transpose();
        for n in &mut self.normals {
            *n = nm.transform_vector3(*n).normalize_or_zero();
        }
        // A mirroring transform flips the winding: restore it so the geometric normal keeps
        // agreeing with the transformed (inverse-transpose) normal.
        if m.determinant() < 0.0 {
            for t in &mut self.indices {
                t.swap(1, 2);
            }
        }
    }

    /// Smooth vertex normals: the angle-weighted mean of the adjacent face normals
    /// (Thürmer & Wüthrich 1998), as Mitsuba 3 computes them for meshes without normals.
    pub fn recompute_vertex_normals(&mut self) {
        let mut normals = vec![Vec3::ZERO; self.positions.len()];
        for t in &self.indices {
            let p = t.map(|i| self.positions[i as usize]);
            let Some(n) = (p[1] - p[0]).cross(p[2] - p[0]).try_normalize() else { continue };
            for k in 0..3 {
                let e1 = (p[(k + 1) % 3] - p[k]).normalize_or_zero();
                let e2 = (p[(k + 2) % 3] - p[k]).normalize_or_zero();
                let angle = e1.dot(e2).clamp(-1.0, 1.0).acos();
                normals[t[k] as usize] += n * angle;
            }
        }
        for n in &mut normals {
            *n = n.normalize_or_zero();
        }
        self.normals = normals;
    }
}

/// The geometry of a shape.
#[derive(Clone, Debug)]
pub enum ShapeKind {
    /// A triangle mesh.
    Mesh(TriangleMesh),
    /// An analytic sphere.
    Sphere {
        /// Centre.
        center: Vec3,
        /// Radius.
        radius: f32,
    },
    /// An analytic disk: the unit disk in local xy (normal +z) mapped by `to_world`.
    Disk {
        /// Local → world.
        to_world: Mat4,
        /// World → local.
        to_local: Mat4,
        /// World-space unit normal.
        normal: Vec3,
    },
    /// An analytic open cylinder: the unit-radius tube along local z from 0 to 1 mapped by
    /// `to_world`, a right circular cylinder (the loader checks it).
    Cylinder {
        /// Local → world.
        to_world: Mat4,
        /// World → local.
        to_local: Mat4,
    },
}

/// A shape with its material, optional area light, and orientation.
#[derive(Clone, Debug)]
pub struct Shape {
    /// Geometry.
    pub kind: ShapeKind,
    /// Index of its BSDF in the scene.
    pub bsdf: u32,
    /// Index of its area light in the scene, if it emits.
    pub light: Option<u32>,
    /// Normals point the other way (`flip_normals`).
    pub flip_normals: bool,
    /// Area distribution over triangles (meshes only).
    area_dist: Option<Distribution1D>,
    /// For an emitting mesh: each triangle's vertices and unit normal side by side, and its
    /// vertex normals where the mesh has them, so that sampling a point needs no index buffer.
    emitter_triangles: Vec<[Vec3; 4]>,
    emitter_normals: Vec<[Vec3; 3]>,
    area: f32,
    inv_area: f32,
}

/// 1 − cos θ for sin² θ = `sin2` (θ ≤ π/2), as sin² θ / (1 + cos θ), exact where θ is small.
#[inline(always)]
fn one_minus_cos<F: Float>(sin2: F) -> F {
    let one = F::splat(1.0);
    sin2 / (one + (one - sin2).max_num(F::splat(0.0)).sqrt())
}

/// The sphere (`center`, `radius`) seen from `p`, in any lanes: whether `p` lies clearly
/// outside it (d² > r² (1 + 10⁻³); false where d² is NaN) and the density per steradian of the
/// cone it subtends there, 1 / (2π (1 − cos θ_max)).
#[inline(always)]
pub(crate) fn cone_density<F: Float>(center: V3<F>, radius: F, p: V3<F>) -> (F::Mask, F) {
    let to = center - p;
    let (d2, r2) = (to.dot(to), radius * radius);
    let outside = d2.gt(r2 * F::splat(1.0 + 1e-3));
    (outside, F::splat(1.0) / (F::splat(2.0 * crate::math::PI) * one_minus_cos(r2 / d2)))
}

/// The point of the sphere (`center`, `radius`) that the direction drawn from (u0, u1)
/// uniformly in its cone at `p` meets first, and its normal, in any lanes
/// ([`Shape::sample_cone`]).
#[inline(always)]
pub(crate) fn cone_point<F: Float>(center: V3<F>, radius: F, p: V3<F>, u0: F, u1: F) -> (V3<F>, V3<F>) {
    let (zero, one) = (F::splat(0.0), F::splat(1.0));
    let to = center - p;
    let dc = to.dot(to).sqrt();
    // 1 − cos θ = u (1 − cos θ_max), and sin² θ = (1 − cos θ)(1 + cos θ): no digits lost
    // where the cone is narrow.
    let ratio = radius / dc;
    let sin2_max = ratio * ratio;
    let t = u0 * one_minus_cos(sin2_max);
    let (sin2, cos) = (t * (F::splat(2.0) - t), one - t);
    // The angle α at the centre between −to and the point the direction θ meets first:
    // cos α = sin² θ / sin θ_max + cos θ √(1 − sin² θ / sin² θ_max).
    let cos_alpha = sin2 / sin2_max.sqrt() + cos * (one - sin2 / sin2_max).max_num(zero).sqrt();
    let sin_alpha = (one - cos_alpha * cos_alpha).max_num(zero).sqrt();
    let (sin_phi, cos_phi) = warp::sin_cos_turns(u1);
    let frame = crate::math::frame::from_normal(V3::new(to.x / dc, to.y / dc, to.z / dc));
    let n = crate::math::frame::to_world(&frame, -V3::new(sin_alpha * cos_phi, sin_alpha * sin_phi, cos_alpha));
    (center + n.scale(radius), n)
}

/// A point sampled on a shape's surface.
#[derive(Clone, Copy, Debug)]
pub struct AreaSample {
    /// Position.
    pub p: Vec3,
    /// Shading normal (the side that emits for an area light).
    pub n: Vec3,
    /// Density per unit area.
    pub pdf: f32,
}

/// One triangle of an emitting mesh, as [`Shape::sample_area`] samples it: vertices and unit
/// normal (or vertex normals), the normal's sign (`flip_normals`) and the density of the whole
/// shape's area.
#[derive(Clone, Copy, Debug)]
pub struct EmitterTriangle {
    /// p0, p1, p2 and the unit normal of (p1 − p0) × (p2 − p0).
    pub v: [Vec3; 4],
    /// The vertex normals, which are interpolated where the mesh has them.
    pub normals: Option<[Vec3; 3]>,
    /// −1 where the shape flips its normals, else 1.
    pub sign: f32,
    /// 1 / the shape's area.
    pub pdf: f32,
}

impl EmitterTriangle {
    /// A point uniform in the triangle.
    #[must_use]
    #[inline(always)]
    pub fn sample(&self, u: Vec2) -> AreaSample {
        let v = self.v.map(V3::from);
        let (smooth, normals) = match self.normals {
            Some(n) => (true, n.map(V3::from)),
            None => (false, [V3::zero(); 3]),
        };
        let (p, n) = triangle_point(v, (smooth, normals), self.sign, u.x, u.y);
        AreaSample { p: p.into(), n: n.into(), pdf: self.pdf }
    }
}

/// [`EmitterTriangle::sample`] of the triangles of any lanes: the point and normal at
/// (u0, u1) on the triangle of vertices and unit normal `v`, the normal interpolated from
/// `normals` where `smooth`, times `sign`.
#[inline(always)]
pub(crate) fn triangle_point<F: Float>(
    [p0, p1, p2, n]: [V3<F>; 4],
    (smooth, normals): (F::Mask, [V3<F>; 3]),
    sign: F,
    u0: F,
    u1: F,
) -> (V3<F>, V3<F>) {
    let (b1, b2) = warp::uniform_triangle(u0, u1);
    let n =
        if smooth.any() { V3::select(smooth, V3::barycentric(normals, b1, b2).normalize_or(V3::zero()), n) } else { n };
    (V3::barycentric([p0, p1, p2], b1, b2), n.scale(sign))
}

impl Shape {
    /// A shape; computes its area and, for meshes, the triangle area distribution.
    #[must_use]
    pub fn new(kind: ShapeKind, bsdf: u32, light: Option<u32>, flip_normals: bool) -> Shape {
        let (area, area_dist) = match &kind {
            ShapeKind::Mesh(m) => {
                let areas: Vec<f32> = (0..m.indices.len()).map(|i| m.triangle_area(i)).collect();
                let total = areas.iter().map(|&a| f64::from(a)).sum::<f64>() as f32;
                (total, Distribution1D::new(areas))
            }
            ShapeKind::Sphere { radius, .. } => (4.0 * crate::math::PI * radius * radius, None),
            ShapeKind::Disk { to_world, .. } => {
                let (ex, ey) = (to_world.transform_vector3(Vec3::X), to_world.transform_vector3(Vec3::Y));
                (crate::math::PI * ex.cross(ey).length(), None)
            }
            // 2π r L.
            ShapeKind::Cylinder { to_world, .. } => (
                2.0 * crate::math::PI
                    * to_world.transform_vector3(Vec3::X).length()
                    * to_world.transform_vector3(Vec3::Z).length(),
                None,
            ),
        };
        let (emitter_triangles, emitter_normals) = match &kind {
            ShapeKind::Mesh(m) if light.is_some() => (
                (0..m.indices.len())
                    .map(|i| {
                        let [p0, p1, p2] = m.triangle(i);
                        [p0, p1, p2, (p1 - p0).cross(p2 - p0).normalize_or_zero()]
                    })
                    .collect(),
                if m.normals.is_empty() {
                    Vec::new()
                } else {
                    m.indices.iter().map(|t| t.map(|k| m.normals[k as usize])).collect()
                },
            ),
            _ => (Vec::new(), Vec::new()),
        };
        let inv_area = 1.0 / area;
        Shape { kind, bsdf, light, flip_normals, area_dist, emitter_triangles, emitter_normals, area, inv_area }
    }

    /// Surface area.
    #[must_use]
    pub fn area(&self) -> f32 {
        self.area
    }

    /// Number of BVH primitives.
    #[must_use]
    pub fn prim_count(&self) -> usize {
        match &self.kind {
            ShapeKind::Mesh(m) => m.indices.len(),
            _ => 1,
        }
    }

    /// Bounds of primitive `i`.
    #[must_use]
    pub fn prim_bounds(&self, i: usize) -> Aabb {
        match &self.kind {
            ShapeKind::Mesh(m) => {
                let [a, b, c] = m.triangle(i);
                Aabb::from_point(a).with_point(b).with_point(c)
            }
            ShapeKind::Sphere { center, radius } => {
                Aabb { min: *center - Vec3::splat(*radius), max: *center + Vec3::splat(*radius) }
            }
            ShapeKind::Disk { to_world, .. } => {
                let (ex, ey) = (to_world.transform_vector3(Vec3::X), to_world.transform_vector3(Vec3::Y));
                let half = Vec3::new(ex.x.hypot(ey.x), ex.y.hypot(ey.y), ex.z.hypot(ey.z));
                let c = to_world.transform_point3(Vec3::ZERO);
                Aabb { min: c - half, max: c + half }
            }
            ShapeKind::Cylinder { to_world, .. } => {
                // The circles at both ends, each bounded as a disk.
                let (ex, ey) = (to_world.transform_vector3(Vec3::X), to_world.transform_vector3(Vec3::Y));
                let half = Vec3::new(ex.x.hypot(ey.x), ex.y.hypot(ey.y), ex.z.hypot(ey.z));
                let (c0, c1) = (to_world.transform_point3(Vec3::ZERO), to_world.transform_point3(Vec3::Z));
                Aabb { min: c0.min(c1) - half, max: c0.max(c1) + half }
            }
        }
    }

    /// Samples a point uniformly by area: `u_sel` picks the triangle, `u` the point in it.
    #[must_use]
    pub fn sample_area(&self, u_sel: f32, u: Vec2) -> AreaSample {
        let pdf = self.inv_area;
        let flip = if self.flip_normals { -1.0 } else { 1.0 };
        let (p, n) = match &self.kind {
            ShapeKind::Mesh(_) if let Some(tri) = self.emitter_triangle(u_sel) => return tri.sample(u),
            ShapeKind::Mesh(m) => {
                let i = self.area_dist.as_ref().map_or(0, |d| d.sample(u_sel));
                let [p0, p1, p2] = m.triangle(i);
                let b = warp::square_to_uniform_triangle(u);
                let p = p0 * (1.0 - b.x - b.y) + p1 * b.x + p2 * b.y;
                let n = if m.normals.is_empty() {
                    (p1 - p0).cross(p2 - p0).normalize_or_zero()
                } else {
                    let [a, bi, c] = m.indices[i].map(|k| m.normals[k as usize]);
                    (a * (1.0 - b.x - b.y) + bi * b.x + c * b.y).normalize_or_zero()
                };
                (p, n)
            }
            ShapeKind::Sphere { center, radius } => {
                let n = warp::square_to_uniform_sphere(u);
                (*center + n * *radius, n)
            }
            ShapeKind::Disk { to_world, normal, .. } => {
                let d = warp::square_to_uniform_disk_concentric(u);
                (to_world.transform_point3(Vec3::new(d.x, d.y, 0.0)), *normal)
            }
            ShapeKind::Cylinder { to_world, .. } => {
                // Uniform in (φ, z): the area element r dφ dz is constant.
                let (s, c) = (2.0 * crate::math::PI * u.x).sin_cos();
                let p = to_world.transform_point3(Vec3::new(c, s, u.y));
                let n = (to_world.transform_vector3(Vec3::X) * c + to_world.transform_vector3(Vec3::Y) * s)
                    .normalize_or_zero();
                (p, n)
            }
        };
        AreaSample { p, n: n * flip, pdf }
    }

    /// For a sphere seen from `p` outside it: a point of the cap that `p` sees, drawn uniformly
    /// over the cone of directions the sphere subtends at `p` (as pbrt-v4's sphere does), with
    /// its normal and its density per steradian 1 / (2π (1 − cos θ_max)) ([`Shape::cone_pdf`]);
    /// `None` for other shapes, spheres with flipped normals and points inside or on the sphere.
    #[must_use]
    pub fn sample_cone(&self, p: Vec3, u: Vec2) -> Option<(Vec3, Vec3, f32)> {
        let ShapeKind::Sphere { center, radius } = self.kind else { return None };
        let pdf = self.cone_pdf(p)?;
        let (p_light, n) = cone_point(center.into(), radius, p.into(), u.x, u.y);
        Some((p_light.into(), n.into(), pdf))
    }

    /// The density per steradian of [`Shape::sample_cone`] at `p`, 1 / (2π (1 − cos θ_max)),
    /// for a sphere whose normals face outwards and `p` clearly outside it: farther from the
    /// centre than r (1 + 5·10⁻⁴), so that points on the sphere itself, which rounding puts on
    /// either side, are never taken for outside ones. (A sphere with flipped normals emits only
    /// inwards, where the cone does not apply.)
    #[must_use]
    pub fn cone_pdf(&self, p: Vec3) -> Option<f32> {
        let ShapeKind::Sphere { center, radius } = self.kind else { return None };
        let (outside, pdf) = cone_density(center.into(), radius, p.into());
        (outside && !self.flip_normals).then_some(pdf)
    }

    /// An emitting mesh's triangles, as [`Shape::emitter_triangle`] chooses among them: each
    /// one for the `u_sel` below its CDF entry (`None` for other shapes).
    #[must_use]
    pub fn emitter_triangles(&self) -> Option<(Vec<f32>, Vec<EmitterTriangle>)> {
        if self.emitter_triangles.is_empty() {
            return None;
        }
        let cdf = self.area_dist.as_ref().map_or_else(|| vec![1.0], |d| d.cdf().to_vec());
        Some((cdf, (0..self.emitter_triangles.len()).map(|i| self.emitter(i)).collect()))
    }

    /// The triangle that [`Shape::sample_area`] picks with `u_sel` on an emitting mesh
    /// (`None` for other shapes).
    #[must_use]
    #[inline]
    pub fn emitter_triangle(&self, u_sel: f32) -> Option<EmitterTriangle> {
        if self.emitter_triangles.is_empty() {
            return None;
        }
        Some(self.emitter(self.area_dist.as_ref().map_or(0, |d| d.sample(u_sel))))
    }

    /// Triangle `i` of an emitting mesh.
    #[inline]
    fn emitter(&self, i: usize) -> EmitterTriangle {
        let sign = if self.flip_normals { -1.0 } else { 1.0 };
        let normals = self.emitter_normals.get(i).copied();
        EmitterTriangle { v: self.emitter_triangles[i], normals, sign, pdf: self.inv_area }
    }
}
