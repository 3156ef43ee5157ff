//! Which free coordinates the markers present in a frame determine.
//!
//! With the present markers `P` (task weights ignored: the question is geometric), the
//! information matrix of the free coordinates is `L = sum_{i in P} J_i^T J_i` (`J_i` the 3 x nf
//! Jacobian of marker `i`, coupled columns chained into their independent coordinates, units
//! m per rad or m per m). The *conditional* information of coordinate `c`, what the markers
//! say about it when every other free coordinate is also unknown, is `1 / [L^-1]_cc`
//! (computed as `1 / [(L + eps I)^-1]_cc`, `eps = 1e-12 max(diag L, 1)`, so that a singular `L`
//! gives a finite, tiny value). Coordinate `c` is *unobservable* in the frame when
//! `1 / [L^-1]_cc < UNOBSERVABLE_INFORMATION`, 4e-4 m^2 per rad^2 (per m^2 for a translation):
//! a marker noise of 1 cm would then leave it an uncertainty above 0.5 rad (29 degrees) or
//! 0.5 m. A lone marker 3 cm from a joint axis gives 9e-4 (observable, poorly); all markers of
//! a segment missing give 0 for the coordinates that only that segment's markers see.

use nalgebra::{DMatrix, DVector};
use talus_dynamics::{Workspace, point_jacobian_dq_into};
use talus_model::Model;

use super::IkTasks;
use super::frame::chain_couplers;

/// Conditional information below which a coordinate counts as unobservable (module doc).
pub const UNOBSERVABLE_INFORMATION: f64 = 4e-4;

/// Per free coordinate (in `tasks.free` order): true where the markers flagged in `present`
/// (one entry per marker task) leave it unobservable at the pose `q` (module doc). `ws` must
/// hold the positions stage of `q`.
pub fn unobservable_coordinates(
    model: &Model,
    ws: &Workspace,
    tasks: &IkTasks,
    present: &[bool],
    q: &[f64],
) -> Vec<bool> {
    let nf = tasks.free.len();
    let mut info = DMatrix::<f64>::zeros(nf, nf);
    let mut jfull = nalgebra::Matrix3xX::<f64>::zeros(model.nq());
    let mut j = nalgebra::Matrix3xX::<f64>::zeros(nf);
    for (m, _) in tasks.markers.iter().zip(present).filter(|(_, p)| **p) {
        point_jacobian_dq_into(model, ws, m.body, &m.location, &mut jfull);
        chain_couplers(model, tasks, q, &mut jfull);
        for (c, &k) in tasks.free.iter().enumerate() {
            j.set_column(c, &jfull.column(k));
        }
        info.gemm_tr(1.0, &j, &j, 1.0);
    }
    conditional_unobservable(&info)
}

/// Per marker task, the free coordinates (indices into `tasks.free`) its position can depend
/// on: those of its body's support (the joints from the body to ground), a coupled
/// coordinate replaced by its independent one (through chains of couplers). Every other
/// column of the marker's Jacobian is zero at every pose, so sums over markers of `J^T J` and
/// `J^T r` need only these (a foot marker of the KUL model: 15 of 47 columns).
pub(crate) fn marker_columns(model: &Model, tasks: &IkTasks) -> Vec<Vec<usize>> {
    let free_of = |mut k: usize| -> Option<usize> {
        for _ in 0..=model.couplers().len() {
            match tasks.roles[k] {
                super::CoordinateRole::Free(i) => return Some(i),
                super::CoordinateRole::Coupled(c) => k = model.couplers()[c].independent.index(),
                _ => return None,
            }
        }
        None
    };
    tasks
        .markers
        .iter()
        .map(|m| {
            let mut cols: Vec<usize> = model
                .support(m.body)
                .iter()
                .filter_map(|c| free_of(c.index()))
                .collect();
            cols.sort_unstable();
            cols.dedup();
            cols
        })
        .collect()
}

/// Per coordinate task, the free index of its coordinate (`None`: the coordinate is not free).
pub(crate) fn task_columns(tasks: &IkTasks) -> Vec<Option<usize>> {
    tasks
        .coordinates
        .iter()
        .map(|c| match tasks.roles[c.coord.index()] {
            super::CoordinateRole::Free(i) => Some(i),
            _ => None,
        })
        .collect()
}

/// Adds each coordinate task, a measurement `q_c = target` of information `scale w_c`, to
/// `lam` and `b`: `lam_cc += scale w_c`, `b_c += scale w_c (target - at(c))`, `at(c)` the
/// value the measurement is linearised about (per-frame IK: the iterate; the smoother: the
/// prediction). Targets that are not finite (a `from_file` task without data) are skipped.
pub(crate) fn add_coordinate_tasks(
    lam: &mut DMatrix<f64>,
    b: &mut nalgebra::DVector<f64>,
    tasks: &IkTasks,
    columns: &[Option<usize>],
    targets: &[f64],
    scale: f64,
    at: impl Fn(usize) -> f64,
) {
    for ((c, col), &y) in tasks.coordinates.iter().zip(columns).zip(targets) {
        if let Some(i) = *col
            && y.is_finite()
        {
            let a = scale * c.weight;
            lam[(i, i)] += a;
            b[i] += a * (y - at(i));
        }
    }
}

/// `lam += sum_i (W J)_i^T (W J)_i` and `b += sum_i (W J)_i^T (W nu)_i` over the markers `i` with
/// a non-zero weight `wrow[3 i]`, each on its columns `cols[i]` only ([`marker_columns`]);
/// `jac` holds the unweighted rows (3 per marker), `nuw` the weighted residuals.
pub(crate) fn add_normal_equations(
    lam: &mut DMatrix<f64>,
    b: &mut nalgebra::DVector<f64>,
    jac: &DMatrix<f64>,
    wrow: &[f64],
    nuw: &[f64],
    cols: &[Vec<usize>],
) {
    let nr = jac.nrows();
    let nf = lam.nrows();
    let js = jac.as_slice();
    let ls = lam.as_mut_slice();
    let bs = b.as_mut_slice();
    // The marker's three rows on its columns, weighted, gathered contiguously.
    let mut blk: Vec<[f64; 3]> = Vec::with_capacity(nf);
    for (i, ci) in cols.iter().enumerate() {
        let w = wrow[3 * i];
        if w == 0.0 {
            continue;
        }
        blk.clear();
        blk.extend(ci.iter().map(|&c| {
            let o = c * nr + 3 * i;
            [w * js[o], w * js[o + 1], w * js[o + 2]]
        }));
        let r = [nuw[3 * i], nuw[3 * i + 1], nuw[3 * i + 2]];
        // Columns are sorted: the entries with c >= a (the lower triangle, row c, column a).
        for (ka, &a) in ci.iter().enumerate() {
            let ja = blk[ka];
            bs[a] += ja[0] * r[0] + ja[1] * r[1] + ja[2] * r[2];
            for (kc, &c) in ci.iter().enumerate().skip(ka) {
                let jc = blk[kc];
                ls[c + a * nf] += ja[0] * jc[0] + ja[1] * jc[1] + ja[2] * jc[2];
            }
        }
    }
    // The upper triangle from the lower (what was in `lam` before was symmetric).
    for a in 0..nf {
        for c in a + 1..nf {
            ls[a + c * nf] = ls[c + a * nf];
        }
    }
}

/// The rule of the module doc on an information matrix `info` (nf x nf, symmetric positive
/// semi-definite).
pub(crate) fn conditional_unobservable(info: &DMatrix<f64>) -> Vec<bool> {
    let nf = info.nrows();
    let scale = (0..nf).map(|c| info[(c, c)]).fold(1.0_f64, f64::max);
    let mut reg = info.clone();
    for c in 0..nf {
        reg[(c, c)] += 1e-12 * scale;
    }
    match reg.cholesky() {
        Some(ch) => inverse_diagonal(ch.l_dirty())
            .iter()
            .map(|&v| 1.0 / v < UNOBSERVABLE_INFORMATION)
            .collect(),
        // Not positive definite even regularised (non-finite entries): trust nothing.
        None => vec![true; nf],
    }
}

/// The diagonal of `A^-1` from the Cholesky factor `L` of `A = L L^T` (its lower triangle
/// read, the upper ignored): the squared column norms of `L^-1`, each column by forward
/// substitution on a column of the identity (`n^3 / 6` multiplications, where
/// `Cholesky::inverse` forms the whole inverse with two full triangular solves, `2 n^3`).
pub(crate) fn inverse_diagonal(l: &DMatrix<f64>) -> DVector<f64> {
    let n = l.nrows();
    let mut x = vec![0.0; n];
    DVector::from_fn(n, |j, _| {
        // Column j of L^-1: zero above row j.
        x[j..].iter_mut().for_each(|v| *v = 0.0);
        x[j] = 1.0;
        let mut norm = 0.0;
        for m in j..n {
            let xm = x[m] / l[(m, m)];
            x[m] = xm;
            norm += xm * xm;
            if xm != 0.0 {
                let col = l.column(m);
                for k in m + 1..n {
                    x[k] -= col[k] * xm;
                }
            }
        }
        norm
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The diagonal of the inverse against nalgebra's whole inverse, on a symmetric positive
    /// definite matrix with a spread of scales (1e-3 to 1e3: as an information matrix of
    /// angles and translations), to 1e-12 relative (both are backward stable; the condition
    /// number here is about 1e7, so 1e-16 x 1e7 bounds the difference of the two results).
    #[test]
    fn the_inverse_diagonal_is_the_inverse_s() {
        let n = 30;
        let b = DMatrix::<f64>::from_fn(n, n, |i, j| ((i * 7 + j * 13) % 17) as f64 / 17.0 - 0.4);
        let s = DMatrix::<f64>::from_fn(n, n, |i, j| {
            if i == j {
                10f64.powf(-3.0 + 6.0 * i as f64 / (n - 1) as f64).sqrt()
            } else {
                0.0
            }
        });
        let a = &s * (&b * b.transpose() + DMatrix::identity(n, n)) * &s;
        let ch = a.clone().cholesky().expect("positive definite");
        let want = ch.inverse().diagonal();
        let got = inverse_diagonal(ch.l_dirty());
        for i in 0..n {
            assert!(
                (got[i] - want[i]).abs() <= 1e-12 * want[i].abs(),
                "{i}: {} vs {}",
                got[i],
                want[i]
            );
        }
    }

    /// Two coordinates seen only together (a rank-one information) are both unobservable; a
    /// third seen on its own is not, whatever the scale of the others.
    #[test]
    fn conditional_information_finds_the_unseen_directions() {
        let mut info = DMatrix::<f64>::zeros(3, 3);
        // coordinates 0 and 1 only through their sum, strongly (a marker that sees q0 + q1).
        for a in 0..2 {
            for b in 0..2 {
                info[(a, b)] = 1.0;
            }
        }
        info[(2, 2)] = 1e-3; // seen alone, weakly: above 4e-4
        assert_eq!(conditional_unobservable(&info), vec![true, true, false]);
        info[(2, 2)] = 1e-4; // below the limit
        assert_eq!(conditional_unobservable(&info), vec![true, true, true]);
        info[(1, 1)] = 2.0; // q1 now also seen alone: both determined (1 / [L^-1]_cc = 0.5, 1)
        assert_eq!(conditional_unobservable(&info), vec![false, false, true]);
    }
}
