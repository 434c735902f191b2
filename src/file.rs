//! Reading the files a scene names.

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
