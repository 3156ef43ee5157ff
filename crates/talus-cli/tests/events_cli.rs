//! `talus events` on OpenSim's example walk (subject01 walk1): the plates' events, a marker
//! name the trial lacks and a plate whose foot is not known refused naming them.

mod common;

use common::{talus, temp_dir};

const DIR: &str = "data/opensim/subject01_gait2354";

#[test]
fn walk1_events_table_and_refusals() {
    let Some(dir) = talus_testkit::shared_or_skip("events_cli", DIR) else {
        return;
    };
    let d = temp_dir("events_cli", "walk1");
    let (grf, xml, trc) = (
        dir.join("subject01_walk1_grf.mot"),
        dir.join("subject01_walk1_grf.xml"),
        dir.join("subject01_walk1.trc"),
    );
    let out = d.join("events.tsv");
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    let args = |markers: &str, out: &std::path::Path| -> Vec<String> {
        let mut v: Vec<String> = ["events", "--grf", &s(&grf), "--external-loads", &s(&xml)]
            .iter()
            .map(|x| x.to_string())
            .collect();
        v.extend(
            [
                "--markers",
                &s(&trc),
                "--sacrum",
                markers,
                "--heel",
                "R.Heel",
                "L.Heel",
                "--toe",
                "R.Toe.Tip",
                "L.Toe.Tip",
                "--out",
                &s(out),
            ]
            .iter()
            .map(|x| x.to_string()),
        );
        v
    };
    let run = |a: &[String]| talus(&a.iter().map(String::as_str).collect::<Vec<_>>());
    let (code, _, err) = run(&args("V.Sacral", &out));
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&out).unwrap();
    let rows: Vec<&str> = text.lines().filter(|l| !l.starts_with('#')).collect();
    assert_eq!(rows[0], "time\tside\tevent\tsource");
    // Two plates, 7 crossings that bound contacts of at least 50 ms (tests/gait_events.rs of
    // talus-tools checks each against the samples); Zeni's events all fall within 0.1 s of
    // a plate's, or within 0.2 s of the trial's ends, where it finds none.
    assert_eq!(rows.len(), 8, "{text}");
    assert!(
        rows[2].starts_with("0.618178\tright\tfoot_strike\tplate"),
        "{text}"
    );
    // A marker the trial lacks: exit 1, named; nothing written.
    let out2 = d.join("events2.tsv");
    let (code, _, err) = run(&args("Sacrum.Missing", &out2));
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("no marker 'Sacrum.Missing'"), "{err}");
    assert!(!out2.exists());
    // A plate applied to a body whose foot cannot be told: exit 1, naming the force and line.
    let bad = d.join("loads.xml");
    let xml_text = std::fs::read_to_string(&xml)
        .unwrap()
        .replace("calcn_r", "pelvis");
    std::fs::write(&bad, xml_text).unwrap();
    let (code, _, err) = talus(&[
        "events",
        "--grf",
        &s(&grf),
        "--external-loads",
        &s(&bad),
        "--out",
        &s(&out2),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("is applied to 'pelvis'") && err.contains("loads.xml:"),
        "{err}"
    );
    assert!(!out2.exists());
}
