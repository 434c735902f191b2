//! Special functions: the error function and its inverse, in single precision.

/// erf(x) (Abramowitz & Stegun 7.1.26, |ε| < 1.5 · 10⁻⁷), evaluated in double precision.
#[must_use]
pub fn erf(x: f32) -> f32 {
    let a = f64::from(x.abs());
    let t = 1.0 / (1.0 + 0.327_591_1 * a);
    let poly =
        t * (0.254_829_592 + t * (-0.284_496_736 + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    let y = (1.0 - poly * (-a * a).exp()) as f32;
    y.copysign(x)
}

/// erf⁻¹(x) for x in (−1, 1): Giles' single-precision approximation ("Approximating the erfinv
/// function", GPU Computing Gems, 2011; relative error ≲ 4 · 10⁻⁷), then one Newton step on
/// [`erf`]. ±1 give ±∞.
#[must_use]
pub fn erfinv(x: f32) -> f32 {
    if x.abs() >= 1.0 {
        return if x.abs() == 1.0 { f32::INFINITY.copysign(x) } else { f32::NAN };
    }
    // w = −ln(1 − x²), then a polynomial in w on two ranges.
    let w = -((1.0 - x) * (1.0 + x)).ln();
    let p = if w < 5.0 {
        let w = w - 2.5;
        let mut p = 2.810_226_4e-8_f32;
        for c in [
            3.432_739_4e-7,
            -3.523_387_7e-6,
            -4.391_506_5e-6,
            2.185_808_7e-4,
            -1.253_725e-3,
            -4.177_681_6e-3,
            0.246_640_73,
            1.501_409_4,
        ] {
            p = c + p * w;
        }
        p
    } else {
        let w = w.sqrt() - 3.0;
        let mut p = -2.002_142_6e-4_f32;
        for c in [
            1.009_505_6e-4,
            1.349_343_2e-3,
            -3.673_428_4e-3,
            5.739_507_7e-3,
            -7.622_461e-3,
            9.438_870_5e-3,
            1.001_674,
            2.832_976_8,
        ] {
            p = c + p * w;
        }
        p
    };
    let y = p * x;
    // Newton on erf(y) = x: y ← y − (erf(y) − x) / (2/√π e^{−y²}).
    let d = std::f32::consts::FRAC_2_SQRT_PI * (-y * y).exp();
    if d > 1e-30 { y - (erf(y) - x) / d } else { y }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn erf_at_known_points() {
        // erf(0.5) = 0.520499877…, erf(1) = 0.842700793…, erf(2) = 0.995322265…
        for (x, e) in [(0.0, 0.0), (0.5, 0.520_499_9), (1.0, 0.842_700_8), (2.0, 0.995_322_3), (-1.0, -0.842_700_8)] {
            assert!((erf(x) - e).abs() < 3e-7, "erf({x}) = {}", erf(x));
        }
    }

    #[test]
    fn erfinv_inverts_erf() {
        for i in -999..=999 {
            let x = i as f32 / 1000.0;
            let y = erfinv(x);
            assert!((erf(y) - x).abs() < 4e-7, "erf(erfinv({x})) = {}", erf(y));
        }
        assert_eq!(erfinv(1.0), f32::INFINITY);
        assert!(erfinv(1.5).is_nan());
    }
}
