//! Independent passes held exactly: the per-pixel sums of a set of `pmpasses` passes, written
//! into an EXR beside the image they average, and merged with the sums of other sets.
//!
//! Each pass's pixel value L_j enters its pixel's sum as the integer round(L_j · 2⁴⁰) (i128),
//! and its square as round(L_j² · 2⁴⁰), so sums are exact and their order does not matter:
//! merging any parts that hold passes 1 to P gives bitwise the sums, and so the image, of one
//! run of passes 1 to P, however the passes were split. (2⁻⁴⁰ ≈ 9 · 10⁻¹³ is far below any
//! radiance an image shows; a sum saturates at ±2⁸⁷.) The image is Σ / (2⁴⁰ · passes), rounded
//! to f32.
//!
//! **The error estimate.** The passes are independent, so their spread measures the noise of
//! their mean: per pixel and channel s² = (Σ L² − (Σ L)²/P) / (P − 1), the standard error of the
//! mean s/√P, and for the image √(mean of s²/P), the RMSE the noise alone leaves. (The bias of
//! the density estimate, which shrinks with the radius, is not in it.)
//!
//! In the EXR the channels R, G, B hold that image, so every viewer shows it; `foton.se.R`, `.G`,
//! `.B` (f32) the pixels' standard errors; the sums are 24 channels `foton.sum.C.W` (u32: C one
//! of R, G, B and the squares' R2, G2, B2; W = 0…3 the i128's words from the lowest); the
//! attributes are `foton.passes` (e.g. `1..16,33..48`, ranges counted from 1 with both ends
//! included), `foton.seed`, `foton.settings` (the integrator's settings: parts merge only with
//! parts of the same settings, seed and size) and `foton.noise` (the image's noise RMSE).

use crate::image::Image;
use crate::math::Rgb;
use crate::state_exr::StateExr;
use anyhow::{Context, Result, bail};
use std::path::Path;

/// The sums' fixed point: 2^40 units per 1.
const UNITS: f64 = (1u64 << 40) as f64;

/// `x.round() as i128` (half away from zero; the cast saturates), without libm's `round` and
/// the software conversion to i128 where |x| < 2⁶²: there the hardware's truncation t is
/// exact, and so is x − t (Sterbenz's lemma for |x| ≥ 1; t = 0 below), which decides the
/// half step.
#[inline]
fn round_to_i128(x: f64) -> i128 {
    if x.abs() < (1u64 << 62) as f64 {
        let t = x as i64;
        let frac = x - t as f64;
        i128::from(t + i64::from(frac >= 0.5) - i64::from(frac <= -0.5))
    } else {
        x.round() as i128
    }
}

/// The exact sums of some passes of one render setup.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PassSums {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// The passes held, as ascending, disjoint ranges (first, last), counted from 1.
    pub passes: Vec<(u32, u32)>,
    /// The seed of the render's random numbers.
    pub seed: u64,
    /// The integrator's settings, as text.
    pub settings: String,
    /// Per pixel (row-major): Σ over the passes of round(L · 2⁴⁰) for R, G, B, then of
    /// round(L² · 2⁴⁰).
    pub sums: Vec<[i128; 6]>,
}

/// The names of the six sums in the EXR.
const SUM_NAMES: [&str; 6] = ["R", "G", "B", "R2", "G2", "B2"];

impl PassSums {
    /// No passes yet, for a `width` × `height` image.
    #[must_use]
    pub fn new(width: u32, height: u32, seed: u64, settings: String) -> PassSums {
        let n = width as usize * height as usize;
        PassSums { width, height, passes: Vec::new(), seed, settings, sums: vec![[0; 6]; n] }
    }

    /// The number of passes held.
    #[must_use]
    pub fn count(&self) -> u64 {
        self.passes.iter().map(|&(a, b)| u64::from(b - a) + 1).sum()
    }

    /// Adds one pass's value `l` to a pixel's sums `sum`; `false` (and nothing added) where
    /// `l` is not finite.
    pub fn add(sum: &mut [i128; 6], l: Rgb) -> bool {
        if !l.is_finite() {
            return false;
        }
        let c = [l.r, l.g, l.b].map(f64::from);
        for (s, v) in sum.iter_mut().zip([c[0], c[1], c[2], c[0] * c[0], c[1] * c[1], c[2] * c[2]]) {
            *s = s.saturating_add(round_to_i128(v * UNITS));
        }
        true
    }

    /// Adds the sums `b` to `a`.
    pub fn add_sums(a: &mut [i128; 6], b: &[i128; 6]) {
        for (x, y) in a.iter_mut().zip(b) {
            *x = x.saturating_add(*y);
        }
    }

    /// The standard error of each pixel's mean per channel (module docs); 0 with fewer than two
    /// passes.
    #[must_use]
    pub fn standard_errors(&self) -> Vec<[f64; 3]> {
        let p = self.count() as f64;
        self.sums
            .iter()
            .map(|s| {
                if p < 2.0 {
                    return [0.0; 3];
                }
                // s² = (Σ L² − (Σ L)²/P) / (P − 1), then s/√P.
                [0, 1, 2].map(|c| {
                    let (sum, sq) = (s[c] as f64 / UNITS, s[c + 3] as f64 / UNITS);
                    ((sq - sum * sum / p).max(0.0) / (p - 1.0) / p).sqrt()
                })
            })
            .collect()
    }

    /// The RMSE that the image's noise leaves, √(mean of the squared standard errors); `None`
    /// with fewer than two passes.
    #[must_use]
    pub fn noise(&self) -> Option<f64> {
        if self.count() < 2 || self.sums.is_empty() {
            return None;
        }
        let se = self.standard_errors();
        Some((se.iter().flatten().map(|e| e * e).sum::<f64>() / (3 * se.len()) as f64).sqrt())
    }

    /// Records that passes `first..=last` were added.
    pub fn record(&mut self, first: u32, last: u32) {
        self.passes.push((first, last));
        self.passes.sort_unstable();
        // Join touching ranges.
        let mut joined: Vec<(u32, u32)> = Vec::new();
        for &(a, b) in &self.passes {
            match joined.last_mut() {
                Some(last) if last.1.checked_add(1) == Some(a) => last.1 = b,
                _ => joined.push((a, b)),
            }
        }
        self.passes = joined;
    }

    /// The image: each pixel's sums over 2⁴⁰ times the number of passes.
    #[must_use]
    pub fn image(&self) -> Image {
        let n = self.count();
        let scale = if n == 0 { 0.0 } else { 1.0 / (UNITS * n as f64) };
        let data = self
            .sums
            .iter()
            .map(|s| Rgb::new((s[0] as f64 * scale) as f32, (s[1] as f64 * scale) as f32, (s[2] as f64 * scale) as f32))
            .collect();
        Image { width: self.width, height: self.height, data }
    }

    /// The passes as text: `1..16,33..48`.
    #[must_use]
    pub fn passes_text(&self) -> String {
        self.passes.iter().map(|(a, b)| format!("{a}..{b}")).collect::<Vec<_>>().join(",")
    }

    /// The union of `parts`: they must have the same size, seed and settings and hold
    /// disjoint passes.
    pub fn merge(parts: &[PassSums]) -> Result<PassSums> {
        let Some(first) = parts.first() else { bail!("nothing to merge") };
        let mut out = PassSums::new(first.width, first.height, first.seed, first.settings.clone());
        for (k, p) in parts.iter().enumerate() {
            if (p.width, p.height) != (first.width, first.height) {
                bail!("part {} is {}×{}, part 1 {}×{}", k + 1, p.width, p.height, first.width, first.height);
            }
            if p.seed != first.seed {
                bail!(
                    "part {} has seed {}, part 1 seed {}: passes of different seeds are not one render",
                    k + 1,
                    p.seed,
                    first.seed
                );
            }
            if p.settings != first.settings {
                bail!(
                    "part {} was rendered with other settings:\n  {}\nthan part 1:\n  {}",
                    k + 1,
                    p.settings,
                    first.settings
                );
            }
            for &(a, b) in &p.passes {
                if let Some(&(c, d)) = out.passes.iter().find(|&&(c, d)| a <= d && c <= b) {
                    bail!("part {} holds passes {a}..{b}, which overlap passes {c}..{d} of an earlier part", k + 1);
                }
                out.record(a, b);
            }
            for (o, s) in out.sums.iter_mut().zip(&p.sums) {
                PassSums::add_sums(o, s);
            }
        }
        Ok(out)
    }

    /// Writes the image and the sums into an EXR (module docs).
    pub fn write_exr(&self, path: &Path) -> Result<()> {
        let se = self.standard_errors();
        let f32s = ["R", "G", "B"]
            .iter()
            .enumerate()
            .map(|(c, name)| (format!("foton.se.{name}"), se.iter().map(|e| e[c] as f32).collect()))
            .collect();
        let u32s = SUM_NAMES
            .iter()
            .enumerate()
            .flat_map(|(c, name)| {
                (0..4).map(move |word| {
                    let words = self.sums.iter().map(|s| (s[c] as u128 >> (32 * word)) as u32).collect();
                    (format!("foton.sum.{name}.{word}"), words)
                })
            })
            .collect();
        let attributes = vec![
            ("foton.passes".to_string(), self.passes_text()),
            ("foton.seed".to_string(), self.seed.to_string()),
            ("foton.settings".to_string(), self.settings.clone()),
        ];
        StateExr { width: self.width, height: self.height, attributes, f32s, u32s }.write(&self.image(), path)
    }

    /// Reads the sums from an EXR that [`PassSums::write_exr`] wrote.
    pub fn read_exr(path: &Path) -> Result<PassSums> {
        let file = StateExr::read(path)?;
        let not_passes = || format!("{} holds no passes of foton's pmpasses (no foton.passes in it)", path.display());
        let attr = |key: &str| -> Result<String> { file.attribute(key).map(str::to_string).with_context(not_passes) };
        let mut out = PassSums::new(file.width, file.height, 0, attr("foton.settings")?);
        out.seed = attr("foton.seed")?.parse().with_context(not_passes)?;
        for range in attr("foton.passes")?.split(',').filter(|r| !r.is_empty()) {
            let parsed =
                range.split_once("..").and_then(|(a, b)| Some((a.parse::<u32>().ok()?, b.parse::<u32>().ok()?)));
            match parsed {
                Some((a, b)) if 1 <= a && a <= b => out.record(a, b),
                _ => bail!("{}: foton.passes has '{range}', not FIRST..LAST", path.display()),
            }
        }
        for (c, name) in SUM_NAMES.iter().enumerate() {
            for word in 0..4 {
                let words = file.u32_channel(&format!("foton.sum.{name}.{word}"), path)?;
                for (s, &w) in out.sums.iter_mut().zip(words) {
                    s[c] = (s[c] as u128 | (u128::from(w) << (32 * word))) as i128;
                }
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::round_to_i128;

    /// The fast rounding is `f64::round` then the cast, bit for bit: at halves and next to
    /// them, across the binades up to and beyond 2⁶², at ±0, subnormals and ±∞, and at a
    /// million values of every magnitude a render's sums meet.
    #[test]
    fn rounding_to_i128_is_rounding_half_away_from_zero() {
        let mut xs = vec![0.0, -0.0, f64::MIN_POSITIVE, 5e-324, f64::INFINITY, f64::NEG_INFINITY, f64::MAX];
        for k in 0..64 {
            let p = (1u64 << k) as f64;
            for base in [p, p + 0.5, p - 0.5, p + 1.5, 0.5, 1.5, 2.5] {
                for x in [base, base.next_up(), base.next_down()] {
                    xs.extend([x, -x]);
                }
            }
        }
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        for _ in 0..1_000_000 {
            // xorshift64*: a mantissa and an exponent from 2⁻⁴⁰ to 2⁹⁰.
            state ^= state >> 12;
            state ^= state << 25;
            state ^= state >> 27;
            let r = state.wrapping_mul(0x2545_f491_4f6c_dd1d);
            let x = (r >> 11) as f64 / (1u64 << 53) as f64 * 2f64.powi((r & 127) as i32 - 40);
            xs.extend([x, -x]);
        }
        for x in xs {
            assert_eq!(round_to_i128(x), x.round() as i128, "{x:e}");
        }
    }
}
