//! Special functions in single precision, in any lanes ([`crate::lane`]): the exponential and
//! the natural logarithm (for the lanes, which have no libm), the error function and its
//! inverse. One body serves the scalar code and the SIMD kernels, so both give the same bits.

use crate::lane::{Float, Int, select};

/// ln 2 in two parts: 355/512, whose nine significant bits make n · it exact for the n of
/// [`exp`] and the exponents of [`ln`], and the rest.
const LN_2_HIGH: f32 = 0.693_359_4;
const LN_2_LOW: f32 = -2.121_944_4e-4;

/// e^x, within 2 ulp of the exact value for x in [−87.3, 88.7]; 0 below (where e^x is
/// subnormal), ∞ above, NaN for NaN. e^x = 2ⁿ e^r with n = round(x / ln 2) and
/// r = x − n ln 2 (ln 2 in two parts, Cody & Waite 1980), e^r by its Taylor series to r⁷
/// (|r| ≤ ln 2 / 2: the first term left out is below 6 · 10⁻⁹ of it).
#[must_use]
#[inline(always)]
pub fn exp<F: Float>(x: F) -> F {
    let half = F::splat(0.5);
    let xc = x.max(F::splat(-88.0)).min(F::splat(89.0));
    let n = (xc * F::splat(std::f32::consts::LOG2_E) + half.copysign(xc)).to_i32();
    let nf = n.to_f32();
    let r = (xc - nf * F::splat(LN_2_HIGH)) - nf * F::splat(LN_2_LOW);
    let mut p = F::splat(1.0 / 5040.0);
    for c in [1.0 / 720.0, 1.0 / 120.0, 1.0 / 24.0, 1.0 / 6.0, 0.5, 1.0, 1.0] {
        p = p * r + F::splat(c);
    }
    // 2ⁿ from its exponent bits, in two factors so that n = 128 stays finite.
    let low = n.min(F::Int::splat(127));
    let pow2 = |e: F::Int| (e + F::Int::splat(127)).shl::<23>().bits_to_f32();
    let y = p * pow2(low) * pow2(n - low);
    let y = select(x.lt(F::splat(-87.336_54)), F::splat(0.0), y);
    let y = select(x.gt(F::splat(88.722_83)), F::splat(f32::INFINITY), y);
    select(x.is_nan(), x, y)
}

/// ln x, within 2 ulp of the exact value for positive x (subnormals included); −∞ at 0, NaN
/// below 0 and for NaN, ∞ at ∞. x = m 2ᵉ with m in [√½, √2), and ln m = 2 atanh(s) with
/// s = (m − 1)/(m + 1), |s| ≤ 0.172, by its series to s¹¹ (the first term left out is below
/// 10⁻¹⁰ of it).
#[must_use]
#[inline(always)]
pub fn ln<F: Float>(x: F) -> F {
    let (zero, one, two) = (F::splat(0.0), F::splat(1.0), F::splat(2.0));
    // Subnormals scaled into the normal range first.
    let small = x.lt(F::splat(f32::MIN_POSITIVE));
    let xs = select(small, x * F::splat(16_777_216.0), x);
    let bits = xs.to_bits();
    let e = (bits.shr::<23>() & F::Int::splat(0xff)).to_f32() - select(small, F::splat(151.0), F::splat(127.0));
    let m = ((bits & F::Int::splat(0x007f_ffff)) | F::Int::splat(0x3f80_0000)).bits_to_f32();
    let big = m.gt(F::splat(std::f32::consts::SQRT_2));
    let (m, e) = (select(big, F::splat(0.5) * m, m), select(big, e + one, e));
    let f = m - one;
    let s = f / (two + f);
    let z = s * s;
    let mut p = F::splat(2.0 / 11.0);
    for c in [2.0 / 9.0, 2.0 / 7.0, 2.0 / 5.0, 2.0 / 3.0] {
        p = p * z + F::splat(c);
    }
    // e ln 2 + ln m, ln 2 in two parts.
    let y = e * F::splat(LN_2_HIGH) + (s * (two + z * p) + e * F::splat(LN_2_LOW));
    let y = select(x.eq(zero), F::splat(f32::NEG_INFINITY), y);
    let y = select(x.lt(zero) | x.is_nan(), F::splat(f32::NAN), y);
    select(x.eq(F::splat(f32::INFINITY)), x, y)
}

/// erf(x), within 2 · 10⁻⁷: for |x| < 1 its Maclaurin series to x¹⁹ (the first term left
/// out is below 1.6 · 10⁻⁸), beyond Abramowitz & Stegun 7.1.26 (whose own error is below
/// 1.5 · 10⁻⁷; there erfc ≤ 0.16, so its rounding costs little).
#[must_use]
#[inline(always)]
pub fn erf<F: Float>(x: F) -> F {
    let one = F::splat(1.0);
    let a = x.abs();
    // 2/√π Σ (−1)ⁿ x²ⁿ⁺¹ / (n! (2n + 1)).
    let x2 = x * x;
    let mut series = F::splat(ERF_SERIES[9]);
    for c in ERF_SERIES[..9].iter().rev() {
        series = series * x2 + F::splat(*c);
    }
    let t = one / (one + F::splat(0.327_591_1) * a);
    let mut poly = F::splat(1.061_405_4);
    for c in [-1.453_152_1, 1.421_413_8, -0.284_496_72, 0.254_829_6] {
        poly = poly * t + F::splat(c);
    }
    let tail = (one - t * poly * exp(-(a * a))).copysign(x);
    select(a.lt(one), series * x, tail)
}

/// 2/√π (−1)ⁿ / (n! (2n + 1)) for n = 0 to 9.
const ERF_SERIES: [f32; 10] = [
    std::f32::consts::FRAC_2_SQRT_PI,
    -0.376_126_4,
    0.112_837_92,
    -0.026_866_172,
    0.005_223_977_4,
    -8.548_327e-4,
    1.205_533_3e-4,
    -1.492_565e-5,
    1.646_211_4e-6,
    -1.636_584_6e-7,
];

/// erf⁻¹(x) for x in (−1, 1): Giles' single-precision approximation ("Approximating the erfinv
/// function", GPU Computing Gems, 2011; relative error ≲ 4 · 10⁻⁷). A Newton step on [`erf`]
/// would pull it towards that function's absolute error of 1.5 · 10⁻⁷ (a relative 10⁻³ at
/// x = 10⁻⁶). ±1 give ±∞, NaN beyond.
#[must_use]
#[inline(always)]
pub fn erfinv<F: Float>(x: F) -> F {
    let one = F::splat(1.0);
    // w = −ln(1 − x²), then a polynomial in w on two ranges.
    let w = -ln((one - x) * (one + x));
    let centre = {
        let w = w - F::splat(2.5);
        let mut p = F::splat(2.810_226_4e-8);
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
            p = F::splat(c) + p * w;
        }
        p
    };
    let tail = {
        let w = w.sqrt() - F::splat(3.0);
        let mut p = F::splat(-2.002_142_6e-4);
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
            p = F::splat(c) + p * w;
        }
        p
    };
    let y = select(w.lt(F::splat(5.0)), centre, tail) * x;
    let a = x.abs();
    let y = select(a.eq(one), F::splat(f32::INFINITY).copysign(x), y);
    select(a.gt(one), F::splat(f32::NAN), y)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// How many f32 steps `y` lies from the f64 value `exact` (rounded to f32 first).
    fn ulps(y: f32, exact: f64) -> u32 {
        let e = exact as f32;
        if y == e {
            return 0;
        }
        let key =
            |v: f32| if v.to_bits() >> 31 == 1 { -((v.to_bits() & 0x7fff_ffff) as i64) } else { v.to_bits() as i64 };
        (key(y) - key(e)).unsigned_abs() as u32
    }

    #[test]
    fn exp_is_within_2_ulp_and_saturates() {
        let mut worst = 0;
        for i in 0..=2_000_000 {
            let x = -87.3 + 176.0 * i as f32 / 2_000_000.0;
            let (y, e) = (exp(x), f64::from(x).exp());
            if e > f64::from(f32::MAX) {
                continue;
            }
            worst = Ord::max(worst, ulps(y, e));
            assert!(ulps(y, e) <= 2, "exp({x}) = {y}, not {e}");
        }
        assert!(worst > 0, "the test must see rounding");
        assert_eq!(exp(0.0f32), 1.0);
        assert_eq!(exp(-100.0f32), 0.0);
        assert_eq!(exp(100.0f32), f32::INFINITY);
        assert!(exp(f32::NAN).is_nan());
    }

    #[test]
    fn ln_is_within_2_ulp_on_every_binade() {
        for b in -149..128 {
            for j in 0..4096 {
                let x = 2.0f64.powi(b) * (1.0 + j as f64 / 4096.0);
                let x = x as f32;
                if x == 0.0 || !x.is_finite() {
                    continue;
                }
                let (y, e) = (ln(x), f64::from(x).ln());
                assert!(ulps(y, e) <= 2, "ln({x:e}) = {y}, not {e}");
            }
        }
        assert_eq!(ln(1.0f32), 0.0);
        assert_eq!(ln(0.0f32), f32::NEG_INFINITY);
        assert_eq!(ln(f32::INFINITY), f32::INFINITY);
        assert!(ln(-1.0f32).is_nan() && ln(f32::NAN).is_nan());
    }

    /// erf by its Maclaurin series in f64 (|x| ≤ 4: the largest term is below 10⁷, so the sum
    /// keeps nine digits).
    fn erf_series(x: f64) -> f64 {
        let (mut term, mut sum) = (x, 0.0);
        for n in 0..200 {
            sum += term / f64::from(2 * n + 1);
            term *= -x * x / f64::from(n + 1);
        }
        sum * 2.0 / std::f64::consts::PI.sqrt()
    }

    #[test]
    fn erf_is_within_2e_7_of_the_series() {
        for i in -40_000..=40_000 {
            let x = i as f32 / 10_000.0;
            let e = erf_series(f64::from(x));
            assert!((f64::from(erf(x)) - e).abs() < 2e-7, "erf({x}) = {}, not {e}", erf(x));
        }
    }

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
