//! The derivative checker on correct (num-dual) derivatives of the whole HS set and
//! the OCP, and on deliberately wrong ones, where it must name the bad entries.

#[path = "common/hs_set.rs"]
mod hs_set;
#[path = "common/ocp.rs"]
mod ocp;

use bahn_nlp::Problem;
use bahn_nlp::check::{CheckOptions, DerivativeKind, check_derivatives};

#[test]
fn num_dual_blocks_agree_with_finite_differences_on_the_hs_set() {
    for fx in hs_set::fixtures() {
        let n = fx.problem.num_variables();
        let mut w = vec![0.0; n];
        fx.problem.initial_point(&mut w);
        // move off the start point a little so that no derivative is trivially zero
        for (i, v) in w.iter_mut().enumerate() {
            *v += 0.01 * (i as f64 + 1.0);
        }
        let m = fx.problem.num_constraints();
        let opts = CheckOptions {
            lambda: Some((0..m).map(|i| 0.5 + i as f64).collect()),
            tol: 1e-5,
            ..Default::default()
        };
        let r = check_derivatives(&fx.problem, &w, &[], &opts).unwrap();
        assert!(
            r.passed(),
            "{}: {:?}",
            fx.name,
            &r.worst[..r.worst.len().min(3)]
        );
        assert!(r.compared >= n);
    }
}

#[test]
fn ocp_blocks_agree_with_finite_differences() {
    let p = ocp::pendulum(20);
    let mut w = vec![0.0; p.num_variables()];
    p.initial_point(&mut w);
    let r = check_derivatives(&p, &w, &[], &CheckOptions::default()).unwrap();
    assert!(r.passed(), "{:?}", r.worst);
}

/// min x0² + x1² s.t. g0 = x0 x1, g1 = x0 + x1; the Jacobian entry (0, 1) is wrong
/// and (1, 1) is missing from the structure.
struct Broken;
impl Problem for Broken {
    fn num_variables(&self) -> usize {
        2
    }
    fn num_constraints(&self) -> usize {
        2
    }
    fn bounds(&self, wl: &mut [f64], wu: &mut [f64], gl: &mut [f64], gu: &mut [f64]) {
        wl.fill(f64::NEG_INFINITY);
        wu.fill(f64::INFINITY);
        gl.fill(0.0);
        gu.fill(1.0);
    }
    fn initial_point(&self, w: &mut [f64]) {
        w.fill(0.5);
    }
    fn objective(&self, w: &[f64], _: &[f64]) -> f64 {
        w[0] * w[0] + w[1] * w[1]
    }
    fn gradient(&self, w: &[f64], _: &[f64], g: &mut [f64]) {
        g[0] = 2.0 * w[0];
        g[1] = 2.0 * w[1];
    }
    fn constraints(&self, w: &[f64], _: &[f64], g: &mut [f64]) {
        g[0] = w[0] * w[1];
        g[1] = w[0] + w[1];
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0), (0, 1), (1, 0)]
    }
    fn jacobian_values(&self, w: &[f64], _: &[f64], v: &mut [f64]) {
        v[0] = w[1];
        v[1] = 3.0 * w[0]; // wrong: should be w[0]
        v[2] = 1.0;
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0), (1, 1), (1, 0)]
    }
    fn hessian_values(&self, _: &[f64], _: &[f64], s: f64, l: &[f64], v: &mut [f64]) {
        v[0] = 2.0 * s;
        v[1] = 2.0 * s;
        v[2] = l[0];
    }
}

#[test]
fn wrong_and_missing_entries_are_reported_with_indices() {
    let r = check_derivatives(&Broken, &[2.0, 3.0], &[], &CheckOptions::default()).unwrap();
    assert_eq!(r.mismatches, 3, "{:?}", r.worst); // J(0,1), J(1,1) missing, and H(1,0) via J(0,1)
    let bad: Vec<_> = r
        .worst
        .iter()
        .filter(|e| e.error > 1e-4)
        .map(|e| (e.kind, e.row, e.col, e.in_structure))
        .collect();
    assert!(
        bad.contains(&(DerivativeKind::Jacobian, 0, 1, true)),
        "{bad:?}"
    );
    assert!(
        bad.contains(&(DerivativeKind::Jacobian, 1, 1, false)),
        "{bad:?}"
    );
    // the worst entry comes first
    assert!(r.worst.windows(2).all(|p| p[0].error >= p[1].error));
}

#[test]
fn checker_rejects_bad_dimensions() {
    assert!(check_derivatives(&Broken, &[1.0], &[], &CheckOptions::default()).is_err());
    let o = CheckOptions {
        lambda: Some(vec![1.0]),
        ..Default::default()
    };
    assert!(check_derivatives(&Broken, &[1.0, 1.0], &[], &o).is_err());
}
