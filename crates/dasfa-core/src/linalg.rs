//! Dense linear algebra on the assembled (large) matrices, by faer.
//!
//! Small fixed-size geometry uses nalgebra; system-size matrices are
//! `nalgebra::DMatrix` in the public API (easy to index and serialise) and are
//! handed to faer for factorisations and eigen-solutions.
#![allow(non_snake_case)]

use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::{Mat, Par, Side};
use nalgebra::DMatrix;

use crate::error::{Error, Result};

/// Copy a nalgebra matrix into a faer one.
pub fn to_faer(a: &DMatrix<f64>) -> Mat<f64> {
    Mat::from_fn(a.nrows(), a.ncols(), |i, j| a[(i, j)])
}

/// Copy a faer matrix into a nalgebra one.
pub fn from_faer(a: faer::MatRef<'_, f64>) -> DMatrix<f64> {
    DMatrix::from_fn(a.nrows(), a.ncols(), |i, j| a[(i, j)])
}

/// Largest `|A - A^T|` relative to `max |A|`.
pub fn asymmetry(a: &DMatrix<f64>) -> f64 {
    let scale = a.amax().max(f64::MIN_POSITIVE);
    (a - a.transpose()).amax() / scale
}

/// Solution of the symmetric-definite generalised eigenproblem `K x = lambda M x`.
#[derive(Debug, Clone)]
pub struct GeneralizedEigen {
    /// Eigenvalues `lambda = omega^2`, rad^2/s^2, ascending.
    pub eigenvalues: Vec<f64>,
    /// Eigenvectors as columns, mass-normalised: `X^T M X = I`.
    pub vectors: DMatrix<f64>,
}

/// Solve `K x = lambda M x` for symmetric `K` and symmetric positive definite `M`
/// (Cholesky `M = L L^T`, then the symmetric eigenproblem of `L^-1 K L^-T`).
pub fn generalized_eigen(
    K: &DMatrix<f64>,
    M: &DMatrix<f64>,
    context: &str,
) -> Result<GeneralizedEigen> {
    let n = M.nrows();
    if n == 0 {
        return Ok(GeneralizedEigen {
            eigenvalues: vec![],
            vectors: DMatrix::zeros(0, 0),
        });
    }
    let Mf = to_faer(M);
    let llt = Mf.llt(Side::Lower).map_err(|e| {
        Error::numerical(
            context,
            format!("mass matrix is not positive definite ({e:?})"),
        )
    })?;
    let L = llt.L();
    // A Cholesky factorisation of a matrix singular to working precision can
    // still succeed; a pivot that is a vanishing fraction of its own diagonal
    // entry (scale-free test) means M is not numerically definite.
    for k in 0..n {
        let pivot = L[(k, k)] * L[(k, k)];
        let d = M[(k, k)];
        if !pivot.is_finite() || pivot <= 1e-12 * d.abs() {
            return Err(Error::numerical(
                context,
                format!(
                    "mass matrix is singular to working precision at DOF {k} (pivot {pivot:.3e} of diagonal {d:.3e}): a component's modes may also describe a hinge rotation (free hinge with all modes of a part with no inertia at its clamp); drop modes or give the clamp node rotary inertia"
                ),
            ));
        }
    }
    // A = L^-1 K L^-T
    let mut A = to_faer(K);
    solve_lower_triangular_in_place(L, A.as_mut(), Par::Seq);
    let mut At = A.transpose().to_owned();
    solve_lower_triangular_in_place(L, At.as_mut(), Par::Seq);
    // symmetrise round-off
    let A = Mat::from_fn(n, n, |i, j| 0.5 * (At[(i, j)] + At[(j, i)]));
    let eig = A.self_adjoint_eigen(Side::Lower).map_err(|e| {
        Error::numerical(context, format!("eigen-solution did not converge ({e:?})"))
    })?;
    let mut X = eig.U().to_owned();
    // x = L^-T v
    solve_upper_triangular_in_place(L.transpose(), X.as_mut(), Par::Seq);
    let s = eig.S();
    let eigenvalues: Vec<f64> = (0..n).map(|i| s[i]).collect();
    Ok(GeneralizedEigen {
        eigenvalues,
        vectors: from_faer(X.as_ref()),
    })
}

/// Smallest eigenvalue of a symmetric matrix (for positive-definiteness reports).
pub fn min_eigenvalue(a: &DMatrix<f64>) -> Result<f64> {
    if a.nrows() == 0 {
        return Ok(0.0);
    }
    let v = to_faer(a)
        .self_adjoint_eigenvalues(Side::Lower)
        .map_err(|e| Error::numerical("eigenvalues", format!("{e:?}")))?;
    Ok(v.into_iter().fold(f64::INFINITY, f64::min))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn singular_mass_matrix_is_an_error_not_garbage() {
        // rank-deficient by construction: row 2 = row 0 + row 1
        let v = nalgebra::DVector::from_vec(vec![1.0, 2.0, 3.0]);
        let w = nalgebra::DVector::from_vec(vec![0.5, -1.0, -0.5]);
        let M = &v * v.transpose() + &w * w.transpose();
        let K = DMatrix::identity(3, 3);
        let e = generalized_eigen(&K, &M, "test").unwrap_err();
        assert!(
            e.to_string().contains("singular") || e.to_string().contains("not positive definite"),
            "{e}"
        );
    }

    #[test]
    fn two_mass_spring_chain() {
        // m1 = m2 = 1, springs k = 1 to ground and between: omega^2 = 1, 3.
        let M = DMatrix::identity(2, 2) * 2.0;
        let K = DMatrix::from_row_slice(2, 2, &[2.0, -1.0, -1.0, 2.0]);
        let e = generalized_eigen(&K, &M, "test").unwrap();
        assert!((e.eigenvalues[0] - 0.5).abs() < 1e-14);
        assert!((e.eigenvalues[1] - 1.5).abs() < 1e-14);
        let xtmx = e.vectors.transpose() * &M * &e.vectors;
        assert!((xtmx - DMatrix::identity(2, 2)).amax() < 1e-14);
    }
}
