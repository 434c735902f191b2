//! An area light (`area`), attached to a shape: radiance L leaving the front side of every
//! point, the same in every direction (a one-sided Lambertian emitter).
//!
//! ```xml
//! <shape type="rectangle"> <emitter type="area"> <rgb name="radiance" value="20"/> </emitter> </shape>
//! ```

use super::{EmissionSample, LightModel, LightSample, area_li};
use crate::geometry::Shape;
use crate::info::{num, rgb, shape};
use crate::lane::{Float, V3, select};
use crate::math::{Frame, INV_PI, PI, Rgb, Vec2, Vec3, warp};
use crate::props::{Props, SceneResult};
use crate::spectrum::SpectrumUse;

/// Emission from the front side of a shape.
#[derive(Clone, Copy, Debug)]
pub struct Area {
    /// The emitting shape (set when the light is attached to it).
    pub shape: u32,
    /// Emitted radiance.
    pub radiance: Rgb,
}

impl LightModel for Area {
    /// The light alone; the loader sets `shape` when it attaches it.
    fn from_props(props: &Props) -> SceneResult<Area> {
        Ok(Area { shape: u32::MAX, radiance: props.get_color("radiance", Rgb::ONE, SpectrumUse::Emission)? })
    }

    /// Φ = π L A.
    fn power(&self, shapes: &[Shape], _scene_radius: f32) -> Rgb {
        self.radiance * (PI * shapes[self.shape as usize].area())
    }

    fn sample_emission(
        &self,
        shapes: &[Shape],
        _: (Vec3, f32),
        u_sel: f32,
        u_pos: Vec2,
        u_dir: Vec2,
    ) -> Option<EmissionSample> {
        let s = shapes[self.shape as usize].sample_area(u_sel, u_pos);
        // p_x = 1/A, p_ω = cos θ/π: weight = L cos θ A π / cos θ = π A L.
        let d = Frame::from_normal(s.n).to_world(warp::square_to_cosine_hemisphere(u_dir));
        let pdf_dir = d.dot(s.n).max(0.0) * INV_PI;
        (s.pdf > 0.0).then(|| EmissionSample {
            o: s.p,
            n: Some(s.n),
            d,
            weight: self.radiance * (PI / s.pdf),
            pdf_pos: s.pdf,
            pdf_dir,
            delta: false,
            at_infinity: false,
        })
    }

    /// p_x = 1/A, p_ω = cos θ/π on the front side.
    fn pdf_emission(&self, shapes: &[Shape], _: (Vec3, f32), _p: Vec3, n: Vec3, d: Vec3) -> (f32, f32) {
        (1.0 / shapes[self.shape as usize].area(), d.dot(n).max(0.0) * INV_PI)
    }

    fn sample_li(&self, shapes: &[Shape], p: Vec3, u_sel: f32, u: Vec2) -> Option<LightSample> {
        area_li(shapes[self.shape as usize].sample_area(u_sel, u), p, self.radiance)
    }

    /// Area density → solid angle: p_ω = d² / (|cos θ_l| A).
    fn pdf_li(&self, shapes: &[Shape], p: Vec3, p_light: Vec3, n_light: Vec3) -> f32 {
        area_pdf_li(p.into(), p_light.into(), n_light.into(), shapes[self.shape as usize].area())
    }

    fn emitted(&self, n: Vec3, wo: Vec3) -> Rgb {
        if n.dot(wo) > 0.0 { self.radiance } else { Rgb::ZERO }
    }

    fn describe(&self, shapes: &[Shape]) -> String {
        let sh = &shapes[self.shape as usize];
        format!(
            "area      on shape {} ({}, area {}): radiance {}",
            self.shape,
            shape(sh),
            num(sh.area()),
            rgb(self.radiance)
        )
    }
}

/// [`Area::pdf_li`] of the lanes: the solid-angle density at `p` of the points `p_light` with
/// normals `n_light` on a light of area `area`, d² / (|cos θ_l| A) (0 where cos θ_l = 0).
#[inline(always)]
pub(crate) fn area_pdf_li<F: Float>(p: V3<F>, p_light: V3<F>, n_light: V3<F>, area: F) -> F {
    let zero = F::splat(0.0);
    let to = p_light - p;
    let d2 = to.dot(to);
    let cos_l = n_light.dot(-to).abs() / d2.sqrt();
    select(cos_l.eq(zero), zero, d2 / (cos_l * area))
}
