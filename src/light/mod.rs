//! Light sources: a closed set in an enum. Area lights live on shapes; the others stand alone.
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

mod directional;
mod envmap;
mod small;

pub use directional::Directional;
pub use envmap::EnvMap;

pub(crate) use small::SmallLight;

use crate::geometry::{AreaSample, Shape};
use crate::math::{Frame, INV_FOUR_PI, Mat4, PI, Rgb, Vec2, Vec3, warp};
use std::sync::Arc;

/// A light source.
#[derive(Clone, Debug)]
pub enum Light {
    /// Emission from the front side of a shape.
    Area {
        /// The emitting shape.
        shape: u32,
        /// Emitted radiance.
        radiance: Rgb,
    },
    /// An isotropic point light.
    Point {
        /// Position.
        position: Vec3,
        /// Radiant intensity (W/sr).
        intensity: Rgb,
    },
    /// A spot light along its local +z.
    Spot {
        /// Local → world (rigid).
        to_world: Mat4,
        /// World → local.
        to_local: Mat4,
        /// Radiant intensity on the axis (W/sr).
        intensity: Rgb,
        /// Cut-off half-angle (radians).
        cutoff: f32,
        /// Half-angle of full intensity (radians), ≤ cutoff.
        beam_width: f32,
    },
    /// Uniform radiance from all directions (an environment at infinity).
    Constant {
        /// Radiance.
        radiance: Rgb,
    },
    /// Parallel light from infinitely far away.
    Directional(Directional),
    /// Radiance from every direction, from a latitude-longitude image.
    EnvMap(Arc<EnvMap>),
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

impl Light {
    /// Total emitted power (W per channel); `scene_radius` is the bounding-sphere radius that
    /// an environment light's power refers to.
    #[must_use]
    pub fn power(&self, shapes: &[Shape], scene_radius: f32) -> Rgb {
        match self {
            // Φ = π L A for a one-sided Lambertian emitter.
            Light::Area { shape, radiance } => *radiance * (PI * shapes[*shape as usize].area()),
            // Φ = 4π I.
            Light::Point { intensity, .. } => *intensity * (4.0 * PI),
            // Φ = 2π I [1 − (sin c − sin β)/(c − β)]: full intensity to β, linear falloff to c.
            Light::Spot { intensity, cutoff, beam_width, .. } => {
                let (c, b) = (*cutoff, *beam_width);
                let solid = if c - b > 1e-6 {
                    2.0 * PI * (1.0 - (c.sin() - b.sin()) / (c - b))
                } else {
                    2.0 * PI * (1.0 - c.cos())
                };
                *intensity * solid
            }
            // Φ = 4π² R² L: radiance L through a sphere of radius R from all directions.
            Light::Constant { radiance } => *radiance * (4.0 * PI * PI * scene_radius * scene_radius),
            Light::Directional(l) => l.power(scene_radius),
            // Φ = π R² ∫ L dω.
            Light::EnvMap(m) => m.integral() * (PI * scene_radius * scene_radius),
        }
    }

    /// True for lights at infinity that rays escaping the scene see (`constant`, `envmap`).
    #[must_use]
    pub fn is_environment(&self) -> bool {
        matches!(self, Light::Constant { .. } | Light::EnvMap(_))
    }

    /// Radiance that a ray escaping along `d` receives from this light (0 unless it is an
    /// environment).
    #[must_use]
    pub fn environment(&self, d: Vec3) -> Rgb {
        match self {
            Light::Constant { radiance } => *radiance,
            Light::EnvMap(m) => m.eval(d),
            _ => Rgb::ZERO,
        }
    }

    /// Solid-angle density with which [`Light::sample_li`] picks the direction `d` (0 unless
    /// this is an environment).
    #[must_use]
    pub fn environment_pdf(&self, d: Vec3) -> f32 {
        match self {
            Light::Constant { .. } => INV_FOUR_PI,
            Light::EnvMap(m) => m.pdf(d),
            _ => 0.0,
        }
    }

    /// Samples where and in which direction a photon leaves the light: `u_sel` picks an area
    /// light's triangle, `u_pos` the point, `u_dir` the direction. Area lights emit
    /// cosine-weighted and point lights uniformly (both exactly ∝ L_e cos, so every photon gets
    /// the light's power), spot lights uniformly inside the cut-off cone, and the environment
    /// from a disk of the scene's bounding sphere (`center`, `radius`) facing a uniform
    /// direction, a directional light from the disk facing its direction.
    #[must_use]
    pub fn sample_emission(
        &self,
        shapes: &[Shape],
        (center, radius): (Vec3, f32),
        u_sel: f32,
        u_pos: Vec2,
        u_dir: Vec2,
    ) -> Option<EmissionSample> {
        match self {
            Light::Area { shape, radiance } => {
                let s = shapes[*shape as usize].sample_area(u_sel, u_pos);
                // p_x = 1/A, p_ω = cos θ/π: weight = L cos θ A π / cos θ = π A L.
                let d = Frame::from_normal(s.n).to_world(warp::square_to_cosine_hemisphere(u_dir));
                (s.pdf > 0.0).then(|| EmissionSample { o: s.p, n: Some(s.n), d, weight: *radiance * (PI / s.pdf) })
            }
            // p_ω = 1/(4π): weight = 4π I.
            Light::Point { position, intensity } => Some(EmissionSample {
                o: *position,
                n: None,
                d: warp::square_to_uniform_sphere(u_dir),
                weight: *intensity * (4.0 * PI),
            }),
            Light::Spot { to_world, intensity, cutoff, beam_width, .. } => {
                // Uniform in the cone: p_ω = 1/(2π(1 − cos c)).
                let cos_max = cutoff.cos();
                let local = warp::square_to_uniform_cone(u_dir, cos_max);
                let falloff = Light::spot_falloff(local.z, *cutoff, *beam_width);
                (falloff > 0.0).then(|| EmissionSample {
                    o: to_world.transform_point3(Vec3::ZERO),
                    n: None,
                    d: to_world.transform_vector3(local).normalize(),
                    weight: *intensity * (falloff * 2.0 * PI * (1.0 - cos_max)),
                })
            }
            Light::Constant { radiance } => {
                // Towards −w from a disk of radius R facing it: p_ω = 1/(4π), p_x = 1/(πR²).
                let w = warp::square_to_uniform_sphere(u_dir);
                let o = facing_disk_point((center, radius), w, u_pos);
                Some(EmissionSample { o, n: None, d: -w, weight: *radiance * (4.0 * PI * PI * radius * radius) })
            }
            Light::Directional(l) => Some(l.sample_emission((center, radius), u_pos)),
            Light::EnvMap(m) => m.sample_emission((center, radius), u_pos, u_dir),
        }
    }

    /// Spot falloff for a local direction (Mitsuba's: linear in angle between β and c).
    #[must_use]
    pub fn spot_falloff(cos_theta: f32, cutoff: f32, beam_width: f32) -> f32 {
        if cos_theta <= cutoff.cos() {
            0.0
        } else if cos_theta >= beam_width.cos() {
            1.0
        } else {
            (cutoff - cos_theta.clamp(-1.0, 1.0).acos()) / (cutoff - beam_width)
        }
    }

    /// Samples incident light at `p`: `u_sel` picks the triangle of an area light, `u` the point
    /// or direction. `None` when the sample carries no light.
    #[must_use]
    pub fn sample_li(&self, shapes: &[Shape], p: Vec3, u_sel: f32, u: Vec2) -> Option<LightSample> {
        match self {
            Light::Area { shape, radiance } => area_li(shapes[*shape as usize].sample_area(u_sel, u), p, *radiance),
            Light::Point { position, intensity } => {
                let to = *position - p;
                let d2 = to.length_squared();
                if d2 == 0.0 {
                    return None;
                }
                let distance = d2.sqrt();
                // E = I / d² (the cosine at the receiver is in the BSDF).
                Some(LightSample {
                    wi: to * (1.0 / distance),
                    p: *position,
                    n: None,
                    distance,
                    li: *intensity / d2,
                    pdf: 1.0,
                    is_delta: true,
                })
            }
            Light::Spot { to_world, to_local, intensity, cutoff, beam_width } => {
                let position = to_world.transform_point3(Vec3::ZERO);
                let to = position - p;
                let d2 = to.length_squared();
                if d2 == 0.0 {
                    return None;
                }
                let distance = d2.sqrt();
                let local = to_local.transform_vector3(-to).normalize();
                let falloff = Light::spot_falloff(local.z, *cutoff, *beam_width);
                if falloff == 0.0 {
                    return None;
                }
                Some(LightSample {
                    wi: to * (1.0 / distance),
                    p: position,
                    n: None,
                    distance,
                    li: *intensity * (falloff / d2),
                    pdf: 1.0,
                    is_delta: true,
                })
            }
            Light::Constant { radiance } => {
                let wi = warp::square_to_uniform_sphere(u);
                Some(LightSample {
                    wi,
                    p: p + wi,
                    n: None,
                    distance: f32::INFINITY,
                    li: *radiance,
                    pdf: INV_FOUR_PI,
                    is_delta: false,
                })
            }
            Light::Directional(l) => Some(l.sample_li(p)),
            Light::EnvMap(m) => m.sample_li(p, u),
        }
    }

    /// Solid-angle density with which [`Light::sample_li`] from `p` reaches the point `p_light`
    /// with normal `n_light` (area lights) or the direction (environment).
    #[must_use]
    pub fn pdf_li(&self, shapes: &[Shape], p: Vec3, p_light: Vec3, n_light: Vec3) -> f32 {
        match self {
            Light::Area { shape, .. } => {
                let to = p_light - p;
                let d2 = to.length_squared();
                let cos_l = n_light.dot(-to).abs() / d2.sqrt();
                if cos_l == 0.0 { 0.0 } else { d2 / (cos_l * shapes[*shape as usize].area()) }
            }
            Light::Constant { .. } => INV_FOUR_PI,
            Light::EnvMap(m) => m.pdf((p_light - p).normalize()),
            Light::Point { .. } | Light::Spot { .. } | Light::Directional(_) => 0.0,
        }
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
    let to = s.p - p;
    let d2 = to.length_squared();
    let distance = d2.sqrt();
    let wi = to * (1.0 / distance);
    let cos_l = s.n.dot(-wi);
    if cos_l <= 0.0 || distance == 0.0 {
        return None;
    }
    // Area density → solid angle: p_ω = p_A d² / cos θ_l.
    let pdf = s.pdf * d2 / cos_l;
    Some(LightSample { wi, p: s.p, n: Some(s.n), distance, li: radiance, pdf, is_delta: false })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spot_power_is_the_integral_of_its_falloff() {
        let (cutoff, beam) = (30f32.to_radians(), 12f32.to_radians());
        let spot = Light::Spot {
            to_world: Mat4::IDENTITY,
            to_local: Mat4::IDENTITY,
            intensity: Rgb::ONE,
            cutoff,
            beam_width: beam,
        };
        // Φ/I = ∫ falloff dω = 2π ∫ falloff(θ) sin θ dθ, by the midpoint rule.
        let n = 100_000;
        let dtheta = cutoff / n as f32;
        let integral: f64 = (0..n)
            .map(|i| {
                let theta = (i as f32 + 0.5) * dtheta;
                f64::from(Light::spot_falloff(theta.cos(), cutoff, beam) * theta.sin() * dtheta)
            })
            .sum::<f64>()
            * 2.0
            * std::f64::consts::PI;
        let power = f64::from(spot.power(&[], 1.0).g);
        assert!((power / integral - 1.0).abs() < 1e-4, "{power} vs {integral}");
        let point = Light::Point { position: Vec3::ZERO, intensity: Rgb::splat(2.0) };
        assert!((point.power(&[], 1.0).r - 8.0 * PI).abs() < 1e-5);
        assert!(
            point.sample_li(&[], Vec3::ZERO, 0.5, Vec2::splat(0.5)).is_none(),
            "no light at the light's own position"
        );
    }
}
