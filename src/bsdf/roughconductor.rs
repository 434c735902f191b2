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
use super::microfacet::{Microfacet, Roughness};
use super::{BsdfModel, BsdfSample, Lobe, SurfacePoint, TransportMode, factor, reflect_about, short_rgb};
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
    /// The half vector of a reflection pair above the surface, or `None`.
    fn half(wo: Vec3, wi: Vec3) -> Option<Vec3> {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return None;
        }
        let h = wo + wi;
        let len = h.length();
        (len > 0.0).then(|| h / len)
    }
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
        let Some(m) = Self::half(wo, wi) else { return Rgb::ZERO };
        // f cos θ_i = F D G / (4 cos θ_o).
        let md = &self.distribution;
        let value = md.d(m) * md.g(wo, wi, m) / (4.0 * wo.z);
        if value.is_nan() || value <= 0.0 {
            return Rgb::ZERO;
        }
        fresnel_rgb(wo.dot(m), self.eta, self.k) * self.specular_reflectance.value * value
    }

    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        let Some(m) = Self::half(wo, wi) else { return 0.0 };
        // p(wi) = p(m) / (4 |wo·m|): the Jacobian of reflection (Walter et al. 2007, eq. 14).
        let dot = wo.dot(m);
        if dot <= 0.0 { 0.0 } else { self.distribution.pdf(wo, m) / (4.0 * dot) }
    }

    fn sample(&self, wo: Vec3, _u_lobe: f32, u: Vec2, _mode: TransportMode) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let md = &self.distribution;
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
        // Weight f cos θ_i / p: G₁(wi) F for visible normals, F G (wo·m) / (cos θ_o cos θ_m)
        // for all normals (the D's and the Jacobians cancel).
        let g = if md.sample_visible { md.g1(wi, m) } else { md.g(wo, wi, m) * dot / (wo.z * m.z) };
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
