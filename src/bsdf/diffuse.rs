//! `diffuse`: Lambertian reflection, one-sided (black from the back, as in Mitsuba).
//!
//! ```xml
//! <bsdf type="diffuse">
//!     <rgb name="reflectance" value="0.75, 0.75, 0.75"/>  <!-- default 0.5 -->
//! </bsdf>
//! ```

use super::{BsdfSample, Lobe};
use crate::math::{INV_PI, Rgb, Vec2, Vec3, warp};

/// Lambertian BRDF f = ρ/π.
#[derive(Clone, Copy, Debug)]
pub struct Diffuse {
    /// Albedo ρ.
    pub reflectance: Rgb,
}

impl Diffuse {
    pub(crate) fn eval(&self, wo: Vec3, wi: Vec3) -> Rgb {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Rgb::ZERO;
        }
        // f cos θ_i = ρ/π cos θ_i.
        self.reflectance * (INV_PI * wi.z)
    }

    pub(crate) fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z <= 0.0 { 0.0 } else { warp::cosine_hemisphere_pdf(wi) }
    }

    pub(crate) fn sample(&self, wo: Vec3, u: Vec2) -> Option<BsdfSample> {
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
