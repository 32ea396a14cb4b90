//! Shared checks of parametric sensitivities against finite differences of tight exact
//! solves (the independent check of (2.1.9)–(2.1.12)).

use bahn_nlp::sensitivity::Sensitivity;
use bahn_nlp::{Problem, Settings, SolveResult, Solver};

/// A tight exact solve (`tol`) of `problem` at `p`; panics unless it succeeds.
pub fn exact_at<P: Problem>(problem: &P, p: &[f64], tol: f64) -> SolveResult {
    let settings = Settings {
        tol,
        ..Default::default()
    };
    let mut s = Solver::new(problem, settings).unwrap();
    s.set_parameters(p).unwrap();
    let r = s.solve(problem);
    assert!(r.status.is_success(), "{p:?}: {:?}", r.status);
    r
}

/// Asserts that `s`'s dw/dp and dλ/dp (constraint rows) match central differences (step `h`)
/// of `exact` solves at `p0 ± h e_j`, for every parameter, to `rel · (1 + |fd|)`.
pub fn assert_sensitivities_match_central_differences(
    s: &Sensitivity,
    exact: impl Fn(&[f64]) -> SolveResult,
    p0: &[f64],
    h: f64,
    rel: f64,
) {
    for j in 0..p0.len() {
        let (mut pp, mut pm) = (p0.to_vec(), p0.to_vec());
        pp[j] += h;
        pm[j] -= h;
        let (ep, em) = (exact(&pp), exact(&pm));
        for i in 0..ep.w.len() {
            let fd = (ep.w[i] - em.w[i]) / (2.0 * h);
            let d = s.dw_dp(j)[i];
            assert!(
                (d - fd).abs() < rel * (1.0 + fd.abs()),
                "dw{i}/dp{j}: {d} vs fd {fd}"
            );
        }
        for i in 0..ep.lambda.len() {
            let fd = (ep.lambda[i] - em.lambda[i]) / (2.0 * h);
            let d = s.dlambda_dp(j)[i];
            assert!(
                (d - fd).abs() < rel * (1.0 + fd.abs()),
                "dλ{i}/dp{j}: {d} vs fd {fd}"
            );
        }
    }
}
