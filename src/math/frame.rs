//! Orthonormal frames: world ↔ local shading coordinates (z = normal), for one lane
//! ([`Frame`]) and for any lane type ([`from_normal`], [`to_local`], [`to_world`]).

use crate::lane::{Float, V3};
use glam::Vec3;

/// An orthonormal basis (s, t, n); local directions have the normal along +z.
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    /// First tangent.
    pub s: Vec3,
    /// Second tangent.
    pub t: Vec3,
    /// Normal.
    pub n: Vec3,
}

impl Frame {
    /// A frame around the unit normal `n` ([`from_normal`]).
    #[must_use]
    pub fn from_normal(n: Vec3) -> Frame {
        let [s, t, n] = from_normal(V3::from(n));
        Frame { s: s.into(), t: t.into(), n: n.into() }
    }
    /// World → local.
    #[must_use]
    pub fn to_local(&self, v: Vec3) -> Vec3 {
        to_local(&self.lanes(), v.into()).into()
    }
    /// Local → world.
    #[must_use]
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        to_world(&self.lanes(), v.into()).into()
    }
    #[inline(always)]
    fn lanes(&self) -> [V3<f32>; 3] {
        [self.s.into(), self.t.into(), self.n.into()]
    }
}

/// The frame (s, t, n) around the unit normal `n` (Duff et al. 2017, "Building an orthonormal
/// basis, revisited").
#[inline(always)]
pub fn from_normal<F: Float>(n: V3<F>) -> [V3<F>; 3] {
    let one = F::splat(1.0);
    let sign = one.copysign(n.z);
    let a = F::splat(-1.0) / (sign + n.z);
    let b = n.x * n.y * a;
    let s = V3::new(one + sign * n.x * n.x * a, sign * b, -sign * n.x);
    let t = V3::new(b, sign + n.y * n.y * a, -n.y);
    [s, t, n]
}

/// World → local: (v·s, v·t, v·n).
#[inline(always)]
pub fn to_local<F: Float>([s, t, n]: &[V3<F>; 3], v: V3<F>) -> V3<F> {
    V3::new(v.dot(*s), v.dot(*t), v.dot(*n))
}

/// Local → world: s v.x + t v.y + n v.z.
#[inline(always)]
pub fn to_world<F: Float>([s, t, n]: &[V3<F>; 3], v: V3<F>) -> V3<F> {
    s.scale(v.x) + t.scale(v.y) + n.scale(v.z)
}
