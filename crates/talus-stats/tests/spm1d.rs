//! talus-stats' SPM against spm1d 0.4.55 on seeded smooth data (the fixture written by
//! `tools/spm1d_reference.py`: one-sample, paired and two-sample tests, inference at 0.05
//! one- and two-tailed), and on its own against the false-positive rate of smooth null
//! fields (the property random field theory promises, not spm1d's numbers).

use serde::Deserialize;
use talus_stats::spm::{self, SpmT};

#[derive(Deserialize)]
struct Fixture {
    cases: Vec<Case>,
}

#[derive(Deserialize)]
struct Case {
    name: String,
    kind: String,
    a: Vec<Vec<f64>>,
    b: Option<Vec<Vec<f64>>>,
    z: Vec<f64>,
    df: f64,
    fwhm: f64,
    resels: [f64; 2],
    two_tailed: Reference,
    one_tailed: Reference,
}

#[derive(Deserialize)]
struct Reference {
    zstar: f64,
    clusters: Vec<RefCluster>,
}

#[derive(Deserialize)]
struct RefCluster {
    endpoints: [f64; 2],
    extent: f64,
    extent_resels: f64,
    height: f64,
    p: f64,
    sign: i8,
}

fn close(what: &str, got: f64, want: f64, rel: f64, abs: f64) {
    assert!(
        (got - want).abs() <= abs + rel * want.abs(),
        "{what}: talus {got:.15e}, spm1d {want:.15e}"
    );
}

fn run(c: &Case) -> SpmT {
    match c.kind.as_str() {
        "one" => spm::ttest(&c.a, None),
        "paired" => spm::ttest_paired(&c.a, c.b.as_ref().expect("b")),
        _ => spm::ttest2(&c.a, c.b.as_ref().expect("b")),
    }
    .expect("test")
}

#[test]
fn equals_spm1d_on_seeded_smooth_data() {
    let text = include_str!("fixtures/spm1d_reference.json");
    let fx: Fixture = serde_json::from_str(text).expect("fixture");
    assert_eq!(fx.cases.len(), 4);
    let mut clusters_seen = 0;
    for c in &fx.cases {
        let t = run(c);
        let n = &c.name;
        // The field, its smoothness and resels: the same arithmetic in another order
        // (sums over 7-16 curves): 1e-12 relative.
        assert_eq!(t.z.len(), c.z.len());
        for (q, (a, b)) in t.z.iter().zip(&c.z).enumerate() {
            close(&format!("{n}: t at node {q}"), *a, *b, 1e-12, 1e-12);
        }
        assert_eq!(t.df, c.df, "{n}: df");
        close(&format!("{n}: FWHM"), t.fwhm, c.fwhm, 1e-12, 0.0);
        close(
            &format!("{n}: resels"),
            t.resels[1],
            c.resels[1],
            1e-12,
            0.0,
        );
        for (two, r) in [(true, &c.two_tailed), (false, &c.one_tailed)] {
            let i = t.inference(0.05, two);
            let what = format!("{n} ({})", if two { "two-tailed" } else { "one-tailed" });
            // spm1d finds zstar with Nelder-Mead to xtol 1e-9; talus bisects to 1e-12: the two
            // agree to the looser, 1e-8.
            close(&format!("{what}: zstar"), i.zstar, r.zstar, 0.0, 1e-8);
            assert_eq!(i.clusters.len(), r.clusters.len(), "{what}: clusters");
            for (k, (a, b)) in i.clusters.iter().zip(&r.clusters).enumerate() {
                clusters_seen += 1;
                assert_eq!(a.sign, b.sign, "{what}: cluster {k} sign");
                // Endpoints are interpolated at zstar: its 1e-8 difference over a slope of
                // about 0.1-1 per node moves them by up to 1e-7 node.
                for e in 0..2 {
                    let got = [a.endpoints.0, a.endpoints.1][e];
                    close(
                        &format!("{what}: cluster {k} end {e}"),
                        got,
                        b.endpoints[e],
                        0.0,
                        1e-6,
                    );
                }
                close(
                    &format!("{what}: cluster {k} extent"),
                    a.extent,
                    b.extent,
                    0.0,
                    2e-6,
                );
                close(
                    &format!("{what}: cluster {k} extent (resels)"),
                    a.extent_resels,
                    b.extent_resels,
                    0.0,
                    2e-6,
                );
                close(
                    &format!("{what}: cluster {k} height"),
                    a.height,
                    b.height,
                    0.0,
                    1e-8,
                );
                // p = 1 - exp(-Ec exp(-beta k^2)): its sensitivity to the extent's 2e-6 is below
                // 1e-5 relative; an underflowed 0 in spm1d (1 - exp(-x) for x < 1e-17) is
                // compared absolutely.
                close(&format!("{what}: cluster {k} p"), a.p, b.p, 1e-5, 1e-15);
            }
        }
    }
    // The fixture has clusters of both signs, one- and two-tailed (6 in all).
    assert_eq!(clusters_seen, 6);
}

/// A smooth Gaussian field: white noise (talus-synth's seeded normals) convolved with a
/// Gaussian kernel of `fwhm` nodes, unit variance.
fn smooth_field(rng: &mut talus_synth::Rng, q: usize, fwhm: f64) -> Vec<f64> {
    let sd = fwhm / (8.0 * std::f64::consts::LN_2).sqrt();
    let pad = (4.0 * sd) as usize + 1;
    let kernel: Vec<f64> = (0..=2 * pad)
        .map(|i| (-0.5 * ((i as f64 - pad as f64) / sd).powi(2)).exp())
        .collect();
    let norm = kernel.iter().map(|k| k * k).sum::<f64>().sqrt();
    let noise: Vec<f64> = (0..q + 2 * pad).map(|_| rng.normal()).collect();
    (0..q)
        .map(|n| {
            kernel
                .iter()
                .enumerate()
                .map(|(i, k)| k * noise[n + i])
                .sum::<f64>()
                / norm
        })
        .collect()
}

/// Under the null hypothesis (no effect anywhere) a test at 0.05 must reject in 5 % of
/// experiments, which is what the RFT threshold is for: 2000 one-sample experiments of 10
/// smooth curves (FWHM 15 nodes, 101 nodes) reject in 5 % +- 1.5 % (the binomial SD of 2000
/// draws is 0.49 %: 3 SD, plus room for the RFT approximation's own error, slightly
/// conservative for few curves; measured 4.55 % on 2026-12-21). The uncorrected threshold
/// (the 97.5 % t quantile, node by node) rejects in far more (measured 50 %; asserted above
/// 20 %): the test can tell a corrected threshold from an uncorrected one.
#[test]
fn rejects_five_percent_of_smooth_null_experiments() {
    let mut rng = talus_synth::Rng::new(2026);
    let (experiments, curves, q) = (2000, 10, 101);
    let (mut rejected, mut uncorrected) = (0, 0);
    for _ in 0..experiments {
        let y: Vec<Vec<f64>> = (0..curves)
            .map(|_| smooth_field(&mut rng, q, 15.0))
            .collect();
        let t = spm::ttest(&y, None).expect("test");
        if t.inference(0.05, true).rejects_null() {
            rejected += 1;
        }
        let node = statrs_t_quantile(0.975, t.df);
        if t.z.iter().any(|z| z.abs() > node) {
            uncorrected += 1;
        }
    }
    let rate = rejected as f64 / experiments as f64;
    eprintln!(
        "false-positive rate {:.2} % (RFT), {:.1} % (uncorrected node by node)",
        100.0 * rate,
        100.0 * uncorrected as f64 / experiments as f64
    );
    assert!(
        (0.035..=0.065).contains(&rate),
        "false-positive rate {rate}"
    );
    assert!(
        uncorrected as f64 / experiments as f64 > 0.2,
        "uncorrected {uncorrected} of {experiments}"
    );
}

/// The `p` quantile of Student's t with `df` degrees of freedom, by bisection on spm's own
/// survival function through the RFT probability of a single node (0 resels: `P(T > u)`).
fn statrs_t_quantile(p: f64, df: f64) -> f64 {
    let sf = |u: f64| spm::rft_probability(1, 0.0, u, df, [1.0, 0.0], Some(1));
    let (mut lo, mut hi) = (0.0, 50.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if sf(mid) > 1.0 - p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn bad_curves_are_refused_with_their_place() {
    let ok = vec![vec![0.0, 1.0, 2.0], vec![1.0, 2.0, 2.5]];
    let e = spm::ttest(&[vec![1.0, 2.0]], None).unwrap_err();
    assert!(e.to_string().contains("1 curves"), "{e}");
    let ragged = vec![vec![0.0, 1.0, 2.0], vec![1.0, 2.0]];
    let e = spm::ttest(&ragged, None).unwrap_err();
    assert!(e.to_string().contains("curve 1: 2 nodes"), "{e}");
    let nan = vec![vec![0.0, 1.0, 2.0], vec![1.0, f64::NAN, 2.0]];
    let e = spm::ttest(&nan, None).unwrap_err();
    assert!(e.to_string().contains("curve 1, node 1"), "{e}");
    let three = vec![ok[0].clone(), ok[1].clone(), ok[0].clone()];
    let e = spm::ttest_paired(&three, &ok).unwrap_err();
    assert!(e.to_string().contains("paired groups differ"), "{e}");
}
