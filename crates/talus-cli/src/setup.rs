//! Reading OpenSim tool setup files (`<OpenSimDocument><InverseDynamicsTool>...`).
//!
//! Paths inside a setup are kept as written; [`resolve`] makes them relative to the setup's
//! folder, as OpenSim does when run from that folder.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};

/// An OpenSim tool element and its direct property children.
#[derive(Debug, Clone)]
pub struct Setup {
    /// The setup file.
    pub path: PathBuf,
    /// Tool element name (e.g. `InverseDynamicsTool`).
    pub tool: String,
    /// `name` attribute.
    pub name: String,
    /// `(property, text, line)` of the tool's direct children.
    pub props: Vec<(String, String, u32)>,
}

impl Setup {
    /// Reads a setup whose tool element is `tool`.
    pub fn read(path: &Path, tool: &str) -> Result<Setup> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read setup {}", path.display()))?;
        let doc = roxmltree::Document::parse(&text)
            .map_err(|e| anyhow!("{}: not valid XML: {e}", path.display()))?;
        let root = doc.root_element();
        let node = if root.has_tag_name(tool) {
            root
        } else {
            root.children()
                .find(|n| n.has_tag_name(tool))
                .ok_or_else(|| {
                    let found: Vec<_> = root
                        .children()
                        .filter(|n| n.is_element())
                        .map(|n| n.tag_name().name().to_string())
                        .collect();
                    anyhow!(
                        "{}: no <{tool}> element (found: {})",
                        path.display(),
                        found.join(", ")
                    )
                })?
        };
        let props = node
            .children()
            .filter(|n| n.is_element())
            .map(|n| {
                let line = doc.text_pos_at(n.range().start).row;
                let text: String = n
                    .descendants()
                    .filter(|d| d.is_text())
                    .map(|d| d.text().unwrap_or(""))
                    .collect();
                (
                    n.tag_name().name().to_string(),
                    text.trim().to_string(),
                    line,
                )
            })
            .collect();
        Ok(Setup {
            path: path.to_path_buf(),
            tool: tool.into(),
            name: node.attribute("name").unwrap_or("").into(),
            props,
        })
    }
    /// The text of a property, if present and non-empty.
    pub fn get(&self, key: &str) -> Option<&str> {
        self.props
            .iter()
            .find(|(k, _, _)| k == key)
            .map(|(_, v, _)| v.as_str())
            .filter(|v| !v.is_empty())
    }
    fn line(&self, key: &str) -> u32 {
        self.props
            .iter()
            .find(|(k, _, _)| k == key)
            .map_or(0, |p| p.2)
    }
    /// A number property.
    pub fn number(&self, key: &str) -> Result<Option<f64>> {
        self.get(key)
            .map(|v| {
                v.parse::<f64>().map_err(|_| {
                    anyhow!(
                        "{}:{}: <{key}>: '{v}' is not a number",
                        self.path.display(),
                        self.line(key)
                    )
                })
            })
            .transpose()
    }
    /// A two-number property such as `time_range`.
    pub fn pair(&self, key: &str) -> Result<Option<(f64, f64)>> {
        let Some(v) = self.get(key) else {
            return Ok(None);
        };
        let nums: Vec<f64> = v
            .split_whitespace()
            .map(|s| s.parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| {
                anyhow!(
                    "{}:{}: <{key}>: '{v}' is not two numbers",
                    self.path.display(),
                    self.line(key)
                )
            })?;
        match nums.as_slice() {
            [a, b] => Ok(Some((*a, *b))),
            _ => bail!(
                "{}:{}: <{key}>: expected two numbers, found {}",
                self.path.display(),
                self.line(key),
                nums.len()
            ),
        }
    }
    /// A whitespace-separated list.
    pub fn list(&self, key: &str) -> Vec<String> {
        self.get(key)
            .map(|v| v.split_whitespace().map(str::to_string).collect())
            .unwrap_or_default()
    }
    /// A path property resolved against the setup's folder.
    pub fn path_of(&self, key: &str) -> Option<PathBuf> {
        self.get(key).map(|v| resolve(&self.path, v))
    }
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
