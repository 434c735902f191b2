//! BSDFs: a closed set of materials in an enum, evaluated in the local shading frame.
//!
//! Conventions (written once, used everywhere):
//! - `wo` and `wi` are local directions (z = shading normal), both pointing away from the
//!   surface: `wo` towards the camera (or where the photon came from — see [`TransportMode`]),
//!   `wi` the sampled / evaluated direction;
//! - [`Bsdf::eval`] returns f(wo, wi) · |cos θ_i| — **the cosine is included**, as in Mitsuba;
//! - [`BsdfSample::weight`] is f · |cos θ_i| / pdf;
//! - delta lobes (mirror, glass) are only reached by [`Bsdf::sample`]; `eval` and `pdf` give 0.
//!
//! `twosided` puts one BSDF on both sides (or two, front then back):
//! ```xml
//! <bsdf type="twosided"> <bsdf type="diffuse"/> </bsdf>
//! ```

mod conductor;
mod dielectric;
mod diffuse;
pub mod fresnel;
pub mod ior;

pub use conductor::Conductor;
pub use dielectric::{Dielectric, ThinDielectric};
pub use diffuse::Diffuse;

use crate::math::{Rgb, Vec2, Vec3};

/// Which quantity a path carries; it matters where BSDFs are not symmetric (refraction).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TransportMode {
    /// Camera paths carry radiance: refraction scales it by (η_i/η_t)².
    Radiance,
    /// Light paths (photons) carry importance / flux: no η² scaling (Veach 1997, §5.2).
    Importance,
}

/// The kind of lobe a sample came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lobe {
    /// Smooth diffuse reflection.
    DiffuseReflection,
    /// Ideal specular (delta) reflection.
    SpecularReflection,
    /// Ideal specular (delta) transmission.
    SpecularTransmission,
}

impl Lobe {
    /// True for delta lobes.
    #[must_use]
    pub fn is_specular(self) -> bool {
        matches!(self, Lobe::SpecularReflection | Lobe::SpecularTransmission)
    }
}

/// A sampled direction with its weight f·|cos θ_i|/pdf.
#[derive(Clone, Copy, Debug)]
pub struct BsdfSample {
    /// Sampled local direction.
    pub wi: Vec3,
    /// f · |cos θ_i| / pdf.
    pub weight: Rgb,
    /// Solid-angle density (for delta lobes: the discrete probability of the lobe).
    pub pdf: f32,
    /// Lobe that was sampled.
    pub lobe: Lobe,
    /// Relative index of refraction η_t/η_i crossed (1 for reflection).
    pub eta: f32,
}

/// A surface material.
#[derive(Clone, Debug)]
pub enum Bsdf {
    /// Lambertian reflection (`diffuse`).
    Diffuse(Diffuse),
    /// Smooth conductor (`conductor`).
    Conductor(Conductor),
    /// Smooth dielectric interface (`dielectric`).
    Dielectric(Dielectric),
    /// Thin dielectric sheet (`thindielectric`).
    ThinDielectric(ThinDielectric),
    /// Two one-sided BSDFs on the two sides of the surface (`twosided`).
    TwoSided(Box<[Bsdf; 2]>),
}

/// Flips a local direction to the other side of the surface.
fn flip(v: Vec3) -> Vec3 {
    Vec3::new(v.x, v.y, -v.z)
}

impl Bsdf {
    /// f(wo, wi) · |cos θ_i| for the non-delta lobes. `mode` matters for lobes that refract
    /// (none of the smooth ones yet); it is part of the signature so that every caller says it.
    #[must_use]
    #[allow(clippy::only_used_in_recursion)]
    pub fn eval(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> Rgb {
        match self {
            Bsdf::Diffuse(b) => b.eval(wo, wi),
            Bsdf::Conductor(_) | Bsdf::Dielectric(_) | Bsdf::ThinDielectric(_) => Rgb::ZERO,
            Bsdf::TwoSided(b) => {
                if wo.z >= 0.0 {
                    b[0].eval(wo, wi, mode)
                } else {
                    b[1].eval(flip(wo), flip(wi), mode)
                }
            }
        }
    }

    /// Solid-angle density with which [`Bsdf::sample`] picks `wi` by a non-delta lobe.
    #[must_use]
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        match self {
            Bsdf::Diffuse(b) => b.pdf(wo, wi),
            Bsdf::Conductor(_) | Bsdf::Dielectric(_) | Bsdf::ThinDielectric(_) => 0.0,
            Bsdf::TwoSided(b) => {
                if wo.z >= 0.0 {
                    b[0].pdf(wo, wi)
                } else {
                    b[1].pdf(flip(wo), flip(wi))
                }
            }
        }
    }

    /// Samples `wi` given `wo`: `u_lobe` chooses the lobe, `u` the direction.
    #[must_use]
    pub fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2, mode: TransportMode) -> Option<BsdfSample> {
        match self {
            Bsdf::Diffuse(b) => b.sample(wo, u),
            Bsdf::Conductor(b) => b.sample(wo),
            Bsdf::Dielectric(b) => b.sample(wo, u_lobe, mode),
            Bsdf::ThinDielectric(b) => b.sample(wo, u_lobe),
            Bsdf::TwoSided(b) => {
                if wo.z >= 0.0 {
                    b[0].sample(wo, u_lobe, u, mode)
                } else {
                    let mut s = b[1].sample(flip(wo), u_lobe, u, mode)?;
                    s.wi = flip(s.wi);
                    Some(s)
                }
            }
        }
    }

    /// True when the BSDF has a non-delta lobe: light sampling and photon storage apply.
    #[must_use]
    pub fn has_smooth_lobe(&self) -> bool {
        match self {
            Bsdf::Diffuse(_) => true,
            Bsdf::Conductor(_) | Bsdf::Dielectric(_) | Bsdf::ThinDielectric(_) => false,
            Bsdf::TwoSided(b) => b[0].has_smooth_lobe() || b[1].has_smooth_lobe(),
        }
    }

    /// True when the side that `wo` lies on has a non-delta lobe (a two-sided BSDF may be
    /// smooth on one side only).
    #[must_use]
    pub fn is_smooth_at(&self, wo: Vec3) -> bool {
        match self {
            Bsdf::TwoSided(b) => b[usize::from(wo.z < 0.0)].has_smooth_lobe(),
            _ => self.has_smooth_lobe(),
        }
    }
}

/// A BSDF that is Lambertian on each side that reflects: `diffuse`, or `twosided` with a
/// `diffuse` on both sides. The batched path tracer evaluates it for many paths at once, in
/// branch-free form but with the arithmetic of [`Bsdf`], so the results are bitwise the same.
#[derive(Clone, Copy, Debug)]
pub struct DiffuseSides {
    /// Albedo seen from the front (z > 0).
    pub front: Rgb,
    /// Albedo seen from the back, where `two_sided`.
    pub back: Rgb,
    /// `twosided`: the back reflects with `back` (else it is black).
    pub two_sided: bool,
}

impl DiffuseSides {
    /// The Lambertian sides of `bsdf`, if it has no other lobes.
    #[must_use]
    pub fn of(bsdf: &Bsdf) -> Option<DiffuseSides> {
        match bsdf {
            Bsdf::Diffuse(d) => Some(DiffuseSides { front: d.reflectance, back: Rgb::ZERO, two_sided: false }),
            Bsdf::TwoSided(b) => match &**b {
                [Bsdf::Diffuse(f), Bsdf::Diffuse(k)] => {
                    Some(DiffuseSides { front: f.reflectance, back: k.reflectance, two_sided: true })
                }
                _ => None,
            },
            _ => None,
        }
    }

    /// The side of the surface that `wo` (local) sees, as [`Bsdf::TwoSided`] picks it.
    #[must_use]
    #[inline]
    pub fn side(&self, wo: Vec3) -> DiffuseSide {
        let front = wo.z >= 0.0; // as `Bsdf::TwoSided` decides (NaN: the back)
        let back = self.two_sided && !front;
        DiffuseSide { lobe: Diffuse { reflectance: if back { self.back } else { self.front } }, back }
    }
}

/// The Lambertian lobe of a [`DiffuseSides`] towards one `wo`, and whether directions are
/// flipped to reach it (the back of a two-sided BSDF). Its methods are those of [`Bsdf`] for
/// that `wo`.
#[derive(Clone, Copy, Debug)]
pub struct DiffuseSide {
    /// The lobe.
    pub lobe: Diffuse,
    /// Directions are mirrored to the front (`flip`) before the lobe sees them.
    pub back: bool,
}

impl DiffuseSide {
    #[inline]
    fn orient(&self, v: Vec3) -> Vec3 {
        Vec3::new(v.x, v.y, if self.back { -v.z } else { v.z })
    }

    /// [`Bsdf::eval`].
    #[must_use]
    #[inline]
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Rgb {
        self.lobe.eval(self.orient(wo), self.orient(wi))
    }

    /// [`Bsdf::pdf`].
    #[must_use]
    #[inline]
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        self.lobe.pdf(self.orient(wo), self.orient(wi))
    }

    /// [`Bsdf::sample`] (a Lambertian lobe takes no `u_lobe`).
    #[must_use]
    #[inline]
    pub fn sample(&self, wo: Vec3, u: Vec2) -> Option<BsdfSample> {
        let mut s = self.lobe.sample(self.orient(wo), u)?;
        s.wi = self.orient(s.wi);
        Some(s)
    }
}

/// Mirror reflection about the local normal.
#[must_use]
pub fn reflect(wo: Vec3) -> Vec3 {
    Vec3::new(-wo.x, -wo.y, wo.z)
}
