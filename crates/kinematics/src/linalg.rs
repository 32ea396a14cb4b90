//! Small dense linear-algebra helpers (linear solves only, never explicit inverses).

use nalgebra::{DMatrix, DVector, RealField};

use crate::error::{KinematicsError, Result};

/// Real part as f64 (for messages and thresholds).
pub(crate) fn to_f64<T: RealField + Copy>(x: T) -> f64 {
    // RealField: SupersetOf<f64>.
    x.to_subset().unwrap_or(f64::NAN)
}

/// [`KinematicsError::NonFiniteInput`] naming the first entry of `x` whose (real part) is NaN or
/// infinite. No allocation unless it fails.
#[inline]
pub(crate) fn check_finite_slice<T: RealField + Copy>(what: &'static str, x: &[T]) -> Result<()> {
    match x.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(index) => Err(KinematicsError::NonFiniteInput {
            what,
            index,
            column: None,
            value: to_f64(x[index]),
        }),
    }
}

/// [`KinematicsError::NonFiniteInput`] naming the first (column-major) entry of `m` whose (real
/// part) is NaN or infinite, by row and column.
pub(crate) fn check_finite_matrix<T: RealField + Copy>(
    what: &'static str,
    m: &DMatrix<T>,
) -> Result<()> {
    match m.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(k) => {
            let (r, c) = (k % m.nrows(), k / m.nrows());
            Err(KinematicsError::NonFiniteInput {
                what,
                index: r,
                column: Some(c),
                value: to_f64(m[(r, c)]),
            })
        }
    }
}

/// Smallest singular value of `a` (for error messages and checks);
/// NaN if `a` has a non-finite entry: nalgebra's SVD does not terminate (or panics) on those.
pub(crate) fn sigma_min<T: RealField + Copy>(a: &DMatrix<T>) -> f64 {
    if a.iter().any(|x| !x.is_finite()) {
        return f64::NAN;
    }
    let s = a.clone().svd(false, false).singular_values;
    s.iter().map(|x| to_f64(*x)).fold(f64::INFINITY, f64::min)
}

/// Solves the symmetric positive definite system `m x = b` by Cholesky; singular if a pivot of
/// `m` (a squared diagonal entry of its Cholesky factor) is below `threshold` times the largest
/// (at least 1). On failure reports the smallest singular value of `m`.
///
/// The test is on the pivots of `m` itself, not on the factor's diagonal: for a Gram matrix
/// `m = J Jᵀ` of a rank-deficient `J` the factor's last diagonal entry is the square root of
/// round-off, ~1e-8, which would pass a 1e-10 threshold.
pub(crate) fn spd_solve<T: RealField + Copy>(
    what: &'static str,
    m: &DMatrix<T>,
    b: &DMatrix<T>,
    threshold: f64,
) -> Result<DMatrix<T>> {
    if let Some(ch) = m.clone().cholesky() {
        // Relative pivot check.
        let l = ch.l_dirty();
        let dmax = (0..l.nrows())
            .map(|i| to_f64(l[(i, i)]))
            .fold(0.0, f64::max);
        let dmin = (0..l.nrows())
            .map(|i| to_f64(l[(i, i)]))
            .fold(f64::INFINITY, f64::min);
        if dmin * dmin > threshold * dmax.max(1.0) * dmax.max(1.0) {
            return Ok(ch.solve(b));
        }
    }
    Err(KinematicsError::Singular {
        what,
        sigma_min: sigma_min(m),
        threshold,
    })
}

/// Solves the square system `a x = b` by LU with partial pivoting; singular if a pivot is below
/// `threshold` times the largest.
pub(crate) fn lu_solve<T: RealField + Copy>(
    what: &'static str,
    a: &DMatrix<T>,
    b: &DMatrix<T>,
    threshold: f64,
) -> Result<DMatrix<T>> {
    let lu = a.clone().lu();
    let u = lu.u();
    let dmax = (0..u.nrows())
        .map(|i| to_f64(u[(i, i)]).abs())
        .fold(0.0, f64::max);
    let dmin = (0..u.nrows())
        .map(|i| to_f64(u[(i, i)]).abs())
        .fold(f64::INFINITY, f64::min);
    if dmin > threshold * dmax.max(1.0)
        && let Some(x) = lu.solve(b)
    {
        return Ok(x);
    }
    Err(KinematicsError::Singular {
        what,
        sigma_min: sigma_min(a),
        threshold,
    })
}

/// Vector version of [`lu_solve`].
pub(crate) fn lu_solve_vec<T: RealField + Copy>(
    what: &'static str,
    a: &DMatrix<T>,
    b: &DVector<T>,
    threshold: f64,
) -> Result<DVector<T>> {
    let bm = DMatrix::from_column_slice(b.len(), 1, b.as_slice());
    let x = lu_solve(what, a, &bm, threshold)?;
    Ok(DVector::from_column_slice(x.as_slice()))
}

/// Vector version of [`spd_solve`].
pub(crate) fn spd_solve_vec<T: RealField + Copy>(
    what: &'static str,
    m: &DMatrix<T>,
    b: &DVector<T>,
    threshold: f64,
) -> Result<DVector<T>> {
    let bm = DMatrix::from_column_slice(b.len(), 1, b.as_slice());
    let x = spd_solve(what, m, &bm, threshold)?;
    Ok(DVector::from_column_slice(x.as_slice()))
}
