//! Closed-form IK of 6R arms with a spherical wrist (Pieper's decomposition), solved with
//! Paden–Kahan subproblems on the product-of-exponentials form taken from the model at q = 0.
//!
//! Requirements (checked): six revolute joints, axes 2 and 3 parallel (the arm plane), axes
//! 4, 5, 6 intersecting in the wrist centre. Shoulder offsets (axis 2 not meeting axis 1) are
//! allowed. Up to 8 branches: shoulder (2) × elbow (2) × wrist flip (2).

use nalgebra::{Matrix3, Rotation3, Unit, Vector3};

use crate::error::{KinematicsError, Result};
use crate::kinematics::{Pose, Workspace};
use crate::model::KinematicModel;

const EPS: f64 = 1e-9;

/// Rotation by θ about the axis (ω, r) applied to a point.
fn rot_point(w: &Vector3<f64>, r: &Vector3<f64>, th: f64, p: &Vector3<f64>) -> Vector3<f64> {
    Rotation3::from_axis_angle(&Unit::new_unchecked(*w), th) * (p - r) + r
}

fn perp(w: &Vector3<f64>, u: &Vector3<f64>) -> Vector3<f64> {
    u - w * w.dot(u)
}

/// Subproblem 1: θ rotating p to q about (ω, r).
fn sp1(w: &Vector3<f64>, r: &Vector3<f64>, p: &Vector3<f64>, q: &Vector3<f64>) -> f64 {
    let u = perp(w, &(p - r));
    let v = perp(w, &(q - r));
    w.dot(&u.cross(&v)).atan2(u.dot(&v))
}

/// Subproblem 3: θ with ‖R(θ)p − q‖ = δ.
fn sp3(
    w: &Vector3<f64>,
    r: &Vector3<f64>,
    p: &Vector3<f64>,
    q: &Vector3<f64>,
    delta: f64,
) -> Vec<f64> {
    let u = p - r;
    let v = q - r;
    let (up, vp) = (perp(w, &u), perp(w, &v));
    let d2 = delta * delta - w.dot(&(p - q)).powi(2);
    let th0 = w.dot(&up.cross(&vp)).atan2(up.dot(&vp));
    let (nu, nv) = (up.norm(), vp.norm());
    if nu < EPS || nv < EPS {
        return vec![];
    }
    let c = (nu * nu + nv * nv - d2) / (2.0 * nu * nv);
    if c.abs() > 1.0 + 1e-12 {
        return vec![];
    }
    let a = c.clamp(-1.0, 1.0).acos();
    vec![th0 - a, th0 + a]
}

/// Subproblem 4: θ with n·(R(θ)(p − r) + r) = d. If `p` lies on the axis (or `n` is parallel
/// to it) and the condition holds for every θ, returns the representatives 0 and π.
fn sp4(w: &Vector3<f64>, r: &Vector3<f64>, p: &Vector3<f64>, n: &Vector3<f64>, d: f64) -> Vec<f64> {
    let u = p - r;
    let upar = w * w.dot(&u);
    let up = u - upar;
    let a = n.dot(&up);
    let b = n.dot(&w.cross(&up));
    let c = d - n.dot(r) - n.dot(&upar);
    let rho = a.hypot(b);
    if rho < EPS {
        return if c.abs() < EPS {
            vec![0.0, std::f64::consts::PI]
        } else {
            vec![]
        };
    }
    if (c / rho).abs() > 1.0 + 1e-12 {
        return vec![];
    }
    let phi = b.atan2(a);
    let g = (c / rho).clamp(-1.0, 1.0).acos();
    vec![phi - g, phi + g]
}

/// Subproblem 2: (θ1, θ2) with R1(θ1) R2(θ2) p = q for axes intersecting at r.
fn sp2(
    w1: &Vector3<f64>,
    w2: &Vector3<f64>,
    r: &Vector3<f64>,
    p: &Vector3<f64>,
    q: &Vector3<f64>,
) -> Vec<(f64, f64)> {
    let u = p - r;
    let v = q - r;
    let c12 = w1.dot(w2);
    let den = c12 * c12 - 1.0;
    if den.abs() < EPS {
        return vec![];
    }
    let alpha = (c12 * w2.dot(&u) - w1.dot(&v)) / den;
    let beta = (c12 * w1.dot(&v) - w2.dot(&u)) / den;
    let x = w1.cross(w2);
    let g2 = (u.norm_squared() - alpha * alpha - beta * beta - 2.0 * alpha * beta * c12)
        / x.norm_squared();
    if g2 < -1e-10 {
        return vec![];
    }
    let g = g2.max(0.0).sqrt();
    let mut out = Vec::new();
    for s in [1.0, -1.0] {
        let z = w1 * alpha + w2 * beta + x * (s * g);
        let cpt = z + r;
        let t2 = sp1(w2, r, p, &cpt);
        let t1 = sp1(w1, r, &cpt, q);
        out.push((t1, t2));
    }
    out
}

/// Closest points of two lines (p1 + s w1, p2 + t w2): midpoint and distance.
fn line_meet(
    p1: &Vector3<f64>,
    w1: &Vector3<f64>,
    p2: &Vector3<f64>,
    w2: &Vector3<f64>,
) -> Option<(Vector3<f64>, f64)> {
    let c = w1.dot(w2);
    let den = 1.0 - c * c;
    if den < 1e-12 {
        return None;
    }
    let d = p2 - p1;
    let s = (w1.dot(&d) - c * w2.dot(&d)) / den;
    let t = (c * w1.dot(&d) - w2.dot(&d)) / den;
    let a = p1 + w1 * s;
    let b = p2 + w2 * t;
    Some(((a + b) * 0.5, (a - b).norm()))
}

impl KinematicModel {
    /// All closed-form IK solutions (up to 8) of a 6R arm with a spherical wrist for the tip
    /// pose `desired`; angles in (−π, π] relative to the model's zero configuration, not
    /// filtered by joint limits (see [`KinematicModel::within_limits`]). Fails with
    /// `InvalidArgument` if the structure does not fit, `desired` is not finite or its rotation
    /// is not a rotation matrix (within [`ROTATION_TOLERANCE`](crate::ROTATION_TOLERANCE), as
    /// for [`KinematicModel::inverse_kinematics`]),
    /// `Unreachable` if no branch exists. At a shoulder singularity (wrist centre on axis 1)
    /// q1 is free; the branches then use q1 = 0 and q1 = π.
    ///
    /// ```
    /// use bahn_kinematics::ChainBuilder;
    /// use std::f64::consts::FRAC_PI_2;
    /// // A PUMA-like arm from DH parameters.
    /// let m = ChainBuilder::new("puma")
    ///     .revolute_dh("j1", 0.0, FRAC_PI_2, 0.5, 0.0)
    ///     .revolute_dh("j2", 0.4, 0.0, 0.0, 0.0)
    ///     .revolute_dh("j3", 0.0, FRAC_PI_2, 0.0, 0.0)
    ///     .revolute_dh("j4", 0.0, -FRAC_PI_2, 0.4, 0.0)
    ///     .revolute_dh("j5", 0.0, FRAC_PI_2, 0.0, 0.0)
    ///     .revolute_dh("j6", 0.0, 0.0, 0.1, 0.0)
    ///     .build().unwrap();
    /// let target = m.tip_pose(&[0.3, -0.5, 0.4, 0.2, 0.7, -0.1]).unwrap();
    /// let sols = m.spherical_wrist_ik(&target).unwrap();
    /// assert_eq!(sols.len(), 8);
    /// for q in sols {
    ///     let p = m.tip_pose(&q).unwrap();
    ///     assert!((p.position - target.position).amax() < 1e-9);
    /// }
    /// ```
    pub fn spherical_wrist_ik(&self, desired: &Pose<f64>) -> Result<Vec<[f64; 6]>> {
        let bad = |reason: &str| {
            Err(KinematicsError::InvalidArgument {
                what: "spherical_wrist_ik",
                reason: reason.to_string(),
            })
        };
        if self.dof() != 6 || self.joints.iter().any(|j| j.kind.is_prismatic()) {
            return bad("needs exactly six revolute joints");
        }
        crate::ik::check_pose_finite(desired)?;
        crate::ik::check_rotation(&desired.rotation)?;
        let mut ws = Workspace::<f64>::new(self);
        self.forward_kinematics(&mut ws, &[0.0; 6])?;
        let w: Vec<Vector3<f64>> = (0..6).map(|i| ws.joint_axis(i)).collect::<Result<_>>()?;
        let r: Vec<Vector3<f64>> = (0..6).map(|i| ws.joint_origin(i)).collect::<Result<_>>()?;
        if w[1].cross(&w[2]).norm() > 1e-9 {
            return bad("axes 2 and 3 are not parallel");
        }
        let (pw, d45) = match line_meet(&r[3], &w[3], &r[4], &w[4]) {
            Some(x) => x,
            None => return bad("axes 4 and 5 are parallel"),
        };
        let d6 = perp(&w[5], &(pw - r[5])).norm();
        if d45 > 1e-9 || d6 > 1e-9 {
            return bad("axes 4, 5, 6 do not intersect (no spherical wrist)");
        }
        if w[0].cross(&w[1]).norm() < 1e-9 {
            return bad("axes 1 and 2 are parallel");
        }
        let g0 = ws.tip_pose();
        // g = g_d g0⁻¹ (rigid motion taking the zero-configuration tip to the desired one).
        let rg: Matrix3<f64> = desired.rotation * g0.rotation.transpose();
        let tg = desired.position - rg * g0.position;
        let apply = |p: &Vector3<f64>| rg * p + tg;
        let pt = apply(&pw);
        let mut out = Vec::new();
        // q1: the wrist centre, rotated back by −q1, lies in the arm plane of axes 2, 3.
        let plane_d = w[1].dot(&pw);
        for th in sp4(&w[0], &r[0], &pt, &w[1], plane_d) {
            let q1 = -th;
            let p1 = rot_point(&w[0], &r[0], -q1, &pt); // e^{−ξ1 q1} p_t
            let delta = (p1 - r[1]).norm();
            for q3 in sp3(&w[2], &r[2], &pw, &r[1], delta) {
                let p3 = rot_point(&w[2], &r[2], q3, &pw);
                let q2 = sp1(&w[1], &r[1], &p3, &p1);
                // Wrist: G = (e1 e2 e3)⁻¹ g (a rotation about p_w).
                let inv123 = |p: &Vector3<f64>| {
                    let a = rot_point(&w[0], &r[0], -q1, p);
                    let b = rot_point(&w[1], &r[1], -q2, &a);
                    rot_point(&w[2], &r[2], -q3, &b)
                };
                let gp = |p: &Vector3<f64>| inv123(&apply(p));
                let p6 = pw + w[5];
                for (q4, q5) in sp2(&w[3], &w[4], &pw, &p6, &gp(&p6)) {
                    // q6 from a point off axis 6.
                    let off = if w[4].cross(&w[5]).norm() > 1e-6 {
                        w[4]
                    } else {
                        w[3]
                    };
                    let p5 = pw + perp(&w[5], &off).normalize();
                    let target = {
                        let a = rot_point(&w[3], &pw, -q4, &gp(&p5));
                        rot_point(&w[4], &pw, -q5, &a)
                    };
                    let q6 = sp1(&w[5], &pw, &p5, &target);
                    let wrap = crate::task::wrap_angle::<f64>;
                    out.push([wrap(q1), wrap(q2), wrap(q3), wrap(q4), wrap(q5), wrap(q6)]);
                }
            }
        }
        if out.is_empty() {
            return Err(KinematicsError::Unreachable {
                reason: format!(
                    "no spherical-wrist IK branch for tip position {:?}",
                    desired.position
                ),
            });
        }
        Ok(out)
    }

    /// True if `q` lies within all position limits.
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r").revolute_dh("j", 1.0, 0.0, 0.0, 0.0)
    ///     .limits(-1.0, 1.0, 1.0, 1.0).build().unwrap();
    /// assert!(m.within_limits(&[0.5]) && !m.within_limits(&[1.5]));
    /// ```
    pub fn within_limits(&self, q: &[f64]) -> bool {
        q.len() == self.dof()
            && q.iter()
                .zip(&self.joints)
                .all(|(x, j)| j.limits.contains(*x))
    }
}
