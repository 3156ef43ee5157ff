//! Property readers shared by every setup: a child element's text as OpenSim reads it, with
//! its line; absent, empty and `Unassigned` are all `None`.

use crate::doc::tree::Node;
use crate::doc::xml::{Ctx, Res, child, text_ref};

use super::Located;

/// The trimmed text of child `tag`, or `None` when it is absent, empty or `Unassigned`.
pub(crate) fn text(cx: &Ctx, node: Node, tag: &str) -> Option<Located<String>> {
    let c = child(node, tag)?;
    let t = text_ref(c);
    (!t.is_empty() && t != "Unassigned").then(|| Located {
        value: t.into_owned(),
        line: cx.line(c),
    })
}

/// Child `tag` when it holds text (empty means absent).
fn filled<'b, 'input>(node: Node<'b, 'input>, tag: &str) -> Option<Node<'b, 'input>> {
    child(node, tag).filter(|c| !text_ref(*c).is_empty())
}

/// One number.
pub(crate) fn number(cx: &Ctx, node: Node, tag: &str) -> Res<Option<Located<f64>>> {
    filled(node, tag)
        .map(|c| {
            Ok(Located {
                value: cx.f64_of(c)?,
                line: cx.line(c),
            })
        })
        .transpose()
}

/// A whole number (`step_interval`, `output_precision`, ...).
pub(crate) fn integer(cx: &Ctx, node: Node, tag: &str) -> Res<Option<Located<i64>>> {
    filled(node, tag)
        .map(|c| {
            let t = text_ref(c);
            let value = t
                .parse::<i64>()
                .map_err(|_| cx.err(c, format!("expected a whole number, found '{t}'")))?;
            Ok(Located {
                value,
                line: cx.line(c),
            })
        })
        .transpose()
}

/// Exactly `N` numbers (`time_range`: two; `scales`, `location`: three).
pub(crate) fn numbers<const N: usize>(
    cx: &Ctx,
    node: Node,
    tag: &str,
) -> Res<Option<Located<[f64; N]>>> {
    filled(node, tag)
        .map(|c| {
            Ok(Located {
                value: cx.arr_of::<N>(c)?,
                line: cx.line(c),
            })
        })
        .transpose()
}

/// `time_range`-like pair of numbers.
pub(crate) fn pair(cx: &Ctx, node: Node, tag: &str) -> Res<Option<Located<(f64, f64)>>> {
    Ok(numbers::<2>(cx, node, tag)?.map(|v| Located {
        value: (v.value[0], v.value[1]),
        line: v.line,
    }))
}

/// A boolean (`true`/`false` in any case, or `1`/`0`).
pub(crate) fn boolean(cx: &Ctx, node: Node, tag: &str) -> Res<Option<Located<bool>>> {
    filled(node, tag)
        .map(|c| {
            Ok(Located {
                value: cx.bool_of(c)?,
                line: cx.line(c),
            })
        })
        .transpose()
}

/// A boolean with OpenSim's default when absent.
pub(crate) fn flag(cx: &Ctx, node: Node, tag: &str, default: bool) -> Res<bool> {
    Ok(boolean(cx, node, tag)?.map_or(default, |v| v.value))
}

/// A whitespace-separated list of names (`None` when absent or empty).
pub(crate) fn list(cx: &Ctx, node: Node, tag: &str) -> Option<Located<Vec<String>>> {
    text(cx, node, tag).map(|t| Located {
        value: t.value.split_whitespace().map(str::to_string).collect(),
        line: t.line,
    })
}
