//! `dielectric` (a smooth interface between two indices of refraction) and `thindielectric`
//! (a thin sheet: reflection and straight-through transmission).
//!
//! ```xml
//! <bsdf type="dielectric">
//!     <float name="int_ior" value="1.5"/>   <!-- or a name such as "bk7" (default) -->
//!     <string name="ext_ior" value="air"/>  <!-- default "air" -->
//! </bsdf>
//! ```

use super::fresnel::fresnel_dielectric;
use super::{BsdfModel, BsdfSample, Lobe, TransportMode, ior, reflect};
use crate::math::{Rgb, Vec2, Vec3};
use crate::props::{Props, SceneResult};
use crate::spectrum::SpectrumUse;

/// η = int_ior / ext_ior and the two factors, as `dielectric` and `thindielectric` read them.
pub(super) fn interface(props: &Props) -> SceneResult<(f32, Rgb, Rgb)> {
    let eta = ior::relative_ior(props, "bk7")?;
    let r = props.get_color("specular_reflectance", Rgb::ONE, SpectrumUse::Reflectance)?;
    let t = props.get_color("specular_transmittance", Rgb::ONE, SpectrumUse::Reflectance)?;
    Ok((eta, r, t))
}

/// Smooth dielectric with relative IOR `eta` = int_ior / ext_ior.
#[derive(Clone, Debug)]
pub struct Dielectric {
    /// η_int / η_ext.
    pub eta: f32,
    /// Factor on reflection.
    pub specular_reflectance: Rgb,
    /// Factor on transmission.
    pub specular_transmittance: Rgb,
}

impl BsdfModel for Dielectric {
    fn from_props(props: &Props) -> SceneResult<Dielectric> {
        let (eta, specular_reflectance, specular_transmittance) = interface(props)?;
        Ok(Dielectric { eta, specular_reflectance, specular_transmittance })
    }

    fn describe(&self) -> String {
        format!("eta {}", self.eta)
    }

    fn sample(&self, wo: Vec3, u_lobe: f32, _u: Vec2, mode: TransportMode) -> Option<BsdfSample> {
        let f = fresnel_dielectric(wo.z, self.eta);
        // Choose reflection with probability R, transmission with 1 − R: weights are then 1.
        if u_lobe < f.r {
            return Some(BsdfSample {
                wi: reflect(wo),
                weight: self.specular_reflectance,
                pdf: f.r,
                lobe: Lobe::SpecularReflection,
                eta: 1.0,
            });
        }
        // Refracted direction: wt = −(η_i/η_t) wo⊥ + cos θ_t n.
        let wi = Vec3::new(-f.eta_ti * wo.x, -f.eta_ti * wo.y, f.cos_theta_t).normalize();
        let mut weight = self.specular_transmittance;
        if mode == TransportMode::Radiance {
            // Radiance is compressed into the denser medium: L_t = (η_i/η_t)² L_i (Veach 1997, eq. 5.12).
            weight *= f.eta_ti * f.eta_ti;
        }
        Some(BsdfSample { wi, weight, pdf: 1.0 - f.r, lobe: Lobe::SpecularTransmission, eta: f.eta_it })
    }
}

/// Thin dielectric sheet: inter-reflections inside the sheet summed in closed form.
#[derive(Clone, Debug)]
pub struct ThinDielectric {
    /// η_int / η_ext.
    pub eta: f32,
    /// Factor on reflection.
    pub specular_reflectance: Rgb,
    /// Factor on transmission.
    pub specular_transmittance: Rgb,
}

impl ThinDielectric {
    /// Total reflectance of the sheet at cos θ: R' = R + (1−R)² R / (1 − R²) = 2R / (1 + R).
    #[must_use]
    pub fn reflectance(&self, cos_theta: f32) -> f32 {
        let r = fresnel_dielectric(cos_theta.abs(), self.eta).r;
        if r < 1.0 { r + (1.0 - r) * (1.0 - r) * r / (1.0 - r * r) } else { 1.0 }
    }
}

impl BsdfModel for ThinDielectric {
    fn from_props(props: &Props) -> SceneResult<ThinDielectric> {
        let (eta, specular_reflectance, specular_transmittance) = interface(props)?;
        Ok(ThinDielectric { eta, specular_reflectance, specular_transmittance })
    }

    fn describe(&self) -> String {
        format!("eta {}", self.eta)
    }

    fn sample(&self, wo: Vec3, u_lobe: f32, _u: Vec2, _mode: TransportMode) -> Option<BsdfSample> {
        let r = self.reflectance(wo.z);
        if u_lobe < r {
            return Some(BsdfSample {
                wi: reflect(wo),
                weight: self.specular_reflectance,
                pdf: r,
                lobe: Lobe::SpecularReflection,
                eta: 1.0,
            });
        }
        // Straight through: the two refractions cancel, and so do their η² factors.
        Some(BsdfSample {
            wi: -wo,
            weight: self.specular_transmittance,
            pdf: 1.0 - r,
            lobe: Lobe::SpecularTransmission,
            eta: 1.0,
        })
    }
}
