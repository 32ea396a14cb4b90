//! The Hock–Schittkowski set: every problem solved from its standard start point to
//! its published optimal objective (relative 1e-6, absolute 1e-6 where f* = 0).

#[path = "common/hs_set.rs"]
mod hs_set;

use bahn_nlp::{Problem, Settings, SolveStatus, Solver};

fn matches_published(f: f64, f_star: f64) -> bool {
    (f - f_star).abs() <= 1e-6 * f_star.abs().max(1.0)
}

/// Problems that do not reach the published optimum from the standard start, with
/// the reason. Each is still checked: the recorded outcome must reproduce, so a
/// change in behaviour (better or worse) makes the test fail and the list is updated.
const EXCEPTIONS: &[(&str, &str)] = &[
    (
        "hs013",
        "LICQ fails at the solution (cusp); converges to the tolerance in the constraint violation, the objective error is of order violation^(1/3)",
    ),
    (
        "hs016",
        "nonconvex: converges to another KKT point, f = 3.98206",
    ),
    (
        "hs020",
        "nonconvex: converges to another KKT point, f = 40.19873",
    ),
    (
        "hs044",
        "nonconvex (bilinear): converges to the local minimum f = -13 at another vertex",
    ),
];

#[test]
fn hock_schittkowski_set_reaches_published_optima() {
    let mut failures = vec![];
    let mut solved = 0;
    let mut total_iter = 0;
    let all = hs_set::fixtures();
    assert!(all.len() >= 40);
    for fx in &all {
        let mut solver = Solver::new(&fx.problem, Settings::default()).unwrap();
        let r = solver.solve(&fx.problem);
        let ok = r.status == SolveStatus::Solved && matches_published(r.objective, fx.f_star);
        println!(
            "{:7} {:?} iters {:4} f {:.10e} f* {:.10e}",
            fx.name, r.status, r.iterations, r.objective, fx.f_star
        );
        let exception = EXCEPTIONS.iter().find(|e| e.0 == fx.name);
        match (ok, exception) {
            (true, None) => {
                solved += 1;
                total_iter += r.iterations;
            }
            (false, Some(_)) => {
                // Check the documented outcome.
                let expected_ok = match fx.name {
                    "hs013" => r.status.is_success() && (r.objective - 1.0).abs() < 1e-2,
                    "hs016" => {
                        r.status == SolveStatus::Solved && (r.objective - 3.98206).abs() < 1e-4
                    }
                    "hs020" => {
                        r.status == SolveStatus::Solved && (r.objective - 40.19873).abs() < 1e-4
                    }
                    "hs044" => r.status == SolveStatus::Solved && (r.objective + 13.0).abs() < 1e-6,
                    _ => false,
                };
                if !expected_ok {
                    failures.push(format!(
                        "{}: documented exception changed: {:?} f = {}",
                        fx.name, r.status, r.objective
                    ));
                }
            }
            (true, Some(_)) => failures.push(format!(
                "{} now reaches the published optimum: remove it from EXCEPTIONS",
                fx.name
            )),
            (false, None) => failures.push(format!(
                "{} {:?} f = {} (f* = {}) after {} iterations",
                fx.name, r.status, r.objective, fx.f_star, r.iterations
            )),
        }
    }
    println!(
        "solved {solved}/{} (exceptions {}) total iterations {total_iter}",
        all.len(),
        EXCEPTIONS.len()
    );
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// All linear-solver paths (dense, sparse, slack-condensed) give the same answers on the set.
#[test]
fn hock_schittkowski_dense_and_sparse_paths_agree() {
    for fx in hs_set::fixtures()
        .iter()
        .filter(|f| !EXCEPTIONS.iter().any(|e| e.0 == f.name))
    {
        let mut dense = Solver::new(
            &fx.problem,
            Settings {
                linear_solver: bahn_nlp::LinearSolver::Dense,
                ..Default::default()
            },
        )
        .unwrap();
        let mut sparse = Solver::new(
            &fx.problem,
            Settings {
                linear_solver: bahn_nlp::LinearSolver::Sparse,
                ..Default::default()
            },
        )
        .unwrap();
        let mut condensed = Solver::new(
            &fx.problem,
            Settings {
                linear_solver: bahn_nlp::LinearSolver::Condensed,
                ..Default::default()
            },
        )
        .unwrap();
        let a = dense.solve(&fx.problem);
        let b = sparse.solve(&fx.problem);
        let c = condensed.solve(&fx.problem);
        assert_eq!(b.status, SolveStatus::Solved, "{} sparse", fx.name);
        assert_eq!(c.status, SolveStatus::Solved, "{} condensed", fx.name);
        assert!(
            matches_published(a.objective, c.objective),
            "{}: dense {} condensed {}",
            fx.name,
            a.objective,
            c.objective
        );
        assert!(
            matches_published(a.objective, b.objective),
            "{}: dense {} sparse {}",
            fx.name,
            a.objective,
            b.objective
        );
    }
}

/// HS071 takes Ipopt's iteration count (8) or fewer.
#[test]
fn hs071_iteration_count() {
    let fx = hs_set::hs071();
    let r = Solver::new(&fx.problem, Settings::default())
        .unwrap()
        .solve(&fx.problem);
    assert_eq!(r.status, SolveStatus::Solved);
    assert!(r.iterations <= 8, "{} iterations", r.iterations);
    assert!(r.timings.callbacks <= r.timings.total && r.timings.linear_algebra <= r.timings.total);
}

/// Debugging helper: `HS=hs044 cargo test --release --test hock_schittkowski debug_one -- --ignored --nocapture`
/// prints the iteration log of one problem.
#[test]
#[ignore]
fn debug_one() {
    let name = std::env::var("HS").unwrap_or("hs027".into());
    for fx in hs_set::fixtures().iter().filter(|f| f.name == name) {
        let mut solver = Solver::new(
            &fx.problem,
            Settings {
                print_log: true,
                ..Default::default()
            },
        )
        .unwrap();
        let r = solver.solve(&fx.problem);
        println!("{:?} {} {:?}", r.status, r.objective, r.w);
    }
}

/// Gradient-based scaling: multiplying the objective by 1e6 does not change the
/// solution or (much) the iteration count.
#[test]
fn badly_scaled_objective_is_handled_by_gradient_scaling() {
    use bahn_nlp::Problem;
    struct Scaled<'a>(&'a dyn Problem, f64);
    impl Problem for Scaled<'_> {
        fn num_variables(&self) -> usize {
            self.0.num_variables()
        }
        fn num_constraints(&self) -> usize {
            self.0.num_constraints()
        }
        fn bounds(&self, a: &mut [f64], b: &mut [f64], c: &mut [f64], d: &mut [f64]) {
            self.0.bounds(a, b, c, d)
        }
        fn initial_point(&self, w: &mut [f64]) {
            self.0.initial_point(w)
        }
        fn objective(&self, w: &[f64], p: &[f64]) -> f64 {
            self.1 * self.0.objective(w, p)
        }
        fn gradient(&self, w: &[f64], p: &[f64], g: &mut [f64]) {
            self.0.gradient(w, p, g);
            g.iter_mut().for_each(|v| *v *= self.1);
        }
        fn constraints(&self, w: &[f64], p: &[f64], g: &mut [f64]) {
            self.0.constraints(w, p, g)
        }
        fn jacobian_structure(&self) -> Vec<(usize, usize)> {
            self.0.jacobian_structure()
        }
        fn jacobian_values(&self, w: &[f64], p: &[f64], v: &mut [f64]) {
            self.0.jacobian_values(w, p, v)
        }
        fn hessian_structure(&self) -> Vec<(usize, usize)> {
            self.0.hessian_structure()
        }
        fn hessian_values(&self, w: &[f64], p: &[f64], s: f64, l: &[f64], v: &mut [f64]) {
            self.0.hessian_values(w, p, s * self.1, l, v)
        }
    }
    let fx = hs_set::hs071();
    let base = Solver::new(&fx.problem, Settings::default())
        .unwrap()
        .solve(&fx.problem);
    let scaled = Scaled(&fx.problem, 1e6);
    let r = Solver::new(&scaled, Settings::default())
        .unwrap()
        .solve(&scaled);
    assert_eq!(r.status, SolveStatus::Solved);
    assert!(
        matches_published(r.objective / 1e6, fx.f_star),
        "{}",
        r.objective
    );
    for i in 0..4 {
        assert!((r.w[i] - base.w[i]).abs() < 1e-6);
    }
    assert!(
        r.iterations <= base.iterations + 3,
        "{} vs {}",
        r.iterations,
        base.iterations
    );
}

/// The adaptive barrier option on the whole set (reported, with a floor).
#[test]
fn adaptive_barrier_on_the_set() {
    let settings = Settings {
        barrier: bahn_nlp::BarrierStrategy::Adaptive,
        ..Default::default()
    };
    let all = hs_set::fixtures();
    let mut ok = 0;
    let mut iters = 0;
    for fx in &all {
        let r = Solver::new(&fx.problem, settings.clone())
            .unwrap()
            .solve(&fx.problem);
        if r.status == SolveStatus::Solved && matches_published(r.objective, fx.f_star) {
            ok += 1;
            iters += r.iterations;
        }
    }
    println!(
        "adaptive barrier: {ok}/{} at the published optimum, {iters} iterations",
        all.len()
    );
    assert!(ok >= 65, "adaptive barrier solved only {ok}");
}

/// Seeded randomized robustness run: every problem from 5 perturbed start points.
/// Never a panic; whenever the status is `Solved` the returned point really is a
/// KKT point (unscaled residuals small); failures are reported with their status.
#[test]
fn perturbed_start_points_never_report_false_success() {
    use bahn_nlp::Problem;
    let mut seed = 20_240_601_u64;
    let mut next = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64) / ((1u64 << 53) as f64) * 2.0 - 1.0
    };
    let (mut runs, mut solved) = (0, 0);
    for mut fx in hs_set::fixtures() {
        let n = fx.problem.num_variables();
        let mut x0 = vec![0.0; n];
        fx.problem.initial_point(&mut x0);
        for _ in 0..5 {
            let x: Vec<f64> = x0
                .iter()
                .map(|v| v + 0.5 * (1.0 + v.abs()) * next())
                .collect();
            fx.problem.set_initial_point(&x).unwrap();
            let r = Solver::new(&fx.problem, Settings::default())
                .unwrap()
                .solve(&fx.problem);
            runs += 1;
            if r.status == SolveStatus::Solved {
                solved += 1;
                let scale = 1.0
                    + r.lambda
                        .iter()
                        .chain(&r.z_lower)
                        .chain(&r.z_upper)
                        .fold(0.0_f64, |a, v| a.max(v.abs()));
                assert!(
                    r.residuals.primal_infeasibility < 1e-4,
                    "{}: {:?}",
                    fx.name,
                    r.residuals
                );
                assert!(
                    r.residuals.dual_infeasibility < 1e-5 * scale.max(100.0),
                    "{}: {:?}",
                    fx.name,
                    r.residuals
                );
            }
        }
    }
    println!("perturbed starts: {solved}/{runs} solved");
    assert!(solved * 10 >= runs * 8, "only {solved}/{runs} solved");
}

/// Skipping the unperturbed trial factorization after iterations that needed a primal
/// regularization (`Settings::skip_unperturbed_trial`, the default) against the published
/// Algorithm IC (every iteration tries δ_w = 0 first): the same optima on the whole set and
/// never more factorizations in total (counted in `SolveResult::factorizations`, at least
/// one per iteration).
#[test]
fn skipping_the_unperturbed_trial_keeps_the_optima() {
    let (mut with_skip, mut without) = (0, 0);
    let (mut it_skip, mut it_without) = (0, 0);
    for fx in hs_set::fixtures() {
        let solve = |skip: bool| {
            let settings = Settings {
                skip_unperturbed_trial: skip,
                ..Default::default()
            };
            Solver::new(&fx.problem, settings)
                .unwrap()
                .solve(&fx.problem)
        };
        let (a, b) = (solve(true), solve(false));
        assert_eq!(a.status, b.status, "{}", fx.name);
        assert!(a.factorizations >= a.iterations, "{}", fx.name);
        if a.status == SolveStatus::Solved {
            assert!(
                matches_published(a.objective, b.objective),
                "{}: {} vs {}",
                fx.name,
                a.objective,
                b.objective
            );
        }
        with_skip += a.factorizations;
        without += b.factorizations;
        it_skip += a.iterations;
        it_without += b.iterations;
    }
    assert!(with_skip <= without, "{with_skip} > {without}");
    eprintln!(
        "HS set: {with_skip} factorizations in {it_skip} iterations with the skip, \
         {without} in {it_without} without"
    );
}

/// A rank-deficient constraint Jacobian (the same row twice) with an indefinite Hessian:
/// min x0⁴ − 2x0² + x1² + x2² s.t. x1 + x2 = 1 (twice), from x0 = 0.1. Every factorization
/// is singular without δ_c, and δ_w > 0 is needed while x0 is near the concave middle: with
/// and without the skip of the unperturbed trial the solver reaches f = −0.5 (x0 = ±1,
/// x1 = x2 = ½). (The skip once let δ_w grow by 8/3 per iteration here until the solve
/// failed.)
#[test]
fn rank_deficient_jacobian_with_indefinite_hessian() {
    use bahn_nlp::Problem;
    struct Twice;
    impl Problem for Twice {
        fn num_variables(&self) -> usize {
            3
        }
        fn num_constraints(&self) -> usize {
            2
        }
        fn bounds(&self, wl: &mut [f64], wu: &mut [f64], gl: &mut [f64], gu: &mut [f64]) {
            wl.fill(f64::NEG_INFINITY);
            wu.fill(f64::INFINITY);
            gl.fill(1.0);
            gu.fill(1.0);
        }
        fn initial_point(&self, w: &mut [f64]) {
            w.copy_from_slice(&[0.1, 0.0, 0.0]);
        }
        fn objective(&self, w: &[f64], _: &[f64]) -> f64 {
            w[0].powi(4) - 2.0 * w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
        }
        fn gradient(&self, w: &[f64], _: &[f64], g: &mut [f64]) {
            g[0] = 4.0 * w[0].powi(3) - 4.0 * w[0];
            g[1] = 2.0 * w[1];
            g[2] = 2.0 * w[2];
        }
        fn constraints(&self, w: &[f64], _: &[f64], g: &mut [f64]) {
            g[0] = w[1] + w[2];
            g[1] = w[1] + w[2];
        }
        fn jacobian_structure(&self) -> Vec<(usize, usize)> {
            vec![(0, 1), (0, 2), (1, 1), (1, 2)]
        }
        fn jacobian_values(&self, _: &[f64], _: &[f64], v: &mut [f64]) {
            v.fill(1.0);
        }
        fn hessian_structure(&self) -> Vec<(usize, usize)> {
            vec![(0, 0), (1, 1), (2, 2)]
        }
        fn hessian_values(&self, w: &[f64], _: &[f64], s: f64, _: &[f64], v: &mut [f64]) {
            v[0] = s * (12.0 * w[0] * w[0] - 4.0);
            v[1] = 2.0 * s;
            v[2] = 2.0 * s;
        }
    }
    for skip in [true, false] {
        let settings = Settings {
            skip_unperturbed_trial: skip,
            ..Default::default()
        };
        let r = Solver::new(&Twice, settings).unwrap().solve(&Twice);
        assert_eq!(r.status, SolveStatus::Solved, "skip {skip}");
        assert!(
            (r.objective + 0.5).abs() < 1e-7,
            "skip {skip}: {}",
            r.objective
        );
        assert!((r.w[0].abs() - 1.0).abs() < 1e-6, "skip {skip}: {:?}", r.w);
    }
}

/// HS071 with its constraint rows multiplied by `factor` (so that the solver's gradient
/// scaling divides them again).
struct ScaledRows<'a> {
    inner: &'a bahn_nlp::dual::BlockProblem,
    factor: f64,
}

impl Problem for ScaledRows<'_> {
    fn num_variables(&self) -> usize {
        self.inner.num_variables()
    }
    fn num_constraints(&self) -> usize {
        self.inner.num_constraints()
    }
    fn bounds(&self, wl: &mut [f64], wu: &mut [f64], gl: &mut [f64], gu: &mut [f64]) {
        self.inner.bounds(wl, wu, gl, gu);
        for v in gl.iter_mut().chain(gu.iter_mut()) {
            *v *= self.factor;
        }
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
        self.inner.constraints(w, p, g);
        g.iter_mut().for_each(|v| *v *= self.factor);
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        self.inner.jacobian_structure()
    }
    fn jacobian_values(&self, w: &[f64], p: &[f64], v: &mut [f64]) {
        self.inner.jacobian_values(w, p, v);
        v.iter_mut().for_each(|x| *x *= self.factor);
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        self.inner.hessian_structure()
    }
    fn hessian_values(&self, w: &[f64], p: &[f64], sigma: f64, lambda: &[f64], v: &mut [f64]) {
        let scaled: Vec<f64> = lambda.iter().map(|l| l * self.factor).collect();
        self.inner.hessian_values(w, p, sigma, &scaled, v)
    }
}

/// A primal-dual warm start keeps its active bounds (`warm_start_bound_push`) and takes the
/// slack multipliers from λ: restarted at HS071's solution (two active variable bounds,
/// one active inequality) with a small barrier it stops within two iterations — also with
/// rows scaled by 1e3, which the solver's gradient scaling divides again (the slack
/// multipliers must follow that scale).
#[test]
fn primal_dual_warm_start_at_the_solution_stops_at_once() {
    let fx = hs_set::hs071();
    let run = |factor: f64| {
        let problem = ScaledRows {
            inner: &fx.problem,
            factor,
        };
        let mut solver = Solver::new(&problem, Settings::default()).unwrap();
        let first = solver.solve(&problem);
        assert_eq!(first.status, SolveStatus::Solved);
        let ws = bahn_nlp::WarmStart::from_result(&first, Some(1e-9));
        let again = solver.solve_warm(&problem, &ws).unwrap();
        assert_eq!(again.status, SolveStatus::Solved);
        assert!(matches_published(again.objective, fx.f_star));
        again.iterations
    };
    for factor in [1.0, 1e3] {
        let iterations = run(factor);
        assert!(iterations <= 2, "rows × {factor}: {iterations} iterations");
    }
}
