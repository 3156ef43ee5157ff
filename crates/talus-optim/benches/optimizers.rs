//! Both optimizers on the extended Rosenbrock function
//! `f(x) = sum_i 100 (x_{i+1} - x_i^2)^2 + (1 - x_i)^2`, n = 100, from the standard start
//! (-1.2, 1, -1.2, 1, ...), with the `Assembler`'s history (50) and a tolerance of 1e-8 so
//! that the run goes to the minimum: unbounded with [`lbfgs`] and [`lbfgsb`] (minimum 0 at
//! x = 1), and with bounds `[-1.5, 0.8]` on every even-indexed variable with [`lbfgsb`] (it
//! ends at a bounded minimum, f = 95.09, with `x_0` at its upper bound). One evaluation of
//! the objective is timed too, to separate the optimizers' own work from the objective's.
//!
//! `cargo bench -p talus-optim --bench optimizers`

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use talus_optim::{lbfgs, lbfgsb};

const N: usize = 100;

fn rosenbrock(x: &[f64], g: &mut [f64]) -> f64 {
    let mut f = 0.0;
    g.fill(0.0);
    for i in 0..x.len() - 1 {
        let a = x[i + 1] - x[i] * x[i];
        let b = 1.0 - x[i];
        f += 100.0 * a * a + b * b;
        g[i] += -400.0 * x[i] * a - 2.0 * b;
        g[i + 1] += 200.0 * a;
    }
    f
}

fn start() -> Vec<f64> {
    (0..N)
        .map(|i| if i % 2 == 0 { -1.2 } else { 1.0 })
        .collect()
}

fn lbfgs_settings() -> lbfgs::LbfgsSettings {
    lbfgs::LbfgsSettings {
        eps: 1e-8,
        ..lbfgs::LbfgsSettings::default()
    }
}

fn lbfgsb_settings() -> lbfgsb::LbfgsbSettings {
    lbfgsb::LbfgsbSettings {
        pgtol: 1e-8,
        ..lbfgsb::LbfgsbSettings::default()
    }
}

fn bounds(bounded: bool) -> (Vec<f64>, Vec<f64>) {
    (0..N)
        .map(|i| {
            if bounded && i % 2 == 0 {
                (-1.5, 0.8)
            } else {
                (f64::NEG_INFINITY, f64::INFINITY)
            }
        })
        .unzip()
}

fn run_lbfgs() -> lbfgs::LbfgsReport {
    let mut x = start();
    lbfgs::minimize(black_box(&mut x), &lbfgs_settings(), rosenbrock)
}

fn run_lbfgsb(lower: &[f64], upper: &[f64]) -> lbfgsb::LbfgsbReport {
    let mut x = start();
    lbfgsb::minimize(
        black_box(&mut x),
        lower,
        upper,
        &lbfgsb_settings(),
        rosenbrock,
    )
}

fn bench(c: &mut Criterion) {
    let x0 = start();
    let mut g = vec![0.0; N];
    c.bench_function("optim/rosenbrock n=100 one evaluation", |b| {
        b.iter(|| rosenbrock(black_box(&x0), &mut g))
    });
    // What is timed: each run must end at its convergence test; unbounded, at the minimum
    // f = 0 (1e-8: measured 6e-21 for lbfgs and 5e-10 for lbfgsb; a run stopped in the
    // valley is orders of magnitude above).
    let r = run_lbfgs();
    assert_eq!(r.status, lbfgs::LbfgsStatus::Converged, "{r:?}");
    assert!(r.f < 1e-8, "{r:?}");
    eprintln!(
        "lbfgs unbounded: {} evaluations, f {:e}",
        r.evaluations, r.f
    );
    c.bench_function("optim/lbfgs rosenbrock n=100 unbounded", |b| {
        b.iter(run_lbfgs)
    });
    for bounded in [false, true] {
        let (lower, upper) = bounds(bounded);
        let name = if bounded { "bounded" } else { "unbounded" };
        let r = run_lbfgsb(&lower, &upper);
        assert!(r.status.converged(), "{name}: {r:?}");
        assert!(bounded || r.f < 1e-8, "{name}: {r:?}");
        eprintln!("lbfgsb {name}: {} evaluations, f {:e}", r.evaluations, r.f);
        c.bench_function(&format!("optim/lbfgsb rosenbrock n=100 {name}"), |b| {
            b.iter(|| run_lbfgsb(&lower, &upper))
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
