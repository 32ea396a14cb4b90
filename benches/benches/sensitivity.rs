//! bahn-nlp sensitivity benchmarks: time per approximation (first-order,
//! directional, QP, iterative, iterative+) vs a fresh exact solve at the same
//! perturbed parameters, cold (problem start point) and warm-started (nominal
//! primal-dual solution), in the same run. Problems: the thesis example (2.1.28)
//! at p = 1 → 2.5 (the active set changes) and the parametric pendulum OCP for
//! N = 50, 200 at p = (1, 1) → (1.05, 1) (control bounds enter and leave the
//! active set), and the SCARA4 conveyor pick's minimum-energy plan (T = 0.5 s)
//! re-planned from Δx = 0.80 m to 0.78 m (two active-set changes), and the same plan refined
//! until it verifies, re-planned to 0.76 m, and the minimum-time plan with motor-torque
//! limits (a vertex) re-planned to 0.81 m and 0.78 m. A summary table
//! with the ratios is printed before the criterion runs (paired timing: rounds of
//! alternating batches of the cold solve, the warm solve and the method, the fastest batch
//! of each and the median per-round ratio), with each result's distance
//! `|w − w_ref|∞` to a tight exact solve (tol 1e-11) at p_pert, so that the methods
//! compare at their accuracy, not only their time.

#[path = "../../crates/nlp/tests/common/param_ocp.rs"]
mod param_ocp;
#[path = "../../crates/nlp/tests/common/thesis.rs"]
mod thesis;

use std::hint::black_box;
use std::time::{Duration, Instant};

use bahn_nlp::sensitivity::{Approximation, Sensitivity, SensitivityError, SensitivitySettings};
use bahn_nlp::{Problem, Settings, SolveResult, Solver, WarmStart};
use criterion::{Criterion, criterion_group, criterion_main};

/// Mean time per call of `f` over a batch of at least `budget` (and 2 calls).
fn batch_time<F: FnMut()>(f: &mut F, budget: Duration) -> Duration {
    let mut reps = 0u32;
    let t = Instant::now();
    while t.elapsed() < budget || reps < 2 {
        f();
        reps += 1;
    }
    t.elapsed() / reps
}

/// Rounds of the paired timing.
const ROUNDS: usize = 9;

/// `ROUNDS` rounds of one batch each of the cold solve, the warm solve and `method`, in
/// turn, so that all three see the same machine load: the fastest batch of each (µs per
/// call) and the medians of the per-round ratios cold/method and warm/method. On the
/// shared machine the load changes within seconds; timing the three one after the other
/// gave ratios off by 2× in both directions between runs.
fn paired<A: FnMut(), B: FnMut(), C: FnMut()>(
    mut cold: A,
    mut warm: B,
    mut method: C,
) -> ([f64; 3], f64, f64) {
    cold();
    warm();
    method();
    let budget = Duration::from_millis(25);
    let mut best = [f64::INFINITY; 3];
    let (mut rc, mut rw) = (Vec::new(), Vec::new());
    for _ in 0..ROUNDS {
        let tc = batch_time(&mut cold, budget).as_secs_f64();
        let tw = batch_time(&mut warm, budget).as_secs_f64();
        let tm = batch_time(&mut method, budget).as_secs_f64();
        for (b, t) in best.iter_mut().zip([tc, tw, tm]) {
            *b = b.min(t);
        }
        rc.push(tc / tm);
        rw.push(tw / tm);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    (best.map(|t| t * 1e6), median(&mut rc), median(&mut rw))
}

struct Case<P: Problem> {
    name: String,
    problem: P,
    p_nom: Vec<f64>,
    p_pert: Vec<f64>,
    /// Tolerance of the nominal solve (the solver's default but for the minimum-time plan,
    /// whose active set only a tight solve identifies).
    nominal_tol: f64,
}

/// The primal-dual warm start of `Sensitivity::exact_warm` (its barrier included).
fn warm(r: &SolveResult) -> WarmStart {
    WarmStart::from_result(r, Some(SensitivitySettings::default().exact_warm_mu))
}

type Method =
    fn(&mut Sensitivity, &dyn Problem, &[f64], &mut Approximation) -> Result<(), SensitivityError>;

fn methods() -> [(&'static str, Method); 5] {
    [
        ("first-order", |s, p, q, a| s.first_order(p, q, a)),
        ("directional", |s, p, q, a| s.directional(p, q, a)),
        // the QP model is checked for convexity on the first call (cached); a nonconvex
        // model is an error, and the method is left out
        ("QP", |s, p, q, a| s.qp(p, q, a)),
        ("iterative", |s, p, q, a| s.iterative(p, q, a)),
        ("iterative+", |s, p, q, a| s.iterative_plus(p, q, a)),
    ]
}

fn setup<P: Problem>(c: &Case<P>) -> (Solver, SolveResult, Sensitivity) {
    let settings = Settings {
        tol: c.nominal_tol,
        ..Settings::default()
    };
    let mut solver = Solver::new(&c.problem, settings).unwrap();
    solver.set_parameters(&c.p_nom).unwrap();
    let nom = solver.solve(&c.problem);
    assert!(nom.status.is_success());
    let s = Sensitivity::new(&c.problem, &c.p_nom, &nom, SensitivitySettings::default()).unwrap();
    // the baselines solve at the default tolerance
    let mut solver = Solver::new(&c.problem, Settings::default()).unwrap();
    solver.set_parameters(&c.p_pert).unwrap();
    (solver, nom, s)
}

/// `maxᵢ |aᵢ − bᵢ|`.
fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

fn summary<P: Problem>(c: &Case<P>) {
    let (mut solver, nom, mut s) = setup(c);
    let tight = Settings {
        tol: 1e-11,
        max_iter: 500,
        ..Default::default()
    };
    let mut reference = Solver::new(&c.problem, tight).unwrap();
    reference.set_parameters(&c.p_pert).unwrap();
    let w_ref = reference.solve(&c.problem).w;
    let ws = warm(&nom);
    let pr: &dyn Problem = &c.problem;
    let cold = solver.solve(pr);
    let wr = solver.solve_warm(pr, &ws).unwrap();
    println!("\n== {} ==", c.name);
    println!(
        "exact cold: {} it, |w − w_ref| {:.1e}; exact warm: {} it, |w − w_ref| {:.1e}",
        cold.iterations,
        max_diff(&cold.w, &w_ref),
        wr.iterations,
        max_diff(&wr.w, &w_ref)
    );
    println!(
        "| method | µs | cold µs | warm µs | vs cold | vs warm | admissible | max violation | |w − w_ref| | iterations | active-set changes | factorizations |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut a = s.new_approximation();
    for (name, m) in methods() {
        if let Err(e) = m(&mut s, pr, &c.p_pert, &mut a) {
            println!("| {name} | — ({e}) | | | | | | | | | | |");
            continue;
        }
        // the solver is shared by the two baselines (they run one after the other)
        let solver = std::cell::RefCell::new(&mut solver);
        let ([t_cold, t_warm, t], r_cold, r_warm) = paired(
            || {
                black_box(solver.borrow_mut().solve(pr));
            },
            || {
                black_box(solver.borrow_mut().solve_warm(pr, &ws).unwrap());
            },
            || m(&mut s, pr, &c.p_pert, black_box(&mut a)).unwrap(),
        );
        println!(
            "| {name} | {t:.2} | {t_cold:.1} | {t_warm:.1} | {r_cold:.1}× | {r_warm:.1}× | {} | {:.1e} | {:.1e} | {} | {} | {} |",
            a.admissible,
            a.max_violation,
            max_diff(&a.w, &w_ref),
            a.iterations,
            a.active_set_changes,
            a.factorizations
        );
    }
}

fn bench_case<P: Problem>(cr: &mut Criterion, c: &Case<P>) {
    let (mut solver, nom, mut s) = setup(c);
    let ws = warm(&nom);
    let pr: &dyn Problem = &c.problem;
    let mut g = cr.benchmark_group(format!("sensitivity/{}", c.name));
    g.bench_function("exact_cold", |b| b.iter(|| black_box(solver.solve(pr))));
    g.bench_function("exact_warm", |b| {
        b.iter(|| black_box(solver.solve_warm(pr, &ws).unwrap()))
    });
    let mut a = s.new_approximation();
    for (name, m) in methods() {
        if m(&mut s, pr, &c.p_pert, &mut a).is_err() {
            continue;
        }
        g.bench_function(name, |b| {
            b.iter(|| m(&mut s, pr, &c.p_pert, black_box(&mut a)).unwrap())
        });
    }
    g.finish();
}

fn scara4_energy() -> Case<bahn_ocp::SplineProblem> {
    let model = bahn_ocp::scara4::model(concat!(env!("CARGO_MANIFEST_DIR"), "/../robots"))
        .expect("SCARA4 model");
    let problem = bahn_ocp::scara4::problem(
        model,
        0.80,
        bahn_ocp::scara4::Variant::Energy { duration: 0.5 },
    )
    .expect("SCARA4 problem");
    let p_nom = problem.spec().parameters.clone();
    let p_pert = vec![0.78, p_nom[1]];
    Case {
        name: "scara4_energy_dx0.80_to_0.78".into(),
        problem,
        p_nom,
        p_pert,
        nominal_tol: Settings::default().tol,
    }
}

/// The same pick from the plan refined until it verifies (its check points cluster around
/// the motor-torque peaks), re-planned from Δx = 0.80 m to 0.76 m (rows of neighbouring
/// check points enter the active set together).
fn scara4_energy_refined() -> Case<bahn_ocp::SplineProblem> {
    let nominal = scara4_energy();
    let result = nominal
        .problem
        .solver(Settings::default())
        .expect("solver")
        .solve(&nominal.problem);
    let plan = bahn_ocp::refine_admissible(nominal.problem, result, &Default::default())
        .expect("refinement");
    assert!(plan.is_admissible());
    Case {
        name: "scara4_energy_refined_dx0.80_to_0.76".into(),
        problem: plan.problem,
        p_nom: nominal.p_nom.clone(),
        p_pert: vec![0.76, nominal.p_nom[1]],
        nominal_tol: Settings::default().tol,
    }
}

/// The minimum-time plan with motor-torque limits, from a tight nominal solve (1e-12: at
/// the default tolerance `Sensitivity::new` reports SOSC violated), a vertex (69 active rows
/// for 69 variables) whose admissible range is [0.79986, 0.80060] m: re-planned to
/// `dx` (the directional path to 0.81 m crosses 7 vertices, to 0.78 m 57).
fn scara4_min_time_torque(dx: f64) -> Case<bahn_ocp::SplineProblem> {
    let model = bahn_ocp::scara4::model(concat!(env!("CARGO_MANIFEST_DIR"), "/../robots"))
        .expect("SCARA4 model");
    let problem = bahn_ocp::scara4::problem(model, 0.80, bahn_ocp::scara4::Variant::Torque)
        .expect("SCARA4 problem");
    let p_nom = problem.spec().parameters.clone();
    let p_pert = vec![dx, p_nom[1]];
    Case {
        name: format!("scara4_min_time_torque_dx0.80_to_{dx:.2}"),
        problem,
        p_nom,
        p_pert,
        nominal_tol: 1e-12,
    }
}

fn benches(cr: &mut Criterion) {
    let th = Case {
        name: "thesis_2.1.28".into(),
        problem: thesis::Thesis::default(),
        p_nom: vec![1.0],
        p_pert: vec![2.5],
        nominal_tol: Settings::default().tol,
    };
    let ocps: Vec<_> = [50, 200]
        .into_iter()
        .map(|n| Case {
            name: format!("pendulum_N={n}"),
            problem: param_ocp::pendulum(n, 2.0, 1.0),
            p_nom: param_ocp::P_NOM.to_vec(),
            p_pert: vec![1.05, 1.0],
            nominal_tol: Settings::default().tol,
        })
        .collect();
    let scara = scara4_energy();
    let scara_refined = scara4_energy_refined();
    let min_time = [scara4_min_time_torque(0.81), scara4_min_time_torque(0.78)];
    summary(&th);
    for c in &ocps {
        summary(c);
    }
    summary(&scara);
    summary(&scara_refined);
    for c in &min_time {
        summary(c);
    }
    bench_case(cr, &th);
    for c in &ocps {
        bench_case(cr, c);
    }
    bench_case(cr, &scara);
    bench_case(cr, &scara_refined);
    for c in &min_time {
        bench_case(cr, c);
    }
}

criterion_group! {
    name = sensitivity;
    config = Criterion::default().sample_size(20).warm_up_time(Duration::from_millis(300)).measurement_time(Duration::from_secs(1));
    targets = benches
}
criterion_main!(sensitivity);
