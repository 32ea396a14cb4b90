//! Initial guesses: the nearest configuration that reaches a tip position (a small NLP), and
//! joint-space interpolation between two configurations on the Greville abscissae.

use std::cell::RefCell;

use bahn_dynamics::DynamicModel;
use bahn_nlp::{Problem, Settings, SolveStatus, Solver};

use crate::error::{OcpError, Result};
use crate::point::{PointDerivatives, PointTerm, evaluator};
use crate::spline::smoothstep;

/// `min ‖q − q₀‖²  s.t.  r_axis(q) = value for each target, lower ≤ q ≤ upper`.
struct NearestConfiguration<'a> {
    model: &'a DynamicModel,
    q0: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    terms: Vec<PointTerm>,
    values: Vec<f64>,
    eval: Box<dyn PointDerivatives>,
    z: RefCell<(Vec<f64>, Vec<f64>, Vec<f64>)>,
}

impl NearestConfiguration<'_> {
    fn point(&self, q: &[f64], z: &mut [f64]) {
        let n = q.len();
        z.fill(0.0);
        z[..n].copy_from_slice(q);
        z[3 * n] = 1.0;
    }
}

impl Problem for NearestConfiguration<'_> {
    fn num_variables(&self) -> usize {
        self.q0.len()
    }
    fn num_constraints(&self) -> usize {
        self.terms.len()
    }
    fn bounds(&self, wl: &mut [f64], wu: &mut [f64], gl: &mut [f64], gu: &mut [f64]) {
        wl.copy_from_slice(&self.lower);
        wu.copy_from_slice(&self.upper);
        gl.copy_from_slice(&self.values);
        gu.copy_from_slice(&self.values);
    }
    fn initial_point(&self, w: &mut [f64]) {
        for i in 0..w.len() {
            w[i] = self.q0[i].clamp(self.lower[i], self.upper[i]);
        }
    }
    fn objective(&self, w: &[f64], _p: &[f64]) -> f64 {
        w.iter().zip(&self.q0).map(|(a, b)| (a - b) * (a - b)).sum()
    }
    fn gradient(&self, w: &[f64], _p: &[f64], g: &mut [f64]) {
        for i in 0..w.len() {
            g[i] = 2.0 * (w[i] - self.q0[i]);
        }
    }
    fn constraints(&self, w: &[f64], p: &[f64], g: &mut [f64]) {
        let mut s = self.z.borrow_mut();
        let (z, _, _) = &mut *s;
        self.point(w, z);
        if self
            .eval
            .values(self.model, z, 1.0, p, &self.terms, g)
            .is_err()
        {
            g.fill(f64::NAN);
        }
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        let n = self.q0.len();
        (0..self.terms.len())
            .flat_map(|r| (0..n).map(move |c| (r, c)))
            .collect()
    }
    fn jacobian_values(&self, w: &[f64], p: &[f64], v: &mut [f64]) {
        let n = w.len();
        let nz = 3 * n + 1;
        let mut s = self.z.borrow_mut();
        let (z, jac, _) = &mut *s;
        self.point(w, z);
        if self
            .eval
            .jacobian(self.model, z, 1.0, p, &self.terms, jac)
            .is_err()
        {
            v.fill(f64::NAN);
            return;
        }
        for r in 0..self.terms.len() {
            v[r * n..(r + 1) * n].copy_from_slice(&jac[r * nz..r * nz + n]);
        }
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        let n = self.q0.len();
        (0..n).flat_map(|r| (0..=r).map(move |c| (r, c))).collect()
    }
    fn hessian_values(&self, w: &[f64], p: &[f64], sigma: f64, lambda: &[f64], v: &mut [f64]) {
        let n = w.len();
        let nz = 3 * n + 1;
        let mut s = self.z.borrow_mut();
        let (z, _, h) = &mut *s;
        self.point(w, z);
        if self
            .eval
            .hessian(self.model, z, 1.0, p, &self.terms, lambda, h)
            .is_err()
        {
            v.fill(f64::NAN);
            return;
        }
        let mut k = 0;
        for r in 0..n {
            for c in 0..=r {
                v[k] = h[r * nz + c] + if r == c { 2.0 * sigma } else { 0.0 };
                k += 1;
            }
        }
    }
}

/// The configuration nearest to `q0` (least squares in joint space) whose tip reaches the
/// given coordinates `targets = [(axis, value)]` (base frame, m), within joint bounds.
///
/// # Errors
/// Bad lengths ([`OcpError::DimensionMismatch`]); a `q0` or a target value that is not
/// finite, or bounds with `lower > upper` or NaN ([`OcpError::InvalidValue`] with the
/// offending entry); an axis other than 0, 1, 2; [`OcpError::InvalidValue`] with the
/// remaining primal infeasibility when the small NLP does not converge (an unreachable
/// target).
///
/// ```
/// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
/// let model = bahn_dynamics::DynamicModel::from_urdf_file(path, "base_link", "ee")?;
/// let q0 = [-0.5, 1.0, 1.2, 1.1];
/// let q = bahn_ocp::nearest_configuration(&model, &q0, &[(0, 0.8), (1, -0.05)], &[-1.65; 4], &[1.65; 4])?;
/// let tip = model.kinematics().tip_pose(&q)?.position;
/// assert!((tip.x - 0.8).abs() < 1e-8 && (tip.y + 0.05).abs() < 1e-8);
/// let bad = bahn_ocp::nearest_configuration(&model, &q0, &[(0, f64::NAN)], &[-1.65; 4], &[1.65; 4]);
/// assert!(matches!(bad, Err(bahn_ocp::OcpError::InvalidValue { index: 0, .. })));
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
pub fn nearest_configuration(
    model: &DynamicModel,
    q0: &[f64],
    targets: &[(usize, f64)],
    lower: &[f64],
    upper: &[f64],
) -> Result<Vec<f64>> {
    let n = model.dof();
    for (what, v) in [("q0", q0), ("lower", lower), ("upper", upper)] {
        if v.len() != n {
            return Err(OcpError::DimensionMismatch {
                what,
                expected: n,
                got: v.len(),
            });
        }
    }
    // bad numbers are named here (the small NLP would report them as a failed solve or as
    // bounds of its constraint rows)
    let bad = |what, index, value| Err(OcpError::InvalidValue { what, index, value });
    if let Some(i) = q0.iter().position(|x| !x.is_finite()) {
        return bad("nearest_configuration q0", i, q0[i]);
    }
    if let Some(i) = targets.iter().position(|t| !t.1.is_finite()) {
        return bad("nearest_configuration target value", i, targets[i].1);
    }
    for i in 0..n {
        if lower[i].is_nan() || upper[i].is_nan() || lower[i] > upper[i] {
            return bad(
                "nearest_configuration bounds (lower > upper or NaN), lower",
                i,
                lower[i],
            );
        }
    }
    let terms: Vec<PointTerm> = targets
        .iter()
        .map(|&(axis, _)| PointTerm::TipPosition {
            axis,
            parameter: None,
            velocity: 0.0,
        })
        .collect();
    for t in &terms {
        t.validate(model, 0)?;
    }
    let values: Vec<f64> = targets.iter().map(|t| t.1).collect();
    let nz = 3 * n + 1;
    let problem = NearestConfiguration {
        model,
        q0: q0.to_vec(),
        lower: lower.to_vec(),
        upper: upper.to_vec(),
        eval: evaluator(model, terms.len())?,
        terms,
        values,
        z: RefCell::new((
            vec![0.0; nz],
            vec![0.0; nz * targets.len().max(1)],
            vec![0.0; nz * nz],
        )),
    };
    let mut solver = Solver::new(&problem, Settings::default())?;
    let r = solver.solve(&problem);
    if r.status != SolveStatus::Solved && r.status != SolveStatus::SolvedToAcceptableLevel {
        return Err(OcpError::InvalidValue {
            what: "nearest_configuration did not converge (target unreachable?); primal infeasibility",
            index: 0,
            value: r.residuals.primal_infeasibility,
        });
    }
    Ok(r.w)
}

/// Control points (row-major `N_CP × n`) of the joint-space interpolation
/// `P_k = q_a + (q_b − q_a) s(ξ_k)`, `s(ξ) = 3ξ² − 2ξ³`, on the Greville abscissae `ξ_k` —
/// a rest-to-rest initial guess. Its spline starts at `q_a` and ends at `q_b`, nearly at rest
/// (the inner Greville abscissae next to the ends are not 0 and 1); it is at rest exactly
/// once a rest boundary fixes the end control points, as [`crate::SplineProblem`] does.
///
/// # Errors
/// `qa` and `qb` of different lengths ([`OcpError::DimensionMismatch`]) or not finite
/// ([`OcpError::InvalidValue`]).
///
/// ```
/// let kv = bahn_bspline::KnotVector::open_uniform(3, 20).unwrap();
/// let p = bahn_ocp::interpolation_guess(&kv, &[0.0, 1.0], &[1.0, 1.0])?;
/// assert_eq!(p.len(), 40);
/// assert_eq!((p[0], p[38]), (0.0, 1.0));
/// assert!(bahn_ocp::interpolation_guess(&kv, &[0.0, 1.0], &[1.0]).is_err());
/// # Ok::<(), bahn_ocp::OcpError>(())
/// ```
pub fn interpolation_guess(
    knots: &bahn_bspline::KnotVector,
    qa: &[f64],
    qb: &[f64],
) -> Result<Vec<f64>> {
    let n = qa.len();
    if qb.len() != n {
        return Err(OcpError::DimensionMismatch {
            what: "interpolation_guess qb",
            expected: n,
            got: qb.len(),
        });
    }
    for (what, q) in [
        ("interpolation_guess qa", qa),
        ("interpolation_guess qb", qb),
    ] {
        if let Some(i) = q.iter().position(|x| !x.is_finite()) {
            return Err(OcpError::InvalidValue {
                what,
                index: i,
                value: q[i],
            });
        }
    }
    let g = knots.greville();
    let mut out = Vec::with_capacity(g.len() * n);
    for xi in g {
        let s = smoothstep(xi);
        for i in 0..n {
            out.push(qa[i] + (qb[i] - qa[i]) * s);
        }
    }
    Ok(out)
}
