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
/// function", GPU Computing Gems, 2011; relative error ≲ 4 · 10⁻⁷). A Newton step on [`erf`]
/// would pull it towards that function's absolute error of 1.5 · 10⁻⁷ (a relative 10⁻³ at
/// x = 10⁻⁶). ±1 give ±∞.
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
    p * x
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

    /// Giles' bound on the relative error of his single-precision erfinv.
    const ERFINV_REL: f64 = 4e-7;

    /// Against the exact inverse (bisection on f64's erf) at f32 arguments from 10⁻⁶ to
    /// 1 − 1.2 · 10⁻⁷, and odd.
    #[test]
    fn erfinv_matches_the_exact_inverse() {
        for (x, y) in [
            (9.999_999_974_752_427e-7, 8.862_269_232_154_82e-7),
            (0.001_000_000_047_497_451_3, 0.000_886_227_199_560_105_3),
            (0.100_000_001_490_116_12, 0.088_855_991_825_306_49),
            (0.25, 0.225_312_055_012_178_1),
            (0.5, 0.476_936_276_204_469_9),
            (0.75, 0.813_419_847_597_618_4),
            (0.899_999_976_158_142_1, 1.163_087_071_945_772),
            (0.990_000_009_536_743_2, 1.821_386_600_900_276_6),
            (0.999_000_012_874_603_3, 2.326_756_326_796_143_5),
            (0.999_899_983_406_066_9, 2.751_035_437_903_192),
            (0.999_989_986_419_677_7, 3.123_205_771_164_222_7),
            (0.999_998_986_721_038_8, 3.457_074_726_028_323),
            (0.999_999_880_790_710_4, 3.743_921_162_716_626_2),
        ] {
            let (x, y): (f32, f64) = (x as f32, y);
            for (x, y) in [(x, y), (-x, -y)] {
                let rel = (f64::from(erfinv(x)) - y).abs() / y.abs();
                assert!(rel < ERFINV_REL, "erfinv({x}) = {}, not {y} (relative error {rel:e})", erfinv(x));
            }
        }
    }
}
