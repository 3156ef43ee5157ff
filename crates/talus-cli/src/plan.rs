//! What a command reads and writes, checked before any work, and its outputs written all or
//! nothing.
//!
//! Every command that writes files builds a [`FilePlan`] from its resolved job: each input
//! (setup files and the files they name included) and each output, with its role. Then
//! [`FilePlan::check`], before anything is computed:
//!
//! * resolves every path to the file it names, through symlinks and `..` (an output that does
//!   not exist yet is resolved through its nearest existing folder);
//! * refuses an input that does not exist or is not a file;
//! * refuses an output that is an input (the same file, also through a symlink or a hard
//!   link), two outputs that are the same file, and an output that is a folder;
//! * refuses to replace an existing file that talus did not write (it carries no talus
//!   signature, see [`talus_text::signature`]) unless `--force` is given;
//! * checks that every output folder exists or can be created: its nearest existing ancestor
//!   is a writable folder (one rule for all commands).
//!
//! A refusal is a [`UsageError`] (exit code 2): the command line cannot be run as given and
//! nothing was read or written. Outputs are then written through [`Outputs`]: each file is
//! streamed into a hidden temporary file, and only when every declared output is staged are
//! they put in place ([`talus_io::Staging`]); on any failure the targets are left as they were,
//! folders talus created for them are removed again, and the message says that none was
//! written.

use std::path::{Component, Path, PathBuf};

use anyhow::{Result, anyhow};
use serde::Serialize;
use talus_io::{Staging, Table};

/// The command line (or a setup it names) cannot be run as given: exit code 2. Nothing was
/// read (beyond the setup files) or written.
#[derive(Debug)]
pub struct UsageError(pub String);

impl std::fmt::Display for UsageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UsageError {}

/// A [`UsageError`] as an `anyhow` error.
pub fn usage(msg: impl Into<String>) -> anyhow::Error {
    anyhow::Error::new(UsageError(msg.into()))
}

/// One input or output of a command.
#[derive(Debug, Clone, Serialize)]
pub struct PlannedFile {
    /// What it is (`model`, `markers`, `motion`, ...).
    pub role: String,
    /// The path as given (on the command line, or resolved against a setup's folder).
    pub path: PathBuf,
    /// The file it names: absolute, through symlinks and `..` (filled by [`FilePlan::check`]).
    pub resolved: PathBuf,
    /// Outputs: whether a file is there now (a previous talus output, or `--force`).
    pub replaces: bool,
    /// Outputs: written only when the results call for it (e.g. the moment arms of a
    /// coordinate no path crosses are not written).
    pub optional: bool,
}

impl PlannedFile {
    /// `path` in `role`, not resolved yet.
    fn new(role: &str, path: &Path) -> Self {
        PlannedFile {
            role: role.into(),
            path: path.to_path_buf(),
            resolved: PathBuf::new(),
            replaces: false,
            optional: false,
        }
    }
}

/// The inputs and outputs of one run of a command (module doc).
#[derive(Debug, Clone, Default, Serialize)]
pub struct FilePlan {
    /// Files read, in the order the command reads them.
    pub inputs: Vec<PlannedFile>,
    /// Files written.
    pub outputs: Vec<PlannedFile>,
    /// Folders that do not exist yet and are created before writing, outermost first.
    pub create_folders: Vec<PathBuf>,
}

impl FilePlan {
    /// An empty plan.
    pub fn new() -> Self {
        FilePlan::default()
    }

    /// Adds an input.
    pub fn input(&mut self, role: &str, path: &Path) -> &mut Self {
        self.inputs.push(PlannedFile::new(role, path));
        self
    }

    /// Adds an output.
    pub fn output(&mut self, role: &str, path: &Path) -> &mut Self {
        self.outputs.push(PlannedFile::new(role, path));
        self
    }

    /// Adds an output the run writes only when its results call for it.
    pub fn optional_output(&mut self, role: &str, path: &Path) -> &mut Self {
        self.output(role, path);
        if let Some(o) = self.outputs.last_mut() {
            o.optional = true;
        }
        self
    }

    /// The checks of the module doc. `force` allows replacing files talus did not write.
    ///
    /// # Errors
    /// A [`UsageError`] naming the path, its role and what to do instead.
    pub fn check(&mut self, force: bool) -> Result<()> {
        for f in &mut self.inputs {
            let meta = std::fs::metadata(&f.path).map_err(|e| {
                usage(format!(
                    "{} ({}) cannot be read: {}",
                    f.path.display(),
                    f.role,
                    io_reason(&e)
                ))
            })?;
            if meta.is_dir() {
                return Err(usage(format!(
                    "{} ({}) is a folder, not a file",
                    f.path.display(),
                    f.role
                )));
            }
            f.resolved = std::fs::canonicalize(&f.path).map_err(|e| {
                usage(format!(
                    "{} ({}) cannot be resolved: {}",
                    f.path.display(),
                    f.role,
                    io_reason(&e)
                ))
            })?;
        }
        let mut create: Vec<PathBuf> = Vec::new();
        for k in 0..self.outputs.len() {
            let (resolved, missing) = resolve_output(&self.outputs[k])?;
            let out = &mut self.outputs[k];
            out.resolved = resolved;
            for m in missing {
                if !create.contains(&m) {
                    create.push(m);
                }
            }
            if let Some(input) = self.inputs.iter().find(|i| same_file(i, out)) {
                return Err(usage(format!(
                    "refusing to write {} ({}): it is an input of this command ({} {}{}); choose another output path",
                    out.path.display(),
                    out.role,
                    input.role,
                    input.path.display(),
                    if input.path == out.path {
                        ""
                    } else {
                        ", the same file"
                    }
                )));
            }
            if let Some(other) = self.outputs[..k]
                .iter()
                .find(|o| same_file(o, &self.outputs[k]))
            {
                let out = &self.outputs[k];
                return Err(usage(format!(
                    "{} ({}) and {} ({}) are the same file; give them different paths",
                    other.path.display(),
                    other.role,
                    out.path.display(),
                    out.role
                )));
            }
            let out = &mut self.outputs[k];
            match std::fs::symlink_metadata(&out.resolved) {
                Ok(m) if m.is_dir() => {
                    return Err(usage(format!(
                        "{} ({}) is a folder; give a file path",
                        out.path.display(),
                        out.role
                    )));
                }
                Ok(_) => {
                    out.replaces = true;
                    let ours = talus_io::written_by_talus(&out.resolved).unwrap_or(false);
                    if !ours && !force {
                        return Err(usage(format!(
                            "refusing to replace {} ({}): talus did not write it (it has no talus signature); give --force to replace it, or another output path",
                            out.path.display(),
                            out.role
                        )));
                    }
                }
                Err(_) => {}
            }
        }
        create.sort_by_key(|p| p.components().count());
        self.create_folders = create;
        Ok(())
    }

    /// The plan as text, for `--dry-run`: each input and output with its role, the resolved
    /// path when it differs, and what will happen to it.
    pub fn text(&self) -> String {
        let mut s = String::from("reads:\n");
        for f in &self.inputs {
            s.push_str(&format!(
                "  {:<18} {}{}\n",
                f.role,
                f.path.display(),
                also(f)
            ));
        }
        s.push_str("writes:\n");
        for f in &self.outputs {
            s.push_str(&format!(
                "  {:<18} {}{}{}\n",
                f.role,
                f.path.display(),
                also(f),
                match (f.replaces, f.optional) {
                    (true, false) => " (replaces the file there)",
                    (false, false) => " (new)",
                    (true, true) => " (if needed; replaces the file there)",
                    (false, true) => " (if needed)",
                }
            ));
        }
        for d in &self.create_folders {
            s.push_str(&format!("creates folder:      {}\n", d.display()));
        }
        s
    }
}

/// ` -> resolved` when the resolved path says something the given one does not.
fn also(f: &PlannedFile) -> String {
    let abs = std::path::absolute(&f.path).unwrap_or_else(|_| f.path.clone());
    if f.resolved.as_os_str().is_empty() || lexical(&abs) == f.resolved {
        String::new()
    } else {
        format!(" -> {}", f.resolved.display())
    }
}

/// An output's resolved path and the folders that must be created for it.
fn resolve_output(out: &PlannedFile) -> Result<(PathBuf, Vec<PathBuf>)> {
    let name = out.path.file_name().ok_or_else(|| {
        usage(format!(
            "{} ({}) is not a file path",
            out.path.display(),
            out.role
        ))
    })?;
    if std::fs::symlink_metadata(&out.path).is_ok() {
        // An existing file or link: the file it names (a dangling link: the link itself).
        if let Ok(r) = std::fs::canonicalize(&out.path) {
            return Ok((r, Vec::new()));
        }
    }
    let parent = match out.path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let abs = lexical(&std::path::absolute(&parent).unwrap_or(parent.clone()));
    // The nearest existing ancestor, and the folders below it that do not exist.
    let mut existing = abs.clone();
    let mut missing = Vec::new();
    while std::fs::symlink_metadata(&existing).is_err() {
        missing.push(existing.clone());
        if !existing.pop() {
            break;
        }
    }
    let meta = std::fs::metadata(&existing).map_err(|e| {
        usage(format!(
            "cannot write {} ({}): {}: {}",
            out.path.display(),
            out.role,
            existing.display(),
            io_reason(&e)
        ))
    })?;
    if !meta.is_dir() {
        return Err(usage(format!(
            "cannot write {} ({}): {} is a file, not a folder",
            out.path.display(),
            out.role,
            existing.display()
        )));
    }
    if meta.permissions().readonly() || !writable(&existing) {
        return Err(usage(format!(
            "cannot write {} ({}): the folder {} is not writable",
            out.path.display(),
            out.role,
            existing.display()
        )));
    }
    let base = std::fs::canonicalize(&existing).unwrap_or(existing.clone());
    let rest = abs.strip_prefix(&existing).unwrap_or(Path::new(""));
    missing.reverse();
    let missing = missing
        .iter()
        .map(|m| base.join(m.strip_prefix(&existing).unwrap_or(m)))
        .collect();
    Ok((base.join(rest).join(name), missing))
}

/// `path` with `.` and `..` components removed lexically (for paths below a folder that does
/// not exist yet, where the file system cannot resolve them).
fn lexical(path: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                out.pop();
            }
            other => out.push(other),
        }
    }
    out
}

/// Whether two planned files are the same file: the same resolved path, or (existing files)
/// the same device and inode (hard links).
fn same_file(a: &PlannedFile, b: &PlannedFile) -> bool {
    if a.resolved == b.resolved {
        return true;
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt as _;
        if let (Ok(ma), Ok(mb)) = (
            std::fs::metadata(&a.resolved),
            std::fs::metadata(&b.resolved),
        ) {
            return ma.dev() == mb.dev() && ma.ino() == mb.ino();
        }
    }
    false
}

/// Whether the process may create files in `dir` (the operating system's answer; the
/// read-only permission bits are checked besides, so that read-only data stays so for root).
fn writable(dir: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStrExt as _;
        let Ok(c) = std::ffi::CString::new(dir.as_os_str().as_bytes()) else {
            return false;
        };
        // SAFETY: `c` is a valid NUL-terminated path that outlives the call; access() only
        // reads it.
        unsafe { libc::access(c.as_ptr(), libc::W_OK | libc::X_OK) == 0 }
    }
    #[cfg(not(unix))]
    {
        let _ = dir;
        true
    }
}

/// The reason of an I/O error without the "(os error N)" suffix.
fn io_reason(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::NotFound => "no such file".into(),
        std::io::ErrorKind::PermissionDenied => "permission denied".into(),
        _ => e.to_string(),
    }
}

/// The outputs of a run being written: every file is staged (streamed into a hidden temporary
/// file) and [`Outputs::commit`] puts them all in place, only if every output the plan
/// declared is staged and nothing else.
pub struct Outputs<'a> {
    plan: &'a FilePlan,
    staging: Staging,
    created: Vec<PathBuf>,
}

impl<'a> Outputs<'a> {
    /// Creates the plan's missing output folders and starts staging.
    ///
    /// # Errors
    /// A folder cannot be created (none is left behind).
    pub fn new(plan: &'a FilePlan) -> Result<Self> {
        let mut out = Outputs {
            plan,
            staging: Staging::new(),
            created: Vec::new(),
        };
        for d in &plan.create_folders {
            if std::fs::symlink_metadata(d).is_ok() {
                continue;
            }
            if let Err(e) = std::fs::create_dir(d) {
                let msg = format!("cannot create folder {}: {e}", d.display());
                return Err(anyhow!("{msg}; {}", out.none_written()));
            }
            out.created.push(d.clone());
        }
        Ok(out)
    }

    /// The declared output at `path` (its path as the plan has it).
    fn declared(&self, path: &Path) -> Result<PathBuf> {
        self.plan
            .outputs
            .iter()
            .find(|o| o.path == path)
            .map(|o| o.path.clone())
            .ok_or_else(|| {
                anyhow!(
                    "internal error: {} is not a declared output of this command",
                    path.display()
                )
            })
    }

    /// Stages `bytes` as the output `path`.
    ///
    /// # Errors
    /// `path` is not declared, or cannot be staged.
    pub fn bytes(&mut self, path: &Path, bytes: &[u8]) -> Result<()> {
        let p = self.declared(path)?;
        self.staging
            .write(&p, bytes)
            .map_err(|e| anyhow!("{e}; {}", self.none_written()))
    }

    /// Stages text with a signature line `# written by talus <version>` first (for `.tsv`
    /// files; pandas reads them with `comment="#"`).
    ///
    /// # Errors
    /// As [`Outputs::bytes`].
    pub fn commented_text(&mut self, path: &Path, text: &str) -> Result<()> {
        let p = self.declared(path)?;
        let sig = talus_text::signature::signature();
        self.staging
            .write_with(&p, |w| {
                writeln!(w, "# {sig}")?;
                w.write_all(text.as_bytes())
            })
            .map_err(|e| anyhow!("{e}; {}", self.none_written()))
    }

    /// Stages an XML document, signed after its declaration.
    ///
    /// # Errors
    /// As [`Outputs::bytes`].
    pub fn xml(&mut self, path: &Path, xml: &str) -> Result<()> {
        self.bytes(path, talus_text::signature::sign_xml(xml).as_bytes())
    }

    /// Stages a table as `.sto`/`.mot`, after checking that every value is finite (`nan_ok`:
    /// NaN is allowed where the table's format means "missing", e.g. a marker error at a frame
    /// the marker is missing).
    ///
    /// # Errors
    /// A non-finite value (naming the file, column and time), or as [`Outputs::bytes`].
    pub fn sto(&mut self, path: &Path, table: &Table, nan_ok: bool) -> Result<()> {
        check_finite(path, table, nan_ok).map_err(|e| anyhow!("{e}; {}", self.none_written()))?;
        let p = self.declared(path)?;
        // Row by row into the staged file (a large table is never rendered as one text).
        let streamed = (|| -> Result<talus_io::StagedFile, talus_io::IoError> {
            let mut w = talus_io::StoWriter::create(&p, table, table.nrows())?;
            let nc = table.ncols();
            for (r, t) in table.time.iter().enumerate() {
                w.push_row(*t, &table.data[r * nc..(r + 1) * nc])?;
            }
            w.finish()
        })();
        let file = streamed.map_err(|e| anyhow!("{e}; {}", self.none_written()))?;
        self.adopt(file)
    }

    /// Stages the output `path`, streaming its bytes from `write`.
    ///
    /// # Errors
    /// As [`Outputs::bytes`].
    pub fn stream(
        &mut self,
        path: &Path,
        write: impl FnMut(&mut dyn std::io::Write) -> std::io::Result<()>,
    ) -> Result<()> {
        let p = self.declared(path)?;
        self.staging
            .write_with(&p, write)
            .map_err(|e| anyhow!("{e}; {}", self.none_written()))
    }

    /// Takes an output written piece by piece into its [`talus_io::StagedFile`] (e.g. by a
    /// [`talus_io::StoWriter`]); it is put in place with the others by [`Outputs::commit`].
    ///
    /// # Errors
    /// Its path is not declared, or it cannot be finished.
    pub fn adopt(&mut self, file: talus_io::StagedFile) -> Result<()> {
        self.declared(file.path())?;
        self.staging
            .adopt(file)
            .map_err(|e| anyhow!("{e}; {}", self.none_written()))
    }

    /// "none of the outputs was written".
    pub fn none_written(&self) -> String {
        let n = self.plan.outputs.iter().filter(|o| !o.optional).count();
        if n == 1 {
            "the output was not written".into()
        } else {
            format!("none of the {n} outputs was written")
        }
    }

    /// Puts every staged output in place and returns their paths.
    ///
    /// # Errors
    /// A declared output was not staged (a bug), or putting one in place failed; in both cases
    /// the targets are as they were (the message says so, or names what could not be
    /// restored) and the folders created for the outputs are removed.
    pub fn commit(mut self) -> Result<Vec<PathBuf>> {
        let staged = self.staging.paths();
        if let Some(missing) = self
            .plan
            .outputs
            .iter()
            .find(|o| !o.optional && !staged.contains(&o.path))
        {
            return Err(anyhow!(
                "internal error: {} ({}) was not produced; {}",
                missing.path.display(),
                missing.role,
                self.none_written()
            ));
        }
        let staging = std::mem::take(&mut self.staging);
        match staging.commit() {
            Ok(paths) => {
                self.created.clear();
                Ok(paths)
            }
            Err(e) => Err(anyhow!(e)),
        }
    }
}

impl Drop for Outputs<'_> {
    fn drop(&mut self) {
        // Not committed: remove the staged files first (Staging's drop), then the folders made
        // for them, innermost first (only if empty: remove_dir refuses otherwise).
        drop(std::mem::take(&mut self.staging));
        for d in self.created.iter().rev() {
            let _ = std::fs::remove_dir(d);
        }
    }
}

/// Refuses a table with a non-finite value (NaN allowed when `nan_ok`): the error names the
/// file, the column and the time of the first one.
pub fn check_finite(path: &Path, table: &Table, nan_ok: bool) -> Result<()> {
    let nc = table.ncols();
    for (r, t) in table.time.iter().enumerate() {
        if !t.is_finite() {
            return Err(anyhow!(
                "{}: refusing to write a non-finite time ({t}) at row {}",
                path.display(),
                r + 1
            ));
        }
        for c in 0..nc {
            let v = table.data[r * nc + c];
            if !(v.is_finite() || (nan_ok && v.is_nan())) {
                return Err(anyhow!(
                    "{}: refusing to write a non-finite value ({v}) in column '{}' at t = {t} s (row {}); the computation broke down there",
                    path.display(),
                    table.labels.get(c).map_or("?", String::as_str),
                    r + 1
                ));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lexical_removes_dots() {
        assert_eq!(lexical(Path::new("/a/./b/../c")), PathBuf::from("/a/c"));
    }
}
