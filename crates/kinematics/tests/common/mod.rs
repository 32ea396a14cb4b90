//! Shared helpers of the integration tests.
#![allow(dead_code)]

use bahn_kinematics::KinematicModel;

/// Path of a file in the repository's `robots/` directory.
pub fn robot_path(file: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../robots")
        .join(file)
}

/// Root link of a URDF file (the link that is no joint's child).
pub fn root_link(file: &str) -> String {
    let robot = urdf_rs::read_file(robot_path(file)).unwrap();
    let children: std::collections::HashSet<_> =
        robot.joints.iter().map(|j| j.child.link.clone()).collect();
    robot
        .links
        .iter()
        .find(|l| !children.contains(&l.name))
        .unwrap()
        .name
        .clone()
}

/// Loads a robot from `robots/` between the URDF root and `tip`.
pub fn load(file: &str, tip: &str) -> KinematicModel {
    KinematicModel::from_urdf_file(robot_path(file), &root_link(file), tip).unwrap()
}

/// Small deterministic RNG (xorshift64*).
pub struct Rng(pub u64);
impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    /// Uniform in [a, b).
    pub fn uniform(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// A smooth joint trajectory q_i(t) = a_i + b_i sin(w_i t + p_i) and its derivatives.
pub struct Traj {
    pub a: Vec<f64>,
    pub b: Vec<f64>,
    pub w: Vec<f64>,
    pub p: Vec<f64>,
}
impl Traj {
    pub fn random(n: usize, rng: &mut Rng) -> Self {
        let mut t = Traj {
            a: vec![],
            b: vec![],
            w: vec![],
            p: vec![],
        };
        for _ in 0..n {
            t.a.push(rng.uniform(-1.0, 1.0));
            t.b.push(rng.uniform(0.3, 1.0));
            t.w.push(rng.uniform(0.5, 2.0));
            t.p.push(rng.uniform(0.0, 6.0));
        }
        t
    }
    /// k-th derivative at t.
    pub fn d(&self, k: usize, t: f64) -> Vec<f64> {
        (0..self.a.len())
            .map(|i| {
                let ph = self.w[i] * t + self.p[i];
                let wk = self.w[i].powi(k as i32) * self.b[i];
                let base = match k % 4 {
                    0 => ph.sin(),
                    1 => ph.cos(),
                    2 => -ph.sin(),
                    _ => -ph.cos(),
                };
                (if k == 0 { self.a[i] } else { 0.0 }) + wk * base
            })
            .collect()
    }
    /// [q, q̇, …, q⁽ᵏ⁾] at t.
    pub fn upto(&self, k: usize, t: f64) -> Vec<Vec<f64>> {
        (0..=k).map(|j| self.d(j, t)).collect()
    }
}

/// Largest absolute entry difference relative to max(1, scale).
pub fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}
