//! Atomic file writing: write to a temporary file in the same folder, then rename.

use crate::IoError;
use std::io::Write;
use std::path::Path;

/// Writes `contents` to `path` atomically: the bytes go to a hidden temporary file in the same
/// folder, which is flushed and synced, then renamed over `path`. On failure the temporary file
/// is removed and `path` is left as it was.
///
/// Read-only data is respected even when running as root (which the operating system lets
/// write anywhere): a target file without write permission, or a folder without write
/// permission, is refused. This keeps reference data folders (e.g. the shared data, laid out
/// without write bits) from being overwritten by a setup file whose output path points there.
///
/// # Errors
/// [`IoError::Io`] naming `path` when the folder is not writable, the target is read-only, the
/// disk is full, etc.
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<(), IoError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let read_only = |p: &Path| {
        std::fs::metadata(p)
            .map(|m| m.permissions().readonly())
            .unwrap_or(false)
    };
    if read_only(path) || read_only(&dir) {
        return Err(IoError::io(
            path,
            std::io::Error::new(
                std::io::ErrorKind::PermissionDenied,
                "refusing to write: the file or its folder is read-only (give another output path, e.g. --out)",
            ),
        ));
    }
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
