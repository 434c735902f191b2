//! Reading the files a scene names, and writing outputs so that a reader never sees half a file.

use std::path::Path;

/// The bytes of a file that must be a regular file (not a directory, a pipe or `/dev/zero`,
/// which would never end).
pub fn read(path: &Path) -> Result<Vec<u8>, String> {
    let meta = std::fs::metadata(path).map_err(|e| format!("cannot read '{}': {e}", path.display()))?;
    if !meta.is_file() {
        return Err(format!("cannot read '{}': not a regular file", path.display()));
    }
    std::fs::read(path).map_err(|e| format!("cannot read '{}': {e}", path.display()))
}

/// Writes `path` through `write`, which is handed a temporary path in the same folder with the
/// same extension; the file then replaces `path` at once (a rename), so a render killed while
/// writing leaves the previous file whole.
pub fn write_atomically(path: &Path, write: impl FnOnce(&Path) -> anyhow::Result<()>) -> anyhow::Result<()> {
    let name = path.file_name().map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    let ext = path.extension().map_or_else(String::new, |e| format!(".{}", e.to_string_lossy()));
    let tmp = path.with_file_name(format!(".{name}.{}.partial{ext}", std::process::id()));
    let written = write(&tmp).and_then(|()| {
        std::fs::rename(&tmp, path).map_err(|e| anyhow::anyhow!("cannot write '{}': {e}", path.display()))
    });
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written
}
