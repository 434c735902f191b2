//! Lambertian, plastic, rough-plastic, rough-metal, rough-glass, mirror and glass bounces of
//! many paths at once. Where a batched path ([`super::path`]) hits a Lambertian, plastic,
//! rough-plastic, rough-conductor, rough-dielectric, smooth-conductor or smooth-dielectric
//! (also thin) triangle, its arrival
//! (the emission seen there, weighted by MIS), its next-event estimation (all but the delta
//! lobes: the light sample drawn here where it falls on an emitting mesh or on a sphere light
//! seen from outside, else drawn one path at a time and weighed here), and its BSDF sample
//! are the same few dozen multiplications, square roots and comparisons for every path: this
//! module runs them over a group's paths in structure-of-arrays form, 16 lanes at a time on
//! AVX-512 or AVX2 ([`crate::simd`], checked at run time). The kernels call the scalar code's
//! lane functions ([`crate::lane`]), so every lane's result is bitwise that of the one-path
//! loop. Where the scene's only light is an emitting mesh ([`LaneLight`]), the kernels also
//! draw the bounce's random numbers from the paths' generators and pick the light's triangle.

use crate::bsdf::microfacet::MicrofacetKind;
use crate::bsdf::{
    Bsdf, Coating, DiffuseSides, Factors, Glass, Metal, Plastic, RoughConductor, RoughDielectric, RoughPlastic, TABLE,
};
use crate::geometry::{EmitterTriangle, Ray};
pub(super) use crate::light::LaneLight;
use crate::light::LightSample;
use crate::math::{Rgb, Vec2, Vec3};
use crate::sampler::Sampler;
use crate::simd::{Soa3, can_gather, set_bit};

#[cfg(target_arch = "x86_64")]
mod kernels;

/// Lanes per kernel call.
const W: usize = crate::simd::W;

/// A path's arrival on a triangle of a [`Surface`]: what `Accel::interaction` and
/// `PathIntegrator::arrive` read.
#[derive(Clone, Copy, Debug)]
pub(super) struct Arrival<'a> {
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
    pub surface: Surface<'a>,
    /// The radiance and area of the shape's area light, where the path is to see it (not for
    /// camera rays with `hide_emitters`).
    pub emitter: Option<(Rgb, f32)>,
    /// The path: throughput, and its previous bounce's pdf, kind and point.
    pub beta: Rgb,
    pub prev_pdf: f32,
    pub prev_delta: bool,
    pub prev_p: Vec3,
}

/// The BSDFs the lanes compute: Lambertian sides; a plastic; a rough plastic that samples its
/// visible normals; a rough conductor whose roughness is isotropic at the hit and that samples
/// its visible normals; each one-sided or the same on both sides; a rough dielectric of such a
/// roughness; or a smooth conductor or dielectric (delta lobes, no light sample). Their
/// factors and roughness may be textures where the lanes' form holds the values at the hit
/// (the reflectances of the first four, the roughness of the rough conductor and dielectric),
/// not elsewhere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Surface<'a> {
    Diffuse(DiffuseSides),
    /// The plastic's coating and base (its reflectances at the hit); `two_sided` as for
    /// `Rough`.
    Plastic {
        coating: Coating<f32>,
        two_sided: bool,
    },
    /// The rough conductor: GGX or Beckmann, its roughness α, and its η, k and specular
    /// reflectance (at the hit); `two_sided` where a `twosided` holds it on both sides.
    Rough {
        ggx: bool,
        alpha: f32,
        metal: Metal<f32>,
        two_sided: bool,
    },
    /// The rough plastic: GGX or Beckmann, its roughness α, η, ρ' and ρ_s (at the hit), the
    /// glossy lobe's share of samples and the coating's transmittance table; `two_sided` as
    /// for `Rough`.
    RoughPlastic {
        ggx: bool,
        alpha: f32,
        eta: f32,
        rho: Rgb,
        specular: Rgb,
        specular_weight: f32,
        table: &'a [f32; TABLE],
        two_sided: bool,
    },
    /// The rough dielectric: GGX or Beckmann, its roughness α, and its η and factors.
    RoughGlass {
        ggx: bool,
        alpha: f32,
        glass: Glass<f32>,
    },
    /// The conductor's complex IOR η + i k and its specular reflectance.
    Mirror {
        eta: Rgb,
        k: Rgb,
        specular: Rgb,
    },
    /// The dielectric's relative IOR η and its factors on reflection and transmission; `thin`
    /// for a thin sheet (`thindielectric`: reflection, or straight through).
    Glass {
        eta: f32,
        reflectance: Rgb,
        transmittance: Rgb,
        thin: bool,
    },
}

impl<'a> Surface<'a> {
    /// The lanes' BSDF of `bsdf` at a point of texture coordinates `uv()` (asked for only
    /// where a texture needs them), if they compute it.
    #[must_use]
    pub fn at(bsdf: &'a Bsdf, mut uv: impl FnMut() -> Vec2) -> Option<Surface<'a>> {
        match bsdf {
            Bsdf::Conductor(c) if !c.specular_reflectance.is_textured() => {
                Some(Surface::Mirror { eta: c.eta, k: c.k, specular: c.specular_reflectance.value })
            }
            Bsdf::Dielectric(d) if !d.factors.is_textured() => Some(Surface::glass(d.eta, &d.factors, false)),
            Bsdf::ThinDielectric(d) if !d.factors.is_textured() => Some(Surface::glass(d.eta, &d.factors, true)),
            Bsdf::RoughConductor(r) => Surface::rough(r, &mut uv, false),
            Bsdf::RoughDielectric(r) => Surface::rough_glass(r, &mut uv),
            Bsdf::Plastic(p) => Some(Surface::plastic(p, &mut uv, false)),
            Bsdf::RoughPlastic(p) => Surface::rough_plastic(p, &mut uv, false),
            Bsdf::TwoSided(b) => match &*b.sides {
                // The same parameters on both sides.
                [Bsdf::RoughConductor(f), Bsdf::RoughConductor(k)] => {
                    let (front, back) = (Surface::rough(f, &mut uv, true), Surface::rough(k, &mut uv, true));
                    front.filter(|_| front == back)
                }
                [Bsdf::RoughPlastic(f), Bsdf::RoughPlastic(k)] => {
                    let front = Surface::rough_plastic(f, &mut uv, true);
                    front.filter(|_| front == Surface::rough_plastic(k, &mut uv, true))
                }
                [Bsdf::Plastic(f), Bsdf::Plastic(k)] => {
                    let (front, back) = (Surface::plastic(f, &mut uv, true), Surface::plastic(k, &mut uv, true));
                    (front == back).then_some(front)
                }
                _ => DiffuseSides::at(bsdf, uv).map(Surface::Diffuse),
            },
            _ => DiffuseSides::at(bsdf, uv).map(Surface::Diffuse),
        }
    }

    /// The lanes' form of the plastic `p` at a point of texture coordinates `uv()` (asked for
    /// only where a texture needs them), as `Plastic::at` looks its textures up.
    fn plastic(p: &Plastic, uv: &mut impl FnMut() -> Vec2, two_sided: bool) -> Surface<'a> {
        let (d, s) = (&p.diffuse_reflectance, &p.specular_reflectance);
        let mut at = |f: &crate::texture::Param| if f.is_textured() { f.eval(uv()) } else { f.value };
        Surface::Plastic { coating: p.coating_with(at(d), at(s)), two_sided }
    }

    /// The lanes' form of the rough conductor `r` at a point of texture coordinates `uv()`
    /// (asked for only where a texture needs them), where they compute it: its roughness
    /// isotropic there, its visible normals sampled.
    fn rough(r: &RoughConductor, uv: &mut impl FnMut() -> Vec2, two_sided: bool) -> Option<Surface<'a>> {
        let (md, s) = (&r.distribution, &r.specular_reflectance);
        let alpha = r.roughness.isotropic_at(md, &mut *uv)?;
        Some(Surface::Rough {
            ggx: md.kind == MicrofacetKind::Ggx,
            alpha,
            metal: r.metal_with(if s.is_textured() { s.eval(uv()) } else { s.value }),
            two_sided,
        })
    }

    /// The lanes' form of the rough dielectric `r` at a point of texture coordinates `uv()`
    /// (asked for only where its roughness is a texture), where they compute it: its
    /// roughness isotropic there, its visible normals sampled, its factors not textured.
    fn rough_glass(r: &RoughDielectric, uv: &mut impl FnMut() -> Vec2) -> Option<Surface<'a>> {
        let md = &r.distribution;
        let alpha = r.roughness.isotropic_at(md, uv).filter(|_| !r.factors.is_textured())?;
        Some(Surface::RoughGlass { ggx: md.kind == MicrofacetKind::Ggx, alpha, glass: r.glass() })
    }

    /// The lanes' form of the rough plastic `p` at a point of texture coordinates `uv()`
    /// (asked for only where a texture needs them), as `RoughPlastic::at` looks its textures
    /// up, where they compute it: its visible normals sampled.
    fn rough_plastic(p: &'a RoughPlastic, uv: &mut impl FnMut() -> Vec2, two_sided: bool) -> Option<Surface<'a>> {
        let (d, s) = (&p.diffuse_reflectance, &p.specular_reflectance);
        let mut at = |f: &crate::texture::Param| if f.is_textured() { f.eval(uv()) } else { f.value };
        let coating = p.coating_with(at(d), at(s));
        let md = &p.distribution;
        md.sample_visible.then(|| Surface::RoughPlastic {
            ggx: md.kind == MicrofacetKind::Ggx,
            alpha: md.alpha_u,
            eta: coating.eta,
            rho: coating.rho.into(),
            specular: coating.specular.into(),
            specular_weight: coating.specular_weight,
            table: p.transmittance_table(),
            two_sided,
        })
    }

    /// Glass of relative IOR `eta` with untextured `factors`, thin or not.
    fn glass(eta: f32, factors: &Factors, thin: bool) -> Surface<'a> {
        Surface::Glass { eta, reflectance: factors.r.value, transmittance: factors.t.value, thin }
    }

    /// True for the delta lobes, which draw a lobe choice and a 2D sample in `scatter` and
    /// nothing for a light sample.
    #[must_use]
    pub fn is_delta(&self) -> bool {
        matches!(self, Surface::Mirror { .. } | Surface::Glass { .. })
    }
}

/// What a path that goes on from its arrival draws for next-event estimation and BSDF
/// sampling; `light` is the emitting triangle picked (`None`: the light sample is not taken in
/// the lanes).
#[derive(Clone, Copy, Debug)]
pub(super) struct Bounce {
    pub light: BounceLight,
    pub u_light: Vec2,
    /// The lobe choice (glass, rough glass, plastic and rough plastic) and the BSDF sample's u
    /// (not for delta lobes).
    pub u_lobe: f32,
    pub u_bsdf: Vec2,
}

impl Bounce {
    /// The bounce of a delta lobe: no light, and `u_lobe` the lobe choice.
    #[must_use]
    pub fn delta(u_lobe: f32) -> Bounce {
        Bounce { light: BounceLight::None, u_light: Vec2::ZERO, u_lobe, u_bsdf: Vec2::ZERO }
    }
}

/// Where a lane's light sample falls: an emitting triangle, or a sphere light seen from
/// outside (drawn over its cone), with the light's radiance; or the sample of any other light,
/// drawn one path at a time (`Light::sample_li`), which the lanes weigh; `None` where there
/// is no light sample.
#[derive(Clone, Copy, Debug)]
pub(super) enum BounceLight {
    None,
    Triangle(EmitterTriangle, Rgb),
    Sphere { center: Vec3, radius: f32, radiance: Rgb },
    Drawn(LightSample),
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
    pub next: Option<Next>,
}

/// The BSDF sample of a lane that goes on, as `scatter` keeps it.
#[derive(Clone, Copy, Debug)]
pub(super) struct Next {
    pub ray: Ray,
    /// The throughput β after the bounce.
    pub beta: Rgb,
    pub pdf: f32,
    /// Whether the sample was a delta lobe.
    pub delta: bool,
    /// The relative IOR crossed (1 unless refracted).
    pub eta: f32,
}

/// `W` lanes in structure-of-arrays form; masks hold lane k in bit k.
#[derive(Clone, Copy, Default)]
struct Chunk {
    // Arrival.
    d: Soa3,
    b: [[f32; W]; 2],
    slot: [u32; W],
    smooth: u16,
    normals: [Soa3; 3],
    sign: [f32; W],
    front: Soa3,
    back: Soa3,
    two_sided: u16,
    // Mirror and rough-metal lanes: the conductor's η, k and specular reflectance; rough ones'
    // (rough glass too) distribution (GGX or Beckmann) and roughness.
    mirror: u16,
    rough: u16,
    rough_glass: u16,
    ggx: u16,
    alpha: [f32; W],
    eta: Soa3,
    k: Soa3,
    specular: Soa3,
    // Plastic and rough-plastic lanes: ρ' (η in `ior`, ρ_s in `specular`) and the coating's
    // share of samples; rough ones' distribution as the rough metal's, and their coating's
    // transmittance table, row i holding entry i of each lane's.
    plastic: u16,
    rough_plastic: u16,
    t_table: TableRows,
    rho: Soa3,
    specular_weight: [f32; W],
    // Glass and rough-glass lanes (thin sheets among the first): the dielectric's η and its
    // factors on reflection and transmission.
    glass: u16,
    thin: u16,
    ior: [f32; W],
    reflectance: Soa3,
    transmittance: Soa3,
    emits: u16,
    emitted_radiance: Soa3,
    area: [f32; W],
    beta: Soa3,
    prev_pdf: [f32; W],
    prev_delta: u16,
    prev_p: Soa3,
    // Bounce.
    lit: u16,
    light: [Soa3; 4],
    light_smooth: u16,
    light_normals: [Soa3; 3],
    light_sign: [f32; W],
    light_pdf: [f32; W],
    // Lanes whose light is a sphere: its centre and radius.
    sphere: u16,
    sphere_c: Soa3,
    sphere_r: [f32; W],
    // Lanes whose light sample was drawn for them: its direction, point (and normal, on
    // `drawn_surface` lanes), distance and density; `drawn_delta` for delta lights.
    drawn: u16,
    drawn_wi: Soa3,
    drawn_p: Soa3,
    drawn_n: Soa3,
    drawn_surface: u16,
    drawn_delta: u16,
    drawn_distance: [f32; W],
    drawn_pdf: [f32; W],
    radiance: Soa3,
    u_light: [[f32; W]; 2],
    u_lobe: [f32; W],
    u_bsdf: [[f32; W]; 2],
    // The paths' generators, where the kernels draw (with a `LaneLight`).
    rng_state: [u64; W],
    rng_inc: [u64; W],
    // The surface point, from the arrival kernel to the others.
    p: Soa3,
    ngf: Soa3,
    s: Soa3,
    t: Soa3,
    n: Soa3,
    wo: Soa3,
    // Results.
    emitted: u16,
    le: Soa3,
    shadow_ok: u16,
    shadow_o: Soa3,
    shadow_d: Soa3,
    shadow_tmax: [f32; W],
    shadow_l: Soa3,
    next_ok: u16,
    next_o: Soa3,
    next_d: Soa3,
    next_beta: Soa3,
    next_pdf: [f32; W],
    next_delta: u16,
    next_eta: [f32; W],
}

/// The rough-plastic lanes' transmittance tables: row i holds entry i of each lane's.
#[derive(Clone, Copy)]
struct TableRows([[f32; W]; TABLE]);

impl Default for TableRows {
    fn default() -> Self {
        TableRows([[0.0; W]; TABLE])
    }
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

/// True when [`Lanes::run`] can run here: it needs AVX2 or AVX-512 ([`crate::simd::level`]),
/// and gathers the triangles of `accel` with 32-bit indices.
#[must_use]
pub(super) fn available(accel: &crate::geometry::Accel) -> bool {
    can_gather(accel.triangle_floats())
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
        // Lanes keep stale values of the other kind of BSDF, as of the normals above.
        match a.surface {
            Surface::Diffuse(sides) => {
                c.front.set_rgb(k, sides.front);
                c.back.set_rgb(k, sides.back);
                set_bit(&mut c.two_sided, k, sides.two_sided);
            }
            Surface::Mirror { eta, k: kappa, specular } => {
                c.eta.set_rgb(k, eta);
                c.k.set_rgb(k, kappa);
                c.specular.set_rgb(k, specular);
                set_bit(&mut c.two_sided, k, false);
            }
            Surface::Plastic { coating, two_sided } => {
                c.ior[k] = coating.eta;
                c.rho.set(k, coating.rho.into());
                c.specular.set(k, coating.specular.into());
                c.specular_weight[k] = coating.specular_weight;
                set_bit(&mut c.two_sided, k, two_sided);
            }
            Surface::Rough { ggx, alpha, metal, two_sided } => {
                c.eta.set(k, metal.eta.into());
                c.k.set(k, metal.k.into());
                c.specular.set(k, metal.specular.into());
                set_bit(&mut c.ggx, k, ggx);
                c.alpha[k] = alpha;
                set_bit(&mut c.two_sided, k, two_sided);
            }
            Surface::RoughPlastic { ggx, alpha, eta, rho, specular, specular_weight, table, two_sided } => {
                set_bit(&mut c.ggx, k, ggx);
                c.alpha[k] = alpha;
                c.ior[k] = eta;
                c.rho.set_rgb(k, rho);
                c.specular.set_rgb(k, specular);
                c.specular_weight[k] = specular_weight;
                for (row, &t) in c.t_table.0.iter_mut().zip(table) {
                    row[k] = t;
                }
                set_bit(&mut c.two_sided, k, two_sided);
            }
            Surface::RoughGlass { ggx, alpha, glass } => {
                c.ior[k] = glass.eta;
                c.reflectance.set(k, glass.reflectance.into());
                c.transmittance.set(k, glass.transmittance.into());
                set_bit(&mut c.ggx, k, ggx);
                c.alpha[k] = alpha;
                set_bit(&mut c.two_sided, k, false);
            }
            Surface::Glass { eta, reflectance, transmittance, thin } => {
                c.ior[k] = eta;
                c.reflectance.set_rgb(k, reflectance);
                c.transmittance.set_rgb(k, transmittance);
                set_bit(&mut c.two_sided, k, false);
                set_bit(&mut c.thin, k, thin);
            }
        }
        set_bit(&mut c.mirror, k, matches!(a.surface, Surface::Mirror { .. }));
        set_bit(&mut c.rough, k, matches!(a.surface, Surface::Rough { .. }));
        set_bit(&mut c.rough_glass, k, matches!(a.surface, Surface::RoughGlass { .. }));
        set_bit(&mut c.plastic, k, matches!(a.surface, Surface::Plastic { .. }));
        set_bit(&mut c.rough_plastic, k, matches!(a.surface, Surface::RoughPlastic { .. }));
        set_bit(&mut c.glass, k, matches!(a.surface, Surface::Glass { .. }));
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
        self.light(j, &b.light);
        let c = &mut self.chunks[j / W];
        let k = j % W;
        [c.u_light[0][k], c.u_light[1][k]] = b.u_light.to_array();
        c.u_lobe[k] = b.u_lobe;
        [c.u_bsdf[0][k], c.u_bsdf[1][k]] = b.u_bsdf.to_array();
    }

    /// Puts the light of lane `j`'s bounce (after [`Lanes::bounce`], where that left it to be
    /// drawn later).
    #[inline]
    pub fn light(&mut self, j: usize, light: &BounceLight) {
        let (c, k) = (&mut self.chunks[j / W], j % W);
        set_bit(&mut c.lit, k, !matches!(light, BounceLight::None));
        set_bit(&mut c.sphere, k, matches!(light, BounceLight::Sphere { .. }));
        set_bit(&mut c.drawn, k, matches!(light, BounceLight::Drawn(_)));
        // Lanes keep stale values of the other kind of light, which the kernels compute with
        // and then discard (`select` by `sphere`), as stale normals in `arrive`.
        let unlit = EmitterTriangle { v: [Vec3::ZERO; 4], normals: None, sign: 1.0, pdf: 0.0 };
        let (tri, radiance) = match *light {
            BounceLight::None => (unlit, Rgb::ZERO),
            BounceLight::Triangle(tri, radiance) => (tri, radiance),
            BounceLight::Sphere { center, radius, radiance } => {
                c.sphere_c.set(k, center);
                c.sphere_r[k] = radius;
                (unlit, radiance)
            }
            BounceLight::Drawn(ls) => {
                c.drawn_wi.set(k, ls.wi);
                c.drawn_p.set(k, ls.p);
                c.drawn_n.set(k, ls.n.unwrap_or(Vec3::ZERO));
                set_bit(&mut c.drawn_surface, k, ls.n.is_some());
                set_bit(&mut c.drawn_delta, k, ls.is_delta);
                c.drawn_distance[k] = ls.distance;
                c.drawn_pdf[k] = ls.pdf;
                (unlit, ls.li)
            }
        };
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
    }

    /// Puts the generator of lane `j`, from which the kernels draw the bounce's random numbers
    /// when [`Lanes::run`] gets a [`LaneLight`] (instead of a [`Lanes::bounce`]).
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
        let ray = |o: &Soa3, d: &Soa3, tmax| Ray { o: o.get(k), d: d.get(k), tmax };
        Outcome {
            emitted: on(c.emitted).then(|| c.le.rgb(k)),
            p: c.p.get(k),
            shadow: on(c.shadow_ok & c.lit)
                .then(|| (ray(&c.shadow_o, &c.shadow_d, c.shadow_tmax[k]), c.shadow_l.rgb(k))),
            next: on(c.next_ok).then(|| Next {
                ray: ray(&c.next_o, &c.next_d, f32::INFINITY),
                beta: c.next_beta.rgb(k),
                pdf: c.next_pdf[k],
                delta: on(c.next_delta),
                eta: c.next_eta[k],
            }),
        }
    }

    /// Computes the first `n` lanes: `pmf` is the probability of picking any one light, and
    /// `triangles` are the scene's `Accel::triangle_floats`. With `light`, the lanes that go
    /// on from their arrival draw their bounces themselves, from the generators given to
    /// [`Lanes::sampler`].
    ///
    /// # Panics
    /// Where [`available`] would be false, or with `light` where [`LaneLight::of`] would be
    /// `None`.
    pub fn run(&mut self, n: usize, pmf: f32, light: Option<&LaneLight>, triangles: (&[f32], &[f32])) {
        assert!(can_gather(triangles), "Lanes::run needs AVX2 or AVX-512 and triangles it can index");
        #[cfg(target_arch = "x86_64")]
        {
            let chunks = &mut self.chunks[..n.div_ceil(W)];
            if let Some(light) = light {
                kernels::draw(chunks, light);
            }
            // SAFETY: the first `n` lanes hold slots of `triangles`, which 32-bit indices
            // reach (`can_gather`).
            unsafe { kernels::run(chunks, n, pmf, triangles) };
        }
    }
}
