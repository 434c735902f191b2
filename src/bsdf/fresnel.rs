//! Exact Fresnel reflectance of dielectric and conductor interfaces, for one lane or many.

use crate::lane::{Float, V3, select};

/// Fresnel reflectance of a dielectric interface and the refracted cosine, per lane of `F`.
#[derive(Clone, Copy, Debug)]
pub struct DielectricFresnel<F = f32> {
    /// Unpolarised reflectance R.
    pub r: F,
    /// cos θ_t of the refracted direction, with the sign of the side it lies on (−sign cos θ_i).
    pub cos_theta_t: F,
    /// η_t/η_i for this crossing.
    pub eta_it: F,
    /// η_i/η_t for this crossing.
    pub eta_ti: F,
}

/// Fresnel equations for a dielectric with relative IOR `eta` = η_int/η_ext, light arriving at
/// cos θ_i (positive on the exterior side), in any lanes. Total internal reflection gives
/// R = 1, and η = 1 gives R = 0 and the straight-through direction.
#[must_use]
#[inline(always)]
pub fn fresnel_dielectric<F: Float>(cos_theta_i: F, eta: F) -> DielectricFresnel<F> {
    let (zero, one, half) = (F::splat(0.0), F::splat(1.0), F::splat(0.5));
    let outside = cos_theta_i.ge(zero);
    let (eta_it, eta_ti) = (select(outside, eta, one / eta), select(outside, one / eta, eta));
    let cos_i = cos_theta_i.abs();
    // Snell: sin²θ_t = (η_i/η_t)² sin²θ_i.
    let cos_t2 = one - eta_ti * eta_ti * (one - cos_i * cos_i);
    let cos_t = cos_t2.sqrt();
    // Amplitudes for s- and p-polarised light (Born & Wolf).
    let rs = (cos_i - eta_it * cos_t) / (cos_i + eta_it * cos_t);
    let rp = (eta_it * cos_i - cos_t) / (eta_it * cos_i + cos_t);
    let r = half * (rs * rs + rp * rp);
    let cos_t = select(outside, -cos_t, cos_t);
    // No refraction (η = 1), or none possible (total internal reflection).
    let (index_matched, total) = (eta.eq(one), cos_t2.le(zero));
    let special = index_matched | total;
    let r = select(special, select(index_matched, zero, one), r);
    let cos_t = select(special, select(index_matched, -cos_theta_i, zero), cos_t);
    DielectricFresnel { r, cos_theta_t: cos_t, eta_it, eta_ti }
}

/// Fresnel reflectance of a conductor with complex IOR η + i k (relative to the exterior),
/// at cos θ_i ≥ 0 (pbrt-v3 `FrConductor`, the exact unpolarised form), in any lanes.
#[must_use]
#[inline(always)]
pub fn fresnel_conductor<F: Float>(cos_theta_i: F, eta: F, k: F) -> F {
    let (one, half, two, four) = (F::splat(1.0), F::splat(0.5), F::splat(2.0), F::splat(4.0));
    let cos2 = cos_theta_i * cos_theta_i;
    let sin2 = one - cos2;
    let (eta2, k2) = (eta * eta, k * k);
    let t0 = eta2 - k2 - sin2;
    let a2b2 = (t0 * t0 + four * eta2 * k2).sqrt();
    let t1 = a2b2 + cos2;
    let a = (half * (a2b2 + t0)).max_num(F::splat(0.0)).sqrt();
    let t2 = two * cos_theta_i * a;
    let rs = (t1 - t2) / (t1 + t2);
    let t3 = cos2 * a2b2 + sin2 * sin2;
    let t4 = t2 * sin2;
    let rp = rs * (t3 - t4) / (t3 + t4);
    half * (rp + rs)
}

/// [`fresnel_conductor`] of each colour channel's η and k.
#[must_use]
#[inline(always)]
pub fn fresnel_conductor_rgb<F: Float>(cos_theta_i: F, eta: V3<F>, k: V3<F>) -> V3<F> {
    V3::new(
        fresnel_conductor(cos_theta_i, eta.x, k.x),
        fresnel_conductor(cos_theta_i, eta.y, k.y),
        fresnel_conductor(cos_theta_i, eta.z, k.z),
    )
}

/// The diffuse Fresnel reflectance F_dr(η) = ∫ R(θ) 2 cos θ sin θ dθ, the share of uniform
/// (cosine-weighted) light that an interface of relative IOR η reflects, by the fits Mitsuba 3
/// uses: Egan & Hilgeman (1973) for η < 1 and d'Eon & Irving (2011) for η ≥ 1, both within
/// 10⁻³ of the integral for η and 1/η up to 2 (tested below).
#[must_use]
pub fn fresnel_diffuse_reflectance(eta: f32) -> f32 {
    let eta = f64::from(eta);
    let f = if eta < 1.0 {
        -1.4399 * eta * eta + 0.7099 * eta + 0.6681 + 0.0636 / eta
    } else {
        let i = 1.0 / eta;
        0.919_317 + i * (-3.4793 + i * (6.753_35 + i * (-7.809_89 + i * (4.985_54 - 1.368_81 * i))))
    };
    f as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diffuse_fresnel_fits_match_the_integral() {
        // F_dr(η) = ∫₀¹ R(μ) 2μ dμ by the midpoint rule, against the fits: within 10⁻³ for η
        // and 1/η up to 2, and within 0.2 % for η or 1/η from 1.2 (measured: 0.6 % at
        // η = 1/1.05, under 0.11 % from 1.2).
        let exact = |eta: f32| {
            let n = 200_000;
            (0..n)
                .map(|i| {
                    let mu = (i as f64 + 0.5) / n as f64;
                    f64::from(fresnel_dielectric(mu as f32, eta).r) * 2.0 * mu / n as f64
                })
                .sum::<f64>()
        };
        for k in 0..=20 {
            let eta = 1.0 + 0.05 * k as f32;
            for e in [eta, 1.0 / eta] {
                let (fit, x) = (f64::from(fresnel_diffuse_reflectance(e)), exact(e));
                assert!((fit - x).abs() <= 1e-3, "η = {e}: fit {fit}, integral {x}");
                if !(0.83..1.2).contains(&e) {
                    assert!((fit / x - 1.0).abs() <= 2e-3, "η = {e}: fit {fit}, integral {x}");
                }
            }
        }
    }

    /// η = 0, k = 1 reflects everything at every angle, to the bit (what lets the conductor
    /// skip the formula for `material="none"`); copper does not.
    #[test]
    fn the_perfect_mirror_reflects_exactly_one() {
        for i in 0..=100_000 {
            let cos = i as f32 / 100_000.0;
            assert_eq!(fresnel_conductor(cos, 0.0, 1.0), 1.0, "cos θ = {cos}");
        }
        assert!(fresnel_conductor(0.5, 0.2, 3.6) < 0.99);
    }

    #[test]
    fn dielectric_at_normal_incidence_and_tir() {
        // R(0) = ((η−1)/(η+1))² = 0.04 for η = 1.5, from either side.
        assert!((fresnel_dielectric(1.0, 1.5).r - 0.04).abs() < 1e-6);
        assert!((fresnel_dielectric(-1.0, 1.5).r - 0.04).abs() < 1e-6);
        // Inside glass beyond the critical angle asin(1/1.5) = 41.8°.
        assert_eq!(fresnel_dielectric(-(50f32.to_radians().cos()), 1.5).r, 1.0);
        // Grazing incidence reflects everything.
        assert!(fresnel_dielectric(1e-6, 1.5).r > 0.999);
    }

    /// Schlick's approximation R₀ + (1 − R₀)(1 − cos θ)⁵, with θ taken on the outside of the
    /// interface, 1 under total internal reflection: it matches the checks above but not the ones
    /// at oblique angles.
    fn schlick(cos_theta_i: f32, eta: f32) -> f32 {
        let r0 = ((eta - 1.0) / (eta + 1.0)).powi(2);
        let cos_out = if cos_theta_i >= 0.0 {
            cos_theta_i
        } else {
            // Snell from inside: sin θ_out = η sin θ_i.
            let sin2 = eta * eta * (1.0 - cos_theta_i * cos_theta_i);
            if sin2 >= 1.0 {
                return 1.0;
            }
            (1.0 - sin2).sqrt()
        };
        r0 + (1.0 - r0) * (1.0 - cos_out).powi(5)
    }

    #[test]
    fn dielectric_at_oblique_angles() {
        // η = 1.5. At 45° outside: cos θ_t = √(1 − sin²45°/η²) = 0.8819171,
        //   r_s = (cos θ_i − η cos θ_t)/(cos θ_i + η cos θ_t) = −0.3033366,
        //   r_p = (η cos θ_i − cos θ_t)/(η cos θ_i + cos θ_t) = 0.0920134,
        //   R = (r_s² + r_p²)/2 = 0.0502399110 (30-digit arithmetic).
        // At Brewster's angle tan θ_B = η, θ_i + θ_t = 90° and r_p = 0: r_s = (1 − η²)/(1 + η²)
        // = −5/13, R = r_s²/2 = 25/338. Light inside the glass at θ_t of either angle gets the
        // same R (the amplitudes only change sign), with cos θ_i < 0.
        let brewster = 1.0 / 1.5f32.hypot(1.0);
        let cases = [
            (45f32.to_radians().cos(), 0.050_239_91),
            (brewster, 25.0 / 338.0),
            (-0.881_917_1, 0.050_239_91),
            (-1.5 * brewster, 25.0 / 338.0),
        ];
        // f32 rounding of R and of cos θ_i (dR/d cos θ < 1) stays below 10⁻⁶.
        let tol = 1e-6;
        for (cos, expect) in cases {
            let r = fresnel_dielectric(cos, 1.5).r;
            assert!((r - expect).abs() < tol, "cos θ_i = {cos}: R = {r}, exact {expect}");
            // Schlick's approximation must fail the same check (it errs by 0.008 to 0.017 here).
            let s = schlick(cos, 1.5);
            assert!((s - expect).abs() > tol, "cos θ_i = {cos}: Schlick's {s} passes for {expect}");
        }
        // The control passes the special cases of the test above.
        assert!((schlick(1.0, 1.5) - 0.04).abs() < 1e-6 && (schlick(-1.0, 1.5) - 0.04).abs() < 1e-6);
        assert_eq!(schlick(-(50f32.to_radians().cos()), 1.5), 1.0);
        assert!(schlick(1e-6, 1.5) > 0.999);
    }

    #[test]
    fn conductor_closed_forms() {
        // Normal incidence: ((η−1)² + k²)/((η+1)² + k²).
        let (eta, k) = (0.143, 3.983);
        let expect = ((eta - 1.0) * (eta - 1.0) + k * k) / ((eta + 1.0) * (eta + 1.0) + k * k);
        assert!((fresnel_conductor(1.0, eta, k) - expect).abs() < 1e-5);
        // η = 0, k = 1 is a perfect mirror at every angle.
        for c in [1.0, 0.5, 0.1] {
            assert!((fresnel_conductor(c, 0.0, 1.0) - 1.0).abs() < 1e-6);
        }
        // k = 0 reduces to the dielectric formula.
        let c = 0.7;
        assert!((fresnel_conductor(c, 1.5, 0.0) - fresnel_dielectric(c, 1.5).r).abs() < 1e-5);
    }

    /// Complex numbers (re, im), just enough for the Fresnel amplitudes.
    type Complex = (f64, f64);

    fn mul(a: Complex, b: Complex) -> Complex {
        (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0)
    }

    fn div(a: Complex, b: Complex) -> Complex {
        let d = b.0 * b.0 + b.1 * b.1;
        ((a.0 * b.0 + a.1 * b.1) / d, (a.1 * b.0 - a.0 * b.1) / d)
    }

    /// The principal square root.
    fn sqrt(a: Complex) -> Complex {
        let m = a.0.hypot(a.1);
        (((m + a.0) / 2.0).sqrt(), ((m - a.0) / 2.0).sqrt().copysign(a.1))
    }

    /// Unpolarised reflectance from the complex amplitudes, with n = η + i k and
    /// w = n cos θ_t = √(n² − sin²θ_i):
    ///   r_s = (cos θ_i − w)/(cos θ_i + w),  r_p = (n² cos θ_i − w)/(n² cos θ_i + w),
    ///   R = (|r_s|² + |r_p|²)/2.
    fn conductor_exact(cos: f64, eta: f64, k: f64) -> f64 {
        let n2 = mul((eta, k), (eta, k));
        let w = sqrt((n2.0 - (1.0 - cos * cos), n2.1));
        let rs = div((cos - w.0, -w.1), (cos + w.0, w.1));
        let n2c = (n2.0 * cos, n2.1 * cos);
        let rp = div((n2c.0 - w.0, n2c.1 - w.1), (n2c.0 + w.0, n2c.1 + w.1));
        0.5 * (rs.0 * rs.0 + rs.1 * rs.1 + rp.0 * rp.0 + rp.1 * rp.1)
    }

    #[test]
    fn conductor_at_oblique_angles() {
        // Gold-like (η, k) = (0.143, 3.983) and a lossy dielectric (2.5, 1.0), from near-normal
        // to near-grazing incidence.
        for (eta, k) in [(0.143f32, 3.983f32), (2.5, 1.0)] {
            for cos in [0.9f32, 0.5, 0.2, 0.05] {
                let (r, expect) = (fresnel_conductor(cos, eta, k), conductor_exact(cos.into(), eta.into(), k.into()));
                // f32 rounding in the cancelling terms stays below 10⁻⁶.
                assert!(
                    (f64::from(r) - expect).abs() < 2e-6,
                    "(η, k) = ({eta}, {k}), cos θ_i = {cos}: {r} vs {expect}"
                );
            }
        }
    }
}
