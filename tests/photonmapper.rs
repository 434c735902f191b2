//! The photon mapper: emission, tracing, the radiance estimate, and whole renders against
//! analytic answers and Mitsuba 3 references.
//!
//! ## Bounds against path-traced references
//! A photon map is biased (its estimates blur), so the noise-only bound of `reference.rs`
//! does not apply. Per value, E[MSE(F, R)] = σ_F² + σ_R² + b² (b: the bias). σ_R² = h²/4 from
//! the reference's `rmse_between_halves` h, σ_F² = MSE(F₁, F₂)/2 from two seeds, so
//! b² ≈ MSE(F₁, R) − σ_F² − σ_R². The tests assert the issue's targets (RMSE, mean) and that
//! b² shrinks when the photon count grows (consistency).

mod common;
use common::*;
use foton::image::Image;
use foton::integrator::{self, RenderOptions};
use foton::math::{Rgb, Vec2, Vec3};
use foton::mitsuba::{Loaded, load_str};
use foton::photon::trace::light_distribution;
use foton::photon::{Kernel, Lookup, Neighbours, Photon, PhotonMap, TraceSettings, TracedMap, trace};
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

#[test]
fn emitted_flux_sums_to_the_light_power() {
    let loaded = scene_with(LIGHTS);
    let (sum, se, _) = emitted_flux(&loaded, 200_000);
    let power = total_power(&loaded).to_array();
    for c in 0..3 {
        let p = f64::from(power[c]);
        eprintln!("channel {c}: Σ Φ = {:.4} ± {:.4}, power {p:.4}", sum[c], se[c]);
        assert!((sum[c] - p).abs() <= 4.0 * se[c] + 1e-4 * p, "channel {c}: {} vs {p}", sum[c]);
    }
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
    // Every photon leaving the furnace cube's walls hits a wall: Σ Φ of first hits = power.
    let loaded = load(&test_scene("furnace-cube/scene.xml"), &[]);
    let traced = trace(&loaded.scene, &settings(100_000, 0, 5));
    let direct: f64 =
        traced.global.photons.iter().filter(|p| p.segments == 1).map(|p| f64::from(p.flux().g)).sum::<f64>()
            / traced.global.emitted as f64;
    let power = f64::from(total_power(&loaded).g);
    // RGBE rounds each (equal) flux by at most half a step: 2⁻⁹ relative.
    assert!((direct / power - 1.0).abs() < 2e-3, "{direct} vs {power}");
    assert!(traced.caustic.photons.is_empty(), "no specular surface, no caustic photon");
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
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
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
        let m = v.len() as f64;
        let mean = v.iter().sum::<f64>() / m;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (m - 1.0);
        (mean, (var / m).sqrt())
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
fn furnaces_are_within_2_percent_of_5() {
    for name in ["furnace", "furnace-cube"] {
        let loaded = load(&test_scene(&format!("{name}/scene.xml")), &[]);
        let img = render_pm(&loaded, &[], 2, 1);
        let mean = img.mean().mean();
        eprintln!("{name}: mean {mean:.4}");
        assert!((mean / 5.0 - 1.0).abs() < 0.02, "{name}: {mean}");
    }
}

/// (MSE against the reference, σ_F², σ_R²) for two photonmapper renders with seeds 1 and 2.
fn error_parts(dir: &std::path::Path, params: &[(&str, Value)], spp: u32) -> (Image, f64, f64, f64) {
    let loaded = load(&dir.join("scene.xml"), &[]);
    let f1 = render_pm(&loaded, params, spp, 1);
    let f2 = render_pm(&loaded, params, spp, 2);
    let r = reference(dir);
    let h = ref_rmse_between_halves(dir);
    let mse = cmp(&f1, &r).rmse.powi(2);
    let var_f = cmp(&f1, &f2).rmse.powi(2) / 2.0;
    (f1, mse, var_f, h * h / 4.0)
}

/// Relative-MSE allowance for the photon maps' bias at the default settings, on top of the
/// noise. The bias is the boundary bias of density estimation: near an edge or a corner the
/// disk of radius r reaches past the wall, where its photons are rejected by the normal test,
/// so the estimate there is low. Gather rays land near edges often, so the walls come out about
/// 1 % low and the ceiling, lit only by the walls, about 3 % low (measured on cornell-spheres,
/// with the excess relMSE over noise at 1.3e-3). The allowance is 2e-3; a uniform 10 % error
/// (≈ 1e-2) is far beyond it, which the test checks.
const BIAS_REL_MSE: f64 = 2e-3;

/// Renders `name` at the default settings and 16 spp with two seeds; checks the relative MSE
/// against noise + [`BIAS_REL_MSE`] (the noise parts as in `reference.rs`) and returns the
/// comparison of the first render.
fn default_render_against_reference(name: &str) -> foton::image::Comparison {
    let dir = test_scene(name);
    let loaded = load(&dir.join("scene.xml"), &[]);
    let f1 = render_pm(&loaded, &[], 16, 1);
    let f2 = render_pm(&loaded, &[], 16, 2);
    let r = reference(&dir);
    let h = ref_rmse_between_halves(&dir);
    let (var_ref, var_f) = (h * h / 4.0, cmp(&f1, &f2).rmse.powi(2) / 2.0);
    let noise_rel = rel_mse_against(&f1, &f2, &r) / 2.0 * (1.0 + var_ref / var_f);
    let c = cmp(&f1, &r);
    eprintln!(
        "{name}: rmse {:.4}, rel_mse {:.5} (noise {noise_rel:.5} + bias allowance {BIAS_REL_MSE}), mean ratio {:.4}",
        c.rmse, c.rel_mse, c.mean_ratio
    );
    assert!(c.rel_mse <= noise_rel + BIAS_REL_MSE, "{name}: rel_mse {} vs noise {noise_rel}", c.rel_mse);
    // Negative control: the same image 10 % too dark fails the bound.
    let dark = Image { data: f1.data.iter().map(|&p| p * 0.9).collect(), ..f1.clone() };
    assert!(cmp(&dark, &r).rel_mse > noise_rel + BIAS_REL_MSE, "{name}: the bound misses a 10 % error");
    c
}

#[test]
fn cornell_spheres_meets_the_targets_at_the_default_settings() {
    // The issue's targets at 16 spp: RMSE ≤ 0.096 (Mitsuba 0.6's photonmapper with the same
    // defaults) and the mean within 3 %.
    let c = default_render_against_reference("cornell-spheres");
    assert!(c.rmse <= 0.096, "rmse {}", c.rmse);
    assert!((c.mean_ratio - 1.0).abs() <= 0.03, "mean ratio {}", c.mean_ratio);
}

#[test]
fn cornell_diffuse_matches_its_reference() {
    let c = default_render_against_reference("cornell-diffuse");
    assert!((c.mean_ratio - 1.0).abs() <= 0.03, "mean ratio {}", c.mean_ratio);
}

#[test]
fn the_bias_shrinks_with_more_photons() {
    // b² = MSE − σ_F² − σ_R² (module docs), at 1× and 4× the photons, in the preview where the
    // map's estimate is seen directly. (Final gathering averages the map's blur over many
    // gather rays; at test spp its bias is far below the noise.)
    for (name, gather) in [("cornell-diffuse", false), ("cornell-spheres", false)] {
        let dir = test_scene(name);
        let b2 = |n: i64| {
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
            let (_, mse, var_f, var_r) = error_parts(&dir, &params, 4);
            eprintln!("{name} gather={gather} {n} photons: mse {mse:.6} = σ_F² {var_f:.6} + σ_R² {var_r:.6} + b²");
            (mse, mse - var_f - var_r)
        };
        let ((mse1, b1), (mse4, b4)) = (b2(10_000), b2(40_000));
        eprintln!("{name} gather={gather}: b² {b1:.6} → {b4:.6}");
        assert!(mse4 < mse1, "{name}: MSE {mse1} → {mse4}");
        assert!(b4 < b1, "{name}: b² {b1} → {b4}");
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
    // The reference was light traced (exact here: the camera sees only the floor). Energy in
    // the caustic (pixels brighter than 3× the reference's median) and in the whole image
    // within 5 %. A path tracer finds no caustic at all: a point light behind glass is reached
    // only by a delta chain that BSDF sampling at the floor cannot hit.
    let dir = test_scene("caustic-point-floor");
    let loaded = load(&dir.join("scene.xml"), &[]);
    let r = reference(&dir);
    let mut values: Vec<f32> = r.data.iter().map(|p| p.mean()).collect();
    values.sort_by(f32::total_cmp);
    let threshold = 3.0 * values[values.len() / 2];
    let (ref_in, ref_all) = energy(&r, &r, threshold);
    let f = render_pm(&loaded, &[], 4, 1);
    let (f_in, f_all) = energy(&f, &r, threshold);
    eprintln!("caustic: {:.4} of the reference's energy inside, {:.4} in all", f_in / ref_in, f_all / ref_all);
    assert!((f_in / ref_in - 1.0).abs() < 0.05, "inside {f_in} vs {ref_in}");
    assert!((f_all / ref_all - 1.0).abs() < 0.05, "all {f_all} vs {ref_all}");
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
        assert!((sum - *p).max_component().abs() <= 1e-4 * (1.0 + p.max_component()), "pixel {i}: {sum:?} vs {p:?}");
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
