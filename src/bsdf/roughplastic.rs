//! `roughplastic`: a diffuse base under a rough dielectric coating, Mitsuba 3's model. A
//! glossy lobe (the coating's microfacet reflection with the dielectric Fresnel term) plus a
//! diffuse one, weakened by the coating's rough transmittance on the way in and out:
//!
//! f cos θ_i = F D G / (4 cos θ_o) · ρ_s + ρ' / (π η²) · T(θ_o) T(θ_i) cos θ_i,
//! ρ' = ρ_d / (1 − F_int) (or ρ_d / (1 − ρ_d F_int) with `nonlinear`),
//!
//! T(θ) the coating's directional transmittance and F_int its hemispherical reflectance seen
//! from inside, both computed at load by [`Microfacet::dielectric_energy`]. As in Mitsuba 3,
//! T is tabulated at 64 values of cos θ and interpolated linearly, and F_int is twice the mean
//! of R_int(μ) μ over those 64 values. Isotropic roughness only, as in Mitsuba.
//!
//! ```xml
//! <bsdf type="roughplastic">
//!     <string name="distribution" value="ggx"/>          <!-- or "beckmann" (the default) -->
//!     <float name="alpha" value="0.1"/>                   <!-- default 0.1 -->
//!     <float name="int_ior" value="1.5"/>                 <!-- default "polypropylene" -->
//!     <rgb name="diffuse_reflectance" value="0.2, 0.4, 0.8"/>  <!-- default 0.5; or a texture -->
//!     <rgb name="specular_reflectance" value="1"/>        <!-- default 1; or a texture -->
//!     <boolean name="nonlinear" value="false"/>           <!-- default false -->
//! </bsdf>
//! ```

use super::fresnel::fresnel_dielectric;
use super::microfacet::Microfacet;
use super::{BsdfModel, BsdfSample, Lobe, SurfacePoint, TransportMode, factor, ior, reflect_about};
use crate::math::{INV_PI, Rgb, Vec2, Vec3, warp};
use crate::props::{Props, SceneResult};
use crate::spectrum::SpectrumUse;
use crate::texture::Param;
use std::sync::Arc;

/// Points of the transmittance table over cos θ ∈ [0, 1].
const TABLE: usize = 64;

/// Diffuse base under a rough dielectric coating.
#[derive(Clone, Debug)]
pub struct RoughPlastic {
    /// The coating's microfacet distribution.
    pub distribution: Microfacet,
    /// η = int_ior / ext_ior.
    pub eta: f32,
    /// ρ_d.
    pub diffuse_reflectance: Param,
    /// ρ_s.
    pub specular_reflectance: Param,
    /// Internal scattering shifts colours (ρ_d / (1 − ρ_d F_int)).
    pub nonlinear: bool,
    /// The share of samples given to the glossy lobe, before the Fresnel weighting.
    specular_weight: f32,
    /// T(cos θ) at cos θ = i / 63.
    transmittance: Arc<[f32; TABLE]>,
    /// F_int.
    internal_reflectance: f32,
}

impl RoughPlastic {
    /// The model for the given parameters (the tables computed here).
    #[must_use]
    pub fn new(distribution: Microfacet, eta: f32, diffuse: Rgb, specular: Rgb, nonlinear: bool) -> RoughPlastic {
        let mut transmittance = [0.0f32; TABLE];
        let mut internal = 0.0f64;
        for (i, t) in transmittance.iter_mut().enumerate() {
            let mu = (i as f32 / (TABLE - 1) as f32).max(1e-6);
            *t = distribution.dielectric_energy(mu, eta).1;
            internal += f64::from(distribution.dielectric_energy(mu, 1.0 / eta).0 * mu);
        }
        let (d, s) = (diffuse.mean(), specular.mean());
        let specular_weight = if d + s > 0.0 { s / (d + s) } else { 0.5 };
        RoughPlastic {
            distribution,
            eta,
            diffuse_reflectance: Param::constant(diffuse),
            specular_reflectance: Param::constant(specular),
            nonlinear,
            specular_weight,
            transmittance: Arc::new(transmittance),
            internal_reflectance: (2.0 * internal / TABLE as f64) as f32,
        }
    }

    /// The model with these reflectances (the lobe weights and tables kept).
    fn with_textures(self, diffuse: Param, specular: Param) -> RoughPlastic {
        RoughPlastic { diffuse_reflectance: diffuse, specular_reflectance: specular, ..self }
    }

    /// T(cos θ), interpolated linearly in the table.
    fn t(&self, cos_theta: f32) -> f32 {
        let x = cos_theta.clamp(0.0, 1.0) * (TABLE - 1) as f32;
        let i = (x as usize).min(TABLE - 2);
        let w = x - i as f32;
        (1.0 - w) * self.transmittance[i] + w * self.transmittance[i + 1]
    }

    /// The probability of sampling the glossy lobe at `wo`: its Fresnel share, weighted.
    fn specular_probability(&self, wo: Vec3) -> f32 {
        let t = self.t(wo.z);
        let (s, d) = ((1.0 - t) * self.specular_weight, t * (1.0 - self.specular_weight));
        if s + d > 0.0 { s / (s + d) } else { 0.0 }
    }

    /// ρ' of the diffuse lobe.
    fn diffuse_albedo(&self) -> Rgb {
        let rho = self.diffuse_reflectance.value;
        let f = self.internal_reflectance;
        if self.nonlinear { rho.map(|c| c / (1.0 - c * f)) } else { rho * (1.0 / (1.0 - f)) }
    }
}

impl BsdfModel for RoughPlastic {
    fn from_props(props: &Props) -> SceneResult<RoughPlastic> {
        let distribution = Microfacet::from_props(props)?;
        if distribution.alpha_u != distribution.alpha_v {
            return Err(props.error("alpha_u", "roughplastic takes an isotropic roughness ('alpha'), as in Mitsuba"));
        }
        let eta = ior::relative_ior(props, "polypropylene")?;
        if eta == 1.0 {
            return Err(props.error("int_ior", "the interior and exterior indices of refraction must differ"));
        }
        let d = props.get_param("diffuse_reflectance", Rgb::splat(0.5), SpectrumUse::Reflectance)?;
        let s = props.get_param("specular_reflectance", Rgb::ONE, SpectrumUse::Reflectance)?;
        let nonlinear = props.get_bool("nonlinear", false)?;
        // The lobe weights come from the textures' means, as in Mitsuba 3.
        Ok(RoughPlastic::new(distribution, eta, d.value, s.value, nonlinear).with_textures(d, s))
    }

    fn at(&self, p: &SurfacePoint) -> Option<RoughPlastic> {
        let uv = p.uv;
        let (d, s) = (&self.diffuse_reflectance, &self.specular_reflectance);
        (d.is_textured() || s.is_textured()).then(|| {
            let (d, s) = (Param::constant(d.eval(uv)), Param::constant(s.eval(uv)));
            self.clone().with_textures(d, s)
        })
    }

    fn eval(&self, wo: Vec3, wi: Vec3, _mode: TransportMode) -> Rgb {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Rgb::ZERO;
        }
        let m = (wo + wi).normalize();
        let md = &self.distribution;
        // Glossy: F D G / (4 cos θ_o) ρ_s.
        let glossy = fresnel_dielectric(wo.dot(m), self.eta).r * md.d(m) * md.g(wo, wi, m) / (4.0 * wo.z);
        // Diffuse: ρ' / (π η²) T(θ_o) T(θ_i) cos θ_i.
        let diffuse = INV_PI / (self.eta * self.eta) * self.t(wo.z) * self.t(wi.z) * wi.z;
        let glossy = if glossy.is_finite() { glossy.max(0.0) } else { 0.0 };
        self.specular_reflectance.value * glossy + self.diffuse_albedo() * diffuse
    }

    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        let m = (wo + wi).normalize();
        let dot = wo.dot(m);
        let glossy = if dot > 0.0 { self.distribution.pdf(wo, m) / (4.0 * dot) } else { 0.0 };
        let p = self.specular_probability(wo);
        p * glossy + (1.0 - p) * warp::cosine_hemisphere_pdf(wi)
    }

    fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2, mode: TransportMode) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let (wi, lobe) = if u_lobe < self.specular_probability(wo) {
            (reflect_about(wo, self.distribution.sample(wo, u)), Lobe::GlossyReflection)
        } else {
            (warp::square_to_cosine_hemisphere(u), Lobe::DiffuseReflection)
        };
        // The mixture's density and value (both lobes can reach wi).
        let pdf = self.pdf(wo, wi);
        if !(pdf > 0.0 && pdf.is_finite()) {
            return None;
        }
        let weight = self.eval(wo, wi, mode) / pdf;
        Some(BsdfSample { wi, weight, pdf, lobe, eta: 1.0 })
    }

    fn has_smooth_lobe(&self) -> bool {
        true
    }

    fn describe(&self) -> String {
        format!(
            "{}, eta {}, diffuse {}{}{}",
            self.distribution.describe(),
            self.eta,
            self.diffuse_reflectance.describe(),
            factor("specular", &self.specular_reflectance),
            if self.nonlinear { ", nonlinear" } else { "" }
        )
    }
}
