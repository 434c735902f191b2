//! A directional light (`directional`): parallel light from infinitely far away, of
//! irradiance E on a surface facing it.
//!
//! ```xml
//! <emitter type="directional"> <vector name="direction" x="0" y="-1" z="0"/> <rgb name="irradiance" value="3"/> </emitter>
//! ```
//! or, instead of `direction`, a `to_world` transform along whose local +z the light travels
//! (Mitsuba 3). Its power is what crosses the scene: Φ = E π R² through the disk of the scene's
//! bounding sphere (radius R) facing it, which is also where its photons start.

use super::{EmissionSample, LightModel, LightSample};
use crate::geometry::Shape;
use crate::info::{rgb, triple};
use crate::math::{PI, Rgb, Vec2, Vec3};
use crate::props::{Props, SceneResult};
use crate::spectrum::SpectrumUse;

/// Parallel light travelling along `d`.
#[derive(Clone, Copy, Debug)]
pub struct Directional {
    /// Unit direction of travel.
    pub d: Vec3,
    /// Irradiance E (W/m²) on a surface facing the light.
    pub irradiance: Rgb,
}

impl LightModel for Directional {
    fn from_props(props: &Props) -> SceneResult<Directional> {
        let irradiance = props.get_color("irradiance", Rgb::ONE, SpectrumUse::Emission)?;
        if props.has("direction") && props.has("to_world") {
            return Err(props.error("direction", "give either 'direction' or 'to_world', not both"));
        }
        // Along the local +z of to_world (Mitsuba 3), or the given direction.
        let d = if props.has("direction") {
            props.get_vector("direction", Vec3::Z)?
        } else {
            props.get_transform("to_world")?.transform_vector3(Vec3::Z)
        };
        let len = d.length();
        if !(len > 0.0 && len.is_finite()) {
            return Err(props.invalid(
                if props.has("direction") { "direction" } else { "to_world" },
                "the light's direction must be a finite, non-zero vector",
            ));
        }
        Ok(Directional { d: d / len, irradiance })
    }

    /// Φ = E π R² for a scene of bounding radius R.
    fn power(&self, _shapes: &[Shape], scene_radius: f32) -> Rgb {
        self.irradiance * (PI * scene_radius * scene_radius)
    }

    /// A photon leaving a uniform point of the disk of radius R facing d, outside the bounding
    /// sphere (`center`, `radius`): p_x = 1/(π R²), so it carries E π R².
    fn sample_emission(
        &self,
        _: &[Shape],
        (center, radius): (Vec3, f32),
        _u_sel: f32,
        u_pos: Vec2,
        _u_dir: Vec2,
    ) -> Option<EmissionSample> {
        let o = super::facing_disk_point((center, radius), -self.d, u_pos);
        let pdf_pos = 1.0 / (PI * radius * radius);
        Some(EmissionSample {
            o,
            n: None,
            d: self.d,
            weight: self.power(&[], radius),
            pdf_pos,
            pdf_dir: 1.0,
            delta: true,
            at_infinity: true,
        })
    }

    /// A point of the bounding sphere's disk, the one direction.
    fn pdf_emission(&self, _: &[Shape], (_, radius): (Vec3, f32), _p: Vec3, _n: Vec3, _d: Vec3) -> (f32, f32) {
        (1.0 / (PI * radius * radius), 1.0)
    }

    /// The light arriving at any point from −d: E, a delta in direction.
    fn sample_li(&self, _shapes: &[Shape], p: Vec3, _u_sel: f32, _u: Vec2) -> Option<LightSample> {
        let wi = -self.d;
        Some(LightSample::at_infinity(p, wi, self.irradiance, 1.0, true))
    }

    fn describe(&self, _shapes: &[Shape]) -> String {
        format!(
            "directional along {}: irradiance {} W/m² (power through the bounding sphere's disk)",
            triple(self.d),
            rgb(self.irradiance)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn photons_start_outside_the_scene_and_cross_it() {
        let light = Directional { d: Vec3::new(1.0, -2.0, 0.5).normalize(), irradiance: Rgb::new(1.0, 2.0, 3.0) };
        let (center, radius) = (Vec3::new(1.0, 2.0, 3.0), 2.0);
        for u in [Vec2::new(0.1, 0.9), Vec2::new(0.5, 0.5), Vec2::new(0.99, 0.01)] {
            let e = light.sample_emission(&[], (center, radius), 0.5, u, Vec2::ZERO).unwrap();
            // On the plane one radius before the centre, within the disk.
            let rel = e.o - center;
            assert!((rel.dot(light.d) + radius).abs() < 1e-5, "{rel:?}");
            assert!((rel + light.d * radius).length() <= radius * (1.0 + 1e-5));
            assert_eq!(e.d, light.d);
            assert!((e.weight.b - 3.0 * PI * 4.0).abs() < 1e-4);
        }
        let s = light.sample_li(&[], Vec3::ZERO, 0.5, Vec2::ZERO).unwrap();
        assert!(s.is_delta && s.distance.is_infinite() && (s.wi + light.d).length() < 1e-6);
    }
}
