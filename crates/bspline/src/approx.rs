//! Constrained approximation (thesis Section 2.2.4, (2.2.11)): least-squares fitting of
//! values and derivatives with equality constraints, solved through its KKT system.

use crate::curve::{BSpline, check_finite};
use crate::error::{BsplineError, Result};
use crate::knots::{BasisScratch, KnotVector};
use faer::Mat;
use faer::linalg::solvers::Solve;

/// Pivot ratio (smallest / largest, after equilibration) below which the KKT matrix is
/// treated as singular.
const RANK_TOLERANCE: f64 = 1e-12;

#[derive(Debug, Clone, PartialEq)]
struct Condition {
    t: f64,
    order: usize,
    weight: f64,
    values: Vec<f64>,
}

/// An equality-constrained least-squares B-spline fit (2.2.11):
///
/// minimize over the control points `d`:  `½ Σ_i w_i ‖q^(k_i)(t_i) − y_i‖²`
/// subject to `q^(k_j)(t_j) = z_j` for every constraint `j`,
///
/// for a fixed knot vector. The coordinates decouple, so one KKT matrix
/// `[AᵀWA  Cᵀ; C  0]` is factored once (faer's full-pivoting LU, after symmetric
/// equilibration) and solved for all `dim` right-hand sides. If the data do not determine
/// every control point, or the constraints are dependent, [`ConstrainedApproximation::solve`]
/// returns [`BsplineError::RankDeficient`] instead of an arbitrary curve; more constraints
/// than control points give [`BsplineError::TooManyConstraints`].
///
/// ```
/// use bahn_bspline::{ConstrainedApproximation, KnotVector};
/// // Fit noisy samples of sin(2πt) with a cubic, pinned to 0 at both ends with zero slope at t = 0.
/// let knots = KnotVector::open_uniform(3, 8)?;
/// let mut fit = ConstrainedApproximation::new(knots, 1)?;
/// for i in 0..=40 {
///     let t = i as f64 / 40.0;
///     fit.fit(t, &[(2.0 * std::f64::consts::PI * t).sin()])?;
/// }
/// fit.constrain(0.0, &[0.0])?.constrain(1.0, &[0.0])?.constrain_derivative(0.0, 1, &[0.0])?;
/// let curve = fit.solve()?;
/// assert!(curve.evaluate(1.0)?[0].abs() < 1e-12);
/// assert!(curve.derivatives(0.0, 1)?[1].abs() < 1e-10);
/// assert!((curve.evaluate(0.25)?[0] - 1.0).abs() < 0.1);
/// # Ok::<(), bahn_bspline::BsplineError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct ConstrainedApproximation {
    knots: KnotVector,
    dim: usize,
    fits: Vec<Condition>,
    constraints: Vec<Condition>,
}

impl ConstrainedApproximation {
    /// An empty problem for curves in `R^dim` on the given knots.
    ///
    /// ```
    /// # use bahn_bspline::{ConstrainedApproximation, KnotVector};
    /// assert!(ConstrainedApproximation::new(KnotVector::open_uniform(2, 5).unwrap(), 0).is_err());
    /// ```
    pub fn new(knots: KnotVector, dim: usize) -> Result<Self> {
        if dim == 0 {
            return Err(BsplineError::ZeroDimension);
        }
        Ok(Self {
            knots,
            dim,
            fits: Vec::new(),
            constraints: Vec::new(),
        })
    }

    fn condition(&self, t: f64, order: usize, weight: f64, values: &[f64]) -> Result<Condition> {
        self.knots.check_parameter(t)?;
        if values.len() != self.dim {
            return Err(BsplineError::DimensionMismatch {
                what: "data values (dim)",
                expected: self.dim,
                got: values.len(),
            });
        }
        check_finite("data value", values)?;
        if !(weight.is_finite() && weight > 0.0) {
            return Err(BsplineError::InvalidArgument {
                name: "weight",
                value: weight,
                reason: "weights must be finite and positive",
            });
        }
        Ok(Condition {
            t,
            order,
            weight,
            values: values.to_vec(),
        })
    }

    /// Adds the least-squares term `‖q(t) − values‖²` (weight 1).
    ///
    /// ```
    /// # use bahn_bspline::{ConstrainedApproximation, KnotVector};
    /// let mut fit = ConstrainedApproximation::new(KnotVector::open_uniform(1, 2).unwrap(), 1).unwrap();
    /// fit.fit(0.0, &[1.0]).unwrap().fit(1.0, &[3.0]).unwrap();
    /// assert_eq!(fit.solve().unwrap().evaluate(0.5).unwrap(), vec![2.0]);
    /// ```
    pub fn fit(&mut self, t: f64, values: &[f64]) -> Result<&mut Self> {
        self.fit_derivative(t, 0, values, 1.0)
    }

    /// Adds the least-squares term `weight · ‖q^(order)(t) − values‖²`.
    ///
    /// ```
    /// # use bahn_bspline::{ConstrainedApproximation, KnotVector};
    /// let mut fit = ConstrainedApproximation::new(KnotVector::open_uniform(1, 2).unwrap(), 1).unwrap();
    /// fit.fit(0.0, &[0.0]).unwrap().fit_derivative(0.5, 1, &[2.0], 10.0).unwrap();
    /// let c = fit.solve().unwrap();
    /// assert!((c.evaluate(1.0).unwrap()[0] - 2.0).abs() < 1e-12);
    /// ```
    pub fn fit_derivative(
        &mut self,
        t: f64,
        order: usize,
        values: &[f64],
        weight: f64,
    ) -> Result<&mut Self> {
        let c = self.condition(t, order, weight, values)?;
        self.fits.push(c);
        Ok(self)
    }

    /// Adds the equality constraint `q(t) = values` (a point to interpolate).
    ///
    /// ```
    /// # use bahn_bspline::{ConstrainedApproximation, KnotVector};
    /// let mut fit = ConstrainedApproximation::new(KnotVector::open_uniform(1, 2).unwrap(), 1).unwrap();
    /// fit.constrain(0.0, &[1.0]).unwrap().constrain(1.0, &[1.0]).unwrap();
    /// assert_eq!(fit.n_constraints(), 2);
    /// ```
    pub fn constrain(&mut self, t: f64, values: &[f64]) -> Result<&mut Self> {
        self.constrain_derivative(t, 0, values)
    }

    /// Adds the equality constraint `q^(order)(t) = values` (e.g. a prescribed end velocity).
    ///
    /// ```
    /// # use bahn_bspline::{ConstrainedApproximation, KnotVector};
    /// let mut fit = ConstrainedApproximation::new(KnotVector::open_uniform(3, 4).unwrap(), 1).unwrap();
    /// fit.constrain(0.0, &[0.0]).unwrap().constrain(1.0, &[1.0]).unwrap();
    /// fit.constrain_derivative(0.0, 1, &[0.0]).unwrap().constrain_derivative(1.0, 1, &[0.0]).unwrap();
    /// let c = fit.solve().unwrap(); // the rest-to-rest cubic 3t² − 2t³
    /// assert!((c.evaluate(0.5).unwrap()[0] - 0.5).abs() < 1e-12);
    /// ```
    pub fn constrain_derivative(
        &mut self,
        t: f64,
        order: usize,
        values: &[f64],
    ) -> Result<&mut Self> {
        let c = self.condition(t, order, 1.0, values)?;
        self.constraints.push(c);
        Ok(self)
    }

    /// The number of least-squares terms.
    ///
    /// ```
    /// # use bahn_bspline::{ConstrainedApproximation, KnotVector};
    /// let fit = ConstrainedApproximation::new(KnotVector::open_uniform(1, 2).unwrap(), 1).unwrap();
    /// assert_eq!(fit.n_fits(), 0);
    /// ```
    pub fn n_fits(&self) -> usize {
        self.fits.len()
    }

    /// The number of equality constraints.
    ///
    /// ```
    /// # use bahn_bspline::{ConstrainedApproximation, KnotVector};
    /// let fit = ConstrainedApproximation::new(KnotVector::open_uniform(1, 2).unwrap(), 1).unwrap();
    /// assert_eq!(fit.n_constraints(), 0);
    /// ```
    pub fn n_constraints(&self) -> usize {
        self.constraints.len()
    }

    /// Solves the KKT system and returns the fitted curve.
    ///
    /// ```
    /// use bahn_bspline::{BsplineError, ConstrainedApproximation, KnotVector};
    /// // Four control points but data at only two parameters: underdetermined.
    /// let mut fit = ConstrainedApproximation::new(KnotVector::open_uniform(3, 4).unwrap(), 1).unwrap();
    /// fit.fit(0.0, &[0.0]).unwrap().fit(1.0, &[1.0]).unwrap();
    /// assert!(matches!(fit.solve(), Err(BsplineError::RankDeficient { .. })));
    /// ```
    pub fn solve(&self) -> Result<BSpline> {
        let n = self.knots.n_control_points();
        let m = self.constraints.len();
        if m > n {
            return Err(BsplineError::TooManyConstraints {
                constraints: m,
                control_points: n,
            });
        }
        let p = self.knots.degree();
        let w = p + 1;
        let dim = self.dim;
        let size = n + m;
        let mut kkt = Mat::<f64>::zeros(size, size);
        let mut rhs = Mat::<f64>::zeros(size, dim);
        let mut scratch = BasisScratch::new(p);
        let mut ders = Vec::new();
        // Row of q^(order)(t) w.r.t. the control points: ders[order*w..] for order ≤ p; orders
        // above p vanish (a zero row).
        let mut row = |cond: &Condition, ders: &mut Vec<f64>| -> usize {
            let order = cond.order.min(p + 1);
            ders.resize((order + 1) * w, 0.0);
            ders.fill(0.0);
            let span = self.knots.span_unchecked(cond.t);
            self.knots
                .basis_derivatives(span, cond.t, order.min(p), &mut scratch, ders);
            span - p
        };
        for cond in &self.fits {
            let first = row(cond, &mut ders);
            let order = cond.order.min(p + 1);
            let b = &ders[order * w..(order + 1) * w];
            for r in 0..w {
                for s in 0..w {
                    kkt[(first + r, first + s)] += cond.weight * b[r] * b[s];
                }
                for c in 0..dim {
                    rhs[(first + r, c)] += cond.weight * b[r] * cond.values[c];
                }
            }
        }
        for (i, cond) in self.constraints.iter().enumerate() {
            let first = row(cond, &mut ders);
            let order = cond.order.min(p + 1);
            let b = &ders[order * w..(order + 1) * w];
            for r in 0..w {
                kkt[(n + i, first + r)] = b[r];
                kkt[(first + r, n + i)] = b[r];
            }
            for c in 0..dim {
                rhs[(n + i, c)] = cond.values[c];
            }
        }
        // Symmetric equilibration S K S with S = diag(1/sqrt(max_j |K_ij|)), so that the pivot
        // ratio does not depend on the units of derivative constraints.
        let mut scale = vec![0.0; size];
        for i in 0..size {
            let max = (0..size).map(|j| kkt[(i, j)].abs()).fold(0.0, f64::max);
            if max == 0.0 {
                return Err(BsplineError::RankDeficient {
                    control_points: n,
                    ratio: 0.0,
                });
            }
            scale[i] = 1.0 / max.sqrt();
        }
        for i in 0..size {
            for j in 0..size {
                kkt[(i, j)] *= scale[i] * scale[j];
            }
            for c in 0..dim {
                rhs[(i, c)] *= scale[i];
            }
        }
        let lu = kkt.full_piv_lu();
        let u = lu.U();
        let (mut min_pivot, mut max_pivot) = (f64::INFINITY, 0.0f64);
        for i in 0..size {
            let d = u[(i, i)].abs();
            min_pivot = min_pivot.min(d);
            max_pivot = max_pivot.max(d);
        }
        let ratio = if max_pivot > 0.0 {
            min_pivot / max_pivot
        } else {
            0.0
        };
        if !(ratio >= RANK_TOLERANCE) {
            return Err(BsplineError::RankDeficient {
                control_points: n,
                ratio,
            });
        }
        let x = lu.solve(&rhs);
        let mut ctrl = vec![0.0; n * dim];
        for j in 0..n {
            for c in 0..dim {
                ctrl[j * dim + c] = x[(j, c)] * scale[j];
            }
        }
        BSpline::new(self.knots.clone(), dim, ctrl)
    }
}

/// Interpolates `points` (row-major, `params.len() × dim`) at `params` with a curve on the
/// given knots: the constrained approximation with only equality constraints. The number of
/// points must equal the number of control points, and the parameters must satisfy the
/// Schoenberg–Whitney condition (else [`BsplineError::RankDeficient`]).
///
/// ```
/// use bahn_bspline::{interpolate, KnotVector};
/// let knots = KnotVector::open_uniform(2, 4)?;
/// let params = knots.greville();
/// let curve = interpolate(knots, &params, &[0.0, 1.0, 0.0, 1.0], 1)?;
/// assert!((curve.evaluate(params[1])?[0] - 1.0).abs() < 1e-12);
/// # Ok::<(), bahn_bspline::BsplineError>(())
/// ```
pub fn interpolate(
    knots: KnotVector,
    params: &[f64],
    points: &[f64],
    dim: usize,
) -> Result<BSpline> {
    if points.len() != params.len() * dim {
        return Err(BsplineError::DimensionMismatch {
            what: "points (params.len() * dim)",
            expected: params.len() * dim,
            got: points.len(),
        });
    }
    let mut problem = ConstrainedApproximation::new(knots, dim)?;
    for (i, &t) in params.iter().enumerate() {
        problem.constrain(t, &points[i * dim..(i + 1) * dim])?;
    }
    problem.solve()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constraints_hold_to_1e10_and_fit_is_least_squares() {
        let knots = KnotVector::open_uniform_on(4, 12, 0.0, 3.0).unwrap();
        let mut fit = ConstrainedApproximation::new(knots, 2).unwrap();
        for i in 0..=90 {
            let t = 3.0 * i as f64 / 90.0;
            fit.fit(t, &[t.sin() + 0.01 * (7.0 * t).cos(), t * t])
                .unwrap();
        }
        fit.constrain(0.0, &[0.1, -0.2]).unwrap();
        fit.constrain(3.0, &[0.2, 9.5]).unwrap();
        fit.constrain(1.7, &[1.0, 3.0]).unwrap();
        fit.constrain_derivative(0.0, 1, &[1.0, 0.0]).unwrap();
        fit.constrain_derivative(3.0, 2, &[0.0, 2.0]).unwrap();
        let c = fit.solve().unwrap();
        let check = |t: f64, k: usize, z: [f64; 2]| {
            let d = c.derivatives(t, k).unwrap();
            for j in 0..2 {
                assert!(
                    (d[k * 2 + j] - z[j]).abs() < 1e-10,
                    "t {t} k {k}: {} vs {}",
                    d[k * 2 + j],
                    z[j]
                );
            }
        };
        check(0.0, 0, [0.1, -0.2]);
        check(3.0, 0, [0.2, 9.5]);
        check(1.7, 0, [1.0, 3.0]);
        check(0.0, 1, [1.0, 0.0]);
        check(3.0, 2, [0.0, 2.0]);

        // Optimality: every direction δ that keeps the constraints (the solution of the same
        // constraints with zero right-hand sides and arbitrary data) must be a direction of zero
        // slope of the objective: f(c + εδ) = f(c − εδ) for this quadratic.
        let data = |t: f64| [t.sin() + 0.01 * (7.0 * t).cos(), t * t];
        let objective = |ctrl: &[f64]| -> f64 {
            let curve = BSpline::new(c.knots().clone(), 2, ctrl.to_vec()).unwrap();
            (0..=90)
                .map(|i| {
                    let t = 3.0 * i as f64 / 90.0;
                    let q = curve.evaluate(t).unwrap();
                    let y = data(t);
                    (q[0] - y[0]).powi(2) + (q[1] - y[1]).powi(2)
                })
                .sum()
        };
        let mut null = ConstrainedApproximation::new(c.knots().clone(), 2).unwrap();
        for i in 0..=30 {
            let t = 0.1 * i as f64;
            null.fit(t, &[(3.0 * t).cos(), 1.0 - t]).unwrap();
        }
        for cond in &fit.constraints {
            null.constrain_derivative(cond.t, cond.order, &[0.0, 0.0])
                .unwrap();
        }
        let delta = null.solve().unwrap();
        let eps = 1e-2;
        let plus: Vec<f64> = c
            .control_points()
            .iter()
            .zip(delta.control_points())
            .map(|(a, b)| a + eps * b)
            .collect();
        let minus: Vec<f64> = c
            .control_points()
            .iter()
            .zip(delta.control_points())
            .map(|(a, b)| a - eps * b)
            .collect();
        let (f0, fp, fm) = (
            objective(c.control_points()),
            objective(&plus),
            objective(&minus),
        );
        assert!(fp > f0 && fm > f0);
        assert!(
            (fp - fm).abs() < 1e-9 * (fp - f0),
            "slope along the constraint nullspace: {}",
            fp - fm
        );
    }

    #[test]
    fn interpolation_reproduces_points_and_polynomials() {
        // A cubic spline reproduces a cubic polynomial exactly from interpolation data.
        let knots = KnotVector::new(
            vec![0.0, 0.0, 0.0, 0.0, 0.3, 0.4, 0.9, 1.0, 1.0, 1.0, 1.0],
            3,
        )
        .unwrap();
        let g = knots.greville();
        let f = |t: f64| 1.0 - 2.0 * t + 0.5 * t * t + 3.0 * t * t * t;
        let pts: Vec<f64> = g.iter().map(|&t| f(t)).collect();
        let c = interpolate(knots, &g, &pts, 1).unwrap();
        for i in 0..=50 {
            let t = i as f64 / 50.0;
            assert!((c.evaluate(t).unwrap()[0] - f(t)).abs() < 1e-12);
        }
    }

    #[test]
    fn bad_problems_are_reported() {
        let knots = KnotVector::open_uniform(3, 5).unwrap();
        let mut too_many = ConstrainedApproximation::new(knots.clone(), 1).unwrap();
        for i in 0..6 {
            too_many.constrain(i as f64 / 5.0, &[0.0]).unwrap();
        }
        assert!(matches!(
            too_many.solve(),
            Err(BsplineError::TooManyConstraints {
                constraints: 6,
                control_points: 5
            })
        ));
        // Dependent constraints: the same point twice.
        let mut dependent = ConstrainedApproximation::new(knots.clone(), 1).unwrap();
        for i in 0..=20 {
            dependent.fit(i as f64 / 20.0, &[1.0]).unwrap();
        }
        dependent
            .constrain(0.5, &[1.0])
            .unwrap()
            .constrain(0.5, &[1.0])
            .unwrap();
        assert!(matches!(
            dependent.solve(),
            Err(BsplineError::RankDeficient { .. })
        ));
        // Schoenberg–Whitney violated: all interpolation parameters in one half.
        let params = [0.0, 0.05, 0.1, 0.15, 0.2];
        assert!(matches!(
            interpolate(knots.clone(), &params, &[0.0; 5], 1),
            Err(BsplineError::RankDeficient { .. })
        ));
        let mut fit = ConstrainedApproximation::new(knots, 2).unwrap();
        assert!(fit.fit(0.5, &[1.0]).is_err());
        assert!(fit.fit(1.5, &[1.0, 2.0]).is_err());
        assert!(fit.fit_derivative(0.5, 0, &[1.0, 2.0], -1.0).is_err());
        assert!(fit.fit(0.5, &[f64::NAN, 2.0]).is_err());
    }
}
