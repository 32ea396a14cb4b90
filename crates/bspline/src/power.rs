//! The matrix-vector power-basis form of a B-spline (thesis (2.2.3)–(2.2.5), (2.2.8)).

use crate::curve::BSpline;
use crate::error::{BsplineError, Result};
use crate::knots::BasisScratch;

/// A curve in the piecewise power basis: on each non-empty knot interval `[t_j, t_{j+1})`
///
/// `q(t) = τ(u)ᵀ N_j D_j`, with `u = t − t_j`, `τ(u) = (1, u, u², …, u^p)ᵀ`,
///
/// the constant `(p+1)×(p+1)` coefficient matrix `N_j` of the interval and the `p + 1` control
/// points `D_j` acting on it (rows of a `(p+1)×dim` matrix). Derivatives follow (2.2.8):
/// `q^(k)(t) = τ(u)ᵀ Tᵏ N_j D_j` with the constant differentiation matrix `T`
/// ([`differentiation_matrix`]). The powers are taken of the local offset `u` rather than of
/// `t` itself (as the thesis writes it): the same polynomial, shifted, which keeps the
/// coefficients well conditioned far from `t = 0`.
///
/// ```
/// use bahn_bspline::{BSpline, KnotVector, PowerBasisForm};
/// let c = BSpline::new(KnotVector::open_uniform(3, 6).unwrap(), 1, vec![0.0, 1.0, -1.0, 2.0, 0.5, 1.0]).unwrap();
/// let pb = PowerBasisForm::new(&c).unwrap();
/// let mut q = [0.0];
/// pb.evaluate(0.41, 0, &mut q).unwrap();
/// assert!((q[0] - c.evaluate(0.41).unwrap()[0]).abs() < 1e-13);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct PowerBasisForm {
    degree: usize,
    dim: usize,
    domain: (f64, f64),
    /// Left end `t_j` of every non-empty interval, increasing.
    starts: Vec<f64>,
    /// Index of the first control point acting on each interval (`j − p`).
    first: Vec<usize>,
    /// `N_j`, row-major `(p+1)×(p+1)` per interval.
    matrices: Vec<f64>,
    /// `N_j D_j`, row-major `(p+1)×dim` per interval: power coefficients of the curve.
    coefficients: Vec<f64>,
}

/// The differentiation matrix `T` of (2.2.8): `d/du τ(u)ᵀ = τ(u)ᵀ T` for
/// `τ(u) = (1, u, …, u^p)ᵀ`, i.e. `T[i][i+1] = i + 1` and zero elsewhere; row-major
/// `(p+1)×(p+1)`.
///
/// ```
/// let t = bahn_bspline::differentiation_matrix(2);
/// assert_eq!(t, vec![0.0, 1.0, 0.0,
///                    0.0, 0.0, 2.0,
///                    0.0, 0.0, 0.0]);
/// ```
pub fn differentiation_matrix(degree: usize) -> Vec<f64> {
    let w = degree + 1;
    let mut t = vec![0.0; w * w];
    for i in 0..degree {
        t[i * w + i + 1] = (i + 1) as f64;
    }
    t
}

const MAX_ORDER: usize = PowerBasisForm::MAX_DEGREE + 1;

impl PowerBasisForm {
    /// The highest supported degree.
    ///
    /// ```
    /// assert_eq!(bahn_bspline::PowerBasisForm::MAX_DEGREE, 20);
    /// ```
    pub const MAX_DEGREE: usize = 20;

    /// Converts a curve: the rows of `N_j` are the Taylor coefficients
    /// `N^(i)_{j−p+r,p}(t_j⁺) / i!` of the basis functions at the left end of each interval.
    ///
    /// ```
    /// use bahn_bspline::{BSpline, KnotVector, PowerBasisForm};
    /// let c = BSpline::new(KnotVector::open_uniform(2, 4).unwrap(), 2, vec![0.0; 8]).unwrap();
    /// assert_eq!(PowerBasisForm::new(&c).unwrap().n_intervals(), 2);
    /// ```
    ///
    /// Degrees up to [`PowerBasisForm::MAX_DEGREE`] are supported (monomials of higher degree
    /// are numerically useless); a higher degree is an error.
    pub fn new(curve: &BSpline) -> Result<Self> {
        let kv = curve.knots();
        if kv.degree() > Self::MAX_DEGREE {
            return Err(BsplineError::InvalidArgument {
                name: "degree",
                value: kv.degree() as f64,
                reason: "the power-basis form supports degrees up to PowerBasisForm::MAX_DEGREE",
            });
        }
        let p = kv.degree();
        let w = p + 1;
        let dim = curve.dim();
        let knots = kv.knots();
        let n = kv.n_control_points() - 1;
        let mut scratch = BasisScratch::new(p);
        let mut ders = vec![0.0; w * w];
        let (mut starts, mut first, mut matrices, mut coefficients) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for j in p..=n {
            if knots[j] >= knots[j + 1] {
                continue;
            }
            kv.basis_derivatives(j, knots[j], p, &mut scratch, &mut ders);
            let mut factorial = 1.0;
            for i in 0..w {
                if i > 0 {
                    factorial *= i as f64;
                }
                for r in 0..w {
                    matrices.push(ders[i * w + r] / factorial);
                }
            }
            let m = &matrices[matrices.len() - w * w..];
            let d = &curve.control_points()[(j - p) * dim..(j + 1) * dim];
            for i in 0..w {
                for c in 0..dim {
                    coefficients.push((0..w).map(|r| m[i * w + r] * d[r * dim + c]).sum());
                }
            }
            starts.push(knots[j]);
            first.push(j - p);
        }
        Ok(Self {
            degree: p,
            dim,
            domain: kv.domain(),
            starts,
            first,
            matrices,
            coefficients,
        })
    }

    /// The number of non-empty knot intervals.
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector, PowerBasisForm};
    /// let c = BSpline::new(KnotVector::open_uniform(3, 7).unwrap(), 1, vec![0.0; 7]).unwrap();
    /// assert_eq!(PowerBasisForm::new(&c).unwrap().n_intervals(), 4);
    /// ```
    pub fn n_intervals(&self) -> usize {
        self.starts.len()
    }

    /// The coefficient matrix `N_j` of interval `interval` (row-major `(p+1)×(p+1)`; row `i`
    /// multiplies `u^i`, column `r` belongs to control point `first + r`) and that first
    /// control-point index, or `None` for an index out of range.
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector, PowerBasisForm};
    /// // One cubic Bézier segment: N is the Bernstein-to-power matrix.
    /// let c = BSpline::new(KnotVector::open_uniform(3, 4).unwrap(), 1, vec![0.0; 4]).unwrap();
    /// let pb = PowerBasisForm::new(&c).unwrap();
    /// let (n, first) = pb.interval_matrix(0).unwrap();
    /// assert_eq!(first, 0);
    /// let expected = [1.0, 0.0, 0.0, 0.0, -3.0, 3.0, 0.0, 0.0, 3.0, -6.0, 3.0, 0.0, -1.0, 3.0, -3.0, 1.0];
    /// for (a, b) in n.iter().zip(expected) { assert!((a - b).abs() < 1e-13); }
    /// ```
    pub fn interval_matrix(&self, interval: usize) -> Option<(&[f64], usize)> {
        let w = self.degree + 1;
        let m = self
            .matrices
            .get(interval * w * w..(interval + 1) * w * w)?;
        Some((m, self.first[interval]))
    }

    fn locate(&self, t: f64) -> Result<(usize, f64)> {
        let (a, b) = self.domain;
        if t.is_nan() || t < a || t > b {
            return Err(BsplineError::ParameterOutOfDomain { t, a, b });
        }
        // Last interval whose start is <= t.
        let idx = self.starts.partition_point(|&s| s <= t).saturating_sub(1);
        Ok((idx, t - self.starts[idx]))
    }

    /// The row vector `τ(u)ᵀ Tᵏ` of parameter powers, differentiated `k` times, written to
    /// `out[..p+1]`.
    fn power_row(&self, u: f64, k: usize, out: &mut [f64]) {
        let w = self.degree + 1;
        let mut power = 1.0;
        for v in out[..w].iter_mut() {
            *v = power;
            power *= u;
        }
        // v ← v T, k times: (vT)_c = c · v_{c−1}; after p + 1 times v is zero.
        for _ in 0..k.min(w) {
            for c in (1..w).rev() {
                out[c] = c as f64 * out[c - 1];
            }
            out[0] = 0.0;
        }
    }

    /// `q^(k)(t) = τ(u)ᵀ Tᵏ N_j D_j` written to `out[..dim]`.
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector, PowerBasisForm};
    /// let c = BSpline::new(KnotVector::open_uniform(2, 3).unwrap(), 1, vec![0.0, 0.0, 1.0]).unwrap();
    /// let pb = PowerBasisForm::new(&c).unwrap();
    /// let mut d2 = [0.0];
    /// pb.evaluate(0.3, 2, &mut d2).unwrap();
    /// assert!((d2[0] - 2.0).abs() < 1e-14);
    /// ```
    pub fn evaluate(&self, t: f64, k: usize, out: &mut [f64]) -> Result<()> {
        if out.len() < self.dim {
            return Err(BsplineError::DimensionMismatch {
                what: "output dim",
                expected: self.dim,
                got: out.len(),
            });
        }
        let (interval, u) = self.locate(t)?;
        let w = self.degree + 1;
        let mut row = [0.0; MAX_ORDER];
        self.power_row(u, k, &mut row);
        let coeffs = &self.coefficients[interval * w * self.dim..(interval + 1) * w * self.dim];
        for c in 0..self.dim {
            out[c] = (0..w).map(|i| row[i] * coeffs[i * self.dim + c]).sum();
        }
        Ok(())
    }

    /// The sparse row `∂q^(k)(t)/∂d = τ(u)ᵀ Tᵏ N_j` (2.2.10) written to `weights[..p+1]`;
    /// returns the first control-point index (as [`BSpline::control_point_row`]).
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector, PowerBasisForm};
    /// let c = BSpline::new(KnotVector::open_uniform(2, 5).unwrap(), 1, vec![0.0; 5]).unwrap();
    /// let pb = PowerBasisForm::new(&c).unwrap();
    /// let mut w = [0.0; 3];
    /// let first = pb.control_point_row(0.9, 0, &mut w).unwrap();
    /// assert_eq!(first, 2);
    /// assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-14);
    /// ```
    pub fn control_point_row(&self, t: f64, k: usize, weights: &mut [f64]) -> Result<usize> {
        let w = self.degree + 1;
        if weights.len() < w {
            return Err(BsplineError::DimensionMismatch {
                what: "weights (p+1)",
                expected: w,
                got: weights.len(),
            });
        }
        let (interval, u) = self.locate(t)?;
        let mut row = [0.0; MAX_ORDER];
        self.power_row(u, k, &mut row);
        let (m, first) = self
            .interval_matrix(interval)
            .expect("located interval exists");
        for r in 0..w {
            weights[r] = (0..w).map(|i| row[i] * m[i * w + r]).sum();
        }
        Ok(first)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::KnotVector;

    #[test]
    fn power_form_matches_basis_form_for_all_orders() {
        let kv = KnotVector::new(
            vec![
                -1.0, -1.0, -1.0, -1.0, -1.0, 0.3, 0.3, 2.0, 2.5, 4.0, 4.0, 4.0, 4.0, 4.0,
            ],
            4,
        )
        .unwrap();
        let ctrl: Vec<f64> = (0..27).map(|i| (i as f64 * 0.7).cos() * 3.0).collect();
        let c = BSpline::new(kv, 3, ctrl).unwrap();
        let pb = PowerBasisForm::new(&c).unwrap();
        let mut ws = c.workspace();
        for i in 0..=250 {
            let t = -1.0 + 5.0 * i as f64 / 250.0;
            let mut direct = [0.0; 18];
            c.derivatives_into(t, 5, &mut ws, &mut direct).unwrap();
            for k in 0..=5 {
                let mut q = [0.0; 3];
                pb.evaluate(t, k, &mut q).unwrap();
                for d in 0..3 {
                    let r = direct[k * 3 + d];
                    assert!(
                        (q[d] - r).abs() < 1e-10 * (1.0 + r.abs()),
                        "t {t} k {k}: {} vs {r}",
                        q[d]
                    );
                }
                let (mut w1, mut w2) = ([0.0; 5], [0.0; 5]);
                let f1 = pb.control_point_row(t, k, &mut w1).unwrap();
                let f2 = c.control_point_row(t, k, &mut ws, &mut w2).unwrap();
                assert_eq!(f1, f2);
                for r in 0..5 {
                    assert!((w1[r] - w2[r]).abs() < 1e-9 * (1.0 + w2[r].abs()));
                }
            }
        }
        assert!(pb.evaluate(4.0 + 1e-9, 0, &mut [0.0; 3]).is_err());
    }

    #[test]
    fn differentiation_matrix_differentiates_powers() {
        // τ(u)ᵀ T must equal d/du τ(u)ᵀ = (0, 1, 2u, 3u², ...).
        let p = 5;
        let t = differentiation_matrix(p);
        let u: f64 = 0.7;
        let tau: Vec<f64> = (0..=p).map(|i| u.powi(i as i32)).collect();
        for c in 0..=p {
            let lhs: f64 = (0..=p).map(|r| tau[r] * t[r * (p + 1) + c]).sum();
            let rhs = if c == 0 {
                0.0
            } else {
                c as f64 * u.powi(c as i32 - 1)
            };
            assert!((lhs - rhs).abs() < 1e-14);
        }
    }
}
