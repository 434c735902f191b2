//! BSDFs: closed forms, sampling against the pdf by a χ² test, and energy (white furnace).

use foton::bsdf::fresnel::fresnel_dielectric;
use foton::bsdf::{
    Bsdf, Conductor, Dielectric, Diffuse, DiffuseSides, Lobe, ThinDielectric, TransportMode, TwoSided, ior,
};
use foton::math::{INV_PI, PI, Rgb, Vec2, Vec3};
use foton::sampler::Sampler;

fn dir(theta_deg: f32, phi_deg: f32) -> Vec3 {
    let (t, p) = (theta_deg.to_radians(), phi_deg.to_radians());
    Vec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos())
}

fn diffuse(r: f32) -> Bsdf {
    Bsdf::Diffuse(Diffuse { reflectance: Rgb::splat(r) })
}

fn glass(eta: f32) -> Dielectric {
    Dielectric { eta, specular_reflectance: Rgb::ONE, specular_transmittance: Rgb::ONE }
}

// ---------------------------------------------------------------- closed forms

#[test]
fn diffuse_eval_is_albedo_over_pi_times_cosine_and_one_sided() {
    let b = Bsdf::Diffuse(Diffuse { reflectance: Rgb::new(0.2, 0.5, 0.8) });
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
            Bsdf::Conductor(Conductor { eta: Rgb::ZERO, k: Rgb::ONE, specular_reflectance: Rgb::ONE })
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
    let b = Bsdf::Conductor(Conductor { eta, k, specular_reflectance: Rgb::ONE });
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
    let b = Bsdf::ThinDielectric(ThinDielectric {
        eta: 1.5,
        specular_reflectance: Rgb::ONE,
        specular_transmittance: Rgb::ONE,
    });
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
    let mirror = Bsdf::Conductor(Conductor { eta: Rgb::ZERO, k: Rgb::ONE, specular_reflectance: Rgb::ONE });
    let (eta, k) = ior::conductor_ior("Cu").unwrap();
    let copper = Bsdf::Conductor(Conductor { eta, k, specular_reflectance: Rgb::ONE });
    let thin = Bsdf::ThinDielectric(ThinDielectric {
        eta: 1.5,
        specular_reflectance: Rgb::ONE,
        specular_transmittance: Rgb::ONE,
    });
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

/// χ² goodness of fit of directions drawn by `sample` against the density `pdf`.
fn chi2(mut sample: impl FnMut(f32, Vec2) -> Option<Vec3>, pdf: impl Fn(Vec3) -> f32, n: u32) -> f64 {
    const T: usize = 10;
    const P: usize = 20;
    let mut observed = vec![0.0f64; T * P];
    let mut s = Sampler::new(11, 0, 0);
    let bin = |v: Vec3| {
        let theta = v.z.clamp(-1.0, 1.0).acos();
        let phi = v.y.atan2(v.x).rem_euclid(2.0 * PI);
        let i = ((theta / PI * T as f32) as usize).min(T - 1);
        let j = ((phi / (2.0 * PI) * P as f32) as usize).min(P - 1);
        i * P + j
    };
    for _ in 0..n {
        let u = s.next_1d();
        if let Some(wi) = sample(u, s.next_2d()) {
            observed[bin(wi)] += 1.0;
        }
    }
    // Expected counts: n ∫_bin pdf sinθ dθ dφ, by a 16 × 16 midpoint rule per bin.
    const SUB: usize = 16;
    let mut expected = vec![0.0f64; T * P];
    for i in 0..T {
        for j in 0..P {
            let mut acc = 0.0f64;
            for a in 0..SUB {
                for c in 0..SUB {
                    let theta = (i as f32 + (a as f32 + 0.5) / SUB as f32) * PI / T as f32;
                    let phi = (j as f32 + (c as f32 + 0.5) / SUB as f32) * 2.0 * PI / P as f32;
                    let v = Vec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos());
                    acc += f64::from(pdf(v) * theta.sin());
                }
            }
            let d_area = f64::from(PI / T as f32) * f64::from(2.0 * PI / P as f32) / (SUB * SUB) as f64;
            expected[i * P + j] = acc * d_area * f64::from(n);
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
