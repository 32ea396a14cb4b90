//! Degree elevation.

use crate::approx::ConstrainedApproximation;
use crate::curve::BSpline;
use crate::error::Result;
use crate::knots::KnotVector;

impl BSpline {
    /// The same curve (on its domain `[a, b]`) represented with degree `p + times`.
    ///
    /// The new knot vector is clamped on `[a, b]` (end multiplicity `p + times + 1`) and raises
    /// the multiplicity of every interior breakpoint by `times`, which keeps the continuity
    /// order at each knot. The control points are the exact representation of the curve in
    /// that space, obtained from a least-squares fit of `p + times + 1` samples per knot
    /// interval (the curve lies in the space, so the fit reproduces it up to rounding).
    ///
    /// ```
    /// use bahn_bspline::{BSpline, KnotVector};
    /// let c = BSpline::new(KnotVector::open_uniform(2, 4)?, 1, vec![0.0, 1.0, -1.0, 2.0])?;
    /// let e = c.elevate_degree(1)?;
    /// assert_eq!(e.degree(), 3);
    /// assert_eq!(e.knots().knots(), &[0.0, 0.0, 0.0, 0.0, 0.5, 0.5, 1.0, 1.0, 1.0, 1.0]);
    /// assert!((e.evaluate(0.3)?[0] - c.evaluate(0.3)?[0]).abs() < 1e-13);
    /// # Ok::<(), bahn_bspline::BsplineError>(())
    /// ```
    pub fn elevate_degree(&self, times: usize) -> Result<BSpline> {
        if times == 0 {
            return Ok(self.clone());
        }
        let p = self.degree();
        let q = p + times;
        let kv = self.knots();
        let breaks = kv.breakpoints();
        let mut knots = Vec::new();
        knots.extend(std::iter::repeat_n(breaks[0], q + 1));
        for &b in &breaks[1..breaks.len() - 1] {
            knots.extend(std::iter::repeat_n(b, kv.multiplicity(b) + times));
        }
        knots.extend(std::iter::repeat_n(breaks[breaks.len() - 1], q + 1));
        let new_knots = KnotVector::new(knots, q)?;
        let mut fit = ConstrainedApproximation::new(new_knots, self.dim())?;
        let mut ws = self.workspace();
        let mut value = vec![0.0; self.dim()];
        for k in 1..breaks.len() {
            let (t0, t1) = (breaks[k - 1], breaks[k]);
            for i in 0..=q {
                let t = t0 + (t1 - t0) * (i as f64 + 0.5) / (q + 1) as f64;
                self.evaluate_into(t, &mut ws, &mut value)?;
                fit.fit(t, &value)?;
            }
        }
        fit.solve()
    }
}

#[cfg(test)]
mod tests {
    use crate::{BSpline, KnotVector};

    #[test]
    fn elevation_keeps_curve_and_continuity() {
        let kv = KnotVector::new(
            vec![0.0, 0.0, 0.0, 0.0, 0.25, 0.5, 0.5, 0.9, 1.0, 1.0, 1.0, 1.0],
            3,
        )
        .unwrap();
        let ctrl: Vec<f64> = (0..24).map(|i| (i as f64 * 1.3).sin() * 2.0).collect();
        let c = BSpline::new(kv, 3, ctrl).unwrap();
        for times in 1..=3 {
            let e = c.elevate_degree(times).unwrap();
            assert_eq!(e.degree(), 3 + times);
            assert_eq!(e.knots().multiplicity(0.5), 2 + times);
            for i in 0..=200 {
                let t = i as f64 / 200.0;
                let (a, b) = (c.derivatives(t, 2).unwrap(), e.derivatives(t, 2).unwrap());
                for (x, y) in a.iter().zip(&b) {
                    assert!(
                        (x - y).abs() < 1e-9 * (1.0 + x.abs()),
                        "times {times} t {t}: {x} vs {y}"
                    );
                }
            }
        }
    }
}
