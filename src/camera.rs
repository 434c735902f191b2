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

use crate::geometry::Ray;
use crate::math::{Mat4, Vec2, Vec3};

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
    to_world: Mat4,
    origin: Vec3,
    /// tan of the half field of view along x and y.
    tan_half: Vec2,
    near: f32,
    far: f32,
    inv_size: Vec2,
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
        let ndc = pos * self.inv_size;
        let local = Vec3::new((1.0 - 2.0 * ndc.x) * self.tan_half.x, (1.0 - 2.0 * ndc.y) * self.tan_half.y, 1.0);
        let dl = local.normalize();
        let d = self.to_world.transform_vector3(dl).normalize();
        // Clip distances are measured along the optical axis: t = clip / cos θ.
        let inv_z = 1.0 / dl.z;
        let (near_t, far_t) = (self.near * inv_z, self.far * inv_z);
        Ray { o: self.origin + d * near_t, d, tmax: far_t - near_t }
    }
}
