//! Sampling warps: maps from the unit square to directions and points, with their densities.

use super::{INV_FOUR_PI, INV_PI, PI};
use glam::{Vec2, Vec3};

/// Uniform direction on the unit sphere; density 1/(4π) per steradian.
#[must_use]
pub fn square_to_uniform_sphere(u: Vec2) -> Vec3 {
    let z = 1.0 - 2.0 * u.y;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u.x;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// Density of [`square_to_uniform_sphere`].
#[must_use]
pub fn uniform_sphere_pdf() -> f32 {
    INV_FOUR_PI
}

/// Concentric map of the unit square onto the unit disk (Shirley & Chiu 1997), area-preserving.
#[must_use]
pub fn square_to_uniform_disk_concentric(u: Vec2) -> Vec2 {
    let a = 2.0 * u - Vec2::ONE;
    if a.x == 0.0 && a.y == 0.0 {
        return Vec2::ZERO;
    }
    let (r, phi) = if a.x.abs() > a.y.abs() {
        (a.x, (PI / 4.0) * (a.y / a.x))
    } else {
        (a.y, PI / 2.0 - (PI / 4.0) * (a.x / a.y))
    };
    Vec2::new(r * phi.cos(), r * phi.sin())
}

/// Cosine-weighted direction on the +z hemisphere (Malley's method); density cos θ / π.
#[must_use]
pub fn square_to_cosine_hemisphere(u: Vec2) -> Vec3 {
    let d = square_to_uniform_disk_concentric(u);
    let z = (1.0 - d.length_squared()).max(0.0).sqrt();
    Vec3::new(d.x, d.y, z)
}

/// Density of [`square_to_cosine_hemisphere`] for a local direction `v`.
#[must_use]
pub fn cosine_hemisphere_pdf(v: Vec3) -> f32 {
    if v.z > 0.0 { v.z * INV_PI } else { 0.0 }
}

/// Uniform barycentric coordinates (b1, b2) on a triangle; the point is (1-b1-b2) p0 + b1 p1 + b2 p2.
#[must_use]
pub fn square_to_uniform_triangle(u: Vec2) -> Vec2 {
    let t = (1.0 - u.x).sqrt();
    Vec2::new(1.0 - t, u.y * t)
}

/// Uniform direction within a cone of half-angle acos(`cos_max`) around +z; density 1/(2π(1 − cos_max)).
#[must_use]
pub fn square_to_uniform_cone(u: Vec2, cos_max: f32) -> Vec3 {
    let z = 1.0 - u.y * (1.0 - cos_max);
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u.x;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn warps_land_on_their_domains() {
        for i in 0..32 {
            for j in 0..32 {
                let u = Vec2::new((i as f32 + 0.5) / 32.0, (j as f32 + 0.5) / 32.0);
                assert!((square_to_uniform_sphere(u).length() - 1.0).abs() < 1e-5);
                let c = square_to_cosine_hemisphere(u);
                assert!((c.length() - 1.0).abs() < 1e-5 && c.z >= 0.0);
                assert!(square_to_uniform_disk_concentric(u).length() <= 1.0 + 1e-6);
                let b = square_to_uniform_triangle(u);
                assert!(b.x >= 0.0 && b.y >= 0.0 && b.x + b.y <= 1.0 + 1e-6);
            }
        }
    }
}
