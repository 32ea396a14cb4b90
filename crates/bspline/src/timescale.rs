//! Time scaling of a normalized curve (free terminal time).

use crate::curve::{BSpline, Workspace, order_len};
use crate::error::{BsplineError, Result};

/// A curve `c(τ)` on the normalized domain `τ ∈ [0, 1]` used as a trajectory of duration `T`
/// seconds: `q(t) = c(t / T)` for `t ∈ [0, T]`, so that
///
/// `q^(k)(t) = T^(−k) · c^(k)(τ)`, `τ = t / T`.
///
/// Two derivatives w.r.t. the duration are offered, because optimal-control transcriptions
/// use both:
/// * at a fixed normalized parameter `τ` (collocation points move with `T`):
///   `∂/∂T [T^(−k) c^(k)(τ)] = −k T^(−k−1) c^(k)(τ)`;
/// * at a fixed time `t` (a fixed physical instant):
///   `∂/∂T [T^(−k) c^(k)(t/T)] = −T^(−k−1) (k c^(k)(τ) + τ c^(k+1)(τ))`.
///
/// ```
/// use bahn_bspline::{BSpline, KnotVector, TimeScaled};
/// // c(τ) = τ (a line from 0 to 1) stretched over T = 2 s: q'(t) = 0.5 1/s.
/// let c = BSpline::new(KnotVector::open_uniform(1, 2)?, 1, vec![0.0, 1.0])?;
/// let traj = TimeScaled::new(&c, 2.0)?;
/// let mut ws = c.workspace();
/// let (mut q, mut dq_dt) = ([0.0; 2], [0.0; 2]);
/// traj.at_normalized_into(0.5, 1, &mut ws, &mut q, &mut dq_dt)?;
/// assert_eq!(q, [0.5, 0.5]);
/// assert_eq!(dq_dt, [0.0, -0.25]); // ∂(1/T)/∂T = −1/T²
/// # Ok::<(), bahn_bspline::BsplineError>(())
/// ```
#[derive(Debug, Clone, Copy)]
pub struct TimeScaled<'a> {
    curve: &'a BSpline,
    duration: f64,
}

impl<'a> TimeScaled<'a> {
    /// Wraps a curve whose domain is exactly `[0, 1]` as a trajectory of `duration` seconds
    /// (finite, positive).
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector, TimeScaled};
    /// let c = BSpline::new(KnotVector::open_uniform_on(1, 2, 0.0, 2.0).unwrap(), 1, vec![0.0, 1.0]).unwrap();
    /// assert!(TimeScaled::new(&c, 1.0).is_err()); // domain is not [0, 1]
    /// let c = BSpline::new(KnotVector::open_uniform_on(1, 2, -1.0, 1.0).unwrap(), 1, vec![0.0, 1.0]).unwrap();
    /// let err = TimeScaled::new(&c, 1.0).unwrap_err().to_string();
    /// assert!(err.contains("start a") && err.contains("-1"), "{err}");
    /// ```
    pub fn new(curve: &'a BSpline, duration: f64) -> Result<Self> {
        let (a, b) = curve.domain();
        if a != 0.0 || b != 1.0 {
            return Err(BsplineError::InvalidArgument {
                name: if a != 0.0 {
                    "curve domain start a"
                } else {
                    "curve domain end b"
                },
                value: if a != 0.0 { a } else { b },
                reason: "a time-scaled curve must be defined on the normalized domain [0, 1]",
            });
        }
        if !(duration.is_finite() && duration > 0.0) {
            return Err(BsplineError::InvalidArgument {
                name: "duration",
                value: duration,
                reason: "the duration T must be finite and positive (seconds)",
            });
        }
        Ok(Self { curve, duration })
    }

    /// The duration `T` in seconds.
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector, TimeScaled};
    /// let c = BSpline::new(KnotVector::open_uniform(1, 2).unwrap(), 1, vec![0.0, 1.0]).unwrap();
    /// assert_eq!(TimeScaled::new(&c, 3.0).unwrap().duration(), 3.0);
    /// ```
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// At normalized parameter `tau`: `out` gets `q^(i) = T^(−i) c^(i)(τ)` for `i = 0..=k`
    /// and `d_duration` gets `∂q^(i)/∂T` at fixed `τ` (layout of
    /// [`BSpline::derivatives_into`], both of length `(k+1)·dim`).
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector, TimeScaled};
    /// let c = BSpline::new(KnotVector::open_uniform(2, 3).unwrap(), 1, vec![0.0, 0.0, 1.0]).unwrap();
    /// let traj = TimeScaled::new(&c, 2.0).unwrap();
    /// let mut ws = c.workspace();
    /// let (mut q, mut dq) = ([0.0; 3], [0.0; 3]);
    /// traj.at_normalized_into(1.0, 2, &mut ws, &mut q, &mut dq).unwrap();
    /// assert!((q[2] - 0.5).abs() < 1e-14); // c'' = 2, T^-2 = 1/4
    /// ```
    pub fn at_normalized_into(
        &self,
        tau: f64,
        k: usize,
        ws: &mut Workspace,
        out: &mut [f64],
        d_duration: &mut [f64],
    ) -> Result<()> {
        let dim = self.curve.dim();
        check_out(d_duration.len(), order_len(k, dim)?)?;
        self.curve.derivatives_into(tau, k, ws, out)?;
        let inv = 1.0 / self.duration;
        let mut scale = 1.0;
        for i in 0..=k {
            for c in 0..dim {
                let raw = out[i * dim + c];
                out[i * dim + c] = scale * raw;
                d_duration[i * dim + c] = -(i as f64) * scale * inv * raw;
            }
            scale *= inv;
        }
        Ok(())
    }

    /// At time `t ∈ [0, T]` (seconds): `out` gets `q^(i)(t)` for `i = 0..=k` and `d_duration`
    /// gets `∂q^(i)(t)/∂T` at fixed `t`. `k + 1` derivatives of the curve are evaluated.
    ///
    /// ```
    /// # use bahn_bspline::{BSpline, KnotVector, TimeScaled};
    /// let c = BSpline::new(KnotVector::open_uniform(1, 2).unwrap(), 1, vec![0.0, 1.0]).unwrap();
    /// let traj = TimeScaled::new(&c, 2.0).unwrap();
    /// let mut ws = c.workspace();
    /// let (mut q, mut dq) = ([0.0], [0.0]);
    /// traj.at_time_into(1.0, 0, &mut ws, &mut q, &mut dq).unwrap();
    /// assert_eq!((q[0], dq[0]), (0.5, -0.25)); // q = t/T
    /// ```
    pub fn at_time_into(
        &self,
        t: f64,
        k: usize,
        ws: &mut Workspace,
        out: &mut [f64],
        d_duration: &mut [f64],
    ) -> Result<()> {
        let dim = self.curve.dim();
        let len = order_len(k, dim)?;
        // k + 1 curve derivatives are evaluated: k + 2 orders.
        let n = order_len(k.saturating_add(1), dim)?;
        check_out(out.len(), len)?;
        check_out(d_duration.len(), len)?;
        if !(t >= 0.0 && t <= self.duration) {
            return Err(BsplineError::ParameterOutOfDomain {
                t,
                a: 0.0,
                b: self.duration,
            });
        }
        let tau = (t / self.duration).min(1.0);
        // c^(i)(τ) for i = 0..=k+1 into the workspace's value buffer (grown once if needed).
        let inv = 1.0 / self.duration;
        let mut buffer = std::mem::take(&mut ws.values);
        if buffer.len() < n {
            buffer.resize(n, 0.0);
        }
        let result = self
            .curve
            .derivatives_into(tau, k + 1, ws, &mut buffer[..n]);
        if let Err(e) = result {
            ws.values = buffer;
            return Err(e);
        }
        let mut scale = 1.0;
        for i in 0..=k {
            for c in 0..dim {
                let ci = buffer[i * dim + c];
                let cnext = buffer[(i + 1) * dim + c];
                out[i * dim + c] = scale * ci;
                d_duration[i * dim + c] = -scale * inv * (i as f64 * ci + tau * cnext);
            }
            scale *= inv;
        }
        ws.values = buffer;
        Ok(())
    }
}

fn check_out(got: usize, expected: usize) -> Result<()> {
    if got < expected {
        return Err(BsplineError::DimensionMismatch {
            what: "output (k+1)*dim",
            expected,
            got,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::KnotVector;

    fn curve() -> BSpline {
        let kv = KnotVector::open_uniform(4, 9).unwrap();
        BSpline::new(
            kv,
            2,
            (0..18).map(|i| ((i * i) % 7) as f64 * 0.3 - 1.0).collect(),
        )
        .unwrap()
    }

    /// Which of the two evaluations of a [`TimeScaled`] a check uses.
    type Evaluation =
        fn(&TimeScaled<'_>, f64, usize, &mut Workspace, &mut [f64], &mut [f64]) -> Result<()>;

    /// Checks the analytic ∂q^(i)/∂T of `evaluate` at parameter `x` against central
    /// differences in the duration.
    fn check_duration_derivative(c: &BSpline, evaluate: Evaluation, x: f64, duration: f64) {
        let (k, h) = (3, 1e-6);
        let mut ws = c.workspace();
        let (mut q, mut dq, mut qp, mut qm, mut scratch) =
            ([0.0; 8], [0.0; 8], [0.0; 8], [0.0; 8], [0.0; 8]);
        evaluate(
            &TimeScaled::new(c, duration).unwrap(),
            x,
            k,
            &mut ws,
            &mut q,
            &mut dq,
        )
        .unwrap();
        evaluate(
            &TimeScaled::new(c, duration + h).unwrap(),
            x,
            k,
            &mut ws,
            &mut qp,
            &mut scratch,
        )
        .unwrap();
        evaluate(
            &TimeScaled::new(c, duration - h).unwrap(),
            x,
            k,
            &mut ws,
            &mut qm,
            &mut scratch,
        )
        .unwrap();
        for j in 0..8 {
            let fd = (qp[j] - qm[j]) / (2.0 * h);
            assert!(
                (fd - dq[j]).abs() < 1e-5 * (1.0 + fd.abs()),
                "x {x} j {j}: {fd} vs {}",
                dq[j]
            );
        }
    }

    #[test]
    fn duration_derivatives_match_central_differences() {
        let c = curve();
        let duration = 1.7;
        for i in 0..=20 {
            let tau = i as f64 / 20.0;
            check_duration_derivative(
                &c,
                |s, x, k, ws, q, d| s.at_normalized_into(x, k, ws, q, d),
                tau,
                duration,
            );
            // Fixed time; stay inside [0, T − h] so t is valid for all three durations.
            check_duration_derivative(
                &c,
                |s, x, k, ws, q, d| s.at_time_into(x, k, ws, q, d),
                tau * (duration - 1e-6),
                duration,
            );
        }
    }

    #[test]
    fn time_derivatives_are_scaled_curve_derivatives() {
        // q^(k)(t) must be the k-th time derivative of q(t) = c(t/T): check k = 1 by differences.
        let c = curve();
        let mut ws = c.workspace();
        let traj = TimeScaled::new(&c, 0.8).unwrap();
        let h = 1e-6;
        let (mut q, mut d, mut qp, mut qm) = ([0.0; 4], [0.0; 4], [0.0; 4], [0.0; 4]);
        traj.at_time_into(0.3, 1, &mut ws, &mut q, &mut d).unwrap();
        traj.at_time_into(0.3 + h, 1, &mut ws, &mut qp, &mut d)
            .unwrap();
        traj.at_time_into(0.3 - h, 1, &mut ws, &mut qm, &mut d)
            .unwrap();
        for j in 0..2 {
            let fd = (qp[j] - qm[j]) / (2.0 * h);
            assert!((fd - q[2 + j]).abs() < 1e-6 * (1.0 + fd.abs()));
        }
        assert!(traj.at_time_into(0.81, 0, &mut ws, &mut q, &mut d).is_err());
        assert!(TimeScaled::new(&c, 0.0).is_err());
        assert!(TimeScaled::new(&c, f64::NAN).is_err());
    }
}
