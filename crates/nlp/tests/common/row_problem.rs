//! A small generic parametric test problem with quadratic objective and constraint rows
//! that are linear plus a curvature term (dependent, twin and vertex active sets are built
//! from it in the sensitivity tests).
#![allow(dead_code)]

use bahn_nlp::{NlpError, Problem};

/// min ½ Σ h_j (w_j - t_j - tp_j p)²
/// s.t. lo_i ≤ a_i·w + ap_i p + ½ q_i ‖w − z_i‖² ≤ up_i, wl ≤ w ≤ wu
pub struct Gen {
    pub n: usize,
    pub h: Vec<f64>,
    pub t: Vec<f64>,
    pub tp: Vec<f64>,
    pub a: Vec<Vec<f64>>,
    pub ap: Vec<f64>,
    pub q: Vec<f64>,
    pub z: Vec<Vec<f64>>,
    pub lo: Vec<f64>,
    pub up: Vec<f64>,
    pub wl: Vec<f64>,
    pub wu: Vec<f64>,
}

impl Gen {
    pub fn new(n: usize, t: Vec<f64>) -> Self {
        Gen {
            n,
            h: vec![1.0; n],
            t,
            tp: vec![0.0; n],
            a: vec![],
            ap: vec![],
            q: vec![],
            z: vec![],
            lo: vec![],
            up: vec![],
            wl: vec![f64::NEG_INFINITY; n],
            wu: vec![f64::INFINITY; n],
        }
    }
    pub fn row(mut self, a: Vec<f64>, ap: f64, q: f64, z: Vec<f64>, lo: f64, up: f64) -> Self {
        self.a.push(a);
        self.ap.push(ap);
        self.q.push(q);
        self.z.push(z);
        self.lo.push(lo);
        self.up.push(up);
        self
    }
    pub fn m(&self) -> usize {
        self.a.len()
    }
}

impl Problem for Gen {
    fn num_variables(&self) -> usize {
        self.n
    }
    fn num_constraints(&self) -> usize {
        self.m()
    }
    fn num_parameters(&self) -> usize {
        1
    }
    fn bounds(&self, wl: &mut [f64], wu: &mut [f64], gl: &mut [f64], gu: &mut [f64]) {
        wl.copy_from_slice(&self.wl);
        wu.copy_from_slice(&self.wu);
        gl.copy_from_slice(&self.lo);
        gu.copy_from_slice(&self.up);
    }
    fn initial_point(&self, w: &mut [f64]) {
        for j in 0..self.n {
            w[j] = if self.wl[j].is_finite() && self.wu[j].is_finite() {
                0.5 * (self.wl[j] + self.wu[j])
            } else if self.wl[j].is_finite() {
                self.wl[j] + 1.0
            } else if self.wu[j].is_finite() {
                self.wu[j] - 1.0
            } else {
                0.0
            };
        }
    }
    fn objective(&self, w: &[f64], p: &[f64]) -> f64 {
        (0..self.n)
            .map(|j| 0.5 * self.h[j] * (w[j] - self.t[j] - self.tp[j] * p[0]).powi(2))
            .sum()
    }
    fn gradient(&self, w: &[f64], p: &[f64], g: &mut [f64]) {
        for j in 0..self.n {
            g[j] = self.h[j] * (w[j] - self.t[j] - self.tp[j] * p[0]);
        }
    }
    fn constraints(&self, w: &[f64], p: &[f64], g: &mut [f64]) {
        for i in 0..self.m() {
            let mut v = self.ap[i] * p[0];
            let mut d2 = 0.0;
            for j in 0..self.n {
                v += self.a[i][j] * w[j];
                d2 += (w[j] - self.z[i][j]).powi(2);
            }
            g[i] = v + 0.5 * self.q[i] * d2;
        }
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        (0..self.m())
            .flat_map(|i| (0..self.n).map(move |j| (i, j)))
            .collect()
    }
    fn jacobian_values(&self, w: &[f64], _p: &[f64], v: &mut [f64]) {
        for i in 0..self.m() {
            for j in 0..self.n {
                v[i * self.n + j] = self.a[i][j] + self.q[i] * (w[j] - self.z[i][j]);
            }
        }
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        (0..self.n).map(|j| (j, j)).collect()
    }
    fn hessian_values(&self, _w: &[f64], _p: &[f64], s: f64, l: &[f64], v: &mut [f64]) {
        let ql: f64 = (0..self.m()).map(|i| self.q[i] * l[i]).sum();
        for j in 0..self.n {
            v[j] = s * self.h[j] + ql;
        }
    }
    fn objective_parameter_gradient(
        &self,
        w: &[f64],
        p: &[f64],
        out: &mut [f64],
    ) -> Result<(), NlpError> {
        out[0] = (0..self.n)
            .map(|j| -self.h[j] * (w[j] - self.t[j] - self.tp[j] * p[0]) * self.tp[j])
            .sum();
        Ok(())
    }
    fn constraint_parameter_jacobian_structure(&self) -> Result<Vec<(usize, usize)>, NlpError> {
        Ok((0..self.m()).map(|i| (i, 0)).collect())
    }
    fn constraint_parameter_jacobian_values(
        &self,
        _w: &[f64],
        _p: &[f64],
        values: &mut [f64],
    ) -> Result<(), NlpError> {
        values.copy_from_slice(&self.ap);
        Ok(())
    }
    fn lagrangian_mixed_hessian_structure(&self) -> Result<Vec<(usize, usize)>, NlpError> {
        Ok((0..self.n).map(|j| (j, 0)).collect())
    }
    fn lagrangian_mixed_hessian_values(
        &self,
        _w: &[f64],
        _p: &[f64],
        sigma: f64,
        _lambda: &[f64],
        values: &mut [f64],
    ) -> Result<(), NlpError> {
        for j in 0..self.n {
            values[j] = -sigma * self.h[j] * self.tp[j];
        }
        Ok(())
    }
}

const INF: f64 = f64::INFINITY;

/// Twins at the nominal `p = 1`: `x + y ≤ p` and `x + y + ½q‖w − (½, ½)‖² ≤ p` with the
/// target (2, 2), both active at w = (½, ½) with the same gradient there; and `inactive` rows
/// `x + 0.3k y ≤ 10 + k` more, inactive everywhere near it.
pub fn twins(q: f64, inactive: usize) -> Gen {
    let mut pr = Gen::new(2, vec![2.0, 2.0])
        .row(vec![1.0, 1.0], -1.0, 0.0, vec![0.0; 2], -INF, 0.0)
        .row(vec![1.0, 1.0], -1.0, q, vec![0.5, 0.5], -INF, 0.0);
    for i in 0..inactive {
        let k = i as f64;
        pr = pr.row(vec![1.0, 0.3 * k], 0.0, 0.0, vec![0.0; 2], -INF, 10.0 + k);
    }
    pr
}

/// A vertex: `x ≤ 1`, `y ≤ 1` active with the target `t` beyond both, and
/// `x + y + ½q‖w − (1, 1)‖² ≤ p`, inactive for p > 2 and binding below.
pub fn vertex(t: Vec<f64>, q: f64) -> Gen {
    Gen::new(2, t)
        .row(vec![1.0, 0.0], 0.0, 0.0, vec![0.0; 2], -INF, 1.0)
        .row(vec![0.0, 1.0], 0.0, 0.0, vec![0.0; 2], -INF, 1.0)
        .row(vec![1.0, 1.0], -1.0, q, vec![1.0, 1.0], -INF, 0.0)
}
