//! Binary files where text is expected (a C3D or an image renamed `.trc`, `.mot`, `.osim`,
//! `.xml`; text headers followed by binary bytes; XML whose names hold terminal control
//! characters): every command exits 1 (2 for a setup naming files that are not there), writes nothing, and its standard error is a short
//! message of printable characters (control characters escaped, long quotes shortened), never
//! the file's raw bytes.

mod common;
use std::path::Path;

/// Bytes of no text format: a PNG signature, every byte value, invalid UTF-8 sequences and a
/// terminal escape sequence, repeated past any quoting limit (and with no newline for 4 kB).
fn binary_bytes() -> Vec<u8> {
    let mut b = b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR".to_vec();
    for k in 0..40u32 {
        b.extend(
            (0..=255u8)
                .map(|x| x.wrapping_add(k as u8))
                .filter(|x| *x != b'\n'),
        );
        b.extend_from_slice(b"\xff\xfe\xc3\x28\x1b[2J\x1b]0;title\x07\x08\x08\r");
    }
    b.extend((0..=255u8).cycle().take(4096));
    b
}

/// A one-pin model (OpenSim 4 layout), the valid input beside a broken one.
const PIN_MODEL: &str = r#"<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000"><Model name="pin"><gravity>0 -9.8 0</gravity>
<Ground name="ground"/><BodySet><objects><Body name="rod"><mass>1</mass><mass_center>0 -0.5 0</mass_center><inertia>0.1 0.1 0.1 0 0 0</inertia></Body></objects></BodySet>
<JointSet><objects><PinJoint name="pin"><socket_parent_frame>ground_offset</socket_parent_frame><socket_child_frame>rod_offset</socket_child_frame>
<coordinates><Coordinate name="th"><default_value>0</default_value></Coordinate></coordinates>
<frames><PhysicalOffsetFrame name="ground_offset"><socket_parent>/ground</socket_parent><translation>0 0 0</translation><orientation>0 0 0</orientation></PhysicalOffsetFrame>
<PhysicalOffsetFrame name="rod_offset"><socket_parent>/bodyset/rod</socket_parent><translation>0 0 0</translation><orientation>0 0 0</orientation></PhysicalOffsetFrame></frames>
</PinJoint></objects></JointSet></Model></OpenSimDocument>"#;

/// The broken inputs, by name: (file stem, bytes). Each is written with every extension.
fn broken_inputs() -> Vec<(&'static str, Vec<u8>)> {
    let bin = binary_bytes();
    let after = |head: &[u8]| {
        let mut v = head.to_vec();
        v.extend_from_slice(&bin);
        v
    };
    // XML allows C1 controls (U+0080..U+009F) and bidi overrides in names and text.
    let xml = "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n<OpenSimDocument Version=\"40000\">\n\
        <InverseDynamicsTool name=\"a\u{9b}31mb\u{202e}c\">\n\
        <model_file>\u{9b}2Jm\u{85}.osim</model_file>\n\
        <coordinates_file>q\u{9d}0;x\u{9c}.mot</coordinates_file>\n\
        <lowpass_cutoff_frequency_for_coordinates>6\u{9b}31m</lowpass_cutoff_frequency_for_coordinates>\n\
        </InverseDynamicsTool>\n</OpenSimDocument>\n";
    // A well-formed setup whose paths hold control characters: the commands quote the paths.
    let xml_paths = "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n<OpenSimDocument Version=\"40000\">\n\
        <InverseDynamicsTool name=\"x\">\n\
        <model_file>\u{9b}2Jm\u{202e}lmth.osim</model_file>\n\
        <coordinates_file>q\u{85}.mot</coordinates_file>\n\
        </InverseDynamicsTool>\n</OpenSimDocument>\n";
    let mut inputs = vec![
        ("xml_paths", xml_paths.as_bytes().to_vec()),
        ("binary", bin.clone()),
        (
            "trc_head",
            after(b"PathFileType\t4\t(X/Y/Z)\tx.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n100\t100\t2\t1\tmm\n"),
        ),
        ("mot_head", after(b"name\x1b]0;t\x07\nversion=1\nendheader\n")),
        ("xml_c1", xml.as_bytes().to_vec()),
    ];
    if let Some(c3d) = talus_testkit::shared_dir()
        .map(|s| s.join("data/c3d/walking5.c3d"))
        .filter(|p| p.exists())
    {
        inputs.push(("c3d", std::fs::read(c3d).expect("shared C3D")));
    } else {
        eprintln!(
            "note: the shared C3D is not found (set TALUS_SHARED); testing the synthetic binaries only"
        );
    }
    inputs
}

/// Printable: no control character other than newline (and tab), no replacement character
/// that would betray raw invalid UTF-8 (stderr is checked as bytes).
fn assert_printable(what: &str, err: &[u8]) {
    let text =
        std::str::from_utf8(err).unwrap_or_else(|e| panic!("{what}: stderr is not UTF-8 ({e})"));
    let bad: Vec<char> = text
        .chars()
        .filter(|c| {
            (c.is_control() && *c != '\n' && *c != '\t')
                || matches!(c, '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}')
        })
        .collect();
    assert!(
        bad.is_empty(),
        "{what}: raw control characters {bad:?} in stderr:\n{text}"
    );
    // 2 kB: a message, not a dump (the longest error shortens at 600 characters per cause).
    assert!(
        err.len() < 2048,
        "{what}: {} bytes of stderr:\n{text}",
        err.len()
    );
    assert!(
        text.starts_with("error: ") || text.contains("\nerror: "),
        "{what}: {text}"
    );
}

fn run(what: &str, args: &[&str], dir: &Path) {
    let before = names(dir);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_talus"))
        .args(args)
        .output()
        .expect("the talus binary runs");
    let err = String::from_utf8_lossy(&out.stderr);
    // A setup whose paths name files that are not there cannot be run as given: a usage
    // error (exit 2), refused before anything else is read. Every other binary input is a
    // failed read (exit 1).
    let expected = if what == "xml_paths" && err.contains("cannot be read: no such file") {
        2
    } else {
        1
    };
    assert_eq!(out.status.code(), Some(expected), "{what}: {args:?}: {err}");
    assert!(out.stdout.is_empty(), "{what}: stdout: {:?}", out.stdout);
    assert_printable(&format!("{what}: {args:?}"), &out.stderr);
    assert_eq!(names(dir), before, "{what}: {args:?}: nothing written");
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .expect("folder")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn every_command_on_binary_input_fails_with_a_short_printable_message() {
    let d = common::temp_dir("binary_inputs", "all");
    let model = d.join("pin.osim");
    std::fs::write(&model, PIN_MODEL).expect("write");
    let m = model.to_str().expect("UTF-8");
    let good_q = d.join("q.mot");
    std::fs::write(
        &good_q,
        "q\nversion=1\ninDegrees=no\nendheader\ntime\tth\n0\t0.1\n0.01\t0.2\n0.02\t0.3\n0.03\t0.4\n0.04\t0.5\n0.05\t0.6\n0.06\t0.7\n",
    )
    .expect("write");
    let q = good_q.to_str().expect("UTF-8");
    let inputs = broken_inputs();
    for (stem, bytes) in &inputs {
        for ext in ["trc", "mot", "sto", "osim", "xml", "c3d"] {
            std::fs::write(d.join(format!("{stem}.{ext}")), bytes).expect("write");
        }
    }
    let out = d.join("out");
    let o = out.to_str().expect("UTF-8");
    for (stem, _) in &inputs {
        let f = |ext: &str| {
            d.join(format!("{stem}.{ext}"))
                .to_str()
                .expect("UTF-8")
                .to_string()
        };
        let (trc, mot, sto, osim, xml, c3d) =
            (f("trc"), f("mot"), f("sto"), f("osim"), f("xml"), f("c3d"));
        let oo = format!("{o}/o.osim");
        let om = format!("{o}/o.mot");
        let cases: Vec<Vec<&str>> = vec![
            vec!["inspect", &osim],
            vec!["info", &trc],
            vec!["info", &mot],
            vec!["info", &sto],
            vec!["info", &c3d],
            vec!["run", &xml],
            vec!["id", "--setup", &xml],
            vec!["id", "--model", &osim, "--coordinates", q, "--out", &om],
            vec!["id", "--model", m, "--coordinates", &mot, "--out", &om],
            vec![
                "id",
                "--model",
                m,
                "--coordinates",
                &sto,
                "--lowpass",
                "6",
                "--out",
                &om,
            ],
            vec![
                "id",
                "--model",
                m,
                "--coordinates",
                q,
                "--external-loads",
                &xml,
                "--out",
                &om,
            ],
            vec!["ik", "--setup", &xml],
            vec!["ik", "--model", &osim, "--markers", &trc, "--out", &om],
            vec!["ik", "--model", m, "--markers", &trc, "--out", &om],
            vec!["ik", "--model", m, "--markers", &c3d, "--out", &om],
            vec!["scale", "--setup", &xml, "--out-dir", o],
            vec!["analyze", "--setup", &xml, "--out", o],
            vec!["analyze", "--model", &osim, "--coordinates", q, "--out", o],
            vec!["analyze", "--model", m, "--coordinates", &mot, "--out", o],
            vec!["foot", "graft", "--model", &osim, "--out", &oo],
        ];
        for args in &cases {
            if *stem == "c3d" && args[..] == ["info", c3d.as_str()] {
                // The C3D itself, under its own extension, is valid data.
                continue;
            }
            run(stem, args, &d);
            assert!(!out.exists(), "{stem}: {args:?} wrote into {o}");
        }
    }
}
