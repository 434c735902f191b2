//! The Mitsuba 3 XML loader (scene versions 3.x and 2.x; 0.x files get Mitsuba 3's renaming of
//! camelCase parameters). A pipeline, as in Mitsuba: parse to an element tree that keeps
//! file:line:col ([`xml`]), turn value elements into typed properties ([`values`]), then
//! instantiate the plugins (`build`). Every plugin takes its properties from a [`Props`] bag
//! and rejects the ones it did not use; anything unsupported is an error naming its location.
//!
//! The loader knows no integrator: it returns the `<integrator>`'s type and properties for the
//! integrator registry to consume.

mod build;
pub mod values;
pub mod xml;

use crate::props::{Props, SceneResult};
use crate::scene::Scene;
use std::collections::HashMap;
use std::path::Path;

/// A loaded scene and the properties of its `<integrator>` (type "path" with no properties
/// when the file has none).
#[derive(Debug)]
pub struct Loaded {
    /// The scene.
    pub scene: Scene,
    /// The integrator's type and properties, not yet checked.
    pub integrator: Props,
}

/// Loads a scene file; `defines` are the `-D name=value` pairs (they override `<default>`).
pub fn load(path: &Path, defines: &HashMap<String, String>) -> SceneResult<Loaded> {
    let root = xml::parse_scene(path, defines)?;
    build::build_scene(&root)
}

/// Loads a scene from a string (for tests); `name` stands for the file in messages.
pub fn load_str(text: &str, name: &str, defines: &HashMap<String, String>) -> SceneResult<Loaded> {
    let dir = std::env::temp_dir().join(format!("foton-load-{}-{}", std::process::id(), unique()));
    std::fs::create_dir_all(&dir).map_err(|e| io_error(name, &e))?;
    // Only the name's last component: a name with directories (or an absolute one) must not
    // lead the write out of the temporary directory.
    let file = std::path::Path::new(name).file_name().map_or_else(|| "scene.xml".into(), std::ffi::OsStr::to_owned);
    let path = dir.join(file);
    std::fs::write(&path, text).map_err(|e| io_error(name, &e))?;
    let result = load(&path, defines);
    let _ = std::fs::remove_dir_all(&dir);
    result.map_err(|mut e| {
        e.loc.file = std::sync::Arc::new(name.into());
        e
    })
}

fn unique() -> u64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static N: AtomicU64 = AtomicU64::new(0);
    N.fetch_add(1, Ordering::Relaxed)
}

fn io_error(name: &str, e: &std::io::Error) -> crate::props::SceneError {
    let loc = crate::props::Location { file: std::sync::Arc::new(name.into()), line: 1, col: 1 };
    crate::props::SceneError::new(&loc, format!("cannot write a temporary file: {e}"))
}
