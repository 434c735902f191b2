//! A spot light (`spot`) along the local +z of its `to_world`: intensity I on the axis, full
//! to `beam_width` and falling linearly in angle to zero at `cutoff_angle` (Mitsuba's falloff).
//!
//! ```xml
//! <emitter type="spot"> <transform name="to_world"> <lookat origin="0, 3, 0" target="0, 0, 0"/> </transform>
//!     <rgb name="intensity" value="10"/> <float name="cutoff_angle" value="20"/> <float name="beam_width" value="15"/> </emitter>
//! ```

use super::{EmissionSample, LightModel, LightSample};
use crate::geometry::Shape;
use crate::info::{num, rgb};
use crate::math::{Mat4, PI, Rgb, Vec2, Vec3, warp};
use crate::props::{Props, SceneResult};
use crate::spectrum::SpectrumUse;

/// A spot light along its local +z.
#[derive(Clone, Copy, Debug)]
pub struct Spot {
    /// Local → world (rigid).
    pub to_world: Mat4,
    /// World → local.
    pub to_local: Mat4,
    /// Radiant intensity on the axis (W/sr).
    pub intensity: Rgb,
    /// Cut-off half-angle (radians).
    pub cutoff: f32,
    /// Half-angle of full intensity (radians), ≤ cutoff.
    pub beam_width: f32,
}

impl Spot {
    /// Falloff for a local direction: 1 within β, linear in angle to 0 at c.
    #[must_use]
    pub fn falloff(&self, cos_theta: f32) -> f32 {
        if cos_theta <= self.cutoff.cos() {
            0.0
        } else if cos_theta >= self.beam_width.cos() {
            1.0
        } else {
            (self.cutoff - cos_theta.clamp(-1.0, 1.0).acos()) / (self.cutoff - self.beam_width)
        }
    }
}

/// The transform if it is rigid (rotation + translation), normalised.
fn rigid(m: &Mat4) -> Option<Mat4> {
    let (scale, rot, t) = m.to_scale_rotation_translation();
    ((scale - Vec3::ONE).abs().max_element() < 1e-3 && rot.is_finite()).then(|| Mat4::from_rotation_translation(rot, t))
}

impl LightModel for Spot {
    fn from_props(props: &Props) -> SceneResult<Spot> {
        let intensity = props.get_color("intensity", Rgb::ONE, SpectrumUse::Emission)?;
        let cutoff = props.get_float("cutoff_angle", 20.0)?;
        let beam = props.get_float("beam_width", cutoff * 0.75)?;
        if !(cutoff > 0.0 && cutoff <= 180.0) {
            return Err(props.invalid("cutoff_angle", format!("must lie in (0, 180] degrees, not {cutoff}")));
        }
        if !(beam > 0.0 && beam <= cutoff) {
            return Err(props.invalid("beam_width", format!("must lie in (0, cutoff_angle], not {beam}")));
        }
        let m = props.get_transform("to_world")?;
        let to_world = rigid(&m).ok_or_else(|| props.error("to_world", "a spot light's to_world must be rigid"))?;
        Ok(Spot {
            to_local: to_world.inverse(),
            to_world,
            intensity,
            cutoff: cutoff.to_radians(),
            beam_width: beam.to_radians(),
        })
    }

    /// Φ = 2π I [1 − (sin c − sin β)/(c − β)]: full intensity to β, linear falloff to c.
    fn power(&self, _shapes: &[Shape], _scene_radius: f32) -> Rgb {
        let (c, b) = (self.cutoff, self.beam_width);
        let solid =
            if c - b > 1e-6 { 2.0 * PI * (1.0 - (c.sin() - b.sin()) / (c - b)) } else { 2.0 * PI * (1.0 - c.cos()) };
        self.intensity * solid
    }

    /// Uniform in the cone: p_ω = 1/(2π(1 − cos c)).
    fn sample_emission(
        &self,
        _: &[Shape],
        _: (Vec3, f32),
        _u_sel: f32,
        _u_pos: Vec2,
        u_dir: Vec2,
    ) -> Option<EmissionSample> {
        let cos_max = self.cutoff.cos();
        let local = warp::square_to_uniform_cone(u_dir, cos_max);
        let falloff = self.falloff(local.z);
        (falloff > 0.0).then(|| EmissionSample {
            o: self.to_world.transform_point3(Vec3::ZERO),
            n: None,
            d: self.to_world.transform_vector3(local).normalize(),
            weight: self.intensity * (falloff * 2.0 * PI * (1.0 - cos_max)),
            pdf_pos: 1.0,
            pdf_dir: warp::uniform_cone_pdf(cos_max),
            delta: true,
            at_infinity: false,
        })
    }

    /// Directions uniform in the cone of `cutoff_angle`.
    fn pdf_emission(&self, _: &[Shape], _: (Vec3, f32), _p: Vec3, _n: Vec3, d: Vec3) -> (f32, f32) {
        let cos_max = self.cutoff.cos();
        let inside = self.to_local.transform_vector3(d).normalize().z > cos_max;
        (1.0, if inside { warp::uniform_cone_pdf(cos_max) } else { 0.0 })
    }

    fn sample_li(&self, _shapes: &[Shape], p: Vec3, _u_sel: f32, _u: Vec2) -> Option<LightSample> {
        let position = self.to_world.transform_point3(Vec3::ZERO);
        let to = position - p;
        let d2 = to.length_squared();
        if d2 == 0.0 {
            return None;
        }
        let distance = d2.sqrt();
        let falloff = self.falloff(self.to_local.transform_vector3(-to).normalize().z);
        if falloff == 0.0 {
            return None;
        }
        Some(LightSample {
            wi: to * (1.0 / distance),
            p: position,
            n: None,
            distance,
            li: self.intensity * (falloff / d2),
            pdf: 1.0,
            is_delta: true,
        })
    }

    fn describe(&self, _shapes: &[Shape]) -> String {
        format!(
            "spot      intensity {} W/sr, cutoff {}°, beam width {}°",
            rgb(self.intensity),
            num(self.cutoff.to_degrees()),
            num(self.beam_width.to_degrees())
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spot_power_is_the_integral_of_its_falloff() {
        let (cutoff, beam) = (30f32.to_radians(), 12f32.to_radians());
        let spot =
            Spot { to_world: Mat4::IDENTITY, to_local: Mat4::IDENTITY, intensity: Rgb::ONE, cutoff, beam_width: beam };
        // Φ/I = ∫ falloff dω = 2π ∫ falloff(θ) sin θ dθ, by the midpoint rule.
        let n = 100_000;
        let dtheta = cutoff / n as f32;
        let integral: f64 = (0..n)
            .map(|i| {
                let theta = (i as f32 + 0.5) * dtheta;
                f64::from(spot.falloff(theta.cos()) * theta.sin() * dtheta)
            })
            .sum::<f64>()
            * 2.0
            * std::f64::consts::PI;
        let power = f64::from(spot.power(&[], 1.0).g);
        assert!((power / integral - 1.0).abs() < 1e-4, "{power} vs {integral}");
    }
}
