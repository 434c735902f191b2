//! BSDFs: closed forms, sampling against the pdf by a χ² test, and energy (white furnace).

use foton::bsdf::fresnel::fresnel_dielectric;
use foton::bsdf::microfacet::{Microfacet, MicrofacetKind, Roughness};
use foton::bsdf::{
    Blend, Bsdf, Conductor, Dielectric, Diffuse, DiffuseSides, Factors, Lobe, Phong, Plastic, RoughConductor,
    RoughDielectric, RoughPlastic, SurfacePoint, ThinDielectric, TransportMode, TwoSided, ior,
};
use foton::math::{INV_PI, PI, Rgb, Vec2, Vec3};
use foton::sampler::Sampler;
use foton::texture::Param;

fn dir(theta_deg: f32, phi_deg: f32) -> Vec3 {
    let (t, p) = (theta_deg.to_radians(), phi_deg.to_radians());
    Vec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos())
}

fn diffuse(r: f32) -> Bsdf {
    Bsdf::Diffuse(Diffuse::new(Rgb::splat(r)))
}

fn glass(eta: f32) -> Dielectric {
    Dielectric { eta, factors: Factors::one() }
}

// ---------------------------------------------------------------- closed forms

#[test]
fn diffuse_eval_is_albedo_over_pi_times_cosine_and_one_sided() {
    let b = Bsdf::Diffuse(Diffuse::new(Rgb::new(0.2, 0.5, 0.8)));
    let (wo, wi) = (dir(30.0, 10.0), dir(60.0, 200.0));
    let f = b.eval(wo, wi, TransportMode::Radiance);
    let c = INV_PI * wi.z;
    assert!((f.r - 0.2 * c).abs() < 1e-6 && (f.g - 0.5 * c).abs() < 1e-6 && (f.b - 0.8 * c).abs() < 1e-6);
    assert!((b.pdf(wo, wi) - wi.z * INV_PI).abs() < 1e-6);
    let below = Vec3::new(wi.x, wi.y, -wi.z);
    assert!(b.eval(wo, below, TransportMode::Radiance).is_black());
    assert!(b.eval(below, wi, TransportMode::Radiance).is_black(), "diffuse is black from the back");
    assert!(b.sample(below, 0.5, Vec2::splat(0.5), TransportMode::Radiance).is_none());
}

#[test]
fn twosided_uses_the_back_bsdf_from_below() {
    let b = Bsdf::TwoSided(TwoSided::new(diffuse(0.2), diffuse(0.6)));
    let (wo, wi) = (dir(30.0, 0.0), dir(45.0, 90.0));
    let flip = |v: Vec3| Vec3::new(v.x, v.y, -v.z);
    let front = b.eval(wo, wi, TransportMode::Radiance).r;
    let back = b.eval(flip(wo), flip(wi), TransportMode::Radiance).r;
    assert!((front - 0.2 * INV_PI * wi.z).abs() < 1e-6);
    assert!((back - 0.6 * INV_PI * wi.z).abs() < 1e-6);
    let s = b.sample(flip(wo), 0.3, Vec2::new(0.3, 0.7), TransportMode::Radiance).unwrap();
    assert!(s.wi.z < 0.0, "sampled on the side of wo");
}

#[test]
fn diffuse_sides_are_bitwise_the_bsdf_they_come_from() {
    // The batched path tracer's Lambertian lanes evaluate `DiffuseSides`: the same numbers as
    // the BSDF, bit for bit, on both sides, at grazing angles and for directions in the plane.
    let bits = |c: Rgb| c.to_array().map(f32::to_bits);
    let bsdfs = [diffuse(0.3), Bsdf::TwoSided(TwoSided::new(diffuse(0.2), diffuse(0.6)))];
    assert!(
        DiffuseSides::of(&Bsdf::TwoSided(TwoSided::new(
            diffuse(0.2),
            Bsdf::Conductor(Conductor { eta: Rgb::ZERO, k: Rgb::ONE, specular_reflectance: Param::constant(Rgb::ONE) })
        )))
        .is_none()
    );
    let mut sampler = Sampler::new(3, 0, 0);
    for b in &bsdfs {
        let sides = DiffuseSides::of(b).expect("Lambertian on every side");
        for i in 0..2000 {
            let (theta_o, theta_i) = (i as f32 * 0.09 % 180.0, i as f32 * 0.37 % 180.0);
            let (wo, wi) = (dir(theta_o, i as f32 * 1.3), dir(theta_i, i as f32 * 2.9));
            let side = sides.side(wo);
            assert_eq!(bits(side.eval(wo, wi)), bits(b.eval(wo, wi, TransportMode::Radiance)));
            assert_eq!(side.pdf(wo, wi).to_bits(), b.pdf(wo, wi).to_bits());
            let u = sampler.next_2d();
            let (mine, theirs) = (side.sample(wo, u), b.sample(wo, 0.5, u, TransportMode::Radiance));
            assert_eq!(mine.is_some(), theirs.is_some());
            if let (Some(m), Some(t)) = (mine, theirs) {
                assert_eq!(m.wi.to_array().map(f32::to_bits), t.wi.to_array().map(f32::to_bits));
                assert_eq!((bits(m.weight), m.pdf.to_bits()), (bits(t.weight), t.pdf.to_bits()));
            }
        }
    }
}

#[test]
fn conductor_reflects_about_the_normal_with_fresnel_weight() {
    let (eta, k) = ior::conductor_ior("Au").unwrap();
    let b = Bsdf::Conductor(Conductor { eta, k, specular_reflectance: Param::constant(Rgb::ONE) });
    let wo = dir(0.0, 0.0);
    let s = b.sample(wo, 0.5, Vec2::splat(0.5), TransportMode::Radiance).unwrap();
    assert_eq!(s.lobe, Lobe::SpecularReflection);
    // Normal incidence: R = ((η−1)² + k²)/((η+1)² + k²); Mitsuba 3 gives (0.9667, 0.8020, 0.3241) for Au.
    let r = |e: f32, k: f32| ((e - 1.0).powi(2) + k * k) / ((e + 1.0).powi(2) + k * k);
    assert!((s.weight.r - r(eta.r, k.r)).abs() < 1e-5 && (s.weight.b - r(eta.b, k.b)).abs() < 1e-5);
    assert!((s.weight.r - 0.966_679).abs() < 1e-4 && (s.weight.g - 0.802_01).abs() < 1e-4);
    let wo = dir(40.0, 30.0);
    let s = b.sample(wo, 0.5, Vec2::splat(0.5), TransportMode::Radiance).unwrap();
    assert!((s.wi - Vec3::new(-wo.x, -wo.y, wo.z)).length() < 1e-6);
    assert!(
        b.eval(wo, s.wi, TransportMode::Radiance).is_black() && b.pdf(wo, s.wi) == 0.0,
        "delta lobes are not evaluated"
    );
}

#[test]
fn dielectric_obeys_snell_and_scales_radiance_by_eta_squared() {
    let eta = 1.5;
    let b = Bsdf::Dielectric(glass(eta));
    for wo in [dir(30.0, 45.0), dir(150.0, 10.0)] {
        let f = fresnel_dielectric(wo.z, eta);
        // u_lobe above R picks transmission.
        let t = b.sample(wo, 0.999_999, Vec2::ZERO, TransportMode::Radiance).unwrap();
        assert_eq!(t.lobe, Lobe::SpecularTransmission);
        assert!(t.wi.z * wo.z < 0.0, "transmission crosses the surface");
        let (eta_i, eta_t) = if wo.z > 0.0 { (1.0, eta) } else { (eta, 1.0) };
        let sin = |v: Vec3| (1.0 - v.z * v.z).sqrt();
        assert!((eta_i * sin(wo) - eta_t * sin(t.wi)).abs() < 1e-5, "Snell's law");
        assert!((t.weight.r - (eta_i / eta_t).powi(2)).abs() < 1e-5, "radiance scales by (η_i/η_t)²");
        assert!((t.pdf - (1.0 - f.r)).abs() < 1e-6);
        let ti = b.sample(wo, 0.999_999, Vec2::ZERO, TransportMode::Importance).unwrap();
        assert!((ti.weight.r - 1.0).abs() < 1e-6, "importance is not scaled");
        let r = b.sample(wo, 0.0, Vec2::ZERO, TransportMode::Radiance).unwrap();
        assert_eq!(r.lobe, Lobe::SpecularReflection);
        assert!((r.pdf - f.r).abs() < 1e-6);
    }
}

#[test]
fn thin_dielectric_goes_straight_through() {
    let b = Bsdf::ThinDielectric(ThinDielectric { eta: 1.5, factors: Factors::one() });
    let wo = dir(50.0, 20.0);
    let t = b.sample(wo, 0.999_999, Vec2::ZERO, TransportMode::Radiance).unwrap();
    assert!((t.wi + wo).length() < 1e-6);
    // R' = 2R/(1+R) at normal incidence with R = 0.04.
    let r = b.sample(dir(0.0, 0.0), 0.0, Vec2::ZERO, TransportMode::Radiance).unwrap();
    assert!((r.pdf - 2.0 * 0.04 / 1.04).abs() < 1e-6);
}

// ---------------------------------------------------------------- energy

/// Mean of the sample weights: the directional albedo ∫ f cos dω_i, estimated by the BSDF's
/// own sampling (lobe choice included).
fn albedo(b: &Bsdf, wo: Vec3, mode: TransportMode, n: u32) -> Rgb {
    let mut s = Sampler::new(3, 0, 0);
    let mut sum = Rgb::ZERO;
    for _ in 0..n {
        let u = s.next_1d();
        if let Some(x) = b.sample(wo, u, s.next_2d(), mode) {
            sum += x.weight;
        }
    }
    sum / n as f32
}

#[test]
fn white_furnace_per_bsdf() {
    let n = 20_000;
    let mirror =
        Bsdf::Conductor(Conductor { eta: Rgb::ZERO, k: Rgb::ONE, specular_reflectance: Param::constant(Rgb::ONE) });
    let (eta, k) = ior::conductor_ior("Cu").unwrap();
    let copper = Bsdf::Conductor(Conductor { eta, k, specular_reflectance: Param::constant(Rgb::ONE) });
    let thin = Bsdf::ThinDielectric(ThinDielectric { eta: 1.5, factors: Factors::one() });
    for theta in [0.0, 30.0, 60.0, 85.0] {
        let wo = dir(theta, 20.0);
        // Lossless: exactly 1 (every weight is 1; importance mode has no η² factor).
        for (name, b) in [
            ("white diffuse", diffuse(1.0)),
            ("mirror", mirror.clone()),
            ("glass", Bsdf::Dielectric(glass(1.5))),
            ("thin glass", thin.clone()),
        ] {
            let a = albedo(&b, wo, TransportMode::Importance, n);
            assert!((a.r - 1.0).abs() < 1e-5 && (a.b - 1.0).abs() < 1e-5, "{name} at {theta}°: albedo {a:?}");
        }
        let from_inside =
            albedo(&Bsdf::Dielectric(glass(1.5)), Vec3::new(wo.x, wo.y, -wo.z), TransportMode::Importance, n);
        assert!((from_inside.g - 1.0).abs() < 1e-5, "glass from inside (with total internal reflection)");
        // Lossy: strictly below 1.
        let a = albedo(&copper, wo, TransportMode::Importance, n);
        assert!(a.max_component() < 1.0 && a.b > 0.0, "copper {a:?}");
        let a = albedo(&diffuse(0.5), wo, TransportMode::Radiance, n);
        assert!((a.r - 0.5).abs() < 1e-6);
    }
}

#[test]
fn diffuse_eval_integrates_to_its_albedo() {
    // ∫ f cos dω by uniform hemisphere sampling (independent of the BSDF's own sampling):
    // mean of eval / (1/2π); the estimator's σ ≈ 0.5/√n per unit albedo.
    let b = diffuse(0.8);
    let wo = dir(40.0, 0.0);
    let mut s = Sampler::new(5, 0, 0);
    let n = 200_000;
    let mut sum = 0.0f64;
    for _ in 0..n {
        let u = s.next_2d();
        let z = u.x;
        let r = (1.0 - z * z).sqrt();
        let wi = Vec3::new(r * (2.0 * PI * u.y).cos(), r * (2.0 * PI * u.y).sin(), z);
        sum += f64::from(b.eval(wo, wi, TransportMode::Radiance).g) * 2.0 * std::f64::consts::PI;
    }
    let mean = sum / f64::from(n);
    assert!((mean - 0.8).abs() < 5.0 * 0.8 * 0.6 / f64::from(n).sqrt(), "∫ f cos = {mean}");
}

// ---------------------------------------------------------------- χ²

/// Standard normal upper tail Q(z) = erfc(z/√2)/2 (Abramowitz & Stegun 7.1.26, |ε| < 1.5e-7).
fn normal_tail(z: f64) -> f64 {
    let x = z.abs() / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.327_591_1 * x);
    let poly =
        t * (0.254_829_592 + t * (-0.284_496_736 + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    let erfc = poly * (-x * x).exp();
    if z >= 0.0 { 0.5 * erfc } else { 1.0 - 0.5 * erfc }
}

/// P(χ²_k ≥ x) by the Wilson–Hilferty cube-root approximation.
fn chi2_tail(x: f64, k: f64) -> f64 {
    let z = ((x / k).powf(1.0 / 3.0) - (1.0 - 2.0 / (9.0 * k))) / (2.0 / (9.0 * k)).sqrt();
    normal_tail(z)
}

/// Bins `n` samples of `b` at `wo` over (θ, φ) of the whole sphere and compares the counts with
/// the pdf integrated over each bin; returns the p-value.
fn chi2_test(b: &Bsdf, wo: Vec3, n: u32) -> f64 {
    let sample = |u: f32, u2: Vec2| {
        let x = b.sample(wo, u, u2, TransportMode::Radiance)?;
        assert!(!x.lobe.is_specular(), "χ² applies to smooth lobes");
        assert!((x.pdf - b.pdf(wo, x.wi)).abs() <= 1e-4 * x.pdf, "sample's pdf differs from pdf()");
        Some(x.wi)
    };
    chi2(sample, |v| b.pdf(wo, v), n)
}

/// χ² goodness of fit of directions drawn by `sample` against the density `pdf`, over 10 × 20
/// bins in (θ, φ).
fn chi2(sample: impl FnMut(f32, Vec2) -> Option<Vec3>, pdf: impl Fn(Vec3) -> f32, n: u32) -> f64 {
    chi2_bins(sample, pdf, n, 10, 20)
}

/// [`chi2`] over `nt` × `np` bins in (θ, φ): glossy lobes need narrow ones.
fn chi2_bins(
    mut sample: impl FnMut(f32, Vec2) -> Option<Vec3>,
    pdf: impl Fn(Vec3) -> f32,
    n: u32,
    nt: usize,
    np: usize,
) -> f64 {
    let mut observed = vec![0.0f64; nt * np];
    let mut s = Sampler::new(11, 0, 0);
    let bin = |v: Vec3| {
        let theta = v.z.clamp(-1.0, 1.0).acos();
        let phi = v.y.atan2(v.x).rem_euclid(2.0 * PI);
        let i = ((theta / PI * nt as f32) as usize).min(nt - 1);
        let j = ((phi / (2.0 * PI) * np as f32) as usize).min(np - 1);
        i * np + j
    };
    for _ in 0..n {
        let u = s.next_1d();
        if let Some(wi) = sample(u, s.next_2d()) {
            observed[bin(wi)] += 1.0;
        }
    }
    // Expected counts: n ∫_bin pdf sinθ dθ dφ, by a 16 × 16 midpoint rule per bin.
    const SUB: usize = 16;
    let mut expected = vec![0.0f64; nt * np];
    for i in 0..nt {
        for j in 0..np {
            let mut acc = 0.0f64;
            for a in 0..SUB {
                for c in 0..SUB {
                    let theta = (i as f32 + (a as f32 + 0.5) / SUB as f32) * PI / nt as f32;
                    let phi = (j as f32 + (c as f32 + 0.5) / SUB as f32) * 2.0 * PI / np as f32;
                    let v = Vec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos());
                    acc += f64::from(pdf(v) * theta.sin());
                }
            }
            let d_area = f64::from(PI / nt as f32) * f64::from(2.0 * PI / np as f32) / (SUB * SUB) as f64;
            expected[i * np + j] = acc * d_area * f64::from(n);
        }
    }
    // Pool the bins with fewer than 5 expected samples into one.
    let (mut chi2, mut dof, mut pool_o, mut pool_e) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for (o, e) in observed.iter().zip(&expected) {
        if *e < 5.0 {
            pool_o += o;
            pool_e += e;
        } else {
            chi2 += (o - e) * (o - e) / e;
            dof += 1.0;
        }
    }
    if pool_e >= 5.0 {
        chi2 += (pool_o - pool_e) * (pool_o - pool_e) / pool_e;
        dof += 1.0;
    } else {
        assert!(pool_o < 5.0 + 5.0 * pool_e.sqrt(), "samples where the pdf is ~0");
    }
    chi2_tail(chi2, dof - 1.0)
}

#[test]
fn sampling_matches_pdf_by_chi2() {
    let cases: Vec<(&str, Bsdf, Vec3)> = vec![
        ("diffuse", diffuse(0.7), dir(30.0, 0.0)),
        ("diffuse grazing", diffuse(0.7), dir(85.0, 120.0)),
        ("twosided back", Bsdf::TwoSided(TwoSided::new(diffuse(0.3), diffuse(0.7))), dir(130.0, 40.0)),
    ];
    // Bonferroni: the whole test fails by chance with probability 1 %.
    let alpha = 0.01 / cases.len() as f64;
    for (name, b, wo) in &cases {
        let p = chi2_test(b, *wo, 100_000);
        eprintln!("{name}: p = {p:.4}");
        assert!(p > alpha, "{name}: χ² p-value {p} below {alpha}");
    }
}

#[test]
fn chi2_detects_a_wrong_pdf() {
    // Negative control: cosine-weighted samples tested against the uniform hemisphere density.
    let b = diffuse(0.7);
    let wo = dir(30.0, 0.0);
    let sample = |u: f32, u2: Vec2| b.sample(wo, u, u2, TransportMode::Radiance).map(|x| x.wi);
    let uniform = |v: Vec3| if v.z > 0.0 { 0.5 * INV_PI } else { 0.0 };
    let p = chi2(sample, uniform, 100_000);
    assert!(p < 1e-6, "χ² accepted a wrong pdf (p = {p})");
}

// ---------------------------------------------------------------- rough BSDFs

/// A uniform direction on the upper hemisphere (density 1/2π).
fn uniform_hemisphere(u: Vec2) -> Vec3 {
    let z = u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

fn rough_conductor(kind: MicrofacetKind, au: f32, av: f32, visible: bool) -> Bsdf {
    let (eta, k) = ior::conductor_ior("Au").unwrap();
    Bsdf::RoughConductor(RoughConductor {
        distribution: Microfacet::new(kind, au, av, visible),
        eta,
        k,
        specular_reflectance: Param::constant(Rgb::ONE),
        roughness: Roughness::default(),
    })
}

/// A hit whose ∂p/∂u points 30° from the local x axis, with a part along the normal.
fn turned_30() -> SurfacePoint {
    let (s, c) = 30f32.to_radians().sin_cos();
    SurfacePoint {
        dp_du: Vec3::new(2.0 * c, 2.0 * s, 0.7),
        dp_dv: Vec3::new(-s, c, 0.0),
        ..SurfacePoint::from(Vec2::ZERO)
    }
}

#[test]
fn anisotropic_roughness_follows_dp_du() {
    // α_u lies along ∂p/∂u, as in Mitsuba's shading frame: with ∂p/∂u along y, the
    // distribution of α_u × α_v is the one of α_v × α_u in the unturned frame (sampling in a
    // turned frame is checked by χ² with the other rough cases).
    let along_y = SurfacePoint { dp_du: Vec3::new(0.0, 3.0, 0.5), ..SurfacePoint::from(Vec2::ZERO) };
    for (make, name) in [
        (rough_conductor as fn(MicrofacetKind, f32, f32, bool) -> Bsdf, "roughconductor"),
        (rough_glass, "roughdielectric"),
    ] {
        for kind in [MicrofacetKind::Beckmann, MicrofacetKind::Ggx] {
            let turned = make(kind, 0.1, 0.5, true).at(along_y).expect("an anisotropic BSDF varies");
            let swapped = make(kind, 0.5, 0.1, true);
            let mut s = Sampler::new(3, 0, 0);
            for _ in 0..500 {
                let wo = foton::math::warp::square_to_cosine_hemisphere(s.next_2d());
                let wi = foton::math::warp::square_to_uniform_sphere(s.next_2d());
                let (a, b) =
                    (turned.eval(wo, wi, TransportMode::Radiance), swapped.eval(wo, wi, TransportMode::Radiance));
                assert!(
                    (a - b).map(f32::abs).max_component() <= 1e-4 * b.max_component().max(1e-3),
                    "{name} {kind:?}: {a:?} vs {b:?}"
                );
                let (p, q) = (turned.pdf(wo, wi), swapped.pdf(wo, wi));
                assert!((p - q).abs() <= 1e-4 * q.max(1e-3), "{name} {kind:?}: pdf {p} vs {q}");
            }
            // Turned by +30°, the distribution's x axis lies at azimuth +30°.
            let md = Microfacet::new(kind, 0.1, 0.5, true);
            let at = Roughness::default().at(&md, &turned_30());
            let m = |phi: f32| Vec3::new(0.3 * phi.to_radians().cos(), 0.3 * phi.to_radians().sin(), 1.0).normalize();
            assert!((at.d(m(30.0)) / md.d(m(0.0)) - 1.0).abs() < 1e-4, "{kind:?}");
            assert!((at.d(m(-30.0)) / md.d(m(-60.0)) - 1.0).abs() < 1e-4, "{kind:?}");
            // Isotropic roughness does not turn, and does not vary.
            assert!(make(kind, 0.3, 0.3, true).at(along_y).is_none(), "{name} {kind:?}");
        }
    }
}

/// The rough BSDFs under test, with a name.
fn rough_cases() -> Vec<(String, Bsdf)> {
    let mut v = Vec::new();
    for kind in [MicrofacetKind::Beckmann, MicrofacetKind::Ggx] {
        for (au, av) in [(0.15, 0.15), (0.5, 0.5), (0.2, 0.6)] {
            for visible in [true, false] {
                v.push((
                    format!("roughconductor {kind:?} {au}×{av} visible {visible}"),
                    rough_conductor(kind, au, av, visible),
                ));
            }
        }
        for (alpha, nonlinear) in [(0.1, false), (0.4, true)] {
            let md = Microfacet::new(kind, alpha, alpha, true);
            let b = RoughPlastic::new(md, 1.5, Rgb::new(0.2, 0.5, 0.9), Rgb::ONE, nonlinear);
            v.push((format!("roughplastic {kind:?} {alpha} nonlinear {nonlinear}"), Bsdf::RoughPlastic(b)));
        }
    }
    // Anisotropic, looked up where ∂p/∂u turns α_u 30° from the x axis (and out of the plane).
    let turned = rough_conductor(MicrofacetKind::Beckmann, 0.2, 0.6, true).at(turned_30()).unwrap();
    v.push(("roughconductor Beckmann 0.2×0.6 turned 30°".into(), turned));
    v.push(("phong 30".into(), Bsdf::Phong(Phong::new(30.0, Rgb::splat(0.2), Rgb::new(0.5, 0.4, 0.3)))));
    v.push(("phong 300".into(), Bsdf::Phong(Phong::new(300.0, Rgb::new(0.6, 0.7, 0.5), Rgb::splat(0.3)))));
    // ρ_s + ρ_d = 1.2: scaled by 0.99 / 1.2 as it loads.
    let phong = r#"<bsdf type="phong"><float name="exponent" value="4"/>
        <rgb name="specularReflectance" value="0.9"/><rgb name="diffuseReflectance" value="0.3"/></bsdf>"#;
    v.push(("phong 4 scaled".into(), bsdf_from_xml("0.6.0", phong, "phong").unwrap()));
    v
}

#[test]
fn phong_is_mitsuba_0_6_modified_phong() {
    let b = Bsdf::Phong(Phong::new(20.0, Rgb::splat(0.3), Rgb::splat(0.5)));
    // At the mirror direction: [ρ_s (n + 2)/(2π) + ρ_d/π] cos θ_i.
    let wo = dir(40.0, 30.0);
    let wi = Vec3::new(-wo.x, -wo.y, wo.z);
    let expected = (0.3 * 22.0 / (2.0 * PI) + 0.5 * INV_PI) * wi.z;
    assert!((b.eval(wo, wi, TransportMode::Radiance).g - expected).abs() < 1e-5);
    // From below: black.
    assert_eq!(b.eval(-wo, wi, TransportMode::Radiance), Rgb::ZERO);
    let Bsdf::Phong(scaled) = bsdf_from_xml(
        "0.6.0",
        r#"<bsdf type="phong"><rgb name="specularReflectance" value="0.9"/><rgb name="diffuseReflectance" value="0.3"/></bsdf>"#,
        "phong",
    )
    .unwrap() else {
        unreachable!()
    };
    assert!((scaled.scale - 0.99 / 1.2).abs() < 1e-6);
    let e = bsdf_from_xml(
        "0.6.0",
        r#"<bsdf type="phong"><rgb name="specularReflectance" value="0.9"/><rgb name="diffuseReflectance" value="0.3"/>
           <boolean name="ensureEnergyConservation" value="false"/></bsdf>"#,
        "phong",
    )
    .unwrap_err();
    assert!(e.contains("more than 1"), "{e}");
    let e = bsdf_from_xml("0.6.0", r#"<bsdf type="phong"><float name="exponent" value="-1"/></bsdf>"#, "phong")
        .unwrap_err();
    assert!(e.contains("exponent"), "{e}");
}

/// Samples of a reflecting BSDF at `wo` against its pdf by a χ² test on 40 × 80 bins at level
/// `alpha`; every sample's pdf must be `pdf()` and its weight f cos / pdf.
fn assert_samples_match_pdf(name: &str, b: &Bsdf, wo: Vec3, alpha: f64) {
    let sample = |u: f32, u2: Vec2| {
        let x = b.sample(wo, u, u2, TransportMode::Radiance)?;
        assert!(matches!(x.lobe, Lobe::GlossyReflection | Lobe::DiffuseReflection));
        assert!((x.pdf - b.pdf(wo, x.wi)).abs() <= 1e-3 * x.pdf, "{name}: sample's pdf differs from pdf()");
        let w = b.eval(wo, x.wi, TransportMode::Radiance) / x.pdf;
        assert!((x.weight.g - w.g).abs() <= 1e-3 * w.g.max(1e-3), "{name}: weight {:?}, f cos/p {w:?}", x.weight);
        Some(x.wi)
    };
    let p = chi2_bins(sample, |v| b.pdf(wo, v), 1_000_000, 40, 80);
    eprintln!("{name} at {wo}: p = {p:.4}");
    assert!(p > alpha, "{name} at {wo}: χ² p-value {p} below {alpha}");
}

#[test]
fn rough_sampling_matches_pdf_by_chi2() {
    let cases = rough_cases();
    let wos = [dir(20.0, 30.0), dir(70.0, 200.0)];
    // Bonferroni: the whole test fails by chance with probability 1 %.
    let alpha = 0.01 / (cases.len() * wos.len()) as f64;
    for (name, b) in &cases {
        for wo in wos {
            assert_samples_match_pdf(name, b, wo, alpha);
        }
    }
}

#[test]
fn chi2_detects_visible_normals_tested_against_all_normals() {
    // Negative control: visible-normal samples against the density of all-normal sampling.
    let wo = dir(70.0, 200.0);
    let visible = rough_conductor(MicrofacetKind::Ggx, 0.5, 0.5, true);
    let all = rough_conductor(MicrofacetKind::Ggx, 0.5, 0.5, false);
    let sample = |u: f32, u2: Vec2| visible.sample(wo, u, u2, TransportMode::Radiance).map(|x| x.wi);
    let p = chi2_bins(sample, |v| all.pdf(wo, v), 1_000_000, 40, 80);
    assert!(p < 1e-6, "χ² accepted the wrong pdf (p = {p})");
}

#[test]
fn rough_bsdfs_are_reciprocal() {
    // f(wo, wi) = f(wi, wo), with eval = f |cos θ_i|.
    let mut s = Sampler::new(17, 0, 0);
    for (name, b) in rough_cases() {
        for _ in 0..2000 {
            let a = foton::math::warp::square_to_cosine_hemisphere(s.next_2d());
            let c = foton::math::warp::square_to_cosine_hemisphere(s.next_2d());
            let f_ac = b.eval(a, c, TransportMode::Radiance) / c.z;
            let f_ca = b.eval(c, a, TransportMode::Radiance) / a.z;
            assert!(
                (f_ac - f_ca).map(f32::abs).max_component() <= 1e-4 * f_ac.max_component().max(1e-3),
                "{name}: {f_ac:?} vs {f_ca:?}"
            );
        }
    }
}

/// The mean of the green sample weights at `wo` (the directional albedo) and its standard error.
fn albedo_and_se(b: &Bsdf, wo: Vec3, n: u32) -> (f64, f64) {
    let mut s = Sampler::new(3, 0, 0);
    let (mut sum, mut sum2) = (0.0f64, 0.0f64);
    for _ in 0..n {
        let u = s.next_1d();
        if let Some(x) = b.sample(wo, u, s.next_2d(), TransportMode::Radiance) {
            let w = f64::from(x.weight.g);
            sum += w;
            sum2 += w * w;
        }
    }
    let mean = sum / f64::from(n);
    (mean, ((sum2 / f64::from(n) - mean * mean).max(0.0) / f64::from(n)).sqrt())
}

#[test]
fn rough_bsdfs_conserve_energy() {
    // ∫ f cos dω_i ≤ 1, estimated two ways that must agree: the mean of the sample weights,
    // and eval integrated by uniform hemisphere sampling (independent of the BSDF's sampling).
    // A mirror-like Fresnel (η = 0, k = 1) loses only to masking and shadowing: close to 1 at
    // low roughness and near the normal.
    let n = 200_000;
    for (name, b) in rough_cases() {
        let lossless = match &b {
            Bsdf::RoughConductor(r) => {
                Bsdf::RoughConductor(RoughConductor { eta: Rgb::ZERO, k: Rgb::ONE, ..r.clone() })
            }
            other => other.clone(),
        };
        for theta in [0.0, 45.0, 80.0] {
            let wo = dir(theta, 10.0);
            let (a, a_se) = albedo_and_se(&lossless, wo, n);
            let mut s = Sampler::new(23, 0, 0);
            let (mut sum, mut sum2) = (0.0f64, 0.0f64);
            for _ in 0..n {
                let wi = uniform_hemisphere(s.next_2d());
                let x = f64::from(lossless.eval(wo, wi, TransportMode::Radiance).g) * 2.0 * std::f64::consts::PI;
                sum += x;
                sum2 += x * x;
            }
            let mean = sum / f64::from(n);
            let se = ((sum2 / f64::from(n) - mean * mean) / f64::from(n)).sqrt();
            eprintln!("{name} at {theta}°: albedo {a:.4} ± {a_se:.4} by sampling, {mean:.4} ± {se:.4} by integration");
            assert!(a <= 1.0 + 5.0 * a_se + 1e-5, "{name} at {theta}°: albedo {a} above 1");
            assert!((a - mean).abs() < 5.0 * (se * se + a_se * a_se).sqrt(), "{name} at {theta}°: {a} vs {mean}");
            if theta == 0.0
                && let Bsdf::RoughConductor(r) = &lossless
                && r.distribution.alpha_u == r.distribution.alpha_v
            {
                // Seen from the normal, facets tilted past 45° reflect below the horizon: the
                // albedo is at most the share within 45°, P(tan²θ_m < 1) under D cos θ_m.
                let a2 = f64::from(r.distribution.alpha_u).powi(2);
                let within = match r.distribution.kind {
                    MicrofacetKind::Beckmann => 1.0 - (-1.0 / a2).exp(),
                    MicrofacetKind::Ggx => 1.0 / (1.0 + a2),
                };
                eprintln!("  share of facets within 45°: {within:.4}");
                assert!(a <= within + 5.0 * a_se, "{name}: albedo {a} at normal incidence");
            }
        }
    }
}

// ---------------------------------------------------------------- plastic

#[test]
fn plastic_diffuse_lobe_matches_its_pdf_and_the_coating_conserves_energy() {
    let cases = [
        ("plastic 1.5", Plastic::new(1.5, Rgb::new(0.2, 0.5, 0.9), Rgb::ONE, false)),
        ("plastic 1.9 nonlinear", Plastic::new(1.9, Rgb::new(0.9, 0.3, 0.3), Rgb::ONE, true)),
    ];
    let wos = [dir(20.0, 30.0), dir(75.0, 200.0)];
    let alpha = 0.01 / (cases.len() * wos.len()) as f64;
    for (name, p) in &cases {
        let b = Bsdf::Plastic(p.clone());
        for wo in wos {
            // The delta samples are dropped: the rest must follow pdf(), which integrates to
            // the diffuse lobe's probability.
            let sample = |u: f32, u2: Vec2| {
                let x = b.sample(wo, u, u2, TransportMode::Radiance)?;
                if x.lobe.is_specular() {
                    assert_eq!(x.wi, Vec3::new(-wo.x, -wo.y, wo.z));
                    return None;
                }
                Some(x.wi)
            };
            let pv = chi2(sample, |v| b.pdf(wo, v), 200_000);
            eprintln!("{name} at {wo}: p = {pv:.4}");
            assert!(pv > alpha, "{name} at {wo}: χ² p-value {pv}");
            // The diffuse lobe's share is smooth_probability.
            let share: f32 = {
                let mut s = Sampler::new(5, 0, 0);
                let n = 100_000;
                (0..n)
                    .filter(|_| {
                        b.sample(wo, s.next_1d(), s.next_2d(), TransportMode::Radiance)
                            .is_some_and(|x| !x.lobe.is_specular())
                    })
                    .count() as f32
                    / n as f32
            };
            assert!(
                (share - b.smooth_probability(wo)).abs() < 0.01,
                "{name}: share {share} vs {}",
                b.smooth_probability(wo)
            );
        }
        // Reciprocity of the diffuse lobe.
        let (a, c) = (dir(30.0, 10.0), dir(65.0, 250.0));
        let (f_ac, f_ca) = (b.eval(a, c, TransportMode::Radiance) / c.z, b.eval(c, a, TransportMode::Radiance) / a.z);
        assert!(
            (f_ac - f_ca).map(f32::abs).max_component() < 1e-5 * f_ac.max_component(),
            "{name}: {f_ac:?} vs {f_ca:?}"
        );
    }
    // White plastic: the coating's reflection plus what leaves the base is 1 at every angle,
    // to the accuracy of the diffuse Fresnel fits (η² (1 − F_dr,int) = 1 − F_dr,ext).
    let white = Bsdf::Plastic(Plastic::new(1.5, Rgb::ONE, Rgb::ONE, false));
    for theta in [0.0, 40.0, 80.0] {
        let (a, se) = albedo_and_se(&white, dir(theta, 0.0), 200_000);
        eprintln!("white plastic at {theta}°: albedo {a:.4} ± {se:.4}");
        assert!((a - 1.0).abs() < 5.0 * se + 2e-3, "white plastic at {theta}°: albedo {a}");
    }
}

// ---------------------------------------------------------------- blendbsdf

#[test]
fn blendbsdf_mixes_its_components() {
    let gold = rough_conductor(MicrofacetKind::Ggx, 0.3, 0.3, true);
    let mirror =
        Bsdf::Conductor(Conductor { eta: Rgb::ZERO, k: Rgb::ONE, specular_reflectance: Param::constant(Rgb::ONE) });
    let blend = |a: Bsdf, b: Bsdf, w: f32| Bsdf::Blend(Blend::two(a, b, w));
    let wo = dir(35.0, 20.0);
    // Smooth components: sampling follows the mixture's pdf, and the albedo is the weighted
    // sum of the components' albedos.
    let smooth = blend(diffuse(0.6), gold.clone(), 0.3);
    let sample = |u: f32, u2: Vec2| smooth.sample(wo, u, u2, TransportMode::Radiance).map(|x| x.wi);
    let p = chi2_bins(sample, |v| smooth.pdf(wo, v), 1_000_000, 40, 80);
    assert!(p > 0.005, "χ² p-value {p}");
    let (a, se) = albedo_and_se(&smooth, wo, 400_000);
    let (a0, se0) = albedo_and_se(&diffuse(0.6), wo, 400_000);
    let (a1, se1) = albedo_and_se(&gold, wo, 400_000);
    let expect = 0.7 * a0 + 0.3 * a1;
    let bound = 5.0 * (se * se + 0.49 * se0 * se0 + 0.09 * se1 * se1).sqrt() + 1e-6;
    assert!((a - expect).abs() < bound, "albedo {a}, components give {expect}");
    // With a delta component: smooth samples follow pdf() (which integrates to the smooth
    // share), and the delta lobe keeps its weight.
    let mixed = blend(diffuse(0.6), mirror, 0.25);
    assert!((mixed.smooth_probability(wo) - 0.75).abs() < 1e-6);
    let sample = |u: f32, u2: Vec2| {
        let x = mixed.sample(wo, u, u2, TransportMode::Radiance)?;
        if x.lobe.is_specular() {
            assert!((x.pdf - 0.25).abs() < 1e-6 && (x.weight.g - 1.0).abs() < 1e-6, "{x:?}");
            return None;
        }
        Some(x.wi)
    };
    let p = chi2(sample, |v| mixed.pdf(wo, v), 200_000);
    assert!(p > 0.005, "χ² p-value {p}");
    let (a, se) = albedo_and_se(&mixed, wo, 400_000);
    assert!((a - (0.75 * 0.6 + 0.25)).abs() < 5.0 * se + 1e-5, "albedo {a}");
}

/// The first BSDF of kind `kind` in a scene of version `version` whose BSDFs are `xml`.
fn bsdf_from_xml(version: &str, xml: &str, kind: &str) -> Result<Bsdf, String> {
    let text = format!(r#"<scene version="{version}">{xml}<shape type="rectangle"/></scene>"#);
    let loaded = foton::mitsuba::load_str(&text, "bsdf.xml", &Default::default()).map_err(|e| e.to_string())?;
    Ok(loaded.scene.bsdfs.iter().find(|b| b.kind() == kind).expect("the BSDF").clone())
}

#[test]
fn mixturebsdf_weighs_any_number_of_components() {
    // Mirrors (material "none"): a 0.6 file's conductors are copper by default.
    let parts = r#"<bsdf type="diffuse"><rgb name="reflectance" value="0.6"/></bsdf>
        <bsdf type="roughconductor"><string name="distribution" value="ggx"/><float name="alpha" value="0.3"/>
            <string name="material" value="none"/></bsdf>
        <bsdf type="conductor"><string name="material" value="none"/></bsdf>"#;
    let mixture = |weights: &str| {
        let xml =
            format!(r#"<bsdf type="mixturebsdf" id="m"><string name="weights" value="{weights}"/>{parts}</bsdf>"#);
        bsdf_from_xml("0.6.0", &xml, "mixturebsdf")
    };
    let m = mixture("0.2, 0.3, 0.4").unwrap();
    let metal = bsdf_from_xml("3.0.0", r#"<bsdf type="roughconductor"><string name="distribution" value="ggx"/><float name="alpha" value="0.3"/></bsdf>"#, "roughconductor").unwrap();
    let wo = dir(35.0, 20.0);
    // f = Σ w_i f_i (the mirror has no eval), and the smooth samples follow pdf().
    let wi = dir(30.0, 200.0);
    let expect =
        diffuse(0.6).eval(wo, wi, TransportMode::Radiance) * 0.2 + metal.eval(wo, wi, TransportMode::Radiance) * 0.3;
    assert!((m.eval(wo, wi, TransportMode::Radiance) - expect).map(f32::abs).max_component() < 1e-6);
    let sample = |u: f32, u2: Vec2| {
        let x = m.sample(wo, u, u2, TransportMode::Radiance)?;
        if x.lobe.is_specular() {
            // The mirror's share 0.4 / 0.9 of samples, each weighing Σw × its own weight 1.
            assert!((x.pdf - 0.4 / 0.9).abs() < 1e-6 && (x.weight.g - 0.9).abs() < 1e-5, "{x:?}");
            return None;
        }
        Some(x.wi)
    };
    let p = chi2_bins(sample, |v| m.pdf(wo, v), 1_000_000, 40, 80);
    assert!(p > 0.005, "χ² p-value {p}");
    // The albedo is Σ w_i a_i (what the weights do not cover is absorbed).
    let (a, se) = albedo_and_se(&m, wo, 400_000);
    let (a_metal, se_metal) = albedo_and_se(&metal, wo, 400_000);
    let expect = 0.2 * 0.6 + 0.3 * a_metal + 0.4;
    assert!(
        (a - expect).abs() < 5.0 * (se * se + 0.09 * se_metal * se_metal).sqrt() + 1e-4,
        "albedo {a}, expected {expect}"
    );
    // Weights above 1 in all are scaled down, unless energy conservation is switched off.
    let scaled = mixture("1, 1, 2").unwrap();
    let (s, _) = albedo_and_se(&scaled, wo, 100_000);
    assert!(s < 1.0, "albedo {s}");
    let off = format!(
        r#"<bsdf type="mixturebsdf"><string name="weights" value="1, 1, 2"/><boolean name="ensureEnergyConservation" value="false"/>{parts}</bsdf>"#
    );
    let e = bsdf_from_xml("0.6.0", &off, "mixturebsdf").unwrap_err();
    assert!(e.contains("sum to 4, more than 1"), "{e}");
    for (weights, want) in [
        ("0.5, 0.5", "3 BSDFs and 2 weights"),
        ("0.5, x, 0.1", "'x' is not a number"),
        ("0.5, -1, 0.1", "non-negative"),
    ] {
        let e = mixture(weights).unwrap_err();
        assert!(e.contains(want), "{weights}: {e}");
    }
}

#[test]
fn mask_lets_the_rest_through() {
    let m = bsdf_from_xml(
        "3.0.0",
        r#"<bsdf type="mask"><float name="opacity" value="0.3"/><bsdf type="diffuse"><rgb name="reflectance" value="0.6"/></bsdf></bsdf>"#,
        "mask",
    )
    .unwrap();
    let wo = dir(40.0, 10.0);
    let wi = dir(20.0, 100.0);
    assert!(
        (m.eval(wo, wi, TransportMode::Radiance) - diffuse(0.6).eval(wo, wi, TransportMode::Radiance) * 0.3)
            .map(f32::abs)
            .max_component()
            < 1e-7
    );
    assert!((m.smooth_probability(wo) - 0.3).abs() < 1e-6);
    // 70 % of the samples pass straight through with weight 1; the rest follow pdf().
    let mut through = 0u32;
    let sample = |u: f32, u2: Vec2| {
        let x = m.sample(wo, u, u2, TransportMode::Radiance)?;
        if x.lobe.is_specular() {
            assert!(x.wi == -wo && x.weight == Rgb::ONE && (x.pdf - 0.7).abs() < 1e-6, "{x:?}");
            through += 1;
            return None;
        }
        Some(x.wi)
    };
    let p = chi2(sample, |v| m.pdf(wo, v), 200_000);
    assert!(p > 0.005, "χ² p-value {p}");
    let share = f64::from(through) / 200_000.0;
    assert!((share - 0.7).abs() < 5.0 * (0.21f64 / 200_000.0).sqrt(), "{share} passed through");
    // Albedo: the transparent share plus α times the diffuse albedo.
    let (a, se) = albedo_and_se(&m, wo, 200_000);
    assert!((a - (0.7 + 0.3 * 0.6)).abs() < 5.0 * se + 1e-5, "albedo {a}");
    let e = bsdf_from_xml(
        "3.0.0",
        r#"<bsdf type="mask"><float name="opacity" value="1.5"/><bsdf type="diffuse"/></bsdf>"#,
        "mask",
    )
    .unwrap_err();
    assert!(e.contains("'opacity' must lie in [0, 1]"), "{e}");
    let e = bsdf_from_xml("3.0.0", r#"<bsdf type="mask"/>"#, "mask").unwrap_err();
    assert!(e.contains("mask needs one BSDF, not 0"), "{e}");
}

// ---------------------------------------------------------------- roughdielectric

fn rough_glass(kind: MicrofacetKind, au: f32, av: f32, visible: bool) -> Bsdf {
    Bsdf::RoughDielectric(RoughDielectric {
        distribution: Microfacet::new(kind, au, av, visible),
        eta: 1.5,
        factors: Factors::one(),
        roughness: Roughness::default(),
    })
}

fn rough_glass_cases() -> Vec<(String, Bsdf)> {
    let mut v = Vec::new();
    for kind in [MicrofacetKind::Beckmann, MicrofacetKind::Ggx] {
        for (au, av, visible) in [(0.1, 0.1, true), (0.4, 0.4, true), (0.2, 0.5, true), (0.3, 0.3, false)] {
            v.push((
                format!("roughdielectric {kind:?} {au}×{av} visible {visible}"),
                rough_glass(kind, au, av, visible),
            ));
        }
    }
    let turned = rough_glass(MicrofacetKind::Ggx, 0.2, 0.5, true).at(turned_30()).unwrap();
    v.push(("roughdielectric Ggx 0.2×0.5 turned 30°".into(), turned));
    v
}

/// Directions of `wo` from both sides: outside, and inside below and beyond the critical angle.
fn glass_wos() -> [Vec3; 4] {
    [dir(20.0, 30.0), dir(70.0, 200.0), dir(160.0, 100.0), dir(115.0, 300.0)]
}

#[test]
fn rough_dielectric_sampling_matches_pdf_by_chi2() {
    let cases = rough_glass_cases();
    let wos = glass_wos();
    // Bonferroni: the whole test fails by chance with probability 1 %.
    let alpha = 0.01 / (cases.len() * wos.len()) as f64;
    for (name, b) in &cases {
        for wo in wos {
            // Both modes, in turn (the mode does not change the direction sampled).
            let mut k = 0u32;
            let sample = |u: f32, u2: Vec2| {
                k += 1;
                let mode = if k.is_multiple_of(2) { TransportMode::Radiance } else { TransportMode::Importance };
                let x = b.sample(wo, u, u2, mode)?;
                let reflect = x.wi.z * wo.z > 0.0;
                let lobe = if reflect { Lobe::GlossyReflection } else { Lobe::GlossyTransmission };
                assert_eq!(x.lobe, lobe, "{name}");
                assert!((x.pdf - b.pdf(wo, x.wi)).abs() <= 1e-3 * x.pdf, "{name}: sample's pdf differs from pdf()");
                let w = b.eval(wo, x.wi, mode) / x.pdf;
                assert!(
                    (x.weight.g - w.g).abs() <= 2e-3 * w.g.max(1e-3),
                    "{name} {mode:?}: weight {:?}, f cos/p {w:?}",
                    x.weight
                );
                Some(x.wi)
            };
            let p = chi2_bins(sample, |v| b.pdf(wo, v), 1_000_000, 40, 80);
            eprintln!("{name} at {wo}: p = {p:.4}");
            assert!(p > alpha, "{name} at {wo}: χ² p-value {p} below {alpha}");
        }
    }
}

#[test]
fn rough_dielectric_is_the_adjoint_of_itself() {
    // The radiance BSDF is the importance BSDF with its directions swapped (Veach 1997, §5.2):
    // f_rad(a, c) = f_imp(c, a), through the interface as well as in reflection.
    let mut s = Sampler::new(19, 0, 0);
    let sphere = |s: &mut Sampler| {
        let v = foton::math::warp::square_to_cosine_hemisphere(s.next_2d());
        if s.next_1d() < 0.5 { v } else { Vec3::new(v.x, v.y, -v.z) }
    };
    for (name, b) in rough_glass_cases() {
        let mut through = 0;
        for _ in 0..4000 {
            let (a, c) = (sphere(&mut s), sphere(&mut s));
            let f_rad = b.eval(a, c, TransportMode::Radiance) / c.z.abs();
            let f_imp = b.eval(c, a, TransportMode::Importance) / a.z.abs();
            through += usize::from(a.z * c.z < 0.0 && f_rad.g > 0.0);
            assert!(
                // (Near total internal reflection 1 − F loses digits in single precision; a
                // missing or extra η² would be off by 2.25×.)
                (f_rad - f_imp).map(f32::abs).max_component() <= 1e-2 * f_rad.max_component().max(1e-3),
                "{name}: {f_rad:?} vs {f_imp:?} at {a}, {c}"
            );
        }
        assert!(through > 100, "{name}: only {through} pairs through the interface");
    }
}

#[test]
fn rough_dielectric_energy_is_its_single_scattering_albedo() {
    // E[weight] for importance is R + T of single scattering, which the microfacet module
    // integrates independently (visible normals on a 128² grid); eval integrated by uniform
    // sphere sampling must agree, and none of it exceeds 1.
    let n = 200_000;
    for (name, b) in rough_glass_cases() {
        let Bsdf::RoughDielectric(r) = &b else { unreachable!() };
        // (In the plane φ = 0, where the quadrature takes its direction.)
        for wo in [dir(0.0, 0.0), dir(60.0, 0.0), dir(85.0, 0.0), dir(180.0, 0.0), dir(140.0, 0.0)] {
            let mut s = Sampler::new(3, 0, 0);
            let (mut sum, mut sum2) = (0.0f64, 0.0f64);
            for _ in 0..n {
                let u = s.next_1d();
                if let Some(x) = b.sample(wo, u, s.next_2d(), TransportMode::Importance) {
                    let w = f64::from(x.weight.g);
                    sum += w;
                    sum2 += w * w;
                }
            }
            let a = sum / f64::from(n);
            let a_se = ((sum2 / f64::from(n) - a * a).max(0.0) / f64::from(n)).sqrt();
            let mut s = Sampler::new(29, 0, 0);
            let (mut sum, mut sum2) = (0.0f64, 0.0f64);
            for _ in 0..n {
                let wi = uniform_hemisphere(s.next_2d());
                let wi = if s.next_1d() < 0.5 { wi } else { Vec3::new(wi.x, wi.y, -wi.z) };
                let x = f64::from(b.eval(wo, wi, TransportMode::Importance).g) * 4.0 * std::f64::consts::PI;
                sum += x;
                sum2 += x * x;
            }
            let mean = sum / f64::from(n);
            let se = ((sum2 / f64::from(n) - mean * mean) / f64::from(n)).sqrt();
            let eta = if wo.z > 0.0 { r.eta } else { 1.0 / r.eta };
            let (rq, tq) = r.distribution.dielectric_energy(wo.z.abs(), eta);
            let q = f64::from(rq + tq);
            eprintln!(
                "{name} at {wo}: {a:.4} ± {a_se:.4} by sampling, {mean:.4} ± {se:.4} by eval, {q:.4} by quadrature"
            );
            assert!(a <= 1.0 + 5.0 * a_se + 1e-5, "{name} at {wo}: albedo {a} above 1");
            assert!((a - mean).abs() < 5.0 * (se * se + a_se * a_se).sqrt(), "{name} at {wo}: {a} vs {mean}");
            // The 128² midpoint rule is good to about 10⁻³.
            assert!((a - q).abs() < 5.0 * a_se + 2e-3, "{name} at {wo}: {a} vs quadrature {q}");
        }
    }
}

#[test]
fn defaults_follow_the_version_of_the_file() {
    // Mitsuba 0.6's conductors are copper by default, Mitsuba 3's are perfect mirrors.
    let (cu_eta, cu_k) = ior::conductor_ior("Cu").unwrap();
    for (version, kind) in [("0.6.0", "conductor"), ("0.5.0", "roughconductor"), ("3.0.0", "conductor")] {
        let b = bsdf_from_xml(version, &format!(r#"<bsdf type="{kind}"/>"#), kind).unwrap();
        let (eta, k) = match &b {
            Bsdf::Conductor(c) => (c.eta, c.k),
            Bsdf::RoughConductor(c) => (c.eta, c.k),
            _ => unreachable!(),
        };
        let expected = if version.starts_with('0') { (cu_eta, cu_k) } else { (Rgb::ZERO, Rgb::ONE) };
        assert_eq!((eta, k), expected, "{kind} in a {version} file");
    }
    // eta and k given in a 0.6 file replace the copper, as in Mitsuba 0.6.
    let b = bsdf_from_xml(
        "0.6.0",
        r#"<bsdf type="conductor"><rgb name="eta" value="0.2"/><rgb name="k" value="3"/></bsdf>"#,
        "conductor",
    )
    .unwrap();
    let Bsdf::Conductor(c) = b else { unreachable!() };
    assert_eq!((c.eta, c.k), (Rgb::splat(0.2), Rgb::splat(3.0)));
    // Mitsuba 0.6's `diffuse` also reads `diffuseReflectance`; Mitsuba 3's does not.
    let xml = r#"<bsdf type="diffuse"><rgb name="diffuseReflectance" value="0.3"/></bsdf>"#;
    let Bsdf::Diffuse(d) = bsdf_from_xml("0.6.0", xml, "diffuse").unwrap() else { unreachable!() };
    assert_eq!(d.reflectance, Rgb::splat(0.3));
    let e = bsdf_from_xml("3.0.0", xml, "diffuse").unwrap_err();
    assert!(e.contains("unused parameter 'diffuseReflectance'"), "{e}");
}

// ---------------------------------------------------------------- bumpmap, normalmap

/// A normal-mapped BSDF whose map is the constant normal `n` (tangent frame), looked up at a
/// flat point seen from `wo`.
fn normal_mapped(n: Vec3, nested: &str, wo: Vec3) -> Bsdf {
    let c = n.normalize() * 0.5 + Vec3::splat(0.5);
    let xml =
        format!(r#"<bsdf type="normalmap"><rgb name="normalmap" value="{}, {}, {}"/>{nested}</bsdf>"#, c.x, c.y, c.z);
    let b = bsdf_from_xml("3.0.0", &xml, "normalmap").unwrap();
    let p = SurfacePoint { wo, ..SurfacePoint::from(Vec2::new(0.3, 0.6)) };
    b.at(p).expect("a normal map is looked up at every point")
}

#[test]
fn normalmap_tilts_the_nested_bsdf_to_its_normal() {
    let diffuse = r#"<bsdf type="diffuse"><rgb name="reflectance" value="0.6"/></bsdf>"#;
    // The flat normal (0.5, 0.5, 1) changes nothing.
    let flat = normal_mapped(Vec3::Z, diffuse, Vec3::Z);
    let mut s = Sampler::new(5, 0, 0);
    for _ in 0..100 {
        let (wo, wi) = (
            foton::math::warp::square_to_cosine_hemisphere(s.next_2d()),
            foton::math::warp::square_to_cosine_hemisphere(s.next_2d()),
        );
        let (a, b) = (flat.eval(wo, wi, TransportMode::Radiance).g, 0.6 * INV_PI * wi.z);
        assert!((a - b).abs() < 1e-5, "{a} vs {b}");
    }
    // A tilted normal: f cos = ρ/π max(0, wi·n) G(wi), G the shadow-terminator term.
    let n = Vec3::new(0.3, -0.2, 1.0).normalize();
    let tilted = normal_mapped(n, diffuse, Vec3::Z);
    let tan2 = |c: f32| (1.0 - c * c) / (c * c);
    let alpha2 = (0.125 * tan2(n.z)).min(1.0);
    for theta in [0.0f32, 30.0, 60.0, 85.0] {
        for phi in [0.0f32, 90.0, 200.0] {
            let wi = dir(theta, phi);
            let g = 2.0 / (1.0 + (1.0 + alpha2 * tan2(wi.z)).sqrt());
            let expected = 0.6 * INV_PI * wi.dot(n).max(0.0) * g;
            let got = tilted.eval(Vec3::Z, wi, TransportMode::Radiance).g;
            assert!((got - expected).abs() < 1e-5, "θ {theta} φ {phi}: {got} vs {expected}");
        }
    }
    // Without the shadowing function, G = 1.
    let xml = format!(
        r#"<bsdf type="normalmap"><rgb name="normalmap" value="0.65, 0.4, 1"/>
           <boolean name="use_shadowing_function" value="false"/>{diffuse}</bsdf>"#
    );
    let plain = bsdf_from_xml("3.0.0", &xml, "normalmap").unwrap().at(Vec2::ZERO).unwrap();
    let n = Vec3::new(0.3, -0.2, 1.0).normalize();
    let wi = dir(60.0, 30.0);
    assert!((plain.eval(Vec3::Z, wi, TransportMode::Radiance).g - 0.6 * INV_PI * wi.dot(n)).abs() < 1e-5);
    // A normal that `wo` sees from behind has its tangential part mirrored.
    let wo = Vec3::new(-0.95, 0.0, 0.31).normalize();
    let away = normal_mapped(Vec3::new(0.9, 0.0, 0.3), diffuse, wo);
    let Bsdf::NormalMap(m) = &away else { unreachable!() };
    assert!(m.tilted.frame.n.x < 0.0 && wo.dot(m.tilted.frame.n) > 0.0, "{:?}", m.tilted.frame.n);
}

#[test]
fn tilted_bsdfs_sample_as_their_pdf() {
    let n = Vec3::new(0.4, 0.25, 1.0);
    let cases = [
        ("diffuse", r#"<bsdf type="diffuse"/>"#),
        (
            "roughplastic",
            r#"<bsdf type="roughplastic"><string name="distribution" value="ggx"/><float name="alpha" value="0.3"/></bsdf>"#,
        ),
    ];
    let wos = [dir(20.0, 30.0), dir(65.0, 30.0), dir(50.0, 200.0)];
    let alpha = 0.01 / (cases.len() * wos.len()) as f64;
    for (name, nested) in cases {
        for wo in wos {
            assert_samples_match_pdf(&format!("normal-mapped {name}"), &normal_mapped(n, nested, wo), wo, alpha);
        }
    }
}
