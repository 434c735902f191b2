//! `mask`: a BSDF made partly transparent, f = α f_nested plus, with weight 1 − α, light that
//! passes straight through (a delta transmission wi = −wo), as in Mitsuba 3. `opacity` α is a
//! float or a texture (its luminance), for leaves and fences cut out of a flat mesh.
//!
//! ```xml
//! <bsdf type="mask">
//!     <float name="opacity" value="0.5"/>   <!-- default 0.5; or a texture -->
//!     <bsdf type="diffuse"/>
//! </bsdf>
//! ```
//!
//! Shadow rays stop at a masked surface as at any other: light through its transparent part
//! arrives by BSDF sampling (and, in the photon mapper, as photons that passed through it).

use super::{Bsdf, BsdfModel, BsdfSample, Lobe, SurfacePoint, TransportMode};
use crate::math::{Rgb, Vec2, Vec3};
use crate::props::{Props, SceneError, SceneResult};
use crate::spectrum::SpectrumUse;
use crate::texture::Texture;
use std::sync::Arc;

/// A BSDF with an opacity.
#[derive(Clone, Debug)]
pub struct Mask {
    /// The opaque part's BSDF.
    pub bsdf: Box<Bsdf>,
    /// α.
    pub opacity: f32,
    /// α over the surface, resolved at each hit by [`BsdfModel::at`].
    pub texture: Option<Arc<Texture>>,
}

impl BsdfModel for Mask {
    fn from_props(props: &Props) -> SceneResult<Mask> {
        let t = props.get_texture("opacity", Rgb::splat(0.5), SpectrumUse::Reflectance)?;
        let bsdfs = props.bsdfs();
        let [(bsdf, _)] = bsdfs.as_slice() else {
            return Err(SceneError::new(&props.loc, format!("mask needs one BSDF, not {}", bsdfs.len())));
        };
        let (opacity, texture) = match t.constant() {
            Some(c) => (c.luminance(), None),
            None => (t.mean().luminance(), Some(Arc::new(t))),
        };
        if !(0.0..=1.0).contains(&opacity) {
            return Err(props.invalid("opacity", format!("must lie in [0, 1], not {opacity}")));
        }
        Ok(Mask { bsdf: Box::new((*bsdf).clone()), opacity, texture })
    }

    fn eval(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> Rgb {
        self.bsdf.eval(wo, wi, mode) * self.opacity
    }

    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        self.opacity * self.bsdf.pdf(wo, wi)
    }

    fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2, mode: TransportMode) -> Option<BsdfSample> {
        let a = self.opacity;
        // Through the surface for u ≥ α (weight 1, probability 1 − α); else the nested BSDF,
        // with u rescaled, whose weight f α / (α p) is its own.
        if u_lobe >= a {
            return Some(BsdfSample {
                wi: -wo,
                weight: Rgb::ONE,
                pdf: 1.0 - a,
                lobe: Lobe::SpecularTransmission,
                eta: 1.0,
            });
        }
        let mut s = self.bsdf.sample(wo, (u_lobe / a).min(1.0 - f32::EPSILON), u, mode)?;
        s.pdf *= a;
        Some(s)
    }

    fn has_smooth_lobe(&self) -> bool {
        self.opacity > 0.0 && self.bsdf.has_smooth_lobe()
    }

    fn is_smooth_at(&self, wo: Vec3) -> bool {
        self.opacity > 0.0 && self.bsdf.is_smooth_at(wo)
    }

    fn smooth_probability(&self, wo: Vec3) -> f32 {
        self.opacity * self.bsdf.smooth_probability(wo)
    }

    fn at(&self, p: &SurfacePoint) -> Option<Mask> {
        let uv = p.uv;
        let inner = self.bsdf.at(*p);
        if self.texture.is_none() && inner.is_none() {
            return None;
        }
        let opacity = self.texture.as_ref().map_or(self.opacity, |t| t.eval(uv).luminance().clamp(0.0, 1.0));
        Some(Mask { bsdf: Box::new(inner.unwrap_or_else(|| (*self.bsdf).clone())), opacity, texture: None })
    }

    fn describe(&self) -> String {
        let a = self.texture.as_ref().map_or(format!("{}", self.opacity), |t| t.describe());
        format!("opacity {a}, [{}]", self.bsdf.describe())
    }
}
