#!/usr/bin/env python3
"""Reference outputs of spm1d (0.4.x) for talus-stats' SPM tests.

Writes crates/talus-stats/tests/fixtures/spm1d_reference.json: for a few seeded data sets of
smooth 1-D curves (J x Q, Gaussian-kernel smoothed white noise plus an effect), the outputs of
spm1d's one-sample, paired and two-sample (equal variance) t tests and their inference at
alpha 0.05, two-tailed and one-tailed: the t field, its degrees of freedom, the estimated FWHM,
the resel counts, the critical threshold and each suprathreshold cluster (endpoints, extent,
extent in resels, height, p value).

Usage: python3 tools/spm1d_reference.py [OUT.json]   (needs numpy, scipy, spm1d)
"""
import json
import sys

import numpy as np
import spm1d


def smooth(rng, j, q, fwhm):
    """J curves of Q nodes: white noise convolved with a Gaussian kernel of the given FWHM
    (nodes), normalised to unit variance."""
    sd = fwhm / np.sqrt(8 * np.log(2))
    pad = int(4 * sd) + 1
    x = np.arange(-pad, pad + 1)
    k = np.exp(-0.5 * (x / sd) ** 2)
    k /= np.sqrt((k ** 2).sum())
    y = rng.standard_normal((j, q + 2 * pad))
    return np.array([np.convolve(r, k, mode="valid") for r in y])


def describe(t, two_tailed):
    ti = t.inference(alpha=0.05, two_tailed=two_tailed, interp=True)
    return {
        "zstar": float(ti.zstar),
        "clusters": [
            {
                "endpoints": [float(c.endpoints[0]), float(c.endpoints[1])],
                "extent": float(c.extent),
                "extent_resels": float(c.extentR),
                "height": float(c.h),
                "p": float(c.P),
                "sign": int(c.csign),
            }
            for c in ti.clusters
        ],
    }


def case(name, kind, a, b=None):
    if kind == "one":
        t = spm1d.stats.ttest(a)
    elif kind == "paired":
        t = spm1d.stats.ttest_paired(a, b)
    else:
        t = spm1d.stats.ttest2(a, b, equal_var=True)
    return {
        "name": name,
        "kind": kind,
        "a": a.tolist(),
        "b": None if b is None else b.tolist(),
        "z": [float(v) for v in t.z],
        "df": float(t.df[1]),
        "fwhm": float(t.fwhm),
        "resels": [float(r) for r in t.resels],
        "two_tailed": describe(t, True),
        "one_tailed": describe(t, False),
    }


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "crates/talus-stats/tests/fixtures/spm1d_reference.json"
    rng = np.random.default_rng(20261221)
    q = 101
    bump = np.exp(-0.5 * ((np.arange(q) - 60) / 8.0) ** 2)
    cases = []
    # One-sample: an effect of 1.2 SD peaking at node 60, 10 curves, FWHM 12.
    y = smooth(rng, 10, q, 12.0) + 1.2 * bump
    cases.append(case("one-sample bump", "one", y))
    # One-sample without effect (rough field, FWHM 5): few or no clusters.
    cases.append(case("one-sample null rough", "one", smooth(rng, 8, q, 5.0)))
    # Paired: 8 subjects, B = A + an effect of -1 at node 30 and +0.8 at node 75 plus noise.
    a = smooth(rng, 8, q, 15.0) * 3.0
    eff = -1.0 * np.exp(-0.5 * ((np.arange(q) - 30) / 6.0) ** 2) + 0.8 * np.exp(
        -0.5 * ((np.arange(q) - 75) / 6.0) ** 2
    )
    b = a + eff + 0.35 * smooth(rng, 8, q, 10.0)
    cases.append(case("paired two effects", "paired", a, b))
    # Two-sample, equal variance: 9 and 7 curves, group difference 2.2 SD at node 45.
    ga = smooth(rng, 9, q, 10.0)
    gb = smooth(rng, 7, q, 10.0) + 2.2 * np.exp(-0.5 * ((np.arange(q) - 45) / 10.0) ** 2)
    cases.append(case("two-sample", "two", ga, gb))
    with open(out, "w") as f:
        json.dump({"spm1d": spm1d.__version__, "cases": cases}, f)
    print(f"wrote {out} ({len(cases)} cases, spm1d {spm1d.__version__})")


if __name__ == "__main__":
    main()
