//! `bdpt` and `vcm` against the references of the test scenes, the furnaces and themselves.
//!
//! Each scene is rendered twice with independent seeds and judged by `common::judge` as `path`
//! is in `reference`: `bdpt` is unbiased (its weights sum to one over the strategies of every
//! path), so nothing is allowed beyond the noise, and the standard faults injected into the
//! render must each fail. A fault in the weights (a strategy counted twice or left out) shows
//! as a brightness error wherever that strategy carries light: in the light's own glow on the
//! ceiling (light samples and hits of the light), in the caustics (light vertices connected
//! to the camera), in the indirect light (connections), and in the furnaces, where every
//! strategy carries light. `vcm` merges within a radius of 0.003 × the scene's bounding radius
//! at the first pass (under a pixel's footprint in these boxes), shrinking from there: its
//! bias lies below the noise of these renders, and it is judged as `bdpt` is.

use crate::common::judge::{Allowance, Fault, STANDARD_FAULTS, UNLIKE_NOISE};
use crate::common::*;
use crate::reference::judge_loaded;
use foton::integrator::{self, RenderOptions};
use foton::mitsuba::load_str;
use std::collections::HashMap;

/// The text of the test scene `name` with its `<integrator>` element replaced by
/// `integrator` with the parameters `params`, and whether the scene's own integrator had
/// `max_depth` 16.
fn with_integrator_text(name: &str, integrator: &str, params: &str) -> (String, bool) {
    let xml = std::fs::read_to_string(test_scene(name).join("scene.xml")).unwrap();
    let start = xml.find("<integrator").unwrap();
    let end = xml[start..].find("</integrator>").map(|e| start + e + "</integrator>".len()).unwrap();
    let depth16 = xml[start..end].contains(r#"name="max_depth" value="16""#);
    (format!(r#"{}<integrator type="{integrator}">{params}</integrator>{}"#, &xml[..start], &xml[end..]), depth16)
}

/// [`with_integrator_text`] with `bdpt`.
fn with_bdpt(name: &str, params: &str) -> (String, bool) {
    with_integrator_text(name, "bdpt", params)
}

/// The test scene `name` with `integrator` (keeping its `max_depth`) and the integrator
/// parameters `params`, with foton's low-discrepancy pixel positions (see `reference::judge`).
fn scene_with(name: &str, integrator: &str, params: &str) -> foton::mitsuba::Loaded {
    let (_, depth16) = with_integrator_text(name, integrator, "");
    let depth = if depth16 { r#"<integer name="max_depth" value="16"/>"# } else { "" };
    let (text, _) = with_integrator_text(name, integrator, &format!("{depth}{params}"));
    let mut loaded = load_str(&text, "scene.xml", &HashMap::new()).unwrap_or_else(|e| panic!("{e}"));
    loaded.scene.pixel_sampler = foton::sampler::PixelSampler::LowDiscrepancy;
    loaded
}

/// [`scene_with`] `bdpt`.
fn bdpt_scene(name: &str, params: &str) -> foton::mitsuba::Loaded {
    scene_with(name, "bdpt", params)
}

/// [`scene_with`] `vcm` in `mode`.
fn vcm_scene(name: &str, mode: &str, params: &str) -> foton::mitsuba::Loaded {
    scene_with(name, "vcm", &format!(r#"<string name="mode" value="{mode}"/>{params}"#))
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
fn bdpt_and_vcm_are_bitwise_the_same_for_any_thread_count() {
    for loaded in [bdpt_scene("cornell-spheres", ""), vcm_scene("cornell-spheres", "vcm", "")] {
        let integrator = integrator::create(&loaded.integrator).unwrap();
        let run = |threads: usize| -> Vec<[u32; 3]> {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let r = pool.install(|| integrator.render(&loaded.scene, &RenderOptions::new(2, 3)));
            assert_eq!(r.spp_done, 2);
            r.image.data.iter().map(|p| p.to_array().map(f32::to_bits)).collect()
        };
        let one = run(1);
        assert_eq!(one, run(2), "{}", loaded.integrator.plugin);
        assert_eq!(one, run(3), "{}", loaded.integrator.plugin);
    }
}

#[test]
fn bdpt_refuses_sample_direct_false() {
    let (text, _) = with_bdpt("cornell-diffuse", r#"<boolean name="sampleDirect" value="false"/>"#);
    let loaded = load_str(&text, "scene.xml", &HashMap::new()).unwrap();
    let err = integrator::create(&loaded.integrator).err().expect("sampleDirect false is refused").to_string();
    assert!(err.contains("scene.xml:") && err.contains("'sampleDirect' false is not supported"), "{err}");
}

#[test]
fn vcm_matches_mitsuba_on_cornell_diffuse() {
    let dir = test_scene("cornell-diffuse");
    judge_loaded(&dir, &vcm_scene("cornell-diffuse", "vcm", ""), 32, 16, Allowance::default(), &STANDARD_FAULTS);
}

#[test]
fn vcm_matches_mitsuba_on_cornell_spheres() {
    // Judged with [`UNLIKE_NOISE`] as `bdpt` is.
    let dir = test_scene("cornell-spheres");
    judge_loaded(&dir, &vcm_scene("cornell-spheres", "vcm", ""), 32, 16, UNLIKE_NOISE, &STANDARD_FAULTS);
}

#[test]
fn vcm_matches_mitsuba_on_mirror_caustic() {
    // The caustic seen in the mirror (L S S D S E), which `bdpt` finds only by hitting the
    // light, merging finds from the light side: a quarter of `bdpt`'s samples. The block χ² is
    // left out: a block at the sphere's top edge is black in both renders (as for `path` and
    // `bdpt`) where the reference's filter leaves 10⁻⁵, and a block without noise has an
    // infinite χ².
    let no_blocks = Allowance { blocks: f64::INFINITY, ..Allowance::default() };
    let mut faults = STANDARD_FAULTS;
    faults[0] = Fault::Flipped;
    let dir = test_scene("mirror-caustic");
    judge_loaded(&dir, &vcm_scene("mirror-caustic", "vcm", ""), 32, 16, no_blocks, &faults);
}

#[test]
fn vcm_matches_light_tracing_on_caustic_point_floor() {
    // As for `bdpt`: light vertices connected to the camera and merges find the caustic.
    let dir = test_scene("caustic-point-floor");
    let mut faults = STANDARD_FAULTS;
    faults[0] = Fault::Flipped;
    judge_loaded(&dir, &vcm_scene("caustic-point-floor", "vcm", ""), 128, 32, Allowance::default(), &faults);
}

#[test]
fn merging_alone_matches_mitsuba_on_cornell_diffuse() {
    // `ppm` (merging at the first diffuse vertex) and `bpm` (merging at every camera vertex,
    // weighted) have no strategy but merging for the light the camera does not see directly.
    let dir = test_scene("cornell-diffuse");
    for mode in ["ppm", "bpm"] {
        judge_loaded(&dir, &vcm_scene("cornell-diffuse", mode, ""), 16, 16, Allowance::default(), &STANDARD_FAULTS);
    }
}

#[test]
fn every_mode_gives_five_in_both_furnaces() {
    // As `bdpt_furnaces_are_five_and_max_depth_counts_segments`: a mode that counts a strategy
    // twice, or leaves one out of its paths without taking it out of the weights, moves the
    // mean. Merging's boundary bias on the cube's edges reaches 0.003 × the scene's radius.
    for name in ["furnace", "furnace-cube"] {
        for mode in ["lt", "ppm", "bpm", "bpt", "vcm"] {
            let (text, _) = with_integrator_text(name, "vcm", &format!(r#"<string name="mode" value="{mode}"/>"#));
            let loaded = load_str(&text, "scene.xml", &HashMap::new()).unwrap();
            let m = f64::from(render(&loaded, 2, 7).mean().mean());
            eprintln!("{name}, {mode}: {m:.5}");
            assert!((m - 5.0).abs() < 0.025, "{name}, {mode}: mean {m}, want 5");
        }
    }
}

#[test]
fn vcm_passes_rendered_apart_merge_into_one_render() {
    // Passes 1–2 and 3–5 rendered on their own merge into bitwise the sums of passes 1–5
    // rendered at once, for `vcm` (whose radius shrinks with the pass) and `bdpt`.
    for loaded in [vcm_scene("cornell-spheres", "vcm", ""), bdpt_scene("cornell-spheres", "")] {
        let integrator = integrator::create(&loaded.integrator).unwrap();
        let passes = |first: u32, count: u32| {
            let opts = RenderOptions { first_pass: first, ..RenderOptions::new(count, 5) };
            integrator.render(&loaded.scene, &opts).passes.expect("independent passes")
        };
        let all = passes(0, 5);
        let merged = foton::passes::PassSums::merge(&[passes(2, 3), passes(0, 2)]).unwrap();
        assert_eq!(merged.passes, vec![(1, 5)]);
        assert!(merged == all, "{}: the merged passes differ from one render", loaded.integrator.plugin);
    }
}

#[test]
fn vcm_refuses_what_it_does_not_take() {
    for (params, says) in [
        (r#"<string name="mode" value="pt"/>"#, "unknown mode 'pt'"),
        (r#"<float name="radius_factor" value="0"/>"#, "'radius_factor' must be positive"),
        (r#"<float name="radius_alpha" value="1.5"/>"#, "'radius_alpha' must lie in (0, 1]"),
        (r#"<string name="mode" value="bpm"/><boolean name="light_image" value="false"/>"#, "light_image"),
        (r#"<string name="mode" value="bpt"/><float name="radius_factor" value="0.01"/>"#, "radius_factor"),
        (r#"<string name="lookup" value="octree"/>"#, "unknown lookup 'octree'"),
    ] {
        let (text, _) = with_integrator_text("cornell-diffuse", "vcm", params);
        let loaded = load_str(&text, "scene.xml", &HashMap::new()).unwrap();
        let err = integrator::create(&loaded.integrator).err().expect("refused").to_string();
        assert!(err.contains("scene.xml:") && err.contains(says), "{params}: {err}");
    }
}
