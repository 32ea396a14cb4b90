//! bahn-bspline benchmarks: a degree-3 curve with 20 control points and 4 columns (a 4-joint
//! trajectory). Compare with `benches/peers/scipy_bspline.py`, which times SciPy on the same
//! curve and the same parameters.

use bahn_bspline::{BSpline, KnotVector};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

/// The benchmark curve; the peer script builds the identical one.
fn curve() -> BSpline {
    let knots = KnotVector::open_uniform(3, 20).expect("valid knots");
    let ctrl: Vec<f64> = (0..80)
        .map(|i| ((i * 37 % 11) as f64 - 5.0) * 0.1)
        .collect();
    BSpline::new(knots, 4, ctrl).expect("valid curve")
}

fn grid() -> Vec<f64> {
    (0..1000).map(|i| i as f64 / 999.0).collect()
}

fn bench(c: &mut Criterion) {
    let curve = curve();
    let mut ws = curve.workspace();
    let mut out = [0.0; 16];
    let mut rows = [0.0; 16];
    let ts = grid();

    c.bench_function("bspline/value+3 derivatives, one parameter", |b| {
        let mut i = 0usize;
        b.iter(|| {
            let t = ts[i];
            i = if i + 1 == ts.len() { 0 } else { i + 1 };
            curve
                .derivatives_into(black_box(t), 3, &mut ws, &mut out)
                .expect("in domain");
            black_box(&out);
        })
    });

    c.bench_function(
        "bspline/control-point rows orders 0..3, one parameter",
        |b| {
            let mut i = 0usize;
            b.iter(|| {
                let t = ts[i];
                i = if i + 1 == ts.len() { 0 } else { i + 1 };
                let first = curve
                    .control_point_rows(black_box(t), 3, &mut ws, &mut rows)
                    .expect("in domain");
                black_box((first, &rows));
            })
        },
    );

    let mut grid_out = vec![0.0; ts.len() * 16];
    c.bench_function(
        "bspline/value+3 derivatives, grid of 1000 parameters",
        |b| {
            b.iter(|| {
                curve
                    .evaluate_grid_into(black_box(&ts), 3, &mut ws, &mut grid_out)
                    .expect("in domain");
                black_box(&grid_out);
            })
        },
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
