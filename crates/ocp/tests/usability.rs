//! Usability findings of a new user writing programs from the documentation alone: each test
//! fails on the code before its fix (see the commit).

use bahn_dynamics::DynamicModel;
use bahn_nlp::Problem;
use bahn_ocp::furuta::{self, StateTranscriptionChoice};
use bahn_ocp::*;

fn robots() -> &'static str {
    concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots")
}

fn furuta_model() -> DynamicModel {
    DynamicModel::from_urdf_file(
        format!("{}/furuta.urdf", robots()),
        "base_link",
        "pendulum_tip",
    )
    .unwrap()
}

fn no_panic<R>(what: &str, f: impl FnOnce() -> R) -> R {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(_) => panic!("{what} panicked"),
    }
}

/// `terminal_state` indexed the coefficients without a check: a short vector panicked.
#[test]
fn terminal_state_rejects_a_short_vector() {
    let p = furuta::boundary_value_problem(furuta_model()).unwrap();
    let n = p.num_variables();
    let short = vec![0.0; n - 1];
    let e = no_panic("terminal_state", || p.terminal_state(&short)).unwrap_err();
    assert_eq!(
        e,
        OcpError::DimensionMismatch {
            what: "coefficients",
            expected: n,
            got: n - 1
        }
    );
    assert!(p.terminal_state(&vec![0.0; n + 1]).is_err());
    // hanging at rest with zero input stays there
    let x = p.terminal_state(&vec![0.0; n]).unwrap();
    assert!((x[1] - std::f64::consts::PI).abs() < 1e-12, "{x:?}");
}

/// `furuta::resimulate_solution` indexed `w` without a check: a short vector panicked.
#[test]
fn resimulate_solution_rejects_a_short_vector() {
    let model = furuta_model();
    let sys = furuta::system(model.clone()).unwrap();
    for choice in [
        StateTranscriptionChoice::MultipleShooting,
        StateTranscriptionChoice::HermiteSimpson,
    ] {
        let p = furuta::swing_up_on_grid(model.clone(), choice, 10).unwrap();
        let n = p.num_variables();
        let short = vec![0.0; n / 2];
        let e = no_panic("resimulate_solution", || {
            furuta::resimulate_solution(&sys, &p, &short, 4)
        })
        .unwrap_err();
        assert!(
            matches!(e, OcpError::DimensionMismatch { expected, got, .. } if expected == n && got == n / 2),
            "{e:?}"
        );
        let x = furuta::resimulate_solution(&sys, &p, &vec![0.0; n], 4).unwrap();
        assert!((x[1] - std::f64::consts::PI).abs() < 1e-12, "{x:?}");
    }
}
