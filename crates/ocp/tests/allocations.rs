//! The planner's hot paths allocate nothing once sized: the SCARA4 problem's evaluations
//! (objective, gradient, constraints, Jacobian, Hessian, `Jᵀν`, the parametric derivatives —
//! what every interior-point iteration and every sensitivity step calls) and the re-plans of
//! its minimum-energy plan by iterative+ (Δx 0.80 → 0.78 and 0.76 m: rows enter the active
//! set, the compact working matrix and its LICQ screen) and the first-order estimate.
//! And a SCARA4 solve allocates nothing per interior-point iteration (its count does not
//! grow with the iterations). Counted by the global allocator of `allocation-counter` (the calling thread only).

#[path = "../../bspline/tests/common/allocations.rs"]
mod allocation_count;
use allocation_count::allocations;
use bahn_nlp::Problem;
use bahn_nlp::Settings;
use bahn_nlp::sensitivity::{Sensitivity, SensitivitySettings};
use bahn_ocp::scara4::{self, Variant};

fn problem(variant: Variant) -> bahn_ocp::SplineProblem {
    let model = scara4::model(concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots")).unwrap();
    scara4::problem(model, 0.80, variant).unwrap()
}

#[test]
fn the_scara4_evaluations_do_not_allocate() {
    let variants = [
        Variant::Energy { duration: 0.5 },
        Variant::Torque,
        Variant::Acceleration,
    ];
    for variant in variants {
        let pr = problem(variant);
        let (n, m) = (pr.num_variables(), pr.num_constraints());
        let p = pr.spec().parameters.clone();
        let mut w = vec![0.0; n];
        pr.initial_point(&mut w);
        let nnz_j = pr.jacobian_structure().len();
        let nnz_h = pr.hessian_structure().len();
        let (mut g, mut c, mut jv, mut hv) = (
            vec![0.0; n],
            vec![0.0; m],
            vec![0.0; nnz_j],
            vec![0.0; nnz_h],
        );
        let lambda: Vec<f64> = (0..m).map(|i| 0.1 + 0.01 * i as f64).collect();
        let mut jtv = vec![0.0; n];
        let np = p.len();
        let mut dfdp = vec![0.0; np];
        let mut dcdp = vec![0.0; pr.constraint_parameter_jacobian_structure().unwrap().len()];
        let mut mixed = vec![0.0; pr.lagrangian_mixed_hessian_structure().unwrap().len()];
        let mut run = || {
            std::hint::black_box(pr.objective(&w, &p));
            pr.gradient(&w, &p, &mut g);
            pr.constraints(&w, &p, &mut c);
            pr.jacobian_values(&w, &p, &mut jv);
            pr.hessian_values(&w, &p, 1.0, &lambda, &mut hv);
            assert!(pr.jacobian_transpose_product(&w, &p, &lambda, &mut jtv));
            pr.objective_parameter_gradient(&w, &p, &mut dfdp).unwrap();
            pr.constraint_parameter_jacobian_values(&w, &p, &mut dcdp)
                .unwrap();
            pr.lagrangian_mixed_hessian_values(&w, &p, 1.0, &lambda, &mut mixed)
                .unwrap();
        };
        run();
        let count = allocations(&mut run);
        assert_eq!(count, 0, "{variant:?}: {count} allocations");
    }
}

#[test]
fn replanning_the_minimum_energy_plan_does_not_allocate() {
    let pr = problem(Variant::Energy { duration: 0.5 });
    let p_nom = pr.spec().parameters.clone();
    let nom = pr.solver(Settings::default()).unwrap().solve(&pr);
    assert!(nom.status.is_success());
    let mut s = Sensitivity::new(&pr, &p_nom, &nom, SensitivitySettings::default()).unwrap();
    let mut a = s.new_approximation();
    let perts: Vec<[f64; 2]> = [0.78, 0.76, 0.805]
        .iter()
        .map(|&dx| [dx, p_nom[1]])
        .collect();
    for p in &perts {
        s.iterative_plus(&pr, p, &mut a).unwrap();
        assert!(a.is_success(), "Δx {}: {:?}", p[0], a.status);
    }
    for p in &perts {
        let count = allocations(|| s.iterative_plus(&pr, p, &mut a).unwrap());
        assert!(a.is_success(), "Δx {}: {:?}", p[0], a.status);
        assert_eq!(count, 0, "iterative+ at Δx {}: {count} allocations", p[0]);
        let count = allocations(|| s.first_order(&pr, p, &mut a).unwrap());
        assert_eq!(count, 0, "first order at Δx {}: {count} allocations", p[0]);
    }
}

#[test]
fn the_scara4_solve_iterations_do_not_allocate() {
    for variant in [Variant::Torque, Variant::Energy { duration: 0.5 }] {
        let pr = problem(variant);
        let count = |iterations: usize| {
            let settings = bahn_nlp::Settings {
                max_iter: iterations,
                ..Default::default()
            };
            let mut solver = pr.solver(settings).unwrap();
            let mut run = || assert_eq!(solver.solve(&pr).iterations, iterations);
            run();
            allocations(run)
        };
        let (few, more) = (count(3), count(8));
        assert_eq!(
            few, more,
            "{variant:?}: 3 iterations {few}, 8 iterations {more}"
        );
    }
}
