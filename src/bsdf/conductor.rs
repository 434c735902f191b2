//! `conductor`: a smooth metal, ideal specular reflection weighted by the exact conductor
//! Fresnel term. `material="none"` (the default) is a perfect mirror.
//!
//! ```xml
//! <bsdf type="conductor">
//!     <string name="material" value="Au"/>        <!-- or eta/k as rgb; default "none" ("Cu" in 0.x files) -->
//!     <rgb name="specular_reflectance" value="1"/>  <!-- default 1; or a texture -->
//! </bsdf>
//! ```

use super::fresnel::fresnel_conductor;
use super::{BsdfModel, BsdfSample, Lobe, SurfacePoint, TransportMode, factor, ior, reflect, short_rgb};
use crate::math::{Rgb, Vec2, Vec3};
use crate::props::{Props, SceneResult};
use crate::spectrum::SpectrumUse;
use crate::texture::Param;

/// Smooth conductor with complex IOR η + i k per channel.
#[derive(Clone, Debug)]
pub struct Conductor {
    /// Real part of the IOR.
    pub eta: Rgb,
    /// Imaginary part (absorption).
    pub k: Rgb,
    /// Extra multiplicative factor.
    pub specular_reflectance: Param,
}

impl Conductor {
    /// Reflectance F(θ) · specular_reflectance at cos θ.
    #[must_use]
    pub fn reflectance(&self, cos_theta: f32) -> Rgb {
        fresnel_rgb(cos_theta, self.eta, self.k) * self.specular_reflectance.value
    }
}

/// The conductor Fresnel term per channel: exactly 1 for the perfect mirror η = 0, k = 1
/// (`material="none"`, where the formula gives 1 at every angle, bitwise: a test in
/// `fresnel.rs`), without computing it.
#[inline]
pub(super) fn fresnel_rgb(cos_theta: f32, eta: Rgb, k: Rgb) -> Rgb {
    if eta == Rgb::ZERO && k == Rgb::ONE {
        return Rgb::ONE;
    }
    Rgb::new(
        fresnel_conductor(cos_theta, eta.r, k.r),
        fresnel_conductor(cos_theta, eta.g, k.g),
        fresnel_conductor(cos_theta, eta.b, k.b),
    )
}

/// A conductor's complex IOR (η, k): a named `material`, or `eta` and `k`, never both (as in
/// Mitsuba 3); `material="none"` is η = 0, k = 1, a perfect mirror. The default is "none", and
/// copper ("Cu") in Mitsuba 0.x files, as each version defines it.
pub(super) fn conductor_ior(props: &Props) -> SceneResult<(Rgb, Rgb)> {
    let default = if props.is_v0() && !props.has("eta") && !props.has("k") { "Cu" } else { "none" };
    let material = props.get_string("material", default)?;
    if props.has("eta") || props.has("k") || material == "none" {
        if material != "none" {
            return Err(props.error("material", "give either 'material' or eta/k, not both"));
        }
        // η = 0, k = 1: Fresnel = 1 at every angle.
        return Ok((
            props.get_color("eta", Rgb::ZERO, SpectrumUse::Emission)?,
            props.get_color("k", Rgb::ONE, SpectrumUse::Emission)?,
        ));
    }
    ior::conductor_ior(&material)
        .ok_or_else(|| props.error("material", format!("unknown conductor material '{material}'")))
}

impl BsdfModel for Conductor {
    fn from_props(props: &Props) -> SceneResult<Conductor> {
        let specular_reflectance = props.get_param("specular_reflectance", Rgb::ONE, SpectrumUse::Reflectance)?;
        let (eta, k) = conductor_ior(props)?;
        Ok(Conductor { eta, k, specular_reflectance })
    }

    fn at(&self, p: &SurfacePoint) -> Option<Conductor> {
        let uv = p.uv;
        let s = &self.specular_reflectance;
        s.is_textured().then(|| Conductor { specular_reflectance: Param::constant(s.eval(uv)), ..self.clone() })
    }

    fn describe(&self) -> String {
        format!(
            "eta {}, k {}{}",
            short_rgb(self.eta),
            short_rgb(self.k),
            factor("specular", &self.specular_reflectance)
        )
    }

    fn sample(&self, wo: Vec3, _u_lobe: f32, _u: Vec2, _mode: TransportMode) -> Option<BsdfSample> {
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
