//! The QP approximation (2.1.24)–(2.1.26), solved with clarabel.
//!
//! In the step Δw = w − w* the model is
//!
//! ```text
//! min ½ Δwᵀ H Δw + (∇_w f(w*, p_nom) + ∇²_wp L Δp)ᵀ Δw
//! s.t. l ≤ c(w*, p_nom) + ∇_w c Δw + ∇_p c Δp ≤ u     (constraint and bound rows)
//! ```
//!
//! with H = ∇²_ww L(w*, λ*, p_nom) and all derivatives at the nominal solution.
//! Its multipliers are the full multipliers at `p_pert` (not their change), with
//! the crate's sign convention `L = f + Σ νᵣ cᵣ`.
//!
//! # Convexity
//! clarabel solves convex QPs only. On the feasible set of the model the
//! equality rows (`l = u`, including fixed variables) are fixed, so the model is
//! convex exactly when H is positive semidefinite on the null space of the
//! equality rows' gradients A_e. The check is made once (then cached) on the
//! dense matrix `H + ρ A_eᵀ A_e` for ρ = 0 and increasing ρ: that matrix is PSD
//! for some ρ when the reduced Hessian ZᵀHZ is positive definite (Finsler), and
//! adding `ρ/2 ‖A_e Δw − b_e‖²` to the objective changes neither the solution
//! nor the multipliers of the model (the term and its gradient vanish on the
//! feasible set). When no ρ works, the smallest eigenvalue at the largest ρ (it
//! tends to the smallest eigenvalue of the reduced Hessian) is reported in
//! [`SensitivityError::QpNotConvex`]. The dense eigenvalue check costs O(n³)
//! once; it is refused above [`QP_MAX_VARIABLES`] variables.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

use super::{Approximation, ApproximationStatus, Method, Sensitivity, SensitivityError};
use crate::Problem;

/// Largest number of variables for which [`Sensitivity::qp`] runs its dense
/// convexity check (an n × n symmetric eigenvalue problem, once per
/// [`Sensitivity`]).
///
/// ```
/// assert!(bahn_nlp::sensitivity::QP_MAX_VARIABLES >= 1000);
/// ```
pub const QP_MAX_VARIABLES: usize = 2000;

/// The parts of the QP model that do not depend on Δp (built on the first call).
#[derive(Debug)]
pub(super) struct QpModel {
    /// Upper triangle of `H + ρ A_eᵀ A_e`.
    p: CscMatrix<f64>,
    /// Constraint matrix of clarabel's form `A Δw + s = b`: equality rows (zero
    /// cone) first, then one row per finite inequality side (nonnegative cone).
    a: CscMatrix<f64>,
    /// Per row of `a`: (sensitivity row, sign): +1 upper side / equality, −1 lower.
    map: Vec<(usize, f64)>,
    n_eq: usize,
    rho: f64,
    /// ∇_w f at the nominal solution.
    grad0: Vec<f64>,
    /// Sparse gradient of every sensitivity row at the nominal solution.
    row_grad: Vec<Vec<(usize, f64)>>,
    /// Smallest eigenvalue found in the convexity check (of `H + ρ A_eᵀ A_e`).
    pub(super) min_eigenvalue: f64,
}

impl Sensitivity {
    /// Builds (once) the Δp-independent part of the QP model and checks its
    /// convexity; the result (or the error) is cached.
    fn qp_model<P: Problem + ?Sized>(&mut self, problem: &P) -> Result<(), SensitivityError> {
        if let Some(r) = &self.qp {
            return r.as_ref().map(|_| ()).map_err(Clone::clone);
        }
        let r = self.build_qp_model(problem);
        let out = r.as_ref().map(|_| ()).map_err(Clone::clone);
        self.qp = Some(r);
        out
    }

    fn build_qp_model<P: Problem + ?Sized>(
        &self,
        problem: &P,
    ) -> Result<QpModel, SensitivityError> {
        let (n, m, rows) = (self.n, self.m, self.rows());
        if n > QP_MAX_VARIABLES {
            return Err(SensitivityError::QpTooLarge {
                n,
                limit: QP_MAX_VARIABLES,
            });
        }
        let mut grad0 = vec![0.0; n];
        problem.gradient(&self.w0, &self.p0, &mut grad0);
        super::check_finite("gradient at the nominal solution", &grad0)?;
        // row gradients at the nominal point
        let mut row_grad: Vec<Vec<(usize, f64)>> = vec![vec![]; rows];
        for k in 0..self.nnz_j {
            let (r, c) = self.jstruct[k];
            row_grad[r].push((c, self.jv0[k]));
        }
        for (k, &j) in self.bvar.iter().enumerate() {
            row_grad[m + k].push((j, 1.0));
        }
        // dense H (symmetric) and A_eᵀ A_e
        let mut h = vec![0.0; n * n];
        for (k, &(r, c)) in self.hstruct.iter().enumerate() {
            let v = self.hv0[k];
            h[r * n + c] += v;
            if r != c {
                h[c * n + r] += v;
            }
        }
        let mut aea = vec![0.0; n * n];
        let eq: Vec<usize> = (0..rows).filter(|&r| self.lo[r] == self.up[r]).collect();
        for &r in &eq {
            for &(i, a) in &row_grad[r] {
                for &(j, b) in &row_grad[r] {
                    aea[i * n + j] += a * b;
                }
            }
        }
        let hmax = h.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        let amax = aea.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        let scale = if amax > 0.0 { (1.0 + hmax) / amax } else { 1.0 };
        let rhos: &[f64] = if eq.is_empty() {
            &[0.0]
        } else {
            &[0.0, 1.0, 1e2, 1e4]
        };
        let mut found = None;
        let mut min_eig = f64::NEG_INFINITY;
        for &t in rhos {
            // ρ = 0: H alone (0 · ∞ would be NaN where A_eᵀA_e overflowed); ρ > 0 needs
            // a finite, positive ρ A_eᵀA_e: the scale overflows (or is 0) when the
            // equality rows' gradients are tiny (or huge) against H
            let rho = if t == 0.0 { 0.0 } else { t * scale };
            let usable = t == 0.0 || (rho.is_finite() && rho > 0.0 && amax.is_finite());
            let mat = faer::Mat::<f64>::from_fn(n, n, |i, j| {
                if t == 0.0 {
                    h[i * n + j]
                } else {
                    h[i * n + j] + rho * aea[i * n + j]
                }
            });
            // a non-finite entry leaves no eigenvalues to judge convexity by: the check
            // cannot be made, which is not "not convex"
            let eig = if usable && (0..n).all(|j| (0..n).all(|i| mat[(i, j)].is_finite())) {
                mat.self_adjoint_eigenvalues(faer::Side::Lower).ok()
            } else {
                None
            };
            let Some(eig) = eig.filter(|e| e.iter().all(|v| v.is_finite())) else {
                return Err(SensitivityError::QpSetup {
                    reason: format!(
                        "the convexity check of the QP model has no finite eigenvalues of \
                         H + ρ A_eᵀA_e at ρ = {rho:e} (max |H| {hmax:e}, max |A_eᵀA_e| {amax:e}: \
                         badly scaled equality rows)"
                    ),
                });
            };
            let lmin = eig.first().copied().unwrap_or(0.0);
            let lmax = eig.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            min_eig = lmin;
            if lmin >= -1e-10 * (1.0 + lmax) {
                found = Some(rho);
                break;
            }
        }
        let Some(rho) = found else {
            return Err(SensitivityError::QpNotConvex {
                eigenvalue: min_eig,
            });
        };
        // P: upper triangle of H + ρ A_eᵀ A_e (structural entries of H and A_eᵀA_e)
        let (mut pi, mut pj, mut pv) = (vec![], vec![], vec![]);
        for j in 0..n {
            for i in 0..=j {
                // ρ = 0: H alone (A_eᵀA_e may have overflowed, see above)
                let v = if rho == 0.0 {
                    h[i * n + j]
                } else {
                    h[i * n + j] + rho * aea[i * n + j]
                };
                if v != 0.0 {
                    pi.push(i);
                    pj.push(j);
                    pv.push(v);
                }
            }
        }
        let p = CscMatrix::new_from_triplets(n, n, pi, pj, pv);
        // A: equality rows, then the finite inequality sides
        let mut map = vec![];
        for r in 0..rows {
            if self.lo[r] == self.up[r] {
                map.push((r, 1.0));
            }
        }
        let n_eq = map.len();
        for r in 0..rows {
            if self.lo[r] == self.up[r] {
                continue;
            }
            if self.up[r].is_finite() {
                map.push((r, 1.0));
            }
            if self.lo[r].is_finite() {
                map.push((r, -1.0));
            }
        }
        let (mut ai, mut aj, mut av) = (vec![], vec![], vec![]);
        for (k, &(r, s)) in map.iter().enumerate() {
            for &(j, v) in &row_grad[r] {
                ai.push(k);
                aj.push(j);
                av.push(s * v);
            }
        }
        let a = CscMatrix::new_from_triplets(map.len(), n, ai, aj, av);
        Ok(QpModel {
            p,
            a,
            map,
            n_eq,
            rho,
            grad0,
            row_grad,
            min_eigenvalue: min_eig,
        })
    }

    /// The QP approximation (2.1.24)–(2.1.26): the quadratic model with the
    /// Hessian of the Lagrangian and linearized constraints at the nominal
    /// solution, including the parametric terms `∇²_wp L Δp` and `∇_p g Δp`,
    /// solved with clarabel. The model is exact for QPs whose right-hand sides
    /// (and linear term) depend linearly on p, whatever the active-set changes.
    ///
    /// The first call checks the model's convexity and caches it (see the
    /// module documentation of [`Sensitivity`]'s QP section: H must be PSD on the
    /// null space of the equality rows); a nonconvex model is
    /// [`SensitivityError::QpNotConvex`] with the offending eigenvalue. The
    /// result is certified like every method (constraint functions evaluated at
    /// `p_pert`): [`ApproximationStatus::Estimate`] when clarabel reports a
    /// solution (full or reduced accuracy), [`ApproximationStatus::QpInfeasible`]
    /// when it reports the linearized constraints infeasible,
    /// [`ApproximationStatus::QpFailed`] otherwise — never a success then. This
    /// method allocates (clarabel builds its own workspace per solve).
    ///
    /// ```
    /// # include!("doc_thesis.rs");
    /// # fn main() {
    /// let (t, _, mut s) = nominal(); // the thesis example (2.1.28) at p = 1
    /// let mut a = s.new_approximation();
    /// s.qp(&t, &[2.5], &mut a).unwrap();
    /// assert!(a.admissible && (a.w[0] - 2.5).abs() < 1e-6 && (a.w[1] - 1.0).abs() < 1e-6);
    /// # }
    /// ```
    pub fn qp<P: Problem + ?Sized>(
        &mut self,
        problem: &P,
        p_pert: &[f64],
        out: &mut Approximation,
    ) -> Result<(), SensitivityError> {
        self.check_p(p_pert, out)?;
        self.qp_model(problem)?;
        let n = self.n;
        // e = ∇_p c Δp for every row (bound rows 0)
        self.dc.fill(0.0);
        for (k, &(r, c)) in self.dgdp_struct.iter().enumerate() {
            self.dc[r] += self.dgdp0[k] * self.dp[c];
        }
        let Some(Ok(model)) = self.qp.as_ref() else {
            return Err(SensitivityError::QpSetup {
                reason: "the QP model was not built".into(),
            });
        };
        // q = ∇f + ∇²_wp L Δp − ρ A_eᵀ b_e
        let mut q = model.grad0.clone();
        for (k, &(r, c)) in self.mixed_struct.iter().enumerate() {
            q[r] += self.mixed0[k] * self.dp[c];
        }
        let mut b = Vec::with_capacity(model.map.len());
        for (k, &(r, s)) in model.map.iter().enumerate() {
            let bound = if k < model.n_eq || s > 0.0 {
                self.up[r]
            } else {
                self.lo[r]
            };
            let v = s * (bound - self.c0[r] - self.dc[r]);
            b.push(v);
            if k < model.n_eq && model.rho > 0.0 {
                for &(j, a) in &model.row_grad[r] {
                    q[j] -= model.rho * a * v;
                }
            }
        }
        let mut cones = Vec::with_capacity(2);
        if model.n_eq > 0 {
            cones.push(SupportedConeT::ZeroConeT(model.n_eq));
        }
        if model.map.len() > model.n_eq {
            cones.push(SupportedConeT::NonnegativeConeT(
                model.map.len() - model.n_eq,
            ));
        }
        let settings = DefaultSettings {
            verbose: false,
            tol_gap_abs: 1e-10,
            tol_gap_rel: 1e-10,
            tol_feas: 1e-10,
            ..DefaultSettings::default()
        };
        let mut solver =
            DefaultSolver::new(&model.p, &q, &model.a, &b, &cones, settings).map_err(|e| {
                SensitivityError::QpSetup {
                    reason: e.to_string(),
                }
            })?;
        // `out` is written only from here on: on an error above it keeps the previous
        // attempt of `approximate`
        out.method = Method::Qp;
        out.active_set_changes = 0;
        out.homotopy_pieces = 0;
        out.backtracks = 0;
        out.licq_removed = 0;
        solver.solve();
        let sol = &solver.solution;
        out.iterations = sol.iterations as usize;
        let status = match sol.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => ApproximationStatus::Estimate,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                ApproximationStatus::QpInfeasible
            }
            _ => ApproximationStatus::QpFailed,
        };
        let finite = sol.x.iter().chain(sol.z.iter()).all(|v| v.is_finite());
        if status == ApproximationStatus::Estimate && finite {
            for i in 0..n {
                self.w[i] = self.w0[i] + sol.x[i];
            }
            self.nu.fill(0.0);
            for (k, &(r, s)) in model.map.iter().enumerate() {
                self.nu[r] += s * sol.z[k];
            }
            out.status = status;
        } else {
            // no point: report the nominal one, with the failure status
            self.w.copy_from_slice(&self.w0);
            self.nu.copy_from_slice(&self.nu0);
            out.status = if finite {
                status
            } else {
                ApproximationStatus::QpFailed
            };
        }
        self.certify(problem, p_pert, out)
    }

    /// The smallest eigenvalue found by the QP convexity check (of
    /// `H + ρ A_eᵀ A_e`, see [`Sensitivity::qp`]); `None` before the first QP call
    /// or when the model could not be built.
    ///
    /// ```
    /// # include!("doc_thesis.rs");
    /// # fn main() {
    /// let (t, _, mut s) = nominal();
    /// assert!(s.qp_min_eigenvalue().is_none()); // before the first QP call
    /// let mut a = s.new_approximation();
    /// s.qp(&t, &[2.5], &mut a).unwrap();
    /// assert!((s.qp_min_eigenvalue().unwrap() - 2.0).abs() < 1e-9); // H = 2 I
    /// # }
    /// ```
    pub fn qp_min_eigenvalue(&self) -> Option<f64> {
        match &self.qp {
            Some(Ok(m)) => Some(m.min_eigenvalue),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    // the thesis example (2.1.28) of the documentation examples, `T` and `nominal()`
    use crate as bahn_nlp;
    include!("doc_thesis.rs");
    use super::super::{ApproximationStatus, Method};
    use super::SensitivityError;

    /// A QP model whose set-up failed (`QpSetup`: clarabel rejected the data, or the
    /// convexity check could not be made) must not end `approximate`: the re-plan goes
    /// on with the next method, and `skipped` says why the QP was not used. No valid
    /// problem reaches clarabel's rejection (its `new` checks only dimensions, which the
    /// model always has right) and the scalings that make the convexity check overflow
    /// fail the nominal solve or the LICQ test first, so the failure is put into the
    /// model cache here. Old code: `approximate` returned `Err(QpSetup)`.
    #[test]
    fn approximate_goes_on_after_a_qp_setup_failure() {
        let (_, _, mut s) = nominal();
        let e = SensitivityError::QpSetup {
            reason: "clarabel rejected the data".into(),
        };
        s.qp = Some(Err(e.clone()));
        let mut a = s.new_approximation();
        let order = [Method::FirstOrder, Method::Qp, Method::IterativePlus];
        s.approximate(&T, &[2.5], &order, None, &mut a).unwrap();
        assert!(a.is_success() && a.method == Method::IterativePlus, "{a:?}");
        assert!((a.w[0] - 2.5).abs() < 1e-9 && (a.w[1] - 1.0).abs() < 1e-9);
        assert_eq!(a.skipped, Some((Method::Qp, e.clone())));
        // the QP last: the buffer keeps the first-order attempt (inadmissible at 2.5)
        s.approximate(&T, &[2.5], &order[..2], None, &mut a)
            .unwrap();
        assert_eq!(a.method, Method::FirstOrder);
        assert!(!a.is_success() && !a.admissible);
        assert_eq!(a.skipped, Some((Method::Qp, e)));
        // the QP alone: nothing ran
        s.approximate(&T, &[2.5], &[Method::Qp], None, &mut a)
            .unwrap();
        assert_eq!(a.status, ApproximationStatus::NotAttempted);
        // the caller's errors are still errors
        let r = s.approximate(&T, &[2.5, 0.0], &order, None, &mut a);
        assert!(
            matches!(r, Err(SensitivityError::DimensionMismatch { .. })),
            "{r:?}"
        );
        let r = s.approximate(&T, &[f64::INFINITY], &order, None, &mut a);
        assert!(
            matches!(r, Err(SensitivityError::NonFinite { .. })),
            "{r:?}"
        );
        // a call without a skip clears it
        s.approximate(&T, &[2.5], &[Method::IterativePlus], None, &mut a)
            .unwrap();
        assert!(a.is_success() && a.skipped.is_none());
    }
}
