//! Direct single shooting (thesis (2.3.3)), the simple baseline: the input is a linear
//! combination `u_j(t) = Σ_k a_jk φ_k(t)` of fixed basis functions, the state follows by RK4
//! from `x(0)`, and the decision variables are the coefficients `a` only. Terminal conditions
//! are rows on `x(T)`, input limits rows at check points (linear in `a`); the objective is
//! `c Σ a²` plus optional Mayer terms on `x(T)` (least squares and a user-written `φ`). Exact derivatives of `x(T)` come from num-dual: stage-wise (forward sensitivities
//! and an adjoint pass through the RK4 stages, with `f`'s derivatives at each stage point;
//! see `StageScratch`) when there are more coefficients than stage arguments, else by dual
//! passes through all integration steps.

use std::cell::RefCell;

use bahn_bspline::{BasisScratch, KnotVector};
use bahn_nlp::Problem;
use nalgebra::RealField;
use num_dual::{Dual64, HyperDual64};

use crate::duals::{ScalarPasses, hessian_by_pairs, jacobian_by_columns};
use crate::error::{OcpError, Result};
use crate::shooting::TerminalFunction;
use crate::spline::ErasedCost;

/// Four evaluation buffers (inputs, outputs, Jacobian, Hessian or weights).
type Buffers = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>);
use crate::statespace::{PointDerivatives, Rk4, StateSpace};

/// The input basis `φ_k(t)` on `[0, T]`.
///
/// ```
/// let b = bahn_ocp::InputBasis::CosineSeries { terms: 10 };
/// assert_eq!(b.len(), 10);
/// assert_eq!(b.value(0, 0.0, 2.6), 0.0); // 1 − cos 0
/// ```
#[derive(Clone, Debug, PartialEq)]
pub enum InputBasis {
    /// `φ_k(t) = 1 − cos(2π k t/T)`, `k = 1..=terms`: zero input at both ends (thesis 4.1).
    CosineSeries {
        /// Number of terms.
        terms: usize,
    },
    /// Clamped B-spline basis of `degree` with `control_points` functions over `t/T`.
    BSpline {
        /// Degree.
        degree: usize,
        /// Number of basis functions.
        control_points: usize,
        /// `u(0) = u(T) = 0` exactly (the torque continuity of thesis 4.1): the first and
        /// the last control point, which alone give the clamped spline's end values, are
        /// fixed at 0, so the basis consists of the `control_points − 2` inner functions.
        zero_at_ends: bool,
    },
}

impl InputBasis {
    /// Number of basis functions (coefficients per input).
    ///
    /// ```
    /// use bahn_ocp::InputBasis;
    /// assert_eq!(InputBasis::BSpline { degree: 3, control_points: 6, zero_at_ends: false }.len(), 6);
    /// assert_eq!(InputBasis::BSpline { degree: 3, control_points: 6, zero_at_ends: true }.len(), 4);
    /// ```
    pub fn len(&self) -> usize {
        match self {
            InputBasis::CosineSeries { terms } => *terms,
            InputBasis::BSpline {
                control_points,
                zero_at_ends,
                ..
            } => control_points.saturating_sub(if *zero_at_ends { 2 } else { 0 }),
        }
    }

    /// `true` for an empty basis.
    ///
    /// ```
    /// assert!(bahn_ocp::InputBasis::CosineSeries { terms: 0 }.is_empty());
    /// ```
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// `φ_k(t)` for a duration `T` (s). B-spline values need a valid basis (see
    /// [`SingleShootingProblem::new`]); out-of-range input gives 0.
    ///
    /// ```
    /// let b = bahn_ocp::InputBasis::CosineSeries { terms: 2 };
    /// assert!((b.value(0, 1.3, 2.6) - 2.0).abs() < 1e-15); // 1 − cos π
    /// ```
    pub fn value(&self, k: usize, t: f64, duration: f64) -> f64 {
        let mut out = vec![0.0; self.len()];
        self.values(t, duration, &mut out);
        out.get(k).copied().unwrap_or(0.0)
    }

    fn values(&self, t: f64, duration: f64, out: &mut [f64]) {
        out.fill(0.0);
        match self {
            InputBasis::CosineSeries { terms } => {
                for k in 0..*terms {
                    out[k] =
                        1.0 - (2.0 * std::f64::consts::PI * (k + 1) as f64 * t / duration).cos();
                }
            }
            InputBasis::BSpline {
                degree,
                control_points,
                zero_at_ends,
            } => {
                let Ok(kv) = KnotVector::open_uniform(*degree, *control_points) else {
                    return;
                };
                let skip = usize::from(*zero_at_ends);
                let tau = (t / duration).clamp(0.0, 1.0);
                let Ok(span) = kv.find_span(tau) else {
                    return;
                };
                let mut scratch = BasisScratch::new(*degree);
                let mut b = vec![0.0; degree + 1];
                kv.basis_derivatives(span, tau, 0, &mut scratch, &mut b);
                for r in 0..=*degree {
                    let k = span - degree + r;
                    if k >= skip && k - skip < out.len() {
                        out[k - skip] = b[r];
                    }
                }
            }
        }
    }
}

/// The single-shooting problem description.
///
/// ```
/// # use bahn_ocp::*;
/// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
/// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
/// let spec = SingleShootingSpec::new(RobotStateSpace::new(model, vec![0])?, InputBasis::CosineSeries { terms: 10 }, 2.6, 1000);
/// assert_eq!(spec.steps, 1000);
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
#[derive(Clone, Debug)]
pub struct SingleShootingSpec<M> {
    /// The model.
    pub model: M,
    /// Input basis (the same for every input).
    pub basis: InputBasis,
    /// Fixed duration `T` (s).
    pub duration: f64,
    /// RK4 steps over `[0, T]`.
    pub steps: usize,
    /// `x(0)`.
    pub initial_state: Vec<f64>,
    /// Terminal conditions `x_i(T) = value`.
    pub terminal_state: Vec<(usize, f64)>,
    /// Input limits `lower ≤ u(t_j) ≤ upper` (empty: none) at `check_points` uniform instants
    /// and at the `extra_check_points`.
    pub input_lower: Vec<f64>,
    /// Upper input limits.
    pub input_upper: Vec<f64>,
    /// Number of input check points (including both ends).
    pub check_points: usize,
    /// Further input check instants (s, in `[0, T]`) after the uniform ones, for example where
    /// [`crate::refine_admissible_single_shooting`] found the limits exceeded (default none).
    pub extra_check_points: Vec<f64>,
    /// Weight of the coefficient regularization `Σ a²` in the objective (default 1; ≥ 0).
    pub coefficient_weight: f64,
    /// Mayer terms `Σ w (x_i(T) − target)²` on the terminal state, as `(i, w, target)` with
    /// `w ≥ 0` (soft terminal conditions; empty: none).
    pub terminal_cost: Vec<(usize, f64, f64)>,
    /// A user-written Mayer term `φ(x(T), T)` (`None`: none; `T` is the fixed duration),
    /// added to the objective.
    pub terminal_function: Option<TerminalFunction>,
}

impl<M: StateSpace> SingleShootingSpec<M> {
    /// A specification without conditions or limits.
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
    /// let spec = SingleShootingSpec::new(RobotStateSpace::new(model, vec![0])?, InputBasis::CosineSeries { terms: 3 }, 1.0, 100);
    /// assert!(spec.terminal_state.is_empty());
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn new(model: M, basis: InputBasis, duration: f64, steps: usize) -> Self {
        let nx = model.num_states();
        Self {
            model,
            basis,
            duration,
            steps,
            initial_state: vec![0.0; nx],
            terminal_state: Vec::new(),
            input_lower: Vec::new(),
            input_upper: Vec::new(),
            check_points: 0,
            extra_check_points: Vec::new(),
            coefficient_weight: 1.0,
            terminal_cost: Vec::new(),
            terminal_function: None,
        }
    }
}

trait TerminalDerivatives<M> {
    fn values(&self, m: &M, a: &[f64], out: &mut [f64]);
    fn jacobian(&self, m: &M, a: &[f64], jac: &mut [f64]);
    fn hessian(&self, m: &M, a: &[f64], weights: &[f64], hess: &mut [f64]);
    /// The Jacobian and Hessian by dual passes through the whole simulation (tests: the
    /// reference of the stage-wise derivatives).
    #[cfg(test)]
    fn jacobian_reference(&self, m: &M, a: &[f64], jac: &mut [f64]);
    #[cfg(test)]
    fn hessian_reference(&self, m: &M, a: &[f64], weights: &[f64], hess: &mut [f64]);
    /// Which derivatives are stage-wise (Jacobian, Hessian).
    #[cfg(test)]
    fn stage_wise(&self) -> (bool, bool);
}

/// The weights `b_r` of the RK4 stage rates in the step.
const RK4_B: [f64; 4] = [1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0];

/// The RK4 stage `r` (0..4) of a step: the basis slot of its input (step start, middle,
/// end) and the factor of the previous stage's rate in its state (`x + c k_{r−1}`).
fn stage_layout(r: usize, h: f64) -> (usize, f64) {
    match r {
        0 => (0, 0.0),
        1 => (1, 0.5 * h),
        2 => (1, 0.5 * h),
        _ => (2, h),
    }
}

/// Stage-wise exact derivatives of `x(T)`, cheaper than dual passes through the whole
/// simulation when there are more coefficients than stage arguments:
///
/// * Jacobian: a forward pass carrying `X = ∂x/∂a` through every RK4 stage with `f`'s
///   Jacobian `J_s` at the stage point `z_s = (x + c k_{r−1}, u)`: `K_s = J_s S_s` with
///   `S_s = ∂z_s/∂a = [X + c K_{r−1}; Φ_slot]` (the basis values on the input's
///   coefficients), `X⁺ = X + h/6 (K₁ + 2K₂ + 2K₃ + K₄)` — `nx + nu` dual passes per stage
///   instead of one per coefficient.
/// * Hessian of `wᵀx(T)`: after the forward pass, an adjoint pass gives each stage's
///   output weight `λ_s = ∂(wᵀx(T))/∂k_s`, and `∇² = Σ_s S_sᵀ ∇²(λ_sᵀf)(z_s) S_s` (every
///   other operation of RK4 is linear with constant coefficients, so only `f` has
///   curvature) — `nz (nz + 1)/2` hyper-dual passes of `f` per stage instead of
///   `na (na + 1)/2` passes through the simulation.
/// * A free duration ([`Sim::held_free`], `T` the last coefficient, `h = h_T T`): the stage
///   states `x + c_r h k_{r−1}` and the update `x + h Σ b_r k_r` get `c_r h_T k_{r−1}` and
///   `h_T Σ b_r k_r` in their `T` columns, and each product of `h` with a rate, with adjoint
///   `ȳ`, adds `h_T Kᵀȳ` to the Hessian's row and column of `T`.
pub(crate) struct StageScratch<M: StateSpace> {
    nx: usize,
    nz: usize,
    na: usize,
    point: PointDerivatives<M>,
    /// Per stage `s = 4i + r`: `z_s` (`nz`), `J_s` (row-major `nx × nz`), `S_s` (row-major
    /// `nz × na`).
    z: Vec<f64>,
    jac: Vec<f64>,
    sz: Vec<f64>,
    /// The state and `∂x/∂a` (row-major `nx × na`) of the forward pass; the stage rates
    /// `k_r` and `K_r = ∂k_r/∂a` of the current step.
    x: Vec<f64>,
    xs: Vec<f64>,
    k: Vec<f64>,
    ks: Vec<f64>,
    /// With a free duration, `K_s = ∂k_s/∂a` of every stage (row-major `nx × na`; empty
    /// otherwise): the Hessian's terms of the products of the step with the rates.
    kall: Vec<f64>,
    /// Adjoints `x̄`, `k̄_r`, `z̄`; `∇²(λᵀf)(z_s)` and its product with `S_s`.
    xbar: Vec<f64>,
    kbar: Vec<f64>,
    zbar: Vec<f64>,
    hz: Vec<f64>,
    hs: Vec<f64>,
    /// The coefficients of the last forward pass (`None`: none yet): the solver asks for the
    /// Jacobian and the Hessian at the same point, the second reuses the pass.
    last: Option<Vec<f64>>,
}

impl<M: StateSpace> StageScratch<M> {
    pub(crate) fn new(m: &M, sim: &Sim) -> Self {
        let (nx, nz) = (sim.nx, sim.nx + sim.nu);
        let na = sim.coefficients();
        let stages = 4 * sim.steps;
        Self {
            nx,
            nz,
            na,
            point: {
                // the Hessian revisits every stage point of the Jacobian's forward pass
                let mut point = PointDerivatives::new(m);
                point.reserve(m, stages);
                point
            },
            z: vec![0.0; stages * nz],
            jac: vec![0.0; stages * nx * nz],
            sz: vec![0.0; stages * nz * na],
            x: vec![0.0; nx],
            xs: vec![0.0; nx * na],
            k: vec![0.0; 4 * nx],
            ks: vec![0.0; 4 * nx * na],
            kall: if sim.free_duration {
                vec![0.0; stages * nx * na]
            } else {
                Vec::new()
            },
            xbar: vec![0.0; nx],
            kbar: vec![0.0; 4 * nx],
            zbar: vec![0.0; nz],
            hz: vec![0.0; nz * nz],
            hs: vec![0.0; nz * na],
            last: None,
        }
    }

    /// The forward pass: every stage's `z_s`, `J_s`, `S_s`, and `∂x(T)/∂a` in `xs`.
    fn forward(&mut self, sim: &Sim, m: &M, a: &[f64]) {
        if self.last.as_deref() == Some(a) {
            return;
        }
        // (stays `None` if an evaluation panics half-way)
        let mut last = self.last.take().unwrap_or_default();
        self.forward_pass(sim, m, a);
        last.clear();
        last.extend_from_slice(a);
        self.last = Some(last);
    }

    fn forward_pass(&mut self, sim: &Sim, m: &M, a: &[f64]) {
        let (nx, nz, na, nb) = (self.nx, self.nz, self.na, sim.nb);
        self.xs.fill(0.0);
        if sim.held {
            self.x.copy_from_slice(&a[..nx]);
            for q in 0..nx {
                self.xs[q * na + q] = 1.0;
            }
        } else {
            self.x.copy_from_slice(&sim.x0);
        }
        // with a free duration `h = h_T T` (`h_t` = ∂h/∂T), the last coefficient: the stage
        // states `x + c_r h k_{r−1}` and the update `x + h Σ b_r k_r` get `c_r h_t k_{r−1}`
        // and `h_t Σ b_r k_r` in their `T` column
        let (h, h_t) = sim.step(a);
        let t_col = na - 1;
        for i in 0..sim.steps {
            for r in 0..4 {
                let s = 4 * i + r;
                let (slot, c) = stage_layout(r, h);
                let c_t = stage_layout(r, h_t).1;
                let slot = 2 * i + slot;
                let phi = if sim.held {
                    &[][..]
                } else {
                    &sim.phi[slot * nb..(slot + 1) * nb]
                };
                let z = &mut self.z[s * nz..(s + 1) * nz];
                let sz = &mut self.sz[s * nz * na..(s + 1) * nz * na];
                for q in 0..nx {
                    z[q] = self.x[q];
                    let row = &mut sz[q * na..(q + 1) * na];
                    row.copy_from_slice(&self.xs[q * na..(q + 1) * na]);
                    if r > 0 {
                        z[q] += c * self.k[(r - 1) * nx + q];
                        let prev = &self.ks[((r - 1) * nx + q) * na..((r - 1) * nx + q + 1) * na];
                        for (v, &p) in row.iter_mut().zip(prev) {
                            *v += c * p;
                        }
                        if h_t != 0.0 {
                            row[t_col] += c_t * self.k[(r - 1) * nx + q];
                        }
                    }
                }
                for j in 0..nz - nx {
                    let row = &mut sz[(nx + j) * na..(nx + j + 1) * na];
                    row.fill(0.0);
                    if sim.held {
                        z[nx + j] = a[nx + j];
                        row[nx + j] = 1.0;
                        continue;
                    }
                    let coef = &a[j * nb..(j + 1) * nb];
                    z[nx + j] = phi.iter().zip(coef).map(|(p, a)| p * a).sum();
                    row[j * nb..(j + 1) * nb].copy_from_slice(phi);
                }
                let jac = &mut self.jac[s * nx * nz..(s + 1) * nx * nz];
                self.point
                    .jacobian(m, z, &mut self.k[r * nx..(r + 1) * nx], jac);
                // K_r = J_s S_s
                let kr = &mut self.ks[r * nx * na..(r + 1) * nx * na];
                kr.fill(0.0);
                for q in 0..nx {
                    let out = &mut kr[q * na..(q + 1) * na];
                    for l in 0..nz {
                        let jql = jac[q * nz + l];
                        if jql != 0.0 {
                            for (o, &v) in out.iter_mut().zip(&sz[l * na..(l + 1) * na]) {
                                *o += jql * v;
                            }
                        }
                    }
                }
                if h_t != 0.0 {
                    self.kall[s * nx * na..(s + 1) * nx * na].copy_from_slice(kr);
                }
            }
            let w = [h / 6.0, h / 3.0, h / 3.0, h / 6.0];
            for q in 0..nx {
                for r in 0..4 {
                    self.x[q] += w[r] * self.k[r * nx + q];
                    let kr = &self.ks[(r * nx + q) * na..(r * nx + q + 1) * na];
                    for (v, &d) in self.xs[q * na..(q + 1) * na].iter_mut().zip(kr) {
                        *v += w[r] * d;
                    }
                    if h_t != 0.0 {
                        self.xs[q * na + t_col] += RK4_B[r] * h_t * self.k[r * nx + q];
                    }
                }
            }
        }
    }

    /// `∂x(T)/∂a` (row-major `nx × na`).
    pub(crate) fn jacobian(&mut self, sim: &Sim, m: &M, a: &[f64], jac: &mut [f64]) {
        self.forward(sim, m, a);
        jac[..self.nx * self.na].copy_from_slice(&self.xs);
    }

    /// `∇²(wᵀx(T))` (row-major `na × na`): the forward pass, then the adjoint pass with the
    /// stage Hessians.
    pub(crate) fn hessian(&mut self, sim: &Sim, m: &M, a: &[f64], w: &[f64], hess: &mut [f64]) {
        self.forward(sim, m, a);
        let (nx, nz, na) = (self.nx, self.nz, self.na);
        let (h, h_t) = sim.step(a);
        let t_col = na - 1;
        hess[..na * na].fill(0.0);
        self.xbar.copy_from_slice(w);
        let weights = RK4_B.map(|b| b * h);
        // with a free duration, the curvature of the products `h(T) k` (h linear in T): a
        // product with adjoint ȳ adds `h_t Kᵀȳ` to the row and the column of T
        let add_product = |hess: &mut [f64], kall: &[f64], s: usize, ybar: &[f64], f: f64| {
            let ks = &kall[s * nx * na..(s + 1) * nx * na];
            for e in 0..na {
                let g: f64 = f * (0..nx).map(|q| ks[q * na + e] * ybar[q]).sum::<f64>();
                hess[t_col * na + e] += g;
                hess[e * na + t_col] += g;
            }
        };
        for i in (0..sim.steps).rev() {
            for r in 0..4 {
                for q in 0..nx {
                    self.kbar[r * nx + q] = weights[r] * self.xbar[q];
                }
                if h_t != 0.0 {
                    // x⁺ = x + h Σ b_r k_r: adjoint b_r x̄⁺
                    add_product(hess, &self.kall, 4 * i + r, &self.xbar, RK4_B[r] * h_t);
                }
            }
            for r in (0..4).rev() {
                let s = 4 * i + r;
                let (_, c) = stage_layout(r, h);
                let jac = &self.jac[s * nx * nz..(s + 1) * nx * nz];
                let lam = &self.kbar[r * nx..(r + 1) * nx];
                // z̄ = J_sᵀ λ_s
                for l in 0..nz {
                    self.zbar[l] = (0..nx).map(|q| jac[q * nz + l] * lam[q]).sum();
                }
                if h_t != 0.0 && r > 0 {
                    // the stage state x + c_r h k_{r−1}: adjoint c_r z̄_x
                    let c_t = stage_layout(r, h_t).1;
                    add_product(hess, &self.kall, s - 1, &self.zbar[..nx], c_t);
                }
                let z = &self.z[s * nz..(s + 1) * nz];
                self.point.hessian(m, z, lam, &mut self.hz);
                for q in 0..nx {
                    self.xbar[q] += self.zbar[q];
                    if r > 0 {
                        self.kbar[(r - 1) * nx + q] += c * self.zbar[q];
                    }
                }
                // hess += S_sᵀ H_s S_s
                let sz = &self.sz[s * nz * na..(s + 1) * nz * na];
                for l in 0..nz {
                    let out = &mut self.hs[l * na..(l + 1) * na];
                    out.fill(0.0);
                    for p in 0..nz {
                        let hlp = self.hz[l * nz + p];
                        if hlp != 0.0 {
                            for (o, &v) in out.iter_mut().zip(&sz[p * na..(p + 1) * na]) {
                                *o += hlp * v;
                            }
                        }
                    }
                }
                for l in 0..nz {
                    let srow = &sz[l * na..(l + 1) * na];
                    let hrow = &self.hs[l * na..(l + 1) * na];
                    for (e, &sv) in srow.iter().enumerate() {
                        if sv != 0.0 {
                            let out = &mut hess[e * na..(e + 1) * na];
                            for (o, &hv) in out.iter_mut().zip(hrow) {
                                *o += sv * hv;
                            }
                        }
                    }
                }
            }
        }
    }
}

pub(crate) struct Sim {
    pub(crate) nx: usize,
    pub(crate) nu: usize,
    pub(crate) nb: usize,
    pub(crate) steps: usize,
    pub(crate) h: f64,
    pub(crate) x0: Vec<f64>,
    /// Basis values at the step starts and midpoints: `phi[(2 i + s) * nb + k]`.
    pub(crate) phi: Vec<f64>,
    /// The coefficients are `(x(0), u)` with `u` held over all steps (a multiple-shooting
    /// interval; `x0`, `nb` and `phi` unused) instead of basis coefficients from the fixed
    /// `x0`.
    pub(crate) held: bool,
    /// A held simulation whose duration is free: the last coefficient is `T`, the step is
    /// `h · T` (`h` then the step per second of duration), so that the coefficients are
    /// `(x(0), u, T)` — a multiple-shooting interval with a free duration.
    pub(crate) free_duration: bool,
}

impl Sim {
    /// The simulation of a multiple-shooting interval: `steps` RK4 steps of `h` from
    /// `x(0)` with the input held, both given as the coefficients `(x(0), u)`.
    pub(crate) fn held(nx: usize, nu: usize, steps: usize, h: f64) -> Self {
        Sim {
            nx,
            nu,
            nb: 0,
            steps,
            h,
            x0: Vec::new(),
            phi: Vec::new(),
            held: true,
            free_duration: false,
        }
    }

    /// [`Sim::held`] with a free duration: `steps` RK4 steps of `h_per_t · T` with the
    /// coefficients `(x(0), u, T)`.
    pub(crate) fn held_free(nx: usize, nu: usize, steps: usize, h_per_t: f64) -> Self {
        Sim {
            free_duration: true,
            ..Self::held(nx, nu, steps, h_per_t)
        }
    }

    /// The step length at the coefficients `a`, and its derivative by `T` (0 when fixed).
    fn step(&self, a: &[f64]) -> (f64, f64) {
        if self.free_duration {
            (self.h * a[a.len() - 1], self.h)
        } else {
            (self.h, 0.0)
        }
    }

    /// Number of coefficients.
    fn coefficients(&self) -> usize {
        if self.held {
            self.nx + self.nu + usize::from(self.free_duration)
        } else {
            self.nu * self.nb
        }
    }
}

struct SimCtx<M: StateSpace, S: RealField + Copy> {
    rk: Rk4<M, S>,
    u: [Vec<S>; 3],
}

fn simulate<M: StateSpace, S: RealField + Copy>(sim: &Sim, m: &M, c: &mut SimCtx<M, S>, a: &[S]) {
    let (nu, nb) = (sim.nu, sim.nb);
    for i in 0..sim.nx {
        c.rk.x[i] = nalgebra::convert(sim.x0[i]);
    }
    let h: S = nalgebra::convert(sim.h);
    let input = |slot: usize, out: &mut [S]| {
        for j in 0..nu {
            let mut v = S::zero();
            for k in 0..nb {
                let phi = sim.phi[slot * nb + k];
                if phi != 0.0 {
                    v += a[j * nb + k] * nalgebra::convert::<f64, S>(phi);
                }
            }
            out[j] = v;
        }
    };
    for i in 0..sim.steps {
        let [u0, um, u1] = &mut c.u;
        input(2 * i, u0);
        input(2 * i + 1, um);
        input(2 * i + 2, u1);
        c.rk.step_varying(m, u0, um, u1, h);
    }
}

struct Terminal<M: StateSpace, const NA: usize> {
    sim: Sim,
    f: RefCell<SimCtx<M, f64>>,
    d1: ScalarPasses<SimCtx<M, Dual64>, Dual64, NA>,
    d2: ScalarPasses<SimCtx<M, HyperDual64>, HyperDual64, NA>,
    /// Stage-wise derivatives ([`StageScratch`]), and whether the Jacobian and the Hessian
    /// use them: where they need fewer dual passes of `f` (Jacobian: more coefficients than
    /// stage arguments `nz`; Hessian: `na (na + 1)/2 > nz (nz + 1)/2 + nz`, the stage
    /// Hessians plus the forward pass).
    stages: Option<RefCell<StageScratch<M>>>,
    stage_jacobian: bool,
    stage_hessian: bool,
}

fn ctx<M: StateSpace, S: RealField + Copy>(m: &M) -> SimCtx<M, S> {
    let nu = m.num_inputs();
    SimCtx {
        rk: Rk4::new(m),
        u: [
            vec![S::zero(); nu],
            vec![S::zero(); nu],
            vec![S::zero(); nu],
        ],
    }
}

impl<M: StateSpace, const NA: usize> TerminalDerivatives<M> for Terminal<M, NA> {
    fn values(&self, m: &M, a: &[f64], out: &mut [f64]) {
        let mut c = self.f.borrow_mut();
        simulate(&self.sim, m, &mut c, a);
        out.copy_from_slice(&c.rk.x);
    }
    /// Stage-wise ([`StageScratch`]) or `NA` passes of `Dual64` through the simulation.
    fn jacobian(&self, m: &M, a: &[f64], jac: &mut [f64]) {
        if let (true, Some(st)) = (self.stage_jacobian, &self.stages) {
            st.borrow_mut().jacobian(&self.sim, m, a, jac);
            return;
        }
        self.jacobian_by_passes(m, a, jac);
    }
    /// Stage-wise ([`StageScratch`]) or `NA (NA + 1) / 2` passes of the scalar hyper-dual
    /// number through the simulation.
    fn hessian(&self, m: &M, a: &[f64], weights: &[f64], hess: &mut [f64]) {
        if let (true, Some(st)) = (self.stage_hessian, &self.stages) {
            st.borrow_mut().hessian(&self.sim, m, a, weights, hess);
            return;
        }
        self.hessian_by_passes(m, a, weights, hess);
    }
    #[cfg(test)]
    fn jacobian_reference(&self, m: &M, a: &[f64], jac: &mut [f64]) {
        self.jacobian_by_passes(m, a, jac);
    }
    #[cfg(test)]
    fn hessian_reference(&self, m: &M, a: &[f64], weights: &[f64], hess: &mut [f64]) {
        self.hessian_by_passes(m, a, weights, hess);
    }
    #[cfg(test)]
    fn stage_wise(&self) -> (bool, bool) {
        (self.stage_jacobian, self.stage_hessian)
    }
}

impl<M: StateSpace, const NA: usize> Terminal<M, NA> {
    /// `NA` passes of `Dual64` through the simulation.
    fn jacobian_by_passes(&self, m: &M, a: &[f64], jac: &mut [f64]) {
        let mut guard = self.d1.borrow_mut();
        let (c, ad, out) = &mut *guard;
        for (d, &x) in ad.iter_mut().zip(a) {
            *d = Dual64::from(x);
        }
        jacobian_by_columns(ad, out, jac, |x, o| {
            simulate(&self.sim, m, c, x);
            o.copy_from_slice(&c.rk.x);
        });
    }
    /// `NA (NA + 1) / 2` passes of the scalar hyper-dual number through the simulation.
    fn hessian_by_passes(&self, m: &M, a: &[f64], weights: &[f64], hess: &mut [f64]) {
        let mut guard = self.d2.borrow_mut();
        let (c, ad, out) = &mut *guard;
        for (d, &x) in ad.iter_mut().zip(a) {
            *d = HyperDual64::from(x);
        }
        hessian_by_pairs(ad, out, weights, hess, |x, o| {
            simulate(&self.sim, m, c, x);
            o.copy_from_slice(&c.rk.x);
        });
    }
}

/// Whether the Jacobian and the Hessian are stage-wise ([`StageScratch`]): the Hessian when a
/// stage Hessian of `f` needs fewer hyper-dual pairs (`pairs`, under the model's structure
/// claims) than the `na (na + 1)/2` passes through the simulation — its forward pass then
/// comes from the stage-wise Jacobian at the same point, so that one is stage-wise too —,
/// else the Jacobian alone when there are more coefficients than the `cols` Jacobian passes
/// of `f` at a stage point.
fn stage_choice(na: usize, cols: usize, pairs: usize) -> (bool, bool) {
    let hessian = pairs < na * (na + 1) / 2;
    (hessian || na > cols, hessian)
}

/// The Mayer part of a single-shooting objective on the terminal state `x = x(T)`:
/// `Σ w (x_i − target)² + φ(x, T)` with the fixed duration `T`; value, gradient and Hessian
/// over `x` (`φ`'s from `|y|` dual and `|y|(|y|+1)/2` hyper-dual passes).
struct TerminalObjective {
    terms: Vec<(usize, f64, f64)>,
    function: Option<std::sync::Arc<dyn ErasedCost>>,
    duration: f64,
    /// `y = (x, T)`, `∇φ(y)`, `∇²φ(y)` (row-major `|y| × |y|`).
    scratch: RefCell<(Vec<f64>, Vec<f64>, Vec<f64>)>,
}

impl TerminalObjective {
    fn new(
        spec_terms: &[(usize, f64, f64)],
        f: Option<&TerminalFunction>,
        nx: usize,
        t: f64,
    ) -> Self {
        let ny = nx + 1;
        Self {
            terms: spec_terms.to_vec(),
            function: f.map(|f| f.erased().clone()),
            duration: t,
            scratch: RefCell::new((vec![0.0; ny], vec![0.0; ny], vec![0.0; ny * ny])),
        }
    }

    fn is_empty(&self) -> bool {
        self.terms.is_empty() && self.function.is_none()
    }

    fn gather(&self, x: &[f64], y: &mut [f64]) {
        y[..x.len()].copy_from_slice(x);
        y[x.len()] = self.duration;
    }

    fn value(&self, x: &[f64]) -> f64 {
        let ls: f64 = self
            .terms
            .iter()
            .map(|&(i, w, target)| w * (x[i] - target).powi(2))
            .sum();
        ls + self.function.as_ref().map_or(0.0, |f| {
            let y = &mut self.scratch.borrow_mut().0;
            self.gather(x, y);
            f.value(y)
        })
    }

    /// `d = ∂/∂x` (overwritten).
    fn gradient(&self, x: &[f64], d: &mut [f64]) {
        d.fill(0.0);
        for &(i, w, target) in &self.terms {
            d[i] += 2.0 * w * (x[i] - target);
        }
        if let Some(f) = &self.function {
            let mut guard = self.scratch.borrow_mut();
            let (y, g, _) = &mut *guard;
            self.gather(x, y);
            f.gradient(y, g);
            for (d, g) in d.iter_mut().zip(g.iter()) {
                *d += g;
            }
        }
    }

    /// `∂²/∂x²` (row-major `nx × nx`, overwritten).
    fn hessian(&self, x: &[f64], hxx: &mut [f64]) {
        let nx = x.len();
        hxx.fill(0.0);
        for &(i, w, _) in &self.terms {
            hxx[i * nx + i] += 2.0 * w;
        }
        if let Some(f) = &self.function {
            let mut guard = self.scratch.borrow_mut();
            let (y, _, hy) = &mut *guard;
            self.gather(x, y);
            f.hessian(y, hy);
            for a in 0..nx {
                for b in 0..nx {
                    hxx[a * nx + b] += hy[a * (nx + 1) + b];
                }
            }
        }
    }
}

/// Buffers of the Mayer terms' derivatives: `x(T)`, `∂x(T)/∂a` (row-major `nx × na`), the
/// Mayer gradient `d` and Hessian `H` over `x(T)`, and `H ∂x(T)/∂a`.
type MayerBuffers = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>);

/// A single-shooting problem; implements [`bahn_nlp::Problem`]. Variables: the coefficients
/// `a_jk` (input major). Rows: terminal conditions, then the input limits at the check points
/// (check point major, input fastest). Objective `c Σ a² + Σ w (x_i(T) − target)² +
/// φ(x(T), T)` ([`SingleShootingSpec::coefficient_weight`], `terminal_cost`,
/// `terminal_function`); the Mayer terms' gradient is `∂x(T)/∂aᵀ ∇φ`, their Hessian
/// `∂x(T)/∂aᵀ ∇²φ ∂x(T)/∂a` plus `x(T)`'s curvature weighted by `∇φ` (added to the rows'
/// multipliers).
///
/// ```
/// # use bahn_ocp::*;
/// use nalgebra::RealField;
/// // Double integrator, u = a₁ (1 − cos 2πt): x(1) = (a₁/2, a₁); reach position 1.
/// struct DoubleIntegrator;
/// impl StateSpace for DoubleIntegrator {
///     type Scratch<S: RealField + Copy> = ();
///     fn num_states(&self) -> usize { 2 }
///     fn num_inputs(&self) -> usize { 1 }
///     fn scratch<S: RealField + Copy>(&self) {}
///     fn rhs<S: RealField + Copy>(&self, _: &mut (), x: &[S], u: &[S], xd: &mut [S]) { xd[0] = x[1]; xd[1] = u[0]; }
/// }
/// let mut spec = SingleShootingSpec::new(DoubleIntegrator, InputBasis::CosineSeries { terms: 1 }, 1.0, 200);
/// spec.terminal_state = vec![(0, 1.0)];
/// let p = SingleShootingProblem::new(spec)?;
/// let r = bahn_nlp::Solver::new(&p, Default::default())?.solve(&p);
/// assert!((r.w[0] - 2.0).abs() < 1e-6);
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
pub struct SingleShootingProblem<M: StateSpace + 'static> {
    spec: SingleShootingSpec<M>,
    na: usize,
    eval: Box<dyn TerminalDerivatives<M>>,
    /// Basis values at the input check points, `check[j * nb + k]`.
    check: Vec<f64>,
    scratch: RefCell<Buffers>,
    mayer: TerminalObjective,
    mayer_scratch: RefCell<MayerBuffers>,
    x0: Vec<f64>,
}

impl<M: StateSpace + 'static> std::fmt::Debug for SingleShootingProblem<M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SingleShootingProblem")
            .field("coefficients", &self.na)
            .finish()
    }
}

impl<M: StateSpace + 'static> SingleShootingProblem<M> {
    /// Checks the specification and precomputes the basis values.
    ///
    /// # Errors
    /// Bad sizes or settings.
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
    /// let spec = SingleShootingSpec::new(RobotStateSpace::new(model, vec![0])?, InputBasis::CosineSeries { terms: 3 }, 1.0, 0);
    /// assert!(SingleShootingProblem::new(spec).is_err());
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn new(spec: SingleShootingSpec<M>) -> Result<Self> {
        let (nx, nu) = (spec.model.num_states(), spec.model.num_inputs());
        // the derivatives skip what the model claims not to depend on: check the claims
        crate::statespace::check_structure(&spec.model)?;
        let nb = spec.basis.len();
        if spec.steps == 0 {
            return Err(OcpError::InvalidSetting {
                name: "steps",
                value: 0.0,
                reason: "must be ≥ 1",
            });
        }
        if !(spec.duration > 0.0 && spec.duration.is_finite()) {
            return Err(OcpError::InvalidSetting {
                name: "duration",
                value: spec.duration,
                reason: "must be finite and > 0",
            });
        }
        if let InputBasis::BSpline {
            degree,
            control_points,
            zero_at_ends,
        } = spec.basis
        {
            KnotVector::open_uniform(degree, control_points)?;
            if zero_at_ends && control_points < 3 {
                return Err(OcpError::InvalidSetting {
                    name: "control_points (with zero_at_ends)",
                    value: control_points as f64,
                    reason: "must be ≥ 3: the two end control points are fixed at 0",
                });
            }
        }
        if spec.initial_state.len() != nx {
            return Err(OcpError::DimensionMismatch {
                what: "initial_state",
                expected: nx,
                got: spec.initial_state.len(),
            });
        }
        for (k, &(i, v)) in spec.terminal_state.iter().enumerate() {
            if i >= nx || !v.is_finite() {
                return Err(OcpError::InvalidValue {
                    what: "terminal_state (index, value)",
                    index: k,
                    value: v,
                });
            }
        }
        crate::shooting::check_terminal_terms(
            &spec.terminal_cost,
            spec.terminal_function.is_some(),
            nx,
        )?;
        if !(spec.coefficient_weight >= 0.0 && spec.coefficient_weight.is_finite()) {
            return Err(OcpError::InvalidSetting {
                name: "coefficient_weight",
                value: spec.coefficient_weight,
                reason: "must be finite and ≥ 0",
            });
        }
        let limited = !spec.input_lower.is_empty() || !spec.input_upper.is_empty();
        if limited
            && (spec.input_lower.len() != nu
                || spec.input_upper.len() != nu
                || spec.check_points < 2)
        {
            return Err(OcpError::InvalidSetting {
                name: "input limits",
                value: spec.check_points as f64,
                reason: "need lower and upper per input and at least 2 check points",
            });
        }
        if let Some((k, &t)) = spec
            .extra_check_points
            .iter()
            .enumerate()
            .find(|&(_, &t)| !(0.0..=spec.duration).contains(&t))
        {
            return Err(OcpError::InvalidValue {
                what: "extra_check_points (s, in [0, T])",
                index: k,
                value: t,
            });
        }
        let na = nu * nb;
        let h = spec.duration / spec.steps as f64;
        let mut phi = vec![0.0; (2 * spec.steps + 1) * nb];
        for s in 0..=2 * spec.steps {
            spec.basis.values(
                0.5 * s as f64 * h,
                spec.duration,
                &mut phi[s * nb..(s + 1) * nb],
            );
        }
        let mut check = Vec::new();
        if limited {
            let uniform = (0..spec.check_points)
                .map(|j| spec.duration * j as f64 / (spec.check_points - 1) as f64);
            let times: Vec<f64> = uniform
                .chain(spec.extra_check_points.iter().copied())
                .collect();
            check = vec![0.0; times.len() * nb];
            for (j, &t) in times.iter().enumerate() {
                spec.basis
                    .values(t, spec.duration, &mut check[j * nb..(j + 1) * nb]);
            }
        }
        let sim = Sim {
            nx,
            nu,
            nb,
            steps: spec.steps,
            h,
            x0: spec.initial_state.clone(),
            phi,
            held: false,
            free_duration: false,
        };
        let m = &spec.model;
        let nx = m.num_states();
        let (cols, pairs) = crate::statespace::point_passes(m);
        let (stage_jacobian, stage_hessian) = stage_choice(na, cols, pairs);
        macro_rules! arms {
            ($($k:literal)*) => {
                match na {
                    $($k => Box::new(Terminal::<M, $k> {
                        stages: (stage_jacobian || stage_hessian).then(|| RefCell::new(StageScratch::new(m, &sim))),
                        stage_jacobian,
                        stage_hessian,
                        sim,
                        f: RefCell::new(ctx(m)),
                        d1: RefCell::new((ctx(m), [Dual64::from(0.0); $k], vec![Dual64::from(0.0); nx])),
                        d2: RefCell::new((ctx(m), [HyperDual64::from(0.0); $k], vec![HyperDual64::from(0.0); nx])),
                    }) as Box<dyn TerminalDerivatives<M>>,)*
                    _ => return Err(OcpError::InvalidSetting { name: "coefficients", value: na as f64, reason: "supported 1..=24" }),
                }
            };
        }
        let eval = arms!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24);
        Ok(Self {
            na,
            eval,
            check,
            scratch: RefCell::new((
                vec![0.0; nx],
                vec![0.0; nx * na],
                vec![0.0; na * na],
                vec![0.0; nx],
            )),
            mayer: TerminalObjective::new(
                &spec.terminal_cost,
                spec.terminal_function.as_ref(),
                nx,
                spec.duration,
            ),
            mayer_scratch: RefCell::new((
                vec![0.0; nx],
                vec![0.0; nx * na],
                vec![0.0; nx],
                vec![0.0; nx * nx],
                vec![0.0; nx * na],
            )),
            x0: vec![0.0; na],
            spec,
        })
    }

    /// The specification.
    ///
    /// ```
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
    /// let p = bahn_ocp::furuta::boundary_value_problem(model)?;
    /// assert_eq!(p.spec().steps, 1000);
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn spec(&self) -> &SingleShootingSpec<M> {
        &self.spec
    }

    /// The input `u(t)` of the coefficients `a` at `t ∈ [0, T]` (s).
    ///
    /// # Errors
    /// `a` or `u` of the wrong length; `t` outside `[0, T]` (beyond
    /// [`crate::SAMPLE_TIME_TOLERANCE`]) or not finite ([`OcpError::TimeOutOfRange`]).
    ///
    /// ```
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
    /// let p = bahn_ocp::furuta::boundary_value_problem(model)?;
    /// let mut a = [0.0; 10];
    /// a[1] = 0.1; // 0.1 (1 − cos 4πt/T)
    /// let mut u = [0.0];
    /// p.input(&a, 0.65, &mut u)?; // a quarter of T = 2.6 s
    /// assert!((u[0] - 0.2).abs() < 1e-12);
    /// assert!(p.input(&a, 3.0, &mut u).is_err());
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn input(&self, a: &[f64], t: f64, u: &mut [f64]) -> Result<()> {
        let (nu, nb) = (self.spec.model.num_inputs(), self.spec.basis.len());
        for (what, got, expected) in [("coefficients", a.len(), self.na), ("u", u.len(), nu)] {
            if got != expected {
                return Err(OcpError::DimensionMismatch {
                    what,
                    expected,
                    got,
                });
            }
        }
        let t = crate::trajectory::sample_time(t, self.spec.duration)?;
        let mut phi = vec![0.0; nb];
        self.input_with(a, t, &mut phi, u);
        Ok(())
    }

    /// [`SingleShootingProblem::input`] without checks, the basis values into `phi`.
    pub(crate) fn input_with(&self, a: &[f64], t: f64, phi: &mut [f64], u: &mut [f64]) {
        let nb = phi.len();
        self.spec.basis.values(t, self.spec.duration, phi);
        for (j, uj) in u.iter_mut().enumerate() {
            *uj = (0..nb).map(|k| a[j * nb + k] * phi[k]).sum();
        }
    }

    /// The state `x(t)` of the coefficients `a` at `t ∈ [0, T]` (s): the transcription's RK4
    /// steps from `x(0)` (with the input at each step's start, middle and end), the last one
    /// shortened to end at `t`; at the step ends it is the simulation the problem optimizes
    /// (at `T` bitwise equal to [`SingleShootingProblem::terminal_state`]).
    ///
    /// # Errors
    /// `a` or `x` of the wrong length; `t` outside `[0, T]` (beyond
    /// [`crate::SAMPLE_TIME_TOLERANCE`]) or not finite ([`OcpError::TimeOutOfRange`]).
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// use nalgebra::RealField;
    /// struct DoubleIntegrator;
    /// impl StateSpace for DoubleIntegrator {
    ///     type Scratch<S: RealField + Copy> = ();
    ///     fn num_states(&self) -> usize { 2 }
    ///     fn num_inputs(&self) -> usize { 1 }
    ///     fn scratch<S: RealField + Copy>(&self) {}
    ///     fn rhs<S: RealField + Copy>(&self, _: &mut (), x: &[S], u: &[S], xd: &mut [S]) { xd[0] = x[1]; xd[1] = u[0]; }
    /// }
    /// let spec = SingleShootingSpec::new(DoubleIntegrator, InputBasis::CosineSeries { terms: 1 }, 1.0, 100);
    /// let p = SingleShootingProblem::new(spec)?;
    /// let mut x = [0.0; 2];
    /// p.state(&[1.0], 0.5, &mut x)?; // u = 1 − cos 2πt: v(t) = t − sin(2πt)/(2π)
    /// assert!((x[1] - 0.5).abs() < 1e-9);
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn state(&self, a: &[f64], t: f64, x: &mut [f64]) -> Result<()> {
        let m = &self.spec.model;
        let (nx, nu, nb) = (m.num_states(), m.num_inputs(), self.spec.basis.len());
        let mut us = [vec![0.0; nu], vec![0.0; nu], vec![0.0; nu]];
        self.input(a, t, &mut us[0])?; // checks a and t
        let t = crate::trajectory::sample_time(t, self.spec.duration)?;
        if x.len() != nx {
            return Err(OcpError::DimensionMismatch {
                what: "x",
                expected: nx,
                got: x.len(),
            });
        }
        let mut phi = vec![0.0; nb];
        let mut rk = Rk4::<M, f64>::new(m);
        rk.x.copy_from_slice(&self.spec.initial_state);
        let h = self.spec.duration / self.spec.steps as f64;
        let mut t0 = 0.0;
        for i in 0..self.spec.steps {
            let end = (i + 1) as f64 * h;
            // a full step of the problem's own (also the last one at t = T, where N h may
            // round above T), else the shortened last one
            let full = end <= t || (i + 1 == self.spec.steps && t >= self.spec.duration);
            let step = if full { h } else { t - t0 };
            if step <= 0.0 {
                break;
            }
            // a full step's input instants are the problem's, multiples of h/2
            let s0 = i as f64 * h;
            let (sm, s1) = if full {
                ((i as f64 + 0.5) * h, end)
            } else {
                (s0 + 0.5 * step, t)
            };
            rk.step_sampled(m, step, [s0, sm, s1], &mut us, |t, u| {
                self.input_with(a, t, &mut phi, u)
            });
            t0 = end;
        }
        x.copy_from_slice(&rk.x);
        Ok(())
    }

    /// `x(T)` for the coefficients `a`.
    ///
    /// # Errors
    /// `a` not of the problem's length (`bahn_nlp::Problem::num_variables`,
    /// [`OcpError::DimensionMismatch`]).
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
    /// let spec = SingleShootingSpec::new(RobotStateSpace::new(model, vec![0])?, InputBasis::CosineSeries { terms: 3 }, 1.0, 100);
    /// let p = SingleShootingProblem::new(spec)?;
    /// assert_eq!(p.terminal_state(&[0.0; 3])?, vec![0.0; 4]); // at rest, hanging or not: stays
    /// assert!(matches!(p.terminal_state(&[0.0; 2]), Err(OcpError::DimensionMismatch { expected: 3, got: 2, .. })));
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn terminal_state(&self, a: &[f64]) -> Result<Vec<f64>> {
        if a.len() != self.na {
            return Err(OcpError::DimensionMismatch {
                what: "coefficients",
                expected: self.na,
                got: a.len(),
            });
        }
        let mut out = vec![0.0; self.spec.model.num_states()];
        self.eval.values(&self.spec.model, a, &mut out);
        Ok(out)
    }

    /// Sets the initial coefficients (e.g. a warm start from another solution).
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
    /// let spec = SingleShootingSpec::new(RobotStateSpace::new(model, vec![0])?, InputBasis::CosineSeries { terms: 3 }, 1.0, 100);
    /// let mut p = SingleShootingProblem::new(spec)?;
    /// assert!(p.set_initial_point(&[0.0; 2]).is_err());
    /// assert!(p.set_initial_point(&[0.0, f64::NAN, 0.0]).is_err());
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn set_initial_point(&mut self, a: &[f64]) -> Result<()> {
        if a.len() != self.na {
            return Err(OcpError::DimensionMismatch {
                what: "coefficients",
                expected: self.na,
                got: a.len(),
            });
        }
        // (as the other transcriptions' starts: a NaN start is no start)
        if let Some(i) = a.iter().position(|v| !v.is_finite()) {
            return Err(OcpError::InvalidValue {
                what: "coefficients",
                index: i,
                value: a[i],
            });
        }
        self.x0.copy_from_slice(a);
        Ok(())
    }
}

impl<M: StateSpace + 'static> Problem for SingleShootingProblem<M> {
    fn num_variables(&self) -> usize {
        self.na
    }
    fn num_constraints(&self) -> usize {
        let nu = self.spec.model.num_inputs();
        self.spec.terminal_state.len() + self.check.len() / self.spec.basis.len().max(1) * nu
    }
    fn bounds(&self, wl: &mut [f64], wu: &mut [f64], gl: &mut [f64], gu: &mut [f64]) {
        wl.fill(f64::NEG_INFINITY);
        wu.fill(f64::INFINITY);
        let nt = self.spec.terminal_state.len();
        for (r, &(_, v)) in self.spec.terminal_state.iter().enumerate() {
            gl[r] = v;
            gu[r] = v;
        }
        let nu = self.spec.model.num_inputs();
        for r in nt..gl.len() {
            let j = (r - nt) % nu;
            gl[r] = self.spec.input_lower[j];
            gu[r] = self.spec.input_upper[j];
        }
    }
    fn initial_point(&self, w: &mut [f64]) {
        w.copy_from_slice(&self.x0);
    }
    fn objective(&self, w: &[f64], _p: &[f64]) -> f64 {
        let c = self.spec.coefficient_weight * w.iter().map(|a| a * a).sum::<f64>();
        if self.mayer.is_empty() {
            return c;
        }
        let x = &mut self.mayer_scratch.borrow_mut().0;
        self.eval.values(&self.spec.model, w, x);
        c + self.mayer.value(x)
    }
    fn gradient(&self, w: &[f64], _p: &[f64], g: &mut [f64]) {
        for (g, a) in g.iter_mut().zip(w) {
            *g = 2.0 * self.spec.coefficient_weight * a;
        }
        if self.mayer.is_empty() {
            return;
        }
        let mut guard = self.mayer_scratch.borrow_mut();
        let (x, jac, d, _, _) = &mut *guard;
        let m = &self.spec.model;
        self.eval.values(m, w, x);
        self.eval.jacobian(m, w, jac);
        self.mayer.gradient(x, d);
        let na = self.na;
        for (q, &dq) in d.iter().enumerate() {
            if dq != 0.0 {
                for (g, &j) in g.iter_mut().zip(&jac[q * na..(q + 1) * na]) {
                    *g += dq * j;
                }
            }
        }
    }
    fn constraints(&self, w: &[f64], _p: &[f64], g: &mut [f64]) {
        let mut s = self.scratch.borrow_mut();
        self.eval.values(&self.spec.model, w, &mut s.0);
        let nt = self.spec.terminal_state.len();
        for (r, &(i, _)) in self.spec.terminal_state.iter().enumerate() {
            g[r] = s.0[i];
        }
        let (nu, nb) = (self.spec.model.num_inputs(), self.spec.basis.len());
        for j in 0..self.check.len() / nb.max(1) {
            for u in 0..nu {
                g[nt + j * nu + u] = (0..nb)
                    .map(|k| w[u * nb + k] * self.check[j * nb + k])
                    .sum();
            }
        }
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        let (nu, nb) = (self.spec.model.num_inputs(), self.spec.basis.len());
        let nt = self.spec.terminal_state.len();
        let mut s: Vec<(usize, usize)> = (0..nt)
            .flat_map(|r| (0..self.na).map(move |c| (r, c)))
            .collect();
        for j in 0..self.check.len() / nb.max(1) {
            for u in 0..nu {
                for k in 0..nb {
                    s.push((nt + j * nu + u, u * nb + k));
                }
            }
        }
        s
    }
    fn jacobian_values(&self, w: &[f64], _p: &[f64], v: &mut [f64]) {
        let mut s = self.scratch.borrow_mut();
        self.eval.jacobian(&self.spec.model, w, &mut s.1);
        let na = self.na;
        let mut pos = 0;
        for &(i, _) in &self.spec.terminal_state {
            v[pos..pos + na].copy_from_slice(&s.1[i * na..(i + 1) * na]);
            pos += na;
        }
        let (nu, nb) = (self.spec.model.num_inputs(), self.spec.basis.len());
        for j in 0..self.check.len() / nb.max(1) {
            for _ in 0..nu {
                v[pos..pos + nb].copy_from_slice(&self.check[j * nb..(j + 1) * nb]);
                pos += nb;
            }
        }
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        (0..self.na)
            .flat_map(|r| (0..=r).map(move |c| (r, c)))
            .collect()
    }
    fn hessian_values(&self, w: &[f64], _p: &[f64], sigma: f64, lambda: &[f64], v: &mut [f64]) {
        let mut guard = self.scratch.borrow_mut();
        let s = &mut *guard;
        s.3.fill(0.0);
        for (r, &(i, _)) in self.spec.terminal_state.iter().enumerate() {
            s.3[i] += lambda[r];
        }
        let na = self.na;
        let m = &self.spec.model;
        let mayer = !self.mayer.is_empty() && sigma != 0.0;
        let mut mguard = self.mayer_scratch.borrow_mut();
        let (x, jac, d, hxx, hj) = &mut *mguard;
        if mayer {
            // σ ∇φ joins the rows' weights on x(T); σ Jᵀ ∇²φ J is added below
            self.eval.values(m, w, x);
            self.mayer.gradient(x, d);
            for (s3, &dq) in s.3.iter_mut().zip(d.iter()) {
                *s3 += sigma * dq;
            }
        }
        self.eval.hessian(m, w, &s.3, &mut s.2);
        if mayer {
            let nx = x.len();
            self.eval.jacobian(m, w, jac);
            self.mayer.hessian(x, hxx);
            hj.fill(0.0);
            for p in 0..nx {
                for q in 0..nx {
                    let hpq = hxx[p * nx + q];
                    if hpq != 0.0 {
                        for (o, &j) in hj[p * na..(p + 1) * na]
                            .iter_mut()
                            .zip(&jac[q * na..(q + 1) * na])
                        {
                            *o += hpq * j;
                        }
                    }
                }
            }
            for p in 0..nx {
                let (jp, hp) = (&jac[p * na..(p + 1) * na], &hj[p * na..(p + 1) * na]);
                for r in 0..na {
                    if jp[r] != 0.0 {
                        for c in 0..=r {
                            s.2[r * na + c] += sigma * jp[r] * hp[c];
                        }
                    }
                }
            }
        }
        let cw = 2.0 * sigma * self.spec.coefficient_weight;
        let mut k = 0;
        for r in 0..na {
            for c in 0..=r {
                v[k] = s.2[r * na + c] + if r == c { cw } else { 0.0 };
                k += 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::statespace::test_models::{Wobbly, assert_matches, uniform};

    fn check<M: StateSpace + 'static>(spec: SingleShootingSpec<M>, scale_a: f64, seed: &mut u64) {
        let mut rnd = || uniform(seed);
        let nx = spec.model.num_states();
        let p = SingleShootingProblem::new(spec).unwrap();
        let (na, m) = (p.na, &p.spec.model);
        assert_eq!(p.eval.stage_wise(), (true, true));
        for _ in 0..3 {
            let a: Vec<f64> = (0..na).map(|_| scale_a * rnd()).collect();
            let w: Vec<f64> = (0..nx).map(|_| rnd()).collect();
            let (mut jac, mut jac_ref) = (vec![0.0; nx * na], vec![0.0; nx * na]);
            p.eval.jacobian(m, &a, &mut jac);
            p.eval.jacobian_reference(m, &a, &mut jac_ref);
            assert_matches("Jacobian", &jac, &jac_ref, na, 1e-12, 1e-300);
            let (mut hess, mut hess_ref) = (vec![0.0; na * na], vec![0.0; na * na]);
            p.eval.hessian(m, &a, &w, &mut hess);
            p.eval.hessian_reference(m, &a, &w, &mut hess_ref);
            assert_matches("Hessian", &hess, &hess_ref, na, 1e-11, 1e-300);
        }
    }

    /// The stage-wise Jacobian and Hessian of `x(T)` (forward sensitivities through the RK4
    /// stages, adjoint weights and stage Hessians) equal the dual passes through the whole
    /// simulation, on a nonlinear toy model with a cosine basis and on the Furuta pendulum
    /// with the B-spline basis (both chosen stage-wise: more coefficients than stage
    /// arguments).
    #[test]
    fn stage_wise_derivatives_equal_the_dual_passes() {
        let mut seed = 11_u64;
        let spec = SingleShootingSpec::new(Wobbly, InputBasis::CosineSeries { terms: 5 }, 1.7, 60);
        check(spec, 0.5, &mut seed);
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
        let model =
            bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip").unwrap();
        let furuta = crate::furuta::system(model).unwrap();
        let basis = InputBasis::BSpline {
            degree: 3,
            control_points: 12,
            zero_at_ends: true,
        };
        let mut spec = SingleShootingSpec::new(furuta, basis, 2.6, 200);
        spec.initial_state = vec![0.0, std::f64::consts::PI, 0.0, 0.0];
        check(spec, 0.3, &mut seed);
    }

    #[test]
    fn stage_wise_only_where_it_needs_fewer_passes() {
        // Furuta with its structure claims: 4 Jacobian columns, 7 Hessian pairs per stage
        assert_eq!(stage_choice(10, 4, 7), (true, true)); // the BVP's cosine series
        assert_eq!(stage_choice(4, 4, 7), (true, true)); // the 6-point B-spline: 7 < 10
        // without claims: 5 columns, 15 pairs
        assert_eq!(stage_choice(4, 5, 15), (false, false));
        assert_eq!(stage_choice(5, 5, 15), (false, false));
        assert_eq!(stage_choice(6, 5, 15), (true, true));
        // the Jacobian alone: more coefficients than columns, but not enough for the Hessian
        assert_eq!(stage_choice(3, 2, 6), (true, false));
    }
}
