//! The record of a ray hitting a surface.

use super::{Ray, offset_origin, offset_origins};
use crate::lane::{Float, Mask, V3, select};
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
        let (on_surface, n) = n_target.map_or((false, Vec3::ZERO), |n| (true, n));
        let (o, d, tmax) = segment(self.p.into(), self.ng.into(), target.into(), (on_surface, n.into()));
        Ray { o: o.into(), d: d.into(), tmax }
    }
}

/// The shadow ray from `p` (geometric normal `ng`) towards a light sample in the direction
/// `wi` at `distance`: [`segment`] to its point `target` where the distance is finite, else
/// the ray along `wi` without end; the origin, direction and tmax, in any lanes.
#[inline(always)]
pub(crate) fn shadow_ray<F: Float>(
    (p, ng): (V3<F>, V3<F>),
    (wi, distance): (V3<F>, F),
    target: V3<F>,
    surface: (F::Mask, V3<F>),
) -> (V3<F>, V3<F>, F) {
    let finite = distance.is_finite();
    let to_target = segment(p, ng, target, surface);
    if finite.all() {
        return to_target;
    }
    let (o, d, tmax) = to_target;
    let o = V3::select(finite, o, offset_origins(p, ng, wi));
    (o, V3::select(finite, d, wi), select(finite, tmax, F::splat(f32::INFINITY)))
}

/// [`SurfaceInteraction::spawn_ray_to`] of the lanes: from `p` (geometric normal `ng`) to
/// `target`, offset off the target's surface where it has one (normal `n_target`): the
/// origin, the unit direction and the distance that stops just before the target.
#[inline(always)]
pub(crate) fn segment<F: Float>(
    p: V3<F>,
    ng: V3<F>,
    target: V3<F>,
    (on_surface, n_target): (F::Mask, V3<F>),
) -> (V3<F>, V3<F>, F) {
    let d = target - p;
    let o = offset_origins(p, ng, d);
    let end =
        if on_surface.any() { V3::select(on_surface, offset_origins(target, n_target, -d), target) } else { target };
    let to = end - o;
    let dist = to.dot(to).sqrt();
    (o, to.scale(F::splat(1.0) / dist), dist * F::splat(1.0 - 1e-4))
}
