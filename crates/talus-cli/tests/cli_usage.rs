//! The command line itself:
//!
//! * every numeric option takes a negative number as its value (`--lowpass -1`,
//!   `--time-range -0.5 1`, `--body-mass -70`), then a value outside the option's range is a
//!   clear message: exit 2 where the option alone decides (0 Hz, NaN, a noise that is not
//!   above 0, a DOF other than 8 or 15), exit 1 where the command does (a time range whose
//!   start is after its end or that holds none of the data, a body mass not above 0);
//! * `talus completions SHELL` prints a completion script that knows every subcommand.
//!
//! No shared data needed.

mod common;
use common::talus;
use std::path::Path;

fn s(p: &Path) -> &str {
    p.to_str().expect("UTF-8 path")
}

/// A one-pin model (OpenSim 4 layout) and 8 frames of its coordinate, 0 .. 0.07 s.
fn pin(d: &Path) -> (String, String) {
    let model = d.join("pin.osim");
    std::fs::write(&model, r#"<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000"><Model name="pin"><gravity>0 -9.8 0</gravity>
<Ground name="ground"/><BodySet><objects><Body name="rod"><mass>1</mass><mass_center>0 -0.5 0</mass_center><inertia>0.1 0.1 0.1 0 0 0</inertia></Body></objects></BodySet>
<JointSet><objects><PinJoint name="pin"><socket_parent_frame>ground_offset</socket_parent_frame><socket_child_frame>rod_offset</socket_child_frame>
<coordinates><Coordinate name="th"><default_value>0</default_value></Coordinate></coordinates>
<frames><PhysicalOffsetFrame name="ground_offset"><socket_parent>/ground</socket_parent><translation>0 0 0</translation><orientation>0 0 0</orientation></PhysicalOffsetFrame>
<PhysicalOffsetFrame name="rod_offset"><socket_parent>/bodyset/rod</socket_parent><translation>0 0 0</translation><orientation>0 0 0</orientation></PhysicalOffsetFrame></frames>
</PinJoint></objects></JointSet></Model></OpenSimDocument>"#).expect("write");
    let q = d.join("q.mot");
    let mut text = "q\nversion=1\ninDegrees=no\nendheader\ntime\tth\n".to_string();
    for f in 0..8 {
        text.push_str(&format!("{}\t{}\n", 0.01 * f as f64, 0.1 * f as f64));
    }
    std::fs::write(&q, text).expect("write");
    (s(&model).to_string(), s(&q).to_string())
}

#[test]
fn numeric_options_take_negative_numbers_then_check_their_range() {
    let d = common::temp_dir("cli_usage", "values");
    let (m, q) = pin(&d);
    let out = d.join("out.sto");
    let o = s(&out).to_string();
    let id = |extra: &[&str]| {
        let mut args = vec!["id", "--model", &m, "--coordinates", &q, "--out", &o];
        args.extend_from_slice(extra);
        let _ = std::fs::remove_file(&out);
        talus(&args)
    };
    // Accepted: no filtering, a range starting before the data (narrowed to it).
    let (code, _, err) = id(&["--lowpass", "-1"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(talus_io::read_sto(&out).expect("out").nrows(), 8);
    let (code, _, err) = id(&["--time-range", "-0.5", "0.035"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        talus_io::read_sto(&out).expect("out").time,
        [0.0, 0.01, 0.02, 0.03]
    );
    let (code, _, err) = id(&["--lowpass", "-1e0", "--time-range", "-1", "-0.0"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(talus_io::read_sto(&out).expect("out").time, [0.0]);
    let (code, _, err) = talus(&[
        "analyze",
        "--model",
        &m,
        "--coordinates",
        &q,
        "--lowpass",
        "-1",
        "--time-range",
        "-2",
        "0.02",
        "--out",
        s(&d.join("an")),
    ]);
    assert_eq!(code, 0, "{err}");

    // Refused by the option (exit 2), with what it takes.
    for (args, expect) in [
        (vec!["--lowpass", "0"], "a cut-off of 0 Hz leaves no signal"),
        (vec!["--lowpass", "nan"], "nan is not a finite number"),
        (vec!["--lowpass", "six"], "'six' is not a number"),
        (
            vec!["--time-range", "-1", "inf"],
            "inf is not a finite number",
        ),
    ] {
        let (code, _, err) = id(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(
            err.contains(expect) && !err.contains("unexpected argument"),
            "{args:?}: {err}"
        );
        assert!(!out.exists(), "{args:?}: nothing written");
    }
    // Refused by the command (exit 1), naming the range and the data.
    for (args, expect) in [
        (
            vec!["--time-range", "0.05", "-0.01"],
            "time range 0.05 .. -0.01 s: the start must be a number at or before the end",
        ),
        (
            vec!["--time-range", "-2", "-1"],
            "time range -2 .. -1 s holds none of the data of",
        ),
    ] {
        let (code, _, err) = id(&args);
        assert_eq!(code, 1, "{args:?}: {err}");
        assert!(err.contains(expect), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?}: nothing written");
    }
    for (args, code_expected, expect) in [
        (
            vec![
                "ik",
                "--model",
                &m,
                "--markers",
                "x.trc",
                "--marker-noise",
                "-0.002",
            ],
            2,
            "-0.002 is not above 0",
        ),
        (
            vec![
                "ik",
                "--model",
                &m,
                "--markers",
                "x.trc",
                "--jerk-noise",
                "-5",
            ],
            2,
            "-5 is not above 0",
        ),
        (
            vec!["foot", "export", "--dof", "-8", "--out", &o],
            2,
            "the foot has 8 or 15 degrees of freedom",
        ),
        (
            vec!["foot", "export", "--body-mass", "-70", "--out", &o],
            1,
            "body mass must be > 0 kg, got -70",
        ),
        (
            vec![
                "foot",
                "export",
                "--foot-mass-fraction",
                "-0.01",
                "--out",
                &o,
            ],
            1,
            "-0.01",
        ),
    ] {
        let (code, _, err) = talus(&args);
        assert_eq!(code, code_expected, "{args:?}: {err}");
        assert!(
            err.contains(expect) && !err.contains("unexpected argument"),
            "{args:?}: {err}"
        );
        assert!(!out.exists(), "{args:?}: nothing written");
    }
}

#[test]
fn completions_know_every_subcommand() {
    let (code, script, err) = talus(&["completions", "bash"]);
    assert_eq!(code, 0, "{err}");
    assert!(
        script.contains("_talus()") && script.contains("complete -F _talus"),
        "a bash completion function"
    );
    for sub in [
        "analyze",
        "completions",
        "demo",
        "foot",
        "id",
        "ik",
        "info",
        "inspect",
        "run",
        "scale",
    ] {
        assert!(
            script.contains(&format!("talus,{sub})")),
            "bash script completes {sub}"
        );
    }
    for opt in ["--time-range", "--lowpass", "--setup", "--out-model"] {
        assert!(script.contains(opt), "bash script completes {opt}");
    }
    for shell in ["zsh", "fish", "powershell", "elvish"] {
        let (code, script, err) = talus(&["completions", shell]);
        assert_eq!(code, 0, "{shell}: {err}");
        assert!(
            script.contains("analyze") && script.contains("time-range"),
            "{shell}"
        );
    }
    let (code, _, err) = talus(&["completions", "tcsh"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("possible values"), "{err}");
    let (code, help, _) = talus(&["completions", "--help"]);
    assert_eq!(code, 0);
    assert!(
        help.contains("bash-completion/completions/talus"),
        "--help says how to install: {help}"
    );
}
