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
    assert_eq!(code, 1);
    assert!(err.contains("--setup") && err.contains("--model"), "{err}");
}
