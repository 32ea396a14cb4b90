//! Manipulability and its gradient; reachable work-space sampling (3.3).

use nalgebra::{DVector, RealField, Vector3};

use crate::error::{KinematicsError, Result};
use crate::kinematics::Workspace;
use crate::linalg::spd_solve;
use crate::model::KinematicModel;
use crate::task::Task;

impl KinematicModel {
    /// Manipulability `w = √det(J_t J_tᵀ)` of the task Jacobian at `q`. An invalid task (zero
    /// or non-finite tool axis, see [`Task::validate`]) is an error.
    ///
    /// ```
    /// use bahn_kinematics::{ChainBuilder, Task, Workspace};
    /// let m = ChainBuilder::new("2r").revolute_dh("j1", 1.0, 0.0, 0.0, 0.0)
    ///     .revolute_dh("j2", 1.0, 0.0, 0.0, 0.0).build().unwrap();
    /// let mut ws = Workspace::new(&m);
    /// // 2R arm: w = l1 l2 |sin q2|
    /// let w = m.manipulability(&mut ws, &Task::PlanarPosition, &[0.3, 0.5f64]).unwrap();
    /// assert!((w - 0.5f64.sin()).abs() < 1e-14);
    /// ```
    pub fn manipulability<T: RealField + Copy>(
        &self,
        ws: &mut Workspace<T>,
        task: &Task,
        q: &[T],
    ) -> Result<T> {
        task.validate()?;
        self.forward_kinematics(ws, q)?;
        let jt = task.jacobian(&ws.tip_pose(), ws.jacobian());
        let m = &jt * jt.transpose();
        let d = m.determinant();
        Ok(if d > T::zero() { d.sqrt() } else { T::zero() })
    }

    /// Manipulability and its exact gradient
    /// `∂w/∂q_k = w · tr((J Jᵀ)⁻¹ (∂J/∂q_k) Jᵀ)`, with `∂J/∂q_k` from the analytic J̇
    /// recursion at `q̇ = e_k` (Cholesky solves, no inverse). Fails at singularities.
    ///
    /// ```
    /// use bahn_kinematics::{ChainBuilder, Task, Workspace};
    /// let m = ChainBuilder::new("2r").revolute_dh("j1", 1.0, 0.0, 0.0, 0.0)
    ///     .revolute_dh("j2", 1.0, 0.0, 0.0, 0.0).build().unwrap();
    /// let mut ws = Workspace::new(&m);
    /// let (w, g) = m.manipulability_gradient(&mut ws, &Task::PlanarPosition, &[0.3, 0.5f64]).unwrap();
    /// assert!((g[1] - 0.5f64.cos()).abs() < 1e-14 && g[0].abs() < 1e-14);
    /// # let _ = w;
    /// ```
    pub fn manipulability_gradient<T: RealField + Copy>(
        &self,
        ws: &mut Workspace<T>,
        task: &Task,
        q: &[T],
    ) -> Result<(T, DVector<T>)> {
        self.check_len("q", q.len())?;
        if matches!(task, Task::PositionAxis { .. }) {
            return Err(KinematicsError::InvalidArgument {
                what: "task",
                reason: "manipulability gradient is implemented for fixed row selections (not PositionAxis)".into(),
            });
        }
        let n = self.dof();
        let w = self.manipulability(ws, task, q)?;
        let pose = ws.tip_pose();
        let jt = task.jacobian(&pose, ws.jacobian());
        let m = &jt * jt.transpose();
        let mut g = DVector::zeros(n);
        let mut qd = vec![T::zero(); n];
        for k in 0..n {
            qd.iter_mut().for_each(|x| *x = T::zero());
            qd[k] = T::one();
            self.motion(ws, &[q, &qd])?;
            let djt = task.jacobian(&pose, ws.jacobian_derivative(1)?);
            let b = &djt * jt.transpose();
            let x = spd_solve("J Jᵀ", &m, &b, 1e-12)?;
            g[k] = w * x.trace();
        }
        Ok((w, g))
    }

    /// Samples the reachable work space (3.3): tip positions for `samples` joint vectors drawn
    /// uniformly within the limits (unbounded joints in [−π, π], prismatic in [−1, 1] m),
    /// deterministic for a given `seed`.
    ///
    /// ```
    /// use bahn_kinematics::ChainBuilder;
    /// let m = ChainBuilder::new("2r").revolute_dh("j1", 1.0, 0.0, 0.0, 0.0)
    ///     .revolute_dh("j2", 0.5, 0.0, 0.0, 0.0).build().unwrap();
    /// let pts = m.sample_workspace(1000, 7).unwrap();
    /// assert!(pts.iter().all(|p| p.norm() <= 1.5 + 1e-12 && p.norm() >= 0.5 - 1e-12));
    /// ```
    pub fn sample_workspace(&self, samples: usize, seed: u64) -> Result<Vec<Vector3<f64>>> {
        let mut rng = SplitMix(seed);
        let mut ws = Workspace::<f64>::new(self);
        let mut q = vec![0.0; self.dof()];
        let mut out = Vec::with_capacity(samples);
        for _ in 0..samples {
            self.random_configuration(&mut rng, &mut q);
            self.forward_kinematics(&mut ws, &q)?;
            out.push(ws.tip_pose().position);
        }
        Ok(out)
    }

    pub(crate) fn random_configuration(&self, rng: &mut SplitMix, q: &mut [f64]) {
        for (i, j) in self.joints.iter().enumerate() {
            let (lo, hi) = sampling_range(j);
            q[i] = rng.uniform(lo, hi);
        }
    }

    /// Boundary estimate of the reachable and dexterous work space of a planar robot (motion
    /// in the base x–y plane, EE angle = rotation about z), from `samples` random
    /// configurations: for each of `sectors` polar sectors the largest radius of a reachable
    /// point, and of a dexterous point (one reached with every one of `orientation_bins`
    /// EE-angle bins, on a grid of cell size `cell`).
    ///
    /// ```
    /// use bahn_kinematics::ChainBuilder;
    /// let m = ChainBuilder::new("2r").revolute_dh("j1", 1.0, 0.0, 0.0, 0.0)
    ///     .revolute_dh("j2", 0.5, 0.0, 0.0, 0.0).build().unwrap();
    /// let b = m.planar_workspace_boundary(20000, 8, 0.05, 4, 1).unwrap();
    /// assert!(b.reachable_radius.iter().all(|r| (*r - 1.5).abs() < 0.02));
    /// ```
    pub fn planar_workspace_boundary(
        &self,
        samples: usize,
        sectors: usize,
        cell: f64,
        orientation_bins: usize,
        seed: u64,
    ) -> Result<PlanarBoundary> {
        if sectors == 0 || orientation_bins == 0 || orientation_bins > 64 || !(cell > 0.0) {
            return Err(KinematicsError::InvalidArgument {
                what: "planar_workspace_boundary",
                reason: format!(
                    "need sectors > 0, 1..=64 orientation bins and cell > 0 (got {sectors}, {orientation_bins}, {cell})"
                ),
            });
        }
        let mut rng = SplitMix(seed);
        let mut ws = Workspace::<f64>::new(self);
        let mut q = vec![0.0; self.dof()];
        let mut reach = vec![0.0f64; sectors];
        let mut cells: std::collections::HashMap<(i64, i64), u64> =
            std::collections::HashMap::new();
        let two_pi = std::f64::consts::TAU;
        for _ in 0..samples {
            self.random_configuration(&mut rng, &mut q);
            self.forward_kinematics(&mut ws, &q)?;
            let p = ws.tip_pose();
            let (x, y) = (p.position.x, p.position.y);
            let r = x.hypot(y);
            let s = (((y.atan2(x) + two_pi) % two_pi) / two_pi * sectors as f64) as usize % sectors;
            reach[s] = reach[s].max(r);
            let phi = p.rotation[(1, 0)].atan2(p.rotation[(0, 0)]);
            let ob = (((phi + two_pi) % two_pi) / two_pi * orientation_bins as f64) as usize
                % orientation_bins;
            let key = ((x / cell).floor() as i64, (y / cell).floor() as i64);
            *cells.entry(key).or_insert(0) |= 1u64 << ob;
        }
        let full = if orientation_bins == 64 {
            u64::MAX
        } else {
            (1u64 << orientation_bins) - 1
        };
        let mut dex = vec![0.0f64; sectors];
        let mut dex_cells = Vec::new();
        for (&(i, j), &mask) in &cells {
            if mask == full {
                let (x, y) = ((i as f64 + 0.5) * cell, (j as f64 + 0.5) * cell);
                dex_cells.push([x, y]);
                let s =
                    (((y.atan2(x) + two_pi) % two_pi) / two_pi * sectors as f64) as usize % sectors;
                dex[s] = dex[s].max(x.hypot(y));
            }
        }
        Ok(PlanarBoundary {
            reachable_radius: reach,
            dexterous_radius: dex,
            dexterous_cells: dex_cells,
        })
    }
}

/// Result of [`KinematicModel::planar_workspace_boundary`].
///
/// ```
/// let b = bahn_kinematics::PlanarBoundary { reachable_radius: vec![1.0], dexterous_radius: vec![0.5], dexterous_cells: vec![] };
/// assert!(b.reachable_radius[0] > b.dexterous_radius[0]);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct PlanarBoundary {
    /// Per polar sector (starting at angle 0, counter-clockwise): largest reachable radius.
    pub reachable_radius: Vec<f64>,
    /// Per polar sector: largest radius of a dexterous cell centre (0 if none).
    pub dexterous_radius: Vec<f64>,
    /// Centres of the dexterous grid cells.
    pub dexterous_cells: Vec<[f64; 2]>,
}

fn sampling_range(j: &crate::model::Joint) -> (f64, f64) {
    let (lo, hi) = (j.limits.lower, j.limits.upper);
    let default = if j.kind.is_prismatic() {
        (-1.0, 1.0)
    } else {
        (-std::f64::consts::PI, std::f64::consts::PI)
    };
    (
        if lo.is_finite() { lo } else { default.0 },
        if hi.is_finite() { hi } else { default.1 },
    )
}

/// SplitMix64: a small deterministic generator for sampling and multi-start IK.
#[derive(Debug, Clone)]
pub(crate) struct SplitMix(pub(crate) u64);

impl SplitMix {
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    pub(crate) fn uniform(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
}
