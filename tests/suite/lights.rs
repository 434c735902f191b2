//! Lights against answers by hand: a diffuse plane under a point and a spot light, and a
//! diffuse sphere under a uniform environment (`constant`, and an `envmap` of one value).

use crate::common::render;
use foton::image::{ComponentFormat, Image};
use foton::math::Rgb;
use foton::mitsuba::load_str;
use std::collections::HashMap;

/// A camera at height 1 looking straight down at a diffuse (ρ = 0.5) floor 6 × 6 wide, through a
/// `res`² film with a box filter and a `fov`° field of view; direct light only (max_depth 2).
struct Floor {
    fov: f32,
    res: u32,
}

impl Floor {
    /// The scene with `emitter` added.
    fn xml(&self, emitter: &str) -> String {
        let Floor { fov, res } = self;
        format!(
            r#"<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="2"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="{fov}"/>
        <transform name="to_world"><lookat origin="0, 1, 0" target="0, 0, 0" up="0, 0, -1"/></transform>
        <film type="hdrfilm"><integer name="width" value="{res}"/><integer name="height" value="{res}"/><rfilter type="box"/></film>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world"><scale x="3" y="3" z="1"/><rotate x="1" angle="-90"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf>
    </shape>
    {emitter}
</scene>"#
        )
    }

    /// The floor point (x, z) seen through film position (s, t), in pixels: (i + 0.5, j + 0.5)
    /// is the centre of pixel (i, j), (i, j) and (i + 1, j + 1) the corners of its footprint.
    fn point(&self, s: f32, t: f32) -> (f32, f32) {
        let tan = (self.fov / 2.0).to_radians().tan();
        let n = self.res as f32;
        // The camera's x axis (the image's left) is world −x; its up is world −z.
        (-(1.0 - 2.0 * s / n) * tan, -(1.0 - 2.0 * t / n) * tan)
    }
}

#[test]
fn point_light_over_a_plane() {
    let (h, intensity) = (2.0f32, 3.0f32);
    let floor = Floor { fov: 40.0, res: 64 };
    let xml = floor.xml(&format!(
        r#"<emitter type="point"><point name="position" x="0" y="{h}" z="0"/><rgb name="intensity" value="{intensity}"/></emitter>"#
    ));
    let loaded = load_str(&xml, "scene.xml", &HashMap::new()).unwrap();
    let img = render(&loaded, 64, 1);
    let mut worst = 0.0f32;
    for j in (4..64).step_by(8) {
        for i in (4..64).step_by(8) {
            let (x, z) = floor.point(i as f32 + 0.5, j as f32 + 0.5);
            let d2 = x * x + z * z + h * h;
            let cos = h / d2.sqrt();
            // L = ρ/π · I cos θ / d². The pixel averages over its footprint; compare with the value at its centre.
            let expect = 0.5 / std::f32::consts::PI * intensity * cos / d2;
            let got = img.get(i, j).g;
            worst = worst.max((got / expect - 1.0).abs());
        }
    }
    // A pixel spans 0.011 units of floor: the radiance varies by < 0.1 % across it.
    assert!(worst < 0.002, "worst relative error {worst}");
}

#[test]
fn spot_light_cuts_off_at_its_angle() {
    // Spot at height 1 pointing down, I = 4, beam_width β = 5°, cutoff_angle c = 10°. The floor
    // point at distance r from the axis sees it at θ = atan r, d² = 1 + r², cos θ = 1/d:
    //   L(r) = ρ/π · I f(θ) cos θ / d² = ρ/π · I f(θ) / (1 + r²)^(3/2),
    // with Mitsuba's falloff f(θ) = 1 for θ ≤ β, (c − θ)/(c − β) for β < θ < c, 0 for θ ≥ c.
    let xml_spot = r#"<emitter type="spot"><rgb name="intensity" value="4"/>
            <float name="cutoff_angle" value="10"/><float name="beam_width" value="5"/>
            <transform name="to_world"><lookat origin="0, 1, 0" target="0, 0, 0" up="0, 0, 1"/></transform></emitter>"#;
    let radiance = |r: f64| {
        let (beam, cutoff) = (5f64.to_radians(), 10f64.to_radians());
        let f = ((cutoff - r.atan()) / (cutoff - beam)).clamp(0.0, 1.0);
        0.5 / std::f64::consts::PI * 4.0 * f / (1.0 + r * r).powf(1.5)
    };
    // The film spans θ ≤ 12° along its axes; a pixel spans 2 tan 12° / 256 = 0.0017 of floor,
    // < 0.1°, over which f changes by < 0.02.
    let floor = Floor { fov: 24.0, res: 256 };
    let loaded = load_str(&floor.xml(xml_spot), "scene.xml", &HashMap::new()).unwrap();
    let img = render(&loaded, 4, 1);
    // Row j's footprints span z ∈ [0, 1 px]; along it, either side of β, across the falloff band
    // and either side of c.
    let j = floor.res / 2;
    let tan = f64::from(floor.fov / 2.0).to_radians().tan();
    let mut wrong = Vec::new();
    for deg in [4.5f64, 4.9, 5.1, 5.5, 6.0, 6.5, 7.0, 7.5, 8.0, 8.5, 9.0, 9.5, 9.9, 10.1, 10.5] {
        // The pixel whose footprint holds x = tan θ (from x = −(1 − 2s/n) tan(fov/2)).
        let i = ((1.0 + deg.to_radians().tan() / tan) / 2.0 * f64::from(floor.res)) as u32;
        // Each sample sees one point of the footprint, and L decreases with r: the pixel's mean
        // lies between L at the footprint's farthest and nearest points, wherever the samples
        // fall. The slack, 10⁻⁴ of the on-axis L, covers f32 rounding.
        let (x0, z0) = floor.point(i as f32, j as f32);
        let (x1, z1) = floor.point(i as f32 + 1.0, j as f32 + 1.0);
        let near = f64::from(x0).hypot(f64::from(z0));
        let far = f64::from(x1).hypot(f64::from(z1));
        let (lo, hi, slack) = (radiance(far), radiance(near), 1e-4 * radiance(0.0));
        let got = f64::from(img.get(i, j).r);
        if !(lo - slack..=hi + slack).contains(&got) {
            wrong
                .push(format!("θ = {deg}°: pixel ({i}, {j}) has {got:.5}, Mitsuba's falloff gives [{lo:.5}, {hi:.5}]"));
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

/// How many standard errors the mean radiance of a diffuse sphere (ρ = 0.5) under a uniform
/// environment of radiance `le` lies from ρ · 1 = 0.5, the answer for `le` = 1: a `constant`
/// emitter, or with `map` an `envmap` whose every pixel is `le`, rendered by `integrator`.
fn sphere_under_environment(le: f32, map: bool, integrator: &str) -> f64 {
    let emitter = if map {
        let dir = std::env::temp_dir().join(format!("foton-envmap-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(format!("uniform-{le}.exr"));
        let image = Image { width: 16, height: 9, data: vec![Rgb::splat(le); 16 * 9] };
        image.write(&path, ComponentFormat::Float32).unwrap();
        format!(r#"<emitter type="envmap"><string name="filename" value="{}"/></emitter>"#, path.display())
    } else {
        format!(r#"<emitter type="constant"><rgb name="radiance" value="{le}"/></emitter>"#)
    };
    // The sphere is convex (it never sees itself): it reflects exactly ρ · le everywhere, and the
    // background shows the environment, le.
    let xml = format!(
        r#"<scene version="3.0.0">
        <integrator type="{integrator}"/>
        <sensor type="perspective">
            <float name="fov" value="30"/>
            <transform name="to_world"><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
            <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="32"/><rfilter type="box"/></film>
        </sensor>
        {emitter}
        <shape type="sphere"><float name="radius" value="1"/>
            <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf></shape>
    </scene>"#
    );
    let loaded = load_str(&xml, "scene.xml", &HashMap::new()).unwrap();
    let (a, b) = (render(&loaded, 64, 1), render(&loaded, 64, 2));
    assert!((a.get(0, 0).g - le).abs() < 1e-6, "background");
    // From the camera at distance 5 the unit sphere fills the cone of half-angle asin(1/5): on the
    // image plane at distance 1, the disk of radius tan(asin(1/5)) = 1/√24; the film spans
    // ±tan 15°. Keep the pixels whose farthest corner lies inside the disk.
    let (n, half) = (32.0, 15f64.to_radians().tan());
    let plane = |k: u32| (2.0 * f64::from(k) / n - 1.0) * half;
    let mut on = Vec::new();
    for j in 0..32 {
        for i in 0..32 {
            let x = plane(i).abs().max(plane(i + 1).abs());
            let y = plane(j).abs().max(plane(j + 1).abs());
            if x * x + y * y < 1.0 / 24.0 {
                on.push((f64::from(a.get(i, j).g), f64::from(b.get(i, j).g)));
            }
        }
    }
    // The disk covers 466 pixels' area, 424 pixels wholly.
    assert!(on.len() > 400, "{} pixels on the sphere", on.len());
    // One render's pixel variance, averaged over the N pixels: σ² = mean((a − b)²)/2. The mean of
    // the 2N values has standard error √(σ² / 2N).
    let count = on.len() as f64;
    let mean = on.iter().map(|(p, q)| p + q).sum::<f64>() / (2.0 * count);
    let var = on.iter().map(|(p, q)| (p - q) * (p - q)).sum::<f64>() / (2.0 * count);
    let se = (var / (2.0 * count)).sqrt();
    eprintln!("{integrator}, environment {le}: sphere mean {mean} over {count} pixels, standard error {se}");
    (mean - 0.5) / se
}

#[test]
fn uniform_environment_on_a_diffuse_sphere() {
    // A normal deviate exceeds 4.5 with probability 7 · 10⁻⁶; the same check rejects an
    // environment 2 % too bright. The uniform envmap is sampled by its own distribution (∝ sin θ
    // per cell), not uniformly, and must give the same answer. `bdpt` also starts light
    // subpaths from the environment (on the bounding sphere's disk) and weighs them against
    // the light samples and the camera paths that escape.
    for integrator in ["path", "bdpt"] {
        for map in [false, true] {
            let z = sphere_under_environment(1.0, map, integrator);
            assert!(z.abs() < 4.5, "{integrator}, envmap {map}: the sphere's mean lies {z} standard errors from 0.5");
            let z = sphere_under_environment(1.02, map, integrator);
            assert!(
                z.abs() > 4.5,
                "{integrator}, envmap {map}: an environment of 1.02 passes, only {z} standard errors from 0.5"
            );
        }
    }
}

#[test]
fn directional_light_on_a_plane() {
    // Parallel light of irradiance E = 3 at θ = 30° from the floor's normal: L = ρ/π E cos θ
    // at every floor point, the same whether the direction is given or follows from to_world
    // (its local +z), and nothing from below the floor. One delta light, direct light only: each
    // sample gives exactly that, so the pixels equal it to rounding.
    let floor = Floor { fov: 40.0, res: 64 };
    let expect = 0.5 / std::f32::consts::PI * 3.0 * 30f32.to_radians().cos();
    let lights = [
        r#"<emitter type="directional"><vector name="direction" x="0.5" y="-0.8660254" z="0"/><rgb name="irradiance" value="3"/></emitter>"#,
        r#"<emitter type="directional"><rgb name="irradiance" value="3"/><transform name="to_world">
            <lookat origin="0, 0, 0" target="0.5, -0.8660254, 0" up="0, 0, 1"/></transform></emitter>"#,
    ];
    for light in lights {
        let loaded = load_str(&floor.xml(light), "scene.xml", &HashMap::new()).unwrap();
        let img = render(&loaded, 4, 1);
        for p in &img.data {
            assert!((p.g / expect - 1.0).abs() < 1e-5, "{} vs {expect}", p.g);
        }
    }
    let below = r#"<emitter type="directional"><vector name="direction" x="0" y="1" z="0"/></emitter>"#;
    let img = render(&load_str(&floor.xml(below), "scene.xml", &HashMap::new()).unwrap(), 1, 1);
    assert!(img.data.iter().all(|p| p.is_black()), "light from below the floor");
    // Both ways of giving the direction, or a zero one, are errors.
    for (bad, message) in [
        (
            r#"<emitter type="directional"><vector name="direction" x="0" y="-1" z="0"/><transform name="to_world"><rotate x="1" angle="90"/></transform></emitter>"#,
            "give either 'direction' or 'to_world', not both",
        ),
        (
            r#"<emitter type="directional"><vector name="direction" x="0" y="0" z="0"/></emitter>"#,
            "finite, non-zero vector",
        ),
    ] {
        let Err(e) = load_str(&floor.xml(bad), "scene.xml", &HashMap::new()) else { panic!("{bad} loaded") };
        let e = e.to_string();
        assert!(e.contains(message), "{e}");
    }
}
