//! Drive trains and joint friction: gear ratios, reflected rotor inertia, motor torques and
//! their limits, viscous, Coulomb and Stribeck friction, and the drive-data file (TOML) that
//! sits beside a URDF.
//!
//! # Drive-data file
//!
//! URDF carries only damping, Coulomb friction and the joint limits; everything else about a
//! drive goes into a small TOML file. Every key but `name` is optional: a missing key keeps
//! the current value, whose default comes from the URDF (see [`Drive`] and [`Friction`]).
//! The one exception is `static_friction`: when it is missing and the joint has no Stribeck
//! peak (`F_s = F_c`), it follows a changed `coulomb`, so that no peak appears.
//!
//! ```toml
//! # drives of robots/scara4.urdf
//! coulomb_smoothing = 0.01      # rad/s, for all joints unless a joint sets its own
//!
//! [[joint]]
//! name = "joint1"
//! gear_ratio = 50.0             # motor revolutions per joint revolution
//! rotor_inertia = 3.3e-6        # kg m², motor side
//! efficiency = 1.0              # (0, 1]
//! max_motor_torque = 0.336      # N m, motor side
//! max_motor_speed = 125.5       # rad/s, motor side
//! viscous = 0.5                 # N m s/rad, joint side
//! coulomb = 0.3                 # N m, joint side
//! static_friction = 0.3         # N m; above `coulomb` adds a Stribeck peak
//! stribeck_velocity = 0.05      # rad/s
//! ```
//!
//! Unknown keys and unknown joint names are errors; parse errors give line and column.
//!
//! The motor limits are motor-side values. Without a drive file they are the URDF's joint
//! effort and velocity limits (gear ratio 1, efficiency 1). An entry that changes
//! `gear_ratio` or `efficiency` without giving `max_motor_torque` (`max_motor_speed`) keeps
//! the joint-side limit the old value stood for: `max_motor_torque ← τ_max,joint / (i η)`
//! with `τ_max,joint` = old `max_motor_torque · i η`, and `max_motor_speed ← q̇_max,joint · i`
//! with `q̇_max,joint` = old `max_motor_speed / i`. So a file that sets only `gear_ratio = 50`
//! for a joint whose URDF says `effort = 16.8`, `velocity = 2.51` gives the motor limits
//! 0.336 N m and 125.5 rad/s, and the joint keeps its URDF limits; a value the entry gives
//! is taken as it is.

use crate::algorithms::{Workspace, check_args, check_finite};
use crate::error::{DynamicsError, Result};
use crate::model::DynamicModel;
use nalgebra::RealField;
use serde::Deserialize;

/// The drive train of one joint. Joint-side quantities relate to motor-side ones by the gear
/// ratio `i`: `q̇_mot = i q̇`, `τ_mot = τ / (i η)`.
///
/// Defaults (without a drive file): `i = 1`, no rotor inertia, `η = 1`, the motor torque limit
/// equal to the URDF effort limit and the motor speed limit equal to the URDF velocity limit
/// (infinite where the URDF gives none; 0 for a URDF `effort="0"`, an unactuated joint, as
/// bahn-kinematics reads it).
///
/// ```
/// let d = bahn_dynamics::Drive::default();
/// assert_eq!((d.gear_ratio, d.rotor_inertia, d.efficiency), (1.0, 0.0, 1.0));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drive {
    /// Gear ratio `i` (motor revolutions per joint revolution), > 0.
    pub gear_ratio: f64,
    /// Rotor inertia `J_m` on the motor side (kg m²); reflected as `i² J_m` onto the joint.
    pub rotor_inertia: f64,
    /// Gear efficiency `η ∈ (0, 1]`, applied as `τ_mot = τ / (i η)`.
    pub efficiency: f64,
    /// Motor torque limit (N m, motor side), `|τ_mot| ≤` this; ≥ 0 (0: unactuated).
    pub max_motor_torque: f64,
    /// Motor speed limit (rad/s, motor side), `|i q̇| ≤` this; ≥ 0.
    pub max_motor_speed: f64,
}

impl Default for Drive {
    fn default() -> Self {
        Self {
            gear_ratio: 1.0,
            rotor_inertia: 0.0,
            efficiency: 1.0,
            max_motor_torque: f64::INFINITY,
            max_motor_speed: f64::INFINITY,
        }
    }
}

/// Joint friction (joint side):
///
/// `τ_f(q̇) = d q̇ + (F_c + (F_s − F_c) exp(−(q̇/v_s)²)) σ(q̇)`
///
/// with viscous coefficient `d`, Coulomb level `F_c`, static (breakaway) level `F_s ≥ F_c`
/// and Stribeck velocity `v_s`. `σ` is `tanh(q̇/ε)` with the smoothing width `ε` in
/// [`FrictionMode::Smooth`] (for optimization: differentiable) and the sign function in
/// [`FrictionMode::Exact`] (for simulation). Defaults: `d` and `F_c` from the URDF
/// `<dynamics damping friction>`, `F_s = F_c` (no Stribeck peak), `v_s = 0.1 rad/s`,
/// `ε = 0.01 rad/s` (the SCARA4 benchmark's width).
///
/// ```
/// use bahn_dynamics::{Friction, FrictionMode};
/// let f = Friction { viscous: 0.5, coulomb: 0.3, static_friction: 0.3, ..Default::default() };
/// assert!((f.torque(2.0f64, FrictionMode::Exact) - 1.3).abs() < 1e-12);
/// assert!((f.torque(2.0f64, FrictionMode::Smooth) - (1.0 + 0.3 * (200.0f64).tanh())).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Friction {
    /// Viscous coefficient `d` (N m s/rad or N s/m), ≥ 0.
    pub viscous: f64,
    /// Coulomb level `F_c` (N m or N), ≥ 0.
    pub coulomb: f64,
    /// Static level `F_s ≥ F_c` (N m or N).
    pub static_friction: f64,
    /// Stribeck velocity `v_s` (rad/s or m/s), > 0.
    pub stribeck_velocity: f64,
    /// Smoothing width `ε` of the smooth sign (rad/s or m/s), > 0.
    pub smoothing: f64,
}

impl Default for Friction {
    fn default() -> Self {
        Self {
            viscous: 0.0,
            coulomb: 0.0,
            static_friction: 0.0,
            stribeck_velocity: 0.1,
            smoothing: 0.01,
        }
    }
}

/// How the sign of the velocity enters Coulomb and Stribeck friction.
///
/// ```
/// use bahn_dynamics::FrictionMode;
/// assert_ne!(FrictionMode::Smooth, FrictionMode::Exact);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrictionMode {
    /// `tanh(q̇/ε)`: smooth, for optimization.
    Smooth,
    /// `sign(q̇)` (0 at rest): for simulation and checking.
    Exact,
}

impl Friction {
    /// The friction torque at joint velocity `qd` (generic over the scalar type).
    ///
    /// ```
    /// use bahn_dynamics::{Friction, FrictionMode};
    /// let f = Friction { coulomb: 0.3, static_friction: 0.5, stribeck_velocity: 0.1, ..Default::default() };
    /// // Near rest the Stribeck peak raises the friction towards F_s.
    /// assert!(f.torque(0.001f64, FrictionMode::Exact) > 0.49);
    /// assert!((f.torque(10.0f64, FrictionMode::Exact) - 0.3).abs() < 1e-12);
    /// ```
    pub fn torque<T: RealField + Copy>(&self, qd: T, mode: FrictionMode) -> T {
        let c = |x: f64| -> T { nalgebra::convert(x) };
        if self.coulomb == 0.0 && self.static_friction == 0.0 {
            // viscous only: the same value without evaluating the sign and the Stribeck term
            return qd * c(self.viscous);
        }
        let sigma = match mode {
            FrictionMode::Smooth => {
                // tanh saturates to ±1 within 1 ulp beyond |x| = 20 (its slope there is
                // below 1e-17). Saturating explicitly keeps dual numbers finite: num-dual's
                // tanh is sinh/cosh, which overflows to ∞/∞ for |x| > 710.
                let x = qd / c(self.smoothing);
                if x > c(20.0) {
                    T::one()
                } else if x < c(-20.0) {
                    -T::one()
                } else {
                    x.tanh()
                }
            }
            FrictionMode::Exact => {
                if qd > T::zero() {
                    T::one()
                } else if qd < T::zero() {
                    -T::one()
                } else {
                    T::zero()
                }
            }
        };
        let ratio = qd / c(self.stribeck_velocity);
        let level: T =
            c(self.coulomb) + c(self.static_friction - self.coulomb) * (-(ratio * ratio)).exp();
        qd * c(self.viscous) + level * sigma
    }

    pub(crate) fn validate(&self, joint: &str) -> Result<()> {
        let bad = |reason: String| {
            Err(DynamicsError::InvalidDrive {
                joint: joint.to_string(),
                reason,
            })
        };
        let values = [
            self.viscous,
            self.coulomb,
            self.static_friction,
            self.stribeck_velocity,
            self.smoothing,
        ];
        if values.iter().any(|v| !v.is_finite()) {
            return bad(format!("friction parameters must be finite: {self:?}"));
        }
        if self.viscous < 0.0 || self.coulomb < 0.0 {
            return bad(format!(
                "viscous ({}) and Coulomb ({}) friction must be ≥ 0",
                self.viscous, self.coulomb
            ));
        }
        if self.static_friction < self.coulomb {
            return bad(format!(
                "static friction {} is below the Coulomb level {}",
                self.static_friction, self.coulomb
            ));
        }
        if !(self.stribeck_velocity > 0.0 && self.smoothing > 0.0) {
            return bad(format!(
                "Stribeck velocity ({}) and smoothing width ({}) must be > 0",
                self.stribeck_velocity, self.smoothing
            ));
        }
        Ok(())
    }
}

impl Drive {
    fn validate(&self, joint: &str) -> Result<()> {
        let bad = |reason: String| {
            Err(DynamicsError::InvalidDrive {
                joint: joint.to_string(),
                reason,
            })
        };
        if !(self.gear_ratio.is_finite() && self.gear_ratio > 0.0) {
            return bad(format!(
                "gear ratio must be finite and > 0, got {}",
                self.gear_ratio
            ));
        }
        if !(self.rotor_inertia.is_finite() && self.rotor_inertia >= 0.0) {
            return bad(format!(
                "rotor inertia must be finite and ≥ 0 kg m², got {}",
                self.rotor_inertia
            ));
        }
        if !(self.efficiency > 0.0 && self.efficiency <= 1.0) {
            return bad(format!(
                "efficiency must lie in (0, 1], got {}",
                self.efficiency
            ));
        }
        if !(self.max_motor_torque >= 0.0 && self.max_motor_speed >= 0.0) {
            return bad(format!(
                "motor limits must be ≥ 0 (0: an unactuated joint; torque {} N m, speed {} rad/s)",
                self.max_motor_torque, self.max_motor_speed
            ));
        }
        Ok(())
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DriveFile {
    coulomb_smoothing: Option<f64>,
    #[serde(default)]
    joint: Vec<JointEntry>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct JointEntry {
    name: String,
    gear_ratio: Option<f64>,
    rotor_inertia: Option<f64>,
    efficiency: Option<f64>,
    max_motor_torque: Option<f64>,
    max_motor_speed: Option<f64>,
    viscous: Option<f64>,
    coulomb: Option<f64>,
    static_friction: Option<f64>,
    stribeck_velocity: Option<f64>,
    coulomb_smoothing: Option<f64>,
}

impl DynamicModel {
    /// The drive of every joint.
    ///
    /// ```
    /// # use bahn_dynamics::DynamicModel;
    /// let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// let model = DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// assert_eq!(model.drives()[0].max_motor_torque, 16.8); // URDF effort, gear ratio 1
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn drives(&self) -> &[Drive] {
        &self.drives
    }

    /// The friction model of every joint.
    ///
    /// ```
    /// # use bahn_dynamics::DynamicModel;
    /// let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// let model = DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// assert_eq!(model.friction()[0].viscous, 0.5); // URDF <dynamics damping>
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn friction(&self) -> &[Friction] {
        &self.friction
    }

    /// Replaces the drives (one per joint, validated; nothing changes on error).
    ///
    /// ```
    /// # use bahn_dynamics::{DynamicModel, Drive};
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// let mut model = DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// let bad = vec![Drive { gear_ratio: -1.0, ..Drive::default() }; 4];
    /// assert!(model.set_drives(bad).is_err());
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn set_drives(&mut self, drives: Vec<Drive>) -> Result<()> {
        self.check_count("drives", drives.len())?;
        for (d, j) in drives.iter().zip(self.kinematics().joints()) {
            d.validate(&j.name)?;
        }
        self.drives = drives;
        self.refresh_stamp();
        Ok(())
    }

    /// Replaces the friction models (one per joint, validated; nothing changes on error).
    ///
    /// ```
    /// # use bahn_dynamics::{DynamicModel, Friction};
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// let mut model = DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// model.set_friction(vec![Friction::default(); 4])?;
    /// assert_eq!(model.friction()[3].coulomb, 0.0);
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn set_friction(&mut self, friction: Vec<Friction>) -> Result<()> {
        self.check_count("friction models", friction.len())?;
        for (f, j) in friction.iter().zip(self.kinematics().joints()) {
            f.validate(&j.name)?;
        }
        self.friction = friction;
        self.refresh_stamp();
        Ok(())
    }

    fn check_count(&self, what: &'static str, got: usize) -> Result<()> {
        if got != self.dof() {
            return Err(DynamicsError::DimensionMismatch {
                what,
                expected: self.dof(),
                got,
            });
        }
        Ok(())
    }

    /// Applies a drive-data file (TOML, format in the [module docs](crate::drives)).
    ///
    /// ```
    /// # use bahn_dynamics::DynamicModel;
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// let mut model = DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// let drives = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.drives.toml");
    /// model.load_drive_file(drives)?;
    /// assert_eq!(model.drives()[0].gear_ratio, 50.0);
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn load_drive_file(&mut self, path: impl AsRef<std::path::Path>) -> Result<()> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| DynamicsError::DriveFile {
            source_name: path.display().to_string(),
            message: e.to_string(),
        })?;
        self.apply_drive_data(&text, &path.display().to_string())
    }

    /// Applies drive data given as TOML text; `source_name` labels errors. All entries are
    /// validated before anything is changed.
    ///
    /// ```
    /// # use bahn_dynamics::{DynamicModel, DynamicsError};
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// let mut model = DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// let err = model.apply_drive_data("[[joint]]\nname = \"joint9\"\n", "inline").unwrap_err();
    /// assert!(matches!(err, DynamicsError::UnknownJoint { .. }));
    /// let err = model.apply_drive_data("[[joint]]\nname = \"joint1\"\ngear = 3\n", "inline").unwrap_err();
    /// assert!(err.to_string().contains("line 3"), "{err}");
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn apply_drive_data(&mut self, toml_text: &str, source_name: &str) -> Result<()> {
        let file: DriveFile = toml::from_str(toml_text).map_err(|e| DynamicsError::DriveFile {
            source_name: source_name.to_string(),
            message: e.to_string().trim_end().to_string(),
        })?;
        let mut drives = self.drives.clone();
        let mut friction = self.friction.clone();
        if let Some(eps) = file.coulomb_smoothing {
            for f in &mut friction {
                f.smoothing = eps;
            }
        }
        for entry in &file.joint {
            let Some(i) = self
                .kinematics()
                .joints()
                .iter()
                .position(|j| j.name == entry.name)
            else {
                return Err(DynamicsError::UnknownJoint {
                    joint: entry.name.clone(),
                });
            };
            let d = &mut drives[i];
            let set = |target: &mut f64, value: Option<f64>| {
                if let Some(v) = value {
                    *target = v;
                }
            };
            // the joint-side limits the current motor limits stand for (see the module docs)
            let joint_torque_limit = d.max_motor_torque * d.gear_ratio * d.efficiency;
            let joint_speed_limit = d.max_motor_speed / d.gear_ratio;
            set(&mut d.gear_ratio, entry.gear_ratio);
            set(&mut d.rotor_inertia, entry.rotor_inertia);
            set(&mut d.efficiency, entry.efficiency);
            d.max_motor_torque = match entry.max_motor_torque {
                Some(v) => v,
                None => joint_torque_limit / (d.gear_ratio * d.efficiency),
            };
            d.max_motor_speed = match entry.max_motor_speed {
                Some(v) => v,
                None => joint_speed_limit * d.gear_ratio,
            };
            let f = &mut friction[i];
            set(&mut f.viscous, entry.viscous);
            // Without an explicit static level, keep "no Stribeck peak" when F_c changes (the
            // static level follows F_c); an existing peak is kept, raised to F_c if needed.
            let had_peak = f.static_friction > f.coulomb;
            set(&mut f.coulomb, entry.coulomb);
            f.static_friction = match entry.static_friction {
                Some(v) => v,
                None if had_peak => f.static_friction.max(f.coulomb),
                None => f.coulomb,
            };
            set(&mut f.stribeck_velocity, entry.stribeck_velocity);
            set(&mut f.smoothing, entry.coulomb_smoothing);
        }
        self.set_drives(drives)?;
        self.set_friction(friction)
    }

    /// Friction torques `τ_f(q̇)` of all joints.
    ///
    /// # Errors
    /// [`DynamicsError::DimensionMismatch`] for a slice whose length is not the number of
    /// joints; [`DynamicsError::NonFinite`] for a NaN or infinite entry of `qd` (of a dual
    /// number: its value part), naming the entry.
    ///
    /// ```
    /// # use bahn_dynamics::{DynamicModel, FrictionMode};
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// let model = DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// let mut f = [0.0f64; 4];
    /// model.friction_torques(&[1.0, 0.0, -1.0, 0.0], FrictionMode::Exact, &mut f)?;
    /// assert!((f[0] - 0.8).abs() < 1e-12 && f[1] == 0.0 && (f[2] + 0.3).abs() < 1e-12);
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn friction_torques<T: RealField + Copy>(
        &self,
        qd: &[T],
        mode: FrictionMode,
        out: &mut [T],
    ) -> Result<()> {
        self.check_count("qd", qd.len())?;
        self.check_count("out", out.len())?;
        check_finite(&[("qd", qd)])?;
        for ((o, f), &v) in out.iter_mut().zip(&self.friction).zip(qd) {
            *o = f.torque(v, mode);
        }
        Ok(())
    }

    /// Joint torques including the drive trains and friction:
    /// `τ = M(q) q̈ + C(q, q̇) q̇ + g(q) + diag(i² J_m) q̈ + τ_f(q̇)` (the thesis' (4.2.1f) with
    /// the drive model of the SCARA4 benchmark).
    ///
    /// # Errors
    /// [`DynamicsError::DimensionMismatch`] for a slice whose length is not the number of
    /// joints (or a workspace of another model); [`DynamicsError::NonFinite`] for a NaN or
    /// infinite entry of `q`, `qd` or `qdd` (of a dual number: its value part), naming the
    /// argument and the entry.
    ///
    /// ```
    /// # use bahn_dynamics::{DynamicModel, FrictionMode, Workspace};
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// let mut model = DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// model.load_drive_file(concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.drives.toml"))?;
    /// let mut ws = Workspace::new(&model);
    /// let mut tau = [0.0f64; 4];
    /// model.joint_torques(&mut ws, &[0.0; 4], &[0.0; 4], &[1.0, 0.0, 0.0, 0.0], FrictionMode::Smooth, &mut tau)?;
    /// assert!(tau[0] > 8.25e-3); // at least the reflected rotor inertia of joint 1
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn joint_torques<T: RealField + Copy>(
        &self,
        ws: &mut Workspace<T>,
        q: &[T],
        qd: &[T],
        qdd: &[T],
        mode: FrictionMode,
        tau: &mut [T],
    ) -> Result<()> {
        self.rnea(ws, q, qd, qdd, tau)?;
        for i in 0..self.dof() {
            let d = &self.drives[i];
            let reflected: T = nalgebra::convert(d.gear_ratio * d.gear_ratio * d.rotor_inertia);
            tau[i] += reflected * qdd[i] + self.friction[i].torque(qd[i], mode);
        }
        Ok(())
    }

    /// Motor torques `τ_mot = τ / (i η)` (N m, motor side) for the joint torques of
    /// [`DynamicModel::joint_torques`].
    ///
    /// # Errors
    /// [`DynamicsError::DimensionMismatch`] for a slice whose length is not the number of
    /// joints (or a workspace of another model); [`DynamicsError::NonFinite`] for a NaN or
    /// infinite entry of `q`, `qd` or `qdd` (of a dual number: its value part), naming the
    /// argument and the entry.
    ///
    /// ```
    /// # use bahn_dynamics::{DynamicModel, FrictionMode, Workspace};
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// let mut model = DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// model.load_drive_file(concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.drives.toml"))?;
    /// let mut ws = Workspace::new(&model);
    /// let (mut tau, mut mot) = ([0.0f64; 4], [0.0f64; 4]);
    /// let (q, qd, qdd) = ([0.1; 4], [0.5; 4], [2.0; 4]);
    /// model.joint_torques(&mut ws, &q, &qd, &qdd, FrictionMode::Smooth, &mut tau)?;
    /// model.motor_torques(&mut ws, &q, &qd, &qdd, FrictionMode::Smooth, &mut mot)?;
    /// assert!((mot[0] - tau[0] / 50.0).abs() < 1e-12);
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn motor_torques<T: RealField + Copy>(
        &self,
        ws: &mut Workspace<T>,
        q: &[T],
        qd: &[T],
        qdd: &[T],
        mode: FrictionMode,
        out: &mut [T],
    ) -> Result<()> {
        self.joint_torques(ws, q, qd, qdd, mode, out)?;
        for (o, d) in out.iter_mut().zip(&self.drives) {
            *o /= nalgebra::convert::<f64, T>(d.gear_ratio * d.efficiency);
        }
        Ok(())
    }

    /// Forward dynamics with the drive trains and friction:
    /// `(M(q) + diag(i² J_m)) q̈ = τ − C(q, q̇) q̇ − g(q) − τ_f(q̇)` (joint torques `τ`).
    ///
    /// # Errors
    /// [`DynamicsError::DimensionMismatch`] for a slice whose length is not the number of
    /// joints (or a workspace of another model); [`DynamicsError::NonFinite`] for a NaN or
    /// infinite entry of `q`, `qd` or `tau` (of a dual number: its value part), naming the
    /// argument and the entry; [`DynamicsError::MassMatrixNotPositiveDefinite`] when the mass
    /// matrix with the reflected inertias is not positive definite.
    ///
    /// ```
    /// # use bahn_dynamics::{DynamicModel, FrictionMode, Workspace};
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// let mut model = DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// model.load_drive_file(concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.drives.toml"))?;
    /// let mut ws = Workspace::new(&model);
    /// let (q, qd, qdd) = ([0.1, 0.2, 0.3, 0.4], [0.5, -0.5, 1.0, 0.0], [1.0, 2.0, -1.0, 0.5]);
    /// let mut tau = [0.0f64; 4];
    /// model.joint_torques(&mut ws, &q, &qd, &qdd, FrictionMode::Exact, &mut tau)?;
    /// let mut back = [0.0f64; 4];
    /// model.forward_dynamics_with_drives(&mut ws, &q, &qd, &tau, FrictionMode::Exact, &mut back)?;
    /// for i in 0..4 { assert!((back[i] - qdd[i]).abs() < 1e-9); }
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn forward_dynamics_with_drives<T: RealField + Copy>(
        &self,
        ws: &mut Workspace<T>,
        q: &[T],
        qd: &[T],
        tau: &[T],
        mode: FrictionMode,
        qdd: &mut [T],
    ) -> Result<()> {
        check_args(
            self,
            ws,
            &[
                ("q", q.len()),
                ("qd", qd.len()),
                ("tau", tau.len()),
                ("qdd", qdd.len()),
            ],
        )?;
        check_finite(&[("q", q), ("qd", qd), ("tau", tau)])?;
        self.bias_unchecked(ws, q, qd, qdd);
        for i in 0..self.dof() {
            qdd[i] = tau[i] - qdd[i] - self.friction[i].torque(qd[i], mode);
        }
        // the RNEA of the bias torques placed the joints at q
        self.crba_placed(ws);
        ws.add_reflected_inertia(&self.drives);
        self.solve_mass(ws, qdd)
    }

    /// The time derivative `τ̇ = ∂τ/∂q q̇ + ∂τ/∂q̇ q̈ + ∂τ/∂q̈ q⃛` of the joint torques of
    /// [`DynamicModel::joint_torques`] along a trajectory, exactly: one RNEA pass in dual
    /// numbers seeded with the next derivative of each argument. Path-tracking problems with
    /// torque-rate limits need it.
    ///
    /// # Errors
    /// [`DynamicsError::DimensionMismatch`] for a slice whose length is not the number of
    /// joints; [`DynamicsError::NonFinite`] for a NaN or infinite entry of `q`, `qd`, `qdd` or
    /// `qddd`, naming the argument and the entry.
    ///
    /// ```
    /// # use bahn_dynamics::{DynamicModel, FrictionMode};
    /// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/scara4.urdf");
    /// let model = DynamicModel::from_urdf_file(path, "base_link", "ee")?;
    /// let (mut tau, mut rate) = ([0.0; 4], [0.0; 4]);
    /// model.joint_torque_rates(&[0.1; 4], &[0.0; 4], &[1.0; 4], &[0.0; 4], FrictionMode::Smooth, &mut tau, &mut rate)?;
    /// // At rest only friction changes: d/dt (d q̇ + c tanh(q̇/ε)) = (d + c/ε) q̈ at q̇ = 0.
    /// let expected = [0.5 + 0.3 / 0.01, 0.5 + 0.3 / 0.01, 0.2 + 0.1 / 0.01, 0.2 + 0.1 / 0.01];
    /// for i in 0..4 { assert!((rate[i] - expected[i]).abs() < 1e-9); }
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn joint_torque_rates(
        &self,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        qddd: &[f64],
        mode: FrictionMode,
        tau: &mut [f64],
        rate: &mut [f64],
    ) -> Result<()> {
        use num_dual::Dual64;
        for (what, len) in [
            ("q", q.len()),
            ("qd", qd.len()),
            ("qdd", qdd.len()),
            ("qddd", qddd.len()),
            ("tau", tau.len()),
            ("rate", rate.len()),
        ] {
            self.check_count(what, len)?;
        }
        // the rates' seeds are the dual parts, which the dual RNEA's own check does not see
        check_finite(&[("q", q), ("qd", qd), ("qdd", qdd), ("qddd", qddd)])?;
        let seed = |x: &[f64], dx: &[f64]| -> Vec<Dual64> {
            x.iter().zip(dx).map(|(&v, &d)| Dual64::new(v, d)).collect()
        };
        let (qx, qdx, qddx) = (seed(q, qd), seed(qd, qdd), seed(qdd, qddd));
        let mut ws = Workspace::<Dual64>::new(self);
        let mut out = vec![Dual64::from(0.0); self.dof()];
        self.joint_torques(&mut ws, &qx, &qdx, &qddx, mode, &mut out)?;
        for i in 0..self.dof() {
            tau[i] = out[i].re;
            rate[i] = out[i].eps;
        }
        Ok(())
    }

    /// Motor torques (N m, motor side) along a joint trajectory given as a B-spline
    /// `q(t)` with `dim = dof` (time in seconds), at the times `times`: row `k` of the result
    /// (`times.len() × dof`, row-major) belongs to `times[k]`.
    ///
    /// # Errors
    /// [`DynamicsError::DimensionMismatch`] for a trajectory whose dimension is not the number
    /// of joints; [`DynamicsError::NonFinite`] for a NaN or infinite entry of `times`;
    /// [`DynamicsError::Trajectory`] for a time outside the trajectory's domain.
    ///
    /// ```
    /// # use bahn_dynamics::{DynamicModel, FrictionMode};
    /// use bahn_bspline::{BSpline, KnotVector};
    /// # let robots = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots");
    /// # let mut model = DynamicModel::from_urdf_file(format!("{robots}/scara4.urdf"), "base_link", "ee")?;
    /// # model.load_drive_file(format!("{robots}/scara4.drives.toml"))?;
    /// // All four joints move from 0 to 0.5 rad in 1 s along one cubic.
    /// let knots = KnotVector::open_uniform_on(3, 4, 0.0, 1.0)?;
    /// let ctrl = [0.0, 0.0, 0.5, 0.5].iter().flat_map(|&v| [v; 4]).collect();
    /// let q = BSpline::new(knots, 4, ctrl)?;
    /// let tau = model.motor_torques_along(&q, &[0.0, 0.5, 1.0], FrictionMode::Smooth)?;
    /// assert_eq!(tau.len(), 12);
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn motor_torques_along(
        &self,
        trajectory: &bahn_bspline::BSpline,
        times: &[f64],
        mode: FrictionMode,
    ) -> Result<Vec<f64>> {
        let n = self.dof();
        if trajectory.dim() != n {
            return Err(DynamicsError::DimensionMismatch {
                what: "trajectory dimension",
                expected: n,
                got: trajectory.dim(),
            });
        }
        check_finite(&[("times", times)])?;
        let mut spline_ws = trajectory.workspace();
        let mut ws = Workspace::new(self);
        let mut derivs = vec![0.0; 3 * n];
        let mut out = vec![0.0; times.len() * n];
        for (k, &t) in times.iter().enumerate() {
            trajectory.derivatives_into(t, 2, &mut spline_ws, &mut derivs)?;
            let (q, rest) = derivs.split_at(n);
            let (qd, qdd) = rest.split_at(n);
            self.motor_torques(&mut ws, q, qd, qdd, mode, &mut out[k * n..(k + 1) * n])?;
        }
        Ok(out)
    }

    /// The motor limits a state breaks: for each joint whose motor torque `|τ_mot|` or motor
    /// speed `|i q̇|` exceeds its limit, a [`LimitViolation`]. Empty when the state is admissible.
    /// A NaN or infinite velocity or torque is an error ([`DynamicsError::NonFinite`]), never
    /// an admissible state.
    ///
    /// ```
    /// # use bahn_dynamics::{DynamicModel, LimitKind};
    /// # let robots = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots");
    /// # let mut model = DynamicModel::from_urdf_file(format!("{robots}/scara4.urdf"), "base_link", "ee")?;
    /// # model.load_drive_file(format!("{robots}/scara4.drives.toml"))?;
    /// let v = model.motor_limit_violations(&[3.0, 0.0, 0.0, 0.0], &[0.4, 0.0, 0.0, 0.0])?;
    /// assert_eq!(v.len(), 2); // joint 1: 150 rad/s > 125.5 and 0.4 N m > 0.336
    /// assert_eq!(v[0].kind, LimitKind::MotorSpeed);
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn motor_limit_violations(
        &self,
        qd: &[f64],
        motor_torques: &[f64],
    ) -> Result<Vec<LimitViolation>> {
        self.check_count("qd", qd.len())?;
        self.check_count("motor torques", motor_torques.len())?;
        check_finite(&[("qd", qd), ("motor torques", motor_torques)])?;
        let mut out = Vec::new();
        for (i, d) in self.drives.iter().enumerate() {
            let speed = (d.gear_ratio * qd[i]).abs();
            if speed > d.max_motor_speed {
                out.push(LimitViolation {
                    joint: i,
                    kind: LimitKind::MotorSpeed,
                    value: speed,
                    limit: d.max_motor_speed,
                });
            }
            let torque = motor_torques[i].abs();
            if torque > d.max_motor_torque {
                out.push(LimitViolation {
                    joint: i,
                    kind: LimitKind::MotorTorque,
                    value: torque,
                    limit: d.max_motor_torque,
                });
            }
        }
        Ok(out)
    }
}

/// Which drive limit is broken.
///
/// ```
/// assert_ne!(bahn_dynamics::LimitKind::MotorSpeed, bahn_dynamics::LimitKind::MotorTorque);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LimitKind {
    /// `|i q̇| > max_motor_speed` (rad/s).
    MotorSpeed,
    /// `|τ_mot| > max_motor_torque` (N m).
    MotorTorque,
}

/// A broken drive limit: joint index, which limit, the magnitude reached and the limit.
///
/// ```
/// use bahn_dynamics::{LimitKind, LimitViolation};
/// let v = LimitViolation { joint: 0, kind: LimitKind::MotorTorque, value: 0.4, limit: 0.336 };
/// assert!(v.value > v.limit);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimitViolation {
    /// Joint index (0-based).
    pub joint: usize,
    /// Which limit.
    pub kind: LimitKind,
    /// The magnitude reached (rad/s or N m, motor side).
    pub value: f64,
    /// The limit.
    pub limit: f64,
}
