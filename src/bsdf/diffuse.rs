//! `diffuse`: Lambertian reflection, one-sided (black from the back, as in Mitsuba). The
//! reflectance may be a texture.
//!
//! ```xml
//! <bsdf type="diffuse">
//!     <rgb name="reflectance" value="0.75, 0.75, 0.75"/>  <!-- default 0.5; or a texture -->
//! </bsdf>
//! ```

use super::{BsdfModel, BsdfSample, Lobe, SurfacePoint, TransportMode};
use crate::lane::{Float, V3, select};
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
        lambert_f_cos(self.reflectance.into(), wo.z, wi.z).into()
    }

    /// The cosine-weighted density.
    #[inline]
    pub(crate) fn cosine_pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        lambert_pdf(wo.z, wi.z)
    }

    /// Cosine-weighted sampling.
    #[inline]
    pub(crate) fn sample_cosine(&self, wo: Vec3, u: Vec2) -> Option<BsdfSample> {
        let (wi, pdf, ok) = lambert_sample(wo.z, u.x, u.y);
        // (ρ/π cos θ) / (cos θ/π) = ρ.
        ok.then(|| BsdfSample { wi: wi.into(), weight: self.reflectance, pdf, lobe: Lobe::DiffuseReflection, eta: 1.0 })
    }
}

/// The Lambertian lobe's f cos θ_i = ρ/π cos θ_i for albedos `rho` and local directions with
/// z = `zo`, `zi` (0 where either is below the surface), in any lanes.
#[inline(always)]
pub(crate) fn lambert_f_cos<F: Float>(rho: V3<F>, zo: F, zi: F) -> V3<F> {
    let zero = F::splat(0.0);
    let lit = !zo.le(zero) & !zi.le(zero);
    V3::select(lit, rho.scale(F::splat(INV_PI) * zi), V3::zero())
}

/// The Lambertian lobe's density of `zi` seen from `zo`: cos θ_i/π, 0 where `zo` is below.
#[inline(always)]
pub(crate) fn lambert_pdf<F: Float>(zo: F, zi: F) -> F {
    select(!zo.le(F::splat(0.0)), warp::cosine_pdf(zi), F::splat(0.0))
}

/// A cosine-weighted local direction from (u0, u1) for `zo`: the direction, its density, and
/// whether the sample counts (`zo` above the surface and a positive density).
#[inline(always)]
pub(crate) fn lambert_sample<F: Float>(zo: F, u0: F, u1: F) -> (V3<F>, F, F::Mask) {
    let zero = F::splat(0.0);
    let wi = warp::cosine_hemisphere(u0, u1);
    let pdf = warp::cosine_pdf(wi.z);
    (wi, pdf, !zo.le(zero) & !pdf.le(zero))
}
