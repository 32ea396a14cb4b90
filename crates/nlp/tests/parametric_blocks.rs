//! Parametric derivatives ∂f/∂p, ∂g/∂p, ∂²L/∂w∂p from num-dual blocks, checked
//! against finite differences in p, and the thesis example written with them.

use bahn_nlp::dual::num_dual::DualNum;
use bahn_nlp::dual::{BlockProblem, DenseBlock, ParametricBlock};
use bahn_nlp::{Problem, Settings, SolveStatus, Solver};

struct Obj; // (x0 − p0)² x1 + sin(p1 x0)
impl ParametricBlock<2, 2> for Obj {
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, x: &[T; 2], p: &[T; 2], o: &mut [T]) {
        o[0] = (x[0] - p[0]) * (x[0] - p[0]) * x[1] + (p[1] * x[0]).sin();
    }
}
struct Con; // g0 = x0 x1 p1 − p0, g1 = exp(p0 x1)
impl ParametricBlock<2, 2> for Con {
    fn num_outputs(&self) -> usize {
        2
    }
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, x: &[T; 2], p: &[T; 2], o: &mut [T]) {
        o[0] = x[0] * x[1] * p[1] - p[0];
        o[1] = (p[0] * x[1]).exp();
    }
}

fn problem() -> BlockProblem {
    let mut bp = BlockProblem::new(2, 2);
    bp.add_parametric_objective::<_, 2, 2, 4>(Obj, [0, 1], [0, 1])
        .unwrap();
    bp.add_parametric_constraint::<_, 2, 2, 4>(Con, [0, 1], [0, 1], &[0.0, 0.0], &[1.0, 5.0])
        .unwrap();
    bp
}

#[test]
fn parametric_derivatives_match_finite_differences() {
    let bp = problem();
    let w = [0.7, 1.3];
    let p = [0.4, -0.9];
    let lam = [0.8, -1.7];
    let h = 1e-6;
    // ∂f/∂p
    let mut dfdp = [0.0; 2];
    bp.objective_parameter_gradient(&w, &p, &mut dfdp).unwrap();
    // ∂g/∂p (sparse, dense here)
    let js = bp.constraint_parameter_jacobian_structure().unwrap();
    let mut jv = vec![0.0; js.len()];
    bp.constraint_parameter_jacobian_values(&w, &p, &mut jv)
        .unwrap();
    let mut dgdp = [[0.0; 2]; 2];
    for (k, &(r, c)) in js.iter().enumerate() {
        dgdp[r][c] += jv[k];
    }
    // ∂²L/∂w∂p
    let hs = bp.lagrangian_mixed_hessian_structure().unwrap();
    let mut hv = vec![0.0; hs.len()];
    bp.lagrangian_mixed_hessian_values(&w, &p, 1.0, &lam, &mut hv)
        .unwrap();
    let mut lwp = [[0.0; 2]; 2];
    for (k, &(r, c)) in hs.iter().enumerate() {
        lwp[r][c] += hv[k];
    }
    // finite differences in p
    let js_w = bp.jacobian_structure();
    let grad_l = |pp: &[f64]| {
        let mut g = [0.0; 2];
        bp.gradient(&w, pp, &mut g);
        let mut jw = vec![0.0; js_w.len()];
        bp.jacobian_values(&w, pp, &mut jw);
        for (k, &(r, c)) in js_w.iter().enumerate() {
            g[c] += lam[r] * jw[k];
        }
        g
    };
    for k in 0..2 {
        let mut pp = p;
        pp[k] += h;
        let fp = bp.objective(&w, &pp);
        let mut gp = [0.0; 2];
        bp.constraints(&w, &pp, &mut gp);
        let lp = grad_l(&pp);
        pp[k] -= 2.0 * h;
        let fm = bp.objective(&w, &pp);
        let mut gm = [0.0; 2];
        bp.constraints(&w, &pp, &mut gm);
        let lm = grad_l(&pp);
        assert!((dfdp[k] - (fp - fm) / (2.0 * h)).abs() < 1e-7, "df/dp{k}");
        for r in 0..2 {
            assert!(
                (dgdp[r][k] - (gp[r] - gm[r]) / (2.0 * h)).abs() < 1e-7,
                "dg{r}/dp{k}"
            );
            assert!(
                (lwp[r][k] - (lp[r] - lm[r]) / (2.0 * h)).abs() < 1e-6,
                "d2L/dw{r}dp{k}"
            );
        }
    }
}

struct ThesisObjective;
impl DenseBlock<2> for ThesisObjective {
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, w: &[T; 2], _: &[f64], o: &mut [T]) {
        o[0] = (w[0] + 1.0) * (w[0] + 1.0) + (w[1] - 2.0) * (w[1] - 2.0);
    }
}
struct ThesisConstraints;
impl ParametricBlock<2, 1> for ThesisConstraints {
    fn num_outputs(&self) -> usize {
        2
    }
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, w: &[T; 2], p: &[T; 1], o: &mut [T]) {
        o[0] = p[0] - w[0];
        o[1] = w[0] * 2.0 + w[1] - 6.0;
    }
}

#[test]
fn thesis_example_as_parametric_blocks() {
    let mut bp = BlockProblem::new(2, 1);
    bp.add_objective(ThesisObjective, [0, 1]).unwrap();
    bp.add_parametric_constraint::<_, 2, 1, 3>(
        ThesisConstraints,
        [0, 1],
        [0],
        &[f64::NEG_INFINITY; 2],
        &[0.0; 2],
    )
    .unwrap();
    let mut s = Solver::new(&bp, Settings::default()).unwrap();
    for (p, w, l) in [
        (1.0, [1.0, 2.0], [4.0, 0.0]),
        (2.5, [2.5, 1.0], [11.0, 2.0]),
    ] {
        s.set_parameters(&[p]).unwrap();
        let r = s.solve(&bp);
        assert_eq!(r.status, SolveStatus::Solved);
        for i in 0..2 {
            assert!(
                (r.w[i] - w[i]).abs() < 1e-7 && (r.lambda[i] - l[i]).abs() < 1e-6,
                "p = {p}: {r:?}"
            );
        }
        // ∂g/∂p = (1, 0), ∂f/∂p = 0, ∂²L/∂w∂p = 0
        let mut v = vec![0.0; 2];
        bp.constraint_parameter_jacobian_values(&r.w, &[p], &mut v)
            .unwrap();
        assert_eq!(
            bp.constraint_parameter_jacobian_structure().unwrap(),
            vec![(0, 0), (1, 0)]
        );
        assert_eq!(v, vec![1.0, 0.0]);
        let mut g = [1.0];
        bp.objective_parameter_gradient(&r.w, &[p], &mut g).unwrap();
        assert_eq!(g[0], 0.0);
    }
}

#[test]
fn parameter_index_out_of_range_is_an_error() {
    let mut bp = BlockProblem::new(2, 1);
    assert!(
        bp.add_parametric_constraint::<_, 2, 1, 3>(
            ThesisConstraints,
            [0, 1],
            [1],
            &[0.0; 2],
            &[1.0; 2]
        )
        .is_err()
    );
    assert!(
        bp.add_parametric_constraint::<_, 2, 1, 2>(
            ThesisConstraints,
            [0, 1],
            [0],
            &[0.0; 2],
            &[1.0; 2]
        )
        .is_err()
    );
}
