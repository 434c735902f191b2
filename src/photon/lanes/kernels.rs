//! The kernel of [`super::super::PhotonLanes::run`]: each line is the scalar code's arithmetic
//! on 16 lanes, in the same order, so that every lane's result is bitwise that of the scalar
//! functions named in the comments. This file is compiled once per backend of
//! [`crate::simd`] (see `mod.rs`); every function is `#[inline(always)]` and no closure wraps
//! a SIMD operation (a closure would not inherit the target features).

use super::super::{Emitted, PhotonLanes, W};
use super::simd::vector::{
    V, bin, cosine_hemisphere_pdf, frame_from_normal, gather_triangles, normalize_or, offset_origin, picked,
    sampler_new, square_to_cosine_hemisphere, to_local, to_world,
};
use super::simd::{F, I, M, Pcg, U64, select};
use crate::light::SmallLight;
use crate::photon::record::OctBits;

/// `Accel::interaction` on a flat triangle, then `trace::bounce` with a Lambertian BSDF
/// (`DiffuseSides`), for the first `n` lanes of `c`.
///
/// # Safety
/// The first `n` lanes' slots index `triangles` (`Accel::triangle_floats`), whose lengths
/// are at most `i32::MAX`.
#[inline(always)]
pub(super) unsafe fn bounce(c: &mut PhotonLanes, n: usize, global: bool, triangles: (&[f32], &[f32])) {
    let zero = F::splat(0.0);
    let live = M::from_bits(if n >= W { u16::MAX } else { (1u16 << n) - 1 });
    // The surface point; the flat triangle's shading frame is that of its geometric normal.
    // SAFETY: as the caller promises.
    let (vertex, ng) = unsafe { gather_triangles(I::load(&c.slot), triangles, live) };
    let p = V::barycentric(vertex, F::load(&c.b[0]), F::load(&c.b[1]));
    let ng = ng.scale(F::load(&c.sign));
    let frame = frame_from_normal(ng);
    let wo = V::load(&c.d).neg();
    // Every Lambertian side is smooth: the photon is stored (`Photon::new`), with the
    // surface's `facing_normal`.
    let nf = V::select(ng.dot(wo).ge(zero), ng, ng.neg());
    p.store(&mut c.p);
    rgbe_encode(V::load(&c.flux)).store(&mut c.flux_code);
    oct_encode::<u16, 16>(wo).store(&mut c.wi_code);
    oct_encode::<u8, 8>(nf).store(&mut c.n_code);
    c.stored = live.bits() & if global { u16::MAX } else { c.caustic };
    if !global {
        c.live = 0;
        return;
    }
    // Bsdf::sample draws the lobe's u (a Lambertian lobe needs none), then DiffuseSide::sample.
    let mut rng = Pcg::load(&c.rng_state, &c.rng_inc);
    let _u_lobe = rng.next_1d();
    let (u0, u1) = (rng.next_1d(), rng.next_1d());
    let wo_l = to_local(wo, &frame);
    let back = M::from_bits(c.two_sided) & !(wo_l.z.ge(zero));
    let albedo = V::select(back, V::load(&c.back), V::load(&c.front));
    let front_lit = !(select(back, -wo_l.z, wo_l.z).le(zero));
    let wi = square_to_cosine_hemisphere(u0, u1);
    let mut ok = live & M::from_bits(c.sample) & front_lit & !(cosine_hemisphere_pdf(wi.z).le(zero));
    let wi = to_world(V { z: select(back, -wi.z, wi.z), ..wi }, &frame);
    // Russian roulette: q = min(1, max F′ / max F), F ← F′/q.
    let flux = V::load(&c.flux);
    let f_new = flux.mul(albedo);
    let (m_old, m_new) = (flux.max_component(), f_new.max_component());
    ok = ok & !(m_new.le(zero)) & m_new.is_finite();
    let roulette = ok & M::from_bits(c.roulette);
    let mut drawn = [0u64; W];
    rng.store_state(&mut drawn);
    let u = rng.next_1d();
    let mut rolled = [0u64; W];
    rng.store_state(&mut rolled);
    let q = (m_new / m_old).min(F::splat(1.0));
    ok = ok & !(roulette & u.ge(q));
    V::select(roulette, f_new.scale(F::splat(1.0) / q), f_new).store(&mut c.next_flux);
    // The generators advanced by the roulette's draw only where it was drawn.
    let rolls = roulette.bits();
    for (k, state) in c.rng_state.iter_mut().enumerate() {
        *state = if rolls >> k & 1 != 0 { rolled[k] } else { drawn[k] };
    }
    // SurfaceInteraction::spawn_ray.
    offset_origin(p, ng, wi).store(&mut c.next_o);
    wi.store(&mut c.next_d);
    c.live = ok.bits();
}

/// `trace::emit` of the photons `first..first + 16` (generators `Sampler::new(seed, stream,
/// i)`) from the scene's only light, the small emitting mesh `light`, whose bin in the light
/// distribution is [0, `width`), `width` > 0: their first segments and generators.
#[inline(always)]
pub(super) fn emit(out: &mut Emitted, light: &SmallLight, (seed, stream, first): (u64, u64, u64), width: f32) {
    let one = F::splat(1.0);
    let index = U64::splat(first).add(U64::from_u32(I::iota()));
    let (state, inc) = sampler_new(seed, U64::splat(stream), index);
    state.store(&mut out.rng_state);
    inc.store(&mut out.rng_inc);
    let mut rng = Pcg::load(&out.rng_state, &out.rng_inc);
    // Distribution1D::sample_reuse: u rescaled within the light's bin, clamped to [0, 1 − ε]
    // (its u − 0 is u).
    let u = rng.next_1d() / F::splat(width);
    let (low, high) = (F::splat(0.0), F::splat(1.0 - f32::EPSILON));
    let u_sel = select(u.lt(low), low, select(u.gt(high), high, u));
    let (u_pos, u_dir) = ([rng.next_1d(), rng.next_1d()], [rng.next_1d(), rng.next_1d()]);
    rng.store_state(&mut out.rng_state);
    // Shape::emitter_triangle, then EmitterTriangle::sample: b = (1 − √(1 − u₁), u₂ √(1 − u₁)).
    let tri = bin(&light.cdf[..light.n], u_sel);
    let root = (one - u_pos[0]).sqrt();
    let (b1, b2) = (one - root, u_pos[1] * root);
    let vertex = [picked(&light.v[0..3], tri), picked(&light.v[3..6], tri), picked(&light.v[6..9], tri)];
    let p = V::barycentric(vertex, b1, b2);
    let n = if light.smooth {
        let rows = &light.normals;
        let normals = [picked(&rows[0..3], tri), picked(&rows[3..6], tri), picked(&rows[6..9], tri)];
        normalize_or(V::barycentric(normals, b1, b2), V::zero())
    } else {
        picked(&light.v[9..12], tri)
    };
    let n = n.scale(F::splat(light.sign));
    // Light::sample_emission: a cosine-weighted direction about n; emit: the offset origin.
    let d = to_world(square_to_cosine_hemisphere(u_dir[0], u_dir[1]), &frame_from_normal(n));
    offset_origin(p, n, d).store(&mut out.o);
    d.store(&mut out.d);
}

/// `x` where it is positive and finite, else 0 (`rgbe_encode`'s `clean`).
#[inline(always)]
fn clean(x: F) -> F {
    select(x.gt(F::splat(0.0)) & x.lt(F::splat(f32::INFINITY)), x, F::splat(0.0))
}

/// `(x * scale) as u8` for the products `rgbe_encode` forms, which lie in [0, 256).
#[inline(always)]
fn mantissa(x: F, scale: F) -> I {
    (x * scale).to_i32().max(I::splat(0)).min(I::splat(255))
}

/// `rgbe_encode`: the four bytes as a little-endian `u32`.
#[inline(always)]
fn rgbe_encode(c: V) -> I {
    let (r, g, b) = (clean(c.x), clean(c.y), clean(c.z));
    let m = select(r.gt(g), r, g);
    let m = select(b.gt(m), b, m);
    // e: the biased exponent − 126; the scale 2^(8 − e) from its bits.
    let e = (m.to_bits().shr::<23>() & I::splat(0xff)) - I::splat(126);
    let scale = (I::splat(127 + 8) - e).max(I::splat(1)).min(I::splat(254)).shl::<23>().bits_to_f32();
    let exponent = (e + I::splat(128)).max(I::splat(0)).min(I::splat(255));
    let code =
        mantissa(r, scale) | mantissa(g, scale).shl::<8>() | mantissa(b, scale).shl::<16>() | exponent.shl::<24>();
    I::select(m.lt(F::splat(1e-32)), I::splat(0), code)
}

/// `oct_encode::<B>`, the two codes packed as `c0 | c1 << BITS` (the little-endian bytes of
/// `[c0, c1]`; B has `BITS` bits).
#[inline(always)]
fn oct_encode<B: OctBits, const BITS: u32>(v: V) -> I {
    let (max, top) = (F::splat(B::MAX), I::splat(B::MAX as i32));
    let (zero, one, half) = (F::splat(0.0), F::splat(1.0), F::splat(0.5));
    // Onto the octahedron |x| + |y| + |z| = 1, the lower hemisphere folded over the diagonals.
    let inv_l1 = one / (v.x.abs() + v.y.abs() + v.z.abs());
    let (x, y) = (v.x * inv_l1, v.y * inv_l1);
    let lower = v.z.lt(zero);
    let fx = select(lower, (one - y.abs()).copysign(x), x);
    let fy = select(lower, (one - x.abs()).copysign(y), y);
    // round_small: NaN and negatives to 0, then the sum's mantissa bits.
    let cx = ((fx * half + half) * max).max(zero) + F::splat(8_388_608.0);
    let cy = ((fy * half + half) * max).max(zero) + F::splat(8_388_608.0);
    let mask = I::splat(0x7f_ffff);
    let (cx, cy) = ((cx.to_bits() & mask).min(top), (cy.to_bits() & mask).min(top));
    cx | cy.shl::<BITS>()
}
