//! Review tests of the block-sparse problem, the derivative checker and the KKT solve:
//! derivatives against central differences, bad input as errors.

use bahn_nlp::Problem;
use bahn_nlp::check::{CheckOptions, check_derivatives};
use bahn_nlp::dual::num_dual::DualNum;
use bahn_nlp::dual::{BlockProblem, DenseBlock, ParametricBlock};
use bahn_nlp::kkt::{KktBackend, KktSystem};
use bahn_nlp::{NlpError, Settings, Solver};

struct Product;
impl DenseBlock<2> for Product {
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, x: &[T; 2], _: &[f64], o: &mut [T]) {
        o[0] = x[0] * x[1];
    }
}
struct Cubic;
impl DenseBlock<3> for Cubic {
    fn num_outputs(&self) -> usize {
        2
    }
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, x: &[T; 3], _: &[f64], o: &mut [T]) {
        o[0] = x[0] * x[0] * x[1] + x[2];
        o[1] = x[0] * x[1] * x[2];
    }
}
struct ParamProduct;
impl ParametricBlock<2, 1> for ParamProduct {
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, x: &[T; 2], p: &[T; 1], o: &mut [T]) {
        o[0] = x[0] * x[1] * p[0] + x[0] * p[0] * p[0];
    }
}

/// Blocks that read one variable through two inputs: `x0 x1` on `[0, 0]` is `w0²`
/// (∂² = 2), `Cubic` on `[1, 1, 0]` is `(w1³ + w0, w1² w0)`, the parametric product on
/// `[2, 2]` is `w2² p + w2 p²`.
fn repeated_variables() -> BlockProblem {
    let mut bp = BlockProblem::new(3, 1);
    bp.add_objective(Product, [0, 0]).unwrap();
    bp.add_constraint(Cubic, [1, 1, 0], &[-10.0, -10.0], &[10.0, 10.0])
        .unwrap();
    bp.add_parametric_objective::<_, 2, 1, 3>(ParamProduct, [2, 2], [0])
        .unwrap();
    bp.add_parametric_constraint::<_, 2, 1, 3>(ParamProduct, [1, 1], [0], &[-5.0], &[5.0])
        .unwrap();
    bp
}

/// The packed block Hessian has the pair (1, 0) once; for repeated variables it lands on
/// the diagonal, which needs it twice (`h₁₀ + h₀₁`). Old code: the Hessian of `w0²` from
/// `x0 x1` on `[0, 0]` was 1 instead of 2 (and likewise for the constraint blocks), which
/// the central-difference checker reports.
#[test]
fn a_block_reading_one_variable_twice_has_the_composed_hessian() {
    let bp = repeated_variables();
    let w = [0.7, -1.3, 0.4];
    let p = [1.5];
    let opts = CheckOptions {
        lambda: Some(vec![0.8, -0.6, 1.1]),
        sigma: 1.3,
        ..Default::default()
    };
    let r = check_derivatives(&bp, &w, &p, &opts).unwrap();
    assert!(r.passed(), "{:?}", r.worst);
    // the values, by hand: σ·2 for w0² (the objective), from Cubic λ0·(6 w1) + λ1·(2 w0)
    // on (1, 1) and λ1·(2 w1) on (1, 0), the parametric objective σ·2p on (2, 2) and
    // the parametric constraint λ2·2p on (1, 1)
    let hs = bp.hessian_structure();
    let mut hv = vec![0.0; hs.len()];
    bp.hessian_values(&w, &p, 1.3, &[0.8, -0.6, 1.1], &mut hv);
    let mut h = [[0.0; 3]; 3];
    for (&(r, c), v) in hs.iter().zip(&hv) {
        h[r.max(c)][r.min(c)] += v;
    }
    let expect_11 = 0.8 * 6.0 * w[1] - 0.6 * 2.0 * w[0] + 1.1 * 2.0 * p[0];
    assert!((h[0][0] - 2.6).abs() < 1e-12, "{h:?}");
    assert!((h[1][1] - expect_11).abs() < 1e-12, "{h:?}");
    assert!((h[1][0] + 0.6 * 2.0 * w[1]).abs() < 1e-12, "{h:?}");
    assert!((h[2][2] - 1.3 * 2.0 * p[0]).abs() < 1e-12, "{h:?}");
    // the solver finds the minimum of w0² (+ w2² p + w2 p²) on the feasible set
    let mut solver = Solver::new(&bp, Settings::default()).unwrap();
    solver.set_parameters(&p).unwrap();
    let r = solver.solve(&bp);
    assert!(r.status.is_success(), "{:?}", r.status);
    assert!(
        r.w[0].abs() < 1e-6 && (r.w[2] + 0.5 * p[0]).abs() < 1e-6,
        "{:?}",
        r.w
    );
}

/// The parametric derivatives of repeated variables against central differences in p
/// (∂f/∂p, ∂g/∂p) and in w of ∂f/∂p (∂²L/∂w∂p).
#[test]
fn parametric_derivatives_of_repeated_variables_match_central_differences() {
    let bp = repeated_variables();
    let w = [0.7, -1.3, 0.4];
    let (p, h) = (1.5, 1e-6);
    let lam = [0.8, -0.6, 1.1];
    let mut gp = [0.0];
    bp.objective_parameter_gradient(&w, &[p], &mut gp).unwrap();
    let fd = (bp.objective(&w, &[p + h]) - bp.objective(&w, &[p - h])) / (2.0 * h);
    assert!((gp[0] - fd).abs() < 1e-6, "{} vs {fd}", gp[0]);
    let js = bp.constraint_parameter_jacobian_structure().unwrap();
    let mut jv = vec![0.0; js.len()];
    bp.constraint_parameter_jacobian_values(&w, &[p], &mut jv)
        .unwrap();
    let (mut cp, mut cm) = ([0.0; 3], [0.0; 3]);
    bp.constraints(&w, &[p + h], &mut cp);
    bp.constraints(&w, &[p - h], &mut cm);
    let mut dg = [0.0; 3];
    for (&(r, _), v) in js.iter().zip(&jv) {
        dg[r] += v;
    }
    for r in 0..3 {
        assert!(
            (dg[r] - (cp[r] - cm[r]) / (2.0 * h)).abs() < 1e-6,
            "row {r}"
        );
    }
    // ∂²L/∂w∂p against differences in p of ∇_w L = ∇f + Jᵀλ
    let ms = bp.lagrangian_mixed_hessian_structure().unwrap();
    let mut mv = vec![0.0; ms.len()];
    bp.lagrangian_mixed_hessian_values(&w, &[p], 1.0, &lam, &mut mv)
        .unwrap();
    let mut mixed = [0.0; 3];
    for (&(v, _), x) in ms.iter().zip(&mv) {
        mixed[v] += x;
    }
    let grad_l = |p: f64| {
        let mut g = [0.0; 3];
        bp.gradient(&w, &[p], &mut g);
        let s = bp.jacobian_structure();
        let mut v = vec![0.0; s.len()];
        bp.jacobian_values(&w, &[p], &mut v);
        for (&(r, c), x) in s.iter().zip(&v) {
            g[c] += lam[r] * x;
        }
        g
    };
    let (a, b) = (grad_l(p + h), grad_l(p - h));
    for j in 0..3 {
        let fd = (a[j] - b[j]) / (2.0 * h);
        assert!((mixed[j] - fd).abs() < 1e-6, "w{j}: {} vs {fd}", mixed[j]);
    }
}

/// Old code: slices of the wrong length panicked (slice index out of range) in
/// `constraint_parameter_jacobian_values` and `lagrangian_mixed_hessian_values`, which
/// return a `Result` (and `objective_parameter_gradient` checked its length already).
#[test]
fn parametric_values_of_the_wrong_length_are_errors() {
    let bp = repeated_variables();
    let w = [0.7, -1.3, 0.4];
    let n = bp.constraint_parameter_jacobian_structure().unwrap().len();
    let e = bp
        .constraint_parameter_jacobian_values(&w, &[1.0], &mut vec![0.0; n - 1])
        .unwrap_err();
    assert!(
        matches!(e, NlpError::DimensionMismatch { expected, got, .. } if expected == n && got == n - 1),
        "{e:?}"
    );
    let k = bp.lagrangian_mixed_hessian_structure().unwrap().len();
    let e = bp
        .lagrangian_mixed_hessian_values(&w, &[1.0], 1.0, &[1.0; 3], &mut vec![0.0; k + 2])
        .unwrap_err();
    assert!(matches!(e, NlpError::DimensionMismatch { .. }), "{e:?}");
    let e = bp
        .lagrangian_mixed_hessian_values(&w, &[1.0], 1.0, &[1.0; 2], &mut vec![0.0; k])
        .unwrap_err();
    assert!(
        matches!(
            e,
            NlpError::DimensionMismatch {
                expected: 3,
                got: 2,
                ..
            }
        ),
        "{e:?}"
    );
}

struct Wrong;
impl Problem for Wrong {
    fn num_variables(&self) -> usize {
        2
    }
    fn num_constraints(&self) -> usize {
        0
    }
    fn bounds(&self, _: &mut [f64], _: &mut [f64], _: &mut [f64], _: &mut [f64]) {}
    fn initial_point(&self, w: &mut [f64]) {
        w.fill(1.0)
    }
    fn objective(&self, w: &[f64], _: &[f64]) -> f64 {
        w[0] * w[1]
    }
    fn gradient(&self, w: &[f64], _: &[f64], g: &mut [f64]) {
        g[0] = w[1];
        g[1] = 2.0 * w[0]; // wrong
    }
    fn constraints(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        vec![]
    }
    fn jacobian_values(&self, _: &[f64], _: &[f64], _: &mut [f64]) {}
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        vec![(1, 0)]
    }
    fn hessian_values(&self, _: &[f64], _: &[f64], s: f64, _: &[f64], v: &mut [f64]) {
        v[0] = s
    }
}

/// Old code: a NaN tolerance passed every entry (`error > NaN` is false), so a wrong
/// gradient was reported as correct; a zero or NaN step gave NaN differences everywhere.
/// Now these, and non-finite points, multipliers and σ, are errors naming the input.
#[test]
fn derivative_checker_rejects_options_that_make_its_verdict_meaningless() {
    let w = [1.0, 3.0];
    let check = |o: CheckOptions, w: &[f64]| check_derivatives(&Wrong, w, &[], &o);
    assert!(!check(CheckOptions::default(), &w).unwrap().passed());
    let bad = |o: CheckOptions, w: &[f64], name: &str| match check(o, w) {
        Err(NlpError::InvalidSetting { name: n, .. }) => assert_eq!(n, name),
        r => panic!("{name}: {r:?}"),
    };
    let d = CheckOptions::default;
    bad(
        CheckOptions {
            tol: f64::NAN,
            ..d()
        },
        &w,
        "check tol",
    );
    bad(CheckOptions { tol: -1.0, ..d() }, &w, "check tol");
    bad(CheckOptions { step: 0.0, ..d() }, &w, "check step");
    bad(
        CheckOptions {
            step: f64::NAN,
            ..d()
        },
        &w,
        "check step",
    );
    bad(
        CheckOptions {
            sigma: f64::INFINITY,
            ..d()
        },
        &w,
        "check sigma",
    );
    bad(d(), &[f64::NAN, 1.0], "check point w");
    // an infinite tolerance is a (lenient) choice, not an error
    assert!(
        check(
            CheckOptions {
                tol: f64::INFINITY,
                ..d()
            },
            &w
        )
        .unwrap()
        .passed()
    );
}

/// Old code: `KktSystem::solve` took `f64::max` over the residual entries, which skips
/// NaN: a NaN right-hand side (hence a NaN solution) came back with residual 0, "solved
/// exactly". Now the residual is NaN.
#[test]
fn kkt_solve_of_a_nan_right_hand_side_does_not_report_a_zero_residual() {
    for backend in [KktBackend::Dense, KktBackend::Sparse] {
        let mut k = KktSystem::new(2, 1, &[(0, 0), (1, 1)], &[(0, 0)], backend).unwrap();
        k.assemble(&[4.0, 2.0], &[1.0], &[0.0, 0.0]);
        assert!(k.factor(0.0, 0.0).is_correct(2, 1));
        let mut x = [f64::NAN, 1.0, 0.0];
        let res = k.solve(&mut x, 2);
        assert!(res.is_nan(), "{backend:?}: residual {res} for x {x:?}");
        // a regular solve is unchanged
        let mut x = [1.0, 2.0, 3.0];
        assert!(k.solve(&mut x, 2) < 1e-14);
    }
}

/// An empty KKT system (no variables, no rows) and one without rows: built, factored and
/// solved without a panic, for every backend.
#[test]
fn kkt_systems_without_rows_or_variables() {
    for backend in [
        KktBackend::Dense,
        KktBackend::Sparse,
        KktBackend::SparseSupernodal,
        KktBackend::Condensed,
    ] {
        let mut k = KktSystem::new(0, 0, &[], &[], backend).unwrap();
        k.assemble(&[], &[], &[]);
        let i = k.factor(0.0, 0.0);
        assert!(i.is_correct(0, 0), "{backend:?}: {i:?}");
        let mut x: [f64; 0] = [];
        assert_eq!(k.solve(&mut x, 1), 0.0);
        let mut k = KktSystem::new(1, 0, &[(0, 0)], &[], backend).unwrap();
        k.assemble(&[2.0], &[], &[0.0]);
        assert!(k.factor(0.0, 0.0).is_correct(1, 0));
        let mut x = [4.0];
        assert!(k.solve(&mut x, 1) < 1e-15 && x[0] == 2.0, "{backend:?}");
        // a right-hand side of the wrong length is refused, not a panic
        let mut y = [1.0, 2.0];
        assert_eq!(k.solve(&mut y, 1), f64::INFINITY);
        assert!(!k.solve_unrefined(&mut y));
    }
}

const WIDE: usize = 70;

struct SumOfSquares;
impl DenseBlock<WIDE> for SumOfSquares {
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, x: &[T; WIDE], _: &[f64], o: &mut [T]) {
        o[0] = x.iter().fold(T::from(0.0), |s, &v| s + v * v);
    }
}
struct Tracking;
impl ParametricBlock<1, WIDE> for Tracking {
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, x: &[T; 1], p: &[T; WIDE], o: &mut [T]) {
        o[0] = p
            .iter()
            .fold(T::from(0.0), |s, &v| s + (x[0] - v) * (x[0] - v));
    }
}

/// Blocks with more than 64 inputs (parameters): their gradients go through the problem's
/// scratch (sized when the block is added) instead of a buffer allocated per call.
#[test]
fn gradients_of_wide_blocks() {
    let mut bp = BlockProblem::new(WIDE, WIDE);
    bp.add_objective(SumOfSquares, core::array::from_fn(|i| i))
        .unwrap();
    bp.add_parametric_objective::<_, 1, WIDE, { WIDE + 1 }>(
        Tracking,
        [0],
        core::array::from_fn(|i| i),
    )
    .unwrap();
    let w: Vec<f64> = (0..WIDE).map(|i| i as f64 * 0.1).collect();
    let p: Vec<f64> = (0..WIDE).map(|i| 1.0 - i as f64 * 0.01).collect();
    let mut g = vec![0.0; WIDE];
    let mut gp = vec![0.0; WIDE];
    bp.gradient(&w, &p, &mut g);
    bp.objective_parameter_gradient(&w, &p, &mut gp).unwrap();
    let extra: f64 = p.iter().map(|&pk| 2.0 * (w[0] - pk)).sum();
    assert!((g[0] - extra).abs() < 1e-12 && (g[5] - 2.0 * w[5]).abs() < 1e-12);
    assert!((gp[3] + 2.0 * (w[0] - p[3])).abs() < 1e-12);
}

/// Old code: `KktSystem::multiply` indexed `x` and `y` by the system's dimension and
/// panicked on a shorter slice; now it refuses (returns `false`, `y` unchanged) like the
/// solves do.
#[test]
fn kkt_multiply_with_slices_of_the_wrong_length_is_refused() {
    let mut k = KktSystem::new(2, 1, &[(0, 0), (1, 1)], &[(0, 0)], KktBackend::Sparse).unwrap();
    k.assemble(&[4.0, 2.0], &[1.0], &[0.0, 0.0]);
    let mut y = [7.0; 3];
    assert!(!k.multiply(&[1.0], &mut y));
    assert!(!k.multiply(&[1.0; 3], &mut y[..2]));
    assert_eq!(y, [7.0; 3]);
    assert!(k.multiply(&[1.0; 3], &mut y));
    assert_eq!(y, [5.0, 2.0, 1.0]);
}
