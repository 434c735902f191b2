//! `dielectric` (a smooth interface between two indices of refraction) and `thindielectric`
//! (a thin sheet: reflection and straight-through transmission).
//!
//! ```xml
//! <bsdf type="dielectric">
//!     <float name="int_ior" value="1.5"/>   <!-- or a name such as "bk7" (default) -->
//!     <string name="ext_ior" value="air"/>  <!-- default "air" -->
//!     <rgb name="specular_reflectance" value="1"/>    <!-- default 1; or a texture -->
//!     <rgb name="specular_transmittance" value="1"/>  <!-- default 1; or a texture -->
//! </bsdf>
//! ```

use super::fresnel::{DielectricFresnel, fresnel_dielectric};
use super::{BsdfModel, BsdfSample, Lobe, SurfacePoint, TransportMode, factor, ior, reflect};
use crate::lane::{Float, V3, select};
use crate::math::{Rgb, Vec2, Vec3};
use crate::props::{Props, SceneResult};
use crate::spectrum::SpectrumUse;
use crate::texture::Param;

/// η = int_ior / ext_ior and the two factors, as `dielectric` and `thindielectric` read them.
pub(super) fn interface(props: &Props) -> SceneResult<(f32, Factors)> {
    let eta = ior::relative_ior(props, "bk7")?;
    let r = props.get_param("specular_reflectance", Rgb::ONE, SpectrumUse::Reflectance)?;
    let t = props.get_param("specular_transmittance", Rgb::ONE, SpectrumUse::Reflectance)?;
    Ok((eta, Factors { r, t }))
}

/// The factors on a dielectric's reflection and transmission (`specular_reflectance`,
/// `specular_transmittance`), colours or textures.
#[derive(Clone, Debug)]
pub struct Factors {
    /// On reflection.
    pub r: Param,
    /// On transmission.
    pub t: Param,
}

impl Factors {
    /// Both 1: the physical interface.
    #[must_use]
    pub fn one() -> Factors {
        Factors { r: Param::constant(Rgb::ONE), t: Param::constant(Rgb::ONE) }
    }

    /// True where a texture gives one of them.
    #[must_use]
    pub fn is_textured(&self) -> bool {
        self.r.is_textured() || self.t.is_textured()
    }

    /// The factors at `uv`.
    #[must_use]
    pub fn at(&self, uv: Vec2) -> Factors {
        Factors { r: Param::constant(self.r.eval(uv)), t: Param::constant(self.t.eval(uv)) }
    }

    /// The factors other than 1, for `describe`.
    #[must_use]
    pub fn describe(&self) -> String {
        format!("{}{}", factor("reflectance", &self.r), factor("transmittance", &self.t))
    }
}

/// Smooth dielectric with relative IOR `eta` = int_ior / ext_ior.
#[derive(Clone, Debug)]
pub struct Dielectric {
    /// η_int / η_ext.
    pub eta: f32,
    /// Factors on reflection and transmission.
    pub factors: Factors,
}

impl BsdfModel for Dielectric {
    fn from_props(props: &Props) -> SceneResult<Dielectric> {
        let (eta, factors) = interface(props)?;
        Ok(Dielectric { eta, factors })
    }

    fn at(&self, p: &SurfacePoint) -> Option<Dielectric> {
        let uv = p.uv;
        self.factors.is_textured().then(|| Dielectric { eta: self.eta, factors: self.factors.at(uv) })
    }

    fn describe(&self) -> String {
        format!("eta {}{}", self.eta, self.factors.describe())
    }

    fn sample(&self, wo: Vec3, u_lobe: f32, _u: Vec2, mode: TransportMode) -> Option<BsdfSample> {
        let (reflected, wi, f) = dielectric_lobe(wo.into(), self.eta, u_lobe);
        if reflected {
            return Some(BsdfSample {
                wi: wi.into(),
                weight: self.factors.r.value,
                pdf: f.r,
                lobe: Lobe::SpecularReflection,
                eta: 1.0,
            });
        }
        let mut weight = self.factors.t.value;
        if mode == TransportMode::Radiance {
            weight *= radiance_compression(f);
        }
        Some(BsdfSample { wi: wi.into(), weight, pdf: 1.0 - f.r, lobe: Lobe::SpecularTransmission, eta: f.eta_it })
    }
}

/// [`Dielectric::sample`]'s lobe in any lanes: reflection with probability R (where
/// `u_lobe` < R), else transmission, so that the weights are the factors alone. Returns
/// whether it reflected, the direction and the Fresnel terms.
#[inline(always)]
pub(crate) fn dielectric_lobe<F: Float>(wo: V3<F>, eta: F, u_lobe: F) -> (F::Mask, V3<F>, DielectricFresnel<F>) {
    let f = fresnel_dielectric(wo.z, eta);
    let reflected = u_lobe.lt(f.r);
    // Refracted direction: wt = −(η_i/η_t) wo⊥ + cos θ_t n.
    let wt = V3::new(-f.eta_ti * wo.x, -f.eta_ti * wo.y, f.cos_theta_t);
    let wt = wt.normalize_or(wt);
    (reflected, V3::select(reflected, V3::new(-wo.x, -wo.y, wo.z), wt), f)
}

/// The factor on radiance carried through the interface: it is compressed into the denser
/// medium, L_t = (η_i/η_t)² L_i (Veach 1997, eq. 5.12).
#[inline(always)]
pub(crate) fn radiance_compression<F: Float>(f: DielectricFresnel<F>) -> F {
    f.eta_ti * f.eta_ti
}

/// Thin dielectric sheet: inter-reflections inside the sheet summed in closed form.
#[derive(Clone, Debug)]
pub struct ThinDielectric {
    /// η_int / η_ext.
    pub eta: f32,
    /// Factors on reflection and transmission.
    pub factors: Factors,
}

/// Total reflectance of a thin sheet of relative IOR `eta` at cos θ, in any lanes:
/// R' = R + (1−R)² R / (1 − R²) = 2R / (1 + R).
#[inline(always)]
pub(crate) fn thin_reflectance<F: Float>(cos_theta: F, eta: F) -> F {
    let one = F::splat(1.0);
    let r = fresnel_dielectric(cos_theta.abs(), eta).r;
    select(r.lt(one), r + (one - r) * (one - r) * r / (one - r * r), one)
}

impl BsdfModel for ThinDielectric {
    fn from_props(props: &Props) -> SceneResult<ThinDielectric> {
        let (eta, factors) = interface(props)?;
        Ok(ThinDielectric { eta, factors })
    }

    fn at(&self, p: &SurfacePoint) -> Option<ThinDielectric> {
        let uv = p.uv;
        self.factors.is_textured().then(|| ThinDielectric { eta: self.eta, factors: self.factors.at(uv) })
    }

    fn describe(&self) -> String {
        format!("eta {}{}", self.eta, self.factors.describe())
    }

    fn sample(&self, wo: Vec3, u_lobe: f32, _u: Vec2, _mode: TransportMode) -> Option<BsdfSample> {
        let r = thin_reflectance(wo.z, self.eta);
        if u_lobe < r {
            return Some(BsdfSample {
                wi: reflect(wo),
                weight: self.factors.r.value,
                pdf: r,
                lobe: Lobe::SpecularReflection,
                eta: 1.0,
            });
        }
        // Straight through: the two refractions cancel, and so do their η² factors.
        Some(BsdfSample {
            wi: -wo,
            weight: self.factors.t.value,
            pdf: 1.0 - r,
            lobe: Lobe::SpecularTransmission,
            eta: 1.0,
        })
    }
}
