//! Progressive photon mapping, `sppm` (per-pixel radii) and `pmpasses` (independent passes with
//! a global radius): the error against the references falls with passes as the theory says,
//! both reach the furnaces' analytic value, the images do not depend on the thread count, the
//! work items' size or the lookup structure, and `pmpasses`' parts merge into bitwise the image
//! of one run.
//!
//! ## How fast the error may fall
//! After P passes with shrinking factor α, the radius has r² ∝ P^(α−1) (per pixel in `sppm`,
//! r_P² = r_1² P^(α−1) in `pmpasses`) and the variance falls as P^(−α) (Knaus & Zwicker 2011, §4). The bias of a density estimate over a disk of
//! radius r is O(r²) where the irradiance is smooth, but O(r) within r of a discontinuity (a
//! caustic's or a shadow's edge), where a share ∝ r of the pixels lies: there the mean squared
//! bias is ∝ r³ ∝ P^(−1.5 (1 − α)). So the excess MSE (over the reference's own noise) falls at
//! least as fast as P^(−β) with β = min(α, 1.5 (1 − α)) = 0.45 for α = 0.7; four times the passes
//! leave at most 4^(−0.45) = 0.536 of it. The check: D(4P) ≤ 4^(−β) D(P) + 3 standard errors,
//! with D = mean (F − R)² − σ_R² over two renders (seeds 1 and 2) and its standard error from
//! the two renders' differences in 16 × 16 block means (the renders at P and 4P passes share
//! their first P passes, which only makes the difference less noisy).
//! With α = 1 the radius stays put and the bias with it: on caustic-point-floor, whose error at
//! these pass counts is mostly bias, that render must fail the same check.

use crate::common::*;
use foton::image::Image;
use foton::integrator::{self, RenderOptions, Resume};
use foton::mitsuba::{Loaded, load_str};
use foton::props::Value;
use std::collections::HashMap;

/// The slowest rate the theory allows for α = 0.7: MSE ∝ P^(−0.45).
const BETA: f64 = 0.45;

/// `name`'s scene with `sppm` as its integrator, keeping its `max_depth`, plus `params`.
fn sppm_scene(name: &str, params: &[(&str, Value)]) -> Loaded {
    progressive_scene("sppm", name, params)
}

/// `name`'s scene with the integrator `integrator`, keeping its `max_depth`, plus `params`.
fn progressive_scene(integrator: &str, name: &str, params: &[(&str, Value)]) -> Loaded {
    let loaded = load(&test_scene(name).join("scene.xml"), &[]);
    let keep: &[&str] = if loaded.integrator.has("max_depth") { &["max_depth"] } else { &[] };
    let mut loaded = with_integrator(loaded, integrator, keep);
    for (k, v) in params {
        loaded.integrator.set(k, v.clone(), loaded.integrator.loc.clone());
    }
    loaded
}

/// The mean of (F − R)² over pixels and channels in each 16 × 16 block.
fn block_squared_errors(f: &Image, r: &Image) -> Vec<f64> {
    let b = 16;
    let mut blocks = Vec::new();
    for by in (0..f.height).step_by(b) {
        for bx in (0..f.width).step_by(b) {
            let (mut sum, mut n) = (0.0, 0.0);
            for y in by..(by + b as u32).min(f.height) {
                for x in bx..(bx + b as u32).min(f.width) {
                    let (p, q) = (f.get(x, y), r.get(x, y));
                    for (a, c) in [(p.r, q.r), (p.g, q.g), (p.b, q.b)] {
                        sum += (f64::from(a) - f64::from(c)).powi(2);
                        n += 1.0;
                    }
                }
            }
            blocks.push(sum / n);
        }
    }
    blocks
}

/// D = mean (F − R)² − σ_R² over two renders with seeds 1 and 2 at `passes` passes, and its
/// standard error from the differences of the two renders' 16 × 16 block means (which hold
/// noise only: both renders have the same expected error in every block, however unevenly
/// the error is spread over the image).
fn excess_mse_of(loaded: &Loaded, passes: u32, r: &Image, sigma_r2: f64) -> (f64, f64) {
    let a = block_squared_errors(&render(loaded, passes, 1), r);
    let b = block_squared_errors(&render(loaded, passes, 2), r);
    let mean = a.iter().chain(&b).sum::<f64>() / (2 * a.len()) as f64;
    // Var(mean of a and b) = Var(a − b)/4 per block, over n blocks.
    let diff: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x - y).collect();
    let (_, se_diff) = mean_and_se(&diff);
    (mean - sigma_r2, se_diff / 2.0)
}

/// Whether the excess MSE of `loaded` at 4 × `passes` passes is within the theory's share of
/// the one at `passes` (module docs), printing both; returns (passed, D(4P)).
fn falls_as_theory_says(name: &str, dir: &std::path::Path, loaded: &Loaded, passes: u32) -> (bool, f64) {
    let r = reference(dir);
    let sigma_r2 = ref_rmse_between_halves(dir).powi(2) / 4.0;
    let (d1, se1) = excess_mse_of(loaded, passes, &r, sigma_r2);
    let (d2, se2) = excess_mse_of(loaded, 4 * passes, &r, sigma_r2);
    let share = 4f64.powf(-BETA);
    let bound = share * d1 + 3.0 * (se2 * se2 + share * share * se1 * se1).sqrt();
    eprintln!(
        "{name}: D({passes}) = {d1:.3e} ± {se1:.1e}, D({}) = {d2:.3e} ± {se2:.1e} (ratio {:.3}); bound {bound:.3e}",
        4 * passes,
        d2 / d1
    );
    (d2 <= bound, d2)
}

/// The error of `integrator` falls as the theory says from 4 to 16 passes and reaches `rmse`
/// (the excess RMSE, √D, at 16 passes, stated with the value measured when the bound was set).
fn assert_converges_with(integrator: &str, name: &str, rmse: f64) {
    let what = format!("{integrator} on {name}");
    let (falls, d) = falls_as_theory_says(&what, &test_scene(name), &progressive_scene(integrator, name, &[]), 4);
    assert!(falls, "{what}: the error falls more slowly than the theory allows");
    assert!(d.max(0.0).sqrt() <= rmse, "{what}: excess RMSE {:.4} at 16 passes, above {rmse}", d.max(0.0).sqrt());
}

/// [`assert_converges_with`] for `sppm`.
fn assert_converges(name: &str, rmse: f64) {
    assert_converges_with("sppm", name, rmse);
}

/// Measured: D 8.9e-3 → 8.5e-4 (ratio 0.10), excess RMSE 0.029 at 16 passes.
#[test]
fn sppm_converges_on_cornell_diffuse() {
    assert_converges("cornell-diffuse", 0.04);
}

/// Measured: D 1.29e-2 → 1.83e-3 (ratio 0.14), excess RMSE 0.043 at 16 passes.
#[test]
fn sppm_converges_on_cornell_spheres() {
    assert_converges("cornell-spheres", 0.06);
}

/// Measured: D 5.1e-2 → 1.4e-2 (ratio 0.27), excess RMSE 0.117 at 16 passes.
#[test]
fn sppm_converges_on_mirror_caustic() {
    assert_converges("mirror-caustic", 0.15);
}

/// Measured: D 2.13 → 0.99 (ratio 0.46), excess RMSE 0.99 at 16 passes; with α = 1, D 2.66 →
/// 2.22 (ratio 0.84) against a bound of 1.56.
#[test]
fn sppm_converges_on_caustic_point_floor_and_not_without_shrinking() {
    assert_converges("caustic-point-floor", 1.3);
    let fixed = sppm_scene("caustic-point-floor", &[("alpha", Value::Float(1.0))]);
    let (falls, _) =
        falls_as_theory_says("caustic-point-floor with α = 1", &test_scene("caustic-point-floor"), &fixed, 4);
    assert!(!falls, "with a radius that never shrinks the error still falls as fast");
}

/// The furnace sphere and cube (L = 5 everywhere) at 64 × 64 pixels and 50 000 photons per
/// pass: the mean after 32 passes within 0.5 % of 5. Its standard error is about 0.2 % (the
/// cube's light samples near its edges are rare and bright); the radii's bias, which darkens
/// the cube's edges, is below 0.4 % by then (measured: sphere 4.995, cube 4.981).
#[test]
fn sppm_reaches_five_in_both_furnaces() {
    assert_furnaces_reach_five("sppm");
}

/// As [`sppm_reaches_five_in_both_furnaces`], for `pmpasses`.
#[test]
fn pmpasses_reaches_five_in_both_furnaces() {
    assert_furnaces_reach_five("pmpasses");
}

/// The furnaces at 64 × 64 with 50 000 photons per pass: within 0.5 % of 5 after 32 passes.
fn assert_furnaces_reach_five(integrator: &str) {
    for name in ["furnace", "furnace-cube"] {
        let xml = std::fs::read_to_string(test_scene(name).join("scene.xml")).unwrap();
        let xml = xml
            .replace(r#"name="width" value="256""#, r#"name="width" value="64""#)
            .replace(r#"name="height" value="256""#, r#"name="height" value="64""#);
        let mut loaded = load_str(&xml, "scene.xml", &HashMap::new()).unwrap_or_else(|e| panic!("{e}"));
        loaded = with_integrator(loaded, integrator, &[]);
        loaded.integrator.set("photon_count", Value::Integer(50_000), loaded.integrator.loc.clone());
        let mean = render(&loaded, 32, 1).mean().mean();
        eprintln!("{integrator} in {name}: {mean:.4}");
        assert!(
            (f64::from(mean) / 5.0 - 1.0).abs() <= 0.005,
            "{integrator} in {name}: {mean} after 32 passes, not 5 ± 0.5 %"
        );
    }
}

/// Bitwise the same image for 1 and 2 threads and for work items of 1000 photons instead of
/// 4096; the kd-tree gives the same image up to the order of its sums.
#[test]
fn sppm_is_the_same_for_any_thread_count_granularity_and_lookup() {
    let scene = |extra: Option<(&str, Value)>| {
        let mut params = vec![("photon_count", Value::Integer(40_000))];
        params.extend(extra);
        sppm_scene("mirror-caustic", &params)
    };
    let render_with = |threads: usize, loaded: &Loaded| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let sppm = integrator::create(&loaded.integrator).unwrap();
        let scene = &loaded.scene;
        pool.install(|| sppm.render(scene, &RenderOptions::new(3, 1)).image)
    };
    let loaded = scene(None);
    let one = render_with(1, &loaded);
    assert!(one.mean().mean() > 0.0);
    assert!(one == render_with(2, &loaded), "1 and 2 threads differ");
    let fine = scene(Some(("granularity", Value::Integer(1000))));
    assert!(one == render_with(2, &fine), "work items of 1000 photons change the image");
    let tree = scene(Some(("lookup", Value::String("kdtree".into()))));
    let tree = render_with(2, &tree);
    let worst = one
        .data
        .iter()
        .zip(&tree.data)
        .map(|(a, b)| {
            [a.r - b.r, a.g - b.g, a.b - b.b].iter().fold(0.0f32, |m, d| m.max(d.abs())) / (a.max_component() + 1e-3)
        })
        .fold(0.0, f32::max);
    assert!(worst < 1e-4, "the kd-tree's image differs by {worst} (relative)");
}

/// Mitsuba 0.6's names and foton's: each is read, bad values are errors naming the parameter.
#[test]
fn sppm_reads_its_parameters_and_refuses_bad_ones() {
    let scene = |params: &str| {
        format!(
            r#"<scene version="0.6.0"><integrator type="sppm">{params}</integrator>
               <shape type="sphere"><bsdf type="diffuse"/></shape>
               <emitter type="point"><point name="position" x="0" y="3" z="0"/></emitter></scene>"#
        )
    };
    let create = |params: &str| -> Result<(), String> {
        let loaded = load_str(&scene(params), "sppm.xml", &HashMap::new()).map_err(|e| e.to_string())?;
        integrator::create(&loaded.integrator).map(|_| ()).map_err(|e| e.to_string())
    };
    create(
        r#"<integer name="photonCount" value="1000"/><float name="initialRadius" value="0.1"/>
           <float name="alpha" value="0.5"/><integer name="granularity" value="512"/><integer name="maxDepth" value="8"/>
           <integer name="rrDepth" value="3"/><integer name="maxPasses" value="4"/>"#,
    )
    .expect("Mitsuba 0.6's names");
    create(r#"<integer name="photon_count" value="1000"/><integer name="max_passes" value="-1"/><string name="lookup" value="kdtree"/>"#)
        .expect("snake_case names");
    // (A 0.6 file's camelCase names are read as snake_case, which the errors then name.)
    for (bad, name) in [
        (r#"<float name="alpha" value="0"/>"#, "alpha"),
        (r#"<float name="alpha" value="1.5"/>"#, "alpha"),
        (r#"<integer name="photonCount" value="0"/>"#, "photon_count"),
        (r#"<float name="initialRadius" value="-1"/>"#, "initial_radius"),
        (r#"<integer name="granularity" value="-2"/>"#, "granularity"),
        (r#"<integer name="maxPasses" value="0"/>"#, "max_passes"),
        (r#"<string name="lookup" value="octree"/>"#, "lookup"),
        (r#"<integer name="photonCount" value="10"/><integer name="photon_count" value="10"/>"#, "photon_count"),
        (r#"<float name="radius" value="1"/>"#, "radius"),
    ] {
        let e = create(bad).expect_err(bad);
        assert!(e.contains(name), "{bad}: {e}");
    }
}

/// `max_passes` bounds the passes below `--spp`, and a cancelled render keeps its whole passes.
#[test]
fn sppm_stops_at_max_passes_and_when_cancelled() {
    let loaded =
        sppm_scene("mirror-caustic", &[("photon_count", Value::Integer(20_000)), ("max_passes", Value::Integer(2))]);
    let sppm = integrator::create(&loaded.integrator).unwrap();
    let done = sppm.render(&loaded.scene, &RenderOptions::new(5, 1));
    assert_eq!(done.spp_done, 2);
    let opts = RenderOptions::new(5, 1);
    opts.cancel.store(true, std::sync::atomic::Ordering::Relaxed);
    let none = sppm.render(&loaded.scene, &opts);
    assert_eq!(none.spp_done, 0);
    assert!(none.image.data.iter().all(|p| *p == foton::math::Rgb::ZERO));
}

/// Measured: D 8.9e-3 → 8.4e-4 (ratio 0.095), excess RMSE 0.029 at 16 passes.
#[test]
fn pmpasses_converges_on_cornell_diffuse() {
    assert_converges_with("pmpasses", "cornell-diffuse", 0.04);
}

/// Measured: D 1.29e-2 → 1.83e-3 (ratio 0.14), excess RMSE 0.043 at 16 passes.
#[test]
fn pmpasses_converges_on_cornell_spheres() {
    assert_converges_with("pmpasses", "cornell-spheres", 0.06);
}

/// Measured: D 5.1e-2 → 1.39e-2 (ratio 0.27), excess RMSE 0.118 at 16 passes.
#[test]
fn pmpasses_converges_on_mirror_caustic() {
    assert_converges_with("pmpasses", "mirror-caustic", 0.15);
}

/// Measured: D 2.34 → 1.24 (ratio 0.53, against a bound of 0.59 with the noise), excess RMSE
/// 1.11 at 16 passes: the global radius shrinks more slowly than the caustic's pixels' own
/// radii do in `sppm`.
#[test]
fn pmpasses_converges_on_caustic_point_floor() {
    assert_converges_with("pmpasses", "caustic-point-floor", 1.4);
}

/// Parts of a `pmpasses` render, passes 1–2 and 3–5 (and 3–5 as 3 and 4–5), merge into bitwise
/// the sums and image of one run of passes 1–5, in any order; the EXR keeps the sums exactly;
/// parts that overlap or come from another seed or other settings are refused.
#[test]
fn pmpasses_parts_merge_into_the_image_of_one_run() {
    use foton::passes::PassSums;
    let loaded = progressive_scene("pmpasses", "mirror-caustic", &[("photon_count", Value::Integer(30_000))]);
    let pm = integrator::create(&loaded.integrator).unwrap();
    let run = |first: u32, count: u32, seed: u64| {
        let opts = RenderOptions { first_pass: first - 1, ..RenderOptions::new(count, seed) };
        let result = pm.render(&loaded.scene, &opts);
        assert_eq!(result.spp_done, count);
        let sums = result.passes.expect("pmpasses returns its sums");
        assert!(result.image == sums.image());
        sums
    };
    let whole = run(1, 5, 1);
    assert_eq!(whole.passes, vec![(1, 5)]);
    assert!(whole.image().mean().mean() > 0.0);
    let (a, b, b1, b2) = (run(1, 2, 1), run(3, 3, 1), run(3, 1, 1), run(4, 2, 1));
    for parts in [vec![a.clone(), b.clone()], vec![b.clone(), a.clone()], vec![b2.clone(), a.clone(), b1.clone()]] {
        let merged = PassSums::merge(&parts).unwrap();
        assert!(merged == whole, "merged passes {} differ from one run", merged.passes_text());
    }
    // Through EXR files.
    let dir = std::env::temp_dir().join(format!("foton-passes-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (fa, fb) = (dir.join("a.exr"), dir.join("b.exr"));
    a.write_exr(&fa).unwrap();
    b.write_exr(&fb).unwrap();
    let read = PassSums::read_exr(&fa).unwrap();
    assert!(read == a, "the EXR does not keep the sums");
    let merged = PassSums::merge(&[read, PassSums::read_exr(&fb).unwrap()]).unwrap();
    assert!(merged == whole);
    assert!(foton::image::Image::read(&fa).unwrap() == a.image(), "viewers see the parts' image");
    // What does not merge.
    let overlap = PassSums::merge(&[a.clone(), run(2, 2, 1)]).unwrap_err().to_string();
    assert!(overlap.contains("overlap"), "{overlap}");
    let seed = PassSums::merge(&[a.clone(), run(3, 1, 2)]).unwrap_err().to_string();
    assert!(seed.contains("seed"), "{seed}");
    let other = progressive_scene("pmpasses", "mirror-caustic", &[("photon_count", Value::Integer(20_000))]);
    let other = integrator::create(&other.integrator).unwrap();
    let c = other.render(&loaded.scene, &RenderOptions { first_pass: 2, ..RenderOptions::new(1, 1) }).passes.unwrap();
    let settings = PassSums::merge(&[a, c]).unwrap_err().to_string();
    assert!(settings.contains("settings"), "{settings}");
    let plain = dir.join("plain.exr");
    foton::image::Image { width: 2, height: 2, data: vec![foton::math::Rgb::ONE; 4] }
        .write(&plain, foton::image::ComponentFormat::Float32)
        .unwrap();
    let e = PassSums::read_exr(&plain).unwrap_err().to_string();
    assert!(e.contains("no passes"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

/// A `pmpasses` render stopped after its second pass (as Ctrl-C stops it: the flag set while it
/// runs) keeps those two passes, and resumed to 5 passes gives bitwise the sums of a run that
/// never stopped; a resumed render of other settings renders nothing.
#[test]
fn pmpasses_resumed_equals_a_run_that_never_stopped() {
    use foton::integrator::PassHook;
    use std::sync::Arc;
    use std::sync::atomic::Ordering;
    let loaded = progressive_scene("pmpasses", "mirror-caustic", &[("photon_count", Value::Integer(30_000))]);
    let pm = integrator::create(&loaded.integrator).unwrap();
    let whole = pm.render(&loaded.scene, &RenderOptions::new(5, 3)).passes.unwrap();
    let mut opts = RenderOptions::new(5, 3);
    let cancel = opts.cancel.clone();
    opts.on_pass = Some(PassHook(Arc::new(move |snapshot: &foton::integrator::Snapshot<'_>| {
        if snapshot.passes == 2 {
            cancel.store(true, Ordering::Relaxed);
        }
    })));
    let stopped = pm.render(&loaded.scene, &opts);
    assert_eq!(stopped.spp_done, 2);
    let stopped = stopped.passes.unwrap();
    assert_eq!(stopped.passes, vec![(1, 2)]);
    let resumed = pm.render(
        &loaded.scene,
        &RenderOptions { resume: Some(Resume::Passes(stopped.clone())), ..RenderOptions::new(5, 3) },
    );
    assert_eq!(resumed.spp_done, 3);
    assert!(resumed.passes.unwrap() == whole, "the resumed render differs from the whole one");
    let other = progressive_scene("pmpasses", "mirror-caustic", &[("photon_count", Value::Integer(20_000))]);
    let other = integrator::create(&other.integrator).unwrap();
    let refused = other
        .render(&loaded.scene, &RenderOptions { resume: Some(Resume::Passes(stopped)), ..RenderOptions::new(5, 3) });
    assert_eq!(refused.spp_done, 0);
    assert!(refused.log.iter().any(|l| l.contains("other") || l.contains("rendered with")), "{:?}", refused.log);
}

/// An `sppm` render stopped after its second pass, written to an EXR and read back (its state
/// bitwise), and resumed to 5 passes gives bitwise the statistics and image of a run that
/// never stopped; a resumed render of other settings renders nothing.
#[test]
fn sppm_resumed_from_its_exr_equals_a_run_that_never_stopped() {
    use foton::integrator::{PassHook, SppmState};
    use std::sync::Arc;
    use std::sync::atomic::Ordering;
    let loaded = progressive_scene("sppm", "mirror-caustic", &[("photon_count", Value::Integer(30_000))]);
    let sppm = integrator::create(&loaded.integrator).unwrap();
    let whole = sppm.render(&loaded.scene, &RenderOptions::new(5, 3));
    let mut opts = RenderOptions::new(5, 3);
    let cancel = opts.cancel.clone();
    opts.on_pass = Some(PassHook(Arc::new(move |snapshot: &foton::integrator::Snapshot<'_>| {
        if snapshot.passes == 2 {
            cancel.store(true, Ordering::Relaxed);
        }
    })));
    let stopped = sppm.render(&loaded.scene, &opts);
    assert_eq!(stopped.spp_done, 2);
    let state = stopped.sppm.unwrap();
    assert_eq!(state.passes, 2);
    let dir = std::env::temp_dir().join(format!("foton-sppm-resume-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("stopped.exr");
    state.write_exr(&stopped.image, &file).unwrap();
    let read = SppmState::read_exr(&file).unwrap();
    assert!(read == state, "the state read back differs from the state written");
    let resumed =
        sppm.render(&loaded.scene, &RenderOptions { resume: Some(Resume::Sppm(read)), ..RenderOptions::new(5, 3) });
    assert_eq!(resumed.spp_done, 3);
    assert!(resumed.sppm == whole.sppm, "the resumed statistics differ from the whole run's");
    let bits = |i: &Image| i.data.iter().flat_map(|p| p.to_array().map(f32::to_bits)).collect::<Vec<_>>();
    assert!(bits(&resumed.image) == bits(&whole.image), "the resumed image differs from the whole run's");
    let other = progressive_scene("sppm", "mirror-caustic", &[("photon_count", Value::Integer(20_000))]);
    let other = integrator::create(&other.integrator).unwrap();
    let refused =
        other.render(&loaded.scene, &RenderOptions { resume: Some(Resume::Sppm(state)), ..RenderOptions::new(5, 3) });
    assert_eq!(refused.spp_done, 0);
    assert!(refused.log.iter().any(|l| l.contains("made with")), "{:?}", refused.log);
    let e = SppmState::read_exr(&dir.join("missing.exr")).unwrap_err().to_string();
    assert!(e.contains("missing.exr"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

/// The image a render hands its pass hook after pass k is bitwise the image of a render of k
/// passes (the scene's positions do not depend on the number of passes), for `path`,
/// `ptracer`, `sppm` and `pmpasses`.
#[test]
fn each_pass_hands_over_the_image_of_a_shorter_render() {
    use foton::integrator::PassHook;
    use std::sync::{Arc, Mutex};
    let bits = |i: &Image| i.data.iter().flat_map(|p| p.to_array().map(f32::to_bits)).collect::<Vec<_>>();
    for name in ["path", "ptracer", "sppm", "pmpasses"] {
        let photons = [("photon_count", Value::Integer(20_000))];
        let loaded =
            progressive_scene(name, "mirror-caustic", if matches!(name, "sppm" | "pmpasses") { &photons } else { &[] });
        let it = integrator::create(&loaded.integrator).unwrap();
        // (passes, the image's bits) of each snapshot.
        type Seen = Vec<(u32, Vec<u32>)>;
        let seen: Arc<Mutex<Seen>> = Arc::default();
        let mut opts = RenderOptions::new(3, 5);
        let keep = seen.clone();
        opts.on_pass = Some(PassHook(Arc::new(move |s: &foton::integrator::Snapshot<'_>| {
            keep.lock().unwrap().push((s.passes, bits(&(s.image)())));
        })));
        let last = it.render(&loaded.scene, &opts);
        let seen = seen.lock().unwrap();
        assert_eq!(seen.iter().map(|s| s.0).collect::<Vec<_>>(), [1, 2, 3], "{name}");
        assert!(seen[2].1 == bits(&last.image), "{name}: the last snapshot is not the image");
        let two = it.render(&loaded.scene, &RenderOptions::new(2, 5));
        assert!(seen[1].1 == bits(&two.image), "{name}: the snapshot after pass 2 is not a 2-pass image");
    }
}

/// The noise estimated from the spread of one render's 8 passes against the noise measured
/// from two renders with different seeds, √(mean (F₁ − F₂)² / 2), on cornell-diffuse. With
/// `independent` pixel positions the passes are independent and the two agree (each is a
/// mean of 2 · 10⁵ values, so their own sampling errors are about 1 %; the bias that changes
/// from pass to pass with the radius adds to the spread: allowed −10 % and +15 %). With
/// `ldsampler` positions the passes' positions are stratified together, the mean is better than
/// independent passes would make it, and the estimate is an upper bound. `--target-error` stops
/// a render at the first pass whose estimate reaches it.
#[test]
fn pmpasses_estimates_its_noise_and_stops_at_a_target() {
    use foton::sampler::PixelSampler;
    let mut loaded = progressive_scene("pmpasses", "cornell-diffuse", &[("photon_count", Value::Integer(50_000))]);
    let pm = integrator::create(&loaded.integrator).unwrap();
    for (sampler, low, high) in
        [(PixelSampler::Independent, 0.9, 1.15), (PixelSampler::LowDiscrepancy, 1.0, f64::INFINITY)]
    {
        loaded.scene.pixel_sampler = sampler;
        let a = pm.render(&loaded.scene, &RenderOptions::new(8, 1)).passes.unwrap();
        let b = pm.render(&loaded.scene, &RenderOptions::new(8, 2)).passes.unwrap();
        let (fa, fb) = (a.image(), b.image());
        let n = (3 * fa.data.len()) as f64;
        let actual = (fa
            .data
            .iter()
            .zip(&fb.data)
            .map(|(p, q)| f64::from((p.r - q.r).powi(2) + (p.g - q.g).powi(2) + (p.b - q.b).powi(2)))
            .sum::<f64>()
            / n
            / 2.0)
            .sqrt();
        let estimate = a.noise().unwrap();
        eprintln!("{sampler:?}: estimated {estimate:.4}, measured {actual:.4}");
        assert!(
            estimate >= low * actual && estimate <= high * actual,
            "{sampler:?}: estimated {estimate}, measured {actual}"
        );
    }
    loaded.scene.pixel_sampler = PixelSampler::Independent;
    let six = pm.render(&loaded.scene, &RenderOptions::new(6, 1)).passes.unwrap().noise().unwrap();
    let opts = RenderOptions { target_error: Some(six), ..RenderOptions::new(100, 1) };
    let r = pm.render(&loaded.scene, &opts);
    assert!(r.spp_done <= 6 && r.passes.as_ref().unwrap().noise().unwrap() <= six, "{} passes", r.spp_done);
    assert!(r.log.iter().any(|l| l.contains("reached the target error")), "{:?}", r.log);
}
