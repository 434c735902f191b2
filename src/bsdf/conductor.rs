//! `conductor`: a smooth metal, ideal specular reflection weighted by the exact conductor
//! Fresnel term. `material="none"` (the default) is a perfect mirror.
//!
//! ```xml
//! <bsdf type="conductor">
//!     <string name="material" value="Au"/>        <!-- or eta/k as rgb; default "none" -->
//!     <rgb name="specular_reflectance" value="1"/>  <!-- default 1 -->
//! </bsdf>
//! ```

use super::fresnel::fresnel_conductor;
use super::{BsdfSample, Lobe, reflect};
use crate::math::{Rgb, Vec3};

/// Smooth conductor with complex IOR η + i k per channel.
#[derive(Clone, Debug)]
pub struct Conductor {
    /// Real part of the IOR.
    pub eta: Rgb,
    /// Imaginary part (absorption).
    pub k: Rgb,
    /// Extra multiplicative factor.
    pub specular_reflectance: Rgb,
}

impl Conductor {
    /// Reflectance F(θ) · specular_reflectance at cos θ.
    #[must_use]
    pub fn reflectance(&self, cos_theta: f32) -> Rgb {
        let f = Rgb::new(
            fresnel_conductor(cos_theta, self.eta.r, self.k.r),
            fresnel_conductor(cos_theta, self.eta.g, self.k.g),
            fresnel_conductor(cos_theta, self.eta.b, self.k.b),
        );
        f * self.specular_reflectance
    }

    pub(super) fn sample(&self, wo: Vec3) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        // Delta reflection: weight = F(θ) (the pdf cancels the delta).
        Some(BsdfSample {
            wi: reflect(wo),
            weight: self.reflectance(wo.z),
            pdf: 1.0,
            lobe: Lobe::SpecularReflection,
            eta: 1.0,
        })
    }
}
