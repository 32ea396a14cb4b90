//! Arc length of a curve and the arc-length parameterization t̂(l) (thesis Appendix A.1,
//! Algorithm 4 and QP (A.1.2)).

use crate::approx::ConstrainedApproximation;
use crate::curve::{BSpline, Workspace};
use crate::error::{BsplineError, Result};
use crate::knots::KnotVector;

/// Number of Gauss–Legendre nodes of the basic rule of the adaptive quadrature (exact for
/// polynomials of degree 19).
const RULE_POINTS: usize = 10;
/// Maximum bisection depth of the adaptive quadrature.
const MAX_DEPTH: usize = 48;

/// Gauss–Legendre nodes and weights on `[−1, 1]` with `n` points, by Newton's method on the
/// Legendre polynomial `P_n` (nodes increasing). Exact for polynomials of degree `2n − 1`.
///
/// ```
/// let (x, w) = bahn_bspline::gauss_legendre(3);
/// // ∫_{-1}^{1} x⁴ dx = 2/5.
/// let integral: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(4)).sum();
/// assert!((integral - 0.4).abs() < 1e-15);
/// ```
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut nodes = vec![0.0; n];
    let mut weights = vec![0.0; n];
    for i in 0..n {
        // Initial guess for the i-th largest root, then Newton on P_n.
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            let pn = if n == 0 { 1.0 } else { p1 };
            let pn_1 = if n == 1 { 1.0 } else { p0 };
            dp = n as f64 * (x * pn - pn_1) / (x * x - 1.0);
            let step = pn / dp;
            x -= step;
            if step.abs() < 1e-16 {
                break;
            }
        }
        nodes[n - 1 - i] = x;
        weights[n - 1 - i] = 2.0 / ((1.0 - x * x) * dp * dp);
    }
    (nodes, weights)
}

/// The arc length `l(t) = ∫_a^t ‖q'(s)‖ ds` of a curve (A.1.1), in the units of the curve's
/// coordinates.
///
/// Each knot span is integrated by adaptive Gauss–Legendre quadrature (10-point rule,
/// bisection until the rule and its two halves agree); the estimated absolute error of the
/// total length is at most `tolerance`, distributed over the spans in proportion to their
/// parameter length. A span that does not converge within 48 bisections is an error.
///
/// ```
/// use bahn_bspline::{ArcLength, BSpline, KnotVector};
/// // A straight line from (0, 0) to (3, 4), parameterized non-uniformly.
/// let c = BSpline::new(KnotVector::open_uniform(2, 3)?, 2, vec![0.0, 0.0, 0.3, 0.4, 3.0, 4.0])?;
/// let l = ArcLength::new(&c, 1e-12)?;
/// assert!((l.total() - 5.0).abs() < 1e-12);
/// # Ok::<(), bahn_bspline::BsplineError>(())
/// ```
#[derive(Debug, Clone)]
pub struct ArcLength {
    derivative: BSpline,
    breakpoints: Vec<f64>,
    cumulative: Vec<f64>,
    tolerance: f64,
    nodes: Vec<f64>,
    weights: Vec<f64>,
}

impl ArcLength {
    /// Integrates the length of `curve` at its breakpoints with absolute tolerance
    /// `tolerance > 0`.
    ///
    /// ```
    /// # use bahn_bspline::{ArcLength, BSpline, KnotVector};
    /// let c = BSpline::new(KnotVector::open_uniform(1, 2).unwrap(), 1, vec![0.0, 2.0]).unwrap();
    /// assert!(ArcLength::new(&c, 0.0).is_err());
    /// ```
    pub fn new(curve: &BSpline, tolerance: f64) -> Result<Self> {
        if !(tolerance.is_finite() && tolerance > 0.0) {
            return Err(BsplineError::InvalidArgument {
                name: "tolerance",
                value: tolerance,
                reason: "the quadrature tolerance must be finite and positive",
            });
        }
        let (nodes, weights) = gauss_legendre(RULE_POINTS);
        let derivative = curve.derivative_curve();
        let breakpoints = curve.knots().breakpoints();
        let mut this = Self {
            derivative,
            cumulative: vec![0.0; breakpoints.len()],
            breakpoints,
            tolerance,
            nodes,
            weights,
        };
        let mut ws = this.derivative.workspace();
        let mut speed = vec![0.0; this.derivative.dim()];
        for k in 1..this.breakpoints.len() {
            let (t0, t1) = (this.breakpoints[k - 1], this.breakpoints[k]);
            let piece = this.integrate(t0, t1, &mut ws, &mut speed)?;
            this.cumulative[k] = this.cumulative[k - 1] + piece;
        }
        Ok(this)
    }

    /// The total length `l(b)`.
    ///
    /// ```
    /// # use bahn_bspline::{ArcLength, BSpline, KnotVector};
    /// let c = BSpline::new(KnotVector::open_uniform(1, 2).unwrap(), 1, vec![0.0, -2.0]).unwrap();
    /// assert!((ArcLength::new(&c, 1e-12).unwrap().total() - 2.0).abs() < 1e-12);
    /// ```
    pub fn total(&self) -> f64 {
        *self
            .cumulative
            .last()
            .expect("a knot vector has at least two breakpoints")
    }

    /// The distinct knots (breakpoints) of the curve and the arc length at each of them.
    ///
    /// ```
    /// # use bahn_bspline::{ArcLength, BSpline, KnotVector};
    /// let c = BSpline::new(KnotVector::open_uniform(1, 3).unwrap(), 1, vec![0.0, 1.0, 3.0]).unwrap();
    /// let l = ArcLength::new(&c, 1e-12).unwrap();
    /// let (taus, lengths) = l.breakpoints();
    /// assert_eq!(taus, &[0.0, 0.5, 1.0]);
    /// assert!((lengths[1] - 1.0).abs() < 1e-12 && (lengths[2] - 3.0).abs() < 1e-12);
    /// ```
    pub fn breakpoints(&self) -> (&[f64], &[f64]) {
        (&self.breakpoints, &self.cumulative)
    }

    /// `l(t)` for `t` in the domain.
    ///
    /// ```
    /// # use bahn_bspline::{ArcLength, BSpline, KnotVector};
    /// let c = BSpline::new(KnotVector::open_uniform(1, 2).unwrap(), 2, vec![0.0, 0.0, 3.0, 4.0]).unwrap();
    /// let l = ArcLength::new(&c, 1e-12).unwrap();
    /// assert!((l.length_at(0.5).unwrap() - 2.5).abs() < 1e-12);
    /// assert!(l.length_at(2.0).is_err());
    /// ```
    pub fn length_at(&self, t: f64) -> Result<f64> {
        let (a, b) = (self.breakpoints[0], self.total_domain_end());
        if t.is_nan() || t < a || t > b {
            return Err(BsplineError::ParameterOutOfDomain { t, a, b });
        }
        let k = self.breakpoints.partition_point(|&s| s <= t) - 1;
        if self.breakpoints[k] == t {
            return Ok(self.cumulative[k]);
        }
        let mut ws = self.derivative.workspace();
        let mut speed = vec![0.0; self.derivative.dim()];
        Ok(self.cumulative[k] + self.integrate(self.breakpoints[k], t, &mut ws, &mut speed)?)
    }

    fn total_domain_end(&self) -> f64 {
        *self.breakpoints.last().expect("at least two breakpoints")
    }

    fn speed(&self, t: f64, ws: &mut Workspace, v: &mut [f64]) -> f64 {
        // t stays inside the domain by construction.
        match self.derivative.evaluate_into(t, ws, v) {
            Ok(()) => v.iter().map(|x| x * x).sum::<f64>().sqrt(),
            Err(_) => f64::NAN,
        }
    }

    fn rule(&self, t0: f64, t1: f64, ws: &mut Workspace, v: &mut [f64]) -> f64 {
        let (mid, half) = (0.5 * (t0 + t1), 0.5 * (t1 - t0));
        let mut sum = 0.0;
        for (x, w) in self.nodes.iter().zip(&self.weights) {
            sum += w * self.speed(mid + half * x, ws, v);
        }
        sum * half
    }

    fn integrate(&self, t0: f64, t1: f64, ws: &mut Workspace, v: &mut [f64]) -> Result<f64> {
        let (a, b) = (self.breakpoints[0], self.total_domain_end());
        let tol = self.tolerance * (t1 - t0) / (b - a);
        let whole = self.rule(t0, t1, ws, v);
        self.refine(t0, t1, whole, tol, 0, ws, v)
    }

    fn refine(
        &self,
        t0: f64,
        t1: f64,
        whole: f64,
        tol: f64,
        depth: usize,
        ws: &mut Workspace,
        v: &mut [f64],
    ) -> Result<f64> {
        let mid = 0.5 * (t0 + t1);
        let left = self.rule(t0, mid, ws, v);
        let right = self.rule(mid, t1, ws, v);
        let error = (left + right - whole).abs();
        if error <= tol || (error <= 1e-15 * (left + right).abs()) {
            return Ok(left + right);
        }
        if depth >= MAX_DEPTH || !error.is_finite() {
            return Err(BsplineError::QuadratureFailed {
                t0,
                t1,
                tolerance: tol,
                error,
            });
        }
        Ok(self.refine(t0, mid, left, 0.5 * tol, depth + 1, ws, v)?
            + self.refine(mid, t1, right, 0.5 * tol, depth + 1, ws, v)?)
    }
}

/// Settings of [`arc_length_parameterization`].
///
/// ```
/// use bahn_bspline::ArcLengthSettings;
/// let s = ArcLengthSettings { n_control_points: 40, ..Default::default() };
/// assert_eq!(s.degree, 3);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArcLengthSettings {
    /// Degree of t̂(l); choose at least the degree of the curve to keep its smoothness.
    pub degree: usize,
    /// Number of control points of t̂(l) (open-uniform knots on `[0, L]`); at least the number
    /// of distinct knots of the curve, which t̂ interpolates.
    pub n_control_points: usize,
    /// Intermediate points per knot interval that t̂ fits in the least-squares sense (N of
    /// Algorithm 4).
    pub intermediate_points: usize,
    /// Absolute tolerance of the arc-length quadrature (length units).
    pub tolerance: f64,
}

impl Default for ArcLengthSettings {
    fn default() -> Self {
        Self {
            degree: 3,
            n_control_points: 12,
            intermediate_points: 16,
            tolerance: 1e-10,
        }
    }
}

/// The arc-length parameterization `t̂(l)`, `l ∈ [0, L]`, of a curve as a scalar B-spline
/// (Algorithm 4, QP (A.1.2)): it interpolates `(l(τ_k), τ_k)` at the distinct knots `τ_k` and
/// fits `intermediate_points` equally spaced parameters per knot interval in the
/// least-squares sense. `q(t̂(l))` then moves along the curve at approximately unit speed.
///
/// Errors: a curve of zero length or one that stands still over a whole knot interval
/// ([`BsplineError::InvalidArgument`]), more distinct knots than control points
/// ([`BsplineError::TooManyConstraints`]), too few fitting points
/// ([`BsplineError::RankDeficient`]).
///
/// ```
/// use bahn_bspline::{arc_length_parameterization, ArcLengthSettings, BSpline, KnotVector};
/// // A line traversed with non-uniform speed: q(t) = t + t² on [0, 1], so l(t) = t + t².
/// let c = BSpline::new(KnotVector::open_uniform(2, 3)?, 1, vec![0.0, 0.5, 2.0])?;
/// let t_hat = arc_length_parameterization(&c, &ArcLengthSettings::default())?;
/// assert!((t_hat.domain().1 - 2.0).abs() < 1e-12);
/// let t = t_hat.evaluate(0.75)?[0]; // l = 0.75 is reached at t = 0.5
/// assert!((t - 0.5).abs() < 1e-5);
/// # Ok::<(), bahn_bspline::BsplineError>(())
/// ```
pub fn arc_length_parameterization(
    curve: &BSpline,
    settings: &ArcLengthSettings,
) -> Result<BSpline> {
    let arc = ArcLength::new(curve, settings.tolerance)?;
    let total = arc.total();
    if !(total > 0.0) {
        return Err(BsplineError::InvalidArgument {
            name: "curve length",
            value: total,
            reason: "a curve of zero length has no arc-length parameterization",
        });
    }
    let (taus, lengths) = arc.breakpoints();
    for k in 1..lengths.len() {
        if !(lengths[k] > lengths[k - 1]) {
            return Err(BsplineError::InvalidArgument {
                name: "knot interval start",
                value: taus[k - 1],
                reason: "the curve stands still over this knot interval, so t(l) is not a function",
            });
        }
    }
    let knots =
        KnotVector::open_uniform_on(settings.degree, settings.n_control_points, 0.0, total)?;
    let mut fit = ConstrainedApproximation::new(knots, 1)?;
    let n = settings.intermediate_points;
    for k in 1..taus.len() {
        for i in 1..=n {
            let tau = taus[k - 1] + (taus[k] - taus[k - 1]) * i as f64 / (n + 1) as f64;
            let l = arc.length_at(tau)?.clamp(0.0, total);
            fit.fit(l, &[tau])?;
        }
    }
    for (k, &tau) in taus.iter().enumerate() {
        fit.constrain(lengths[k].min(total), &[tau])?;
    }
    fit.solve()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::interpolate;

    #[test]
    fn gauss_legendre_integrates_polynomials_exactly() {
        for n in 1..=12 {
            let (x, w) = gauss_legendre(n);
            for deg in 0..2 * n {
                let integral: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(deg as i32)).sum();
                let exact = if deg % 2 == 1 {
                    0.0
                } else {
                    2.0 / (deg + 1) as f64
                };
                assert!(
                    (integral - exact).abs() < 1e-14,
                    "n {n} degree {deg}: {integral}"
                );
            }
        }
    }

    #[test]
    fn parabola_length_matches_closed_form() {
        // (t, t²) for t in [−1, 2]: a quadratic Bézier curve; length from the antiderivative.
        let kv = KnotVector::open_uniform_on(2, 3, -1.0, 2.0).unwrap();
        let c = BSpline::new(kv, 2, vec![-1.0, 1.0, 0.5, -2.0, 2.0, 4.0]).unwrap();
        let antiderivative =
            |x: f64| 0.5 * x * (1.0 + 4.0 * x * x).sqrt() + 0.25 * (2.0 * x).asinh();
        let l = ArcLength::new(&c, 1e-13).unwrap();
        let exact = antiderivative(2.0) - antiderivative(-1.0);
        assert!(
            (l.total() - exact).abs() < 1e-12,
            "{} vs {exact}",
            l.total()
        );
        for i in 0..=30 {
            let t = -1.0 + 0.1 * i as f64;
            let exact = antiderivative(t) - antiderivative(-1.0);
            assert!((l.length_at(t).unwrap() - exact).abs() < 1e-12);
        }
    }

    /// A cubic B-spline interpolating a circle arc of radius r and angle φ at `n` points.
    fn circle_arc(r: f64, phi: f64, n: usize) -> BSpline {
        let kv = KnotVector::open_uniform(3, n).unwrap();
        let g = kv.greville();
        let pts: Vec<f64> = g
            .iter()
            .flat_map(|&t| [r * (phi * t).cos(), r * (phi * t).sin()])
            .collect();
        interpolate(kv, &g, &pts, 2).unwrap()
    }

    #[test]
    fn circle_arc_length_is_r_phi() {
        // Interpolation error of a cubic with 200 points on a 2 rad arc is ~1e-10 relative;
        // the length must match r·φ to that order.
        let (r, phi) = (0.7, 2.0);
        let c = circle_arc(r, phi, 200);
        let l = ArcLength::new(&c, 1e-12).unwrap();
        assert!(
            (l.total() - r * phi).abs() < 1e-8 * r * phi,
            "{} vs {}",
            l.total(),
            r * phi
        );
    }

    #[test]
    fn parameterization_interpolates_knots_and_inverts_length() {
        let c = circle_arc(1.0, 1.5, 8);
        let arc = ArcLength::new(&c, 1e-12).unwrap();
        let settings = ArcLengthSettings {
            degree: 3,
            n_control_points: 30,
            intermediate_points: 10,
            tolerance: 1e-12,
        };
        let t_hat = arc_length_parameterization(&c, &settings).unwrap();
        let (taus, lengths) = arc.breakpoints();
        for (tau, l) in taus.iter().zip(lengths) {
            assert!((t_hat.evaluate(*l).unwrap()[0] - tau).abs() < 1e-10);
        }
        for i in 0..=100 {
            let t = i as f64 / 100.0;
            let back = t_hat.evaluate(arc.length_at(t).unwrap()).unwrap()[0];
            assert!((back - t).abs() < 1e-5, "t {t}: {back}");
        }
    }

    #[test]
    fn degenerate_curves_are_errors() {
        let flat = BSpline::new(KnotVector::open_uniform(2, 4).unwrap(), 1, vec![1.0; 4]).unwrap();
        assert!(matches!(
            arc_length_parameterization(&flat, &ArcLengthSettings::default()),
            Err(BsplineError::InvalidArgument { .. })
        ));
        let c = circle_arc(1.0, 1.0, 30);
        let few = ArcLengthSettings {
            n_control_points: 10,
            ..Default::default()
        };
        assert!(matches!(
            arc_length_parameterization(&c, &few),
            Err(BsplineError::TooManyConstraints { .. })
        ));
    }
}
