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
use super::microfacet::{Facets, Microfacet};
use super::{BsdfModel, BsdfSample, Lobe, SurfacePoint, TransportMode, factor, ior};
use crate::lane::{Float, Int, Mask, V3, select};
use crate::math::warp::{cosine_hemisphere, cosine_pdf};
use crate::math::{INV_PI, Rgb, Vec2, Vec3};
use crate::props::{Props, SceneResult};
use crate::spectrum::SpectrumUse;
use crate::texture::Param;
use std::sync::Arc;

/// Points of the transmittance table over cos θ ∈ [0, 1].
pub(crate) const TABLE: usize = 64;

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

    /// T(cos θ) at cos θ = i / 63, i < 64.
    #[must_use]
    pub fn transmittance_table(&self) -> &[f32; TABLE] {
        &self.transmittance
    }

    /// The lanes' form of the model (its reflectances' constant values).
    #[must_use]
    pub fn coating(&self) -> RoughCoating<f32> {
        self.coating_with(self.diffuse_reflectance.value, self.specular_reflectance.value)
    }

    /// The lanes' form of the model with the reflectances ρ_d = `rho` and ρ_s = `specular`.
    #[must_use]
    pub fn coating_with(&self, rho: Rgb, specular: Rgb) -> RoughCoating<f32> {
        let f = self.internal_reflectance;
        // ρ' = ρ_d / (1 − F_int), or ρ_d / (1 − ρ_d F_int) with `nonlinear`.
        let rho = if self.nonlinear { rho.map(|c| c / (1.0 - c * f)) } else { rho * (1.0 / (1.0 - f)) };
        RoughCoating {
            md: self.distribution.facets(),
            eta: self.eta,
            rho: rho.into(),
            specular: specular.into(),
            specular_weight: self.specular_weight,
        }
    }
}

/// The coating's transmittance table T(cos θ) (64 values at cos θ = i / 63) as the lanes read
/// it.
pub trait Transmittance<F: Float> {
    /// Entries i and i + 1 of each lane's table (0 ≤ i ≤ 62).
    fn pair(&self, i: F::Int) -> (F, F);
}

impl Transmittance<f32> for [f32; TABLE] {
    #[inline(always)]
    fn pair(&self, i: i32) -> (f32, f32) {
        (self[i as usize], self[i as usize + 1])
    }
}

/// T(cos θ), interpolated linearly in the table (cos θ clamped to [0, 1]).
#[inline(always)]
fn t<F: Float>(table: &impl Transmittance<F>, cos_theta: F) -> F {
    let (zero, one) = (F::splat(0.0), F::splat(1.0));
    let c = select(cos_theta.lt(zero), zero, select(cos_theta.gt(one), one, cos_theta));
    let x = c * F::splat((TABLE - 1) as f32);
    // (A NaN's index is 0, as `as usize` makes it.)
    let i = select(x.is_nan(), zero, x).to_i32().min(F::Int::splat(TABLE as i32 - 2));
    let w = x - i.to_f32();
    let (a, b) = table.pair(i);
    (one - w) * a + w * b
}

/// A rough plastic in any lanes: the coating's distribution (isotropic, in its own frame) and
/// η, the base's ρ', the coating's ρ_s, and the share of samples given to the glossy lobe
/// before the Fresnel weighting.
#[derive(Clone, Copy)]
pub struct RoughCoating<F: Float> {
    pub md: Facets<F>,
    pub eta: F,
    pub rho: V3<F>,
    pub specular: V3<F>,
    pub specular_weight: F,
}

/// The probability of sampling the glossy lobe at cos θ_o: its share (1 − T(θ_o)) weighted
/// against the diffuse one's T(θ_o).
#[inline(always)]
fn specular_probability<F: Float>(c: &RoughCoating<F>, table: &impl Transmittance<F>, cos_o: F) -> F {
    let one = F::splat(1.0);
    let t = t(table, cos_o);
    let (s, d) = ((one - t) * c.specular_weight, t * (one - c.specular_weight));
    select((s + d).gt(F::splat(0.0)), s / (s + d), F::splat(0.0))
}

/// [`RoughPlastic`]'s f cos θ_i in any lanes (zero unless both directions are above the
/// surface): F D G / (4 cos θ_o) ρ_s + ρ' / (π η²) T(θ_o) T(θ_i) cos θ_i.
#[must_use]
#[inline(always)]
pub fn rough_plastic_f_cos<F: Float>(
    c: &RoughCoating<F>,
    table: &impl Transmittance<F>,
    wo: V3<F>,
    wi: V3<F>,
) -> V3<F> {
    let zero = F::splat(0.0);
    let m = (wo + wi).normalize();
    let md = &c.md;
    let glossy =
        fresnel_dielectric(wo.dot(m), c.eta).r * md.d(m) * (md.g1(wo, m) * md.g1(wi, m)) / (F::splat(4.0) * wo.z);
    let diffuse = F::splat(INV_PI) / (c.eta * c.eta) * t(table, wo.z) * t(table, wi.z) * wi.z;
    let glossy = select(glossy.is_finite(), glossy.max_num(zero), zero);
    let value = c.specular.scale(glossy) + c.rho.scale(diffuse);
    V3::select(wo.z.gt(zero) & wi.z.gt(zero), value, V3::zero())
}

/// [`RoughPlastic`]'s density of `wi` in any lanes: the density of the glossy lobe's normal
/// m (of the visible normals where it samples them) times the Jacobian of reflection,
/// 1 / (4 wo·m), and the cosine density, mixed by the glossy lobe's probability.
#[must_use]
#[inline(always)]
pub fn rough_plastic_pdf<F: Float>(c: &RoughCoating<F>, table: &impl Transmittance<F>, wo: V3<F>, wi: V3<F>) -> F {
    let (zero, one) = (F::splat(0.0), F::splat(1.0));
    let m = (wo + wi).normalize();
    let dot = wo.dot(m);
    let glossy = select(dot.gt(zero), c.md.pdf(wo, m) / (F::splat(4.0) * dot), zero);
    let p = specular_probability(c, table, wo.z);
    let pdf = p * glossy + (one - p) * cosine_pdf(wi.z);
    select(wo.z.gt(zero) & wi.z.gt(zero), pdf, zero)
}

/// [`RoughPlastic::sample`] with visible normals in any lanes: the glossy lobe where `u_lobe`
/// falls below its probability (a visible normal, reflected about), else a cosine-weighted
/// direction; the weight is the mixture's f cos / p (both lobes reach wi). Returns wi, the
/// weight, the density, whether the glossy lobe drew it, and where it is a sample.
#[must_use]
#[inline(always)]
pub fn rough_plastic_sample<F: Float>(
    c: &RoughCoating<F>,
    table: &impl Transmittance<F>,
    wo: V3<F>,
    u_lobe: F,
    u0: F,
    u1: F,
) -> (V3<F>, V3<F>, F, F::Mask, F::Mask) {
    let (zero, one) = (F::splat(0.0), F::splat(1.0));
    let glossy = u_lobe.lt(specular_probability(c, table, wo.z));
    // reflect_about: 2 (wo·m) m − wo, for a visible normal m (each lobe drawn only where a
    // lane takes it).
    let reflected = if glossy.any() {
        let m = c.md.sample_visible(wo, u0, u1);
        m.scale(F::splat(2.0) * wo.dot(m)) - wo
    } else {
        V3::zero()
    };
    let diffuse = if (!glossy).any() { cosine_hemisphere(u0, u1) } else { V3::zero() };
    let wi = V3::select(glossy, reflected, diffuse);
    let pdf = rough_plastic_pdf(c, table, wo, wi);
    // f cos / p as `Rgb / f32` computes it: times 1/p.
    let weight = rough_plastic_f_cos(c, table, wo, wi).scale(one / pdf);
    (wi, weight, pdf, glossy, wo.z.gt(zero) & pdf.gt(zero) & pdf.is_finite())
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
        rough_plastic_f_cos(&self.coating(), self.transmittance_table(), wo.into(), wi.into()).into()
    }

    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        rough_plastic_pdf(&self.coating(), self.transmittance_table(), wo.into(), wi.into())
    }

    fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2, mode: TransportMode) -> Option<BsdfSample> {
        let lobe = |glossy| if glossy { Lobe::GlossyReflection } else { Lobe::DiffuseReflection };
        if self.distribution.sample_visible {
            let (wi, weight, pdf, glossy, ok) =
                rough_plastic_sample(&self.coating(), self.transmittance_table(), wo.into(), u_lobe, u.x, u.y);
            return ok.then(|| BsdfSample { wi: wi.into(), weight: weight.into(), pdf, lobe: lobe(glossy), eta: 1.0 });
        }
        // All normals.
        if wo.z <= 0.0 {
            return None;
        }
        let glossy = u_lobe < specular_probability(&self.coating(), self.transmittance_table(), wo.z);
        let wi = if glossy {
            super::reflect_about(wo, self.distribution.sample(wo, u))
        } else {
            crate::math::warp::square_to_cosine_hemisphere(u)
        };
        // The mixture's density and value (both lobes can reach wi).
        let pdf = self.pdf(wo, wi);
        if !(pdf > 0.0 && pdf.is_finite()) {
            return None;
        }
        let weight = self.eval(wo, wi, mode) / pdf;
        Some(BsdfSample { wi, weight, pdf, lobe: lobe(glossy), eta: 1.0 })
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
