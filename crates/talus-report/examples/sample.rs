//! Draws a sample grid to /tmp/talus_sample.{svg,png} (for looking at the style).
fn main() {
    let x: Vec<f64> = (0..101).map(|i| i as f64).collect();
    let y: Vec<f64> = x.iter().map(|v| 10.0 * (v / 16.0).sin()).collect();
    let band = (
        y.iter().map(|v| v - 2.0).collect(),
        y.iter().map(|v| v + 2.0).collect(),
    );
    let panels = vec![
        talus_report::Panel {
            title: "ankle plantar/dorsiflexion".into(),
            x_label: "% stance".into(),
            y_label: "angle (deg)".into(),
            series: vec![
                talus_report::Series {
                    label: "with ligaments".into(),
                    x: x.clone(),
                    y: y.clone(),
                    band: Some(band),
                },
                talus_report::Series {
                    label: "without".into(),
                    x: x.clone(),
                    y: y.iter().map(|v| v * 0.8).collect(),
                    band: None,
                },
            ],
        },
        talus_report::Panel {
            title: "subtalar".into(),
            x_label: "% stance".into(),
            y_label: "moment (N m/kg)".into(),
            series: vec![talus_report::Series {
                label: "mean".into(),
                x: x.clone(),
                y: y.iter().map(|v| v * 0.1).collect(),
                band: None,
            }],
        },
    ];
    talus_report::plot_grid(
        &panels,
        2,
        Some(std::path::Path::new("/tmp/talus_sample.svg")),
        Some(std::path::Path::new("/tmp/talus_sample.png")),
    )
    .unwrap();
}
