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
    let tmp = stage_with(path, &mut |w| w.write_all(contents))?;
    commit(&tmp, path)
}

/// Writes several files as one step: every file is first written to its temporary file (in
/// parallel), and only when all of them are staged are they put in place ([`Staging::commit`]:
/// a failure while putting them in place restores the files that were there). On any failure
/// no target is changed: a run leaves all its outputs or none. Each file gets the checks of
/// [`write_atomic`].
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
    let staged: Vec<Result<PathBuf, IoError>> = std::thread::scope(|scope| {
        let handles: Vec<_> = files
            .iter()
            .map(|(path, contents)| {
                scope.spawn(move || stage_with(path, &mut |w| w.write_all(contents)))
            })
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
    let mut staging = Staging::new();
    let mut first_error = None;
    for (r, (path, _)) in staged.into_iter().zip(files) {
        match r {
            Ok(tmp) => staging.staged.push(Staged {
                target: path.to_path_buf(),
                tmp,
            }),
            Err(e) => {
                first_error.get_or_insert(e);
            }
        }
    }
    if let Some(e) = first_error {
        return Err(e); // `staging` drops here and removes what was staged
    }
    staging
        .commit()
        .map(|_| ())
        .map_err(|e| IoError::io(&e.failed, std::io::Error::other(e.to_string())))
}

/// One staged output: its final path and the hidden temporary file holding its bytes.
#[derive(Debug)]
struct Staged {
    target: PathBuf,
    tmp: PathBuf,
}

/// The outputs of one run, written as one step: each [`Staging::write`] or
/// [`Staging::write_with`] streams a file into a hidden temporary file beside its target (so a
/// large output never needs to be held in memory), and [`Staging::commit`] puts them all in
/// place. Dropping a `Staging` without committing removes its temporary files: an error or a
/// panic between the first write and the commit leaves every target as it was.
#[derive(Debug, Default)]
pub struct Staging {
    staged: Vec<Staged>,
}

/// [`Staging::commit`] could not put every output in place.
#[derive(Debug, thiserror::Error)]
#[error("{}", self.describe())]
pub struct CommitError {
    /// The output that could not be put in place.
    pub failed: PathBuf,
    /// Why.
    #[source]
    pub source: std::io::Error,
    /// Outputs that are in place after the failure (empty when every earlier one was
    /// restored, the normal case).
    pub written: Vec<PathBuf>,
    /// How many outputs the run had.
    pub total: usize,
}

impl CommitError {
    fn describe(&self) -> String {
        let what = format!("cannot write {}: {}", self.failed.display(), self.source);
        if self.written.is_empty() {
            format!("{what}; none of the {} outputs was written", self.total)
        } else {
            let names: Vec<String> = self
                .written
                .iter()
                .map(|p| p.display().to_string())
                .collect();
            format!(
                "{what}; {} of the {} outputs could not be restored and are the new ones: {}",
                self.written.len(),
                self.total,
                names.join(", ")
            )
        }
    }
}

impl Staging {
    /// No staged output yet.
    pub fn new() -> Self {
        Staging::default()
    }

    /// Stages `contents` as the next output `path` (see [`Staging::write_with`]).
    ///
    /// # Errors
    /// As [`Staging::write_with`].
    pub fn write(&mut self, path: &Path, contents: &[u8]) -> Result<(), IoError> {
        self.write_with(path, |w| w.write_all(contents))
    }

    /// Stages the output `path`: `write` streams its bytes into a buffered temporary file in
    /// `path`'s folder. Nothing is visible at `path` until [`Staging::commit`].
    ///
    /// # Errors
    /// [`IoError::Format`] if `path` is already staged; [`IoError::Io`] naming `path` when the
    /// folder or an existing target is read-only (as [`write_atomic`]), or writing fails.
    pub fn write_with(
        &mut self,
        path: &Path,
        mut write: impl FnMut(&mut dyn Write) -> std::io::Result<()>,
    ) -> Result<(), IoError> {
        if self.staged.iter().any(|s| s.target == path) {
            return Err(IoError::format(
                &path.display().to_string(),
                "the same output path is given twice",
            ));
        }
        let tmp = stage_with(path, &mut write)?;
        self.staged.push(Staged {
            target: path.to_path_buf(),
            tmp,
        });
        Ok(())
    }

    /// Takes a [`StagedFile`] written piece by piece (e.g. by a streaming writer) as the next
    /// output: it is finished and put in place with the others by [`Staging::commit`].
    ///
    /// # Errors
    /// [`IoError::Format`] if its path is already staged; [`IoError::Io`] when finishing it
    /// fails (its temporary file is then removed).
    pub fn adopt(&mut self, mut file: StagedFile) -> Result<(), IoError> {
        if self.staged.iter().any(|s| s.target == file.path) {
            return Err(IoError::format(
                &file.path.display().to_string(),
                "the same output path is given twice",
            ));
        }
        file.finish()?;
        let tmp = file.keep();
        self.staged.push(Staged {
            target: file.path.clone(),
            tmp,
        });
        Ok(())
    }

    /// The staged outputs' paths, in staging order.
    pub fn paths(&self) -> Vec<PathBuf> {
        self.staged.iter().map(|s| s.target.clone()).collect()
    }

    /// How many outputs are staged.
    pub fn len(&self) -> usize {
        self.staged.len()
    }

    /// Whether nothing is staged.
    pub fn is_empty(&self) -> bool {
        self.staged.is_empty()
    }

    /// Puts every staged output in place, in staging order, and returns their paths. Each
    /// existing target is first moved aside to a hidden backup; if putting one output in place
    /// fails (the folder went away, the disk is full), every earlier target is restored from
    /// its backup (or removed when there was none), so the run leaves all its outputs or none.
    /// The backups are removed after success.
    ///
    /// # Errors
    /// [`CommitError`], naming the output that failed and (only when restoring also failed)
    /// the outputs that are now the new ones.
    pub fn commit(mut self) -> Result<Vec<PathBuf>, CommitError> {
        let staged = std::mem::take(&mut self.staged);
        let total = staged.len();
        // (target, backup of what was there)
        let mut done: Vec<(&Staged, Option<PathBuf>)> = Vec::with_capacity(total);
        for (k, s) in staged.iter().enumerate() {
            let backup = s.tmp.with_extension("bak");
            let had = match std::fs::symlink_metadata(&s.target) {
                Ok(_) => std::fs::rename(&s.target, &backup).map(|()| Some(backup)),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
                Err(e) => Err(e),
            };
            let result = had.and_then(|had| {
                std::fs::rename(&s.tmp, &s.target)
                    .map(|()| had.clone())
                    .inspect_err(|_| {
                        // put this target's own backup back before undoing the earlier ones
                        if let Some(b) = &had {
                            let _ = std::fs::rename(b, &s.target);
                        }
                    })
            });
            match result {
                Ok(had) => done.push((s, had)),
                Err(source) => {
                    let mut written = Vec::new();
                    for (d, had) in done.iter().rev() {
                        let restored = match had {
                            Some(b) => std::fs::rename(b, &d.target),
                            None => std::fs::remove_file(&d.target),
                        };
                        if restored.is_err() {
                            written.push(d.target.clone());
                        }
                    }
                    for rest in &staged[k..] {
                        let _ = std::fs::remove_file(&rest.tmp);
                    }
                    written.reverse();
                    return Err(CommitError {
                        failed: s.target.clone(),
                        source,
                        written,
                        total,
                    });
                }
            }
        }
        for (_, had) in &done {
            if let Some(b) = had {
                let _ = std::fs::remove_file(b);
            }
        }
        Ok(staged.into_iter().map(|s| s.target).collect())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        for s in &self.staged {
            let _ = std::fs::remove_file(&s.tmp);
        }
    }
}

/// Writes the bytes `write` produces to a buffered hidden temporary file beside `path`
/// (a [`StagedFile`], checked as in [`write_atomic`]) and returns its path.
fn stage_with(
    path: &Path,
    write: &mut dyn FnMut(&mut dyn Write) -> std::io::Result<()>,
) -> Result<PathBuf, IoError> {
    let mut f = StagedFile::create(path)?;
    if let Some(w) = f.file.as_mut() {
        write(w).map_err(|e| IoError::io(path, e))?;
    }
    f.finish()?;
    Ok(f.keep())
}

/// A file written piece by piece into the hidden temporary file beside its path, renamed over
/// the path only by [`StagedFile::commit`] (or [`Staging::adopt`] and [`Staging::commit`], for a run's
/// outputs all or none); dropped before that, it removes its temporary file and leaves the path as it was.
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
        static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let tmp = dir.join(format!(".{}.{}-{n}.tmp", file_name, std::process::id()));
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

/// Commits staged files as one step ([`Staging::adopt`] each, then [`Staging::commit`]): every
/// file is finished first, and only when all are are they put in place; if one cannot be, the
/// earlier ones are restored. On any failure no path is changed.
///
/// # Errors
/// [`IoError::Format`] if a path appears twice; otherwise the first [`IoError::Io`], naming its
/// path (the message of a failed commit says what was and was not written).
pub fn commit_all(files: Vec<StagedFile>) -> Result<(), IoError> {
    let mut staging = Staging::new();
    for f in files {
        staging.adopt(f)?;
    }
    staging
        .commit()
        .map(|_| ())
        .map_err(|e| IoError::io(&e.failed, std::io::Error::other(e.to_string())))
}

/// Renames a staged temporary file over `path` (removing it on failure).
fn commit(tmp: &Path, path: &Path) -> Result<(), IoError> {
    std::fs::rename(tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(tmp);
        IoError::io(path, e)
    })
}

/// Whether the file at `path` is a previous output of talus: it carries talus' signature
/// ([`talus_text::signature`]) in its first bytes. `Ok(false)` for any other file.
///
/// # Errors
/// The file cannot be opened or read.
pub fn written_by_talus(path: &Path) -> Result<bool, IoError> {
    use std::io::Read as _;
    let f = std::fs::File::open(path).map_err(|e| IoError::io(path, e))?;
    let mut head = Vec::with_capacity(talus_text::signature::SIGNATURE_WINDOW);
    f.take(talus_text::signature::SIGNATURE_WINDOW as u64)
        .read_to_end(&mut head)
        .map_err(|e| IoError::io(path, e))?;
    Ok(talus_text::signature::is_signed(&head))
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
