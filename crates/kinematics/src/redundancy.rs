//! Redundancy resolution at velocity, acceleration, jerk and jounce level: joint space
//! decomposition (JSD, (3.5.34), (3.5.36a–c)) and generalized nullspace augmentation (GNA,
//! (3.5.44)–(3.5.51)).
//!
//! Both are written as one recursion over the derivative order `k`: differentiating the task
//! constraint `J q̇ = V` k times gives (Leibniz)
//! `J q⁽ᵏ⁺¹⁾ = V⁽ᵏ⁾ − Σ_{i=1..k} C(k,i) J⁽ⁱ⁾ q⁽ᵏ⁺¹⁻ⁱ⁾`, which is (3.5.36a–c) for k = 1..3.
//! For GNA, `q̇ = Jᵀw + Aγ` with `(J Jᵀ) w = V`, so
//! `(JJᵀ) w⁽ᵏ⁾ = V⁽ᵏ⁾ − Σ_{i≥1} C(k,i) (JJᵀ)⁽ⁱ⁾ w⁽ᵏ⁻ⁱ⁾` and
//! `q⁽ᵏ⁺¹⁾ = Σ_i C(k,i) (J⁽ⁱ⁾ᵀ w⁽ᵏ⁻ⁱ⁾ + A⁽ⁱ⁾ γ⁽ᵏ⁻ⁱ⁾)` — the expanded form (3.5.51a–c) in
//! recursive evaluation. `J⁽ⁱ⁾` come from the analytic recursion of
//! [`KinematicModel::motion`]. Only linear solves are used.

use nalgebra::{DMatrix, DVector, RealField};

use crate::error::{KinematicsError, Result};
use crate::kinematics::{MAX_ORDER, Workspace, c};
use crate::linalg::{check_finite_slice, lu_solve, spd_solve};
use crate::model::KinematicModel;
use crate::task::Task;
use crate::velocity::SINGULAR_THRESHOLD;

const BINOM: [[f64; 4]; 4] = [
    [1.0, 0.0, 0.0, 0.0],
    [1.0, 1.0, 0.0, 0.0],
    [1.0, 2.0, 1.0, 0.0],
    [1.0, 3.0, 3.0, 1.0],
];

const V_NAMES: [&str; MAX_ORDER] = ["v[0]", "v[1]", "v[2]", "v[3]"];
const QR_NAMES: [&str; MAX_ORDER] = ["qr[0]", "qr[1]", "qr[2]", "qr[3]"];
const GAMMA_NAMES: [&str; MAX_ORDER] = ["gamma[0]", "gamma[1]", "gamma[2]", "gamma[3]"];

/// The nullspace basis `A(q)` used by GNA.
///
/// ```
/// let b = bahn_kinematics::NullspaceBasis::CrossProduct;
/// assert_eq!(b, bahn_kinematics::NullspaceBasis::CrossProduct);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub enum NullspaceBasis {
    /// For one degree of redundancy (n = m + 1): `a_i = (−1)ⁱ det(J without column i)`, the
    /// generalized cross product of the rows of J. Polynomial in J, hence smooth along any
    /// path, and non-zero wherever J has full rank (no algorithmic singularities).
    CrossProduct,
    /// `A = [−J_nr⁻¹ J_r; I]` (rows permuted back) for the given redundant joints; smooth
    /// where `J_nr` is regular, any degree of redundancy.
    Partition(Vec<usize>),
}

fn check_task(task: &Task) -> Result<()> {
    if matches!(task, Task::PositionAxis { .. }) {
        return Err(KinematicsError::InvalidArgument {
            what: "task",
            reason: "higher-order redundancy resolution needs a fixed row selection (Pose, Position, PlanarPosition, PlanarPose)".into(),
        });
    }
    Ok(())
}

fn task_jacobians<T: RealField + Copy>(
    model: &KinematicModel,
    ws: &mut Workspace<T>,
    task: &Task,
    q: &[DVector<T>],
) -> Result<Vec<DMatrix<T>>> {
    let refs: Vec<&[T]> = q.iter().map(|v| v.as_slice()).collect();
    model.motion(ws, &refs)?;
    let pose = ws.tip_pose();
    (0..q.len())
        .map(|k| Ok(task.jacobian(&pose, ws.jacobian_derivative(k)?)))
        .collect()
}

/// Sizes and finiteness of the derivative levels `v[0..]`; `names[k]` names level k in a
/// [`KinematicsError::NonFiniteInput`].
fn check_levels<T: RealField + Copy>(
    what: &'static str,
    names: &[&'static str; MAX_ORDER],
    v: &[DVector<T>],
    len: usize,
) -> Result<()> {
    if v.is_empty() || v.len() > MAX_ORDER {
        return Err(KinematicsError::InvalidArgument {
            what,
            reason: format!("expected 1..=4 derivative levels, got {}", v.len()),
        });
    }
    for x in v {
        if x.len() != len {
            return Err(KinematicsError::DimensionMismatch {
                what,
                expected: len,
                got: x.len(),
            });
        }
    }
    for (k, x) in v.iter().enumerate() {
        check_finite_slice(names[k], x.as_slice())?;
    }
    Ok(())
}

/// Right-hand side `V⁽ᵏ⁾ − Σ_{i=1..k} C(k,i) J⁽ⁱ⁾ q⁽ᵏ⁺¹⁻ⁱ⁾` (q[0] = q).
fn task_rhs<T: RealField + Copy>(
    k: usize,
    v: &DVector<T>,
    jd: &[DMatrix<T>],
    q: &[DVector<T>],
) -> DVector<T> {
    let mut r = v.clone();
    for i in 1..=k {
        r -= &jd[i] * &q[k + 1 - i] * c::<T>(BINOM[k][i]);
    }
    r
}

impl KinematicModel {
    /// JSD at velocity … jounce level. `v[k]` is the k-th derivative of the desired task
    /// velocity (`v[0] = V`, up to `v[3] = V⃛`), `qr[k]` the (k+1)-th derivative of the
    /// redundant coordinates (`qr[0] = q̇_r`, …). Returns `[q̇, q̈, …]` (as many levels as
    /// given). An algorithmic singularity of `J_nr` is an error with its smallest singular
    /// value; a NaN or infinite entry of `q`, `v[k]` or `qr[k]` is
    /// [`KinematicsError::NonFiniteInput`] naming it (e.g. `v[1][0]`).
    ///
    /// ```
    /// use bahn_kinematics::{ChainBuilder, Task, Workspace};
    /// use nalgebra::dvector;
    /// let m = ChainBuilder::new("3r")
    ///     .revolute_dh("j1", 1.0, 0.0, 0.0, 0.0).revolute_dh("j2", 1.0, 0.0, 0.0, 0.0)
    ///     .revolute_dh("j3", 0.5, 0.0, 0.0, 0.0).build().unwrap();
    /// let mut ws = Workspace::<f64>::new(&m);
    /// let q = dvector![0.1, 0.7, -0.4];
    /// let out = m.jsd_motion(&mut ws, &Task::PlanarPosition, &[2], &q,
    ///     &[dvector![0.1, 0.0], dvector![0.0, 0.0]], &[dvector![0.3], dvector![0.0]]).unwrap();
    /// assert_eq!(out.len(), 2);
    /// assert!((out[0][2] - 0.3).abs() < 1e-15);
    /// ```
    pub fn jsd_motion<T: RealField + Copy>(
        &self,
        ws: &mut Workspace<T>,
        task: &Task,
        redundant: &[usize],
        q: &DVector<T>,
        v: &[DVector<T>],
        qr: &[DVector<T>],
    ) -> Result<Vec<DVector<T>>> {
        check_task(task)?;
        self.check_len("q", q.len())?;
        let m = task.dim();
        let n = self.dof();
        check_levels("task velocity derivatives", &V_NAMES, v, m)?;
        check_levels(
            "redundant joint derivatives",
            &QR_NAMES,
            qr,
            redundant.len(),
        )?;
        if qr.len() != v.len() {
            return Err(KinematicsError::InvalidArgument {
                what: "qr",
                reason: format!("{} task levels but {} redundant levels", v.len(), qr.len()),
            });
        }
        let mut qs = vec![q.clone()];
        for k in 0..v.len() {
            let jd = task_jacobians(self, ws, task, &qs)?;
            let rhs = task_rhs(k, &v[k], &jd, &qs);
            let next = crate::velocity::jsd(&jd[0], &rhs, redundant, &qr[k])?;
            debug_assert_eq!(next.len(), n);
            qs.push(next);
        }
        Ok(qs.split_off(1))
    }

    /// GNA at velocity … jounce level: `q̇ = J⁺V + A(q)γ` and its time derivatives, with the
    /// nullspace weights `gamma[k] = γ⁽ᵏ⁾`. Returns `[q̇, q̈, …]`. A NaN or infinite entry of
    /// `q`, `v[k]` or `gamma[k]` is [`KinematicsError::NonFiniteInput`] naming it.
    ///
    /// ```
    /// use bahn_kinematics::{ChainBuilder, NullspaceBasis, Task, Workspace};
    /// use nalgebra::dvector;
    /// let m = ChainBuilder::new("3r")
    ///     .revolute_dh("j1", 1.0, 0.0, 0.0, 0.0).revolute_dh("j2", 1.0, 0.0, 0.0, 0.0)
    ///     .revolute_dh("j3", 0.5, 0.0, 0.0, 0.0).build().unwrap();
    /// let mut ws = Workspace::<f64>::new(&m);
    /// let q = dvector![0.1, 0.7, -0.4];
    /// let out = m.gna_motion(&mut ws, &Task::PlanarPose, &NullspaceBasis::CrossProduct, &q,
    ///     &[dvector![0.0, 0.0, 0.0]], &[dvector![1.0]]);
    /// // PlanarPose leaves no redundancy for 3 joints: the cross product needs n = m + 1.
    /// assert!(out.is_err());
    /// let out = m.gna_motion(&mut ws, &Task::PlanarPosition, &NullspaceBasis::Partition(vec![2]), &q,
    ///     &[dvector![0.0, 0.0]], &[dvector![1.0]]).unwrap();
    /// assert!((out[0][2] - 1.0).abs() < 1e-14); // pure nullspace motion, γ = q̇_3
    /// ```
    pub fn gna_motion<T: RealField + Copy>(
        &self,
        ws: &mut Workspace<T>,
        task: &Task,
        basis: &NullspaceBasis,
        q: &DVector<T>,
        v: &[DVector<T>],
        gamma: &[DVector<T>],
    ) -> Result<Vec<DVector<T>>> {
        check_task(task)?;
        self.check_len("q", q.len())?;
        let m = task.dim();
        let n = self.dof();
        if n <= m {
            return Err(KinematicsError::InvalidArgument {
                what: "task",
                reason: format!("no redundancy: {n} joints for a {m}-dimensional task"),
            });
        }
        let r = n - m;
        if matches!(basis, NullspaceBasis::CrossProduct) && r != 1 {
            return Err(KinematicsError::InvalidArgument {
                what: "basis",
                reason: format!(
                    "the cross-product basis needs exactly one redundant DOF, have {r}"
                ),
            });
        }
        check_levels("task velocity derivatives", &V_NAMES, v, m)?;
        check_levels("nullspace weights", &GAMMA_NAMES, gamma, r)?;
        if gamma.len() != v.len() {
            return Err(KinematicsError::InvalidArgument {
                what: "gamma",
                reason: format!("{} task levels but {} weight levels", v.len(), gamma.len()),
            });
        }
        let mut qs = vec![q.clone()];
        let mut w: Vec<DVector<T>> = Vec::new();
        for k in 0..v.len() {
            let jd = task_jacobians(self, ws, task, &qs)?;
            let a = nullspace_basis_derivatives(basis, &jd, k)?;
            // (J Jᵀ)⁽ⁱ⁾ = Σ_j C(i,j) J⁽ʲ⁾ J⁽ⁱ⁻ʲ⁾ᵀ
            let mjj = |i: usize| -> DMatrix<T> {
                let mut s = DMatrix::zeros(m, m);
                for j in 0..=i {
                    s += &jd[j] * jd[i - j].transpose() * c::<T>(BINOM[i][j]);
                }
                s
            };
            let mut rhs = v[k].clone();
            for i in 1..=k {
                rhs -= mjj(i) * &w[k - i] * c::<T>(BINOM[k][i]);
            }
            let wk = spd_solve(
                "J Jᵀ",
                &mjj(0),
                &DMatrix::from_column_slice(m, 1, rhs.as_slice()),
                SINGULAR_THRESHOLD,
            )?;
            w.push(DVector::from_column_slice(wk.as_slice()));
            let mut next = DVector::zeros(n);
            for i in 0..=k {
                let b = c::<T>(BINOM[k][i]);
                next += (jd[i].transpose() * &w[k - i] + &a[i] * &gamma[k - i]) * b;
            }
            qs.push(next);
        }
        Ok(qs.split_off(1))
    }

    /// The nullspace basis `A(q)` of the task Jacobian at `q` (n × r).
    ///
    /// ```
    /// use bahn_kinematics::{ChainBuilder, NullspaceBasis, Task, Workspace};
    /// let m = ChainBuilder::new("3r")
    ///     .revolute_dh("j1", 1.0, 0.0, 0.0, 0.0).revolute_dh("j2", 1.0, 0.0, 0.0, 0.0)
    ///     .revolute_dh("j3", 0.5, 0.0, 0.0, 0.0).build().unwrap();
    /// let mut ws = Workspace::<f64>::new(&m);
    /// let q = [0.1, 0.7, -0.4];
    /// let a = m.nullspace_basis(&mut ws, &Task::PlanarPosition, &NullspaceBasis::Partition(vec![0]), &q).unwrap();
    /// m.forward_kinematics(&mut ws, &q).unwrap();
    /// let jt = Task::PlanarPosition.jacobian(&ws.tip_pose(), ws.jacobian());
    /// assert!((jt * a).amax() < 1e-14);
    /// ```
    pub fn nullspace_basis<T: RealField + Copy>(
        &self,
        ws: &mut Workspace<T>,
        task: &Task,
        basis: &NullspaceBasis,
        q: &[T],
    ) -> Result<DMatrix<T>> {
        task.validate()?;
        self.forward_kinematics(ws, q)?;
        let jt = task.jacobian(&ws.tip_pose(), ws.jacobian());
        if jt.ncols() <= jt.nrows() {
            return Err(KinematicsError::InvalidArgument {
                what: "task",
                reason: "no redundancy".into(),
            });
        }
        Ok(nullspace_basis_derivatives(basis, &[jt], 0)?.remove(0))
    }
}

/// A⁽ⁱ⁾ for i = 0..=k from J⁽ⁱ⁾ (jd[0..=k]).
fn nullspace_basis_derivatives<T: RealField + Copy>(
    basis: &NullspaceBasis,
    jd: &[DMatrix<T>],
    k: usize,
) -> Result<Vec<DMatrix<T>>> {
    let m = jd[0].nrows();
    let n = jd[0].ncols();
    match basis {
        NullspaceBasis::CrossProduct => {
            if n != m + 1 {
                return Err(KinematicsError::InvalidArgument {
                    what: "basis",
                    reason: format!(
                        "the cross-product basis needs n = m + 1, have n = {n}, m = {m}"
                    ),
                });
            }
            // a⁽⁰⁾ from the minors; higher derivatives from J a = 0 differentiated plus one
            // scalar condition x·a = det([xᵀ; J]) with x = a⁽⁰⁾ held fixed, whose derivatives
            // follow from those of log det B, B = [xᵀ; J] (Jacobi's formula): LU solves only.
            let mut a0 = DMatrix::zeros(n, 1);
            for i in 0..n {
                let cols: Vec<usize> = (0..n).filter(|&c| c != i).collect();
                let d = DMatrix::from_fn(m, m, |r, c| jd[0][(r, cols[c])]).determinant();
                a0[(i, 0)] = if i % 2 == 0 { d } else { -d };
            }
            let mut out = vec![a0.clone()];
            if k == 0 {
                return Ok(out);
            }
            let mut b = DMatrix::zeros(n, n);
            for c in 0..n {
                b[(0, c)] = a0[(c, 0)];
            }
            b.rows_mut(1, m).copy_from(&jd[0]);
            let bi = |i: usize| {
                let mut x = DMatrix::zeros(n, n);
                x.rows_mut(1, m).copy_from(&jd[i]);
                x
            };
            let ms: Vec<DMatrix<T>> = (1..=k)
                .map(|i| {
                    lu_solve(
                        "[aᵀ; J] (cross-product basis)",
                        &b,
                        &bi(i),
                        SINGULAR_THRESHOLD,
                    )
                })
                .collect::<Result<_>>()?;
            let tr = |x: &DMatrix<T>| x.trace();
            let f0 = a0.norm_squared();
            let y1 = tr(&ms[0]);
            let mut fk = vec![f0, f0 * y1];
            if k >= 2 {
                let y2 = tr(&ms[1]) - tr(&(&ms[0] * &ms[0]));
                fk.push(f0 * (y2 + y1 * y1));
                if k >= 3 {
                    let m11 = &ms[0] * &ms[0];
                    let y3 = tr(&ms[2]) - tr(&(&ms[0] * &ms[1])) * c::<T>(3.0)
                        + tr(&(&m11 * &ms[0])) * c::<T>(2.0);
                    fk.push(f0 * (y3 + y1 * y2 * c::<T>(3.0) + y1 * y1 * y1));
                }
            }
            for order in 1..=k {
                let mut rhs = DMatrix::zeros(n, 1);
                rhs[(0, 0)] = fk[order];
                let mut s = DMatrix::<T>::zeros(m, 1);
                for i in 1..=order {
                    s -= &jd[i] * &out[order - i] * c::<T>(BINOM[order][i]);
                }
                rhs.rows_mut(1, m).copy_from(&s);
                out.push(lu_solve(
                    "[aᵀ; J] (cross-product basis)",
                    &b,
                    &rhs,
                    SINGULAR_THRESHOLD,
                )?);
            }
            Ok(out)
        }
        NullspaceBasis::Partition(red) => {
            let r = red.len();
            if r + m != n {
                return Err(KinematicsError::InvalidArgument {
                    what: "basis",
                    reason: format!("need n − m = {} redundant joints, got {r}", n - m),
                });
            }
            let nr: Vec<usize> = (0..n).filter(|i| !red.contains(i)).collect();
            if nr.len() != m {
                return Err(KinematicsError::InvalidArgument {
                    what: "basis",
                    reason: "redundant joint indices repeated or out of range".into(),
                });
            }
            let part = |j: &DMatrix<T>, idx: &[usize]| {
                DMatrix::from_fn(m, idx.len(), |a, b| j[(a, idx[b])])
            };
            let jnr: Vec<DMatrix<T>> = (0..=k).map(|i| part(&jd[i], &nr)).collect();
            let jr: Vec<DMatrix<T>> = (0..=k).map(|i| part(&jd[i], red)).collect();
            // J_nr X = −J_r, differentiated.
            let mut xs: Vec<DMatrix<T>> = Vec::new();
            for order in 0..=k {
                let mut rhs = -jr[order].clone();
                for i in 1..=order {
                    rhs -= &jnr[i] * &xs[order - i] * c::<T>(BINOM[order][i]);
                }
                xs.push(lu_solve("J_nr", &jnr[0], &rhs, SINGULAR_THRESHOLD)?);
            }
            Ok(xs
                .into_iter()
                .enumerate()
                .map(|(order, x)| {
                    let mut a = DMatrix::zeros(n, r);
                    for (ai, &i) in nr.iter().enumerate() {
                        a.row_mut(i).copy_from(&x.row(ai));
                    }
                    if order == 0 {
                        for (b, &i) in red.iter().enumerate() {
                            a[(i, b)] = T::one();
                        }
                    }
                    a
                })
                .collect())
        }
    }
}
