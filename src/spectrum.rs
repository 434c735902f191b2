//! Spectra given as `wavelength:value` lists, converted to linear sRGB as Mitsuba 3 does in its
//! RGB modes: integrate the piecewise-linear spectrum against the CIE 1931 matching functions
//! (1000 samples over 360–830 nm, zero outside the listed range), normalise by ∫ȳ, then map
//! XYZ → linear sRGB. Reflectances are weighted by the normalised D65 illuminant and clamped to
//! [0, 1]; emission is not weighted and only clamped at 0.

use crate::math::Rgb;
use crate::spectrum_data::{CIE_X, CIE_Y, CIE_Z, D65};

const CIE_MIN: f32 = 360.0;
const CIE_MAX: f32 = 830.0;
/// 1 / ∫ȳ(λ) dλ as Mitsuba 3 evaluates it.
const CIE_Y_NORMALIZATION: f32 = 1.0 / 106.750_26;

/// XYZ → linear sRGB (Rec. 709 primaries, D65 white).
#[must_use]
pub fn xyz_to_srgb(x: f32, y: f32, z: f32) -> Rgb {
    Rgb::new(
        3.240_479 * x - 1.537_15 * y - 0.498_535 * z,
        -0.969_256 * x + 1.875_991 * y + 0.041_556 * z,
        0.055_648 * x - 0.204_043 * y + 1.057_311 * z,
    )
}

/// What a spectrum describes: it decides the D65 weighting and the clamping.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpectrumUse {
    /// A reflectance or other quantity in [0, 1].
    Reflectance,
    /// Emitted radiance or intensity (unbounded).
    Emission,
}

fn lerp_table(table: &[f32; 95], lambda: f32) -> f32 {
    if !(CIE_MIN..=CIE_MAX).contains(&lambda) {
        return 0.0;
    }
    let t = (lambda - CIE_MIN) * (94.0 / (CIE_MAX - CIE_MIN));
    let i = (t as usize).min(93);
    let f = t - i as f32;
    table[i] * (1.0 - f) + table[i + 1] * f
}

/// Converts a piecewise-linear spectrum (wavelengths in nm, strictly increasing) to RGB.
#[must_use]
pub fn spectrum_to_rgb(wavelengths: &[f32], values: &[f32], usage: SpectrumUse) -> Rgb {
    const STEPS: usize = 1000;
    let (mut x, mut y, mut z) = (0.0f32, 0.0f32, 0.0f32);
    let (first, last) = (wavelengths[0], wavelengths[wavelengths.len() - 1]);
    for i in 0..STEPS {
        let lambda = CIE_MIN + (i as f32 / (STEPS - 1) as f32) * (CIE_MAX - CIE_MIN);
        if lambda < first || lambda > last {
            continue;
        }
        // The listed interval holding λ, then linear interpolation inside it.
        let j = wavelengths.partition_point(|&w| w <= lambda).clamp(1, wavelengths.len() - 1);
        let (w0, w1) = (wavelengths[j - 1], wavelengths[j]);
        let f = if w1 > w0 { (lambda - w0) / (w1 - w0) } else { 0.0 };
        let mut v = values[j - 1] * (1.0 - f) + values[j] * f;
        if usage == SpectrumUse::Reflectance {
            v *= lerp_table(&D65, lambda);
        }
        x += lerp_table(&CIE_X, lambda) * v;
        y += lerp_table(&CIE_Y, lambda) * v;
        z += lerp_table(&CIE_Z, lambda) * v;
    }
    // Riemann sum: Δλ = (λmax − λmin)/STEPS, then normalise by ∫ȳ.
    let scale = (CIE_MAX - CIE_MIN) / STEPS as f32 * CIE_Y_NORMALIZATION;
    let rgb = xyz_to_srgb(x * scale, y * scale, z * scale);
    match usage {
        SpectrumUse::Reflectance => rgb.map(|c| c.clamp(0.0, 1.0)),
        SpectrumUse::Emission => rgb.map(|c| c.max(0.0)),
    }
}

/// A constant spectrum `c`: grey for a reflectance, c · M_xyz→sRGB (1,1,1) (the equal-energy
/// white) for emission, as in Mitsuba 3.
#[must_use]
pub fn constant_spectrum_to_rgb(c: f32, usage: SpectrumUse) -> Rgb {
    match usage {
        SpectrumUse::Reflectance => Rgb::splat(c),
        SpectrumUse::Emission => xyz_to_srgb(c, c, c),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Rgb, b: [f32; 3], tol: f32) -> bool {
        (a.r - b[0]).abs() <= tol * b[0].max(1e-3)
            && (a.g - b[1]).abs() <= tol * b[1].max(1e-3)
            && (a.b - b[2]).abs() <= tol * b[2].max(1e-3)
    }

    /// Values printed by Mitsuba 3.9.1 (scalar_rgb) for the same spectra: bench/notes/mitsuba_facts.md.
    #[test]
    fn matches_mitsuba_3() {
        let e = spectrum_to_rgb(&[400.0, 500.0, 600.0, 700.0], &[0.0, 8.0, 15.6, 18.4], SpectrumUse::Emission);
        assert!(close(e, [20.7108, 10.8546, 2.77115], 1e-4), "{e:?}");
        let r = spectrum_to_rgb(&[400.0, 700.0], &[1.0, 1.0], SpectrumUse::Reflectance);
        assert!(close(r, [0.995342, 0.999756, 0.994909], 1e-4), "{r:?}");
        let r = spectrum_to_rgb(&[500.0, 600.0], &[1.0, 1.0], SpectrumUse::Reflectance);
        assert!(close(r, [0.209803, 1.0, 0.0], 1e-4), "{r:?}");
        let e = spectrum_to_rgb(&[360.0, 830.0], &[1.0, 1.0], SpectrumUse::Emission);
        assert!(close(e, [1.20488, 0.948228, 0.909267], 1e-4), "{e:?}");
        let c = constant_spectrum_to_rgb(20.0, SpectrumUse::Emission);
        assert!(close(c, [24.0959, 18.9658, 18.1783], 1e-4), "{c:?}");
    }
}
