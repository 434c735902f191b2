//! Three-component vectors and colours of lanes: `V3<f32>` is one `Vec3` or `Rgb`, `V3<F>` of
//! a 16-lane float is sixteen of them. Each operation is the `glam::Vec3` or `Rgb` operation
//! of the same name with its arithmetic in the same order.

use super::{Float, select};
use crate::math::{Rgb, Vec3};
use std::ops::{Add, Mul, Neg, Sub};

/// A vector or colour per lane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct V3<F> {
    /// x, or red.
    pub x: F,
    /// y, or green.
    pub y: F,
    /// z, or blue.
    pub z: F,
}

impl<F: Float> V3<F> {
    /// (x, y, z).
    #[inline(always)]
    pub fn new(x: F, y: F, z: F) -> V3<F> {
        V3 { x, y, z }
    }
    /// `v` in every lane.
    #[inline(always)]
    pub fn splat(v: Vec3) -> V3<F> {
        V3 { x: F::splat(v.x), y: F::splat(v.y), z: F::splat(v.z) }
    }
    /// (0, 0, 0).
    #[inline(always)]
    pub fn zero() -> V3<F> {
        V3::splat(Vec3::ZERO)
    }
    /// x o.x + y o.y + z o.z.
    #[inline(always)]
    pub fn dot(self, o: V3<F>) -> F {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// self · s.
    #[inline(always)]
    pub fn scale(self, s: F) -> V3<F> {
        V3 { x: self.x * s, y: self.y * s, z: self.z * s }
    }
    /// `if m { a } else { b }` per lane.
    #[inline(always)]
    pub fn select(m: F::Mask, a: V3<F>, b: V3<F>) -> V3<F> {
        V3 { x: select(m, a.x, b.x), y: select(m, a.y, b.y), z: select(m, a.z, b.z) }
    }
    /// `Rgb::is_black`: every component is zero.
    #[inline(always)]
    pub fn is_black(self) -> F::Mask {
        let zero = F::splat(0.0);
        self.x.eq(zero) & self.y.eq(zero) & self.z.eq(zero)
    }
    /// `Rgb::max_component` (`f32::max`: NaN loses).
    #[inline(always)]
    pub fn max_component(self) -> F {
        self.x.max_num(self.y).max_num(self.z)
    }
    /// The barycentric combination (1 − b1 − b2) a + b1 b + b2 c (`Accel::interaction`).
    #[inline(always)]
    pub fn barycentric([a, b, c]: [V3<F>; 3], b1: F, b2: F) -> V3<F> {
        a.scale(F::splat(1.0) - b1 - b2) + b.scale(b1) + c.scale(b2)
    }
    /// v/|v| (`glam::Vec3::normalize`: v times 1/|v|).
    #[inline(always)]
    pub fn normalize(self) -> V3<F> {
        self.scale(F::splat(1.0) / self.dot(self).sqrt())
    }
    /// self × o.
    #[inline(always)]
    pub fn cross(self, o: V3<F>) -> V3<F> {
        V3 { x: self.y * o.z - o.y * self.z, y: self.z * o.x - o.z * self.x, z: self.x * o.y - o.x * self.y }
    }
    /// v/|v|, or `fallback` where 1/|v| is not a positive number (`Vec3::normalize_or`).
    #[inline(always)]
    pub fn normalize_or(self, fallback: V3<F>) -> V3<F> {
        let rcp = F::splat(1.0) / self.dot(self).sqrt();
        V3::select(rcp.is_finite() & rcp.gt(F::splat(0.0)), self.scale(rcp), fallback)
    }
}

impl From<Vec3> for V3<f32> {
    #[inline(always)]
    fn from(v: Vec3) -> V3<f32> {
        V3 { x: v.x, y: v.y, z: v.z }
    }
}

impl From<V3<f32>> for Vec3 {
    #[inline(always)]
    fn from(v: V3<f32>) -> Vec3 {
        Vec3::new(v.x, v.y, v.z)
    }
}

impl From<Rgb> for V3<f32> {
    #[inline(always)]
    fn from(c: Rgb) -> V3<f32> {
        V3 { x: c.r, y: c.g, z: c.b }
    }
}

impl From<V3<f32>> for Rgb {
    #[inline(always)]
    fn from(v: V3<f32>) -> Rgb {
        Rgb::new(v.x, v.y, v.z)
    }
}

/// The componentwise operation of the lanes.
macro_rules! componentwise {
    ($trait:ident, $method:ident, $op:tt) => {
        impl<F: Float> $trait for V3<F> {
            type Output = V3<F>;
            #[inline(always)]
            fn $method(self, o: V3<F>) -> V3<F> {
                V3 { x: self.x $op o.x, y: self.y $op o.y, z: self.z $op o.z }
            }
        }
    };
}
componentwise!(Add, add, +);
componentwise!(Sub, sub, -);
componentwise!(Mul, mul, *);

impl<F: Float> Neg for V3<F> {
    type Output = V3<F>;
    #[inline(always)]
    fn neg(self) -> V3<F> {
        V3 { x: -self.x, y: -self.y, z: -self.z }
    }
}
