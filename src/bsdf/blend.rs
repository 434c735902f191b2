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
//! `mixturebsdf` (Mitsuba 0.6) is the same with any number of BSDFs, f = Σ w_i f_i, its
//! `weights` a list in the order of the BSDFs; they may sum to less than 1 (the rest is
//! absorbed) and, with `ensure_energy_conservation` (the default), are scaled down to sum to 1
//! where they sum to more:
//!
//! ```xml
//! <bsdf type="mixturebsdf">
//!     <string name="weights" value="0.2, 0.3, 0.5"/>
//!     <bsdf type="diffuse"/> <bsdf type="plastic"/> <bsdf type="conductor"/>
//! </bsdf>
//! ```
//!
//! Sampling picks component i with probability w_i / Σw and reports the mixture's density and
//! value (Mitsuba reports the chosen component's own, which breaks MIS wherever two components
//! can reach a direction); a delta sample keeps its component's weight times Σw, with density
//! (w_i / Σw) p_i.

use super::{Bsdf, BsdfModel, BsdfSample, SurfacePoint, TransportMode};
use crate::math::{Rgb, Vec2, Vec3};
use crate::props::{Props, SceneError, SceneResult};
use crate::spectrum::SpectrumUse;
use crate::texture::Texture;
use std::sync::Arc;

/// BSDFs mixed by weights.
#[derive(Clone, Debug)]
pub struct Blend {
    /// The components.
    pub bsdfs: Box<[Bsdf]>,
    /// Their weights w_i (Σ ≤ 1).
    pub weights: Box<[f32]>,
    /// `blendbsdf`'s weight over the surface (of the second of two BSDFs), resolved at each hit
    /// by [`BsdfModel::at`].
    pub texture: Option<Arc<Texture>>,
}

impl Blend {
    /// `blendbsdf`: (1 − w) `a` + w `b`.
    #[must_use]
    pub fn two(a: Bsdf, b: Bsdf, w: f32) -> Blend {
        Blend { bsdfs: Box::new([a, b]), weights: Box::new([1.0 - w, w]), texture: None }
    }

    fn total(&self) -> f32 {
        self.weights.iter().sum()
    }

    /// Mitsuba 0.6's `mixturebsdf`.
    pub fn mixture_from_props(props: &Props) -> SceneResult<Blend> {
        let text = props.get_string("weights", "")?;
        let weights: Vec<f32> = text
            .split([',', ' '])
            .filter(|w| !w.is_empty())
            .map(|w| w.parse::<f32>().map_err(|_| props.invalid("weights", format!("'{w}' is not a number"))))
            .collect::<SceneResult<_>>()?;
        let bsdfs = props.bsdfs();
        if weights.len() != bsdfs.len() || bsdfs.is_empty() {
            return Err(SceneError::new(
                &props.loc,
                format!(
                    "mixturebsdf has {} BSDFs and {} weights; it needs as many of each, at least one",
                    bsdfs.len(),
                    weights.len()
                ),
            ));
        }
        if let Some(w) = weights.iter().find(|w| !(**w >= 0.0 && w.is_finite())) {
            return Err(props.invalid("weights", format!("must be finite and non-negative, not {w}")));
        }
        let total: f32 = weights.iter().sum();
        let scale = if total > 1.0 {
            if !props.get_bool("ensure_energy_conservation", true)? {
                return Err(props.invalid("weights", format!("sum to {total}, more than 1")));
            }
            1.0 / total
        } else {
            props.get_bool("ensure_energy_conservation", true)?;
            1.0
        };
        Ok(Blend {
            bsdfs: bsdfs.iter().map(|(b, _)| (*b).clone()).collect(),
            weights: weights.iter().map(|w| w * scale).collect(),
            texture: None,
        })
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
        Ok(Blend { texture, ..Blend::two((*a).clone(), (*b).clone(), weight) })
    }

    fn eval(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> Rgb {
        self.bsdfs.iter().zip(&self.weights).fold(Rgb::ZERO, |acc, (b, &w)| acc + b.eval(wo, wi, mode) * w)
    }

    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        let total = self.total();
        if total <= 0.0 {
            return 0.0;
        }
        self.bsdfs.iter().zip(&self.weights).map(|(b, &w)| w * b.pdf(wo, wi)).sum::<f32>() / total
    }

    fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2, mode: TransportMode) -> Option<BsdfSample> {
        let total = self.total();
        if total <= 0.0 {
            return None;
        }
        // Component i for u_lobe in its share of [0, Σw), counted from the last component
        // (blendbsdf: the second BSDF for u < w), u rescaled to that share.
        let mut x = u_lobe * total;
        let mut pick = None;
        for (i, &w) in self.weights.iter().enumerate().rev() {
            if x < w || (i == 0 && w > 0.0) {
                pick = Some((i, (x / w).clamp(0.0, 1.0 - f32::EPSILON)));
                break;
            }
            x -= w;
        }
        let (i, u_lobe) = pick?;
        let mut s = self.bsdfs[i].sample(wo, u_lobe, u, mode)?;
        if s.lobe.is_specular() {
            s.pdf *= self.weights[i] / total;
            s.weight *= total;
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
        self.bsdfs.iter().zip(&self.weights).any(|(b, &w)| w > 0.0 && b.has_smooth_lobe())
    }

    fn is_smooth_at(&self, wo: Vec3) -> bool {
        self.bsdfs.iter().zip(&self.weights).any(|(b, &w)| w > 0.0 && b.is_smooth_at(wo))
    }

    fn smooth_probability(&self, wo: Vec3) -> f32 {
        let total = self.total();
        if total <= 0.0 {
            return 0.0;
        }
        self.bsdfs.iter().zip(&self.weights).map(|(b, &w)| w * b.smooth_probability(wo)).sum::<f32>() / total
    }

    fn at(&self, p: &SurfacePoint) -> Option<Blend> {
        let uv = p.uv;
        let resolved: Vec<Option<Bsdf>> = self.bsdfs.iter().map(|b| b.at(*p)).collect();
        if self.texture.is_none() && resolved.iter().all(Option::is_none) {
            return None;
        }
        let mut weights = self.weights.clone();
        if let Some(t) = &self.texture {
            let w = t.eval(uv).luminance().clamp(0.0, 1.0);
            weights = Box::new([1.0 - w, w]);
        }
        let bsdfs = resolved.into_iter().zip(&self.bsdfs).map(|(r, b)| r.unwrap_or_else(|| b.clone())).collect();
        Some(Blend { bsdfs, weights, texture: None })
    }

    fn describe(&self) -> String {
        let parts: Vec<String> = self.bsdfs.iter().map(|b| format!("[{}]", b.describe())).collect();
        match &self.texture {
            Some(t) => format!("weight {}, {}", t.describe(), parts.join(" ")),
            None => {
                let w: Vec<String> = self.weights.iter().map(|w| w.to_string()).collect();
                format!("weights {}, {}", w.join(" "), parts.join(" "))
            }
        }
    }
}
