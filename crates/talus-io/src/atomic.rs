//! Atomic file writing: write to a temporary file in the same folder, then rename.

use crate::IoError;
use std::io::Write;
use std::path::Path;

/// Writes `contents` to `path` atomically: the bytes go to a hidden temporary file in the same
/// folder, which is flushed and synced, then renamed over `path`. On failure the temporary file
/// is removed and `path` is left as it was.
///
/// # Errors
/// [`IoError::Io`] naming `path` when the folder is not writable, the disk is full, etc.
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<(), IoError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let file_name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .ok_or_else(|| IoError::format(&path.display().to_string(), "path has no file name"))?;
    let tmp = dir.join(format!(".{}.tmp{}", file_name, std::process::id()));
    let result = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(contents)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(IoError::io(path, e));
    }
    Ok(())
}

/// Reads a whole file to a string, mapping errors to [`IoError::Io`] naming the path.
pub(crate) fn read_to_string(path: &Path) -> Result<String, IoError> {
    let bytes = std::fs::read(path).map_err(|e| IoError::io(path, e))?;
    // Accept Latin-1 style bytes in headers rather than failing: replace invalid UTF-8.
    Ok(match String::from_utf8(bytes) {
        Ok(s) => s,
        Err(e) => String::from_utf8_lossy(e.as_bytes()).into_owned(),
    })
}

/// The file name part of a path, for error messages.
pub(crate) fn display_name(path: &Path) -> String {
    path.display().to_string()
}
