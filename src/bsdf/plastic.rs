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
use super::{BsdfModel, BsdfSample, Lobe, SurfacePoint, TransportMode, factor, ior};
use crate::lane::{Float, V3, select};
use crate::math::warp::{cosine_hemisphere, cosine_pdf};
use crate::math::{INV_PI, Rgb, Vec2, Vec3};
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

    /// The coating and base in the form of [`plastic_f_cos`] and its kin.
    #[must_use]
    pub fn coating(&self) -> Coating<f32> {
        self.coating_with(self.diffuse_reflectance.value, self.specular_reflectance.value)
    }

    /// [`Plastic::coating`] with the reflectances ρ_d and ρ_s (a texture's values at a point).
    #[must_use]
    pub fn coating_with(&self, rho: Rgb, specular: Rgb) -> Coating<f32> {
        // ρ' = ρ_d / (1 − F_dr,int), or ρ_d / (1 − ρ_d F_dr,int) with `nonlinear`.
        let rho = if self.nonlinear { rho.map(|c| c / (1.0 - c * self.fdr_int)) } else { rho / (1.0 - self.fdr_int) };
        Coating { eta: self.eta, rho: rho.into(), specular: specular.into(), specular_weight: self.specular_weight }
    }
}

/// A plastic in any lanes: the coating's η, the base's ρ', the coating's ρ_s, and the share
/// of samples given to the coating's reflection before the Fresnel weighting.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coating<F> {
    /// η = int_ior / ext_ior.
    pub eta: F,
    /// ρ'.
    pub rho: V3<F>,
    /// ρ_s.
    pub specular: V3<F>,
    /// The coating's share of the samples, before the Fresnel weighting.
    pub specular_weight: F,
}

/// The probability of the coating's reflection at cos θ_o > 0: ∝ F ρ̄_s against (1 − F) ρ̄_d.
#[inline(always)]
fn specular_probability<F: Float>(c: &Coating<F>, cos_o: F) -> F {
    let one = F::splat(1.0);
    let f = fresnel_dielectric(cos_o, c.eta).r;
    let (s, d) = (f * c.specular_weight, (one - f) * (one - c.specular_weight));
    select((s + d).gt(F::splat(0.0)), s / (s + d), F::splat(0.0))
}

/// [`Plastic`]'s f cos θ_i = ρ'/(π η²) (1 − F_o)(1 − F_i) cos θ_i in any lanes (zero unless
/// both directions are above the surface).
#[must_use]
#[inline(always)]
pub fn plastic_f_cos<F: Float>(c: &Coating<F>, wo: V3<F>, wi: V3<F>) -> V3<F> {
    let (zero, one) = (F::splat(0.0), F::splat(1.0));
    let (f_o, f_i) = (fresnel_dielectric(wo.z, c.eta).r, fresnel_dielectric(wi.z, c.eta).r);
    let value = c.rho.scale(F::splat(INV_PI) * wi.z * (one - f_o) * (one - f_i) / (c.eta * c.eta));
    V3::select(wo.z.gt(zero) & wi.z.gt(zero), value, V3::zero())
}

/// [`Plastic`]'s density of `wi` in any lanes: the diffuse lobe's share times the cosine
/// density (the coating's delta lobe has none).
#[must_use]
#[inline(always)]
pub fn plastic_pdf<F: Float>(c: &Coating<F>, wo: V3<F>, wi: V3<F>) -> F {
    let zero = F::splat(0.0);
    let pdf = (F::splat(1.0) - specular_probability(c, wo.z)) * cosine_pdf(wi.z);
    select(wo.z.gt(zero) & wi.z.gt(zero), pdf, zero)
}

/// [`Plastic::sample`] in any lanes: the coating's mirror reflection where `u_lobe` falls
/// below its probability p (weight F ρ_s / p, density p), else a cosine-weighted direction
/// (weight f cos / p); wi, the weight, the density, where the coating reflected, and where it
/// is a sample.
#[must_use]
#[inline(always)]
pub fn plastic_sample<F: Float>(
    c: &Coating<F>,
    wo: V3<F>,
    u_lobe: F,
    u0: F,
    u1: F,
) -> (V3<F>, V3<F>, F, F::Mask, F::Mask) {
    let (zero, one) = (F::splat(0.0), F::splat(1.0));
    let p = specular_probability(c, wo.z);
    let specular = u_lobe.lt(p);
    let f = fresnel_dielectric(wo.z, c.eta).r;
    let wi_d = cosine_hemisphere(u0, u1);
    let pdf_d = plastic_pdf(c, wo, wi_d);
    // f cos / p as `Rgb / f32` computes it: times 1/p.
    let weight_d = plastic_f_cos(c, wo, wi_d).scale(one / pdf_d);
    let wi = V3::select(specular, V3::new(-wo.x, -wo.y, wo.z), wi_d);
    let weight = V3::select(specular, c.specular.scale(f / p), weight_d);
    let ok = wo.z.gt(zero) & (specular | pdf_d.gt(zero));
    (wi, weight, select(specular, p, pdf_d), specular, ok)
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
        plastic_f_cos(&self.coating(), wo.into(), wi.into()).into()
    }

    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        plastic_pdf(&self.coating(), wo.into(), wi.into())
    }

    fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2, _mode: TransportMode) -> Option<BsdfSample> {
        let (wi, weight, pdf, specular, ok) = plastic_sample(&self.coating(), wo.into(), u_lobe, u.x, u.y);
        let lobe = if specular { Lobe::SpecularReflection } else { Lobe::DiffuseReflection };
        ok.then(|| BsdfSample { wi: wi.into(), weight: weight.into(), pdf, lobe, eta: 1.0 })
    }

    fn has_smooth_lobe(&self) -> bool {
        true
    }

    fn smooth_probability(&self, wo: Vec3) -> f32 {
        if wo.z > 0.0 { 1.0 - specular_probability(&self.coating(), wo.z) } else { 0.0 }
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
