//! The photon mapper: emission, tracing, the radiance estimate, and whole renders against
//! analytic answers and Mitsuba 3 references.
//!
//! ## Bounds against path-traced references
//! A photon map is biased (its estimates blur), so the noise-only bound of `reference.rs`
//! does not apply. Per value, E[MSE(F, R)] = σ_F² + σ_R² + b² (b: the bias). σ_R² = h²/4 from
//! the reference's `rmse_between_halves` h, σ_F² = MSE(F₁, F₂)/2 from two seeds, so
//! b² ≈ MSE(F₁, R) − σ_F² − σ_R². The tests judge the renders with `common::judge` and a
//! stated bias allowance ([`PM_BIAS`]), and check that the bias shrinks when the photon count
//! grows (consistency).

use crate::common::judge::{Allowance, Fault, Judge};
use crate::common::*;
use foton::image::Image;
use foton::integrator::{self, RenderOptions};
use foton::math::{Rgb, Vec2, Vec3};
use foton::mitsuba::{Loaded, load_str};
use foton::photon::trace::light_distribution;
use foton::photon::{IrradianceCache, Kernel, Lookup, Neighbours, Photon, PhotonMap, TraceSettings, TracedMap, trace};
use foton::props::{Props, Value};
use foton::sampler::Sampler;
use std::collections::HashMap;

/// Renders with `photonmapper` and the given parameters.
fn render_pm(loaded: &Loaded, params: &[(&str, Value)], spp: u32, seed: u64) -> Image {
    let mut props = Props::new("integrator", "photonmapper", loaded.integrator.loc.clone());
    for (k, v) in params {
        props.set(k, v.clone(), loaded.integrator.loc.clone());
    }
    let integrator = integrator::create(&props).unwrap_or_else(|e| panic!("{e}"));
    integrator.render(&loaded.scene, &RenderOptions::new(spp, seed)).image
}

fn scene_with(body: &str) -> Loaded {
    let xml = format!(
        r#"<scene version="3.0.0">
    <sensor type="perspective"> <float name="fov" value="40"/> <film type="hdrfilm"> <integer name="width" value="8"/>
        <integer name="height" value="8"/> </film> </sensor>
{body}
</scene>"#
    );
    load_str(&xml, "scene.xml", &HashMap::new()).unwrap_or_else(|e| panic!("{e}"))
}

const LIGHTS: &str = r#"
    <shape type="rectangle"> <bsdf type="diffuse"/>
        <transform name="to_world"> <scale x="2" y="0.5" z="1"/> <translate z="3"/> </transform>
        <emitter type="area"> <rgb name="radiance" value="2, 3, 4"/> </emitter> </shape>
    <emitter type="point"> <point name="position" x="0" y="1" z="0"/> <rgb name="intensity" value="5, 1, 1"/> </emitter>
    <emitter type="spot"> <rgb name="intensity" value="7"/> <float name="cutoff_angle" value="30"/>
        <float name="beam_width" value="10"/> </emitter>
    <emitter type="constant"> <rgb name="radiance" value="0.1, 0.2, 0.3"/> </emitter>
    <emitter type="directional"> <vector name="direction" x="1" y="-2" z="0.5"/> <rgb name="irradiance" value="0.5, 2, 1"/> </emitter>
    <shape type="sphere"> <float name="radius" value="0.5"/> </shape>
"#;

/// Σ Φ over N emitted photons of the lights in `body`, per channel, with the standard errors.
fn emitted_flux(loaded: &Loaded, n: u64) -> ([f64; 3], [f64; 3], Vec<Rgb>) {
    let scene = &loaded.scene;
    let dist = light_distribution(scene).expect("lights");
    let sphere = scene.bounds().bounding_sphere();
    let (mut sum, mut sum2) = ([0.0f64; 3], [0.0f64; 3]);
    let mut each = Vec::new();
    for i in 0..n {
        let mut s = Sampler::new(9, 0, i);
        let (li, u_sel) = dist.sample_reuse(s.next_1d());
        let (u_pos, u_dir) = (s.next_2d(), s.next_2d());
        let phi = scene.lights[li]
            .sample_emission(&scene.shapes, sphere, u_sel, u_pos, u_dir)
            .map_or(Rgb::ZERO, |e| e.weight * (1.0 / (dist.pmf(li) * n as f32)));
        for (c, v) in phi.to_array().into_iter().enumerate() {
            sum[c] += f64::from(v);
            sum2[c] += f64::from(v) * f64::from(v);
        }
        each.push(phi);
    }
    // se of a sum of n iid terms: √(n Var) = √(Σx² − (Σx)²/n).
    let se = [0, 1, 2].map(|c| (sum2[c] - sum[c] * sum[c] / n as f64).max(0.0).sqrt());
    (sum, se, each)
}

fn total_power(loaded: &Loaded) -> Rgb {
    let scene = &loaded.scene;
    let r = scene.bounds().bounding_sphere().1;
    scene.lights.iter().fold(Rgb::ZERO, |a, l| a + l.power(&scene.shapes, r))
}

/// Asserts that 200 000 photons of `loaded` carry its lights' power, per channel, within 4
/// standard errors.
fn assert_photons_carry_the_power(loaded: &Loaded) {
    let (sum, se, _) = emitted_flux(loaded, 200_000);
    let power = total_power(loaded).to_array();
    for c in 0..3 {
        let p = f64::from(power[c]);
        eprintln!("channel {c}: Σ Φ = {:.4} ± {:.4}, power {p:.4}", sum[c], se[c]);
        assert!((sum[c] - p).abs() <= 4.0 * se[c] + 1e-4 * p, "channel {c}: {} vs {p}", sum[c]);
    }
}

#[test]
fn emitted_flux_sums_to_the_light_power() {
    assert_photons_carry_the_power(&scene_with(LIGHTS));
}

#[test]
fn each_light_gives_the_densities_it_emits_with() {
    // `pdf_emission` at a photon's start and direction is the (p_x, p_ω) of its sample, for
    // every kind of light (bidirectional weights rest on the two agreeing), and 0 in a
    // direction the light does not emit into.
    let loaded = scene_with(LIGHTS);
    let scene = &loaded.scene;
    let sphere = scene.bounds().bounding_sphere();
    let close = |a: f32, b: f32| (a - b).abs() <= 1e-4 * a.abs().max(b.abs());
    for (l, light) in scene.lights.iter().enumerate() {
        for i in 0..200 {
            let mut s = Sampler::new(4, l as u64, i);
            let (u_sel, u_pos, u_dir) = (s.next_1d(), s.next_2d(), s.next_2d());
            let Some(e) = light.sample_emission(&scene.shapes, sphere, u_sel, u_pos, u_dir) else { continue };
            let n = e.n.unwrap_or(-e.d);
            let (pos, dir) = light.pdf_emission(&scene.shapes, sphere, e.o, n, e.d);
            assert!(close(pos, e.pdf_pos) && close(dir, e.pdf_dir), "{}: ({pos}, {dir}) against {e:?}", light.kind());
            assert!(e.pdf_pos > 0.0 && e.pdf_dir > 0.0, "{}: {e:?}", light.kind());
        }
    }
    let area = scene.lights.iter().find(|l| l.kind() == "area").unwrap();
    let e = area.sample_emission(&scene.shapes, sphere, 0.5, Vec2::new(0.5, 0.5), Vec2::new(0.5, 0.5)).unwrap();
    let n = e.n.unwrap();
    assert_eq!(area.pdf_emission(&scene.shapes, sphere, e.o, n, -n).1, 0.0, "an area light emits from its front only");
    let spot = scene.lights.iter().find(|l| l.kind() == "spot").unwrap();
    let e = spot.sample_emission(&scene.shapes, sphere, 0.5, Vec2::ZERO, Vec2::new(0.5, 0.5)).unwrap();
    assert_eq!(spot.pdf_emission(&scene.shapes, sphere, e.o, e.d, -e.d).1, 0.0, "a spot light emits within its cone");
}

#[test]
fn an_environment_map_emits_its_power() {
    // A map with a bright patch and a gradient, turned: photons leave the disk facing each
    // sampled direction with L π R² / p_ω, and their sum must be π R² ∫ L dω.
    let (w, h) = (32, 16);
    let data: Vec<Rgb> = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let patch = if (20..23).contains(&x) && (4..6).contains(&y) { 50.0 } else { 0.0 };
            Rgb::new(0.1 + 0.02 * x as f32, 0.3, 0.05 * y as f32) + Rgb::splat(patch)
        })
        .collect();
    let dir = std::env::temp_dir().join(format!("foton-envmap-power-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("map.exr");
    foton::image::Image { width: w as u32, height: h as u32, data }
        .write(&path, foton::image::ComponentFormat::Float32)
        .unwrap();
    let loaded = scene_with(&format!(
        r#"<emitter type="envmap"><string name="filename" value="{}"/><float name="scale" value="0.5"/>
           <transform name="to_world"><rotate x="1" angle="30"/></transform></emitter>
           <shape type="sphere"> <float name="radius" value="0.5"/> </shape>"#,
        path.display()
    ));
    assert_photons_carry_the_power(&loaded);
}

#[test]
fn ideal_sampling_gives_every_photon_the_same_flux() {
    // Area and point lights of one colour: p ∝ L_e cos exactly, so Φ = Φ_total / N each.
    let loaded = scene_with(
        r#"<shape type="rectangle"> <emitter type="area"> <rgb name="radiance" value="2"/> </emitter> </shape>
           <shape type="rectangle"> <transform name="to_world"> <scale value="3"/> <translate z="2"/> </transform>
               <emitter type="area"> <rgb name="radiance" value="0.5"/> </emitter> </shape>
           <emitter type="point"> <rgb name="intensity" value="4"/> </emitter>"#,
    );
    let n = 10_000;
    let (_, _, each) = emitted_flux(&loaded, n);
    let expected = total_power(&loaded).g / n as f32;
    for phi in each {
        assert!((phi.g / expected - 1.0).abs() < 1e-5, "{phi:?} vs {expected}");
    }
}

fn settings(global: usize, caustic: usize, rr_depth: u32) -> TraceSettings {
    TraceSettings { global, caustic, max_segments: 1024, rr_depth, seed: 3 }
}

#[test]
fn direct_photons_carry_the_light_power_in_a_closed_box() {
    // Every photon leaving the furnace cube's walls hits a wall, with the flux Φ = power (the
    // walls emit alike, so sampling is ideal): N first hits of flux Φ, Σ Φ / N = power. The
    // stored flux is Φ to within RGBE's half mantissa step, ≤ 2⁻⁸ relative.
    let loaded = load(&test_scene("furnace-cube/scene.xml"), &[]);
    let traced = trace(&loaded.scene, &settings(100_000, 0, 5));
    let first: Vec<&Photon> = traced.global.photons.iter().filter(|p| p.segments == 1).collect();
    assert_eq!(first.len() as u64, traced.global.emitted, "one first hit per emitted photon");
    let power = total_power(&loaded).g;
    for p in &first {
        assert_eq!(p.flux(), first[0].flux(), "equal fluxes");
    }
    assert!(
        (f64::from(first[0].flux().g) / f64::from(power) - 1.0).abs() <= 1.0 / 256.0,
        "{:?} vs {power}",
        first[0].flux()
    );
    assert!(traced.caustic.photons.is_empty(), "no specular surface, no caustic photon");
}

#[test]
fn a_directional_light_puts_e_cos_theta_a_on_a_floor() {
    // A floor of area A = 36 under parallel light of irradiance E = 3 at θ = 30° from its
    // normal receives Φ = E cos θ A = 93.53 W: the photons' first hits must carry that much.
    // Photons start on the disk of the scene's bounding sphere, so most miss the floor; each
    // emitted photon adds one term or none, and the standard error of the sum follows.
    let loaded = scene_with(
        r#"<shape type="rectangle"> <transform name="to_world"> <scale value="3"/> <rotate x="1" angle="-90"/> </transform>
               <bsdf type="diffuse"> <rgb name="reflectance" value="0"/> </bsdf> </shape>
           <emitter type="directional"> <vector name="direction" x="0.5" y="-0.8660254" z="0"/> <rgb name="irradiance" value="3"/> </emitter>"#,
    );
    let traced = trace(&loaded.scene, &settings(100_000, 0, 5));
    let n = traced.global.emitted as f64;
    let (mut sum, mut sum2) = (0.0, 0.0);
    for p in traced.global.photons.iter().filter(|p| p.segments == 1) {
        let phi = f64::from(p.flux().g);
        sum += phi;
        sum2 += phi * phi;
    }
    let expect = 3.0 * 30f64.to_radians().cos() * 36.0;
    // Var of the mean over n photons: (Σx²/n − (Σx/n)²)/n; and RGBE's 2⁻⁸ on the common flux.
    let (mean, se) = (sum / n, ((sum2 / n - (sum / n).powi(2)) / n).sqrt());
    eprintln!("directional: {mean:.3} ± {se:.3} W on the floor, expected {expect:.3}");
    assert!((mean - expect).abs() < 4.0 * se + expect / 256.0, "{mean} vs {expect}");
    // A wrong cosine (cos θ missing) would be 15 % high, far outside.
    assert!(4.0 * se + expect / 256.0 < 0.05 * expect, "the test resolves a 5 % error");
}

#[test]
fn russian_roulette_keeps_the_flux_of_surviving_photons() {
    // From the first bounce on, q = max F′ / max F < 1 on the grey walls: max F stays Φ/N·N.
    let loaded = load(&test_scene("cornell-diffuse/scene.xml"), &[]);
    let traced = trace(&loaded.scene, &settings(50_000, 0, 1));
    let first = traced.global.photons[0].flux().max_component();
    let mut bounced = 0;
    for p in &traced.global.photons {
        let m = p.flux().max_component();
        assert!((m / first - 1.0).abs() < 2.0 / 256.0, "max flux {m} vs {first} at {} segments", p.segments);
        bounced += usize::from(p.segments > 1);
    }
    assert!(bounced > 10_000, "{bounced} photons after a bounce");
}

#[test]
fn photons_leave_shading_normals_by_the_adjoint_bsdf() {
    // The floor of `shading-normals` (ρ = 0.5, geometric normal n_g = +y) has its shading
    // normal n_s tilted by α = 35°. A photon that arrives from ω_i leaves in ω ~ cos_s/π with
    // weight ρ |ω_i·n_s| |ω·n_g| / (|ω_i·n_g| |ω·n_s|) (the adjoint BSDF, Veach 1997, eq. 5.19),
    // and ends where ω is below n_g. Its expected outgoing flux per unit Φ is therefore
    // ρ |ω_i·n_s| / (π |ω_i·n_g|) ∫_{H_s ∩ H_g} cos_g dω = ρ (1 + cos α)/2 · |ω_i·n_s| / |ω_i·n_g|.
    // Everything it reflects is stored on the black box around it, after 2 segments.
    let loaded = load(&test_scene("shading-normals/scene.xml"), &[]);
    let traced = trace(&loaded.scene, &settings(300_000, 0, 1000));
    let (alpha, rho) = (35f64.to_radians(), 0.5);
    let ns = [alpha.sin(), alpha.cos(), 0.0];
    let (mut expected, mut var_expected, mut got, mut var_got, mut uncorrected) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for p in &traced.global.photons {
        let phi = f64::from(p.flux().g);
        if p.segments == 1 && p.position().y.abs() < 1e-4 {
            let w = p.wi().as_dvec3();
            let cos_s = w.x * ns[0] + w.y * ns[1];
            if cos_s > 0.0 {
                let x = phi * rho * (1.0 + alpha.cos()) / 2.0 * cos_s / w.y;
                expected += x;
                var_expected += x * x;
                // What the plain BSDF weight ρ (no correction, no side test) would send out.
                uncorrected += phi * rho;
            }
        } else if p.segments == 2 {
            got += phi;
            var_got += phi * phi;
        }
    }
    // Each emitted photon adds at most one term to each sum: Var(Σ) ≤ Σ x², and the standard
    // deviation of the difference is at most the sum of the two.
    let sigma = var_expected.sqrt() + var_got.sqrt();
    assert!((got - expected).abs() < 4.0 * sigma, "reflected {got} vs {expected} (σ {sigma})");
    assert!((uncorrected - expected).abs() > 20.0 * sigma, "the test cannot tell: {uncorrected} vs {expected}");
}

#[test]
fn photon_maps_do_not_depend_on_the_thread_count() {
    let loaded = load(&test_scene("cornell-spheres/scene.xml"), &[]);
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| trace(&loaded.scene, &settings(30_000, 20_000, 5)))
    };
    let (a, b) = (run(1), run(3));
    assert_eq!(a.global.photons, b.global.photons);
    assert_eq!(a.caustic.photons, b.caustic.photons);
    assert_eq!((a.global.emitted, a.caustic.emitted), (b.global.emitted, b.caustic.emitted));
    assert_eq!(a.global.photons.len(), 30_000, "photon counts are stored photons");
    assert_eq!(a.caustic.photons.len(), 20_000);
    assert!(a.caustic.emitted > a.global.emitted, "caustic photons are rarer");
}

/// `n` photons of flux 1 spread uniformly over the square [−1, 1]² in z = 0, N = 1 emitted.
/// The flux a photon stores is 1 to within RGBE's 8-bit mantissa: 1 + 2⁻⁸, its step's centre.
fn uniform_plane(n: u64) -> PhotonMap {
    let photons = (0..n)
        .map(|i| {
            let mut s = Sampler::new(5, 1, i);
            let u = s.next_2d() * 2.0 - Vec2::ONE;
            Photon::new(Vec3::new(u.x, u.y, 0.0), Vec3::Z, Vec3::Z, Rgb::ONE, 1)
        })
        .collect();
    PhotonMap::new(TracedMap { photons, emitted: 1, closed_early: false })
}

/// Mean and standard error of the irradiance estimate at `m` query points spread over
/// [−0.5, 0.5]² (a grid, so that their disks do not overlap much).
fn estimate_stats(map: &PhotonMap, q: &Lookup, m: usize) -> (f64, f64) {
    let side = (m as f64).sqrt() as usize;
    let mut nb = Neighbours::default();
    let v: Vec<f64> = (0..side * side)
        .map(|i| {
            let (x, y) = ((i % side) as f32 + 0.5, (i / side) as f32 + 0.5);
            let p = Vec3::new(x / side as f32 - 0.5, y / side as f32 - 0.5, 0.0);
            f64::from(map.irradiance(p, Vec3::Z, q, &mut nb).g)
        })
        .collect();
    mean_and_se(&v)
}

#[test]
fn precomputed_irradiance_counts_photons_by_path_length() {
    // Photons of 1, 2 and 3 segments in turn, uniform over the plane: the irradiance from
    // those of at most s segments is s/3 of the whole, and at s = 3 it is the whole estimate.
    let n = 30_000u64;
    let photons = (0..n)
        .map(|i| {
            let mut s = Sampler::new(5, 1, i);
            let u = s.next_2d() * 2.0 - Vec2::ONE;
            Photon::new(Vec3::new(u.x, u.y, 0.0), Vec3::Z, Vec3::Z, Rgb::ONE, 1 + (i % 3) as u32)
        })
        .collect();
    let map = PhotonMap::new(TracedMap { photons, emitted: 1, closed_early: false });
    let q = Lookup { k: 300, r_max: 0.5, min_photons: 8, kernel: Kernel::Box, max_segments: u32::MAX };
    let mut nb = Neighbours::default();
    let mut sums = [0.0f64; 3];
    for i in 0..100 {
        let x = Vec3::new((i % 10) as f32 / 10.0 - 0.45, (i / 10) as f32 / 10.0 - 0.45, 0.0);
        let by = map.irradiance_by_segments(x, Vec3::Z, &q, 3, &mut nb);
        assert_eq!(by[2], map.irradiance(x, Vec3::Z, &q, &mut nb), "at {x:?}");
        assert!(by[0].g <= by[1].g && by[1].g <= by[2].g);
        for s in 0..3 {
            sums[s] += f64::from(by[s].g);
        }
    }
    // Each estimate sums ~300 photons of which a share s/3 counts: binomial, relative se of
    // the share over 100 points √((1 − p)/(p · 300 · 100)) ≤ 0.8 %; bound 4 se.
    for s in 0..2 {
        let share = sums[s] / sums[2];
        let p = (s + 1) as f64 / 3.0;
        let se = (p * (1.0 - p) / 30_000.0).sqrt();
        assert!((share - p).abs() < 4.0 * se, "E_{} / E = {share}, expected {p} ± {se}", s + 1);
    }
    // The cache: at one of its points (photon 0 of the tree) it returns that point's E_s,
    // clamped to the longest length it holds; built for any length it holds the whole E.
    let ph = map.tree().points()[0];
    let (x, nrm) = (ph.position(), ph.normal());
    let by = map.irradiance_by_segments(x, nrm, &q, 2, &mut nb);
    let short = IrradianceCache::build(&map, &q, 4, 2);
    let rgbe = |e: Rgb| foton::photon::record::rgbe_decode(foton::photon::record::rgbe_encode(e));
    assert_eq!(short.lookup(x, nrm, 1, &mut nb), Some(rgbe(by[0])));
    assert_eq!(short.lookup(x, nrm, 2, &mut nb), Some(rgbe(by[1])));
    assert_eq!(short.lookup(x, nrm, 9, &mut nb), Some(rgbe(by[1])));
    let all = IrradianceCache::build(&map, &q, 4, u32::MAX);
    assert_eq!(all.lookup(x, nrm, u32::MAX, &mut nb), Some(rgbe(map.irradiance(x, nrm, &q, &mut nb))));
}

#[test]
fn every_kernel_estimates_a_uniform_density_without_bias() {
    let n = 400_000;
    let map = uniform_plane(n);
    // Φ per unit area, with the flux as stored.
    let density = n as f64 / 4.0 * f64::from(map.tree().point(0).flux().g);
    for kernel in [Kernel::Box, Kernel::Cone(1.0), Kernel::Gaussian] {
        // k-nearest (the radius binds at the k-th photon), then fixed radius (r_max binds).
        for (k, r_max) in [(50, 1.0), (100_000, 0.02)] {
            let q = Lookup { k, r_max, min_photons: 8, kernel, max_segments: u32::MAX };
            let (mean, se) = estimate_stats(&map, &q, 900);
            eprintln!("{kernel:?} k={k} r_max={r_max}: {mean:.1} ± {se:.1} vs {density}");
            assert!((mean / density - 1.0).abs() < 4.0 * se / density, "{kernel:?} k={k}: {mean} vs {density}");
            assert!(se / density < 0.01, "the test resolves a 4 % bias");
        }
    }
}

/// The box estimate at `p` as `PhotonMap::irradiance` sums it, from the photons `locate`
/// finds; with `keep_kth` the k-th photon, which sets the radius, is summed too (a classic
/// mistake: the estimate then counts k photons in a disk that holds k − 1 on average).
fn box_estimate(map: &PhotonMap, p: Vec3, q: &Lookup, nb: &mut Neighbours, keep_kth: bool) -> f64 {
    let Some((r2, skip)) = map.locate(p, Vec3::Z, q, nb) else { return 0.0 };
    let from = if keep_kth { 0 } else { skip };
    let sum: f64 = nb.found[from..].iter().map(|&(_, i)| f64::from(map.tree().point(i).flux().g)).sum();
    // E = Σ Φ / (N π r²).
    sum / (map.emitted() as f64 * std::f64::consts::PI * f64::from(r2))
}

#[test]
fn the_estimate_with_the_kth_photon_kept_is_rejected() {
    // Negative control for the test above, with the faulty estimator itself: summing the k-th
    // photon too makes the mean k/(k − 1) of the density, +2.04 % at k = 50. Query points on a
    // grid 0.02 apart, farther than two radii (r ≈ 0.008 at 10⁶ photons over 4 units²), so
    // their estimates are independent; each has a relative spread of 1/√(k − 2) ≈ 14 %, and the
    // mean of 8 100 has 0.16 %: the fault is ≈ 13 standard errors away.
    let n = 1_000_000;
    let map = uniform_plane(n);
    // Φ per unit area with the flux as stored (a flux of 1 reads back as 1 + 2⁻⁸, which the
    // right estimate would otherwise show as a +0.39 % bias, 2.5 standard errors).
    let density = n as f64 / 4.0 * f64::from(map.tree().point(0).flux().g);
    let q = Lookup { k: 50, r_max: 1.0, min_photons: 8, kernel: Kernel::Box, max_segments: u32::MAX };
    let mut nb = Neighbours::default();
    let side = 90;
    let points: Vec<Vec3> = (0..side * side)
        .map(|i| Vec3::new((i % side) as f32 * 0.02 - 0.89, (i / side) as f32 * 0.02 - 0.89, 0.0))
        .collect();
    let stats = |keep_kth: bool, nb: &mut Neighbours| {
        let v: Vec<f64> = points.iter().map(|&p| box_estimate(&map, p, &q, nb, keep_kth) / density).collect();
        mean_and_se(&v)
    };
    // The sum above is the library's: the same value as `irradiance` at every point.
    for &p in &points[..200] {
        let e = f64::from(map.irradiance(p, Vec3::Z, &q, &mut nb).g);
        let mine = box_estimate(&map, p, &q, &mut nb, false);
        assert!((e / mine - 1.0).abs() < 1e-5, "{e} vs {mine}");
    }
    let (right, se_right) = stats(false, &mut nb);
    let (kept, se_kept) = stats(true, &mut nb);
    eprintln!("k-th left out: {right:.5} ± {se_right:.5}; k-th kept: {kept:.5} ± {se_kept:.5} (of the density)");
    assert!((right - 1.0).abs() < 4.0 * se_right, "the right estimate is off by {:.1} σ", (right - 1.0) / se_right);
    assert!((kept - 1.0).abs() > 10.0 * se_kept, "the k-th photon kept is only {:.1} σ off", (kept - 1.0) / se_kept);
}

#[test]
fn photons_from_the_other_side_of_a_wall_are_not_used() {
    // Photons at the same points of a thin wall at z = 0, of four kinds (normal n_p, direction
    // ω_p towards where the photon came from, flux):
    //   A: +z, +z, 1     lit from the front: the only kind a query on the +z side may use;
    //   B: +z, −z, 100   n_p faces the query but the photon came from behind: the direction
    //                    test (ω_p · n > 0) must reject it;
    //   C: −z, +z, 10⁴   came from the query's side but lies on the other face: the normal
    //                    test (n_p · n ≥ cos) must reject it;
    //   D: −z, −z, 10⁶   the back face's own photons: the only kind a query on the −z side uses.
    // Deleting either test from `PhotonMap::locate` multiplies the front estimate by ≥ 100.
    let mut photons = Vec::new();
    for i in 0..20_000u64 {
        let mut s = Sampler::new(6, 2, i);
        let u = s.next_2d() * 2.0 - Vec2::ONE;
        let p = Vec3::new(u.x, u.y, 0.0);
        // Photon::new(position, ω_p, n_p, Φ, segments)
        photons.push(Photon::new(p, Vec3::Z, Vec3::Z, Rgb::ONE, 1));
        photons.push(Photon::new(p, -Vec3::Z, Vec3::Z, Rgb::splat(100.0), 1));
        photons.push(Photon::new(p, Vec3::Z, -Vec3::Z, Rgb::splat(1e4), 1));
        photons.push(Photon::new(p, -Vec3::Z, -Vec3::Z, Rgb::splat(1e6), 1));
    }
    let map = PhotonMap::new(TracedMap { photons, emitted: 1, closed_early: false });
    let q = Lookup { k: 50, r_max: 1.0, min_photons: 8, kernel: Kernel::Box, max_segments: u32::MAX };
    let mut nb = Neighbours::default();
    // 20 000 photons of each kind on 4 units²; one estimate from 49 photons is within ±50 %.
    let density = 20_000.0 / 4.0;
    let front = map.irradiance(Vec3::ZERO, Vec3::Z, &q, &mut nb);
    assert!((front.g / density - 1.0).abs() < 0.5, "{front:?} vs {density}: only the kind A counts");
    let back = map.irradiance(Vec3::ZERO, -Vec3::Z, &q, &mut nb);
    assert!((back.g / (1e6 * density) - 1.0).abs() < 0.5, "{back:?} vs {}: only the kind D counts", 1e6 * density);
    // Below min_photons: zero.
    let strict = Lookup { min_photons: 51, ..q };
    assert_eq!(map.irradiance(Vec3::ZERO, Vec3::Z, &strict, &mut nb), Rgb::ZERO);
}

#[test]
fn furnaces_are_5_within_their_noise_and_stated_bias() {
    // L = 5 everywhere. The image mean of one render (2 spp) is judged within 4 standard errors
    // (from two seeds, `Judge`) plus an allowance for the estimator's known biases:
    // - every photon's flux is stored with an 8-bit mantissa (RGBE), up to 2⁻⁸ off, and in a
    //   furnace every photon has the same flux, so the whole image may be off by that much;
    // - the cube's edges and corners have the boundary bias (see `PM_BIAS`), which darkens:
    //   2 % below (measured −1.3 %). The sphere has none: the photons within a 3-D
    //   distance r of a point on a sphere cover a cap of area exactly π r² (Archimedes).
    // The sphere 1 % too bright must fail; the cube, which may be darker, 2 % too bright (+0.7 %
    // from 5) and 3 % too dark must fail.
    const RGBE: f64 = 1.0 / 256.0;
    let uniform = |f: &Image| Image { data: vec![Rgb::splat(5.0); f.data.len()], ..f.clone() };
    for (name, low) in [("furnace", RGBE), ("furnace-cube", 0.02 + RGBE)] {
        let loaded = load(&test_scene(&format!("{name}/scene.xml")), &[]);
        let (f1, f2) = (render_pm(&loaded, &[], 2, 1), render_pm(&loaded, &[], 2, 2));
        let allowance = Allowance {
            mean_low: low,
            mean_high: RGBE,
            mse: f64::INFINITY,
            rel_mse: f64::INFINITY,
            blocks: f64::INFINITY,
            block_mse: f64::INFINITY,
        };
        let judge = Judge::new(&f1, &f2, uniform(&f1), 0.0, 16, allowance);
        eprintln!("{name}: mean {:.4}", f1.mean().mean());
        let faults =
            if name == "furnace" { vec![Fault::Scaled(1.01)] } else { vec![Fault::Scaled(1.02), Fault::Scaled(0.97)] };
        judge.assert_passes_and_rejects(name, &f1, &faults);
    }
}

/// The photon mapper's bias allowance at its default settings, on top of the noise of two
/// seeds. In these boxes the bias is the boundary bias of density estimation: near an edge or
/// a corner the disk of radius r reaches past the surface, where no photon lies (or the normal
/// test rejects them), so the estimate there is low. (Where a bright caustic borders darkness
/// the k-nearest estimate is high instead, see the caustic-point-floor test; the caustic of
/// cornell-spheres is too small to show in the mean.) Measured at 16 spp
/// (32 × 32 block means against the reference): walls 1–2 % low, the ceiling's corners 3–6 %,
/// one block where a box meets the floor 10 %; the image means are 0.6–1.2 % low per channel
/// over both boxes and two seeds, never high. Allowed:
/// - the mean: 1.5 % below the reference, nothing above it;
/// - relative MSE: (4 %)² = 1.6e-3, what a bias of 4 % on every value would add (a bias b
///   adds b²/(R² + 0.01) ≤ (b/R)² per value);
/// - the block checks are left out: the blur moves light across every edge, which at 16 × 16
///   blocks is far above the noise (χ²/dof 54–95 measured) and is the bias bounded above.
const PM_BIAS: Allowance = Allowance {
    mean_low: 0.015,
    mean_high: 0.0,
    mse: 0.0,
    rel_mse: 1.6e-3,
    blocks: f64::INFINITY,
    block_mse: f64::INFINITY,
};

/// Renders `name` with `photonmapper` at the default settings and `spp` with two seeds and
/// judges the first against the reference with [`PM_BIAS`]; 3 % brighter and 3 % darker must
/// fail (the darker one below the allowance, the brighter one above the noise). Returns the
/// comparison of the first render.
fn default_render_against_reference(name: &str, spp: u32) -> foton::image::Comparison {
    render_against_reference(&test_scene(name), "scene.xml", &[], spp, PM_BIAS)
}

/// [`default_render_against_reference`] for any scene file with `-D` defines.
fn render_against_reference(
    dir: &std::path::Path,
    file: &str,
    defines: &[(&str, &str)],
    spp: u32,
    allowance: Allowance,
) -> foton::image::Comparison {
    let loaded = load(&dir.join(file), defines);
    let f1 = render_pm(&loaded, &[], spp, 1);
    let f2 = render_pm(&loaded, &[], spp, 2);
    let judge = Judge::new(&f1, &f2, reference(dir), ref_rmse_between_halves(dir), 16, allowance);
    judge.assert_passes_and_rejects(&dir.display().to_string(), &f1, &[Fault::Scaled(1.03), Fault::Scaled(0.97)]);
    cmp(&f1, judge.reference())
}

#[test]
fn mitsuba_matpreview_matches_its_reference_at_the_default_settings() {
    let Some(dir) = shared_scene("mitsuba-matpreview") else { return };
    // An environment-lit plastic object: the light its coating reflects onto the floor and
    // onto itself is in the caustic map, which fills at ~10⁻³ per photon emitted (most of the
    // environment's photons miss the object). The boundary bias of PM_BIAS is larger here, on a
    // small curved object that few photons reach: measured 1.9 % low in red (the object's
    // colour), 0.6 % in green and blue, blocks on the object up to 6 % low; allowed 2.5 %.
    let allowance = Allowance { mean_low: 0.025, ..PM_BIAS };
    render_against_reference(&dir, "matpreview.xml", &[("width", "342"), ("height", "256")], 2, allowance);
}

#[test]
fn bitterli_veach_mis_matches_its_reference_at_the_default_settings() {
    let Some(dir) = shared_scene("bitterli-veach-mis") else { return };
    // Four rough conductors (Beckmann, α 0.01 to 0.25) under four spheres of very different
    // size and radiance. The conductors are D surfaces to the photon mapper (photons are
    // stored on them, the camera path gathers there by sampling their lobes). Left out of the
    // judgement: the spheres seen directly, and the pixels where the reference exceeds 10 (the
    // image's mean is 0.2 without them), which are the spheres' mirror images in the two
    // sharpest plates. There a few pixels carry rare, bright samples whose spread two seeds do
    // not measure: the smallest sphere's image alone moves the image mean by ±0.5 % per render
    // (measured over seeds, for `path` as for `photonmapper`), against a bound of 0.7 % the
    // two renders give at 8 spp. A tent filter reaches one pixel further; 2 pixels are left around each.
    // The reference's path tracer stops at the scene's max_depth (3): so does the photon mapper.
    let defines = [("integrator", "path"), ("resx", "320"), ("resy", "180")];
    let loaded = load(&dir.join("scene.xml"), &defines);
    let max_depth = loaded.integrator.get_int("max_depth", -1).unwrap();
    assert_eq!(max_depth, 3);
    let r = reference(&dir);
    let bright: Vec<bool> =
        emitters_seen(&loaded.scene).iter().zip(&r.data).map(|(&e, p)| e || p.mean() > 10.0).collect();
    let out = grown(&bright, r.width, 2);
    let spp = 4;
    let params = [("max_depth", Value::Integer(max_depth))];
    let f1 = render_pm(&loaded, &params, spp, 1);
    let f2 = render_pm(&loaded, &params, spp, 2);
    let judge = Judge::leaving_out(&f1, &f2, r, ref_rmse_between_halves(&dir), 16, PM_BIAS, &out);
    eprintln!("left out: {} of {} pixels", out.iter().filter(|&&o| o).count(), out.len());
    judge.assert_passes_and_rejects("bitterli-veach-mis", &f1, &[Fault::Scaled(1.03), Fault::Scaled(0.97)]);
}

#[test]
fn cornell_spheres_matches_its_reference_at_the_default_settings() {
    // Besides the derived bounds, the RMSE target at 16 spp: 0.096, what Mitsuba 0.6's
    // photonmapper reaches with the same defaults.
    let c = default_render_against_reference("cornell-spheres", 16);
    assert!(c.rmse <= 0.096, "rmse {}", c.rmse);
}

#[test]
fn cornell_diffuse_matches_its_reference_at_the_default_settings() {
    default_render_against_reference("cornell-diffuse", 8);
}

#[test]
fn cornell_glossy_matches_its_reference_at_the_default_settings() {
    // Glossy surfaces are D surfaces to the photon mapper: photons are stored on them and the
    // camera path gathers there by sampling their lobes. Every gather ray that ends on them
    // takes a full k-nearest estimate with their BSDF (8× the time of the diffuse box), so
    // 4 spp: the noise's share of the mean bound is then about 0.5 % (16 spp: 0.2 %).
    default_render_against_reference("cornell-glossy", 4);
}

#[test]
fn cornell_roughglass_matches_its_reference_at_the_default_settings() {
    // Rough glass is S to the photon mapper: the camera and gather paths pass through it by
    // sampling, and the light it refracts onto the floor is in the caustic map.
    default_render_against_reference("cornell-roughglass", 8);
}

#[test]
fn cornell_bumpy_matches_its_reference_at_the_default_settings() {
    // Bump- and normal-mapped surfaces: photons are stored with the geometric position and
    // estimated with the BSDF in its tilted frame; gather rays sample it there.
    default_render_against_reference("cornell-bumpy", 8);
}

/// The relative error of the image mean (over the channels) against the reference, averaged
/// over two seeds, and its standard error: the larger of the one from 32 × 32 block means of
/// the two renders' difference (`Judge`) and half the two seeds' spread, which also holds where
/// few photons correlate errors over more than a block.
fn mean_bias(dir: &std::path::Path, params: &[(&str, Value)], spp: u32) -> (f64, f64) {
    let loaded = load(&dir.join("scene.xml"), &[]);
    let f1 = render_pm(&loaded, params, spp, 1);
    let f2 = render_pm(&loaded, params, spp, 2);
    let r = reference(dir);
    let err = |f: &Image| {
        let (m, mr) = (f.mean().to_array(), r.mean().to_array());
        (0..3).map(|c| f64::from(m[c]) / f64::from(mr[c]) - 1.0).sum::<f64>() / 3.0
    };
    let (e1, e2) = (err(&f1), err(&f2));
    let judge = Judge::new(&f1, &f2, r, ref_rmse_between_halves(dir), 32, Allowance::default());
    // The per-channel standard errors of one render's mean, for the mean of two renders and channels.
    let batch = judge.relative_se_of_mean().iter().sum::<f64>() / 3.0 / 2f64.sqrt();
    ((e1 + e2) / 2.0, batch.max((e1 - e2).abs() / 2.0))
}

#[test]
fn the_bias_shrinks_with_more_photons() {
    // The boundary bias (see `PM_BIAS`) makes the image mean low, by less with more photons
    // (smaller disks). With 16× the photons it must shrink by more than 4 standard errors of
    // the difference, and to less than half, in the preview (the map's estimate seen directly)
    // and with final gathering (the map seen through one diffuse bounce), on both boxes.
    // Measured (cornell-diffuse, cornell-spheres): −12.1 % → −2.6 % and −6.1 % → −1.4 % in the
    // preview (8.3 σ and 4.1 σ, at 4 spp), −10.1 % → −2.4 % and −4.3 % → −0.7 % with final
    // gathering (18.5 σ and 14.0 σ, at 2 spp). A photon count that were read and ignored would give the same images at
    // both counts, a drop of 0.
    for (name, gather, n) in [
        ("cornell-diffuse", false, 5_000),
        ("cornell-spheres", false, 5_000),
        ("cornell-diffuse", true, 2_000),
        ("cornell-spheres", true, 2_000),
    ] {
        let dir = test_scene(name);
        let bias = |n: i64| {
            let params = [
                ("global_photons", Value::Integer(n)),
                ("caustic_photons", Value::Integer(n)),
                ("final_gather", Value::Boolean(gather)),
                ("glossy_samples", Value::Integer(8)),
                ("direct_samples", Value::Integer(2)),
                // A maximum radius that never binds: the k-th photon sets it, so that more
                // photons mean smaller disks.
                ("global_lookup_radius", Value::Float(1.0)),
                ("caustic_lookup_radius", Value::Float(1.0)),
            ];
            // Final gathering's bias lies far beyond its noise: half the samples do.
            mean_bias(&dir, &params, if gather { 2 } else { 4 })
        };
        let ((b1, se1), (b16, se16)) = (bias(n), bias(16 * n));
        let (drop, se) = (b1.abs() - b16.abs(), se1.hypot(se16));
        eprintln!(
            "{name} gather={gather}: mean bias {:+.2} ± {:.2} % at {n} photons, {:+.2} ± {:.2} % at {}: drop {:.1} σ",
            100.0 * b1,
            100.0 * se1,
            100.0 * b16,
            100.0 * se16,
            16 * n,
            drop / se
        );
        assert!(drop > 4.0 * se, "{name} gather={gather}: the bias drops by {:.1} σ only", drop / se);
        assert!(b16.abs() < b1.abs() / 2.0, "{name} gather={gather}: {b1} → {b16}");
    }
}

/// Σ over pixels (and channels) of `img` where the reference exceeds `threshold`, and in all.
fn energy(img: &Image, r: &Image, threshold: f32) -> (f64, f64) {
    let (mut inside, mut all) = (0.0, 0.0);
    for (p, q) in img.data.iter().zip(&r.data) {
        let v = f64::from(p.r + p.g + p.b);
        all += v;
        if q.mean() > threshold {
            inside += v;
        }
    }
    (inside, all)
}

#[test]
fn the_caustic_behind_glass_matches_light_tracing() {
    // The reference was light traced (exact here: the camera sees only the floor). Compared:
    // the energy in the caustic (pixels brighter than 3× the reference's median) and in the
    // whole image, as ratios to the reference's, averaged over four seeds. The caustic map's
    // noise is shared by many pixels, so the standard error comes from the seeds' spread
    // (measured over six seeds: the image mean varies by 1.1 % from seed to seed); the
    // reference's own (its whole noise σ_R = h/2 per value put inside the region, an upper
    // bound) is 0.02 % and is added.
    // Allowance: the k-nearest estimate is high where a caustic borders darkness (the sphere's
    // shadow): there the k photons come from a wide disk that reaches into the caustic.
    // Measured over six seeds at the default 250 000 caustic photons: +2.7 % in all. Allowed:
    // +4 %, and 1 % below (RGBE's 2⁻⁸ and the boundary bias). The seeds' noise limits what this
    // resolves: a caustic 8 % brighter or 10 % darker fails.
    // A path tracer finds no caustic at all: a point light behind glass is reached only by a
    // delta chain that BSDF sampling at the floor cannot hit.
    let dir = test_scene("caustic-point-floor");
    let loaded = load(&dir.join("scene.xml"), &[]);
    let r = reference(&dir);
    let mut values: Vec<f32> = r.data.iter().map(|p| p.mean()).collect();
    values.sort_by(f32::total_cmp);
    let threshold = 3.0 * values[values.len() / 2];
    let (ref_in, ref_all) = energy(&r, &r, threshold);
    let se_ref = ref_rmse_between_halves(&dir) / 2.0 * (3.0 * r.data.len() as f64).sqrt();
    let ratios: Vec<(f64, f64)> = (1..=4)
        .map(|seed| {
            let (i, a) = energy(&render_pm(&loaded, &[], 4, seed), &r, threshold);
            (i / ref_in, a / ref_all)
        })
        .collect();
    // Mean over the seeds and standard error (foton's and the reference's).
    let mean_se = |v: Vec<f64>, ref_part: f64| {
        let (m, se) = mean_and_se(&v);
        (m, se.hypot(ref_part))
    };
    let inside = mean_se(ratios.iter().map(|r| r.0).collect(), se_ref / ref_in);
    let all = mean_se(ratios.iter().map(|r| r.1).collect(), se_ref / ref_all);
    let within = |(x, se): (f64, f64)| x - 1.0 <= 0.04 + 4.0 * se && 1.0 - x <= 0.01 + 4.0 * se;
    eprintln!(
        "caustic: {:.4} ± {:.4} of the reference's energy inside, {:.4} ± {:.4} in all",
        inside.0, inside.1, all.0, all.1
    );
    assert!(within(inside) && within(all), "inside {inside:?}, all {all:?}");
    for scale in [1.08, 0.9] {
        let faulty = |(x, se): (f64, f64)| (x * scale, se);
        assert!(!within(faulty(inside)) || !within(faulty(all)), "the caustic ×{scale} passes");
    }
    let p = render(&loaded, 4, 1);
    let (p_in, _) = energy(&p, &r, threshold);
    eprintln!("path: {:.4} of the caustic's energy", p_in / ref_in);
    assert!(p_in < 0.5 * ref_in, "the path tracer should miss the caustic: {p_in} vs {ref_in}");
}

#[test]
fn components_add_up_to_the_image() {
    let loaded = load(&test_scene("cornell-spheres/scene.xml"), &[]);
    let mut props = Props::new("integrator", "photonmapper", loaded.integrator.loc.clone());
    for (k, v) in
        [("global_photons", 20_000), ("caustic_photons", 20_000), ("glossy_samples", 4), ("direct_samples", 2)]
    {
        props.set(k, Value::Integer(v), loaded.integrator.loc.clone());
    }
    let integrator = integrator::create(&props).unwrap();
    let opts = RenderOptions { components: true, ..RenderOptions::new(2, 7) };
    let result = integrator.render(&loaded.scene, &opts);
    let names: Vec<&str> = result.components.iter().map(|(n, _)| *n).collect();
    assert_eq!(names, ["direct", "specular", "caustic", "indirect"]);
    for (i, p) in result.image.data.iter().enumerate() {
        let sum = result.components.iter().fold(Rgb::ZERO, |a, (_, c)| a + c.data[i]);
        assert!(
            (sum - *p).map(f32::abs).max_component() <= 1e-4 * (1.0 + p.max_component()),
            "pixel {i}: {sum:?} vs {p:?}"
        );
    }
    // Each part is there: the chrome and glass spheres show the specular part, the floor the
    // caustic, the ceiling (lit only by the walls) the indirect part.
    for (name, c) in &result.components {
        assert!(c.mean().mean() > 1e-3, "{name} is empty");
    }
    // Without the flag, the same image and no components.
    let plain = integrator.render(&loaded.scene, &RenderOptions::new(2, 7));
    assert!(plain.components.is_empty());
    assert_eq!(plain.image.data, result.image.data);
}

#[test]
fn the_command_line_writes_components_and_takes_parameters() {
    let dir = std::env::temp_dir().join(format!("foton-pm-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("cs.exr");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_foton"))
        .args(["render", "-q", "--integrator", "photonmapper", "--spp", "1", "--components"])
        .args(["-p", "global_photons=5000", "-p", "caustic_photons=5000", "-p", "glossy_samples=2"])
        .arg(test_scene("cornell-spheres/scene.xml"))
        .arg("-o")
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    for c in ["direct", "specular", "caustic", "indirect"] {
        assert!(dir.join(format!("cs.{c}.exr")).is_file(), "{c}");
    }
    let bad = std::process::Command::new(env!("CARGO_BIN_EXE_foton"))
        .args(["render", "-q", "--integrator", "photonmapper", "--spp", "1", "-p", "global_fotons=5"])
        .arg(test_scene("cornell-spheres/scene.xml"))
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("unused parameter 'global_fotons'"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn mitsuba_0_6_parameter_names_are_read() {
    // A 0.6 file is upgraded to snake_case on load; a 3.x file may use either spelling.
    for version in ["0.6.0", "3.0.0"] {
        let xml = format!(
            r#"<scene version="{version}">
    <integrator type="photonmapper"> <integer name="globalPhotons" value="1234"/>
        <integer name="causticPhotons" value="0"/> <float name="globalLookupRadius" value="0.2"/>
        <integer name="maxSpecularDepth" value="2"/> </integrator>
    <sensor type="perspective"> <float name="fov" value="40"/> <film type="hdrfilm">
        <integer name="width" value="8"/> <integer name="height" value="8"/> </film> </sensor>
</scene>"#
        );
        let loaded = load_str(&xml, "scene.xml", &HashMap::new()).unwrap_or_else(|e| panic!("{e}"));
        let pm = foton::integrator::PhotonMapper::from_props(&loaded.integrator).unwrap();
        loaded.integrator.finish().unwrap();
        assert_eq!((pm.global_photons, pm.caustic_photons, pm.max_specular_depth), (1234, 0, 2), "{version}");
        assert!((pm.global_lookup_radius - 0.2).abs() < 1e-6);
    }
}
