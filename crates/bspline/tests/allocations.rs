//! The hot-path evaluations allocate nothing once their `Workspace` is made: value, all
//! derivatives up to the degree, de Boor, grids and the control-point rows, for degrees on
//! the stack arrays (≤ 5) and above them (the reusable basis scratch). Counted by the
//! global allocator of `allocation-counter` (the calling thread only).

#[path = "common/allocations.rs"]
mod allocation_count;
use allocation_count::allocations;
use bahn_bspline::{BSpline, KnotVector};

#[test]
fn curve_evaluations_do_not_allocate() {
    for degree in [1, 3, 5, 7] {
        let (ncp, dim) = (degree + 6, 3);
        let knots = KnotVector::open_uniform_on(degree, ncp, 0.0, 2.0).unwrap();
        let ctrl: Vec<f64> = (0..ncp * dim).map(|i| (0.37 * i as f64).sin()).collect();
        let curve = BSpline::new(knots, dim, ctrl).unwrap();
        let mut ws = curve.workspace();
        let (mut value, mut ders) = (vec![0.0; dim], vec![0.0; (degree + 1) * dim]);
        let ts: Vec<f64> = (0..50).map(|i| 2.0 * i as f64 / 49.0).collect();
        let mut grid = vec![0.0; ts.len() * 2 * dim];
        let (mut weights, mut rows) = (
            vec![0.0; degree + 1],
            vec![0.0; (degree + 1) * (degree + 1)],
        );
        let mut run = || {
            for &t in &ts {
                curve.evaluate_into(t, &mut ws, &mut value).unwrap();
                curve
                    .derivatives_into(t, degree, &mut ws, &mut ders)
                    .unwrap();
                curve.de_boor_into(t, &mut ws, &mut value).unwrap();
                curve
                    .control_point_row(t, 1, &mut ws, &mut weights)
                    .unwrap();
                curve
                    .control_point_rows(t, degree, &mut ws, &mut rows)
                    .unwrap();
            }
            curve
                .evaluate_grid_into(&ts, 1, &mut ws, &mut grid)
                .unwrap();
        };
        run();
        let count = allocations(&mut run);
        assert_eq!(count, 0, "degree {degree}: {count} allocations");
    }
}
