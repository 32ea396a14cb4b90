//! B-spline curves in Rⁿ: evaluation (de Boor and basis form), derivatives w.r.t. the
//! parameter (2.2.6)–(2.2.7) and w.r.t. the control points (2.2.10).

use crate::error::{BsplineError, Result};
use crate::knots::{BasisScratch, KnotVector};

/// A B-spline curve `q(t) = Σ_j N_{j,p}(t) d_j` with values in `R^dim` (thesis (2.2.1)).
///
/// **Control-point layout:** row-major, control point `j` occupies
/// `control_points()[j*dim .. (j+1)*dim]`. Outputs with several derivative orders use the same
/// layout: order `i` occupies `out[i*dim .. (i+1)*dim]`.
///
/// The parameter `t` has whatever unit the knots have (seconds for a trajectory over time,
/// dimensionless for a path parameter); derivatives are per unit of `t`.
///
/// ```
/// use bahn_bspline::{BSpline, KnotVector};
/// // A quadratic curve in the plane.
/// let knots = KnotVector::open_uniform(2, 3).unwrap();
/// let curve = BSpline::new(knots, 2, vec![0.0, 0.0, 1.0, 2.0, 2.0, 0.0]).unwrap();
/// assert_eq!(curve.evaluate(0.5).unwrap(), vec![1.0, 1.0]);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct BSpline {
    knots: KnotVector,
    dim: usize,
    ctrl: Vec<f64>,
}

/// Reusable scratch memory for evaluating curves of one degree without allocation.
///
/// Make one per thread with [`BSpline::workspace`] (or [`Workspace::new`]) and pass it to the
/// `*_into` methods.
///
/// ```
/// use bahn_bspline::{BSpline, KnotVector};
/// let curve = BSpline::new(KnotVector::open_uniform(3, 4).unwrap(), 1, vec![0.0, 1.0, 2.0, 3.0]).unwrap();
/// let mut ws = curve.workspace();
/// let mut out = [0.0; 2];
/// curve.derivatives_into(0.5, 1, &mut ws, &mut out).unwrap();
/// assert!((out[0] - 1.5).abs() < 1e-12 && (out[1] - 3.0).abs() < 1e-12);
/// ```
#[derive(Debug, Clone)]
pub struct Workspace {
    basis: BasisScratch,
    ders: Vec<f64>,
    deboor: Vec<f64>,
    /// Curve values of several orders, for callers inside the crate (time scaling).
    pub(crate) values: Vec<f64>,
}

impl Workspace {
    /// Scratch for curves of degree `degree` and up to `dim` coordinates.
    ///
    /// ```
    /// # use bahn_bspline::Workspace;
    /// let ws = Workspace::new(3, 6);
    /// assert_eq!(ws.degree(), 3);
    /// ```
    pub fn new(degree: usize, dim: usize) -> Self {
        let w = degree + 1;
        Self {
            basis: BasisScratch::new(degree),
            ders: vec![0.0; w * w],
            deboor: vec![0.0; w * dim],
            values: vec![0.0; (w + 1) * dim],
        }
    }

    /// The degree this workspace serves.
    ///
    /// ```
    /// # use bahn_bspline::Workspace;
    /// assert_eq!(Workspace::new(2, 1).degree(), 2);
    /// ```
    pub fn degree(&self) -> usize {
        self.basis.degree()
    }

    fn fits(&self, degree: usize, dim: usize) -> bool {
        self.basis.degree() == degree && self.deboor.len() >= (degree + 1) * dim
    }
}

/// `out[i] = Σ_r ders[i][r] · ctrl[r]` for every derivative order `i` (rows of `w` weights,
/// control points and outputs of `D` coordinates).
#[inline(always)]
fn combine<const D: usize>(ders: &[f64], ctrl: &[f64], w: usize, out: &mut [f64]) {
    for (row, o) in ders.chunks_exact(w).zip(out.chunks_exact_mut(D)) {
        let mut acc = [0.0; D];
        for (&nr, d) in row.iter().zip(ctrl.chunks_exact(D)) {
            for c in 0..D {
                acc[c] += nr * d[c];
            }
        }
        o.copy_from_slice(&acc);
    }
}

/// [`combine`] for a dimension known only at run time.
fn combine_dyn(ders: &[f64], ctrl: &[f64], w: usize, dim: usize, out: &mut [f64]) {
    for (row, o) in ders.chunks_exact(w).zip(out.chunks_exact_mut(dim)) {
        o.fill(0.0);
        for (&nr, d) in row.iter().zip(ctrl.chunks_exact(dim)) {
            for (oc, &dc) in o.iter_mut().zip(d) {
                *oc += nr * dc;
            }
        }
    }
}

fn check_len(what: &'static str, expected: usize, got: usize) -> Result<()> {
    if got < expected {
        return Err(BsplineError::DimensionMismatch {
            what,
            expected,
            got,
        });
    }
    Ok(())
}

/// The length `(k + 1) · width` of `k + 1` rows of `width` values (derivative orders
/// `0..=k`), or an error when it overflows (an absurd order, e.g. from an underflowed
/// `order − 1`).
pub(crate) fn order_len(k: usize, width: usize) -> Result<usize> {
    k.checked_add(1)
        .and_then(|rows| rows.checked_mul(width))
        .ok_or(BsplineError::InvalidArgument {
            name: "derivative order k",
            value: k as f64,
            reason: "(k + 1) values per coordinate do not fit in memory",
        })
}

pub(crate) fn check_finite(what: &'static str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(BsplineError::NonFinite {
            what,
            index,
            value: values[index],
        }),
        None => Ok(()),
    }
}

impl BSpline {
    /// A curve from a knot vector, the dimension `dim ≥ 1` and `n_control_points · dim`
    /// control-point coordinates (row-major, see the type docs).
    ///
    /// ```
    /// use bahn_bspline::{BSpline, BsplineError, KnotVector};
    /// let kv = KnotVector::open_uniform(1, 2).unwrap();
    /// assert!(BSpline::new(kv.clone(), 1, vec![0.0, 1.0]).is_ok());
    /// assert!(matches!(BSpline::new(kv, 1, vec![0.0]), Err(BsplineError::DimensionMismatch { .. })));
    /// ```
    pub fn new(knots: KnotVector, dim: usize, control_points: Vec<f64>) -> Result<Self> {
        if dim == 0 {
            return Err(BsplineError::ZeroDimension);
        }
        let expected = knots.n_control_points() * dim;
        if control_points.len() != expected {
            return Err(BsplineError::DimensionMismatch {
                what: "control points (n_control_points * dim)",
                expected,
                got: control_points.len(),
            });
        }
        check_finite("control point coordinate", &control_points)?;
        Ok(Self {
            knots,
            dim,
            ctrl: control_points,
        })
    }

    /// The knot vector.
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector};
    /// let c = BSpline::new(KnotVector::open_uniform(1, 2).unwrap(), 1, vec![0.0, 1.0]).unwrap();
    /// assert_eq!(c.knots().degree(), 1);
    /// ```
    pub fn knots(&self) -> &KnotVector {
        &self.knots
    }

    /// The degree p.
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector};
    /// let c = BSpline::new(KnotVector::open_uniform(2, 3).unwrap(), 1, vec![0.0; 3]).unwrap();
    /// assert_eq!(c.degree(), 2);
    /// ```
    pub fn degree(&self) -> usize {
        self.knots.degree()
    }

    /// The number of coordinates of a curve point.
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector};
    /// let c = BSpline::new(KnotVector::open_uniform(1, 2).unwrap(), 3, vec![0.0; 6]).unwrap();
    /// assert_eq!(c.dim(), 3);
    /// ```
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The number of control points.
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector};
    /// let c = BSpline::new(KnotVector::open_uniform(1, 4).unwrap(), 2, vec![0.0; 8]).unwrap();
    /// assert_eq!(c.n_control_points(), 4);
    /// ```
    pub fn n_control_points(&self) -> usize {
        self.knots.n_control_points()
    }

    /// The parameter domain `[a, b]`.
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector};
    /// let c = BSpline::new(KnotVector::open_uniform_on(1, 2, 0.0, 2.5).unwrap(), 1, vec![0.0; 2]).unwrap();
    /// assert_eq!(c.domain(), (0.0, 2.5));
    /// ```
    pub fn domain(&self) -> (f64, f64) {
        self.knots.domain()
    }

    /// All control-point coordinates, row-major.
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector};
    /// let c = BSpline::new(KnotVector::open_uniform(1, 2).unwrap(), 1, vec![3.0, 4.0]).unwrap();
    /// assert_eq!(c.control_points(), &[3.0, 4.0]);
    /// ```
    pub fn control_points(&self) -> &[f64] {
        &self.ctrl
    }

    /// Control point `j` (`dim` coordinates), or `None` when `j` is out of range.
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector};
    /// let c = BSpline::new(KnotVector::open_uniform(1, 2).unwrap(), 2, vec![1.0, 2.0, 3.0, 4.0]).unwrap();
    /// assert_eq!(c.control_point(1), Some(&[3.0, 4.0][..]));
    /// assert_eq!(c.control_point(2), None);
    /// ```
    pub fn control_point(&self, j: usize) -> Option<&[f64]> {
        self.ctrl.get(j * self.dim..(j + 1) * self.dim)
    }

    /// Replaces all control-point coordinates in place (same count, row-major), e.g. with the
    /// current iterate of an optimizer. Nothing is changed on error.
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector};
    /// let mut c = BSpline::new(KnotVector::open_uniform(1, 2).unwrap(), 1, vec![0.0, 0.0]).unwrap();
    /// c.set_control_points(&[1.0, 3.0]).unwrap();
    /// assert_eq!(c.evaluate(0.5).unwrap(), vec![2.0]);
    /// ```
    pub fn set_control_points(&mut self, coordinates: &[f64]) -> Result<()> {
        if coordinates.len() != self.ctrl.len() {
            return Err(BsplineError::DimensionMismatch {
                what: "control points (n_control_points * dim)",
                expected: self.ctrl.len(),
                got: coordinates.len(),
            });
        }
        check_finite("control point coordinate", coordinates)?;
        self.ctrl.copy_from_slice(coordinates);
        Ok(())
    }

    /// A workspace sized for this curve.
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector};
    /// let c = BSpline::new(KnotVector::open_uniform(3, 4).unwrap(), 2, vec![0.0; 8]).unwrap();
    /// assert_eq!(c.workspace().degree(), 3);
    /// ```
    pub fn workspace(&self) -> Workspace {
        Workspace::new(self.degree(), self.dim)
    }

    fn check_workspace(&self, ws: &Workspace) -> Result<()> {
        if !ws.fits(self.degree(), self.dim) {
            return Err(BsplineError::InvalidArgument {
                name: "workspace degree",
                value: ws.degree() as f64,
                reason: "the workspace was made for another degree or a smaller dimension",
            });
        }
        Ok(())
    }

    /// `q(t)` (allocating convenience; see [`BSpline::evaluate_into`] for the hot path).
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector};
    /// let c = BSpline::new(KnotVector::open_uniform(1, 2).unwrap(), 1, vec![0.0, 2.0]).unwrap();
    /// assert_eq!(c.evaluate(0.25).unwrap(), vec![0.5]);
    /// ```
    pub fn evaluate(&self, t: f64) -> Result<Vec<f64>> {
        let mut out = vec![0.0; self.dim];
        self.evaluate_into(t, &mut self.workspace(), &mut out)?;
        Ok(out)
    }

    /// `q(t)` written to `out[..dim]`, from the non-zero basis functions; no allocation.
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector};
    /// let c = BSpline::new(KnotVector::open_uniform(1, 2).unwrap(), 1, vec![0.0, 2.0]).unwrap();
    /// let mut ws = c.workspace();
    /// let mut q = [0.0];
    /// c.evaluate_into(0.75, &mut ws, &mut q).unwrap();
    /// assert_eq!(q, [1.5]);
    /// ```
    pub fn evaluate_into(&self, t: f64, ws: &mut Workspace, out: &mut [f64]) -> Result<()> {
        self.derivatives_into(t, 0, ws, out)
    }

    /// `q(t), q'(t), …, q^(k)(t)` (allocating convenience), order `i` at `[i*dim..(i+1)*dim]`.
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector};
    /// // q(t) = t² on [0, 1] as a quadratic Bézier curve with control points 0, 0, 1.
    /// let c = BSpline::new(KnotVector::open_uniform(2, 3).unwrap(), 1, vec![0.0, 0.0, 1.0]).unwrap();
    /// let d = c.derivatives(0.5, 3).unwrap();
    /// assert!((d[0] - 0.25).abs() < 1e-15 && (d[1] - 1.0).abs() < 1e-15);
    /// assert!((d[2] - 2.0).abs() < 1e-15 && d[3] == 0.0);
    /// ```
    pub fn derivatives(&self, t: f64, k: usize) -> Result<Vec<f64>> {
        self.knots.check_parameter(t)?;
        let mut out = vec![0.0; order_len(k, self.dim)?];
        self.derivatives_into(t, k, &mut self.workspace(), &mut out)?;
        Ok(out)
    }

    /// `q(t), …, q^(k)(t)` written to `out[..(k+1)*dim]` (order `i` at `[i*dim..]`), from the
    /// basis-function derivatives; no allocation (orders above `p` are zero).
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector};
    /// let c = BSpline::new(KnotVector::open_uniform(3, 20).unwrap(), 4, vec![0.5; 80]).unwrap();
    /// let mut ws = c.workspace();
    /// let mut out = [0.0; 16];
    /// c.derivatives_into(0.3, 3, &mut ws, &mut out).unwrap();
    /// assert!((out[0] - 0.5).abs() < 1e-12 && out[4].abs() < 1e-9);
    /// ```
    pub fn derivatives_into(
        &self,
        t: f64,
        k: usize,
        ws: &mut Workspace,
        out: &mut [f64],
    ) -> Result<()> {
        self.knots.check_parameter(t)?;
        let span = self.knots.span_unchecked(t);
        self.derivatives_in_span(t, span, k, ws, out)
    }

    pub(crate) fn derivatives_in_span(
        &self,
        t: f64,
        span: usize,
        k: usize,
        ws: &mut Workspace,
        out: &mut [f64],
    ) -> Result<()> {
        let dim = self.dim;
        let p = self.degree();
        let w = p + 1;
        self.check_workspace(ws)?;
        let needed = order_len(k, dim)?;
        check_len("output (k+1)*dim", needed, out.len())?;
        // Orders above p vanish: only orders 0..=min(k, p) are computed (the workspace holds
        // p + 1 rows), the rest is zero.
        let kk = k.min(p);
        out[(kk + 1) * dim..needed].fill(0.0);
        let ders = &mut ws.ders[..(kk + 1) * w];
        self.knots
            .basis_derivatives(span, t, kk, &mut ws.basis, ders);
        let first = span - p;
        let ctrl = &self.ctrl[first * dim..(first + w) * dim];
        let ders = &*ders;
        let out = &mut out[..(kk + 1) * dim];
        // Small dimensions get a combination loop of compile-time width (unrolled and
        // vectorized); the arithmetic is the same.
        match dim {
            1 => combine::<1>(ders, ctrl, w, out),
            2 => combine::<2>(ders, ctrl, w, out),
            3 => combine::<3>(ders, ctrl, w, out),
            4 => combine::<4>(ders, ctrl, w, out),
            5 => combine::<5>(ders, ctrl, w, out),
            6 => combine::<6>(ders, ctrl, w, out),
            7 => combine::<7>(ders, ctrl, w, out),
            8 => combine::<8>(ders, ctrl, w, out),
            _ => combine_dyn(ders, ctrl, w, dim, out),
        }
        Ok(())
    }

    /// `q(t)` by de Boor's algorithm (repeated convex combination of control points),
    /// written to `out[..dim]`; independent of the basis-function path and used to check it.
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector};
    /// let c = BSpline::new(KnotVector::open_uniform(2, 4).unwrap(), 1, vec![0.0, 1.0, 3.0, 4.0]).unwrap();
    /// let mut ws = c.workspace();
    /// let (mut a, mut b) = ([0.0], [0.0]);
    /// c.de_boor_into(0.3, &mut ws, &mut a).unwrap();
    /// c.evaluate_into(0.3, &mut ws, &mut b).unwrap();
    /// assert!((a[0] - b[0]).abs() < 1e-14);
    /// ```
    pub fn de_boor_into(&self, t: f64, ws: &mut Workspace, out: &mut [f64]) -> Result<()> {
        self.check_workspace(ws)?;
        check_len("output dim", self.dim, out.len())?;
        let span = self.knots.find_span(t)?;
        let p = self.degree();
        let dim = self.dim;
        let knots = self.knots.knots();
        let first = span - p;
        let d = &mut ws.deboor[..(p + 1) * dim];
        d.copy_from_slice(&self.ctrl[first * dim..(first + p + 1) * dim]);
        for r in 1..=p {
            for j in (r..=p).rev() {
                let i = j + first;
                let alpha = (t - knots[i]) / (knots[i + p + 1 - r] - knots[i]);
                for c in 0..dim {
                    d[j * dim + c] = (1.0 - alpha) * d[(j - 1) * dim + c] + alpha * d[j * dim + c];
                }
            }
        }
        out[..dim].copy_from_slice(&d[p * dim..(p + 1) * dim]);
        Ok(())
    }

    /// Values and derivatives up to order `k` on a grid of parameters: the result for
    /// `ts[g]` occupies `out[g*(k+1)*dim .. (g+1)*(k+1)*dim]` in the layout of
    /// [`BSpline::derivatives_into`]. An increasing grid costs O(1) span search per point.
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector};
    /// let c = BSpline::new(KnotVector::open_uniform(1, 2).unwrap(), 1, vec![0.0, 1.0]).unwrap();
    /// let mut ws = c.workspace();
    /// let mut out = [0.0; 6];
    /// c.evaluate_grid_into(&[0.0, 0.5, 1.0], 1, &mut ws, &mut out).unwrap();
    /// assert_eq!(out, [0.0, 1.0, 0.5, 1.0, 1.0, 1.0]);
    /// ```
    pub fn evaluate_grid_into(
        &self,
        ts: &[f64],
        k: usize,
        ws: &mut Workspace,
        out: &mut [f64],
    ) -> Result<()> {
        let stride = order_len(k, self.dim)?;
        let needed = ts
            .len()
            .checked_mul(stride)
            .ok_or(BsplineError::InvalidArgument {
                name: "grid length",
                value: ts.len() as f64,
                reason: "len · (k + 1) · dim values do not fit in memory",
            })?;
        check_len("output grid (len * (k+1) * dim)", needed, out.len())?;
        for &t in ts {
            self.knots.check_parameter(t)?;
        }
        let mut span = self.degree();
        for (g, &t) in ts.iter().enumerate() {
            span = self.knots.span_from_hint(t, span);
            self.derivatives_in_span(t, span, k, ws, &mut out[g * stride..(g + 1) * stride])?;
        }
        Ok(())
    }

    /// The sparse row of `∂q^(k)(t)/∂d` (2.2.10): writes the `p + 1` weights
    /// `N^(k)_{s,p}(t) … N^(k)_{s+p,p}(t)` to `weights[..p+1]` and returns the first
    /// control-point index `s`. The Jacobian of `q^(k)(t)` w.r.t. control point `s + r` is
    /// `weights[r] · I_dim`; all other control points have zero weight. No allocation.
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector};
    /// let c = BSpline::new(KnotVector::open_uniform(3, 20).unwrap(), 4, vec![0.0; 80]).unwrap();
    /// let mut ws = c.workspace();
    /// let mut w = [0.0; 4];
    /// let first = c.control_point_row(0.5, 0, &mut ws, &mut w).unwrap();
    /// assert_eq!(first, 8);
    /// assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-14);
    /// ```
    pub fn control_point_row(
        &self,
        t: f64,
        k: usize,
        ws: &mut Workspace,
        weights: &mut [f64],
    ) -> Result<usize> {
        let p = self.degree();
        check_len("weights (p+1)", p + 1, weights.len())?;
        self.check_workspace(ws)?;
        let span = self.knots.find_span(t)?;
        let w = p + 1;
        if k > p {
            weights[..w].fill(0.0);
            return Ok(span - p);
        }
        let ders = &mut ws.ders[..(k + 1) * w];
        self.knots
            .basis_derivatives(span, t, k, &mut ws.basis, ders);
        weights[..w].copy_from_slice(&ders[k * w..(k + 1) * w]);
        Ok(span - p)
    }

    /// The sparse rows of `∂q^(i)(t)/∂d` for all orders `i = 0..=k` at once (they share the
    /// first index, which is returned): order `i` at `rows[i*(p+1) .. (i+1)*(p+1)]`.
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector};
    /// let c = BSpline::new(KnotVector::open_uniform(3, 20).unwrap(), 4, vec![0.0; 80]).unwrap();
    /// let mut ws = c.workspace();
    /// let mut rows = [0.0; 16];
    /// let first = c.control_point_rows(0.5, 3, &mut ws, &mut rows).unwrap();
    /// assert_eq!(first, 8);
    /// assert!(rows[4..8].iter().sum::<f64>().abs() < 1e-10);
    /// ```
    pub fn control_point_rows(
        &self,
        t: f64,
        k: usize,
        ws: &mut Workspace,
        rows: &mut [f64],
    ) -> Result<usize> {
        let p = self.degree();
        let w = p + 1;
        let needed = order_len(k, w)?;
        check_len("rows (k+1)*(p+1)", needed, rows.len())?;
        self.check_workspace(ws)?;
        let span = self.knots.find_span(t)?;
        let kk = k.min(p);
        rows[(kk + 1) * w..needed].fill(0.0);
        self.knots
            .basis_derivatives(span, t, kk, &mut ws.basis, &mut rows[..(kk + 1) * w]);
        Ok(span - p)
    }

    /// The derivative curve `q'(t)` as a B-spline of degree `p − 1` on the knots without the
    /// two boundary knots, with control points (2.2.7)
    /// `d_j^(1) = p / (t_{j+p+1} − t_{j+1}) · (d_{j+1} − d_j)`.
    /// For `p = 0` the derivative is the zero curve (returned with degree 0 and the same knots).
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector};
    /// let c = BSpline::new(KnotVector::open_uniform(2, 3).unwrap(), 1, vec![0.0, 0.0, 1.0]).unwrap();
    /// let d = c.derivative_curve();
    /// assert_eq!(d.degree(), 1);
    /// assert_eq!(d.evaluate(0.5).unwrap(), vec![1.0]); // d/dt t² = 2t
    /// ```
    pub fn derivative_curve(&self) -> BSpline {
        let p = self.degree();
        let dim = self.dim;
        if p == 0 {
            return BSpline {
                knots: self.knots.clone(),
                dim,
                ctrl: vec![0.0; self.ctrl.len()],
            };
        }
        let t = self.knots.knots();
        let n = self.n_control_points();
        let mut ctrl = Vec::with_capacity((n - 1) * dim);
        let mut knots = Vec::with_capacity(t.len() - 2);
        // Derivative knots u_i = t_{i+1}; basis function j of degree p−1 has support
        // [t_{j+1}, t_{j+p+1}). Where that support is empty (an interior knot of multiplicity
        // p + 1) the basis function vanishes: drop it together with one copy of that knot, which
        // leaves every other basis function unchanged and keeps multiplicities ≤ p.
        for j in 0..n - 1 {
            let denom = t[j + p + 1] - t[j + 1];
            if denom > 0.0 {
                for c in 0..dim {
                    let diff = self.ctrl[(j + 1) * dim + c] - self.ctrl[j * dim + c];
                    ctrl.push(p as f64 * diff / denom);
                }
                knots.push(t[j + 1]);
            }
        }
        knots.extend_from_slice(&t[n..t.len() - 1]);
        let knots = KnotVector::new(knots, p - 1)
            .expect("the derivative knots of a valid knot vector are valid");
        BSpline { knots, dim, ctrl }
    }

    /// The `k`-th derivative curve (2.2.7 applied `k` times).
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector};
    /// let c = BSpline::new(KnotVector::open_uniform(2, 3).unwrap(), 1, vec![0.0, 0.0, 1.0]).unwrap();
    /// assert_eq!(c.derivative_curve_of_order(2).evaluate(0.1).unwrap(), vec![2.0]);
    /// ```
    pub fn derivative_curve_of_order(&self, k: usize) -> BSpline {
        let mut curve = self.clone();
        for _ in 0..k {
            curve = curve.derivative_curve();
        }
        curve
    }

    /// Inserts the knot `t` (`a < t < b`) `times` times by Boehm's algorithm. The curve is
    /// unchanged; it gains `times` control points. Fails when the multiplicity of `t` would
    /// exceed `p + 1`.
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector};
    /// let c = BSpline::new(KnotVector::open_uniform(3, 5).unwrap(), 1, vec![0.0, 2.0, -1.0, 3.0, 1.0]).unwrap();
    /// let refined = c.insert_knot(0.3, 2).unwrap();
    /// assert_eq!(refined.n_control_points(), 7);
    /// let (a, b) = (c.evaluate(0.7).unwrap()[0], refined.evaluate(0.7).unwrap()[0]);
    /// assert!((a - b).abs() < 1e-14);
    /// ```
    pub fn insert_knot(&self, t: f64, times: usize) -> Result<BSpline> {
        let (a, b) = self.domain();
        if !(t > a && t < b) {
            return Err(BsplineError::ParameterOutOfDomain { t, a, b });
        }
        let mut curve = self.clone();
        for _ in 0..times {
            curve = curve.insert_knot_once(t)?;
        }
        Ok(curve)
    }

    fn insert_knot_once(&self, t: f64) -> Result<BSpline> {
        let p = self.degree();
        let dim = self.dim;
        let knots = self.knots.knots();
        let k = self.knots.span_unchecked(t);
        let n = self.n_control_points();
        let mut new_knots = Vec::with_capacity(knots.len() + 1);
        new_knots.extend_from_slice(&knots[..=k]);
        new_knots.push(t);
        new_knots.extend_from_slice(&knots[k + 1..]);
        let knots_vec = KnotVector::new(new_knots, p)?;
        let mut ctrl = Vec::with_capacity((n + 1) * dim);
        for i in 0..=n {
            if i + p <= k {
                ctrl.extend_from_slice(&self.ctrl[i * dim..(i + 1) * dim]);
            } else if i > k {
                ctrl.extend_from_slice(&self.ctrl[(i - 1) * dim..i * dim]);
            } else {
                let alpha = (t - knots[i]) / (knots[i + p] - knots[i]);
                for c in 0..dim {
                    ctrl.push(
                        alpha * self.ctrl[i * dim + c]
                            + (1.0 - alpha) * self.ctrl[(i - 1) * dim + c],
                    );
                }
            }
        }
        Ok(BSpline {
            knots: knots_vec,
            dim,
            ctrl,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_curve() -> BSpline {
        let kv = KnotVector::new(
            vec![0.0, 0.0, 0.0, 0.0, 0.2, 0.45, 0.45, 0.8, 1.0, 1.0, 1.0, 1.0],
            3,
        )
        .unwrap();
        let ctrl: Vec<f64> = (0..16)
            .map(|i| ((i * 7) % 5) as f64 - 1.3 * (i as f64).sin())
            .collect();
        BSpline::new(kv, 2, ctrl).unwrap()
    }

    #[test]
    fn de_boor_agrees_with_basis_form() {
        let c = sample_curve();
        let mut ws = c.workspace();
        for i in 0..=200 {
            let t = i as f64 / 200.0;
            let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
            c.de_boor_into(t, &mut ws, &mut a).unwrap();
            c.evaluate_into(t, &mut ws, &mut b).unwrap();
            for d in 0..2 {
                assert!((a[d] - b[d]).abs() < 1e-13, "t = {t}: {a:?} vs {b:?}");
            }
        }
    }

    #[test]
    fn derivative_curves_agree_with_direct_derivatives() {
        let c = sample_curve();
        let mut ws = c.workspace();
        let curves: Vec<BSpline> = (0..=4).map(|k| c.derivative_curve_of_order(k)).collect();
        for i in 0..=100 {
            let t = i as f64 / 100.0;
            let mut direct = [0.0; 10];
            c.derivatives_into(t, 4, &mut ws, &mut direct).unwrap();
            for (k, curve) in curves.iter().enumerate() {
                let v = curve.evaluate(t).unwrap();
                for d in 0..2 {
                    let scale = 1.0 + direct[k * 2 + d].abs();
                    assert!(
                        (v[d] - direct[k * 2 + d]).abs() < 1e-10 * scale,
                        "order {k}, t {t}: {} vs {}",
                        v[d],
                        direct[k * 2 + d]
                    );
                }
            }
        }
    }

    #[test]
    fn grid_matches_pointwise() {
        let c = sample_curve();
        let mut ws = c.workspace();
        let ts: Vec<f64> = (0..=37).map(|i| i as f64 / 37.0).collect();
        let mut grid = vec![0.0; ts.len() * 3 * 2];
        c.evaluate_grid_into(&ts, 2, &mut ws, &mut grid).unwrap();
        for (g, &t) in ts.iter().enumerate() {
            let single = c.derivatives(t, 2).unwrap();
            assert_eq!(&grid[g * 6..(g + 1) * 6], &single[..]);
        }
        assert!(
            c.evaluate_grid_into(&[0.5, 1.5], 0, &mut ws, &mut grid)
                .is_err()
        );
    }

    #[test]
    fn control_point_rows_reproduce_derivatives() {
        let c = sample_curve();
        let mut ws = c.workspace();
        let mut rows = [0.0; 16];
        for i in 0..=50 {
            let t = i as f64 / 50.0;
            let first = c.control_point_rows(t, 3, &mut ws, &mut rows).unwrap();
            let direct = c.derivatives(t, 3).unwrap();
            for k in 0..=3 {
                let mut single = [0.0; 4];
                assert_eq!(
                    c.control_point_row(t, k, &mut ws, &mut single).unwrap(),
                    first
                );
                assert_eq!(&single[..], &rows[k * 4..(k + 1) * 4]);
                for d in 0..2 {
                    let v: f64 = (0..4)
                        .map(|r| rows[k * 4 + r] * c.control_point(first + r).unwrap()[d])
                        .sum();
                    assert!((v - direct[k * 2 + d]).abs() < 1e-10 * (1.0 + v.abs()));
                }
            }
        }
    }

    #[test]
    fn bad_input_is_reported() {
        let c = sample_curve();
        let mut ws = c.workspace();
        let mut out = [0.0; 1];
        assert!(matches!(
            c.evaluate_into(0.5, &mut ws, &mut out),
            Err(BsplineError::DimensionMismatch {
                expected: 2,
                got: 1,
                ..
            })
        ));
        let mut wrong = Workspace::new(2, 2);
        assert!(matches!(
            c.evaluate_into(0.5, &mut wrong, &mut [0.0; 2]),
            Err(BsplineError::InvalidArgument { .. })
        ));
        assert!(matches!(
            c.evaluate(1.0001),
            Err(BsplineError::ParameterOutOfDomain { .. })
        ));
        assert!(matches!(
            BSpline::new(c.knots().clone(), 2, vec![f64::INFINITY; 16]),
            Err(BsplineError::NonFinite { index: 0, .. })
        ));
        assert!(c.insert_knot(0.0, 1).is_err());
        // 0.45 already has multiplicity 2; two more insertions reach p + 1 = 4, a third fails.
        assert!(c.insert_knot(0.45, 2).is_ok());
        assert!(matches!(
            c.insert_knot(0.45, 3),
            Err(BsplineError::MultiplicityTooHigh { .. })
        ));
    }

    #[test]
    fn knot_insertion_keeps_the_curve() {
        let c = sample_curve();
        let refined = c.insert_knot(0.45, 1).unwrap().insert_knot(0.1, 3).unwrap();
        assert_eq!(refined.n_control_points(), c.n_control_points() + 4);
        for i in 0..=100 {
            let t = i as f64 / 100.0;
            let (a, b) = (
                c.derivatives(t, 2).unwrap(),
                refined.derivatives(t, 2).unwrap(),
            );
            for (x, y) in a.iter().zip(&b) {
                assert!((x - y).abs() < 1e-10 * (1.0 + x.abs()), "t = {t}");
            }
        }
    }
}
