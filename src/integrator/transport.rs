//! The pieces of light transport that every integrator is made of: next-event estimation
//! (a light sample weighted by multiple importance sampling), the radiance emitted by a surface
//! or the environment, and Russian roulette, for camera paths and for light paths.

use crate::bsdf::{Bsdf, TransportMode};
use crate::geometry::shadow_ray;
use crate::geometry::{Ray, SurfaceInteraction};
use crate::lane::{Float, Mask, V3, select};
use crate::light::{Light, LightSample};
use crate::math::{Rgb, Vec2, Vec3, power_heuristic};
use crate::sampler::Sampler;
use crate::scene::Scene;

/// Next-event estimation at `si`: one light sample, L_d = f cos L_e / p_light, weighted by the
/// power heuristic against BSDF sampling (delta lights get weight 1). `(n_l, n_b)` are the
/// numbers of light and BSDF samples taken at this point (Veach 1997, eq. 9.13 with counts):
/// (1, 1) for the path tracer, (1, 0) at `sppm`'s visible points (no BSDF sample to weigh
/// against).
pub fn direct_light(
    scene: &Scene,
    si: &SurfaceInteraction,
    bsdf: &Bsdf,
    wo: Vec3,
    sampler: &mut Sampler,
    counts: (f32, f32),
) -> Rgb {
    match light_sample(scene, si, bsdf, wo, sampler, counts) {
        Some((shadow, l)) if !scene.occluded(&shadow) => l,
        _ => Rgb::ZERO,
    }
}

/// The light sample of [`direct_light`]: its shadow ray and what it adds when unblocked.
pub fn light_sample(
    scene: &Scene,
    si: &SurfaceInteraction,
    bsdf: &Bsdf,
    wo: Vec3,
    sampler: &mut Sampler,
    counts: (f32, f32),
) -> Option<(Ray, Rgb)> {
    let (light, u) = scene.pick_light(sampler.next_1d())?;
    let u2 = sampler.next_2d();
    light_sample_on(scene, si, bsdf, wo, light, (u, u2), counts)
}

/// [`light_sample`] once the light is chosen: `u` picks the point or direction on it.
pub fn light_sample_on(
    scene: &Scene,
    si: &SurfaceInteraction,
    bsdf: &Bsdf,
    wo: Vec3,
    light: &Light,
    (u_sel, u): (f32, Vec2),
    counts: (f32, f32),
) -> Option<(Ray, Rgb)> {
    let ls = light.sample_li(&scene.shapes, si.p, u_sel, u)?;
    let wi = si.frame.to_local(ls.wi);
    let f = bsdf.eval(wo, wi, TransportMode::Radiance);
    weigh_light_sample(scene.light_pmf(), si, &ls, f, bsdf.pdf(wo, wi), counts)
}

/// The shadow ray of the light sample `ls` at `si` and what it adds when unblocked:
/// f L_e / p_light weighted by the power heuristic (`pmf`: the probability of the light,
/// `f` and `bsdf_pdf`: the BSDF's value and density in its direction).
fn weigh_light_sample(
    pmf: f32,
    si: &SurfaceInteraction,
    ls: &LightSample,
    f: Rgb,
    bsdf_pdf: f32,
    (n_l, n_b): (f32, f32),
) -> Option<(Ray, Rgb)> {
    let (l, ok) = light_weight(pmf, ls.pdf, (f.into(), ls.li.into()), bsdf_pdf, ls.is_delta, (n_l, n_b));
    if !ok {
        return None;
    }
    let surface = ls.n.map_or((false, Vec3::ZERO), |n| (true, n));
    let (o, d, tmax) = shadow_ray(
        (si.p.into(), si.ng.into()),
        (ls.wi.into(), ls.distance),
        ls.p.into(),
        (surface.0, surface.1.into()),
    );
    Some((Ray { o: o.into(), d: d.into(), tmax }, l.into()))
}

/// What a light sample of solid-angle density `pdf` (light chosen with probability `pmf`)
/// adds where unblocked, in any lanes: f L_e / p_light, weighted by the power heuristic
/// against the BSDF's density `bsdf_pdf` unless the light is a delta light (`n_l`, `n_b`: the
/// sample counts of the two strategies); and whether it adds anything (f, L_e and the
/// density not zero).
#[inline(always)]
pub(crate) fn light_weight<F: Float>(
    pmf: F,
    pdf: F,
    (f, li): (V3<F>, V3<F>),
    bsdf_pdf: F,
    delta: F::Mask,
    (n_l, n_b): (F, F),
) -> (V3<F>, F::Mask) {
    let counts = !f.is_black() & !pdf.le(F::splat(0.0)) & !li.is_black();
    if !counts.any() {
        return (V3::zero(), counts);
    }
    let p_light = pmf * pdf;
    let w = select(delta, F::splat(1.0), power_heuristic(n_l * p_light, n_b * bsdf_pdf));
    ((f * li).scale(w / p_light), counts)
}

/// Radiance emitted by the surface at `si` towards `si.wo` (area lights emit from their front).
#[must_use]
pub fn emitted(scene: &Scene, si: &SurfaceInteraction) -> Rgb {
    scene.shapes[si.shape as usize].light.map_or(Rgb::ZERO, |l| scene.lights[l as usize].emitted(si.frame.n, si.wo))
}

/// Radiance of the environment for a ray escaping along `d`.
#[must_use]
pub fn environment(scene: &Scene, d: Vec3) -> Rgb {
    scene.environment.map_or(Rgb::ZERO, |e| scene.lights[e as usize].environment(d.normalize()))
}

/// Russian roulette for a camera path with throughput `beta` after `depth` bounces, having
/// crossed relative IORs whose product is `eta`: from `rr_depth` on it goes on with
/// q = min(max β · η², 0.95), as Mitsuba's. Returns the factor 1/q (1 before `rr_depth`) that
/// keeps β unbiased, or `None` where the path ends.
pub fn radiance_roulette(beta: Rgb, eta: f32, depth: u32, rr_depth: u32, sampler: &mut Sampler) -> Option<f32> {
    let beta_max = beta.max_component();
    if beta_max <= 0.0 {
        return None;
    }
    if depth < rr_depth {
        return Some(1.0);
    }
    let q = (beta_max * eta * eta).min(0.95);
    (sampler.next_1d() < q).then(|| 1.0 / q)
}

/// Russian roulette for a light path (Jensen's): after a bounce that took the flux from
/// `old` to `new`, at `segments` ≥ `rr_depth` it goes on with q = min(1, max Φ′ / max Φ) and
/// the flux Φ′/q, so a surviving photon keeps the flux it had. Returns the flux it goes on
/// with, or `None` where it ends.
pub fn flux_roulette(old: Rgb, new: Rgb, segments: u32, rr_depth: u32, sampler: &mut Sampler) -> Option<Rgb> {
    let (m_old, m_new) = (old.max_component(), new.max_component());
    if m_new <= 0.0 || !m_new.is_finite() {
        return None;
    }
    if segments < rr_depth {
        return Some(new);
    }
    let q = (m_new / m_old).min(1.0);
    (sampler.next_1d() < q).then(|| new * (1.0 / q))
}
