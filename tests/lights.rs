//! Lights against answers by hand: a diffuse plane under a point and a spot light, and a
//! diffuse sphere under a uniform environment.

mod common;
use common::render;
use foton::mitsuba::load_str;
use std::collections::HashMap;

/// A camera at height 1 looking straight down at a diffuse (ρ = 0.5) floor 6 × 6 wide, 64² px,
/// 40° field of view, direct light only (max_depth 2), with `emitter` added.
fn floor_scene(emitter: &str) -> String {
    format!(
        r#"<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="2"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0, 1, 0" target="0, 0, 0" up="0, 0, -1"/></transform>
        <film type="hdrfilm"><integer name="width" value="64"/><integer name="height" value="64"/><rfilter type="box"/></film>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world"><scale x="3" y="3" z="1"/><rotate x="1" angle="-90"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf>
    </shape>
    {emitter}
</scene>"#
    )
}

/// The floor point (x, z) seen through the centre of pixel (i, j) of the 64² image.
fn floor_point(i: u32, j: u32) -> (f32, f32) {
    let t = (20f32).to_radians().tan();
    let (u, v) = ((i as f32 + 0.5) / 64.0, (j as f32 + 0.5) / 64.0);
    // The camera's x axis (the image's left) is world −x; its up is world −z.
    (-(1.0 - 2.0 * u) * t, -(1.0 - 2.0 * v) * t)
}

#[test]
fn point_light_over_a_plane() {
    let (h, intensity) = (2.0f32, 3.0f32);
    let xml = floor_scene(&format!(
        r#"<emitter type="point"><point name="position" x="0" y="{h}" z="0"/><rgb name="intensity" value="{intensity}"/></emitter>"#
    ));
    let loaded = load_str(&xml, "scene.xml", &HashMap::new()).unwrap();
    let img = render(&loaded, 64, 1);
    let mut worst = 0.0f32;
    for j in (4..64).step_by(8) {
        for i in (4..64).step_by(8) {
            let (x, z) = floor_point(i, j);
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
    // Spot at height 1 pointing down, cutoff 10°, beam 5°: full intensity within tan 5° ≈ 0.087
    // of the centre, nothing beyond tan 10° ≈ 0.176.
    let xml = floor_scene(
        r#"<emitter type="spot"><rgb name="intensity" value="4"/>
            <float name="cutoff_angle" value="10"/><float name="beam_width" value="5"/>
            <transform name="to_world"><lookat origin="0, 1, 0" target="0, 0, 0" up="0, 0, 1"/></transform></emitter>"#,
    );
    let loaded = load_str(&xml, "scene.xml", &HashMap::new()).unwrap();
    let img = render(&loaded, 16, 1);
    for (i, j) in [(31, 31), (32, 32), (31, 33)] {
        let (x, z) = floor_point(i, j);
        let d2 = x * x + z * z + 1.0;
        let expect = 0.5 / std::f32::consts::PI * 4.0 / d2 * (1.0 / d2.sqrt());
        assert!((img.get(i, j).r / expect - 1.0).abs() < 0.002, "inside the beam at ({i}, {j})");
    }
    for (i, j) in [(5, 5), (60, 32), (32, 2)] {
        assert_eq!(img.get(i, j).r, 0.0, "outside the cone at ({i}, {j})");
    }
}

#[test]
fn uniform_environment_on_a_diffuse_sphere() {
    // A convex diffuse sphere (ρ = 0.5) under uniform radiance 1 reflects exactly ρ · 1 = 0.5
    // everywhere (it never sees itself); the background shows the environment, 1.
    let xml = r#"<scene version="3.0.0">
        <integrator type="path"/>
        <sensor type="perspective">
            <float name="fov" value="30"/>
            <transform name="to_world"><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
            <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="32"/><rfilter type="box"/></film>
        </sensor>
        <emitter type="constant"><rgb name="radiance" value="1"/></emitter>
        <shape type="sphere"><float name="radius" value="1"/>
            <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf></shape>
    </scene>"#;
    let loaded = load_str(xml, "scene.xml", &HashMap::new()).unwrap();
    let img = render(&loaded, 256, 3);
    assert!((img.get(0, 0).g - 1.0).abs() < 1e-6, "background");
    // Centre 4 × 4 pixels: all on the sphere. Per pixel σ ≈ 0.5/√256 (MIS of two strategies
    // keeps it below that); the mean of 16 pixels is within 5σ/4 of 0.5.
    let mut sum = 0.0;
    for j in 14..18 {
        for i in 14..18 {
            sum += img.get(i, j).g;
        }
    }
    let mean = sum / 16.0;
    assert!((mean - 0.5).abs() < 5.0 * 0.5 / 16.0 / 4.0, "sphere mean {mean}");
}
