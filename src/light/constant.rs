//! A constant environment (`constant`): radiance L arriving from every direction, from
//! infinitely far away.
//!
//! ```xml
//! <emitter type="constant"> <rgb name="radiance" value="1"/> </emitter>
//! ```
//! Its power is what crosses the scene's bounding sphere (radius R): Φ = 4π² R² L, and its
//! photons start on a disk of that sphere facing a uniform direction.

use super::{EmissionSample, LightModel, LightSample, facing_disk_point};
use crate::geometry::Shape;
use crate::info::rgb;
use crate::math::{INV_FOUR_PI, PI, Rgb, Vec2, Vec3, warp};
use crate::props::{Props, SceneResult};
use crate::spectrum::SpectrumUse;

/// Uniform radiance from all directions (an environment at infinity).
#[derive(Clone, Copy, Debug)]
pub struct Constant {
    /// Radiance.
    pub radiance: Rgb,
}

impl LightModel for Constant {
    fn from_props(props: &Props) -> SceneResult<Constant> {
        Ok(Constant { radiance: props.get_color("radiance", Rgb::ONE, SpectrumUse::Emission)? })
    }

    /// Φ = 4π² R² L: radiance L through a sphere of radius R from all directions.
    fn power(&self, _shapes: &[Shape], scene_radius: f32) -> Rgb {
        self.radiance * (4.0 * PI * PI * scene_radius * scene_radius)
    }

    /// Towards −w from a disk of radius R facing it: p_ω = 1/(4π), p_x = 1/(πR²).
    fn sample_emission(
        &self,
        _: &[Shape],
        (center, radius): (Vec3, f32),
        _u_sel: f32,
        u_pos: Vec2,
        u_dir: Vec2,
    ) -> Option<EmissionSample> {
        let w = warp::square_to_uniform_sphere(u_dir);
        let o = facing_disk_point((center, radius), w, u_pos);
        Some(EmissionSample {
            o,
            n: None,
            d: -w,
            weight: self.radiance * (4.0 * PI * PI * radius * radius),
            pdf_pos: 1.0 / (PI * radius * radius),
            pdf_dir: INV_FOUR_PI,
            delta: false,
            at_infinity: true,
        })
    }

    /// A point of the disk facing the direction, directions uniform on the sphere.
    fn pdf_emission(&self, _: &[Shape], (_, radius): (Vec3, f32), _p: Vec3, _n: Vec3, _d: Vec3) -> (f32, f32) {
        (1.0 / (PI * radius * radius), INV_FOUR_PI)
    }

    fn sample_li(&self, _shapes: &[Shape], p: Vec3, _u_sel: f32, u: Vec2) -> Option<LightSample> {
        let wi = warp::square_to_uniform_sphere(u);
        Some(LightSample::at_infinity(p, wi, self.radiance, INV_FOUR_PI, false))
    }

    fn pdf_li(&self, _shapes: &[Shape], _p: Vec3, _p_light: Vec3, _n_light: Vec3) -> f32 {
        INV_FOUR_PI
    }

    fn is_environment(&self) -> bool {
        true
    }

    fn environment(&self, _d: Vec3) -> Rgb {
        self.radiance
    }

    fn environment_pdf(&self, _d: Vec3) -> f32 {
        INV_FOUR_PI
    }

    fn describe(&self, _shapes: &[Shape]) -> String {
        format!("constant  radiance {} (power through the bounding sphere)", rgb(self.radiance))
    }
}
