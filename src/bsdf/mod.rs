//! BSDFs: a closed set of materials in an enum, evaluated in the local shading frame.
//!
//! Conventions (written once, used everywhere):
//! - `wo` and `wi` are local directions (z = shading normal), both pointing away from the
//!   surface: `wo` towards the camera (or where the photon came from — see [`TransportMode`]),
//!   `wi` the sampled / evaluated direction;
//! - [`Bsdf::eval`] returns f(wo, wi) · |cos θ_i| — **the cosine is included**, as in Mitsuba;
//! - [`BsdfSample::weight`] is f · |cos θ_i| / pdf;
//! - delta lobes (mirror, glass, plastic's coating) are only reached by [`Bsdf::sample`];
//!   `eval` and `pdf` cover the other lobes only;
//! - a BSDF whose parameters are textures is looked up at the hit first ([`Bsdf::at`]).
//!
//! Adding a plugin is one file that implements [`BsdfModel`] and one line in `bsdf_plugins!`.

mod blend;
mod bumpmap;
mod conductor;
mod dielectric;
mod diffuse;
pub mod fresnel;
pub mod ior;
mod mask;
pub mod microfacet;
mod normalmap;
pub mod perturbed;
mod phong;
mod plastic;
mod roughconductor;
mod roughdielectric;
mod roughplastic;
mod twosided;

pub use blend::Blend;
pub use bumpmap::BumpMap;
pub use conductor::Conductor;
pub use dielectric::{Dielectric, Factors, ThinDielectric};
pub(crate) use dielectric::{dielectric_lobe, radiance_compression, thin_reflectance};
pub use diffuse::Diffuse;
pub(crate) use diffuse::{lambert_f_cos, lambert_pdf, lambert_sample};
pub use mask::Mask;
pub use normalmap::NormalMap;
pub use phong::Phong;
pub use plastic::Plastic;
pub(crate) use plastic::{Coating, plastic_f_cos, plastic_pdf, plastic_sample};
pub use roughconductor::RoughConductor;
pub(crate) use roughconductor::{Metal, rough_conductor_f_cos, rough_conductor_pdf, rough_conductor_sample};
pub use roughdielectric::RoughDielectric;
pub(crate) use roughdielectric::{Glass, rough_dielectric_f_cos, rough_dielectric_pdf, rough_dielectric_sample};
pub use roughplastic::RoughPlastic;
pub(crate) use roughplastic::{
    RoughCoating, TABLE, Transmittance, rough_plastic_f_cos, rough_plastic_pdf, rough_plastic_sample,
};
pub use twosided::TwoSided;

use crate::math::{Rgb, Vec2, Vec3};
use crate::props::{Props, SceneResult};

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
    /// Glossy (rough, non-delta) reflection.
    GlossyReflection,
    /// Glossy (rough, non-delta) transmission.
    GlossyTransmission,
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

/// Where a BSDF is looked up ([`Bsdf::at`]): the texture coordinates, and for the plugins that
/// perturb the shading frame (`bumpmap`, `normalmap`) the surface's partial derivatives
/// ∂p/∂u, ∂p/∂v, its geometric normal and the direction `wo`, all in the local shading frame.
#[derive(Clone, Copy, Debug)]
pub struct SurfacePoint {
    /// Texture coordinates.
    pub uv: Vec2,
    /// ∂p/∂u, local.
    pub dp_du: Vec3,
    /// ∂p/∂v, local.
    pub dp_dv: Vec3,
    /// The geometric normal, local.
    pub ng: Vec3,
    /// The direction towards the viewer (or where the photon came from), local.
    pub wo: Vec3,
}

impl SurfacePoint {
    /// The point as the back of a two-sided BSDF sees it: every vector mirrored in the
    /// tangent plane.
    #[must_use]
    pub fn flipped(&self) -> SurfacePoint {
        let f = |v: Vec3| Vec3::new(v.x, v.y, -v.z);
        SurfacePoint { uv: self.uv, dp_du: f(self.dp_du), dp_dv: f(self.dp_dv), ng: f(self.ng), wo: f(self.wo) }
    }
}

/// Texture coordinates alone: a flat surface parametrised along the local x and y axes, seen
/// from its normal.
impl From<Vec2> for SurfacePoint {
    fn from(uv: Vec2) -> SurfacePoint {
        SurfacePoint { uv, dp_du: Vec3::X, dp_dv: Vec3::Y, ng: Vec3::Z, wo: Vec3::Z }
    }
}

/// What every BSDF plugin provides. [`Bsdf`] holds one of them and dispatches to it; each
/// plugin lives in its own file with its `from_props`, its XML and its tests.
pub trait BsdfModel {
    /// Builds the plugin from its properties and the BSDFs nested in it. (The caller checks
    /// afterwards that every property was used.)
    fn from_props(props: &Props) -> SceneResult<Self>
    where
        Self: Sized;

    /// f(wo, wi) · |cos θ_i| for the non-delta lobes (the default: none, a BSDF of delta
    /// lobes only, as are the next two defaults).
    fn eval(&self, _wo: Vec3, _wi: Vec3, _mode: TransportMode) -> Rgb {
        Rgb::ZERO
    }

    /// Solid-angle density with which `sample` picks `wi` by a non-delta lobe.
    fn pdf(&self, _wo: Vec3, _wi: Vec3) -> f32 {
        0.0
    }

    /// Samples `wi` given `wo`: `u_lobe` chooses the lobe, `u` the direction.
    fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2, mode: TransportMode) -> Option<BsdfSample>;

    /// True when the BSDF has a non-delta lobe: light sampling and photon storage apply.
    fn has_smooth_lobe(&self) -> bool {
        false
    }

    /// True when the side that `wo` lies on has a non-delta lobe that photon density
    /// estimation applies to (photons are stored there). Rough dielectrics have none: photon
    /// mapping follows their samples as it follows delta lobes.
    fn is_smooth_at(&self, _wo: Vec3) -> bool {
        self.has_smooth_lobe()
    }

    /// The probability that `sample` at `wo` picks a non-delta lobe: 1 for BSDFs without
    /// delta lobes, 0 for those without smooth ones. An integrator that estimates the smooth
    /// lobes by other means (the photon mapper) follows a sample only when it is a delta lobe
    /// and weights its own estimate by 1 / this probability.
    fn smooth_probability(&self, wo: Vec3) -> f32 {
        if self.is_smooth_at(wo) { 1.0 } else { 0.0 }
    }

    /// The BSDF at the surface point `p`, where some parameter is a texture or the shading
    /// frame is perturbed (`None`: the same everywhere).
    fn at(&self, _p: &SurfacePoint) -> Option<Self>
    where
        Self: Sized,
    {
        None
    }

    /// The parameters in a few words, for `foton info`.
    fn describe(&self) -> String;
}

/// The constructor of a plugin: its type's `from_props`, or the function named after `from`.
macro_rules! plugin_constructor {
    ($ty:ty) => {
        <$ty as BsdfModel>::from_props
    };
    ($ty:ty, $ctor:path) => {
        $ctor
    };
}

/// Declares [`Bsdf`] over the plugins: variant, type and the name scene files use (and a
/// constructor where a type serves two plugins).
macro_rules! bsdf_plugins {
    ($($(#[$doc:meta])* $variant:ident($ty:ty) = $name:literal $(from $ctor:path)?,)*) => {
        /// A surface material: one of the plugins, each in its own module.
        #[derive(Clone, Debug)]
        pub enum Bsdf {
            $($(#[$doc])* $variant($ty),)*
        }

        impl Bsdf {
            /// Builds the plugin that `props` names and checks that it used every property.
            pub fn from_props(props: &Props) -> SceneResult<Bsdf> {
                let bsdf = match props.plugin.as_str() {
                    $($name => plugin_constructor!($ty $(, $ctor)?)(props).map(Bsdf::$variant)?,)*
                    _ => return Err(props.unsupported()),
                };
                props.finish()?;
                Ok(bsdf)
            }

            /// The plugin's name in scene files.
            #[must_use]
            pub fn kind(&self) -> &'static str {
                match self { $(Bsdf::$variant(_) => $name,)* }
            }

            /// The plugin's name and parameters in a few words.
            #[must_use]
            pub fn describe(&self) -> String {
                match self { $(Bsdf::$variant(b) => format!("{}, {}", $name, b.describe()),)* }
            }

            /// [`BsdfModel::eval`]: f(wo, wi) · |cos θ_i| for the non-delta lobes.
            #[must_use]
            #[inline]
            pub fn eval(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> Rgb {
                match self { $(Bsdf::$variant(b) => b.eval(wo, wi, mode),)* }
            }

            /// [`BsdfModel::pdf`]: the solid-angle density of [`Bsdf::sample`]'s non-delta lobes.
            #[must_use]
            #[inline]
            pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
                match self { $(Bsdf::$variant(b) => b.pdf(wo, wi),)* }
            }

            /// [`BsdfModel::sample`]: `u_lobe` chooses the lobe, `u` the direction.
            #[must_use]
            #[inline]
            pub fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2, mode: TransportMode) -> Option<BsdfSample> {
                match self { $(Bsdf::$variant(b) => b.sample(wo, u_lobe, u, mode),)* }
            }

            /// [`BsdfModel::has_smooth_lobe`].
            #[must_use]
            pub fn has_smooth_lobe(&self) -> bool {
                match self { $(Bsdf::$variant(b) => b.has_smooth_lobe(),)* }
            }

            /// [`BsdfModel::at`]: the BSDF with its textures looked up at `uv`, or `None`
            /// where it has none.
            #[must_use]
            #[inline]
            pub fn at(&self, p: impl Into<SurfacePoint>) -> Option<Bsdf> {
                let p = p.into();
                match self { $(Bsdf::$variant(b) => b.at(&p).map(Bsdf::$variant),)* }
            }

            /// [`BsdfModel::smooth_probability`].
            #[must_use]
            pub fn smooth_probability(&self, wo: Vec3) -> f32 {
                match self { $(Bsdf::$variant(b) => b.smooth_probability(wo),)* }
            }

            /// [`BsdfModel::is_smooth_at`]: a two-sided BSDF may be smooth on one side only.
            #[must_use]
            pub fn is_smooth_at(&self, wo: Vec3) -> bool {
                match self { $(Bsdf::$variant(b) => b.is_smooth_at(wo),)* }
            }
        }
    };
}

bsdf_plugins! {
    /// Lambertian reflection.
    Diffuse(Diffuse) = "diffuse",
    /// Smooth conductor.
    Conductor(Conductor) = "conductor",
    /// Rough conductor (microfacet reflection).
    RoughConductor(RoughConductor) = "roughconductor",
    /// Diffuse plus a cosine-power lobe (Mitsuba 0.6).
    Phong(Phong) = "phong",
    /// Diffuse base under a smooth dielectric coating.
    Plastic(Plastic) = "plastic",
    /// Diffuse base under a rough dielectric coating.
    RoughPlastic(RoughPlastic) = "roughplastic",
    /// Smooth dielectric interface.
    Dielectric(Dielectric) = "dielectric",
    /// Rough dielectric interface (microfacet reflection and refraction).
    RoughDielectric(RoughDielectric) = "roughdielectric",
    /// Thin dielectric sheet.
    ThinDielectric(ThinDielectric) = "thindielectric",
    /// Two one-sided BSDFs on the two sides of the surface.
    TwoSided(TwoSided) = "twosided",
    /// A mixture of two BSDFs.
    Blend(Blend) = "blendbsdf",
    /// A mixture of any number of BSDFs (Mitsuba 0.6).
    Mixture(Blend) = "mixturebsdf" from Blend::mixture_from_props,
    /// A BSDF with an opacity: the rest passes straight through.
    Mask(Mask) = "mask",
    /// A BSDF under a height field.
    BumpMap(BumpMap) = "bumpmap",
    /// A BSDF under a normal map.
    NormalMap(NormalMap) = "normalmap",
}

/// A BSDF that is Lambertian on each side that reflects: `diffuse`, or `twosided` with a
/// `diffuse` on both sides. The batched path tracer evaluates it for many paths at once, in
/// branch-free form but with the arithmetic of [`Bsdf`], so the results are bitwise the same.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DiffuseSides {
    /// Albedo seen from the front (z > 0).
    pub front: Rgb,
    /// Albedo seen from the back, where `two_sided`.
    pub back: Rgb,
    /// `twosided`: the back reflects with `back` (else it is black).
    pub two_sided: bool,
}

impl DiffuseSides {
    /// The Lambertian sides of `bsdf`, if it has no other lobes and no texture.
    #[must_use]
    pub fn of(bsdf: &Bsdf) -> Option<DiffuseSides> {
        let mut textured = false;
        let sides = Self::at(bsdf, || {
            textured = true;
            Vec2::ZERO
        });
        sides.filter(|_| !textured)
    }

    /// The Lambertian sides of `bsdf` at a point, if it has no other lobes: a textured albedo
    /// is looked up at the point's texture coordinates `uv()` (asked for only then), as
    /// [`Diffuse`]'s `at` does.
    #[must_use]
    pub fn at(bsdf: &Bsdf, mut uv: impl FnMut() -> Vec2) -> Option<DiffuseSides> {
        let mut albedo = |d: &Diffuse| d.texture.as_ref().map_or(d.reflectance, |t| t.eval(uv()));
        match bsdf {
            Bsdf::Diffuse(d) => Some(DiffuseSides { front: albedo(d), back: Rgb::ZERO, two_sided: false }),
            Bsdf::TwoSided(b) => match &*b.sides {
                [Bsdf::Diffuse(f), Bsdf::Diffuse(k)] => {
                    Some(DiffuseSides { front: albedo(f), back: albedo(k), two_sided: true })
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
        DiffuseSide { reflectance: if back { self.back } else { self.front }, back }
    }
}

/// The Lambertian lobe of a [`DiffuseSides`] towards one `wo`, and whether directions are
/// flipped to reach it (the back of a two-sided BSDF). Its methods are those of [`Bsdf`] for
/// that `wo`.
#[derive(Clone, Copy, Debug)]
pub struct DiffuseSide {
    /// The lobe's albedo.
    pub reflectance: Rgb,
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
        Diffuse::new(self.reflectance).f_cos(self.orient(wo), self.orient(wi))
    }

    /// [`Bsdf::pdf`].
    #[must_use]
    #[inline]
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        Diffuse::new(self.reflectance).cosine_pdf(self.orient(wo), self.orient(wi))
    }

    /// [`Bsdf::sample`] (a Lambertian lobe takes no `u_lobe`).
    #[must_use]
    #[inline]
    pub fn sample(&self, wo: Vec3, u: Vec2) -> Option<BsdfSample> {
        let mut s = Diffuse::new(self.reflectance).sample_cosine(self.orient(wo), u)?;
        s.wi = self.orient(s.wi);
        Some(s)
    }
}

/// A colour in a few characters, for `describe`: one number where the channels agree.
pub(crate) fn short_rgb(c: Rgb) -> String {
    if c.r == c.g && c.g == c.b { format!("{}", c.r) } else { format!("({}, {}, {})", c.r, c.g, c.b) }
}

/// ", {name} {value}" where a factor is not the default 1, for `describe`.
pub(crate) fn factor(name: &str, p: &crate::texture::Param) -> String {
    if !p.is_textured() && p.value == Rgb::ONE { String::new() } else { format!(", {name} {}", p.describe()) }
}

/// Mirror reflection about the local normal.
#[must_use]
pub fn reflect(wo: Vec3) -> Vec3 {
    Vec3::new(-wo.x, -wo.y, wo.z)
}

/// Mirror reflection of `wo` about the (unit) microfacet normal `m`: 2 (wo·m) m − wo.
#[must_use]
pub fn reflect_about(wo: Vec3, m: Vec3) -> Vec3 {
    2.0 * wo.dot(m) * m - wo
}
