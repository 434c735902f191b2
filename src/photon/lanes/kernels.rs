//! The kernels of [`super::PhotonLanes::run`] and [`super::Emitter::emit`], generic over the
//! 16-lane floats of [`crate::simd`] and compiled per backend by [`simd_entry`]: the scalar
//! code's lane math ([`crate::lane`]) with the loads and stores of the lanes, so that every
//! lane's result is bitwise that of the scalar functions named in the comments.

use super::{Emitted, PhotonLanes};
use crate::bsdf::lambert_sample;
use crate::geometry::{offset_origins, triangle_point};
use crate::lane::{Int, V3, Word, select};
use crate::light::LaneLight;
use crate::math::{frame, warp};
use crate::photon::record::{oct_codes, rgbe_code};
use crate::sampler::Sampler;
use crate::simd::vector::{bin, choose_states, first, gather_triangles};
use crate::simd::{Wide, WideInt, WideMask, WideWord, simd_entry};

simd_entry! {
    /// `Accel::interaction` on a flat triangle, then `trace::bounce` with a Lambertian BSDF
    /// (`DiffuseSides`), for the first `n` lanes of `c`.
    ///
    /// # Safety
    /// The first `n` lanes' slots index `triangles` (`Accel::triangle_floats`), whose lengths
    /// are at most `i32::MAX`.
    pub(super) unsafe fn bounce(c: &mut PhotonLanes, n: usize, global: bool, triangles: (&[f32], &[f32])) = bounce_lanes;
}

/// [`bounce`] on the lanes of `F`.
///
/// # Safety
/// As for [`bounce`].
#[inline(always)]
unsafe fn bounce_lanes<F: Wide>(c: &mut PhotonLanes, n: usize, global: bool, triangles: (&[f32], &[f32])) {
    let zero = F::splat(0.0);
    let live = first::<F::Mask>(n);
    // The surface point; the flat triangle's shading frame is that of its geometric normal.
    // SAFETY: as the caller promises.
    let (vertex, ng) = unsafe { gather_triangles::<F>(F::Int::load(&c.slot), triangles, live) };
    let p = V3::barycentric(vertex, F::load(&c.b[0]), F::load(&c.b[1]));
    let ng = ng.scale(F::load(&c.sign));
    let frame = frame::from_normal(ng);
    let wo = -V3::<F>::load(&c.d);
    // Every Lambertian side is smooth: the photon is stored (`Photon::new`), with the
    // surface's `facing_normal`.
    let nf = V3::select(ng.dot(wo).ge(zero), ng, -ng);
    p.store(&mut c.p);
    rgbe_code(V3::<F>::load(&c.flux)).store(&mut c.flux_code);
    let ((w0, w1), (n0, n1)) = (oct_codes(wo, 65534.0), oct_codes(nf, 254.0));
    (w0 | w1.shl::<16>()).store(&mut c.wi_code);
    (n0 | n1.shl::<8>()).store(&mut c.n_code);
    c.stored = live.bits() & if global { u16::MAX } else { c.caustic };
    if !global {
        c.live = 0;
        return;
    }
    // Bsdf::sample draws the lobe's u (a Lambertian lobe needs none), then DiffuseSide::sample.
    let mut rng = Sampler::from_lanes(F::Word::load(&c.rng_state), F::Word::load(&c.rng_inc));
    let _u_lobe: F = rng.next_unit();
    let (u0, u1) = (rng.next_unit(), rng.next_unit());
    let wo_l = frame::to_local(&frame, wo);
    let back = F::Mask::from_bits(c.two_sided) & !(wo_l.z.ge(zero));
    let albedo = V3::select(back, V3::load(&c.back), V3::load(&c.front));
    let (wi, _, sampled) = lambert_sample(select(back, -wo_l.z, wo_l.z), u0, u1);
    let mut ok = live & F::Mask::from_bits(c.sample) & sampled;
    let wi = frame::to_world(&frame, V3 { z: select(back, -wi.z, wi.z), ..wi });
    // Russian roulette: q = min(1, max F′ / max F), F ← F′/q.
    let flux = V3::<F>::load(&c.flux);
    let f_new = flux * albedo;
    let (m_old, m_new) = (flux.max_component(), f_new.max_component());
    ok = ok & !(m_new.le(zero)) & m_new.is_finite();
    let roulette = ok & F::Mask::from_bits(c.roulette);
    let drawn = rng.lanes().0;
    let u = rng.next_unit();
    let rolled = rng.lanes().0;
    let q = (m_new / m_old).min(F::splat(1.0));
    ok = ok & !(roulette & u.ge(q));
    V3::select(roulette, f_new.scale(F::splat(1.0) / q), f_new).store(&mut c.next_flux);
    // The generators advanced by the roulette's draw only where it was drawn.
    choose_states::<F>(roulette.bits(), rolled, drawn, &mut c.rng_state);
    // SurfaceInteraction::spawn_ray.
    offset_origins(p, ng, wi).store(&mut c.next_o);
    wi.store(&mut c.next_d);
    c.live = ok.bits();
}

simd_entry! {
    /// `trace::emit` of the photons `first..first + 16` (generators `Sampler::new(seed, stream,
    /// i)`) from the scene's only light, the emitting mesh `light`, whose bin in the light
    /// distribution is [0, `width`), `width` > 0: their first segments and generators.
    pub(super) fn emit(out: &mut Emitted, light: &LaneLight, photons: (u64, u64, u64), width: f32) = emit_lanes;
}

/// [`emit`] on the lanes of `F`.
#[inline(always)]
fn emit_lanes<F: Wide>(out: &mut Emitted, light: &LaneLight, (seed, stream, first): (u64, u64, u64), width: f32) {
    let index = F::Word::splat(first).add(F::Word::from_u32(F::Int::iota()));
    let mut rng = Sampler::seeded(F::Word::splat(seed), F::Word::splat(stream), index);
    rng.lanes().1.store(&mut out.rng_inc);
    // Distribution1D::sample_reuse: u rescaled within the light's bin, clamped to [0, 1 − ε]
    // (its u − 0 is u).
    let u: F = rng.next_unit() / F::splat(width);
    let (low, high) = (F::splat(0.0), F::splat(1.0 - f32::EPSILON));
    let u_sel = select(u.lt(low), low, select(u.gt(high), high, u));
    let (u_pos, u_dir) = ([rng.next_unit(), rng.next_unit()], [rng.next_unit(), rng.next_unit()]);
    rng.lanes().0.store(&mut out.rng_state);
    // Shape::emitter_triangle, then EmitterTriangle::sample.
    let tri = bin::<F>(&light.cdf, u_sel);
    let (v, normals) = light.triangles::<F>(tri);
    let smooth = F::Mask::from_bits(if light.smooth { u16::MAX } else { 0 });
    let (p, n) = triangle_point(v, (smooth, normals), F::splat(light.sign), u_pos[0], u_pos[1]);
    // Light::sample_emission: a cosine-weighted direction about n; emit: the offset origin.
    let d = frame::to_world(&frame::from_normal(n), warp::cosine_hemisphere(u_dir[0], u_dir[1]));
    offset_origins(p, n, d).store(&mut out.o);
    d.store(&mut out.d);
}
