//! Running costs `∫₀ᵀ L(x, u) dt` for the state-space transcriptions, as a quadrature state.
//!
//! [`WithRunningCost`] wraps a model `ẋ = f(x, u)` into `(ẋ, ℓ̇) = (f(x, u), L(x, u))`: with
//! `ℓ(0) = 0` the integral is `ℓ(T)`, a Mayer term ([`WithRunningCost::objective`]). Every
//! transcription then integrates `L` exactly as it integrates `f` — the RK4 stages of single and
//! multiple shooting, the trapezoidal rule, the Hermite–Simpson rule with its midpoint — and
//! the exact derivatives of `L` come out of the same machinery: dual passes through
//! [`StateSpace::rhs`], or, for a model that provides its own derivatives (a
//! [`crate::RobotStateSpace`]), the model's derivatives of `f` with `L`'s from dual passes.

use nalgebra::RealField;
use num_dual::{Dual64, HyperDual64};

use crate::duals::{hessian_by_pairs, jacobian_by_columns};
use crate::shooting::TerminalFunction;
use crate::spline::CostFunction;
use crate::statespace::StateSpace;

/// A running cost `L(x, u)` (per second), written once generically over the scalar like
/// [`StateSpace::rhs`].
///
/// ```
/// use bahn_ocp::RunningCost;
/// use nalgebra::RealField;
/// struct Effort; // u² + 0.1 x₁²
/// impl RunningCost for Effort {
///     fn eval<S: RealField + Copy>(&self, x: &[S], u: &[S]) -> S {
///         u[0] * u[0] + x[1] * x[1] * nalgebra::convert(0.1)
///     }
/// }
/// assert_eq!(Effort.eval(&[0.0, 2.0], &[1.0]), 1.4);
/// ```
pub trait RunningCost {
    /// `L(x, u)`. Must not allocate.
    fn eval<S: RealField + Copy>(&self, x: &[S], u: &[S]) -> S;
    /// The states `L` may read (default `None`: all of them). [`WithRunningCost`] keeps the
    /// model's [cyclic states](StateSpace::cyclic_states) outside this list cyclic, so that
    /// the transcriptions go on skipping them; a wrong list gives wrong derivatives (the
    /// claim is checked numerically only inside `[−0.5, 0.5]`, see
    /// [`crate::check_structure`]).
    ///
    /// ```
    /// use bahn_ocp::RunningCost;
    /// use nalgebra::RealField;
    /// struct ArmSpeed; // q̇₁² of a state (q₁, q₂, q̇₁, q̇₂)
    /// impl RunningCost for ArmSpeed {
    ///     fn eval<S: RealField + Copy>(&self, x: &[S], _: &[S]) -> S { x[2] * x[2] }
    ///     fn reads_states(&self) -> Option<Vec<usize>> { Some(vec![2]) }
    /// }
    /// assert_eq!(ArmSpeed.reads_states(), Some(vec![2]));
    /// ```
    fn reads_states(&self) -> Option<Vec<usize>> {
        None
    }
}

/// `model` with one more state `ℓ` (the last, index `n_x`) and `ℓ̇ = L(x, u)`: minimize
/// `∫₀ᵀ L dt` by starting `ℓ` at 0 ([`WithRunningCost::initial_state`]) and putting
/// [`WithRunningCost::objective`] (`φ = ℓ(T)`) into the specification's
/// `terminal_function`. The initial state must be given: with a free one, `ℓ(0)` is free too
/// and the objective unbounded. The wrapper claims `ℓ` and those of the model's cyclic states
/// that `L` does not read ([`RunningCost::reads_states`]) as cyclic, no input gain (`L` is in
/// general not affine in `u`), and provides derivatives when the model does.
///
/// ```
/// # use bahn_ocp::*;
/// use nalgebra::RealField;
/// struct Integrator; // ẋ = u
/// impl StateSpace for Integrator {
///     type Scratch<S: RealField + Copy> = ();
///     fn num_states(&self) -> usize { 1 }
///     fn num_inputs(&self) -> usize { 1 }
///     fn scratch<S: RealField + Copy>(&self) {}
///     fn rhs<S: RealField + Copy>(&self, _: &mut (), _: &[S], u: &[S], xd: &mut [S]) { xd[0] = u[0]; }
/// }
/// struct Lqr; // x² + u²
/// impl RunningCost for Lqr {
///     fn eval<S: RealField + Copy>(&self, x: &[S], u: &[S]) -> S { x[0] * x[0] + u[0] * u[0] }
/// }
/// let model = WithRunningCost::new(Integrator, Lqr);
/// let mut spec = StateSpaceSpec::new(model, StateTranscription::HermiteSimpson, 20, Duration::Fixed(1.0));
/// spec.initial_state = spec.model.initial_state(&[1.0]);
/// spec.terminal_function = Some(spec.model.objective());
/// spec.input_weight = 0.0;
/// let p = StateSpaceProblem::new(spec)?;
/// let r = bahn_nlp::Solver::new(&p, Default::default())?.solve(&p);
/// assert!((r.objective - 1f64.tanh()).abs() < 1e-6); // the Riccati solution: tanh(T) x(0)²
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
#[derive(Clone, Debug)]
pub struct WithRunningCost<M, L> {
    model: M,
    cost: L,
    cyclic: Vec<usize>,
}

/// The scratch of [`WithRunningCost`]: the model's and the buffers of `L`'s derivatives.
pub struct RunningScratch<M: StateSpace, S: RealField + Copy> {
    inner: M::Scratch<S>,
    /// The model's Jacobian (`n_x × (n_x + n_u)`) and Hessian (`(n_x + n_u)²`).
    jac: Vec<f64>,
    hess: Vec<f64>,
    d1: Vec<Dual64>,
    d2: Vec<HyperDual64>,
    /// `∇L` and `∇²L` (row-major).
    grad: Vec<f64>,
    hess_l: Vec<f64>,
}

impl<M: StateSpace, L: RunningCost> WithRunningCost<M, L> {
    /// Wraps `model` with the running cost `cost`.
    ///
    /// ```
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip")?;
    /// use bahn_ocp::{RunningCost, StateSpace, WithRunningCost};
    /// use nalgebra::RealField;
    /// struct ArmSpeed; // u² + q̇₁²: does not read the arm angle q₁
    /// impl RunningCost for ArmSpeed {
    ///     fn eval<S: RealField + Copy>(&self, x: &[S], u: &[S]) -> S { u[0] * u[0] + x[2] * x[2] }
    ///     fn reads_states(&self) -> Option<Vec<usize>> { Some(vec![2]) }
    /// }
    /// let m = WithRunningCost::new(bahn_ocp::furuta::system(model)?, ArmSpeed);
    /// assert_eq!(m.num_states(), 5);
    /// assert_eq!(m.cyclic_states(), vec![0, 4]); // q₁ (vertical axis) and ℓ
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn new(model: M, cost: L) -> Self {
        let nx = model.num_states();
        let reads = cost.reads_states();
        let mut cyclic: Vec<usize> = model
            .cyclic_states()
            .into_iter()
            // (a claim out of the model's range says nothing: dropped)
            .filter(|&i| i < nx && reads.as_ref().is_some_and(|r| !r.contains(&i)))
            .collect();
        cyclic.push(nx);
        Self {
            model,
            cost,
            cyclic,
        }
    }

    /// The wrapped model.
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # use nalgebra::RealField;
    /// # struct I; impl StateSpace for I { type Scratch<S: RealField + Copy> = (); fn num_states(&self) -> usize { 1 } fn num_inputs(&self) -> usize { 1 } fn scratch<S: RealField + Copy>(&self) {} fn rhs<S: RealField + Copy>(&self, _: &mut (), _: &[S], u: &[S], xd: &mut [S]) { xd[0] = u[0]; } }
    /// # struct C; impl RunningCost for C { fn eval<S: RealField + Copy>(&self, _: &[S], u: &[S]) -> S { u[0] * u[0] } }
    /// assert_eq!(WithRunningCost::new(I, C).model().num_states(), 1);
    /// ```
    pub fn model(&self) -> &M {
        &self.model
    }

    /// `(x(0), 0)`: the model's initial state with `ℓ(0) = 0`.
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # use nalgebra::RealField;
    /// # struct I; impl StateSpace for I { type Scratch<S: RealField + Copy> = (); fn num_states(&self) -> usize { 1 } fn num_inputs(&self) -> usize { 1 } fn scratch<S: RealField + Copy>(&self) {} fn rhs<S: RealField + Copy>(&self, _: &mut (), _: &[S], u: &[S], xd: &mut [S]) { xd[0] = u[0]; } }
    /// # struct C; impl RunningCost for C { fn eval<S: RealField + Copy>(&self, _: &[S], u: &[S]) -> S { u[0] * u[0] } }
    /// assert_eq!(WithRunningCost::new(I, C).initial_state(&[2.0]), vec![2.0, 0.0]);
    /// ```
    pub fn initial_state(&self, x0: &[f64]) -> Vec<f64> {
        x0.iter().copied().chain([0.0]).collect()
    }

    /// The Mayer term `φ = ℓ(T)`, which is `∫₀ᵀ L dt` when `ℓ(0) = 0`.
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # use nalgebra::RealField;
    /// # struct I; impl StateSpace for I { type Scratch<S: RealField + Copy> = (); fn num_states(&self) -> usize { 1 } fn num_inputs(&self) -> usize { 1 } fn scratch<S: RealField + Copy>(&self) {} fn rhs<S: RealField + Copy>(&self, _: &mut (), _: &[S], u: &[S], xd: &mut [S]) { xd[0] = u[0]; } }
    /// # struct C; impl RunningCost for C { fn eval<S: RealField + Copy>(&self, _: &[S], u: &[S]) -> S { u[0] * u[0] } }
    /// let phi = WithRunningCost::new(I, C).objective();
    /// assert_eq!(phi.value(&[0.3, 1.7, 2.0]), 1.7); // y = (x(T), ℓ(T), T)
    /// ```
    pub fn objective(&self) -> TerminalFunction {
        TerminalFunction::new(StateValue {
            index: self.model.num_states(),
        })
    }
}

/// `φ(y) = y[index]`.
#[derive(Debug)]
struct StateValue {
    index: usize,
}

impl CostFunction for StateValue {
    fn eval<T: num_dual::DualNum<Primitive = f64> + Copy>(&self, y: &[T]) -> T {
        y[self.index]
    }
}

impl<M: StateSpace, L: RunningCost> StateSpace for WithRunningCost<M, L> {
    type Scratch<S: RealField + Copy> = RunningScratch<M, S>;

    fn num_states(&self) -> usize {
        self.model.num_states() + 1
    }

    fn num_inputs(&self) -> usize {
        self.model.num_inputs()
    }

    fn scratch<S: RealField + Copy>(&self) -> Self::Scratch<S> {
        let (nx, nu) = (self.model.num_states(), self.model.num_inputs());
        let nz = nx + nu;
        RunningScratch {
            inner: self.model.scratch(),
            jac: vec![0.0; nx * nz],
            hess: vec![0.0; nz * nz],
            d1: vec![Dual64::from(0.0); nz],
            d2: vec![HyperDual64::from(0.0); nz],
            grad: vec![0.0; nz],
            hess_l: vec![0.0; nz * nz],
        }
    }

    fn rhs<S: RealField + Copy>(
        &self,
        scratch: &mut Self::Scratch<S>,
        x: &[S],
        u: &[S],
        xdot: &mut [S],
    ) {
        let nx = self.model.num_states();
        self.model
            .rhs(&mut scratch.inner, &x[..nx], u, &mut xdot[..nx]);
        xdot[nx] = self.cost.eval(&x[..nx], u);
    }

    fn cyclic_states(&self) -> Vec<usize> {
        self.cyclic.clone()
    }

    fn provides_derivatives(&self) -> bool {
        self.model.provides_derivatives()
    }

    /// The model's Jacobian with a zero column for `ℓ`, and `∇L` (`n_x + n_u` dual passes) as
    /// the last row.
    fn rhs_jacobian(
        &self,
        scratch: &mut Self::Scratch<f64>,
        x: &[f64],
        u: &[f64],
        xdot: &mut [f64],
        jac: &mut [f64],
    ) {
        let (nx, nu) = (self.model.num_states(), self.model.num_inputs());
        let (nz, nza) = (nx + nu, nx + 1 + nu);
        let s = scratch;
        self.model
            .rhs_jacobian(&mut s.inner, &x[..nx], u, &mut xdot[..nx], &mut s.jac);
        jac[..(nx + 1) * nza].fill(0.0);
        for r in 0..nx {
            for c in 0..nz {
                let ca = if c < nx { c } else { c + 1 };
                jac[r * nza + ca] = s.jac[r * nz + c];
            }
        }
        for (d, &v) in s.d1.iter_mut().zip(x[..nx].iter().chain(u)) {
            *d = Dual64::from(v);
        }
        let mut out = [Dual64::from(0.0)];
        jacobian_by_columns(&mut s.d1[..], &mut out, &mut s.grad, |v, o| {
            o[0] = self.cost.eval(&v[..nx], &v[nx..]);
        });
        xdot[nx] = if nz == 0 {
            self.cost.eval(&x[..nx], u)
        } else {
            out[0].re
        };
        for c in 0..nz {
            let ca = if c < nx { c } else { c + 1 };
            jac[nx * nza + ca] = s.grad[c];
        }
    }

    /// The model's weighted Hessian with a zero row and column for `ℓ`, plus the weight of
    /// `ℓ̇` times `∇²L` (`(n_x + n_u)(n_x + n_u + 1)/2` hyper-dual passes).
    fn rhs_hessian(
        &self,
        scratch: &mut Self::Scratch<f64>,
        x: &[f64],
        u: &[f64],
        weights: &[f64],
        hess: &mut [f64],
    ) {
        let (nx, nu) = (self.model.num_states(), self.model.num_inputs());
        let (nz, nza) = (nx + nu, nx + 1 + nu);
        let s = scratch;
        hess[..nza * nza].fill(0.0);
        let at = |c: usize| if c < nx { c } else { c + 1 };
        if weights[..nx].iter().any(|&w| w != 0.0) {
            self.model
                .rhs_hessian(&mut s.inner, &x[..nx], u, &weights[..nx], &mut s.hess);
            for r in 0..nz {
                for c in 0..nz {
                    hess[at(r) * nza + at(c)] = s.hess[r * nz + c];
                }
            }
        }
        let w = weights[nx];
        if w == 0.0 {
            return;
        }
        for (d, &v) in s.d2.iter_mut().zip(x[..nx].iter().chain(u)) {
            *d = HyperDual64::from(v);
        }
        let mut out = [HyperDual64::from(0.0)];
        hessian_by_pairs(&mut s.d2[..], &mut out, &[w], &mut s.hess_l, |v, o| {
            o[0] = self.cost.eval(&v[..nx], &v[nx..]);
        });
        for r in 0..nz {
            for c in 0..nz {
                hess[at(r) * nza + at(c)] += s.hess_l[r * nz + c];
            }
        }
    }

    fn reserve_points(&self, scratch: &mut Self::Scratch<f64>, points: usize) {
        self.model.reserve_points(&mut scratch.inner, points);
    }
}
