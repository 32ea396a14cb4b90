//! Velocity-level inverse kinematics (thesis 3.5.2–3.5.4) on a task Jacobian `J` (m × n) and a
//! desired task velocity `V` (m). Only linear solves are used, never explicit inverses of J;
//! singular systems give [`KinematicsError::Singular`] with the smallest singular value.
//!
//! Every function checks its input: a matrix or vector of the wrong size is
//! [`KinematicsError::DimensionMismatch`], a NaN or infinite entry of `J`, `V` or another
//! vector [`KinematicsError::NonFiniteInput`] (matrix entries by row and column), a NaN or
//! infinite scalar (damping, gain, step) [`KinematicsError::InvalidArgument`].

use nalgebra::{DMatrix, DVector, RealField};

use crate::error::{KinematicsError, Result};
use crate::linalg::{
    check_finite_matrix, check_finite_slice, lu_solve, lu_solve_vec, spd_solve_vec, to_f64,
};

/// Relative pivot threshold for singularity detection: a Gram matrix such as `J Jᵀ` is
/// singular when its smallest Cholesky pivot is below this times the largest (at least 1),
/// i.e. roughly when `σ_min(J) / σ_max(J) < 1e-5`; a square matrix such as `J_nr` when its
/// smallest LU pivot is below this times the largest (at least 1).
///
/// ```
/// assert!(bahn_kinematics::velocity::SINGULAR_THRESHOLD < 1e-6);
/// ```
pub const SINGULAR_THRESHOLD: f64 = 1e-10;

/// Sizes of `J` and `V`, and finiteness of both.
fn check_dims<T: RealField + Copy>(j: &DMatrix<T>, v: &DVector<T>) -> Result<()> {
    if v.len() != j.nrows() {
        return Err(KinematicsError::DimensionMismatch {
            what: "task velocity",
            expected: j.nrows(),
            got: v.len(),
        });
    }
    check_finite_matrix("J", j)?;
    check_finite_slice("task velocity", v.as_slice())
}

/// `InvalidArgument` for a NaN or infinite scalar parameter.
fn check_scalar<T: RealField + Copy>(what: &'static str, x: T) -> Result<()> {
    if !x.is_finite() {
        return Err(KinematicsError::InvalidArgument {
            what,
            reason: format!("{} is not finite", to_f64(x)),
        });
    }
    Ok(())
}

/// Damped least squares (3.5.10): `q̇ = (JᵀJ + αI)⁻¹ Jᵀ V`, α ≥ 0. With α = 0 (or α
/// negligible against JᵀJ) a rank-deficient J — any redundant one — gives
/// [`KinematicsError::Singular`].
///
/// ```
/// use nalgebra::{dmatrix, dvector};
/// let j = dmatrix![1.0f64, 0.0; 0.0, 2.0];
/// let qd = bahn_kinematics::velocity::damped_least_squares(&j, &dvector![1.0, 2.0], 1e-12).unwrap();
/// assert!((qd[0] - 1.0).abs() < 1e-9 && (qd[1] - 1.0).abs() < 1e-9);
/// ```
pub fn damped_least_squares<T: RealField + Copy>(
    j: &DMatrix<T>,
    v: &DVector<T>,
    alpha: T,
) -> Result<DVector<T>> {
    check_dims(j, v)?;
    check_scalar("alpha", alpha)?;
    if !(alpha >= T::zero()) {
        return Err(KinematicsError::InvalidArgument {
            what: "alpha",
            reason: "damping must be ≥ 0".into(),
        });
    }
    let n = j.ncols();
    let h = j.transpose() * j + DMatrix::identity(n, n) * alpha;
    spd_solve_vec("JᵀJ + αI", &h, &(j.transpose() * v), SINGULAR_THRESHOLD)
}

/// Weighted pseudo-inverse solution (3.5.15): `q̇ = W⁻¹Jᵀ (J W⁻¹ Jᵀ)⁻¹ V` with a diagonal weight
/// `W = diag(w)`, w > 0 (minimizes q̇ᵀWq̇ subject to J q̇ = V). `w = 1` gives the Moore–Penrose
/// solution; an infinite weight holds its joint still (`W⁻¹ = 0` there), a NaN weight is an
/// error.
///
/// ```
/// use nalgebra::{dmatrix, dvector};
/// let j = dmatrix![1.0f64, 1.0];
/// let qd = bahn_kinematics::velocity::weighted_pseudo_inverse(&j, &dvector![1.0, 3.0], &dvector![2.0]).unwrap();
/// assert!((qd[0] - 1.5).abs() < 1e-15 && (qd[1] - 0.5).abs() < 1e-15);
/// ```
pub fn weighted_pseudo_inverse<T: RealField + Copy>(
    j: &DMatrix<T>,
    w: &DVector<T>,
    v: &DVector<T>,
) -> Result<DVector<T>> {
    check_dims(j, v)?;
    if w.len() != j.ncols() {
        return Err(KinematicsError::DimensionMismatch {
            what: "weights",
            expected: j.ncols(),
            got: w.len(),
        });
    }
    if w.iter().any(|x| !(*x > T::zero())) {
        return Err(KinematicsError::InvalidArgument {
            what: "weights",
            reason: "all weights must be > 0".into(),
        });
    }
    let mut jw = j.clone(); // J W⁻¹
    for (c, wc) in w.iter().enumerate() {
        let s = T::one() / *wc;
        jw.column_mut(c).scale_mut(s);
    }
    let m = &jw * j.transpose();
    let lam = spd_solve_vec("J W⁻¹ Jᵀ", &m, v, SINGULAR_THRESHOLD)?;
    Ok(jw.transpose() * lam)
}

/// Moore–Penrose solution `q̇ = Jᵀ (J Jᵀ)⁻¹ V`.
///
/// ```
/// use nalgebra::{dmatrix, dvector};
/// let qd = bahn_kinematics::velocity::pseudo_inverse(&dmatrix![1.0f64, 1.0], &dvector![2.0]).unwrap();
/// assert!((qd[0] - 1.0).abs() < 1e-15 && (qd[1] - 1.0).abs() < 1e-15);
/// ```
pub fn pseudo_inverse<T: RealField + Copy>(j: &DMatrix<T>, v: &DVector<T>) -> Result<DVector<T>> {
    check_dims(j, v)?;
    let m = j * j.transpose();
    let lam = spd_solve_vec("J Jᵀ", &m, v, SINGULAR_THRESHOLD)?;
    Ok(j.transpose() * lam)
}

/// Closed-loop IK (CLIK): `q̇ = J⁺ (V_d + K e)` with task error `e` and feedback gain `K`.
///
/// ```
/// use nalgebra::{dmatrix, dvector};
/// let qd = bahn_kinematics::velocity::clik(&dmatrix![1.0f64], &dvector![0.0], &dvector![0.1], 10.0).unwrap();
/// assert!((qd[0] - 1.0).abs() < 1e-15);
/// ```
pub fn clik<T: RealField + Copy>(
    j: &DMatrix<T>,
    v: &DVector<T>,
    e: &DVector<T>,
    gain: T,
) -> Result<DVector<T>> {
    check_dims(j, v)?;
    if e.len() != j.nrows() {
        return Err(KinematicsError::DimensionMismatch {
            what: "task error",
            expected: j.nrows(),
            got: e.len(),
        });
    }
    check_finite_slice("task error", e.as_slice())?;
    check_scalar("gain", gain)?;
    pseudo_inverse(j, &(v + e * gain))
}

/// Extended/augmented Jacobian (3.5.22): solves the square system `[J; G] q̇ = (V; g)` with
/// `r = n − m` additional rows `G` (e.g. `∂/∂q` of a constraint) and right-hand side `g`.
///
/// ```
/// use nalgebra::{dmatrix, dvector};
/// let qd = bahn_kinematics::velocity::extended_jacobian(
///     &dmatrix![1.0f64, 1.0], &dvector![2.0], &dmatrix![1.0, -1.0], &dvector![0.0]).unwrap();
/// assert!((qd[0] - 1.0).abs() < 1e-15);
/// ```
pub fn extended_jacobian<T: RealField + Copy>(
    j: &DMatrix<T>,
    v: &DVector<T>,
    g: &DMatrix<T>,
    rhs: &DVector<T>,
) -> Result<DVector<T>> {
    check_dims(j, v)?;
    let n = j.ncols();
    if g.ncols() != n || g.nrows() + j.nrows() != n || rhs.len() != g.nrows() {
        return Err(KinematicsError::DimensionMismatch {
            what: "extra rows (must make the Jacobian square)",
            expected: n - j.nrows().min(n),
            got: g.nrows(),
        });
    }
    check_finite_matrix("G", g)?;
    check_finite_slice("extra right-hand side", rhs.as_slice())?;
    let mut a = DMatrix::zeros(n, n);
    a.rows_mut(0, j.nrows()).copy_from(j);
    a.rows_mut(j.nrows(), g.nrows()).copy_from(g);
    let mut b = DVector::zeros(n);
    b.rows_mut(0, v.len()).copy_from(v);
    b.rows_mut(v.len(), rhs.len()).copy_from(rhs);
    lu_solve_vec("augmented Jacobian", &a, &b, SINGULAR_THRESHOLD)
}

/// Projected gradient (3.5.29)–(3.5.32): `q̇ = J⁺V + k (I − J⁺J) ∇H` (k > 0 climbs H).
///
/// ```
/// use nalgebra::{dmatrix, dvector};
/// let j = dmatrix![1.0f64, 1.0];
/// let qd = bahn_kinematics::velocity::projected_gradient(&j, &dvector![0.0], &dvector![1.0, -1.0], 1.0).unwrap();
/// assert!((qd[0] - 1.0).abs() < 1e-15 && (qd[1] + 1.0).abs() < 1e-15);
/// ```
pub fn projected_gradient<T: RealField + Copy>(
    j: &DMatrix<T>,
    v: &DVector<T>,
    grad: &DVector<T>,
    k: T,
) -> Result<DVector<T>> {
    check_dims(j, v)?;
    if grad.len() != j.ncols() {
        return Err(KinematicsError::DimensionMismatch {
            what: "gradient",
            expected: j.ncols(),
            got: grad.len(),
        });
    }
    check_finite_slice("gradient", grad.as_slice())?;
    check_scalar("k", k)?;
    let m = j * j.transpose();
    // J⁺(V − J k∇H) + k∇H
    let g = grad * k;
    let lam = spd_solve_vec("J Jᵀ", &m, &(v - j * &g), SINGULAR_THRESHOLD)?;
    Ok(j.transpose() * lam + g)
}

/// Splits the columns of `J` into non-redundant and redundant parts.
fn split<T: RealField + Copy>(
    j: &DMatrix<T>,
    redundant: &[usize],
) -> Result<(Vec<usize>, DMatrix<T>, DMatrix<T>)> {
    let n = j.ncols();
    let m = j.nrows();
    if redundant.len() + m != n {
        return Err(KinematicsError::InvalidArgument {
            what: "redundant",
            reason: format!(
                "need n − m = {} redundant joints, got {}",
                n as i64 - m as i64,
                redundant.len()
            ),
        });
    }
    for (a, &r) in redundant.iter().enumerate() {
        if r >= n || redundant[..a].contains(&r) {
            return Err(KinematicsError::InvalidArgument {
                what: "redundant",
                reason: format!("joint index {r} out of range or repeated"),
            });
        }
    }
    let nr: Vec<usize> = (0..n).filter(|i| !redundant.contains(i)).collect();
    let jnr = DMatrix::from_fn(m, m, |r, c| j[(r, nr[c])]);
    let jr = DMatrix::from_fn(m, redundant.len(), |r, c| j[(r, redundant[c])]);
    Ok((nr, jnr, jr))
}

/// Joint space decomposition (3.5.34): `q̇_nr = J_nr⁻¹ (V − J_r q̇_r)` for prescribed redundant
/// velocities `q̇_r` (joint indices `redundant`). An algorithmic singularity (rank-deficient
/// `J_nr`) is an error naming its smallest singular value.
///
/// ```
/// use nalgebra::{dmatrix, dvector};
/// let j = dmatrix![1.0f64, 2.0];
/// let qd = bahn_kinematics::velocity::jsd(&j, &dvector![3.0], &[1], &dvector![1.0]).unwrap();
/// assert!((qd[0] - 1.0).abs() < 1e-15 && qd[1] == 1.0);
/// ```
pub fn jsd<T: RealField + Copy>(
    j: &DMatrix<T>,
    v: &DVector<T>,
    redundant: &[usize],
    qd_r: &DVector<T>,
) -> Result<DVector<T>> {
    check_dims(j, v)?;
    let (nr, jnr, jr) = split(j, redundant)?;
    if qd_r.len() != redundant.len() {
        return Err(KinematicsError::DimensionMismatch {
            what: "q̇_r",
            expected: redundant.len(),
            got: qd_r.len(),
        });
    }
    check_finite_slice("q̇_r", qd_r.as_slice())?;
    let rhs = v - &jr * qd_r;
    let x = lu_solve_vec("J_nr", &jnr, &rhs, SINGULAR_THRESHOLD)?;
    let mut qd = DVector::zeros(j.ncols());
    for (a, &i) in nr.iter().enumerate() {
        qd[i] = x[a];
    }
    for (a, &i) in redundant.iter().enumerate() {
        qd[i] = qd_r[a];
    }
    Ok(qd)
}

/// All choices of `r = n − m` redundant joints whose `J_nr` is regular (smallest singular value
/// ≥ `tol`): the admissible JSD decompositions at this configuration (thesis Example 3.13).
///
/// # Errors
/// [`KinematicsError::NonFiniteInput`] for a NaN or infinite entry of `J`;
/// [`KinematicsError::InvalidArgument`] for a NaN or negative `tol`.
///
/// ```
/// use nalgebra::dmatrix;
/// let j = dmatrix![1.0f64, 0.0, 1.0; 0.0, 0.0, 1.0];
/// let sets = bahn_kinematics::velocity::jsd_regular_sets(&j, 1e-9)?;
/// assert_eq!(sets, vec![vec![1]]); // column 1 is zero: it must be the redundant one
/// # Ok::<(), bahn_kinematics::KinematicsError>(())
/// ```
pub fn jsd_regular_sets<T: RealField + Copy>(j: &DMatrix<T>, tol: f64) -> Result<Vec<Vec<usize>>> {
    check_finite_matrix("J", j)?;
    if !(tol >= 0.0) {
        return Err(KinematicsError::InvalidArgument {
            what: "tol",
            reason: format!("must be ≥ 0, got {tol}"),
        });
    }
    let n = j.ncols();
    let r = n.saturating_sub(j.nrows());
    let mut out = Vec::new();
    let mut comb: Vec<usize> = (0..r).collect();
    loop {
        if let Ok((_, jnr, _)) = split(j, &comb)
            && crate::linalg::sigma_min(&jnr) >= tol
        {
            out.push(comb.clone());
        }
        // next combination
        let mut i = r;
        loop {
            if i == 0 {
                return Ok(out);
            }
            i -= 1;
            if comb[i] < n - r + i {
                comb[i] += 1;
                for k in i + 1..r {
                    comb[k] = comb[k - 1] + 1;
                }
                break;
            }
        }
        if r == 0 {
            return Ok(out);
        }
    }
}

/// Reduced gradient (3.5.43): the redundant velocities follow the reduced gradient of `H`,
/// `q̇_r = k Zᵀ∇H` with `Z = [−J_nr⁻¹J_r; I]`, and `q̇_nr = J_nr⁻¹(V − J_r q̇_r)`.
///
/// ```
/// use nalgebra::{dmatrix, dvector};
/// let j = dmatrix![1.0f64, 1.0];
/// let qd = bahn_kinematics::velocity::reduced_gradient(&j, &dvector![0.0], &[1], &dvector![0.0, 1.0], 1.0).unwrap();
/// assert!((qd[1] - 1.0).abs() < 1e-15 && (qd[0] + 1.0).abs() < 1e-15);
/// ```
pub fn reduced_gradient<T: RealField + Copy>(
    j: &DMatrix<T>,
    v: &DVector<T>,
    redundant: &[usize],
    grad: &DVector<T>,
    k: T,
) -> Result<DVector<T>> {
    check_dims(j, v)?;
    if grad.len() != j.ncols() {
        return Err(KinematicsError::DimensionMismatch {
            what: "gradient",
            expected: j.ncols(),
            got: grad.len(),
        });
    }
    check_finite_slice("gradient", grad.as_slice())?;
    check_scalar("k", k)?;
    let (nr, jnr, jr) = split(j, redundant)?;
    let x = lu_solve("J_nr", &jnr, &jr, SINGULAR_THRESHOLD)?; // J_nr⁻¹ J_r
    let g_nr = DVector::from_fn(nr.len(), |a, _| grad[nr[a]]);
    let g_r = DVector::from_fn(redundant.len(), |a, _| grad[redundant[a]]);
    let qd_r = (g_r - x.transpose() * g_nr) * k;
    jsd(j, v, redundant, &qd_r)
}

/// Performance index `H(q) = −½ Σ ((q_i − q̄_i)/(q_max,i − q_min,i))²` (distance from the
/// joint-limit mid-range) and its gradient; joints without finite limits contribute nothing.
///
/// # Errors
/// [`KinematicsError::DimensionMismatch`] when `lower` or `upper` is not as long as `q`;
/// [`KinematicsError::NonFiniteInput`] for a NaN or infinite entry of `q` or a NaN limit
/// (infinite limits mean "no limit").
///
/// ```
/// let (h, g) = bahn_kinematics::velocity::joint_limit_index(&[0.5], &[-1.0], &[1.0])?;
/// assert!((h + 0.5 * 0.0625).abs() < 1e-15 && (g[0] + 0.125).abs() < 1e-15);
/// # Ok::<(), bahn_kinematics::KinematicsError>(())
/// ```
pub fn joint_limit_index(q: &[f64], lower: &[f64], upper: &[f64]) -> Result<(f64, DVector<f64>)> {
    for (what, x) in [("lower", lower), ("upper", upper)] {
        if x.len() != q.len() {
            return Err(KinematicsError::DimensionMismatch {
                what,
                expected: q.len(),
                got: x.len(),
            });
        }
    }
    check_finite_slice("q", q)?;
    for (what, x) in [("lower", lower), ("upper", upper)] {
        if let Some(index) = x.iter().position(|v| v.is_nan()) {
            return Err(KinematicsError::NonFiniteInput {
                what,
                index,
                column: None,
                value: x[index],
            });
        }
    }
    let mut h = 0.0;
    let mut g = DVector::zeros(q.len());
    for i in 0..q.len() {
        if lower[i].is_finite() && upper[i].is_finite() && upper[i] > lower[i] {
            let range = upper[i] - lower[i];
            let d = (q[i] - 0.5 * (lower[i] + upper[i])) / range;
            h -= 0.5 * d * d;
            g[i] = -d / range;
        }
    }
    Ok((h, g))
}
