//! `ScaleTool` setups: `GenericModelMaker`, `ModelScaler` (with its `MeasurementSet` and
//! `ScaleSet`) and `MarkerPlacer`.

use std::path::Path;

use crate::doc::OsimError;
use crate::doc::tree::Node;
use crate::doc::xml::{Ctx, Res, child, name_of, set_objects};

use super::{IkTaskSet, Located, parse_element, props, read_element, tasks};

/// A `ScaleTool` setup: every property talus knows, as written.
#[derive(Debug, Clone, PartialEq)]
pub struct ScaleSetup {
    /// `name` attribute (OpenSim names the scaled model after it).
    pub name: String,
    /// 1-based line of the tool element.
    pub line: u32,
    /// `mass` of the subject (kg; OpenSim's default -1: keep the model's mass).
    pub mass: Option<Located<f64>>,
    /// `height` (mm; informational, not used by scaling).
    pub height: Option<Located<f64>>,
    /// `age` (years; informational).
    pub age: Option<Located<f64>>,
    /// `notes`.
    pub notes: Option<Located<String>>,
    /// `GenericModelMaker` (required).
    pub generic_model_maker: GenericModelMakerSetup,
    /// `ModelScaler`, if the setup has one.
    pub model_scaler: Option<ModelScalerSetup>,
    /// `MarkerPlacer`, if the setup has one.
    pub marker_placer: Option<MarkerPlacerSetup>,
}

/// `GenericModelMaker`: the unscaled model and the marker set put on it.
#[derive(Debug, Clone, PartialEq)]
pub struct GenericModelMakerSetup {
    /// `model_file` (required; path as written).
    pub model_file: Located<String>,
    /// `marker_set_file` (path as written).
    pub marker_set_file: Option<Located<String>>,
    /// 1-based line of the element.
    pub line: u32,
}

/// One step of `scaling_order`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ScaleStep {
    /// `measurements`: factors from marker-pair distances.
    Measurements,
    /// `manualScale`: the `ScaleSet`'s factors.
    ManualScale,
}

/// `ModelScaler`: how the scale factors are found and where the scaled model goes.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelScalerSetup {
    /// `apply` (OpenSim's default true).
    pub apply: Option<Located<bool>>,
    /// `scaling_order` (empty when absent).
    pub scaling_order: Located<Vec<ScaleStep>>,
    /// `MeasurementSet` entries.
    pub measurements: Vec<MeasurementSetup>,
    /// `ScaleSet` entries (manual factors).
    pub scales: Vec<ManualScaleSetup>,
    /// `marker_file`: the static trial (path as written).
    pub marker_file: Option<Located<String>>,
    /// `time_range` (s) over which marker distances are averaged (OpenSim's default `-1 -1`).
    pub time_range: Option<Located<(f64, f64)>>,
    /// `preserve_mass_distribution` (OpenSim's default false).
    pub preserve_mass_distribution: Option<Located<bool>>,
    /// `output_model_file` (path as written).
    pub output_model_file: Option<Located<String>>,
    /// `output_scale_file` (path as written).
    pub output_scale_file: Option<Located<String>>,
    /// 1-based line of the element.
    pub line: u32,
}

/// A `Measurement`: marker pairs whose mean distance ratio scales some bodies.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasurementSetup {
    /// `name` attribute.
    pub name: String,
    /// `apply` (OpenSim's default true).
    pub apply: bool,
    /// `MarkerPairSet` entries.
    pub marker_pairs: Vec<MarkerPairSetup>,
    /// `BodyScaleSet` entries.
    pub body_scales: Vec<BodyScaleSetup>,
    /// 1-based line of the element.
    pub line: u32,
}

/// A `MarkerPair`: the two marker names of its `markers`.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerPairSetup {
    /// The two markers.
    pub markers: [String; 2],
    /// 1-based line of the element.
    pub line: u32,
}

/// A `BodyScale`: a body and the axes a measurement scales it along.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyScaleSetup {
    /// Body name (the `name` attribute).
    pub body: String,
    /// `axes`: whether x, y, z are scaled.
    pub axes: [bool; 3],
    /// 1-based line of the element.
    pub line: u32,
}

/// A `Scale` of the `ScaleSet`: manual factors for one segment.
#[derive(Debug, Clone, PartialEq)]
pub struct ManualScaleSetup {
    /// `segment`: the body.
    pub segment: String,
    /// `scales` along x, y, z (OpenSim's default 1 1 1).
    pub scales: [f64; 3],
    /// `apply` (OpenSim's default true).
    pub apply: bool,
    /// 1-based line of the element.
    pub line: u32,
}

/// `MarkerPlacer`: the static pose and the markers moved onto the trial.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerPlacerSetup {
    /// `apply` (OpenSim's default true).
    pub apply: Option<Located<bool>>,
    /// `IKTaskSet` of the static pose, inline or from its file.
    pub tasks: Option<IkTaskSet>,
    /// `marker_file`: the static trial (path as written).
    pub marker_file: Option<Located<String>>,
    /// `coordinate_file`: coordinates for `from_file` tasks (path as written).
    pub coordinate_file: Option<Located<String>>,
    /// `time_range` (s) over which the markers are averaged (OpenSim's default `-1 -1`).
    pub time_range: Option<Located<(f64, f64)>>,
    /// `output_motion_file` (path as written).
    pub output_motion_file: Option<Located<String>>,
    /// `output_model_file` (path as written).
    pub output_model_file: Option<Located<String>>,
    /// `output_marker_file` (path as written).
    pub output_marker_file: Option<Located<String>>,
    /// `max_marker_movement` (m; negative: no limit, OpenSim's default -1).
    pub max_marker_movement: Option<Located<f64>>,
    /// `move_model_markers` (default true).
    pub move_model_markers: Option<Located<bool>>,
    /// 1-based line of the element.
    pub line: u32,
}

impl ScaleSetup {
    /// Reads a `ScaleTool` setup file.
    ///
    /// # Errors
    /// An unreadable file, malformed XML, no `<ScaleTool>` (the message lists the elements
    /// found), no `<GenericModelMaker>` or no `model_file` in it, a malformed number or
    /// boolean, an unknown `scaling_order` step or axis, a marker pair not naming two markers,
    /// or a bad IK task (see [`crate::setup`]).
    pub fn read(path: impl AsRef<Path>) -> Result<ScaleSetup, OsimError> {
        let path = path.as_ref();
        read_element(path, "ScaleTool", |cx, n| read(cx, n, path))
    }

    /// Parses the text of a setup; `path` names it in messages and locates the task file a
    /// `<IKTaskSet file="...">` names.
    ///
    /// # Errors
    /// As [`ScaleSetup::read`].
    pub fn from_str(text: &str, path: impl AsRef<Path>) -> Result<ScaleSetup, OsimError> {
        let path = path.as_ref();
        parse_element(text, path, "ScaleTool", |cx, n| read(cx, n, path))
    }
}

fn read(cx: &Ctx, tool: Node, path: &Path) -> Res<ScaleSetup> {
    let gmm = cx.req_child(tool, "GenericModelMaker")?;
    let model_file = props::text(cx, gmm, "model_file").ok_or_else(|| {
        cx.err(
            gmm,
            "missing required element <model_file> in <GenericModelMaker>",
        )
    })?;
    Ok(ScaleSetup {
        name: name_of(tool).to_string(),
        line: cx.line(tool),
        mass: props::number(cx, tool, "mass")?,
        height: props::number(cx, tool, "height")?,
        age: props::number(cx, tool, "age")?,
        notes: props::text(cx, tool, "notes"),
        generic_model_maker: GenericModelMakerSetup {
            model_file,
            marker_set_file: props::text(cx, gmm, "marker_set_file"),
            line: cx.line(gmm),
        },
        model_scaler: child(tool, "ModelScaler")
            .map(|ms| read_scaler(cx, ms))
            .transpose()?,
        marker_placer: child(tool, "MarkerPlacer")
            .map(|mp| read_placer(cx, mp, path))
            .transpose()?,
    })
}

fn read_scaler(cx: &Ctx, ms: Node) -> Res<ModelScalerSetup> {
    Ok(ModelScalerSetup {
        apply: props::boolean(cx, ms, "apply")?,
        scaling_order: scaling_order(cx, ms)?,
        measurements: set_objects(ms, "MeasurementSet")
            .into_iter()
            .map(|m| read_measurement(cx, m))
            .collect::<Res<_>>()?,
        scales: set_objects(ms, "ScaleSet")
            .into_iter()
            .map(|s| {
                Ok(ManualScaleSetup {
                    segment: props::text(cx, s, "segment").map_or(String::new(), |t| t.value),
                    scales: props::numbers::<3>(cx, s, "scales")?.map_or([1.0; 3], |v| v.value),
                    apply: props::flag(cx, s, "apply", true)?,
                    line: cx.line(s),
                })
            })
            .collect::<Res<_>>()?,
        marker_file: props::text(cx, ms, "marker_file"),
        time_range: props::pair(cx, ms, "time_range")?,
        preserve_mass_distribution: props::boolean(cx, ms, "preserve_mass_distribution")?,
        output_model_file: props::text(cx, ms, "output_model_file"),
        output_scale_file: props::text(cx, ms, "output_scale_file"),
        line: cx.line(ms),
    })
}

fn scaling_order(cx: &Ctx, ms: Node) -> Res<Located<Vec<ScaleStep>>> {
    let Some(order) = props::list(cx, ms, "scaling_order") else {
        return Ok(Located {
            value: Vec::new(),
            line: cx.line(ms),
        });
    };
    let steps = order
        .value
        .iter()
        .map(|w| match w.as_str() {
            "measurements" => Ok(ScaleStep::Measurements),
            "manualScale" => Ok(ScaleStep::ManualScale),
            _ => Err(cx.err(
                child(ms, "scaling_order").unwrap_or(ms),
                format!("unrecognized '{w}' (expecting 'measurements' or 'manualScale')"),
            )),
        })
        .collect::<Res<_>>()?;
    Ok(Located {
        value: steps,
        line: order.line,
    })
}

fn read_measurement(cx: &Ctx, m: Node) -> Res<MeasurementSetup> {
    let name = name_of(m).to_string();
    let marker_pairs = set_objects(m, "MarkerPairSet")
        .into_iter()
        .map(|p| {
            let names = props::list(cx, p, "markers").map_or(Vec::new(), |l| l.value);
            match <[String; 2]>::try_from(names) {
                Ok(markers) => Ok(MarkerPairSetup {
                    markers,
                    line: cx.line(p),
                }),
                Err(names) => Err(cx.err(
                    p,
                    format!(
                        "Measurement '{name}': <markers> must name two markers, found {}",
                        names.len()
                    ),
                )),
            }
        })
        .collect::<Res<_>>()?;
    let body_scales = set_objects(m, "BodyScaleSet")
        .into_iter()
        .map(|b| {
            let mut axes = [false; 3];
            for a in props::list(cx, b, "axes").map_or(Vec::new(), |l| l.value) {
                match a.as_str() {
                    "x" | "X" => axes[0] = true,
                    "y" | "Y" => axes[1] = true,
                    "z" | "Z" => axes[2] = true,
                    _ => return Err(cx.err(b, format!("axis '{a}' is not X, Y or Z"))),
                }
            }
            Ok(BodyScaleSetup {
                body: name_of(b).to_string(),
                axes,
                line: cx.line(b),
            })
        })
        .collect::<Res<_>>()?;
    Ok(MeasurementSetup {
        apply: props::flag(cx, m, "apply", true)?,
        marker_pairs,
        body_scales,
        line: cx.line(m),
        name,
    })
}

fn read_placer(cx: &Ctx, mp: Node, path: &Path) -> Res<MarkerPlacerSetup> {
    Ok(MarkerPlacerSetup {
        apply: props::boolean(cx, mp, "apply")?,
        tasks: tasks::read_child(cx, mp, path)?,
        marker_file: props::text(cx, mp, "marker_file"),
        coordinate_file: props::text(cx, mp, "coordinate_file"),
        time_range: props::pair(cx, mp, "time_range")?,
        output_motion_file: props::text(cx, mp, "output_motion_file"),
        output_model_file: props::text(cx, mp, "output_model_file"),
        output_marker_file: props::text(cx, mp, "output_marker_file"),
        max_marker_movement: props::number(cx, mp, "max_marker_movement")?,
        move_model_markers: props::boolean(cx, mp, "move_model_markers")?,
        line: cx.line(mp),
    })
}
