//! A linear-quadratic parametric test problem of the review tests (exact parametric
//! derivatives written out by hand).
#![allow(dead_code)]

use bahn_nlp::Problem;

/// `min Σᵢ qᵢ (wᵢ − tᵢ − eᵢ p₀)²` s.t. `gl ≤ A w + b p₀ ≤ gu`, `wl ≤ w ≤ wu` (one parameter).
#[derive(Clone)]
pub struct Lq {
    pub q: Vec<f64>,
    pub t: Vec<f64>,
    pub e: Vec<f64>,
    pub a: Vec<Vec<f64>>,
    pub b: Vec<f64>,
    pub gl: Vec<f64>,
    pub gu: Vec<f64>,
    pub wl: Vec<f64>,
    pub wu: Vec<f64>,
}

impl Problem for Lq {
    fn num_variables(&self) -> usize {
        self.q.len()
    }
    fn num_constraints(&self) -> usize {
        self.a.len()
    }
    fn num_parameters(&self) -> usize {
        1
    }
    fn bounds(&self, wl: &mut [f64], wu: &mut [f64], gl: &mut [f64], gu: &mut [f64]) {
        wl.copy_from_slice(&self.wl);
        wu.copy_from_slice(&self.wu);
        gl.copy_from_slice(&self.gl);
        gu.copy_from_slice(&self.gu);
    }
    fn initial_point(&self, w: &mut [f64]) {
        w.fill(0.0);
    }
    fn objective(&self, w: &[f64], p: &[f64]) -> f64 {
        (0..w.len())
            .map(|i| self.q[i] * (w[i] - self.t[i] - self.e[i] * p[0]).powi(2))
            .sum()
    }
    fn gradient(&self, w: &[f64], p: &[f64], g: &mut [f64]) {
        for i in 0..w.len() {
            g[i] = 2.0 * self.q[i] * (w[i] - self.t[i] - self.e[i] * p[0]);
        }
    }
    fn constraints(&self, w: &[f64], p: &[f64], g: &mut [f64]) {
        for (r, row) in self.a.iter().enumerate() {
            g[r] = row.iter().zip(w).map(|(a, x)| a * x).sum::<f64>() + self.b[r] * p[0];
        }
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        (0..self.a.len())
            .flat_map(|r| (0..self.q.len()).map(move |c| (r, c)))
            .collect()
    }
    fn jacobian_values(&self, _w: &[f64], _p: &[f64], v: &mut [f64]) {
        let n = self.q.len();
        for (r, row) in self.a.iter().enumerate() {
            v[r * n..(r + 1) * n].copy_from_slice(row);
        }
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        (0..self.q.len()).map(|i| (i, i)).collect()
    }
    fn hessian_values(&self, _w: &[f64], _p: &[f64], s: f64, _l: &[f64], v: &mut [f64]) {
        for i in 0..self.q.len() {
            v[i] = 2.0 * s * self.q[i];
        }
    }
    fn objective_parameter_gradient(
        &self,
        w: &[f64],
        p: &[f64],
        out: &mut [f64],
    ) -> Result<(), bahn_nlp::NlpError> {
        out[0] = (0..w.len())
            .map(|i| -2.0 * self.q[i] * self.e[i] * (w[i] - self.t[i] - self.e[i] * p[0]))
            .sum();
        Ok(())
    }
    fn constraint_parameter_jacobian_structure(
        &self,
    ) -> Result<Vec<(usize, usize)>, bahn_nlp::NlpError> {
        Ok((0..self.a.len()).map(|r| (r, 0)).collect())
    }
    fn constraint_parameter_jacobian_values(
        &self,
        _w: &[f64],
        _p: &[f64],
        v: &mut [f64],
    ) -> Result<(), bahn_nlp::NlpError> {
        v.copy_from_slice(&self.b);
        Ok(())
    }
    fn lagrangian_mixed_hessian_structure(
        &self,
    ) -> Result<Vec<(usize, usize)>, bahn_nlp::NlpError> {
        Ok((0..self.q.len()).map(|i| (i, 0)).collect())
    }
    fn lagrangian_mixed_hessian_values(
        &self,
        _w: &[f64],
        _p: &[f64],
        s: f64,
        _l: &[f64],
        v: &mut [f64],
    ) -> Result<(), bahn_nlp::NlpError> {
        for i in 0..self.q.len() {
            v[i] = -2.0 * s * self.q[i] * self.e[i];
        }
        Ok(())
    }
}
