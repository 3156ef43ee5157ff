//! `talus_optim::lbfgsb` against Simbody's own L-BFGS-B (`lbfgsb.cpp`) built
//! standalone: the same problems, the same settings, the recorded runs in
//! tests/fixtures/lbfgsb_reference.txt (see its header for how they were made).
//!
//! The Rust implementation performs the same floating-point operations in the same order as
//! that build (sequential reference-BLAS dot products, `dpotf2` Cholesky), so the runs are
//! expected to agree to the last bit; the tolerances below leave room only for a different
//! `sin`, `cos`, `exp` or `ln` in the C library (four problems use them).

use talus_optim::lbfgsb::{self, LbfgsbSettings, LbfgsbStatus};

const INF: f64 = f64::INFINITY;

/// One recorded run.
#[derive(Debug, Default)]
struct Reference {
    task: String,
    iterations: usize,
    evaluations: usize,
    skipped: usize,
    epsmch: f64,
    f: f64,
    /// Per evaluation: f and sum_k (k + 1) x_k.
    evals: Vec<(f64, f64)>,
    x: Vec<f64>,
}

fn fixture() -> Vec<(String, Reference)> {
    let p = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/lbfgsb_reference.txt"
    );
    let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{p}: {e}"));
    let mut runs: Vec<(String, Reference)> = Vec::new();
    for (ln, line) in text.lines().enumerate() {
        if line.starts_with('#') || line.trim().is_empty() {
            continue;
        }
        let (key, rest) = line.split_once(' ').unwrap_or((line, ""));
        let num = |s: &str| -> f64 {
            s.parse()
                .unwrap_or_else(|e| panic!("{p}:{}: {s}: {e}", ln + 1))
        };
        if key == "run" {
            runs.push((rest.to_string(), Reference::default()));
            continue;
        }
        let r = &mut runs.last_mut().expect("a run first").1;
        match key {
            "task" => r.task = rest.to_string(),
            "iterations" => r.iterations = num(rest) as usize,
            "evaluations" => r.evaluations = num(rest) as usize,
            "skipped" => r.skipped = num(rest) as usize,
            "epsmch" => r.epsmch = num(rest),
            "f" => r.f = num(rest),
            "eval" => {
                let v: Vec<f64> = rest.split_whitespace().map(num).collect();
                r.evals.push((v[0], v[1]));
            }
            "x" => r.x = rest.split_whitespace().map(num).collect(),
            "new_x_after_evaluation" | "end" => {}
            other => panic!("{p}:{}: unknown key {other}", ln + 1),
        }
    }
    runs
}

type Objective = Box<dyn FnMut(&[f64], &mut [f64]) -> f64>;

/// L-BFGS-B's driver1 problem: a chained Rosenbrock-type function.
fn driver1(x: &[f64], g: &mut [f64]) -> f64 {
    let n = x.len();
    let mut f = 0.25 * (x[0] - 1.0) * (x[0] - 1.0);
    for i in 1..n {
        let t = x[i] - x[i - 1] * x[i - 1];
        f += t * t;
    }
    f *= 4.0;
    let mut t1 = x[1] - x[0] * x[0];
    g[0] = 2.0 * (x[0] - 1.0) - 16.0 * x[0] * t1;
    for i in 1..n - 1 {
        let t2 = t1;
        t1 = x[i + 1] - x[i] * x[i];
        g[i] = 8.0 * t2 - 16.0 * x[i] * t1;
    }
    g[n - 1] = 8.0 * t1;
    f
}

/// Extended Rosenbrock: `sum_i 100 (x_{i+1} - x_i^2)^2 + (1 - x_i)^2`.
fn rosen(x: &[f64], g: &mut [f64]) -> f64 {
    let n = x.len();
    let mut f = 0.0;
    g.iter_mut().for_each(|v| *v = 0.0);
    for i in 0..n - 1 {
        let a = x[i + 1] - x[i] * x[i];
        let b = 1.0 - x[i];
        f += 100.0 * a * a + b * b;
        g[i] += -400.0 * x[i] * a - 2.0 * b;
        g[i + 1] += 200.0 * a;
    }
    f
}

/// `x'Ax/2 - b'x`, `A` tridiagonal (4 on the diagonal, -1 beside), `b_i = 3 sin(i + 1)`.
fn quad(x: &[f64], g: &mut [f64]) -> f64 {
    let n = x.len();
    let mut f = 0.0;
    for i in 0..n {
        let mut ax = 4.0 * x[i];
        if i > 0 {
            ax -= x[i - 1];
        }
        if i + 1 < n {
            ax -= x[i + 1];
        }
        let b = 3.0 * (i as f64 + 1.0).sin();
        g[i] = ax - b;
        f += 0.5 * x[i] * ax - b * x[i];
    }
    f
}

/// Moré's trigonometric function: `sum_i r_i^2`,
/// `r_i = n - sum_j cos x_j + (i + 1)(1 - cos x_i) - sin x_i`.
fn trig(x: &[f64], g: &mut [f64]) -> f64 {
    let n = x.len();
    let mut sc = 0.0;
    for v in x {
        sc += v.cos();
    }
    let mut r = vec![0.0; n];
    let mut f = 0.0;
    for i in 0..n {
        r[i] = n as f64 - sc + (i + 1) as f64 * (1.0 - x[i].cos()) - x[i].sin();
        f += r[i] * r[i];
    }
    let mut rs = 0.0;
    for v in &r {
        rs += v;
    }
    for k in 0..n {
        g[k] = 2.0 * (rs * x[k].sin() + r[k] * ((k + 1) as f64 * x[k].sin() - x[k].cos()));
    }
    f
}

/// A problem of the fixture: start, bounds, settings, objective.
struct Problem {
    x0: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    settings: LbfgsbSettings,
    f: Objective,
}

fn settings(m: usize, factr: f64, pgtol: f64) -> LbfgsbSettings {
    LbfgsbSettings {
        history: m,
        pgtol,
        factr,
        max_iterations: None,
    }
}

/// The problems of the reference driver, by name.
fn problem(name: &str) -> Problem {
    let d1 = |m, factr, pgtol, f: Objective| {
        let n = 25;
        let lower = (0..n)
            .map(|i| if i % 2 == 0 { 1.0 } else { -100.0 })
            .collect();
        Problem {
            x0: vec![3.0; n],
            lower,
            upper: vec![100.0; n],
            settings: settings(m, factr, pgtol),
            f,
        }
    };
    let qbox = |m, x0: Vec<f64>| {
        let n = 12;
        let mut lower = vec![-0.5; n];
        let mut upper = vec![0.6; n];
        lower[4] = 0.25; // a fixed variable
        upper[4] = 0.25;
        Problem {
            x0,
            lower,
            upper,
            settings: settings(m, 1e7, 1e-10),
            f: Box::new(quad),
        }
    };
    let mut q0 = vec![0.1; 12];
    q0[4] = 0.25;
    let alt = |n: usize| -> Vec<f64> {
        (0..n)
            .map(|i| if i % 2 == 1 { 1.0 } else { -1.2 })
            .collect()
    };
    let one_sided = |m| {
        let n = 12;
        Problem {
            x0: alt(n),
            lower: (0..n)
                .map(|i| if i % 3 == 0 { 1.1 } else { -INF })
                .collect(),
            upper: (0..n).map(|i| if i % 3 == 1 { 0.8 } else { INF }).collect(),
            settings: settings(m, 1e7, 1e-9),
            f: Box::new(rosen),
        }
    };
    let unbounded = |m| Problem {
        x0: alt(10),
        lower: vec![-INF; 10],
        upper: vec![INF; 10],
        settings: settings(m, 1e7, 1e-9),
        f: Box::new(rosen),
    };
    match name {
        "driver1_m5" => d1(5, 1e7, 1e-5, Box::new(driver1)),
        "driver1_m50" => d1(50, 1e7, 1e-5, Box::new(driver1)),
        "driver1_pgtol_early" => d1(50, 1e7, 1e-2, Box::new(driver1)),
        "driver1_factr_1e12" => d1(5, 1e12, 0.0, Box::new(driver1)),
        "quad_box_m50" => qbox(50, q0),
        "quad_box_m5" => qbox(5, q0),
        "quad_start_outside" => qbox(
            50,
            (0..12)
                .map(|i| if i % 2 == 1 { 2.0 } else { -3.0 })
                .collect(),
        ),
        "rosen_one_sided_m5" => one_sided(5),
        "rosen_one_sided_m50" => one_sided(50),
        "rosen_unbounded_m5" => unbounded(5),
        "rosen_unbounded_m50" => unbounded(50),
        "wrong_gradient" => Problem {
            x0: vec![3.0, -2.0, 0.5],
            lower: vec![-10.0; 3],
            upper: vec![10.0; 3],
            settings: settings(5, 1e7, 1e-5),
            f: Box::new(|x: &[f64], g: &mut [f64]| {
                let mut f = 0.0;
                for i in 0..x.len() {
                    let w = (i + 1) as f64;
                    f += (x[i] - 1.0) * (x[i] - 1.0) * w;
                    g[i] = -2.0 * (x[i] - 1.0) * w; // negated on purpose
                }
                f
            }),
        },
        "driver1_gradient_turns_wrong" => {
            let mut count = 0;
            d1(
                5,
                1e7,
                1e-5,
                Box::new(move |x: &[f64], g: &mut [f64]| {
                    let f = driver1(x, g);
                    count += 1;
                    if count >= 9 {
                        g.iter_mut().for_each(|v| *v = -*v);
                    }
                    f
                }),
            )
        }
        "trig_box" => Problem {
            x0: vec![0.1; 10],
            lower: vec![-0.1; 10],
            upper: vec![1.0; 10],
            settings: settings(5, 1e7, 1e-10),
            f: Box::new(trig),
        },
        "log_humps" => Problem {
            x0: vec![0.0; 8],
            lower: (0..8)
                .map(|i| if i % 2 == 0 { -1.0 } else { -INF })
                .collect(),
            upper: (0..8).map(|i| if i % 2 == 0 { 2.0 } else { INF }).collect(),
            settings: settings(5, 1e7, 1e-10),
            f: Box::new(|x: &[f64], g: &mut [f64]| {
                let mut f = 0.0;
                for i in 0..x.len() {
                    let c = (i + 1) as f64 / 3.0;
                    let e = x[i] - c;
                    f += (1.0 + 10.0 * e * e).ln() + 0.01 * x[i] * x[i];
                    g[i] = 20.0 * e / (1.0 + 10.0 * e * e) + 0.02 * x[i];
                }
                f
            }),
        },
        "steep_exp" => Problem {
            x0: vec![1.0; 6],
            lower: vec![-5.0; 6],
            upper: vec![5.0; 6],
            settings: settings(5, 1e7, 1e-10),
            f: Box::new(|x: &[f64], g: &mut [f64]| {
                let mut f = 0.0;
                for i in 0..x.len() {
                    let a = 1.0 + i as f64;
                    let e = (a * x[i]).exp();
                    f += e - 2.0 * a * x[i];
                    g[i] = a * e - 2.0 * a;
                }
                f
            }),
        },
        "overshoot" => Problem {
            // the first trial passes the sufficient-decrease test with ftol 1e-4, not 1e-3
            x0: vec![1.0, 0.5],
            lower: vec![-10.0; 2],
            upper: vec![10.0; 2],
            settings: settings(5, 1e7, 1e-10),
            f: Box::new(|x: &[f64], g: &mut [f64]| {
                let mut f = 0.0;
                for i in 0..x.len() {
                    g[i] = 1.999 * x[i];
                    f += 0.5 * 1.999 * x[i] * x[i];
                }
                f
            }),
        },
        other => panic!("no problem {other}"),
    }
}

fn status_of(task: &str) -> LbfgsbStatus {
    match task {
        "CONVERGENCE: NORM OF PROJECTED GRADIENT <= PGTOL" => {
            LbfgsbStatus::ConvergedProjectedGradient
        }
        "CONVERGENCE: REL_REDUCTION_OF_F <= FACTR*EPSMCH" => {
            LbfgsbStatus::ConvergedRelativeReduction
        }
        "ABNORMAL_TERMINATION_IN_LNSRCH" => LbfgsbStatus::AbnormalLineSearch(-9),
        other => panic!("unexpected task {other}"),
    }
}

fn rel(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (a - b).abs() / a.abs().max(b.abs())
    }
}

/// Every recorded run is reproduced: the same stop, the same numbers of evaluations,
/// iterations and skipped updates, every evaluated point (its f and a weighted sum of its
/// coordinates) and the final point.
#[test]
fn runs_match_simbody_lbfgsb() {
    let runs = fixture();
    assert_eq!(runs.len(), 17, "the fixture holds the 17 driver runs");
    let mut worst: f64 = 0.0;
    for (name, r) in &runs {
        let mut p = problem(name);
        let mut x = p.x0.clone();
        let mut evals: Vec<(f64, f64)> = Vec::new();
        let mut outside = 0usize;
        let (lo, hi) = (p.lower.clone(), p.upper.clone());
        let rep = lbfgsb::minimize(&mut x, &p.lower, &p.upper, &p.settings, |x, g| {
            let f = (p.f)(x, g);
            let s: f64 = x.iter().enumerate().map(|(k, v)| (k + 1) as f64 * v).sum();
            evals.push((f, s));
            outside += (0..x.len())
                .filter(|&i| x[i] < lo[i] || x[i] > hi[i])
                .count();
            f
        });
        // dpmeps in the reference build is the double epsilon the module uses
        assert_eq!(r.epsmch, f64::EPSILON, "{name}: epsmch");
        let expected = status_of(&r.task);
        match (rep.status, expected) {
            // the reference's abnormal end on these problems is always the 20-evaluation one
            (LbfgsbStatus::AbnormalLineSearch(i), LbfgsbStatus::AbnormalLineSearch(_)) => {
                assert_eq!(i, -9, "{name}: info")
            }
            (s, e) => assert_eq!(s, e, "{name}: status ({})", r.task),
        }
        // counts are exact: any deviation of the algorithm changes them
        assert_eq!(rep.evaluations, r.evaluations, "{name}: evaluations");
        assert_eq!(evals.len(), r.evaluations, "{name}: calls of the objective");
        assert_eq!(rep.iterations, r.iterations, "{name}: iterations");
        assert_eq!(rep.skipped_updates, r.skipped, "{name}: skipped updates");
        assert_eq!(outside, 0, "{name}: evaluated points outside the box");
        for (k, (ours, theirs)) in evals.iter().zip(&r.evals).enumerate() {
            let (df, ds) = (rel(ours.0, theirs.0), rel(ours.1, theirs.1));
            worst = worst.max(df).max(ds);
            // 1e-10 relative: the same operations in the same order agree to the last bit;
            // the margin covers a different libm (sin, cos, exp, ln). An algorithmic
            // difference (another step, another breakpoint) shows at 1e-3 or more.
            assert!(
                df <= 1e-10 && ds <= 1e-10,
                "{name}: evaluation {k}: f {} vs {}, x-sum {} vs {}",
                ours.0,
                theirs.0,
                ours.1,
                theirs.1
            );
        }
        for (i, (a, b)) in x.iter().zip(&r.x).enumerate() {
            let d = rel(*a, *b);
            worst = worst.max(d);
            // 1e-10 relative, as above
            assert!(d <= 1e-10, "{name}: x[{i}] {a} vs {b}");
        }
        // 1e-10 relative, as above
        assert!(rel(rep.f, r.f) <= 1e-10, "{name}: f {} vs {}", rep.f, r.f);
    }
    eprintln!(
        "lbfgsb reference: {} runs, largest relative difference {worst:e}",
        runs.len()
    );
}

/// The driver1 solution of L-BFGS-B's documentation: bounds active at the odd-numbered
/// (1-based) variables near the end of the chain, f near 0.
#[test]
fn driver1_reaches_its_known_minimum() {
    let mut p = problem("driver1_m5");
    let mut x = p.x0.clone();
    let rep = lbfgsb::minimize(&mut x, &p.lower, &p.upper, &p.settings, |x, g| (p.f)(x, g));
    assert!(rep.status.converged(), "{:?}", rep.status);
    // 1e-8: the minimum is 0 (all x = 1 is feasible); factr 1e7 stops at a relative
    // reduction of 2.2e-9 of f, f ~ 1e-9 measured
    assert!(rep.f < 1e-8, "f {}", rep.f);
    // 1e-3: x_1 (lower bound 1) and its neighbours are within the chain's tolerance of 1
    assert!(
        (x[0] - 1.0).abs() < 1e-3 && (x[1] - 1.0).abs() < 1e-3,
        "{x:?}"
    );
}
