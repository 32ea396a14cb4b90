//! The thesis example (2.1.28) with exact parametric derivatives:
//! min (w1+1)² + (w2−2)² s.t. g1 = −w1 + p ≤ 0, g2 = 2w1 + w2 − 6 ≤ 0,
//! optionally with duplicated (scaled) copies of g1 or g2 to violate LICQ.
#![allow(dead_code)]

use bahn_nlp::{NlpError, Problem};

/// `dup_g1`/`dup_g2`: append `2 g1 ≤ 0` / `2 g2 ≤ 0` (linearly dependent rows);
/// `g1_scale`: g1 multiplied by this factor (1 when `None`), the same constraint in other
/// units.
#[derive(Clone, Copy, Default)]
pub struct Thesis {
    pub dup_g1: bool,
    pub dup_g2: bool,
    pub g1_scale: Option<f64>,
}

type Row = (f64, f64, f64, f64);

impl Thesis {
    /// The rows (a0, a1, ap, b) of a0 w1 + a1 w2 + ap p + b ≤ 0, without
    /// allocating (the callbacks run in the timed loops of the benchmarks).
    fn rows(&self) -> impl Iterator<Item = Row> {
        let k = self.g1_scale.unwrap_or(1.0);
        let all: [Option<Row>; 4] = [
            Some((-k, 0.0, k, 0.0)),
            Some((2.0, 1.0, 0.0, -6.0)),
            self.dup_g1.then_some((-2.0, 0.0, 2.0, 0.0)),
            self.dup_g2.then_some((4.0, 2.0, 0.0, -12.0)),
        ];
        all.into_iter().flatten()
    }
}

impl Problem for Thesis {
    fn num_variables(&self) -> usize {
        2
    }
    fn num_constraints(&self) -> usize {
        self.rows().count()
    }
    fn num_parameters(&self) -> usize {
        1
    }
    fn bounds(&self, wl: &mut [f64], wu: &mut [f64], gl: &mut [f64], gu: &mut [f64]) {
        wl.fill(f64::NEG_INFINITY);
        wu.fill(f64::INFINITY);
        gl.fill(f64::NEG_INFINITY);
        gu.fill(0.0);
    }
    fn initial_point(&self, w: &mut [f64]) {
        w.fill(0.0);
    }
    fn objective(&self, w: &[f64], _p: &[f64]) -> f64 {
        (w[0] + 1.0).powi(2) + (w[1] - 2.0).powi(2)
    }
    fn gradient(&self, w: &[f64], _p: &[f64], g: &mut [f64]) {
        g[0] = 2.0 * (w[0] + 1.0);
        g[1] = 2.0 * (w[1] - 2.0);
    }
    #[inline]
    fn constraints(&self, w: &[f64], p: &[f64], g: &mut [f64]) {
        for (i, (a0, a1, ap, b)) in self.rows().enumerate() {
            g[i] = a0 * w[0] + a1 * w[1] + ap * p[0] + b;
        }
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        (0..self.num_constraints())
            .flat_map(|i| [(i, 0), (i, 1)])
            .collect()
    }
    #[inline]
    fn jacobian_values(&self, _w: &[f64], _p: &[f64], v: &mut [f64]) {
        for (i, (a0, a1, _, _)) in self.rows().enumerate() {
            v[2 * i] = a0;
            v[2 * i + 1] = a1;
        }
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0), (1, 1)]
    }
    fn hessian_values(&self, _w: &[f64], _p: &[f64], sigma: f64, _l: &[f64], v: &mut [f64]) {
        v.fill(2.0 * sigma);
    }
    fn objective_parameter_gradient(
        &self,
        _w: &[f64],
        _p: &[f64],
        out: &mut [f64],
    ) -> Result<(), NlpError> {
        out[0] = 0.0;
        Ok(())
    }
    fn constraint_parameter_jacobian_structure(&self) -> Result<Vec<(usize, usize)>, NlpError> {
        Ok((0..self.num_constraints()).map(|i| (i, 0)).collect())
    }
    fn constraint_parameter_jacobian_values(
        &self,
        _w: &[f64],
        _p: &[f64],
        values: &mut [f64],
    ) -> Result<(), NlpError> {
        for (i, (_, _, ap, _)) in self.rows().enumerate() {
            values[i] = ap;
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
        _sigma: f64,
        _lambda: &[f64],
        _values: &mut [f64],
    ) -> Result<(), NlpError> {
        Ok(())
    }
}
