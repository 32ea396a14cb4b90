//! Randomized, seeded: strictly convex QPs min ½wᵀQw + cᵀw s.t. A w − B p ≤ b,
//! −1 ≤ w₀ ≤ 1, with perturbed right-hand sides. iterative+ must either return an
//! admissible point whose objective matches a fresh exact solve within 1e-6
//! relative, or report failure — never an inadmissible success. The QP
//! approximation (clarabel on the quadratic model) is the problem itself here:
//! it must match the exact solve on every instance.

use bahn_nlp::sensitivity::{ApproximationStatus, Sensitivity, SensitivitySettings};
use bahn_nlp::{NlpError, Problem, Settings, Solver};

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

struct Qp {
    n: usize,
    m: usize,
    q: Vec<f64>, // dense n×n, row-major
    c: Vec<f64>,
    a: Vec<f64>, // m×n
    b: Vec<f64>,
    bp: Vec<f64>, // m×2
}

impl Qp {
    fn random(rng: &mut Lcg, n: usize, m: usize) -> Self {
        let l: Vec<f64> = (0..n * n).map(|_| rng.next()).collect();
        let mut q = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                q[i * n + j] = (0..n).map(|k| l[k * n + i] * l[k * n + j]).sum::<f64>();
            }
            q[i * n + i] += 0.5;
        }
        Qp {
            n,
            m,
            q,
            c: (0..n).map(|_| 3.0 * rng.next()).collect(),
            a: (0..m * n).map(|_| rng.next()).collect(),
            b: (0..m).map(|_| 0.2 + 0.5 * rng.next().abs()).collect(),
            bp: (0..m * 2).map(|_| rng.next()).collect(),
        }
    }
}

impl Problem for Qp {
    fn num_variables(&self) -> usize {
        self.n
    }
    fn num_constraints(&self) -> usize {
        self.m
    }
    fn num_parameters(&self) -> usize {
        2
    }
    fn bounds(&self, wl: &mut [f64], wu: &mut [f64], gl: &mut [f64], gu: &mut [f64]) {
        wl.fill(f64::NEG_INFINITY);
        wu.fill(f64::INFINITY);
        wl[0] = -1.0;
        wu[0] = 1.0;
        gl.fill(f64::NEG_INFINITY);
        gu.copy_from_slice(&self.b);
    }
    fn initial_point(&self, w: &mut [f64]) {
        w.fill(0.0);
    }
    fn objective(&self, w: &[f64], _p: &[f64]) -> f64 {
        let n = self.n;
        let mut f = 0.0;
        for i in 0..n {
            f += self.c[i] * w[i];
            for j in 0..n {
                f += 0.5 * w[i] * self.q[i * n + j] * w[j];
            }
        }
        f
    }
    fn gradient(&self, w: &[f64], _p: &[f64], g: &mut [f64]) {
        let n = self.n;
        for i in 0..n {
            g[i] = self.c[i] + (0..n).map(|j| self.q[i * n + j] * w[j]).sum::<f64>();
        }
    }
    fn constraints(&self, w: &[f64], p: &[f64], g: &mut [f64]) {
        for r in 0..self.m {
            g[r] = (0..self.n)
                .map(|j| self.a[r * self.n + j] * w[j])
                .sum::<f64>()
                - self.bp[2 * r] * p[0]
                - self.bp[2 * r + 1] * p[1];
        }
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        (0..self.m)
            .flat_map(|r| (0..self.n).map(move |j| (r, j)))
            .collect()
    }
    fn jacobian_values(&self, _w: &[f64], _p: &[f64], v: &mut [f64]) {
        v.copy_from_slice(&self.a);
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        (0..self.n)
            .flat_map(|i| (0..=i).map(move |j| (i, j)))
            .collect()
    }
    fn hessian_values(&self, _w: &[f64], _p: &[f64], s: f64, _l: &[f64], v: &mut [f64]) {
        let mut k = 0;
        for i in 0..self.n {
            for j in 0..=i {
                v[k] = s * self.q[i * self.n + j];
                k += 1;
            }
        }
    }
    fn objective_parameter_gradient(
        &self,
        _w: &[f64],
        _p: &[f64],
        out: &mut [f64],
    ) -> Result<(), NlpError> {
        out.fill(0.0);
        Ok(())
    }
    fn constraint_parameter_jacobian_structure(&self) -> Result<Vec<(usize, usize)>, NlpError> {
        Ok((0..self.m).flat_map(|r| [(r, 0), (r, 1)]).collect())
    }
    fn constraint_parameter_jacobian_values(
        &self,
        _w: &[f64],
        _p: &[f64],
        v: &mut [f64],
    ) -> Result<(), NlpError> {
        for (k, x) in v.iter_mut().enumerate() {
            *x = -self.bp[k];
        }
        Ok(())
    }
    fn lagrangian_mixed_hessian_structure(&self) -> Result<Vec<(usize, usize)>, NlpError> {
        Ok(vec![])
    }
    fn lagrangian_mixed_hessian_values(
        &self,
        _w: &[f64],
        _p: &[f64],
        _s: f64,
        _l: &[f64],
        _v: &mut [f64],
    ) -> Result<(), NlpError> {
        Ok(())
    }
}

#[test]
fn random_convex_qps_with_perturbed_right_hand_sides() {
    let mut rng = Lcg(20261214);
    let (mut cases, mut ok, mut changed, mut skipped, mut qp_ok) = (0, 0, 0, 0, 0);
    let mut failures = vec![];
    while cases < 200 {
        let qp = Qp::random(&mut rng, 8, 12);
        let p_pert = [0.5 * rng.next(), 0.5 * rng.next()];
        let mut solver = Solver::new(&qp, Settings::default()).unwrap();
        solver.set_parameters(&[0.0, 0.0]).unwrap();
        let nom = solver.solve(&qp);
        solver.set_parameters(&p_pert).unwrap();
        let ex = solver.solve(&qp);
        if !nom.status.is_success() || !ex.status.is_success() {
            skipped += 1; // infeasible instance: no reference
            continue;
        }
        cases += 1;
        let mut s = match Sensitivity::new(&qp, &[0.0, 0.0], &nom, SensitivitySettings::default()) {
            Ok(s) => s,
            Err(e) => {
                failures.push(format!("case {cases}: nominal: {e}"));
                continue;
            }
        };
        let mut a = s.new_approximation();
        // the QP model is the problem: exact
        s.qp(&qp, &p_pert, &mut a).unwrap();
        let f = qp.objective(&a.w, &p_pert);
        if a.is_success() && (f - ex.objective).abs() <= 1e-6 * (1.0 + ex.objective.abs()) {
            qp_ok += 1;
        } else {
            failures.push(format!(
                "case {cases}: QP {:?}, admissible {}, f {f} vs exact {}",
                a.status, a.admissible, ex.objective
            ));
        }
        s.iterative_plus(&qp, &p_pert, &mut a).unwrap();
        if a.is_success() {
            // never an inadmissible success, and the objective of the exact solve
            assert!(a.admissible && a.max_violation <= 1e-8 * 2.0);
            let f = qp.objective(&a.w, &p_pert);
            assert!(
                (f - ex.objective).abs() <= 1e-6 * (1.0 + ex.objective.abs()),
                "case {cases}: f {f} vs exact {}",
                ex.objective
            );
            ok += 1;
            if a.active_set_changes > 0 {
                changed += 1;
            }
        } else {
            assert_ne!(a.status, ApproximationStatus::Converged);
            failures.push(format!(
                "case {cases}: {:?}, violation {:.1e}",
                a.status, a.max_violation
            ));
        }
    }
    println!(
        "iterative+ on {cases} random convex QPs ({skipped} infeasible instances skipped): {ok} admissible and optimal ({changed} with active-set changes); QP approximation exact on {qp_ok}; failures: {failures:?}"
    );
    assert!(
        changed >= 50,
        "too few active-set changes to be a test: {changed}"
    );
    assert_eq!(qp_ok, cases, "QP approximation: failures {failures:?}");
    // measured: 200 of 200 (199 before the second attempt of `IterativeStart::Auto` from
    // the directional homotopy: case 185 ended at the iteration limit)
    assert!(
        ok >= 199,
        "success rate {ok}/{cases}; failures {failures:?}"
    );
}
