//! The scalable sparse parametric OCP: sensitivities vs finite differences of
//! exact solves, and iterative+ across control-bound active-set changes vs fresh
//! exact solves.

#[path = "common/param_ocp.rs"]
mod param_ocp;

use bahn_nlp::sensitivity::{Sensitivity, SensitivitySettings};
use bahn_nlp::{Problem, Settings, SolveResult, Solver};
use param_ocp::{P_NOM, active_controls, pendulum};

fn exact(bp: &bahn_nlp::dual::BlockProblem, p: &[f64]) -> SolveResult {
    let settings = Settings {
        tol: 1e-10,
        ..Default::default()
    };
    let mut s = Solver::new(bp, settings).unwrap();
    s.set_parameters(p).unwrap();
    let r = s.solve(bp);
    assert!(r.status.is_success(), "{p:?}: {:?}", r.status);
    r
}

const T: f64 = 2.0;
const U_MAX: f64 = 1.0;

#[test]
fn ocp_sensitivities_match_finite_differences() {
    let n = 50;
    let bp = pendulum(n, T, U_MAX);
    let nom = exact(&bp, &P_NOM);
    let active = active_controls(&nom.w, n, U_MAX, 1e-6);
    assert!(
        active > 5,
        "the control bounds must matter: {active} active"
    );
    let s = Sensitivity::new(&bp, &P_NOM, &nom, SensitivitySettings::default()).unwrap();
    assert!(s.active_set().licq_and_sosc);
    let h = 1e-5;
    for j in 0..2 {
        let mut pp = P_NOM;
        let mut pm = P_NOM;
        pp[j] += h;
        pm[j] -= h;
        let (ep, em) = (exact(&bp, &pp), exact(&bp, &pm));
        let mut worst = 0.0_f64;
        for i in 0..bp.num_variables() {
            let fd = (ep.w[i] - em.w[i]) / (2.0 * h);
            worst = worst.max((s.dw_dp(j)[i] - fd).abs() / (1.0 + fd.abs()));
        }
        assert!(worst < 1e-4, "p{j}: worst relative dw/dp error {worst:e}");
        let mut worst_l = 0.0_f64;
        for i in 0..bp.num_constraints() {
            let fd = (ep.lambda[i] - em.lambda[i]) / (2.0 * h);
            worst_l = worst_l.max((s.dlambda_dp(j)[i] - fd).abs() / (1.0 + fd.abs()));
        }
        assert!(
            worst_l < 1e-4,
            "p{j}: worst relative dλ/dp error {worst_l:e}"
        );
    }
}

#[test]
fn ocp_iterative_plus_across_active_set_changes() {
    for (n, frozen_matrix, max_low_rank_rows) in [
        (50, true, 0),
        (200, true, 0),
        (50, false, 0),
        (50, true, 32),
    ] {
        let bp = pendulum(n, T, U_MAX);
        let nom = exact(&bp, &P_NOM);
        let settings = SensitivitySettings {
            frozen_matrix,
            max_low_rank_rows,
            ..Default::default()
        };
        let mut s = Sensitivity::new(&bp, &P_NOM, &nom, settings).unwrap();
        let mut a = s.new_approximation();
        for pp in [[1.05, 1.0], [1.0, 1.1], [1.1, 0.9], [0.9, 1.05]] {
            let e = exact(&bp, &pp);
            let changed =
                active_controls(&e.w, n, U_MAX, 1e-6) != active_controls(&nom.w, n, U_MAX, 1e-6);
            s.first_order(&bp, &pp, &mut a).unwrap();
            let fo_violation = a.max_violation;
            s.iterative_plus(&bp, &pp, &mut a).unwrap();
            println!(
                "N {n} p {pp:?}: first-order violation {fo_violation:.2e}, iterative+ {:?} in {} it, {} changes, {} factorizations, violation {:.1e}, Δf rel {:.1e}",
                a.status,
                a.iterations,
                a.active_set_changes,
                a.factorizations,
                a.max_violation,
                (bp.objective(&a.w, &pp) - e.objective).abs() / e.objective.abs()
            );
            assert!(a.is_success(), "N {n} {pp:?}: {a:?}");
            if changed {
                assert!(a.active_set_changes >= 1);
                assert!(fo_violation > 1e-6, "first-order should be inadmissible");
            }
            let f = bp.objective(&a.w, &pp);
            assert!(
                (f - e.objective).abs() <= 1e-6 * e.objective.abs(),
                "{f} vs {}",
                e.objective
            );
            let dw =
                a.w.iter()
                    .zip(&e.w)
                    .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
            // the interior-point reference is itself only ~1e-8 accurate in f (it
            // stays inside relaxed bounds); near-weakly-active controls the primal
            // point is less well determined than f, hence the looser w tolerance
            assert!(dw < 1e-4, "N {n} {pp:?}: |w − w_exact| = {dw:e}");
            assert!(a.stationarity < 1e-8, "{}", a.stationarity);
        }
    }
}

#[test]
fn ocp_qp_approximation_is_second_order_accurate() {
    // The pendulum's Lagrangian Hessian is indefinite (λ sin θ terms on a zero
    // θθ diagonal) but positive definite on the null space of the dynamics: the
    // QP model is convexified with ρ A_eᵀ A_e and solved. The dynamics are
    // nonlinear, so the model's solution is second-order accurate, not exact
    // (and in general slightly inadmissible).
    let n = 50;
    let bp = pendulum(n, T, U_MAX);
    let nom = exact(&bp, &P_NOM);
    let mut s = Sensitivity::new(&bp, &P_NOM, &nom, SensitivitySettings::default()).unwrap();
    let mut a = s.new_approximation();
    let mut errs = vec![];
    for t in [0.05, 0.025] {
        let pp = [P_NOM[0] + t, P_NOM[1] - 0.5 * t];
        let e = exact(&bp, &pp);
        s.qp(&bp, &pp, &mut a).unwrap();
        assert_eq!(
            a.status,
            bahn_nlp::sensitivity::ApproximationStatus::Estimate
        );
        let dw =
            a.w.iter()
                .zip(&e.w)
                .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
        println!(
            "t {t}: QP |w − w_exact| {dw:.2e}, violation {:.1e}, admissible {}, {} clarabel iterations",
            a.max_violation, a.admissible, a.iterations
        );
        errs.push(dw);
    }
    assert!(s.qp_min_eigenvalue().unwrap() >= -1e-8);
    let ratio = errs[0] / errs[1];
    assert!(errs[0] < 5e-3 && ratio > 2.5, "errors {errs:?}");
}

/// The pendulum OCP with `Jᵀv` provided (here from its own Jacobian) and its direct Jacobian
/// evaluations counted.
struct WithTransposeProduct<'a> {
    inner: &'a bahn_nlp::dual::BlockProblem,
    structure: Vec<(usize, usize)>,
    jacobian_calls: std::cell::Cell<usize>,
}

impl Problem for WithTransposeProduct<'_> {
    fn num_variables(&self) -> usize {
        self.inner.num_variables()
    }
    fn num_constraints(&self) -> usize {
        self.inner.num_constraints()
    }
    fn num_parameters(&self) -> usize {
        self.inner.num_parameters()
    }
    fn bounds(&self, wl: &mut [f64], wu: &mut [f64], gl: &mut [f64], gu: &mut [f64]) {
        self.inner.bounds(wl, wu, gl, gu)
    }
    fn initial_point(&self, w: &mut [f64]) {
        self.inner.initial_point(w)
    }
    fn objective(&self, w: &[f64], p: &[f64]) -> f64 {
        self.inner.objective(w, p)
    }
    fn gradient(&self, w: &[f64], p: &[f64], g: &mut [f64]) {
        self.inner.gradient(w, p, g)
    }
    fn constraints(&self, w: &[f64], p: &[f64], g: &mut [f64]) {
        self.inner.constraints(w, p, g)
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        self.inner.jacobian_structure()
    }
    fn jacobian_values(&self, w: &[f64], p: &[f64], v: &mut [f64]) {
        self.jacobian_calls.set(self.jacobian_calls.get() + 1);
        self.inner.jacobian_values(w, p, v)
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        self.inner.hessian_structure()
    }
    fn hessian_values(&self, w: &[f64], p: &[f64], s: f64, l: &[f64], v: &mut [f64]) {
        self.inner.hessian_values(w, p, s, l, v)
    }
    fn jacobian_transpose_product(&self, w: &[f64], p: &[f64], v: &[f64], out: &mut [f64]) -> bool {
        let mut vals = vec![0.0; self.structure.len()];
        self.inner.jacobian_values(w, p, &mut vals);
        out.fill(0.0);
        for (&(r, c), &x) in self.structure.iter().zip(&vals) {
            out[c] += x * v[r];
        }
        true
    }
    fn objective_parameter_gradient(
        &self,
        w: &[f64],
        p: &[f64],
        o: &mut [f64],
    ) -> Result<(), bahn_nlp::NlpError> {
        self.inner.objective_parameter_gradient(w, p, o)
    }
    fn constraint_parameter_jacobian_structure(
        &self,
    ) -> Result<Vec<(usize, usize)>, bahn_nlp::NlpError> {
        self.inner.constraint_parameter_jacobian_structure()
    }
    fn constraint_parameter_jacobian_values(
        &self,
        w: &[f64],
        p: &[f64],
        v: &mut [f64],
    ) -> Result<(), bahn_nlp::NlpError> {
        self.inner.constraint_parameter_jacobian_values(w, p, v)
    }
    fn lagrangian_mixed_hessian_structure(
        &self,
    ) -> Result<Vec<(usize, usize)>, bahn_nlp::NlpError> {
        self.inner.lagrangian_mixed_hessian_structure()
    }
    fn lagrangian_mixed_hessian_values(
        &self,
        w: &[f64],
        p: &[f64],
        s: f64,
        l: &[f64],
        v: &mut [f64],
    ) -> Result<(), bahn_nlp::NlpError> {
        self.inner.lagrangian_mixed_hessian_values(w, p, s, l, v)
    }
}

/// With `Jᵀv` provided, iterative+ evaluates the Jacobian only for the steps that build a
/// matrix, and returns the same approximation.
#[test]
fn iterative_plus_uses_the_transpose_product_where_it_can() {
    let bp = pendulum(50, T, U_MAX);
    let nom = exact(&bp, &P_NOM);
    let wrapped = WithTransposeProduct {
        inner: &bp,
        structure: bp.jacobian_structure(),
        jacobian_calls: std::cell::Cell::new(0),
    };
    let mut plain = Sensitivity::new(&bp, &P_NOM, &nom, SensitivitySettings::default()).unwrap();
    let mut with =
        Sensitivity::new(&wrapped, &P_NOM, &nom, SensitivitySettings::default()).unwrap();
    let (mut a, mut b) = (plain.new_approximation(), with.new_approximation());
    for pp in [[1.05, 1.0], [1.0, 1.1], [0.9, 1.05]] {
        plain.iterative_plus(&bp, &pp, &mut a).unwrap();
        wrapped.jacobian_calls.set(0);
        with.iterative_plus(&wrapped, &pp, &mut b).unwrap();
        assert!(
            a.is_success() && b.is_success(),
            "{pp:?}: {:?} / {:?}",
            a.status,
            b.status
        );
        assert_eq!(a.iterations, b.iterations, "{pp:?}");
        assert_eq!(a.active_set_changes, b.active_set_changes, "{pp:?}");
        let dw =
            a.w.iter()
                .zip(&b.w)
                .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
        assert!(dw <= 1e-12, "{pp:?}: |Δw| = {dw:e}");
        // one Jacobian per step that changed the active set (or set up a matrix), not one
        // per iterate
        let calls = wrapped.jacobian_calls.get();
        assert!(
            calls <= a.active_set_changes + 1 && calls < a.iterations + 1,
            "{pp:?}: {calls} Jacobian evaluations for {} iterations, {} changes",
            a.iterations,
            a.active_set_changes
        );
    }
}

/// A call that stops at the active-set limit before its residual is computed still reports
/// the stationarity of the point it returns (the certificate re-evaluates the Jacobian).
#[test]
fn active_set_limit_reports_the_residual_of_the_returned_point() {
    let bp = pendulum(50, T, U_MAX);
    let nom = exact(&bp, &P_NOM);
    // (the limit of the Newton-type steps from the first-order estimate; a second attempt
    // from the directional homotopy, `IterativeStart::Auto`, re-plans this case)
    let settings = SensitivitySettings {
        max_active_set_changes: 1,
        iterative_start: bahn_nlp::sensitivity::IterativeStart::FirstOrder,
        ..Default::default()
    };
    let mut s = Sensitivity::new(&bp, &P_NOM, &nom, settings).unwrap();
    let mut a = s.new_approximation();
    let pp = [1.05, 1.0];
    s.iterative_plus(&bp, &pp, &mut a).unwrap();
    assert_eq!(
        a.status,
        bahn_nlp::sensitivity::ApproximationStatus::ActiveSetLimit
    );
    assert!(!a.is_success());
    // ∇f + Jᵀλ − z_l + z_u at the returned point, from the problem's functions
    let (n, structure) = (bp.num_variables(), bp.jacobian_structure());
    let mut g = vec![0.0; n];
    bp.gradient(&a.w, &pp, &mut g);
    let mut vals = vec![0.0; structure.len()];
    bp.jacobian_values(&a.w, &pp, &mut vals);
    for (&(r, c), &x) in structure.iter().zip(&vals) {
        g[c] += x * a.lambda[r];
    }
    let reference = g
        .iter()
        .enumerate()
        .map(|(j, v)| (v - a.z_lower[j] + a.z_upper[j]).abs())
        .fold(0.0_f64, f64::max);
    assert!(
        (a.stationarity - reference).abs() <= 1e-12 * (1.0 + reference),
        "{} vs {reference}",
        a.stationarity
    );
}

/// `Approximation::to_solve_result`: an iterative+ re-plan of the pendulum (control bounds
/// enter and leave the active set) continues as a solve. Its residuals are those of the
/// point (checked against the problem's own functions), and a solve warm-started from it
/// at the perturbed parameters ends within a few iterations at the same point, where one
/// from the nominal solution needs the full warm solve; the estimate of the first-order
/// method is no KKT point and gives none.
#[test]
fn a_converged_replan_continues_as_a_solve() {
    let n = 50;
    let bp = pendulum(n, T, U_MAX);
    let nom = exact(&bp, &P_NOM);
    let mut s = Sensitivity::new(&bp, &P_NOM, &nom, SensitivitySettings::default()).unwrap();
    let p = [1.05, 1.0];
    let mut a = s.new_approximation();
    s.iterative_plus(&bp, &p, &mut a).unwrap();
    assert!(a.is_success() && a.active_set_changes > 0, "{:?}", a.status);
    let r = a.to_solve_result(&bp, &p).expect("a certified KKT point");
    assert_eq!(r.status, bahn_nlp::SolveStatus::Solved);
    assert_eq!(r.objective, bp.objective(&a.w, &p));
    // residuals from the problem's functions at r.w
    let (nv, m) = (bp.num_variables(), bp.num_constraints());
    let (mut wl, mut wu, mut gl, mut gu) =
        (vec![0.0; nv], vec![0.0; nv], vec![0.0; m], vec![0.0; m]);
    bp.bounds(&mut wl, &mut wu, &mut gl, &mut gu);
    let mut g = vec![0.0; m];
    bp.constraints(&r.w, &p, &mut g);
    let mut viol = 0.0_f64;
    for i in 0..m {
        viol = viol.max(gl[i] - g[i]).max(g[i] - gu[i]);
    }
    for j in 0..nv {
        viol = viol.max(wl[j] - r.w[j]).max(r.w[j] - wu[j]);
    }
    assert!(
        r.residuals.primal_infeasibility >= viol - 1e-15 && viol <= 1e-8,
        "{viol:e}"
    );
    assert!(r.residuals.dual_infeasibility <= 1e-8);
    assert!(
        r.residuals.complementarity <= 1e-8,
        "{:e}",
        r.residuals.complementarity
    );
    // a warm start from it vs from the nominal solution, at p
    let warm_mu = Some(1e-9);
    let mut solver = Solver::new(&bp, Settings::default()).unwrap();
    solver.set_parameters(&p).unwrap();
    let from_replan = solver
        .solve_warm(&bp, &bahn_nlp::WarmStart::from_result(&r, warm_mu))
        .unwrap();
    let from_nominal = solver
        .solve_warm(&bp, &bahn_nlp::WarmStart::from_result(&nom, warm_mu))
        .unwrap();
    assert!(from_replan.status.is_success() && from_nominal.status.is_success());
    let dw = from_replan
        .w
        .iter()
        .zip(&a.w)
        .fold(0.0_f64, |d, (x, y)| d.max((x - y).abs()));
    // the interior-point solve at its default tolerance 1e-8 is within about 1e-5 of the
    // exact re-plan in w (measured 2.2e-6; the benchmark's warm solve 9e-6 of a tight solve)
    assert!(dw < 2e-5, "{dw:e}");
    // measured: 2 iterations from the re-plan, 11 from the nominal solution
    assert!(
        from_replan.iterations <= 3 && from_replan.iterations < from_nominal.iterations,
        "{} vs {}",
        from_replan.iterations,
        from_nominal.iterations
    );
    s.first_order(&bp, &p, &mut a).unwrap();
    assert!(a.to_solve_result(&bp, &p).is_none());
}
