//! An image judged against a reference within the noise of both, and the injected faults that
//! show each bound can fail.
//!
//! ## The model
//! Per value (pixel and channel) F = T + e_F and R = T + e_R + b: T the truth, e_F and e_R
//! independent zero-mean noises, b a systematic difference (a bug, or an estimator's bias).
//! - σ_R²: the reference's `rmse_between_halves` h compares two independent halves, each with
//!   twice the full image's variance, so h² = 4 σ_R².
//! - σ_F²: two renders with independent seeds give E[(F₁ − F₂)²] = 2 σ_F².
//! - Per channel and per block, the reference's variance is foton's scaled by σ_R²/σ_F²: both
//!   are Monte Carlo estimates of the same image, so their noise is assumed to be spread alike.
//! - Pixels are not independent where a reconstruction filter wider than a pixel (tent,
//!   Gaussian) splats one sample into several, or where an estimator's errors are correlated (a
//!   photon map's blur). Standard errors therefore come from B × B block means ("batch
//!   means"): Var(mean) = Var(block means)/n_blocks holds for any correlation shorter than B.
//!
//! ## The checks: each a value and a bound derived from those noises
//! 1. **Per-channel means** (an RGB mean dilutes a one-channel bias threefold):
//!    |mean F_c / mean R_c − 1| ≤ 4 se_c + a, se_c² = Σ_b Δ_b² / (2 n_b²) over the block means Δ_b
//!    of F₁ − F₂, plus the reference's σ_R,c²/N.
//! 2. **Excess MSE**: mean (F − R)² − σ_F² − σ_R² estimates mean(b²), 0 without a fault. Bound:
//!    4 standard errors of the two means it subtracts, both measured on the untouched render
//!    (the spread without a fault), + allowance.
//! 3. **Excess relative MSE**, the same with each term divided by R² + 0.01 (Rousselle et al.
//!    2011), the reference's part scaled from foton's by σ_R²/σ_F².
//! 4. **Blocks**: in B × B block means the noise falls B-fold and a bias does not, so an error
//!    confined to a small region (a caustic) stands out. z = (F̄ − R̄)/√(v_F + v_R) per block and
//!    channel, v_F = κ Σ (F₁ − F₂)² / (2 B⁴) from the pixels of the block, κ the ratio of the
//!    block means' measured variance to the one independent pixels would give (1 for a box
//!    filter, about 2–4 for a tent or Gaussian one). Without a fault each z² has mean 1: the
//!    bound on Σ z² / dof is 1 + 5 √(2/dof), dof the number of blocks times 3.
//! 5. **Block excess MSE**: mean over blocks and channels of (F̄ − R̄)² − (v_F + v_R), 0 without
//!    a fault; bound 4 standard errors of that mean, measured on the untouched render. Where rare
//!    bright samples make single blocks' variances unreliable (a path-traced caustic) the pooled
//!    sum still holds, because over the image the blocks that caught a rare sample make up for
//!    those that did not.
//!
//! `a` and the other allowances are 0 for unbiased estimators; a biased one states its own,
//! with the reason, where it is judged.

use foton::image::Image;
use foton::math::Rgb;
use std::fmt;

/// How much systematic error a biased estimator is allowed on top of the noise: added to the
/// bounds of the checks (module docs). All 0 for an unbiased estimator.
#[derive(Clone, Copy, Debug, Default)]
pub struct Allowance {
    /// Relative error of a channel mean, below and above the reference.
    pub mean_low: f64,
    pub mean_high: f64,
    /// Excess MSE and excess relative MSE.
    pub mse: f64,
    pub rel_mse: f64,
    /// Excess block χ²/dof and block excess MSE.
    pub blocks: f64,
    pub block_mse: f64,
}

/// The checks that hold between unlike estimators: the block χ² and the excess relative MSE
/// take the reference's noise in each block or pixel as proportional to foton's there (module
/// docs), which holds for a path tracer against a path tracer but not for `bdpt` or `ptracer`
/// against one: they are far less noisy in the indirect light and the caustics, where the
/// reference's path tracer is not, so those checks would count the reference's own noise
/// there as foton's error. The means, the excess MSE and the pooled block excess MSE use the
/// reference's noise over the whole image only, and stand.
pub const UNLIKE_NOISE: Allowance = Allowance {
    blocks: f64::INFINITY,
    rel_mse: f64::INFINITY,
    mean_low: 0.0,
    mean_high: 0.0,
    mse: 0.0,
    block_mse: 0.0,
};

/// A check's value against its bound; it passes when `value <= bound`.
#[derive(Clone, Debug)]
pub struct Check {
    pub what: String,
    pub value: f64,
    pub bound: f64,
}

impl Check {
    pub fn passed(&self) -> bool {
        self.value <= self.bound
    }
}

/// The outcome of every check on one image.
#[derive(Clone, Debug)]
pub struct Verdict(pub Vec<Check>);

impl Verdict {
    pub fn passed(&self) -> bool {
        self.0.iter().all(Check::passed)
    }

    /// The names of the checks that failed.
    pub fn failed(&self) -> Vec<&str> {
        self.0.iter().filter(|c| !c.passed()).map(|c| c.what.as_str()).collect()
    }
}

impl fmt::Display for Verdict {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        for c in &self.0 {
            let mark = if c.passed() { "ok  " } else { "FAIL" };
            writeln!(f, "  {mark} {:<26} {:>11.3e} (bound {:.3e})", c.what, c.value, c.bound)?;
        }
        Ok(())
    }
}

fn ch(p: Rgb, c: usize) -> f64 {
    f64::from(p.to_array()[c])
}

/// Blocks of `b` × `b` pixels over an image (whole blocks only), row-major.
#[derive(Clone, Copy)]
struct Blocks {
    b: u32,
    across: u32,
    down: u32,
}

impl Blocks {
    fn count(self) -> usize {
        (self.across * self.down) as usize
    }

    /// Per block and channel, the mean of `term(x, y)[c]` over its pixels.
    fn means(self, term: impl Fn(u32, u32) -> [f64; 3]) -> Vec<[f64; 3]> {
        let mut out = vec![[0.0; 3]; self.count()];
        for y in 0..self.down * self.b {
            for x in 0..self.across * self.b {
                let t = term(x, y);
                let s = &mut out[((y / self.b) * self.across + x / self.b) as usize];
                for c in 0..3 {
                    s[c] += t[c];
                }
            }
        }
        let n = f64::from(self.b * self.b);
        out.iter_mut().for_each(|s| s.iter_mut().for_each(|v| *v /= n));
        out
    }

    /// The mean of `term` over all values and its standard error from the spread of the block
    /// means of the pixels' channel means (batch means).
    fn mean_se(self, term: impl Fn(u32, u32) -> [f64; 3]) -> (f64, f64) {
        let m: Vec<f64> = self.means(term).iter().map(|s| (s[0] + s[1] + s[2]) / 3.0).collect();
        super::mean_and_se(&m)
    }
}

/// (F̄_b − R̄_b)² − v_b per block and channel (module docs, check 5).
fn block_excess_terms(blocks: Blocks, f: &Image, r: &Image, block_var: &[[f64; 3]]) -> Vec<f64> {
    let d = blocks.means(|x, y| {
        let (p, q) = (f.get(x, y), r.get(x, y));
        std::array::from_fn(|c| ch(p, c) - ch(q, c))
    });
    d.iter().zip(block_var).flat_map(|(d, v)| (0..3).map(move |c| d[c] * d[c] - v[c])).collect()
}

/// The reference and the noise of both sides, measured once from two untouched renders.
pub struct Judge {
    r: Image,
    blocks: Blocks,
    allowance: Allowance,
    /// σ_F² and σ_R² over all values, and the standard error of the measured σ_F².
    var_f: f64,
    var_ref: f64,
    se_var_f: f64,
    /// The standard errors of the MSE and relative MSE of the untouched first render: how much
    /// they vary without a fault.
    se_mse: f64,
    se_rel: f64,
    /// The relative MSE's noise part, mean (F₁ − F₂)² / (2 (R² + 0.01)) · (1 + σ_R²/σ_F²), and
    /// its standard error.
    rel_noise: f64,
    se_rel_noise: f64,
    /// The standard error of mean F_c − mean R_c, per channel.
    se_mean: [f64; 3],
    /// v_F + v_R of each block mean, per channel.
    block_var: Vec<[f64; 3]>,
    /// κ per channel (module docs, check 4).
    kappa: [f64; 3],
    /// The standard error of the block excess MSE of the untouched first render (check 5).
    se_block_mse: f64,
    /// (F₁ − F₂)² per pixel and channel, and σ_R²/σ_F², for [`Judge::region`].
    delta2: Vec<[f64; 3]>,
    ratio: f64,
    /// The pixels left out of every check (`Judge::leaving_out`), if any.
    left_out: Option<Vec<bool>>,
}

/// `img` with the pixels of `out` set to 0.
fn blanked(img: &Image, out: &[bool]) -> Image {
    let mut img = img.clone();
    img.data.iter_mut().zip(out).filter(|(_, o)| **o).for_each(|(p, _)| *p = Rgb::ZERO);
    img
}

impl Judge {
    /// Measures the noise from foton's renders `f1` and `f2` (independent seeds) and the
    /// reference `r` with its `rmse_between_halves` `h`, with blocks of `block` × `block` pixels.
    pub fn new(f1: &Image, f2: &Image, r: Image, h: f64, block: u32, allowance: Allowance) -> Judge {
        Judge::with_var_ref(f1, f2, r, h * h / 4.0, block, allowance)
    }

    /// [`Judge::new`] on the pixels outside `out` only: they are set to 0 in every image judged
    /// (both renders, the reference and each verdict's image), so they add nothing to any check.
    /// The reference's noise on the pixels kept is foton's there times σ_R²/σ_F² measured over
    /// the whole image (the model's assumption that both noises are spread alike).
    pub fn leaving_out(
        f1: &Image,
        f2: &Image,
        r: Image,
        h: f64,
        block: u32,
        allowance: Allowance,
        out: &[bool],
    ) -> Judge {
        assert_eq!(out.len(), r.data.len(), "mask size");
        let var_f = |a: &Image, b: &Image| {
            let s: f64 = a
                .data
                .iter()
                .zip(&b.data)
                .map(|(p, q)| (0..3).map(|c| (ch(*p, c) - ch(*q, c)).powi(2)).sum::<f64>())
                .sum();
            s / (2.0 * 3.0 * a.data.len() as f64)
        };
        let ratio = h * h / 4.0 / var_f(f1, f2);
        let (f1, f2) = (blanked(f1, out), blanked(f2, out));
        let var_ref = ratio * var_f(&f1, &f2);
        let judge = Judge::with_var_ref(&f1, &f2, blanked(&r, out), var_ref, block, allowance);
        Judge { left_out: Some(out.to_vec()), ..judge }
    }

    /// [`Judge::new`] with the reference's variance per value σ_R² given.
    fn with_var_ref(f1: &Image, f2: &Image, r: Image, var_ref: f64, block: u32, allowance: Allowance) -> Judge {
        assert_eq!((f1.width, f1.height), (r.width, r.height), "image sizes");
        assert_eq!((f2.width, f2.height), (r.width, r.height), "image sizes");
        let blocks = Blocks { b: block, across: r.width / block, down: r.height / block };
        let delta = |x: u32, y: u32| {
            let (a, b) = (f1.get(x, y), f2.get(x, y));
            std::array::from_fn(|c| ch(a, c) - ch(b, c))
        };
        let (var_f, se_var_f) = blocks.mean_se(|x, y| delta(x, y).map(|d| d * d / 2.0));
        let ratio = var_ref / var_f;
        let (rel_f, se_rel_f) = blocks.mean_se(|x, y| {
            let (d, q) = (delta(x, y), r.get(x, y));
            std::array::from_fn(|c| d[c] * d[c] / (2.0 * (ch(q, c).powi(2) + 0.01)))
        });
        let e = |x: u32, y: u32| {
            let (p, q) = (f1.get(x, y), r.get(x, y));
            std::array::from_fn(|c| (ch(p, c) - ch(q, c), ch(q, c)))
        };
        let (_, se_mse) = blocks.mean_se(|x, y| e(x, y).map(|(d, _)| d * d));
        let (_, se_rel) = blocks.mean_se(|x, y| e(x, y).map(|(d, q)| d * d / (q * q + 0.01)));
        // Per block: the mean of F₁ − F₂ and the mean of (F₁ − F₂)².
        let mean_delta = blocks.means(delta);
        let mean_delta2 = blocks.means(|x, y| delta(x, y).map(|d| d * d));
        let nb = f64::from(block * block);
        let count = blocks.count() as f64;
        // κ_c = Σ_b Δ̄_b² / Σ_b (mean_b Δ² / n_b): measured over independent pixels' variance of a block mean.
        let kappa = std::array::from_fn(|c| {
            let measured: f64 = mean_delta.iter().map(|m| m[c] * m[c]).sum();
            let independent: f64 = mean_delta2.iter().map(|m| m[c] / nb).sum();
            if independent > 0.0 { measured / independent } else { 1.0 }
        });
        let block_var: Vec<[f64; 3]> =
            mean_delta2.iter().map(|m| std::array::from_fn(|c| kappa[c] * m[c] / (2.0 * nb) * (1.0 + ratio))).collect();
        let var_f_c: [f64; 3] = std::array::from_fn(|c| mean_delta2.iter().map(|m| m[c]).sum::<f64>() / (2.0 * count));
        let n = f64::from(blocks.across * blocks.down) * nb;
        let se_mean = std::array::from_fn(|c| {
            let foton = mean_delta.iter().map(|m| m[c] * m[c]).sum::<f64>() / (2.0 * count * count);
            (foton + var_ref * var_f_c[c] / var_f / n).sqrt()
        });
        let block_terms = |f: &Image| block_excess_terms(blocks, f, &r, &block_var);
        let se_block_mse = super::mean_and_se(&block_terms(f1)).1;
        Judge {
            r,
            blocks,
            allowance,
            var_f,
            var_ref,
            se_var_f,
            se_mse,
            se_rel,
            rel_noise: rel_f * (1.0 + ratio),
            se_rel_noise: se_rel_f * (1.0 + ratio),
            se_mean,
            block_var,
            kappa,
            se_block_mse,
            delta2: f1
                .data
                .iter()
                .zip(&f2.data)
                .map(|(a, b)| std::array::from_fn(|c| (ch(*a, c) - ch(*b, c)).powi(2)))
                .collect(),
            ratio,
            left_out: None,
        }
    }

    /// A check of the mean over the pixels of `mask` (a region such as a caustic), per channel:
    /// z = (F̄ − R̄)/√(v_F + v_R) with v_F = κ Σ (F₁ − F₂)² / (2 n²) over the region's n pixels
    /// and v_R = v_F σ_R²/σ_F², as for a block (module docs, check 4); bound |z| ≤ 4.
    pub fn region(&self, f: &Image, mask: &[bool], name: &str) -> Vec<Check> {
        let n = mask.iter().filter(|&&m| m).count() as f64;
        (0..3)
            .map(|c| {
                let (mut d, mut v) = (0.0, 0.0);
                for (i, _) in mask.iter().enumerate().filter(|(_, m)| **m) {
                    d += ch(f.data[i], c) - ch(self.r.data[i], c);
                    v += self.delta2[i][c];
                }
                let var = self.kappa[c] * v / (2.0 * n * n) * (1.0 + self.ratio);
                Check {
                    what: format!("{name} mean {} |z|", ["R", "G", "B"][c]),
                    value: (d / n).abs() / var.sqrt(),
                    bound: 4.0,
                }
            })
            .collect()
    }

    /// `f` without the pixels left out.
    fn kept<'a>(&self, f: &'a Image) -> std::borrow::Cow<'a, Image> {
        match &self.left_out {
            Some(out) => std::borrow::Cow::Owned(blanked(f, out)),
            None => std::borrow::Cow::Borrowed(f),
        }
    }

    /// The reference.
    pub fn reference(&self) -> &Image {
        &self.r
    }

    /// The per-channel standard errors of the image mean, as fractions of the reference's mean.
    pub fn relative_se_of_mean(&self) -> [f64; 3] {
        let m = self.r.mean().to_array();
        std::array::from_fn(|c| self.se_mean[c] / f64::from(m[c]))
    }

    /// κ per channel: how much more a block mean varies than independent pixels would make it.
    pub fn kappa(&self) -> [f64; 3] {
        self.kappa
    }

    /// Every check on `f` (one of the two renders the noise came from, or a tampered copy).
    pub fn verdict(&self, f: &Image) -> Verdict {
        let f = &*self.kept(f);
        let mut checks = Vec::new();
        let (mf, mr) = (f.mean().to_array(), self.r.mean().to_array());
        for c in 0..3 {
            let (mf, mr) = (f64::from(mf[c]), f64::from(mr[c]));
            let err = mf / mr - 1.0;
            let tol = 4.0 * self.se_mean[c] / mr;
            let (value, bound) =
                if err < 0.0 { (-err, tol + self.allowance.mean_low) } else { (err, tol + self.allowance.mean_high) };
            checks.push(Check { what: format!("mean {} (rel. error)", ["R", "G", "B"][c]), value, bound });
        }
        let e = |x: u32, y: u32| {
            let (p, q) = (f.get(x, y), self.r.get(x, y));
            std::array::from_fn(|c| (ch(p, c) - ch(q, c), ch(q, c)))
        };
        let (mse, _) = self.blocks.mean_se(|x, y| e(x, y).map(|(d, _)| d * d));
        checks.push(Check {
            what: "excess MSE".into(),
            value: mse - self.var_f - self.var_ref,
            bound: 4.0 * self.se_mse.hypot(self.se_var_f) + self.allowance.mse,
        });
        let (rel, _) = self.blocks.mean_se(|x, y| e(x, y).map(|(d, q)| d * d / (q * q + 0.01)));
        checks.push(Check {
            what: "excess relative MSE".into(),
            value: rel - self.rel_noise,
            bound: 4.0 * self.se_rel.hypot(self.se_rel_noise) + self.allowance.rel_mse,
        });
        let dof = (self.block_var.len() * 3) as f64;
        checks.push(Check {
            what: format!("block {0}x{0} chi2/dof", self.blocks.b),
            value: self.block_z(f).iter().flatten().map(|z| z * z).sum::<f64>() / dof,
            bound: 1.0 + 5.0 * (2.0 / dof).sqrt() + self.allowance.blocks,
        });
        let terms = block_excess_terms(self.blocks, f, &self.r, &self.block_var);
        checks.push(Check {
            what: format!("block {0}x{0} excess MSE", self.blocks.b),
            value: terms.iter().sum::<f64>() / terms.len() as f64,
            bound: 4.0 * self.se_block_mse + self.allowance.block_mse,
        });
        // A NaN fails every comparison.
        Verdict(
            checks
                .into_iter()
                .map(|c| if c.value.is_nan() { Check { value: f64::INFINITY, ..c } } else { c })
                .collect(),
        )
    }

    /// z of each block (row-major) and channel (module docs, check 4); 0 where foton and the
    /// reference agree exactly.
    pub fn block_z(&self, f: &Image) -> Vec<[f64; 3]> {
        let f = &*self.kept(f);
        let d = self.blocks.means(|x, y| {
            let (p, q) = (f.get(x, y), self.r.get(x, y));
            std::array::from_fn(|c| ch(p, c) - ch(q, c))
        });
        d.iter()
            .zip(&self.block_var)
            .map(|(d, v)| std::array::from_fn(|c| if d[c] == 0.0 { 0.0 } else { d[c] / v[c].sqrt() }))
            .collect()
    }
}

/// A mistake injected into a correct image, for the negative controls.
#[derive(Clone, Copy, Debug)]
pub enum Fault {
    /// Left and right swapped.
    Mirrored,
    /// Upside down.
    Flipped,
    /// Every value times this factor (1/π: a missing π; 1.02: a 2 % bias).
    Scaled(f32),
    /// One channel times a factor.
    Channel(usize, f32),
    /// The pixels inside the rectangle `[x0, x1) × [y0, y1)` whose reference exceeds 3× the
    /// reference's median there, times a factor: an error confined to a caustic.
    Caustic { x0: u32, y0: u32, x1: u32, y1: u32, factor: f32 },
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        match *self {
            Fault::Mirrored => write!(f, "mirrored image"),
            Fault::Flipped => write!(f, "image upside down"),
            Fault::Scaled(s) => write!(f, "all values ×{s}"),
            Fault::Channel(c, s) => write!(f, "channel {} ×{s}", ["R", "G", "B"][c]),
            Fault::Caustic { factor, .. } => write!(f, "caustic ×{factor}"),
        }
    }
}

impl Fault {
    /// The pixels a `Caustic` fault changes (none for the other faults).
    pub fn mask(self, r: &Image) -> Vec<bool> {
        let Fault::Caustic { x0, y0, x1, y1, .. } = self else { return vec![false; r.data.len()] };
        let inside = |i: usize| {
            let (x, y) = (i as u32 % r.width, i as u32 / r.width);
            (x0..x1).contains(&x) && (y0..y1).contains(&y)
        };
        let mut v: Vec<f32> = (0..r.data.len()).filter(|&i| inside(i)).map(|i| r.data[i].mean()).collect();
        assert!(!v.is_empty(), "{self}: the rectangle holds no pixel");
        v.sort_by(f32::total_cmp);
        let threshold = 3.0 * v[v.len() / 2];
        (0..r.data.len()).map(|i| inside(i) && r.data[i].mean() > threshold).collect()
    }

    /// `f` with this fault; `r` is the reference (for `Caustic`).
    pub fn inject(self, f: &Image, r: &Image) -> Image {
        let mut out = f.clone();
        match self {
            Fault::Mirrored => out.data.chunks_mut(f.width as usize).for_each(<[Rgb]>::reverse),
            Fault::Flipped => {
                for (row, src) in out.data.chunks_mut(f.width as usize).zip(f.data.chunks(f.width as usize).rev()) {
                    row.copy_from_slice(src);
                }
            }
            Fault::Scaled(s) => out.data.iter_mut().for_each(|p| *p *= s),
            Fault::Channel(c, s) => out.data.iter_mut().for_each(|p| {
                let mut a = p.to_array();
                a[c] *= s;
                *p = Rgb::new(a[0], a[1], a[2]);
            }),
            Fault::Caustic { factor, .. } => {
                for (p, m) in out.data.iter_mut().zip(self.mask(r)) {
                    if m {
                        *p *= factor;
                    }
                }
            }
        }
        out
    }
}

/// The faults every comparison with a reference must reject: a mirrored image, a missing π,
/// ±2 %, and one channel off by ±3 %.
pub const STANDARD_FAULTS: [Fault; 6] = [
    Fault::Mirrored,
    Fault::Scaled(1.0 / std::f32::consts::PI),
    Fault::Scaled(1.02),
    Fault::Scaled(0.98),
    Fault::Channel(0, 1.03),
    Fault::Channel(2, 0.97),
];

impl Judge {
    /// Asserts that `f` passes and that each of `faults` injected into it fails, printing every
    /// verdict.
    pub fn assert_passes_and_rejects(&self, name: &str, f: &Image, faults: &[Fault]) {
        let v = self.verdict(f);
        eprintln!("{name} (κ {:.2?}):\n{v}", self.kappa);
        let mut missed = Vec::new();
        for &fault in faults {
            let vf = self.verdict(&fault.inject(f, &self.r));
            eprintln!("{name} with {fault}: fails {:?}\n{vf}", vf.failed());
            if vf.passed() {
                eprintln!("{vf}");
                missed.push(fault.to_string());
            }
        }
        assert!(v.passed(), "{name} fails {:?}:\n{v}", v.failed());
        assert!(missed.is_empty(), "{name}: the checks do not reject {missed:?}");
    }
}
