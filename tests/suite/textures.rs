//! Textures: `bitmap` (PNG, JPEG, EXR) and `checkerboard` read from scene files and looked up
//! through the BSDF at a hit, and broken image files refused with the place that names them.

use foton::bsdf::Bsdf;
use foton::math::{Rgb, Vec2};
use foton::mitsuba::load;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// A fresh directory for one test's files.
fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("foton-textures-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A scene with one rectangle whose diffuse reflectance is the texture `texture` (XML).
fn scene_with(dir: &Path, texture: &str) -> Result<foton::mitsuba::Loaded, String> {
    let xml = format!(
        r#"<scene version="3.0.0">
    <shape type="rectangle"><bsdf type="diffuse">{texture}</bsdf></shape>
</scene>"#
    );
    let path = dir.join("scene.xml");
    std::fs::write(&path, xml).unwrap();
    load(&path, &HashMap::new()).map_err(|e| e.to_string())
}

/// The rectangle's reflectance at `uv`.
fn reflectance(loaded: &foton::mitsuba::Loaded, uv: Vec2) -> Rgb {
    match loaded.scene.bsdfs[0].at(uv) {
        Some(Bsdf::Diffuse(d)) => d.reflectance,
        other => panic!("not a textured diffuse BSDF: {other:?}"),
    }
}

/// A 4 × 2 8-bit image: a ramp along x, the second row a different colour.
fn pixels() -> Vec<[u8; 3]> {
    vec![[0, 0, 0], [64, 64, 64], [128, 128, 128], [255, 255, 255], [255, 0, 0], [0, 255, 0], [0, 0, 255], [10, 20, 30]]
}

fn srgb(v: u8) -> f32 {
    let c = f32::from(v) / 255.0;
    if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
}

#[test]
fn png_and_jpeg_bitmaps_are_decoded_from_srgb_unless_raw() {
    let d = dir("formats");
    let img = image::RgbImage::from_fn(4, 2, |x, y| image::Rgb(pixels()[(y * 4 + x) as usize]));
    img.save(d.join("t.png")).unwrap();
    let tex = |file: &str, extra: &str| {
        format!(
            r#"<texture type="bitmap" name="reflectance"><string name="filename" value="{file}"/>
               <string name="filter_type" value="nearest"/>{extra}</texture>"#
        )
    };
    let loaded = scene_with(&d, &tex("t.png", "")).unwrap();
    for (i, p) in pixels().iter().enumerate() {
        let uv = Vec2::new((i % 4) as f32 / 4.0 + 0.125, (i / 4) as f32 / 2.0 + 0.25);
        let r = reflectance(&loaded, uv);
        assert!((r.r - srgb(p[0])).abs() < 1e-6 && (r.b - srgb(p[2])).abs() < 1e-6, "pixel {i}: {r:?}");
    }
    let raw = scene_with(&d, &tex("t.png", r#"<boolean name="raw" value="true"/>"#)).unwrap();
    assert!((reflectance(&raw, Vec2::new(0.625, 0.25)).g - 128.0 / 255.0).abs() < 1e-6);
    // JPEG is lossy: a flat 16 × 16 image keeps its value.
    image::RgbImage::from_pixel(16, 16, image::Rgb([200, 100, 50])).save(d.join("t.jpg")).unwrap();
    let jpeg = scene_with(&d, &tex("t.jpg", "")).unwrap();
    let r = reflectance(&jpeg, Vec2::new(0.5, 0.5));
    assert!((r.r - srgb(200)).abs() < 0.02 && (r.b - srgb(50)).abs() < 0.02, "{r:?}");
}

#[test]
fn bilinear_lookup_and_to_uv() {
    let d = dir("bilinear");
    let img = image::RgbImage::from_fn(4, 2, |x, y| image::Rgb(pixels()[(y * 4 + x) as usize]));
    img.save(d.join("t.png")).unwrap();
    let loaded = scene_with(
        &d,
        r#"<texture type="bitmap" name="reflectance"><string name="filename" value="t.png"/>
           <boolean name="raw" value="true"/><string name="wrap_mode" value="clamp"/>
           <transform name="to_uv"><scale x="0.5" y="1"/></transform></texture>"#,
    )
    .unwrap();
    // u = 0.5 → 0.25 after to_uv: halfway between pixel centres 0.125 and 0.375 of row 0.
    let r = reflectance(&loaded, Vec2::new(0.5, 0.25));
    assert!((r.g - 0.5 * 64.0 / 255.0).abs() < 1e-6, "{r:?}");
}

#[test]
fn checkerboard_by_reference() {
    let d = dir("checker");
    let xml = r#"<scene version="3.0.0">
    <texture type="checkerboard" id="c"><rgb name="color0" value="0.9"/><rgb name="color1" value="0.1"/></texture>
    <shape type="rectangle"><bsdf type="diffuse"><ref name="reflectance" id="c"/></bsdf></shape>
</scene>"#;
    std::fs::write(d.join("scene.xml"), xml).unwrap();
    let loaded = load(&d.join("scene.xml"), &HashMap::new()).unwrap();
    assert_eq!(reflectance(&loaded, Vec2::new(0.25, 0.25)).g, 0.9);
    assert_eq!(reflectance(&loaded, Vec2::new(0.75, 0.25)).g, 0.1);
}

#[test]
fn broken_images_and_misplaced_textures_are_refused_by_place() {
    let d = dir("broken");
    let img = image::RgbImage::from_pixel(8, 8, image::Rgb([1, 2, 3]));
    img.save(d.join("ok.png")).unwrap();
    let bytes = std::fs::read(d.join("ok.png")).unwrap();
    std::fs::write(d.join("cut.png"), &bytes[..bytes.len() / 2]).unwrap();
    // A PNG whose header claims 100 000 × 100 000 pixels, with a valid checksum.
    let mut huge = bytes.clone();
    huge[16..20].copy_from_slice(&100_000u32.to_be_bytes());
    huge[20..24].copy_from_slice(&100_000u32.to_be_bytes());
    let mut crc = flate2::Crc::new();
    crc.update(&huge[12..29]);
    huge[29..33].copy_from_slice(&crc.sum().to_be_bytes());
    std::fs::write(d.join("huge.png"), &huge).unwrap();
    std::fs::write(d.join("noise.jpg"), b"\xff\xd8\xff\xe0 not really a jpeg").unwrap();
    // A JPEG whose frame header (SOF0: FF C0, length, precision, height, width) claims 8000²,
    // fewer pixels than foton's limit but far more than its few hundred bytes could hold.
    img.save(d.join("ok.jpg")).unwrap();
    let mut liar = std::fs::read(d.join("ok.jpg")).unwrap();
    let sof = liar.windows(2).position(|w| w == [0xff, 0xc0]).expect("a baseline JPEG");
    liar[sof + 5..sof + 7].copy_from_slice(&8000u16.to_be_bytes());
    liar[sof + 7..sof + 9].copy_from_slice(&8000u16.to_be_bytes());
    std::fs::write(d.join("liar.jpg"), &liar).unwrap();
    let bitmap = |f: &str| {
        format!(r#"<texture type="bitmap" name="reflectance"><string name="filename" value="{f}"/></texture>"#)
    };
    for file in ["cut.png", "huge.png", "noise.jpg", "liar.jpg", "missing.png", "."] {
        let e = scene_with(&d, &bitmap(file)).err().unwrap_or_else(|| panic!("{file} loaded"));
        eprintln!("{file}: {e}");
        assert!(e.contains("scene.xml:2:") && e.contains(file) && !e.contains('\n'), "{file}: {e}");
        if file == "huge.png" {
            assert!(e.contains("100000 × 100000 pixels is more than the 67108864 foton reads"), "{file}: {e}");
        }
        if file == "liar.jpg" {
            assert!(e.contains("declares 8000 × 8000 pixels, more than a file of"), "{file}: {e}");
        }
    }
    // Textures where the plugin takes none, and one without the parameter's name.
    for (plugin, param, message) in [
        ("dielectric", "int_ior", "cannot contain a <texture>"),
        ("roughplastic", "alpha", "roughness cannot be a texture here"),
    ] {
        let xml = format!(
            r#"<scene version="3.0.0"><shape type="rectangle"><bsdf type="{plugin}">{}</bsdf></shape></scene>"#,
            bitmap("ok.png").replace("reflectance", param)
        );
        std::fs::write(d.join("scene.xml"), xml).unwrap();
        let e = load(&d.join("scene.xml"), &HashMap::new()).unwrap_err().to_string();
        assert!(e.contains(message), "{plugin} {param}: {e}");
    }
    let xml = r#"<scene version="3.0.0"><shape type="rectangle"><bsdf type="diffuse">
        <texture type="checkerboard"/></bsdf></shape></scene>"#;
    std::fs::write(d.join("scene.xml"), xml).unwrap();
    let e = load(&d.join("scene.xml"), &HashMap::new()).unwrap_err().to_string();
    assert!(e.contains("needs the name of the parameter"), "{e}");
}

#[test]
fn blendbsdf_weight_may_be_a_texture() {
    let d = dir("blend");
    let xml = r#"<scene version="3.0.0">
    <shape type="rectangle"><bsdf type="blendbsdf">
        <texture type="checkerboard" name="weight"><rgb name="color0" value="1"/><rgb name="color1" value="0"/></texture>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.2"/></bsdf>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.8"/></bsdf>
    </bsdf></shape>
</scene>"#;
    std::fs::write(d.join("scene.xml"), xml).unwrap();
    let loaded = load(&d.join("scene.xml"), &HashMap::new()).unwrap();
    let (wo, wi) = (foton::math::Vec3::Z, foton::math::Vec3::Z);
    let f = |uv: Vec2| loaded.scene.bsdfs[0].at(uv).unwrap().eval(wo, wi, foton::bsdf::TransportMode::Radiance).g;
    // Weight 1 (color0) is all the second BSDF, weight 0 the first: f cos = ρ/π at the normal.
    assert!((f(Vec2::new(0.25, 0.25)) - 0.8 / std::f32::consts::PI).abs() < 1e-6);
    assert!((f(Vec2::new(0.75, 0.25)) - 0.2 / std::f32::consts::PI).abs() < 1e-6);
    // One BSDF is not enough.
    let xml = r#"<scene version="3.0.0"><shape type="rectangle"><bsdf type="blendbsdf"><bsdf type="diffuse"/></bsdf></shape></scene>"#;
    std::fs::write(d.join("scene.xml"), xml).unwrap();
    let e = load(&d.join("scene.xml"), &HashMap::new()).unwrap_err().to_string();
    assert!(e.contains("blendbsdf needs two BSDFs, not 1"), "{e}");
}

/// The BSDF of the one rectangle in a scene whose `<bsdf>` holds `inner`.
fn bsdf_of(d: &Path, plugin: &str, inner: &str) -> Bsdf {
    let xml = format!(
        r#"<scene version="3.0.0"><shape type="rectangle"><bsdf type="{plugin}">{inner}</bsdf></shape></scene>"#
    );
    std::fs::write(d.join("scene.xml"), xml).unwrap();
    let loaded = load(&d.join("scene.xml"), &HashMap::new()).unwrap_or_else(|e| panic!("{plugin}: {e}"));
    loaded.scene.bsdfs[0].clone()
}

#[test]
fn every_textured_bsdf_parameter_is_the_constant_it_holds_at_each_point() {
    use foton::bsdf::TransportMode;
    use foton::math::Vec3;
    let d = dir("params");
    // color0 covers (0.25, 0.25), color1 (0.75, 0.25).
    let (a, b) = ("0.3, 0.6, 0.9", "0.7, 0.2, 0.4");
    let (fa, fb) = ("0.15", "0.45");
    let cases: &[(&str, &str, &str, &str, &str)] = &[
        // (plugin, parameter, its two values, other properties)
        ("conductor", "specular_reflectance", a, b, r#"<string name="material" value="Au"/>"#),
        ("roughconductor", "specular_reflectance", a, b, r#"<string name="distribution" value="ggx"/>"#),
        ("roughconductor", "alpha", fa, fb, r#"<string name="material" value="Cu"/>"#),
        ("roughconductor", "alpha_u", fa, fb, r#"<float name="alpha_v" value="0.05"/>"#),
        ("plastic", "diffuse_reflectance", a, b, ""),
        ("plastic", "specular_reflectance", a, b, ""),
        ("roughplastic", "diffuse_reflectance", a, b, r#"<float name="alpha" value="0.2"/>"#),
        ("roughplastic", "specular_reflectance", a, b, ""),
        ("dielectric", "specular_reflectance", a, b, ""),
        ("dielectric", "specular_transmittance", a, b, ""),
        ("thindielectric", "specular_transmittance", a, b, ""),
        ("roughdielectric", "specular_reflectance", a, b, ""),
        ("roughdielectric", "specular_transmittance", a, b, r#"<string name="distribution" value="ggx"/>"#),
        ("roughdielectric", "alpha", fa, fb, ""),
    ];
    let dirs = [Vec3::new(0.3, 0.1, 0.95), Vec3::new(-0.6, 0.2, 0.77), Vec3::new(0.1, -0.5, -0.86)];
    for &(plugin, param, v0, v1, rest) in cases {
        let float = !v0.contains(',');
        let value = |v: &str| {
            let tag = if float { "float" } else { "rgb" };
            format!(r#"<{tag} name="{param}" value="{v}"/>"#)
        };
        let textured = bsdf_of(
            &d,
            plugin,
            &format!(
                r#"<texture type="checkerboard" name="{param}"><rgb name="color0" value="{v0}"/>
                   <rgb name="color1" value="{v1}"/></texture>{rest}"#
            ),
        );
        for (uv, v) in [(Vec2::new(0.25, 0.25), v0), (Vec2::new(0.75, 0.25), v1)] {
            let constant = bsdf_of(&d, plugin, &format!("{}{rest}", value(v)));
            // A constant BSDF has nothing to look up, unless its roughness is anisotropic: that
            // is turned to each point's ∂p/∂u.
            let constant = match constant.at(uv) {
                None => constant,
                Some(c) if param == "alpha_u" => c,
                Some(_) => panic!("{plugin}: a constant BSDF has nothing to look up"),
            };
            let here = textured.at(uv).unwrap_or_else(|| panic!("{plugin} {param}: the texture is not looked up"));
            let close = |x: Rgb, y: Rgb, what: &str| {
                let err = (x - y).map(f32::abs).max_component();
                assert!(err <= 1e-5 * (1.0 + y.max_component()), "{plugin} {param} {what} at {uv:?}: {x:?} vs {y:?}");
            };
            for &wo in &dirs {
                for &wi in &dirs {
                    for mode in [TransportMode::Radiance, TransportMode::Importance] {
                        close(here.eval(wo, wi, mode), constant.eval(wo, wi, mode), "eval");
                    }
                }
                // The plastics weigh their lobes by the texture's mean (as Mitsuba 3): their
                // sampling differs from the constant's by design.
                if !plugin.ends_with("plastic") {
                    for &wi in &dirs {
                        let (p, q) = (here.pdf(wo, wi), constant.pdf(wo, wi));
                        close(Rgb::splat(p), Rgb::splat(q), "pdf");
                    }
                    for (u_lobe, u) in [(0.02, Vec2::new(0.3, 0.7)), (0.97, Vec2::new(0.8, 0.1))] {
                        let s = here.sample(wo, u_lobe, u, TransportMode::Radiance);
                        let t = constant.sample(wo, u_lobe, u, TransportMode::Radiance);
                        match (s, t) {
                            (Some(s), Some(t)) => {
                                close(s.weight, t.weight, "sample weight");
                                assert!((s.wi - t.wi).length() < 1e-5, "{plugin} {param}: sampled direction");
                            }
                            (None, None) => {}
                            _ => panic!("{plugin} {param}: one of the two samples failed"),
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn bumpmap_tilts_the_normal_against_the_slope_of_its_height() {
    let d = dir("bump");
    // A ramp along x: 16 pixels, value 16 x / 255 (raw), so ∂h/∂u = 16 · 16 / 255 inside.
    let img = image::GrayImage::from_fn(16, 4, |x, _| image::Luma([(x * 16) as u8]));
    img.save(d.join("ramp.png")).unwrap();
    let bump = |scale: f32| {
        bsdf_of(
            &d,
            "bumpmap",
            &format!(
                r#"<texture type="bitmap" name="h"><string name="filename" value="ramp.png"/>
                   <boolean name="raw" value="true"/></texture><float name="scale" value="{scale}"/>
                   <bsdf type="diffuse"/>"#
            ),
        )
    };
    let slope = 16.0 * 16.0 / 255.0;
    for scale in [0.0f32, 0.5, 2.0] {
        let b = bump(scale).at(Vec2::new(0.5, 0.5)).unwrap();
        let Bsdf::BumpMap(m) = &b else { unreachable!() };
        // ∂p/∂u' = (1, 0, g), ∂p/∂v' = (0, 1, 0): n' ∝ (−g, 0, 1).
        let expected = foton::math::Vec3::new(-scale * slope, 0.0, 1.0).normalize();
        assert!((m.tilted.frame.n - expected).length() < 1e-4, "scale {scale}: {:?} vs {expected:?}", m.tilted.frame.n);
    }
    // The height must be a bitmap; one BSDF and one texture.
    let xml = r#"<scene version="3.0.0"><shape type="rectangle"><bsdf type="bumpmap">
        <texture type="checkerboard"/><bsdf type="diffuse"/></bsdf></shape></scene>"#;
    std::fs::write(d.join("scene.xml"), xml).unwrap();
    let e = load(&d.join("scene.xml"), &HashMap::new()).unwrap_err().to_string();
    assert!(e.contains("must be a bitmap"), "{e}");
    let xml = r#"<scene version="3.0.0"><shape type="rectangle"><bsdf type="bumpmap"><bsdf type="diffuse"/></bsdf></shape></scene>"#;
    std::fs::write(d.join("scene.xml"), xml).unwrap();
    let e = load(&d.join("scene.xml"), &HashMap::new()).unwrap_err().to_string();
    assert!(e.contains("needs one BSDF and one texture"), "{e}");
}
