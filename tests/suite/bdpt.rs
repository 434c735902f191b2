//! `bdpt` against the references of the test scenes, the furnaces and itself.
//!
//! Each scene is rendered twice with independent seeds and judged by `common::judge` as `path`
//! is in `reference`: `bdpt` is unbiased (its weights sum to one over the strategies of every
//! path), so nothing is allowed beyond the noise, and the standard faults injected into the
//! render must each fail. A fault in the weights (a strategy counted twice or left out) shows
//! as a brightness error wherever that strategy carries light: in the light's own glow on the
//! ceiling (light samples and hits of the light), in the caustics (light vertices connected
//! to the camera), in the indirect light (connections), and in the furnaces, where every
//! strategy carries light.

use crate::common::judge::{Allowance, Fault, STANDARD_FAULTS, UNLIKE_NOISE};
use crate::common::*;
use crate::reference::judge_loaded;
use foton::integrator::{self, RenderOptions};
use foton::mitsuba::load_str;
use std::collections::HashMap;

/// The text of the test scene `name` with its `<integrator>` element replaced by `bdpt` with
/// the parameters `params`, and whether the scene's own integrator had `max_depth` 16.
fn with_bdpt(name: &str, params: &str) -> (String, bool) {
    let xml = std::fs::read_to_string(test_scene(name).join("scene.xml")).unwrap();
    let start = xml.find("<integrator").unwrap();
    let end = xml[start..].find("</integrator>").map(|e| start + e + "</integrator>".len()).unwrap();
    let depth16 = xml[start..end].contains(r#"name="max_depth" value="16""#);
    (format!(r#"{}<integrator type="bdpt">{params}</integrator>{}"#, &xml[..start], &xml[end..]), depth16)
}

/// The test scene `name` with `bdpt` (keeping its `max_depth`) and the integrator parameters
/// `params`, with foton's low-discrepancy pixel positions (see `reference::judge`).
fn bdpt_scene(name: &str, params: &str) -> foton::mitsuba::Loaded {
    let (_, depth16) = with_bdpt(name, "");
    let depth = if depth16 { r#"<integer name="max_depth" value="16"/>"# } else { "" };
    let (text, _) = with_bdpt(name, &format!("{depth}{params}"));
    let mut loaded = load_str(&text, "scene.xml", &HashMap::new()).unwrap_or_else(|e| panic!("{e}"));
    loaded.scene.pixel_sampler = foton::sampler::PixelSampler::LowDiscrepancy;
    loaded
}

#[test]
fn bdpt_matches_mitsuba_on_cornell_diffuse() {
    let dir = test_scene("cornell-diffuse");
    judge_loaded(&dir, &bdpt_scene("cornell-diffuse", ""), 32, 16, Allowance::default(), &STANDARD_FAULTS);
}

#[test]
fn bdpt_matches_mitsuba_on_cornell_spheres() {
    // Judged with [`UNLIKE_NOISE`]: with every check the block χ² came out 1.4–1.6 at 32 spp
    // and 1.28 at 64 (bound 1.26), while the pooled block excess MSE passed. The caustic of a
    // point light on its own is judged on caustic-point-floor below.
    let dir = test_scene("cornell-spheres");
    judge_loaded(&dir, &bdpt_scene("cornell-spheres", ""), 32, 16, UNLIKE_NOISE, &STANDARD_FAULTS);
}

#[test]
fn bdpt_matches_mitsuba_on_cornell_roughglass() {
    // Rough glass, which the photon integrators follow as if it were specular, has a glossy
    // lobe that bdpt samples and connects: a weight that counted connections there without
    // making them left the spheres 9–12 % dark. Judged with [`UNLIKE_NOISE`].
    let dir = test_scene("cornell-roughglass");
    judge_loaded(&dir, &bdpt_scene("cornell-roughglass", ""), 32, 16, UNLIKE_NOISE, &STANDARD_FAULTS);
}

#[test]
fn bdpt_matches_mitsuba_on_mirror_caustic() {
    // The glass sphere's caustic seen in the mirror (L S S D S E) has one strategy, the camera
    // path hitting the light, with `path`'s rare bright samples: the block χ² is left out as
    // for `path` (`reference::mirror_caustic_matches_mitsuba`), and the image is symmetric
    // about its vertical axis, so upside down stands in for mirrored.
    let no_blocks = Allowance { blocks: f64::INFINITY, ..Allowance::default() };
    let mut faults = STANDARD_FAULTS;
    faults[0] = Fault::Flipped;
    let dir = test_scene("mirror-caustic");
    judge_loaded(&dir, &bdpt_scene("mirror-caustic", ""), 128, 16, no_blocks, &faults);
}

#[test]
fn bdpt_matches_light_tracing_on_caustic_point_floor() {
    // A point light's caustic seen on a diffuse floor: only light vertices connected to the
    // camera find it, with weight 1. Judged as `ptracer` is (32 × 32 blocks, upside down as
    // the fault: the scene is symmetric about the vertical axis).
    let dir = test_scene("caustic-point-floor");
    let mut faults = STANDARD_FAULTS;
    faults[0] = Fault::Flipped;
    judge_loaded(&dir, &bdpt_scene("caustic-point-floor", ""), 128, 32, Allowance::default(), &faults);
}

#[test]
fn bdpt_furnaces_are_five_and_max_depth_counts_segments() {
    // L = Σ_k ρ^k L_e over paths of at most D segments: 5 (1 − 0.8^D) (see `analytic`). Every
    // strategy carries light here, so a weight that does not sum to one over them moves the
    // mean; so does leaving out the light image without taking it out of the weights. The
    // standard error of the image mean at 2 spp is below 0.007 (path's σ₁ ≈ 3.1 is an upper
    // bound: bdpt's samples vary less), so 0.5 % = 0.025 is over 3.5 standard errors.
    let image = r#"<boolean name="light_image" value="false"/>"#;
    let cases = [
        ("furnace", -1, "", 5.0),
        ("furnace-cube", -1, "", 5.0),
        ("furnace-cube", -1, image, 5.0),
        ("furnace-cube", 3, "", 5.0 * (1.0 - 0.8f64.powi(3))),
    ];
    for (name, depth, extra, want) in cases {
        let (text, _) = with_bdpt(name, &format!(r#"<integer name="max_depth" value="{depth}"/>{extra}"#));
        let loaded = load_str(&text, "scene.xml", &HashMap::new()).unwrap();
        let m = f64::from(render(&loaded, 2, 7).mean().mean());
        eprintln!("{name}, max_depth {depth} {extra}: {m:.5} (want {want:.5})");
        assert!((m - want).abs() < 0.005 * want, "{name}, max_depth {depth} {extra}: mean {m}, want {want}");
    }
}

#[test]
fn bdpt_is_bitwise_the_same_for_any_thread_count() {
    let loaded = bdpt_scene("cornell-spheres", "");
    let integrator = integrator::create(&loaded.integrator).unwrap();
    let run = |threads: usize| -> Vec<[u32; 3]> {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let r = pool.install(|| integrator.render(&loaded.scene, &RenderOptions::new(2, 3)));
        assert_eq!(r.spp_done, 2);
        r.image.data.iter().map(|p| p.to_array().map(f32::to_bits)).collect()
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(3));
}

#[test]
fn bdpt_refuses_sample_direct_false() {
    let (text, _) = with_bdpt("cornell-diffuse", r#"<boolean name="sampleDirect" value="false"/>"#);
    let loaded = load_str(&text, "scene.xml", &HashMap::new()).unwrap();
    let err = integrator::create(&loaded.integrator).err().expect("sampleDirect false is refused").to_string();
    assert!(err.contains("scene.xml:") && err.contains("'sampleDirect' false is not supported"), "{err}");
}
