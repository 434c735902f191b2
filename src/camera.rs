//! `perspective`: a pinhole camera looking along its local +z, with +y up and +x to the *left*
//! of the image, as in Mitsuba (so `lookat` gives an unmirrored picture).
//!
//! ```xml
//! <sensor type="perspective">
//!     <float name="fov" value="39.3"/>          <!-- degrees, required -->
//!     <string name="fov_axis" value="x"/>       <!-- x | y | diagonal | smaller | larger -->
//!     <float name="near_clip" value="0.01"/>    <!-- defaults 0.01 and 10000 -->
//!     <float name="far_clip" value="10000"/>
//!     <transform name="to_world"> <lookat origin="0,1,4" target="0,1,0" up="0,1,0"/> </transform>
//!     <sampler type="independent"> ... </sampler>
//!     <film type="hdrfilm"> ... </film>
//! </sensor>
//! ```
//! `focus_distance` is accepted because Mitsuba reads it for every projective camera; a pinhole
//! is in focus at every distance, so it changes nothing.

use crate::film::FilmSettings;
use crate::geometry::Ray;
use crate::lane::{Float, V3};
use crate::math::{Mat4, Vec2, Vec3};
use crate::props::{Object, Props, SceneResult};
use crate::sampler::SamplerSettings;

/// A `<sensor>`: the camera with the film and sampler nested in it.
#[derive(Clone, Debug)]
pub struct Sensor {
    /// The camera.
    pub camera: Camera,
    /// The nested film (Mitsuba's default where there is none).
    pub film: FilmSettings,
    /// The nested sampler (Mitsuba's default where there is none).
    pub sampler: SamplerSettings,
}

impl Sensor {
    /// The sensor of a scene that has none: Mitsuba's default camera at the origin, with a
    /// 39.3077° field of view.
    pub fn default_sensor(props: &Props) -> SceneResult<Sensor> {
        Sensor::build(props, Some(39.3077))
    }

    /// Builds `perspective` from its properties and nested objects, and checks that it used
    /// every property.
    pub fn from_props(props: &Props) -> SceneResult<Sensor> {
        Sensor::build(props, None)
    }

    fn build(props: &Props, default_fov: Option<f32>) -> SceneResult<Sensor> {
        if props.plugin != "perspective" {
            return Err(props.unsupported());
        }
        let film = match props.single("film")? {
            Some(Object::Film(f)) => f.clone(),
            _ => FilmSettings::default_film(),
        };
        let sampler = match props.single("sampler")? {
            Some(Object::Sampler(s)) => *s,
            _ => SamplerSettings::DEFAULT,
        };
        let fov = match default_fov {
            Some(f) => f,
            None => props.get_float_required("fov")?,
        };
        if !(fov > 0.0 && fov < 180.0) {
            return Err(props.invalid("fov", format!("must lie in (0, 180) degrees, not {fov}")));
        }
        let axis = match props.get_string("fov_axis", "x")?.as_str() {
            "x" => FovAxis::X,
            "y" => FovAxis::Y,
            "diagonal" => FovAxis::Diagonal,
            "smaller" => FovAxis::Smaller,
            "larger" => FovAxis::Larger,
            other => {
                return Err(
                    props.error("fov_axis", format!("unknown fov_axis '{other}' (x, y, diagonal, smaller, larger)"))
                );
            }
        };
        let near = props.get_float("near_clip", 0.01)?;
        let far = props.get_float("far_clip", 10_000.0)?;
        if !(near > 0.0 && far > near) {
            return Err(props.error("near_clip", format!("need 0 < near_clip < far_clip, not {near} and {far}")));
        }
        let focus = props.get_float("focus_distance", far)?;
        if focus.is_nan() || focus <= 0.0 {
            return Err(props.invalid("focus_distance", "must be positive"));
        }
        let to_world = props.get_transform("to_world")?;
        props.finish()?;
        let camera = Camera::new(to_world, fov, axis, near, far, film.width, film.height);
        Ok(Sensor { camera, film, sampler })
    }
}

/// Which image axis `fov` spans.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FovAxis {
    /// Horizontal.
    X,
    /// Vertical.
    Y,
    /// Diagonal.
    Diagonal,
    /// The shorter image side.
    Smaller,
    /// The longer image side.
    Larger,
}

/// A pinhole camera.
#[derive(Clone, Debug)]
pub struct Camera {
    pub(crate) to_world: Mat4,
    /// Inverse of `to_world`, for [`Camera::project`].
    from_world: Mat4,
    pub(crate) origin: Vec3,
    /// tan of the half field of view along x and y.
    pub(crate) tan_half: Vec2,
    pub(crate) near: f32,
    pub(crate) far: f32,
    pub(crate) inv_size: Vec2,
}

impl Camera {
    /// A camera for an image of `width` × `height` pixels; `fov` in degrees along `axis`.
    #[must_use]
    pub fn new(to_world: Mat4, fov: f32, axis: FovAxis, near: f32, far: f32, width: u32, height: u32) -> Camera {
        let aspect = width as f32 / height as f32;
        let t = (0.5 * fov.to_radians()).tan();
        // The fov spans one axis; the other follows from the aspect ratio.
        let tan_x = match axis {
            FovAxis::X => t,
            FovAxis::Y => t * aspect,
            FovAxis::Diagonal => t * aspect / (1.0 + aspect * aspect).sqrt(),
            FovAxis::Smaller => {
                if aspect > 1.0 {
                    t * aspect
                } else {
                    t
                }
            }
            FovAxis::Larger => {
                if aspect > 1.0 {
                    t
                } else {
                    t * aspect
                }
            }
        };
        Camera {
            origin: to_world.transform_point3(Vec3::ZERO),
            from_world: to_world.inverse(),
            to_world,
            tan_half: Vec2::new(tan_x, tan_x / aspect),
            near,
            far,
            inv_size: Vec2::new(1.0 / width as f32, 1.0 / height as f32),
        }
    }

    /// The primary ray through continuous film position `pos` (pixels; (0,0) is the top-left
    /// corner), starting on the near plane and ending on the far plane.
    #[must_use]
    pub fn ray(&self, pos: Vec2) -> Ray {
        let (o, d, tmax) = self.rays(pos.x, pos.y);
        Ray { o: o.into(), d: d.into(), tmax }
    }

    /// [`Camera::ray`] at the film positions (x, y) of any lanes: origins, directions and tmax.
    #[inline(always)]
    pub(crate) fn rays<F: Float>(&self, x: F, y: F) -> (V3<F>, V3<F>, F) {
        let (k, one) = (F::splat, F::splat(1.0));
        // local = ((1 − 2 ndc) tan_half, 1), normalised: its z is 1/|local|.
        let lx = (one - k(2.0) * (x * k(self.inv_size.x))) * k(self.tan_half.x);
        let ly = (one - k(2.0) * (y * k(self.inv_size.y))) * k(self.tan_half.y);
        let r = one / (lx * lx + ly * ly + one).sqrt();
        let dl = V3::new(lx * r, ly * r, r);
        // to_world.transform_vector3: x_axis dx + y_axis dy + z_axis dz, then normalised.
        let m = &self.to_world;
        let [ax, ay, az] = [m.x_axis.truncate(), m.y_axis.truncate(), m.z_axis.truncate()].map(V3::splat);
        let w = ax.scale(dl.x) + ay.scale(dl.y) + az.scale(dl.z);
        let d = w.scale(one / w.dot(w).sqrt());
        // Clip distances are measured along the optical axis: t = clip / cos θ.
        let inv_z = one / dl.z;
        let (near_t, far_t) = (k(self.near) * inv_z, k(self.far) * inv_z);
        (V3::splat(self.origin) + d.scale(near_t), d, far_t - near_t)
    }

    /// The film position (pixels; (0,0) is the top-left corner) at which the point `p` is seen:
    /// the inverse of [`Camera::ray`]. `None` when `p` lies outside the image, behind the camera,
    /// or in front of the near or beyond the far clip plane.
    #[must_use]
    pub fn project(&self, p: Vec3) -> Option<Vec2> {
        // The direction to p in camera space; `ray` maps local (x, y, 1) to world directions.
        let v = self.from_world.transform_vector3(p - self.origin);
        if v.z.is_nan() || v.z <= 0.0 {
            return None;
        }
        // Clip distances are measured along the optical axis: depth = |p − o| cos θ.
        let dist = self.to_world.transform_vector3(v).length();
        let depth = dist * v.z / v.length();
        // A little slack so that the ends of `ray`'s segment project despite rounding.
        if !(self.near * (1.0 - 1e-3)..=self.far * (1.0 + 1e-3)).contains(&depth) {
            return None;
        }
        // Invert local = ((1 − 2 ndc) tan_half, 1) after dividing by z.
        let ndc = Vec2::new(0.5 * (1.0 - v.x / (v.z * self.tan_half.x)), 0.5 * (1.0 - v.y / (v.z * self.tan_half.y)));
        let pos = ndc / self.inv_size;
        let size = Vec2::ONE / self.inv_size;
        (pos.x >= 0.0 && pos.y >= 0.0 && pos.x < size.x && pos.y < size.y).then_some(pos)
    }
}

impl Camera {
    /// Light tracing's connection of the point `p` to the camera: its film position and
    /// W_e(ω) cos θ_c / d² · (W·H), where W_e(ω) = 1 / (A cos⁴θ_c) is the pinhole's importance
    /// normalised over the image (A: the image plane's area at distance 1, θ_c: the angle to
    /// the optical axis, d: the distance), times the pixel count, so that each pixel's
    /// importance integrates to 1 over its own footprint. `None` where `p` is not seen.
    #[must_use]
    pub fn importance(&self, p: Vec3) -> Option<(Vec2, f32)> {
        let pos = self.project(p)?;
        let d = p - self.origin;
        let g = self.pdf_dir(d) / d.length_squared();
        g.is_finite().then_some((pos, g))
    }

    /// The solid-angle density of the direction `d` (world, any length) of a camera ray
    /// through a uniformly chosen film position, times the pixel count: W·H / (A cos³θ_c).
    #[must_use]
    pub fn pdf_dir(&self, d: Vec3) -> f32 {
        let v = self.from_world.transform_vector3(d);
        let cos = v.z / v.length();
        let area = 4.0 * self.tan_half.x * self.tan_half.y;
        let pixels = 1.0 / (self.inv_size.x * self.inv_size.y);
        pixels / (area * cos * cos * cos)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera(axis: FovAxis, w: u32, h: u32) -> Camera {
        // Mitsuba's look-at frame: columns (left, up, dir, origin).
        let (origin, dir) = (Vec3::new(0.3, 1.0, 3.9), Vec3::new(-0.3, -0.2, -3.9).normalize());
        let left = Vec3::Y.cross(dir).normalize();
        let up = dir.cross(left);
        let to_world = Mat4::from_cols(left.extend(0.0), up.extend(0.0), dir.extend(0.0), origin.extend(1.0));
        Camera::new(to_world, 39.3, axis, 0.01, 100.0, w, h)
    }

    #[test]
    fn project_inverts_ray() {
        for (axis, w, h) in [(FovAxis::X, 256, 256), (FovAxis::Y, 320, 200), (FovAxis::Diagonal, 100, 300)] {
            let cam = camera(axis, w, h);
            for pos in [Vec2::new(0.5, 0.5), Vec2::new(w as f32 * 0.5, h as f32 * 0.5), Vec2::new(w as f32 - 0.7, 3.25)]
            {
                let ray = cam.ray(pos);
                // Near the camera, p − origin has lost digits: a looser tolerance at t = 0.
                for (t, tol) in [(0.0, 0.05), (0.5, 2e-3), (3.0, 2e-3), (0.9 * ray.tmax, 2e-3)] {
                    let q = cam.project(ray.at(t)).unwrap_or_else(|| panic!("{axis:?} {pos} t={t}: not projected"));
                    assert!((q - pos).length() < tol, "{axis:?} t={t}: {q} != {pos}");
                }
            }
        }
    }

    #[test]
    fn project_rejects_points_outside_the_view() {
        let cam = camera(FovAxis::X, 64, 48);
        let ray = cam.ray(Vec2::new(10.0, 10.0));
        // Behind the camera, before the near plane, beyond the far plane.
        assert!(cam.project(ray.o - ray.d * 1.0).is_none());
        assert!(cam.project(ray.o - ray.d * 0.005).is_none());
        assert!(cam.project(ray.at(ray.tmax + 1.0)).is_none());
        // Outside the image: the ray through a film position beyond the right edge.
        let outside = cam.ray(Vec2::new(70.0, 10.0));
        assert!(cam.project(outside.at(1.0)).is_none());
    }
}
