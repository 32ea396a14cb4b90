//! Perturbations across vertices (as many independent active rows as variables, the
//! structure of minimum-time plans): the directional homotopy enters a row the active ones
//! span by a dual exchange, leaves a vertex along an edge without curvature by a primal
//! pivot, and iterative+ starts from the end of that path (`IterativeStart`). Every result
//! is checked against the closed-form solution or a fresh exact solve.

use bahn_nlp::sensitivity::{
    ApproximationStatus, IterativeStart, Method, Sensitivity, SensitivitySettings,
};
use bahn_nlp::{NlpError, Problem, Settings, SolveResult, Solver};

#[path = "common/row_problem.rs"]
mod row_problem;

/// A parametric linear program: minimize `−x − p y` subject to `x + y ≤ 2`, `x ≤ 1.5`,
/// `y ≤ 1.5`. For `p < 1` the solution is the vertex (1.5, 0.5) with multipliers
/// (p, 1 − p, 0); for `p > 1` the vertex (0.5, 1.5) with (1, 0, p − 1). At p = 1 the
/// multiplier of `x ≤ 1.5` reaches zero and the edge `x + y = 2` it opens has no
/// curvature: the solution jumps along it to the other vertex.
struct Lp;

impl Problem for Lp {
    fn num_variables(&self) -> usize {
        2
    }
    fn num_constraints(&self) -> usize {
        3
    }
    fn num_parameters(&self) -> usize {
        1
    }
    fn bounds(&self, wl: &mut [f64], wu: &mut [f64], gl: &mut [f64], gu: &mut [f64]) {
        wl.fill(f64::NEG_INFINITY);
        wu.fill(f64::INFINITY);
        gl.fill(f64::NEG_INFINITY);
        gu.copy_from_slice(&[2.0, 1.5, 1.5]);
    }
    fn initial_point(&self, w: &mut [f64]) {
        w.fill(0.0);
    }
    fn objective(&self, w: &[f64], p: &[f64]) -> f64 {
        -w[0] - p[0] * w[1]
    }
    fn gradient(&self, _w: &[f64], p: &[f64], g: &mut [f64]) {
        g[0] = -1.0;
        g[1] = -p[0];
    }
    fn constraints(&self, w: &[f64], _p: &[f64], g: &mut [f64]) {
        g[0] = w[0] + w[1];
        g[1] = w[0];
        g[2] = w[1];
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0), (0, 1), (1, 0), (2, 1)]
    }
    fn jacobian_values(&self, _w: &[f64], _p: &[f64], v: &mut [f64]) {
        v.fill(1.0);
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        vec![]
    }
    fn hessian_values(&self, _: &[f64], _: &[f64], _: f64, _: &[f64], _: &mut [f64]) {}
    fn objective_parameter_gradient(
        &self,
        w: &[f64],
        _p: &[f64],
        out: &mut [f64],
    ) -> Result<(), NlpError> {
        out[0] = -w[1];
        Ok(())
    }
    fn constraint_parameter_jacobian_structure(&self) -> Result<Vec<(usize, usize)>, NlpError> {
        Ok(vec![])
    }
    fn constraint_parameter_jacobian_values(
        &self,
        _: &[f64],
        _: &[f64],
        _: &mut [f64],
    ) -> Result<(), NlpError> {
        Ok(())
    }
    fn lagrangian_mixed_hessian_structure(&self) -> Result<Vec<(usize, usize)>, NlpError> {
        // ∂²f/∂y∂p = −1
        Ok(vec![(1, 0)])
    }
    fn lagrangian_mixed_hessian_values(
        &self,
        _: &[f64],
        _: &[f64],
        sigma: f64,
        _: &[f64],
        values: &mut [f64],
    ) -> Result<(), NlpError> {
        values[0] = -sigma;
        Ok(())
    }
}

#[path = "common/fd_sensitivity.rs"]
#[allow(dead_code)]
mod fd_sensitivity;

fn exact<P: Problem>(pr: &P, p: f64) -> SolveResult {
    fd_sensitivity::exact_at(pr, &[p], 1e-11)
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()))
}

fn no_border() -> SensitivitySettings {
    SensitivitySettings {
        max_low_rank_rows: 0,
        ..SensitivitySettings::default()
    }
}

/// The closed-form solution of [`Lp`] at p (away from p = 1).
fn lp_solution(p: f64) -> ([f64; 2], [f64; 3]) {
    if p < 1.0 {
        ([1.5, 0.5], [p, 1.0 - p, 0.0])
    } else {
        ([0.5, 1.5], [1.0, 0.0, p - 1.0])
    }
}

#[test]
fn the_lp_nominal_solution_is_a_vertex() {
    let nom = exact(&Lp, 0.5);
    let (w, l) = lp_solution(0.5);
    assert!(max_diff(&nom.w, &w) < 1e-7 && max_diff(&nom.lambda, &l) < 1e-7);
    let s = Sensitivity::new(&Lp, &[0.5], &nom, SensitivitySettings::default()).unwrap();
    let report = s.active_set();
    assert!(report.licq_and_sosc);
    assert_eq!(report.rows.iter().filter(|r| r.is_active()).count(), 2);
}

/// The directional homotopy from p = 0.5 to 1.5 and 3: the multiplier of `x ≤ 1.5` reaches
/// zero at p = 1, where the matrix without that row is singular (no curvature along the
/// edge). The path moves along the edge to the vertex (0.5, 1.5) and goes on there; the
/// linear program's path is exact. With the border the exchange of the two rows is one
/// 2 × 2 pivot of its Schur complement (neither row can go first): no factorization at all.
/// Before, the path got there only through the primal shift that hides the zero pivot of
/// the edge (a direction of the size of 1/δ, cut short by the ratio test), with two
/// factorizations.
#[test]
fn the_directional_homotopy_crosses_a_vertex_by_a_primal_pivot() {
    for (settings, border) in [(SensitivitySettings::default(), true), (no_border(), false)] {
        let nom = exact(&Lp, 0.5);
        let mut s = Sensitivity::new(&Lp, &[0.5], &nom, settings).unwrap();
        let mut a = s.new_approximation();
        for p in [1.5, 3.0] {
            s.directional(&Lp, &[p], &mut a).unwrap();
            let (w, l) = lp_solution(p);
            let case = format!("p {p}, border {border}");
            assert_eq!(a.status, ApproximationStatus::Estimate, "{case}");
            assert!(a.is_success(), "{case}");
            assert!(max_diff(&a.w, &w) < 1e-7, "{case}: {:?}", a.w);
            assert!(max_diff(&a.lambda, &l) < 1e-7, "{case}: {:?}", a.lambda);
            assert!(a.active_set_changes >= 2, "{case}");
            if border {
                assert_eq!(a.factorizations, 0, "{case}");
            } else {
                assert!(a.factorizations >= 1, "{case}");
            }
        }
    }
}

/// iterative+ on the linear program: from the end of the path (`Auto` at a vertex, and
/// `Directional`) it converges at once; from the first-order estimate (multiplier of
/// `x ≤ 1.5` negative: 1 − p) the drop opens the edge without curvature, the Newton-type
/// matrix is singular, and the row that blocks along the edge enters instead (a primal
/// pivot of the active-set update). Before, `SingularKkt` from the first-order estimate.
#[test]
fn iterative_plus_crosses_a_vertex_from_the_path_and_from_the_first_order_estimate() {
    for start in [
        IterativeStart::Auto,
        IterativeStart::Directional,
        IterativeStart::FirstOrder,
    ] {
        for base in [SensitivitySettings::default(), no_border()] {
            let settings = SensitivitySettings {
                iterative_start: start,
                ..base
            };
            let nom = exact(&Lp, 0.5);
            let mut s = Sensitivity::new(&Lp, &[0.5], &nom, settings).unwrap();
            let mut a = s.new_approximation();
            for p in [1.5, 3.0] {
                s.iterative_plus(&Lp, &[p], &mut a).unwrap();
                let (w, l) = lp_solution(p);
                let case = format!("{start:?}, border {}, p {p}", base.max_low_rank_rows);
                assert_eq!(a.status, ApproximationStatus::Converged, "{case}");
                assert!(
                    a.is_success() && a.method == Method::IterativePlus,
                    "{case}"
                );
                assert!(max_diff(&a.w, &w) < 1e-7, "{case}: {:?}", a.w);
                assert!(max_diff(&a.lambda, &l) < 1e-7, "{case}: {:?}", a.lambda);
                assert_eq!(
                    a.homotopy_pieces > 0,
                    start != IterativeStart::FirstOrder,
                    "{case}"
                );
            }
        }
    }
}

/// The vertex `x ≤ 1`, `y ≤ 1` of the row problem with `x + y + ½q‖w − (1, 1)‖² ≤ p`
/// inactive at p = 2.5 and binding below p = 2, spanned there by the two active rows: the
/// homotopy enters it by the dual exchange (the row whose multiplier the ratio test zeroes
/// first leaves). With linear rows (q = 0) the path of the quadratic objective is exact;
/// with curvature it is an estimate that iterative+ corrects. Before, the path ended at
/// p = 2 with `SingularKkt`.
#[test]
fn the_directional_homotopy_enters_a_spanned_row_by_an_exchange() {
    for t in [vec![3.0, 2.0], vec![2.0, 3.0]] {
        for q in [0.0, 0.5] {
            for settings in [SensitivitySettings::default(), no_border()] {
                let pr = row_problem::vertex(t.clone(), q);
                let nom = exact(&pr, 2.5);
                let mut s = Sensitivity::new(&pr, &[2.5], &nom, settings).unwrap();
                let mut a = s.new_approximation();
                for p in [1.9, 1.5] {
                    let e = exact(&pr, p);
                    let case = format!(
                        "t {t:?}, q {q}, border {}, p {p}",
                        settings.max_low_rank_rows
                    );
                    s.directional(&pr, &[p], &mut a).unwrap();
                    assert_eq!(a.status, ApproximationStatus::Estimate, "{case}");
                    assert!(a.active_set_changes >= 2, "{case}");
                    if q == 0.0 {
                        assert!(max_diff(&a.w, &e.w) < 1e-7, "{case}: {:?}", a.w);
                        assert!(max_diff(&a.lambda, &e.lambda) < 1e-7, "{case}");
                    }
                    s.iterative_plus(&pr, &[p], &mut a).unwrap();
                    assert_eq!(a.status, ApproximationStatus::Converged, "{case}");
                    assert!(a.homotopy_pieces > 0, "{case}");
                    assert!(max_diff(&a.w, &e.w) < 1e-7, "{case}: {:?}", a.w);
                    assert!(max_diff(&a.lambda, &e.lambda) < 1e-6, "{case}");
                    // the other methods report no path (a stale count before; review)
                    s.first_order(&pr, &[p], &mut a).unwrap();
                    assert_eq!(a.homotopy_pieces, 0, "{case}");
                    s.directional(&pr, &[p], &mut a).unwrap();
                    let mut solver = Solver::new(&pr, Settings::default()).unwrap();
                    s.exact_warm(&pr, &[p], &mut solver, &mut a).unwrap();
                    assert_eq!(a.homotopy_pieces, 0, "{case}");
                }
            }
        }
    }
}
