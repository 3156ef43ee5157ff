//! Scaling wrap objects as OpenSim 4.6's `Model::scale` does (`WrapObject::extendScale` and the
//! shapes' own): translation by the body's factors, cylinder radius by the mean of the factors
//! seen along the wrap frame's x and y axes and length along z, sphere radius by the mean
//! factor, ellipsoid radii along each axis. Reference: the `scaled_wrap` records of
//! `talus-dynamics/tests/fixtures/wrap_reference.txt` (tools/opensim_wrap_reference.py).

use std::path::PathBuf;

use talus_model::{Vec3, WrapShape};
use talus_tools::scale::{ScaleFactors, scale_model};

fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../talus-dynamics/tests/fixtures")
}

#[test]
fn wrap_objects_scale_as_opensim() {
    let text = std::fs::read_to_string(fixtures().join("wrap_reference.txt")).expect("fixture");
    let model = talus_osim::load_model(fixtures().join("wrap_cases.osim"))
        .expect("model")
        .model;
    let mut f = ScaleFactors::unity(&model);
    let mut want = Vec::new();
    for line in text.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        let num = |s: &str| s.parse::<f64>().expect("number");
        match w.first().copied() {
            Some("scale_factors") => {
                let b = model.find_body(w[1]).expect("body");
                f.factors[b.index()] = Vec3::new(num(w[2]), num(w[3]), num(w[4]));
            }
            Some("scaled_wrap") => {
                let k = w.iter().position(|s| *s == "dims").expect("dims");
                let t = Vec3::new(num(w[2]), num(w[3]), num(w[4]));
                let dims: Vec<f64> = w[k + 1..].iter().map(|s| num(s)).collect();
                want.push((w[1].to_string(), t, dims));
            }
            _ => {}
        }
    }
    assert!(want.len() >= 4, "scaled wrap records: {}", want.len());
    let (scaled, _) = scale_model(&model, &f, false, -1.0).expect("scales");
    for (name, t, dims) in &want {
        let w = scaled
            .wrap_objects()
            .iter()
            .find(|w| &w.name == name)
            .expect("wrap object");
        let got: Vec<f64> = match &w.shape {
            WrapShape::Cylinder { radius, length } => vec![*radius, *length],
            WrapShape::Sphere { radius } => vec![*radius],
            WrapShape::Ellipsoid { radii } => radii.iter().copied().collect(),
            WrapShape::Unsupported { .. } => panic!("{name}"),
        };
        // Same products and norms as OpenSim: rounding only, 1e-15 m on values of 0.01-0.4 m.
        assert_eq!(got.len(), dims.len(), "{name}");
        for (g, d) in got.iter().zip(dims) {
            assert!((g - d).abs() < 1e-15, "{name}: {got:?} vs {dims:?}");
        }
        assert!(
            (w.body_from_wrap.p - t).norm() < 1e-15,
            "{name}: translation"
        );
    }
}
