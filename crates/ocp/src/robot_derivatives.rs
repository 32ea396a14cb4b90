//! Exact derivatives of a robot's forward dynamics for [`crate::RobotStateSpace`], from the
//! inverse dynamics by the implicit function theorem instead of dual passes through the
//! forward dynamics.
//!
//! The forward dynamics `q̈ = φ(q, q̇, u)` solve `G(q, q̇, q̈) = B u`, with `G` the joint torques
//! of the rigid bodies, the smooth friction and the reflected rotor inertias, and `B` the
//! selection of the actuated joints. With `M = ∂G/∂q̈` (the mass matrix with the reflected
//! inertias) and `s = (q, q̇, u)`:
//!
//! * `∂φ/∂s = M⁻¹ [−∂G/∂q, −∂G/∂q̇, B]`, from one RNEA and `n` adjoint sweeps;
//! * `∇²_s(wᵀφ) = −Pᵀ ∇²(yᵀG) P` with `y = M⁻¹ w` and `P = ∂(q, q̇, q̈)/∂s = [I; ∂φ/∂s]`,
//!   from differentiating `G(q, q̇, φ(s)) = B u` twice and contracting with `y`
//!   (`yᵀ M = wᵀ`); `∇²(yᵀG)` is the adjoint-RNEA Hessian of the torque rows
//!   ([`crate::point`]), forward over reverse.
//!
//! A stage Hessian of the Furuta pendulum then costs a few RNEA passes in `f64` and `Dual64`
//! instead of seven hyper-dual passes through the forward dynamics (RNEA, CRBA, Cholesky).

use bahn_dynamics::{DynamicModel, FrictionMode, Workspace};
use nalgebra::DMatrix;

use crate::point::{AdjointScratch, drive_terms, torque_hessian};

/// Points whose first-order results [`RobotDerivatives`] keeps unless a transcription asks
/// for more ([`RobotDerivatives::reserve`]): the 16 stage points of a multiple-shooting
/// interval with four RK4 steps.
const CACHED_POINTS: usize = 16;

/// The memory the cache may take when more points are asked for (bytes).
const CACHE_BYTES: usize = 1 << 20;

/// Slots a lookup compares, backwards from the last hit or insert (the recent points).
const LOOKUP_WINDOW: usize = 32;

/// `φ`, `M⁻¹` (the matrix's column-major values) and `∂φ/∂s` (row-major) at `z = (x, u)`.
#[derive(Debug)]
struct CachedFirstOrder {
    z: Vec<f64>,
    qdd: Vec<f64>,
    minv: Vec<f64>,
    dphi: Vec<f64>,
}

/// Buffers of the exact derivatives of one robot (allocated once).
#[derive(Debug)]
pub(crate) struct RobotDerivatives {
    /// The system these buffers and the cache belong to: the model's stamp
    /// ([`DynamicModel::stamp`]) and the actuated joints.
    stamp: u64,
    actuated: Vec<usize>,
    n: usize,
    nz: usize,
    ws: Workspace<f64>,
    adjoint: AdjointScratch,
    tau: Vec<f64>,
    qdd: Vec<f64>,
    minv: DMatrix<f64>,
    /// Identity weights (row-major `n × n`) for the rows of `∂G/∂(q, q̇, q̈)`.
    eye: Vec<f64>,
    jg: [Vec<f64>; 3],
    /// `∂φ/∂s`, row-major `n × nz`.
    dphi: Vec<f64>,
    /// The first-order results of recent points, a ring of up to `capacity` slots grown on
    /// demand, matched by exact equality of `(x, u)` within [`LOOKUP_WINDOW`] slots back
    /// from `hint` (the last hit or insert); `next`: the slot overwritten next once full. The
    /// stage Hessians of a simulation follow the Jacobians at its stage points in reverse.
    cache: Vec<CachedFirstOrder>,
    capacity: usize,
    next: usize,
    hint: usize,
    y: Vec<f64>,
    z: Vec<f64>,
    hx: Vec<f64>,
    hp: Vec<f64>,
}

impl RobotDerivatives {
    pub(crate) fn new(model: &DynamicModel, actuated: &[usize]) -> Self {
        let n = model.dof();
        let nz = 2 * n + actuated.len();
        let mut eye = vec![0.0; n * n];
        for i in 0..n {
            eye[i * n + i] = 1.0;
        }
        Self {
            stamp: model.stamp(),
            actuated: actuated.to_vec(),
            n,
            nz,
            ws: Workspace::new(model),
            adjoint: AdjointScratch::new(model),
            tau: vec![0.0; n],
            qdd: vec![0.0; n],
            minv: DMatrix::zeros(n, n),
            eye,
            jg: [vec![0.0; n * n], vec![0.0; n * n], vec![0.0; n * n]],
            dphi: vec![0.0; n * nz],
            cache: Vec::new(),
            capacity: CACHED_POINTS,
            next: 0,
            hint: 0,
            y: vec![0.0; n],
            z: vec![0.0; 3 * n + 1],
            hx: vec![0.0; 9 * n * n],
            hp: vec![0.0; 3 * n * nz],
        }
    }

    /// Whether these buffers belong to the system of `model` with the joints `actuated` (a
    /// scratch used with another system, or after the model changed, needs new ones).
    pub(crate) fn belongs_to(&self, model: &DynamicModel, actuated: &[usize]) -> bool {
        self.stamp == model.stamp() && self.actuated == actuated
    }

    /// Keeps the first-order results of up to `points` recent points (at least
    /// [`CACHED_POINTS`], and within [`CACHE_BYTES`]).
    pub(crate) fn reserve(&mut self, points: usize) {
        let (n, nz) = (self.n, self.nz);
        let most = CACHE_BYTES / (8 * (nz + n + n * n + n * nz));
        self.capacity = points.min(most).max(CACHED_POINTS);
        if self.cache.len() > self.capacity {
            self.cache.truncate(self.capacity);
            self.next = 0;
            self.hint = 0;
        }
    }

    /// `φ` into `qdd`, `M⁻¹` and `∂φ/∂s` at `x = (q, q̇)` and `u`, from the cache when the
    /// point is there; `false` when the mass matrix is singular (or a dimension is wrong).
    fn first_order(
        &mut self,
        model: &DynamicModel,
        actuated: &[usize],
        x: &[f64],
        u: &[f64],
    ) -> bool {
        let (n, nz, nx) = (self.n, self.nz, 2 * self.n);
        let len = self.cache.len();
        let same = |c: &CachedFirstOrder| {
            c.z.len() == nx + u.len() && c.z[..nx] == x[..nx] && c.z[nx..] == *u
        };
        let hit = (0..LOOKUP_WINDOW.min(len))
            .map(|k| (self.hint + len - k) % len)
            .find(|&i| same(&self.cache[i]));
        if let Some(i) = hit {
            self.hint = i;
            let c = &self.cache[i];
            self.qdd.copy_from_slice(&c.qdd);
            self.minv.as_mut_slice().copy_from_slice(&c.minv);
            self.dphi.copy_from_slice(&c.dphi);
            return true;
        }
        if !self.compute_first_order(model, actuated, x, u) {
            return false;
        }
        let i = if len < self.capacity {
            // (allocates while the cache fills, in the first pass of a transcription)
            self.cache.push(CachedFirstOrder {
                z: Vec::with_capacity(nz),
                qdd: vec![0.0; n],
                minv: vec![0.0; n * n],
                dphi: vec![0.0; n * nz],
            });
            len
        } else {
            let i = self.next;
            self.next = (self.next + 1) % len;
            i
        };
        self.hint = i;
        let c = &mut self.cache[i];
        c.z.clear();
        c.z.extend_from_slice(&x[..nx]);
        c.z.extend_from_slice(u);
        c.qdd.copy_from_slice(&self.qdd);
        c.minv.copy_from_slice(self.minv.as_slice());
        c.dphi.copy_from_slice(&self.dphi);
        true
    }

    /// [`RobotDerivatives::first_order`] without the cache.
    fn compute_first_order(
        &mut self,
        model: &DynamicModel,
        actuated: &[usize],
        x: &[f64],
        u: &[f64],
    ) -> bool {
        let (n, nz) = (self.n, self.nz);
        self.tau.fill(0.0);
        for (k, &j) in actuated.iter().enumerate() {
            self.tau[j] = u[k];
        }
        let (q, qd) = x.split_at(n);
        if model
            .forward_dynamics_with_drives(
                &mut self.ws,
                q,
                qd,
                &self.tau,
                FrictionMode::Smooth,
                &mut self.qdd,
            )
            .is_err()
        {
            return false;
        }
        // M⁻¹ of M with the reflected inertias, by the forward dynamics' own factor
        self.minv.fill_with_identity();
        if self.ws.solve_with_mass_factor(&mut self.minv).is_err() {
            return false;
        }
        for g in &mut self.jg {
            g.fill(0.0);
        }
        let [gq, gqd, gqdd] = &mut self.jg;
        if model
            .rnea_adjoint_rows(&mut self.ws, q, qd, &self.qdd, &self.eye, gq, gqd, gqdd)
            .is_err()
        {
            return false;
        }
        for i in 0..n {
            self.jg[1][i * n + i] += drive_terms(model, i, qd[i]).0.v1;
        }
        for k in 0..n {
            let row = &mut self.dphi[k * nz..(k + 1) * nz];
            for c in 0..n {
                let (mut a, mut b) = (0.0, 0.0);
                for l in 0..n {
                    let m = self.minv[(k, l)];
                    a += m * self.jg[0][l * n + c];
                    b += m * self.jg[1][l * n + c];
                }
                row[c] = -a;
                row[n + c] = -b;
            }
            for (j, &a) in actuated.iter().enumerate() {
                row[2 * n + j] = self.minv[(k, a)];
            }
        }
        self.qdd.iter().all(|v| v.is_finite()) && self.dphi.iter().all(|v| v.is_finite())
    }

    /// `f = (q̇, φ)` into `xdot` and `∂f/∂(x, u)` (row-major `2n × nz`) into `jac`; NaN when
    /// the mass matrix is singular or a slice has the wrong length.
    pub(crate) fn jacobian(
        &mut self,
        model: &DynamicModel,
        actuated: &[usize],
        x: &[f64],
        u: &[f64],
        xdot: &mut [f64],
        jac: &mut [f64],
    ) {
        let (n, nz) = (self.n, self.nz);
        let sizes = x.len() == 2 * n
            && u.len() == nz - 2 * n
            && xdot.len() >= 2 * n
            && jac.len() >= 2 * n * nz;
        if !sizes || !self.first_order(model, actuated, x, u) {
            xdot.fill(f64::NAN);
            jac.fill(f64::NAN);
            return;
        }
        xdot[..n].copy_from_slice(&x[n..2 * n]);
        xdot[n..2 * n].copy_from_slice(&self.qdd);
        jac[..n * nz].fill(0.0);
        for i in 0..n {
            jac[i * nz + n + i] = 1.0;
        }
        jac[n * nz..2 * n * nz].copy_from_slice(&self.dphi);
    }

    /// `∇²(weightsᵀ f)` at `(x, u)` into `hess` (row-major `nz × nz`); NaN when the mass
    /// matrix is singular or a slice has the wrong length. The position rows of `f` (`q̇`) are linear: only the weights of the
    /// velocity rows count.
    pub(crate) fn hessian(
        &mut self,
        model: &DynamicModel,
        actuated: &[usize],
        x: &[f64],
        u: &[f64],
        weights: &[f64],
        hess: &mut [f64],
    ) {
        let (n, nz) = (self.n, self.nz);
        let sizes = x.len() == 2 * n && u.len() == nz - 2 * n && weights.len() >= 2 * n;
        if !sizes || hess.len() < nz * nz {
            hess.fill(f64::NAN);
            return;
        }
        let hess = &mut hess[..nz * nz];
        hess.fill(0.0);
        let w = &weights[n..2 * n];
        if w.iter().all(|&v| v == 0.0) {
            return;
        }
        if !self.first_order(model, actuated, x, u) {
            hess.fill(f64::NAN);
            return;
        }
        for k in 0..n {
            self.y[k] = (0..n).map(|l| self.minv[(k, l)] * w[l]).sum();
        }
        self.z[..2 * n].copy_from_slice(&x[..2 * n]);
        self.z[2 * n..3 * n].copy_from_slice(&self.qdd);
        self.z[3 * n] = 1.0; // torque_hessian's duration: q̇ and q̈ as they are
        self.hx.fill(0.0);
        if torque_hessian(
            model,
            &self.z,
            &self.y,
            &mut self.adjoint,
            None,
            &mut self.hx,
        )
        .is_err()
        {
            hess.fill(f64::NAN);
            return;
        }
        // hp = ∇²(yᵀG) P (3n × nz), P = [I_2n 0; ∂φ/∂s]
        let n3 = 3 * n;
        for r in 0..n3 {
            let hrow = &self.hx[r * n3..(r + 1) * n3];
            let out = &mut self.hp[r * nz..(r + 1) * nz];
            out.fill(0.0);
            out[..2 * n].copy_from_slice(&hrow[..2 * n]);
            for k in 0..n {
                let h = hrow[2 * n + k];
                if h != 0.0 {
                    for (o, &d) in out.iter_mut().zip(&self.dphi[k * nz..(k + 1) * nz]) {
                        *o += h * d;
                    }
                }
            }
        }
        // hess = −Pᵀ hp
        for a in 0..nz {
            let row = &mut hess[a * nz..(a + 1) * nz];
            if a < 2 * n {
                for (v, &h) in row.iter_mut().zip(&self.hp[a * nz..(a + 1) * nz]) {
                    *v = -h;
                }
            }
            for k in 0..n {
                let d = self.dphi[k * nz + a];
                if d != 0.0 {
                    let hrow = &self.hp[(2 * n + k) * nz..(2 * n + k + 1) * nz];
                    for (v, &h) in row.iter_mut().zip(hrow) {
                        *v -= d * h;
                    }
                }
            }
        }
    }
}
