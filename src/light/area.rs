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

/// The direction and distance from `p` to the point `p_light` (normal `n`) of a sphere light's
/// cone sample, in any lanes, and whether the light's front faces `p` at a positive distance:
/// only the front emits, and rounding at the cap's rim may give a point turned away.
#[inline(always)]
pub(crate) fn cone_li_lanes<F: Float>(p_light: V3<F>, n: V3<F>, p: V3<F>) -> (V3<F>, F, F::Mask) {
    let to = p_light - p;
    let distance = to.dot(to).sqrt();
    let wi = V3::new(to.x / distance, to.y / distance, to.z / distance);
    (wi, distance, n.dot(wi).lt(F::splat(0.0)) & distance.gt(F::splat(0.0)))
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

    /// A sphere seen from outside: a direction in the cone it subtends ([`Shape::sample_cone`]);
    /// any other shape: a point by area.
    fn sample_li(&self, shapes: &[Shape], p: Vec3, u_sel: f32, u: Vec2) -> Option<LightSample> {
        let sh = &shapes[self.shape as usize];
        let Some((p_light, n, pdf)) = sh.sample_cone(p, u) else {
            return area_li(sh.sample_area(u_sel, u), p, self.radiance);
        };
        let (wi, distance, facing) = cone_li_lanes(p_light.into(), n.into(), p.into());
        facing.then_some(LightSample {
            wi: wi.into(),
            p: p_light,
            n: Some(n),
            distance,
            li: self.radiance,
            pdf,
            is_delta: false,
        })
    }

    /// A sphere seen from outside: the cone's 1 / (2π (1 − cos θ_max)); any other shape: the
    /// area density in solid angle, p_ω = d² / (|cos θ_l| A).
    fn pdf_li(&self, shapes: &[Shape], p: Vec3, p_light: Vec3, n_light: Vec3) -> f32 {
        let sh = &shapes[self.shape as usize];
        sh.cone_pdf(p).unwrap_or_else(|| area_pdf_li(p.into(), p_light.into(), n_light.into(), sh.area()))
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::ShapeKind;
    use crate::sampler::Sampler;

    /// A sphere light seen from outside, from near, far and where its cone is narrow: every
    /// sample lies on the cap that the point sees, with the density `pdf_li` gives it, and the
    /// samples' estimate of the irradiance on a plane facing the sphere, π L sin² θ_max, is
    /// within four standard errors.
    #[test]
    fn a_sphere_light_is_sampled_over_the_cone_it_subtends() {
        let (center, radius) = (Vec3::new(0.3, -0.2, 1.0), 0.5);
        let shapes = [Shape::new(ShapeKind::Sphere { center, radius }, 0, Some(0), false)];
        let light = Area { shape: 0, radiance: Rgb::splat(2.0) };
        let mut s = Sampler::new(5, 0, 0);
        for dist in [0.55, 1.0, 3.0, 40.0] {
            let dir = Vec3::new(0.6, 0.0, -0.8);
            let p = center + dir * dist;
            let sin2_max = (radius / dist).powi(2);
            let n_p = -dir;
            let (n, mut sum, mut sum2) = (20_000, 0.0f64, 0.0f64);
            for _ in 0..n {
                let ls = light.sample_li(&shapes, p, s.next_1d(), s.next_2d()).expect("a sample from outside");
                assert!(((ls.p - center).length() - radius).abs() < 1e-4 * dist, "off the sphere: {:?}", ls.p);
                let n_l = ls.n.unwrap();
                assert!(n_l.dot(ls.wi) < 0.0, "a point on the far side");
                let pdf = light.pdf_li(&shapes, p, ls.p, n_l);
                assert!((pdf - ls.pdf).abs() <= 1e-5 * pdf, "pdf {} against pdf_li {pdf}", ls.pdf);
                let e = f64::from(ls.li.r * ls.wi.dot(n_p).max(0.0) / ls.pdf);
                (sum, sum2) = (sum + e, sum2 + e * e);
            }
            let mean = sum / f64::from(n);
            let se = ((sum2 / f64::from(n) - mean * mean).max(0.0) / f64::from(n)).sqrt();
            let want = f64::from(PI * 2.0 * sin2_max);
            assert!((mean - want).abs() <= 4.0 * se + 1e-5 * want, "d = {dist}: {mean} against {want} (se {se})");
        }
        // From inside, from on the sphere and for a sphere facing inwards: sampled by area.
        assert!(shapes[0].cone_pdf(center).is_none());
        assert!(shapes[0].cone_pdf(center + Vec3::new(0.0, radius * 1.0001, 0.0)).is_none());
        let inward = Shape::new(ShapeKind::Sphere { center, radius }, 0, Some(0), true);
        assert!(inward.cone_pdf(center + Vec3::new(0.0, 2.0, 0.0)).is_none());
    }
}
