//! The thesis' Table 2.1, computed: the parametric example (2.1.28) solved at
//! p_nom = 1 and approximated at p_pert = 2.5 (where g2 enters the active set) by
//! every method, with the constraint values at each result and whether it is
//! admissible. Run with `cargo run --release -p bahn-nlp --example table_2_1`.

#[path = "../tests/common/thesis.rs"]
mod thesis;

use std::time::{Duration, Instant};

use bahn_nlp::sensitivity::{Approximation, Sensitivity, SensitivitySettings};
use bahn_nlp::{Settings, Solver, WarmStart};

fn mean_time<F: FnMut()>(mut f: F) -> Duration {
    f();
    let mut reps = 0u32;
    let t = Instant::now();
    while t.elapsed() < Duration::from_millis(100) || reps < 3 {
        f();
        reps += 1;
    }
    t.elapsed() / reps
}

fn row(name: &str, w: &[f64], l: &[f64], g: &[f64], admissible: bool, t: Duration) {
    println!(
        "| {name:<12} | ({:7.4}, {:7.4}) | ({:8.4}, {:8.4}) | ({:8.4}, {:8.4}) | {:<10} | {:9.3} |",
        w[0],
        w[1],
        l[0],
        l[1],
        g[0],
        g[1],
        if admissible { "yes" } else { "NO" },
        t.as_secs_f64() * 1e6
    );
}

fn main() {
    let pr = thesis::Thesis::default();
    let (p_nom, p_pert) = (1.0, 2.5);
    let mut solver = Solver::new(&pr, Settings::default()).unwrap();
    solver.set_parameters(&[p_nom]).unwrap();
    let nominal = solver.solve(&pr);
    let mut s = Sensitivity::new(&pr, &[p_nom], &nominal, SensitivitySettings::default()).unwrap();
    let range = s.admissible_ranges()[0];
    println!(
        "p_nom = {p_nom}: w = ({:.4}, {:.4}), λ = ({:.4}, {:.4}); dw/dp = ({:.4}, {:.4}), dλ/dp = ({:.4}, {:.4})",
        nominal.w[0],
        nominal.w[1],
        nominal.lambda[0],
        nominal.lambda[1],
        s.dw_dp(0)[0],
        s.dw_dp(0)[1],
        s.dlambda_dp(0)[0],
        s.dlambda_dp(0)[1]
    );
    println!(
        "admissible range of p: [{}, {}] (lower end: {:?}, upper end: {:?})\n",
        range.lower, range.upper, range.lower_limit, range.upper_limit
    );
    println!("p_pert = {p_pert}, time in µs (mean of repeated calls):\n");
    println!(
        "| method       | w                  | λ                    | g                    | admissible | t [µs]    |"
    );
    println!(
        "|--------------|--------------------|----------------------|----------------------|------------|-----------|"
    );
    // exact, cold and warm-started
    solver.set_parameters(&[p_pert]).unwrap();
    let e = solver.solve(&pr);
    let t = mean_time(|| {
        solver.solve(&pr);
    });
    let admissible = |g: &[f64]| g.iter().all(|&v| v <= 1e-8);
    row(
        "exact",
        &e.w,
        &e.lambda,
        &e.constraint_values,
        admissible(&e.constraint_values),
        t,
    );
    let ws = WarmStart {
        w: nominal.w.clone(),
        lambda: Some(nominal.lambda.clone()),
        ..Default::default()
    };
    let ew = solver.solve_warm(&pr, &ws).unwrap();
    let t = mean_time(|| {
        solver.solve_warm(&pr, &ws).unwrap();
    });
    row(
        "exact (warm)",
        &ew.w,
        &ew.lambda,
        &ew.constraint_values,
        admissible(&ew.constraint_values),
        t,
    );
    type M = fn(&mut Sensitivity, &thesis::Thesis, &[f64], &mut Approximation);
    let methods: [(&str, M); 5] = [
        ("first-order", |s, p, q, a| s.first_order(p, q, a).unwrap()),
        ("directional", |s, p, q, a| s.directional(p, q, a).unwrap()),
        ("QP", |s, p, q, a| s.qp(p, q, a).unwrap()),
        ("iterative", |s, p, q, a| s.iterative(p, q, a).unwrap()),
        ("iterative+", |s, p, q, a| {
            s.iterative_plus(p, q, a).unwrap()
        }),
    ];
    let mut a = s.new_approximation();
    for (name, m) in methods {
        m(&mut s, &pr, &[p_pert], &mut a);
        let t = mean_time(|| m(&mut s, &pr, &[p_pert], &mut a));
        row(name, &a.w, &a.lambda, &a.constraint_values, a.admissible, t);
    }
}
