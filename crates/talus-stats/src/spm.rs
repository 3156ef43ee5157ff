//! Statistical parametric mapping of 1-D curves (Pataky 2010, J Biomech 43:1976; Friston et
//! al. 2007), the conventions and numbers of the spm1d package (0.4, `spm1d.stats`): t tests
//! node by node over `Q` nodes of `J` curves, the field's smoothness estimated from the
//! residuals, and random field theory (RFT) for the probability that a smooth random field
//! of that roughness exceeds a height anywhere (the critical threshold `zstar`) or exceeds it
//! over a cluster of a given extent (cluster p values).
//!
//! * **Tests** (the general linear model of spm1d's `glm` for the three designs):
//!   one-sample (`y - mu`), paired (`a - b`, a one-sample test of the differences) and
//!   two-sample with equal variances (`a` against `b`, spm1d's `ttest2(..., equal_var=True)`;
//!   spm1d's default there estimates unequal variances by ReML, which talus does not do).
//!   `t = c'b / sqrt(s^2 c'(X'X)^-1 c + eps)` at every node, `s^2` the residual sum of squares
//!   over `J - rank(X)` degrees of freedom, `eps` the machine epsilon (as spm1d).
//! * **Smoothness**: `FWHM = 1 / mean_q sqrt(v_q / (4 ln 2))`, `v_q = sum_j (dr_jq)^2 / (sum_j
//!   r_jq^2 + eps)` with `dr` the gradient of the residuals along the nodes (central
//!   differences inside, one-sided at the two ends: numpy's `gradient`), in nodes.
//! * **Resels** (resolution elements) of an unbroken field sampled at its nodes:
//!   `[1, (Q - 1) / FWHM]`.
//! * **RFT probability** of `c` clusters of extent at least `k` resels above `u` (spm12's
//!   `spm_P_RF` in one dimension, one field): Euler-characteristic densities of a t field
//!   with `v` degrees of freedom `EC0 = P(T > u)`, `EC1 = sqrt(4 ln 2) / (2 pi) (1 + u^2 /
//!   v)^((1 - v) / 2)` (each at least `eps`), expected upcrossings `Ec = R0 EC0 + R1 EC1`,
//!   expected resels per upcrossing `Ek = EC0 / EC1`, `P(extent >= k) = exp(-beta k^2)` with
//!   `beta = (Gamma(3/2) / Ek)^2` (1 for `k = 0`), and `P = 1 - Poisson_cdf(c - 1; (Ec + eps)
//!   P(extent >= k))`. For the height alone (`c = 1`, `k = 0`) the Bonferroni bound
//!   `Q P(T > u)` is taken when smaller, and the single-node probability `P(T > u)` when
//!   larger (spm1d's `withBonf=True`, its default).
//! * **Inference** at `alpha`: `zstar` solves `P(u) = alpha` (`alpha / 2` two-tailed);
//!   suprathreshold clusters are the runs of nodes with `z >= zstar` (and `z <= -zstar`
//!   two-tailed), their ends interpolated linearly to the threshold between the last node
//!   below and the first above (not at the field's ends); extent `x1 - x0` nodes (1 if 0),
//!   height the least `|z|` over the cluster and its interpolated ends, p value the RFT
//!   probability of one cluster of its extent in resels above its height (doubled and capped
//!   at 1 two-tailed).
//!
//! Checked against spm1d 0.4.55 on seeded smooth data (`tools/spm1d_reference.py`, the
//! fixture in `tests/fixtures`), and on its own against the false-positive rate of smooth
//! Gaussian fields under the null hypothesis (`tests/spm1d.rs`).

use serde::Serialize;
use statrs::distribution::{ContinuousCDF, StudentsT};
use statrs::function::gamma::gamma;

use crate::StatsError;

/// Machine epsilon, where spm1d adds it (numpy's `finfo(float).eps`).
const EPS: f64 = f64::EPSILON;

/// A t field: the statistic at every node, its degrees of freedom, smoothness and resels.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpmT {
    /// t at every node.
    pub z: Vec<f64>,
    /// Degrees of freedom of the error.
    pub df: f64,
    /// Estimated full width at half maximum of the residuals' smoothness (nodes).
    pub fwhm: f64,
    /// Resel counts `[R0, R1]`.
    pub resels: [f64; 2],
}

/// A suprathreshold cluster of an [`Inference`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cluster {
    /// First and last node, interpolated to the threshold (fractional nodes).
    pub endpoints: (f64, f64),
    /// Extent (nodes).
    pub extent: f64,
    /// Extent in resels (`extent / FWHM`).
    pub extent_resels: f64,
    /// Least `|t|` over the cluster.
    pub height: f64,
    /// +1 above `zstar`, -1 below `-zstar`.
    pub sign: i8,
    /// Cluster-level p value.
    pub p: f64,
}

/// The inference on an [`SpmT`] at a significance level.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Inference {
    /// Significance level.
    pub alpha: f64,
    /// Two-tailed (clusters of both signs, `alpha / 2` per tail).
    pub two_tailed: bool,
    /// Critical threshold.
    pub zstar: f64,
    /// The clusters, in node order.
    pub clusters: Vec<Cluster>,
}

impl Inference {
    /// True if any cluster crosses the threshold (the null hypothesis is rejected).
    pub fn rejects_null(&self) -> bool {
        !self.clusters.is_empty()
    }
}

/// The curves as `J` rows of `Q` nodes, checked: at least `min_rows` rows, every row `Q >= 2`
/// nodes long, every value finite.
pub(crate) fn check_rows(
    name: &'static str,
    y: &[Vec<f64>],
    min_rows: usize,
) -> Result<usize, StatsError> {
    if y.len() < min_rows {
        return Err(StatsError::TooFewCurves {
            group: name,
            found: y.len(),
            needed: min_rows,
        });
    }
    let q = y[0].len();
    if q < 2 {
        return Err(StatsError::TooFewNodes { found: q });
    }
    for (j, row) in y.iter().enumerate() {
        if row.len() != q {
            return Err(StatsError::Ragged {
                group: name,
                curve: j,
                found: row.len(),
                expected: q,
            });
        }
        if let Some(n) = row.iter().position(|v| !v.is_finite()) {
            return Err(StatsError::NotFinite {
                group: name,
                curve: j,
                node: n,
            });
        }
    }
    Ok(q)
}

fn mean_rows(y: &[Vec<f64>], q: usize) -> Vec<f64> {
    let mut m = vec![0.0; q];
    for row in y {
        for (a, v) in m.iter_mut().zip(row) {
            *a += v;
        }
    }
    m.iter_mut().for_each(|a| *a /= y.len() as f64);
    m
}

/// The t field of contrast `c'b` (per node, `effect`) with residuals `r`, `df` degrees of
/// freedom and `cxxc = c'(X'X)^-1 c`.
fn t_field(effect: &[f64], r: &[Vec<f64>], df: f64, cxxc: f64) -> SpmT {
    let q = effect.len();
    let z = (0..q)
        .map(|n| {
            let ss: f64 = r.iter().map(|row| row[n] * row[n]).sum();
            effect[n] / (ss / df * cxxc + EPS).sqrt()
        })
        .collect();
    let fwhm = estimate_fwhm(r);
    SpmT {
        z,
        df,
        fwhm,
        resels: [1.0, (q - 1) as f64 / fwhm],
    }
}

/// One-sample t test of `y` (J curves) against `mu` (default 0 at every node).
///
/// # Errors
/// Fewer than 2 curves, fewer than 2 nodes, ragged rows or `mu` of another length, a
/// non-finite value.
pub fn ttest(y: &[Vec<f64>], mu: Option<&[f64]>) -> Result<SpmT, StatsError> {
    let q = check_rows("y", y, 2)?;
    let shifted: Vec<Vec<f64>> = match mu {
        Some(m) => {
            check_rows("mu", std::slice::from_ref(&m.to_vec()), 1)?;
            if m.len() != q {
                return Err(StatsError::Ragged {
                    group: "mu",
                    curve: 0,
                    found: m.len(),
                    expected: q,
                });
            }
            y.iter()
                .map(|row| row.iter().zip(m).map(|(a, b)| a - b).collect())
                .collect()
        }
        None => y.to_vec(),
    };
    let mean = mean_rows(&shifted, q);
    let r: Vec<Vec<f64>> = shifted
        .iter()
        .map(|row| row.iter().zip(&mean).map(|(a, m)| a - m).collect())
        .collect();
    let j = y.len() as f64;
    Ok(t_field(&mean, &r, j - 1.0, 1.0 / j))
}

/// Paired t test: the one-sample test of `a - b` (curve by curve; `a` and `b` the same
/// subjects in the same order).
///
/// # Errors
/// As [`ttest`]; `a` and `b` of different sizes.
pub fn ttest_paired(a: &[Vec<f64>], b: &[Vec<f64>]) -> Result<SpmT, StatsError> {
    let q = check_rows("a", a, 2)?;
    let qb = check_rows("b", b, 2)?;
    if a.len() != b.len() || q != qb {
        return Err(StatsError::Unpaired {
            a: (a.len(), q),
            b: (b.len(), qb),
        });
    }
    let d: Vec<Vec<f64>> = a
        .iter()
        .zip(b)
        .map(|(x, y)| x.iter().zip(y).map(|(u, v)| u - v).collect())
        .collect();
    ttest(&d, None)
}

/// Two-sample t test of `a` against `b` with equal variances (pooled): positive where `a`
/// is the larger.
///
/// # Errors
/// As [`ttest`] (each group at least 1 curve, 3 in all); groups of different node counts.
pub fn ttest2(a: &[Vec<f64>], b: &[Vec<f64>]) -> Result<SpmT, StatsError> {
    let q = check_rows("a", a, 1)?;
    let qb = check_rows("b", b, 1)?;
    if q != qb {
        return Err(StatsError::Ragged {
            group: "b",
            curve: 0,
            found: qb,
            expected: q,
        });
    }
    if a.len() + b.len() < 3 {
        return Err(StatsError::TooFewCurves {
            group: "a and b",
            found: a.len() + b.len(),
            needed: 3,
        });
    }
    let (ma, mb) = (mean_rows(a, q), mean_rows(b, q));
    let r: Vec<Vec<f64>> = a
        .iter()
        .map(|row| row.iter().zip(&ma).map(|(x, m)| x - m).collect())
        .chain(
            b.iter()
                .map(|row| row.iter().zip(&mb).map(|(x, m)| x - m).collect()),
        )
        .collect();
    let effect: Vec<f64> = ma.iter().zip(&mb).map(|(x, y)| x - y).collect();
    let (ja, jb) = (a.len() as f64, b.len() as f64);
    Ok(t_field(&effect, &r, ja + jb - 2.0, 1.0 / ja + 1.0 / jb))
}

/// The smoothness of residual curves `r` (J x Q) as a FWHM in nodes (module doc).
pub fn estimate_fwhm(r: &[Vec<f64>]) -> f64 {
    let q = r.first().map_or(0, Vec::len);
    let mut sum = 0.0;
    let mut count = 0;
    for n in 0..q {
        let (mut ssq, mut v) = (0.0, 0.0);
        for row in r {
            ssq += row[n] * row[n];
            let d = if n == 0 {
                row[1] - row[0]
            } else if n == q - 1 {
                row[q - 1] - row[q - 2]
            } else {
                0.5 * (row[n + 1] - row[n - 1])
            };
            v += d * d;
        }
        let v = v / (ssq + EPS);
        if !v.is_nan() {
            sum += (v / (4.0 * std::f64::consts::LN_2)).sqrt();
            count += 1;
        }
    }
    count as f64 / sum
}

/// `P(T > u)` for `v` degrees of freedom.
fn t_sf(u: f64, v: f64) -> f64 {
    StudentsT::new(0.0, 1.0, v)
        .expect("degrees of freedom > 0")
        .sf(u)
}

/// The RFT probability of `c` clusters of extent at least `k` resels above `u` in a t field
/// of `df` degrees of freedom and resel counts `resels` (module doc); `nodes`: compare the
/// height-only probability with the Bonferroni bound over that many nodes.
pub fn rft_probability(
    c: usize,
    k: f64,
    u: f64,
    df: f64,
    resels: [f64; 2],
    nodes: Option<usize>,
) -> f64 {
    let r1 = if resels[1] == 0.0 { EPS } else { resels[1] };
    let ec0 = (1.0 - StudentsT::new(0.0, 1.0, df).expect("df > 0").cdf(u)).max(EPS);
    let ec1 = ((4.0 * std::f64::consts::LN_2).sqrt() / (2.0 * std::f64::consts::PI)
        * (1.0 + u * u / df).powf((1.0 - df) / 2.0))
    .max(EPS);
    let ec = resels[0] * ec0 + r1 * ec1;
    let ek = ec0 / ec1;
    let p_extent = if k == 0.0 {
        1.0
    } else {
        let beta = (gamma(1.5) / ek).powi(2);
        (-beta * k * k).exp()
    };
    let mut p = if p_extent == 0.0 {
        0.0
    } else {
        1.0 - poisson_cdf(c.saturating_sub(1), (ec + EPS) * p_extent)
    };
    if c <= 1 && k == 0.0 {
        let single = t_sf(u, df);
        if let Some(q) = nodes {
            p = p.min((q as f64 * single).min(1.0));
        }
        p = p.max(single);
    }
    p
}

/// `P(N <= a)` for a Poisson count of mean `lambda` (0 for `lambda <= 0`, as spm8).
fn poisson_cdf(a: usize, lambda: f64) -> f64 {
    if lambda <= 0.0 {
        return 0.0;
    }
    let (mut term, mut sum) = ((-lambda).exp(), 0.0);
    for i in 0..=a {
        if i > 0 {
            term *= lambda / i as f64;
        }
        sum += term;
    }
    sum.min(1.0)
}

/// The height `u` whose height-only RFT probability is `alpha` (bisection to 1e-12).
pub fn critical_threshold(alpha: f64, df: f64, resels: [f64; 2], nodes: usize) -> f64 {
    let p = |u: f64| rft_probability(1, 0.0, u, df, resels, Some(nodes));
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    while p(hi) > alpha && hi < 1e6 {
        lo = hi;
        hi *= 2.0;
    }
    while hi - lo > 1e-12 * hi.max(1.0) {
        let mid = 0.5 * (lo + hi);
        if p(mid) > alpha {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

impl SpmT {
    /// Inference at `alpha` (module doc).
    pub fn inference(&self, alpha: f64, two_tailed: bool) -> Inference {
        let a = if two_tailed { 0.5 * alpha } else { alpha };
        let zstar = critical_threshold(a, self.df, self.resels, self.z.len());
        let mut clusters = self.clusters(zstar, 1);
        if two_tailed {
            clusters.extend(self.clusters(zstar, -1));
            clusters.sort_by(|x, y| x.endpoints.0.total_cmp(&y.endpoints.0));
        }
        for c in &mut clusters {
            c.extent_resels = c.extent / self.fwhm;
            let p = rft_probability(
                1,
                c.extent_resels,
                c.height,
                self.df,
                self.resels,
                Some(self.z.len()),
            );
            c.p = if two_tailed { (2.0 * p).min(1.0) } else { p };
        }
        Inference {
            alpha,
            two_tailed,
            zstar,
            clusters,
        }
    }

    /// The runs of `sign z >= u`, ends interpolated (module doc); p values not yet set.
    fn clusters(&self, u: f64, sign: i8) -> Vec<Cluster> {
        let z: Vec<f64> = self.z.iter().map(|v| f64::from(sign) * v).collect();
        let q = z.len();
        let mut out = Vec::new();
        let mut n = 0;
        while n < q {
            if z[n] < u {
                n += 1;
                continue;
            }
            let first = n;
            while n < q && z[n] >= u {
                n += 1;
            }
            let last = n - 1;
            let mut height = z[first..=last]
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min);
            let mut x0 = first as f64;
            if first > 0 {
                x0 -= (z[first] - u) / (z[first] - z[first - 1]);
                height = height.min(u);
            }
            let mut x1 = last as f64;
            if last < q - 1 {
                x1 += (z[last] - u) / (z[last] - z[last + 1]);
                height = height.min(u);
            }
            let extent = if x1 - x0 == 0.0 { 1.0 } else { x1 - x0 };
            out.push(Cluster {
                endpoints: (x0, x1),
                extent,
                extent_resels: 0.0,
                height,
                sign,
                p: 1.0,
            });
        }
        out
    }
}
