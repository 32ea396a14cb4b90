//! B-spline collocation (thesis (4.2.4)): every joint trajectory is a clamped B-spline over
//! normalized time `τ = t/T`; the decision variables are its control points and, when free,
//! the duration `T`.
//!
//! * Limits on `q` are bounds on the control points, limits on `q̇, q̈, q⃛` rows on the control
//!   points of the derivative splines (2.2.7) divided by `T^k`. By the convex-hull property they
//!   hold on the whole trajectory, not only at sample points.
//! * Torque, motor-torque and work-space limits are rows at check points `τ_j`
//!   ([`PointTerm`]s), boundary conditions rows at `τ = 1` (and at `τ = 0` when the start is
//!   not a rest).
//! * A rest boundary `q = q₀, q̇ = … = q^(p−1) = 0` fixes the first (last) `p` control points
//!   to `q₀`; they are eliminated from the variables.
//! * Variables: the free control points, control-point index major and joint index fastest,
//!   then `T` (when free). Rows: derivative control-point rows (velocity, acceleration, jerk;
//!   control point major, joint fastest), then each path constraint over all check points
//!   (check point major), then the terminal rows, then the initial rows.
//!
//! All derivatives are exact: analytic for the control-point rows and the pseudo-energy, and
//! by their structure for the point terms (adjoint RNEA for torques, the kinematic Jacobian
//! and its Hessian for tip positions, num-dual for tip velocities; see [`point`]).
//!
//! [`point`]: crate::point

use std::cell::RefCell;
use std::sync::Arc;

use bahn_bspline::{BSpline, BasisScratch, KnotVector};
use bahn_dynamics::DynamicModel;
use bahn_kinematics::KinematicModel;
use bahn_nlp::dual::num_dual::{Dual64, DualNum, HyperDual64};
use bahn_nlp::dual::{hessian_by_pairs, jacobian_by_columns};
use bahn_nlp::{NlpError, Problem};

use crate::error::{OcpError, Result};
use crate::pattern::Pattern;
use crate::point::{PointDerivatives, PointTerm, evaluator};
use crate::trajectory::Trajectory;

/// Spline resolution of the transcription.
///
/// ```
/// let g = bahn_ocp::SplineGrid::default();
/// assert_eq!((g.degree, g.n_control_points, g.n_check_points), (3, 20, 50));
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct SplineGrid {
    /// Polynomial degree `p` (default 3).
    pub degree: usize,
    /// Control points per joint, `N_CP` (default 20).
    pub n_control_points: usize,
    /// Uniform check points `τ_j = j/(N_ch − 1)` for the path constraints (default 50): 0
    /// (none) or at least 2. 0 is accepted only if the path constraints are imposed elsewhere
    /// ([`SplineSpec::extra_check_points`]) or there are none; otherwise
    /// [`SplineProblem::new`] rejects it, as they would never be imposed.
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// let grid = SplineGrid { n_check_points: 0, ..Default::default() };
    /// // no path constraints: no check points needed
    /// SplineProblem::new(SplineSpec { grid: grid.clone(), ..SplineSpec::new(model.clone()) })?;
    /// let torque = PointConstraint::symmetric(PointTerm::JointTorque, vec![10.0; 4]);
    /// let spec = SplineSpec { grid, path: vec![torque], ..SplineSpec::new(model) };
    /// assert!(matches!(
    ///     SplineProblem::new(spec),
    ///     Err(OcpError::InvalidSetting { name: "n_check_points", .. })
    /// ));
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub n_check_points: usize,
}

impl Default for SplineGrid {
    fn default() -> Self {
        Self {
            degree: 3,
            n_control_points: 20,
            n_check_points: 50,
        }
    }
}

/// Duration of the motion. A free `T` never exceeds `upper`: a motion that needs longer
/// (limits too tight for it) makes the problem infeasible, and an objective that prefers slow
/// motions (the pseudo-energy) ends with `T = upper`, reported by
/// [`SplineProblem::duration_at_upper_bound`]. [`SplineSpec::new`] sets `T ∈ [0.05, 10]` s.
///
/// ```
/// let d = bahn_ocp::Duration::Free { initial: 1.0, lower: 0.05, upper: 5.0 };
/// assert!(matches!(d, bahn_ocp::Duration::Free { .. }));
/// ```
#[derive(Clone, Debug, PartialEq)]
pub enum Duration {
    /// `T` is a variable with bounds (s).
    Free {
        /// Initial guess (s).
        initial: f64,
        /// Lower bound (s), > 0.
        lower: f64,
        /// Upper bound (s).
        upper: f64,
    },
    /// `T` is fixed (s).
    Fixed(f64),
}

impl Duration {
    /// `(initial, lower, upper)` in s (all three `T` for a fixed duration) after checking
    /// them: a fixed `T` finite and > 0; a free one with `0 < lower < ∞`, `upper ≥ lower`
    /// (`+∞` allowed) and `initial` finite in `[lower, upper]`. The error names the bound and
    /// its value.
    pub(crate) fn checked(&self) -> Result<(f64, f64, f64)> {
        let bad = |name, value, reason| {
            Err(OcpError::InvalidSetting {
                name,
                value,
                reason,
            })
        };
        match *self {
            Duration::Fixed(t) if !(t > 0.0 && t.is_finite()) => {
                bad("duration", t, "a fixed duration must be finite and > 0 (s)")
            }
            Duration::Fixed(t) => Ok((t, t, t)),
            Duration::Free { lower, .. } if !(lower > 0.0 && lower.is_finite()) => {
                bad("Duration::Free lower", lower, "must be finite and > 0 (s)")
            }
            Duration::Free { lower, upper, .. } if !(upper >= lower) => bad(
                "Duration::Free upper",
                upper,
                "must be ≥ lower (s; +∞ for no upper bound)",
            ),
            Duration::Free {
                initial,
                lower,
                upper,
            } if !(initial.is_finite() && lower <= initial && initial <= upper) => bad(
                "Duration::Free initial",
                initial,
                "must be finite and within [lower, upper] (s)",
            ),
            Duration::Free {
                initial,
                lower,
                upper,
            } => Ok((initial, lower, upper)),
        }
    }
}

/// A boundary of the motion.
///
/// ```
/// let b = bahn_ocp::Boundary::Rest(vec![0.0, 1.0]);
/// assert!(matches!(b, bahn_ocp::Boundary::Rest(_)));
/// ```
#[derive(Clone, Debug, PartialEq)]
pub enum Boundary {
    /// No condition through the control points (use terminal [`PointConstraint`]s).
    Free,
    /// At rest at the given joint position: `q = q₀` and all derivatives up to order `p − 1`
    /// zero (fixes `p` end control points). Needs degree `p ≥ 2` (degree 1 is rejected: it
    /// would fix `q` alone, and `q̇` would jump at the boundary).
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// let spec = SplineSpec {
    ///     grid: SplineGrid { degree: 1, ..Default::default() },
    ///     start: Boundary::Rest(vec![0.0; 4]),
    ///     ..SplineSpec::new(model)
    /// };
    /// assert!(matches!(SplineProblem::new(spec), Err(OcpError::InvalidSetting { name: "degree", .. })));
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    Rest(Vec<f64>),
}

/// Symmetric joint-space limits, per joint; an empty vector means "no limit of this order"
/// and an infinite entry no limit on that joint. Position limits become control-point bounds
/// (a rest position must lie within them), the others rows on the derivative control points
/// (SI units: rad, rad/s, rad/s², rad/s³, or m for prismatic joints); a limit of an order
/// above the spline degree is rejected (that derivative is a pulse at the knots).
///
/// ```
/// let l = bahn_ocp::JointLimits { velocity: vec![2.0; 4], ..Default::default() };
/// assert!(l.jerk.is_empty());
/// ```
#[derive(Clone, Debug, Default, PartialEq)]
pub struct JointLimits {
    /// Lower position limits.
    pub position_lower: Vec<f64>,
    /// Upper position limits.
    pub position_upper: Vec<f64>,
    /// `|q̇| ≤ velocity`.
    pub velocity: Vec<f64>,
    /// `|q̈| ≤ acceleration`.
    pub acceleration: Vec<f64>,
    /// `|q⃛| ≤ jerk`.
    pub jerk: Vec<f64>,
}

impl JointLimits {
    /// The position and velocity limits of `model`'s joints, as its URDF `<limit>` gives them
    /// (rad, rad/s, or m, m/s for prismatic joints; `±∞` where there are none: a continuous
    /// joint, a joint without `<limit>`); no acceleration and jerk limits — set those with
    /// struct update syntax. The URDF's effort limits are torques, imposed at the check
    /// points: `PointConstraint::symmetric(PointTerm::JointTorque, model.effort_limits())`.
    ///
    /// # Errors
    /// A velocity limit of 0, which would forbid the joint to move
    /// ([`OcpError::JointLimit`] naming the joint; a URDF `velocity="0"`).
    ///
    /// ```
    /// # let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/ur5e.urdf");
    /// let robot = bahn_kinematics::KinematicModel::from_urdf_file(urdf, "world", "tool0")?;
    /// let limits = bahn_ocp::JointLimits {
    ///     acceleration: vec![10.0; 6], // rad/s², chosen here
    ///     ..bahn_ocp::JointLimits::from_model(&robot)?
    /// };
    /// assert_eq!(limits.velocity, robot.velocity_limits()); // π rad/s for every joint
    /// assert_eq!(limits.position_bounds(2), (-std::f64::consts::PI, std::f64::consts::PI));
    /// assert!(limits.jerk.is_empty());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn from_model(model: &KinematicModel) -> Result<Self> {
        let velocity = model.velocity_limits();
        if let Some((joint, &value)) = model
            .joints()
            .iter()
            .zip(&velocity)
            .find(|&(_, &v)| !(v > 0.0))
        {
            return Err(OcpError::JointLimit {
                joint: joint.name.clone(),
                limit: "velocity",
                value,
                reason: "must be > 0 (0 would keep the joint still); set JointLimits::velocity \
                         by hand or fix the URDF",
            });
        }
        Ok(Self {
            position_lower: model.lower_limits(),
            position_upper: model.upper_limits(),
            velocity,
            acceleration: Vec::new(),
            jerk: Vec::new(),
        })
    }

    /// The position limits `(lower, upper)` of joint `i`, `(−∞, ∞)` where none are given.
    ///
    /// ```
    /// let l = bahn_ocp::JointLimits { position_lower: vec![-1.0], position_upper: vec![2.0], ..Default::default() };
    /// assert_eq!(l.position_bounds(0), (-1.0, 2.0));
    /// assert_eq!(l.position_bounds(1), (f64::NEG_INFINITY, f64::INFINITY));
    /// ```
    pub fn position_bounds(&self, i: usize) -> (f64, f64) {
        (
            self.position_lower
                .get(i)
                .copied()
                .unwrap_or(f64::NEG_INFINITY),
            self.position_upper.get(i).copied().unwrap_or(f64::INFINITY),
        )
    }

    /// The limits of derivative order `k` (1 = velocity, 2 = acceleration, 3 = jerk).
    ///
    /// ```
    /// let l = bahn_ocp::JointLimits { acceleration: vec![10.0], ..Default::default() };
    /// assert_eq!(l.of_order(2), &[10.0]);
    /// assert!(l.of_order(1).is_empty());
    /// ```
    pub fn of_order(&self, k: usize) -> &[f64] {
        match k {
            1 => &self.velocity,
            2 => &self.acceleration,
            3 => &self.jerk,
            _ => &[],
        }
    }
}

/// A constraint `lower ≤ term ≤ upper` (one bound pair per output of the term).
///
/// ```
/// use bahn_ocp::{PointConstraint, PointTerm};
/// let c = PointConstraint::new(PointTerm::JointAcceleration, vec![0.0; 2], vec![0.0; 2]);
/// assert_eq!(c.lower.len(), 2);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct PointConstraint {
    /// The function of the state.
    pub term: PointTerm,
    /// Lower bounds (may be −∞).
    pub lower: Vec<f64>,
    /// Upper bounds (may be +∞).
    pub upper: Vec<f64>,
}

impl PointConstraint {
    /// A constraint with the given bounds.
    ///
    /// ```
    /// use bahn_ocp::{PointConstraint, PointTerm};
    /// let c = PointConstraint::new(PointTerm::TipVelocity { axis: 1 }, vec![0.2], vec![0.2]);
    /// assert_eq!(c.upper, vec![0.2]);
    /// ```
    pub fn new(term: PointTerm, lower: Vec<f64>, upper: Vec<f64>) -> Self {
        Self { term, lower, upper }
    }

    /// `term = value` (equality).
    ///
    /// ```
    /// use bahn_ocp::{PointConstraint, PointTerm};
    /// let c = PointConstraint::equal(PointTerm::JointAcceleration, vec![0.0; 3]);
    /// assert_eq!(c.lower, c.upper);
    /// ```
    pub fn equal(term: PointTerm, value: Vec<f64>) -> Self {
        Self {
            term,
            lower: value.clone(),
            upper: value,
        }
    }

    /// `|term| ≤ limit`, per output (`limit ≥ 0`, in the term's SI unit; `+∞` for none). A
    /// negative limit is rejected by [`SplineProblem::new`] with that limit as the value.
    ///
    /// ```
    /// use bahn_ocp::{PointConstraint, PointTerm};
    /// let c = PointConstraint::symmetric(PointTerm::MotorTorque, vec![0.3, 0.1]);
    /// assert_eq!(c.lower, vec![-0.3, -0.1]);
    /// ```
    pub fn symmetric(term: PointTerm, limit: Vec<f64>) -> Self {
        Self {
            term,
            lower: limit.iter().map(|l| -l).collect(),
            upper: limit,
        }
    }
}

/// A weighted least-squares cost on the outputs of a [`PointTerm`]:
/// `Σ_o weights_o (out_o − target_o)²` (units: those of `weights` times the output squared).
///
/// Used by [`Objective::integral`] (integrated over time, `∫₀ᵀ … dt`) and
/// [`Objective::terminal`] (a Mayer term at `t = T`). Cost terms may not read problem
/// parameters (put a parametric target into a constraint instead).
///
/// ```
/// use bahn_ocp::{CostTerm, PointTerm};
/// let c = CostTerm::new(PointTerm::JointTorque, vec![1.0; 4]);
/// assert_eq!(c.target, vec![0.0; 4]);
/// let c = CostTerm::new(PointTerm::JointPosition, vec![10.0; 2]).with_target(vec![0.5, -0.5]);
/// assert_eq!(c.target[1], -0.5);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct CostTerm {
    /// The function of the state whose outputs are penalized.
    pub term: PointTerm,
    /// Non-negative weight per output.
    pub weights: Vec<f64>,
    /// Target value per output (default zero).
    pub target: Vec<f64>,
}

impl CostTerm {
    /// `Σ_o weights_o out_o²` (zero targets).
    ///
    /// ```
    /// let c = bahn_ocp::CostTerm::new(bahn_ocp::PointTerm::JointVelocity, vec![1.0; 3]);
    /// assert_eq!(c.weights.len(), 3);
    /// ```
    pub fn new(term: PointTerm, weights: Vec<f64>) -> Self {
        let target = vec![0.0; weights.len()];
        Self {
            term,
            weights,
            target,
        }
    }

    /// The same cost about `target` instead of zero.
    ///
    /// ```
    /// use bahn_ocp::{CostTerm, PointTerm};
    /// let c = CostTerm::new(PointTerm::JointPosition, vec![1.0]).with_target(vec![0.3]);
    /// assert_eq!(c.target, vec![0.3]);
    /// ```
    pub fn with_target(mut self, target: Vec<f64>) -> Self {
        self.target = target;
        self
    }
}

/// The largest number of inputs of a [`CostFunction`] (the summed outputs of its terms).
///
/// ```
/// assert!(bahn_ocp::MAX_COST_INPUTS >= 3 * bahn_ocp::MAX_DOF);
/// ```
pub const MAX_COST_INPUTS: usize = 32;

/// A user-written cost `φ(y)` of the stacked outputs `y` of some [`PointTerm`]s, written once
/// generically over the scalar type: the transcription evaluates it with `f64` for values and
/// with num-dual's (hyper-)dual numbers for its exact gradient and Hessian (`|y|` + `|y|(|y|+1)/2`
/// passes, `|y| ≤` [`MAX_COST_INPUTS`]). Used through [`CustomCost`] as a Lagrange
/// ([`Objective::custom_integral`]) or Mayer ([`Objective::custom_terminal`]) term. `φ` should be
/// twice continuously differentiable; its units are those of the objective (per second when
/// integrated).
///
/// ```
/// use bahn_ocp::CostFunction;
/// use bahn_nlp::dual::num_dual::DualNum;
/// /// `Σ log(cosh(y))`: quadratic near zero, linear for large |y| (a smooth ℓ1 penalty).
/// #[derive(Debug)]
/// struct LogCosh;
/// impl CostFunction for LogCosh {
///     fn eval<T: DualNum<Primitive = f64> + Copy>(&self, y: &[T]) -> T {
///         y.iter().fold(T::zero(), |s, &v| s + v.cosh().ln())
///     }
/// }
/// assert!((LogCosh.eval(&[0.5_f64]) - 0.5_f64.cosh().ln()).abs() < 1e-15);
/// ```
pub trait CostFunction: core::fmt::Debug + Send + Sync + 'static {
    /// `φ(y)` for the stacked outputs `y` of the cost's terms, in their order.
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, y: &[T]) -> T;
}

/// Object-safe form of a [`CostFunction`] (`|y| ≤ MAX_COST_INPUTS`, checked by
/// [`SplineProblem::new`]): the value; the value with the gradient (`|y|` dual passes); the
/// Hessian (row-major `|y| × |y|`, `|y|(|y|+1)/2` hyper-dual passes).
pub(crate) trait ErasedCost: core::fmt::Debug + Send + Sync {
    fn value(&self, y: &[f64]) -> f64;
    fn gradient(&self, y: &[f64], grad: &mut [f64]) -> f64;
    fn hessian(&self, y: &[f64], hess: &mut [f64]);
}

impl<C: CostFunction> ErasedCost for C {
    fn value(&self, y: &[f64]) -> f64 {
        self.eval(y)
    }

    fn gradient(&self, y: &[f64], grad: &mut [f64]) -> f64 {
        debug_assert!(y.len() <= MAX_COST_INPUTS);
        let m = y.len().min(MAX_COST_INPUTS);
        let mut x = [Dual64::from_re(0.0); MAX_COST_INPUTS];
        for k in 0..m {
            x[k] = Dual64::from_re(y[k]);
        }
        let mut out = [Dual64::from_re(0.0)];
        jacobian_by_columns(&mut x[..m], &mut out, &mut grad[..m], |x, o| {
            o[0] = self.eval(x)
        });
        out[0].re
    }

    fn hessian(&self, y: &[f64], hess: &mut [f64]) {
        debug_assert!(y.len() <= MAX_COST_INPUTS);
        let m = y.len().min(MAX_COST_INPUTS);
        let mut x = [HyperDual64::from_re(0.0); MAX_COST_INPUTS];
        for k in 0..m {
            x[k] = HyperDual64::from_re(y[k]);
        }
        let mut out = [HyperDual64::from_re(0.0)];
        hessian_by_pairs(&mut x[..m], &mut out, &[1.0], &mut hess[..m * m], |x, o| {
            o[0] = self.eval(x)
        });
    }
}

/// A [`CostFunction`] applied to the stacked outputs of `terms` (see [`Objective`]). Cost terms
/// may not read problem parameters, as for [`CostTerm`].
///
/// ```
/// use bahn_ocp::{CostFunction, CustomCost, PointTerm};
/// use bahn_nlp::dual::num_dual::DualNum;
/// #[derive(Debug)]
/// struct Quartic;
/// impl CostFunction for Quartic {
///     fn eval<T: DualNum<Primitive = f64> + Copy>(&self, y: &[T]) -> T {
///         y.iter().fold(T::zero(), |s, &v| s + v.powi(4))
///     }
/// }
/// let c = CustomCost::new(vec![PointTerm::JointAcceleration], Quartic);
/// assert_eq!(c.terms.len(), 1);
/// assert_eq!(c.value(&[1.0, 2.0]), 17.0);
/// ```
#[derive(Clone, Debug)]
pub struct CustomCost {
    /// The functions of the state whose stacked outputs are the cost's inputs.
    pub terms: Vec<PointTerm>,
    function: Arc<dyn ErasedCost>,
}

impl CustomCost {
    /// `function` of the stacked outputs of `terms`.
    ///
    /// ```
    /// # use bahn_ocp::{CostFunction, CustomCost, PointTerm};
    /// # use bahn_nlp::dual::num_dual::DualNum;
    /// # #[derive(Debug)] struct Sq;
    /// # impl CostFunction for Sq { fn eval<T: DualNum<Primitive = f64> + Copy>(&self, y: &[T]) -> T { y[0] * y[0] } }
    /// let c = CustomCost::new(vec![PointTerm::JointPosition], Sq);
    /// assert_eq!(c.value(&[3.0]), 9.0);
    /// ```
    pub fn new<C: CostFunction>(terms: Vec<PointTerm>, function: C) -> Self {
        Self {
            terms,
            function: Arc::new(function),
        }
    }

    /// `φ(y)` at the stacked term outputs `y`.
    ///
    /// ```
    /// # use bahn_ocp::{CostFunction, CustomCost, PointTerm};
    /// # use bahn_nlp::dual::num_dual::DualNum;
    /// # #[derive(Debug)] struct Sum;
    /// # impl CostFunction for Sum { fn eval<T: DualNum<Primitive = f64> + Copy>(&self, y: &[T]) -> T { y[0] + y[1] } }
    /// assert_eq!(CustomCost::new(vec![], Sum).value(&[1.0, 2.0]), 3.0);
    /// ```
    pub fn value(&self, y: &[f64]) -> f64 {
        self.function.value(y)
    }
}

impl PartialEq for CustomCost {
    /// The same terms and the same function object.
    fn eq(&self, other: &Self) -> bool {
        self.terms == other.terms && Arc::ptr_eq(&self.function, &other.function)
    }
}

/// The objective
/// `w_T T + w_E J_E + ∫₀ᵀ Σ_c cost_c(t) dt + Σ_c terminal_c(T)`:
///
/// * the duration `T` with weight `time` (1/s);
/// * the pseudo-energy `J_E = Σ_i Σ_k (Q_ik/T)²` of the velocity control points `Q_ik / T`
///   (rad/s; thesis Example 4.4) with weight `pseudo_energy` (s²/rad²);
/// * Lagrange terms [`CostTerm`]s integrated over time, e.g. `∫ τᵀτ dt` with
///   [`PointTerm::JointTorque`] and unit weights. The integral is `T ∫₀¹ … dτ` by
///   Gauss–Legendre quadrature with `quadrature_nodes` nodes on every knot span (exact for
///   polynomial integrands of degree `2·quadrature_nodes − 1`, e.g. `∫ q̈ᵀq̈ dt` of cubic
///   splines with 2 nodes; torques are not polynomial, so it is an approximation there);
/// * Mayer terms [`CostTerm`]s at `t = T`;
/// * user-written Lagrange and Mayer terms [`CustomCost`]s (`custom_integral`,
///   `custom_terminal`), integrated and evaluated the same way.
///
/// Weighted sums such as (4.2.5a) set several.
///
/// ```
/// let o = bahn_ocp::Objective::minimum_time();
/// assert_eq!((o.time, o.pseudo_energy), (1.0, 0.0));
/// let o = bahn_ocp::Objective::minimum_torque_squared(4);
/// assert_eq!(o.integral.len(), 1);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Objective {
    /// Weight of `T` (1/s).
    pub time: f64,
    /// Weight of `J_E` (s²/rad²).
    pub pseudo_energy: f64,
    /// Integrated costs `∫₀ᵀ cost(t) dt`.
    pub integral: Vec<CostTerm>,
    /// Mayer costs at `t = T`.
    pub terminal: Vec<CostTerm>,
    /// Integrated user-written costs `∫₀ᵀ φ(y(t)) dt`.
    pub custom_integral: Vec<CustomCost>,
    /// User-written Mayer costs `φ(y(T))`.
    pub custom_terminal: Vec<CustomCost>,
    /// Gauss–Legendre nodes per knot span for `integral` and `custom_integral` (1..=10,
    /// default 3).
    pub quadrature_nodes: usize,
}

impl Default for Objective {
    /// No cost at all (every weight zero), 3 quadrature nodes.
    ///
    /// ```
    /// let o = bahn_ocp::Objective::default();
    /// assert_eq!((o.time, o.quadrature_nodes), (0.0, 3));
    /// ```
    fn default() -> Self {
        Self {
            time: 0.0,
            pseudo_energy: 0.0,
            integral: Vec::new(),
            terminal: Vec::new(),
            custom_integral: Vec::new(),
            custom_terminal: Vec::new(),
            quadrature_nodes: 3,
        }
    }
}

impl Objective {
    /// `min T`.
    ///
    /// ```
    /// assert_eq!(bahn_ocp::Objective::minimum_time().time, 1.0);
    /// ```
    pub fn minimum_time() -> Self {
        Self {
            time: 1.0,
            ..Self::default()
        }
    }

    /// `min J_E`.
    ///
    /// ```
    /// assert_eq!(bahn_ocp::Objective::minimum_energy().pseudo_energy, 1.0);
    /// ```
    pub fn minimum_energy() -> Self {
        Self {
            pseudo_energy: 1.0,
            ..Self::default()
        }
    }

    /// `min ∫₀ᵀ τᵀτ dt` (N² m² s) for a robot with `dof` joints: joint torques including
    /// friction and reflected rotor inertia.
    ///
    /// ```
    /// let o = bahn_ocp::Objective::minimum_torque_squared(2);
    /// assert_eq!(o.integral[0].weights, vec![1.0, 1.0]);
    /// ```
    pub fn minimum_torque_squared(dof: usize) -> Self {
        Self {
            integral: vec![CostTerm::new(PointTerm::JointTorque, vec![1.0; dof])],
            ..Self::default()
        }
    }
}

/// The complete description of a B-spline collocation problem; [`SplineProblem::new`] checks
/// it and builds the NLP.
///
/// ```
/// # use bahn_ocp::*;
/// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
/// let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
/// let spec = SplineSpec {
///     start: Boundary::Rest(vec![0.0; 4]),
///     end: Boundary::Rest(vec![0.5; 4]),
///     limits: JointLimits { velocity: vec![2.0; 4], acceleration: vec![20.0; 4], ..Default::default() },
///     ..SplineSpec::new(model)
/// };
/// let problem = SplineProblem::new(spec)?;
/// assert_eq!(bahn_nlp::Problem::num_variables(&problem), 4 * 14 + 1);
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
#[derive(Clone, Debug)]
pub struct SplineSpec {
    /// The robot (kinematics, inertias, drives).
    pub model: DynamicModel,
    /// Spline resolution.
    pub grid: SplineGrid,
    /// Duration (default free in [0.05, 10] s, initial 1 s: motions longer than 10 s need a
    /// larger `upper`, see [`Duration`]).
    pub duration: Duration,
    /// Start boundary (default free).
    pub start: Boundary,
    /// End boundary (default free).
    pub end: Boundary,
    /// Joint limits (default none).
    pub limits: JointLimits,
    /// Constraints at the check points (default none).
    pub path: Vec<PointConstraint>,
    /// Constraints at `τ = 1`.
    pub terminal: Vec<PointConstraint>,
    /// Constraints at `τ = 0`.
    pub initial: Vec<PointConstraint>,
    /// Objective (default minimum time).
    pub objective: Objective,
    /// Nominal parameter values (read by [`PointTerm::TipPosition`]).
    pub parameters: Vec<f64>,
    /// Extra check points `τ ∈ [0, 1]` on top of the uniform ones (added by refinement);
    /// each at an instant of its own (no two check points within 1e-12).
    pub extra_check_points: Vec<f64>,
    /// Relative back-off of the path rows' inequality bounds at every check point (default
    /// 0; set by refinement, [`crate::RefineSettings::back_off`]): an upper bound `b` becomes
    /// `b − δ s`, a lower one `b + δ s`, with `s = L` for a symmetric limit `±L` and
    /// `s = max(1, |b|)` otherwise (the verifier's relative scale), so that a row's bulges
    /// between check points up to `δ` stay within the true limit. Equality rows keep theirs.
    /// The verifier always checks the true limits.
    pub path_back_off: f64,
}

impl SplineSpec {
    /// Defaults for `model`: the default grid, free `T ∈ [0.05, 10]` s (initial 1 s), free
    /// boundaries, no limits, minimum time.
    ///
    /// The 10 s cap is a bound of the problem: a motion that needs longer under its limits has
    /// no solution within it (the solve does not end [`bahn_nlp::SolveStatus::Solved`]), and a
    /// plan whose `T` stops at the cap — or a failed solve's last iterate — is flagged by
    /// [`SplineProblem::duration_at_upper_bound`]. Set `duration` for longer motions, e.g.
    /// `Duration::Free { initial: 5.0, lower: 0.05, upper: 60.0 }` (s).
    ///
    /// ```
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// let spec = bahn_ocp::SplineSpec::new(model);
    /// assert!(spec.path.is_empty());
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn new(model: DynamicModel) -> Self {
        Self {
            model,
            grid: SplineGrid::default(),
            duration: Duration::Free {
                initial: 1.0,
                lower: 0.05,
                upper: 10.0,
            },
            start: Boundary::Free,
            end: Boundary::Free,
            limits: JointLimits::default(),
            path: Vec::new(),
            terminal: Vec::new(),
            initial: Vec::new(),
            objective: Objective::minimum_time(),
            parameters: Vec::new(),
            extra_check_points: Vec::new(),
            path_back_off: 0.0,
        }
    }
}

/// The bounds `(lo, hi)` of a path row backed off by `delta` (relative, on the verifier's
/// scale, see [`SplineSpec::path_back_off`]); equality rows, and rows whose bounds would
/// cross, keep theirs.
fn backed_off(lo: f64, hi: f64, delta: f64) -> (f64, f64) {
    if !(delta > 0.0) || !(lo < hi) {
        return (lo, hi);
    }
    let symmetric = lo == -hi && hi.is_finite();
    let scale = |b: f64| if symmetric { b.abs() } else { b.abs().max(1.0) };
    let hi2 = if hi.is_finite() {
        hi - delta * scale(hi)
    } else {
        hi
    };
    let lo2 = if lo.is_finite() {
        lo + delta * scale(lo)
    } else {
        lo
    };
    if lo2 < hi2 { (lo2, hi2) } else { (lo, hi) }
}

/// One evaluation site: a `τ` with its terms, basis weights, local variables and the places
/// of its rows and derivative entries.
#[derive(Clone, Debug)]
struct Site {
    tau: f64,
    /// First control point with non-zero weight.
    first: usize,
    /// Basis weights `b[a][r]`, order `a = 0..3`, `r = 0..=p`, flattened `a*(p+1) + r`.
    basis: Vec<f64>,
    terms: Vec<PointTerm>,
    /// Global row of every output.
    rows: Vec<usize>,
    /// Local variables: `(r, i)` control point offset and joint; `usize::MAX` marks `T`.
    local: Vec<(usize, usize)>,
    /// Global variable index of each local variable.
    vars: Vec<usize>,
    /// Offset of this site's Jacobian values (row-major `outputs × local`).
    jac_offset: usize,
    /// Global Hessian index of every local lower pair `(u ≥ v)`, packed row-major.
    hess_index: Vec<usize>,
}

#[derive(Clone, Copy, Debug)]
struct BoxRow {
    order: usize,
    joint: usize,
    /// Index of the derivative control point.
    index: usize,
    /// `k + 1` coefficients on `P_{index..=index+k}`.
    coeff: [f64; 4],
    /// Jacobian value offset: one entry per variable control point, then `T` if free.
    jac_offset: usize,
    /// Hessian indices: `(P_r, T)` for each variable control point, then `(T, T)`.
    hess_offset: usize,
}

/// A site of the objective: quadrature node of an integral (`quadrature = Some(c)`, the cost
/// is `c T Σ w (out − target)²`) or the Mayer site at `τ = 1` (`None`, `Σ w (out − target)²`).
/// A user-written site (`function = Some`) has the cost `φ(out)` instead (its `weights` and
/// `targets` are zero and only give the number of outputs).
#[derive(Clone, Debug)]
struct CostSite {
    site: Site,
    weights: Vec<f64>,
    targets: Vec<f64>,
    quadrature: Option<f64>,
    function: Option<Arc<dyn ErasedCost>>,
}

#[derive(Debug)]
struct Scratch {
    /// Gradient of one cost site in `z`.
    gz: Vec<f64>,
    ctrl: Vec<f64>,
    z: Vec<f64>,
    out: Vec<f64>,
    jac: Vec<f64>,
    hess: Vec<f64>,
    weights: Vec<f64>,
    g_loc: Vec<f64>,
    /// Gradient and Hessian of a user-written cost in its inputs.
    phi_grad: Vec<f64>,
    phi_hess: Vec<f64>,
}

/// A B-spline collocation problem: implements [`bahn_nlp::Problem`] (with the parametric
/// derivatives for sensitivities) and turns solutions into [`Trajectory`]s.
///
/// ```
/// # use bahn_ocp::*;
/// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
/// let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
/// let spec = SplineSpec {
///     start: Boundary::Rest(vec![0.0; 4]),
///     end: Boundary::Rest(vec![0.5, 0.0, 0.0, 0.0]),
///     limits: JointLimits { velocity: vec![2.0; 4], acceleration: vec![20.0; 4], ..Default::default() },
///     ..SplineSpec::new(model)
/// };
/// let problem = SplineProblem::new(spec)?;
/// let mut solver = bahn_nlp::Solver::new(&problem, bahn_nlp::Settings::default())?;
/// let r = solver.solve(&problem);
/// assert_eq!(r.status, bahn_nlp::SolveStatus::Solved);
/// let traj = problem.trajectory(&r.w)?;
/// assert!(traj.duration() > 0.5 / 2.0); // at least distance / velocity limit
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
pub struct SplineProblem {
    spec: SplineSpec,
    knots: KnotVector,
    n: usize,
    ncp: usize,
    /// Variable index of control point `(k, i)` at `k * n + i`, or `None` when fixed.
    var_of: Vec<Option<usize>>,
    /// Values of the fixed control points (row-major `ncp × n`; free entries unused).
    fixed: Vec<f64>,
    t_var: Option<usize>,
    n_vars: usize,
    n_rows: usize,
    box_rows: Vec<BoxRow>,
    /// Velocity control-point coefficients for the pseudo-energy (order-1 rows of all joints).
    energy_rows: Vec<BoxRow>,
    energy_hess: Vec<usize>,
    box_hess: Vec<usize>,
    t_bounds: (f64, f64),
    sites: Vec<Site>,
    cost_sites: Vec<CostSite>,
    row_lower: Vec<f64>,
    row_upper: Vec<f64>,
    jac_structure: Vec<(usize, usize)>,
    hess_structure: Vec<(usize, usize)>,
    param_structure: Vec<(usize, usize)>,
    x0: Vec<f64>,
    eval: Box<dyn PointDerivatives>,
    scratch: RefCell<Scratch>,
    check_points: Vec<f64>,
}

impl std::fmt::Debug for SplineProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SplineProblem")
            .field("variables", &self.n_vars)
            .field("rows", &self.n_rows)
            .field("check_points", &self.check_points.len())
            .finish()
    }
}

fn finite(what: &'static str, v: &[f64]) -> Result<()> {
    for (i, x) in v.iter().enumerate() {
        if !x.is_finite() {
            return Err(OcpError::InvalidValue {
                what,
                index: i,
                value: *x,
            });
        }
    }
    Ok(())
}

/// The bound pair `(lo, hi)` of output `index` of a [`PointConstraint`]; the error names the
/// offending value as the user wrote it (for `|term| ≤ limit` from
/// [`PointConstraint::symmetric`] with a negative `limit`, that limit, not `−limit`).
fn check_bounds(lo: f64, hi: f64, index: usize) -> Result<()> {
    let bad = |what, value| Err(OcpError::InvalidValue { what, index, value });
    if lo.is_nan() {
        bad("constraint lower bound (NaN)", lo)
    } else if hi.is_nan() {
        bad("constraint upper bound (NaN)", hi)
    } else if lo == f64::INFINITY {
        bad("constraint lower bound (+∞)", lo)
    } else if hi == f64::NEG_INFINITY {
        bad("constraint upper bound (−∞)", hi)
    } else if lo > hi && lo == -hi {
        bad(
            "constraint symmetric limit (|term| ≤ limit needs limit ≥ 0)",
            hi,
        )
    } else if lo > hi {
        bad("constraint lower bound (above the upper bound)", lo)
    } else {
        Ok(())
    }
}

fn len(what: &'static str, v: &[f64], n: usize) -> Result<()> {
    if v.len() != n {
        return Err(OcpError::DimensionMismatch {
            what,
            expected: n,
            got: v.len(),
        });
    }
    Ok(())
}

/// Coefficients of the derivative control points of order `k` on the control points:
/// `D^(j)_m = (p − j + 1)/(u_{m+p+1} − u_{m+j}) (D^(j−1)_{m+1} − D^(j−1)_m)` (2.2.7), as
/// `(first index m, coefficients on P_m..=P_{m+k})`.
pub(crate) fn derivative_coefficients(knots: &KnotVector, k: usize) -> Vec<[f64; 4]> {
    let u = knots.knots();
    let p = knots.degree();
    let ncp = knots.n_control_points();
    // Start with order 0: identity rows.
    let mut rows: Vec<[f64; 4]> = (0..ncp).map(|_| [1.0, 0.0, 0.0, 0.0]).collect();
    for j in 1..=k {
        let mut next = Vec::with_capacity(ncp - j);
        for m in 0..ncp - j {
            let den = u[m + p + 1] - u[m + j];
            let f = if den > 0.0 {
                (p - j + 1) as f64 / den
            } else {
                0.0
            };
            let mut c = [0.0; 4];
            // D^(j)_m = f (D^(j-1)_{m+1} − D^(j-1)_m); D^(j-1)_m spans P_m..P_{m+j-1}.
            for r in 0..j {
                c[r + 1] += f * rows[m + 1][r];
                c[r] -= f * rows[m][r];
            }
            next.push(c);
        }
        rows = next;
    }
    rows
}

impl SplineProblem {
    /// Checks the specification and builds the problem (patterns, sites, scratch).
    ///
    /// The initial point of the solver: control points on a smooth interpolation between
    /// `Boundary::Rest` ends (a `Boundary::Free` end repeats the start, a free start is 0),
    /// `T` at `Duration::Free::initial`. For a target in the work space give a better one
    /// with [`SplineProblem::set_initial_point`] (see [`crate::nearest_configuration`] and
    /// [`crate::interpolation_guess`]).
    ///
    /// # Errors
    /// Invalid grid, limits, bounds or boundary values ([`OcpError`] with the offending value).
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// let bad = SplineSpec { grid: SplineGrid { n_control_points: 3, ..Default::default() }, ..SplineSpec::new(model) };
    /// assert!(matches!(SplineProblem::new(bad), Err(OcpError::InvalidSetting { .. })));
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn new(spec: SplineSpec) -> Result<Self> {
        let n = spec.model.dof();
        if n == 0 || n > crate::point::MAX_DOF {
            return Err(OcpError::UnsupportedDof {
                dof: n,
                max: crate::point::MAX_DOF,
            });
        }
        let g = &spec.grid;
        if g.degree < 1 || g.degree > 5 {
            return Err(OcpError::InvalidSetting {
                name: "degree",
                value: g.degree as f64,
                reason: "must be in 1..=5",
            });
        }
        let p = g.degree;
        let rest = |b: &Boundary| matches!(b, Boundary::Rest(_));
        let fixed_ends = |b: &Boundary| if rest(b) { p } else { 0 };
        let n_fixed = fixed_ends(&spec.start) + fixed_ends(&spec.end);
        if g.n_control_points < p + 1 || g.n_control_points <= n_fixed {
            return Err(OcpError::InvalidSetting {
                name: "n_control_points",
                value: g.n_control_points as f64,
                reason: "must exceed the degree and the control points fixed by rest boundaries",
            });
        }
        if g.n_check_points == 1 {
            return Err(OcpError::InvalidSetting {
                name: "n_check_points",
                value: 1.0,
                reason: "must be 0 or at least 2",
            });
        }
        if g.n_check_points == 0 && spec.extra_check_points.is_empty() && !spec.path.is_empty() {
            // no check point at all: the path constraints would never be imposed
            return Err(OcpError::InvalidSetting {
                name: "n_check_points",
                value: 0.0,
                reason: "path constraints need check points: use at least 2 (or give \
                         extra_check_points), or move the constraints out of `path`",
            });
        }
        let ncp = g.n_control_points;
        let knots = KnotVector::open_uniform(p, ncp)?;
        // Limits.
        let lim = &spec.limits;
        for (what, v) in [
            ("position_lower", &lim.position_lower),
            ("position_upper", &lim.position_upper),
            ("velocity", &lim.velocity),
            ("acceleration", &lim.acceleration),
            ("jerk", &lim.jerk),
        ] {
            if !v.is_empty() {
                len(what, v, n)?;
                for (i, x) in v.iter().enumerate() {
                    if x.is_nan()
                        || (what != "position_lower" && what != "position_upper" && *x <= 0.0)
                    {
                        return Err(OcpError::InvalidValue {
                            what,
                            index: i,
                            value: *x,
                        });
                    }
                }
            }
        }
        for (order, name) in [(1, "velocity"), (2, "acceleration"), (3, "jerk")] {
            if order > p && !lim.of_order(order).is_empty() {
                return Err(OcpError::InvalidSetting {
                    name,
                    value: p as f64,
                    reason: "a limit of this order needs a spline degree at least the order \
                             (a derivative above the degree is a pulse at the knots)",
                });
            }
        }
        if p == 1 && (rest(&spec.start) || rest(&spec.end)) {
            // p − 1 = 0 derivatives: a degree-1 rest would fix q alone, and the velocity (one
            // value per span) would jump at the boundary from or to a non-zero value
            return Err(OcpError::InvalidSetting {
                name: "degree",
                value: 1.0,
                reason: "a rest boundary needs degree ≥ 2 (at degree 1 it would fix only q, \
                         not q̇ = 0); use Boundary::Free with JointPosition rows instead",
            });
        }
        for (what, v, empty_side) in [
            ("position_lower", &lim.position_lower, f64::INFINITY),
            ("position_upper", &lim.position_upper, f64::NEG_INFINITY),
        ] {
            if let Some(i) = v.iter().position(|&x| x == empty_side) {
                return Err(OcpError::InvalidValue {
                    what,
                    index: i,
                    value: v[i],
                });
            }
        }
        if !lim.position_lower.is_empty() && !lim.position_upper.is_empty() {
            for i in 0..n {
                if lim.position_lower[i] > lim.position_upper[i] {
                    return Err(OcpError::InvalidValue {
                        what: "position_lower > position_upper",
                        index: i,
                        value: lim.position_lower[i],
                    });
                }
            }
        }
        let (t_initial, t_lower, t_upper) = spec.duration.checked()?;
        let t_free = matches!(spec.duration, Duration::Free { .. });
        finite("parameters", &spec.parameters)?;
        let np = spec.parameters.len();
        for (name, list) in [
            ("path", &spec.path),
            ("terminal", &spec.terminal),
            ("initial", &spec.initial),
        ] {
            for (position, c) in list.iter().enumerate() {
                let check = || -> Result<()> {
                    c.term.validate(&spec.model, np)?;
                    let m = c.term.num_outputs(n);
                    len("constraint lower", &c.lower, m)?;
                    len("constraint upper", &c.upper, m)?;
                    for r in 0..m {
                        check_bounds(c.lower[r], c.upper[r], r)?;
                    }
                    Ok(())
                };
                check().map_err(|e| OcpError::Constraint {
                    list: name,
                    position,
                    term: format!("{:?}", c.term),
                    source: Box::new(e),
                })?;
            }
        }
        if !(0.0..0.1).contains(&spec.path_back_off) {
            return Err(OcpError::InvalidValue {
                what: "path_back_off (relative, in [0, 0.1))",
                index: 0,
                value: spec.path_back_off,
            });
        }
        let nch = spec.grid.n_check_points;
        for (i, &t) in spec.extra_check_points.iter().enumerate() {
            if !(0.0..=1.0).contains(&t) {
                return Err(OcpError::InvalidValue {
                    what: "extra_check_points (τ ∈ [0, 1])",
                    index: i,
                    value: t,
                });
            }
            // a second check point at the same instant would only repeat its rows
            // (linearly dependent constraints)
            let on_uniform = nch >= 2 && {
                let step = (nch - 1) as f64;
                ((t * step).round() / step - t).abs() < 1e-12
            };
            if on_uniform
                || spec.extra_check_points[..i]
                    .iter()
                    .any(|&u| (u - t).abs() < 1e-12)
            {
                return Err(OcpError::InvalidValue {
                    what: "extra_check_points (τ repeats a check point)",
                    index: i,
                    value: t,
                });
            }
        }

        let obj = &spec.objective;
        if !obj.time.is_finite() {
            return Err(OcpError::InvalidSetting {
                name: "objective time weight",
                value: obj.time,
                reason: "must be finite",
            });
        }
        if !(obj.pseudo_energy >= 0.0 && obj.pseudo_energy.is_finite()) {
            return Err(OcpError::InvalidSetting {
                name: "objective pseudo_energy weight",
                value: obj.pseudo_energy,
                reason: "must be finite and ≥ 0",
            });
        }
        for c in obj.integral.iter().chain(&obj.terminal) {
            c.term.validate(&spec.model, np)?;
            if let Some(k) = c.term.parameter() {
                return Err(OcpError::InvalidSetting {
                    name: "objective cost term parameter",
                    value: k as f64,
                    reason: "cost terms cannot read parameters; put a parametric target into a constraint",
                });
            }
            let m = c.term.num_outputs(n);
            len("cost weights", &c.weights, m)?;
            len("cost target", &c.target, m)?;
            finite("cost target", &c.target)?;
            for (i, &x) in c.weights.iter().enumerate() {
                if !(x >= 0.0) || !x.is_finite() {
                    return Err(OcpError::InvalidValue {
                        what: "cost weights (finite, ≥ 0)",
                        index: i,
                        value: x,
                    });
                }
            }
        }
        for c in obj.custom_integral.iter().chain(&obj.custom_terminal) {
            let mut m = 0;
            for t in &c.terms {
                t.validate(&spec.model, np)?;
                if let Some(k) = t.parameter() {
                    return Err(OcpError::InvalidSetting {
                        name: "objective custom cost term parameter",
                        value: k as f64,
                        reason: "cost terms cannot read parameters; put a parametric target into a constraint",
                    });
                }
                m += t.num_outputs(n);
            }
            if m == 0 || m > MAX_COST_INPUTS {
                return Err(OcpError::InvalidSetting {
                    name: "custom cost inputs (summed outputs of its terms)",
                    value: m as f64,
                    reason: "must be in 1..=MAX_COST_INPUTS (32)",
                });
            }
        }
        let integrated = !obj.integral.is_empty() || !obj.custom_integral.is_empty();
        if integrated && !(1..=10).contains(&obj.quadrature_nodes) {
            return Err(OcpError::InvalidSetting {
                name: "quadrature_nodes",
                value: obj.quadrature_nodes as f64,
                reason: "must be in 1..=10",
            });
        }

        // Variables.
        let mut fixed = vec![0.0; ncp * n];
        let mut var_of = vec![None; ncp * n];
        let mut is_fixed = vec![false; ncp];
        if let Boundary::Rest(q0) = &spec.start {
            len("start position", q0, n)?;
            finite("start position", q0)?;
            for k in 0..p {
                is_fixed[k] = true;
                fixed[k * n..(k + 1) * n].copy_from_slice(q0);
            }
        }
        if let Boundary::Rest(qf) = &spec.end {
            len("end position", qf, n)?;
            finite("end position", qf)?;
        }
        // The fixed control points of a rest carry no bounds: its position must be admissible.
        for (what, b) in [
            ("start position (outside the position limits)", &spec.start),
            ("end position (outside the position limits)", &spec.end),
        ] {
            if let Boundary::Rest(q) = b {
                for (i, &x) in q.iter().enumerate() {
                    let (lo, hi) = lim.position_bounds(i);
                    if x < lo || x > hi {
                        return Err(OcpError::InvalidValue {
                            what,
                            index: i,
                            value: x,
                        });
                    }
                }
            }
        }
        if let Boundary::Rest(qf) = &spec.end {
            for k in ncp - p..ncp {
                is_fixed[k] = true;
                fixed[k * n..(k + 1) * n].copy_from_slice(qf);
            }
        }
        let mut n_vars = 0;
        for k in 0..ncp {
            if !is_fixed[k] {
                for i in 0..n {
                    var_of[k * n + i] = Some(n_vars);
                    n_vars += 1;
                }
            }
        }
        let t_var = if t_free {
            n_vars += 1;
            Some(n_vars - 1)
        } else {
            None
        };

        // Pattern builders.
        let mut hp = Pattern::default();
        let mut jac_structure = Vec::new();
        let mut row_lower = Vec::new();
        let mut row_upper = Vec::new();

        // Derivative control-point rows.
        let mut box_rows = Vec::new();
        let mut box_hess = Vec::new();
        let mut n_rows = 0;
        for order in 1..=3 {
            let l = lim.of_order(order);
            if l.is_empty() || order > p {
                continue;
            }
            let coeff = derivative_coefficients(&knots, order);
            for (m, c) in coeff.iter().enumerate() {
                for i in 0..n {
                    let jac_offset = jac_structure.len();
                    let hess_offset = box_hess.len();
                    for r in 0..=order {
                        if let Some(v) = var_of[(m + r) * n + i] {
                            jac_structure.push((n_rows, v));
                            if let Some(t) = t_var {
                                box_hess.push(hp.index(v, t));
                            }
                        }
                    }
                    if let Some(t) = t_var {
                        jac_structure.push((n_rows, t));
                        box_hess.push(hp.index(t, t));
                    }
                    box_rows.push(BoxRow {
                        order,
                        joint: i,
                        index: m,
                        coeff: *c,
                        jac_offset,
                        hess_offset,
                    });
                    row_lower.push(-l[i]);
                    row_upper.push(l[i]);
                    n_rows += 1;
                }
            }
        }
        let mut energy_rows = Vec::new();
        let mut energy_hess = Vec::new();
        if spec.objective.pseudo_energy != 0.0 {
            let coeff = derivative_coefficients(&knots, 1);
            for (m, c) in coeff.iter().enumerate() {
                for i in 0..n {
                    energy_rows.push(BoxRow {
                        order: 1,
                        joint: i,
                        index: m,
                        coeff: *c,
                        jac_offset: 0,
                        hess_offset: energy_hess.len(),
                    });
                    // Pairs among the (up to 2) variable control points and T, packed lower.
                    let mut locals: Vec<usize> =
                        (0..2).filter_map(|r| var_of[(m + r) * n + i]).collect();
                    if let Some(t) = t_var {
                        locals.push(t);
                    }
                    for a in 0..locals.len() {
                        for b in 0..=a {
                            energy_hess.push(hp.index(locals[a], locals[b]));
                        }
                    }
                }
            }
        }

        // Sites.
        let mut check_points: Vec<f64> = if g.n_check_points >= 2 {
            (0..g.n_check_points)
                .map(|j| j as f64 / (g.n_check_points - 1) as f64)
                .collect()
        } else {
            Vec::new()
        };
        check_points.extend_from_slice(&spec.extra_check_points);
        let mut scratch_basis = BasisScratch::new(p);
        let mut make_site = |tau: f64,
                             terms: Vec<PointTerm>,
                             rows: Vec<usize>,
                             js: &mut Vec<(usize, usize)>,
                             hp: &mut Pattern|
         -> Result<Site> {
            let span = knots.find_span(tau)?;
            let mut ders = vec![0.0; 3 * (p + 1)];
            knots.basis_derivatives(
                span,
                tau,
                2.min(p),
                &mut scratch_basis,
                &mut ders[..(2.min(p) + 1) * (p + 1)],
            );
            let first = span - p;
            let mut local = Vec::new();
            let mut vars = Vec::new();
            for r in 0..=p {
                for i in 0..n {
                    if let Some(v) = var_of[(first + r) * n + i] {
                        local.push((r, i));
                        vars.push(v);
                    }
                }
            }
            if let Some(t) = t_var {
                local.push((usize::MAX, usize::MAX));
                vars.push(t);
            }
            let jac_offset = js.len();
            for &row in &rows {
                for &v in &vars {
                    js.push((row, v));
                }
            }
            let mut hess_index = Vec::new();
            for a in 0..vars.len() {
                for b in 0..=a {
                    hess_index.push(hp.index(vars[a], vars[b]));
                }
            }
            Ok(Site {
                tau,
                first,
                basis: ders,
                terms,
                rows,
                local,
                vars,
                jac_offset,
                hess_index,
            })
        };
        let mut sites = Vec::new();
        // Path constraints: rows constraint-major, then check point, then output.
        let mut path_rows: Vec<Vec<usize>> = vec![Vec::new(); check_points.len()];
        for c in &spec.path {
            let m = c.term.num_outputs(n);
            for rows in path_rows.iter_mut() {
                for r in 0..m {
                    rows.push(n_rows + r);
                    let (lo, hi) = backed_off(c.lower[r], c.upper[r], spec.path_back_off);
                    row_lower.push(lo);
                    row_upper.push(hi);
                }
                n_rows += m;
            }
        }
        if !spec.path.is_empty() {
            for (j, &tau) in check_points.iter().enumerate() {
                let rows = std::mem::take(&mut path_rows[j]);
                let terms = spec.path.iter().map(|c| c.term.clone()).collect();
                sites.push(make_site(tau, terms, rows, &mut jac_structure, &mut hp)?);
            }
        }
        for (tau, list) in [(1.0, &spec.terminal), (0.0, &spec.initial)] {
            if list.is_empty() {
                continue;
            }
            let mut rows = Vec::new();
            for c in list.iter() {
                for r in 0..c.term.num_outputs(n) {
                    rows.push(n_rows);
                    row_lower.push(c.lower[r]);
                    row_upper.push(c.upper[r]);
                    n_rows += 1;
                }
            }
            let terms = list.iter().map(|c| c.term.clone()).collect();
            sites.push(make_site(tau, terms, rows, &mut jac_structure, &mut hp)?);
        }
        // Objective sites: Gauss–Legendre nodes on every knot span, and the Mayer site.
        let mut cost_sites = Vec::new();
        let flatten = |list: &[CostTerm]| -> (Vec<PointTerm>, Vec<f64>, Vec<f64>) {
            let terms = list.iter().map(|c| c.term.clone()).collect();
            let weights = list
                .iter()
                .flat_map(|c| c.weights.iter().copied())
                .collect();
            let targets = list.iter().flat_map(|c| c.target.iter().copied()).collect();
            (terms, weights, targets)
        };
        if !obj.integral.is_empty() {
            let (terms, weights, targets) = flatten(&obj.integral);
            let (nodes, node_weights) = bahn_bspline::gauss_legendre(obj.quadrature_nodes);
            let breaks = knots.breakpoints();
            for span in breaks.windows(2) {
                let (mid, half) = (0.5 * (span[0] + span[1]), 0.5 * (span[1] - span[0]));
                for (x, c) in nodes.iter().zip(&node_weights) {
                    let site = make_site(
                        mid + half * x,
                        terms.clone(),
                        Vec::new(),
                        &mut jac_structure,
                        &mut hp,
                    )?;
                    cost_sites.push(CostSite {
                        site,
                        weights: weights.clone(),
                        targets: targets.clone(),
                        quadrature: Some(half * c),
                        function: None,
                    });
                }
            }
        }
        // User-written costs: one site per cost and node (their own terms and function).
        let mut custom_site = |c: &CustomCost,
                               tau: f64,
                               quadrature: Option<f64>,
                               jac_structure: &mut Vec<(usize, usize)>,
                               hp: &mut Pattern|
         -> Result<CostSite> {
            let m: usize = c.terms.iter().map(|t| t.num_outputs(n)).sum();
            let site = make_site(tau, c.terms.clone(), Vec::new(), jac_structure, hp)?;
            Ok(CostSite {
                site,
                weights: vec![0.0; m],
                targets: vec![0.0; m],
                quadrature,
                function: Some(c.function.clone()),
            })
        };
        if !obj.custom_integral.is_empty() {
            let (nodes, node_weights) = bahn_bspline::gauss_legendre(obj.quadrature_nodes);
            let breaks = knots.breakpoints();
            for c in &obj.custom_integral {
                for span in breaks.windows(2) {
                    let (mid, half) = (0.5 * (span[0] + span[1]), 0.5 * (span[1] - span[0]));
                    for (x, w) in nodes.iter().zip(&node_weights) {
                        cost_sites.push(custom_site(
                            c,
                            mid + half * x,
                            Some(half * w),
                            &mut jac_structure,
                            &mut hp,
                        )?);
                    }
                }
            }
        }
        for c in &obj.custom_terminal {
            cost_sites.push(custom_site(c, 1.0, None, &mut jac_structure, &mut hp)?);
        }
        if !obj.terminal.is_empty() {
            let (terms, weights, targets) = flatten(&obj.terminal);
            let site = make_site(1.0, terms, Vec::new(), &mut jac_structure, &mut hp)?;
            cost_sites.push(CostSite {
                site,
                weights,
                targets,
                quadrature: None,
                function: None,
            });
        }
        // Minimum time has no Hessian; give T a diagonal entry for the regularization.
        if let Some(t) = t_var {
            hp.index(t, t);
        }
        let hess_structure = hp.entries;
        // Parametric structure: ∂g/∂p = −1 on every TipPosition row with a parameter.
        let mut param_structure = Vec::new();
        for s in &sites {
            let mut o = 0;
            for term in &s.terms {
                if let Some(k) = term.parameter() {
                    param_structure.push((s.rows[o], k));
                }
                o += term.num_outputs(n);
            }
        }

        // Initial point: linear interpolation between fixed ends, or the start repeated.
        let mut x0 = vec![0.0; n_vars];
        let q_start = match &spec.start {
            Boundary::Rest(q) => q.clone(),
            Boundary::Free => vec![0.0; n],
        };
        let q_end = match &spec.end {
            Boundary::Rest(q) => q.clone(),
            Boundary::Free => q_start.clone(),
        };
        let greville = knots.greville();
        for k in 0..ncp {
            let s = smoothstep(greville[k]);
            for i in 0..n {
                if let Some(v) = var_of[k * n + i] {
                    x0[v] = q_start[i] + (q_end[i] - q_start[i]) * s;
                }
            }
        }
        if let Some(t) = t_var {
            x0[t] = t_initial;
        }
        let max_out = sites
            .iter()
            .map(|s| s.rows.len())
            .chain(cost_sites.iter().map(|c| c.weights.len()))
            .max()
            .unwrap_or(0);
        let max_local = sites
            .iter()
            .chain(cost_sites.iter().map(|c| &c.site))
            .map(|s| s.vars.len())
            .max()
            .unwrap_or(0);
        let nz = 3 * n + 1;
        let eval = evaluator(&spec.model, max_out)?;
        let scratch = RefCell::new(Scratch {
            gz: vec![0.0; nz],
            ctrl: fixed.clone(),
            z: vec![0.0; nz],
            out: vec![0.0; max_out.max(1)],
            jac: vec![0.0; max_out.max(1) * nz],
            hess: vec![0.0; nz * nz],
            weights: vec![0.0; max_out.max(1)],
            g_loc: vec![0.0; max_local * nz],
            phi_grad: vec![0.0; MAX_COST_INPUTS],
            phi_hess: vec![0.0; MAX_COST_INPUTS * MAX_COST_INPUTS],
        });
        Ok(Self {
            knots,
            n,
            ncp,
            var_of,
            fixed,
            t_var,
            n_vars,
            n_rows,
            box_rows,
            energy_rows,
            energy_hess,
            sites,
            cost_sites,
            row_lower,
            row_upper,
            jac_structure,
            hess_structure,
            param_structure,
            x0,
            eval,
            scratch,
            check_points,
            box_hess,
            t_bounds: (t_lower, t_upper),
            spec,
        })
    }
}

/// `s(ξ) = 3ξ² − 2ξ³`.
pub(crate) fn smoothstep(x: f64) -> f64 {
    x * x * (3.0 - 2.0 * x)
}

impl SplineProblem {
    /// The specification the problem was built from.
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// let p = SplineProblem::new(SplineSpec::new(model))?;
    /// assert_eq!(p.spec().grid.degree, 3);
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn spec(&self) -> &SplineSpec {
        &self.spec
    }

    /// Changes the problem's nominal parameters (`spec.parameters`, e.g. a conveyor offset):
    /// re-planning for a changed task. [`SplineProblem::solver`], [`bahn_nlp::Solver::new`]
    /// and [`crate::verify`] use them from then on; the transcription itself (pattern, check
    /// points) is unchanged, so a solution or sensitivity approximation for `p` can be verified
    /// and refined with this problem.
    ///
    /// # Errors
    /// `p` of another length than the specification's parameters, or not finite.
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// let mut p = SplineProblem::new(SplineSpec { parameters: vec![0.5], ..SplineSpec::new(model) })?;
    /// p.set_parameters(&[0.6])?;
    /// assert_eq!(p.spec().parameters, [0.6]);
    /// assert!(p.set_parameters(&[0.6, 1.0]).is_err() && p.set_parameters(&[f64::NAN]).is_err());
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn set_parameters(&mut self, p: &[f64]) -> Result<()> {
        if p.len() != self.spec.parameters.len() {
            return Err(OcpError::DimensionMismatch {
                what: "parameters",
                expected: self.spec.parameters.len(),
                got: p.len(),
            });
        }
        finite("parameters", p)?;
        self.spec.parameters.copy_from_slice(p);
        Ok(())
    }

    /// A solver for this problem with its nominal parameters set (as
    /// [`bahn_nlp::Solver::new`] does through [`bahn_nlp::Problem::nominal_parameters`]).
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// let p = SplineProblem::new(SplineSpec { parameters: vec![0.5], ..SplineSpec::new(model) })?;
    /// let solver = p.solver(bahn_nlp::Settings::default())?;
    /// # let _ = solver;
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn solver(&self, settings: bahn_nlp::Settings) -> Result<bahn_nlp::Solver> {
        let mut s = bahn_nlp::Solver::new(self, settings)?;
        s.set_parameters(&self.spec.parameters)?;
        Ok(s)
    }

    /// The knot vector over `τ ∈ [0, 1]`.
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// let p = SplineProblem::new(SplineSpec::new(model))?;
    /// assert_eq!(p.knots().knots().len(), 24);
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn knots(&self) -> &KnotVector {
        &self.knots
    }

    /// The check points `τ_j` of the path constraints (uniform ones, then the extra ones).
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// let p = SplineProblem::new(SplineSpec::new(model))?;
    /// assert_eq!(p.check_points().len(), 50);
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn check_points(&self) -> &[f64] {
        &self.check_points
    }

    /// Index of `T` among the variables (`None` for a fixed duration).
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// let p = SplineProblem::new(SplineSpec { start: Boundary::Rest(vec![0.0; 4]), ..SplineSpec::new(model) })?;
    /// assert_eq!(p.duration_index(), Some(17 * 4));
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn duration_index(&self) -> Option<usize> {
        self.t_var
    }

    /// Variable index of control point `k` of joint `i` (`None` when fixed by a boundary).
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// let p = SplineProblem::new(SplineSpec { start: Boundary::Rest(vec![0.0; 4]), ..SplineSpec::new(model) })?;
    /// assert_eq!(p.control_point_index(2, 0), None);
    /// assert_eq!(p.control_point_index(3, 1), Some(1));
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn control_point_index(&self, k: usize, i: usize) -> Option<usize> {
        if k >= self.ncp || i >= self.n {
            return None;
        }
        self.var_of[k * self.n + i]
    }

    /// The duration `T` at the variables `w` (s): `w`'s entry for a free duration, the fixed
    /// one otherwise.
    ///
    /// # Errors
    /// `w` not of the problem's length ([`OcpError::DimensionMismatch`]), also for a fixed
    /// duration, so that a vector of another problem is caught either way.
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// let p = SplineProblem::new(SplineSpec { duration: Duration::Fixed(2.0), ..SplineSpec::new(model) })?;
    /// assert_eq!(p.duration(&vec![0.0; 80])?, 2.0);
    /// assert!(matches!(p.duration(&[]), Err(OcpError::DimensionMismatch { expected: 80, got: 0, .. })));
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn duration(&self, w: &[f64]) -> Result<f64> {
        len("w", w, self.n_vars)?;
        Ok(self.t_of(w))
    }

    /// True when the duration is free and `T` at `w` lies at its upper bound (within 1e-6
    /// relative): the plan would have taken longer had the bound allowed it (an objective
    /// that prefers slow motions, such as the pseudo-energy). On a failed solve's last
    /// iterate it points at limits too tight for the motion within the bound. Raise
    /// `Duration::Free::upper` then; [`SplineSpec::new`]'s default caps `T` at 10 s. False for
    /// a fixed duration and an unbounded (`+∞`) upper bound.
    ///
    /// # Errors
    /// `w` not of the problem's length ([`OcpError::DimensionMismatch`]).
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// // minimum pseudo-energy Σ (Q/T)² with a free T: the slower, the cheaper
    /// let spec = SplineSpec {
    ///     grid: SplineGrid { n_control_points: 10, n_check_points: 10, ..Default::default() },
    ///     duration: Duration::Free { initial: 1.0, lower: 0.05, upper: 3.0 }, // s
    ///     start: Boundary::Rest(vec![0.0; 4]),
    ///     end: Boundary::Rest(vec![0.5; 4]),
    ///     objective: Objective::minimum_energy(),
    ///     ..SplineSpec::new(model)
    /// };
    /// let plan = solve_admissible(spec, None, &RefineSettings::default())?;
    /// assert!(plan.is_admissible()); // admissible, but only because T stopped at 3 s
    /// assert!(plan.problem.duration_at_upper_bound(&plan.result.w)?);
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn duration_at_upper_bound(&self, w: &[f64]) -> Result<bool> {
        let t = self.duration(w)?;
        let upper = self.t_bounds.1;
        Ok(self.t_var.is_some() && upper.is_finite() && upper - t <= 1e-6 * upper)
    }

    /// [`SplineProblem::duration`] for a `w` of the right length (the solver's callbacks).
    fn t_of(&self, w: &[f64]) -> f64 {
        match self.t_var {
            Some(t) => w[t],
            None => self.t_bounds.0,
        }
    }

    /// All control points (row-major `N_CP × n`) at `w`, fixed ones included.
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// let p = SplineProblem::new(SplineSpec { start: Boundary::Rest(vec![0.1; 4]), ..SplineSpec::new(model) })?;
    /// let mut w = vec![0.0; 69];
    /// bahn_nlp::Problem::initial_point(&p, &mut w);
    /// assert_eq!(p.control_points(&w)?[0], 0.1);
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn control_points(&self, w: &[f64]) -> Result<Vec<f64>> {
        len("w", w, self.n_vars)?;
        let mut ctrl = self.fixed.clone();
        self.fill_ctrl(w, &mut ctrl);
        Ok(ctrl)
    }

    /// Variables from control points (row-major `N_CP × n`; the fixed ones are ignored) and
    /// `T` (ignored for a fixed duration) — to set an initial guess or warm start.
    ///
    /// # Errors
    /// Wrong length or non-finite control points; a free `T` not finite and positive.
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// let p = SplineProblem::new(SplineSpec::new(model))?;
    /// let w = p.variables_from(&vec![0.2; 80], 1.5)?;
    /// assert_eq!(w.len(), 81);
    /// assert_eq!(p.duration(&w)?, 1.5);
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn variables_from(&self, control_points: &[f64], duration: f64) -> Result<Vec<f64>> {
        len("control points", control_points, self.ncp * self.n)?;
        finite("control points", control_points)?;
        let mut w = vec![0.0; self.n_vars];
        for (k, v) in self.var_of.iter().enumerate() {
            if let Some(v) = v {
                w[*v] = control_points[k];
            }
        }
        if let Some(t) = self.t_var {
            if !(duration > 0.0 && duration.is_finite()) {
                return Err(OcpError::InvalidSetting {
                    name: "duration",
                    value: duration,
                    reason: "must be finite and > 0",
                });
            }
            w[t] = duration;
        }
        Ok(w)
    }

    /// Replaces the initial point of the solver (see [`SplineProblem::variables_from`]).
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// let mut p = SplineProblem::new(SplineSpec::new(model))?;
    /// assert!(p.set_initial_point(&[0.0; 3]).is_err());
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn set_initial_point(&mut self, w: &[f64]) -> Result<()> {
        len("initial point", w, self.n_vars)?;
        finite("initial point", w)?;
        self.x0.copy_from_slice(w);
        Ok(())
    }

    /// The trajectory of the solution `w`.
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// let p = SplineProblem::new(SplineSpec { duration: Duration::Fixed(2.0), ..SplineSpec::new(model) })?;
    /// let t = p.trajectory(&vec![0.0; 80])?;
    /// assert_eq!(t.duration(), 2.0);
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn trajectory(&self, w: &[f64]) -> Result<Trajectory> {
        let ctrl = self.control_points(w)?;
        let spline = BSpline::new(self.knots.clone(), self.n, ctrl)?;
        Trajectory::new(self.spec.model.clone(), spline, self.t_of(w))
    }

    /// The rows of the problem by kind: `(name, first row, count)`.
    ///
    /// ```
    /// # use bahn_ocp::*;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// # let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// let p = SplineProblem::new(SplineSpec {
    ///     limits: JointLimits { velocity: vec![1.0; 4], ..Default::default() }, ..SplineSpec::new(model) })?;
    /// assert_eq!(p.row_blocks()[0], ("velocity".to_string(), 0, 76));
    /// # Ok::<(), bahn_ocp::OcpError>(())
    /// ```
    pub fn row_blocks(&self) -> Vec<(String, usize, usize)> {
        let mut out = Vec::new();
        let mut row = 0;
        for (k, name) in [(1, "velocity"), (2, "acceleration"), (3, "jerk")] {
            let c = self.box_rows.iter().filter(|b| b.order == k).count();
            if c > 0 {
                out.push((name.to_string(), row, c));
                row += c;
            }
        }
        let nch = self.check_points.len();
        for c in &self.spec.path {
            let m = c.term.num_outputs(self.n) * nch;
            out.push((format!("path {:?}", c.term), row, m));
            row += m;
        }
        for (name, list) in [
            ("terminal", &self.spec.terminal),
            ("initial", &self.spec.initial),
        ] {
            let m: usize = list.iter().map(|c| c.term.num_outputs(self.n)).sum();
            if m > 0 {
                out.push((name.to_string(), row, m));
                row += m;
            }
        }
        out
    }

    /// Values of `terms` at the spline point `z = (q, q', q'', T)` and `tau`, with the
    /// problem's parameters.
    pub(crate) fn point_values(
        &self,
        z: &[f64],
        tau: f64,
        terms: &[PointTerm],
        out: &mut [f64],
    ) -> Result<()> {
        self.eval
            .values(&self.spec.model, z, tau, &self.spec.parameters, terms, out)
    }

    fn fill_ctrl(&self, w: &[f64], ctrl: &mut [f64]) {
        for (k, v) in self.var_of.iter().enumerate() {
            if let Some(v) = v {
                ctrl[k] = w[*v];
            }
        }
    }

    fn site_point(&self, site: &Site, ctrl: &[f64], t: f64, z: &mut [f64]) {
        let (n, p1) = (self.n, self.spec.grid.degree + 1);
        for a in 0..3 {
            for i in 0..n {
                let mut s = 0.0;
                for r in 0..p1 {
                    s += site.basis[a * p1 + r] * ctrl[(site.first + r) * n + i];
                }
                z[a * n + i] = s;
            }
        }
        z[3 * n] = t;
    }

    fn box_value(&self, b: &BoxRow, ctrl: &[f64]) -> f64 {
        let mut d = 0.0;
        for r in 0..=b.order {
            d += b.coeff[r] * ctrl[(b.index + r) * self.n + b.joint];
        }
        d
    }

    /// Maps one row `∂/∂z` (length `3n + 1`) to the site's local variables (the chain rule
    /// through the basis weights).
    fn chain_row(&self, site: &Site, jz: &[f64], out: &mut [f64]) {
        let (n, p1) = (self.n, self.spec.grid.degree + 1);
        for (u, &(r, i)) in site.local.iter().enumerate() {
            out[u] = if r == usize::MAX {
                jz[3 * n]
            } else {
                site.basis[r] * jz[i]
                    + site.basis[p1 + r] * jz[n + i]
                    + site.basis[2 * p1 + r] * jz[2 * n + i]
            };
        }
    }

    /// Adds the Hessian `hz` (dense `(3n+1)²` in `z`) of one site to the global values:
    /// `H_loc = Bᵀ hz B` with the basis weights `B`, lower pairs only.
    fn scatter_hessian(&self, site: &Site, hz: &[f64], g_loc: &mut [f64], values: &mut [f64]) {
        let (n, p1) = (self.n, self.spec.grid.degree + 1);
        let nz = 3 * n + 1;
        // G[u][c] = Σ_a b_a[r] H[(a, i), c]; H_loc[u][v] = Σ_b G[u][(b, i')] b_b[r'].
        let nl = site.vars.len();
        for (u, &(r, i)) in site.local.iter().enumerate() {
            let g = &mut g_loc[u * nz..(u + 1) * nz];
            if r == usize::MAX {
                g.copy_from_slice(&hz[3 * n * nz..(3 * n + 1) * nz]);
            } else {
                let (b0, b1, b2) = (site.basis[r], site.basis[p1 + r], site.basis[2 * p1 + r]);
                for c in 0..nz {
                    g[c] = b0 * hz[i * nz + c]
                        + b1 * hz[(n + i) * nz + c]
                        + b2 * hz[(2 * n + i) * nz + c];
                }
            }
        }
        let mut pos = 0;
        for u in 0..nl {
            let g = &g_loc[u * nz..(u + 1) * nz];
            for v in 0..=u {
                let (r, i) = site.local[v];
                let h = if r == usize::MAX {
                    g[3 * n]
                } else {
                    site.basis[r] * g[i]
                        + site.basis[p1 + r] * g[n + i]
                        + site.basis[2 * p1 + r] * g[2 * n + i]
                };
                values[site.hess_index[pos]] += h;
                pos += 1;
            }
        }
    }

    /// The cost of one objective site, `Σ w r²` or a user-written `φ(out)` (times `c T` at
    /// quadrature nodes), with the residuals `r = out − target` (user-written: the outputs)
    /// left in `out`. `z` must hold the site's point.
    fn cost_value(&self, c: &CostSite, z: &[f64], out: &mut [f64]) -> Result<f64> {
        let m = c.weights.len();
        self.eval.values(
            &self.spec.model,
            z,
            c.site.tau,
            &self.spec.parameters,
            &c.site.terms,
            &mut out[..m],
        )?;
        let sum = match &c.function {
            Some(f) => f.value(&out[..m]),
            None => {
                let mut sum = 0.0;
                for o in 0..m {
                    out[o] -= c.targets[o];
                    sum += c.weights[o] * out[o] * out[o];
                }
                sum
            }
        };
        Ok(c.quadrature.map_or(sum, |q| q * z[3 * self.n] * sum))
    }

    /// For one objective site at the point in `s.z`: the residuals (user-written cost: the
    /// outputs, with `∂φ/∂y` in `s.phi_grad`) into `s.out`, their Jacobian into `s.jac`,
    /// `∇_z S` into `s.gz`; returns `S = Σ w r²` or `φ(out)`. The site's cost is `S`, or
    /// `c T S` at a quadrature node.
    fn cost_gradient(&self, c: &CostSite, s: &mut Scratch) -> Result<f64> {
        let (m, nz) = (c.weights.len(), 3 * self.n + 1);
        self.eval.values(
            &self.spec.model,
            &s.z,
            c.site.tau,
            &self.spec.parameters,
            &c.site.terms,
            &mut s.out[..m],
        )?;
        self.eval.jacobian(
            &self.spec.model,
            &s.z,
            c.site.tau,
            &self.spec.parameters,
            &c.site.terms,
            &mut s.jac[..m * nz],
        )?;
        s.gz.fill(0.0);
        if let Some(f) = &c.function {
            let phi = f.gradient(&s.out[..m], &mut s.phi_grad);
            for o in 0..m {
                let d = s.phi_grad[o];
                for (g, j) in s.gz.iter_mut().zip(&s.jac[o * nz..(o + 1) * nz]) {
                    *g += d * j;
                }
            }
            return Ok(phi);
        }
        let mut sum = 0.0;
        for o in 0..m {
            s.out[o] -= c.targets[o];
            let wr = c.weights[o] * s.out[o];
            sum += wr * s.out[o];
            for (g, j) in s.gz.iter_mut().zip(&s.jac[o * nz..(o + 1) * nz]) {
                *g += 2.0 * wr * j;
            }
        }
        Ok(sum)
    }

    /// Adds the gradient of all objective sites to `grad`.
    fn cost_gradients(&self, t: f64, s: &mut Scratch, grad: &mut [f64]) -> Result<()> {
        let tn = 3 * self.n;
        for c in &self.cost_sites {
            self.site_point(&c.site, &s.ctrl, t, &mut s.z);
            let sum = self.cost_gradient(c, s)?;
            if let Some(q) = c.quadrature {
                s.gz.iter_mut().for_each(|g| *g *= q * t);
                s.gz[tn] += q * sum;
            }
            let nl = c.site.vars.len();
            self.chain_row(&c.site, &s.gz, &mut s.g_loc[..nl]);
            for (u, &v) in c.site.vars.iter().enumerate() {
                grad[v] += s.g_loc[u];
            }
        }
        Ok(())
    }

    /// Adds `sigma ∇²` of all objective sites to the Hessian values:
    /// `∇²S = Σ 2 w (J_oᵀ J_o + r_o ∇²out_o)` (a user-written `S = φ(out)`:
    /// `Σ_{o,o'} ∂²φ/∂y_o∂y_o' J_oᵀ J_o' + Σ_o ∂φ/∂y_o ∇²out_o`), and at quadrature nodes
    /// `∇²(c T S) = c (T ∇²S + e_T ∇Sᵀ + ∇S e_Tᵀ)`.
    fn cost_hessian(&self, t: f64, sigma: f64, s: &mut Scratch, values: &mut [f64]) -> Result<()> {
        let (nz, tn) = (3 * self.n + 1, 3 * self.n);
        for c in &self.cost_sites {
            let m = c.weights.len();
            self.site_point(&c.site, &s.ctrl, t, &mut s.z);
            self.cost_gradient(c, s)?;
            if let Some(f) = &c.function {
                f.hessian(&s.out[..m], &mut s.phi_hess);
            }
            let scale = sigma * c.quadrature.map_or(1.0, |q| q * t);
            for o in 0..m {
                s.weights[o] = match c.function {
                    Some(_) => scale * s.phi_grad[o],
                    None => scale * 2.0 * c.weights[o] * s.out[o],
                };
            }
            self.eval.hessian(
                &self.spec.model,
                &s.z,
                c.site.tau,
                &self.spec.parameters,
                &c.site.terms,
                &s.weights[..m],
                &mut s.hess,
            )?;
            if c.function.is_some() {
                for o in 0..m {
                    for o2 in 0..m {
                        let f = scale * s.phi_hess[o * m + o2];
                        if f == 0.0 {
                            continue;
                        }
                        let (j, j2) =
                            (&s.jac[o * nz..(o + 1) * nz], &s.jac[o2 * nz..(o2 + 1) * nz]);
                        for a in 0..nz {
                            if j[a] != 0.0 {
                                for b in 0..nz {
                                    s.hess[a * nz + b] += f * j[a] * j2[b];
                                }
                            }
                        }
                    }
                }
            }
            for o in 0..m {
                let f = scale * 2.0 * c.weights[o];
                if f == 0.0 {
                    continue;
                }
                let j = &s.jac[o * nz..(o + 1) * nz];
                for a in 0..nz {
                    if j[a] != 0.0 {
                        for b in 0..nz {
                            s.hess[a * nz + b] += f * j[a] * j[b];
                        }
                    }
                }
            }
            if let Some(q) = c.quadrature {
                for a in 0..nz {
                    let d = sigma * q * s.gz[a];
                    s.hess[tn * nz + a] += d;
                    s.hess[a * nz + tn] += d;
                }
            }
            self.scatter_hessian(&c.site, &s.hess, &mut s.g_loc, values);
        }
        Ok(())
    }
}

/// `weights[o] ← v[row o of the site]` (multipliers or product weights of the site's rows);
/// `false` when they are all zero (the site contributes nothing).
fn site_weights(site: &Site, v: &[f64], weights: &mut [f64]) -> bool {
    let mut any = false;
    for (o, &row) in site.rows.iter().enumerate() {
        weights[o] = v[row];
        any |= v[row] != 0.0;
    }
    any
}

/// Writes NaN into `out` when an evaluation fails (the solver then reports the callback).
fn poison(out: &mut [f64]) {
    out.fill(f64::NAN);
}

impl Problem for SplineProblem {
    fn num_variables(&self) -> usize {
        self.n_vars
    }

    fn num_constraints(&self) -> usize {
        self.n_rows
    }

    fn num_parameters(&self) -> usize {
        self.spec.parameters.len()
    }
    fn nominal_parameters(&self, p: &mut [f64]) {
        p.copy_from_slice(&self.spec.parameters);
    }

    fn bounds(&self, wl: &mut [f64], wu: &mut [f64], gl: &mut [f64], gu: &mut [f64]) {
        let lim = &self.spec.limits;
        for (k, v) in self.var_of.iter().enumerate() {
            if let Some(v) = v {
                let i = k % self.n;
                (wl[*v], wu[*v]) = lim.position_bounds(i);
            }
        }
        if let Some(t) = self.t_var {
            wl[t] = self.t_bounds.0;
            wu[t] = self.t_bounds.1;
        }
        gl.copy_from_slice(&self.row_lower);
        gu.copy_from_slice(&self.row_upper);
    }

    fn initial_point(&self, w: &mut [f64]) {
        w.copy_from_slice(&self.x0);
    }

    fn objective(&self, w: &[f64], _p: &[f64]) -> f64 {
        let t = self.t_of(w);
        let o = &self.spec.objective;
        let mut f = o.time * t;
        if o.pseudo_energy != 0.0 {
            let mut s = self.scratch.borrow_mut();
            self.fill_ctrl(w, &mut s.ctrl);
            let mut e = 0.0;
            for b in &self.energy_rows {
                let d = self.box_value(b, &s.ctrl);
                e += d * d;
            }
            f += o.pseudo_energy * e / (t * t);
        }
        if !self.cost_sites.is_empty() {
            let mut guard = self.scratch.borrow_mut();
            let s = &mut *guard;
            self.fill_ctrl(w, &mut s.ctrl);
            for c in &self.cost_sites {
                self.site_point(&c.site, &s.ctrl, t, &mut s.z);
                match self.cost_value(c, &s.z, &mut s.out) {
                    Ok(v) => f += v,
                    Err(_) => return f64::NAN,
                }
            }
        }
        f
    }

    fn gradient(&self, w: &[f64], _p: &[f64], grad: &mut [f64]) {
        grad.fill(0.0);
        let t = self.t_of(w);
        let o = &self.spec.objective;
        if let Some(tv) = self.t_var {
            grad[tv] += o.time;
        }
        if o.pseudo_energy != 0.0 {
            let mut s = self.scratch.borrow_mut();
            self.fill_ctrl(w, &mut s.ctrl);
            let we = o.pseudo_energy;
            for b in &self.energy_rows {
                let d = self.box_value(b, &s.ctrl);
                for r in 0..2 {
                    if let Some(v) = self.var_of[(b.index + r) * self.n + b.joint] {
                        grad[v] += 2.0 * we * d * b.coeff[r] / (t * t);
                    }
                }
                if let Some(tv) = self.t_var {
                    grad[tv] -= 2.0 * we * d * d / (t * t * t);
                }
            }
        }
        if !self.cost_sites.is_empty() {
            let mut guard = self.scratch.borrow_mut();
            let s = &mut *guard;
            self.fill_ctrl(w, &mut s.ctrl);
            if self.cost_gradients(t, s, grad).is_err() {
                poison(grad);
            }
        }
    }

    fn constraints(&self, w: &[f64], p: &[f64], g: &mut [f64]) {
        let t = self.t_of(w);
        let mut guard = self.scratch.borrow_mut();
        let s = &mut *guard;
        self.fill_ctrl(w, &mut s.ctrl);
        for (row, b) in self.box_rows.iter().enumerate() {
            g[row] = self.box_value(b, &s.ctrl) / t.powi(b.order as i32);
        }
        for site in &self.sites {
            self.site_point(site, &s.ctrl, t, &mut s.z);
            let m = site.rows.len();
            if self
                .eval
                .values(
                    &self.spec.model,
                    &s.z,
                    site.tau,
                    p,
                    &site.terms,
                    &mut s.out[..m],
                )
                .is_err()
            {
                poison(g);
                return;
            }
            for (o, &row) in site.rows.iter().enumerate() {
                g[row] = s.out[o];
            }
        }
    }

    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        self.jac_structure.clone()
    }

    fn jacobian_values(&self, w: &[f64], p: &[f64], values: &mut [f64]) {
        let t = self.t_of(w);
        let mut guard = self.scratch.borrow_mut();
        let s = &mut *guard;
        self.fill_ctrl(w, &mut s.ctrl);
        let n = self.n;
        for b in &self.box_rows {
            let k = b.order as i32;
            let tk = t.powi(-k);
            let mut pos = b.jac_offset;
            for r in 0..=b.order {
                if self.var_of[(b.index + r) * n + b.joint].is_some() {
                    values[pos] = b.coeff[r] * tk;
                    pos += 1;
                }
            }
            if self.t_var.is_some() {
                values[pos] = -(k as f64) * self.box_value(b, &s.ctrl) * tk / t;
            }
        }
        let nz = 3 * n + 1;
        for site in &self.sites {
            self.site_point(site, &s.ctrl, t, &mut s.z);
            let m = site.rows.len();
            if self
                .eval
                .jacobian(
                    &self.spec.model,
                    &s.z,
                    site.tau,
                    p,
                    &site.terms,
                    &mut s.jac[..m * nz],
                )
                .is_err()
            {
                poison(values);
                return;
            }
            let nl = site.vars.len();
            for o in 0..m {
                let out = &mut values[site.jac_offset + o * nl..site.jac_offset + (o + 1) * nl];
                self.chain_row(site, &s.jac[o * nz..(o + 1) * nz], out);
            }
        }
    }

    /// `Jᵀ v` without the Jacobian: the box rows from their coefficients, each site by
    /// `PointDerivatives::weighted_gradient` (one adjoint RNEA for all torque rows of a
    /// check point instead of one per row) and the chain rule to the control points.
    fn jacobian_transpose_product(&self, w: &[f64], p: &[f64], v: &[f64], out: &mut [f64]) -> bool {
        out.fill(0.0);
        let t = self.t_of(w);
        let mut guard = self.scratch.borrow_mut();
        let s = &mut *guard;
        self.fill_ctrl(w, &mut s.ctrl);
        let n = self.n;
        for (row, b) in self.box_rows.iter().enumerate() {
            let lam = v[row];
            if lam == 0.0 {
                continue;
            }
            let k = b.order as i32;
            let tk = t.powi(-k);
            for r in 0..=b.order {
                if let Some(var) = self.var_of[(b.index + r) * n + b.joint] {
                    out[var] += lam * b.coeff[r] * tk;
                }
            }
            if let Some(tv) = self.t_var {
                out[tv] -= lam * (k as f64) * self.box_value(b, &s.ctrl) * tk / t;
            }
        }
        for site in &self.sites {
            let m = site.rows.len();
            if !site_weights(site, v, &mut s.weights) {
                continue;
            }
            self.site_point(site, &s.ctrl, t, &mut s.z);
            if self
                .eval
                .weighted_gradient(
                    &self.spec.model,
                    &s.z,
                    site.tau,
                    p,
                    &site.terms,
                    &s.weights[..m],
                    &mut s.gz,
                )
                .is_err()
            {
                poison(out);
                return true;
            }
            let nl = site.vars.len();
            self.chain_row(site, &s.gz, &mut s.g_loc[..nl]);
            for (u, &var) in site.vars.iter().enumerate() {
                out[var] += s.g_loc[u];
            }
        }
        true
    }

    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        self.hess_structure.clone()
    }

    fn hessian_values(&self, w: &[f64], p: &[f64], sigma: f64, lambda: &[f64], values: &mut [f64]) {
        values.fill(0.0);
        let t = self.t_of(w);
        let mut guard = self.scratch.borrow_mut();
        let s = &mut *guard;
        self.fill_ctrl(w, &mut s.ctrl);
        let n = self.n;
        // Box rows: g = D T^-k.
        if self.t_var.is_some() {
            for (row, b) in self.box_rows.iter().enumerate() {
                let l = lambda[row];
                if l == 0.0 {
                    continue;
                }
                let k = b.order as f64;
                let tk1 = t.powi(-(b.order as i32) - 1);
                let mut pos = b.hess_offset;
                for r in 0..=b.order {
                    if self.var_of[(b.index + r) * n + b.joint].is_some() {
                        values[self.box_hess[pos]] += l * (-k * b.coeff[r] * tk1);
                        pos += 1;
                    }
                }
                let d = self.box_value(b, &s.ctrl);
                values[self.box_hess[pos]] += l * k * (k + 1.0) * d * tk1 / t;
            }
        }
        // Pseudo-energy.
        let we = sigma * self.spec.objective.pseudo_energy;
        if we != 0.0 {
            for b in &self.energy_rows {
                let d = self.box_value(b, &s.ctrl);
                let mut coef = [0.0; 3];
                let mut is_t = [false; 3];
                let mut nl = 0;
                for r in 0..2 {
                    if self.var_of[(b.index + r) * n + b.joint].is_some() {
                        coef[nl] = b.coeff[r];
                        nl += 1;
                    }
                }
                if self.t_var.is_some() {
                    is_t[nl] = true;
                    nl += 1;
                }
                let mut pos = b.hess_offset;
                for a in 0..nl {
                    for c in 0..=a {
                        let h = match (is_t[a], is_t[c]) {
                            (false, false) => 2.0 * coef[a] * coef[c] / (t * t),
                            (true, false) => -4.0 * d * coef[c] / (t * t * t),
                            (false, true) => -4.0 * d * coef[a] / (t * t * t),
                            (true, true) => 6.0 * d * d / (t * t * t * t),
                        };
                        values[self.energy_hess[pos]] += we * h;
                        pos += 1;
                    }
                }
            }
        }
        // Sites.
        for site in &self.sites {
            let m = site.rows.len();
            if !site_weights(site, lambda, &mut s.weights) {
                continue;
            }
            self.site_point(site, &s.ctrl, t, &mut s.z);
            if self
                .eval
                .hessian(
                    &self.spec.model,
                    &s.z,
                    site.tau,
                    p,
                    &site.terms,
                    &s.weights[..m],
                    &mut s.hess,
                )
                .is_err()
            {
                poison(values);
                return;
            }
            self.scatter_hessian(site, &s.hess, &mut s.g_loc, values);
        }
        if !self.cost_sites.is_empty()
            && sigma != 0.0
            && self.cost_hessian(t, sigma, s, values).is_err()
        {
            poison(values);
        }
    }

    fn objective_parameter_gradient(
        &self,
        _w: &[f64],
        _p: &[f64],
        out: &mut [f64],
    ) -> std::result::Result<(), NlpError> {
        out.fill(0.0);
        Ok(())
    }

    fn constraint_parameter_jacobian_structure(
        &self,
    ) -> std::result::Result<Vec<(usize, usize)>, NlpError> {
        Ok(self.param_structure.clone())
    }

    fn constraint_parameter_jacobian_values(
        &self,
        _w: &[f64],
        _p: &[f64],
        values: &mut [f64],
    ) -> std::result::Result<(), NlpError> {
        values.fill(-1.0);
        Ok(())
    }

    fn lagrangian_mixed_hessian_structure(
        &self,
    ) -> std::result::Result<Vec<(usize, usize)>, NlpError> {
        Ok(Vec::new())
    }

    fn lagrangian_mixed_hessian_values(
        &self,
        _w: &[f64],
        _p: &[f64],
        _sigma: f64,
        _lambda: &[f64],
        _values: &mut [f64],
    ) -> std::result::Result<(), NlpError> {
        Ok(())
    }
}
