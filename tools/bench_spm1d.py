#!/usr/bin/env python3
"""Times spm1d t tests with inference (the peer of talus-stats' `benches/spm.rs`): 10 curves of 101 nodes,
one-sample and two-sample (equal variance), alpha 0.05 two-tailed. Usage: python3 tools/bench_spm1d.py"""
import time, numpy as np, spm1d
rng = np.random.default_rng(1)
def curves(j, q):
    n = rng.standard_normal((j, q + 8))
    return np.array([[n[r, k:k+9].sum()/3 for k in range(q)] for r in range(j)])
a, b = curves(10, 101), curves(10, 101)
for name, f in [("ttest", lambda: spm1d.stats.ttest(a).inference(0.05, two_tailed=True)),
                ("ttest2 equal_var", lambda: spm1d.stats.ttest2(a, b, equal_var=True).inference(0.05, two_tailed=True))]:
    f()
    n = 200
    t = time.perf_counter()
    for _ in range(n): f()
    print(f"{name}: {1e6*(time.perf_counter()-t)/n:.0f} us per test + inference")
