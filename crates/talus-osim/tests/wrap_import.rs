//! Reading wrap objects and path wraps: typed shapes, quadrants, methods and ranges; bad values
//! are errors naming the file and line; wrap types talus does not apply are kept (WrapTorus) or
//! dropped (types it does not read) with a warning naming the path.
//!
//! Input: `talus-dynamics/tests/fixtures/wrap_cases.osim` (written by OpenSim 4.6 through
//! `tools/opensim_wrap_reference.py`), edited in memory.

use std::path::PathBuf;

use talus_model::{WrapMethod, WrapQuadrant, WrapShape};
use talus_osim::load_model;

fn original() -> String {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../talus-dynamics/tests/fixtures/wrap_cases.osim");
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Writes `text` to a fresh file and loads it.
fn load_text(text: &str, tag: &str) -> Result<talus_osim::LoadedModel, talus_osim::OsimError> {
    let dir = std::env::temp_dir().join(format!("talus-wrap-import-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let p = dir.join("m.osim");
    std::fs::write(&p, text).expect("write");
    load_model(&p)
}

/// 1-based line of the first occurrence of `needle`.
fn line_of(text: &str, needle: &str) -> u32 {
    let off = text.find(needle).expect("needle");
    1 + text[..off].matches('\n').count() as u32
}

#[test]
fn shapes_quadrants_methods_and_ranges_are_read() {
    let m = load_text(&original(), "ok").expect("loads").model;
    let wo = |n: &str| {
        m.wrap_objects()
            .iter()
            .find(|w| w.name == n)
            .unwrap_or_else(|| panic!("{n}"))
    };
    assert_eq!(
        wo("cylA").shape,
        WrapShape::Cylinder {
            radius: 0.03,
            length: 0.2
        }
    );
    assert_eq!(
        wo("cylNY").quadrant,
        WrapQuadrant::Half { axis: 1, sign: -1 }
    );
    // OpenSim's "x" is +x.
    assert_eq!(
        wo("cylPX").quadrant,
        WrapQuadrant::Half { axis: 0, sign: 1 }
    );
    assert_eq!(wo("sph").shape, WrapShape::Sphere { radius: 0.03 });
    assert!(matches!(wo("ell").shape, WrapShape::Ellipsoid { radii } if radii.x == 0.045));
    assert!(!wo("cylOff").active);
    let path = |n: &str| {
        &m.actuators()
            .iter()
            .find(|a| a.name == n)
            .expect("actuator")
            .path
    };
    assert_eq!(path("ell_axial").wraps[0].method, WrapMethod::Axial);
    assert_eq!(path("ell_midpoint").wraps[0].method, WrapMethod::Midpoint);
    assert_eq!(path("cyl_range").wraps[0].range, [2, 3]);
    assert_eq!(path("cyl_all").wraps[0].range, [-1, -1]);
    let two = path("two_wraps");
    let names: Vec<&str> = two
        .wraps
        .iter()
        .map(|w| m.wrap_object(w.wrap_object).name.as_str())
        .collect();
    assert_eq!(names, ["cylA", "sph2"]);
}

#[test]
fn bad_wrap_values_name_file_and_line() {
    let text = original();
    let cyl_line = line_of(&text, "<WrapCylinder name=\"cylA\">");
    let pw_line = line_of(&text, "<PathWrap name=\"pathwrap\">");
    let cases = [
        (
            "quadrant",
            text.replacen(
                "<quadrant>all</quadrant>",
                "<quadrant>sideways</quadrant>",
                1,
            ),
            cyl_line,
            "quadrant 'sideways'",
        ),
        (
            "radius",
            text.replacen(
                "<radius>0.029999999999999999</radius>",
                "<radius>-0.03</radius>",
                1,
            ),
            cyl_line,
            "radius -0.03",
        ),
        (
            "method",
            text.replacen("<method>hybrid</method>", "<method>spiral</method>", 1),
            pw_line,
            "method 'spiral'",
        ),
        (
            "range",
            text.replacen(
                "<method>hybrid</method>",
                "<method>hybrid</method><range>3 4</range>",
                1,
            ),
            pw_line,
            "range 3 4",
        ),
    ];
    for (tag, bad, line, what) in cases {
        let e = load_text(&bad, tag).expect_err(tag);
        assert_eq!(e.line, line, "{tag}: {e}");
        assert!(e.path.ends_with("m.osim"), "{tag}: {e}");
        assert!(e.to_string().contains(what), "{tag}: {e}");
    }
}

#[test]
fn unsupported_wrap_types_warn_with_the_path() {
    let text = original();
    let torus = "<WrapTorus name=\"tor\"><inner_radius>0.01</inner_radius>\
                 <outer_radius>0.05</outer_radius></WrapTorus>\
                 <WrapDoubleCylinderObst name=\"dco\"></WrapDoubleCylinderObst>";
    let edited = text
        .replacen(
            "<WrapCylinder name=\"cylA\">",
            &format!("{torus}<WrapCylinder name=\"cylA\">"),
            1,
        )
        .replacen(
            "<wrap_object>cylA</wrap_object>",
            "<wrap_object>tor</wrap_object>",
            1,
        )
        .replacen(
            "<wrap_object>cylT</wrap_object>",
            "<wrap_object>dco</wrap_object>",
            1,
        );
    let loaded = load_text(&edited, "torus").expect("loads");
    let m = &loaded.model;
    let warned = |path: &str, obj: &str| {
        loaded
            .warnings
            .iter()
            .any(|w| w.element_type == "PathWrap" && w.name == obj && w.message.contains(path))
    };
    // The torus is kept (and exported) but not applied; the path keeps its reference.
    assert!(warned("cyl_all", "tor"), "{:#?}", loaded.warnings);
    let tor = m
        .wrap_objects()
        .iter()
        .find(|w| w.name == "tor")
        .expect("kept");
    assert!(!tor.shape.is_supported());
    let a = |n: &str| {
        m.actuators()
            .iter()
            .find(|a| a.name == n)
            .expect("actuator")
    };
    assert_eq!(a("cyl_all").path.wraps.len(), 1);
    // A type talus does not read: its wrap is dropped, with a warning naming the path.
    assert!(warned("cyl_tilted", "dco"), "{:#?}", loaded.warnings);
    assert!(a("cyl_tilted").path.wraps.is_empty());
    // And no warning for the supported objects.
    assert!(
        !loaded
            .warnings
            .iter()
            .any(|w| w.element_type == "WrapCylinder" || w.element_type == "WrapSphere")
    );
}
