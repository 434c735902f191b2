//! foton `path` against Mitsuba 3 references rendered by its path tracer.
//!
//! ## The bound, derived from the two noise levels
//! Let F be foton's image at s spp and R the reference. Per value (pixel and channel),
//! F = T + e_F and R = T + e_R + b, with T the truth, independent zero-mean noises e_F, e_R and a
//! systematic difference b (a bug). Then
//!     E[MSE(F, R)] = σ_F² + σ_R² + mean(b²).
//! - σ_R²: the reference's `rmse_between_halves` h compares two independent halves, each with
//!   twice the full image's variance, so h² = 4 σ_R² and σ_R² = h²/4.
//! - σ_F²: render F twice with independent seeds; MSE(F₁, F₂) = 2 σ_F².
//!
//! With no bug, MSE(F₁, R) / (σ_F² + σ_R²) is 1 up to the fluctuation of an average over
//! 65 536 × 3 values (a few per cent, more where fireflies dominate). The test asserts a ratio
//! below 1.3, so a systematic error of about half the noise (b² ≥ 0.3 (σ_F² + σ_R²)) fails it;
//! a wrong light unit, a flipped image or a missing π are orders of magnitude beyond.
//! The relative MSE (Rousselle et al.: (F − R)² / (R² + 0.01)) is bounded the same way: foton's
//! part is mean((F₁ − F₂)² / (R² + 0.01)) / 2 — the same denominator R, not F₂, whose own
//! fireflies would shrink it — and the reference's part is scaled from foton's by the ratio of
//! the plain variances σ_R²/σ_F², which assumes the reference's noise is spread over the image
//! like foton's (the same estimator).
//! The image means must also agree: |mean F / mean R − 1| ≤ 4 standard errors of the two means
//! (pixels are independent: se² = σ²/N_pixels for each image).

mod common;
use common::*;
use foton::image::Image;
use std::path::Path;

struct Stats {
    mse_ratio: f64,
    rel_ratio: f64,
    mean_err: f64,
    mean_tol: f64,
}

fn check(dir: &Path, file: &str, defines: &[(&str, &str)], spp: u32) -> Stats {
    check_tampered(dir, file, defines, spp, |i| i)
}

/// As [`check`], with foton's first image passed through `tamper` (for the negative controls).
fn check_tampered(dir: &Path, file: &str, defines: &[(&str, &str)], spp: u32, tamper: fn(Image) -> Image) -> Stats {
    let loaded = load(&dir.join(file), defines);
    let f1 = tamper(render(&loaded, spp, 1));
    let f2 = render(&loaded, spp, 2);
    let r = reference(dir);
    let h = ref_rmse_between_halves(dir);
    let var_ref = h * h / 4.0;
    let between = cmp(&f1, &f2);
    let var_f = between.rmse * between.rmse / 2.0;
    let vs_ref = cmp(&f1, &r);
    let mse_ratio = vs_ref.rmse * vs_ref.rmse / (var_f + var_ref);
    let rel_expected = rel_mse_against(&f1, &f2, &r) / 2.0 * (1.0 + var_ref / var_f);
    let rel_ratio = vs_ref.rel_mse / rel_expected;
    let mean = |i: &Image| f64::from(i.mean().mean());
    let n = f64::from(r.width * r.height);
    let mean_tol = 4.0 * ((var_f + var_ref) / n).sqrt() / mean(&r);
    let mean_err = mean(&f1) / mean(&r) - 1.0;
    eprintln!(
        "{}: rmse {:.4} (foton noise {:.4}, ref noise {:.4}), MSE ratio {mse_ratio:.3}, relMSE {:.5} ratio {rel_ratio:.3}, \
         mean error {:+.4}% (tolerance {:.4}%)",
        dir.display(),
        vs_ref.rmse,
        var_f.sqrt(),
        var_ref.sqrt(),
        vs_ref.rel_mse,
        100.0 * mean_err,
        100.0 * mean_tol
    );
    Stats { mse_ratio, rel_ratio, mean_err, mean_tol }
}

fn assert_matches(s: &Stats) {
    assert!(s.mse_ratio < 1.3, "MSE is {:.3}× what the two noise levels explain", s.mse_ratio);
    assert!(s.rel_ratio < 1.3, "relative MSE is {:.3}× what the two noise levels explain", s.rel_ratio);
    assert!(
        s.mean_err.abs() < s.mean_tol,
        "mean differs by {:.4}% (tolerance {:.4}%)",
        100.0 * s.mean_err,
        100.0 * s.mean_tol
    );
}

#[test]
fn cornell_diffuse_matches_mitsuba() {
    assert_matches(&check(&test_scene("cornell-diffuse"), "scene.xml", &[], 32));
}

#[test]
fn cornell_spheres_matches_mitsuba() {
    assert_matches(&check(&test_scene("cornell-spheres"), "scene.xml", &[], 32));
}

#[test]
fn mirror_caustic_matches_mitsuba() {
    assert_matches(&check(&test_scene("mirror-caustic"), "scene.xml", &[], 32));
}

#[test]
fn bitterli_cornell_box_matches_mitsuba() {
    let Some(dir) = shared_scene("bitterli-cornell-box") else { return };
    assert_matches(&check(&dir, "scene_v3.xml", &[("resx", "256"), ("resy", "256")], 16));
}

#[test]
fn mitsuba_cbox_matches_mitsuba() {
    let Some(dir) = shared_scene("mitsuba-cbox") else { return };
    assert_matches(&check(&dir, "cbox.xml", &[], 16));
}

fn passes(s: &Stats) -> bool {
    s.mse_ratio < 1.3 && s.rel_ratio < 1.3 && s.mean_err.abs() < s.mean_tol
}

/// Negative controls: the bound must reject the mistakes it exists to catch.
#[test]
fn bound_rejects_a_mirrored_image_a_missing_pi_and_a_small_bias() {
    let dir = test_scene("cornell-diffuse");
    let mirrored = check_tampered(&dir, "scene.xml", &[], 8, |mut i| {
        for row in i.data.chunks_mut(i.width as usize) {
            row.reverse();
        }
        i
    });
    assert!(!passes(&mirrored), "a mirrored image passed");
    let over_pi = check_tampered(&dir, "scene.xml", &[], 8, |mut i| {
        i.data.iter_mut().for_each(|p| *p *= 1.0 / std::f32::consts::PI);
        i
    });
    assert!(!passes(&over_pi), "an image missing a factor of π passed");
    let biased = check_tampered(&dir, "scene.xml", &[], 8, |mut i| {
        i.data.iter_mut().for_each(|p| *p *= 1.02);
        i
    });
    assert!(!passes(&biased), "an image 2 % too bright passed");
}
