//! The kernels of [`super::super::Lanes::run`]: each line is the scalar code's arithmetic on
//! 16 lanes, in the same order, so that every lane's result is bitwise that of the scalar
//! functions named in the comments. This file is compiled once per backend of
//! [`crate::simd`] (see `mod.rs`); every function is `#[inline(always)]` and no closure wraps
//! a SIMD operation (a closure would not inherit the target features), so that all of it is
//! compiled into its backend's `#[target_feature]` entry point.

use super::super::{Chunk, SmallLight, W};
use super::simd::vector::{
    V, bin, cosine_hemisphere_pdf, frame_from_normal, gather_triangles, normalize_or, offset_origin, picked,
    square_to_cosine_hemisphere, to_local, to_world,
};
use super::simd::{F, I, M, Pcg, select};
use crate::math::INV_PI;

/// `power_heuristic`.
#[inline(always)]
fn power_heuristic(a: F, b: F) -> F {
    let (a2, b2) = (a * a, b * b);
    let fallback = select(a2.is_infinite(), F::splat(1.0), F::splat(0.0));
    select((a2 + b2).gt(F::splat(0.0)) & a2.is_finite(), a2 / (a2 + b2), fallback)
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
    let (vertex, ng) = unsafe { gather_triangles(I::load(&c.slot), triangles, live) };
    let p = V::barycentric(vertex, b1, b2);
    // The shading normal: the vertex normals interpolated, where the mesh has them.
    let [n0, n1, n2] = [V::load(&c.normals[0]), V::load(&c.normals[1]), V::load(&c.normals[2])];
    let ns = V::select(M::from_bits(c.smooth), normalize_or(V::barycentric([n0, n1, n2], b1, b2), ng), ng);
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
    let lp = V::barycentric([p0, p1, p2], b1, b2);
    let [n0, n1, n2] = [V::load(&c.light_normals[0]), V::load(&c.light_normals[1]), V::load(&c.light_normals[2])];
    let smooth_n = normalize_or(V::barycentric([n0, n1, n2], b1, b2), V::zero());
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
    let f = V::select(lit, albedo.scale(F::splat(INV_PI) * zi), V::zero());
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
    let zero = F::splat(0.0);
    let Point { p, ng, ref frame, wo_l, back, albedo, .. } = *at;
    let front_lit = !(select(back, -wo_l.z, wo_l.z).le(zero));
    let wi = square_to_cosine_hemisphere(F::load(&c.u_bsdf[0]), F::load(&c.u_bsdf[1]));
    let pdf = cosine_hemisphere_pdf(wi.z);
    let ok = front_lit & !(pdf.le(zero));
    let wi = V { z: select(back, -wi.z, wi.z), ..wi };
    // Frame::to_world and spawn_ray.
    let d = to_world(wi, frame);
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
        let index = bin(&light.cdf[..light.n], u_sel);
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
