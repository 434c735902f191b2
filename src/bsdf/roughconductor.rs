//! `roughconductor`: a rough metal, microfacet reflection with the conductor Fresnel term
//! (Walter et al. 2007): f = F(wo·m) D(m) G(wo, wi, m) / (4 |cos θ_o| |cos θ_i|) with m the
//! half vector. One-sided (black from the back), as in Mitsuba 3.
//!
//! ```xml
//! <bsdf type="roughconductor">
//!     <string name="distribution" value="ggx"/>    <!-- or "beckmann" (the default) -->
//!     <float name="alpha" value="0.2"/>             <!-- or alpha_u, alpha_v; default 0.1; or textures -->
//!     <string name="material" value="Au"/>         <!-- or eta/k as rgb; default "none" ("Cu" in 0.x files) -->
//!     <rgb name="specular_reflectance" value="1"/>  <!-- default 1; or a texture -->
//! </bsdf>
//! ```

use super::conductor::{conductor_ior, fresnel_rgb};
use super::fresnel::fresnel_conductor_rgb;
use super::microfacet::{Facets, Microfacet, Roughness};
use super::{BsdfModel, BsdfSample, Lobe, SurfacePoint, TransportMode, factor, reflect_about, short_rgb};
use crate::lane::{Float, V3, select};
use crate::math::{Rgb, Vec2, Vec3};
use crate::props::{Props, SceneResult};
use crate::spectrum::SpectrumUse;
use crate::texture::Param;

/// Microfacet conductor.
#[derive(Clone, Debug)]
pub struct RoughConductor {
    /// The microfacet distribution.
    pub distribution: Microfacet,
    /// Real part of the IOR.
    pub eta: Rgb,
    /// Imaginary part (absorption).
    pub k: Rgb,
    /// Extra multiplicative factor.
    pub specular_reflectance: Param,
    /// The roughness, where textures give it.
    pub roughness: Roughness,
}

impl RoughConductor {
    /// η, k and the specular reflectance (not textured, or looked up by `at`).
    fn metal(&self) -> Metal<f32> {
        self.metal_with(self.specular_reflectance.value)
    }

    /// η, k and the specular reflectance `specular` (a texture's value at a point).
    #[must_use]
    pub fn metal_with(&self, specular: Rgb) -> Metal<f32> {
        Metal { eta: self.eta.into(), k: self.k.into(), specular: specular.into() }
    }
}

/// A conductor's η, k and specular reflectance, in any lanes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Metal<F> {
    /// Real part of the IOR.
    pub eta: V3<F>,
    /// Imaginary part.
    pub k: V3<F>,
    /// The factor on the Fresnel term.
    pub specular: V3<F>,
}

/// The half vector of a reflection pair, and where it is one above the surface.
#[inline(always)]
fn half<F: Float>(wo: V3<F>, wi: V3<F>) -> (V3<F>, F::Mask) {
    let zero = F::splat(0.0);
    let h = wo + wi;
    let len = h.dot(h).sqrt();
    (V3::new(h.x / len, h.y / len, h.z / len), wo.z.gt(zero) & wi.z.gt(zero) & len.gt(zero))
}

/// [`RoughConductor`]'s f cos θ_i = F(wo·m) D(m) G(wo, wi, m) / (4 cos θ_o) in any lanes, the
/// directions in the distribution's frame.
#[must_use]
#[inline(always)]
pub fn rough_conductor_f_cos<F: Float>(md: &Facets<F>, metal: &Metal<F>, wo: V3<F>, wi: V3<F>) -> V3<F> {
    let (m, above) = half(wo, wi);
    let value = md.d(m) * (md.g1(wo, m) * md.g1(wi, m)) / (F::splat(4.0) * wo.z);
    let f = fresnel_conductor_rgb(wo.dot(m), metal.eta, metal.k) * metal.specular;
    // (Not where the value is NaN or not positive.)
    V3::select(above & value.gt(F::splat(0.0)), f.scale(value), V3::zero())
}

/// [`RoughConductor`]'s density of `wi` in any lanes: p(wi) = p(m) / (4 |wo·m|), the
/// Jacobian of reflection (Walter et al. 2007, eq. 14).
#[must_use]
#[inline(always)]
pub fn rough_conductor_pdf<F: Float>(md: &Facets<F>, wo: V3<F>, wi: V3<F>) -> F {
    let (m, above) = half(wo, wi);
    let dot = wo.dot(m);
    select(above & dot.gt(F::splat(0.0)), md.pdf(wo, m) / (F::splat(4.0) * dot), F::splat(0.0))
}

/// [`RoughConductor::sample`] with visible normals in any lanes: wi, the weight G₁(wi) F (the
/// D's and the Jacobians cancel), the density, and where it is a sample.
#[must_use]
#[inline(always)]
pub fn rough_conductor_sample<F: Float>(
    md: &Facets<F>,
    metal: &Metal<F>,
    wo: V3<F>,
    u0: F,
    u1: F,
) -> (V3<F>, V3<F>, F, F::Mask) {
    let zero = F::splat(0.0);
    let m = md.sample_visible(wo, u0, u1);
    let dot = wo.dot(m);
    // reflect_about: 2 (wo·m) m − wo.
    let wi = m.scale(F::splat(2.0) * dot) - wo;
    let pdf = md.pdf(wo, m) / (F::splat(4.0) * dot);
    let ok = wo.z.gt(zero) & wi.z.gt(zero) & dot.gt(zero) & pdf.gt(zero) & pdf.is_finite();
    let weight = (fresnel_conductor_rgb(dot, metal.eta, metal.k) * metal.specular).scale(md.g1(wi, m));
    (wi, weight, pdf, ok)
}

impl BsdfModel for RoughConductor {
    fn from_props(props: &Props) -> SceneResult<RoughConductor> {
        let (distribution, roughness) = Microfacet::from_props_textured(props)?;
        let specular_reflectance = props.get_param("specular_reflectance", Rgb::ONE, SpectrumUse::Reflectance)?;
        let (eta, k) = conductor_ior(props)?;
        Ok(RoughConductor { distribution, eta, k, specular_reflectance, roughness })
    }

    fn at(&self, p: &SurfacePoint) -> Option<RoughConductor> {
        let uv = p.uv;
        let (s, r) = (&self.specular_reflectance, &self.roughness);
        (s.is_textured() || r.varies(&self.distribution)).then(|| RoughConductor {
            distribution: r.at(&self.distribution, p),
            specular_reflectance: Param::constant(s.eval(uv)),
            roughness: Roughness::default(),
            ..self.clone()
        })
    }

    fn eval(&self, wo: Vec3, wi: Vec3, _mode: TransportMode) -> Rgb {
        let md = &self.distribution;
        rough_conductor_f_cos(&md.facets(), &self.metal(), md.turn_in(wo).into(), md.turn_in(wi).into()).into()
    }

    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        let md = &self.distribution;
        rough_conductor_pdf(&md.facets(), md.turn_in(wo).into(), md.turn_in(wi).into())
    }

    fn sample(&self, wo: Vec3, _u_lobe: f32, u: Vec2, _mode: TransportMode) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let md = &self.distribution;
        if md.sample_visible {
            let (wi, weight, pdf, ok) =
                rough_conductor_sample(&md.facets(), &self.metal(), md.turn_in(wo).into(), u.x, u.y);
            let wi = md.turn_out(wi.into());
            return ok.then(|| BsdfSample { wi, weight: weight.into(), pdf, lobe: Lobe::GlossyReflection, eta: 1.0 });
        }
        // All normals: weight F G (wo·m) / (cos θ_o cos θ_m) (the D's and the Jacobians cancel).
        let m = md.sample(wo, u);
        let wi = reflect_about(wo, m);
        let dot = wo.dot(m);
        if wi.z <= 0.0 || dot <= 0.0 {
            return None;
        }
        let pdf = md.pdf(wo, m) / (4.0 * dot);
        if !(pdf > 0.0 && pdf.is_finite()) {
            return None;
        }
        let g = md.g(wo, wi, m) * dot / (wo.z * m.z);
        let weight = fresnel_rgb(dot, self.eta, self.k) * self.specular_reflectance.value * g;
        Some(BsdfSample { wi, weight, pdf, lobe: Lobe::GlossyReflection, eta: 1.0 })
    }

    fn has_smooth_lobe(&self) -> bool {
        true
    }

    fn describe(&self) -> String {
        format!(
            "{}, eta {}, k {}{}",
            self.roughness.describe(&self.distribution),
            short_rgb(self.eta),
            short_rgb(self.k),
            factor("specular", &self.specular_reflectance)
        )
    }
}
