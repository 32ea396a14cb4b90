//! Direct multiple shooting (thesis (2.3.4)) and direct collocation (2.3.6) for state-space
//! models `ẋ = f(x, u)` on `N` uniform intervals of a fixed or free duration `T`.
//!
//! * Multiple shooting: variables `(x₀, u₀, x₁, u₁, …, x_{N−1}, u_{N−1}, x_N[, T])`, the input
//!   piecewise constant, continuity rows `Φ(x_k, u_k; T/N) − x_{k+1} = 0` with `Φ` RK4 with a
//!   fixed number of sub-steps; free `T` by time scaling (the step is `T/(N s)`).
//! * Collocation: variables `(x₀, u₀, …, x_N, u_N[, T])`, the input linear between nodes.
//!   Trapezoidal defect rows `x_{k+1} − x_k − h/2 (f_k + f_{k+1}) = 0`; Hermite–Simpson
//!   (compressed form, fourth order) `x_{k+1} − x_k − h/6 (f_k + 4 f_c + f_{k+1}) = 0` with
//!   `f_c = f(x_c, u_c)` at the midpoint of the cubic Hermite interpolant,
//!   `x_c = (x_k + x_{k+1})/2 + h/8 (f_k − f_{k+1})`, `u_c = (u_k + u_{k+1})/2`.
//!
//! Rows: the defects (interval major, state fastest), then `x₀ = x_init`, then the fixed
//! terminal states, then the inputs forced to zero. State and input limits are variable bounds
//! at the nodes. Objective `w_u ∫uᵀu dt + w_T T + Σ w_i (x_i(T) − target_i)² + φ(x(T), T)`
//! (Mayer terms on the terminal state, `φ` a user-written [`TerminalFunction`]): exact for the input of the transcription
//! (piecewise constant for shooting; for Hermite–Simpson the piecewise-linear input,
//! `h/3 (u_k² + u_k u_{k+1} + u_{k+1}²)` per interval), the trapezoid rule for trapezoidal
//! collocation. All derivatives are exact: num-dual through the integrator
//! and the model, on the few variables each defect block reads.

use std::cell::RefCell;

use bahn_nlp::Problem;
use nalgebra::RealField;
use num_dual::{Dual64, HyperDual64};

use crate::duals::{ScalarPasses, hessian_by_pairs_where, jacobian_by_columns_where};
use crate::error::{OcpError, Result};
use crate::spline::{CostFunction, ErasedCost, MAX_COST_INPUTS};

/// Four evaluation buffers (inputs, outputs, Jacobian, Hessian or weights).
type Buffers = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>);
use crate::pattern::Pattern;
use crate::single::{Sim, StageScratch};
use crate::spline::Duration;
use crate::statespace::{CachedPoints, Rk4, StateSpace, point_passes};

/// Which transcription.
///
/// ```
/// let t = bahn_ocp::StateTranscription::MultipleShooting { substeps: 4 };
/// assert!(matches!(t, bahn_ocp::StateTranscription::MultipleShooting { .. }));
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StateTranscription {
    /// Direct multiple shooting with RK4, `substeps` steps per interval.
    MultipleShooting {
        /// RK4 steps per interval (≥ 1).
        substeps: usize,
    },
    /// Direct collocation with the trapezoidal rule (second order).
    Trapezoidal,
    /// Direct collocation with the compressed Hermite–Simpson rule (fourth order; one more
    /// evaluation of `f` per interval, at the midpoint; same variables as trapezoidal).
    HermiteSimpson,
}

impl StateTranscription {
    /// `true` for the collocation transcriptions (states and inputs at all `N + 1` nodes).
    ///
    /// ```
    /// assert!(bahn_ocp::StateTranscription::HermiteSimpson.is_collocation());
    /// assert!(!bahn_ocp::StateTranscription::MultipleShooting { substeps: 1 }.is_collocation());
    /// ```
    pub fn is_collocation(&self) -> bool {
        matches!(self, Self::Trapezoidal | Self::HermiteSimpson)
    }
}

/// The optimal-control problem on a state-space model.
///
/// ```
/// # use bahn_ocp::*;
/// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
/// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
/// let sys = RobotStateSpace::new(model, vec![0])?;
/// let spec = StateSpaceSpec::new(sys, StateTranscription::MultipleShooting { substeps: 4 }, 20, Duration::Fixed(2.0));
/// assert_eq!(spec.intervals, 20);
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
#[derive(Clone, Debug)]
pub struct StateSpaceSpec<M> {
    /// The model.
    pub model: M,
    /// Multiple shooting or collocation.
    pub transcription: StateTranscription,
    /// Number of intervals `N`.
    pub intervals: usize,
    /// Fixed or free duration (s).
    pub duration: Duration,
    /// `x(0)` (empty: free).
    pub initial_state: Vec<f64>,
    /// Terminal conditions `x_i(T) = value` for the listed `(i, value)`.
    pub terminal_state: Vec<(usize, f64)>,
    /// Lower state bounds at the nodes (empty: none).
    pub state_lower: Vec<f64>,
    /// Upper state bounds at the nodes (empty: none).
    pub state_upper: Vec<f64>,
    /// Lower input bounds (empty: none).
    pub input_lower: Vec<f64>,
    /// Upper input bounds (empty: none).
    pub input_upper: Vec<f64>,
    /// Input nodes where `u = 0` is imposed (intervals for shooting, nodes for collocation).
    pub zero_inputs: Vec<usize>,
    /// Weight of `∫uᵀu dt`.
    pub input_weight: f64,
    /// Weight of `T`.
    pub time_weight: f64,
    /// Mayer terms `Σ w (x_i(T) − target)²` on the terminal state, as `(i, w, target)` with
    /// `w ≥ 0` (soft terminal conditions; empty: none).
    pub terminal_cost: Vec<(usize, f64, f64)>,
    /// A user-written Mayer term `φ(x(T), T)` (`None`: none), added to the objective.
    pub terminal_function: Option<TerminalFunction>,
}

/// A user-written Mayer term `φ(y)` of a [`StateSpaceProblem`] on `y = (x(T), T)` (the
/// terminal state, then the duration in s), written once over the scalar type
/// ([`CostFunction`]); exact gradient and Hessian from `|y|` dual and `|y|(|y|+1)/2`
/// hyper-dual passes. `|y| = n_x + 1 ≤` [`crate::MAX_COST_INPUTS`].
///
/// ```
/// use bahn_ocp::{CostFunction, TerminalFunction};
/// use bahn_nlp::dual::num_dual::DualNum;
/// #[derive(Debug)]
/// struct Upright; // 1 − cos q₂(T) of a state (q₁, q₂, q̇₁, q̇₂)
/// impl CostFunction for Upright {
///     fn eval<T: DualNum<Primitive = f64> + Copy>(&self, y: &[T]) -> T {
///         T::one() - y[1].cos()
///     }
/// }
/// let phi = TerminalFunction::new(Upright);
/// assert_eq!(phi.value(&[0.0, 0.0, 0.0, 0.0, 2.0]), 0.0);
/// ```
#[derive(Clone, Debug)]
pub struct TerminalFunction {
    function: std::sync::Arc<dyn ErasedCost>,
}

impl TerminalFunction {
    /// `function` of `(x(T), T)`.
    ///
    /// ```
    /// # use bahn_ocp::{CostFunction, TerminalFunction};
    /// # use bahn_nlp::dual::num_dual::DualNum;
    /// # #[derive(Debug)] struct Tt;
    /// # impl CostFunction for Tt { fn eval<T: DualNum<Primitive = f64> + Copy>(&self, y: &[T]) -> T { y[y.len() - 1] } }
    /// let phi = TerminalFunction::new(Tt); // φ = T
    /// assert_eq!(phi.value(&[1.0, 3.0]), 3.0);
    /// ```
    pub fn new<C: CostFunction>(function: C) -> Self {
        Self {
            function: std::sync::Arc::new(function),
        }
    }

    /// `φ(y)`.
    ///
    /// ```
    /// # use bahn_ocp::{CostFunction, TerminalFunction};
    /// # use bahn_nlp::dual::num_dual::DualNum;
    /// # #[derive(Debug)] struct Sq;
    /// # impl CostFunction for Sq { fn eval<T: DualNum<Primitive = f64> + Copy>(&self, y: &[T]) -> T { y[0] * y[0] } }
    /// assert_eq!(TerminalFunction::new(Sq).value(&[3.0, 1.0]), 9.0);
    /// ```
    pub fn value(&self, y: &[f64]) -> f64 {
        self.function.value(y)
    }

    /// The function behind the derivative passes (for the single-shooting transcription).
    pub(crate) fn erased(&self) -> &std::sync::Arc<dyn ErasedCost> {
        &self.function
    }
}

/// A [`TerminalFunction`] placed: the variables of `y` (`None`: the fixed duration) and the
/// Hessian positions of its lower triangle (row-major over `a ≥ b`, `None` where a fixed
/// duration is involved).
struct PlacedTerminal {
    function: std::sync::Arc<dyn ErasedCost>,
    vars: Vec<Option<usize>>,
    hess: Vec<Option<usize>>,
    /// `y`, `∇φ`, `∇²φ` (row-major).
    scratch: RefCell<(Vec<f64>, Vec<f64>, Vec<f64>)>,
}

impl PlacedTerminal {
    /// `y = (x_N, T)` from the variables `w` and the duration `t`.
    fn gather(&self, w: &[f64], t: f64, y: &mut [f64]) {
        for (yk, v) in y.iter_mut().zip(&self.vars) {
            *yk = v.map_or(t, |i| w[i]);
        }
    }
}

impl<M: StateSpace> StateSpaceSpec<M> {
    /// A specification with no conditions, no bounds and the objective `∫uᵀu dt`.
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
    /// let spec = StateSpaceSpec::new(RobotStateSpace::new(model, vec![0])?, StateTranscription::Trapezoidal, 10, Duration::Fixed(1.0));
    /// assert_eq!(spec.input_weight, 1.0);
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn new(
        model: M,
        transcription: StateTranscription,
        intervals: usize,
        duration: Duration,
    ) -> Self {
        Self {
            model,
            transcription,
            intervals,
            duration,
            initial_state: Vec::new(),
            terminal_state: Vec::new(),
            state_lower: Vec::new(),
            state_upper: Vec::new(),
            input_lower: Vec::new(),
            input_upper: Vec::new(),
            zero_inputs: Vec::new(),
            terminal_cost: Vec::new(),
            terminal_function: None,
            input_weight: 1.0,
            time_weight: 0.0,
        }
    }
}

/// Object-safe exact derivatives of one defect block.
trait DefectDerivatives<M> {
    fn values(&self, m: &M, v: &[f64], out: &mut [f64]);
    /// The Jacobian of interval `k`'s block at `v`.
    fn jacobian(&self, m: &M, k: usize, v: &[f64], jac: &mut [f64]);
    /// The Hessian of `weightsᵀ` interval `k`'s block at `v`.
    fn hessian(&self, m: &M, k: usize, v: &[f64], weights: &[f64], hess: &mut [f64]);
    /// The Jacobian and Hessian by dual passes through the whole defect (tests: the
    /// reference of the structured collocation derivatives).
    #[cfg(test)]
    fn jacobian_reference(&self, m: &M, v: &[f64], jac: &mut [f64]);
    #[cfg(test)]
    fn hessian_reference(&self, m: &M, v: &[f64], weights: &[f64], hess: &mut [f64]);
}

struct Shape {
    transcription: StateTranscription,
    nx: usize,
    nu: usize,
    intervals: usize,
    /// `Some(T)` when fixed; free `T` is the last block input.
    fixed_t: Option<f64>,
}

struct Ctx<M: StateSpace, S: RealField + Copy> {
    rk: Rk4<M, S>,
    fa: Vec<S>,
    fb: Vec<S>,
    /// Hermite–Simpson midpoint state, input and rate.
    xc: Vec<S>,
    uc: Vec<S>,
    fc: Vec<S>,
    out: Vec<S>,
}

impl<M: StateSpace, S: RealField + Copy> Ctx<M, S> {
    fn new(m: &M) -> Self {
        let (nx, nu) = (m.num_states(), m.num_inputs());
        Self {
            rk: Rk4::new(m),
            fa: vec![S::zero(); nx],
            fb: vec![S::zero(); nx],
            xc: vec![S::zero(); nx],
            uc: vec![S::zero(); nu],
            fc: vec![S::zero(); nx],
            out: vec![S::zero(); nx],
        }
    }
}

fn defect<M: StateSpace, S: RealField + Copy>(shape: &Shape, m: &M, c: &mut Ctx<M, S>, v: &[S]) {
    let (nx, nu) = (shape.nx, shape.nu);
    let t: S = match shape.fixed_t {
        Some(t) => nalgebra::convert(t),
        None => v[v.len() - 1],
    };
    let h = t / nalgebra::convert::<f64, S>(shape.intervals as f64);
    match shape.transcription {
        StateTranscription::MultipleShooting { substeps } => {
            c.rk.x.copy_from_slice(&v[..nx]);
            let hs = h / nalgebra::convert::<f64, S>(substeps as f64);
            let u = &v[nx..nx + nu];
            for _ in 0..substeps {
                c.rk.step(m, u, hs);
            }
            c.out.copy_from_slice(&c.rk.x);
        }
        StateTranscription::Trapezoidal => {
            let (a, b) = (&v[..nx + nu], &v[nx + nu..2 * (nx + nu)]);
            m.rhs(&mut c.rk.model, &a[..nx], &a[nx..], &mut c.fa);
            m.rhs(&mut c.rk.model, &b[..nx], &b[nx..], &mut c.fb);
            let half: S = nalgebra::convert(0.5);
            for i in 0..nx {
                c.out[i] = b[i] - a[i] - half * h * (c.fa[i] + c.fb[i]);
            }
        }
        StateTranscription::HermiteSimpson => {
            let (a, b) = (&v[..nx + nu], &v[nx + nu..2 * (nx + nu)]);
            m.rhs(&mut c.rk.model, &a[..nx], &a[nx..], &mut c.fa);
            m.rhs(&mut c.rk.model, &b[..nx], &b[nx..], &mut c.fb);
            let half: S = nalgebra::convert(0.5);
            let eighth: S = nalgebra::convert(0.125);
            let sixth: S = nalgebra::convert(1.0 / 6.0);
            let four: S = nalgebra::convert(4.0);
            for i in 0..nx {
                c.xc[i] = half * (a[i] + b[i]) + eighth * h * (c.fa[i] - c.fb[i]);
            }
            for j in 0..nu {
                c.uc[j] = half * (a[nx + j] + b[nx + j]);
            }
            m.rhs(&mut c.rk.model, &c.xc, &c.uc, &mut c.fc);
            for i in 0..nx {
                c.out[i] = b[i] - a[i] - sixth * h * (c.fa[i] + four * c.fc[i] + c.fb[i]);
            }
        }
    }
}

struct Defect<M: StateSpace, const NV: usize> {
    shape: Shape,
    f: RefCell<Ctx<M, f64>>,
    d1: ScalarPasses<Ctx<M, Dual64>, Dual64, NV>,
    d2: ScalarPasses<Ctx<M, HyperDual64>, HyperDual64, NV>,
    /// Collocation (fixed or free duration): the derivatives from derivatives of `f` at the nodes
    /// and the midpoint (see [`NodeScratch::collocation_hessian`]).
    nodes: Option<RefCell<NodeScratch<M>>>,
    /// Multiple shooting (fixed or free duration), where the point structure of `f` makes it
    /// cheaper: the interval's RK4 differentiated stage-wise ([`StageScratch`]), one scratch
    /// per interval so that the Hessian reuses the forward pass of the Jacobian at the same
    /// point.
    stages: Option<(Sim, Vec<RefCell<StageScratch<M>>>)>,
    /// Per block input: `Some((row, value))` for a cyclic state ([`StateSpace::cyclic_states`]),
    /// in which the defect is affine with the Jacobian column `value · e_row` (multiple
    /// shooting: `x_end` carries it with 1; collocation: −1 at `x_a`, +1 at `x_b`); the dual
    /// passes skip it and its Hessian pairs.
    known: Vec<Option<(usize, f64)>>,
}

/// Hyper-dual pairs of a Hessian pass through the whole defect: the pairs of block inputs
/// outside the [`Defect::known`] columns.
fn through_pairs(known: &[Option<(usize, f64)>]) -> usize {
    let free = known.iter().filter(|k| k.is_none()).count();
    free * (free + 1) / 2
}

/// The [`Defect::known`] columns of a block of `nv` inputs.
fn known_columns(shape: &Shape, cyclic: &[usize], nv: usize) -> Vec<Option<(usize, f64)>> {
    let mut known = vec![None; nv];
    let nz = shape.nx + shape.nu;
    for &i in cyclic.iter().filter(|&&i| i < shape.nx) {
        match shape.transcription {
            StateTranscription::MultipleShooting { .. } => known[i] = Some((i, 1.0)),
            StateTranscription::Trapezoidal | StateTranscription::HermiteSimpson => {
                known[i] = Some((i, -1.0));
                known[nz + i] = Some((i, 1.0));
            }
        }
    }
    known
}

/// Scratch of the structured collocation Hessian: `f` and its first and second derivatives
/// at single points `z = (x, u)`.
struct NodeScratch<M: StateSpace> {
    nx: usize,
    nz: usize,
    /// Derivatives of `f` at the nodes and midpoints, the last three points cached (the
    /// next interval's first node is this one's last).
    points: CachedPoints<M>,
    /// `f` at the midpoint (a by-product of its Jacobian, unused).
    fz: Vec<f64>,
    /// `f` at a, b; the midpoint `z_c`.
    fa: Vec<f64>,
    fb: Vec<f64>,
    zc: Vec<f64>,
    /// Jacobians `∂f/∂z` (row-major `nx × nz`) at a, b, z_c.
    ja: Vec<f64>,
    jb: Vec<f64>,
    jc: Vec<f64>,
    /// `∂z_c/∂v` (row-major `nz × 2 nz`).
    jz: Vec<f64>,
    /// `∇_x(wᵀf)(z_c)` and `∇_z(wᵀf)(z_c)`, the weights and the weighted Hessians
    /// (`nz × nz`).
    g: Vec<f64>,
    gz: Vec<f64>,
    weights: Vec<f64>,
    hz: Vec<f64>,
    /// `H_c J_z` (`nz × 2 nz`).
    hj: Vec<f64>,
}

impl<M: StateSpace> NodeScratch<M> {
    fn new(m: &M) -> Self {
        let (nx, nz) = (m.num_states(), m.num_states() + m.num_inputs());
        Self {
            nx,
            nz,
            points: CachedPoints::new(m, 3),
            fz: vec![0.0; nx],
            fa: vec![0.0; nx],
            fb: vec![0.0; nx],
            zc: vec![0.0; nz],
            ja: vec![0.0; nx * nz],
            jb: vec![0.0; nx * nz],
            jc: vec![0.0; nx * nz],
            jz: vec![0.0; nz * (2 * nz + 1)],
            g: vec![0.0; nx],
            gz: vec![0.0; nz],
            weights: vec![0.0; nx],
            hz: vec![0.0; nz * nz],
            hj: vec![0.0; nz * (2 * nz + 1)],
        }
    }

    /// `∂f/∂z` at `z` into `ja`, `jb` or `jc` and `f(z)` into `fa`, `fb` or `fz` (`which` 0,
    /// 1, 2).
    fn jacobian_at(&mut self, m: &M, z: &[f64], which: usize) {
        let (f, jac) = match which {
            0 => (&mut self.fa, &mut self.ja),
            1 => (&mut self.fb, &mut self.jb),
            _ => (&mut self.fz, &mut self.jc),
        };
        self.points.jacobian(m, z, f, jac);
    }

    /// `∇²(weightsᵀ f)` at `z` into `hz`.
    fn hessian_at(&mut self, m: &M, z: &[f64]) {
        self.points.hessian(m, z, &self.weights, &mut self.hz);
    }

    /// The Hermite–Simpson midpoint `z_c` of `v = (a, b[, T])` with the step `h` (and
    /// `h_t = ∂h/∂T`, 0 for a fixed duration), the Jacobians of `f` at a, b and z_c, and
    /// `J_z = ∂z_c/∂v` (row-major `nz × nvf`, `nvf = 2 nz` or `2 nz + 1` with the `T`
    /// column `h_t/8 (f_a − f_b)`).
    fn midpoint_derivatives(&mut self, m: &M, h: f64, h_t: f64, a: &[f64], b: &[f64]) {
        let (nx, nz) = (self.nx, self.nz);
        let nvf = 2 * nz + usize::from(h_t != 0.0);
        // f at the nodes comes with their Jacobians
        self.jacobian_at(m, a, 0);
        self.jacobian_at(m, b, 1);
        for i in 0..nx {
            self.zc[i] = 0.5 * (a[i] + b[i]) + 0.125 * h * (self.fa[i] - self.fb[i]);
        }
        for j in nx..nz {
            self.zc[j] = 0.5 * (a[j] + b[j]);
        }
        let zc = core::mem::take(&mut self.zc);
        self.jacobian_at(m, &zc, 2);
        self.zc = zc;
        self.jz[..nz * nvf].fill(0.0);
        for i in 0..nz {
            let row = &mut self.jz[i * nvf..(i + 1) * nvf];
            row[i] = 0.5;
            row[nz + i] = 0.5;
            if i < nx {
                for c in 0..nz {
                    row[c] += 0.125 * h * self.ja[i * nz + c];
                    row[nz + c] -= 0.125 * h * self.jb[i * nz + c];
                }
                if h_t != 0.0 {
                    row[2 * nz] = 0.125 * h_t * (self.fa[i] - self.fb[i]);
                }
            }
        }
    }

    /// The Jacobian (row-major `nx × nvf`) of a trapezoidal or Hermite–Simpson defect with
    /// the step `h` from `f`'s Jacobians at the nodes (and the midpoint):
    /// `∂d/∂a = −[I 0] − h/2 J_a`, `∂d/∂b = [I 0] − h/2 J_b` (trapezoidal);
    /// `∂d/∂v = [−I 0 I 0] − h/6 (J_a ⊕ J_b + 4 J_c J_z)` (Hermite–Simpson). With a free
    /// duration (`h = h_t T`, `h_t ≠ 0`, `v = (a, b, T)`) the `T` column is
    /// `−h_t/2 (f_a + f_b)`, resp. `−h_t/6 (f_a + 4 f_c + f_b) − 2h/3 J_c ∂z_c/∂T`.
    #[allow(clippy::too_many_arguments)]
    fn collocation_jacobian(
        &mut self,
        m: &M,
        hermite_simpson: bool,
        h: f64,
        h_t: f64,
        v: &[f64],
        jac: &mut [f64],
    ) {
        let (nx, nz) = (self.nx, self.nz);
        let free = h_t != 0.0;
        let nvf = 2 * nz + usize::from(free);
        let (a, b) = (&v[..nz], &v[nz..2 * nz]);
        let wnode = if hermite_simpson {
            self.midpoint_derivatives(m, h, h_t, a, b);
            -h / 6.0
        } else {
            self.jacobian_at(m, a, 0);
            self.jacobian_at(m, b, 1);
            -0.5 * h
        };
        for i in 0..nx {
            let row = &mut jac[i * nvf..(i + 1) * nvf];
            for c in 0..nz {
                row[c] = wnode * self.ja[i * nz + c];
                row[nz + c] = wnode * self.jb[i * nz + c];
            }
            row[i] -= 1.0;
            row[nz + i] += 1.0;
            if free {
                row[2 * nz] = if hermite_simpson {
                    -h_t / 6.0 * (self.fa[i] + 4.0 * self.fz[i] + self.fb[i])
                } else {
                    -0.5 * h_t * (self.fa[i] + self.fb[i])
                };
            }
            if hermite_simpson {
                for c in 0..nvf {
                    let mut acc = 0.0;
                    for k in 0..nz {
                        acc += self.jc[i * nz + k] * self.jz[k * nvf + c];
                    }
                    row[c] += -2.0 / 3.0 * h * acc;
                }
            }
        }
    }

    /// Adds `scale · hz` to the `(block, block)` diagonal block of the `nvf × nvf` `hess`.
    fn add_block(&self, hess: &mut [f64], nvf: usize, block: usize, scale: f64) {
        let nz = self.nz;
        for r in 0..nz {
            for c in 0..nz {
                hess[(block * nz + r) * nvf + block * nz + c] += scale * self.hz[r * nz + c];
            }
        }
    }

    /// Adds `scale · J_nodeᵀ y` (the gradient of `yᵀ f` at node `block`, from its Jacobian
    /// `jac`) to the row and the column of `T` (the last) in the `nvf × nvf` `hess`, at
    /// the node's block.
    fn add_t_cross(&self, hess: &mut [f64], nvf: usize, block: usize, y: &[f64], scale: f64) {
        let (nx, nz) = (self.nx, self.nz);
        let jac = if block == 0 { &self.ja } else { &self.jb };
        let t = nvf - 1;
        for c in 0..nz {
            let g = scale * (0..nx).map(|i| y[i] * jac[i * nz + c]).sum::<f64>();
            hess[t * nvf + block * nz + c] += g;
            hess[(block * nz + c) * nvf + t] += g;
        }
    }

    /// The Hessian (row-major `nvf × nvf`) of `wᵀ d(v)` for a trapezoidal or Hermite–Simpson
    /// defect `d` with the step `h`, `v = (x_a, u_a, x_b, u_b[, T])`, from derivatives of
    /// `f` at the nodes and the midpoint instead of hyper-dual pairs through the whole
    /// defect:
    ///
    /// * trapezoidal, `d = x_b − x_a − h/2 (f_a + f_b)`: `−h/2 (∇²(wᵀf)(a) ⊕ ∇²(wᵀf)(b))`;
    /// * Hermite–Simpson, `d = x_b − x_a − h/6 (f_a + 4 f(z_c) + f_b)` with
    ///   `z_c = ((x_a + x_b)/2 + h/8 (f_a − f_b), (u_a + u_b)/2)`: with `g = ∇_x(wᵀf)(z_c)`,
    ///   `∇²(ω_aᵀf)(a) ⊕ ∇²(ω_bᵀf)(b) − 2h/3 J_zᵀ ∇²(wᵀf)(z_c) J_z`,
    ///   `ω_{a,b} = −h/6 w ∓ h²/12 g` (the curvature of `x_c` through `f_a`, `f_b`) and
    ///   `J_z = ∂z_c/∂v`.
    ///
    /// With a free duration (`h = h_t T`) the products of `h` with `f` add to the row and
    /// the column of `T`: `−h_t/2 ∇(wᵀf)` at both nodes (trapezoidal); `−h_t/6 ∇(wᵀf)` at
    /// both nodes, `−2h_t/3 ∇_v(wᵀf(z_c))` and `∓ h h_t/12 ∇(gᵀf)` at the nodes (the
    /// products in `x_c`), with `J_z`'s `T` column in the midpoint term (Hermite–Simpson).
    #[allow(clippy::too_many_arguments)]
    fn collocation_hessian(
        &mut self,
        m: &M,
        hermite_simpson: bool,
        h: f64,
        h_t: f64,
        v: &[f64],
        w: &[f64],
        hess: &mut [f64],
    ) {
        let (nx, nz) = (self.nx, self.nz);
        let free = h_t != 0.0;
        let nvf = 2 * nz + usize::from(free);
        hess[..nvf * nvf].fill(0.0);
        let (a, b) = (&v[..nz], &v[nz..2 * nz]);
        if !hermite_simpson {
            for (o, &wi) in self.weights.iter_mut().zip(w) {
                *o = -0.5 * h * wi;
            }
            self.hessian_at(m, a);
            self.add_block(hess, nvf, 0, 1.0);
            self.hessian_at(m, b);
            self.add_block(hess, nvf, 1, 1.0);
            if free {
                self.jacobian_at(m, a, 0);
                self.jacobian_at(m, b, 1);
                self.add_t_cross(hess, nvf, 0, w, -0.5 * h_t);
                self.add_t_cross(hess, nvf, 1, w, -0.5 * h_t);
            }
            return;
        }
        self.midpoint_derivatives(m, h, h_t, a, b);
        let zc = core::mem::take(&mut self.zc);
        // −2h/3 J_zᵀ H_c J_z
        self.weights.copy_from_slice(w);
        self.hessian_at(m, &zc);
        for r in 0..nz {
            for c in 0..nvf {
                let mut acc = 0.0;
                for k in 0..nz {
                    acc += self.hz[r * nz + k] * self.jz[k * nvf + c];
                }
                self.hj[r * nvf + c] = acc;
            }
        }
        for r in 0..nvf {
            for c in 0..nvf {
                let mut acc = 0.0;
                for k in 0..nz {
                    acc += self.jz[k * nvf + r] * self.hj[k * nvf + c];
                }
                hess[r * nvf + c] += -2.0 / 3.0 * h * acc;
            }
        }
        // g = ∇_x(wᵀ f)(z_c) = (J_cᵀ w)_x, then the node terms with ω_a, ω_b
        for k in 0..nx {
            self.g[k] = (0..nx).map(|i| w[i] * self.jc[i * nz + k]).sum();
        }
        for sign in [-1.0, 1.0] {
            for i in 0..nx {
                self.weights[i] = -h / 6.0 * w[i] + sign * h * h / 12.0 * self.g[i];
            }
            let (block, z) = if sign < 0.0 { (0, a) } else { (1, b) };
            self.hessian_at(m, z);
            self.add_block(hess, nvf, block, 1.0);
        }
        if free {
            let t = nvf - 1;
            // −2h_t/3 ∇_v(wᵀ f(z_c)) = −2h_t/3 J_zᵀ J_cᵀ w
            for k in 0..nz {
                self.gz[k] = (0..nx).map(|i| w[i] * self.jc[i * nz + k]).sum();
            }
            for c in 0..nvf {
                let mut acc = 0.0;
                for k in 0..nz {
                    acc += self.gz[k] * self.jz[k * nvf + c];
                }
                let e = -2.0 / 3.0 * h_t * acc;
                hess[t * nvf + c] += e;
                hess[c * nvf + t] += e;
            }
            let g = core::mem::take(&mut self.g);
            for (block, sign) in [(0, -1.0), (1, 1.0)] {
                self.add_t_cross(hess, nvf, block, w, -h_t / 6.0);
                self.add_t_cross(hess, nvf, block, &g, sign * h * h_t / 12.0);
            }
            self.g = g;
        }
        self.zc = zc;
    }
}

impl<M: StateSpace, const NV: usize> DefectDerivatives<M> for Defect<M, NV> {
    fn values(&self, m: &M, v: &[f64], out: &mut [f64]) {
        let mut c = self.f.borrow_mut();
        defect(&self.shape, m, &mut c, v);
        out.copy_from_slice(&c.out);
    }

    /// Collocation (fixed or free duration): from `f`'s Jacobians at the nodes and the
    /// midpoint ([`NodeScratch::collocation_jacobian`]); otherwise `NV` passes of `Dual64`
    /// through the integrator (cheaper than one vector-dual pass).
    fn jacobian(&self, m: &M, k: usize, v: &[f64], jac: &mut [f64]) {
        if let Some((sim, st)) = &self.stages {
            st[k].borrow_mut().jacobian(sim, m, v, jac);
            return;
        }
        if let Some(nodes) = &self.nodes {
            let (h, h_t) = self.collocation_step(v);
            let hs = self.shape.transcription == StateTranscription::HermiteSimpson;
            nodes
                .borrow_mut()
                .collocation_jacobian(m, hs, h, h_t, v, jac);
            return;
        }
        self.jacobian_through_defect(m, v, jac);
    }

    /// Collocation (fixed or free duration): from derivatives of `f` at the nodes and the
    /// midpoint ([`NodeScratch::collocation_hessian`]); otherwise `NV (NV + 1) / 2` passes
    /// of the scalar hyper-dual number through the whole defect.
    fn hessian(&self, m: &M, k: usize, v: &[f64], weights: &[f64], hess: &mut [f64]) {
        if let Some((sim, st)) = &self.stages {
            st[k].borrow_mut().hessian(sim, m, v, weights, hess);
            return;
        }
        if let Some(nodes) = &self.nodes {
            let (h, h_t) = self.collocation_step(v);
            let hs = self.shape.transcription == StateTranscription::HermiteSimpson;
            nodes
                .borrow_mut()
                .collocation_hessian(m, hs, h, h_t, v, weights, hess);
            return;
        }
        self.hessian_through_defect(m, v, weights, hess);
    }

    #[cfg(test)]
    fn jacobian_reference(&self, m: &M, v: &[f64], jac: &mut [f64]) {
        self.jacobian_through_defect(m, v, jac);
    }

    #[cfg(test)]
    fn hessian_reference(&self, m: &M, v: &[f64], weights: &[f64], hess: &mut [f64]) {
        self.hessian_through_defect(m, v, weights, hess);
    }
}

impl<M: StateSpace, const NV: usize> Defect<M, NV> {
    /// The collocation step `h = T/N` at the block `v` and `∂h/∂T` (0 for a fixed duration;
    /// a free one is the last block input).
    fn collocation_step(&self, v: &[f64]) -> (f64, f64) {
        let n = self.shape.intervals as f64;
        match self.shape.fixed_t {
            Some(t) => (t / n, 0.0),
            None => (v[v.len() - 1] / n, 1.0 / n),
        }
    }

    /// `NV` passes of `Dual64` through the whole defect (none for the known columns).
    fn jacobian_through_defect(&self, m: &M, v: &[f64], jac: &mut [f64]) {
        let mut guard = self.d1.borrow_mut();
        let (c, vd, out) = &mut *guard;
        for (d, &x) in vd.iter_mut().zip(v) {
            *d = Dual64::from(x);
        }
        let nx = self.shape.nx;
        for (col, k) in self.known.iter().enumerate() {
            if let Some((row, value)) = k {
                for r in 0..nx {
                    jac[r * NV + col] = if r == *row { *value } else { 0.0 };
                }
            }
        }
        let known = &self.known;
        jacobian_by_columns_where(
            vd,
            out,
            jac,
            |col| known[col].is_none(),
            |x, o| {
                defect(&self.shape, m, c, x);
                o.copy_from_slice(&c.out);
            },
        );
    }

    /// `NV (NV + 1) / 2` passes of the scalar hyper-dual number through the whole defect
    /// (any transcription; the reference of the structured collocation Hessian).
    fn hessian_through_defect(&self, m: &M, v: &[f64], weights: &[f64], hess: &mut [f64]) {
        let mut guard = self.d2.borrow_mut();
        let (c, vd, out) = &mut *guard;
        for (d, &x) in vd.iter_mut().zip(v) {
            *d = HyperDual64::from(x);
        }
        let known = &self.known;
        let pair = |a: usize, b: usize| known[a].is_none() && known[b].is_none();
        hessian_by_pairs_where(vd, out, weights, hess, pair, |x, o| {
            defect(&self.shape, m, c, x);
            o.copy_from_slice(&c.out);
        });
    }
}

fn defect_evaluator<M: StateSpace + 'static>(
    m: &M,
    shape: Shape,
    nv: usize,
) -> Result<Box<dyn DefectDerivatives<M>>> {
    let nx = shape.nx;
    let known = known_columns(&shape, &m.cyclic_states(), nv);
    let stages = match (shape.transcription, shape.fixed_t) {
        (StateTranscription::MultipleShooting { substeps }, fixed)
            if point_passes(m).1 < through_pairs(&known) =>
        {
            let steps = substeps.max(1);
            let n = (shape.intervals * steps) as f64;
            let sim = match fixed {
                Some(t) => Sim::held(nx, shape.nu, steps, t / n),
                None => Sim::held_free(nx, shape.nu, steps, 1.0 / n),
            };
            let scratch = (0..shape.intervals)
                .map(|_| RefCell::new(StageScratch::new(m, &sim)))
                .collect();
            Some((sim, scratch))
        }
        _ => None,
    };
    macro_rules! arms {
        ($($k:literal)*) => {
            match nv {
                $($k => Box::new(Defect::<M, $k> {
                    known: known.clone(),
                    stages,
                    nodes: shape.transcription.is_collocation()
                        .then(|| RefCell::new(NodeScratch::new(m))),
                    shape,
                    f: RefCell::new(Ctx::new(m)),
                    d1: RefCell::new((Ctx::new(m), [Dual64::from(0.0); $k], vec![Dual64::from(0.0); nx])),
                    d2: RefCell::new((Ctx::new(m), [HyperDual64::from(0.0); $k], vec![HyperDual64::from(0.0); nx])),
                }) as Box<dyn DefectDerivatives<M>>,)*
                _ => return Err(OcpError::InvalidSetting {
                    name: "block size (states + inputs per defect)",
                    value: nv as f64,
                    reason: "supported up to 40",
                }),
            }
        };
    }
    Ok(
        arms!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40),
    )
}

/// One product `c · u_a · u_b` of the input objective `w_u h Σ c u_a u_b` (`a = b` for a
/// square) and the positions of its Hessian entries: (a, b), and (a, T), (b, T) for a free
/// duration.
#[derive(Clone, Copy, Debug)]
struct ObjectiveTerm {
    a: usize,
    b: usize,
    c: f64,
    h_ab: usize,
    h_at: Option<usize>,
    h_bt: Option<usize>,
}

/// One Mayer term `w (x − target)²` on a terminal-state variable and its Hessian entry.
#[derive(Clone, Copy, Debug)]
struct MayerTerm {
    var: usize,
    weight: f64,
    target: f64,
    h: usize,
}

/// A multiple-shooting or collocation problem; implements [`bahn_nlp::Problem`].
///
/// ```
/// # use bahn_ocp::*;
/// use bahn_nlp::{Problem, SolveStatus};
/// use nalgebra::RealField;
/// // Double integrator from rest at 0 to rest at 1 in 1 s, min ∫u²: u(t) = 6 − 12 t, J = 12.
/// struct DoubleIntegrator;
/// impl StateSpace for DoubleIntegrator {
///     type Scratch<S: RealField + Copy> = ();
///     fn num_states(&self) -> usize { 2 }
///     fn num_inputs(&self) -> usize { 1 }
///     fn scratch<S: RealField + Copy>(&self) {}
///     fn rhs<S: RealField + Copy>(&self, _: &mut (), x: &[S], u: &[S], xd: &mut [S]) { xd[0] = x[1]; xd[1] = u[0]; }
/// }
/// let mut spec = StateSpaceSpec::new(DoubleIntegrator, StateTranscription::Trapezoidal, 200, Duration::Fixed(1.0));
/// spec.initial_state = vec![0.0, 0.0];
/// spec.terminal_state = vec![(0, 1.0), (1, 0.0)];
/// let p = StateSpaceProblem::new(spec)?;
/// let r = bahn_nlp::Solver::new(&p, Default::default())?.solve(&p);
/// assert_eq!(r.status, SolveStatus::Solved);
/// assert!((r.objective - 12.0).abs() < 0.005); // O(h²): 12.0012 at N = 200
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
pub struct StateSpaceProblem<M: StateSpace + 'static> {
    spec: StateSpaceSpec<M>,
    nx: usize,
    nu: usize,
    n_vars: usize,
    n_rows: usize,
    t_var: Option<usize>,
    t_bounds: (f64, f64),
    /// Local variables of every defect block (same layout for all blocks, shifted).
    block_vars: Vec<Vec<usize>>,
    nv: usize,
    eval: Box<dyn DefectDerivatives<M>>,
    jac_structure: Vec<(usize, usize)>,
    hess_structure: Vec<(usize, usize)>,
    block_hess: Vec<Vec<usize>>,
    /// Objective `w_u h Σ c u_a u_b` over these products (see [`ObjectiveTerm`]).
    obj_terms: Vec<ObjectiveTerm>,
    /// Mayer terms on the terminal state.
    mayer: Vec<MayerTerm>,
    /// The user-written Mayer term.
    terminal_fn: Option<PlacedTerminal>,
    linear_rows: Vec<(usize, f64)>,
    x0: Vec<f64>,
    scratch: RefCell<Buffers>,
}

impl<M: StateSpace + 'static> std::fmt::Debug for StateSpaceProblem<M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StateSpaceProblem")
            .field("variables", &self.n_vars)
            .field("rows", &self.n_rows)
            .finish()
    }
}

/// The Mayer terms of a state-space or single-shooting specification: each least-squares
/// term `(i, w, target)` with `i < n_x`, `w ≥ 0` finite and a finite target; a user-written
/// `φ(x(T), T)` within [`MAX_COST_INPUTS`].
pub(crate) fn check_terminal_terms(
    terms: &[(usize, f64, f64)],
    function: bool,
    nx: usize,
) -> Result<()> {
    for (k, &(i, w, target)) in terms.iter().enumerate() {
        if i >= nx || !(w >= 0.0 && w.is_finite()) || !target.is_finite() {
            return Err(OcpError::InvalidValue {
                what: "terminal_cost (index < states, weight ≥ 0, finite target)",
                index: k,
                value: if i >= nx {
                    i as f64
                } else if w.is_finite() && w >= 0.0 {
                    target
                } else {
                    w
                },
            });
        }
    }
    if function && nx + 1 > MAX_COST_INPUTS {
        return Err(OcpError::InvalidSetting {
            name: "terminal_function inputs (states + 1)",
            value: (nx + 1) as f64,
            reason: "at most MAX_COST_INPUTS (32)",
        });
    }
    Ok(())
}

fn check_len(what: &'static str, v: &[f64], n: usize) -> Result<()> {
    if !v.is_empty() && v.len() != n {
        return Err(OcpError::DimensionMismatch {
            what,
            expected: n,
            got: v.len(),
        });
    }
    Ok(())
}

impl<M: StateSpace + 'static> StateSpaceProblem<M> {
    /// Checks the specification and builds patterns and evaluators.
    ///
    /// # Errors
    /// Bad sizes, bounds, indices or settings (a non-finite objective weight among them); a
    /// model whose claimed structure ([`StateSpace::cyclic_states`],
    /// [`StateSpace::input_gain_states`]) or own derivatives
    /// ([`StateSpace::provides_derivatives`]) do not hold.
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
    /// let sys = RobotStateSpace::new(model, vec![0])?;
    /// let spec = StateSpaceSpec::new(sys.clone(), StateTranscription::Trapezoidal, 0, Duration::Fixed(1.0));
    /// assert!(StateSpaceProblem::new(spec).is_err());
    /// let mut spec = StateSpaceSpec::new(sys, StateTranscription::Trapezoidal, 5, Duration::Fixed(1.0));
    /// spec.time_weight = f64::NAN;
    /// assert!(matches!(StateSpaceProblem::new(spec), Err(OcpError::InvalidSetting { name: "time_weight", .. })));
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn new(spec: StateSpaceSpec<M>) -> Result<Self> {
        let (nx, nu) = (spec.model.num_states(), spec.model.num_inputs());
        // the derivatives skip what the model claims not to depend on: check the claims
        crate::statespace::check_structure(&spec.model)?;
        let n_int = spec.intervals;
        if n_int == 0 {
            return Err(OcpError::InvalidSetting {
                name: "intervals",
                value: 0.0,
                reason: "must be ≥ 1",
            });
        }
        if let StateTranscription::MultipleShooting { substeps } = spec.transcription
            && substeps == 0
        {
            return Err(OcpError::InvalidSetting {
                name: "substeps",
                value: 0.0,
                reason: "must be ≥ 1",
            });
        }
        check_len("initial_state", &spec.initial_state, nx)?;
        check_len("state_lower", &spec.state_lower, nx)?;
        check_len("state_upper", &spec.state_upper, nx)?;
        check_len("input_lower", &spec.input_lower, nu)?;
        check_len("input_upper", &spec.input_upper, nu)?;
        for (k, &(i, v)) in spec.terminal_state.iter().enumerate() {
            if i >= nx || !v.is_finite() {
                return Err(OcpError::InvalidValue {
                    what: "terminal_state (index, value)",
                    index: k,
                    value: v,
                });
            }
        }
        check_terminal_terms(&spec.terminal_cost, spec.terminal_function.is_some(), nx)?;
        for (name, w) in [
            ("input_weight", spec.input_weight),
            ("time_weight", spec.time_weight),
        ] {
            if !w.is_finite() {
                return Err(OcpError::InvalidSetting {
                    name,
                    value: w,
                    reason: "must be finite",
                });
            }
        }
        let collocation = spec.transcription.is_collocation();
        let input_nodes = if collocation { n_int + 1 } else { n_int };
        for (k, &j) in spec.zero_inputs.iter().enumerate() {
            if j >= input_nodes {
                return Err(OcpError::InvalidValue {
                    what: "zero_inputs (node)",
                    index: k,
                    value: j as f64,
                });
            }
        }
        let (t0, lower, upper) = spec.duration.checked()?;
        let fixed_t = matches!(spec.duration, Duration::Fixed(_)).then_some(t0);
        let t_bounds = (lower, upper);
        let stride = nx + nu;
        let state_var = |k: usize, i: usize| k * stride + i;
        let input_var = |k: usize, j: usize| k * stride + nx + j;
        let mut n_vars = if collocation {
            (n_int + 1) * stride
        } else {
            n_int * stride + nx
        };
        let t_var = if fixed_t.is_none() {
            n_vars += 1;
            Some(n_vars - 1)
        } else {
            None
        };
        let nv = if collocation { 2 * stride } else { stride } + usize::from(t_var.is_some());
        let mut block_vars = Vec::with_capacity(n_int);
        for k in 0..n_int {
            let mut vars: Vec<usize> =
                (k * stride..k * stride + nv - usize::from(t_var.is_some())).collect();
            if let Some(t) = t_var {
                vars.push(t);
            }
            block_vars.push(vars);
        }
        let mut jac_structure = Vec::new();
        let mut hp = Pattern::default();
        let mut block_hess = Vec::new();
        for (k, vars) in block_vars.iter().enumerate() {
            for i in 0..nx {
                let row = k * nx + i;
                for &v in vars {
                    jac_structure.push((row, v));
                }
                if !collocation {
                    jac_structure.push((row, state_var(k + 1, i)));
                }
            }
            let mut h = Vec::new();
            for a in 0..nv {
                for b in 0..=a {
                    h.push(hp.index(vars[a], vars[b]));
                }
            }
            block_hess.push(h);
        }
        let mut n_rows = n_int * nx;
        let mut linear_rows = Vec::new();
        for (i, &v) in spec.initial_state.iter().enumerate() {
            jac_structure.push((n_rows, state_var(0, i)));
            linear_rows.push((state_var(0, i), v));
            n_rows += 1;
        }
        let last = n_int;
        for &(i, v) in &spec.terminal_state {
            jac_structure.push((n_rows, state_var(last, i)));
            linear_rows.push((state_var(last, i), v));
            n_rows += 1;
        }
        for &k in &spec.zero_inputs {
            for j in 0..nu {
                jac_structure.push((n_rows, input_var(k, j)));
                linear_rows.push((input_var(k, j), 0.0));
                n_rows += 1;
            }
        }
        // Objective: w_u h Σ c u_a u_b — shooting: c = 1 on every u_k²; trapezoid: ½ at the end
        // nodes, 1 inside; Hermite–Simpson (exact for the linear input): ⅓ u_k² + ⅓ u_k u_{k+1}
        // + ⅓ u_{k+1}² per interval.
        let mut obj_terms = Vec::new();
        if spec.input_weight != 0.0 {
            let mut term = |a: usize, b: usize, c: f64| {
                let (lo, hi) = (a.min(b), a.max(b));
                obj_terms.push(ObjectiveTerm {
                    a,
                    b,
                    c,
                    h_ab: hp.index(hi, lo),
                    h_at: t_var.map(|t| hp.index(a, t)),
                    h_bt: t_var.map(|t| hp.index(b, t)),
                });
            };
            for k in 0..input_nodes {
                for j in 0..nu {
                    let v = input_var(k, j);
                    match spec.transcription {
                        StateTranscription::MultipleShooting { .. } => term(v, v, 1.0),
                        StateTranscription::Trapezoidal => {
                            term(v, v, if k == 0 || k == n_int { 0.5 } else { 1.0 })
                        }
                        StateTranscription::HermiteSimpson => {
                            let ends = if k == 0 || k == n_int { 1.0 } else { 2.0 };
                            term(v, v, ends / 3.0);
                            if k < n_int {
                                term(v, input_var(k + 1, j), 1.0 / 3.0);
                            }
                        }
                    }
                }
            }
        }
        let mayer: Vec<MayerTerm> = spec
            .terminal_cost
            .iter()
            .map(|&(i, weight, target)| {
                let var = state_var(n_int, i);
                MayerTerm {
                    var,
                    weight,
                    target,
                    h: hp.index(var, var),
                }
            })
            .collect();
        if let Some(t) = t_var {
            hp.index(t, t);
        }
        let terminal_fn = spec.terminal_function.as_ref().map(|f| {
            let vars: Vec<Option<usize>> = (0..nx)
                .map(|i| Some(state_var(n_int, i)))
                .chain([t_var])
                .collect();
            let ny = vars.len();
            let mut hess = Vec::with_capacity(ny * (ny + 1) / 2);
            for a in 0..ny {
                for b in 0..=a {
                    hess.push(match (vars[a], vars[b]) {
                        (Some(i), Some(j)) => Some(hp.index(i, j)),
                        _ => None,
                    });
                }
            }
            PlacedTerminal {
                function: f.function.clone(),
                vars,
                hess,
                scratch: RefCell::new((vec![0.0; ny], vec![0.0; ny], vec![0.0; ny * ny])),
            }
        });
        // Initial point: states linear between x_init and the terminal values, inputs 0.
        let mut x0 = vec![0.0; n_vars];
        for k in 0..=n_int {
            let s = k as f64 / n_int as f64;
            for i in 0..nx {
                let a = spec.initial_state.get(i).copied().unwrap_or(0.0);
                let b = spec
                    .terminal_state
                    .iter()
                    .find(|t| t.0 == i)
                    .map_or(a, |t| t.1);
                x0[state_var(k, i)] = a + (b - a) * s;
            }
        }
        if let Some(t) = t_var {
            x0[t] = t0;
        }
        let shape = Shape {
            transcription: spec.transcription,
            nx,
            nu,
            intervals: n_int,
            fixed_t,
        };
        let eval = defect_evaluator(&spec.model, shape, nv)?;
        Ok(Self {
            nx,
            nu,
            n_vars,
            n_rows,
            t_var,
            t_bounds,
            block_vars,
            nv,
            eval,
            jac_structure,
            hess_structure: hp.entries,
            block_hess,
            obj_terms,
            mayer,
            terminal_fn,
            linear_rows,
            x0,
            scratch: RefCell::new((
                vec![0.0; nv],
                vec![0.0; nx],
                vec![0.0; nx * nv],
                vec![0.0; nv * nv],
            )),
            spec,
        })
    }

    /// The specification.
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
    /// let spec = StateSpaceSpec::new(RobotStateSpace::new(model, vec![0])?, StateTranscription::Trapezoidal, 5, Duration::Fixed(1.0));
    /// assert_eq!(StateSpaceProblem::new(spec)?.spec().intervals, 5);
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn spec(&self) -> &StateSpaceSpec<M> {
        &self.spec
    }

    /// Variable index of state `i` at node `k`.
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
    /// let spec = StateSpaceSpec::new(RobotStateSpace::new(model, vec![0])?, StateTranscription::MultipleShooting { substeps: 1 }, 5, Duration::Fixed(1.0));
    /// let p = StateSpaceProblem::new(spec)?;
    /// assert_eq!(p.state_index(1, 0), 5);
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn state_index(&self, k: usize, i: usize) -> usize {
        k * (self.nx + self.nu) + i
    }

    /// Variable index of input `j` at input node `k`.
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
    /// let spec = StateSpaceSpec::new(RobotStateSpace::new(model, vec![0])?, StateTranscription::MultipleShooting { substeps: 1 }, 5, Duration::Fixed(1.0));
    /// let p = StateSpaceProblem::new(spec)?;
    /// assert_eq!(p.input_index(0, 0), 4);
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn input_index(&self, k: usize, j: usize) -> usize {
        k * (self.nx + self.nu) + self.nx + j
    }

    /// Replaces the initial point.
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
    /// let spec = StateSpaceSpec::new(RobotStateSpace::new(model, vec![0])?, StateTranscription::Trapezoidal, 5, Duration::Fixed(1.0));
    /// let mut p = StateSpaceProblem::new(spec)?;
    /// assert!(p.set_initial_point(&[0.0]).is_err());
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn set_initial_point(&mut self, w: &[f64]) -> Result<()> {
        if w.len() != self.n_vars {
            return Err(OcpError::DimensionMismatch {
                what: "initial point",
                expected: self.n_vars,
                got: w.len(),
            });
        }
        if let Some((i, v)) = w.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(OcpError::InvalidValue {
                what: "initial point",
                index: i,
                value: *v,
            });
        }
        self.x0.copy_from_slice(w);
        Ok(())
    }

    /// Index of the duration variable (`None`: `T` is fixed).
    pub(crate) fn duration_variable(&self) -> Option<usize> {
        self.t_var
    }

    /// The duration `T` (s) of the variables `w` (the fixed one, or `w`'s).
    pub(crate) fn duration(&self, w: &[f64]) -> f64 {
        self.t_var.map_or(self.t_bounds.0, |t| w[t])
    }
}

impl<M: StateSpace + 'static> Problem for StateSpaceProblem<M> {
    fn num_variables(&self) -> usize {
        self.n_vars
    }

    fn num_constraints(&self) -> usize {
        self.n_rows
    }

    fn bounds(&self, wl: &mut [f64], wu: &mut [f64], gl: &mut [f64], gu: &mut [f64]) {
        wl.fill(f64::NEG_INFINITY);
        wu.fill(f64::INFINITY);
        let s = &self.spec;
        let stride = self.nx + self.nu;
        let nodes = self.spec.intervals + 1;
        for k in 0..nodes {
            for i in 0..self.nx {
                let v = k * stride + i;
                if v >= self.n_vars - usize::from(self.t_var.is_some()) {
                    break;
                }
                if let Some(l) = s.state_lower.get(i) {
                    wl[v] = *l;
                }
                if let Some(u) = s.state_upper.get(i) {
                    wu[v] = *u;
                }
            }
            for j in 0..self.nu {
                let v = k * stride + self.nx + j;
                if v >= self.n_vars - usize::from(self.t_var.is_some()) {
                    break;
                }
                if let Some(l) = s.input_lower.get(j) {
                    wl[v] = *l;
                }
                if let Some(u) = s.input_upper.get(j) {
                    wu[v] = *u;
                }
            }
        }
        if let Some(t) = self.t_var {
            wl[t] = self.t_bounds.0;
            wu[t] = self.t_bounds.1;
        }
        let nd = self.spec.intervals * self.nx;
        gl[..nd].fill(0.0);
        gu[..nd].fill(0.0);
        for (r, &(_, v)) in self.linear_rows.iter().enumerate() {
            gl[nd + r] = v;
            gu[nd + r] = v;
        }
    }

    fn initial_point(&self, w: &mut [f64]) {
        w.copy_from_slice(&self.x0);
    }

    fn objective(&self, w: &[f64], _p: &[f64]) -> f64 {
        let t = self.duration(w);
        let h = t / self.spec.intervals as f64;
        let s: f64 = self.obj_terms.iter().map(|o| o.c * w[o.a] * w[o.b]).sum();
        let mayer: f64 = self
            .mayer
            .iter()
            .map(|m| m.weight * (w[m.var] - m.target).powi(2))
            .sum();
        let phi = self.terminal_fn.as_ref().map_or(0.0, |f| {
            let mut guard = f.scratch.borrow_mut();
            f.gather(w, t, &mut guard.0);
            f.function.value(&guard.0)
        });
        self.spec.input_weight * h * s + self.spec.time_weight * t + mayer + phi
    }

    fn gradient(&self, w: &[f64], _p: &[f64], grad: &mut [f64]) {
        grad.fill(0.0);
        let t = self.duration(w);
        let n = self.spec.intervals as f64;
        let wu = self.spec.input_weight;
        let mut s = 0.0;
        for o in &self.obj_terms {
            grad[o.a] += wu * o.c * (t / n) * w[o.b];
            grad[o.b] += wu * o.c * (t / n) * w[o.a];
            s += o.c * w[o.a] * w[o.b];
        }
        if let Some(tv) = self.t_var {
            grad[tv] += wu * s / n + self.spec.time_weight;
        }
        for m in &self.mayer {
            grad[m.var] += 2.0 * m.weight * (w[m.var] - m.target);
        }
        if let Some(f) = &self.terminal_fn {
            let mut guard = f.scratch.borrow_mut();
            let (y, g, _) = &mut *guard;
            f.gather(w, t, y);
            f.function.gradient(y, g);
            for (gk, v) in g.iter().zip(&f.vars) {
                if let Some(i) = v {
                    grad[*i] += gk;
                }
            }
        }
    }

    fn constraints(&self, w: &[f64], _p: &[f64], g: &mut [f64]) {
        let mut guard = self.scratch.borrow_mut();
        let (v, out, _, _) = &mut *guard;
        let nx = self.nx;
        for (k, vars) in self.block_vars.iter().enumerate() {
            for (a, &i) in vars.iter().enumerate() {
                v[a] = w[i];
            }
            self.eval.values(&self.spec.model, v, out);
            for i in 0..nx {
                g[k * nx + i] = match self.spec.transcription {
                    StateTranscription::MultipleShooting { .. } => {
                        out[i] - w[self.state_index(k + 1, i)]
                    }
                    StateTranscription::Trapezoidal | StateTranscription::HermiteSimpson => out[i],
                };
            }
        }
        let nd = self.spec.intervals * nx;
        for (r, &(var, _)) in self.linear_rows.iter().enumerate() {
            g[nd + r] = w[var];
        }
    }

    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        self.jac_structure.clone()
    }

    fn jacobian_values(&self, w: &[f64], _p: &[f64], values: &mut [f64]) {
        let mut guard = self.scratch.borrow_mut();
        let (v, _, jac, _) = &mut *guard;
        let (nx, nv) = (self.nx, self.nv);
        let shooting = matches!(
            self.spec.transcription,
            StateTranscription::MultipleShooting { .. }
        );
        let mut pos = 0;
        for (k, vars) in self.block_vars.iter().enumerate() {
            for (a, &i) in vars.iter().enumerate() {
                v[a] = w[i];
            }
            self.eval.jacobian(&self.spec.model, k, v, jac);
            for i in 0..nx {
                values[pos..pos + nv].copy_from_slice(&jac[i * nv..(i + 1) * nv]);
                pos += nv;
                if shooting {
                    values[pos] = -1.0;
                    pos += 1;
                }
            }
        }
        values[pos..].fill(1.0);
    }

    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        self.hess_structure.clone()
    }

    fn hessian_values(
        &self,
        w: &[f64],
        _p: &[f64],
        sigma: f64,
        lambda: &[f64],
        values: &mut [f64],
    ) {
        values.fill(0.0);
        let mut guard = self.scratch.borrow_mut();
        let (v, _, _, hess) = &mut *guard;
        let (nx, nv) = (self.nx, self.nv);
        for (k, vars) in self.block_vars.iter().enumerate() {
            let l = &lambda[k * nx..(k + 1) * nx];
            if l.iter().all(|x| *x == 0.0) {
                continue;
            }
            for (a, &i) in vars.iter().enumerate() {
                v[a] = w[i];
            }
            self.eval.hessian(&self.spec.model, k, v, l, hess);
            let mut pos = 0;
            for a in 0..nv {
                for b in 0..=a {
                    values[self.block_hess[k][pos]] += hess[a * nv + b];
                    pos += 1;
                }
            }
        }
        let t = self.duration(w);
        let n = self.spec.intervals as f64;
        let wu = sigma * self.spec.input_weight;
        for o in &self.obj_terms {
            // ∂²/∂u_a∂u_b of c u_a u_b: 2c on a square, c on a product (one lower entry)
            let square = if o.a == o.b { 2.0 } else { 1.0 };
            values[o.h_ab] += square * wu * o.c * t / n;
            if let (Some(ha), Some(hb)) = (o.h_at, o.h_bt) {
                values[ha] += wu * o.c * w[o.b] / n;
                values[hb] += wu * o.c * w[o.a] / n;
            }
        }
        for m in &self.mayer {
            values[m.h] += 2.0 * sigma * m.weight;
        }
        if let Some(f) = &self.terminal_fn
            && sigma != 0.0
        {
            let mut guard = f.scratch.borrow_mut();
            let (y, _, hy) = &mut *guard;
            f.gather(w, t, y);
            f.function.hessian(y, hy);
            let ny = y.len();
            let mut pos = 0;
            for a in 0..ny {
                for b in 0..=a {
                    if let Some(h) = f.hess[pos] {
                        values[h] += sigma * hy[a * ny + b];
                    }
                    pos += 1;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::statespace::test_models::{Wobbly, assert_matches, uniform};

    /// The Furuta pendulum as a state-space model (`robots/furuta.urdf`).
    fn furuta_system() -> crate::RobotStateSpace {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
        let model =
            bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip").unwrap();
        crate::furuta::system(model).unwrap()
    }

    fn check<M: StateSpace + 'static>(m: &M, seed: &mut u64) {
        let (nx, nu) = (m.num_states(), m.num_inputs());
        let mut rnd = || uniform(seed);
        for (transcription, fixed_t) in [
            (StateTranscription::Trapezoidal, Some(2.1)),
            (StateTranscription::HermiteSimpson, Some(2.1)),
            (StateTranscription::Trapezoidal, None),
            (StateTranscription::HermiteSimpson, None),
        ] {
            let nv = 2 * (nx + nu) + usize::from(fixed_t.is_none());
            let shape = || Shape {
                transcription,
                nx,
                nu,
                intervals: 7,
                fixed_t,
            };
            let d = defect_evaluator(m, shape(), nv).unwrap();
            // the same defect through hyper-dual pairs; first random intervals, then a chain
            // of intervals sharing their nodes (the node derivatives of the previous interval
            // are reused from the cache); a free duration of 1.6 to 2.6 s
            let nz = nx + nu;
            let nodes: Vec<f64> = (0..6 * nz).map(|_| rnd()).collect();
            for k in 0..10 {
                let mut v: Vec<f64> = if k < 5 {
                    (0..2 * nz).map(|_| rnd()).collect()
                } else {
                    nodes[(k - 5) * nz..(k - 3) * nz].to_vec()
                };
                if fixed_t.is_none() {
                    v.push(2.1 + rnd());
                }
                let w: Vec<f64> = (0..nx).map(|_| rnd()).collect();
                let mut jac = vec![0.0; nx * nv];
                d.jacobian(m, 0, &v, &mut jac);
                let mut jac_ref = vec![0.0; nx * nv];
                d.jacobian_reference(m, &v, &mut jac_ref);
                let what = format!("{transcription:?} T {fixed_t:?} Jacobian");
                assert_matches(&what, &jac, &jac_ref, nv, 1e-13, 1.0);
                let mut structured = vec![0.0; nv * nv];
                d.hessian(m, 0, &v, &w, &mut structured);
                let mut pairs = vec![0.0; nv * nv];
                d.hessian_reference(m, &v, &w, &mut pairs);
                let what = format!("{transcription:?} T {fixed_t:?} Hessian");
                assert_matches(&what, &structured, &pairs, nv, 1e-12, 1.0);
            }
        }
    }

    /// A model without structure claims: its derivatives take every dual pass.
    struct NoHints<M>(M);
    impl<M: StateSpace> StateSpace for NoHints<M> {
        type Scratch<S: RealField + Copy> = M::Scratch<S>;
        fn num_states(&self) -> usize {
            self.0.num_states()
        }
        fn num_inputs(&self) -> usize {
            self.0.num_inputs()
        }
        fn scratch<S: RealField + Copy>(&self) -> M::Scratch<S> {
            self.0.scratch()
        }
        fn rhs<S: RealField + Copy>(&self, s: &mut M::Scratch<S>, x: &[S], u: &[S], xd: &mut [S]) {
            self.0.rhs(s, x, u, xd)
        }
    }

    /// The Furuta robot skips the passes of its first joint's angle (cyclic: the axis is
    /// vertical) and the (u, u) and (q̇, u) pairs of its node Hessians (affine in the torque
    /// with a gain of the positions): every
    /// transcription's defect derivatives equal those of the same model without the claims.
    #[test]
    fn structure_claims_leave_the_derivatives_unchanged() {
        let furuta = furuta_system();
        assert_eq!(furuta.cyclic_states(), vec![0]);
        assert_eq!(furuta.input_gain_states(), Some(vec![0, 1]));
        let plain = NoHints(furuta.clone());
        let (nx, nu) = (4, 1);
        let mut seed = 5_u64;
        for transcription in [
            StateTranscription::MultipleShooting { substeps: 2 },
            StateTranscription::Trapezoidal,
            StateTranscription::HermiteSimpson,
        ] {
            for fixed_t in [Some(2.1), None] {
                let shape = || Shape {
                    transcription,
                    nx,
                    nu,
                    intervals: 7,
                    fixed_t,
                };
                let nv = if transcription.is_collocation() {
                    2 * (nx + nu)
                } else {
                    nx + nu
                } + usize::from(fixed_t.is_none());
                let hinted = defect_evaluator(&furuta, shape(), nv).unwrap();
                let reference = defect_evaluator(&plain, shape(), nv).unwrap();
                for _ in 0..3 {
                    let mut v: Vec<f64> = (0..nv).map(|_| uniform(&mut seed)).collect();
                    if fixed_t.is_none() {
                        v[nv - 1] = 2.0 + 0.1 * v[nv - 1];
                    }
                    let w: Vec<f64> = (0..nx).map(|_| uniform(&mut seed)).collect();
                    let (mut j1, mut j2) = (vec![0.0; nx * nv], vec![0.0; nx * nv]);
                    hinted.jacobian(&furuta, 0, &v, &mut j1);
                    reference.jacobian(&plain, 0, &v, &mut j2);
                    let (mut h1, mut h2) = (vec![0.0; nv * nv], vec![0.0; nv * nv]);
                    hinted.hessian(&furuta, 0, &v, &w, &mut h1);
                    reference.hessian(&plain, 0, &v, &w, &mut h2);
                    for (what, a, b) in [("Jacobian", &j1, &j2), ("Hessian", &h1, &h2)] {
                        let what = format!("{transcription:?} T {fixed_t:?} {what}");
                        assert_matches(&what, a, b, nv, 1e-12, 1.0);
                    }
                }
            }
        }
    }

    /// Stage-wise multiple shooting equals the dual passes through the defect — on the
    /// Furuta robot (its own derivatives of `f`) with a fixed and with a free duration, and
    /// on a toy model (dual passes of `f`) with a free one — also when the Hessian reuses the
    /// forward pass of the Jacobian at the same point and when intervals alternate. With a
    /// free duration the products of the step with the stage rates add curvature in `T`.
    #[test]
    fn stage_wise_shooting_equals_the_dual_passes() {
        let furuta = furuta_system();
        // the robot (its own derivatives of f) with a fixed and with a free duration (the last
        // block input), and a toy model (dual passes) with a free one: its 6 pairs per stage
        // are not fewer than the 6 through a defect of fixed duration
        stage_wise_shooting_case(&furuta, Some(2.6), 17);
        stage_wise_shooting_case(&furuta, None, 17);
        stage_wise_shooting_case(&Wobbly, None, 5);
    }

    fn stage_wise_shooting_case<M: StateSpace + 'static>(m: &M, fixed_t: Option<f64>, seed: u64) {
        let mut seed = seed;
        let furuta = m;
        let (nx, nu) = (m.num_states(), m.num_inputs());
        let nv = nx + nu + usize::from(fixed_t.is_none());
        let shape = || Shape {
            transcription: StateTranscription::MultipleShooting { substeps: 3 },
            nx,
            nu,
            intervals: 5,
            fixed_t,
        };
        assert!(
            point_passes(furuta).1
                < through_pairs(&known_columns(&shape(), &m.cyclic_states(), nv))
        );
        let d = defect_evaluator(furuta, shape(), nv).unwrap();
        let points: Vec<Vec<f64>> = (0..3)
            .map(|_| {
                let mut v: Vec<f64> = (0..nv).map(|_| uniform(&mut seed)).collect();
                if fixed_t.is_none() {
                    v[nv - 1] += 1.0; // a duration of 0.5 to 1.5 s
                }
                v
            })
            .collect();
        // interval k at point k % 3, Jacobian first (the Hessian then reuses its pass) or not
        for (k, jacobian_first) in [(0, true), (1, false), (2, true), (0, true), (4, false)] {
            let v = &points[k % 3];
            let w: Vec<f64> = (0..nx).map(|_| uniform(&mut seed)).collect();
            let (mut jac, mut jac_ref) = (vec![0.0; nx * nv], vec![0.0; nx * nv]);
            let (mut hess, mut hess_ref) = (vec![0.0; nv * nv], vec![0.0; nv * nv]);
            if jacobian_first {
                d.jacobian(furuta, k, v, &mut jac);
                d.hessian(furuta, k, v, &w, &mut hess);
            } else {
                d.hessian(furuta, k, v, &w, &mut hess);
                d.jacobian(furuta, k, v, &mut jac);
            }
            d.jacobian_reference(furuta, v, &mut jac_ref);
            d.hessian_reference(furuta, v, &w, &mut hess_ref);
            for (what, a, b) in [("Jacobian", &jac, &jac_ref), ("Hessian", &hess, &hess_ref)] {
                assert_matches(
                    &format!("nv {nv}, T {fixed_t:?}: interval {k} {what}"),
                    a,
                    b,
                    nv,
                    1e-12,
                    1.0,
                );
            }
        }
    }

    /// The structured collocation Jacobian and Hessian equal the dual passes through the
    /// whole defect, on a nonlinear toy model and on the Furuta pendulum's robot dynamics.
    #[test]
    fn structured_collocation_derivatives_equal_the_dual_passes() {
        let mut seed = 3_u64;
        check(&Wobbly, &mut seed);
        let furuta = furuta_system();
        check(&furuta, &mut seed);
    }
}
