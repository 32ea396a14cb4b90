//! Shooting and collocation: exact derivatives against finite differences, closed forms on a
//! double integrator, and the Furuta swing-up against the independent CasADi + Ipopt
//! implementation of the same specification (`benches/peers/casadi_furuta.py`).

use bahn_dynamics::DynamicModel;
use bahn_nlp::check::{CheckOptions, check_derivatives};
use bahn_nlp::{Problem, Settings, SolveStatus, Solver};
use bahn_ocp::furuta::{self, StateTranscriptionChoice};
use bahn_ocp::*;
use nalgebra::RealField;

fn furuta_model() -> DynamicModel {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/furuta.urdf");
    DynamicModel::from_urdf_file(path, "base_link", "pendulum_tip").unwrap()
}

fn reference() -> serde_json::Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../benches/peers/reference/furuta_casadi.json"
    );
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn lambda(m: usize) -> Vec<f64> {
    (0..m).map(|k| ((k as f64) * 0.61).sin()).collect()
}

/// The problem's gradient, Jacobian and Hessian (with `σ` and pseudo-random multipliers)
/// match central differences at `w` within `tol`.
fn assert_exact_derivatives(p: &impl Problem, w: &[f64], sigma: f64, tol: f64, what: &str) {
    let opts = CheckOptions {
        lambda: Some(lambda(p.num_constraints())),
        tol,
        sigma,
        ..Default::default()
    };
    let r = check_derivatives(p, w, &[], &opts).unwrap();
    assert!(r.passed(), "{what}: {:?}", &r.worst[..3.min(r.worst.len())]);
}

#[test]
fn furuta_transcriptions_have_exact_derivatives() {
    for choice in [
        StateTranscriptionChoice::MultipleShooting,
        StateTranscriptionChoice::Collocation,
        StateTranscriptionChoice::HermiteSimpson,
    ] {
        let p = furuta::swing_up(furuta_model(), choice).unwrap();
        let mut w = vec![0.0; p.num_variables()];
        p.initial_point(&mut w);
        for (k, x) in w.iter_mut().enumerate() {
            *x += 0.05 * ((k as f64) * 1.3).cos();
        }
        let opts = CheckOptions {
            lambda: Some(lambda(p.num_constraints())),
            tol: 1e-5,
            ..Default::default()
        };
        let r = check_derivatives(&p, &w, &[], &opts).unwrap();
        assert!(r.passed(), "{choice:?}: {:?}", &r.worst[..3]);
    }
    let mut spec = SingleShootingSpec::new(
        furuta::system(furuta_model()).unwrap(),
        InputBasis::CosineSeries { terms: 3 },
        1.0,
        50,
    );
    spec.initial_state = vec![0.0, 3.0, 0.0, 0.0];
    spec.terminal_state = vec![(1, 0.0), (3, 0.0)];
    spec.input_lower = vec![-0.4];
    spec.input_upper = vec![0.4];
    spec.check_points = 20;
    let p = SingleShootingProblem::new(spec).unwrap();
    let opts = CheckOptions {
        lambda: Some(lambda(p.num_constraints())),
        tol: 1e-5,
        ..Default::default()
    };
    let r = check_derivatives(&p, &[0.1, -0.2, 0.05], &[], &opts).unwrap();
    assert!(r.passed(), "{:?}", &r.worst[..3]);
}

/// Double integrator from rest at 0 to rest at 1 in T: min ∫u² has u = 6/T² − 12t/T³,
/// J = 12/T³ (closed form). Multiple shooting with piecewise-constant u converges to it at
/// O(h²); free T with a time weight: J(T) + w T is minimal at T = (36/w)^(1/4).
#[test]
fn double_integrator_closed_forms() {
    let solve = |t: Duration, n: usize, wt: f64| {
        let mut spec = StateSpaceSpec::new(
            DoubleIntegrator,
            StateTranscription::MultipleShooting { substeps: 2 },
            n,
            t,
        );
        spec.initial_state = vec![0.0, 0.0];
        spec.terminal_state = vec![(0, 1.0), (1, 0.0)];
        spec.time_weight = wt;
        let p = StateSpaceProblem::new(spec).unwrap();
        let r = Solver::new(&p, Settings::default()).unwrap().solve(&p);
        assert_eq!(r.status, SolveStatus::Solved);
        r
    };
    let e50 = (solve(Duration::Fixed(2.0), 50, 0.0).objective - 1.5).abs();
    let e100 = (solve(Duration::Fixed(2.0), 100, 0.0).objective - 1.5).abs();
    assert!(e100 < 1e-3 && e100 < 0.3 * e50, "{e50} {e100}");
    let r = solve(
        Duration::Free {
            initial: 1.0,
            lower: 0.1,
            upper: 10.0,
        },
        100,
        2.25,
    );
    let t = r.w[r.w.len() - 1];
    assert!((t - 2.0).abs() < 1e-2, "T = {t}"); // (36/2.25)^(1/4) = 2
}

#[test]
fn furuta_swing_up_matches_casadi() {
    let reference = reference();
    let r2 = &reference["task2_min_torque_multiple_shooting"];
    let p = furuta::swing_up(furuta_model(), StateTranscriptionChoice::MultipleShooting).unwrap();
    let r = Solver::new(&p, Settings::default()).unwrap().solve(&p);
    assert_eq!(r.status, SolveStatus::Solved);
    let j_ref = r2["objective_int_u2"].as_f64().unwrap();
    assert!(
        (r.objective - j_ref).abs() < 1e-7 * j_ref,
        "{} vs {j_ref}",
        r.objective
    );
    let u_ref: Vec<f64> = r2["u"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    for k in 0..100 {
        assert!((r.w[p.input_index(k, 0)] - u_ref[k]).abs() < 1e-5, "u[{k}]");
    }
    assert!(r.w[p.input_index(0, 0)] == 0.0 || r.w[p.input_index(0, 0)].abs() < 1e-9);
    // The fine re-simulation of the open-loop input drifts from the upright (the spec warns).
    let sys = furuta::system(furuta_model()).unwrap();
    let u: Vec<f64> = (0..100).map(|k| r.w[p.input_index(k, 0)]).collect();
    let fine = furuta::resimulate(&sys, &u, 40);
    let coarse = furuta::resimulate(&sys, &u, 4);
    assert!(coarse[1].abs() < 1e-7, "{coarse:?}");
    assert!(fine[1].abs() > 1e-6 && fine[1].abs() < 0.1, "{fine:?}");
}

/// The double integrator `ẍ = u`.
struct DoubleIntegrator;
impl StateSpace for DoubleIntegrator {
    type Scratch<S: RealField + Copy> = ();
    fn num_states(&self) -> usize {
        2
    }
    fn num_inputs(&self) -> usize {
        1
    }
    fn scratch<S: RealField + Copy>(&self) {}
    fn rhs<S: RealField + Copy>(&self, _: &mut (), x: &[S], u: &[S], xd: &mut [S]) {
        xd[0] = x[1];
        xd[1] = u[0];
    }
}

/// Rest at 0 to rest at 1 in T = 2, min ∫u²: the optimum u = 6/T² − 12t/T³ is linear and the
/// state cubic, so Hermite–Simpson collocation with its linear input and exact ∫u² reproduces
/// J = 12/T³ = 1.5 on any grid, while the trapezoidal rule (second order) does not on a coarse
/// one. With a free duration and a time weight the exact optimum T = (36/w)^(1/4) follows
/// too, and the derivatives of the free-T problem (objective–T coupling included) pass a
/// finite-difference check.
#[test]
fn hermite_simpson_is_exact_on_the_double_integrator() {
    let problem = |tr: StateTranscription, n: usize, t: Duration, wt: f64| {
        let mut spec = StateSpaceSpec::new(DoubleIntegrator, tr, n, t);
        spec.initial_state = vec![0.0, 0.0];
        spec.terminal_state = vec![(0, 1.0), (1, 0.0)];
        spec.time_weight = wt;
        StateSpaceProblem::new(spec).unwrap()
    };
    let solve = |p: &StateSpaceProblem<DoubleIntegrator>| {
        let r = Solver::new(p, Settings::default()).unwrap().solve(p);
        assert_eq!(r.status, SolveStatus::Solved);
        r
    };
    for n in [1, 3, 8] {
        let p = problem(
            StateTranscription::HermiteSimpson,
            n,
            Duration::Fixed(2.0),
            0.0,
        );
        let r = solve(&p);
        assert!((r.objective - 1.5).abs() < 1e-9, "N = {n}: {}", r.objective);
        for k in 0..=n {
            let t = 2.0 * k as f64 / n as f64;
            let u = 6.0 / 4.0 - 12.0 * t / 8.0;
            assert!((r.w[p.input_index(k, 0)] - u).abs() < 1e-7, "u({t})");
        }
    }
    let trap = solve(&problem(
        StateTranscription::Trapezoidal,
        3,
        Duration::Fixed(2.0),
        0.0,
    ));
    assert!((trap.objective - 1.5).abs() > 1e-3, "{}", trap.objective);
    let free = Duration::Free {
        initial: 1.0,
        lower: 0.1,
        upper: 10.0,
    };
    let p = problem(StateTranscription::HermiteSimpson, 4, free, 2.25);
    let r = solve(&p);
    let t = r.w[r.w.len() - 1];
    assert!((t - 2.0).abs() < 1e-7, "T = {t}"); // (36/2.25)^(1/4) = 2
    let w: Vec<f64> = (0..p.num_variables())
        .map(|k| 0.3 + 0.2 * ((k as f64) * 0.7).sin())
        .collect();
    let opts = CheckOptions {
        lambda: Some(lambda(p.num_constraints())),
        tol: 1e-6,
        ..Default::default()
    };
    let c = check_derivatives(&p, &w, &[], &opts).unwrap();
    assert!(c.passed(), "{:?}", &c.worst[..3]);
}

/// Hermite–Simpson on the Furuta swing-up grid (N = 100): its ∫u² (of the piecewise-linear
/// input) is within 1 % of the multiple-shooting optimum of CasADi + Ipopt (piecewise-constant
/// input), and its input re-simulated with a 40 times finer RK4 ends closer to the upright than
/// the trapezoidal one. Neither ends at the upright at N = 100: the open-loop swing-up
/// amplifies the discretization error; the regress rows show Hermite–Simpson converging with
/// N (fourth order) where trapezoidal collocation does not.
#[test]
fn furuta_hermite_simpson_beats_trapezoidal_on_resimulation() {
    let j_ref = reference()["task2_min_torque_multiple_shooting"]["objective_int_u2"]
        .as_f64()
        .unwrap();
    let sys = furuta::system(furuta_model()).unwrap();
    let mut end = Vec::new();
    for choice in [
        StateTranscriptionChoice::HermiteSimpson,
        StateTranscriptionChoice::Collocation,
    ] {
        let p = furuta::swing_up(furuta_model(), choice).unwrap();
        let r = Solver::new(&p, Settings::default()).unwrap().solve(&p);
        assert_eq!(r.status, SolveStatus::Solved, "{choice:?}");
        let u: Vec<f64> = (0..=100).map(|k| r.w[p.input_index(k, 0)]).collect();
        let fine = furuta::resimulate_linear(&sys, &u, 40);
        if choice == StateTranscriptionChoice::HermiteSimpson {
            assert!(
                (r.objective - j_ref).abs() < 0.01 * j_ref,
                "{} vs {j_ref}",
                r.objective
            );
        }
        end.push(fine[1].abs());
    }
    assert!(
        end[1] > 2.0 * end[0],
        "trapezoidal {} vs {}",
        end[1],
        end[0]
    );
}

/// Task 1 with the 6-point B-spline input: the same optimum as the independent CasADi + Ipopt
/// implementation (its own Cox–de Boor basis and hand-derived model) from the same start, with
/// `u(0) = u(T) = 0` exactly, and exact derivatives.
#[test]
fn furuta_bspline_bvp_matches_casadi() {
    let r1 = &reference()["task1_bvp_bspline6_single_shooting"];
    let p = furuta::boundary_value_problem_bspline(furuta_model()).unwrap();
    let mut w = vec![0.0; 4];
    p.initial_point(&mut w);
    let start: Vec<f64> = r1["initial_guess"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(w, start);
    let opts = CheckOptions {
        lambda: Some(lambda(p.num_constraints())),
        tol: 1e-5,
        ..Default::default()
    };
    let c = check_derivatives(&p, &w, &[], &opts).unwrap();
    assert!(c.passed(), "{:?}", &c.worst[..3]);
    let r = Solver::new(&p, Settings::default()).unwrap().solve(&p);
    assert_eq!(r.status, SolveStatus::Solved);
    let j_ref = r1["objective_sum_c2"].as_f64().unwrap();
    assert!(
        (r.objective - j_ref).abs() < 1e-7 * j_ref,
        "{} vs {j_ref}",
        r.objective
    );
    for (k, c) in r1["c"].as_array().unwrap().iter().enumerate() {
        assert!((r.w[k] - c.as_f64().unwrap()).abs() < 1e-5, "c[{k}]");
    }
    let x = p.terminal_state(&r.w).unwrap();
    assert!(x[1].abs().max(x[2].abs()).max(x[3].abs()) < 1e-8, "{x:?}");
    let basis = InputBasis::BSpline {
        degree: 3,
        control_points: 6,
        zero_at_ends: true,
    };
    let u = |t: f64| (0..4).map(|k| r.w[k] * basis.value(k, t, 2.6)).sum::<f64>();
    assert_eq!(u(0.0), 0.0);
    // the verifier: the limit between the check points, the RK4 error, the open loop
    let v = verify_single_shooting(&p, &r.w, &VerifySettings::default()).unwrap();
    // measured: input −0.014, dynamics 2.1e-6 (1000 RK4 steps), terminal 1.8e-6 (rad/s)
    let get = |kind: &str| v.violations.iter().find(|x| x.kind == kind).unwrap().worst;
    assert!(get("input") <= 1e-6, "{v:?}");
    assert!(get("dynamics") < 1e-5 && get("terminal") < 1e-5, "{v:?}");
    let mut pu = [0.0];
    p.input(&r.w, 1.7, &mut pu).unwrap();
    assert!((pu[0] - u(1.7)).abs() < 1e-14);
    assert_eq!(u(2.6), 0.0);
    let umax = (0..=5000)
        .map(|i| u(2.6 * i as f64 / 5000.0).abs())
        .fold(0.0, f64::max);
    assert!(umax <= 0.4 + 1e-6, "{umax}");
}

/// A Mayer term: from rest at 0, minimize ∫u² dt + w (x(T) − g)² with the end free. The optimum
/// u = a (T − t) is linear, x(T) = g wT³/(3 + wT³) and J = w g² · 3/(3 + wT³) (closed form);
/// Hermite–Simpson reproduces it on any grid, multiple shooting (piecewise-constant u)
/// converges to it. Derivatives against finite differences; a bad term is rejected.
#[test]
fn terminal_cost_matches_the_closed_form() {
    let (t, w, g) = (1.5, 4.0, 0.8);
    let problem = |tr: StateTranscription, n: usize, cost: Vec<(usize, f64, f64)>| {
        let mut spec = StateSpaceSpec::new(DoubleIntegrator, tr, n, Duration::Fixed(t));
        spec.initial_state = vec![0.0, 0.0];
        spec.terminal_cost = cost;
        StateSpaceProblem::new(spec)
    };
    let x_end = g * w * t.powi(3) / (3.0 + w * t.powi(3));
    let j = w * g * g * 3.0 / (3.0 + w * t.powi(3));
    // (tolerances: the solver's 1e-8 for the exact transcription, O(h) for shooting)
    for (tr, n, tol) in [
        (StateTranscription::HermiteSimpson, 3, 1e-8),
        (
            StateTranscription::MultipleShooting { substeps: 2 },
            200,
            1e-3,
        ),
    ] {
        let p = problem(tr, n, vec![(0, w, g)]).unwrap();
        let r = Solver::new(&p, Settings::default()).unwrap().solve(&p);
        assert_eq!(r.status, SolveStatus::Solved);
        assert!(
            (r.objective - j).abs() < tol * j,
            "{tr:?}: {} vs {j}",
            r.objective
        );
        let x = r.w[p.state_index(n, 0)];
        assert!((x - x_end).abs() < tol, "{tr:?}: x(T) = {x} vs {x_end}");
        let wp: Vec<f64> = (0..p.num_variables())
            .map(|k| 0.2 + 0.3 * ((k as f64) * 0.9).cos())
            .collect();
        let opts = CheckOptions {
            lambda: Some(lambda(p.num_constraints())),
            tol: 1e-6,
            ..Default::default()
        };
        let c = check_derivatives(&p, &wp, &[], &opts).unwrap();
        assert!(c.passed(), "{tr:?}: {:?}", &c.worst[..3]);
    }
    for bad in [(2, 1.0, 0.0), (0, -1.0, 0.0), (0, 1.0, f64::NAN)] {
        assert!(
            matches!(
                problem(StateTranscription::Trapezoidal, 4, vec![bad]),
                Err(OcpError::InvalidValue { .. })
            ),
            "{bad:?}"
        );
    }
}

#[derive(Debug)]
struct LeastSquares {
    w: f64,
    g: f64,
}
impl CostFunction for LeastSquares {
    fn eval<T: bahn_nlp::dual::num_dual::DualNum<Primitive = f64> + Copy>(&self, y: &[T]) -> T {
        (y[0] - self.g) * (y[0] - self.g) * self.w
    }
}

#[derive(Debug)]
struct LogCosh {
    w: f64,
    g: f64,
}
impl CostFunction for LogCosh {
    fn eval<T: bahn_nlp::dual::num_dual::DualNum<Primitive = f64> + Copy>(&self, y: &[T]) -> T {
        (y[0] - self.g).cosh().ln() * self.w
    }
}

/// Reads the duration and both states: `cos(x₁) T + x₀² x₁ + T²`.
#[derive(Debug)]
struct Mixed;
impl CostFunction for Mixed {
    fn eval<T: bahn_nlp::dual::num_dual::DualNum<Primitive = f64> + Copy>(&self, y: &[T]) -> T {
        y[1].cos() * y[2] + y[0] * y[0] * y[1] + y[2] * y[2]
    }
}

/// Dense lower Hessian of `σ f + λᵀ g` from the problem's structure and values.
fn dense_hessian(p: &impl Problem, w: &[f64], lambda: &[f64]) -> Vec<f64> {
    let n = p.num_variables();
    let s = p.hessian_structure();
    let mut v = vec![0.0; s.len()];
    p.hessian_values(w, &[], 1.0, lambda, &mut v);
    let mut h = vec![0.0; n * n];
    for (&(r, c), &x) in s.iter().zip(&v) {
        let (r, c) = (r.max(c), r.min(c));
        h[r * n + c] += x;
    }
    h
}

/// A user-written Mayer term φ(x(T), T): a least-squares φ reproduces the built-in
/// `terminal_cost` (value, gradient, Hessian); `w log cosh(x(T) − g)` with `∫u² dt` from rest
/// has x(T) = X with `6X/T³ + w tanh(X − g) = 0` (the least effort to reach X with a free end
/// velocity is 3X²/T³), which Hermite–Simpson reproduces exactly; a φ that reads T and both
/// states has exact derivatives with a free duration; too many inputs are rejected.
#[test]
fn terminal_function_matches_its_closed_form() {
    let (t, w, g): (f64, f64, f64) = (1.5, 4.0, 0.8);
    let spec = |tr: StateTranscription, n: usize, duration: Duration| {
        let mut spec = StateSpaceSpec::new(DoubleIntegrator, tr, n, duration);
        spec.initial_state = vec![0.0, 0.0];
        spec
    };
    // least squares: the same problem as the built-in term
    let tr = StateTranscription::HermiteSimpson;
    let free = Duration::Free {
        initial: 1.2,
        lower: 0.5,
        upper: 3.0,
    };
    let mut a = spec(tr, 5, free.clone());
    a.terminal_cost = vec![(0, w, g)];
    a.time_weight = 0.3;
    let mut b = spec(tr, 5, free.clone());
    b.time_weight = 0.3;
    b.terminal_function = Some(TerminalFunction::new(LeastSquares { w, g }));
    let (a, b) = (
        StateSpaceProblem::new(a).unwrap(),
        StateSpaceProblem::new(b).unwrap(),
    );
    let wp: Vec<f64> = (0..a.num_variables())
        .map(|k| 0.7 + 0.3 * ((k as f64) * 0.9).cos())
        .collect();
    assert!((a.objective(&wp, &[]) - b.objective(&wp, &[])).abs() < 1e-12);
    let (mut ga, mut gb) = (vec![0.0; wp.len()], vec![0.0; wp.len()]);
    a.gradient(&wp, &[], &mut ga);
    b.gradient(&wp, &[], &mut gb);
    assert!(ga.iter().zip(&gb).all(|(x, y)| (x - y).abs() < 1e-12));
    let l = lambda(a.num_constraints());
    let (ha, hb) = (dense_hessian(&a, &wp, &l), dense_hessian(&b, &wp, &l));
    assert!(ha.iter().zip(&hb).all(|(x, y)| (x - y).abs() < 1e-12));
    // log cosh: the closed form, by bisection on 6X/T³ + w tanh(X − g)
    let dj = |x: f64| 6.0 * x / t.powi(3) + w * (x - g).tanh();
    let (mut lo, mut hi) = (0.0, g);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if dj(mid) > 0.0 { hi = mid } else { lo = mid }
    }
    let x_end = 0.5 * (lo + hi);
    let j = 3.0 * x_end * x_end / t.powi(3) + w * (x_end - g).cosh().ln();
    let mut s = spec(tr, 3, Duration::Fixed(t));
    s.terminal_function = Some(TerminalFunction::new(LogCosh { w, g }));
    let p = StateSpaceProblem::new(s).unwrap();
    let r = Solver::new(&p, Settings::default()).unwrap().solve(&p);
    assert_eq!(r.status, SolveStatus::Solved);
    let x = r.w[p.state_index(3, 0)];
    assert!((x - x_end).abs() < 1e-7, "x(T) = {x} vs {x_end}");
    assert!((r.objective - j).abs() < 1e-8 * j, "{} vs {j}", r.objective);
    // a φ of both states and T: exact derivatives, shooting and collocation, free T
    for tr in [
        StateTranscription::MultipleShooting { substeps: 2 },
        StateTranscription::Trapezoidal,
    ] {
        let mut s = spec(tr, 6, free.clone());
        s.terminal_function = Some(TerminalFunction::new(Mixed));
        let p = StateSpaceProblem::new(s).unwrap();
        let opts = CheckOptions {
            lambda: Some(lambda(p.num_constraints())),
            tol: 1e-6,
            ..Default::default()
        };
        let wq: Vec<f64> = (0..p.num_variables())
            .map(|k| 0.7 + 0.3 * ((k as f64) * 0.9).cos())
            .collect();
        let c = check_derivatives(&p, &wq, &[], &opts).unwrap();
        assert!(c.passed(), "{tr:?}: {:?}", &c.worst[..3]);
    }
    // 32 states + T are 33 inputs: too many
    #[derive(Debug)]
    struct Many;
    impl StateSpace for Many {
        type Scratch<S: RealField + Copy> = ();
        fn num_states(&self) -> usize {
            32
        }
        fn num_inputs(&self) -> usize {
            1
        }
        fn scratch<S: RealField + Copy>(&self) {}
        fn rhs<S: RealField + Copy>(&self, _: &mut (), x: &[S], u: &[S], xd: &mut [S]) {
            for i in 0..32 {
                xd[i] = x[(i + 1) % 32] + u[0];
            }
        }
    }
    let mut s = StateSpaceSpec::new(Many, tr, 2, Duration::Fixed(1.0));
    s.terminal_function = Some(TerminalFunction::new(Mixed));
    assert!(matches!(
        StateSpaceProblem::new(s),
        Err(OcpError::InvalidSetting { .. })
    ));
}

/// Single shooting with Mayer terms. The double integrator from rest with the input
/// `a (1 − cos 2πt)` on `[0, 1]` ends at `x(1) = (a/2, a)`, so `c a² + w (x₀(1) − g)²` is
/// minimal at `a = w g/(2c + w/2)` and `c a² + w log cosh(x₁(1) − g)` where
/// `2c a + w tanh(a − g) = 0` (closed forms). The built-in least-squares term equals the same
/// term written as a `TerminalFunction`; the derivatives of a nonlinear model with terminal
/// rows, input limits and both Mayer kinds match finite differences, through the stage-wise
/// and through the dual-pass derivatives of `x(T)`; bad terms and weights are refused.
#[test]
fn single_shooting_mayer_terms_match_closed_forms() {
    let (w, g) = (4.0, 0.8);
    let spec = |c: f64| {
        let mut s = SingleShootingSpec::new(
            DoubleIntegrator,
            InputBasis::CosineSeries { terms: 1 },
            1.0,
            200,
        );
        s.coefficient_weight = c;
        s
    };
    for c in [1.0, 0.25] {
        let mut a = spec(c);
        a.terminal_cost = vec![(0, w, g)];
        let mut b = spec(c);
        b.terminal_function = Some(TerminalFunction::new(LeastSquares { w, g }));
        let expected = w * g / (2.0 * c + 0.5 * w);
        for s in [a, b] {
            let p = SingleShootingProblem::new(s).unwrap();
            let r = Solver::new(&p, Settings::default()).unwrap().solve(&p);
            assert_eq!(r.status, SolveStatus::Solved);
            assert!(
                (r.w[0] - expected).abs() < 1e-7,
                "c = {c}: {} vs {expected}",
                r.w[0]
            );
        }
        // log cosh on the end velocity
        let dj = |a: f64| 2.0 * c * a + w * (a - g).tanh();
        let (mut lo, mut hi) = (0.0, g);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if dj(mid) > 0.0 { hi = mid } else { lo = mid }
        }
        let expected = 0.5 * (lo + hi);
        #[derive(Debug)]
        struct EndVelocity {
            w: f64,
            g: f64,
        }
        impl CostFunction for EndVelocity {
            fn eval<T: bahn_nlp::dual::num_dual::DualNum<Primitive = f64> + Copy>(
                &self,
                y: &[T],
            ) -> T {
                (y[1] - self.g).cosh().ln() * self.w
            }
        }
        let mut s = spec(c);
        s.terminal_function = Some(TerminalFunction::new(EndVelocity { w, g }));
        let p = SingleShootingProblem::new(s).unwrap();
        let r = Solver::new(&p, Settings::default()).unwrap().solve(&p);
        assert_eq!(r.status, SolveStatus::Solved);
        assert!(
            (r.w[0] - expected).abs() < 1e-7,
            "c = {c}: {} vs {expected}",
            r.w[0]
        );
        let j = c * expected * expected + w * (expected - g).cosh().ln();
        assert!((r.objective - j).abs() < 1e-8, "{} vs {j}", r.objective);
    }
    // derivatives on the Furuta pendulum (nonlinear, four states) with every objective and
    // row kind: 3 coefficients (dual passes through the simulation) and 12 (stage-wise)
    for terms in [3, 12] {
        let mut s = SingleShootingSpec::new(
            furuta::system(furuta_model()).unwrap(),
            InputBasis::CosineSeries { terms },
            1.0,
            50,
        );
        s.initial_state = vec![0.0, 3.0, 0.0, 0.0];
        s.terminal_state = vec![(3, 0.0)];
        s.input_lower = vec![-0.4];
        s.input_upper = vec![0.4];
        s.check_points = 7;
        s.coefficient_weight = 0.3;
        s.terminal_cost = vec![(1, 2.0, 3.1), (0, 0.5, 0.2)];
        s.terminal_function = Some(TerminalFunction::new(Mixed));
        let p = SingleShootingProblem::new(s).unwrap();
        let a: Vec<f64> = (0..terms).map(|k| 0.1 * ((k as f64) * 1.7).sin()).collect();
        assert_exact_derivatives(&p, &a, 1.0, 1e-6, &format!("{terms} terms"));
        // σ = 0 (the solver's feasibility steps): the objective's curvature drops out
        assert_exact_derivatives(&p, &a, 0.0, 1e-6, &format!("{terms} terms, σ = 0"));
    }
    for bad in [(2, 1.0, 0.0), (0, -1.0, 0.0), (0, 1.0, f64::NAN)] {
        let mut s = spec(1.0);
        s.terminal_cost = vec![bad];
        assert!(
            matches!(
                SingleShootingProblem::new(s),
                Err(OcpError::InvalidValue { .. })
            ),
            "{bad:?}"
        );
    }
    for c in [-1.0, f64::INFINITY, f64::NAN] {
        assert!(matches!(
            SingleShootingProblem::new(spec(c)),
            Err(OcpError::InvalidSetting {
                name: "coefficient_weight",
                ..
            })
        ));
    }
}

/// The first joint's angle is cyclic exactly when its axis is vertical (or there is no
/// gravity), and the claim is checked: a wrong one is refused.
#[test]
fn robot_cyclic_states_follow_the_first_axis() {
    use bahn_dynamics::RigidInertia;
    use bahn_kinematics::ChainBuilder;
    use nalgebra::{Isometry3, Matrix3, Vector3};
    let arm = |axis: Vector3<f64>| {
        let kin = ChainBuilder::new("base")
            .revolute("j1", Isometry3::identity(), axis)
            .revolute("j2", Isometry3::translation(0.4, 0.0, 0.0), Vector3::y())
            .build()
            .unwrap();
        let link = RigidInertia::new(
            1.0,
            Vector3::new(0.2, 0.0, 0.0),
            Matrix3::from_diagonal_element(0.01),
        )
        .unwrap();
        DynamicModel::with_inertias(kin, &[link, link]).unwrap()
    };
    let vertical = bahn_ocp::RobotStateSpace::new(arm(Vector3::z()), vec![0, 1]).unwrap();
    assert_eq!(vertical.cyclic_states(), vec![0]);
    assert!(bahn_ocp::check_structure(&vertical).is_ok());
    let horizontal = bahn_ocp::RobotStateSpace::new(arm(Vector3::y()), vec![0, 1]).unwrap();
    assert!(horizontal.cyclic_states().is_empty());
    let mut weightless = arm(Vector3::y());
    weightless.set_gravity(Vector3::zeros()).unwrap();
    let weightless = bahn_ocp::RobotStateSpace::new(weightless, vec![0, 1]).unwrap();
    assert_eq!(weightless.cyclic_states(), vec![0]);
    assert!(bahn_ocp::check_structure(&weightless).is_ok());
}

/// A one- or two-link arm whose first joint (revolute or prismatic) moves along `axis`, the
/// second revolute about `y` 0.4 m out along `x`; links of 1 kg off their joint axes.
fn small_robot(prismatic: bool, axis: nalgebra::Vector3<f64>, two: bool) -> DynamicModel {
    use bahn_dynamics::RigidInertia;
    use bahn_kinematics::ChainBuilder;
    use nalgebra::{Isometry3, Matrix3, Vector3};
    let b = ChainBuilder::new("base");
    let b = if prismatic {
        b.prismatic("j1", Isometry3::identity(), axis)
    } else {
        b.revolute("j1", Isometry3::identity(), axis)
    };
    let b = if two {
        b.revolute("j2", Isometry3::translation(0.4, 0.0, 0.0), Vector3::y())
    } else {
        b
    };
    let link = RigidInertia::new(
        1.0,
        Vector3::new(0.2, 0.05, 0.0),
        Matrix3::from_diagonal_element(0.01),
    )
    .unwrap();
    let links = if two { vec![link, link] } else { vec![link] };
    DynamicModel::with_inertias(b.build().unwrap(), &links).unwrap()
}

/// A scratch used by one system and then by another (another model, or the same model after
/// a change) gives the other system's derivatives, not the first one's cached ones.
#[test]
fn robot_derivatives_follow_the_system_of_the_call() {
    use nalgebra::Vector3;
    let mut a = small_robot(false, Vector3::y(), true);
    let mut b = a.clone();
    a.set_gravity(Vector3::new(0.0, 0.0, -9.81)).unwrap();
    b.set_gravity(Vector3::new(0.0, 0.0, -1.0)).unwrap();
    let sa = RobotStateSpace::new(a.clone(), vec![0, 1]).unwrap();
    let sb = RobotStateSpace::new(b, vec![0, 1]).unwrap();
    let only_first = RobotStateSpace::new(a, vec![0]).unwrap();
    let (x, u) = ([0.3, -0.2, 0.1, 0.4], [0.5, -0.1]);
    let eval = |sys: &RobotStateSpace, s: &mut RobotScratch<f64>, u: &[f64]| {
        let nz = 4 + u.len();
        let (mut f, mut j, mut h) = (vec![0.0; 4], vec![0.0; 4 * nz], vec![0.0; nz * nz]);
        sys.rhs_jacobian(s, &x, u, &mut f, &mut j);
        sys.rhs_hessian(s, &x, u, &[0.0, 0.0, 1.0, -0.5], &mut h);
        (f, j, h)
    };
    let mut shared = sa.scratch::<f64>();
    let first = eval(&sa, &mut shared, &u);
    for (sys, u) in [(&sb, &u[..]), (&only_first, &u[..1]), (&sa, &u[..])] {
        let got = eval(sys, &mut shared, u);
        let fresh = eval(sys, &mut sys.scratch::<f64>(), u);
        assert_eq!(got, fresh);
    }
    assert_ne!(eval(&sb, &mut shared, &u).0, first.0);
}

/// The robot's own derivatives of `f` (inverse dynamics, adjoint RNEA, implicit function
/// theorem) equal forward-mode dual passes through `rhs`, written out here: `Dual64` columns
/// for the Jacobian and `HyperDual64` pairs for the Hessian of a weighted sum, at
/// pseudo-random states of the Furuta pendulum, the SCARA4 with its drives and friction, the
/// UR5e with three of its six joints actuated (the input selection), the Stäubli TX90L on its
/// rail (a prismatic first joint) and small arms whose first joint is horizontal, prismatic or
/// alone (n = 1, cyclic or not).
#[test]
fn robot_derivatives_equal_dual_passes_through_rhs() {
    use nalgebra::Vector3;
    use num_dual::{Dual64, HyperDual64};
    let robots = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots");
    let ur5e =
        DynamicModel::from_urdf_file(format!("{robots}/ur5e.urdf"), "world", "tool0").unwrap();
    let rail = DynamicModel::from_urdf_file(
        format!("{robots}/tx90l_on_rail.urdf"),
        "rail_base",
        "flange",
    )
    .unwrap();
    let all = |m: DynamicModel| {
        let n = m.dof();
        RobotStateSpace::new(m, (0..n).collect()).unwrap()
    };
    let (x, y, z) = (Vector3::x(), Vector3::y(), Vector3::z());
    let cases = [
        RobotStateSpace::new(furuta_model(), vec![0]).unwrap(),
        RobotStateSpace::new(bahn_ocp::scara4::model(robots).unwrap(), vec![0, 1, 2, 3]).unwrap(),
        RobotStateSpace::new(ur5e, vec![0, 2, 4]).unwrap(),
        // first joints that are not cyclic (horizontal, prismatic) or alone
        all(small_robot(false, y, true)),
        all(small_robot(true, x, true)),
        all(small_robot(false, z, false)),
        all(small_robot(false, y, false)),
        all(small_robot(true, z, false)),
        all(rail),
    ];
    let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
    let mut rnd = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for sys in &cases {
        assert!(sys.provides_derivatives());
        let (nx, nu) = (sys.num_states(), sys.num_inputs());
        let nz = nx + nu;
        let mut own = sys.scratch::<f64>();
        let mut s1 = sys.scratch::<Dual64>();
        let mut s2 = sys.scratch::<HyperDual64>();
        // 20 points, more than the robot's cache of first-order results holds, with the
        // Hessian before or after the Jacobian; then the first and the last point again
        let points: Vec<(Vec<f64>, Vec<f64>)> = (0..20)
            .map(|_| {
                (
                    (0..nz).map(|_| 2.0 * rnd()).collect(),
                    (0..nx).map(|_| rnd()).collect(),
                )
            })
            .collect();
        let mut first = Vec::new();
        for (k, (z, w)) in points.iter().chain([&points[0], &points[19]]).enumerate() {
            let (x, u) = z.split_at(nx);
            let (mut f, mut jac, mut hess) =
                (vec![0.0; nx], vec![0.0; nx * nz], vec![0.0; nz * nz]);
            if k % 2 == 0 {
                sys.rhs_jacobian(&mut own, x, u, &mut f, &mut jac);
                sys.rhs_hessian(&mut own, x, u, w, &mut hess);
            } else {
                sys.rhs_hessian(&mut own, x, u, w, &mut hess);
                sys.rhs_jacobian(&mut own, x, u, &mut f, &mut jac);
            }
            if k >= 20 {
                let again = &first[if k == 20 { 0 } else { 19 }];
                assert_eq!(&(f, jac, hess), again, "a point revisited");
                continue;
            }
            let mut out1 = vec![Dual64::from(0.0); nx];
            let mut worst: f64 = 0.0;
            let jscale = 1.0 + jac.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            for c in 0..nz {
                let zd: Vec<Dual64> = (0..nz)
                    .map(|i| Dual64::new(z[i], if i == c { 1.0 } else { 0.0 }))
                    .collect();
                sys.rhs(&mut s1, &zd[..nx], &zd[nx..], &mut out1);
                for r in 0..nx {
                    assert!((out1[r].re - f[r]).abs() <= 1e-12 * (1.0 + f[r].abs()));
                    worst = worst.max((out1[r].eps - jac[r * nz + c]).abs() / jscale);
                }
            }
            assert!(
                worst <= 1e-11,
                "Jacobian deviates by {worst:.2e} (relative)"
            );
            let hscale = 1.0 + hess.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            let mut out2 = vec![HyperDual64::from(0.0); nx];
            worst = 0.0;
            for a in 0..nz {
                for b in a..nz {
                    let zh: Vec<HyperDual64> = (0..nz)
                        .map(|i| {
                            let e1 = if i == a { 1.0 } else { 0.0 };
                            let e2 = if i == b { 1.0 } else { 0.0 };
                            HyperDual64::new(z[i], e1, e2, 0.0)
                        })
                        .collect();
                    sys.rhs(&mut s2, &zh[..nx], &zh[nx..], &mut out2);
                    let h: f64 = (0..nx).map(|r| w[r] * out2[r].eps1eps2).sum();
                    worst = worst
                        .max((h - hess[a * nz + b]).abs() / hscale)
                        .max((h - hess[b * nz + a]).abs() / hscale);
                }
            }
            assert!(worst <= 1e-10, "Hessian deviates by {worst:.2e} (relative)");
            first.push((f, jac, hess));
        }
        assert!(check_structure(sys).is_ok());
        // wrong slice lengths give NaN, not a panic
        let (mut f, mut jac, mut hess) = (vec![0.0; nx], vec![0.0; nx * nz], vec![0.0; nz * nz]);
        sys.rhs_jacobian(
            &mut own,
            &vec![0.1; nx - 1],
            &vec![0.0; nu],
            &mut f,
            &mut jac,
        );
        assert!(f.iter().chain(&jac).all(|v| v.is_nan()));
        sys.rhs_hessian(
            &mut own,
            &vec![0.1; nx],
            &vec![0.0; nu + 1],
            &vec![1.0; nx],
            &mut hess,
        );
        assert!(hess.iter().all(|v| v.is_nan()));
    }
}

/// A model's own derivatives are checked at construction: a Hessian or a Jacobian off by
/// 1e-6 relative, or a claim without the methods (their defaults write NaN), is refused
/// naming the method, by `check_structure` and by the transcriptions.
#[test]
fn wrong_model_derivatives_are_refused() {
    struct Off {
        robot: RobotStateSpace,
        jacobian: f64,
        hessian: f64,
        implemented: bool,
    }
    impl StateSpace for Off {
        type Scratch<S: RealField + Copy> = RobotScratch<S>;
        fn num_states(&self) -> usize {
            self.robot.num_states()
        }
        fn num_inputs(&self) -> usize {
            self.robot.num_inputs()
        }
        fn scratch<S: RealField + Copy>(&self) -> RobotScratch<S> {
            self.robot.scratch()
        }
        fn rhs<S: RealField + Copy>(
            &self,
            s: &mut RobotScratch<S>,
            x: &[S],
            u: &[S],
            xd: &mut [S],
        ) {
            self.robot.rhs(s, x, u, xd)
        }
        fn provides_derivatives(&self) -> bool {
            true
        }
        fn rhs_jacobian(
            &self,
            s: &mut RobotScratch<f64>,
            x: &[f64],
            u: &[f64],
            xd: &mut [f64],
            jac: &mut [f64],
        ) {
            if self.implemented {
                self.robot.rhs_jacobian(s, x, u, xd, jac);
                jac.iter_mut().for_each(|v| *v *= self.jacobian);
            } else {
                xd.fill(f64::NAN);
                jac.fill(f64::NAN);
            }
        }
        fn rhs_hessian(
            &self,
            s: &mut RobotScratch<f64>,
            x: &[f64],
            u: &[f64],
            w: &[f64],
            h: &mut [f64],
        ) {
            if self.implemented {
                self.robot.rhs_hessian(s, x, u, w, h);
                h.iter_mut().for_each(|v| *v *= self.hessian);
            } else {
                h.fill(f64::NAN);
            }
        }
    }
    let off = |jacobian, hessian, implemented| Off {
        robot: RobotStateSpace::new(furuta_model(), vec![0]).unwrap(),
        jacobian,
        hessian,
        implemented,
    };
    assert!(check_structure(&off(1.0, 1.0, true)).is_ok());
    for (model, name) in [
        (off(1.0 + 1e-6, 1.0, true), "rhs_jacobian"),
        (off(1.0, 1.0 + 1e-6, true), "rhs_hessian"),
        (off(1.0, 1.0, false), "rhs_jacobian (f)"),
    ] {
        match check_structure(&model) {
            Err(OcpError::InvalidSetting { name: got, .. }) => assert_eq!(got, name),
            other => panic!("expected {name} refused, got {other:?}"),
        }
        let spec = StateSpaceSpec::new(
            model,
            StateTranscription::MultipleShooting { substeps: 1 },
            10,
            Duration::Fixed(1.0),
        );
        assert!(matches!(
            StateSpaceProblem::new(spec),
            Err(OcpError::InvalidSetting { .. })
        ));
    }
}

/// Beyond the specification, a free duration: the swing-up with `∫u² dt + 0.03 T` by multiple
/// shooting from the fixed-duration solution equals CasADi + Ipopt's (the same formulation
/// and start, `benches/peers/casadi_furuta.py` task 3): objective to 1e-6, `T` and every input
/// to 1e-5; Hermite–Simpson collocation from its own fixed-duration solution finds a duration
/// within 2 % of it.
#[test]
fn furuta_time_weighted_swing_up_matches_casadi() {
    let r3 = &reference()["task3_time_weighted_multiple_shooting"];
    let weight = r3["time_weight"].as_f64().unwrap();
    let solve_free = |choice| {
        let fixed = furuta::swing_up(furuta_model(), choice).unwrap();
        let start = Solver::new(&fixed, Settings::default())
            .unwrap()
            .solve(&fixed);
        assert_eq!(start.status, SolveStatus::Solved);
        let mut p = furuta::time_weighted_swing_up(furuta_model(), choice, weight).unwrap();
        let mut w0 = start.w.clone();
        w0.push(furuta::DURATION);
        p.set_initial_point(&w0).unwrap();
        let r = Solver::new(&p, Settings::default()).unwrap().solve(&p);
        assert_eq!(r.status, SolveStatus::Solved, "{choice:?}");
        (p, r)
    };
    let (p, r) = solve_free(StateTranscriptionChoice::MultipleShooting);
    let j_ref = r3["objective"].as_f64().unwrap();
    let t_ref = r3["duration_T"].as_f64().unwrap();
    let t = r.w[r.w.len() - 1];
    assert!(
        (r.objective - j_ref).abs() < 1e-6 * j_ref,
        "{} vs {j_ref}",
        r.objective
    );
    assert!((t - t_ref).abs() < 1e-5, "T = {t} vs {t_ref}");
    let u_ref = r3["u"].as_array().unwrap();
    for k in 0..100 {
        let u = r.w[p.input_index(k, 0)];
        assert!(
            (u - u_ref[k].as_f64().unwrap()).abs() < 1e-5,
            "u[{k}] = {u}"
        );
    }
    let (_, hs) = solve_free(StateTranscriptionChoice::HermiteSimpson);
    let t_hs = hs.w[hs.w.len() - 1];
    assert!(
        (t_hs - t).abs() < 0.02 * t,
        "Hermite–Simpson T = {t_hs} vs {t}"
    );
}

/// The pattern of a long simulation's stage-wise derivatives: the Jacobians at 300 points in
/// order, then the Hessians in reverse order (from the robot's cache of first-order results
/// where it holds them — all with `reserve_points(300)`, the last 16 or 100 otherwise — the
/// others after their eviction), then in order again: every value equals that of a fresh
/// scratch.
#[test]
fn robot_derivatives_in_the_order_of_a_simulation() {
    let sys = RobotStateSpace::new(furuta_model(), vec![0]).unwrap();
    let (nx, nz) = (4, 5);
    let points: Vec<Vec<f64>> = (0..300)
        .map(|k| {
            (0..nz)
                .map(|i| ((k * nz + i) as f64 * 0.37).sin())
                .collect()
        })
        .collect();
    let w = [0.3, -0.2, 0.7, 1.1];
    let jacobian = |s: &mut RobotScratch<f64>, z: &[f64]| {
        let (mut f, mut j) = (vec![0.0; nx], vec![0.0; nx * nz]);
        sys.rhs_jacobian(s, &z[..nx], &z[nx..], &mut f, &mut j);
        (f, j)
    };
    let hessian = |s: &mut RobotScratch<f64>, z: &[f64]| {
        let mut h = vec![0.0; nz * nz];
        sys.rhs_hessian(s, &z[..nx], &z[nx..], &w, &mut h);
        h
    };
    // the default cache (16 points), one for all 300 (reserve_points), one for 100
    for reserve in [None, Some(300), Some(100)] {
        let mut s = sys.scratch::<f64>();
        if let Some(points) = reserve {
            sys.reserve_points(&mut s, points);
        }
        for z in &points {
            assert_eq!(jacobian(&mut s, z), jacobian(&mut sys.scratch(), z));
        }
        for z in points.iter().rev().chain(&points) {
            assert_eq!(hessian(&mut s, z), hessian(&mut sys.scratch(), z));
        }
    }
}

/// The trajectory between the nodes against closed forms on the double integrator from rest at
/// 0 to rest at 1 in T = 1 (min ∫u²: u = 6 − 12t, x = 3t² − 2t³, v = 6t − 6t²):
/// * Hermite–Simpson reproduces it exactly (the cubic interpolant of the nodes and rates),
///   everywhere, and the verifier passes with a tiny dynamics error;
/// * multiple shooting's samples between the nodes equal the exact integration of the held
///   input from the node (RK4 is exact on these polynomials);
/// * trapezoidal's quadratic interpolant passes through the nodes, but its integration error
///   (O(h²)) fails the verifier, which names the dynamics;
/// * a state bound that holds at the nodes but not between them (a hand-made point) is found
///   where the arc peaks.
#[test]
fn state_trajectory_matches_closed_forms_between_the_nodes() {
    let problem = |tr: StateTranscription, n: usize| {
        let mut spec = StateSpaceSpec::new(DoubleIntegrator, tr, n, Duration::Fixed(1.0));
        spec.initial_state = vec![0.0, 0.0];
        spec.terminal_state = vec![(0, 1.0), (1, 0.0)];
        StateSpaceProblem::new(spec).unwrap()
    };
    let solve = |p: &StateSpaceProblem<DoubleIntegrator>| {
        let r = Solver::new(p, Settings::default()).unwrap().solve(p);
        assert_eq!(r.status, SolveStatus::Solved);
        r.w
    };
    let settings = VerifySettings::default();
    let (mut x, mut u) = ([0.0; 2], [0.0; 1]);
    // Hermite–Simpson: exact
    let p = problem(StateTranscription::HermiteSimpson, 4);
    let w = solve(&p);
    let traj = p.trajectory(&w).unwrap();
    for k in 0..=37 {
        let t = k as f64 / 37.0;
        traj.sample(t, &mut x, &mut u).unwrap();
        let exact = [
            3.0 * t * t - 2.0 * t.powi(3),
            6.0 * t - 6.0 * t * t,
            6.0 - 12.0 * t,
        ];
        assert!(
            (x[0] - exact[0]).abs() < 1e-8,
            "t = {t}: {} vs {}",
            x[0],
            exact[0]
        );
        assert!(
            (x[1] - exact[1]).abs() < 1e-8,
            "t = {t}: {} vs {}",
            x[1],
            exact[1]
        );
        assert!(
            (u[0] - exact[2]).abs() < 1e-7,
            "t = {t}: {} vs {}",
            u[0],
            exact[2]
        );
    }
    let r = verify_state_space(&p, &w, &settings).unwrap();
    assert!(r.admissible, "{r:?}");
    let kinds: Vec<&str> = r.violations.iter().map(|v| v.kind.as_str()).collect();
    assert_eq!(kinds, ["dynamics", "terminal"]);
    assert!(r.violations.iter().all(|v| v.worst < 1e-8), "{r:?}");
    // multiple shooting: the held input integrated exactly from the node
    let n = 10;
    let p = problem(StateTranscription::MultipleShooting { substeps: 3 }, n);
    let w = solve(&p);
    let traj = p.trajectory(&w).unwrap();
    for k in 0..=53 {
        let t = k as f64 / 53.0;
        traj.sample(t, &mut x, &mut u).unwrap();
        let j = ((t * n as f64).floor() as usize).min(n - 1);
        let s = t - j as f64 / n as f64;
        let (x0, v0, uj) = (
            w[p.state_index(j, 0)],
            w[p.state_index(j, 1)],
            w[p.input_index(j, 0)],
        );
        assert_eq!(u[0], uj);
        assert!(
            (x[0] - (x0 + v0 * s + 0.5 * uj * s * s)).abs() < 1e-13,
            "t = {t}"
        );
        assert!((x[1] - (v0 + uj * s)).abs() < 1e-13, "t = {t}");
    }
    let r = verify_state_space(&p, &w, &settings).unwrap();
    assert!(r.admissible, "{r:?}");
    // trapezoidal: through the nodes, but not accurate
    let p = problem(StateTranscription::Trapezoidal, n);
    let w = solve(&p);
    let traj = p.trajectory(&w).unwrap();
    for k in 0..=n {
        traj.sample(k as f64 / n as f64, &mut x, &mut u).unwrap();
        assert!((x[0] - w[p.state_index(k, 0)]).abs() < 1e-10, "node {k}");
        assert!((u[0] - w[p.input_index(k, 0)]).abs() < 1e-12, "node {k}");
    }
    // between the nodes: the quadratic whose rate is linear, v(s) = v_k + u_k s + (u_{k+1} −
    // u_k) s²/(2h) and x(s) = x_k + v_k s + (v_{k+1} − v_k) s²/(2h)
    let h = 1.0 / n as f64;
    for k in 0..n {
        for frac in [0.25, 0.5, 0.9] {
            let s = frac * h;
            traj.sample(k as f64 * h + s, &mut x, &mut u).unwrap();
            let at = |j: usize, i: usize| w[p.state_index(j, i)];
            let (uk, uk1) = (w[p.input_index(k, 0)], w[p.input_index(k + 1, 0)]);
            let v = at(k, 1) + uk * s + (uk1 - uk) * s * s / (2.0 * h);
            let pos = at(k, 0) + at(k, 1) * s + (at(k + 1, 1) - at(k, 1)) * s * s / (2.0 * h);
            assert!(
                (x[1] - v).abs() < 1e-12 && (x[0] - pos).abs() < 1e-12,
                "{k} {frac}"
            );
            assert!((u[0] - (uk + (uk1 - uk) * frac)).abs() < 1e-12);
        }
    }
    let r = verify_state_space(&p, &w, &settings).unwrap();
    assert!(!r.admissible);
    for v in &r.violations {
        assert!(v.worst > 1e-4 && v.worst < 0.05, "{v:?}"); // dynamics and terminal
    }
    // at the nodes of a grid where k h / h rounds below k (T = 2.6, N = 100: k = 59, 87), the
    // interval starting there: multiple shooting's held input and node state
    let mut spec = StateSpaceSpec::new(
        DoubleIntegrator,
        StateTranscription::MultipleShooting { substeps: 2 },
        100,
        Duration::Fixed(2.6),
    );
    spec.initial_state = vec![0.0, 0.0];
    let p = StateSpaceProblem::new(spec).unwrap();
    let w: Vec<f64> = (0..p.num_variables())
        .map(|k| (k as f64 * 0.37).sin())
        .collect();
    let traj = p.trajectory(&w).unwrap();
    let h = 2.6 / 100.0;
    for k in 0..100 {
        traj.sample(k as f64 * h, &mut x, &mut u).unwrap();
        assert_eq!(u[0], w[p.input_index(k, 0)], "node {k}");
        assert!((x[0] - w[p.state_index(k, 0)]).abs() < 1e-12, "node {k}");
    }
    // a state bound broken between the nodes only: from x = 0 with v = 1 and u = −2 held on
    // [0, 1], x(s) = s − s² peaks at 1/4 at s = 1/2 and is back at 0 at the next node
    let mut spec = StateSpaceSpec::new(
        DoubleIntegrator,
        StateTranscription::MultipleShooting { substeps: 4 },
        2,
        Duration::Fixed(2.0),
    );
    spec.state_lower = vec![-0.2, -10.0];
    spec.state_upper = vec![0.2, 10.0];
    let p = StateSpaceProblem::new(spec).unwrap();
    let w_hand = |p: &StateSpaceProblem<DoubleIntegrator>| {
        let mut w = vec![0.0; p.num_variables()];
        w[p.state_index(0, 1)] = 1.0;
        w[p.input_index(0, 0)] = -2.0;
        w
    };
    let w = w_hand(&p);
    let r = verify_state_space(&p, &w, &settings).unwrap(); // (at rest on the second)
    let state = r.violations.iter().find(|v| v.kind == "state").unwrap();
    assert!((state.worst - 0.25).abs() < 1e-5, "{state:?}"); // (1/4 − 0.2)/0.2
    assert!(
        (state.time - 0.5).abs() < 2e-3 && state.index == 0,
        "{state:?}"
    );
    // one side alone: an upper bound is checked (then relative to max(1, |bound|)), a lower
    // one too, on states and inputs
    for (lower, upper, expected, tol) in [
        (vec![], vec![0.2, 10.0], 0.05, 1e-5),
        // v = 1 − 2s tends to −1 at the end of [0, 1) (the node belongs to the next interval)
        (vec![-10.0, -0.5], vec![], 0.5, 5e-3),
    ] {
        let mut spec = StateSpaceSpec::new(
            DoubleIntegrator,
            StateTranscription::MultipleShooting { substeps: 4 },
            2,
            Duration::Fixed(2.0),
        );
        spec.state_lower = lower;
        spec.state_upper = upper;
        spec.input_upper = vec![-1.0]; // u = −2 then 0: the second breaks it by 1
        let q = StateSpaceProblem::new(spec).unwrap();
        let r = verify_state_space(&q, &w_hand(&q), &settings).unwrap();
        let get = |kind: &str| r.violations.iter().find(|v| v.kind == kind).unwrap().worst;
        assert!((get("state") - expected).abs() < tol, "{r:?}");
        assert!((get("input") - 1.0).abs() < 1e-12, "{r:?}");
    }
    // bad input
    assert!(p.trajectory(&w[1..]).is_err());
    let mut bad = w.clone();
    bad[3] = f64::NAN;
    assert!(matches!(
        p.trajectory(&bad),
        Err(OcpError::InvalidValue { index: 3, .. })
    ));
    let traj = p.trajectory(&w).unwrap();
    for t in [-1e-6, 2.0 + 1e-6, f64::NAN] {
        assert!(traj.sample(t, &mut x, &mut u).is_err(), "t = {t}");
    }
    let few = VerifySettings {
        grid_points: 1,
        ..VerifySettings::default()
    };
    assert!(verify_state_space(&p, &w, &few).is_err());
}

/// The single-shooting verifier on the double integrator with `u = a (1 − cos 2πt)` on
/// `[0, 1]`, which ends at `x(1) = (a/2, a)`: the terminal conditions of the fine simulation
/// against the closed form, a tiny integration error, the input limit found at its peak
/// `u(1/2) = 2a`; bad input refused.
#[test]
fn single_shooting_verifier_matches_closed_forms() {
    let mut spec = SingleShootingSpec::new(
        DoubleIntegrator,
        InputBasis::CosineSeries { terms: 1 },
        1.0,
        50,
    );
    spec.terminal_state = vec![(0, 0.5), (1, 1.2)];
    spec.input_lower = vec![-1.5];
    spec.input_upper = vec![1.5];
    spec.check_points = 2; // only the ends, where u = 0
    let p = SingleShootingProblem::new(spec).unwrap();
    let v = verify_single_shooting(&p, &[1.0], &VerifySettings::default()).unwrap();
    let get = |kind: &str| {
        v.violations
            .iter()
            .find(|x| x.kind == kind)
            .unwrap()
            .clone()
    };
    let (input, dynamics, terminal) = (get("input"), get("dynamics"), get("terminal"));
    assert!((input.worst - (2.0 - 1.5) / 1.5).abs() < 1e-5, "{input:?}");
    assert!((input.time - 0.5).abs() < 1e-3, "{input:?}");
    assert!(dynamics.worst < 1e-7, "{dynamics:?}");
    // x(1) = (0.5, 1): the velocity misses 1.2 by 0.2 (relative to max(1, 1.2))
    assert!(
        (terminal.worst - 0.2 / 1.2).abs() < 1e-7 && terminal.index == 1,
        "{terminal:?}"
    );
    assert!(!v.admissible);
    assert!(verify_single_shooting(&p, &[], &VerifySettings::default()).is_err());
    assert!(verify_single_shooting(&p, &[f64::NAN], &VerifySettings::default()).is_err());
    let few = VerifySettings {
        grid_points: 1,
        ..VerifySettings::default()
    };
    assert!(verify_single_shooting(&p, &[1.0], &few).is_err());
    let mut u = [0.0];
    assert!(p.input(&[1.0], -0.1, &mut u).is_err());
    assert!(p.input(&[1.0], f64::NAN, &mut u).is_err());
    // the state between the steps: v = a (t − sin(2πt)/(2π)), x = a (t²/2 + (cos 2πt − 1)/(4π²))
    let a = 1.3;
    let tau = 2.0 * std::f64::consts::PI;
    let mut x = [0.0; 2];
    for k in 0..=29 {
        let t = k as f64 / 29.0;
        p.state(&[a], t, &mut x).unwrap();
        let v = a * (t - (tau * t).sin() / tau);
        let pos = a * (0.5 * t * t + ((tau * t).cos() - 1.0) / (tau * tau));
        // (RK4 with h = 0.02: about 1e-8)
        assert!(
            (x[1] - v).abs() < 1e-7 && (x[0] - pos).abs() < 1e-7,
            "t = {t}: {x:?}"
        );
    }
    p.state(&[a], 1.0, &mut x).unwrap();
    assert_eq!(x.to_vec(), p.terminal_state(&[a]).unwrap());
    // at T also where N·(T/N) rounds above T (T = 0.9, N = 7): the problem's own last step
    let q = SingleShootingProblem::new(SingleShootingSpec::new(
        DoubleIntegrator,
        InputBasis::CosineSeries { terms: 2 },
        0.9,
        7,
    ))
    .unwrap();
    let (t_end, steps) = (std::hint::black_box(0.9), 7.0);
    assert!(steps * (t_end / steps) > t_end);
    q.state(&[0.4, -0.3], 0.9, &mut x).unwrap();
    assert_eq!(x.to_vec(), q.terminal_state(&[0.4, -0.3]).unwrap());
    assert!(p.state(&[a], 1.5, &mut x).is_err());
    assert!(p.state(&[a], 0.5, &mut x[..1]).is_err());
}

/// The Furuta swing-up's solutions checked between the nodes: multiple shooting (RK4) and
/// Hermite–Simpson integrate the model accurately, trapezoidal does not; the open-loop
/// re-simulation of the multiple-shooting input reaches the upright.
#[test]
fn furuta_solutions_verified_between_the_nodes() {
    let settings = VerifySettings::default();
    let mut found = Vec::new();
    for choice in [
        StateTranscriptionChoice::MultipleShooting,
        StateTranscriptionChoice::HermiteSimpson,
        StateTranscriptionChoice::Collocation,
    ] {
        let p = furuta::swing_up(furuta_model(), choice).unwrap();
        let r = Solver::new(&p, Settings::default()).unwrap().solve(&p);
        assert_eq!(r.status, SolveStatus::Solved, "{choice:?}");
        let v = verify_state_space(&p, &r.w, &settings).unwrap();
        let get = |kind: &str| v.violations.iter().find(|x| x.kind == kind).unwrap().worst;
        println!("{choice:?}: {:?}", v.violations);
        assert!(get("input") <= 1e-8, "{choice:?}: {v:?}");
        found.push((get("dynamics"), get("terminal")));
    }
    // measured: dynamics 1.9e-6, 1.6e-3, 2.9e-2; terminal 0.04, 7.7, 12.8 (the open-loop
    // re-simulation near the unstable upright amplifies every integration error)
    let (ms, hs, trap) = (found[0], found[1], found[2]);
    assert!(
        ms.0 < 1e-5 && hs.0 < 1e-2 && trap.0 > 10.0 * hs.0,
        "{ms:?} {hs:?} {trap:?}"
    );
    assert!(
        ms.1 < 0.1 && ms.1 < hs.1 && ms.1 < trap.1,
        "{ms:?} {hs:?} {trap:?}"
    );
}

/// `ẋ = u`.
struct Integrator;
impl StateSpace for Integrator {
    type Scratch<S: RealField + Copy> = ();
    fn num_states(&self) -> usize {
        1
    }
    fn num_inputs(&self) -> usize {
        1
    }
    fn scratch<S: RealField + Copy>(&self) {}
    fn rhs<S: RealField + Copy>(&self, _: &mut (), _: &[S], u: &[S], xd: &mut [S]) {
        xd[0] = u[0];
    }
}

/// `x² + u²`.
struct Lqr;
impl RunningCost for Lqr {
    fn eval<S: RealField + Copy>(&self, x: &[S], u: &[S]) -> S {
        x[0] * x[0] + u[0] * u[0]
    }
}

/// A running cost as a quadrature state, against the closed form of the scalar LQR problem
/// `min ∫₀ᵀ (x² + u²) dt`, `ẋ = u`, `x(0) = 1`, free end: the Riccati equation
/// `−Ṗ = 1 − P²`, `P(T) = 0` gives `P(t) = tanh(T − t)` and `J = tanh(T)`. Every
/// transcription reaches it at its order (measured relative errors): Hermite–Simpson
/// 5.8e-8 on 20 intervals, trapezoidal 6.1e-5 and multiple shooting (piecewise-constant
/// input) 1.2e-5 on 100, single shooting with a 12-point cubic B-spline input 4.8e-12.
#[test]
fn running_cost_matches_the_riccati_solution() {
    let t_end = 1.5_f64;
    let exact = t_end.tanh();
    let model = || WithRunningCost::new(Integrator, Lqr);
    // (tolerances of J and of u(0), whose node value is linear-interpolated or held)
    for (tr, n, tol, tol_u) in [
        (StateTranscription::HermiteSimpson, 20, 5e-7, 1e-3),
        (StateTranscription::Trapezoidal, 100, 2e-4, 2e-2),
        (
            StateTranscription::MultipleShooting { substeps: 2 },
            100,
            1e-4,
            2e-2,
        ),
    ] {
        let mut spec = StateSpaceSpec::new(model(), tr, n, Duration::Fixed(t_end));
        spec.initial_state = spec.model.initial_state(&[1.0]);
        spec.terminal_function = Some(spec.model.objective());
        spec.input_weight = 0.0;
        let p = StateSpaceProblem::new(spec).unwrap();
        let r = Solver::new(&p, Settings::default()).unwrap().solve(&p);
        assert_eq!(r.status, SolveStatus::Solved, "{tr:?}");
        let err = (r.objective - exact).abs() / exact;
        println!("{tr:?}: J = {}, relative error {err:.2e}", r.objective);
        assert!(err < tol, "{tr:?}: {} vs {exact}", r.objective);
        // the optimal feedback u = −tanh(T − t) x at the start
        let u0 = r.w[p.input_index(0, 0)];
        assert!((u0 + t_end.tanh()).abs() < tol_u, "{tr:?}: u(0) = {u0}");
    }
    let basis = InputBasis::BSpline {
        degree: 3,
        control_points: 12,
        zero_at_ends: false,
    };
    let mut spec = SingleShootingSpec::new(model(), basis, t_end, 300);
    spec.initial_state = spec.model.initial_state(&[1.0]);
    spec.terminal_function = Some(spec.model.objective());
    spec.coefficient_weight = 0.0;
    let p = SingleShootingProblem::new(spec).unwrap();
    let r = Solver::new(&p, Settings::default()).unwrap().solve(&p);
    assert_eq!(r.status, SolveStatus::Solved);
    let err = (r.objective - exact).abs() / exact;
    println!(
        "single shooting: J = {}, relative error {err:.2e}",
        r.objective
    );
    assert!(err < 1e-8, "{} vs {exact}", r.objective);
}

/// The wrapper on the Furuta pendulum, whose own derivatives it extends by `L`'s: they
/// pass `check_structure` (against dual passes through `rhs`) and the problems' derivatives
/// match finite differences (stage-wise multiple shooting and Hermite–Simpson). The
/// pendulum's cyclic arm angle stays claimed while `L` does not read it.
#[test]
fn running_cost_on_a_robot_has_exact_derivatives() {
    struct Mixed; // u² + q̇₁² + (1 − cos q₂) q̇₂ u
    impl RunningCost for Mixed {
        fn eval<S: RealField + Copy>(&self, x: &[S], u: &[S]) -> S {
            u[0] * u[0] + x[2] * x[2] + (S::one() - x[1].cos()) * x[3] * u[0]
        }
        fn reads_states(&self) -> Option<Vec<usize>> {
            Some(vec![1, 2, 3])
        }
    }
    struct ReadsArm; // q₁² + u²
    impl RunningCost for ReadsArm {
        fn eval<S: RealField + Copy>(&self, x: &[S], u: &[S]) -> S {
            x[0] * x[0] + u[0] * u[0]
        }
    }
    let sys = furuta::system(furuta_model()).unwrap();
    assert_eq!(
        WithRunningCost::new(sys.clone(), ReadsArm).cyclic_states(),
        vec![4]
    );
    // a model claim out of its range is dropped, not passed on as the wrapper's
    struct BadClaim;
    impl StateSpace for BadClaim {
        type Scratch<S: RealField + Copy> = ();
        fn num_states(&self) -> usize {
            1
        }
        fn num_inputs(&self) -> usize {
            1
        }
        fn scratch<S: RealField + Copy>(&self) {}
        fn rhs<S: RealField + Copy>(&self, _: &mut (), _: &[S], u: &[S], xd: &mut [S]) {
            xd[0] = u[0];
        }
        fn cyclic_states(&self) -> Vec<usize> {
            vec![3]
        }
    }
    struct Nothing;
    impl RunningCost for Nothing {
        fn eval<S: RealField + Copy>(&self, _: &[S], u: &[S]) -> S {
            u[0] * u[0]
        }
        fn reads_states(&self) -> Option<Vec<usize>> {
            Some(vec![])
        }
    }
    assert_eq!(
        WithRunningCost::new(BadClaim, Nothing).cyclic_states(),
        vec![1]
    );
    let m = WithRunningCost::new(sys, Mixed);
    assert_eq!(m.cyclic_states(), vec![0, 4]);
    assert!(m.provides_derivatives());
    check_structure(&m).unwrap();
    for tr in [
        StateTranscription::MultipleShooting { substeps: 2 },
        StateTranscription::HermiteSimpson,
    ] {
        let model = WithRunningCost::new(furuta::system(furuta_model()).unwrap(), Mixed);
        let mut spec = StateSpaceSpec::new(model, tr, 6, Duration::Fixed(1.0));
        spec.initial_state = spec.model.initial_state(&[0.0, 3.0, 0.0, 0.0]);
        spec.terminal_function = Some(spec.model.objective());
        let p = StateSpaceProblem::new(spec).unwrap();
        let w: Vec<f64> = (0..p.num_variables())
            .map(|k| 0.3 * ((k as f64) * 0.77).sin())
            .collect();
        assert_exact_derivatives(&p, &w, 1.0, 1e-6, &format!("{tr:?}"));
    }
}

/// The Furuta swing-up with the running cost `L = u²` added to its `∫u² dt` is the same
/// problem with the objective doubled: every transcription integrates the quadrature state's
/// `u²` exactly as its own input term does (held input and RK4; Simpson on the linear input;
/// the trapezoid rule), so the optimum is twice task 2's with the same inputs.
#[test]
fn furuta_running_cost_doubles_the_input_term() {
    struct Effort;
    impl RunningCost for Effort {
        fn eval<S: RealField + Copy>(&self, _: &[S], u: &[S]) -> S {
            u[0] * u[0]
        }
        fn reads_states(&self) -> Option<Vec<usize>> {
            Some(vec![])
        }
    }
    for choice in [
        StateTranscriptionChoice::HermiteSimpson,
        StateTranscriptionChoice::MultipleShooting,
    ] {
        let p = furuta::swing_up(furuta_model(), choice).unwrap();
        let r = Solver::new(&p, Settings::default()).unwrap().solve(&p);
        let q = furuta::swing_up_with_running_cost(furuta_model(), choice, Effort).unwrap();
        assert_eq!(q.spec().model.cyclic_states(), vec![0, 4]);
        let s = Solver::new(&q, Settings::default()).unwrap().solve(&q);
        assert_eq!(
            (r.status, s.status),
            (SolveStatus::Solved, SolveStatus::Solved)
        );
        assert!(
            (s.objective - 2.0 * r.objective).abs() < 1e-7 * r.objective,
            "{choice:?}: {} vs 2 × {}",
            s.objective,
            r.objective
        );
        let inputs = if choice == StateTranscriptionChoice::MultipleShooting {
            100
        } else {
            101
        };
        for k in 0..inputs {
            let (a, b) = (r.w[p.input_index(k, 0)], s.w[q.input_index(k, 0)]);
            assert!((a - b).abs() < 1e-5, "{choice:?}: u[{k}] {a} vs {b}");
        }
        let l_end = s.w[q.state_index(100, 4)];
        assert!(
            (l_end - r.objective).abs() < 1e-7 * r.objective,
            "ℓ(T) = {l_end}"
        );
    }
}

/// A running cost that reads a cyclic state of the model only outside the box where
/// `check_structure` probes (a soft limit `max(0, θ − 2)²` on a wheel's angle): without a
/// `reads_states` declaration the wrapper claims nothing of the model's, and the
/// derivatives at `θ > 2` are exact for every transcription (review counterexample: a
/// probed claim dropped the angle's column of the ℓ row).
#[test]
fn running_cost_keeps_no_claim_it_cannot_know() {
    struct Wheel; // x = (θ, ω), ω̇ = u − ω|ω|: f does not read θ
    impl StateSpace for Wheel {
        type Scratch<S: RealField + Copy> = ();
        fn num_states(&self) -> usize {
            2
        }
        fn num_inputs(&self) -> usize {
            1
        }
        fn scratch<S: RealField + Copy>(&self) {}
        fn rhs<S: RealField + Copy>(&self, _: &mut (), x: &[S], u: &[S], xd: &mut [S]) {
            xd[0] = x[1];
            xd[1] = u[0] - x[1] * x[1].abs();
        }
        fn cyclic_states(&self) -> Vec<usize> {
            vec![0]
        }
    }
    struct SoftLimit; // u² + max(0, θ − 2)²
    impl RunningCost for SoftLimit {
        fn eval<S: RealField + Copy>(&self, x: &[S], u: &[S]) -> S {
            let e = x[0] - nalgebra::convert(2.0);
            let over = if e > S::zero() { e * e } else { S::zero() };
            u[0] * u[0] + over
        }
    }
    assert_eq!(
        WithRunningCost::new(Wheel, SoftLimit).cyclic_states(),
        vec![2]
    );
    for tr in [
        StateTranscription::MultipleShooting { substeps: 2 },
        StateTranscription::Trapezoidal,
        StateTranscription::HermiteSimpson,
    ] {
        let model = WithRunningCost::new(Wheel, SoftLimit);
        let mut spec = StateSpaceSpec::new(model, tr, 5, Duration::Fixed(1.0));
        spec.initial_state = spec.model.initial_state(&[2.5, 0.3]);
        spec.terminal_function = Some(spec.model.objective());
        let p = StateSpaceProblem::new(spec).unwrap();
        let w: Vec<f64> = (0..p.num_variables())
            .map(|k| 2.6 + 0.2 * ((k as f64) * 0.9).sin())
            .collect();
        assert_exact_derivatives(&p, &w, 1.0, 1e-6, &format!("{tr:?}"));
    }
}

/// A robot plan's accelerations are the derivative of its velocities (central differences on
/// the sampled trajectory, to the transcription's accuracy), and its torques are what the inverse dynamics (with drives and
/// friction, bahn-dynamics) needs for that motion: the input on the arm, 0 on the passive
/// pendulum joint; motor torques as `DynamicModel::motor_torques` gives them.
#[test]
fn robot_samples_match_the_inverse_dynamics() {
    let model = furuta_model();
    for choice in [
        StateTranscriptionChoice::MultipleShooting,
        StateTranscriptionChoice::HermiteSimpson,
    ] {
        let p = furuta::swing_up(model.clone(), choice).unwrap();
        let r = Solver::new(&p, Settings::default()).unwrap().solve(&p);
        let traj = p.trajectory(&r.w).unwrap();
        let mut ws = bahn_dynamics::Workspace::new(&model);
        let (mut tau, mut motor) = (vec![0.0; 2], vec![0.0; 2]);
        for &t in &[0.3141, 1.0007, 1.7771, 2.4443] {
            let s = traj.robot_sample(t).unwrap();
            assert_eq!(s.time, t);
            let e = 1e-6;
            let (a, b) = (
                traj.robot_sample(t - e).unwrap(),
                traj.robot_sample(t + e).unwrap(),
            );
            // multiple shooting's state follows its RK4 steps (O(h⁴) off the dynamics); the
            // Hermite–Simpson cubic meets them only at nodes and midpoints (3e-4 off between)
            let within = if choice == StateTranscriptionChoice::MultipleShooting {
                1e-5
            } else {
                2e-3
            };
            for i in 0..2 {
                let fd = (b.velocity[i] - a.velocity[i]) / (2.0 * e);
                let scale = s.acceleration[i].abs().max(1.0);
                assert!(
                    (fd - s.acceleration[i]).abs() < within * scale,
                    "{choice:?} t {t} joint {i}: {fd} vs {}",
                    s.acceleration[i]
                );
            }
            model
                .joint_torques(
                    &mut ws,
                    &s.position,
                    &s.velocity,
                    &s.acceleration,
                    bahn_dynamics::FrictionMode::Smooth,
                    &mut tau,
                )
                .unwrap();
            model
                .motor_torques(
                    &mut ws,
                    &s.position,
                    &s.velocity,
                    &s.acceleration,
                    bahn_dynamics::FrictionMode::Smooth,
                    &mut motor,
                )
                .unwrap();
            assert_eq!(s.joint_torques[1], 0.0);
            for i in 0..2 {
                assert!(
                    (tau[i] - s.joint_torques[i]).abs() < 1e-9,
                    "{tau:?} vs {s:?}"
                );
                assert!(
                    (motor[i] - s.motor_torques[i]).abs() < 1e-9,
                    "{motor:?} vs {s:?}"
                );
            }
        }
        assert!(traj.robot_sample(-1.0).is_err());
    }
    // drives that make motor and joint torques differ (gear ratio, efficiency, reflected
    // rotor inertia), on a hand-made plan
    let mut geared = model.clone();
    let drive = bahn_dynamics::Drive {
        gear_ratio: 12.0,
        rotor_inertia: 2e-4,
        efficiency: 0.85,
        ..Default::default()
    };
    geared.set_drives(vec![drive; 2]).unwrap();
    let p = furuta::swing_up(geared.clone(), StateTranscriptionChoice::MultipleShooting).unwrap();
    let mut w = vec![0.0; p.num_variables()];
    p.initial_point(&mut w);
    for k in 0..100 {
        w[p.input_index(k, 0)] = 0.3 * (0.37 * k as f64).sin();
    }
    let traj = p.trajectory(&w).unwrap();
    let mut ws = bahn_dynamics::Workspace::new(&geared);
    let (mut tau, mut motor) = (vec![0.0; 2], vec![0.0; 2]);
    let s = traj.robot_sample(1.0007).unwrap();
    let mode = bahn_dynamics::FrictionMode::Smooth;
    geared
        .joint_torques(
            &mut ws,
            &s.position,
            &s.velocity,
            &s.acceleration,
            mode,
            &mut tau,
        )
        .unwrap();
    geared
        .motor_torques(
            &mut ws,
            &s.position,
            &s.velocity,
            &s.acceleration,
            mode,
            &mut motor,
        )
        .unwrap();
    assert!(s.joint_torques[0].abs() > 0.1);
    assert!((s.motor_torques[0] - s.joint_torques[0] / (12.0 * 0.85)).abs() < 1e-12);
    for i in 0..2 {
        assert!(
            (tau[i] - s.joint_torques[i]).abs() < 1e-9,
            "{tau:?} vs {s:?}"
        );
        assert!(
            (motor[i] - s.motor_torques[i]).abs() < 1e-9,
            "{motor:?} vs {s:?}"
        );
    }
}
