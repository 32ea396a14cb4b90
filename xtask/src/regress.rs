//! `cargo xtask regress`: the worked-example regression suite.
//!
//! Every case computes one figure with the library and compares it with an independent
//! reference (a closed form, a published value or reference data). The table goes to stdout,
//! the same rows as JSON to `target/regress/results.json`; any failing case makes the command
//! exit non-zero. Later layers add their cases here.

use bahn_bspline::{
    ArcLength, ArcLengthSettings, BSpline, ConstrainedApproximation, KnotVector, TimeScaled,
    arc_length_parameterization, interpolate,
};
use serde_json::json;
use std::path::PathBuf;

/// One row of the suite.
pub struct Row {
    pub case: String,
    pub figure: &'static str,
    pub value: f64,
    pub reference: f64,
    /// Absolute deviation |value − reference|.
    pub deviation: f64,
    /// Largest admissible deviation.
    pub tolerance: f64,
    /// Further figures of the case (iterations, solve time, verifier result, …) for the JSON.
    pub details: serde_json::Value,
}

impl Row {
    pub fn new(
        case: impl Into<String>,
        figure: &'static str,
        value: f64,
        reference: f64,
        tolerance: f64,
    ) -> Self {
        Self {
            case: case.into(),
            figure,
            value,
            reference,
            deviation: (value - reference).abs(),
            tolerance,
            details: serde_json::Value::Null,
        }
    }

    /// The row with further figures for the JSON.
    pub fn with_details(mut self, details: serde_json::Value) -> Self {
        self.details = details;
        self
    }

    pub fn pass(&self) -> bool {
        self.deviation <= self.tolerance
    }
}

type CaseFn = fn() -> Result<Vec<Row>, String>;

/// All cases, bottom layer first.
const CASES: &[(&str, CaseFn)] = &[
    ("bspline/scipy", bspline_scipy),
    ("bspline/arc-length", bspline_arc_length),
    ("bspline/approximation", bspline_approximation),
    ("bspline/time-scaling", bspline_time_scaling),
    ("bspline/refinement", bspline_refinement),
    (
        "nlp/thesis-2.1.28",
        crate::regress_upper::nlp_thesis_example,
    ),
    ("nlp/hs071", crate::regress_upper::nlp_hs071),
    (
        "kinematics/scara4",
        crate::regress_upper::kinematics_scara4_tip,
    ),
    (
        "kinematics/pinocchio",
        crate::regress_upper::kinematics_pinocchio_panda,
    ),
    (
        "dynamics/pinocchio",
        crate::regress_upper::dynamics_pinocchio_panda,
    ),
    (
        "dynamics/pendulum",
        crate::regress_upper::dynamics_pendulum_period,
    ),
    ("ocp/scara4-conveyor", crate::regress_ocp::scara4_conveyor),
    (
        "ocp/ur5e-point-to-point",
        crate::regress_ocp::ur5e_point_to_point,
    ),
    (
        "ocp/iiwa14-point-to-point",
        crate::regress_ocp::iiwa14_point_to_point,
    ),
    ("ocp/furuta-swing-up", crate::regress_ocp::furuta_swing_up),
];

/// Runs `cases`: their rows, and an error per case that failed or gave no row (a case that
/// compares nothing must not pass).
fn run_cases(cases: &[(&str, CaseFn)]) -> (Vec<Row>, Vec<String>) {
    let mut rows = Vec::new();
    let mut errors = Vec::new();
    for (name, case) in cases {
        match case() {
            Ok(r) if r.is_empty() => errors.push(format!("{name}: the case gave no row")),
            Ok(mut r) => rows.append(&mut r),
            Err(e) => errors.push(format!("{name}: {e}")),
        }
    }
    (rows, errors)
}

/// The cases whose names contain one of `filters` (all cases without filters); an error
/// when a filter matches no case, so that a typo does not pass by comparing nothing.
fn select_cases(filters: &[String]) -> Result<Vec<(&'static str, CaseFn)>, String> {
    if filters.is_empty() {
        return Ok(CASES.to_vec());
    }
    if let Some(f) = filters
        .iter()
        .find(|f| !CASES.iter().any(|(name, _)| name.contains(f.as_str())))
    {
        let names: Vec<_> = CASES.iter().map(|(name, _)| *name).collect();
        return Err(format!(
            "no regression case matches `{f}` (cases: {})",
            names.join(", ")
        ));
    }
    Ok(CASES
        .iter()
        .filter(|(name, _)| filters.iter().any(|f| name.contains(f.as_str())))
        .copied()
        .collect())
}

/// Runs the cases selected by `filters` (substrings of case names, e.g. `ocp/ur5e`; all
/// cases without), prints the table and writes `target/regress/results.json`.
pub fn run(filters: &[String]) -> Result<(), String> {
    let cases = select_cases(filters)?;
    let (rows, errors) = run_cases(&cases);
    print_table(&rows);
    write_json(&rows, &errors)?;
    let failed = rows.iter().filter(|r| !r.pass()).count();
    for e in &errors {
        eprintln!("regress: case error: {e}");
    }
    println!(
        "\nregress: {} passed, {} failed{}",
        rows.len() - failed,
        failed + errors.len(),
        if errors.is_empty() {
            String::new()
        } else {
            format!(" ({} case errors)", errors.len())
        }
    );
    if failed + errors.len() > 0 {
        Err("regression suite failed".into())
    } else {
        Ok(())
    }
}

fn print_table(rows: &[Row]) {
    println!(
        "{:<24} {:<46} {:>22} {:>22} {:>10} {:>5}",
        "case", "figure", "value", "reference", "deviation", "pass"
    );
    for r in rows {
        println!(
            "{:<24} {:<46} {:>22.15e} {:>22.15e} {:>10.2e} {:>5}",
            r.case,
            r.figure,
            r.value,
            r.reference,
            r.deviation,
            if r.pass() { "yes" } else { "NO" }
        );
    }
}

fn write_json(rows: &[Row], errors: &[String]) -> Result<(), String> {
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target"));
    let dir = target.join("regress");
    std::fs::create_dir_all(&dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let json: Vec<_> = rows
        .iter()
        .map(|r| {
            json!({
                "case": r.case, "figure": r.figure, "value": r.value, "reference": r.reference, "details": r.details,
                "deviation": r.deviation, "tolerance": r.tolerance, "pass": r.pass()
            })
        })
        // A case that ended in an error has no rows: one failing entry each, so that the file
        // does not read as a complete, passing suite.
        .chain(
            errors
                .iter()
                .map(|e| json!({ "case": e.split(':').next(), "error": e, "pass": false })),
        )
        .collect();
    let path = dir.join("results.json");
    let dir = dir.canonicalize().unwrap_or(dir);
    let text = serde_json::to_string_pretty(&json).map_err(|e| e.to_string())?;
    std::fs::write(&path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    println!(
        "\nregress: rows written to {}",
        dir.join("results.json").display()
    );
    Ok(())
}

pub fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// The larger of two deviations, NaN when either is NaN. `f64::max` returns the other operand
/// for a NaN, so a `worst = worst.max(d)` fold would report a NaN result as a zero deviation
/// and the row would pass.
pub fn worse(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// The numbers of the JSON array `v` (`what` names it in the error): an error when it is
/// missing, empty or holds anything but numbers, so that a renamed key or a `null` entry of a
/// reference file cannot shrink a comparison to nothing.
pub fn numbers(v: &serde_json::Value, what: &str) -> Result<Vec<f64>, String> {
    let list = v
        .as_array()
        .ok_or_else(|| format!("reference `{what}` is missing or not an array"))?;
    if list.is_empty() {
        return Err(format!("reference `{what}` is empty"));
    }
    list.iter()
        .map(|x| {
            x.as_f64()
                .ok_or_else(|| format!("reference `{what}` holds a non-number: {x}"))
        })
        .collect()
}

/// An error unless the computed and the reference figures have the same length (a zip over
/// them would silently compare only the shorter one).
pub fn same_len(what: &str, got: usize, want: usize) -> Result<(), String> {
    if got == want {
        Ok(())
    } else {
        Err(format!(
            "{what}: {got} computed values against {want} reference values"
        ))
    }
}

/// Worst deviation from SciPy's `BSpline` over the committed fixture (values and all
/// derivatives, scaled by the magnitude of each order).
fn bspline_scipy() -> Result<Vec<Row>, String> {
    let text = include_str!("../../crates/bspline/tests/fixtures/scipy_bspline.json");
    let fixture: serde_json::Value = serde_json::from_str(text).map_err(err)?;
    let mut worst = 0.0f64;
    let cases = fixture["cases"].as_array().ok_or("fixture has no cases")?;
    if cases.is_empty() {
        return Err("fixture has no cases".into());
    }
    for case in cases {
        let degree = case["degree"].as_u64().ok_or("degree")? as usize;
        let dim = case["dim"].as_u64().ok_or("dim")? as usize;
        let max_order = case["max_order"].as_u64().ok_or("max_order")? as usize;
        let kv = KnotVector::new(numbers(&case["knots"], "knots")?, degree).map_err(err)?;
        let curve = BSpline::new(kv, dim, numbers(&case["control_points"], "control_points")?)
            .map_err(err)?;
        let mut ws = curve.workspace();
        let mut out = vec![0.0; (max_order + 1) * dim];
        let values = case["values"].as_array().ok_or("values")?;
        let params = numbers(&case["params"], "params")?;
        same_len("scipy params", params.len(), values.len())?;
        for (t, expected) in params.iter().zip(values) {
            let expected = numbers(expected, "values")?;
            same_len("scipy derivatives", out.len(), expected.len())?;
            curve
                .derivatives_into(*t, max_order, &mut ws, &mut out)
                .map_err(err)?;
            for (i, (got, want)) in out.iter().zip(&expected).enumerate() {
                let order = i / dim;
                let scale = 1.0
                    + expected[order * dim..(order + 1) * dim]
                        .iter()
                        .fold(0.0f64, |m, v| m.max(v.abs()));
                worst = worse(worst, (got - want).abs() / scale);
            }
        }
    }
    Ok(vec![Row::new(
        "bspline/scipy",
        "worst scaled deviation from scipy BSpline",
        worst,
        0.0,
        1e-11,
    )])
}

/// A cubic interpolant of a circle arc of radius `r` and angle `phi` at `n` Greville points.
fn circle_arc(r: f64, phi: f64, n: usize) -> Result<BSpline, String> {
    let kv = KnotVector::open_uniform(3, n).map_err(err)?;
    let g = kv.greville();
    let pts: Vec<f64> = g
        .iter()
        .flat_map(|&t| [r * (phi * t).cos(), r * (phi * t).sin()])
        .collect();
    interpolate(kv, &g, &pts, 2).map_err(err)
}

fn bspline_arc_length() -> Result<Vec<Row>, String> {
    let mut rows = Vec::new();
    // Straight line (0,0) → (3,4) with non-uniform speed: length 5.
    let line = BSpline::new(
        KnotVector::open_uniform(2, 3).map_err(err)?,
        2,
        vec![0.0, 0.0, 0.3, 0.4, 3.0, 4.0],
    )
    .map_err(err)?;
    rows.push(Row::new(
        "bspline/arc-length",
        "straight line length [m]",
        ArcLength::new(&line, 1e-12).map_err(err)?.total(),
        5.0,
        1e-12,
    ));
    // Parabola (t, t²), t ∈ [−1, 2]: closed-form antiderivative.
    let parabola = BSpline::new(
        KnotVector::open_uniform_on(2, 3, -1.0, 2.0).map_err(err)?,
        2,
        vec![-1.0, 1.0, 0.5, -2.0, 2.0, 4.0],
    )
    .map_err(err)?;
    let anti = |x: f64| 0.5 * x * (1.0 + 4.0 * x * x).sqrt() + 0.25 * (2.0 * x).asinh();
    rows.push(Row::new(
        "bspline/arc-length",
        "parabola (t, t^2) length on [-1, 2]",
        ArcLength::new(&parabola, 1e-13).map_err(err)?.total(),
        anti(2.0) - anti(-1.0),
        1e-12,
    ));
    // Circle arc r = 0.7, φ = 2 rad (cubic interpolant, 200 points): r·φ.
    let arc = circle_arc(0.7, 2.0, 200)?;
    rows.push(Row::new(
        "bspline/arc-length",
        "circle arc r=0.7 phi=2 length (r*phi)",
        ArcLength::new(&arc, 1e-12).map_err(err)?.total(),
        1.4,
        1e-8,
    ));
    // Arc-length parameterization t̂(l) of a quarter-ish arc: worst |t̂(l(t)) − t|.
    let arc = circle_arc(1.0, 1.5, 8)?;
    let length = ArcLength::new(&arc, 1e-12).map_err(err)?;
    let settings = ArcLengthSettings {
        degree: 3,
        n_control_points: 30,
        intermediate_points: 10,
        tolerance: 1e-12,
    };
    let t_hat = arc_length_parameterization(&arc, &settings).map_err(err)?;
    let mut worst = 0.0f64;
    for i in 0..=200 {
        let t = i as f64 / 200.0;
        let back = t_hat
            .evaluate(length.length_at(t).map_err(err)?)
            .map_err(err)?[0];
        worst = worse(worst, (back - t).abs());
    }
    rows.push(Row::new(
        "bspline/arc-length",
        "worst |t_hat(l(t)) - t| (Algorithm 4)",
        worst,
        0.0,
        1e-7,
    ));
    Ok(rows)
}

fn bspline_approximation() -> Result<Vec<Row>, String> {
    // Rest-to-rest cubic through 0 → 1 with zero end velocities: 3t² − 2t³, value 0.5 at 0.5.
    let mut fit = ConstrainedApproximation::new(KnotVector::open_uniform(3, 4).map_err(err)?, 1)
        .map_err(err)?;
    fit.constrain(0.0, &[0.0])
        .map_err(err)?
        .constrain(1.0, &[1.0])
        .map_err(err)?;
    fit.constrain_derivative(0.0, 1, &[0.0])
        .map_err(err)?
        .constrain_derivative(1.0, 1, &[0.0])
        .map_err(err)?;
    let c = fit.solve().map_err(err)?;
    let mut rows = vec![Row::new(
        "bspline/approximation",
        "rest-to-rest cubic q(0.25) (3t^2-2t^3)",
        c.evaluate(0.25).map_err(err)?[0],
        3.0 * 0.0625 - 2.0 * 0.015625,
        1e-13,
    )];
    // Noisy least-squares fit with point and derivative constraints: worst constraint residual.
    let mut fit = ConstrainedApproximation::new(
        KnotVector::open_uniform_on(4, 12, 0.0, 3.0).map_err(err)?,
        2,
    )
    .map_err(err)?;
    for i in 0..=90 {
        let t = 3.0 * i as f64 / 90.0;
        fit.fit(t, &[t.sin() + 0.01 * (7.0 * t).cos(), t * t])
            .map_err(err)?;
    }
    let constraints: [(f64, usize, [f64; 2]); 5] = [
        (0.0, 0, [0.1, -0.2]),
        (3.0, 0, [0.2, 9.5]),
        (1.7, 0, [1.0, 3.0]),
        (0.0, 1, [1.0, 0.0]),
        (3.0, 2, [0.0, 2.0]),
    ];
    for (t, k, z) in constraints {
        fit.constrain_derivative(t, k, &z).map_err(err)?;
    }
    let c = fit.solve().map_err(err)?;
    let mut worst = 0.0f64;
    for (t, k, z) in constraints {
        let d = c.derivatives(t, k).map_err(err)?;
        for j in 0..2 {
            worst = worse(worst, (d[k * 2 + j] - z[j]).abs());
        }
    }
    rows.push(Row::new(
        "bspline/approximation",
        "worst equality-constraint residual (2.2.11)",
        worst,
        0.0,
        1e-10,
    ));
    Ok(rows)
}

fn bspline_time_scaling() -> Result<Vec<Row>, String> {
    // q(t) = c(t/T) with c(τ) = τ² (Bézier 0, 0, 1): q''(t) = 2/T², ∂q''/∂T at fixed τ = −4/T³.
    let c = BSpline::new(
        KnotVector::open_uniform(2, 3).map_err(err)?,
        1,
        vec![0.0, 0.0, 1.0],
    )
    .map_err(err)?;
    let duration = 1.6;
    let traj = TimeScaled::new(&c, duration).map_err(err)?;
    let mut ws = c.workspace();
    let (mut q, mut dq) = ([0.0; 3], [0.0; 3]);
    traj.at_normalized_into(0.4, 2, &mut ws, &mut q, &mut dq)
        .map_err(err)?;
    Ok(vec![
        Row::new(
            "bspline/time-scaling",
            "q''(t) of c(tau)=tau^2 over T=1.6 s",
            q[2],
            2.0 / duration.powi(2),
            1e-14,
        ),
        Row::new(
            "bspline/time-scaling",
            "d q''/dT at fixed tau",
            dq[2],
            -4.0 / duration.powi(3),
            1e-14,
        ),
    ])
}

fn bspline_refinement() -> Result<Vec<Row>, String> {
    let kv = KnotVector::new(
        vec![0.0, 0.0, 0.0, 0.0, 0.25, 0.5, 0.5, 0.9, 1.0, 1.0, 1.0, 1.0],
        3,
    )
    .map_err(err)?;
    let ctrl: Vec<f64> = (0..24).map(|i| (i as f64 * 1.3).sin() * 2.0).collect();
    let c = BSpline::new(kv, 3, ctrl).map_err(err)?;
    let inserted = c
        .insert_knot(0.3, 2)
        .map_err(err)?
        .insert_knot(0.5, 1)
        .map_err(err)?;
    let elevated = c.elevate_degree(2).map_err(err)?;
    let (mut worst_ins, mut worst_elev) = (0.0f64, 0.0f64);
    for i in 0..=500 {
        let t = i as f64 / 500.0;
        let q = c.evaluate(t).map_err(err)?;
        let qi = inserted.evaluate(t).map_err(err)?;
        let qe = elevated.evaluate(t).map_err(err)?;
        for j in 0..3 {
            worst_ins = worse(worst_ins, (q[j] - qi[j]).abs());
            worst_elev = worse(worst_elev, (q[j] - qe[j]).abs());
        }
    }
    Ok(vec![
        Row::new(
            "bspline/refinement",
            "knot insertion: worst curve change",
            worst_ins,
            0.0,
            1e-13,
        ),
        Row::new(
            "bspline/refinement",
            "degree elevation +2: worst curve change",
            worst_elev,
            0.0,
            1e-11,
        ),
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_case_without_rows_is_an_error() {
        let empty: CaseFn = || Ok(Vec::new());
        let failing: CaseFn = || Err("no reference".into());
        let (rows, errors) = run_cases(&[("empty", empty), ("failing", failing)]);
        assert!(rows.is_empty());
        assert_eq!(errors.len(), 2, "{errors:?}");
        assert!(errors[0].starts_with("empty: ") && errors[1].starts_with("failing: "));
    }

    #[test]
    fn case_filters_select_by_substring_and_reject_typos() {
        assert_eq!(select_cases(&[]).unwrap().len(), CASES.len());
        let ocp = select_cases(&["ocp/".into()]).unwrap();
        assert_eq!(ocp.len(), 4);
        assert!(ocp.iter().all(|(name, _)| name.starts_with("ocp/")));
        let two = select_cases(&["ur5e".into(), "hs071".into()]).unwrap();
        let names: Vec<_> = two.iter().map(|(name, _)| *name).collect();
        assert_eq!(names, ["nlp/hs071", "ocp/ur5e-point-to-point"]);
        let typo = select_cases(&["ocp/ur5".into(), "ocp/scara5".into()]).unwrap_err();
        assert!(typo.contains("`ocp/scara5`"), "{typo}");
    }

    #[test]
    fn a_nan_deviation_is_no_pass() {
        // `f64::max` drops the NaN; `worse` keeps it, and a NaN row fails.
        assert_eq!(0.0f64.max(f64::NAN), 0.0);
        assert!(worse(0.0, f64::NAN).is_nan());
        assert!(worse(f64::NAN, 1.0).is_nan());
        assert_eq!(worse(1.0, 2.0), 2.0);
        let nan_fold = [0.1, f64::NAN, 0.2].iter().fold(0.0, |w, &d| worse(w, d));
        assert!(!Row::new("c", "f", nan_fold, 0.0, 1.0).pass());
    }

    #[test]
    fn reference_arrays_must_be_complete_numbers() {
        let v = serde_json::json!({ "a": [1.0, 2.0], "b": [1.0, null], "c": [] });
        assert_eq!(numbers(&v["a"], "a").unwrap(), vec![1.0, 2.0]);
        assert!(numbers(&v["b"], "b").is_err());
        assert!(numbers(&v["c"], "c").is_err());
        assert!(numbers(&v["missing"], "missing").is_err());
        assert!(same_len("x", 7, 7).is_ok());
        assert!(same_len("x", 7, 6).is_err());
    }
}
