//! A nested BSDF seen in a shading frame tilted away from the surface's: what `bumpmap` and
//! `normalmap` build at each hit, applied as Mitsuba 3 applies it. With F the tilted frame
//! (its axes in the local coordinates of the original shading frame):
//!
//! - f(wo, wi) = f_nested(F⁻¹ wo, F⁻¹ wi) · G(wi), zero where wi lies on different sides of the
//!   two normals; sampling maps the nested sample back by F, with the same condition;
//! - G is the shadow-terminator term of Estévez et al. (2019), "A microfacet-based shadowing
//!   function to solve the bump terminator problem": α² = min(⅛ tan²θ_n, 1) for the tilt θ_n
//!   of the new normal, G(wi) = 2 / (1 + √(1 + α² tan²θ_i)), θ_i against the original normal
//!   (`use_shadowing_function`, default true; the density is the nested one's);
//! - a new normal that `wo` sees from behind has its tangential part mirrored
//!   (`flip_invalid_normals`, default true; Schüssler et al. 2017).

use super::{Bsdf, BsdfSample, SurfacePoint, TransportMode};
use crate::math::{Frame, Rgb, Vec2, Vec3};
use crate::props::{Props, SceneResult};

/// How a tilted frame is built and applied (the plugins' shared options).
#[derive(Clone, Copy, Debug)]
pub struct TiltOptions {
    /// Mirror the tangential part of a normal that `wo` sees from behind.
    pub flip_invalid_normals: bool,
    /// Weigh by the shadow-terminator term G.
    pub use_shadowing_function: bool,
}

impl TiltOptions {
    /// `flip_invalid_normals` and `use_shadowing_function`, both true by default.
    pub fn from_props(props: &Props) -> SceneResult<TiltOptions> {
        Ok(TiltOptions {
            flip_invalid_normals: props.get_bool("flip_invalid_normals", true)?,
            use_shadowing_function: props.get_bool("use_shadowing_function", true)?,
        })
    }

    /// `nested`, looked up at `p`, tilted to the (unnormalised) normal `n` (left as it is
    /// where `n` is degenerate).
    #[must_use]
    pub fn tilt(&self, nested: &Bsdf, n: Vec3, p: &SurfacePoint) -> Tilted {
        let at = |p: SurfacePoint| nested.at(p).unwrap_or_else(|| nested.clone());
        let Some(frame) = self.frame(n, p) else { return Tilted::untilted(at(*p)) };
        // The nested BSDF is looked up in the tilted frame, whose s axis is ∂p/∂u already.
        let local = |v: Vec3| frame.to_local(v);
        let bsdf = at(SurfacePoint {
            uv: p.uv,
            dp_du: local(p.dp_du),
            dp_dv: local(p.dp_dv),
            ng: local(p.ng),
            wo: local(p.wo),
        });
        // The shadow-terminator roughness α² = min(⅛ tan²θ_n, 1) (0: G = 1).
        let cos2 = frame.n.z * frame.n.z;
        let alpha2 = if self.use_shadowing_function { (0.125 * (1.0 - cos2).max(0.0) / cos2).min(1.0) } else { 0.0 };
        Tilted { bsdf: Box::new(bsdf), frame, alpha2 }
    }

    /// The tilted frame around the (unnormalised) normal `n` at `p`, its tangent the
    /// direction of ∂p/∂u as far as `n` allows; `None` where `n` is degenerate.
    #[must_use]
    pub fn frame(&self, mut n: Vec3, p: &SurfacePoint) -> Option<Frame> {
        if self.flip_invalid_normals && p.wo.z * p.wo.dot(n) <= 0.0 {
            n = Vec3::new(-n.x, -n.y, n.z);
        }
        let n = n.try_normalize()?;
        // Gram–Schmidt of the surface's tangent against the new normal: t = n × s.
        let s0 = tangent(p);
        let s = (s0 - n * n.dot(s0)).try_normalize();
        Some(match s {
            Some(s) => Frame { s, t: n.cross(s), n },
            None => Frame::from_normal(n),
        })
    }
}

/// The unit tangent along ∂p/∂u in the tangent plane of the shading frame (x where ∂p/∂u is
/// normal to it): the s axis of the frame Mitsuba 3 builds.
#[must_use]
pub fn tangent(p: &SurfacePoint) -> Vec3 {
    Vec3::new(p.dp_du.x, p.dp_du.y, 0.0).try_normalize().unwrap_or(Vec3::X)
}

/// A nested BSDF in a tilted frame, resolved at one hit.
#[derive(Clone, Debug)]
pub struct Tilted {
    /// The nested BSDF (looked up at the hit).
    pub bsdf: Box<Bsdf>,
    /// The tilted frame, in the local coordinates of the original shading frame.
    pub frame: Frame,
    /// α² of the shadow-terminator term (0 without it: G = 1).
    pub alpha2: f32,
}

impl Tilted {
    /// The nested BSDF in its own frame, as it is before the lookup at a hit.
    #[must_use]
    pub fn untilted(bsdf: Bsdf) -> Tilted {
        Tilted { bsdf: Box::new(bsdf), frame: Frame { s: Vec3::X, t: Vec3::Y, n: Vec3::Z }, alpha2: 0.0 }
    }

    /// G(wi) = 2 / (1 + √(1 + α² tan²θ_i)), 1 without shadowing.
    fn g(&self, wi: Vec3) -> f32 {
        if self.alpha2 == 0.0 {
            return 1.0;
        }
        let tan2 = (1.0 - wi.z * wi.z).max(0.0) / (wi.z * wi.z);
        let g = 2.0 / (1.0 + (1.0 + self.alpha2 * tan2).sqrt());
        if g.is_finite() { g } else { 0.0 }
    }

    /// f(wo, wi) · |cos θ_i| as the nested BSDF gives it in the tilted frame.
    #[must_use]
    pub fn eval(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> Rgb {
        let (wo_t, wi_t) = (self.frame.to_local(wo), self.frame.to_local(wi));
        if wi.z * wi_t.z <= 0.0 {
            return Rgb::ZERO;
        }
        self.bsdf.eval(wo_t, wi_t, mode) * self.g(wi)
    }

    /// The nested density in the tilted frame (a rotation: no Jacobian).
    #[must_use]
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        let (wo_t, wi_t) = (self.frame.to_local(wo), self.frame.to_local(wi));
        if wi.z * wi_t.z <= 0.0 { 0.0 } else { self.bsdf.pdf(wo_t, wi_t) }
    }

    /// A nested sample, mapped back to the original frame.
    #[must_use]
    pub fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2, mode: TransportMode) -> Option<BsdfSample> {
        let mut s = self.bsdf.sample(self.frame.to_local(wo), u_lobe, u, mode)?;
        let wi = self.frame.to_world(s.wi);
        if wi.z * s.wi.z <= 0.0 {
            return None;
        }
        s.wi = wi;
        s.weight *= self.g(wi);
        Some(s)
    }

    /// [`Bsdf::is_smooth_at`] in the tilted frame.
    #[must_use]
    pub fn is_smooth_at(&self, wo: Vec3) -> bool {
        self.bsdf.is_smooth_at(self.frame.to_local(wo))
    }

    /// [`Bsdf::smooth_probability`] in the tilted frame.
    #[must_use]
    pub fn smooth_probability(&self, wo: Vec3) -> f32 {
        self.bsdf.smooth_probability(self.frame.to_local(wo))
    }
}

/// The [`BsdfModel`](super::BsdfModel) methods of a plugin that holds a [`Tilted`] in its
/// field `tilted`.
macro_rules! tilted_bsdf_methods {
    () => {
        fn eval(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> Rgb {
            self.tilted.eval(wo, wi, mode)
        }

        fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
            self.tilted.pdf(wo, wi)
        }

        fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2, mode: TransportMode) -> Option<BsdfSample> {
            self.tilted.sample(wo, u_lobe, u, mode)
        }

        fn has_smooth_lobe(&self) -> bool {
            self.tilted.bsdf.has_smooth_lobe()
        }

        fn is_smooth_at(&self, wo: Vec3) -> bool {
            self.tilted.is_smooth_at(wo)
        }

        fn smooth_probability(&self, wo: Vec3) -> f32 {
            self.tilted.smooth_probability(wo)
        }
    };
}
pub(super) use tilted_bsdf_methods;
