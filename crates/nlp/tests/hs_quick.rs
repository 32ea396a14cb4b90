//! Quick HS071 smoke test with the iteration log.
mod common;
use bahn_nlp::{Settings, Solver};
use common::*;

#[test]
fn hs071_quick() {
    let bp = nlp!(
        4,
        [1.0, 5.0, 5.0, 1.0],
        [1.0; 4],
        [5.0; 4],
        |x| x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2],
        [
            (25.0, INF, |x| x[0] * x[1] * x[2] * x[3]),
            (40.0, 40.0, |x| x[0] * x[0]
                + x[1] * x[1]
                + x[2] * x[2]
                + x[3] * x[3])
        ]
    );
    let mut s = Solver::new(
        &bp,
        Settings {
            print_log: true,
            ..Default::default()
        },
    )
    .unwrap();
    let r = s.solve(&bp);
    println!(
        "{:?} {} {:?} it {}",
        r.status, r.objective, r.w, r.iterations
    );
    assert!((r.objective - 17.0140173).abs() < 1e-6);
}
