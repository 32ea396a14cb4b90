//! Consistency of the higher-order redundancy resolution (thesis (3.5.34) → (3.5.36a–c) for
//! JSD, (3.5.45) → (3.5.51a–c) for GNA): along a smooth trajectory of the redundant
//! coordinates (JSD) or nullspace weights (GNA), the acceleration-, jerk- and jounce-level
//! solutions equal the central finite differences in time of the lower-level ones, and the
//! integrated joint motion tracks the prescribed EE path.

mod common;

use bahn_kinematics::*;
use common::*;
use nalgebra::DVector;

/// A smooth scalar signal a + b sin(w t + p) and its derivatives.
#[derive(Clone, Copy)]
struct Sig(f64, f64, f64, f64);
impl Sig {
    fn d(&self, k: usize, t: f64) -> f64 {
        let ph = self.2 * t + self.3;
        let amp = self.1 * self.2.powi(k as i32);
        let base = [ph.sin(), ph.cos(), -ph.sin(), -ph.cos()][k % 4];
        if k == 0 {
            self.0 + amp * base
        } else {
            amp * base
        }
    }
}

enum Scheme {
    Jsd(Vec<usize>),
    Gna(NullspaceBasis),
}

struct Case {
    model: KinematicModel,
    task: Task,
    scheme: Scheme,
    reference: Traj,
    input: Vec<Sig>,
}

impl Case {
    /// Desired task velocity derivatives V^(0..levels) at t, from the reference joint motion.
    fn task_derivs(&self, ws: &mut Workspace<f64>, t: f64, levels: usize) -> Vec<DVector<f64>> {
        let d = self.reference.upto(levels, t);
        let refs: Vec<&[f64]> = d.iter().map(|v| v.as_slice()).collect();
        self.model.motion(ws, &refs).unwrap();
        let pose = ws.tip_pose();
        (0..levels)
            .map(|k| {
                self.task
                    .project(&pose, &ws.tip_twist_derivative(k).unwrap())
            })
            .collect()
    }

    /// Input derivatives for the levels: JSD q_r^(k+1) = reference q_r^(k+1) + input^(k+1);
    /// GNA γ^(k) = input^(k).
    fn input_derivs(&self, t: f64, levels: usize) -> Vec<DVector<f64>> {
        (0..levels)
            .map(|k| match &self.scheme {
                Scheme::Jsd(r) => DVector::from_fn(r.len(), |a, _| {
                    self.reference.d(k + 1, t)[r[a]] + self.input[a].d(k + 1, t)
                }),
                Scheme::Gna(_) => DVector::from_fn(self.input.len(), |a, _| self.input[a].d(k, t)),
            })
            .collect()
    }

    fn solve(
        &self,
        ws: &mut Workspace<f64>,
        q: &DVector<f64>,
        t: f64,
        levels: usize,
    ) -> Vec<DVector<f64>> {
        let v = self.task_derivs(ws, t, levels);
        let u = self.input_derivs(t, levels);
        match &self.scheme {
            Scheme::Jsd(r) => self.model.jsd_motion(ws, &self.task, r, q, &v, &u).unwrap(),
            Scheme::Gna(b) => self.model.gna_motion(ws, &self.task, b, q, &v, &u).unwrap(),
        }
    }

    fn run(&self, name: &str) {
        let mut ws = Workspace::<f64>::new(&self.model);
        let dt = 1e-4;
        let steps = 4000;
        let mut q = DVector::from_vec(self.reference.d(0, 0.0));
        let mut traj = vec![q.clone()];
        for s in 0..steps {
            let t = s as f64 * dt;
            let f = |ws: &mut Workspace<f64>, q: &DVector<f64>, t: f64| {
                self.solve(ws, q, t, 1).remove(0)
            };
            let k1 = f(&mut ws, &q, t);
            let k2 = f(&mut ws, &(&q + &k1 * (0.5 * dt)), t + 0.5 * dt);
            let k3 = f(&mut ws, &(&q + &k2 * (0.5 * dt)), t + 0.5 * dt);
            let k4 = f(&mut ws, &(&q + &k3 * dt), t + dt);
            q += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0);
            traj.push(q.clone());
        }
        // Tracking: the task coordinates follow the reference path.
        let t_end = steps as f64 * dt;
        let p_ref = self.model.tip_pose(&self.reference.d(0, t_end)).unwrap();
        let p = self.model.tip_pose(q.as_slice()).unwrap();
        let track = self.task.error(&p, &p_ref).amax();
        // The redundant motion really differs from the reference.
        let moved = (&q - DVector::from_vec(self.reference.d(0, t_end))).amax();
        // Consistency at a few interior times: level k+1 vs central difference of level k.
        let mut worst = [0.0f64; 4];
        for &i in &[1000usize, 2500, 3900] {
            let t = i as f64 * dt;
            let full = self.solve(&mut ws, &traj[i], t, 4);
            for k in 1..4 {
                let plus = self.solve(&mut ws, &traj[i + 1], t + dt, k);
                let minus = self.solve(&mut ws, &traj[i - 1], t - dt, k);
                let fd = (&plus[k - 1] - &minus[k - 1]) / (2.0 * dt);
                let rel = (&full[k] - fd).amax() / (1.0 + full[k].amax());
                worst[k] = worst[k].max(rel);
            }
            // Every level satisfies its task equation: J q̇ = V.
            let v = self.task_derivs(&mut ws, t, 1);
            self.model
                .forward_kinematics(&mut ws, traj[i].as_slice())
                .unwrap();
            let jt = self.task.jacobian(&ws.tip_pose(), ws.jacobian());
            worst[0] = worst[0].max((jt * &full[0] - &v[0]).amax());
        }
        eprintln!(
            "{name}: tracking error {track:.1e}, redundant deviation {moved:.2}, |Jq̇ − V| {:.1e}, rel |level k+1 − FD(level k)| for q̈, q⃛, q⁗: {:.1e} {:.1e} {:.1e}",
            worst[0], worst[1], worst[2], worst[3]
        );
        assert!(track < 1e-9, "{name}: tracking {track:e}");
        assert!(moved > 1e-3, "{name}: the redundant input had no effect");
        assert!(worst[0] < 1e-10, "{name}");
        for k in 1..4 {
            assert!(worst[k] < 1e-6, "{name} level {k}: {:e}", worst[k]);
        }
    }
}

fn traj(n: usize, seed: u64, amp: f64) -> Traj {
    let mut t = Traj::random(n, &mut Rng(seed));
    for b in t.b.iter_mut() {
        *b *= amp;
    }
    t
}

#[test]
fn jsd_scara4_planar_pose_is_consistent() {
    let mut reference = traj(4, 5, 0.4);
    reference.a = vec![-0.5, 1.0, 1.2, 1.1];
    Case {
        model: load("scara4.urdf", "ee"),
        task: Task::PlanarPose,
        scheme: Scheme::Jsd(vec![3]),
        reference,
        input: vec![Sig(0.0, 0.2, 1.3, 0.0)],
    }
    .run("JSD SCARA4 (x, y, φ), q_r = q4");
}

#[test]
fn jsd_panda_pose_is_consistent() {
    let mut reference = traj(7, 9, 0.3);
    reference.a = vec![0.2, 0.3, -0.2, -1.8, 0.3, 1.5, 0.4];
    Case {
        model: load("panda.urdf", "fer_link8"),
        task: Task::Pose,
        scheme: Scheme::Jsd(vec![2]),
        reference,
        input: vec![Sig(0.0, 0.2, 1.1, 0.0)],
    }
    .run("JSD Panda pose, q_r = q3");
}

#[test]
fn gna_panda_cross_product_basis_is_consistent() {
    let mut reference = traj(7, 13, 0.3);
    reference.a = vec![0.2, 0.3, -0.2, -1.8, 0.3, 1.5, 0.4];
    Case {
        model: load("panda.urdf", "fer_link8"),
        task: Task::Pose,
        scheme: Scheme::Gna(NullspaceBasis::CrossProduct),
        reference,
        input: vec![Sig(0.1, 0.3, 0.9, 0.5)],
    }
    .run("GNA Panda pose, cross-product basis");
}

#[test]
fn gna_scara4_two_redundant_is_consistent() {
    let mut reference = traj(4, 17, 0.4);
    reference.a = vec![-0.5, 1.0, 1.2, 1.1];
    Case {
        model: load("scara4.urdf", "ee"),
        task: Task::PlanarPosition,
        scheme: Scheme::Gna(NullspaceBasis::Partition(vec![2, 3])),
        reference,
        input: vec![Sig(0.0, 0.3, 1.2, 0.2), Sig(0.1, -0.2, 0.7, 1.0)],
    }
    .run("GNA SCARA4 (x, y), partition basis q_r = (q3, q4)");
}

#[test]
fn cross_product_basis_spans_the_nullspace() {
    let m = load("iiwa14.urdf", "iiwa_link_ee");
    let mut ws = Workspace::<f64>::new(&m);
    let mut rng = Rng(3);
    for _ in 0..20 {
        let q: Vec<f64> = (0..7).map(|_| rng.uniform(-1.5, 1.5)).collect();
        let a = m
            .nullspace_basis(&mut ws, &Task::Pose, &NullspaceBasis::CrossProduct, &q)
            .unwrap();
        m.forward_kinematics(&mut ws, &q).unwrap();
        let j = Task::Pose.jacobian(&ws.tip_pose(), ws.jacobian());
        assert!((&j * &a).amax() < 1e-13 * (1.0 + a.amax()));
        assert!(a.norm() > 1e-6);
    }
}
