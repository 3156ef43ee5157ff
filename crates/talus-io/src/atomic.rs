//! Atomic file writing: write to a temporary file in the same folder, then rename.

use crate::IoError;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Writes `contents` to `path` atomically: the bytes go to a hidden temporary file in the same
/// folder, which is then renamed over `path`. On failure the temporary file is removed and
/// `path` is left as it was. A reader (OpenSim, pandas) sees the old file or the whole new one,
/// never a part, whatever happens to talus meanwhile (an error, a crash, Ctrl-C).
///
/// The file is not fsynced: talus' outputs are derived data that a rerun recreates in
/// milliseconds, and a sync per file cost more than all the rest of a `talus scale` run
/// (~2 ms of ~7). Durability across a power cut is left to the file system, as OpenSim's own
/// writers (which write in place) do; ext4, the usual Linux default, flushes a file's data
/// before committing a rename over an existing file (`auto_da_alloc`), so a replaced output is
/// then the old or the new one.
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
    let tmp = stage(path, contents)?;
    commit(&tmp, path)
}

/// Writes several files as one step: every file is first written to its temporary file (in
/// parallel), and only when all of them are staged are they renamed into place. On any failure
/// while staging, every temporary file is removed and no target is touched: a run leaves all
/// its outputs or none (a failing rename, which only happens when the folder itself goes away,
/// can leave the earlier ones renamed). Each file gets the checks of [`write_atomic`].
///
/// # Errors
/// [`IoError::Format`] if a path appears twice; otherwise the first [`IoError::Io`] in
/// `files` order, naming its path.
pub fn write_all_atomic(files: &[(&Path, &[u8])]) -> Result<(), IoError> {
    for (i, (p, _)) in files.iter().enumerate() {
        if files[..i].iter().any(|(q, _)| q == p) {
            return Err(IoError::format(
                &p.display().to_string(),
                "the same output path is given twice",
            ));
        }
    }
    let staged: Vec<Result<std::path::PathBuf, IoError>> = std::thread::scope(|scope| {
        let handles: Vec<_> = files
            .iter()
            .map(|(path, contents)| scope.spawn(move || stage(path, contents)))
            .collect();
        handles
            .into_iter()
            .zip(files)
            .map(|(h, (path, _))| {
                h.join().unwrap_or_else(|_| {
                    Err(IoError::io(
                        path,
                        std::io::Error::other("the writer thread panicked"),
                    ))
                })
            })
            .collect()
    });
    if let Some(pos) = staged.iter().position(Result::is_err) {
        for tmp in staged.iter().flatten() {
            let _ = std::fs::remove_file(tmp);
        }
        let mut staged = staged;
        return staged.swap_remove(pos).map(|_| ());
    }
    let mut result = Ok(());
    for (tmp, (path, _)) in staged.into_iter().flatten().zip(files) {
        if result.is_ok() {
            result = commit(&tmp, path);
        } else {
            let _ = std::fs::remove_file(&tmp);
        }
    }
    result
}

/// Writes `contents` to the hidden temporary file beside `path` (checked) and returns its
/// path.
fn stage(path: &Path, contents: &[u8]) -> Result<std::path::PathBuf, IoError> {
    let mut f = StagedFile::create(path)?;
    f.write_all(contents)?;
    f.finish()?;
    Ok(f.keep())
}

/// A file written piece by piece into the hidden temporary file beside its path, renamed over
/// the path only by [`StagedFile::commit`] (or [`commit_all`], for a run's outputs all or
/// none); dropped before that, it removes its temporary file and leaves the path as it was.
/// For outputs too large to hold in memory as a whole: each piece goes to the file as it is
/// written (buffered). The checks of [`write_atomic`] apply.
#[derive(Debug)]
pub struct StagedFile {
    path: PathBuf,
    tmp: PathBuf,
    /// `None` once finished (flushed and closed) or kept.
    file: Option<std::io::BufWriter<std::fs::File>>,
    /// False once renamed or handed on: the temporary file is then not removed on drop.
    owns_tmp: bool,
}

impl StagedFile {
    /// Creates the temporary file of `path`.
    ///
    /// # Errors
    /// [`IoError::Io`] naming `path` when its folder or the file itself is read-only or the
    /// temporary file cannot be created; [`IoError::Format`] for a path without a file name.
    pub fn create(path: &Path) -> Result<Self, IoError> {
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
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
        let file = std::fs::File::create(&tmp).map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            IoError::io(path, e)
        })?;
        Ok(Self {
            path: path.to_path_buf(),
            tmp,
            file: Some(std::io::BufWriter::with_capacity(1 << 16, file)),
            owns_tmp: true,
        })
    }

    /// The path the file is renamed to by [`StagedFile::commit`].
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends `bytes`.
    ///
    /// # Errors
    /// [`IoError::Io`] naming the path (disk full, ...), or writing after [`StagedFile::finish`].
    pub fn write_all(&mut self, bytes: &[u8]) -> Result<(), IoError> {
        match &mut self.file {
            Some(f) => f.write_all(bytes).map_err(|e| IoError::io(&self.path, e)),
            None => Err(IoError::io(
                &self.path,
                std::io::Error::other("written after it was finished"),
            )),
        }
    }

    /// Flushes and closes the temporary file (done by [`StagedFile::commit`] if not before).
    ///
    /// # Errors
    /// [`IoError::Io`] naming the path.
    pub fn finish(&mut self) -> Result<(), IoError> {
        if let Some(f) = self.file.take() {
            f.into_inner()
                .map_err(|e| IoError::io(&self.path, e.into_error()))?;
        }
        Ok(())
    }

    /// Finishes the file and renames it over its path.
    ///
    /// # Errors
    /// As [`StagedFile::finish`]; [`IoError::Io`] naming the path when the rename fails (the
    /// temporary file is then removed).
    pub fn commit(mut self) -> Result<(), IoError> {
        self.finish()?;
        let tmp = self.keep();
        commit(&tmp, &self.path)
    }

    /// The temporary file's path, no longer removed on drop.
    fn keep(&mut self) -> PathBuf {
        self.owns_tmp = false;
        self.tmp.clone()
    }
}

impl Drop for StagedFile {
    fn drop(&mut self) {
        if self.owns_tmp {
            self.file = None;
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Commits staged files as one step: every file is finished first, and only when all are
/// are they renamed into place, in order. On a failure while finishing, every temporary file
/// is removed and no path is touched; a failing rename (which only happens when the folder
/// itself goes away) can leave the earlier ones renamed, as in [`write_all_atomic`].
///
/// # Errors
/// [`IoError::Format`] if a path appears twice; otherwise the first [`IoError::Io`] in order,
/// naming its path.
pub fn commit_all(files: Vec<StagedFile>) -> Result<(), IoError> {
    let mut files = files;
    for (i, f) in files.iter().enumerate() {
        if files[..i].iter().any(|g| g.path == f.path) {
            return Err(IoError::format(
                &f.path.display().to_string(),
                "the same output path is given twice",
            ));
        }
    }
    for f in &mut files {
        f.finish()?;
    }
    let mut result = Ok(());
    for mut f in files {
        if result.is_ok() {
            let tmp = f.keep();
            result = commit(&tmp, &f.path);
        }
    }
    result
}

/// Renames a staged temporary file over `path` (removing it on failure).
fn commit(tmp: &Path, path: &Path) -> Result<(), IoError> {
    std::fs::rename(tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(tmp);
        IoError::io(path, e)
    })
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
