//! Scenes whose answer is known by hand.
//!
//! The furnace: a closed diffuse enclosure of albedo ρ = 0.8 emitting L_e = 1 everywhere has
//! L = L_e Σ_k ρ^k = L_e / (1 − ρ) = 5 at every point and in every direction. A path of at most D
//! segments sums the first D terms: L_D = 5 (1 − 0.8^D), which pins how `max_depth` is counted.
//!
//! Tolerances: one sample of the furnace has a standard deviation of about 3.1 (from the
//! reference's rmse_between_halves 0.196 at 1024 spp: σ₁ = 0.196/2 · √1024). The image mean
//! over 65 536 pixels at s spp then has a standard error of 3.1/√(65 536 s) — 0.003 at 16 spp,
//! 0.06 % of 5 — so a 1 % bound is loose and a 0.24 % bias (Mitsuba's on spheres)
//! is still resolved by the tighter 5σ check below.

use crate::common::*;
use foton::mitsuba::load_str;
use std::collections::HashMap;

fn furnace_mean(name: &str, max_depth: i64, spp: u32) -> f64 {
    furnace_mean_with(name, max_depth, spp, "")
}

/// The furnace with `max_depth` and extra integrator properties `extra`.
fn furnace_mean_with(name: &str, max_depth: i64, spp: u32, extra: &str) -> f64 {
    let xml = std::fs::read_to_string(test_scene(name).join("scene.xml")).unwrap();
    let xml =
        xml.replace(r#"name="max_depth" value="-1"/>"#, &format!(r#"name="max_depth" value="{max_depth}"/>{extra}"#));
    let loaded = load_str(&xml, "scene.xml", &HashMap::new()).unwrap();
    f64::from(render(&loaded, spp, 7).mean().mean())
}

fn standard_error(spp: u32) -> f64 {
    3.1 / (65_536.0 * f64::from(spp)).sqrt()
}

fn assert_furnace_is_five(name: &str) {
    let m = furnace_mean(name, -1, 16);
    eprintln!("{name}: {m:.5}");
    assert!((m - 5.0).abs() < 0.01 * 5.0, "mean {m}");
    assert!((m - 5.0).abs() < 5.0 * standard_error(16), "mean {m} is more than 5 standard errors from 5");
}

#[test]
fn furnace_sphere_is_five() {
    assert_furnace_is_five("furnace");
}

#[test]
fn furnace_cube_is_five() {
    assert_furnace_is_five("furnace-cube");
}

#[test]
fn max_depth_counts_segments_like_mitsuba() {
    // D = 1: only the emission seen directly; D = 2: plus direct light; D = 3: one more bounce.
    for (d, spp) in [(1, 1), (2, 4), (3, 4)] {
        let expect = 5.0 * (1.0 - 0.8f64.powi(d as i32));
        let m = furnace_mean("furnace-cube", d, spp);
        eprintln!("max_depth {d}: {m:.5} (expected {expect:.5})");
        // Shorter paths have less variance than the full furnace: the full σ is an upper bound.
        assert!((m - expect).abs() < 5.0 * standard_error(spp).max(1e-6), "max_depth {d}: mean {m}, expected {expect}");
    }
    let m = furnace_mean("furnace-cube", 0, 1);
    assert_eq!(m, 0.0, "max_depth 0 renders nothing");
}

#[test]
fn hide_emitters_removes_only_the_directly_seen_emission() {
    // A Mitsuba 0.6 file: the emission seen directly is left out, the walls still reflect.
    // Every camera ray sees the emitter (L_e = 1); hiding it leaves 5 − 1 = 4.
    let hide = r#"<boolean name="hide_emitters" value="true"/>"#;
    let xml = std::fs::read_to_string(test_scene("furnace-cube").join("scene.xml")).unwrap();
    let xml = xml
        .replace(r#"version="3.0.0""#, r#"version="0.6.0""#)
        .replace(r#"value="-1"/>"#, &format!(r#"value="-1"/>{hide}"#));
    let m = f64::from(render(&load_str(&xml, "scene.xml", &HashMap::new()).unwrap(), 16, 7).mean().mean());
    eprintln!("hide_emitters (0.6): {m:.5}");
    assert!((m - 4.0).abs() < 5.0 * standard_error(16), "mean {m}, expected 4");
    // A Mitsuba 3 file: camera rays pass through emitting surfaces, and every wall of the
    // cube emits, so every camera ray leaves the cube: black.
    let m = furnace_mean_with("furnace-cube", -1, 1, hide);
    assert_eq!(m, 0.0, "hide_emitters (3.x)");
}
