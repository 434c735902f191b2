//! `roughdielectric`: rough glass, microfacet reflection and refraction at an interface between
//! two indices of refraction (Walter et al. 2007), as Mitsuba 3 defines it. With η the IOR of
//! `wi`'s side over that of `wo`'s side and the generalized half vector m ∝ wo + η wi (m·n > 0):
//!
//! - reflection: f = F(wo·m) D(m) G(wo, wi, m) / (4 |cos θ_o| |cos θ_i|);
//! - transmission: f = (1 − F) D G η² |wo·m| |wi·m| / (|cos θ_o| |cos θ_i| (wo·m + η wi·m)²)
//!   for importance (photons); radiance takes f / η² (Walter et al., eq. 21; Veach 1997, §5.2).
//!
//! Both sides are rough glass (`wo` below the surface sees the inverse interface). Sampling
//! picks a visible normal of the side `wo` lies on, then reflection with probability F.
//!
//! In the photon mapper a rough dielectric scatters as specular surfaces do (S in the path
//! grammar): photons are not stored on it, and camera, gather and photon paths pass through it
//! by sampling its BSDF. Its transmission reaches light that no estimate on the glass itself
//! could gather (photons arrive on both sides), and paths behind it land in the caustic map.
//!
//! ```xml
//! <bsdf type="roughdielectric">
//!     <string name="distribution" value="ggx"/>  <!-- or "beckmann" (the default) -->
//!     <float name="alpha" value="0.1"/>           <!-- or alpha_u, alpha_v; default 0.1; or textures -->
//!     <float name="int_ior" value="1.5"/>         <!-- or a name such as "bk7" (default) -->
//!     <string name="ext_ior" value="air"/>        <!-- default "air" -->
//!     <rgb name="specular_reflectance" value="1"/>    <!-- default 1; or a texture -->
//!     <rgb name="specular_transmittance" value="1"/>  <!-- default 1; or a texture -->
//! </bsdf>
//! ```

use super::dielectric::{Factors, interface};
use super::fresnel::fresnel_dielectric;
use super::microfacet::{Facets, Microfacet, Roughness};
use super::{BsdfModel, BsdfSample, Lobe, SurfacePoint, TransportMode};
use crate::lane::{Float, V3, select};
use crate::math::{Rgb, Vec2, Vec3};
use crate::props::{Props, SceneResult};

/// Microfacet dielectric interface.
#[derive(Clone, Debug)]
pub struct RoughDielectric {
    /// The microfacet distribution.
    pub distribution: Microfacet,
    /// η_int / η_ext.
    pub eta: f32,
    /// Factors on reflection and transmission.
    pub factors: Factors,
    /// The roughness, where textures give it.
    pub roughness: Roughness,
}

/// A dielectric interface in any lanes: its relative IOR η = η_int/η_ext and its factors on
/// reflection and transmission.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Glass<F: Float> {
    pub eta: F,
    pub reflectance: V3<F>,
    pub transmittance: V3<F>,
}

impl RoughDielectric {
    /// The lanes' form of the interface (its factors' constant values).
    #[must_use]
    pub fn glass(&self) -> Glass<f32> {
        Glass { eta: self.eta, reflectance: self.factors.r.value.into(), transmittance: self.factors.t.value.into() }
    }
}

/// The generalized half vector m (m.z > 0) of the pair wo, wi for the interface of relative
/// IOR `eta_int`, whether the pair is a reflection, its η (the IOR of `wi`'s side over that of
/// `wo`'s side; 1 for reflection), and where it has one: each direction must see the side of
/// the microfacet that faces its own side of the surface (for transmission they lie on
/// opposite sides of the facet too).
#[inline(always)]
fn pair<F: Float>(eta_int: F, wo: V3<F>, wi: V3<F>) -> (V3<F>, F::Mask, F, F::Mask) {
    let (zero, one) = (F::splat(0.0), F::splat(1.0));
    let reflect = (wo.z * wi.z).gt(zero);
    let eta = select(reflect, one, select(wo.z.gt(zero), eta_int, one / eta_int));
    let h = wo + wi.scale(eta);
    let len = h.dot(h).sqrt();
    let m = h.scale(one.copysign(h.z) / len);
    let facing = !(wo.dot(m) * wo.z).le(zero) & !(wi.dot(m) * wi.z).le(zero);
    (m, reflect, eta, !wo.z.eq(zero) & !wi.z.eq(zero) & len.gt(zero) & len.is_finite() & facing)
}

/// [`RoughDielectric`]'s f cos θ_i in any lanes, the directions in the distribution's frame;
/// `importance` for photons (no division by η² on transmission):
/// reflection F D G / (4 |cos θ_o|), transmission
/// (1 − F) D G |wo·m| |wi·m| / (|cos θ_o| (wo·m + η wi·m)²) (Walter et al. 2007, eq. 21).
#[must_use]
#[inline(always)]
pub fn rough_dielectric_f_cos<F: Float>(
    md: &Facets<F>,
    glass: &Glass<F>,
    wo: V3<F>,
    wi: V3<F>,
    importance: bool,
) -> V3<F> {
    let (zero, one) = (F::splat(0.0), F::splat(1.0));
    let (m, reflect, eta, ok) = pair(glass.eta, wo, wi);
    let (d, g) = (md.d(m), md.g1(wo, m) * md.g1(wi, m));
    let f = fresnel_dielectric(wo.dot(m), glass.eta).r;
    let reflected = f * d * g / (F::splat(4.0) * wo.z.abs());
    let denom = wo.dot(m) + eta * wi.dot(m);
    let transmitted = (one - f) * d * g;
    let transmitted = if importance { transmitted * (eta * eta) } else { transmitted };
    let transmitted = transmitted * (wo.dot(m) * wi.dot(m)).abs() / (wo.z.abs() * denom * denom);
    let value = select(reflect, reflected, transmitted);
    let factor = V3::select(reflect, glass.reflectance, glass.transmittance);
    V3::select(ok & value.gt(zero) & value.is_finite(), factor.scale(value), V3::zero())
}

/// [`RoughDielectric`]'s density of `wi` in any lanes: F p(m) times the Jacobian of
/// reflection, 1 / (4 |wo·m|) (Walter et al. 2007, eq. 14), or (1 − F) p(m) times that of
/// refraction, η² |wi·m| / (wo·m + η wi·m)² (eq. 17); p(m) the visible-normal density from
/// `wo`'s side.
#[must_use]
#[inline(always)]
pub fn rough_dielectric_pdf<F: Float>(md: &Facets<F>, eta_int: F, wo: V3<F>, wi: V3<F>) -> F {
    let (zero, one) = (F::splat(0.0), F::splat(1.0));
    let (m, reflect, eta, ok) = pair(eta_int, wo, wi);
    let f = fresnel_dielectric(wo.dot(m), eta_int).r;
    let p_m = md.pdf(wo.scale(one.copysign(wo.z)), m);
    let reflected = f * p_m / (F::splat(4.0) * wo.dot(m).abs());
    let denom = wo.dot(m) + eta * wi.dot(m);
    let transmitted = (one - f) * p_m * eta * eta * wi.dot(m).abs() / (denom * denom);
    let p = select(reflect, reflected, transmitted);
    select(ok & p.is_finite(), p, zero)
}

/// [`RoughDielectric::sample`] with visible normals in any lanes: a visible normal of the side
/// `wo` lies on, then reflection with probability F (`u_lobe` < F), else refraction. Returns
/// wi, the weight (the factor times G₁(wi, m): F or 1 − F and D_wo cancel against the density;
/// times (η_i/η_t)² on radiance through the interface unless `importance`), the density, the
/// relative IOR crossed (1 on reflection), whether it reflected, and where it is a sample.
#[must_use]
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn rough_dielectric_sample<F: Float>(
    md: &Facets<F>,
    glass: &Glass<F>,
    wo: V3<F>,
    u_lobe: F,
    u0: F,
    u1: F,
    importance: bool,
) -> (V3<F>, V3<F>, F, F, F::Mask, F::Mask) {
    let (zero, one) = (F::splat(0.0), F::splat(1.0));
    let side = one.copysign(wo.z);
    let m = md.sample_visible(wo.scale(side), u0, u1);
    let c = wo.dot(m);
    let f = fresnel_dielectric(c, glass.eta);
    let reflect = u_lobe.lt(f.r);
    // Reflection about m, or Snell's law about m: wt = −(η_i/η_t) wo + ((η_i/η_t)(wo·m) + cos θ_t) m.
    let wr = m.scale(F::splat(2.0) * c) - wo;
    let wt = (wo.scale(-f.eta_ti) + m.scale(f.eta_ti * c + f.cos_theta_t)).normalize();
    let wi = V3::select(reflect, wr, wt);
    // The direction must lie on the side its lobe says.
    let same_side = (wi.z * wo.z).gt(zero);
    let on_its_side = (same_side & reflect) | (!same_side & !reflect);
    let pdf = rough_dielectric_pdf(md, glass.eta, wo, wi);
    let ok = !wo.z.eq(zero) & !(c * side).le(zero) & on_its_side & !wi.z.eq(zero) & pdf.gt(zero) & pdf.is_finite();
    let compression = if importance { one } else { select(reflect, one, f.eta_ti * f.eta_ti) };
    let factor = V3::select(reflect, glass.reflectance, glass.transmittance);
    let weight = factor.scale(md.g1(wi, m) * compression);
    (wi, weight, pdf, select(reflect, one, f.eta_it), reflect, ok)
}

impl BsdfModel for RoughDielectric {
    fn from_props(props: &Props) -> SceneResult<RoughDielectric> {
        let (distribution, roughness) = Microfacet::from_props_textured(props)?;
        let (eta, factors) = interface(props)?;
        Ok(RoughDielectric { distribution, eta, factors, roughness })
    }

    fn at(&self, p: &SurfacePoint) -> Option<RoughDielectric> {
        let uv = p.uv;
        let r = &self.roughness;
        (self.factors.is_textured() || r.varies(&self.distribution)).then(|| RoughDielectric {
            distribution: r.at(&self.distribution, p),
            eta: self.eta,
            factors: self.factors.at(uv),
            roughness: Roughness::default(),
        })
    }

    fn eval(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> Rgb {
        let md = &self.distribution;
        let (wo, wi) = (md.turn_in(wo).into(), md.turn_in(wi).into());
        rough_dielectric_f_cos(&md.facets(), &self.glass(), wo, wi, mode == TransportMode::Importance).into()
    }

    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        let md = &self.distribution;
        rough_dielectric_pdf(&md.facets(), self.eta, md.turn_in(wo).into(), md.turn_in(wi).into())
    }

    fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2, mode: TransportMode) -> Option<BsdfSample> {
        let md = &self.distribution;
        let lobe = |reflect| if reflect { Lobe::GlossyReflection } else { Lobe::GlossyTransmission };
        if md.sample_visible {
            let importance = mode == TransportMode::Importance;
            let (wi, weight, pdf, eta, reflect, ok) = rough_dielectric_sample(
                &md.facets(),
                &self.glass(),
                md.turn_in(wo).into(),
                u_lobe,
                u.x,
                u.y,
                importance,
            );
            let wi = md.turn_out(wi.into());
            return ok.then(|| BsdfSample { wi, weight: weight.into(), pdf, lobe: lobe(reflect), eta });
        }
        // All normals: the weight f cos / p.
        if wo.z == 0.0 {
            return None;
        }
        let side = wo.z.signum();
        let m = md.sample(wo * side, u);
        let c = wo.dot(m);
        if c * side <= 0.0 {
            return None;
        }
        let f = fresnel_dielectric(c, self.eta);
        let reflect = u_lobe < f.r;
        let wi = if reflect {
            2.0 * c * m - wo
        } else {
            // Snell's law about m, as in `rough_dielectric_sample`.
            (-f.eta_ti * wo + (f.eta_ti * c + f.cos_theta_t) * m).normalize()
        };
        if (wi.z * wo.z > 0.0) != reflect || wi.z == 0.0 {
            return None;
        }
        let pdf = self.pdf(wo, wi);
        if !(pdf > 0.0 && pdf.is_finite()) {
            return None;
        }
        let weight = self.eval(wo, wi, mode) * (1.0 / pdf);
        let eta = if reflect { 1.0 } else { f.eta_it };
        Some(BsdfSample { wi, weight, pdf, lobe: lobe(reflect), eta })
    }

    fn has_smooth_lobe(&self) -> bool {
        true
    }

    /// Never: photon mapping follows rough glass as it follows specular surfaces (above).
    fn is_smooth_at(&self, _wo: Vec3) -> bool {
        false
    }

    fn describe(&self) -> String {
        format!("{}, eta {}{}", self.roughness.describe(&self.distribution), self.eta, self.factors.describe())
    }
}
