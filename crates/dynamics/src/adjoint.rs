//! The adjoint (reverse mode) of the recursive Newton–Euler algorithm: the gradient of a
//! weighted sum of joint torques, `∇_{q, q̇, q̈} (λᵀ τ_RNEA(q, q̇, q̈))`, for about the cost of
//! three RNEA passes instead of `3n` forward-mode passes.
//!
//! Written by hand from the RNEA recursions of [`DynamicModel::rnea`] (body-frame
//! Newton–Euler equations, joint axis the local `z`), generic over the scalar: run with
//! `f64` it gives the gradient; run with forward-mode dual numbers seeded along one direction
//! it gives one column of the Hessian of `λᵀτ` (forward over reverse).

use nalgebra::{RealField, Vector3};

use crate::algorithms::{Workspace, check_args, check_finite};
use crate::error::Result;
use crate::model::DynamicModel;

/// `e_z × v`.
#[inline]
fn z_cross<T: RealField + Copy>(v: &Vector3<T>) -> Vector3<T> {
    Vector3::new(-v.y, v.x, T::zero())
}

impl DynamicModel {
    /// The gradient of `λᵀ τ` with `τ = M(q) q̈ + C(q, q̇) q̇ + g(q)` (rigid bodies and payload,
    /// as [`rnea`](Self::rnea); no drives or friction): `gq = ∂(λᵀτ)/∂q`,
    /// `gqd = ∂(λᵀτ)/∂q̇` and `gqdd = ∂(λᵀτ)/∂q̈ = M(q) λ`. Units: those of `λ` times N m
    /// (per rad, rad/s or rad/s²). One RNEA and one adjoint sweep; no allocation.
    ///
    /// # Errors
    /// A slice whose length differs from the number of joints
    /// ([`DynamicsError::DimensionMismatch`](crate::DynamicsError::DimensionMismatch)); a NaN
    /// or infinite entry of `q`, `qd`, `qdd` or `lambda`
    /// ([`DynamicsError::NonFinite`](crate::DynamicsError::NonFinite), naming the argument
    /// and the entry; of a dual number: its value part).
    ///
    /// ```
    /// use bahn_dynamics::{DynamicModel, RigidInertia, Workspace};
    /// use bahn_kinematics::ChainBuilder;
    /// use nalgebra::{Isometry3, Matrix3, Vector3};
    /// // Pendulum about y, 1 kg at 0.5 m: τ = m l² q̈ − m g l cos q, so ∂τ/∂q = m g l sin q.
    /// let kin = ChainBuilder::new("p").revolute("j", Isometry3::identity(), Vector3::y()).build()?;
    /// let bob = RigidInertia::new(1.0, Vector3::new(0.5, 0.0, 0.0), Matrix3::zeros())?;
    /// let model = DynamicModel::with_inertias(kin, &[bob])?;
    /// let mut ws = Workspace::<f64>::new(&model);
    /// let (mut gq, mut gqd, mut gqdd) = ([0.0], [0.0], [0.0]);
    /// model.rnea_adjoint(&mut ws, &[0.3], &[1.0], &[2.0], &[1.0], &mut gq, &mut gqd, &mut gqdd)?;
    /// assert!((gq[0] - 9.81 * 0.5 * 0.3f64.sin()).abs() < 1e-3);
    /// assert!(gqd[0].abs() < 1e-12 && (gqdd[0] - 0.25).abs() < 1e-12);
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    #[allow(clippy::too_many_arguments)]
    pub fn rnea_adjoint<T: RealField + Copy>(
        &self,
        ws: &mut Workspace<T>,
        q: &[T],
        qd: &[T],
        qdd: &[T],
        lambda: &[T],
        gq: &mut [T],
        gqd: &mut [T],
        gqdd: &mut [T],
    ) -> Result<()> {
        check_args(
            self,
            ws,
            &[
                ("q", q.len()),
                ("qd", qd.len()),
                ("qdd", qdd.len()),
                ("lambda", lambda.len()),
                ("gq", gq.len()),
                ("gqd", gqd.len()),
                ("gqdd", gqdd.len()),
            ],
        )?;
        check_finite(&[("q", q), ("qd", qd), ("qdd", qdd), ("lambda", lambda)])?;
        self.rnea_forward(ws, q, qd, qdd);
        self.adjoint_sweep(ws, qd, lambda, gq, gqd, gqdd);
        Ok(())
    }

    /// [`rnea_adjoint`](Self::rnea_adjoint) for `k = weights.len() / n` weight vectors at one
    /// state: row `r` of the row-major `k × n` outputs is the gradient of `weights_rᵀ τ`.
    /// The RNEA runs once and the adjoint sweep `k` times (e.g. `k = n` unit vectors give
    /// the Jacobian `∂τ/∂(q, q̇, q̈)` row by row). No allocation.
    ///
    /// # Errors
    /// A state slice whose length differs from the number of joints, or weights and outputs
    /// that are not the same multiple of it
    /// ([`DynamicsError::DimensionMismatch`](crate::DynamicsError::DimensionMismatch)); a NaN
    /// or infinite entry of `q`, `qd`, `qdd` or `weights`
    /// ([`DynamicsError::NonFinite`](crate::DynamicsError::NonFinite), naming the argument
    /// and the entry; of a dual number: its value part).
    ///
    /// ```
    /// use bahn_dynamics::{DynamicModel, RigidInertia, Workspace};
    /// use bahn_kinematics::ChainBuilder;
    /// use nalgebra::{Isometry3, Matrix3, Vector3};
    /// let kin = ChainBuilder::new("p").revolute("j", Isometry3::identity(), Vector3::y()).build()?;
    /// let bob = RigidInertia::new(1.0, Vector3::new(0.5, 0.0, 0.0), Matrix3::zeros())?;
    /// let model = DynamicModel::with_inertias(kin, &[bob])?;
    /// let mut ws = Workspace::<f64>::new(&model);
    /// let (mut gq, mut gqd, mut gqdd) = ([0.0; 2], [0.0; 2], [0.0; 2]);
    /// model.rnea_adjoint_rows(&mut ws, &[0.3], &[1.0], &[2.0], &[1.0, 2.0], &mut gq, &mut gqd, &mut gqdd)?;
    /// assert!((gqdd[1] - 2.0 * gqdd[0]).abs() < 1e-12); // linear in the weights
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    #[allow(clippy::too_many_arguments)]
    pub fn rnea_adjoint_rows<T: RealField + Copy>(
        &self,
        ws: &mut Workspace<T>,
        q: &[T],
        qd: &[T],
        qdd: &[T],
        weights: &[T],
        gq: &mut [T],
        gqd: &mut [T],
        gqdd: &mut [T],
    ) -> Result<()> {
        check_args(
            self,
            ws,
            &[("q", q.len()), ("qd", qd.len()), ("qdd", qdd.len())],
        )?;
        let n = self.dof();
        let k = weights.len().checked_div(n).unwrap_or(0);
        for (what, len) in [
            ("weights", weights.len()),
            ("gq", gq.len()),
            ("gqd", gqd.len()),
            ("gqdd", gqdd.len()),
        ] {
            if len != k * n {
                return Err(crate::error::DynamicsError::DimensionMismatch {
                    what,
                    expected: k * n,
                    got: len,
                });
            }
        }
        check_finite(&[("q", q), ("qd", qd), ("qdd", qdd), ("weights", weights)])?;
        self.rnea_forward(ws, q, qd, qdd);
        for r in 0..k {
            let rows = r * n..(r + 1) * n;
            self.adjoint_sweep(
                ws,
                qd,
                &weights[rows.clone()],
                &mut gq[rows.clone()],
                &mut gqd[rows.clone()],
                &mut gqdd[rows],
            );
        }
        Ok(())
    }

    /// The RNEA at the state, keeping what the adjoint sweep reads in the workspace.
    #[inline]
    fn rnea_forward<T: RealField + Copy>(
        &self,
        ws: &mut Workspace<T>,
        q: &[T],
        qd: &[T],
        qdd: &[T],
    ) {
        let mut tau = std::mem::take(&mut ws.rhs);
        self.rnea_unchecked(ws, q, qd, qdd, tau.as_mut_slice(), true);
        ws.rhs = tau;
    }

    /// The adjoint sweep for weights `lambda` after [`Self::rnea_forward`] at the same state.
    fn adjoint_sweep<T: RealField + Copy>(
        &self,
        ws: &mut Workspace<T>,
        qd: &[T],
        lambda: &[T],
        gq: &mut [T],
        gqd: &mut [T],
        gqdd: &mut [T],
    ) {
        let n = self.dof();
        let zero = Vector3::<T>::zeros();
        let z = Vector3::<T>::z();
        let two: T = nalgebra::convert(2.0);
        for b in ws.bar.iter_mut() {
            *b = [zero; 5];
        }
        gq.fill(T::zero());
        gqd.fill(T::zero());
        gqdd.fill(T::zero());
        // Reverse of the force recursion (tip to root), swept root to tip:
        // f_i = F_i + R f_{i+1}, n_i = N_i + R n_{i+1} + p × (R f_{i+1}), τ_i = z·n_i or z·f_i.
        for i in 0..n {
            if self.joints[i].prismatic {
                ws.bar[i][0].z += lambda[i];
            } else {
                ws.bar[i][1].z += lambda[i];
            }
            if i + 1 < n {
                let (fb, nb) = (ws.bar[i][0], ws.bar[i][1]);
                let (r, p) = (ws.rot[i + 1], ws.pos[i + 1]);
                let g = r * ws.force[i + 1];
                let f_child = r.transpose() * (fb + nb.cross(&p));
                let n_child = r.transpose() * nb;
                if self.joints[i + 1].prismatic {
                    gq[i + 1] += g.cross(&nb).dot(&ws.consts.rotation[i + 1].column(2));
                } else {
                    // y = R x with R = R₀ Rz(q): ∂y/∂q = R (z × x).
                    gq[i + 1] += f_child.dot(&z_cross(&ws.force[i + 1]))
                        + n_child.dot(&z_cross(&ws.torque[i + 1]));
                }
                ws.bar[i + 1][0] = f_child;
                ws.bar[i + 1][1] = n_child;
            }
        }
        // Reverse of the motion recursion, tip to root. bar[i][2..5] hold the adjoints of
        // (ω_i, ω̇_i, a_i) collected from the child.
        for i in (0..n).rev() {
            let [fb, nb, mut wb, mut ab, mut accb] = ws.bar[i];
            let (m, h, inertia) = (
                ws.consts.mass[i],
                ws.consts.first_moment[i],
                ws.consts.inertia[i],
            );
            let (w, a) = (ws.omega[i], ws.acc[i]);
            // F = m a + ω̇ × h + ω × (ω × h)
            accb += fb * m;
            ab += h.cross(&fb);
            let u = w.cross(&h);
            wb += u.cross(&fb);
            wb += h.cross(&fb.cross(&w));
            // N = I ω̇ + ω × (I ω) + h × a
            ab += inertia.transpose() * nb;
            wb += (inertia * w).cross(&nb);
            wb += inertia.transpose() * nb.cross(&w);
            accb += nb.cross(&h);
            // Through the joint to the parent's (ω_p, ω̇_p) and the origin acceleration a_o.
            let (w_p, dw_p) = if i > 0 {
                (ws.omega[i - 1], ws.domega[i - 1])
            } else {
                (zero, zero)
            };
            let rot = ws.rot[i];
            let (mut wpb, mut apb, aob);
            if self.joints[i].prismatic {
                // ω = Rᵀω_p, ω̇ = Rᵀω̇_p, a = Rᵀa_o + ω × z (2 q̇) + z q̈ (R constant).
                gqdd[i] += accb.z;
                gqd[i] += two * accb.dot(&w.cross(&z));
                wb += z_cross(&accb) * (two * qd[i]);
                wpb = rot * wb;
                apb = rot * ab;
                aob = rot * accb;
            } else {
                // ω = ω_in + z q̇, ω̇ = Rᵀω̇_p + ω_in × z q̇ + z q̈, a = Rᵀ a_o, ω_in = Rᵀ ω_p;
                // y = Rᵀ x with R = R₀ Rz(q): ∂y/∂q = −z × y.
                let w_in = ws.omega_in[i];
                gqdd[i] += ab.z;
                gqd[i] += ab.dot(&w_in.cross(&z)) + wb.z;
                let w_in_b = wb + z_cross(&ab) * qd[i];
                gq[i] -= ab.dot(&z_cross(&(rot.transpose() * dw_p)))
                    + w_in_b.dot(&z_cross(&w_in))
                    + accb.dot(&z_cross(&a));
                wpb = rot * w_in_b;
                apb = rot * ab;
                aob = rot * accb;
            }
            // a_o = a_p + ω̇_p × p + ω_p × (ω_p × p).
            let p = ws.pos[i];
            apb += p.cross(&aob);
            let u = w_p.cross(&p);
            wpb += u.cross(&aob);
            let ub = aob.cross(&w_p);
            wpb += p.cross(&ub);
            if self.joints[i].prismatic {
                let pb = aob.cross(&dw_p) + ub.cross(&w_p);
                gq[i] += pb.dot(&ws.consts.rotation[i].column(2));
            }
            if i > 0 {
                let parent = &mut ws.bar[i - 1];
                parent[2] += wpb;
                parent[3] += apb;
                parent[4] += aob;
            }
        }
    }
}
