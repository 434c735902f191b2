//! Rays and the origin offset that keeps secondary rays from hitting their own surface.

use crate::lane::{Float, V3};
use glam::Vec3;

/// A ray o + t d for t ∈ (0, tmax); `d` is unit length.
#[derive(Clone, Copy, Debug)]
pub struct Ray {
    /// Origin.
    pub o: Vec3,
    /// Unit direction.
    pub d: Vec3,
    /// Largest parameter of interest.
    pub tmax: f32,
}

impl Ray {
    /// A ray with unbounded extent.
    #[must_use]
    pub fn new(o: Vec3, d: Vec3) -> Ray {
        Ray { o, d, tmax: f32::INFINITY }
    }
    /// The point at parameter `t`.
    #[must_use]
    pub fn at(&self, t: f32) -> Vec3 {
        self.o + self.d * t
    }
}

/// Relative epsilon of the origin offset (Mitsuba's RayEpsilon = 1500 ulp of 1.0).
pub const RAY_EPSILON: f32 = f32::EPSILON * 0.5 * 1500.0;

/// Moves `p` off its surface along the geometric normal `n`, to the side that `d` points to:
/// p + sign(n·d) n ε (1 + max|p_i|).
#[must_use]
pub fn offset_origin(p: Vec3, n: Vec3, d: Vec3) -> Vec3 {
    offset_origins(p.into(), n.into(), d.into()).into()
}

/// [`offset_origin`] of any lanes.
#[inline(always)]
pub fn offset_origins<F: Float>(p: V3<F>, n: V3<F>, d: V3<F>) -> V3<F> {
    let max = p.x.abs().max(p.y.abs()).max(p.z.abs());
    let scale = F::splat(RAY_EPSILON) * (F::splat(1.0) + max);
    let offset = n.scale(scale);
    V3::select(n.dot(d).ge(F::splat(0.0)), p + offset, p - offset)
}
