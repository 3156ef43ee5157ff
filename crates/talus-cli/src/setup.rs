//! Paths in OpenSim setup files. OpenSim runs a tool from the setup's folder, so every path a
//! setup holds is relative to that folder; [`SetupFile`] keeps a setup read by
//! [`talus_osim::setup`] together with its path and resolves those paths.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use talus_osim::OsimError;
use talus_osim::setup::Located;

/// A setup document and the file it was read from.
#[derive(Debug, Clone)]
pub struct SetupFile<T> {
    /// The setup file, as given.
    pub path: PathBuf,
    /// What it holds.
    pub doc: T,
}

impl<T> SetupFile<T> {
    /// Reads the setup at `path` with `read` (e.g. [`talus_osim::setup::IdSetup::read`]).
    ///
    /// # Errors
    /// The reader's error (file, line and element), prefixed with the setup's path.
    pub fn read(path: &Path, read: impl FnOnce(&Path) -> Result<T, OsimError>) -> Result<Self> {
        let doc = read(path).with_context(|| format!("cannot read setup {}", path.display()))?;
        Ok(SetupFile {
            path: path.to_path_buf(),
            doc,
        })
    }

    /// The setup's folder (empty, i.e. the current folder, for a bare file name).
    pub fn folder(&self) -> &Path {
        self.path.parent().unwrap_or(Path::new(""))
    }

    /// A path property resolved against the setup's folder (`None` when absent).
    pub fn path_of(&self, value: &Option<Located<String>>) -> Option<PathBuf> {
        value.as_ref().map(|v| resolve(&self.path, &v.value))
    }

    /// The `results_directory` property resolved, or the setup's folder without one.
    pub fn results_dir(&self, value: &Option<Located<String>>) -> PathBuf {
        self.path_of(value)
            .unwrap_or_else(|| self.folder().to_path_buf())
    }
}

/// The path property `get` picks from an optional setup, resolved against its folder.
pub fn path_in<T>(
    setup: Option<&SetupFile<T>>,
    get: impl Fn(&T) -> &Option<Located<String>>,
) -> Option<PathBuf> {
    setup.and_then(|s| s.path_of(get(&s.doc)))
}

/// A path the job cannot do without: the flag's, else the setup's property `get`, else an error
/// saying both ways to give it (`element` the setup's element, `flag` e.g. `--model MODEL.osim`).
///
/// # Errors
/// Neither the flag nor the setup gives the path (a [`crate::plan::UsageError`]).
pub fn required_path<T>(
    flag: &Option<PathBuf>,
    setup: Option<&SetupFile<T>>,
    get: impl Fn(&T) -> &Option<Located<String>>,
    what: &str,
    element: &str,
    give: &str,
) -> anyhow::Result<PathBuf> {
    flag.clone().or_else(|| path_in(setup, get)).ok_or_else(|| {
        crate::plan::usage(format!(
            "no {what}: give --setup SETUP.xml (with <{element}>) or {give}"
        ))
    })
}

/// The model file: `--model`, else the setup's `model_file` ([`required_path`]).
///
/// # Errors
/// Neither gives one (a [`crate::plan::UsageError`]).
pub fn required_model<T>(
    flag: &Option<PathBuf>,
    setup: Option<&SetupFile<T>>,
    get: impl Fn(&T) -> &Option<Located<String>>,
) -> anyhow::Result<PathBuf> {
    required_path(
        flag,
        setup,
        get,
        "model",
        "model_file",
        "--model MODEL.osim",
    )
}

/// `rel` resolved against the folder of `file` (absolute paths are kept).
pub fn resolve(file: &Path, rel: &str) -> PathBuf {
    let p = Path::new(rel.trim());
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        file.parent().unwrap_or(Path::new(".")).join(p)
    }
}
