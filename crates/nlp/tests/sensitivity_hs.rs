//! Randomized, seeded: perturbed Hock–Schittkowski problems. The HS fixtures have
//! no parameters; [`Rhs`] adds one per constraint by shifting its value,
//! `g̃(w, p) = g(w) − p` within the original bounds (p_nom = 0, so the nominal
//! problem is the published one; ∂g̃/∂p = −I, ∂²L/∂w∂p = 0). For every fixture
//! with an inequality constraint: solve at p = 0, build the sensitivities,
//! perturb p randomly at several magnitudes (relative to 1 + |bound|), run
//! iterative+ and compare with a fresh exact solve at p_pert (warm-started from
//! the nominal solution, so it follows the same local solution). iterative+
//! must either return an admissible point whose objective matches the exact
//! solve within 1e-6 relative, or report failure — never an inadmissible (or
//! wrong) success. The measured success rate is asserted (with a small margin)
//! and every failure is listed with its reason.

#[path = "common/hs_set.rs"]
mod hs_set;

use bahn_nlp::dual::BlockProblem;
use bahn_nlp::sensitivity::{ApproximationStatus, Sensitivity, SensitivitySettings};
use bahn_nlp::{NlpError, Problem, Settings, Solver, WarmStart};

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

/// An HS problem with its constraint right-hand sides as parameters.
struct Rhs<'a> {
    inner: &'a BlockProblem,
}

impl Problem for Rhs<'_> {
    fn num_variables(&self) -> usize {
        self.inner.num_variables()
    }
    fn num_constraints(&self) -> usize {
        self.inner.num_constraints()
    }
    fn num_parameters(&self) -> usize {
        self.inner.num_constraints()
    }
    fn bounds(&self, wl: &mut [f64], wu: &mut [f64], gl: &mut [f64], gu: &mut [f64]) {
        self.inner.bounds(wl, wu, gl, gu)
    }
    fn initial_point(&self, w: &mut [f64]) {
        self.inner.initial_point(w)
    }
    fn objective(&self, w: &[f64], _p: &[f64]) -> f64 {
        self.inner.objective(w, &[])
    }
    fn gradient(&self, w: &[f64], _p: &[f64], g: &mut [f64]) {
        self.inner.gradient(w, &[], g)
    }
    fn constraints(&self, w: &[f64], p: &[f64], g: &mut [f64]) {
        self.inner.constraints(w, &[], g);
        for (gi, pi) in g.iter_mut().zip(p) {
            *gi -= pi;
        }
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        self.inner.jacobian_structure()
    }
    fn jacobian_values(&self, w: &[f64], _p: &[f64], v: &mut [f64]) {
        self.inner.jacobian_values(w, &[], v)
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        self.inner.hessian_structure()
    }
    fn hessian_values(&self, w: &[f64], _p: &[f64], s: f64, l: &[f64], v: &mut [f64]) {
        self.inner.hessian_values(w, &[], s, l, v)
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
        Ok((0..self.num_constraints()).map(|i| (i, i)).collect())
    }
    fn constraint_parameter_jacobian_values(
        &self,
        _w: &[f64],
        _p: &[f64],
        v: &mut [f64],
    ) -> Result<(), NlpError> {
        v.fill(-1.0);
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
fn perturbed_hock_schittkowski_problems() {
    let settings = Settings {
        tol: 1e-10,
        ..Default::default()
    };
    let mut rng = Lcg(420_261_214);
    let (mut problems, mut cases, mut ok, mut changed) = (0, 0, 0, 0);
    let mut skipped = vec![];
    let mut failures = vec![];
    let mut reference_limited = vec![];
    for fx in hs_set::fixtures() {
        if fx.name == "hs013" {
            // LICQ fails at the solution (a cusp): no multipliers exist there, the
            // interior-point reference itself only reaches f to ~violation^(1/3)
            // (see hock_schittkowski.rs), so it is no reference for 1e-6.
            skipped.push("hs013: LICQ fails at the solution, no reliable reference".into());
            continue;
        }
        let pr = Rhs { inner: &fx.problem };
        let (n, m) = (pr.num_variables(), pr.num_constraints());
        let (mut wl, mut wu, mut gl, mut gu) =
            (vec![0.0; n], vec![0.0; n], vec![0.0; m], vec![0.0; m]);
        pr.bounds(&mut wl, &mut wu, &mut gl, &mut gu);
        if !(0..m).any(|i| gl[i] < gu[i]) {
            continue; // no inequality constraint
        }
        let p0 = vec![0.0; m];
        let mut solver = Solver::new(&pr, settings.clone()).unwrap();
        solver.set_parameters(&p0).unwrap();
        let nom = solver.solve(&pr);
        if !nom.status.is_success() {
            skipped.push(format!("{}: nominal solve {:?}", fx.name, nom.status));
            continue;
        }
        let mut s = match Sensitivity::new(&pr, &p0, &nom, SensitivitySettings::default()) {
            Ok(s) => s,
            Err(e) => {
                skipped.push(format!("{}: {e}", fx.name));
                continue;
            }
        };
        problems += 1;
        let ws = WarmStart::from_result(&nom, None);
        let mut a = s.new_approximation();
        for mag in [1e-3, 1e-2, 1e-1] {
            for _ in 0..3 {
                let pp: Vec<f64> = (0..m)
                    .map(|i| {
                        let b = if gu[i].is_finite() { gu[i] } else { gl[i] };
                        mag * (1.0 + b.abs()) * rng.next()
                    })
                    .collect();
                solver.set_parameters(&pp).unwrap();
                let ex = solver.solve_warm(&pr, &ws).unwrap();
                if !ex.status.is_success() {
                    skipped.push(format!(
                        "{} |Δp| {mag:e}: reference solve {:?}",
                        fx.name, ex.status
                    ));
                    continue;
                }
                cases += 1;
                s.iterative_plus(&pr, &pp, &mut a).unwrap();
                if a.is_success() {
                    // never an inadmissible success ...
                    assert!(a.admissible, "{}: {a:?}", fx.name);
                    // ... nor a wrong one. The reference may sit up to its bound
                    // relaxation outside a constraint and gain Σ |λᵢ| violationᵢ in
                    // f from it (badly scaled problems, e.g. hs072 with λ ~ 1e5):
                    // a larger f by at most twice that counts as a match within
                    // the reference's accuracy and is listed.
                    let f = pr.objective(&a.w, &pp);
                    let mut g = vec![0.0; m];
                    pr.constraints(&ex.w, &pp, &mut g);
                    let gain: f64 = (0..m)
                        .map(|i| ex.lambda[i].abs() * (g[i] - gu[i]).max(gl[i] - g[i]).max(0.0))
                        .sum();
                    let d = f - ex.objective;
                    let within = d.abs() <= 1e-6 * (1.0 + ex.objective.abs());
                    if !within {
                        assert!(
                            d > 0.0 && d <= 2.0 * gain,
                            "{} |Δp| {mag:e}: iterative+ f {f} vs exact {} (reference gain {gain:e})",
                            fx.name,
                            ex.objective
                        );
                        reference_limited.push(format!(
                            "{} |Δp| {mag:e}: f {f} vs exact {} (relative {:.1e}; the reference's infeasibility gains {gain:.1e})",
                            fx.name,
                            ex.objective,
                            d / (1.0 + ex.objective.abs())
                        ));
                    }
                    ok += 1;
                    if a.active_set_changes > 0 {
                        changed += 1;
                    }
                } else {
                    assert_ne!(a.status, ApproximationStatus::Converged);
                    failures.push(format!(
                        "{} |Δp| {mag:e}: {:?} after {} iterations, {} active-set changes, violation {:.1e}",
                        fx.name, a.status, a.iterations, a.active_set_changes, a.max_violation
                    ));
                }
            }
        }
    }
    println!(
        "iterative+ on {cases} perturbations of {problems} HS problems: {ok} admissible and optimal ({changed} with active-set changes)"
    );
    println!("failures ({}):", failures.len());
    for f in &failures {
        println!("  {f}");
    }
    println!(
        "matches only within the reference's accuracy ({}):",
        reference_limited.len()
    );
    for f in &reference_limited {
        println!("  {f}");
    }
    println!("skipped ({}):", skipped.len());
    for f in &skipped {
        println!("  {f}");
    }
    assert!(problems >= 15, "too few HS problems: {problems}");
    assert!(changed >= 8, "too few active-set changes: {changed}");
    // measured: 310 of 310 on 35 problems; one hs072 case matches only within the
    // reference's accuracy. hs118's solutions are vertices: its rows that bind after a
    // perturbation are spanned exactly by the active ones and enter by an exchange (305
    // before it, 304 with the border's pivot floor alone). Before the second attempt from
    // the directional homotopy (`IterativeStart::Auto`) 307: hs072 at one large
    // perturbation (the iteration limit) and hs116 at two (many simultaneous active-set
    // changes: a singular KKT matrix) were reported as failures.
    assert!(ok >= 309, "{ok} of {cases} succeed (measured 310)");
}
