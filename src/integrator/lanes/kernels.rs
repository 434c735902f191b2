//! The kernels of [`super::super::Lanes::run`]: each line is the scalar code's arithmetic on
//! 16 lanes, in the same order, so that every lane's result is bitwise that of the scalar
//! functions named in the comments. This file is compiled once per backend of
//! [`crate::simd`] (see `mod.rs`); every function is `#[inline(always)]` and no closure wraps
//! a SIMD operation (a closure would not inherit the target features), so that all of it is
//! compiled into its backend's `#[target_feature]` entry point.

use super::super::{Chunk, SmallLight, V3, W};
use super::simd::{F, I, M, Pcg, select};
use crate::geometry::RAY_EPSILON;
use crate::math::warp::{COS_QUARTER, SIN_QUARTER};
use crate::math::{INV_PI, PI};

/// 16 vectors or colours.
#[derive(Clone, Copy)]
pub(super) struct V {
    pub(super) x: F,
    pub(super) y: F,
    pub(super) z: F,
}

impl V {
    #[inline(always)]
    fn load(v: &V3) -> V {
        V { x: F::load(&v.x), y: F::load(&v.y), z: F::load(&v.z) }
    }
    #[inline(always)]
    pub(super) fn store(self, v: &mut V3) {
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
    let (x, y, z) = (p.x.abs(), p.y.abs(), p.z.abs());
    let xy = select(x.gt(y), x, y);
    let scale = F::splat(RAY_EPSILON) * (F::splat(1.0) + select(xy.gt(z), xy, z));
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
    let sign = F::splat(1.0).copysign(n.z);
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
    let back = M::from_bits(c.two_sided) & !(wo_l.z.ge(F::splat(0.0)));
    let albedo = V::select(back, V::load(&c.back), V::load(&c.front));
    Point { p, ng, frame, wo_l, back, albedo }
}

/// Arrival, next-event estimation and BSDF sampling of every lane of every chunk (the
/// first `n` lanes hold arrivals).
///
/// # Safety
/// The first `n` lanes' slots index `triangles` (`Accel::triangle_floats`), whose lengths
/// are at most `i32::MAX`.
#[inline(always)]
pub(super) unsafe fn run(chunks: &mut [Chunk], n: usize, pmf: f32, triangles: (&[f32], &[f32])) {
    for (i, c) in chunks.iter_mut().enumerate() {
        let active = n.saturating_sub(i * W).min(W);
        let live = M::from_bits(if active == W { u16::MAX } else { (1u16 << active) - 1 });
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
    let slot = I::load(&c.slot);
    // Slot s: packet s / 4, lane s % 4, 36 floats per packet.
    let packet = slot.shr::<2>() * I::splat(36) + (slot & I::splat(3));
    let three = slot * I::splat(3);
    // SAFETY: as the caller promises; only the live lanes are read.
    let (vertex, ng) = unsafe {
        (
            [
                gather_v3(vertices, 0, 4, packet, live),
                gather_v3(vertices, 12, 4, packet, live),
                gather_v3(vertices, 24, 4, packet, live),
            ],
            gather_v3(normals, 0, 1, three, live),
        )
    };
    (vertex, ng)
}

/// The vector at `floats[index + offset + stride · a]` (a = 0, 1, 2) in the `live` lanes,
/// zeros elsewhere.
///
/// # Safety
/// Those floats exist in the live lanes.
#[inline(always)]
unsafe fn gather_v3(floats: &[f32], offset: usize, stride: usize, index: I, live: M) -> V {
    let base = floats.as_ptr().wrapping_add(offset);
    // SAFETY: as the caller promises.
    unsafe {
        V {
            x: F::gather(base, index, live, F::splat(0.0)),
            y: F::gather(base.wrapping_add(stride), index, live, F::splat(0.0)),
            z: F::gather(base.wrapping_add(2 * stride), index, live, F::splat(0.0)),
        }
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
    let [n0, n1, n2] = [V::load(&c.normals[0]), V::load(&c.normals[1]), V::load(&c.normals[2])];
    let ns = V::select(
        M::from_bits(c.smooth),
        normalize_or(n0.scale(one - b1 - b2).add(n1.scale(b1)).add(n2.scale(b2)), ng),
        ng,
    );
    let sign = F::load(&c.sign);
    let (ng, [s, t, n]) = (ng.scale(sign), frame_from_normal(ns.scale(sign)));
    let wo = V::load(&c.d).neg();
    // pdf_li from the previous bounce's point: d² / (|cos θ_l| A).
    let to = p.sub(V::load(&c.prev_p));
    let d2 = to.dot(to);
    let cos_l = n.dot(to.neg()).abs() / d2.sqrt();
    let pdf_li = select(cos_l.eq(zero), zero, d2 / (cos_l * F::load(&c.area)));
    let w = select(M::from_bits(c.prev_delta), one, power_heuristic(F::load(&c.prev_pdf), F::splat(pmf) * pdf_li));
    c.emitted = (M::from_bits(c.emits) & n.dot(wo).gt(zero)).bits();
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
    let [p0, p1, p2, tri_n] = [V::load(&c.light[0]), V::load(&c.light[1]), V::load(&c.light[2]), V::load(&c.light[3])];
    let lp = p0.scale(one - b1 - b2).add(p1.scale(b1)).add(p2.scale(b2));
    let [n0, n1, n2] = [V::load(&c.light_normals[0]), V::load(&c.light_normals[1]), V::load(&c.light_normals[2])];
    let smooth_n =
        normalize_or(n0.scale(one - b1 - b2).add(n1.scale(b1)).add(n2.scale(b2)), V { x: zero, y: zero, z: zero });
    let ln = V::select(M::from_bits(c.light_smooth), smooth_n, tri_n).scale(F::load(&c.light_sign));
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
    c.shadow_ok = ok.bits();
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
    let (s1, s2, s3) = (F::splat(SIN_QUARTER[0]), F::splat(SIN_QUARTER[1]), F::splat(SIN_QUARTER[2]));
    let (c1, c2, c3) = (F::splat(COS_QUARTER[0]), F::splat(COS_QUARTER[1]), F::splat(COS_QUARTER[2]));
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
    c.next_ok = ok.bits();
    offset_origin(p, ng, d).store(&mut c.next_o);
    d.store(&mut c.next_d);
    V::load(&c.beta).mul(albedo).store(&mut c.next_beta);
    pdf.store(&mut c.next_pdf);
}

/// What `PathIntegrator::lambertian_bounce` draws and picks, for the lanes of the chunks:
/// the light sample's u (the only light: u_sel = min(u, 1 − ε)), its triangle (the count
/// of CDF entries ≤ u_sel, at most n − 1), its point's u, the unused lobe choice, and the
/// BSDF sample's u.
#[inline(always)]
pub(super) fn draw(chunks: &mut [Chunk], light: &SmallLight) {
    for c in chunks {
        let mut rng = Pcg::load(&c.rng_state, &c.rng_inc);
        let u_sel = rng.next_1d().min(F::splat(1.0 - f32::EPSILON));
        let u_light = [rng.next_1d(), rng.next_1d()];
        let _u_lobe = rng.next_1d();
        let u_bsdf = [rng.next_1d(), rng.next_1d()];
        rng.store_state(&mut c.rng_state);
        let mut index = I::splat(0);
        for &cdf in &light.cdf[..light.n] {
            index = I::select(F::splat(cdf).le(u_sel), index + I::splat(1), index);
        }
        let index = index.min(I::splat(light.n as i32 - 1));
        for v in 0..4 {
            picked(&light.v[3 * v..3 * v + 3], index).store(&mut c.light[v]);
        }
        for v in 0..3 {
            picked(&light.normals[3 * v..3 * v + 3], index).store(&mut c.light_normals[v]);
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

/// Lane k: the vector of column `index[k]` of the three `rows` (x, y, z).
#[inline(always)]
fn picked(rows: &[[f32; W]], index: I) -> V {
    V {
        x: F::permute(F::load(&rows[0]), index),
        y: F::permute(F::load(&rows[1]), index),
        z: F::permute(F::load(&rows[2]), index),
    }
}
