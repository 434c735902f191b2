//! The kernels of [`super::Lanes::run`], generic over the 16-lane floats of [`crate::simd`]
//! and compiled per backend by [`simd_entry`]: the scalar code's lane math
//! ([`crate::lane`]) with the loads and stores of the chunks, so that every lane's result is
//! bitwise that of the scalar functions named in the comments.

use super::{Chunk, LaneLight, TableRows, W};
use crate::bsdf::fresnel::fresnel_conductor_rgb;
use crate::bsdf::microfacet::Facets;
use crate::bsdf::{
    Coating, Glass, Metal, RoughCoating, Transmittance, dielectric_lobe, lambert_f_cos, lambert_pdf, lambert_sample,
    plastic_f_cos, plastic_pdf, plastic_sample, radiance_compression, rough_conductor_f_cos, rough_conductor_pdf,
    rough_conductor_sample, rough_dielectric_f_cos, rough_dielectric_pdf, rough_dielectric_sample, rough_plastic_f_cos,
    rough_plastic_pdf, rough_plastic_sample, thin_reflectance,
};
use crate::geometry::{cone_density, cone_point, offset_origins, shadow_ray, triangle_point};
use crate::integrator::transport::light_weight;
use crate::lane::{Int, Mask, V3, select};
use crate::light::{area_li_lanes, area_pdf_li, cone_li_lanes};
use crate::math::{frame, power_heuristic};
use crate::sampler::Sampler;
use crate::simd::vector::{bin, choose_states, first, gather_triangles};
use crate::simd::{Wide, WideInt, WideMask, WideWord, simd_entry};

/// The surface point, its frame and the side of the BSDF that `wo` sees, as the arrival
/// kernel left them.
struct Point<F: Wide> {
    p: V3<F>,
    ng: V3<F>,
    frame: [V3<F>; 3],
    wo_l: V3<F>,
    back: F::Mask,
    albedo: V3<F>,
}

/// The rough lanes' (metal or glass) distribution.
#[inline(always)]
fn facets<F: Wide>(c: &Chunk) -> Facets<F> {
    let alpha = F::load(&c.alpha);
    let yes = F::Mask::from_bits(u16::MAX);
    Facets { ggx: F::Mask::from_bits(c.ggx), alpha_u: alpha, alpha_v: alpha, visible: yes }
}

/// The rough-metal lanes' distribution and metal.
#[inline(always)]
fn rough<F: Wide>(c: &Chunk) -> (Facets<F>, Metal<F>) {
    (facets(c), Metal { eta: V3::load(&c.eta), k: V3::load(&c.k), specular: V3::load(&c.specular) })
}

/// The rough-glass lanes' distribution and interface.
#[inline(always)]
fn rough_glass<F: Wide>(c: &Chunk) -> (Facets<F>, Glass<F>) {
    let glass = Glass {
        eta: F::load(&c.ior),
        reflectance: V3::load(&c.reflectance),
        transmittance: V3::load(&c.transmittance),
    };
    (facets(c), glass)
}

/// The plastic lanes' coating and base.
#[inline(always)]
fn coating<F: Wide>(c: &Chunk) -> Coating<F> {
    Coating {
        eta: F::load(&c.ior),
        rho: V3::load(&c.rho),
        specular: V3::load(&c.specular),
        specular_weight: F::load(&c.specular_weight),
    }
}

/// The rough-plastic lanes' coating.
#[inline(always)]
fn rough_coating<F: Wide>(c: &Chunk) -> RoughCoating<F> {
    let coat = coating::<F>(c);
    RoughCoating {
        md: facets(c),
        eta: coat.eta,
        rho: coat.rho,
        specular: coat.specular,
        specular_weight: coat.specular_weight,
    }
}

impl<F: Wide> Transmittance<F> for TableRows {
    /// Row i of lane k is at i W + k.
    #[inline(always)]
    fn pair(&self, i: F::Int) -> (F, F) {
        let (base, all) = (self.0.as_ptr().cast::<f32>(), F::Mask::from_bits(u16::MAX));
        let at = i.shl::<4>() + F::Int::iota();
        // SAFETY: i ≤ TABLE − 2 (`roughplastic::t` clamps it), so i W + k and (i + 1) W + k
        // lie within the TABLE × W floats.
        unsafe {
            (F::gather(base, at, all, F::splat(0.0)), F::gather(base, at + F::Int::splat(W as i32), all, F::splat(0.0)))
        }
    }
}

/// `v` seen from the back side where `back` (`TwoSided`'s flip).
#[inline(always)]
fn flip<F: Wide>(back: F::Mask, v: V3<F>) -> V3<F> {
    V3 { z: select(back, -v.z, v.z), ..v }
}

/// The point of the chunk's lanes; `DiffuseSides::side` (`TwoSided::side`) for `wo`.
#[inline(always)]
fn point<F: Wide>(c: &Chunk) -> Point<F> {
    let (p, ng, wo) = (V3::load(&c.p), V3::load(&c.ngf), V3::<F>::load(&c.wo));
    let frame = [V3::load(&c.s), V3::load(&c.t), V3::load(&c.n)];
    let wo_l = frame::to_local(&frame, wo);
    let back = F::Mask::from_bits(c.two_sided) & !(wo_l.z.ge(F::splat(0.0)));
    let albedo = V3::select(back, V3::load(&c.back), V3::load(&c.front));
    Point { p, ng, frame, wo_l, back, albedo }
}

simd_entry! {
    /// Arrival, next-event estimation and BSDF sampling of every lane of every chunk (the
    /// first `n` lanes hold arrivals).
    ///
    /// # Safety
    /// The first `n` lanes' slots index `triangles` (`Accel::triangle_floats`), whose lengths
    /// are at most `i32::MAX`.
    pub(super) unsafe fn run(chunks: &mut [Chunk], n: usize, pmf: f32, triangles: (&[f32], &[f32])) = run_lanes;
}

/// [`run`] on the lanes of `F`.
///
/// # Safety
/// As for [`run`].
#[inline(always)]
unsafe fn run_lanes<F: Wide>(chunks: &mut [Chunk], n: usize, pmf: f32, triangles: (&[f32], &[f32])) {
    for (i, c) in chunks.iter_mut().enumerate() {
        let live = first(n.saturating_sub(i * W));
        // SAFETY: as the caller promises.
        unsafe { arrive::<F>(c, pmf, triangles, live) };
        let at = point::<F>(c);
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
unsafe fn arrive<F: Wide>(c: &mut Chunk, pmf: f32, triangles: (&[f32], &[f32]), live: F::Mask) {
    let (zero, one) = (F::splat(0.0), F::splat(1.0));
    let (b1, b2) = (F::load(&c.b[0]), F::load(&c.b[1]));
    // SAFETY: as the caller promises.
    let (vertex, ng) = unsafe { gather_triangles::<F>(F::Int::load(&c.slot), triangles, live) };
    let p = V3::barycentric(vertex, b1, b2);
    // The shading normal: the vertex normals interpolated, where the mesh has them.
    let [n0, n1, n2] = [V3::load(&c.normals[0]), V3::load(&c.normals[1]), V3::load(&c.normals[2])];
    let ns = V3::select(F::Mask::from_bits(c.smooth), V3::barycentric([n0, n1, n2], b1, b2).normalize_or(ng), ng);
    let sign = F::load(&c.sign);
    let (ng, [s, t, n]) = (ng.scale(sign), frame::from_normal(ns.scale(sign)));
    let wo = -V3::<F>::load(&c.d);
    // Area::pdf_li from the previous bounce's point.
    let pdf_li = area_pdf_li(V3::load(&c.prev_p), p, n, F::load(&c.area));
    let w =
        select(F::Mask::from_bits(c.prev_delta), one, power_heuristic(F::load(&c.prev_pdf), F::splat(pmf) * pdf_li));
    c.emitted = (F::Mask::from_bits(c.emits) & n.dot(wo).gt(zero)).bits();
    (V3::<F>::load(&c.beta) * V3::load(&c.emitted_radiance)).scale(w).store(&mut c.le);
    p.store(&mut c.p);
    ng.store(&mut c.ngf);
    s.store(&mut c.s);
    t.store(&mut c.t);
    n.store(&mut c.n);
    wo.store(&mut c.wo);
}

/// `path::light_sample` on an emitting triangle or a sphere light, with the Lambertian side
/// of the BSDF, the plastic or the rough conductor.
#[inline(always)]
fn light<F: Wide>(c: &mut Chunk, at: &Point<F>, pmf: f32) {
    let Point { p, ng, ref frame, wo_l, back, albedo, .. } = *at;
    // EmitterTriangle::sample, then area_li.
    let v = [V3::load(&c.light[0]), V3::load(&c.light[1]), V3::load(&c.light[2]), V3::load(&c.light[3])];
    let normals = [V3::load(&c.light_normals[0]), V3::load(&c.light_normals[1]), V3::load(&c.light_normals[2])];
    let smooth = F::Mask::from_bits(c.light_smooth);
    let (u0, u1) = (F::load(&c.u_light[0]), F::load(&c.u_light[1]));
    let (lp, ln) = triangle_point(v, (smooth, normals), F::load(&c.light_sign), u0, u1);
    let (wi, distance, pdf_light, facing) = area_li_lanes(lp, ln, F::load(&c.light_pdf), p);
    // On sphere lanes Shape::sample_cone, then Area::sample_li's direction to the point.
    let sphere = F::Mask::from_bits(c.sphere);
    let (lp, ln, wi, distance, pdf_light, facing) = if sphere.any() {
        let (center, radius) = (V3::load(&c.sphere_c), F::load(&c.sphere_r));
        // (Only points outside the sphere get here: `smooth_bounce` chose them.)
        let (_, pdf_cone) = cone_density(center, radius, p);
        let (lp_s, ln_s) = cone_point(center, radius, p, u0, u1);
        let (wi_s, distance_s, facing_s) = cone_li_lanes(lp_s, ln_s, p);
        (
            V3::select(sphere, lp_s, lp),
            V3::select(sphere, ln_s, ln),
            V3::select(sphere, wi_s, wi),
            select(sphere, distance_s, distance),
            select(sphere, pdf_cone, pdf_light),
            (sphere & facing_s) | (!sphere & facing),
        )
    } else {
        (lp, ln, wi, distance, pdf_light, facing)
    };
    // Drawn lanes: the light sample as `Light::sample_li` gave it (its light faces the point).
    let yes = F::Mask::from_bits(u16::MAX);
    let drawn = F::Mask::from_bits(c.drawn);
    let (lp, ln, wi, distance, pdf_light, facing, on_surface) = if drawn.any() {
        (
            V3::select(drawn, V3::load(&c.drawn_p), lp),
            V3::select(drawn, V3::load(&c.drawn_n), ln),
            V3::select(drawn, V3::load(&c.drawn_wi), wi),
            select(drawn, F::load(&c.drawn_distance), distance),
            select(drawn, F::load(&c.drawn_pdf), pdf_light),
            drawn | facing,
            !drawn | F::Mask::from_bits(c.drawn_surface),
        )
    } else {
        (lp, ln, wi, distance, pdf_light, facing, yes)
    };
    // The side's BSDF in the direction wi, both directions through TwoSided's flip where
    // two-sided: DiffuseSide::eval and ::pdf, or RoughConductor's, Plastic's, RoughPlastic's
    // or RoughDielectric's.
    let (wo_s, wi_s) = (flip(back, wo_l), flip(back, frame::to_local(frame, wi)));
    let (mut f, mut bsdf_pdf) = (lambert_f_cos(albedo, wo_s.z, wi_s.z), lambert_pdf(wo_s.z, wi_s.z));
    let rough_lanes = F::Mask::from_bits(c.rough);
    if rough_lanes.any() {
        let (md, metal) = rough::<F>(c);
        f = V3::select(rough_lanes, rough_conductor_f_cos(&md, &metal, wo_s, wi_s), f);
        bsdf_pdf = select(rough_lanes, rough_conductor_pdf(&md, wo_s, wi_s), bsdf_pdf);
    }
    let plastic = F::Mask::from_bits(c.plastic);
    if plastic.any() {
        let coat = coating::<F>(c);
        f = V3::select(plastic, plastic_f_cos(&coat, wo_s, wi_s), f);
        bsdf_pdf = select(plastic, plastic_pdf(&coat, wo_s, wi_s), bsdf_pdf);
    }
    let rough_plastic = F::Mask::from_bits(c.rough_plastic);
    if rough_plastic.any() {
        let coat = rough_coating::<F>(c);
        f = V3::select(rough_plastic, rough_plastic_f_cos(&coat, &c.t_table, wo_s, wi_s), f);
        bsdf_pdf = select(rough_plastic, rough_plastic_pdf(&coat, &c.t_table, wo_s, wi_s), bsdf_pdf);
    }
    let rough_glass_lanes = F::Mask::from_bits(c.rough_glass);
    if rough_glass_lanes.any() {
        let (md, glass) = rough_glass::<F>(c);
        f = V3::select(rough_glass_lanes, rough_dielectric_f_cos(&md, &glass, wo_s, wi_s, false), f);
        bsdf_pdf = select(rough_glass_lanes, rough_dielectric_pdf(&md, glass.eta, wo_s, wi_s), bsdf_pdf);
    }
    // weigh_light_sample.
    let (one, radiance) = (F::splat(1.0), V3::<F>::load(&c.radiance));
    let delta = F::Mask::from_bits(c.drawn & c.drawn_delta);
    let (l, counts) = light_weight(F::splat(pmf), pdf_light, (f, radiance), bsdf_pdf, delta, (one, one));
    let (shadow_o, shadow_d, tmax) = shadow_ray((p, ng), (wi, distance), lp, (on_surface, ln));
    let ok = facing & counts;
    // Mirrors and glass have no light sample (no smooth lobe).
    c.shadow_ok = (ok & !F::Mask::from_bits(c.mirror | c.glass)).bits();
    shadow_o.store(&mut c.shadow_o);
    shadow_d.store(&mut c.shadow_d);
    tmax.store(&mut c.shadow_tmax);
    (V3::<F>::load(&c.beta) * l).store(&mut c.shadow_l);
}

/// `DiffuseSide::sample`, or on plastic lanes `Plastic::sample`, on rough-plastic lanes
/// `RoughPlastic::sample` and on rough lanes `RoughConductor::sample` (each through
/// `TwoSided` where two-sided), on rough-glass lanes
/// `RoughDielectric::sample`, on mirror lanes
/// `Conductor::sample` and on glass lanes `Dielectric::sample` (`ThinDielectric::sample` on
/// thin ones), then the ray.
#[inline(always)]
fn bsdf<F: Wide>(c: &mut Chunk, at: &Point<F>) {
    let Point { p, ng, ref frame, wo_l, back, albedo, .. } = *at;
    let one = F::splat(1.0);
    // The sides' BSDFs see wo (and give wi) through TwoSided's flip where two-sided.
    let (wo_s, u0, u1) = (flip(back, wo_l), F::load(&c.u_bsdf[0]), F::load(&c.u_bsdf[1]));
    let (wi, pdf, ok) = lambert_sample(wo_s.z, u0, u1);
    let (mut wi, mut weight, mut pdf, mut ok, mut eta) = (flip(back, wi), albedo, pdf, ok, one);
    let rough_lanes = F::Mask::from_bits(c.rough);
    if rough_lanes.any() {
        let (md, metal) = rough::<F>(c);
        let (wi_r, weight_r, pdf_r, ok_r) = rough_conductor_sample(&md, &metal, wo_s, u0, u1);
        wi = V3::select(rough_lanes, flip(back, wi_r), wi);
        weight = V3::select(rough_lanes, weight_r, weight);
        pdf = select(rough_lanes, pdf_r, pdf);
        ok = (rough_lanes & ok_r) | (!rough_lanes & ok);
    }
    let plastic = F::Mask::from_bits(c.plastic);
    let mut coated = F::Mask::from_bits(0);
    if plastic.any() {
        let (wi_p, weight_p, pdf_p, specular, ok_p) =
            plastic_sample(&coating::<F>(c), wo_s, F::load(&c.u_lobe), u0, u1);
        wi = V3::select(plastic, flip(back, wi_p), wi);
        weight = V3::select(plastic, weight_p, weight);
        pdf = select(plastic, pdf_p, pdf);
        ok = (plastic & ok_p) | (!plastic & ok);
        coated = plastic & specular;
    }
    let rough_plastic = F::Mask::from_bits(c.rough_plastic);
    if rough_plastic.any() {
        let (wi_p, weight_p, pdf_p, _, ok_p) =
            rough_plastic_sample(&rough_coating::<F>(c), &c.t_table, wo_s, F::load(&c.u_lobe), u0, u1);
        wi = V3::select(rough_plastic, flip(back, wi_p), wi);
        weight = V3::select(rough_plastic, weight_p, weight);
        pdf = select(rough_plastic, pdf_p, pdf);
        ok = (rough_plastic & ok_p) | (!rough_plastic & ok);
    }
    let rough_glass_lanes = F::Mask::from_bits(c.rough_glass);
    if rough_glass_lanes.any() {
        let (md, glass) = rough_glass::<F>(c);
        let (wi_g, weight_g, pdf_g, eta_g, _, ok_g) =
            rough_dielectric_sample(&md, &glass, wo_s, F::load(&c.u_lobe), u0, u1, false);
        wi = V3::select(rough_glass_lanes, wi_g, wi);
        weight = V3::select(rough_glass_lanes, weight_g, weight);
        pdf = select(rough_glass_lanes, pdf_g, pdf);
        eta = select(rough_glass_lanes, eta_g, eta);
        ok = (rough_glass_lanes & ok_g) | (!rough_glass_lanes & ok);
    }
    // Conductor::sample: the mirror direction, weight F(cos θ) times the specular reflectance.
    let mirror = F::Mask::from_bits(c.mirror);
    if mirror.any() {
        let fresnel = fresnel_conductor_rgb(wo_l.z, V3::load(&c.eta), V3::load(&c.k));
        let reflected = !wo_l.z.le(F::splat(0.0));
        wi = V3::select(mirror, V3::new(-wo_l.x, -wo_l.y, wo_l.z), wi);
        weight = V3::select(mirror, fresnel * V3::load(&c.specular), weight);
        pdf = select(mirror, one, pdf);
        ok = (mirror & reflected) | (!mirror & ok);
    }
    // Dielectric::sample: reflection with probability R, else refraction, weight the factor
    // (times (η_i/η_t)² on refraction), always a sample. ThinDielectric::sample: reflection
    // with the sheet's probability R', else straight through, weight the factor.
    let glass = F::Mask::from_bits(c.glass);
    if glass.any() {
        let (ior, u_lobe, thin) = (F::load(&c.ior), F::load(&c.u_lobe), F::Mask::from_bits(c.thin));
        let (refl, wg, f) = dielectric_lobe(wo_l, ior, u_lobe);
        let r_thin = thin_reflectance(wo_l.z, ior);
        let refl_thin = u_lobe.lt(r_thin);
        let reflected = (thin & refl_thin) | (!thin & refl);
        let wg = V3::select(thin, V3::select(refl_thin, V3::new(-wo_l.x, -wo_l.y, wo_l.z), -wo_l), wg);
        let compression = select(thin, one, radiance_compression(f));
        let transmitted = V3::<F>::load(&c.transmittance).scale(compression);
        let r = select(thin, r_thin, f.r);
        wi = V3::select(glass, wg, wi);
        weight = V3::select(glass, V3::select(reflected, V3::load(&c.reflectance), transmitted), weight);
        pdf = select(glass, select(reflected, r, one - r), pdf);
        eta = select(glass & !reflected & !thin, f.eta_it, eta);
        ok = ok | glass;
    }
    // Frame::to_world and spawn_ray.
    let d = frame::to_world(frame, wi);
    c.next_ok = ok.bits();
    c.next_delta = c.mirror | c.glass | coated.bits();
    offset_origins(p, ng, d).store(&mut c.next_o);
    d.store(&mut c.next_d);
    (V3::<F>::load(&c.beta) * weight).store(&mut c.next_beta);
    pdf.store(&mut c.next_pdf);
    eta.store(&mut c.next_eta);
}

simd_entry! {
    /// What `PathIntegrator::smooth_bounce` draws and picks, for the lanes of the chunks:
    /// the light sample's u (the only light: u_sel = min(u, 1 − ε)), its triangle (the count
    /// of CDF entries ≤ u_sel, at most n − 1), its point's u, the lobe choice (which the
    /// plastics and rough glass read), and the BSDF sample's u; on mirror and glass lanes what
    /// `scatter` draws for them.
    pub(super) fn draw(chunks: &mut [Chunk], light: &LaneLight) = draw_lanes;
}

/// [`draw`] on the lanes of `F`.
#[inline(always)]
fn draw_lanes<F: Wide>(chunks: &mut [Chunk], light: &LaneLight) {
    for c in chunks {
        let mut rng = Sampler::from_lanes(F::Word::load(&c.rng_state), F::Word::load(&c.rng_inc));
        let first = rng.next_unit();
        let u_sel = first.min(F::splat(1.0 - f32::EPSILON));
        let u_light = [rng.next_unit(), rng.next_unit()];
        // Mirrors and glass draw only their lobe choice (the first number; glass reads it) and
        // their BSDF sample's u (`scatter`): three numbers.
        let delta_state = rng.lanes().0;
        let u_lobe = rng.next_unit();
        let u_bsdf = [rng.next_unit(), rng.next_unit()];
        let delta = c.mirror | c.glass;
        choose_states::<F>(delta, delta_state, rng.lanes().0, &mut c.rng_state);
        select(F::Mask::from_bits(delta), first, u_lobe).store(&mut c.u_lobe);
        let index = bin::<F>(&light.cdf, u_sel);
        let (v, normals) = light.triangles::<F>(index);
        for (row, v) in c.light.iter_mut().zip(v) {
            v.store(row);
        }
        for (row, n) in c.light_normals.iter_mut().zip(normals) {
            n.store(row);
        }
        // Every lane's light is the mesh's: none keeps a sphere or a drawn sample from
        // earlier bounces.
        (c.lit, c.sphere, c.drawn) = (u16::MAX, 0, 0);
        c.light_smooth = if light.smooth { u16::MAX } else { 0 };
        F::splat(light.sign).store(&mut c.light_sign);
        F::splat(light.pdf).store(&mut c.light_pdf);
        let r = light.radiance;
        V3::<F>::new(F::splat(r.r), F::splat(r.g), F::splat(r.b)).store(&mut c.radiance);
        u_light[0].store(&mut c.u_light[0]);
        u_light[1].store(&mut c.u_light[1]);
        u_bsdf[0].store(&mut c.u_bsdf[0]);
        u_bsdf[1].store(&mut c.u_bsdf[1]);
    }
}
