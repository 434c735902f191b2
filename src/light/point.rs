//! A point light (`point`): intensity I (W/sr) in every direction from one point.
//!
//! ```xml
//! <emitter type="point"> <point name="position" x="0" y="3" z="0"/> <rgb name="intensity" value="10"/> </emitter>
//! ```
//! or, instead of `position`, a `to_world` transform whose origin is the light (Mitsuba 3).

use super::{EmissionSample, LightModel, LightSample};
use crate::geometry::Shape;
use crate::info::{rgb, triple};
use crate::math::{INV_FOUR_PI, PI, Rgb, Vec2, Vec3, warp};
use crate::props::{Props, SceneResult};
use crate::spectrum::SpectrumUse;

/// An isotropic point light.
#[derive(Clone, Copy, Debug)]
pub struct Point {
    /// Position.
    pub position: Vec3,
    /// Radiant intensity (W/sr).
    pub intensity: Rgb,
}

impl LightModel for Point {
    fn from_props(props: &Props) -> SceneResult<Point> {
        let intensity = props.get_color("intensity", Rgb::ONE, SpectrumUse::Emission)?;
        if props.has("position") && props.has("to_world") {
            return Err(props.error("position", "give either 'position' or 'to_world', not both"));
        }
        let position = if props.has("to_world") {
            props.get_transform("to_world")?.transform_point3(Vec3::ZERO)
        } else {
            props.get_point("position", Vec3::ZERO)?
        };
        Ok(Point { position, intensity })
    }

    /// Φ = 4π I.
    fn power(&self, _shapes: &[Shape], _scene_radius: f32) -> Rgb {
        self.intensity * (4.0 * PI)
    }

    /// p_ω = 1/(4π): weight = 4π I.
    fn sample_emission(
        &self,
        _: &[Shape],
        _: (Vec3, f32),
        _u_sel: f32,
        _u_pos: Vec2,
        u_dir: Vec2,
    ) -> Option<EmissionSample> {
        Some(EmissionSample {
            o: self.position,
            n: None,
            d: warp::square_to_uniform_sphere(u_dir),
            weight: self.intensity * (4.0 * PI),
            pdf_pos: 1.0,
            pdf_dir: INV_FOUR_PI,
            delta: true,
            at_infinity: false,
        })
    }

    fn pdf_emission(&self, _: &[Shape], _: (Vec3, f32), _p: Vec3, _n: Vec3, _d: Vec3) -> (f32, f32) {
        (1.0, INV_FOUR_PI)
    }

    fn sample_li(&self, _shapes: &[Shape], p: Vec3, _u_sel: f32, _u: Vec2) -> Option<LightSample> {
        let to = self.position - p;
        let d2 = to.length_squared();
        if d2 == 0.0 {
            return None;
        }
        let distance = d2.sqrt();
        // E = I / d² (the cosine at the receiver is in the BSDF).
        Some(LightSample {
            wi: to * (1.0 / distance),
            p: self.position,
            n: None,
            distance,
            li: self.intensity / d2,
            pdf: 1.0,
            is_delta: true,
        })
    }

    fn describe(&self, _shapes: &[Shape]) -> String {
        format!("point     at {}: intensity {} W/sr", triple(self.position), rgb(self.intensity))
    }
}
