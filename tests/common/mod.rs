//! Helpers shared by the integration tests: loading the scenes that ship with the tests (or the
//! public ones in ../shared/scenes), rendering them, and the noise statistics of the
//! reference images.
#![allow(dead_code)]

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

/// ../shared/scenes/NAME, or `None` (and a message saying the test skipped) when absent.
pub fn shared_scene(name: &str) -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/scenes").join(name);
    if p.is_dir() {
        Some(p)
    } else {
        eprintln!("SKIPPED: {} is absent (public scenes are not shipped with foton)", p.display());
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

/// mean over values of (a − b)² / (w² + 0.01): the relative MSE between two images, both
/// measured against the same denominator image `w` (the reference).
pub fn rel_mse_against(a: &Image, b: &Image, w: &Image) -> f64 {
    let mut s = 0.0f64;
    for ((p, q), r) in a.data.iter().zip(&b.data).zip(&w.data) {
        for ((x, y), z) in p.to_array().into_iter().zip(q.to_array()).zip(r.to_array()) {
            let (x, y, z) = (f64::from(x), f64::from(y), f64::from(z));
            s += (x - y) * (x - y) / (z * z + 0.01);
        }
    }
    s / (a.data.len() * 3) as f64
}
