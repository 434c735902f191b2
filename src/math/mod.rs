//! Math: vectors (glam re-export), RGB colour, orthonormal frames, sampling warps, special
//! functions.
//!
//! Conventions used everywhere in foton:
//! - `f32` like Mitsuba 3's single-precision variants;
//! - directions `wo` (towards the viewer / where light leaves) and `wi` (towards the light /
//!   where light arrives) both point *away* from the surface;
//! - a "local" direction is expressed in a shading [`Frame`] whose z axis is the normal.

mod distribution;
pub mod frame;
mod rgb;
pub mod special;
pub mod warp;

pub use distribution::{Cdf, Distribution1D, guide_entry, guide_of, guided_search, rescale};
pub use frame::Frame;
pub use glam::{Mat3, Mat4, Vec2, Vec3, Vec4};
pub use rgb::Rgb;

use crate::lane::{Float, select};

/// π as `f32`.
pub const PI: f32 = std::f32::consts::PI;
/// 1/π.
pub const INV_PI: f32 = std::f32::consts::FRAC_1_PI;
/// 1/(4π).
pub const INV_FOUR_PI: f32 = 0.25 * std::f32::consts::FRAC_1_PI;

/// Power heuristic with β = 2 (Veach 1997, eq. 9.13) for two strategies with pdfs `a`, `b`:
/// a²/(a² + b²), 1 where a² is infinite, 0 where both are zero.
#[must_use]
#[inline(always)]
pub fn power_heuristic<F: Float>(a: F, b: F) -> F {
    let (a2, b2) = (a * a, b * b);
    let fallback = select(a2.is_infinite(), F::splat(1.0), F::splat(0.0));
    select((a2 + b2).gt(F::splat(0.0)) & a2.is_finite(), a2 / (a2 + b2), fallback)
}
