//! bahn-nlp benchmarks: HS071, the Hock–Schittkowski set (total and per problem),
//! the scalable pendulum OCP for N = 50, 200, 1000 (time per solve and per
//! iteration), and a comparison with clarabel on the convex QPs of the set at the
//! same tolerance. A summary table (iterations, µs per solve and per iteration) is
//! printed before the criterion runs.

#[path = "../../crates/nlp/tests/common/hs_set.rs"]
mod hs_set;
#[path = "../../crates/nlp/tests/common/ocp.rs"]
mod ocp;

use std::hint::black_box;
use std::time::{Duration, Instant};

use bahn_nlp::{Problem, Settings, SolveStatus, Solver};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SupportedConeT};
use criterion::{Criterion, criterion_group, criterion_main};

/// Problems that do not reach the published optimum (see the HS test for reasons).
const EXCEPTIONS: &[&str] = &["hs013", "hs016", "hs020", "hs044"];

fn mean_time<F: FnMut()>(mut f: F) -> Duration {
    f();
    let mut reps = 0u32;
    let t = Instant::now();
    while t.elapsed() < Duration::from_millis(200) || reps < 3 {
        f();
        reps += 1;
    }
    t.elapsed() / reps
}

/// A convex QP of the set in clarabel form: ½xᵀPx + qᵀx + c0, A x + s = b, s ∈ cones.
struct Qp {
    p: CscMatrix<f64>,
    q: Vec<f64>,
    c0: f64,
    a: CscMatrix<f64>,
    b: Vec<f64>,
    cones: Vec<SupportedConeT<f64>>,
}

/// Extracts the (constant) QP data from a problem by evaluating its derivatives at 0.
fn to_clarabel(problem: &dyn Problem) -> Qp {
    let n = problem.num_variables();
    let m = problem.num_constraints();
    let zero = vec![0.0; n];
    let c0 = problem.objective(&zero, &[]);
    let mut q = vec![0.0; n];
    problem.gradient(&zero, &[], &mut q);
    let hs = problem.hessian_structure();
    let mut hv = vec![0.0; hs.len()];
    problem.hessian_values(&zero, &[], 1.0, &vec![0.0; m], &mut hv);
    let (mut pi, mut pj, mut pv) = (vec![], vec![], vec![]);
    for (k, &(r, c)) in hs.iter().enumerate() {
        // clarabel takes the upper triangle
        let (r, c) = if r <= c { (r, c) } else { (c, r) };
        pi.push(r);
        pj.push(c);
        pv.push(hv[k]);
    }
    let p = CscMatrix::new_from_triplets(n, n, pi, pj, pv);
    let mut wl = vec![0.0; n];
    let mut wu = vec![0.0; n];
    let mut gl = vec![0.0; m];
    let mut gu = vec![0.0; m];
    problem.bounds(&mut wl, &mut wu, &mut gl, &mut gu);
    let mut g0 = vec![0.0; m];
    problem.constraints(&zero, &[], &mut g0);
    let js = problem.jacobian_structure();
    let mut jv = vec![0.0; js.len()];
    problem.jacobian_values(&zero, &[], &mut jv);
    let mut rows: Vec<Vec<(usize, f64)>> = vec![vec![]; m];
    for (k, &(r, c)) in js.iter().enumerate() {
        rows[r].push((c, jv[k]));
    }
    // equalities first (zero cone), then inequalities (nonnegative cone)
    let (mut ai, mut aj, mut av, mut b) = (vec![], vec![], vec![], vec![]);
    let mut row = 0;
    for i in 0..m {
        if gl[i] == gu[i] {
            for &(c, v) in &rows[i] {
                ai.push(row);
                aj.push(c);
                av.push(v);
            }
            b.push(gl[i] - g0[i]);
            row += 1;
        }
    }
    let n_eq = row;
    let mut push_ineq = |coefs: &[(usize, f64)], sign: f64, rhs: f64, row: &mut usize| {
        // sign · (a x) ≤ rhs
        for &(c, v) in coefs {
            ai.push(*row);
            aj.push(c);
            av.push(sign * v);
        }
        b.push(rhs);
        *row += 1;
    };
    for i in 0..m {
        if gl[i] != gu[i] {
            if gu[i].is_finite() {
                push_ineq(&rows[i], 1.0, gu[i] - g0[i], &mut row);
            }
            if gl[i].is_finite() {
                push_ineq(&rows[i], -1.0, -(gl[i] - g0[i]), &mut row);
            }
        }
    }
    for j in 0..n {
        if wu[j].is_finite() {
            push_ineq(&[(j, 1.0)], 1.0, wu[j], &mut row);
        }
        if wl[j].is_finite() {
            push_ineq(&[(j, 1.0)], -1.0, -wl[j], &mut row);
        }
    }
    let a = CscMatrix::new_from_triplets(row, n, ai, aj, av);
    let mut cones = vec![];
    if n_eq > 0 {
        cones.push(SupportedConeT::ZeroConeT(n_eq));
    }
    if row > n_eq {
        cones.push(SupportedConeT::NonnegativeConeT(row - n_eq));
    }
    Qp {
        p,
        q,
        c0,
        a,
        b,
        cones,
    }
}

fn clarabel_solve(qp: &Qp) -> (f64, u32, bool) {
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-8)
        .tol_gap_rel(1e-8)
        .tol_feas(1e-8)
        .build()
        .unwrap();
    let mut solver = DefaultSolver::new(&qp.p, &qp.q, &qp.a, &qp.b, &qp.cones, settings).unwrap();
    solver.solve();
    let ok = matches!(
        solver.solution.status,
        clarabel::solver::SolverStatus::Solved
    );
    (
        solver.solution.obj_val + qp.c0,
        solver.solution.iterations,
        ok,
    )
}

fn summary() {
    println!("\n== bahn-nlp summary (mean of repeated solves, this machine) ==");
    let hs71 = hs_set::hs071();
    let mut s = Solver::new(&hs71.problem, Settings::default()).unwrap();
    let r = s.solve(&hs71.problem);
    let t = mean_time(|| {
        black_box(s.solve(&hs71.problem));
    });
    println!(
        "hs071: {:?}, {} iterations, {:.1} µs/solve, {:.1} µs/iteration",
        r.status,
        r.iterations,
        t.as_secs_f64() * 1e6,
        t.as_secs_f64() * 1e6 / r.iterations as f64
    );
    println!("\n| N | n | m | iterations | ms/solve | µs/iteration | µs/iteration/N |");
    println!("|---|---|---|---|---|---|---|");
    for n_st in [50, 200, 1000] {
        let p = ocp::pendulum(n_st);
        let mut s = Solver::new(&p, Settings::default()).unwrap();
        let r = s.solve(&p);
        assert_eq!(r.status, SolveStatus::Solved);
        let t = mean_time(|| {
            black_box(s.solve(&p));
        });
        let per_it = t.as_secs_f64() * 1e6 / r.iterations as f64;
        println!(
            "| {n_st} | {} | {} | {} | {:.3} | {:.1} | {:.3} |",
            p.num_variables(),
            p.num_constraints(),
            r.iterations,
            t.as_secs_f64() * 1e3,
            per_it,
            per_it / n_st as f64
        );
    }
    println!(
        "\n| problem | bahn-nlp iters | bahn-nlp µs | bahn-nlp f | clarabel iters | clarabel µs | clarabel f |"
    );
    println!("|---|---|---|---|---|---|---|");
    for fx in hs_set::fixtures().iter().filter(|f| f.convex_qp) {
        let mut s = Solver::new(&fx.problem, Settings::default()).unwrap();
        let r = s.solve(&fx.problem);
        let tb = mean_time(|| {
            black_box(s.solve(&fx.problem));
        });
        let qp = to_clarabel(&fx.problem);
        let (fc, ic, okc) = clarabel_solve(&qp);
        let tc = mean_time(|| {
            black_box(clarabel_solve(&qp));
        });
        println!(
            "| {} | {} | {:.1} | {:.8} | {}{} | {:.1} | {:.8} |",
            fx.name,
            r.iterations,
            tb.as_secs_f64() * 1e6,
            r.objective,
            ic,
            if okc { "" } else { " (not solved)" },
            tc.as_secs_f64() * 1e6,
            fc
        );
    }
    let mut total = 0usize;
    let mut count = 0usize;
    let all = hs_set::fixtures();
    let mut solvers: Vec<_> = all
        .iter()
        .filter(|f| !EXCEPTIONS.contains(&f.name))
        .map(|f| (f, Solver::new(&f.problem, Settings::default()).unwrap()))
        .collect();
    for (f, s) in solvers.iter_mut() {
        total += s.solve(&f.problem).iterations;
        count += 1;
    }
    let t = mean_time(|| {
        for (f, s) in solvers.iter_mut() {
            black_box(s.solve(&f.problem));
        }
    });
    println!(
        "\nHS set ({count} problems at the published optimum): {total} iterations in total, {:.2} ms for the whole set\n",
        t.as_secs_f64() * 1e3
    );
}

fn benches(c: &mut Criterion) {
    summary();

    let hs71 = hs_set::hs071();
    let mut g = c.benchmark_group("nlp/hs071");
    let mut s = Solver::new(&hs71.problem, Settings::default()).unwrap();
    g.bench_function("solve", |b| b.iter(|| black_box(s.solve(&hs71.problem))));
    g.bench_function("new_and_solve", |b| {
        b.iter(|| {
            let mut s = Solver::new(&hs71.problem, Settings::default()).unwrap();
            black_box(s.solve(&hs71.problem))
        })
    });
    g.finish();

    let all = hs_set::fixtures();
    let mut g = c.benchmark_group("nlp/hs_set");
    let mut solvers: Vec<_> = all
        .iter()
        .filter(|f| !EXCEPTIONS.contains(&f.name))
        .map(|f| (f, Solver::new(&f.problem, Settings::default()).unwrap()))
        .collect();
    g.bench_function("total", |b| {
        b.iter(|| {
            for (f, s) in solvers.iter_mut() {
                black_box(s.solve(&f.problem));
            }
        })
    });
    for (f, s) in solvers.iter_mut() {
        g.bench_function(f.name, |b| b.iter(|| black_box(s.solve(&f.problem))));
    }
    g.finish();

    let mut g = c.benchmark_group("nlp/ocp_pendulum");
    for n_st in [50, 200, 1000] {
        let p = ocp::pendulum(n_st);
        let mut s = Solver::new(&p, Settings::default()).unwrap();
        g.bench_function(format!("N={n_st}"), |b| b.iter(|| black_box(s.solve(&p))));
    }
    g.finish();

    let mut g = c.benchmark_group("nlp/convex_qp_vs_clarabel");
    for fx in all.iter().filter(|f| f.convex_qp) {
        let mut s = Solver::new(&fx.problem, Settings::default()).unwrap();
        g.bench_function(format!("{}/bahn-nlp", fx.name), |b| {
            b.iter(|| black_box(s.solve(&fx.problem)))
        });
        let qp = to_clarabel(&fx.problem);
        g.bench_function(format!("{}/clarabel", fx.name), |b| {
            b.iter(|| black_box(clarabel_solve(&qp)))
        });
    }
    g.finish();
}

criterion_group! {
    name = nlp;
    config = Criterion::default().sample_size(20).warm_up_time(Duration::from_millis(300)).measurement_time(Duration::from_secs(1));
    targets = benches
}
criterion_main!(nlp);
