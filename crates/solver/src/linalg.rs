//! The dense linear algebra of identification, on faer (private to this
//! crate): rank-revealing QR with column pivoting, least squares by QR, and
//! diag((AᵀA)⁻¹) from the triangular factor R — never by forming AᵀA.

use faer::linalg::solvers::SolveLstsq;
use faer::{Mat, Par};
use nalgebra::{DMatrix, DVector};

fn to_faer(a: &DMatrix<f64>) -> Mat<f64> {
    Mat::from_fn(a.nrows(), a.ncols(), |i, j| a[(i, j)])
}

/// Column-pivoted QR of A: A·P = Q·R with |R_00| ≥ |R_11| ≥ …
#[derive(Clone, Debug)]
pub(crate) struct PivotedQr {
    /// `order[k]` is the original column at pivot position k.
    pub order: Vec<usize>,
    /// |R_kk| in pivot order.
    pub pivots: Vec<f64>,
}

/// Rank-revealing QR of `a` (m × n, m ≥ 1).
pub(crate) fn pivoted_qr(a: &DMatrix<f64>) -> PivotedQr {
    let qr = to_faer(a).col_piv_qr();
    let (fwd, _) = qr.P().arrays();
    let r = qr.R();
    let k = a.nrows().min(a.ncols());
    let mut pivots: Vec<f64> = (0..k).map(|i| r[(i, i)].abs()).collect();
    // Columns beyond min(m, n) have no pivot of their own.
    pivots.resize(a.ncols(), 0.0);
    PivotedQr {
        order: fwd.to_vec(),
        pivots,
    }
}

/// Least-squares solution of A·x ≈ b for A of full column rank, with the
/// upper-triangular factor R of A = Q·R (n × n).
pub(crate) fn least_squares(a: &DMatrix<f64>, b: &DVector<f64>) -> (DVector<f64>, DMatrix<f64>) {
    let n = a.ncols();
    let qr = to_faer(a).qr();
    let rhs = Mat::from_fn(b.len(), 1, |i, _| b[i]);
    let x = qr.solve_lstsq(&rhs);
    let r = qr.R();
    let r = DMatrix::from_fn(n, n, |i, j| if i <= j { r[(i, j)] } else { 0.0 });
    (DVector::from_fn(n, |i, _| x[(i, 0)]), r)
}

/// The upper-triangular factor R (min(m, n) × n) of A = Q·R, computed by
/// Householder QR in A's own storage (Q is not formed).
pub(crate) fn r_factor_in_place(mut a: Mat<f64>) -> Mat<f64> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::qr::no_pivoting::factor;
    let (m, n) = (a.nrows(), a.ncols());
    let k = m.min(n);
    if k == 0 {
        return Mat::zeros(0, n);
    }
    let block = factor::recommended_block_size::<f64>(m, n);
    let mut householder = Mat::<f64>::zeros(block, k);
    let mut mem = MemBuffer::new(factor::qr_in_place_scratch::<f64>(
        m,
        n,
        block,
        Par::Seq,
        Default::default(),
    ));
    factor::qr_in_place(
        a.as_mut(),
        householder.as_mut(),
        Par::Seq,
        MemStack::new(&mut mem),
        Default::default(),
    );
    Mat::from_fn(k, n, |i, j| if i <= j { a[(i, j)] } else { 0.0 })
}

/// The R factor (min(m, n) × n) of `a`, by [`r_factor_in_place`] on a copy.
pub(crate) fn r_factor(a: &DMatrix<f64>) -> DMatrix<f64> {
    let r = r_factor_in_place(to_faer(a));
    DMatrix::from_fn(r.nrows(), r.ncols(), |i, j| r[(i, j)])
}

/// Least-squares solutions of A·X ≈ B, column by column of B, from one QR
/// of A (full column rank).
pub(crate) fn least_squares_many(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    let qr = to_faer(a).qr();
    let x = qr.solve_lstsq(to_faer(b));
    DMatrix::from_fn(a.ncols(), b.ncols(), |i, j| x[(i, j)])
}

/// R⁻¹ of an upper-triangular R, by one triangular solve against I.
pub(crate) fn r_inverse(r: &DMatrix<f64>) -> DMatrix<f64> {
    let n = r.nrows();
    let mut inv = Mat::<f64>::identity(n, n);
    faer::linalg::triangular_solve::solve_upper_triangular_in_place(
        to_faer(r).as_ref(),
        inv.as_mut(),
        Par::Seq,
    );
    DMatrix::from_fn(n, n, |i, j| inv[(i, j)])
}

/// diag((AᵀA)⁻¹) from the factor R of A = Q·R: since (AᵀA)⁻¹ = R⁻¹R⁻ᵀ, entry i
/// is the squared norm of row i of R⁻¹.
pub(crate) fn inverse_gram_diagonal(r: &DMatrix<f64>) -> Vec<f64> {
    let inv = r_inverse(r);
    (0..inv.nrows())
        .map(|i| inv.row(i).norm_squared())
        .collect()
}

/// (AᵀA)⁻¹ = R⁻¹R⁻ᵀ from R (the full covariance shape).
pub(crate) fn inverse_gram(r: &DMatrix<f64>) -> DMatrix<f64> {
    let inv = r_inverse(r);
    &inv * inv.transpose()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn least_squares_and_inverse_gram_match_normal_equations() {
        // Independent expectation: the normal equations, on a small
        // well-conditioned system where forming AᵀA is harmless.
        let a = DMatrix::from_row_slice(
            5,
            3,
            &[
                1.0, 2.0, 0.5, 0.3, -1.0, 2.0, 4.0, 0.1, -0.7, -2.0, 1.5, 1.0, 0.6, 0.9, -0.2,
            ],
        );
        let b = DVector::from_row_slice(&[1.0, -2.0, 0.5, 3.0, 0.25]);
        let (x, r) = least_squares(&a, &b);
        let ata = a.transpose() * &a;
        let inv = ata.clone().try_inverse().unwrap();
        let x_ne = &inv * a.transpose() * &b;
        assert!((&x - &x_ne).norm() < 1e-12);
        let diag = inverse_gram_diagonal(&r);
        for i in 0..3 {
            assert!((diag[i] - inv[(i, i)]).abs() < 1e-12 * inv[(i, i)].abs());
        }
        assert!((inverse_gram(&r) - &inv).norm() < 1e-12);
    }

    #[test]
    fn pivoted_qr_reveals_a_repeated_column() {
        let a = DMatrix::from_row_slice(
            4,
            3,
            &[1.0, 2.0, 1.0, 0.0, 1.0, 0.0, 3.0, 0.5, 3.0, 1.0, -1.0, 1.0],
        );
        let qr = pivoted_qr(&a);
        assert!(qr.pivots[2] < 1e-12 * qr.pivots[0], "{:?}", qr.pivots);
        // The dependent column is one of the two equal ones, 0 or 2.
        assert!(qr.order[2] == 0 || qr.order[2] == 2);
    }
}
