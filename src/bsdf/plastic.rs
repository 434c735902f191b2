//! `plastic`: a diffuse base under a smooth dielectric coating, Mitsuba 3's model. The coating
//! reflects ideally (a delta lobe, weight F(θ_o) ρ_s); the rest enters, scatters diffusely, and
//! leaves through the coating:
//!
//! f cos θ_i = ρ' / (π η²) (1 − F(θ_o)) (1 − F(θ_i)) cos θ_i, ρ' = ρ_d / (1 − F_dr,int)
//! (ρ_d / (1 − ρ_d F_dr,int) with `nonlinear`),
//!
//! F_dr,int the coating's diffuse reflectance from inside ([`fresnel_diffuse_reflectance`] of
//! 1/η, by the fits Mitsuba uses). The lobe is chosen with probability ∝ F ρ̄_s and (1 − F) ρ̄_d.
//!
//! ```xml
//! <bsdf type="plastic">
//!     <rgb name="diffuse_reflectance" value="0.94, 0.27, 0.36"/>  <!-- default 0.5; or a texture -->
//!     <float name="int_ior" value="1.9"/>                         <!-- default "polypropylene" -->
//!     <rgb name="specular_reflectance" value="1"/>                <!-- default 1; or a texture -->
//!     <boolean name="nonlinear" value="false"/>                   <!-- default false -->
//! </bsdf>
//! ```

use super::fresnel::{fresnel_dielectric, fresnel_diffuse_reflectance};
use super::{BsdfModel, BsdfSample, Lobe, SurfacePoint, TransportMode, factor, ior, reflect};
use crate::math::{INV_PI, Rgb, Vec2, Vec3, warp};
use crate::props::{Props, SceneResult};
use crate::spectrum::SpectrumUse;
use crate::texture::Param;

/// Diffuse base under a smooth dielectric coating.
#[derive(Clone, Debug)]
pub struct Plastic {
    /// η = int_ior / ext_ior.
    pub eta: f32,
    /// ρ_d.
    pub diffuse_reflectance: Param,
    /// ρ_s.
    pub specular_reflectance: Param,
    /// Internal scattering shifts colours.
    pub nonlinear: bool,
    /// F_dr of the coating seen from inside.
    fdr_int: f32,
    /// The share of samples given to the coating's reflection, before the Fresnel weighting.
    specular_weight: f32,
}

impl Plastic {
    /// The model for the given parameters.
    #[must_use]
    pub fn new(eta: f32, diffuse: Rgb, specular: Rgb, nonlinear: bool) -> Plastic {
        let (d, s) = (diffuse.mean(), specular.mean());
        Plastic {
            eta,
            diffuse_reflectance: Param::constant(diffuse),
            specular_reflectance: Param::constant(specular),
            nonlinear,
            fdr_int: fresnel_diffuse_reflectance(1.0 / eta),
            specular_weight: if d + s > 0.0 { s / (d + s) } else { 0.5 },
        }
    }

    /// The model with these reflectances (the lobe weights kept).
    fn with_textures(self, diffuse: Param, specular: Param) -> Plastic {
        Plastic { diffuse_reflectance: diffuse, specular_reflectance: specular, ..self }
    }

    /// The probability of the coating's reflection at `wo` (cos θ_o > 0).
    fn specular_probability(&self, cos_o: f32) -> f32 {
        let f = fresnel_dielectric(cos_o, self.eta).r;
        let (s, d) = (f * self.specular_weight, (1.0 - f) * (1.0 - self.specular_weight));
        if s + d > 0.0 { s / (s + d) } else { 0.0 }
    }
}

impl BsdfModel for Plastic {
    fn from_props(props: &Props) -> SceneResult<Plastic> {
        let eta = ior::relative_ior(props, "polypropylene")?;
        let d = props.get_param("diffuse_reflectance", Rgb::splat(0.5), SpectrumUse::Reflectance)?;
        let s = props.get_param("specular_reflectance", Rgb::ONE, SpectrumUse::Reflectance)?;
        let nonlinear = props.get_bool("nonlinear", false)?;
        // The lobe weights come from the textures' means, as in Mitsuba 3.
        Ok(Plastic::new(eta, d.value, s.value, nonlinear).with_textures(d, s))
    }

    fn at(&self, p: &SurfacePoint) -> Option<Plastic> {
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
        let (f_o, f_i) = (fresnel_dielectric(wo.z, self.eta).r, fresnel_dielectric(wi.z, self.eta).r);
        let rho = self.diffuse_reflectance.value;
        let rho = if self.nonlinear { rho.map(|c| c / (1.0 - c * self.fdr_int)) } else { rho / (1.0 - self.fdr_int) };
        // ρ'/(π η²) (1 − F_o)(1 − F_i) cos θ_i.
        rho * (INV_PI * wi.z * (1.0 - f_o) * (1.0 - f_i) / (self.eta * self.eta))
    }

    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        (1.0 - self.specular_probability(wo.z)) * warp::cosine_hemisphere_pdf(wi)
    }

    fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2, mode: TransportMode) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let p = self.specular_probability(wo.z);
        if u_lobe < p {
            // The coating's mirror reflection: weight F ρ_s / p.
            let f = fresnel_dielectric(wo.z, self.eta).r;
            let weight = self.specular_reflectance.value * (f / p);
            return Some(BsdfSample { wi: reflect(wo), weight, pdf: p, lobe: Lobe::SpecularReflection, eta: 1.0 });
        }
        let wi = warp::square_to_cosine_hemisphere(u);
        let pdf = self.pdf(wo, wi);
        if pdf.is_nan() || pdf <= 0.0 {
            return None;
        }
        Some(BsdfSample { wi, weight: self.eval(wo, wi, mode) / pdf, pdf, lobe: Lobe::DiffuseReflection, eta: 1.0 })
    }

    fn has_smooth_lobe(&self) -> bool {
        true
    }

    fn smooth_probability(&self, wo: Vec3) -> f32 {
        if wo.z > 0.0 { 1.0 - self.specular_probability(wo.z) } else { 0.0 }
    }

    fn describe(&self) -> String {
        format!(
            "eta {}, diffuse {}{}{}",
            self.eta,
            self.diffuse_reflectance.describe(),
            factor("specular", &self.specular_reflectance),
            if self.nonlinear { ", nonlinear" } else { "" }
        )
    }
}
