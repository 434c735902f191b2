//! foton `path` against Mitsuba 3 references rendered by its path tracer.
//!
//! Each scene is rendered twice with independent seeds and judged by `common::judge` (the
//! derivation of every bound is there): per-channel means, excess MSE and relative MSE over the
//! two noise levels, and a χ² and a pooled excess MSE over 16 × 16 block means, where the noise
//! falls 16-fold and a bias does not. `path` is unbiased, so nothing is allowed beyond the noise.
//!
//! The same renders are then judged with faults injected (`judge::STANDARD_FAULTS`: a mirrored
//! image, a missing π, ±2 %, one channel ±3 %), and each must fail. The sample counts are chosen
//! so that each scene passes every check and each fault fails one; where a scene needs more
//! than 32 spp, its test says why.

use crate::common::judge::{Allowance, Fault, Judge, STANDARD_FAULTS, UNLIKE_NOISE};
use crate::common::*;
use std::path::Path;

/// Renders `file` twice at `spp`, asserts that the first render passes and that `faults`
/// injected into it do not; returns the judge, for faults in the scene itself.
fn judge(dir: &Path, file: &str, defines: &[(&str, &str)], spp: u32, allowance: Allowance, faults: &[Fault]) -> Judge {
    let mut loaded = load(&dir.join(file), defines);
    // foton's `ldsampler` positions, as the shipped scenes have, also for the public scenes
    // (whose files say `independent`): the block χ² estimates each block's variance from the
    // renders themselves, and at these sample counts independent positions leave that
    // estimate too noisy where a light's edge half covers pixels (bitterli-cornell-box at
    // 32 spp: 2.2 against a bound of 1.26). Every sampler is judged on cornell-diffuse below.
    loaded.scene.pixel_sampler = foton::sampler::PixelSampler::LowDiscrepancy;
    judge_loaded(dir, &loaded, spp, 16, allowance, faults).0
}

/// [`judge`] of a loaded scene, with blocks of `block` × `block` pixels; returns the judge and
/// the first render.
pub(crate) fn judge_loaded(
    dir: &Path,
    loaded: &foton::mitsuba::Loaded,
    spp: u32,
    block: u32,
    allowance: Allowance,
    faults: &[Fault],
) -> (Judge, foton::image::Image) {
    let f1 = render(loaded, spp, 1);
    let f2 = render(loaded, spp, 2);
    let judge = Judge::new(&f1, &f2, reference(dir), ref_rmse_between_halves(dir), block, allowance);
    let name = format!("{} with {} at {spp} spp", dir.display(), loaded.integrator.plugin);
    judge.assert_passes_and_rejects(&name, &f1, faults);
    (judge, f1)
}

/// Asserts that the mean of `f` over the pixels of `mask` matches the reference
/// ([`Judge::region`]) and that the same pixels 3 % brighter do not.
fn assert_region_matches(judge: &Judge, f: &foton::image::Image, mask: &[bool], name: &str) {
    let checks = judge.region(f, mask, name);
    let brighter = f.data.iter().zip(mask).map(|(p, &m)| if m { *p * 1.03 } else { *p }).collect();
    let faulty = judge.region(&foton::image::Image { data: brighter, ..f.clone() }, mask, name);
    for (c, x) in checks.iter().zip(&faulty) {
        eprintln!("{}: {:.3} (bound {}); with the {name} ×1.03: {:.3}", c.what, c.value, c.bound, x.value);
    }
    assert!(checks.iter().all(|c| c.passed()), "the {name} differs: {checks:?}");
    assert!(faulty.iter().any(|c| !c.passed()), "the {name} 3 % too bright passes: {faulty:?}");
}

/// Each of `faults` (a name, and the text of `dir`'s scene.xml, `xml`, with the fault) loaded
/// from a directory beside copies of the scene's PNG textures.
fn load_faulty<'a>(dir: &Path, xml: &str, faults: Vec<(&'a str, String)>) -> Vec<(&'a str, foton::mitsuba::Loaded)> {
    let name = dir.file_name().unwrap().to_string_lossy();
    let tmp = std::env::temp_dir().join(format!("foton-faults-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "png") {
            std::fs::copy(&path, tmp.join(path.file_name().unwrap())).unwrap();
        }
    }
    faults
        .into_iter()
        .map(|(fault, text)| {
            assert_ne!(text, xml, "{fault}");
            let file = tmp.join(format!("{}.xml", fault.replace(|c: char| !c.is_ascii_alphanumeric(), "-")));
            std::fs::write(&file, &text).unwrap();
            (fault, load(&file, &[]))
        })
        .collect()
}

/// Asserts that each scene with a fault in its plugins, rendered at `spp`, fails `judge`.
fn assert_faulty_scenes_fail(judge: &Judge, spp: u32, faulty: Vec<(&str, foton::mitsuba::Loaded)>) {
    for (fault, loaded) in faulty {
        let v = judge.verdict(&render(&loaded, spp, 1));
        eprintln!("with {fault}: fails {:?}", v.failed());
        assert!(!v.passed(), "the scene with {fault} passes");
    }
}

#[test]
fn cornell_diffuse_matches_mitsuba() {
    judge(&test_scene("cornell-diffuse"), "scene.xml", &[], 32, Allowance::default(), &STANDARD_FAULTS);
}

#[test]
fn every_sampler_matches_mitsuba_on_cornell_diffuse() {
    // The samplers move only the positions within pixels, each uniform on its own: every one
    // must give the reference's image (the scene's own, `ldsampler`, is judged above). Here
    // the means and the excess MSE judge it: the block checks model the reference's noise in
    // a block as proportional to foton's there, which holds for like samplers only, and
    // stratified positions remove the noise at the light's edge that the reference (Mitsuba's
    // `independent`) keeps.
    let dir = test_scene("cornell-diffuse");
    let xml = std::fs::read_to_string(dir.join("scene.xml")).unwrap();
    let allowance = Allowance { blocks: f64::INFINITY, block_mse: f64::INFINITY, ..Allowance::default() };
    for sampler in ["independent", "stratified", "sobol", "halton"] {
        let text = xml.replace(r#"<sampler type="ldsampler">"#, &format!(r#"<sampler type="{sampler}">"#));
        assert_ne!(text, xml);
        let loaded = foton::mitsuba::load_str(&text, "scene.xml", &Default::default()).unwrap();
        let (f1, f2) = (render(&loaded, 32, 1), render(&loaded, 32, 2));
        let judge = Judge::new(&f1, &f2, reference(&dir), ref_rmse_between_halves(&dir), 16, allowance);
        judge.assert_passes_and_rejects(&format!("cornell-diffuse with {sampler}"), &f1, &STANDARD_FAULTS);
    }
}

#[test]
fn cornell_spheres_matches_mitsuba() {
    // At 32 spp the caustic's rare bright samples leave the block χ² at 1.29 (bound 1.26): its
    // blocks' variance, estimated from their own pixels, misses samples that are yet to come.
    // At 256 spp it is 1.06 and 0.95 for seeds 1 and 3.
    judge(&test_scene("cornell-spheres"), "scene.xml", &[], 256, Allowance::default(), &STANDARD_FAULTS);
}

/// The caustic in front of the glass sphere of cornell-spheres: the pixels of this rectangle
/// brighter than 3× its median (168 pixels).
const CORNELL_SPHERES_CAUSTIC: Fault = Fault::Caustic { x0: 150, y0: 205, x1: 215, y1: 250, factor: 1.03 };

#[test]
fn the_caustic_of_cornell_spheres_matches_mitsuba() {
    // The caustic's mean per channel within 4 standard errors, and the same caustic 3 % too
    // bright rejected. Path-traced caustics are noisy: at 256 spp the fault is only 2.7 σ away
    // (measured), so this check needs 1024 spp (≈ 5 σ).
    let dir = test_scene("cornell-spheres");
    let loaded = load(&dir.join("scene.xml"), &[]);
    let (f1, f2) = (render(&loaded, 1024, 1), render(&loaded, 1024, 2));
    let judge = Judge::new(&f1, &f2, reference(&dir), ref_rmse_between_halves(&dir), 16, Allowance::default());
    assert_region_matches(&judge, &f1, &CORNELL_SPHERES_CAUSTIC.mask(judge.reference()), "caustic");
}

#[test]
fn ptracer_matches_light_tracing_on_caustic_point_floor() {
    // The reference is Mitsuba 3's ptracer (max_depth 16, rr_depth 5, as the scene's
    // integrator): the camera sees only the floor, so light tracing is exact here, caustic
    // included. Most of what the camera sees lies in the sphere's shadow, lit only through the
    // glass: the pixels' noise is heavy-tailed, and κ measured on 16 × 16 blocks comes out
    // 0.79 (below 1, which independent paths splatted by a box filter cannot give: an
    // estimate thrown by a few bright pixels); on 32 × 32 blocks 1.12. The scene is symmetric
    // about the image's vertical axis: upside down is the fault, not mirrored. Besides, the
    // caustic (pixels over 3× the reference's median) must match by its mean per channel, and
    // fail 3 % too bright.
    let dir = test_scene("caustic-point-floor");
    let loaded = with_integrator(load(&dir.join("scene.xml"), &[]), "ptracer", &["max_depth", "rr_depth"]);
    let mut faults = STANDARD_FAULTS;
    faults[0] = Fault::Flipped;
    let spp = 256;
    let (judge, f1) = judge_loaded(&dir, &loaded, spp, 32, Allowance::default(), &faults);
    let r = judge.reference();
    let mut values: Vec<f32> = r.data.iter().map(|p| p.mean()).collect();
    values.sort_by(f32::total_cmp);
    let threshold = 3.0 * values[values.len() / 2];
    let mask: Vec<bool> = r.data.iter().map(|p| p.mean() > threshold).collect();
    assert_region_matches(&judge, &f1, &mask, "caustic");
}

#[test]
fn ptracer_matches_mitsuba_on_cornell_diffuse() {
    // Light tracing where a path tracer is at home: every surface diffuse, the light seen
    // directly. The light's pixels are judged apart: every light path adds one splat to them
    // (the emitter seen from the camera), so their sum hardly varies while each pixel's value
    // does, and with them in, κ comes out 0.66–0.81 where the paths make the other pixels
    // independent (κ = 1 with a box filter), which would make the block χ² fail without a
    // fault. Their mean must match and fail 3 % too bright.
    let dir = test_scene("cornell-diffuse");
    let loaded = with_integrator(load(&dir.join("scene.xml"), &[]), "ptracer", &["max_depth"]);
    let spp = 64;
    let light = emitters_seen(&loaded.scene);
    let (f1, f2) = (render(&loaded, spp, 1), render(&loaded, spp, 2));
    let h = ref_rmse_between_halves(&dir);
    let judge = Judge::leaving_out(&f1, &f2, reference(&dir), h, 16, Allowance::default(), &light);
    judge.assert_passes_and_rejects("cornell-diffuse with ptracer, without the light", &f1, &STANDARD_FAULTS);
    let all = Judge::new(&f1, &f2, reference(&dir), h, 16, Allowance::default());
    assert_region_matches(&all, &f1, &light, "light");
}

#[test]
fn ptracer_sees_rough_glass_on_cornell_roughglass() {
    // Rough glass seen directly: light tracing connects the light's paths to the camera where
    // they pass the glass (which stores no photons); without that the spheres were 35 % dark.
    // The image without the light's pixels must pass the checks that hold between unlike
    // estimators (`judge::UNLIKE_NOISE`: the light tracer is least noisy where the
    // reference's path tracer is most, under the spheres); at 64 spp its mean's bound is
    // 2.5 %, too wide for the ±2 % faults, so the spheres' own pixels are judged by their
    // mean, which must match and fail 25 % too dark (10 % is only 3 standard errors away at
    // this count; the missing connections made them 35 % dark).
    let dir = test_scene("cornell-roughglass");
    let loaded = with_integrator(load(&dir.join("scene.xml"), &[]), "ptracer", &["max_depth"]);
    let light = emitters_seen(&loaded.scene);
    let (f1, f2) = (render(&loaded, 64, 1), render(&loaded, 64, 2));
    let h = ref_rmse_between_halves(&dir);
    let judge = Judge::leaving_out(&f1, &f2, reference(&dir), h, 16, UNLIKE_NOISE, &light);
    let v = judge.verdict(&f1);
    assert!(v.passed(), "cornell-roughglass with ptracer fails {:?}", v.failed());
    let glass = shapes_seen(&loaded.scene, |scene, si| scene.bsdf(si).kind() == "roughdielectric");
    let all = Judge::new(&f1, &f2, reference(&dir), h, 16, UNLIKE_NOISE);
    let checks = all.region(&f1, &glass, "rough glass");
    let darker = f1.data.iter().zip(&glass).map(|(p, &m)| if m { *p * 0.75 } else { *p }).collect();
    let faulty = all.region(&foton::image::Image { data: darker, ..f1.clone() }, &glass, "rough glass");
    for (c, x) in checks.iter().zip(&faulty) {
        eprintln!("{}: {:.3} (bound {}); 25 % darker: {:.3}", c.what, c.value, c.bound, x.value);
    }
    assert!(checks.iter().all(|c| c.passed()), "the rough glass differs: {checks:?}");
    assert!(faulty.iter().any(|c| !c.passed()), "the rough glass 25 % too dark passes: {faulty:?}");
}

#[test]
fn cornell_roughglass_matches_mitsuba() {
    // Two rough glass spheres (GGX α 0.3 and Beckmann α 0.05): reflection and refraction by
    // both, and the light they refract onto the floor.
    let dir = test_scene("cornell-roughglass");
    let spp = 32;
    let judge = judge(&dir, "scene.xml", &[], spp, Allowance::default(), &STANDARD_FAULTS);
    // Faults in the BSDF itself: the frosted sphere twice as rough, and both with int_ior 1.4.
    let xml = std::fs::read_to_string(dir.join("scene.xml")).unwrap();
    let faults = vec![
        ("α 0.6 for 0.3", xml.replace(r#"name="alpha" value="0.3""#, r#"name="alpha" value="0.6""#)),
        ("int_ior 1.4", xml.replace(r#"name="int_ior" value="1.5""#, r#"name="int_ior" value="1.4""#)),
    ];
    assert_faulty_scenes_fail(&judge, spp, load_faulty(&dir, &xml, faults));
}

#[test]
fn cornell_bumpy_matches_mitsuba() {
    // A bump-mapped floor and sphere and a normal-mapped rough plastic sphere.
    let dir = test_scene("cornell-bumpy");
    let spp = 32;
    let judge = judge(&dir, "scene.xml", &[], spp, Allowance::default(), &STANDARD_FAULTS);
    let xml = std::fs::read_to_string(dir.join("scene.xml")).unwrap();
    let normal_map = xml.find(r#"<texture type="bitmap" name="normalmap">"#).unwrap();
    let end = normal_map + xml[normal_map..].find("</texture>").unwrap() + "</texture>".len();
    let faults = vec![
        ("the sphere's bumps twice as high", xml.replace(r#"value="0.05""#, r#"value="0.1""#)),
        (
            "a flat normal map",
            format!(r#"{}<rgb name="normalmap" value="0.5, 0.5, 1"/>{}"#, &xml[..normal_map], &xml[end..]),
        ),
    ];
    assert_faulty_scenes_fail(&judge, spp, load_faulty(&dir, &xml, faults));
}

#[test]
fn anisotropic_metal_matches_mitsuba() {
    // Anisotropic rough conductors whose α_u lies along ∂p/∂u: the sphere's longitude, the
    // floor's x axis. α_u turned by 90° (α_u and α_v swapped on both) must fail.
    let dir = test_scene("anisotropic-metal");
    let spp = 256;
    let judge = judge(&dir, "scene.xml", &[], spp, Allowance::default(), &STANDARD_FAULTS);
    let xml = std::fs::read_to_string(dir.join("scene.xml")).unwrap();
    let swapped = xml
        .replace(r#"name="alpha_u""#, r#"name="alpha_w""#)
        .replace(r#"name="alpha_v""#, r#"name="alpha_u""#)
        .replace(r#"name="alpha_w""#, r#"name="alpha_v""#);
    let faults = vec![("α_u and α_v swapped", swapped)];
    assert_faulty_scenes_fail(&judge, spp, load_faulty(&dir, &xml, faults));
}

#[test]
fn cornell_glossy_matches_mitsuba() {
    // A rough gold floor and two rough plastic boxes (GGX and Beckmann, one `nonlinear`).
    judge(&test_scene("cornell-glossy"), "scene.xml", &[], 32, Allowance::default(), &STANDARD_FAULTS);
}

#[test]
fn mirror_caustic_matches_mitsuba() {
    // Here the floor is lit also by the light's image in the mirror and by the glass sphere's
    // caustic, which a path tracer finds only by rare BSDF samples that hit the small light.
    // Those rare samples make block means far from Gaussian: some blocks still lie 13 % below
    // the reference at 2048 spp, by an amount that changes with the seed (the block χ² is 14
    // and 6 at 256 spp for two seeds). The block χ² cannot tell noise from a fault here and is
    // left out; the means, the MSE checks and the pooled block excess MSE stand. At 32 spp the mean's bound was 4.5 %; at
    // 256 spp it is 1.5 %, below the ±2 % faults. The scene is symmetric about the image's
    // vertical axis, so a mirrored image is a right one: the upside-down image stands in.
    let no_blocks = Allowance { blocks: f64::INFINITY, ..Allowance::default() };
    let mut faults = STANDARD_FAULTS;
    faults[0] = Fault::Flipped;
    judge(&test_scene("mirror-caustic"), "scene.xml", &[], 256, no_blocks, &faults);
}

#[test]
fn bitterli_cornell_box_matches_mitsuba() {
    let Some(dir) = shared_scene("bitterli-cornell-box") else { return };
    // A tent filter: each sample reaches four pixels, and κ ≈ 2.5 accounts for it.
    judge(&dir, "scene_v3.xml", &[("resx", "256"), ("resy", "256")], 32, Allowance::default(), &STANDARD_FAULTS);
}

#[test]
fn bitterli_cornell_box_in_mitsuba_0_6_is_the_same_scene() {
    // The 0.6 file (strictNormals, sobol, ldrfilm, 1024²) holds the scene judged above: the
    // same BSDFs, lights and meshes, and a path integrator that loads.
    let Some(dir) = shared_scene("bitterli-cornell-box") else { return };
    let v3 = load(&dir.join("scene_v3.xml"), &[]);
    let v0 = load(&dir.join("scene_v0.6.xml"), &[]);
    let bsdfs = |l: &foton::mitsuba::Loaded| l.scene.bsdfs.iter().map(|b| b.describe()).collect::<Vec<_>>();
    let lights =
        |l: &foton::mitsuba::Loaded| l.scene.lights.iter().map(|b| b.describe(&l.scene.shapes)).collect::<Vec<_>>();
    assert_eq!(bsdfs(&v0), bsdfs(&v3));
    assert_eq!(lights(&v0), lights(&v3));
    assert_eq!(v0.scene.shapes.len(), v3.scene.shapes.len());
    let integrator = foton::integrator::create(&v0.integrator);
    assert!(integrator.is_ok(), "{:?}", integrator.err());
}

#[test]
fn mitsuba_cbox_matches_mitsuba() {
    let Some(dir) = shared_scene("mitsuba-cbox") else { return };
    // A Gaussian filter: κ ≈ 2.8.
    judge(&dir, "cbox.xml", &[], 32, Allowance::default(), &STANDARD_FAULTS);
}

#[test]
fn bitterli_veach_mis_matches_mitsuba() {
    let Some(dir) = shared_scene("bitterli-veach-mis") else { return };
    // Four rough conductors (Beckmann, α 0.01 to 0.25) lit by spheres of very different size
    // and radiance: each glossy highlight is found by light sampling or BSDF sampling, combined
    // by MIS. The scene's default integrator is one foton does not have: `path`, as in the
    // reference. A tent filter: κ ≈ 3.4. The highlights of the smallest sphere, and the light
    // they throw on the walls, come from rare samples, so a block that caught none of them reads
    // low by a few per cent against a spread that the light samples over the spheres' cones keep
    // small: the block χ² is 4.7 at 32 spp, 1.8 at 256 and 0.88 at 512.
    let defines = [("integrator", "path"), ("resx", "320"), ("resy", "180")];
    let spp = 512;
    let judge = judge(&dir, "scene.xml", &defines, spp, Allowance::default(), &STANDARD_FAULTS);
    // Faults in the BSDF itself: GGX for Beckmann, and every roughness 30 % higher.
    let xml = std::fs::read_to_string(dir.join("scene.xml")).unwrap();
    let rougher = ["0.01", "0.05", "0.1", "0.25"].iter().fold(xml.clone(), |x, a| {
        let b = format!("{}", a.parse::<f32>().unwrap() * 1.3);
        x.replace(&format!("name=\"alpha\" value=\"{a}\""), &format!("name=\"alpha\" value=\"{b}\""))
    });
    assert_ne!(rougher, xml);
    let d: std::collections::HashMap<String, String> =
        defines.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
    let faulty = [("GGX", xml.replace("beckmann", "ggx")), ("α × 1.3", rougher)]
        .into_iter()
        .map(|(fault, text)| (fault, foton::mitsuba::load_str(&text, "scene.xml", &d).unwrap()))
        .collect();
    assert_faulty_scenes_fail(&judge, spp, faulty);
}

#[test]
fn mitsuba_matpreview_matches_mitsuba() {
    let Some(dir) = shared_scene("mitsuba-matpreview") else { return };
    // A plastic object on a checkerboard under an environment map, meshes from a .serialized
    // file. A Gaussian filter: κ ≈ 2.8.
    let defines = [("width", "342"), ("height", "256")];
    let spp = 32;
    let judge = judge(&dir, "matpreview.xml", &defines, spp, Allowance::default(), &STANDARD_FAULTS);
    // Faults in the scene's plugins: the checkerboard's colours swapped, the plastic's
    // int_ior 1.7 for 1.9, and the environment turned by 10° more about its axis.
    let xml = std::fs::read_to_string(dir.join("matpreview.xml")).unwrap();
    let tmp = std::env::temp_dir().join(format!("foton-matpreview-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    for f in ["envmap.exr", "matpreview.serialized"] {
        let _ = std::fs::remove_file(tmp.join(f));
        std::os::unix::fs::symlink(dir.join(f), tmp.join(f)).unwrap();
    }
    let faults = [
        (
            "checkerboard colours swapped",
            xml.replace(r#"name="color0" value="0.4""#, r#"name="color0" value="0.2""#)
                .replace(r#"name="color1" value="0.2""#, r#"name="color1" value="0.4""#),
        ),
        ("int_ior 1.7", xml.replace(r#"name="int_ior" value="1.9""#, r#"name="int_ior" value="1.7""#)),
        ("environment turned 10°", xml.replace(r#"<rotate y="1" angle="-180" />"#, r#"<rotate y="1" angle="-170" />"#)),
    ];
    // Each is loaded before the next overwrites the file (the meshes and the map are read then).
    let faulty = faults
        .into_iter()
        .map(|(fault, text)| {
            assert_ne!(text, xml, "{fault}");
            std::fs::write(tmp.join("matpreview.xml"), &text).unwrap();
            (fault, load(&tmp.join("matpreview.xml"), &defines))
        })
        .collect();
    assert_faulty_scenes_fail(&judge, spp, faulty);
}
