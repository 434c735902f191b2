//! The record of a ray hitting a surface.

use super::{Ray, offset_origin};
use crate::math::{Frame, Vec2, Vec3};

/// A surface point seen along a ray.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceInteraction {
    /// Position.
    pub p: Vec3,
    /// Ray parameter of the hit.
    pub t: f32,
    /// Geometric normal (after `flip_normals`).
    pub ng: Vec3,
    /// Shading frame; its normal is the interpolated normal where the mesh has one.
    pub frame: Frame,
    /// Direction back along the ray, world space (towards the viewer).
    pub wo: Vec3,
    /// Index of the shape.
    pub shape: u32,
    /// Texture coordinates: the mesh's, interpolated (its barycentric (b₁, b₂) where it has
    /// none, as in Mitsuba); (φ/2π, θ/π) about the sphere's centre and +z; (r, φ/2π) on a disk.
    pub uv: Vec2,
    /// ∂p/∂u, world space: how the point moves with the first texture coordinate.
    pub dp_du: Vec3,
    /// ∂p/∂v, world space.
    pub dp_dv: Vec3,
}

impl SurfaceInteraction {
    /// The geometric normal on the side of `wo` (where the ray came from).
    #[must_use]
    pub fn facing_normal(&self) -> Vec3 {
        if self.ng.dot(self.wo) >= 0.0 { self.ng } else { -self.ng }
    }

    /// A ray leaving the surface in direction `d`, offset to the side `d` points to.
    #[must_use]
    pub fn spawn_ray(&self, d: Vec3) -> Ray {
        Ray::new(offset_origin(self.p, self.ng, d), d)
    }

    /// A shadow ray towards the point `target` lying on a surface with normal `n_target`
    /// (or `None` for a point light); it stops just before the target.
    #[must_use]
    pub fn spawn_ray_to(&self, target: Vec3, n_target: Option<Vec3>) -> Ray {
        let d = target - self.p;
        let o = offset_origin(self.p, self.ng, d);
        let end = n_target.map_or(target, |n| offset_origin(target, n, -d));
        let to = end - o;
        let dist = to.length();
        Ray { o, d: to * (1.0 / dist), tmax: dist * (1.0 - 1e-4) }
    }
}
