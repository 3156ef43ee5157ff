//! OpenSim `Function` elements.

use super::tree::Node;

use super::types::Function;
use super::xml::{Ctx, Res, child, elements, name_of};

/// Maximum nesting of `MultiplierFunction`s (guards against pathological input).
const MAX_DEPTH: usize = 16;

/// Read the function-valued property `prop` of `owner`, in either layout:
/// the 3.x/unnamed wrapper `<prop><SomeFunction>..</SomeFunction></prop>` or the named form
/// `<SomeFunction name="prop">..</SomeFunction>`. `Ok(None)` when the property is absent or
/// empty (`<prop />`).
pub(crate) fn function_property(
    ctx: &Ctx,
    owner: Node,
    prop: &str,
    depth: usize,
) -> Res<Option<Function>> {
    if let Some(wrapper) = child(owner, prop) {
        let mut inner = elements(wrapper);
        return match inner.next() {
            Some(f) => {
                if let Some(extra) = inner.next() {
                    return Err(ctx.err(extra, format!("<{prop}> must hold exactly one function")));
                }
                parse_function(ctx, f, depth).map(Some)
            }
            None => {
                if !super::xml::text(wrapper).is_empty() {
                    return Err(ctx.err(
                        wrapper,
                        format!("<{prop}> must hold a function element, found text"),
                    ));
                }
                Ok(None)
            }
        };
    }
    for c in elements(owner) {
        if name_of(c) == prop && c.tag_name() != prop {
            return parse_function(ctx, c, depth).map(Some);
        }
    }
    Ok(None)
}

/// Parse one function element (its tag is the function type).
pub(crate) fn parse_function(ctx: &Ctx, node: Node, depth: usize) -> Res<Function> {
    if depth > MAX_DEPTH {
        return Err(ctx.err(node, "functions nested too deeply"));
    }
    let tag = node.tag_name();
    let xy = |ctx: &Ctx, min: usize| -> Res<(Vec<f64>, Vec<f64>)> {
        let xn = ctx.req_child(node, "x")?;
        let yn = ctx.req_child(node, "y")?;
        let x = ctx.f64s_of(xn)?;
        let y = ctx.f64s_of(yn)?;
        if x.len() != y.len() {
            return Err(ctx.err(
                node,
                format!("{tag}: <x> has {} values but <y> has {}", x.len(), y.len()),
            ));
        }
        if x.len() < min {
            return Err(ctx.err(
                node,
                format!("{tag}: needs at least {min} points, found {}", x.len()),
            ));
        }
        if let Some(c) = x.iter().chain(y.iter()).find(|v| !v.is_finite()) {
            return Err(ctx.err(node, format!("{tag}: non-finite value {c}")));
        }
        Ok((x, y))
    };
    Ok(match tag {
        "Constant" => Function::Constant {
            value: ctx.f64_or(node, "value", 0.0)?,
        },
        "LinearFunction" => {
            let c = match child(node, "coefficients") {
                Some(n) => ctx.f64s_of(n)?,
                None => vec![1.0, 0.0],
            };
            if c.len() != 2 {
                return Err(ctx.err(
                    node,
                    format!(
                        "LinearFunction: <coefficients> must hold 2 numbers (slope intercept), found {}",
                        c.len()
                    ),
                ));
            }
            Function::Linear {
                slope: c[0],
                intercept: c[1],
            }
        }
        "SimmSpline" => {
            let (x, y) = xy(ctx, 2)?;
            Function::SimmSpline { x, y }
        }
        "NaturalCubicSpline" => {
            let (x, y) = xy(ctx, 2)?;
            Function::NaturalCubicSpline { x, y }
        }
        "GCVSpline" => {
            let ho = ctx.f64_or(node, "half_order", 0.0)?;
            if !(1.0..=8.0).contains(&ho) || ho.fract() != 0.0 {
                return Err(ctx.err(
                    node,
                    format!("GCVSpline: <half_order> must be an integer 1..8, found {ho}"),
                ));
            }
            let half_order = ho as u32;
            let (x, y) = xy(ctx, 2 * half_order as usize)?;
            Function::GcvSpline { half_order, x, y }
        }
        "PiecewiseLinearFunction" => {
            let (x, y) = xy(ctx, 1)?;
            Function::PiecewiseLinear { x, y }
        }
        "PiecewiseConstantFunction" => {
            let (x, y) = xy(ctx, 1)?;
            Function::PiecewiseConstant { x, y }
        }
        "PolynomialFunction" | "Polynomial" => {
            let coefficients = match child(node, "coefficients") {
                Some(n) => ctx.f64s_of(n)?,
                None => vec![1.0],
            };
            if coefficients.is_empty() {
                return Err(ctx.err(node, format!("{tag}: <coefficients> is empty")));
            }
            Function::Polynomial { coefficients }
        }
        "MultiplierFunction" => {
            let scale = ctx.f64_or(node, "scale", 1.0)?;
            let inner = function_property(ctx, node, "function", depth + 1)?
                .ok_or_else(|| ctx.err(node, "MultiplierFunction without an inner <function>"))?;
            Function::Multiplier {
                scale,
                function: Box::new(inner),
            }
        }
        other => {
            return Err(ctx.err(
                node,
                format!(
                    "unknown function type '{other}' (talus reads Constant, LinearFunction, SimmSpline, \
                     NaturalCubicSpline, GCVSpline, PiecewiseLinearFunction, PiecewiseConstantFunction, \
                     PolynomialFunction and MultiplierFunction)"
                ),
            ));
        }
    })
}
