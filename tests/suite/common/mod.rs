//! Helpers shared by the integration tests: loading the scenes that ship with the tests (or the
//! public ones in ../shared/scenes), rendering them, and the noise statistics of the
//! reference images.
#![allow(dead_code)]

pub mod judge;
pub mod meshes;

use foton::image::{Comparison, Image, compare};
use foton::integrator::{self, RenderOptions};
use foton::mitsuba::{self, Loaded};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// tests/scenes/NAME/scene.xml, which ships with foton.
pub fn test_scene(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes").join(name)
}

/// The environment variable that turns every skip into a failure (`.ci/run` sets it, where
/// ../shared and a CPU with several SIMD levels are expected).
pub const NO_SKIP: &str = "FOTON_NO_SKIP";

/// Reports that a test skipped part of its work and why. The line goes straight to the
/// process's stderr, past the test runner's capture, so that it shows in the summary of a
/// passing run; with `FOTON_NO_SKIP` set to anything but `0` the skip fails the test instead.
pub fn skip(what: &str) {
    use std::io::Write;
    if std::env::var_os(NO_SKIP).is_some_and(|v| v != "0") {
        panic!("{what} ({NO_SKIP} is set, so this skip is a failure)");
    }
    // Errors writing to stderr are not the test's concern.
    let _ = writeln!(std::io::stderr().lock(), "SKIPPED: {what}");
}

/// ../shared/scenes, or `None` (and a skip, see [`skip`]) when absent.
pub fn shared_root() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/scenes");
    if p.is_dir() {
        Some(p)
    } else {
        skip(&format!("{} is absent (public scenes are not shipped with foton)", p.display()));
        None
    }
}

/// ../shared/scenes/NAME, or `None` (and a skip, see [`skip`]) when absent.
pub fn shared_scene(name: &str) -> Option<PathBuf> {
    let p = shared_root()?.join(name);
    if p.is_dir() {
        Some(p)
    } else {
        skip(&format!("{} is absent (public scenes are not shipped with foton)", p.display()));
        None
    }
}

/// Loads a scene with `-D` style defines.
pub fn load(path: &Path, defines: &[(&str, &str)]) -> Loaded {
    let d: HashMap<String, String> = defines.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
    mitsuba::load(path, &d).unwrap_or_else(|e| panic!("{e}"))
}

/// Renders with the scene's own integrator at `spp` samples and `seed`.
pub fn render(loaded: &Loaded, spp: u32, seed: u64) -> Image {
    let integrator = integrator::create(&loaded.integrator).unwrap_or_else(|e| panic!("{e}"));
    integrator.render(&loaded.scene, &RenderOptions::new(spp, seed)).image
}

/// `loaded` with the integrator `name` in place of its own, taking over the integer
/// parameters `keep` from it.
pub fn with_integrator(mut loaded: foton::mitsuba::Loaded, name: &str, keep: &[&str]) -> foton::mitsuba::Loaded {
    let mut props = loaded.integrator.empty_like(name);
    for &k in keep {
        let v = loaded.integrator.get_int(k, 0).unwrap();
        props.set(k, foton::props::Value::Integer(v), loaded.integrator.loc.clone());
    }
    loaded.integrator = props;
    loaded
}

/// The reference's `rmse_between_halves` from its ref.json.
pub fn ref_rmse_between_halves(dir: &Path) -> f64 {
    let text = std::fs::read_to_string(dir.join("ref.json")).expect("ref.json");
    let key = "\"rmse_between_halves\":";
    let at = text.find(key).expect("rmse_between_halves in ref.json") + key.len();
    let rest = text[at..].trim_start();
    let end = rest.find([',', '\n', '}']).unwrap();
    rest[..end].trim().parse().expect("a number")
}

/// Reads dir/ref.exr.
pub fn reference(dir: &Path) -> Image {
    Image::read(&dir.join("ref.exr")).expect("ref.exr")
}

/// Compares, panicking on a size mismatch.
pub fn cmp(a: &Image, b: &Image) -> Comparison {
    compare(a, b).expect("images of the same size")
}

/// The mean of `v` and its standard error, from the sample variance (n − 1).
pub fn mean_and_se(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// The pixels in which the camera sees an emitter: one of 4 × 4 rays through the pixel meets an
/// emitting shape.
pub fn emitters_seen(scene: &foton::scene::Scene) -> Vec<bool> {
    shapes_seen(scene, |scene, si| scene.shapes[si.shape as usize].light.is_some())
}

/// The pixels where the camera sees, at any of 16 positions within the pixel, a surface for
/// which `pred` holds.
pub fn shapes_seen(
    scene: &foton::scene::Scene,
    pred: impl Fn(&foton::scene::Scene, &foton::geometry::SurfaceInteraction) -> bool,
) -> Vec<bool> {
    let (w, h) = (scene.film.width, scene.film.height);
    (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f32, (i / w) as f32);
            (0..16).any(|k| {
                let pos = foton::math::Vec2::new(x + (k % 4) as f32 / 4.0 + 0.125, y + (k / 4) as f32 / 4.0 + 0.125);
                scene.intersect(&scene.camera.ray(pos)).is_some_and(|si| pred(scene, &si))
            })
        })
        .collect()
}

/// `mask` (an image `width` wide, row-major) grown by `margin` pixels on each side.
pub fn grown(mask: &[bool], width: u32, margin: i64) -> Vec<bool> {
    let (w, h) = (i64::from(width), (mask.len() as i64) / i64::from(width.max(1)));
    (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            (-margin..=margin).any(|dy| {
                (-margin..=margin).any(|dx| {
                    let (u, v) = (x + dx, y + dy);
                    (0..w).contains(&u) && (0..h).contains(&v) && mask[(v * w + u) as usize]
                })
            })
        })
        .collect()
}
