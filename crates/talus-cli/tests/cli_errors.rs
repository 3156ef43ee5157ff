//! The `talus` binary on bad input: a clear message naming the file (and line), exit code 1,
//! nothing written.

use std::process::Command;

fn talus(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_talus"))
        .args(args)
        .output()
        .expect("runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("talus_cli_{}_{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn missing_model_names_the_file() {
    let (code, _, err) = talus(&["inspect", "/no/such/model.osim"]);
    assert_eq!(code, 1);
    assert!(err.contains("/no/such/model.osim"), "{err}");
}

#[test]
fn garbled_coordinates_name_file_and_line_and_write_nothing() {
    let d = tmp("garbled");
    let model = d.join("m.osim");
    // A one-pin model written by hand (OpenSim 4 layout).
    std::fs::write(&model, r#"<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000"><Model name="pin"><gravity>0 -9.8 0</gravity>
<Ground name="ground"/><BodySet><objects><Body name="rod"><mass>1</mass><mass_center>0 -0.5 0</mass_center><inertia>0.1 0.1 0.1 0 0 0</inertia></Body></objects></BodySet>
<JointSet><objects><PinJoint name="pin"><socket_parent_frame>ground_offset</socket_parent_frame><socket_child_frame>rod_offset</socket_child_frame>
<coordinates><Coordinate name="th"><default_value>0</default_value></Coordinate></coordinates>
<frames><PhysicalOffsetFrame name="ground_offset"><socket_parent>/ground</socket_parent><translation>0 0 0</translation><orientation>0 0 0</orientation></PhysicalOffsetFrame>
<PhysicalOffsetFrame name="rod_offset"><socket_parent>/bodyset/rod</socket_parent><translation>0 0 0</translation><orientation>0 0 0</orientation></PhysicalOffsetFrame></frames>
</PinJoint></objects></JointSet></Model></OpenSimDocument>"#).unwrap();
    let q = d.join("q.mot");
    std::fs::write(
        &q,
        "q\nversion=1\ninDegrees=no\nendheader\ntime\tth\n0\t0.1\n0.01\tabc\n0.02\t0.3\n",
    )
    .unwrap();
    let out = d.join("out.sto");
    let (code, _, err) = talus(&[
        "id",
        "--model",
        model.to_str().unwrap(),
        "--coordinates",
        q.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("q.mot:7"),
        "error should name file and line: {err}"
    );
    assert!(!out.exists(), "nothing may be written on failure");
    // The same run on good data succeeds and writes the output.
    std::fs::write(&q, "q\nversion=1\ninDegrees=no\nendheader\ntime\tth\n0\t0.1\n0.01\t0.2\n0.02\t0.3\n0.03\t0.4\n0.04\t0.5\n0.05\t0.6\n").unwrap();
    let (code, _, err) = talus(&[
        "id",
        "--model",
        model.to_str().unwrap(),
        "--coordinates",
        q.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let t = talus_io::read_sto(&out).unwrap();
    assert_eq!(t.labels, ["th_moment"]);
    assert_eq!(t.nrows(), 6);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn id_without_inputs_says_what_is_missing() {
    let (code, _, err) = talus(&["id"]);
    // The command line cannot be run as given: a usage error.
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--setup") && err.contains("--model"), "{err}");
}

/// Tutorial 5's scale setup copied into `dir` with its inputs made absolute (outputs stay
/// relative, so they would land in `dir/../reference/...`), after `edit`; `None` without the
/// shared data.
fn tutorial5_setup_copy(
    dir: &std::path::Path,
    edit: impl Fn(String) -> String,
) -> Option<std::path::PathBuf> {
    let case =
        talus_testkit::shared_or_skip("tutorial5_setup_copy", "data/opensim/subject01_gait2354")?;
    let mut text = std::fs::read_to_string(case.join("gait2354_Setup_Scale.xml")).unwrap();
    for f in [
        "gait2354_simbody.osim",
        "gait2354_Scale_MarkerSet.xml",
        "subject01_static.trc",
    ] {
        text = text.replace(&format!(" {f} "), &format!(" {} ", case.join(f).display()));
    }
    let p = dir.join("setup.xml");
    std::fs::write(&p, edit(text)).unwrap();
    Some(p)
}

/// Bad scale setups: a marker pair naming an absent marker, an empty time range, a failure in
/// the last step (marker placement) after scaling succeeded, and an output that cannot be
/// written. Each is exit 1 with a message naming the setup and the element, and not one of the
/// five outputs is written (they are staged and renamed only when all are ready).
#[test]
fn scale_failures_name_the_element_and_write_nothing() {
    type Edit = Box<dyn Fn(String) -> String>;
    let cases: [(&str, Edit, &str); 3] = [
        (
            "absent marker",
            Box::new(|t: String| {
                t.replacen(
                    "<markers> V.Sacral Top.Head </markers>",
                    "<markers> V.Sacral No.Such.Marker </markers>",
                    1,
                )
            }),
            "No.Such.Marker",
        ),
        (
            "empty time range",
            Box::new(|t: String| {
                t.replacen(
                    "<time_range>       1.00000000       2.00000000 </time_range>",
                    "<time_range> 2 1 </time_range>",
                    1,
                )
            }),
            "time_range 2 .. 1",
        ),
        (
            "placement fails after scaling",
            Box::new(|t: String| {
                t.replacen(
                    "<time_range>       1.00000000       1.01000000 </time_range>",
                    "<time_range> 50 60 </time_range>",
                    1,
                )
            }),
            "MarkerPlacer time_range",
        ),
    ];
    for (i, (what, edit, expect)) in cases.iter().enumerate() {
        let d = tmp(&format!("scale_bad_{i}"));
        let Some(setup) = tutorial5_setup_copy(&d, edit) else {
            return;
        };
        let out = d.join("out");
        let (code, _, err) = talus(&[
            "scale",
            "--setup",
            setup.to_str().unwrap(),
            "--out-dir",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, 1, "{what}: {err}");
        assert!(
            err.contains("setup.xml") && err.contains(expect),
            "{what}: {err}"
        );
        let written: Vec<_> = std::fs::read_dir(&out)
            .map(|r| r.map(|e| e.unwrap().file_name()).collect())
            .unwrap_or_default();
        assert!(written.is_empty(), "{what}: wrote {written:?}");
        let _ = std::fs::remove_dir_all(&d);
    }
    // The outputs are fine but one of them cannot be written (a read-only earlier talus output
    // of the same name is in the way): the error names it, it keeps its content, and none of
    // the others appears.
    use std::os::unix::fs::PermissionsExt;
    let d = tmp("scale_ro");
    let Some(setup) = tutorial5_setup_copy(&d, |t| t) else {
        return;
    };
    let out = d.join("out");
    std::fs::create_dir_all(&out).unwrap();
    let locked = out.join("subject01_scaleSet_applied.xml");
    let keep = "<!-- written by talus 0.1.0 --> keep me";
    std::fs::write(&locked, keep).unwrap();
    std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o444)).unwrap();
    let (code, _, err) = talus(&[
        "scale",
        "--setup",
        setup.to_str().unwrap(),
        "--out-dir",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("subject01_scaleSet_applied.xml") && err.contains("read-only"),
        "{err}"
    );
    let left: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(
        left,
        ["subject01_scaleSet_applied.xml"],
        "nothing else written"
    );
    assert_eq!(std::fs::read_to_string(&locked).unwrap(), keep);
    std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o644)).unwrap();
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_motion_of_another_model_is_refused_naming_the_file_and_writes_nothing() {
    let (Some(model), Some(motion)) = (
        talus_testkit::shared_or_skip(
            "foreign_motion",
            "data/opensim/reference/subject01_gait2354/subject01_simbody.osim",
        ),
        talus_testkit::shared_or_skip(
            "foreign_motion",
            "data/opensim/arm26/arm26_InverseKinematics.mot",
        ),
    ) else {
        return;
    };
    let d = tmp("foreign_motion");
    let out = d.join("id.sto");
    let (m, q) = (model.to_str().unwrap(), motion.to_str().unwrap());
    for args in [
        vec![
            "id",
            "--model",
            m,
            "--coordinates",
            q,
            "--out",
            out.to_str().unwrap(),
        ],
        vec![
            "analyze",
            "--model",
            m,
            "--coordinates",
            q,
            "--out",
            d.to_str().unwrap(),
        ],
    ] {
        let (code, _, err) = talus(&args);
        assert_eq!(code, 1, "{err}");
        assert!(
            err.contains("arm26_InverseKinematics.mot"),
            "names the file: {err}"
        );
        assert!(err.contains("not a motion of this model"), "{err}");
        assert!(err.contains("'r_shoulder_elev'"), "names a column: {err}");
        assert!(err.contains("'pelvis_tilt'"), "names a coordinate: {err}");
    }
    assert!(!out.exists(), "nothing written");
    let written: Vec<_> = std::fs::read_dir(&d).unwrap().collect();
    assert!(written.is_empty(), "analyze wrote nothing: {written:?}");
}
