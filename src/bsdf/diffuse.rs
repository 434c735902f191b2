//! `diffuse`: Lambertian reflection, one-sided (black from the back, as in Mitsuba). The
//! reflectance may be a texture.
//!
//! ```xml
//! <bsdf type="diffuse">
//!     <rgb name="reflectance" value="0.75, 0.75, 0.75"/>  <!-- default 0.5; or a texture -->
//! </bsdf>
//! ```

use super::{BsdfModel, BsdfSample, Lobe, SurfacePoint, TransportMode};
use crate::math::{INV_PI, Rgb, Vec2, Vec3, warp};
use crate::props::{Props, SceneResult};
use crate::spectrum::SpectrumUse;
use crate::texture::Texture;
use std::sync::Arc;

/// Lambertian BRDF f = ρ/π.
#[derive(Clone, Debug)]
pub struct Diffuse {
    /// Albedo ρ (where `texture` is given: its mean, for reports).
    pub reflectance: Rgb,
    /// ρ over the surface, resolved at each hit by [`BsdfModel::at`].
    pub texture: Option<Arc<Texture>>,
}

impl BsdfModel for Diffuse {
    fn from_props(props: &Props) -> SceneResult<Diffuse> {
        // Mitsuba 0.x also reads `diffuseReflectance`.
        let name =
            if props.is_v0() && props.given("diffuse_reflectance") { "diffuse_reflectance" } else { "reflectance" };
        let t = props.get_texture(name, Rgb::splat(0.5), SpectrumUse::Reflectance)?;
        if t.max_value() > 1.0 {
            return Err(props.invalid(name, "must lie in [0, 1]"));
        }
        Ok(match t.constant() {
            Some(c) => Diffuse::new(c),
            None => Diffuse { reflectance: t.mean(), texture: Some(Arc::new(t)) },
        })
    }

    fn at(&self, p: &SurfacePoint) -> Option<Diffuse> {
        let uv = p.uv;
        self.texture.as_ref().map(|t| Diffuse::new(t.eval(uv)))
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
        match &self.texture {
            Some(t) => format!("reflectance {}", t.describe()),
            None => {
                let c = self.reflectance;
                format!("reflectance ({}, {}, {})", c.r, c.g, c.b)
            }
        }
    }
}

impl Diffuse {
    /// A constant albedo ρ.
    #[must_use]
    pub fn new(reflectance: Rgb) -> Diffuse {
        Diffuse { reflectance, texture: None }
    }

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
