//! `diffuse`: Lambertian reflection, one-sided (black from the back, as in Mitsuba).
//!
//! ```xml
//! <bsdf type="diffuse">
//!     <rgb name="reflectance" value="0.75, 0.75, 0.75"/>  <!-- default 0.5 -->
//! </bsdf>
//! ```

use super::{BsdfModel, BsdfSample, Lobe, TransportMode};
use crate::math::{INV_PI, Rgb, Vec2, Vec3, warp};
use crate::props::{Props, SceneResult};
use crate::spectrum::SpectrumUse;

/// Lambertian BRDF f = ρ/π.
#[derive(Clone, Copy, Debug)]
pub struct Diffuse {
    /// Albedo ρ.
    pub reflectance: Rgb,
}

impl BsdfModel for Diffuse {
    fn from_props(props: &Props) -> SceneResult<Diffuse> {
        Ok(Diffuse { reflectance: props.get_color("reflectance", Rgb::splat(0.5), SpectrumUse::Reflectance)? })
    }

    fn eval(&self, wo: Vec3, wi: Vec3, _mode: TransportMode) -> Rgb {
        self.f_cos(wo, wi)
    }

    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        self.cosine_pdf(wo, wi)
    }

    fn sample(&self, wo: Vec3, _u_lobe: f32, u: Vec2, _mode: TransportMode) -> Option<BsdfSample> {
        self.sample_cosine(wo, u)
    }

    fn has_smooth_lobe(&self) -> bool {
        true
    }

    fn describe(&self) -> String {
        let c = self.reflectance;
        format!("reflectance ({}, {}, {})", c.r, c.g, c.b)
    }
}

impl Diffuse {
    /// f cos θ_i.
    #[inline]
    pub(crate) fn f_cos(&self, wo: Vec3, wi: Vec3) -> Rgb {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Rgb::ZERO;
        }
        // f cos θ_i = ρ/π cos θ_i.
        self.reflectance * (INV_PI * wi.z)
    }

    /// The cosine-weighted density.
    #[inline]
    pub(crate) fn cosine_pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z <= 0.0 { 0.0 } else { warp::cosine_hemisphere_pdf(wi) }
    }

    /// Cosine-weighted sampling.
    #[inline]
    pub(crate) fn sample_cosine(&self, wo: Vec3, u: Vec2) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let wi = warp::square_to_cosine_hemisphere(u);
        let pdf = warp::cosine_hemisphere_pdf(wi);
        if pdf <= 0.0 {
            return None;
        }
        // (ρ/π cos θ) / (cos θ/π) = ρ.
        Some(BsdfSample { wi, weight: self.reflectance, pdf, lobe: Lobe::DiffuseReflection, eta: 1.0 })
    }
}
