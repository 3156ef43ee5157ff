//! `talus foot conditioning`: the figures it prints are the library's
//! (`talus_foot::foot_conditioning` on the standalone foot) to their 6 significant digits, the
//! left foot's equal the right's (the left model is the mirror image, so every singular value,
//! angle and correlation is the same), so do those of the exported model read back with
//! `--model`, nothing is written, and `--dof` with `--model` is a usage error. No shared data
//! needed.

mod common;
use common::{talus, temp_dir};
use talus_foot::{Dof, FootOptions, Side, Sides};

/// The `result` object of `talus --json foot conditioning ARGS`.
fn figures(args: &[&str]) -> serde_json::Value {
    let mut all = vec!["--json", "foot", "conditioning"];
    all.extend_from_slice(args);
    let (code, out, err) = talus(&all);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("JSON summary");
    assert_eq!(v["written"], serde_json::json!([]), "a read-only command");
    assert_eq!(v["files"]["outputs"], serde_json::json!([]));
    v["result"].clone()
}

/// `a` and `b` agree to the 6 significant digits the command prints (relative 1e-5 covers the
/// rounding of the last digit).
fn close(a: f64, b: f64, what: &str) {
    assert!(
        (a - b).abs() <= 1e-5 * b.abs().max(1e-12),
        "{what}: {a} vs {b}"
    );
}

#[test]
fn figures_are_the_library_ones_on_both_sides() {
    for (dof, n) in [(Dof::Eight, "8"), (Dof::Fifteen, "15")] {
        let model = talus_foot::build_foot(&FootOptions {
            sides: Sides::Right,
            ..FootOptions::with_dof(dof)
        })
        .expect("foot");
        let c = talus_foot::foot_conditioning(&model, Side::Right).expect("conditioning");
        for side in ["r", "l"] {
            let r = figures(&["--dof", n, "--side", side]);
            close(
                r["condition_number"].as_f64().unwrap(),
                c.condition_number,
                "condition",
            );
            close(
                r["scaled_condition_number"].as_f64().unwrap(),
                c.scaled_condition_number,
                "scaled condition",
            );
            let sv = r["singular_values"].as_array().unwrap();
            assert_eq!(sv.len(), c.singular_values.len());
            for (a, b) in sv.iter().zip(&c.singular_values) {
                close(a.as_f64().unwrap(), *b, "singular value");
            }
            let pairs = r["chopart"].as_array().unwrap();
            // 8 DOF: one pair (obl, antpos); 15 DOF: three (pfdf, inev, abad).
            assert_eq!(pairs.len(), if n == "8" { 1 } else { 3 }, "{side} {n}");
            for p in pairs {
                let name = |k: usize| {
                    let s = p["coordinates"][k].as_str().unwrap();
                    format!("{}_r", s.strip_suffix(&format!("_{side}")).unwrap())
                };
                let (a, b) = (c.index(&name(0)).unwrap(), c.index(&name(1)).unwrap());
                close(
                    p["axis_angle_deg"].as_f64().unwrap(),
                    c.axis_angle_deg(a, b),
                    "angle",
                );
                close(
                    p["correlation_held"].as_f64().unwrap(),
                    c.correlation_held(a, b),
                    "correlation held",
                );
                close(
                    p["correlation"].as_f64().unwrap(),
                    c.correlation(a, b).unwrap(),
                    "correlation",
                );
            }
        }
    }
}

/// `talus foot export` then `talus foot conditioning --model` on the file: the same figures as
/// the library on the built model (the export keeps 6 digits or more of every number, and the
/// left foot's markers add zero rows to the right foot's Jacobian), and the folder holds only
/// the exported model afterwards.
#[test]
fn exported_model_gives_the_same_figures_and_nothing_is_written() {
    let d = temp_dir("foot_conditioning", "model");
    let path = d.join("foot8.osim");
    let p = path.to_str().unwrap();
    let (code, _, err) = talus(&["foot", "export", "--dof", "8", "--out", p]);
    assert_eq!(code, 0, "{err}");
    let model = talus_foot::build_foot(&FootOptions::with_dof(Dof::Eight)).expect("foot");
    let c = talus_foot::foot_conditioning(&model, Side::Right).expect("conditioning");
    let r = figures(&["--model", p]);
    close(
        r["condition_number"].as_f64().unwrap(),
        c.condition_number,
        "condition",
    );
    let p0 = &r["chopart"][0];
    let (a, b) = (
        c.index("chopart_obl_r").unwrap(),
        c.index("chopart_antpos_r").unwrap(),
    );
    close(
        p0["axis_angle_deg"].as_f64().unwrap(),
        c.axis_angle_deg(a, b),
        "angle",
    );
    close(
        p0["correlation"].as_f64().unwrap(),
        c.correlation(a, b).unwrap(),
        "correlation",
    );
    let files: Vec<_> = std::fs::read_dir(&*d)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(files, [std::ffi::OsString::from("foot8.osim")]);
}

#[test]
fn dof_and_model_together_are_a_usage_error() {
    let (code, _, err) = talus(&["foot", "conditioning", "--dof", "15", "--model", "m.osim"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("cannot be used with"), "{err}");
    let (code, _, err) = talus(&["foot", "conditioning", "--dof", "9"]);
    assert_eq!(code, 2, "{err}");
}
