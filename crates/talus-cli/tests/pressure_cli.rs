//! `talus pressure info|contacts` and `talus grf split` on the synthetic stance of
//! talus-pressure's tests (four load patches with known forces, written in the RSscan layout),
//! the real RSscan samples where the shared folder has them, and bad input.

mod common;
#[allow(dead_code)]
#[path = "../../talus-pressure/tests/common/synth.rs"]
mod synth;

use std::path::Path;

use common::{talus, temp_dir};
use talus_osim::setup::ExternalLoads;
use talus_pressure::write::{RsScanStyle, write_rsscan};
use talus_pressure::{PlatePose, Recording};
use talus_trial::Table;

fn write_stance(dir: &Path) -> (std::path::PathBuf, Recording, synth::Truth) {
    let (rec, truth) = synth::stance();
    let mut text = Vec::new();
    write_rsscan(&rec, RsScanStyle::default(), &mut text).unwrap();
    let p = dir.join("stance.txt");
    std::fs::write(&p, text).unwrap();
    (p, rec, truth)
}

const PLATE: [&str; 5] = ["--pitch", "7.62", "5.08", "--unit", "N"];

fn json(out: &str) -> serde_json::Value {
    serde_json::from_str(out).unwrap_or_else(|e| panic!("{e}: {out}"))
}

/// `talus grf split --pressure P --grf G --method M --out-dir O EXTRA... PLATE...`.
fn grf_split(
    pressure: &Path,
    grf: &Path,
    method: &str,
    out: &Path,
    extra: &[&str],
    plate: &[&str],
) -> (i32, String, String) {
    let base = [
        "grf",
        "split",
        "--pressure",
        pressure.to_str().unwrap(),
        "--grf",
        grf.to_str().unwrap(),
        "--method",
        method,
        "--out-dir",
        out.to_str().unwrap(),
    ];
    talus(&[&base[..], extra, plate].concat())
}

#[test]
fn info_and_contacts_of_the_synthetic_stance() {
    let d = temp_dir("pressure_cli", "info");
    let (p, _, _) = write_stance(&d);
    let ps = p.to_str().unwrap();
    let (code, out, err) = talus(&[&["pressure", "info", ps, "--json"][..], &PLATE].concat());
    assert_eq!(code, 0, "{err}");
    let v = json(&out);
    assert_eq!(v["frames"], 91);
    assert_eq!(
        (v["rows"].clone(), v["cols"].clone()),
        (48.into(), 40.into())
    );
    assert!((v["rate_hz"].as_f64().unwrap() - 125.0).abs() < 1e-9);
    let pics = d.join("pics");
    let (code, out, err) = talus(
        &[
            &[
                "pressure",
                "contacts",
                ps,
                "--json",
                "--out",
                pics.to_str().unwrap(),
            ][..],
            &PLATE,
        ]
        .concat(),
    );
    assert_eq!(code, 0, "{err}");
    let v = json(&out);
    let list = v.as_array().unwrap();
    assert_eq!(list.len(), 1);
    assert_eq!(list[0]["first_frame"], 6);
    assert_eq!(list[0]["last_frame"], 84);
    assert_eq!(list[0]["side"], "right");
    assert_eq!(list[0]["partial"], false);
    // Per-frame force: frames 6 to 84, the synthetic patches' total (N per sensor) to the
    // JSON's 1e-3 N rounding.
    let (_, truth) = synth::stance();
    let force = list[0]["force_n"].as_array().unwrap();
    assert_eq!(force.len(), 79);
    for (i, f) in force.iter().enumerate() {
        let want: f64 = truth.force[6 + i].iter().sum();
        assert!(
            (f.as_f64().unwrap() - want).abs() <= 5e-4 + 1e-12 * want,
            "frame {}",
            6 + i
        );
    }
    assert_eq!(list[0]["cop_mm"].as_array().unwrap().len(), 79);
    let svg = std::fs::read_to_string(pics.join("contacts.svg")).unwrap();
    assert!(
        talus_text::signature::is_signed(svg.as_bytes()) && svg.contains("pitch 7.62 x 5.08 mm")
    );
    assert!(
        std::fs::read(pics.join("contacts.png"))
            .unwrap()
            .starts_with(b"\x89PNG")
    );
    // --sides overrides the footprint.
    let (code, out, _) = talus(
        &[
            &["pressure", "contacts", ps, "--json", "--sides", "left"][..],
            &PLATE,
        ]
        .concat(),
    );
    assert_eq!(code, 0);
    assert_eq!(json(&out)[0]["side"], "left");
    // A side that is neither: the command line is refused before anything is read.
    let (code, _, err) =
        talus(&[&["pressure", "contacts", ps, "--sides", "up"][..], &PLATE].concat());
    assert_eq!(code, 2, "{err}");
    // A count that is not the contacts': found after reading (exit 1).
    let (code, _, err) =
        talus(&[&["pressure", "contacts", ps, "--sides", "l,r"][..], &PLATE].concat());
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("2 sides for 1 contacts"), "{err}");
}

/// The plate's load at the pressure frames: vertical = the pressure's total, a shear and a
/// free moment, applied at the pressure's centre of pressure (computed here sensor by sensor).
fn plate_table(rec: &Recording) -> Table {
    plate_table_at(rec, 0.0, &PlatePose::default())
}

/// As [`plate_table`], the plate's clock behind the pressure's by `offset` and the plate
/// placed at `pose`.
fn plate_table_at(rec: &Recording, offset: f64, pose: &PlatePose) -> Table {
    let labels: Vec<String> = [
        "force_vx", "force_vy", "force_vz", "force_px", "force_py", "force_pz", "torque_x",
        "torque_y", "torque_z",
    ]
    .iter()
    .map(|l| format!("ground_{l}"))
    .collect();
    let mut t = Table::new(labels);
    t.meta.name = "plate".into();
    t.meta.version = Some(1);
    for f in 0..rec.nframes() {
        let (mut w, mut x, mut y) = (0.0, 0.0, 0.0);
        for r in 0..rec.rows {
            for c in 0..rec.cols {
                let v = rec.frame(f)[r * rec.cols + c];
                let p = rec.sensor_centre(r, c);
                w += v;
                x += v * p[0];
                y += v * p[1];
            }
        }
        let cop = if w > 0.0 {
            pose.to_lab([x / w, y / w])
        } else {
            [0.0; 3]
        };
        let row = [
            0.15 * w,
            w,
            0.04 * w,
            cop[0],
            cop[1],
            cop[2],
            0.0,
            0.002 * w,
            0.0,
        ];
        t.push_row(rec.times[f] - offset, &row).unwrap();
    }
    t
}

#[test]
fn grf_split_by_points_and_footprint_gives_each_segment_its_share() {
    let d = temp_dir("pressure_cli", "split");
    let (p, rec, truth) = write_stance(&d);
    let grf = d.join("plate_grf.mot");
    talus_io::write_sto(&grf, &plate_table(&rec)).unwrap();
    let lm = synth::landmarks();
    let points = d.join("points.txt");
    let mut text = String::from("# contact landmark x_mm y_mm\n");
    for (name, q) in [
        ("calcaneus", lm.calcaneus),
        ("met5", lm.met5),
        ("met1", lm.met1),
        ("toes", lm.toes),
    ] {
        text.push_str(&format!("0 {name} {} {}\n", q[0] * 1e3, q[1] * 1e3));
    }
    std::fs::write(&points, text).unwrap();
    for method in ["points", "footprint"] {
        let out = d.join(format!("out_{method}"));
        let mut extra = vec!["--json"];
        if method == "points" {
            extra.extend(["--points", points.to_str().unwrap()]);
        }
        let (code, stdout, err) = grf_split(&p, &grf, method, &out, &extra, &PLATE);
        assert_eq!(code, 0, "{err}");
        let v = json(&stdout);
        // Plate COP = pressure COP: the residual is rounding of the .mot's values (1e-9 N m).
        assert!(
            v["result"]["max_moment_residual_nm"].as_f64().unwrap() < 1e-9,
            "{v}"
        );
        assert_eq!(v["result"]["unassigned_samples"], 0);
        // The files as `talus id` reads them: ExternalLoads + its datafile.
        let xml = out.join("plate_grf_segments.xml");
        let loads_file = ExternalLoads::read(&xml).unwrap();
        let data = talus_io::read_sto(out.join(loads_file.datafile.as_deref().unwrap())).unwrap();
        let loads = loads_file.to_loads(&data, "x", "y").unwrap();
        let bodies: Vec<&str> = loads.loads().iter().map(|l| l.body.as_str()).collect();
        assert_eq!(bodies, ["calcn_r", "midfoot_r", "forefoot_r", "toes_r"]);
        let plate = plate_table(&rec);
        for f in 0..rec.nframes() {
            let total: f64 = truth.force[f].iter().sum();
            let fp = &plate.row(f)[..3];
            for dim in 0..3 {
                let sum: f64 = loads
                    .loads()
                    .iter()
                    .map(|l| l.force.as_ref().unwrap()[f][dim])
                    .sum();
                // Sum = plate force; the .mot keeps shortest round-trip digits: 1e-9 N.
                assert!(
                    (sum - fp[dim]).abs() < 1e-9,
                    "{method} frame {f}: {sum} vs {}",
                    fp[dim]
                );
                for (k, l) in loads.loads().iter().enumerate() {
                    let want = if total > 0.0 {
                        truth.force[f][k] / total * fp[dim]
                    } else {
                        0.0
                    };
                    let got = l.force.as_ref().unwrap()[f][dim];
                    assert!(
                        (got - want).abs() <= 1e-9 * total.max(1.0),
                        "{method} frame {f} {}: {got} vs {want}",
                        l.body
                    );
                }
            }
        }
        for e in ["mot", "xml", "svg", "png"] {
            assert!(out.join(format!("plate_grf_segments.{e}")).exists());
        }
    }
}

#[test]
fn grf_split_register_recovers_offset_and_pose() {
    let d = temp_dir("pressure_cli", "register");
    let (p, rec, _) = write_stance(&d);
    let grf = d.join("plate_grf.mot");
    let pose = PlatePose::with_yaw(20f64.to_radians(), [0.8, 0.0, 0.25]);
    talus_io::write_sto(&grf, &plate_table_at(&rec, 0.0312, &pose)).unwrap();
    let out = d.join("out");
    let (code, stdout, err) = grf_split(
        &p,
        &grf,
        "footprint",
        &out,
        &["--register", "--json"],
        &PLATE,
    );
    assert_eq!(code, 0, "{err}");
    let v = json(&stdout);
    let r = &v["result"]["registration"];
    // The plate samples fall on the pressure frames at the true offset, where the correlation
    // is 1; the search stops at 1e-7 s (the .mot's times keep their digits).
    assert!(
        (r["time_offset_s"].as_f64().unwrap() - 0.0312).abs() < 2e-7,
        "{r}"
    );
    assert!((r["yaw_deg"].as_f64().unwrap() - 20.0).abs() < 1e-3, "{r}");
    let o = r["origin_m"].as_array().unwrap();
    for (got, want) in o.iter().zip([0.8, 0.0, 0.25]) {
        assert!((got.as_f64().unwrap() - want).abs() < 1e-5, "{r}");
    }
    // Registered, the split's moment residual is that of the fit (COP RMS < 1e-6 m x ~700 N).
    assert!(
        v["result"]["max_moment_residual_nm"].as_f64().unwrap() < 1e-3,
        "{v}"
    );
    // --register with a given offset is a usage error.
    let (code, _, _) = grf_split(
        &p,
        &grf,
        "footprint",
        &out,
        &["--register", "--time-offset", "0.1", "--force"],
        &PLATE,
    );
    assert_eq!(code, 2);
}

#[test]
fn bad_pressure_input_is_refused_and_nothing_written() {
    let d = temp_dir("pressure_cli", "bad");
    let (p, rec, _) = write_stance(&d);
    let grf = d.join("plate_grf.mot");
    talus_io::write_sto(&grf, &plate_table(&rec)).unwrap();
    // Truncate inside frame 40: its header is line 40 * 50 + 1 (48 rows + blank per frame).
    let text = std::fs::read_to_string(&p).unwrap();
    let lines: Vec<&str> = text.split("\r\n").collect();
    assert!(lines[40 * 50].starts_with("Frame 40 "));
    let cut = d.join("cut.txt");
    std::fs::write(&cut, lines[..40 * 50 + 20].join("\r\n")).unwrap();
    let out = d.join("out");
    let split = |file: &Path, plate: &[&str]| grf_split(file, &grf, "footprint", &out, &[], plate);
    let (code, _, err) = split(&cut, &PLATE);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("cut.txt, line 2020, frame 40") && err.contains("truncated frame"),
        "{err}"
    );
    assert!(!out.exists(), "nothing written");
    // No pitch: the command line cannot run as given (exit 2).
    let (code, _, err) = split(&p, &["--unit", "N"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--pitch"), "{err}");
    assert!(!out.exists());
    // A time offset that moves the plate off the recording: no contact overlaps it.
    let (code, _, err) = grf_split(&p, &grf, "footprint", &out, &["--time-offset", "5"], &PLATE);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("--time-offset"), "{err}");
    assert!(!out.exists());
    // An output that is the input: refused before anything is read (exit 2), the input kept.
    let pics = d.join("pics");
    std::fs::create_dir_all(&pics).unwrap();
    let inside = pics.join("contacts.svg");
    std::fs::copy(&p, &inside).unwrap();
    let before = std::fs::read(&inside).unwrap();
    let (code, _, err) = talus(
        &[
            &[
                "pressure",
                "contacts",
                inside.to_str().unwrap(),
                "--out",
                pics.to_str().unwrap(),
            ][..],
            &PLATE,
        ]
        .concat(),
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("it is an input"), "{err}");
    assert_eq!(std::fs::read(&inside).unwrap(), before);
    assert!(!pics.join("contacts.png").exists());
    // --method points without --points: exit 2.
    let (code, _, err) = grf_split(&p, &grf, "points", &out, &[], &PLATE);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--points"), "{err}");
}

#[test]
fn real_samples_contacts() {
    for n in [1, 2] {
        let rel = format!("data/pressure/rsscan_barefoot_{n}.zip");
        let Some(zip) = talus_testkit::shared_or_skip("real_samples_contacts", &rel) else {
            return;
        };
        let d = temp_dir("pressure_cli", &format!("real{n}"));
        let ok = std::process::Command::new("unzip")
            .args(["-q", "-d", d.to_str().unwrap(), zip.to_str().unwrap()])
            .status();
        if !ok.is_ok_and(|s| s.success()) {
            eprintln!("SKIP real_samples_contacts: unzip not available");
            return;
        }
        let file = std::fs::read_dir(&*d)
            .unwrap()
            .next()
            .unwrap()
            .unwrap()
            .path();
        let (code, out, err) = talus(
            &[
                &["pressure", "contacts", file.to_str().unwrap(), "--json"][..],
                &PLATE,
            ]
            .concat(),
        );
        assert_eq!(code, 0, "{err}");
        let v = json(&out);
        let got: Vec<(u64, u64, String, bool)> = v
            .as_array()
            .unwrap()
            .iter()
            .map(|c| {
                (
                    c["first_frame"].as_u64().unwrap(),
                    c["last_frame"].as_u64().unwrap(),
                    c["side"].as_str().unwrap().to_string(),
                    c["partial"].as_bool().unwrap(),
                )
            })
            .collect();
        // What the peak-pressure pictures show (BENCHMARKS.md / the issue's note): sample 1 a
        // right foot cut by the plate's start and the recording's first frame, then a left and a
        // right; sample 2 a left already down at frame 0, right, left, a right running into the
        // last frame and a left heel strike in the last 10 frames.
        let want: Vec<(u64, u64, &str, bool)> = if n == 1 {
            vec![
                (0, 75, "right", true),
                (57, 137, "left", false),
                (120, 202, "right", false),
            ]
        } else {
            vec![
                (0, 35, "left", true),
                (6, 115, "right", false),
                (87, 186, "left", false),
                (160, 248, "right", true),
                (239, 248, "left", true),
            ]
        };
        let got_ref: Vec<(u64, u64, &str, bool)> = got
            .iter()
            .map(|(a, b, s, p)| (*a, *b, s.as_str(), *p))
            .collect();
        assert_eq!(got_ref, want, "sample {n}");
    }
}

/// `--plate PLATE.toml` gives what the flags would; a flag wins over the file; a bad plate file
/// is refused (exit 1) naming the file and the line and column, or the key.
#[test]
fn a_plate_file_holds_the_settings() {
    let d = temp_dir("pressure_cli", "plate_file");
    let (p, _, _) = write_stance(&d);
    let ps = p.to_str().unwrap();
    let plate = d.join("rsscan.toml");
    std::fs::write(&plate, "pitch_mm = [7.62, 5.08]\nunit = \"N\"\nlink = 3\n").unwrap();
    let pl = plate.to_str().unwrap();
    let (code, with_file, err) = talus(&["pressure", "info", ps, "--json", "--plate", pl]);
    assert_eq!(code, 0, "{err}");
    let (code, with_flags, err) =
        talus(&[&["pressure", "info", ps, "--json"][..], &PLATE].concat());
    assert_eq!(code, 0, "{err}");
    assert_eq!(json(&with_file), json(&with_flags));
    // A flag wins: the pitch given on the command line, not the file's.
    let (code, out, err) = talus(&[
        "pressure", "info", ps, "--json", "--plate", pl, "--pitch", "5", "5",
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(json(&out)["pitch_mm"], serde_json::json!([5.0, 5.0]));
    for (text, needle) in [
        (
            "pitch_mm = [7.62, 5.08]\nunits = \"N\"\n",
            "rsscan.toml:2:1",
        ),
        ("pitch_mm = [7.62, 5.08\nunit = \"N\"\n", "rsscan.toml:"),
        (
            "pitch_mm = [7.62, -5.08]\nunit = \"N\"\n",
            "pitch_mm = -5.08",
        ),
        ("pitch_mm = [7.62, 5.08]\nrate_hz = 0.0\n", "rate_hz = 0"),
    ] {
        std::fs::write(&plate, text).unwrap();
        let (code, _, err) = talus(&["pressure", "info", ps, "--plate", pl]);
        assert_eq!(code, 1, "{text:?}: {err}");
        assert!(err.contains(needle), "{text:?}: {err}");
    }
}
