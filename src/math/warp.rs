//! Sampling warps: maps from the unit square to directions and points, with their densities.

use super::{INV_FOUR_PI, INV_PI, PI};
use crate::lane::{Float, V3, select};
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
    let (r, cos_phi, sin_phi) = concentric_polar(u.x, u.y);
    Vec2::new(r * cos_phi, r * sin_phi)
}

/// The concentric map in polar form: (r, cos φ, sin φ), r signed (the point is r (cos φ, sin φ)).
#[inline(always)]
fn concentric_polar<F: Float>(u0: F, u1: F) -> (F, F, F) {
    let (zero, one, two) = (F::splat(0.0), F::splat(1.0), F::splat(2.0));
    let (ax, ay) = (two * u0 - one, two * u1 - one);
    let centre = ax.eq(zero) & ay.eq(zero);
    // The wedge |y| < |x| maps to (r, φ) = (x, π/4 · y/x), the other to (y, π/2 − π/4 · x/y);
    // cos(π/2 − θ) = sin θ and sin(π/2 − θ) = cos θ, so one small-angle sin/cos serves both.
    // (Branch-free: which wedge a sample falls in is a coin toss.)
    let wedge_x = ax.abs().gt(ay.abs());
    let (r, other) = (select(wedge_x, ax, ay), select(wedge_x, ay, ax));
    let (s, c) = sin_cos_quarter(F::splat(PI / 4.0) * (other / r));
    let (cos_phi, sin_phi) = (select(wedge_x, c, s), select(wedge_x, s, c));
    // The centre, where the wedges' ratio is 0/0: (0, 1, 0).
    (select(centre, zero, r), select(centre, one, cos_phi), select(centre, zero, sin_phi))
}

/// (sin θ, cos θ) for |θ| ≤ π/4: polynomials of degree 7 and 8 that keep the Taylor series'
/// θ and 1 − θ²/2 and whose other coefficients were fitted to minimise the largest error on
/// [0, π/4] (Lawson's iteration); within 10⁻⁷ in f32 there. Shorter and quicker than libm's `sincosf`, which must
/// reduce any angle: this sits on the critical path of every diffuse bounce.
#[must_use]
#[inline(always)]
fn sin_cos_quarter<F: Float>(theta: F) -> (F, F) {
    let ([s1, s2, s3], [c1, c2, c3]) = (SIN_QUARTER.map(F::splat), COS_QUARTER.map(F::splat));
    let x2 = theta * theta;
    let sin = theta + theta * x2 * (s1 + x2 * (s2 + x2 * s3));
    let cos = F::splat(1.0) - F::splat(0.5) * x2 + x2 * x2 * (c1 + x2 * (c2 + x2 * c3));
    (sin, cos)
}

/// (sin 2πu, cos 2πu) for u in [0, 1], in any lanes: 4u is split exactly into the nearest
/// quarter turn q and a rest f in [−½, ½] (4u − q is exact), [`sin_cos_quarter`] takes the
/// angle πf/2, and the q quarter turns rotate its result. Within 3 · 10⁻⁷ of the true values.
#[must_use]
#[inline(always)]
pub fn sin_cos_turns<F: Float>(u: F) -> (F, F) {
    use crate::lane::Int;
    let (half, one) = (F::splat(0.5), F::Int::splat(1));
    let t = F::splat(4.0) * u;
    let q = (t + half).to_i32();
    let (s, c) = sin_cos_quarter(F::splat(PI / 2.0) * (t - q.to_f32()));
    // A quarter turn takes (s, c) to (c, −s), a half turn to (−s, −c).
    let (quarter, half_turn) = ((q & one).to_f32().gt(half), (q.shr::<1>() & one).to_f32().gt(half));
    let (s, c) = (select(quarter, c, s), select(quarter, -s, c));
    (select(half_turn, -s, s), select(half_turn, -c, c))
}

/// The coefficients of θ³, θ⁵, θ⁷ in [`sin_cos_quarter`]'s sine, and of θ⁴, θ⁶, θ⁸ in its cosine.
const SIN_QUARTER: [f32; 3] = [-1.666_665_1e-1, 8.331_979e-3, -1.949_563_6e-4];
const COS_QUARTER: [f32; 3] = [4.166_664_7e-2, -1.388_736_8e-3, 2.443_845_1e-5];

/// Cosine-weighted direction on the +z hemisphere (Malley's method); density cos θ / π.
#[must_use]
pub fn square_to_cosine_hemisphere(u: Vec2) -> Vec3 {
    cosine_hemisphere(u.x, u.y).into()
}

/// [`square_to_cosine_hemisphere`] of the points (u0, u1) of any lanes.
#[inline(always)]
pub fn cosine_hemisphere<F: Float>(u0: F, u1: F) -> V3<F> {
    let (r, cos_phi, sin_phi) = concentric_polar(u0, u1);
    // z from r, not from the disk point, so that the square root need not wait for φ.
    let z = (F::splat(1.0) - r * r).max_num(F::splat(0.0)).sqrt();
    V3::new(r * cos_phi, r * sin_phi, z)
}

/// Density of [`square_to_cosine_hemisphere`] for a local direction `v`.
#[must_use]
pub fn cosine_hemisphere_pdf(v: Vec3) -> f32 {
    cosine_pdf(v.z)
}

/// [`cosine_hemisphere_pdf`] of directions with these z: z/π where z > 0, else 0.
#[inline(always)]
pub fn cosine_pdf<F: Float>(z: F) -> F {
    select(z.gt(F::splat(0.0)), z * F::splat(INV_PI), F::splat(0.0))
}

/// Uniform barycentric coordinates (b1, b2) on a triangle; the point is (1-b1-b2) p0 + b1 p1 + b2 p2.
#[must_use]
pub fn square_to_uniform_triangle(u: Vec2) -> Vec2 {
    let (b1, b2) = uniform_triangle(u.x, u.y);
    Vec2::new(b1, b2)
}

/// [`square_to_uniform_triangle`] of the points (u0, u1) of any lanes: b = (1 − √(1 − u0), u1 √(1 − u0)).
#[inline(always)]
pub fn uniform_triangle<F: Float>(u0: F, u1: F) -> (F, F) {
    let one = F::splat(1.0);
    let t = (one - u0).sqrt();
    (one - t, u1 * t)
}

/// Uniform direction within a cone of half-angle acos(`cos_max`) around +z; density 1/(2π(1 − cos_max)).
#[must_use]
pub fn square_to_uniform_cone(u: Vec2, cos_max: f32) -> Vec3 {
    let z = 1.0 - u.y * (1.0 - cos_max);
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u.x;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// Density of [`square_to_uniform_cone`]: 1/(2π(1 − cos_max)).
#[must_use]
pub fn uniform_cone_pdf(cos_max: f32) -> f32 {
    1.0 / (2.0 * PI * (1.0 - cos_max))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Against f64's sine and cosine of 2πu: at every quarter and eighth turn, next to them,
    /// and at 200 000 points of [0, 1].
    #[test]
    fn sines_and_cosines_of_turns_are_within_3e_7() {
        let mut us: Vec<f32> = (0..=8).map(|k| k as f32 / 8.0).collect();
        us.extend(us.clone().iter().flat_map(|&u| [u.next_up(), u.next_down()]).filter(|u| (0.0..=1.0).contains(u)));
        us.extend((0..200_000).map(|i| (i as f32 + 0.37) / 200_000.0));
        for u in us {
            let (s, c) = sin_cos_turns(u);
            let (ts, tc) = (std::f64::consts::TAU * f64::from(u)).sin_cos();
            let err = (f64::from(s) - ts).abs().max((f64::from(c) - tc).abs());
            assert!(err < 3e-7, "u = {u}: ({s}, {c}) against ({ts}, {tc})");
        }
    }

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

    #[test]
    fn small_angle_sin_cos_is_within_an_ulp_of_one() {
        let mut worst = 0f64;
        for i in -100_000..=100_000 {
            let theta = (PI / 4.0) * (i as f32 / 100_000.0);
            let (s, c) = sin_cos_quarter(theta);
            let t = f64::from(theta);
            worst = worst.max((f64::from(s) - t.sin()).abs()).max((f64::from(c) - t.cos()).abs());
        }
        // An ulp of f32 at 1 is 2⁻²³ ≈ 1.2·10⁻⁷.
        assert!(worst < f64::from(f32::EPSILON), "worst error {worst:e}");
    }

    #[test]
    fn concentric_map_matches_its_polar_form() {
        // Shirley & Chiu's map written with libm's sin and cos, in f64.
        let polar = |u: Vec2| {
            let (x, y) = (2.0 * f64::from(u.x) - 1.0, 2.0 * f64::from(u.y) - 1.0);
            let q = std::f64::consts::FRAC_PI_4;
            let (r, phi) = if x.abs() > y.abs() { (x, q * (y / x)) } else { (y, 2.0 * q - q * (x / y)) };
            (r * phi.cos(), r * phi.sin())
        };
        for i in 0..200 {
            for j in 0..200 {
                let u = Vec2::new((i as f32 + 0.37) / 200.0, (j as f32 + 0.61) / 200.0);
                let d = square_to_uniform_disk_concentric(u);
                let (x, y) = polar(u);
                assert!((f64::from(d.x) - x).abs() < 1e-6 && (f64::from(d.y) - y).abs() < 1e-6, "{u:?}");
            }
        }
    }
}
