//! `blendbsdf`: a mixture of two BSDFs, f = (1 − w) f₀ + w f₁, with `weight` w in [0, 1] a
//! float or a texture (its luminance), as in Mitsuba 3 (w = 0 is the first BSDF, 1 the second).
//!
//! ```xml
//! <bsdf type="blendbsdf">
//!     <float name="weight" value="0.3"/>   <!-- default 0.5; or a texture -->
//!     <bsdf type="diffuse"/>
//!     <bsdf type="conductor"/>
//! </bsdf>
//! ```
//!
//! Sampling picks a component with its weight and reports the mixture's density and value
//! (Mitsuba reports the chosen component's own, which breaks MIS wherever both components can
//! reach a direction); a delta sample keeps its component's weight, with density w_i p_i.

use super::{Bsdf, BsdfModel, BsdfSample, TransportMode};
use crate::math::{Rgb, Vec2, Vec3};
use crate::props::{Props, SceneError, SceneResult};
use crate::spectrum::SpectrumUse;
use crate::texture::Texture;
use std::sync::Arc;

/// Two BSDFs mixed by a weight.
#[derive(Clone, Debug)]
pub struct Blend {
    /// The first BSDF (weight 1 − w) and the second (weight w).
    pub bsdfs: Box<[Bsdf; 2]>,
    /// w.
    pub weight: f32,
    /// w over the surface, resolved at each hit by [`BsdfModel::at`].
    pub texture: Option<Arc<Texture>>,
}

impl Blend {
    fn weights(&self) -> [f32; 2] {
        [1.0 - self.weight, self.weight]
    }
}

impl BsdfModel for Blend {
    fn from_props(props: &Props) -> SceneResult<Blend> {
        let t = props.get_texture("weight", Rgb::splat(0.5), SpectrumUse::Reflectance)?;
        let bsdfs = props.bsdfs();
        let [(a, _), (b, _)] = bsdfs.as_slice() else {
            return Err(SceneError::new(&props.loc, format!("blendbsdf needs two BSDFs, not {}", bsdfs.len())));
        };
        let (weight, texture) = match t.constant() {
            Some(c) => (c.luminance(), None),
            None => (t.mean().luminance(), Some(Arc::new(t))),
        };
        if !(0.0..=1.0).contains(&weight) {
            return Err(props.invalid("weight", format!("must lie in [0, 1], not {weight}")));
        }
        Ok(Blend { bsdfs: Box::new([(*a).clone(), (*b).clone()]), weight, texture })
    }

    fn eval(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> Rgb {
        let [w0, w1] = self.weights();
        self.bsdfs[0].eval(wo, wi, mode) * w0 + self.bsdfs[1].eval(wo, wi, mode) * w1
    }

    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        let [w0, w1] = self.weights();
        w0 * self.bsdfs[0].pdf(wo, wi) + w1 * self.bsdfs[1].pdf(wo, wi)
    }

    fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2, mode: TransportMode) -> Option<BsdfSample> {
        let [w0, w1] = self.weights();
        // The second BSDF for u < w, the first above; u rescaled to the chosen interval.
        let (i, u_lobe) = if u_lobe < w1 { (1, u_lobe / w1) } else { (0, (u_lobe - w1) / w0) };
        let w_i = if i == 1 { w1 } else { w0 };
        let mut s = self.bsdfs[i].sample(wo, u_lobe.min(1.0 - f32::EPSILON), u, mode)?;
        if s.lobe.is_specular() {
            s.pdf *= w_i;
            return Some(s);
        }
        let pdf = self.pdf(wo, s.wi);
        if !(pdf > 0.0 && pdf.is_finite()) {
            return None;
        }
        s.weight = self.eval(wo, s.wi, mode) / pdf;
        s.pdf = pdf;
        Some(s)
    }

    fn has_smooth_lobe(&self) -> bool {
        let [w0, w1] = self.weights();
        (w0 > 0.0 && self.bsdfs[0].has_smooth_lobe()) || (w1 > 0.0 && self.bsdfs[1].has_smooth_lobe())
    }

    fn is_smooth_at(&self, wo: Vec3) -> bool {
        let [w0, w1] = self.weights();
        (w0 > 0.0 && self.bsdfs[0].is_smooth_at(wo)) || (w1 > 0.0 && self.bsdfs[1].is_smooth_at(wo))
    }

    fn smooth_probability(&self, wo: Vec3) -> f32 {
        let [w0, w1] = self.weights();
        w0 * self.bsdfs[0].smooth_probability(wo) + w1 * self.bsdfs[1].smooth_probability(wo)
    }

    fn at(&self, uv: Vec2) -> Option<Blend> {
        let [a, b] = &*self.bsdfs;
        let (ra, rb) = (a.at(uv), b.at(uv));
        if self.texture.is_none() && ra.is_none() && rb.is_none() {
            return None;
        }
        let weight = self.texture.as_ref().map_or(self.weight, |t| t.eval(uv).luminance().clamp(0.0, 1.0));
        Some(Blend {
            bsdfs: Box::new([ra.unwrap_or_else(|| a.clone()), rb.unwrap_or_else(|| b.clone())]),
            weight,
            texture: None,
        })
    }

    fn describe(&self) -> String {
        let w = self.texture.as_ref().map_or(format!("{}", self.weight), |t| t.describe());
        format!("weight {w}, [{}] [{}]", self.bsdfs[0].describe(), self.bsdfs[1].describe())
    }
}
