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
/// (checked as in [`write_atomic`]) and returns its path.
fn stage_with(
    path: &Path,
    write: &mut dyn FnMut(&mut dyn Write) -> std::io::Result<()>,
) -> Result<PathBuf, IoError> {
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
    let result = (|| -> std::io::Result<()> {
        let mut f = std::io::BufWriter::with_capacity(1 << 16, std::fs::File::create(&tmp)?);
        write(&mut f)?;
        f.flush()
    })();
    match result {
        Ok(()) => Ok(tmp),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(IoError::io(path, e))
        }
    }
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
