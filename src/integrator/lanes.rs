//! Lambertian bounces of many paths at once. Where a batched path ([`super::path`]) hits a
//! Lambertian triangle, its arrival (the emission seen there, weighted by MIS), its
//! next-event estimation when the light sample falls on an emitting mesh, and its BSDF
//! sample are the same few dozen multiplications, square roots and comparisons for every path:
//! this module runs them over a group's paths in structure-of-arrays form, 16 lanes per AVX-512
//! instruction (where the CPU has it, checked at run time). Each kernel is the arithmetic of
//! the scalar functions named in its comments in the same order, so every lane's result is
//! bitwise that of the one-path loop; only the branches become selects. Where the scene's only
//! light is a small mesh ([`SmallLight`]), the kernels also draw the bounce's random numbers
//! from the paths' generators and pick the light's triangle.

use crate::bsdf::DiffuseSides;
use crate::geometry::{EmitterTriangle, Ray};
use crate::math::{Rgb, Vec2, Vec3};
use crate::sampler::Sampler;

/// Lanes per kernel call: one AVX-512 register of `f32`.
const W: usize = 16;

/// Three components of `W` vectors or colours.
#[derive(Clone, Copy, Default)]
struct V3 {
    x: [f32; W],
    y: [f32; W],
    z: [f32; W],
}

impl V3 {
    #[inline(always)]
    fn get(&self, k: usize) -> Vec3 {
        Vec3::new(self.x[k], self.y[k], self.z[k])
    }
    #[inline(always)]
    fn set(&mut self, k: usize, v: Vec3) {
        (self.x[k], self.y[k], self.z[k]) = (v.x, v.y, v.z);
    }
    #[inline(always)]
    fn rgb(&self, k: usize) -> Rgb {
        Rgb::new(self.x[k], self.y[k], self.z[k])
    }
    #[inline(always)]
    fn set_rgb(&mut self, k: usize, c: Rgb) {
        (self.x[k], self.y[k], self.z[k]) = (c.r, c.g, c.b);
    }
}

/// Sets or clears bit `k` of `mask`.
#[inline(always)]
fn set_bit(mask: &mut u16, k: usize, on: bool) {
    *mask = (*mask & !(1 << k)) | u16::from(on) << k;
}

/// A path's arrival on a Lambertian triangle: what `Accel::interaction` and
/// `PathIntegrator::arrive` read.
#[derive(Clone, Copy, Debug)]
pub(super) struct Arrival {
    /// The ray's direction.
    pub d: Vec3,
    /// The hit's barycentrics of vertices 1 and 2.
    pub b: Vec2,
    /// The triangle's leaf slot in the BVH (the kernels gather its vertices and geometric
    /// normal from `Accel::triangle_floats`), and its vertex normals where the mesh has them.
    pub slot: u32,
    pub normals: Option<[Vec3; 3]>,
    /// −1 where the shape flips its normals, else 1.
    pub sign: f32,
    /// The shape's BSDF.
    pub sides: DiffuseSides,
    /// The radiance and area of the shape's area light, where the path is to see it (not for
    /// camera rays with `hide_emitters`).
    pub emitter: Option<(Rgb, f32)>,
    /// The path: throughput, and its previous bounce's pdf, kind and point.
    pub beta: Rgb,
    pub prev_pdf: f32,
    pub prev_delta: bool,
    pub prev_p: Vec3,
}

/// What a path that goes on from its arrival draws for next-event estimation and BSDF
/// sampling; `light` is the emitting triangle picked (`None`: the light sample is not taken in
/// the lanes).
#[derive(Clone, Copy, Debug)]
pub(super) struct Bounce {
    pub light: Option<(EmitterTriangle, Rgb)>,
    pub u_light: Vec2,
    pub u_bsdf: Vec2,
}

/// What a lane gives: the emission it adds to L (MIS-weighted, times β) if it saw any, the
/// surface point, and, where a [`Bounce`] was set, the shadow ray with what it adds to L when
/// unblocked (if the light sample counts) and the next ray, throughput and pdf (if the BSDF
/// sample does).
#[derive(Clone, Copy, Debug)]
pub(super) struct Outcome {
    pub emitted: Option<Rgb>,
    pub p: Vec3,
    pub shadow: Option<(Ray, Rgb)>,
    pub next: Option<(Ray, Rgb, f32)>,
}

/// A scene's only light when it is an emitting mesh of at most 16 triangles: its triangles
/// as rows of 16 lanes, so that the kernels draw the light sample's random numbers and pick
/// its triangle themselves (`Scene::pick_light`, then `Shape::emitter_triangle`, with the
/// path's PCG32 generator advanced in the lanes).
pub(super) struct SmallLight {
    /// The triangles' CDF, padded with +∞ (never below u).
    cdf: [f32; W],
    /// Triangles.
    n: usize,
    /// Row 3v + a: coordinate a of vertex v (v = 3: the unit normal), per triangle.
    v: [[f32; W]; 12],
    /// Row 3v + a: coordinate a of vertex normal v, per triangle (where `smooth`).
    normals: [[f32; W]; 9],
    smooth: bool,
    sign: f32,
    pdf: f32,
    radiance: Rgb,
}

impl SmallLight {
    /// The light of `scene`, if it is the only one and a small emitting mesh, and the CPU can
    /// advance the generators in the lanes (AVX-512 DQ).
    #[must_use]
    pub(super) fn of(scene: &crate::scene::Scene) -> Option<SmallLight> {
        #[cfg(target_arch = "x86_64")]
        if !is_x86_feature_detected!("avx512dq") {
            return None;
        }
        let [crate::light::Light::Area { shape, radiance }] = scene.lights.as_slice() else { return None };
        let (cdf, tris) = scene.shapes[*shape as usize].emitter_triangles()?;
        if tris.len() > W || cdf.len() != tris.len() {
            return None;
        }
        let mut light = SmallLight {
            cdf: [f32::INFINITY; W],
            n: tris.len(),
            v: [[0.0; W]; 12],
            normals: [[0.0; W]; 9],
            smooth: tris[0].normals.is_some(),
            sign: tris[0].sign,
            pdf: tris[0].pdf,
            radiance: *radiance,
        };
        light.cdf[..cdf.len()].copy_from_slice(&cdf);
        for (k, t) in tris.iter().enumerate() {
            for (v, p) in t.v.iter().enumerate() {
                (light.v[3 * v][k], light.v[3 * v + 1][k], light.v[3 * v + 2][k]) = (p.x, p.y, p.z);
            }
            for (v, n) in t.normals.unwrap_or([Vec3::ZERO; 3]).iter().enumerate() {
                (light.normals[3 * v][k], light.normals[3 * v + 1][k], light.normals[3 * v + 2][k]) = (n.x, n.y, n.z);
            }
        }
        Some(light)
    }
}

/// `W` lanes in structure-of-arrays form; masks hold lane k in bit k.
#[derive(Clone, Copy, Default)]
struct Chunk {
    // Arrival.
    d: V3,
    b: [[f32; W]; 2],
    slot: [u32; W],
    smooth: u16,
    normals: [V3; 3],
    sign: [f32; W],
    front: V3,
    back: V3,
    two_sided: u16,
    emits: u16,
    emitted_radiance: V3,
    area: [f32; W],
    beta: V3,
    prev_pdf: [f32; W],
    prev_delta: u16,
    prev_p: V3,
    // Bounce.
    lit: u16,
    light: [V3; 4],
    light_smooth: u16,
    light_normals: [V3; 3],
    light_sign: [f32; W],
    light_pdf: [f32; W],
    radiance: V3,
    u_light: [[f32; W]; 2],
    u_bsdf: [[f32; W]; 2],
    // The paths' generators, where the kernels draw (with a `SmallLight`).
    rng_state: [u64; W],
    rng_inc: [u64; W],
    // The surface point, from the arrival kernel to the others.
    p: V3,
    ngf: V3,
    s: V3,
    t: V3,
    n: V3,
    wo: V3,
    // Results.
    emitted: u16,
    le: V3,
    shadow_ok: u16,
    shadow_o: V3,
    shadow_d: V3,
    shadow_tmax: [f32; W],
    shadow_l: V3,
    next_ok: u16,
    next_o: V3,
    next_d: V3,
    next_beta: V3,
    next_pdf: [f32; W],
}

/// Up to `N` × 16 lanes, computed together.
pub(super) struct Lanes<const N: usize> {
    chunks: Box<[Chunk; N]>,
}

impl<const N: usize> Default for Lanes<N> {
    fn default() -> Self {
        Lanes { chunks: Box::new([Chunk::default(); N]) }
    }
}

/// True when [`Lanes::run`] can run here: it needs AVX-512, and gathers the triangles of
/// `accel` with 32-bit indices.
#[must_use]
pub(super) fn available(accel: &crate::geometry::Accel) -> bool {
    can_run(accel.triangle_floats())
}

/// See [`available`]; `triangles` are `Accel::triangle_floats`.
fn can_run((vertices, normals): (&[f32], &[f32])) -> bool {
    let indexable = vertices.len().max(normals.len()) <= i32::MAX as usize;
    #[cfg(target_arch = "x86_64")]
    return indexable && is_x86_feature_detected!("avx512f");
    #[cfg(not(target_arch = "x86_64"))]
    false
}

impl<const N: usize> Lanes<N> {
    /// Puts the arrival `a` into lane `j`.
    #[inline]
    pub fn arrive(&mut self, j: usize, a: &Arrival) {
        let (c, k) = (&mut self.chunks[j / W], j % W);
        c.d.set(k, a.d);
        [c.b[0][k], c.b[1][k]] = a.b.to_array();
        c.slot[k] = a.slot;
        set_bit(&mut c.smooth, k, a.normals.is_some());
        // Lanes without vertex normals or emission keep stale values there, which the kernels
        // compute with and then discard (`select` by `smooth` and `emits`).
        if let Some(normals) = a.normals {
            for (normal, v) in c.normals.iter_mut().zip(normals) {
                normal.set(k, v);
            }
        }
        c.sign[k] = a.sign;
        c.front.set_rgb(k, a.sides.front);
        c.back.set_rgb(k, a.sides.back);
        set_bit(&mut c.two_sided, k, a.sides.two_sided);
        set_bit(&mut c.emits, k, a.emitter.is_some());
        if let Some((radiance, area)) = a.emitter {
            c.emitted_radiance.set_rgb(k, radiance);
            c.area[k] = area;
        }
        c.beta.set_rgb(k, a.beta);
        c.prev_pdf[k] = a.prev_pdf;
        set_bit(&mut c.prev_delta, k, a.prev_delta);
        c.prev_p.set(k, a.prev_p);
    }

    /// Puts the bounce `b` into lane `j` (after its arrival).
    #[inline]
    pub fn bounce(&mut self, j: usize, b: &Bounce) {
        let (c, k) = (&mut self.chunks[j / W], j % W);
        set_bit(&mut c.lit, k, b.light.is_some());
        let unlit = EmitterTriangle { v: [Vec3::ZERO; 4], normals: None, sign: 1.0, pdf: 0.0 };
        let (tri, radiance) = b.light.unwrap_or((unlit, Rgb::ZERO));
        for (light, v) in c.light.iter_mut().zip(tri.v) {
            light.set(k, v);
        }
        set_bit(&mut c.light_smooth, k, tri.normals.is_some());
        for (normal, v) in c.light_normals.iter_mut().zip(tri.normals.unwrap_or([Vec3::ZERO; 3])) {
            normal.set(k, v);
        }
        c.light_sign[k] = tri.sign;
        c.light_pdf[k] = tri.pdf;
        c.radiance.set_rgb(k, radiance);
        [c.u_light[0][k], c.u_light[1][k]] = b.u_light.to_array();
        [c.u_bsdf[0][k], c.u_bsdf[1][k]] = b.u_bsdf.to_array();
    }

    /// Puts the generator of lane `j`, from which the kernels draw the bounce's random numbers
    /// when [`Lanes::run`] gets a [`SmallLight`] (instead of a [`Lanes::bounce`]).
    #[inline]
    pub fn sampler(&mut self, j: usize, sampler: &Sampler) {
        let (c, k) = (&mut self.chunks[j / W], j % W);
        (c.rng_state[k], c.rng_inc[k]) = sampler.to_raw();
    }

    /// The generator of lane `j` after [`Lanes::run`] drew from it.
    #[must_use]
    #[inline]
    pub fn sampler_after(&self, j: usize) -> Sampler {
        let (c, k) = (&self.chunks[j / W], j % W);
        Sampler::from_raw((c.rng_state[k], c.rng_inc[k]))
    }

    /// The outcome of lane `j` after [`Lanes::run`]; `shadow` and `next` only mean something
    /// where [`Lanes::bounce`] was called.
    #[must_use]
    #[inline]
    pub fn outcome(&self, j: usize) -> Outcome {
        let (c, k) = (&self.chunks[j / W], j % W);
        let on = |mask: u16| mask >> k & 1 != 0;
        let ray = |o: &V3, d: &V3, tmax| Ray { o: o.get(k), d: d.get(k), tmax };
        Outcome {
            emitted: on(c.emitted).then(|| c.le.rgb(k)),
            p: c.p.get(k),
            shadow: on(c.shadow_ok & c.lit)
                .then(|| (ray(&c.shadow_o, &c.shadow_d, c.shadow_tmax[k]), c.shadow_l.rgb(k))),
            next: on(c.next_ok).then(|| (ray(&c.next_o, &c.next_d, f32::INFINITY), c.next_beta.rgb(k), c.next_pdf[k])),
        }
    }

    /// Computes the first `n` lanes: `pmf` is the probability of picking any one light, and
    /// `triangles` are the scene's `Accel::triangle_floats`. With `small`, the lanes that go
    /// on from their arrival draw their bounces themselves, from the generators given to
    /// [`Lanes::sampler`].
    ///
    /// # Panics
    /// Where the CPU lacks AVX-512, `triangles` cannot be indexed with 32 bits (see
    /// [`available`]), or with `small` where [`SmallLight::of`] would be `None`.
    pub fn run(&mut self, n: usize, pmf: f32, small: Option<&SmallLight>, triangles: (&[f32], &[f32])) {
        assert!(can_run(triangles), "Lanes::run needs AVX-512 and triangles it can index");
        #[cfg(target_arch = "x86_64")]
        {
            let chunks = &mut self.chunks[..n.div_ceil(W)];
            if let Some(light) = small {
                assert!(is_x86_feature_detected!("avx512dq"), "SmallLight needs AVX-512 DQ");
                // SAFETY: the CPU has the features that `avx512::draw` is compiled for.
                unsafe { avx512::draw(chunks, light) };
            }
            // SAFETY: the CPU has the features that `avx512::run` is compiled for; the first
            // `n` lanes hold slots of `triangles`, which 32-bit indices reach.
            unsafe { avx512::run(chunks, n, pmf, triangles) };
        }
    }
}

/// The kernels: each line is the scalar code's arithmetic on 16 lanes, in the same order, so
/// that every lane's result is bitwise that of the scalar functions named in the comments.
#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::{Chunk, SmallLight, V3, W};
    use crate::geometry::RAY_EPSILON;
    use crate::math::warp::{COS_QUARTER, SIN_QUARTER};
    use crate::math::{INV_PI, PI};
    use crate::sampler::PCG_MULT;
    use std::arch::x86_64::*;
    use std::ops::{Add, BitAnd, Div, Mul, Neg, Not, Sub};

    // The wrappers below run AVX-512 instructions: they are only used under `run`, which is
    // compiled for AVX-512 and called only where the CPU has it.

    /// 16 `f32` lanes.
    #[derive(Clone, Copy)]
    struct F(__m512);

    /// 16 lane flags.
    #[derive(Clone, Copy)]
    struct M(__mmask16);

    macro_rules! binary {
        ($trait:ident, $method:ident, $intrinsic:ident) => {
            impl $trait for F {
                type Output = F;
                #[inline(always)]
                fn $method(self, o: F) -> F {
                    // SAFETY: see above.
                    F(unsafe { $intrinsic(self.0, o.0) })
                }
            }
        };
    }
    binary!(Add, add, _mm512_add_ps);
    binary!(Sub, sub, _mm512_sub_ps);
    binary!(Mul, mul, _mm512_mul_ps);
    binary!(Div, div, _mm512_div_ps);

    impl Neg for F {
        type Output = F;
        #[inline(always)]
        fn neg(self) -> F {
            // SAFETY: see above. Flips the sign bit, as scalar negation does.
            F(unsafe {
                _mm512_castsi512_ps(_mm512_xor_si512(_mm512_castps_si512(self.0), _mm512_set1_epi32(i32::MIN)))
            })
        }
    }

    impl BitAnd for M {
        type Output = M;
        #[inline(always)]
        fn bitand(self, o: M) -> M {
            M(self.0 & o.0)
        }
    }

    impl Not for M {
        type Output = M;
        #[inline(always)]
        fn not(self) -> M {
            M(!self.0)
        }
    }

    macro_rules! compare {
        ($method:ident, $predicate:ident) => {
            #[inline(always)]
            fn $method(self, o: F) -> M {
                // SAFETY: see above.
                M(unsafe { _mm512_cmp_ps_mask::<$predicate>(self.0, o.0) })
            }
        };
    }

    impl F {
        #[inline(always)]
        fn splat(x: f32) -> F {
            // SAFETY: see above.
            F(unsafe { _mm512_set1_ps(x) })
        }
        #[inline(always)]
        fn load(a: &[f32; W]) -> F {
            // SAFETY: see above; `a` holds 16 floats.
            F(unsafe { _mm512_loadu_ps(a.as_ptr()) })
        }
        #[inline(always)]
        fn store(self, a: &mut [f32; W]) {
            // SAFETY: see above; `a` holds 16 floats.
            unsafe { _mm512_storeu_ps(a.as_mut_ptr(), self.0) }
        }
        #[inline(always)]
        fn sqrt(self) -> F {
            // SAFETY: see above.
            F(unsafe { _mm512_sqrt_ps(self.0) })
        }
        #[inline(always)]
        fn abs(self) -> F {
            // SAFETY: see above.
            F(unsafe {
                _mm512_castsi512_ps(_mm512_and_si512(_mm512_castps_si512(self.0), _mm512_set1_epi32(i32::MAX)))
            })
        }
        /// `f32::max`: the other operand where one is NaN.
        #[inline(always)]
        fn max_num(self, o: F) -> F {
            // SAFETY: see above. `max_ps` gives `o` where either is NaN; keep `self` where `o` is.
            F(unsafe { _mm512_mask_mov_ps(_mm512_max_ps(self.0, o.0), o.is_nan().0, self.0) })
        }
        compare!(eq, _CMP_EQ_OQ);
        compare!(gt, _CMP_GT_OQ);
        compare!(le, _CMP_LE_OQ);
        compare!(ge, _CMP_GE_OQ);
        compare!(lt, _CMP_LT_OQ);
        #[inline(always)]
        fn is_nan(self) -> M {
            // SAFETY: see above.
            M(unsafe { _mm512_cmp_ps_mask::<_CMP_UNORD_Q>(self.0, self.0) })
        }
        /// `f32::is_finite`: |x| < ∞.
        #[inline(always)]
        fn is_finite(self) -> M {
            self.abs().lt(F::splat(f32::INFINITY))
        }
        /// `f32::is_infinite`: |x| = ∞.
        #[inline(always)]
        fn is_infinite(self) -> M {
            self.abs().eq(F::splat(f32::INFINITY))
        }
    }

    /// `if m { a } else { b }` per lane.
    #[inline(always)]
    fn select(m: M, a: F, b: F) -> F {
        // SAFETY: see above.
        F(unsafe { _mm512_mask_blend_ps(m.0, b.0, a.0) })
    }

    /// 16 vectors or colours.
    #[derive(Clone, Copy)]
    struct V {
        x: F,
        y: F,
        z: F,
    }

    impl V {
        #[inline(always)]
        fn load(v: &V3) -> V {
            V { x: F::load(&v.x), y: F::load(&v.y), z: F::load(&v.z) }
        }
        #[inline(always)]
        fn store(self, v: &mut V3) {
            self.x.store(&mut v.x);
            self.y.store(&mut v.y);
            self.z.store(&mut v.z);
        }
        #[inline(always)]
        fn dot(self, o: V) -> F {
            self.x * o.x + self.y * o.y + self.z * o.z
        }
        #[inline(always)]
        fn scale(self, s: F) -> V {
            V { x: self.x * s, y: self.y * s, z: self.z * s }
        }
        #[inline(always)]
        fn mul(self, o: V) -> V {
            V { x: self.x * o.x, y: self.y * o.y, z: self.z * o.z }
        }
        #[inline(always)]
        fn add(self, o: V) -> V {
            V { x: self.x + o.x, y: self.y + o.y, z: self.z + o.z }
        }
        #[inline(always)]
        fn sub(self, o: V) -> V {
            V { x: self.x - o.x, y: self.y - o.y, z: self.z - o.z }
        }
        #[inline(always)]
        fn neg(self) -> V {
            V { x: -self.x, y: -self.y, z: -self.z }
        }
        #[inline(always)]
        fn select(m: M, a: V, b: V) -> V {
            V { x: select(m, a.x, b.x), y: select(m, a.y, b.y), z: select(m, a.z, b.z) }
        }
        /// `Rgb::is_black`.
        #[inline(always)]
        fn is_black(self) -> M {
            let zero = F::splat(0.0);
            self.x.eq(zero) & self.y.eq(zero) & self.z.eq(zero)
        }
    }

    /// `Frame::to_local`.
    #[inline(always)]
    fn to_local(v: V, frame: &[V; 3]) -> V {
        V { x: v.dot(frame[0]), y: v.dot(frame[1]), z: v.dot(frame[2]) }
    }

    /// `offset_origin`.
    #[inline(always)]
    fn offset_origin(p: V, n: V, d: V) -> V {
        let max = |a: F, b: F| select(a.gt(b), a, b);
        let scale = F::splat(RAY_EPSILON) * (F::splat(1.0) + max(max(p.x.abs(), p.y.abs()), p.z.abs()));
        let offset = n.scale(scale);
        V::select(n.dot(d).ge(F::splat(0.0)), p.add(offset), p.sub(offset))
    }

    /// `power_heuristic`.
    #[inline(always)]
    fn power_heuristic(a: F, b: F) -> F {
        let (a2, b2) = (a * a, b * b);
        let fallback = select(a2.is_infinite(), F::splat(1.0), F::splat(0.0));
        select((a2 + b2).gt(F::splat(0.0)) & a2.is_finite(), a2 / (a2 + b2), fallback)
    }

    /// `Vec3::normalize_or`: v/|v|, or `fallback` where 1/|v| is not a positive number.
    #[inline(always)]
    fn normalize_or(v: V, fallback: V) -> V {
        let rcp = F::splat(1.0) / v.dot(v).sqrt();
        V::select(rcp.is_finite() & rcp.gt(F::splat(0.0)), v.scale(rcp), fallback)
    }

    /// `Frame::from_normal` (Duff et al. 2017).
    #[inline(always)]
    fn frame_from_normal(n: V) -> [V; 3] {
        // SAFETY (copysign(1, n.z)): see above.
        let sign = F(unsafe {
            _mm512_castsi512_ps(_mm512_or_si512(
                _mm512_and_si512(_mm512_castps_si512(n.z.0), _mm512_set1_epi32(i32::MIN)),
                _mm512_castps_si512(_mm512_set1_ps(1.0)),
            ))
        });
        let a = F::splat(-1.0) / (sign + n.z);
        let b = n.x * n.y * a;
        let s = V { x: F::splat(1.0) + sign * n.x * n.x * a, y: sign * b, z: -sign * n.x };
        let t = V { x: b, y: sign + n.y * n.y * a, z: -n.y };
        [s, t, n]
    }

    /// The surface point, its frame and the side of the BSDF that `wo` sees, as the arrival
    /// kernel left them.
    struct Point {
        p: V,
        ng: V,
        frame: [V; 3],
        wo_l: V,
        back: M,
        albedo: V,
    }

    /// The point of the chunk's lanes; `DiffuseSides::side` for `wo`.
    #[inline(always)]
    fn point(c: &Chunk) -> Point {
        let (p, ng, wo) = (V::load(&c.p), V::load(&c.ngf), V::load(&c.wo));
        let frame = [V::load(&c.s), V::load(&c.t), V::load(&c.n)];
        let wo_l = to_local(wo, &frame);
        let back = M(c.two_sided) & !(wo_l.z.ge(F::splat(0.0)));
        let albedo = V::select(back, V::load(&c.back), V::load(&c.front));
        Point { p, ng, frame, wo_l, back, albedo }
    }

    /// One step of 8 PCG32 generators: the XSH-RR output's two halves (the shifted bits and
    /// the rotation, as 32-bit lanes) and the new state (`Sampler::next_u32`).
    #[inline(always)]
    fn pcg(state: &mut __m512i, inc: __m512i) -> (__m256i, __m256i) {
        // SAFETY: see above (the caller has AVX-512 DQ for the 64-bit products).
        unsafe {
            let old = *state;
            *state = _mm512_add_epi64(_mm512_mullo_epi64(old, _mm512_set1_epi64(PCG_MULT as i64)), inc);
            let xorshifted = _mm512_srli_epi64::<27>(_mm512_xor_si512(_mm512_srli_epi64::<18>(old), old));
            (_mm512_cvtepi64_epi32(xorshifted), _mm512_cvtepi64_epi32(_mm512_srli_epi64::<59>(old)))
        }
    }

    /// `Sampler::next_1d` of the 16 generators (two registers of 8).
    #[inline(always)]
    fn next_1d(state: &mut [__m512i; 2], inc: &[__m512i; 2]) -> F {
        let ((x0, r0), (x1, r1)) = (pcg(&mut state[0], inc[0]), pcg(&mut state[1], inc[1]));
        // SAFETY: see above.
        F(unsafe {
            let join = |lo, hi| _mm512_inserti64x4::<1>(_mm512_castsi256_si512(lo), hi);
            let bits = _mm512_rorv_epi32(join(x0, x1), join(r0, r1));
            _mm512_mul_ps(_mm512_cvtepi32_ps(_mm512_srli_epi32::<8>(bits)), _mm512_set1_ps(1.0 / 16_777_216.0))
        })
    }

    /// What `PathIntegrator::lambertian_bounce` draws and picks, for the lanes of the chunks:
    /// the light sample's u (the only light: u_sel = min(u, 1 − ε)), its triangle (the count
    /// of CDF entries ≤ u_sel, at most n − 1), its point's u, the unused lobe choice, and the
    /// BSDF sample's u.
    #[target_feature(enable = "avx512f,avx512dq")]
    pub(super) fn draw(chunks: &mut [Chunk], light: &SmallLight) {
        for c in chunks {
            // SAFETY: 16 u64 each.
            let load = |a: &[u64; W]| unsafe {
                [_mm512_loadu_si512(a.as_ptr().cast()), _mm512_loadu_si512(a.as_ptr().add(8).cast())]
            };
            let (mut state, inc) = (load(&c.rng_state), load(&c.rng_inc));
            let u_sel = F(_mm512_min_ps(next_1d(&mut state, &inc).0, _mm512_set1_ps(1.0 - f32::EPSILON)));
            let u_light = [next_1d(&mut state, &inc), next_1d(&mut state, &inc)];
            let _u_lobe = next_1d(&mut state, &inc);
            let u_bsdf = [next_1d(&mut state, &inc), next_1d(&mut state, &inc)];
            // SAFETY: 16 u64 each.
            unsafe {
                _mm512_storeu_si512(c.rng_state.as_mut_ptr().cast(), state[0]);
                _mm512_storeu_si512(c.rng_state.as_mut_ptr().add(8).cast(), state[1]);
            }
            let mut index = _mm512_setzero_si512();
            for &cdf in &light.cdf[..light.n] {
                let below = _mm512_cmp_ps_mask::<_CMP_LE_OQ>(_mm512_set1_ps(cdf), u_sel.0);
                index = _mm512_mask_add_epi32(index, below, index, _mm512_set1_epi32(1));
            }
            let index = _mm512_min_epi32(index, _mm512_set1_epi32(light.n as i32 - 1));
            let pick = |row: &[f32; W]| F(_mm512_permutexvar_ps(index, F::load(row).0));
            for v in 0..4 {
                let coords = [0, 1, 2].map(|a| pick(&light.v[3 * v + a]));
                V { x: coords[0], y: coords[1], z: coords[2] }.store(&mut c.light[v]);
            }
            for v in 0..3 {
                let coords = [0, 1, 2].map(|a| pick(&light.normals[3 * v + a]));
                V { x: coords[0], y: coords[1], z: coords[2] }.store(&mut c.light_normals[v]);
            }
            c.lit = u16::MAX;
            c.light_smooth = if light.smooth { u16::MAX } else { 0 };
            F::splat(light.sign).store(&mut c.light_sign);
            F::splat(light.pdf).store(&mut c.light_pdf);
            let r = light.radiance;
            V { x: F::splat(r.r), y: F::splat(r.g), z: F::splat(r.b) }.store(&mut c.radiance);
            u_light[0].store(&mut c.u_light[0]);
            u_light[1].store(&mut c.u_light[1]);
            u_bsdf[0].store(&mut c.u_bsdf[0]);
            u_bsdf[1].store(&mut c.u_bsdf[1]);
        }
    }

    /// Arrival, next-event estimation and BSDF sampling of every lane of every chunk (the
    /// first `n` lanes hold arrivals).
    ///
    /// # Safety
    /// The first `n` lanes' slots index `triangles` (`Accel::triangle_floats`), whose lengths
    /// are at most `i32::MAX`.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn run(chunks: &mut [Chunk], n: usize, pmf: f32, triangles: (&[f32], &[f32])) {
        for (i, c) in chunks.iter_mut().enumerate() {
            let active = n.saturating_sub(i * W).min(W);
            let live = M(if active == W { u16::MAX } else { (1u16 << active) - 1 });
            // SAFETY: as the caller promises.
            unsafe { arrive(c, pmf, triangles, live) };
            let at = point(c);
            light(c, &at, pmf);
            bsdf(c, &at);
        }
    }

    /// The triangles' vertices and geometric normals at the slots of the `live` lanes,
    /// gathered from `Accel::triangle_floats` (other lanes get zeros).
    ///
    /// # Safety
    /// As for [`run`].
    #[inline(always)]
    unsafe fn gather_triangles(c: &Chunk, (vertices, normals): (&[f32], &[f32]), live: M) -> ([V; 3], V) {
        // SAFETY: as the caller promises; only the live lanes are read.
        unsafe {
            let slot = _mm512_loadu_si512(c.slot.as_ptr().cast());
            // Slot s: packet s / 4, lane s % 4, 36 floats per packet.
            let packet = _mm512_add_epi32(
                _mm512_mullo_epi32(_mm512_srli_epi32::<2>(slot), _mm512_set1_epi32(36)),
                _mm512_and_si512(slot, _mm512_set1_epi32(3)),
            );
            let gather = |index: __m512i, base: *const f32| {
                F(_mm512_mask_i32gather_ps::<4>(_mm512_setzero_ps(), live.0, index, base))
            };
            let vertex = |v: usize| {
                let at = |a: usize| gather(packet, vertices.as_ptr().add(12 * v + 4 * a));
                V { x: at(0), y: at(1), z: at(2) }
            };
            let three = _mm512_mullo_epi32(slot, _mm512_set1_epi32(3));
            let ng = V {
                x: gather(three, normals.as_ptr()),
                y: gather(three, normals.as_ptr().add(1)),
                z: gather(three, normals.as_ptr().add(2)),
            };
            ([vertex(0), vertex(1), vertex(2)], ng)
        }
    }

    /// `Accel::interaction` on a triangle, then `PathIntegrator::arrive`: the emission
    /// seen, weighted by the power heuristic against light sampling (`Light::pdf_li`).
    ///
    /// # Safety
    /// As for [`run`].
    #[inline(always)]
    unsafe fn arrive(c: &mut Chunk, pmf: f32, triangles: (&[f32], &[f32]), live: M) {
        let (zero, one) = (F::splat(0.0), F::splat(1.0));
        let (b1, b2) = (F::load(&c.b[0]), F::load(&c.b[1]));
        // SAFETY: as the caller promises.
        let ([p0, p1, p2], ng) = unsafe { gather_triangles(c, triangles, live) };
        let p = p0.scale(one - b1 - b2).add(p1.scale(b1)).add(p2.scale(b2));
        // The shading normal: the vertex normals interpolated, where the mesh has them.
        let [n0, n1, n2] = [0, 1, 2].map(|v| V::load(&c.normals[v]));
        let ns =
            V::select(M(c.smooth), normalize_or(n0.scale(one - b1 - b2).add(n1.scale(b1)).add(n2.scale(b2)), ng), ng);
        let sign = F::load(&c.sign);
        let (ng, [s, t, n]) = (ng.scale(sign), frame_from_normal(ns.scale(sign)));
        let wo = V::load(&c.d).neg();
        // pdf_li from the previous bounce's point: d² / (|cos θ_l| A).
        let to = p.sub(V::load(&c.prev_p));
        let d2 = to.dot(to);
        let cos_l = n.dot(to.neg()).abs() / d2.sqrt();
        let pdf_li = select(cos_l.eq(zero), zero, d2 / (cos_l * F::load(&c.area)));
        let w = select(M(c.prev_delta), one, power_heuristic(F::load(&c.prev_pdf), F::splat(pmf) * pdf_li));
        c.emitted = (M(c.emits) & n.dot(wo).gt(zero)).0;
        V::load(&c.beta).mul(V::load(&c.emitted_radiance)).scale(w).store(&mut c.le);
        p.store(&mut c.p);
        ng.store(&mut c.ngf);
        s.store(&mut c.s);
        t.store(&mut c.t);
        n.store(&mut c.n);
        wo.store(&mut c.wo);
    }

    /// `path::light_sample` on an emitting triangle, with the Lambertian side of the BSDF.
    #[inline(always)]
    fn light(c: &mut Chunk, at: &Point, pmf: f32) {
        let (zero, one) = (F::splat(0.0), F::splat(1.0));
        let Point { p, ng, ref frame, wo_l, back, albedo, .. } = *at;
        // EmitterTriangle::sample: b = (1 − √(1 − u₁), u₂ √(1 − u₁)).
        let (u1, u2) = (F::load(&c.u_light[0]), F::load(&c.u_light[1]));
        let root = (one - u1).sqrt();
        let (b1, b2) = (one - root, u2 * root);
        let [p0, p1, p2, tri_n] = [0, 1, 2, 3].map(|v| V::load(&c.light[v]));
        let lp = p0.scale(one - b1 - b2).add(p1.scale(b1)).add(p2.scale(b2));
        let [n0, n1, n2] = [0, 1, 2].map(|v| V::load(&c.light_normals[v]));
        let smooth_n =
            normalize_or(n0.scale(one - b1 - b2).add(n1.scale(b1)).add(n2.scale(b2)), V { x: zero, y: zero, z: zero });
        let ln = V::select(M(c.light_smooth), smooth_n, tri_n).scale(F::load(&c.light_sign));
        // area_li: direction, distance and solid-angle density.
        let to = lp.sub(p);
        let d2 = to.dot(to);
        let distance = d2.sqrt();
        let wi = to.scale(one / distance);
        let cos_l = ln.dot(wi.neg());
        let mut ok = !(cos_l.le(zero)) & !(distance.eq(zero));
        let pdf_light = F::load(&c.light_pdf) * d2 / cos_l;
        // DiffuseSide::eval and ::pdf in the direction wi.
        let wi_l = to_local(wi, frame);
        let (zo, zi) = (select(back, -wo_l.z, wo_l.z), select(back, -wi_l.z, wi_l.z));
        let lit = !(zo.le(zero)) & !(zi.le(zero));
        let f = V::select(lit, albedo.scale(F::splat(INV_PI) * zi), V { x: zero, y: zero, z: zero });
        let bsdf_pdf = select(!(zo.le(zero)) & zi.gt(zero), zi * F::splat(INV_PI), zero);
        // weigh_light_sample.
        let radiance = V::load(&c.radiance);
        ok = ok & !f.is_black() & !(pdf_light.le(zero)) & !radiance.is_black();
        // spawn_ray_to(lp, ln), or spawn_ray(wi) where the distance is infinite.
        let d = lp.sub(p);
        let o = offset_origin(p, ng, d);
        let end = offset_origin(lp, ln, d.neg());
        let span = end.sub(o);
        let dist = span.dot(span).sqrt();
        let finite = distance.is_finite();
        let shadow_o = V::select(finite, o, offset_origin(p, ng, wi));
        let shadow_d = V::select(finite, span.scale(one / dist), wi);
        let tmax = select(finite, dist * F::splat(1.0 - 1e-4), F::splat(f32::INFINITY));
        let p_light = F::splat(pmf) * pdf_light;
        let w = power_heuristic(p_light, bsdf_pdf);
        let l = f.mul(radiance).scale(w / p_light);
        c.shadow_ok = ok.0;
        shadow_o.store(&mut c.shadow_o);
        shadow_d.store(&mut c.shadow_d);
        tmax.store(&mut c.shadow_tmax);
        V::load(&c.beta).mul(l).store(&mut c.shadow_l);
    }

    /// `DiffuseSide::sample` (the concentric map and Malley's method of `warp`), then the ray.
    #[inline(always)]
    fn bsdf(c: &mut Chunk, at: &Point) {
        let (zero, one) = (F::splat(0.0), F::splat(1.0));
        let Point { p, ng, ref frame, wo_l, back, albedo, .. } = *at;
        let front_lit = !(select(back, -wo_l.z, wo_l.z).le(zero));
        // concentric_polar: a = 2u − 1, the wedge |a_x| > |a_y| or the other.
        let two = F::splat(2.0);
        let (ax, ay) = (two * F::load(&c.u_bsdf[0]) - one, two * F::load(&c.u_bsdf[1]) - one);
        let centre = ax.eq(zero) & ay.eq(zero);
        let wedge = ax.abs().gt(ay.abs());
        let (r, other) = (select(wedge, ax, ay), select(wedge, ay, ax));
        // sin_cos_quarter(π/4 · other / r).
        let theta = F::splat(PI / 4.0) * (other / r);
        let ([s1, s2, s3], [c1, c2, c3]) = (SIN_QUARTER.map(F::splat), COS_QUARTER.map(F::splat));
        let x2 = theta * theta;
        let sin = theta + theta * x2 * (s1 + x2 * (s2 + x2 * s3));
        let cos = one - F::splat(0.5) * x2 + x2 * x2 * (c1 + x2 * (c2 + x2 * c3));
        let r = select(centre, zero, r);
        let cos_phi = select(centre, one, select(wedge, cos, sin));
        let sin_phi = select(centre, zero, select(wedge, sin, cos));
        // square_to_cosine_hemisphere and its pdf.
        let z = (one - r * r).max_num(zero).sqrt();
        let pdf = select(z.gt(zero), z * F::splat(INV_PI), zero);
        let ok = front_lit & !(pdf.le(zero));
        let wi = V { x: r * cos_phi, y: r * sin_phi, z: select(back, -z, z) };
        // Frame::to_world and spawn_ray.
        let d = frame[0].scale(wi.x).add(frame[1].scale(wi.y)).add(frame[2].scale(wi.z));
        c.next_ok = ok.0;
        offset_origin(p, ng, d).store(&mut c.next_o);
        d.store(&mut c.next_d);
        V::load(&c.beta).mul(albedo).store(&mut c.next_beta);
        pdf.store(&mut c.next_pdf);
    }
}
