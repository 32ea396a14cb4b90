//! Review tests of the sensitivity layer: independent certificates of every
//! "success", finite differences of tight re-solves, state between calls, bad input.

use bahn_nlp::Problem;
use bahn_nlp::dual::num_dual::DualNum;
use bahn_nlp::dual::{BlockProblem, ParametricBlock};
use bahn_nlp::sensitivity::{Approximation, Method, Sensitivity, SensitivitySettings};
use bahn_nlp::{Settings, SolveResult, Solver};

struct Obj;
impl ParametricBlock<3, 2> for Obj {
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, w: &[T; 3], p: &[T; 2], o: &mut [T]) {
        let a = w[0] - p[0];
        let b = w[1] - p[1];
        let c = w[2] - 1.0;
        o[0] = a * a + b * b + c * c + w[0] * w[2] * 0.3;
    }
}
struct Con;
impl ParametricBlock<3, 2> for Con {
    fn num_outputs(&self) -> usize {
        2
    }
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, w: &[T; 3], p: &[T; 2], o: &mut [T]) {
        // 0.2 ≤ w0² + w1² − 0.5 p1 ≤ 1.5
        o[0] = w[0] * w[0] + w[1] * w[1] - p[1] * 0.5;
        // −0.3 ≤ w0 − w2 + p1 w1 ≤ 0.4
        o[1] = w[0] - w[2] + p[1] * w[1];
    }
}

/// A nonlinear problem with two two-sided constraints and bounds `w1 ∈ [−0.5, 0.8]`,
/// `w2 ≥ 0`.
fn problem() -> BlockProblem {
    let mut bp = BlockProblem::new(3, 2);
    bp.set_bounds(1, -0.5, 0.8).unwrap();
    bp.set_bounds(2, 0.0, f64::INFINITY).unwrap();
    bp.add_parametric_objective::<_, 3, 2, 5>(Obj, [0, 1, 2], [0, 1])
        .unwrap();
    bp.add_parametric_constraint::<_, 3, 2, 5>(Con, [0, 1, 2], [0, 1], &[0.2, -0.3], &[1.5, 0.4])
        .unwrap();
    bp
}

fn exact<P: Problem>(bp: &P, p: &[f64]) -> SolveResult {
    let settings = Settings {
        tol: 1e-12,
        ..Default::default()
    };
    let mut s = Solver::new(bp, settings).unwrap();
    s.set_parameters(p).unwrap();
    let r = s.solve(bp);
    assert!(r.status.is_success(), "{p:?}: {:?}", r.status);
    r
}

/// An independent KKT check of a reported success: feasibility, stationarity,
/// multiplier signs and complementarity, from the problem's callbacks.
fn check_kkt<P: Problem>(bp: &P, p: &[f64], a: &Approximation, tol: f64) -> Result<(), String> {
    let (n, m) = (bp.num_variables(), bp.num_constraints());
    let (mut wl, mut wu, mut gl, mut gu) = (vec![0.0; n], vec![0.0; n], vec![0.0; m], vec![0.0; m]);
    bp.bounds(&mut wl, &mut wu, &mut gl, &mut gu);
    let mut g = vec![0.0; m];
    bp.constraints(&a.w, p, &mut g);
    let ft = |b: f64| 1e-8 * (1.0 + b.abs());
    for i in 0..m {
        if g[i] > gu[i] + ft(gu[i]) || g[i] < gl[i] - ft(gl[i]) {
            return Err(format!("g{i} = {} outside [{}, {}]", g[i], gl[i], gu[i]));
        }
        if a.lambda[i] > tol && (gu[i] - g[i]).abs() > 1e-6 {
            return Err(format!(
                "λ{i} = {} > 0 but g{i} = {} < {}",
                a.lambda[i], g[i], gu[i]
            ));
        }
        if a.lambda[i] < -tol && (g[i] - gl[i]).abs() > 1e-6 {
            return Err(format!(
                "λ{i} = {} < 0 but g{i} = {} > {}",
                a.lambda[i], g[i], gl[i]
            ));
        }
    }
    for j in 0..n {
        if a.w[j] > wu[j] + ft(wu[j]) || a.w[j] < wl[j] - ft(wl[j]) {
            return Err(format!("w{j} = {} outside [{}, {}]", a.w[j], wl[j], wu[j]));
        }
        if a.z_lower[j] < 0.0 || a.z_upper[j] < 0.0 {
            return Err(format!("negative bound multiplier at w{j}"));
        }
        if a.z_lower[j] > tol && (a.w[j] - wl[j]).abs() > 1e-6 {
            return Err(format!("z_l{j} = {} but w{j} = {}", a.z_lower[j], a.w[j]));
        }
        if a.z_upper[j] > tol && (wu[j] - a.w[j]).abs() > 1e-6 {
            return Err(format!("z_u{j} = {} but w{j} = {}", a.z_upper[j], a.w[j]));
        }
    }
    let mut grad = vec![0.0; n];
    bp.gradient(&a.w, p, &mut grad);
    let js = bp.jacobian_structure();
    let mut jv = vec![0.0; js.len()];
    bp.jacobian_values(&a.w, p, &mut jv);
    for (k, &(r, c)) in js.iter().enumerate() {
        grad[c] += jv[k] * a.lambda[r];
    }
    for j in 0..n {
        grad[j] += a.z_upper[j] - a.z_lower[j];
    }
    let st = grad.iter().fold(0.0_f64, |x, v| x.max(v.abs()));
    if st > tol {
        return Err(format!("stationarity {st:e}"));
    }
    Ok(())
}

#[test]
fn sweep_exploration() {
    let bp = problem();
    let p0 = [0.6, 0.3];
    let nom = exact(&bp, &p0);
    eprintln!(
        "nominal w {:?} λ {:?} zl {:?} zu {:?}",
        nom.w, nom.lambda, nom.z_lower, nom.z_upper
    );
    let mut s = Sensitivity::new(&bp, &p0, &nom, SensitivitySettings::default()).unwrap();
    eprintln!("{:?}", s.active_set());
    // finite differences
    let h = 1e-5;
    for j in 0..2 {
        let (mut pp, mut pm) = (p0, p0);
        pp[j] += h;
        pm[j] -= h;
        let (ep, em) = (exact(&bp, &pp), exact(&bp, &pm));
        for i in 0..3 {
            let fd = (ep.w[i] - em.w[i]) / (2.0 * h);
            eprintln!("dw{i}/dp{j} {} fd {}", s.dw_dp(j)[i], fd);
        }
        for i in 0..2 {
            let fd = (ep.lambda[i] - em.lambda[i]) / (2.0 * h);
            eprintln!("dl{i}/dp{j} {} fd {}", s.dlambda_dp(j)[i], fd);
        }
    }
    eprintln!("{:?}", s.admissible_ranges());
    let mut a = s.new_approximation();
    let mut fails = 0;
    for k in 0..60 {
        let t = k as f64 * 0.37;
        let pp = [p0[0] + 1.5 * t.sin(), p0[1] + 1.2 * (1.3 * t).cos() - 1.2];
        let e = {
            let settings = Settings {
                tol: 1e-12,
                ..Default::default()
            };
            let mut sv = Solver::new(&bp, settings).unwrap();
            sv.set_parameters(&pp).unwrap();
            sv.solve(&bp)
        };
        for method in [
            Method::FirstOrder,
            Method::Directional,
            Method::Qp,
            Method::Iterative,
            Method::IterativePlus,
        ] {
            let r = match method {
                Method::FirstOrder => s.first_order(&bp, &pp, &mut a),
                Method::Directional => s.directional(&bp, &pp, &mut a),
                Method::Qp => s.qp(&bp, &pp, &mut a),
                Method::Iterative => s.iterative(&bp, &pp, &mut a),
                _ => s.iterative_plus(&bp, &pp, &mut a),
            };
            if let Err(err) = r {
                eprintln!("{k} {method:?}: error {err}");
                continue;
            }
            if a.is_success() && matches!(method, Method::Iterative | Method::IterativePlus) {
                if let Err(msg) = check_kkt(&bp, &pp, &a, 1e-6) {
                    eprintln!("{k} {pp:?} {method:?} {:?}: {msg}", a.status);
                    fails += 1;
                }
                if e.status.is_success() {
                    let d = (0..3).fold(0.0_f64, |x, i| x.max((a.w[i] - e.w[i]).abs()));
                    if d > 1e-6 {
                        eprintln!("{k} {pp:?} {method:?}: |w - w_exact| = {d:e}");
                    }
                }
            }
            if a.is_success() && !e.status.is_success() {
                eprintln!("{k} {pp:?} {method:?} success but exact {:?}", e.status);
            }
            if method == Method::IterativePlus && !a.is_success() && e.status.is_success() {
                eprintln!("{k} {pp:?} iterative+ failed: {:?}", a.status);
            }
        }
    }
    assert_eq!(fails, 0);
}

/// `min Σᵢ qᵢ (wᵢ − tᵢ − eᵢ p₀)²` s.t. `gl ≤ A w + b p₀ ≤ gu`, `wl ≤ w ≤ wu` (one parameter).
#[derive(Clone)]
struct Lq {
    q: Vec<f64>,
    t: Vec<f64>,
    e: Vec<f64>,
    a: Vec<Vec<f64>>,
    b: Vec<f64>,
    gl: Vec<f64>,
    gu: Vec<f64>,
    wl: Vec<f64>,
    wu: Vec<f64>,
}

impl Problem for Lq {
    fn num_variables(&self) -> usize {
        self.q.len()
    }
    fn num_constraints(&self) -> usize {
        self.a.len()
    }
    fn num_parameters(&self) -> usize {
        1
    }
    fn bounds(&self, wl: &mut [f64], wu: &mut [f64], gl: &mut [f64], gu: &mut [f64]) {
        wl.copy_from_slice(&self.wl);
        wu.copy_from_slice(&self.wu);
        gl.copy_from_slice(&self.gl);
        gu.copy_from_slice(&self.gu);
    }
    fn initial_point(&self, w: &mut [f64]) {
        w.fill(0.0);
    }
    fn objective(&self, w: &[f64], p: &[f64]) -> f64 {
        (0..w.len())
            .map(|i| self.q[i] * (w[i] - self.t[i] - self.e[i] * p[0]).powi(2))
            .sum()
    }
    fn gradient(&self, w: &[f64], p: &[f64], g: &mut [f64]) {
        for i in 0..w.len() {
            g[i] = 2.0 * self.q[i] * (w[i] - self.t[i] - self.e[i] * p[0]);
        }
    }
    fn constraints(&self, w: &[f64], p: &[f64], g: &mut [f64]) {
        for (r, row) in self.a.iter().enumerate() {
            g[r] = row.iter().zip(w).map(|(a, x)| a * x).sum::<f64>() + self.b[r] * p[0];
        }
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        (0..self.a.len())
            .flat_map(|r| (0..self.q.len()).map(move |c| (r, c)))
            .collect()
    }
    fn jacobian_values(&self, _w: &[f64], _p: &[f64], v: &mut [f64]) {
        let n = self.q.len();
        for (r, row) in self.a.iter().enumerate() {
            v[r * n..(r + 1) * n].copy_from_slice(row);
        }
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        (0..self.q.len()).map(|i| (i, i)).collect()
    }
    fn hessian_values(&self, _w: &[f64], _p: &[f64], s: f64, _l: &[f64], v: &mut [f64]) {
        for i in 0..self.q.len() {
            v[i] = 2.0 * s * self.q[i];
        }
    }
    fn objective_parameter_gradient(
        &self,
        w: &[f64],
        p: &[f64],
        out: &mut [f64],
    ) -> Result<(), bahn_nlp::NlpError> {
        out[0] = (0..w.len())
            .map(|i| -2.0 * self.q[i] * self.e[i] * (w[i] - self.t[i] - self.e[i] * p[0]))
            .sum();
        Ok(())
    }
    fn constraint_parameter_jacobian_structure(
        &self,
    ) -> Result<Vec<(usize, usize)>, bahn_nlp::NlpError> {
        Ok((0..self.a.len()).map(|r| (r, 0)).collect())
    }
    fn constraint_parameter_jacobian_values(
        &self,
        _w: &[f64],
        _p: &[f64],
        v: &mut [f64],
    ) -> Result<(), bahn_nlp::NlpError> {
        v.copy_from_slice(&self.b);
        Ok(())
    }
    fn lagrangian_mixed_hessian_structure(
        &self,
    ) -> Result<Vec<(usize, usize)>, bahn_nlp::NlpError> {
        Ok((0..self.q.len()).map(|i| (i, 0)).collect())
    }
    fn lagrangian_mixed_hessian_values(
        &self,
        _w: &[f64],
        _p: &[f64],
        s: f64,
        _l: &[f64],
        v: &mut [f64],
    ) -> Result<(), bahn_nlp::NlpError> {
        for i in 0..self.q.len() {
            v[i] = -2.0 * s * self.q[i] * self.e[i];
        }
        Ok(())
    }
}

const INF: f64 = f64::INFINITY;

/// `min 1000 (w0 − 1)² + (w1 − p)²` s.t. `w0 ≤ 0`, `w1 ≤ 0`: λ0 = 2000, λ1 = 2p.
fn big_and_small_multiplier() -> Lq {
    Lq {
        q: vec![1000.0, 1.0],
        t: vec![1.0, 0.0],
        e: vec![0.0, 1.0],
        a: vec![vec![1.0, 0.0], vec![0.0, 1.0]],
        b: vec![0.0, 0.0],
        gl: vec![-INF, -INF],
        gu: vec![0.0, 0.0],
        wl: vec![-INF, -INF],
        wu: vec![INF, INF],
    }
}

/// Just past the end of the admissible range the multiplier of `w1 ≤ 0` is −2e-6:
/// beyond the certificate's sign tolerance (1e-8) but within the relative drop
/// tolerance `multiplier_tol · (1 + ‖ν‖∞)` (2e-5). iterative+ must drop the row
/// (the exact solution has it inactive), not stop with ConvergedWrongActiveSet.
#[test]
fn iterative_plus_drops_a_wrong_sign_multiplier_below_the_relative_tolerance() {
    let lq = big_and_small_multiplier();
    let nom = exact(&lq, &[1.0]);
    let mut s = Sensitivity::new(&lq, &[1.0], &nom, SensitivitySettings::default()).unwrap();
    let mut a = s.new_approximation();
    let pp = [-1e-6];
    s.iterative_plus(&lq, &pp, &mut a).unwrap();
    assert!(a.is_success(), "{:?} λ {:?}", a.status, a.lambda);
    check_kkt(&lq, &pp, &a, 1e-7).unwrap();
    assert!(
        (a.w[1] + 1e-6).abs() < 1e-12 && a.lambda[1] == 0.0,
        "{:?}",
        a.w
    );
}

/// A buffer whose bound-multiplier or constraint-value vectors have the wrong
/// length (the fields are public) is a clear error, not an index panic.
#[test]
fn approximation_buffer_of_the_wrong_size_is_an_error() {
    let bp = problem();
    let p0 = [0.6, 0.3];
    let mut s =
        Sensitivity::new(&bp, &p0, &exact(&bp, &p0), SensitivitySettings::default()).unwrap();
    for k in 0..3 {
        let mut a = s.new_approximation();
        match k {
            0 => a.z_upper.pop(),
            1 => a.z_lower.pop(),
            _ => a.constraint_values.pop(),
        };
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            s.first_order(&bp, &p0, &mut a)
        }));
        match r {
            Ok(Err(bahn_nlp::sensitivity::SensitivityError::DimensionMismatch { .. })) => {}
            Ok(other) => panic!("buffer {k}: {other:?}"),
            Err(_) => panic!("buffer {k}: panicked"),
        }
    }
}

/// `min (w0 − p)²` s.t. `0 ≤ w0 ≤ 5e-7` (a narrow band, as a constraint row or as
/// variable bounds). At p = −1 the solution is the lower end, multiplier −2; the
/// upper end is within the activity tolerance too, so the state must follow the
/// multiplier's sign.
fn narrow_band(as_bound: bool) -> Lq {
    let (gl, gu, wl, wu) = if as_bound {
        (vec![], vec![], vec![0.0], vec![5e-7])
    } else {
        (vec![0.0], vec![5e-7], vec![-INF], vec![INF])
    };
    Lq {
        q: vec![1.0],
        t: vec![0.0],
        e: vec![1.0],
        a: if as_bound { vec![] } else { vec![vec![1.0]] },
        b: if as_bound { vec![] } else { vec![0.0] },
        gl,
        gu,
        wl,
        wu,
    }
}

#[test]
fn narrow_two_sided_row_takes_the_side_of_its_multiplier() {
    use bahn_nlp::sensitivity::RowState;
    for as_bound in [false, true] {
        let lq = narrow_band(as_bound);
        let nom = exact(&lq, &[-1.0]);
        let mut s = Sensitivity::new(&lq, &[-1.0], &nom, SensitivitySettings::default()).unwrap();
        assert_eq!(
            s.active_set().rows,
            vec![RowState::Lower],
            "bound {as_bound}"
        );
        let mut a = s.new_approximation();
        // zero perturbation: Algorithm 1 returns the nominal solution
        s.iterative(&lq, &[-1.0], &mut a).unwrap();
        assert!(a.is_success(), "bound {as_bound}: {:?}", a.status);
        check_kkt(&lq, &[-1.0], &a, 1e-7).unwrap();
        assert!(a.w[0].abs() < 2e-8, "{:?}", a.w);
        // and the directional method follows the lower end
        s.directional(&lq, &[-1.5], &mut a).unwrap();
        assert!(
            a.is_success(),
            "bound {as_bound}: {:?} w {:?}",
            a.status,
            a.w
        );
        assert!(a.w[0].abs() < 2e-8, "{:?}", a.w);
    }
}

/// `min (w0 − p)²` s.t. `w0 ≤ 0` at p = 0 with the exact (active-set solver's)
/// solution w0 = 0, λ = 0: weakly active, dλ/dp = 2. The active set is kept for
/// every p ≥ 0, so the range is [0, ∞): the zero multiplier limits only the
/// side on which it turns negative.
#[test]
fn admissible_range_of_an_exactly_zero_multiplier_is_one_sided() {
    use bahn_nlp::sensitivity::RangeLimit;
    for upper in [true, false] {
        // upper: min (w0 − p)², w0 ≤ 0 (λ = 2p); else min (w0 + p)², w0 ≥ 0 (λ = −2p)
        let sign = if upper { 1.0 } else { -1.0 };
        let lq = Lq {
            q: vec![1.0],
            t: vec![0.0],
            e: vec![sign],
            a: vec![vec![1.0]],
            b: vec![0.0],
            gl: vec![if upper { -INF } else { 0.0 }],
            gu: vec![if upper { 0.0 } else { INF }],
            wl: vec![-INF],
            wu: vec![INF],
        };
        let mut nom = exact(&lq, &[0.0]);
        nom.w[0] = 0.0;
        nom.lambda[0] = 0.0;
        let mut s = Sensitivity::new(&lq, &[0.0], &nom, SensitivitySettings::default()).unwrap();
        assert_eq!(s.active_set().weakly_active, vec![0]);
        assert!((s.dlambda_dp(0)[0] - 2.0 * sign).abs() < 1e-12);
        let r = s.admissible_ranges()[0];
        assert_eq!(r.lower, 0.0, "{r:?}");
        assert_eq!(
            r.lower_limit,
            RangeLimit::MultiplierZero { row: 0 },
            "{r:?}"
        );
        assert_eq!(r.upper, INF, "{r:?}");
        assert_eq!(r.upper_limit, RangeLimit::Unbounded, "{r:?}");
        // the exact solutions agree: active (λ = 2p > 0) above, inactive below
        let e = exact(&lq, &[0.5]);
        assert!((e.lambda[0] - sign).abs() < 1e-6);
        let e = exact(&lq, &[-0.5]);
        assert!(e.lambda[0].abs() < 1e-6 && (e.w[0] + 0.5 * sign).abs() < 1e-6);
    }
}
