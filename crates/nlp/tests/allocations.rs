//! The hot paths allocate nothing. The interior-point solver: a solve allocates its start
//! and its result, and nothing per iteration (the count does not grow with the iterations).
//! The re-planning methods: once a first call has sized the scratch
//! (border columns, the Gram–Schmidt basis of the LICQ handling, the candidate lists of the
//! twin swap and the vertex exchange), further calls of the first-order estimate, the
//! directional homotopy, iterative, iterative+ and `approximate` make no heap allocation,
//! also when the active set changes, rows are deferred, swapped or exchanged. Counted by
//! the global allocator of `allocation-counter`, which counts the allocations of the
//! calling thread only (the test harness runs other tests on other threads). The QP
//! approximation is left out: clarabel builds its problem on every call.

#[path = "common/param_ocp.rs"]
mod param_ocp;
#[path = "common/row_problem.rs"]
mod row_problem;
#[path = "common/thesis.rs"]
mod thesis;

#[path = "../../bspline/tests/common/allocations.rs"]
mod allocation_count;
use allocation_count::allocations;
use bahn_nlp::sensitivity::{Approximation, DEFAULT_ORDER, Sensitivity, SensitivitySettings};
use bahn_nlp::{Problem, Settings, SolveResult, Solver, WarmStart};

type Method = fn(&mut Sensitivity, &dyn Problem, &[f64], &mut Approximation);

fn methods() -> [(&'static str, Method); 5] {
    [
        ("first order", |s, p, q, a| s.first_order(p, q, a).unwrap()),
        ("directional", |s, p, q, a| s.directional(p, q, a).unwrap()),
        ("iterative", |s, p, q, a| s.iterative(p, q, a).unwrap()),
        ("iterative+", |s, p, q, a| {
            s.iterative_plus(p, q, a).unwrap()
        }),
        ("approximate", |s, p, q, a| {
            s.approximate(p, q, &DEFAULT_ORDER, None, a).unwrap()
        }),
    ]
}

fn solve(problem: &dyn Problem, p: &[f64]) -> SolveResult {
    let settings = Settings {
        tol: 1e-11,
        ..Settings::default()
    };
    let mut solver = Solver::new(problem, settings).unwrap();
    solver.set_parameters(p).unwrap();
    let r = solver.solve(problem);
    assert!(r.status.is_success(), "{:?}", r.status);
    r
}

/// Every method at every perturbation in `p_perts`, twice: the second round must not
/// allocate. iterative+ must succeed at each of them, so that the counted calls went
/// through the active-set changes instead of failing early.
fn assert_no_allocation(
    case: &str,
    problem: &dyn Problem,
    s: &mut Sensitivity,
    p_perts: &[Vec<f64>],
) {
    let mut a = s.new_approximation();
    for p in p_perts {
        s.iterative_plus(problem, p, &mut a).unwrap();
        assert!(a.is_success(), "{case}, p {p:?}: iterative+ {:?}", a.status);
    }
    for (name, m) in methods() {
        for p in p_perts {
            m(s, problem, p, &mut a);
        }
        for p in p_perts {
            let count = allocations(|| m(s, problem, p, &mut a));
            assert_eq!(count, 0, "{case}, {name} at p {p:?}: {count} allocations");
        }
    }
}

#[test]
fn the_thesis_example_replans_without_allocating() {
    let pr = thesis::Thesis::default();
    let nom = solve(&pr, &[1.0]);
    let mut s = Sensitivity::new(&pr, &[1.0], &nom, SensitivitySettings::default()).unwrap();
    // inside the admissible range, across its upper end (g2 enters), below it (g1 leaves)
    let perts = [vec![1.5], vec![2.5], vec![-1.5]];
    assert_no_allocation("thesis (2.1.28)", &pr, &mut s, &perts);
}

#[test]
fn the_pendulum_ocp_replans_without_allocating() {
    let pr = param_ocp::pendulum(50, 2.0, 1.0);
    let nom = solve(&pr, &param_ocp::P_NOM);
    let mut s =
        Sensitivity::new(&pr, &param_ocp::P_NOM, &nom, SensitivitySettings::default()).unwrap();
    // control bounds enter and leave the active set
    let perts = [vec![1.05, 1.0], vec![0.95, 1.1]];
    assert_no_allocation("pendulum N = 50", &pr, &mut s, &perts);
}

/// The twins of `sensitivity_dependent.rs` with six inactive rows (a compact working
/// matrix, whose refactorization screens the added rows) and without them: the removed
/// twin is deferred once and swaps in for the kept one. With and without the border.
#[test]
fn a_twin_swap_and_the_licq_screen_do_not_allocate() {
    let no_border = SensitivitySettings {
        max_low_rank_rows: 0,
        ..SensitivitySettings::default()
    };
    for settings in [SensitivitySettings::default(), no_border] {
        for inactive in [0, 6] {
            let pr = row_problem::twins(1.0, inactive);
            let mut nom = solve(&pr, &[1.0]);
            let total = nom.lambda[0] + nom.lambda[1];
            nom.lambda[0] = 0.7 * total;
            nom.lambda[1] = 0.3 * total;
            let mut s = Sensitivity::new(&pr, &[1.0], &nom, settings).unwrap();
            assert_eq!(s.active_set().dependent, vec![1]);
            let case = format!(
                "twins, {inactive} inactive rows, border {}",
                settings.max_low_rank_rows
            );
            assert_no_allocation(&case, &pr, &mut s, &[vec![1.1], vec![0.9]]);
        }
    }
}

/// The vertex of `sensitivity_dependent.rs`: a row spanned by the two active rows enters
/// by the dual ratio test's exchange.
#[test]
fn a_vertex_exchange_does_not_allocate() {
    let pr = row_problem::vertex(vec![3.0, 2.0], 0.5);
    let nom = solve(&pr, &[2.5]);
    let mut s = Sensitivity::new(&pr, &[2.5], &nom, SensitivitySettings::default()).unwrap();
    assert_no_allocation("vertex", &pr, &mut s, &[vec![1.9], vec![1.5]]);
}

/// The same vertex re-planned along the directional path (`IterativeStart::Auto` at a
/// vertex, and the explicit start) and from the first-order estimate, where two rows that
/// bind at once enter by exchanges (`exchange_surplus_added`: the first version allocated
/// its row list on each call; found by a review), with and without the border.
#[test]
fn vertex_paths_and_surplus_exchanges_do_not_allocate() {
    use bahn_nlp::sensitivity::IterativeStart;
    let inf = f64::INFINITY;
    let two_rows = row_problem::Gen::new(2, vec![3.0, 3.0])
        .row(vec![1.0, 0.0], 0.0, 0.0, vec![0.0; 2], -inf, 1.0)
        .row(vec![0.0, 1.0], 0.0, 0.0, vec![0.0; 2], -inf, 1.0)
        .row(vec![1.0, 2.0], -1.0, 0.0, vec![0.0; 2], -inf, 0.0)
        .row(vec![2.0, 1.0], -1.0, 0.0, vec![0.0; 2], -inf, 0.0);
    let vertex = row_problem::vertex(vec![3.0, 2.0], 0.5);
    for start in [
        IterativeStart::Auto,
        IterativeStart::Directional,
        IterativeStart::FirstOrder,
    ] {
        for border in [8, 0] {
            let settings = SensitivitySettings {
                iterative_start: start,
                max_low_rank_rows: border,
                ..SensitivitySettings::default()
            };
            let case = format!("{start:?}, border {border}");
            let nom = solve(&two_rows, &[3.5]);
            let mut s = Sensitivity::new(&two_rows, &[3.5], &nom, settings).unwrap();
            assert_no_allocation(&case, &two_rows, &mut s, &[vec![2.8], vec![2.9]]);
            let nom = solve(&vertex, &[2.5]);
            let mut s = Sensitivity::new(&vertex, &[2.5], &nom, settings).unwrap();
            assert_no_allocation(&case, &vertex, &mut s, &[vec![1.9], vec![1.5]]);
        }
    }
}

/// Allocations of a solve at `p` that stops after `iterations` iterations (cold, or warm
/// from the solution at `p_start`), after one such solve sized everything.
fn solve_allocations(
    problem: &dyn Problem,
    p: &[f64],
    p_start: &[f64],
    iterations: usize,
    warm: bool,
) -> u64 {
    let settings = Settings {
        max_iter: iterations,
        ..Settings::default()
    };
    let mut solver = Solver::new(problem, settings).unwrap();
    solver.set_parameters(p).unwrap();
    let start = WarmStart::from_result(&solve(problem, p_start), Some(1e-2));
    let mut run = || {
        let r = if warm {
            solver.solve_warm(problem, &start).unwrap()
        } else {
            solver.solve(problem)
        };
        assert_eq!(r.iterations, iterations);
    };
    run();
    allocations(run)
}

type SolveCase<'a> = (&'a str, &'a dyn Problem, Vec<f64>, Vec<f64>);

#[test]
fn the_interior_point_iterations_do_not_allocate() {
    let pendulum = param_ocp::pendulum(50, 2.0, 1.0);
    let thesis = thesis::Thesis::default();
    let twins = row_problem::twins(1.0, 6);
    // (name, problem, p, the parameters of the warm start's solution)
    let cases: [SolveCase; 3] = [
        (
            "pendulum N = 50",
            &pendulum,
            param_ocp::P_NOM.to_vec(),
            vec![1.05, 1.0],
        ),
        ("thesis (2.1.28)", &thesis, vec![1.0], vec![2.5]),
        ("twins", &twins, vec![1.0], vec![1.3]),
    ];
    for (case, problem, p, p_start) in cases {
        for warm in [false, true] {
            let few = solve_allocations(problem, &p, &p_start, 2, warm);
            let more = solve_allocations(problem, &p, &p_start, 4, warm);
            assert_eq!(
                few, more,
                "{case}, warm {warm}: 2 iterations {few}, 4 iterations {more}"
            );
        }
    }
}
