//! The scene's acceleration structure: one BVH over every triangle and analytic shape.

#[cfg(target_arch = "x86_64")]
use super::bvh::EightWide;
use super::bvh::{BoxTest, FourWide, PADDING, prefetch};
use super::pages::HugeArray;
use super::triangle::{Triangle4, WatertightRay, intersect_triangle4};
use super::{Aabb, Bvh, Layout, Ray, Shape, ShapeKind, SurfaceInteraction};
use crate::lane::V3;
use crate::math::{Frame, Mat4, Vec2, Vec3};

/// Marks an analytic primitive in [`PrimRef::shape`].
pub(super) const ANALYTIC: u32 = 1 << 31;

#[derive(Clone, Copy, Debug)]
pub(super) struct PrimRef {
    pub(super) shape: u32,
    pub(super) index: u32,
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

/// Primitives per packet: no leaf of the BVH straddles a multiple of this many slots (unless it
/// is larger), and its triangles are tested four at a time.
pub(super) const PACKET: usize = 4;

/// The primitive of a padding slot (between leaves, see `Bvh::pack_leaves`): none.
const NO_PRIM: PrimRef = PrimRef { shape: u32::MAX, index: 0 };

/// Four consecutive leaf slots: their triangles, their primitives and which of them are
/// analytic, side by side so that the cache lines a leaf test loads hold all it reads.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub(super) struct Block {
    /// Triangle vertices: slot s is lane s % 4 of block s / 4 (lanes of analytic primitives and
    /// padding hold no triangle).
    pub(super) tris: Triangle4,
    /// Primitive by lane (padding lanes hold none).
    pub(super) prims: [PrimRef; PACKET],
    /// The lanes that hold analytic primitives (bit i for lane i).
    pub(super) analytic: u32,
    /// Fills the block to its three cache lines, so that no byte of it is uninitialised.
    padding: [u32; 3],
}

/// Floats per [`Block`] in [`Accel::triangle_floats`].
pub const BLOCK_FLOATS: usize = 48;

impl Block {
    const EMPTY: Block = Block { tris: Triangle4::EMPTY, prims: [NO_PRIM; PACKET], analytic: 0, padding: [0; 3] };
}

/// BVH plus the primitive data it indexes, laid out in leaf order.
#[derive(Clone, Debug, Default)]
pub struct Accel {
    pub(super) bvh: Bvh,
    /// The leaf slots in blocks of [`PACKET`].
    pub(super) blocks: HugeArray<Block>,
    /// Unit geometric normals (p1 − p0) × (p2 − p0) by leaf slot, before `flip_normals`.
    normals: Vec<Vec3>,
}

impl Accel {
    /// Builds the BVH over all primitives of `shapes`, in the layout that suits its size.
    #[must_use]
    pub fn build(shapes: &[Shape]) -> Accel {
        Accel::build_with(shapes, Layout::Auto)
    }

    /// [`Accel::build`] with the BVH in the given layout.
    #[must_use]
    pub fn build_with(shapes: &[Shape], layout: Layout) -> Accel {
        let mut refs = Vec::new();
        let mut bounds = Vec::new();
        for (s, shape) in shapes.iter().enumerate() {
            let tag = if matches!(shape.kind, ShapeKind::Mesh(_)) { 0 } else { ANALYTIC };
            for i in 0..shape.prim_count() {
                refs.push(PrimRef { shape: s as u32 | tag, index: i as u32 });
                bounds.push(shape.prim_bounds(i));
            }
        }
        let mut bvh = Bvh::build_with(&bounds, layout);
        bvh.pack_leaves(PACKET as u32);
        let mut blocks = HugeArray::filled(Block::EMPTY, bvh.prim_order.len() / PACKET);
        let mut normals = vec![Vec3::ZERO; bvh.prim_order.len()];
        for (slot, &i) in bvh.prim_order.iter().enumerate().filter(|(_, i)| **i != PADDING) {
            let (block, lane) = (&mut blocks[slot / PACKET], slot % PACKET);
            let r = refs[i as usize];
            block.prims[lane] = r;
            match &shapes[(r.shape & !ANALYTIC) as usize].kind {
                ShapeKind::Mesh(m) if r.shape & ANALYTIC == 0 => {
                    let [p0, p1, p2] = m.triangle(r.index as usize);
                    block.tris.set(lane, [p0, p1, p2]);
                    normals[slot] = (p1 - p0).cross(p2 - p0).normalize_or_zero();
                }
                _ => block.analytic |= 1 << lane,
            }
        }
        Accel { bvh, blocks, normals }
    }

    /// The primitive in leaf slot `slot`.
    #[inline]
    pub(super) fn prim(&self, slot: usize) -> PrimRef {
        self.blocks[slot / PACKET].prims[slot % PACKET]
    }

    /// Bounds of the whole scene.
    #[must_use]
    pub fn bounds(&self) -> Aabb {
        self.bvh.bounds()
    }

    /// Bytes held by the BVH and its primitive arrays.
    #[must_use]
    pub fn memory_bytes(&self) -> usize {
        self.bvh.memory_bytes() + self.blocks.len() * size_of::<Block>() + self.normals.len() * size_of::<Vec3>()
    }

    /// The closest hit along `ray` within (0, ray.tmax).
    #[must_use]
    pub fn intersect(&self, shapes: &[Shape], ray: &Ray) -> Option<Hit> {
        #[cfg(target_arch = "x86_64")]
        if let Some(eight) = EightWide::new() {
            // SAFETY: an `EightWide` exists only where the CPU has AVX2.
            return unsafe { self.intersect_avx2(shapes, ray, eight) };
        }
        self.intersect_with(shapes, ray, FourWide)
    }

    /// True when anything blocks `ray` within (0, ray.tmax).
    #[must_use]
    pub fn occluded(&self, shapes: &[Shape], ray: &Ray) -> bool {
        #[cfg(target_arch = "x86_64")]
        if let Some(eight) = EightWide::new() {
            // SAFETY: as in `intersect`.
            return unsafe { self.occluded_avx2(shapes, ray, eight) };
        }
        self.occluded_with(shapes, ray, FourWide)
    }

    /// [`Accel::intersect`] compiled for AVX2, so that the traversal and its box test inline.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn intersect_avx2(&self, shapes: &[Shape], ray: &Ray, eight: EightWide) -> Option<Hit> {
        self.intersect_with(shapes, ray, eight)
    }

    /// [`Accel::occluded`] compiled for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn occluded_avx2(&self, shapes: &[Shape], ray: &Ray, eight: EightWide) -> bool {
        self.occluded_with(shapes, ray, eight)
    }

    /// [`Accel::intersect`], the nodes' boxes met by `boxes`.
    #[inline(always)]
    fn intersect_with(&self, shapes: &[Shape], ray: &Ray, boxes: impl BoxTest) -> Option<Hit> {
        let wr = WatertightRay::new(ray);
        let mut best: Option<Hit> = None;
        self.bvh.traverse(
            ray,
            false,
            boxes,
            |first, _| prefetch(&self.blocks[first as usize / PACKET]),
            |first, count, tmax| {
                let h = self.intersect_leaf(shapes, ray, &wr, (first, count), tmax, false)?;
                best = Some(h);
                Some(h.t)
            },
        );
        best
    }

    /// [`Accel::occluded`], the nodes' boxes met by `boxes`.
    #[inline(always)]
    fn occluded_with(&self, shapes: &[Shape], ray: &Ray, boxes: impl BoxTest) -> bool {
        let wr = WatertightRay::new(ray);
        self.bvh
            .traverse(
                ray,
                true,
                boxes,
                |first, _| prefetch(&self.blocks[first as usize / PACKET]),
                |first, count, tmax| self.intersect_leaf(shapes, ray, &wr, (first, count), tmax, true).map(|h| h.t),
            )
            .is_some()
    }

    /// The closest hit below `tmax` in the leaf of slots `first..first + count` (with
    /// `any_hit`, the first one found): its triangles four at a time, then its analytic shapes.
    #[inline]
    fn intersect_leaf(
        &self,
        shapes: &[Shape],
        ray: &Ray,
        wr: &WatertightRay,
        (first, count): (u32, u32),
        mut tmax: f32,
        any_hit: bool,
    ) -> Option<Hit> {
        let mut best = None;
        let (first, end) = (first as usize, (first + count) as usize);
        for k in first / PACKET..end.div_ceil(PACKET) {
            // The lanes of this packet that belong to the leaf.
            let lo = first.saturating_sub(k * PACKET);
            let hi = (end - k * PACKET).min(PACKET);
            let leaf_lanes = (1u32 << hi) - (1 << lo);
            let block = &self.blocks[k];
            let mut h = intersect_triangle4(wr, &block.tris, tmax);
            h.mask &= leaf_lanes;
            if h.mask != 0 {
                // The nearest lane; of equals the lowest, i.e. the first slot, as one at a time.
                let mut lane = h.mask.trailing_zeros() as usize;
                let mut rest = h.mask & (h.mask - 1);
                while rest != 0 {
                    let i = rest.trailing_zeros() as usize;
                    rest &= rest - 1;
                    if h.t[i] < h.t[lane] {
                        lane = i;
                    }
                }
                let slot = k * PACKET + lane;
                let r = block.prims[lane];
                tmax = h.t[lane];
                let b = Vec2::new(h.b1[lane], h.b2[lane]);
                best = Some(Hit { t: tmax, shape: r.shape, prim: r.index, b, slot: slot as u32 });
                if any_hit {
                    return best;
                }
            }
            let mut lanes = block.analytic & leaf_lanes;
            while lanes != 0 {
                let slot = k * PACKET + lanes.trailing_zeros() as usize;
                lanes &= lanes - 1;
                if let Some(h) = self.intersect_analytic(shapes, ray, slot, tmax) {
                    tmax = h.t;
                    best = Some(h);
                    if any_hit {
                        return best;
                    }
                }
            }
        }
        best
    }

    /// The index of the analytic shape in `slot`.
    #[inline]
    pub(super) fn analytic_shape(&self, slot: usize) -> usize {
        (self.prim(slot).shape & !ANALYTIC) as usize
    }

    /// The hit below `tmax` on the analytic shape in `slot`.
    pub(super) fn intersect_analytic(&self, shapes: &[Shape], ray: &Ray, slot: usize, tmax: f32) -> Option<Hit> {
        let shape = self.analytic_shape(slot);
        let t = match &shapes[shape].kind {
            ShapeKind::Sphere { center, radius } => intersect_sphere(ray, *center, *radius, tmax)?,
            ShapeKind::Disk { to_local, .. } => {
                let o = to_local.transform_point3(ray.o);
                let d = to_local.transform_vector3(ray.d);
                let t = -o.z / d.z;
                let p = o + d * t;
                (t > 0.0 && t < tmax && p.x * p.x + p.y * p.y <= 1.0).then_some(t)?
            }
            ShapeKind::Cylinder { to_local, .. } => intersect_cylinder(ray, to_local, tmax)?,
            ShapeKind::Mesh(_) => unreachable!("meshes are not analytic"),
        };
        Some(Hit { t, shape: shape as u32, prim: 0, b: Vec2::ZERO, slot: slot as u32 })
    }

    /// The vertex normals (if the mesh has them) of the triangle of `hit`, as
    /// [`Accel::interaction`] takes them; `None` for analytic shapes.
    #[must_use]
    #[inline]
    pub fn mesh_vertex_normals(&self, shapes: &[Shape], hit: &Hit) -> Option<Option<[Vec3; 3]>> {
        let ShapeKind::Mesh(m) = &shapes[hit.shape as usize].kind else { return None };
        Some((!m.normals.is_empty()).then(|| m.indices[hit.prim as usize].map(|k| m.normals[k as usize])))
    }

    /// The triangles by leaf slot as flat floats, for code that gathers them (the SIMD lanes
    /// of the path tracer): coordinate a of vertex v of slot s is
    /// `vertices[BLOCK_FLOATS (s / 4) + 12 v + 4 a + s % 4]`, and of its unit geometric normal
    /// (before `flip_normals`, as [`Accel::interaction`] takes it) `normals[3 s + a]`.
    #[must_use]
    pub fn triangle_floats(&self) -> (&[f32], &[f32]) {
        // The fields fill the block: no padding byte, inside a field or between or after them.
        const {
            let fields = size_of::<Triangle4>() + size_of::<[PrimRef; PACKET]>() + size_of::<[u32; 4]>();
            assert!(size_of::<Triangle4>() == 36 * 4 && size_of::<PrimRef>() == 2 * 4);
            assert!(fields == size_of::<Block>() && size_of::<Block>() == BLOCK_FLOATS * 4);
            assert!(size_of::<Vec3>() == 3 * 4);
        };
        // SAFETY: `Block` is `repr(C)` of 48 four-byte values with no padding (sizes checked
        // above), each a valid `f32` bit pattern, its triangle first: nine `Vec4`s, each four
        // `f32`s. `Vec3` is `repr(C)` of three `f32`s.
        unsafe {
            (
                std::slice::from_raw_parts(self.blocks.as_ptr().cast::<f32>(), self.blocks.len() * BLOCK_FLOATS),
                std::slice::from_raw_parts(self.normals.as_ptr().cast::<f32>(), self.normals.len() * 3),
            )
        }
    }

    /// The point of a hit on a triangle mesh, as [`Accel::interaction`] finds it.
    #[must_use]
    pub fn mesh_hit_point(&self, hit: &Hit) -> Vec3 {
        let slot = hit.slot as usize;
        let [p0, p1, p2] = self.blocks[slot / PACKET].tris.get(slot % PACKET);
        V3::barycentric([p0, p1, p2].map(V3::from), hit.b.x, hit.b.y).into()
    }

    /// The surface interaction of `hit` (position, normals, shading frame).
    #[must_use]
    pub fn interaction(&self, shapes: &[Shape], ray: &Ray, hit: &Hit) -> SurfaceInteraction {
        let shape = &shapes[hit.shape as usize];
        // ∂p/∂u and ∂p/∂v as Mitsuba 3 defines them for each shape.
        let (p, ng, ns, uv, (dp_du, dp_dv)) = match &shape.kind {
            ShapeKind::Mesh(m) => {
                let i = hit.prim as usize;
                let slot = hit.slot as usize;
                let [p0, p1, p2] = self.blocks[slot / PACKET].tris.get(slot % PACKET);
                let (b1, b2) = (hit.b.x, hit.b.y);
                let p = V3::barycentric([p0, p1, p2].map(V3::from), b1, b2).into();
                let ng = self.normals[hit.slot as usize];
                let ns = if m.normals.is_empty() {
                    ng
                } else {
                    let normals = m.indices[i].map(|k| V3::from(m.normals[k as usize]));
                    V3::barycentric(normals, b1, b2).normalize_or(ng.into()).into()
                };
                let (e1, e2) = (p1 - p0, p2 - p0);
                let (uv, dp) = if m.uvs.is_empty() {
                    (Vec2::new(b1, b2), (e1, e2))
                } else {
                    let [t0, t1, t2] = m.indices[i].map(|k| m.uvs[k as usize]);
                    // Solve [e1 e2] = [∂p/∂u ∂p/∂v] [Δuv₁ Δuv₂] for the partials.
                    let (d1, d2) = (t1 - t0, t2 - t0);
                    let det = d1.x * d2.y - d1.y * d2.x;
                    let dp = if det != 0.0 && det.is_finite() {
                        let inv = 1.0 / det;
                        ((e1 * d2.y - e2 * d1.y) * inv, (e2 * d1.x - e1 * d2.x) * inv)
                    } else {
                        let f = Frame::from_normal(ng);
                        (f.s, f.t)
                    };
                    (m.uv_at(i, b1, b2), dp)
                };
                (p, ng, ns, uv, dp)
            }
            ShapeKind::Sphere { center, radius } => {
                let n = (ray.at(hit.t) - *center).normalize_or_zero();
                // Re-project onto the sphere to cancel the error of o + t d.
                let p = *center + n * *radius;
                let phi = n.y.atan2(n.x);
                let u = phi * (0.5 / std::f32::consts::PI);
                let uv = Vec2::new(u - u.floor(), n.z.clamp(-1.0, 1.0).acos() / std::f32::consts::PI);
                // p = c + r (sin θ cos φ, sin θ sin φ, cos θ), φ = 2π u, θ = π v.
                let tau = 2.0 * std::f32::consts::PI;
                let rd = n.truncate().length();
                let (cos_phi, sin_phi) = if rd > 0.0 { (n.x / rd, n.y / rd) } else { (1.0, 0.0) };
                let dp_du = Vec3::new(-n.y, n.x, 0.0) * (tau * *radius);
                let dp_dv = Vec3::new(n.z * cos_phi, n.z * sin_phi, -rd) * (std::f32::consts::PI * *radius);
                (p, n, n, uv, (dp_du, dp_dv))
            }
            ShapeKind::Disk { normal, to_local, to_world } => {
                let p = ray.at(hit.t);
                let l = to_local.transform_point3(p);
                let u = l.y.atan2(l.x) * (0.5 / std::f32::consts::PI);
                // p = to_world (r cos φ, r sin φ, 0), φ = 2π v.
                let r = l.truncate().length();
                let (cos_phi, sin_phi) = if r > 0.0 { (l.x / r, l.y / r) } else { (1.0, 0.0) };
                let dp_du = to_world.transform_vector3(Vec3::new(cos_phi, sin_phi, 0.0));
                let dp_dv = to_world.transform_vector3(Vec3::new(-l.y, l.x, 0.0) * (2.0 * std::f32::consts::PI));
                (p, *normal, *normal, Vec2::new(r, u - u.floor()), (dp_du, dp_dv))
            }
            ShapeKind::Cylinder { to_world, to_local } => {
                let l = to_local.transform_point3(ray.at(hit.t));
                // Back onto the tube, and outwards in world space (a right circular cylinder:
                // the radial direction maps to the world normal).
                let radial = Vec2::new(l.x, l.y).normalize_or_zero();
                let p = to_world.transform_point3(Vec3::new(radial.x, radial.y, l.z));
                let n = (to_world.transform_vector3(Vec3::X) * radial.x
                    + to_world.transform_vector3(Vec3::Y) * radial.y)
                    .normalize_or_zero();
                let u = radial.y.atan2(radial.x) * (0.5 / std::f32::consts::PI);
                // p = to_world (cos φ, sin φ, z), φ = 2π u.
                let dp_du =
                    to_world.transform_vector3(Vec3::new(-radial.y, radial.x, 0.0) * (2.0 * std::f32::consts::PI));
                let dp_dv = to_world.transform_vector3(Vec3::Z);
                (p, n, n, Vec2::new(u - u.floor(), l.z), (dp_du, dp_dv))
            }
        };
        let flip = if shape.flip_normals { -1.0 } else { 1.0 };
        SurfaceInteraction {
            p,
            t: hit.t,
            ng: ng * flip,
            frame: Frame::from_normal(ns * flip),
            wo: -ray.d,
            shape: hit.shape,
            uv,
            dp_du,
            dp_dv,
        }
    }
}

/// Ray/open-cylinder intersection in the cylinder's local space (x² + y² = 1, 0 ≤ z ≤ 1), in
/// double precision: the nearest root in (0, tmax) whose point lies between the ends. `t` is
/// the same in both spaces, since the ray is mapped without renormalising its direction.
fn intersect_cylinder(ray: &Ray, to_local: &Mat4, tmax: f32) -> Option<f32> {
    let o = to_local.transform_point3(ray.o).as_dvec3();
    let d = to_local.transform_vector3(ray.d).as_dvec3();
    let a = d.x * d.x + d.y * d.y;
    if a == 0.0 {
        return None;
    }
    let b = o.x * d.x + o.y * d.y;
    let c = o.x * o.x + o.y * o.y - 1.0;
    let disc = b * b - a * c;
    if disc < 0.0 {
        return None;
    }
    // Stable roots of a t² + 2 b t + c.
    let q = -b - b.signum() * disc.sqrt();
    let (t0, t1) = if q == 0.0 { (0.0, 0.0) } else { (c / q, q / a) };
    let (near, far) = if t0 <= t1 { (t0, t1) } else { (t1, t0) };
    let tmax = f64::from(tmax);
    [near, far].into_iter().find(|&t| t > 0.0 && t < tmax && (0.0..=1.0).contains(&(o.z + t * d.z))).map(|t| t as f32)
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
