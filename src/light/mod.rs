//! Light sources: one plugin per file, each implementing [`LightModel`]; [`Light`] holds one
//! of them and dispatches to it. Area lights live on shapes; the others stand alone.
//!
//! ```xml
//! <shape type="rectangle"> <emitter type="area"> <rgb name="radiance" value="20"/> </emitter> </shape>
//! <emitter type="point"> <point name="position" x="0" y="3" z="0"/> <rgb name="intensity" value="10"/> </emitter>
//! <emitter type="spot"> <transform name="to_world"> <lookat .../> </transform>
//!     <rgb name="intensity" value="10"/> <float name="cutoff_angle" value="20"/> <float name="beam_width" value="15"/> </emitter>
//! <emitter type="constant"> <rgb name="radiance" value="1"/> </emitter>
//! <emitter type="directional"> <vector name="direction" x="0" y="-1" z="0"/> <rgb name="irradiance" value="3"/> </emitter>
//! <emitter type="envmap"> <string name="filename" value="sky.exr"/> </emitter>
//! ```
//! Units as in Mitsuba: area `radiance` in W/(m² sr) leaving the front side only (power π L A);
//! point and spot `intensity` in W/sr (point power 4π I); constant `radiance` from every
//! direction; directional `irradiance` in W/m² on a surface facing it; envmap radiance from
//! its image times `scale`.
//!
//! Integrators ask a light for what they need (`sample_li`, `pdf_li`, `emitted`,
//! `environment`, `sample_emission`), never for its kind: adding an emitter is one file that
//! implements [`LightModel`] and one line in `light_plugins!`.

mod area;
mod constant;
mod directional;
mod envmap;
mod lane_light;
mod point;
mod spot;

pub use area::Area;
pub(crate) use area::{area_pdf_li, cone_li_lanes};
pub use constant::Constant;
pub use directional::Directional;
pub use envmap::EnvMap;
pub use point::Point;
pub use spot::Spot;

pub(crate) use lane_light::LaneLight;

use crate::geometry::{AreaSample, Shape};
use crate::lane::{Float, V3};
use crate::math::{Frame, Rgb, Vec2, Vec3, warp};
use crate::props::{Props, SceneResult};
use std::sync::Arc;

/// What every light plugin provides.
pub trait LightModel {
    /// Builds the plugin from its properties. (The caller checks afterwards that every
    /// property was used.)
    fn from_props(props: &Props) -> SceneResult<Self>
    where
        Self: Sized;

    /// Total emitted power (W per channel); `scene_radius` is the bounding-sphere radius that
    /// the power of a light at infinity refers to.
    fn power(&self, shapes: &[Shape], scene_radius: f32) -> Rgb;

    /// Samples where and in which direction a photon leaves the light: `u_sel` picks an area
    /// light's triangle, `u_pos` the point, `u_dir` the direction; lights at infinity start
    /// photons on a disk of the scene's bounding sphere (`center`, `radius`).
    fn sample_emission(
        &self,
        shapes: &[Shape],
        sphere: (Vec3, f32),
        u_sel: f32,
        u_pos: Vec2,
        u_dir: Vec2,
    ) -> Option<EmissionSample>;

    /// The densities (p_x, p_ω) with which [`LightModel::sample_emission`] starts a photon at
    /// `p` (normal `n`; for lights at infinity: any point of the disk) along `d`, as in the
    /// sample's `pdf_pos` and `pdf_dir`.
    fn pdf_emission(&self, shapes: &[Shape], sphere: (Vec3, f32), p: Vec3, n: Vec3, d: Vec3) -> (f32, f32);

    /// Samples incident light at `p`: `u_sel` picks the triangle of an area light, `u` the point
    /// or direction. `None` when the sample carries no light.
    fn sample_li(&self, shapes: &[Shape], p: Vec3, u_sel: f32, u: Vec2) -> Option<LightSample>;

    /// Solid-angle density with which [`LightModel::sample_li`] from `p` reaches the point
    /// `p_light` with normal `n_light` (area lights) or the direction (environment); 0 for
    /// delta lights (the default).
    fn pdf_li(&self, _shapes: &[Shape], _p: Vec3, _p_light: Vec3, _n_light: Vec3) -> f32 {
        0.0
    }

    /// True for lights at infinity that rays escaping the scene see.
    fn is_environment(&self) -> bool {
        false
    }

    /// Radiance that a ray escaping along `d` receives (0 unless an environment).
    fn environment(&self, _d: Vec3) -> Rgb {
        Rgb::ZERO
    }

    /// Solid-angle density with which `sample_li` picks the direction `d` (0 unless an
    /// environment).
    fn environment_pdf(&self, _d: Vec3) -> f32 {
        0.0
    }

    /// [`LightModel::environment`] and [`LightModel::environment_pdf`] of one direction.
    fn environment_and_pdf(&self, d: Vec3) -> (Rgb, f32) {
        (self.environment(d), self.environment_pdf(d))
    }

    /// Radiance leaving the light's shape towards `wo` at a point of normal `n` (0 unless the
    /// light lives on a shape).
    fn emitted(&self, _n: Vec3, _wo: Vec3) -> Rgb {
        Rgb::ZERO
    }

    /// The light in a line, for `foton info`.
    fn describe(&self, shapes: &[Shape]) -> String;
}

/// A shared light (a large environment map) is the light it holds.
impl<T: LightModel> LightModel for Arc<T> {
    fn from_props(props: &Props) -> SceneResult<Arc<T>> {
        T::from_props(props).map(Arc::new)
    }
    fn power(&self, shapes: &[Shape], scene_radius: f32) -> Rgb {
        (**self).power(shapes, scene_radius)
    }
    fn sample_emission(
        &self,
        shapes: &[Shape],
        sphere: (Vec3, f32),
        u_sel: f32,
        u_pos: Vec2,
        u_dir: Vec2,
    ) -> Option<EmissionSample> {
        (**self).sample_emission(shapes, sphere, u_sel, u_pos, u_dir)
    }
    fn pdf_emission(&self, shapes: &[Shape], sphere: (Vec3, f32), p: Vec3, n: Vec3, d: Vec3) -> (f32, f32) {
        (**self).pdf_emission(shapes, sphere, p, n, d)
    }
    fn sample_li(&self, shapes: &[Shape], p: Vec3, u_sel: f32, u: Vec2) -> Option<LightSample> {
        (**self).sample_li(shapes, p, u_sel, u)
    }
    fn pdf_li(&self, shapes: &[Shape], p: Vec3, p_light: Vec3, n_light: Vec3) -> f32 {
        (**self).pdf_li(shapes, p, p_light, n_light)
    }
    fn is_environment(&self) -> bool {
        (**self).is_environment()
    }
    fn environment(&self, d: Vec3) -> Rgb {
        (**self).environment(d)
    }
    fn environment_pdf(&self, d: Vec3) -> f32 {
        (**self).environment_pdf(d)
    }
    fn environment_and_pdf(&self, d: Vec3) -> (Rgb, f32) {
        (**self).environment_and_pdf(d)
    }
    fn emitted(&self, n: Vec3, wo: Vec3) -> Rgb {
        (**self).emitted(n, wo)
    }
    fn describe(&self, shapes: &[Shape]) -> String {
        (**self).describe(shapes)
    }
}

/// Declares [`Light`] over the plugins: variant, type and the name scene files use.
macro_rules! light_plugins {
    ($($(#[$doc:meta])* $variant:ident($ty:ty) = $name:literal,)*) => {
        /// A light source: one of the plugins, each in its own module.
        #[derive(Clone, Debug)]
        pub enum Light {
            $($(#[$doc])* $variant($ty),)*
        }

        impl Light {
            /// Builds the plugin that `props` names and checks that it used every property.
            pub fn from_props(props: &Props) -> SceneResult<Light> {
                let light = match props.plugin.as_str() {
                    $($name => <$ty as LightModel>::from_props(props).map(Light::$variant)?,)*
                    _ => return Err(props.unsupported()),
                };
                props.finish()?;
                Ok(light)
            }

            /// The plugin's name in scene files.
            #[must_use]
            pub fn kind(&self) -> &'static str {
                match self { $(Light::$variant(_) => $name,)* }
            }

            /// [`LightModel::power`].
            #[must_use]
            pub fn power(&self, shapes: &[Shape], scene_radius: f32) -> Rgb {
                match self { $(Light::$variant(l) => l.power(shapes, scene_radius),)* }
            }

            /// [`LightModel::sample_emission`].
            #[must_use]
            pub fn sample_emission(&self, shapes: &[Shape], sphere: (Vec3, f32), u_sel: f32, u_pos: Vec2, u_dir: Vec2) -> Option<EmissionSample> {
                match self { $(Light::$variant(l) => l.sample_emission(shapes, sphere, u_sel, u_pos, u_dir),)* }
            }

            /// [`LightModel::pdf_emission`].
            #[must_use]
            pub fn pdf_emission(&self, shapes: &[Shape], sphere: (Vec3, f32), p: Vec3, n: Vec3, d: Vec3) -> (f32, f32) {
                match self { $(Light::$variant(l) => l.pdf_emission(shapes, sphere, p, n, d),)* }
            }

            /// [`LightModel::sample_li`].
            #[must_use]
            #[inline]
            pub fn sample_li(&self, shapes: &[Shape], p: Vec3, u_sel: f32, u: Vec2) -> Option<LightSample> {
                match self { $(Light::$variant(l) => l.sample_li(shapes, p, u_sel, u),)* }
            }

            /// [`LightModel::pdf_li`].
            #[must_use]
            #[inline]
            pub fn pdf_li(&self, shapes: &[Shape], p: Vec3, p_light: Vec3, n_light: Vec3) -> f32 {
                match self { $(Light::$variant(l) => l.pdf_li(shapes, p, p_light, n_light),)* }
            }

            /// [`LightModel::is_environment`].
            #[must_use]
            pub fn is_environment(&self) -> bool {
                match self { $(Light::$variant(l) => l.is_environment(),)* }
            }

            /// [`LightModel::environment`].
            #[must_use]
            pub fn environment(&self, d: Vec3) -> Rgb {
                match self { $(Light::$variant(l) => l.environment(d),)* }
            }

            /// [`LightModel::environment_pdf`].
            #[must_use]
            pub fn environment_pdf(&self, d: Vec3) -> f32 {
                match self { $(Light::$variant(l) => l.environment_pdf(d),)* }
            }

            /// [`LightModel::environment_and_pdf`].
            #[must_use]
            pub fn environment_and_pdf(&self, d: Vec3) -> (Rgb, f32) {
                match self { $(Light::$variant(l) => l.environment_and_pdf(d),)* }
            }

            /// [`LightModel::emitted`].
            #[must_use]
            #[inline]
            pub fn emitted(&self, n: Vec3, wo: Vec3) -> Rgb {
                match self { $(Light::$variant(l) => l.emitted(n, wo),)* }
            }

            /// [`LightModel::describe`].
            #[must_use]
            pub fn describe(&self, shapes: &[Shape]) -> String {
                match self { $(Light::$variant(l) => l.describe(shapes),)* }
            }
        }
    };
}

light_plugins! {
    /// Emission from the front side of a shape.
    Area(Area) = "area",
    /// An isotropic point light.
    Point(Point) = "point",
    /// A spot light along its local +z.
    Spot(Spot) = "spot",
    /// Uniform radiance from all directions (an environment at infinity).
    Constant(Constant) = "constant",
    /// Parallel light from infinitely far away.
    Directional(Directional) = "directional",
    /// Radiance from every direction, from a latitude-longitude image.
    EnvMap(Arc<EnvMap>) = "envmap",
}

impl Light {
    /// The area light, for the kernels that sample small emitting meshes themselves.
    #[must_use]
    pub fn area(&self) -> Option<&Area> {
        if let Light::Area(a) = self { Some(a) } else { None }
    }
}

/// A photon's start: a ray leaving a light and the flux it carries before the choice of light
/// and the photon count divide it.
#[derive(Clone, Copy, Debug)]
pub struct EmissionSample {
    /// Origin on the light (for an environment: on a disk outside the scene).
    pub o: Vec3,
    /// The surface normal at `o` (area lights), for offsetting the first ray.
    pub n: Option<Vec3>,
    /// Unit direction of travel.
    pub d: Vec3,
    /// L_e |cos θ| / (p_x p_ω): the photon's flux before dividing by p_light and N.
    pub weight: Rgb,
    /// p_x: the area density of `o` (1 for a point's delta position).
    pub pdf_pos: f32,
    /// p_ω: the solid-angle density of `d` (1 for a delta direction).
    pub pdf_dir: f32,
    /// True where `o` or `d` is a delta (point, spot, directional): no other strategy finds it.
    pub delta: bool,
    /// True where the light is infinitely far away and `o` stands in for it on a disk.
    pub at_infinity: bool,
}

/// A light sample seen from a reference point: direction, distance and incident radiance.
#[derive(Clone, Copy, Debug)]
pub struct LightSample {
    /// Unit direction from the reference point to the light.
    pub wi: Vec3,
    /// The sampled point (for shadow rays); unused when `distance` is infinite.
    pub p: Vec3,
    /// Normal at the sampled point, if it lies on a surface.
    pub n: Option<Vec3>,
    /// Distance to the sampled point (∞ for the environment).
    pub distance: f32,
    /// Incident radiance (delta lights: intensity / d²).
    pub li: Rgb,
    /// Solid-angle density (1 for delta lights).
    pub pdf: f32,
    /// True for point and spot lights (no MIS possible).
    pub is_delta: bool,
}

impl LightSample {
    /// Light from infinitely far away in the direction `wi` from `p` (the shadow ray's target
    /// stands one unit along it, unused at an infinite distance).
    #[must_use]
    pub fn at_infinity(p: Vec3, wi: Vec3, li: Rgb, pdf: f32, is_delta: bool) -> LightSample {
        LightSample { wi, p: p + wi, n: None, distance: f32::INFINITY, li, pdf, is_delta }
    }
}

/// A uniform point (from `u`) of the disk of radius R centred at `center` + R n and
/// perpendicular to n: where light from infinitely far away in direction n enters the bounding
/// sphere (`center`, R).
#[must_use]
pub(crate) fn facing_disk_point((center, radius): (Vec3, f32), n: Vec3, u: Vec2) -> Vec3 {
    let disk = warp::square_to_uniform_disk_concentric(u) * radius;
    center + Frame::from_normal(n).to_world(Vec3::new(disk.x, disk.y, radius))
}

/// The incident light at `p` from the point `s` of an area light of radiance `radiance`
/// (`None` when `p` sees its back).
#[must_use]
#[inline(always)]
pub fn area_li(s: AreaSample, p: Vec3, radiance: Rgb) -> Option<LightSample> {
    let (wi, distance, pdf, ok) = area_li_lanes(s.p.into(), s.n.into(), s.pdf, p.into());
    ok.then(|| LightSample { wi: wi.into(), p: s.p, n: Some(s.n), distance, li: radiance, pdf, is_delta: false })
}

/// [`area_li`] of the lanes' points `p` towards the points `p_light` with normals `n_light`
/// and area densities `pdf_area`: the direction, the distance, the solid-angle density, and
/// whether the light's front faces `p` at a positive distance.
#[inline(always)]
pub(crate) fn area_li_lanes<F: Float>(p_light: V3<F>, n_light: V3<F>, pdf_area: F, p: V3<F>) -> (V3<F>, F, F, F::Mask) {
    let zero = F::splat(0.0);
    let to = p_light - p;
    let d2 = to.dot(to);
    let distance = d2.sqrt();
    let wi = to.scale(F::splat(1.0) / distance);
    let cos_l = n_light.dot(-wi);
    // Area density → solid angle: p_ω = p_A d² / cos θ_l.
    (wi, distance, pdf_area * d2 / cos_l, !cos_l.le(zero) & !distance.eq(zero))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::PI;

    #[test]
    fn a_point_light_radiates_four_pi_its_intensity() {
        let point = Light::Point(Point { position: Vec3::ZERO, intensity: Rgb::splat(2.0) });
        assert!((point.power(&[], 1.0).r - 8.0 * PI).abs() < 1e-5);
        assert!(
            point.sample_li(&[], Vec3::ZERO, 0.5, Vec2::splat(0.5)).is_none(),
            "no light at the light's own position"
        );
    }
}
