//! Warnings on the terminal: every command that loads a model shows talus-osim's load
//! warnings, and every command shows its tool's warnings, on stderr (stdout carries results),
//! each distinct warning once with a count. `--quiet` silences them ([`set_quiet`]); the model
//! warnings of a run are also kept for its JSON summary ([`take_model_warnings`]).

use std::cell::RefCell;
use std::path::Path;

use talus_osim::{LoadedModel, OsimError, Warning};

/// How many names a grouped model warning lists before "and N more".
const NAMES_SHOWN: usize = 3;

thread_local! {
    /// Whether warnings are silenced, and the model warnings shown so far (a command runs on
    /// one thread: the state is the command's, not shared with other threads' runs).
    static STATE: RefCell<(bool, Vec<String>)> = const { RefCell::new((false, Vec::new())) };
}

/// Silences (or not) the warnings this thread prints from now on (`--quiet`).
pub fn set_quiet(quiet: bool) {
    STATE.with(|s| s.borrow_mut().0 = quiet);
}

/// Whether warnings are silenced on this thread.
pub fn quiet() -> bool {
    STATE.with(|s| s.borrow().0)
}

/// The model warning lines shown on this thread since the last call (for a JSON summary).
pub fn take_model_warnings() -> Vec<String> {
    STATE.with(|s| std::mem::take(&mut s.borrow_mut().1))
}

/// Loads a model with [`talus_osim::load_model`] and prints its warnings (see
/// [`model_warning_lines`]) on stderr (unless silenced), keeping them for
/// [`take_model_warnings`].
///
/// # Errors
/// The loader's error (file, line and element).
pub fn load_model(path: &Path) -> Result<LoadedModel, OsimError> {
    let lm = talus_osim::load_model(path)?;
    let lines = model_warning_lines(path, &lm.warnings);
    if !quiet() {
        for line in &lines {
            eprintln!("{}", talus_text::printable(line));
        }
    }
    STATE.with(|s| s.borrow_mut().1.extend(lines));
    Ok(lm)
}

/// The lines showing a model's load warnings, in file order: one line per distinct
/// (element type, message), naming the file, the first line and the first
/// three element names, with the count when the warning is repeated, e.g.
/// `warning: m.osim:120: Thelen2003Muscle 'a', 'b', 'c' and 9 more: ... (x12)`.
pub fn model_warning_lines(path: &Path, warnings: &[Warning]) -> Vec<String> {
    let mut groups: Vec<(&Warning, Vec<&str>, usize)> = Vec::new();
    for w in warnings {
        match groups
            .iter_mut()
            .find(|(first, ..)| first.element_type == w.element_type && first.message == w.message)
        {
            Some((_, names, count)) => {
                *count += 1;
                if !w.name.is_empty() {
                    names.push(&w.name);
                }
            }
            None => groups.push((
                w,
                [w.name.as_str()]
                    .into_iter()
                    .filter(|n| !n.is_empty())
                    .collect(),
                1,
            )),
        }
    }
    groups
        .into_iter()
        .map(|(w, names, count)| {
            let mut what = w.element_type.clone();
            let shown: Vec<String> = names
                .iter()
                .take(NAMES_SHOWN)
                .map(|n| format!("'{n}'"))
                .collect();
            if !shown.is_empty() {
                what.push(' ');
                what.push_str(&shown.join(", "));
            }
            if names.len() > NAMES_SHOWN {
                what.push_str(&format!(" and {} more", names.len() - NAMES_SHOWN));
            }
            let at = if w.line > 0 {
                format!("{}:{}", path.display(), w.line)
            } else {
                path.display().to_string()
            };
            let what = if what.is_empty() {
                String::new()
            } else {
                format!("{what}: ")
            };
            format!("warning: {at}: {what}{}{}", w.message, times(count))
        })
        .collect()
}

/// The lines showing a tool's warnings: each distinct text once, in first-seen order, with
/// its count when repeated (`warning: ... (x12)`).
pub fn warning_lines<S: AsRef<str>>(warnings: &[S]) -> Vec<String> {
    let mut distinct: Vec<(&str, usize)> = Vec::new();
    for w in warnings {
        let w = w.as_ref();
        match distinct.iter_mut().find(|(t, _)| *t == w) {
            Some((_, n)) => *n += 1,
            None => distinct.push((w, 1)),
        }
    }
    distinct
        .into_iter()
        .map(|(w, n)| format!("warning: {w}{}", times(n)))
        .collect()
}

/// Prints [`warning_lines`] on stderr (unless silenced).
pub fn print_warnings<S: AsRef<str>>(warnings: &[S]) {
    if quiet() {
        return;
    }
    for line in warning_lines(warnings) {
        eprintln!("{}", talus_text::printable(&line));
    }
}

fn times(n: usize) -> String {
    if n > 1 {
        format!(" (x{n})")
    } else {
        String::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn w(element: &str, name: &str, line: u32, message: &str) -> Warning {
        Warning {
            element_type: element.into(),
            name: name.into(),
            line,
            message: message.into(),
        }
    }

    #[test]
    fn model_warnings_are_grouped_with_names_and_a_count() {
        let ws: Vec<Warning> = (0..5)
            .map(|k| {
                w(
                    "Thelen2003Muscle",
                    &format!("m{k}"),
                    10 + k,
                    "no activation dynamics",
                )
            })
            .chain([
                w("WrapTorus", "t", 3, "not applied"),
                w("", "", 0, "Latin-1"),
            ])
            .collect();
        let lines = model_warning_lines(Path::new("m.osim"), &ws);
        assert_eq!(
            lines,
            [
                "warning: m.osim:10: Thelen2003Muscle 'm0', 'm1', 'm2' and 2 more: no activation dynamics (x5)",
                "warning: m.osim:3: WrapTorus 't': not applied",
                "warning: m.osim: Latin-1",
            ]
        );
    }

    #[test]
    fn tool_warnings_are_counted_in_first_seen_order() {
        let lines = warning_lines(&["b", "a", "b", "b"]);
        assert_eq!(lines, ["warning: b (x3)", "warning: a"]);
    }
}
