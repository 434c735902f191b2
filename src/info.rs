//! What a loaded scene holds, for `foton info`: film and sampler, camera, integrator, shapes
//! and their triangles, BSDFs by kind, lights with their power, bounds and memory.
//!
//! ```text
//! $ foton info scenes/cornell-box.xml
//! scene       scenes/cornell-box.xml
//! film        256 × 256, box filter, EXR float32; 64 spp, seed 0, ldsampler
//! camera      perspective at (0, 1, 3.9)
//! integrator  path (max_depth = 16, rr_depth = 5)
//! shapes      8, 12 triangles
//!   0         mesh of 2 triangles, bsdf 0
//!   …
//!   5         sphere, centre (-0.42, 0.35, -0.35), radius 0.35, bsdf 4
//! bsdfs       6 (1 conductor, 1 dielectric, 4 diffuse)
//!   …
//! lights      1, total power (15.708, 15.708, 15.708) W
//!   area      on shape 7 (mesh of 2 triangles, area 0.25): radiance (20, 20, 20), power (15.708, 15.708, 15.708) W
//! bounds      (-1, -4.3711e-8, -1) to (1, 2, 1), bounding sphere radius 1.7321
//! memory      meshes 0.6 KiB, BVH and its primitive arrays 1.3 KiB
//! ```

use crate::film::Filter;
use crate::geometry::{Shape, ShapeKind};
use crate::image::ComponentFormat;
use crate::integrator;
use crate::light::Light;
use crate::math::Rgb;
use crate::mitsuba::Loaded;
use std::collections::BTreeMap;
use std::fmt::{self, Write};

/// A number to 5 significant digits (more for integers below 10⁶), without trailing zeros:
/// 20, 0.25, 888137, 1.2346e7.
pub(crate) fn num(x: f32) -> String {
    let a = x.abs();
    if a != 0.0 && !(1e-3..1e6).contains(&a) {
        return format!("{x:.4e}");
    }
    // Decimals for 5 significant digits.
    let decimals = if a == 0.0 { 0 } else { (4 - a.log10().floor() as i32).max(0) as usize };
    let s = format!("{x:.decimals$}");
    let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s };
    if s == "-0" { "0".into() } else { s }
}

/// RGB as "(r, g, b)", each to 5 significant digits.
pub(crate) fn rgb(c: Rgb) -> String {
    format!("({}, {}, {})", num(c.r), num(c.g), num(c.b))
}

/// A point or direction as "(x, y, z)", each to 5 significant digits.
pub(crate) fn triple(p: crate::math::Vec3) -> String {
    format!("({}, {}, {})", num(p.x), num(p.y), num(p.z))
}

/// Bytes as KiB or MiB.
fn bytes(n: usize) -> String {
    if n < 1 << 20 {
        format!("{:.1} KiB", n as f64 / 1024.0)
    } else {
        format!("{:.1} MiB", n as f64 / (1 << 20) as f64)
    }
}

/// A shape's kind and size.
pub(crate) fn shape(s: &Shape) -> String {
    match &s.kind {
        ShapeKind::Mesh(m) => format!("mesh of {} triangles", m.indices.len()),
        ShapeKind::Sphere { center, radius } => format!("sphere, centre {}, radius {}", triple(*center), num(*radius)),
        ShapeKind::Disk { .. } => "disk".to_string(),
        ShapeKind::Cylinder { .. } => "cylinder".to_string(),
    }
}

/// Memory of a mesh's arrays.
fn mesh_bytes(s: &Shape) -> usize {
    match &s.kind {
        ShapeKind::Mesh(m) => m.positions.len() * 12 + m.normals.len() * 12 + m.uvs.len() * 8 + m.indices.len() * 12,
        _ => 0,
    }
}

/// The report `foton info` prints for `loaded`.
pub struct SceneInfo<'a>(pub &'a Loaded);

/// Shapes listed one by one up to this many; beyond, only counted.
const LIST_AT_MOST: usize = 20;

impl fmt::Display for SceneInfo<'_> {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        let Loaded { scene, integrator: props } = self.0;
        let film = &scene.film;
        let filter = match film.filter {
            Filter::Box => "box filter".to_string(),
            Filter::Tent { radius } => format!("tent filter (radius {radius})"),
            Filter::Gaussian { stddev } => format!("Gaussian filter (stddev {stddev})"),
        };
        let format = match (film.ldr, film.component_format) {
            (Some(t), _) => match t.gamma {
                None => format!("8-bit sRGB, exposure {}", num(t.exposure)),
                Some(g) => format!("8-bit gamma {}, exposure {}", num(g), num(t.exposure)),
            },
            (None, ComponentFormat::Float16) => "float16".into(),
            (None, ComponentFormat::Float32) => "float32".into(),
        };
        writeln!(
            f,
            "film        {} × {}, {filter}, {} {format}; {} spp, seed {}, {}",
            film.width,
            film.height,
            film.file_extension.to_uppercase(),
            scene.spp,
            scene.seed,
            scene.pixel_sampler.name()
        )?;
        writeln!(f, "camera      perspective at {}", triple(scene.camera.origin))?;
        let mut line = format!("integrator  {}", props.plugin);
        let params: Vec<String> = props.entries().map(|(n, v)| format!("{n} = {}", v.short())).collect();
        if !params.is_empty() {
            write!(line, " ({})", params.join(", "))?;
        }
        if let Err(e) = integrator::create(props) {
            write!(line, " — cannot render: {e}")?;
        }
        writeln!(f, "{line}")?;

        let triangles: usize =
            scene.shapes.iter().map(|s| if let ShapeKind::Mesh(m) = &s.kind { m.indices.len() } else { 0 }).sum();
        writeln!(f, "shapes      {}, {triangles} triangles", scene.shapes.len())?;
        for (i, s) in scene.shapes.iter().enumerate().take(LIST_AT_MOST) {
            let light = if s.light.is_some() { ", emits" } else { "" };
            writeln!(f, "  {i:<4}      {}, bsdf {}{light}", shape(s), s.bsdf)?;
        }
        if scene.shapes.len() > LIST_AT_MOST {
            writeln!(f, "  … and {} more", scene.shapes.len() - LIST_AT_MOST)?;
        }

        let mut kinds: BTreeMap<&str, usize> = BTreeMap::new();
        for b in &scene.bsdfs {
            *kinds.entry(b.kind()).or_default() += 1;
        }
        let kinds: Vec<String> = kinds.iter().map(|(k, n)| format!("{n} {k}")).collect();
        writeln!(f, "bsdfs       {} ({})", scene.bsdfs.len(), kinds.join(", "))?;
        for (i, b) in scene.bsdfs.iter().enumerate().take(LIST_AT_MOST) {
            writeln!(f, "  {i:<4}      {}", b.describe())?;
        }
        if scene.bsdfs.len() > LIST_AT_MOST {
            writeln!(f, "  … and {} more", scene.bsdfs.len() - LIST_AT_MOST)?;
        }

        let radius = scene.bounds().bounding_sphere().1;
        let power = |l: &Light| l.power(&scene.shapes, radius);
        let total = scene.lights.iter().fold(Rgb::ZERO, |a, l| a + power(l));
        writeln!(f, "lights      {}, total power {} W", scene.lights.len(), rgb(total))?;
        for l in &scene.lights {
            let what = l.describe(&scene.shapes);
            writeln!(f, "  {what}, power {} W", rgb(power(l)))?;
        }

        let b = scene.bounds();
        writeln!(f, "bounds      {} to {}, bounding sphere radius {}", triple(b.min), triple(b.max), num(radius))?;
        let meshes: usize = scene.shapes.iter().map(mesh_bytes).sum();
        write!(
            f,
            "memory      meshes {}, BVH and its primitive arrays {}",
            bytes(meshes),
            bytes(scene.accel.memory_bytes())
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mitsuba::load_str;
    use std::collections::HashMap;

    #[test]
    fn reports_what_the_scene_holds() {
        let xml = r#"<scene version="3.0.0">
            <integrator type="path"><integer name="max_depth" value="4"/></integrator>
            <sensor type="perspective"><float name="fov" value="40"/>
                <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="16"/></film></sensor>
            <shape type="rectangle"><bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf>
                <emitter type="area"><rgb name="radiance" value="2"/></emitter></shape>
            <shape type="sphere"><float name="radius" value="0.5"/><bsdf type="dielectric"/></shape>
            <emitter type="point"><point name="position" x="0" y="1" z="0"/><rgb name="intensity" value="1"/></emitter>
        </scene>"#;
        let loaded = load_str(xml, "scene.xml", &HashMap::new()).unwrap();
        let text = SceneInfo(&loaded).to_string();
        // π L A = π · 2 · 4 = 25.133 for the 2 × 2 rectangle, 4π I = 12.566 for the point.
        for expect in [
            "film        32 × 16, Gaussian filter (stddev 0.5), EXR float32",
            "integrator  path (max_depth = 4)",
            "shapes      2, 2 triangles",
            "bsdfs       2 (1 dielectric, 1 diffuse)",
            "lights      2, total power (37.699, 37.699, 37.699) W",
            "area      on shape 0 (mesh of 2 triangles, area 4): radiance (2, 2, 2), power (25.133, 25.133, 25.133) W",
            "point     at (0, 1, 0): intensity (1, 1, 1) W/sr, power (12.566, 12.566, 12.566) W",
            "sphere, centre (0, 0, 0), radius 0.5, bsdf 1",
            "bounds      (-1, -1, -0.5) to (1, 1, 0.5)",
        ] {
            assert!(text.contains(expect), "missing {expect:?} in\n{text}");
        }
        assert!(!text.contains("cannot render"), "{text}");
    }

    #[test]
    fn numbers_have_five_significant_digits() {
        let cases = [
            (20.0, "20"),
            (0.249_999_99, "0.25"),
            (888_137.06, "888137"),
            (12_345_678.0, "1.2346e7"),
            (-4.371_139e-8, "-4.3711e-8"),
        ];
        for (x, text) in cases {
            assert_eq!(num(x), text);
        }
        assert_eq!((num(0.0), num(-0.0), num(1.5)), ("0".into(), "0".into(), "1.5".into()));
    }

    #[test]
    fn names_an_integrator_it_cannot_render() {
        let xml = r#"<scene version="3.0.0"><integrator type="guided"/></scene>"#;
        let loaded = load_str(xml, "scene.xml", &HashMap::new()).unwrap();
        let text = SceneInfo(&loaded).to_string();
        assert!(text.contains("integrator  guided — cannot render: "), "{text}");
        assert!(
            text.contains(
                "scene.xml:1:24: unknown integrator 'guided' (foton has: bdpt, path, photonmapper, pmpasses, ptracer, sppm, vcm;"
            ),
            "{text}"
        );
    }
}
