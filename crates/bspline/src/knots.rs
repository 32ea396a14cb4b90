//! Knot vectors, span search and the Cox–de Boor basis functions (thesis (2.2.2)).

use crate::error::{BsplineError, Result};

/// A validated, non-decreasing knot vector `t_0 ≤ t_1 ≤ … ≤ t_m` for B-splines of degree `p`.
///
/// With `m + 1` knots there are `n + 1 = m − p` control points and the curve is defined on
/// the domain `[a, b] = [t_p, t_{m−p}]`. Knots outside the domain are allowed (unclamped
/// knot vectors); the usual open-uniform (clamped) vector repeats `a` and `b` `p + 1` times.
///
/// **Parameters are never clamped**: every evaluation at a parameter outside `[a, b]`
/// returns [`BsplineError::ParameterOutOfDomain`]. At `t = b` the last non-empty knot span is
/// used, so the curve is continuous from the left at its right end.
///
/// ```
/// use bahn_bspline::KnotVector;
/// let kv = KnotVector::open_uniform(3, 6).unwrap();
/// assert_eq!(kv.knots(), &[0.0, 0.0, 0.0, 0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0, 1.0, 1.0, 1.0]);
/// assert_eq!(kv.n_control_points(), 6);
/// assert_eq!(kv.domain(), (0.0, 1.0));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct KnotVector {
    knots: Vec<f64>,
    degree: usize,
}

impl KnotVector {
    /// Validates arbitrary user knots for degree `degree`.
    ///
    /// Errors: [`BsplineError::NonFinite`], [`BsplineError::DecreasingKnots`],
    /// [`BsplineError::MultiplicityTooHigh`] (more than `degree + 1` equal knots),
    /// [`BsplineError::TooFewControlPoints`] (fewer than `2(degree + 1)` knots) and
    /// [`BsplineError::EmptyDomain`].
    ///
    /// ```
    /// use bahn_bspline::KnotVector;
    /// // An unclamped uniform knot vector for a quadratic curve with 4 control points.
    /// let kv = KnotVector::new(vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0], 2).unwrap();
    /// assert_eq!(kv.domain(), (2.0, 4.0));
    /// assert!(KnotVector::new(vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0], 3).is_err());
    /// ```
    pub fn new(knots: Vec<f64>, degree: usize) -> Result<Self> {
        for (index, &value) in knots.iter().enumerate() {
            if !value.is_finite() {
                return Err(BsplineError::NonFinite {
                    what: "knot",
                    index,
                    value,
                });
            }
        }
        for index in 1..knots.len() {
            if knots[index] < knots[index - 1] {
                return Err(BsplineError::DecreasingKnots {
                    index,
                    value: knots[index],
                    previous: knots[index - 1],
                });
            }
        }
        if degree >= knots.len() {
            // Also keeps `degree + 1` below from overflowing for an absurd degree.
            return Err(BsplineError::TooFewControlPoints {
                degree,
                needed: degree.saturating_add(1),
                got: 0,
            });
        }
        let mut first = 0;
        while first < knots.len() {
            let mut last = first;
            while last + 1 < knots.len() && knots[last + 1] == knots[first] {
                last += 1;
            }
            let multiplicity = last - first + 1;
            if multiplicity > degree + 1 {
                return Err(BsplineError::MultiplicityTooHigh {
                    index: first,
                    value: knots[first],
                    multiplicity,
                    max: degree + 1,
                });
            }
            first = last + 1;
        }
        let got = knots.len().saturating_sub(degree + 1);
        if knots.len() < 2 * (degree + 1) {
            return Err(BsplineError::TooFewControlPoints {
                degree,
                needed: degree + 1,
                got,
            });
        }
        let kv = Self { knots, degree };
        let (a, b) = kv.domain();
        if a >= b {
            return Err(BsplineError::EmptyDomain { a, b });
        }
        Ok(kv)
    }

    /// The open-uniform (clamped) knot vector on `[0, 1]` for `n_control_points` control points.
    ///
    /// ```
    /// use bahn_bspline::KnotVector;
    /// let kv = KnotVector::open_uniform(2, 4).unwrap();
    /// assert_eq!(kv.knots(), &[0.0, 0.0, 0.0, 0.5, 1.0, 1.0, 1.0]);
    /// ```
    pub fn open_uniform(degree: usize, n_control_points: usize) -> Result<Self> {
        Self::open_uniform_on(degree, n_control_points, 0.0, 1.0)
    }

    /// The open-uniform (clamped) knot vector on `[a, b]`: `a` and `b` repeated `degree + 1`
    /// times and `n_control_points − degree − 1` equally spaced interior knots.
    ///
    /// ```
    /// use bahn_bspline::KnotVector;
    /// let kv = KnotVector::open_uniform_on(1, 3, 0.0, 2.0).unwrap();
    /// assert_eq!(kv.knots(), &[0.0, 0.0, 1.0, 2.0, 2.0]);
    /// ```
    pub fn open_uniform_on(degree: usize, n_control_points: usize, a: f64, b: f64) -> Result<Self> {
        if n_control_points <= degree {
            return Err(BsplineError::TooFewControlPoints {
                degree,
                needed: degree.saturating_add(1),
                got: n_control_points,
            });
        }
        for (index, value) in [a, b].into_iter().enumerate() {
            if !value.is_finite() {
                return Err(BsplineError::NonFinite {
                    what: "domain end",
                    index,
                    value,
                });
            }
        }
        if a >= b {
            return Err(BsplineError::EmptyDomain { a, b });
        }
        let segments = n_control_points - degree;
        let mut knots = Vec::with_capacity(n_control_points + degree + 1);
        knots.extend(std::iter::repeat_n(a, degree + 1));
        for i in 1..segments {
            knots.push(a + (b - a) * (i as f64) / (segments as f64));
        }
        knots.extend(std::iter::repeat_n(b, degree + 1));
        Self::new(knots, degree)
    }

    /// The degree p.
    ///
    /// ```
    /// # use bahn_bspline::KnotVector;
    /// assert_eq!(KnotVector::open_uniform(3, 5).unwrap().degree(), 3);
    /// ```
    pub fn degree(&self) -> usize {
        self.degree
    }

    /// The knots `t_0 … t_m`.
    ///
    /// ```
    /// # use bahn_bspline::KnotVector;
    /// assert_eq!(KnotVector::open_uniform(0, 2).unwrap().knots(), &[0.0, 0.5, 1.0]);
    /// ```
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }

    /// The number of control points, `m − p`.
    ///
    /// ```
    /// # use bahn_bspline::KnotVector;
    /// assert_eq!(KnotVector::open_uniform(3, 20).unwrap().n_control_points(), 20);
    /// ```
    pub fn n_control_points(&self) -> usize {
        self.knots.len() - self.degree - 1
    }

    /// The parameter domain `[a, b] = [t_p, t_{m−p}]`.
    ///
    /// ```
    /// # use bahn_bspline::KnotVector;
    /// assert_eq!(KnotVector::open_uniform_on(2, 5, -1.0, 3.0).unwrap().domain(), (-1.0, 3.0));
    /// ```
    pub fn domain(&self) -> (f64, f64) {
        (
            self.knots[self.degree],
            self.knots[self.knots.len() - 1 - self.degree],
        )
    }

    /// Checks that `t` is finite and inside the domain.
    ///
    /// ```
    /// # use bahn_bspline::KnotVector;
    /// let kv = KnotVector::open_uniform(2, 4).unwrap();
    /// assert!(kv.check_parameter(1.0).is_ok());
    /// assert!(kv.check_parameter(1.0 + 1e-15).is_err());
    /// ```
    pub fn check_parameter(&self, t: f64) -> Result<()> {
        let (a, b) = self.domain();
        if t.is_nan() || t < a || t > b {
            return Err(BsplineError::ParameterOutOfDomain { t, a, b });
        }
        Ok(())
    }

    /// The knot span index `j` with `t_j ≤ t < t_{j+1}` and `p ≤ j ≤ n` (at `t = b` the last
    /// non-empty span). Only the basis functions `N_{j−p,p} … N_{j,p}` are non-zero there.
    ///
    /// ```
    /// # use bahn_bspline::KnotVector;
    /// let kv = KnotVector::open_uniform(2, 4).unwrap(); // knots 0 0 0 .5 1 1 1
    /// assert_eq!(kv.find_span(0.25).unwrap(), 2);
    /// assert_eq!(kv.find_span(0.5).unwrap(), 3);
    /// assert_eq!(kv.find_span(1.0).unwrap(), 3);
    /// ```
    pub fn find_span(&self, t: f64) -> Result<usize> {
        self.check_parameter(t)?;
        Ok(self.span_unchecked(t))
    }

    /// Span search for a parameter already known to be inside the domain.
    pub(crate) fn span_unchecked(&self, t: f64) -> usize {
        let n = self.n_control_points() - 1;
        let p = self.degree;
        if t >= self.knots[n + 1] {
            // t = b: the last span with t_j < t_{j+1} = b.
            let mut j = n;
            while j > p && self.knots[j] >= self.knots[n + 1] {
                j -= 1;
            }
            return j;
        }
        // Largest j in [p, n] with t_j <= t (binary search on the sorted knots).
        let (mut lo, mut hi) = (p, n + 1);
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if self.knots[mid] <= t {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    }

    /// Span search starting from a hint (the span of a nearby, smaller parameter): walks
    /// forward, so evaluating an increasing grid costs O(1) per point.
    pub(crate) fn span_from_hint(&self, t: f64, hint: usize) -> usize {
        let n = self.n_control_points() - 1;
        let p = self.degree;
        let mut j = hint.clamp(p, n);
        if self.knots[j] > t {
            return self.span_unchecked(t);
        }
        while j < n && self.knots[j + 1] <= t {
            j += 1;
        }
        if t >= self.knots[n + 1] {
            return self.span_unchecked(t);
        }
        j
    }

    /// The distinct knot values inside the domain `[a, b]` (the breakpoints), increasing.
    ///
    /// ```
    /// # use bahn_bspline::KnotVector;
    /// let kv = KnotVector::new(vec![0.0, 0.0, 0.0, 0.5, 0.5, 1.0, 1.0, 1.0], 2).unwrap();
    /// assert_eq!(kv.breakpoints(), vec![0.0, 0.5, 1.0]);
    /// ```
    pub fn breakpoints(&self) -> Vec<f64> {
        let (a, b) = self.domain();
        let mut out: Vec<f64> = Vec::new();
        for &k in &self.knots {
            if k >= a && k <= b && out.last() != Some(&k) {
                out.push(k);
            }
        }
        out
    }

    /// How often `value` occurs in the knot vector.
    ///
    /// ```
    /// # use bahn_bspline::KnotVector;
    /// let kv = KnotVector::open_uniform(3, 4).unwrap();
    /// assert_eq!(kv.multiplicity(0.0), 4);
    /// assert_eq!(kv.multiplicity(0.5), 0);
    /// ```
    pub fn multiplicity(&self, value: f64) -> usize {
        self.knots.iter().filter(|&&k| k == value).count()
    }

    /// The Greville abscissae `(t_{j+1} + … + t_{j+p}) / p` (for `p = 0` the span midpoints),
    /// one per control point: the parameters "belonging" to the control points.
    ///
    /// ```
    /// # use bahn_bspline::KnotVector;
    /// let g = KnotVector::open_uniform(2, 4).unwrap().greville();
    /// assert_eq!(g, vec![0.0, 0.25, 0.75, 1.0]);
    /// ```
    pub fn greville(&self) -> Vec<f64> {
        let p = self.degree;
        (0..self.n_control_points())
            .map(|j| {
                if p == 0 {
                    0.5 * (self.knots[j] + self.knots[j + 1])
                } else {
                    self.knots[j + 1..=j + p].iter().sum::<f64>() / p as f64
                }
            })
            .collect()
    }

    /// The `p + 1` non-zero basis functions `N_{span−p,p}(t) … N_{span,p}(t)` by the
    /// Cox–de Boor recursion (2.2.2), written to `out[..p+1]`.
    ///
    /// `scratch` must hold at least `2(p + 1)` values. `t` must lie in the domain and `span`
    /// must be its span (see [`KnotVector::find_span`]).
    ///
    /// ```
    /// # use bahn_bspline::KnotVector;
    /// let kv = KnotVector::open_uniform(2, 4).unwrap();
    /// let span = kv.find_span(0.25).unwrap();
    /// let (mut n, mut scratch) = ([0.0; 3], [0.0; 6]);
    /// kv.basis_functions(span, 0.25, &mut scratch, &mut n);
    /// assert!((n.iter().sum::<f64>() - 1.0).abs() < 1e-15);
    /// ```
    pub fn basis_functions(&self, span: usize, t: f64, scratch: &mut [f64], out: &mut [f64]) {
        let p = self.degree;
        let (left, right) = scratch[..2 * (p + 1)].split_at_mut(p + 1);
        out[0] = 1.0;
        for j in 1..=p {
            left[j] = t - self.knots[span + 1 - j];
            right[j] = self.knots[span + j] - t;
            let mut saved = 0.0;
            for r in 0..j {
                let denom = right[r + 1] + left[j - r];
                let temp = out[r] / denom;
                out[r] = saved + right[r + 1] * temp;
                saved = left[j - r] * temp;
            }
            out[j] = saved;
        }
    }

    /// The non-zero basis functions and their derivatives up to order `k` at `t`:
    /// `out[i*(p+1) + r] = d^i/dt^i N_{span−p+r,p}(t)` for `i = 0..=k`.
    ///
    /// Orders above `p` are zero. `scratch` is a [`BasisScratch`] for this degree.
    ///
    /// ```
    /// # use bahn_bspline::{BasisScratch, KnotVector};
    /// let kv = KnotVector::open_uniform(3, 6).unwrap();
    /// let mut scratch = BasisScratch::new(3);
    /// let mut d = vec![0.0; 3 * 4];
    /// let span = kv.find_span(0.4).unwrap();
    /// kv.basis_derivatives(span, 0.4, 2, &mut scratch, &mut d);
    /// // The derivatives of a partition of unity sum to zero.
    /// assert!(d[4..8].iter().sum::<f64>().abs() < 1e-12);
    /// ```
    pub fn basis_derivatives(
        &self,
        span: usize,
        t: f64,
        k: usize,
        scratch: &mut BasisScratch,
        out: &mut [f64],
    ) {
        let knots = &self.knots[..];
        // Small degrees use stack arrays of compile-time size (no bounds checks, no
        // indirection); the algorithm is the same function, inlined with a constant width.
        macro_rules! fixed {
            ($w:literal) => {{
                let mut ndu = [0.0; $w * $w];
                let mut left = [0.0; $w];
                let mut right = [0.0; $w];
                let out = &mut out[..(k + 1) * $w];
                basis_derivatives_core($w, knots, span, t, k, &mut ndu, &mut left, &mut right, out)
            }};
        }
        match self.degree {
            0 => fixed!(1),
            1 => fixed!(2),
            2 => fixed!(3),
            3 => fixed!(4),
            4 => fixed!(5),
            5 => fixed!(6),
            p => {
                let BasisScratch { ndu, left, right } = scratch;
                basis_derivatives_core(p + 1, knots, span, t, k, ndu, left, right, out)
            }
        }
    }
}

/// The basis functions and their derivatives at `t` in span `s = span`.
///
/// 1. The Cox–de Boor triangle (2.2.2) gives the non-zero basis functions of every degree
///    `q ≤ p`: `ndu[r*w + q] = N_{s−q+r,q}(t)` (upper triangle). Its denominators are the knot
///    differences `t_{s+r+1} − t_{s−q+r+1}`, all positive on a non-empty span; their
///    reciprocals are kept in the strict lower triangle `ndu[q*w + r]`, so only `p(p+1)/2`
///    divisions are done.
/// 2. Differentiating `Σ_r N_{s−q+r,q} c_r` gives (2.2.6)–(2.2.7) the degree-`q−1` curve with
///    control points `f_r (c_{r+1} − c_r)`, `f_r = q / (t_{s+r+1} − t_{s−q+r+1})`. Transposed,
///    the weights of order `i` on the degree-`p` control points follow from the degree-`(p−i)`
///    basis values by `i` expansions `w_r ← f_{r−1} w_{r−1} − f_r w_r` for `q = p−i+1 … p`.
///
/// `w = p + 1`; `ndu` is `w×w` row-major.
#[inline(always)]
fn basis_derivatives_core(
    w: usize,
    knots: &[f64],
    span: usize,
    t: f64,
    k: usize,
    ndu: &mut [f64],
    left: &mut [f64],
    right: &mut [f64],
    out: &mut [f64],
) {
    let p = w - 1;
    let kk = k.min(p);
    ndu[0] = 1.0;
    for j in 1..w {
        left[j] = t - knots[span + 1 - j];
        right[j] = knots[span + j] - t;
        let mut saved = 0.0;
        for r in 0..j {
            let inv = 1.0 / (right[r + 1] + left[j - r]);
            ndu[j * w + r] = inv;
            let temp = ndu[r * w + j - 1] * inv;
            ndu[r * w + j] = saved + right[r + 1] * temp;
            saved = left[j - r] * temp;
        }
        ndu[j * w + j] = saved;
    }
    for r in 0..w {
        out[r] = ndu[r * w + p];
    }
    for i in 1..kk + 1 {
        let row = &mut out[i * w..(i + 1) * w];
        for r in 0..w - i {
            row[r] = ndu[r * w + p - i];
        }
        for q in w - i..w {
            let fq = q as f64;
            let inv = &ndu[q * w..q * w + q];
            row[q] = fq * inv[q - 1] * row[q - 1];
            for r in (1..q).rev() {
                row[r] = fq * (inv[r - 1] * row[r - 1] - inv[r] * row[r]);
            }
            row[0] *= -fq * inv[0];
        }
    }
    for v in out[(kk + 1) * w..(k + 1) * w].iter_mut() {
        *v = 0.0;
    }
}

/// Reusable scratch memory for [`KnotVector::basis_derivatives`] for one degree.
///
/// ```
/// use bahn_bspline::BasisScratch;
/// let scratch = BasisScratch::new(3);
/// assert_eq!(scratch.degree(), 3);
/// ```
#[derive(Debug, Clone)]
pub struct BasisScratch {
    ndu: Vec<f64>,
    left: Vec<f64>,
    right: Vec<f64>,
}

impl BasisScratch {
    /// Scratch for curves of degree `degree`.
    ///
    /// ```
    /// # use bahn_bspline::BasisScratch;
    /// let _ = BasisScratch::new(5);
    /// ```
    pub fn new(degree: usize) -> Self {
        let w = degree + 1;
        Self {
            ndu: vec![0.0; w * w],
            left: vec![0.0; w],
            right: vec![0.0; w],
        }
    }

    /// The degree this scratch was made for.
    ///
    /// ```
    /// # use bahn_bspline::BasisScratch;
    /// assert_eq!(BasisScratch::new(2).degree(), 2);
    /// ```
    pub fn degree(&self) -> usize {
        self.left.len() - 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_errors() {
        assert!(matches!(
            KnotVector::new(vec![0.0, f64::NAN, 1.0, 1.0], 1),
            Err(BsplineError::NonFinite { index: 1, .. })
        ));
        assert!(matches!(
            KnotVector::new(vec![0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0], 2),
            Err(BsplineError::MultiplicityTooHigh {
                index: 0,
                multiplicity: 4,
                max: 3,
                ..
            })
        ));
        assert!(matches!(
            KnotVector::new(vec![0.0, 0.0, 1.0], 1),
            Err(BsplineError::TooFewControlPoints { got: 1, .. })
        ));
        assert!(matches!(
            KnotVector::new(vec![0.0, 1.0, 1.0, 2.0], 1),
            Err(BsplineError::EmptyDomain { .. })
        ));
        assert!(matches!(
            KnotVector::open_uniform(3, 3),
            Err(BsplineError::TooFewControlPoints { got: 3, .. })
        ));
    }

    #[test]
    fn span_search_matches_linear_search() {
        let kv = KnotVector::new(vec![0.0, 0.0, 0.0, 0.2, 0.2, 0.7, 1.0, 1.0, 1.0], 2).unwrap();
        for i in 0..=1000 {
            let t = i as f64 / 1000.0;
            let span = kv.find_span(t).unwrap();
            let k = kv.knots();
            assert!(k[span] <= t && (t < k[span + 1] || (t == 1.0 && k[span] < k[span + 1])));
            assert_eq!(kv.span_from_hint(t, 2), span);
            assert_eq!(kv.span_from_hint(t, 5), span);
        }
        assert!(kv.find_span(-1e-300).is_err());
        assert!(kv.find_span(f64::NAN).is_err());
    }

    #[test]
    fn basis_functions_match_derivative_routine_order_zero() {
        let kv =
            KnotVector::new(vec![0.0, 0.0, 0.0, 0.0, 0.3, 0.5, 1.0, 1.0, 1.0, 1.0], 3).unwrap();
        let mut scratch = BasisScratch::new(3);
        let mut plain_scratch = [0.0; 8];
        for i in 0..=100 {
            let t = i as f64 / 100.0;
            let span = kv.find_span(t).unwrap();
            let mut a = [0.0; 4];
            let mut b = [0.0; 4];
            kv.basis_functions(span, t, &mut plain_scratch, &mut a);
            kv.basis_derivatives(span, t, 0, &mut scratch, &mut b);
            for r in 0..4 {
                assert!((a[r] - b[r]).abs() < 1e-15);
            }
        }
    }
}
