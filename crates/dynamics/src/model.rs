//! The dynamic model: a kinematic chain plus validated mass properties, gravity and payload.

use crate::drives::{Drive, Friction};
use crate::error::{DynamicsError, Result};
use bahn_kinematics::{Inertial, JointKind, KinematicModel};
use nalgebra::{Isometry3, Matrix3, Vector3};

/// Mass properties of a rigid body: mass (kg), centre of mass (m) and inertia tensor about
/// the centre of mass (kg m²), both in the axes of the frame they are attached to.
///
/// ```
/// use bahn_dynamics::RigidInertia;
/// use nalgebra::{Matrix3, Vector3};
/// let payload = RigidInertia::new(2.0, Vector3::new(0.0, 0.0, 0.05), Matrix3::from_diagonal_element(1e-3))?;
/// assert_eq!(payload.mass(), 2.0);
/// assert!(RigidInertia::new(-1.0, Vector3::zeros(), Matrix3::identity()).is_err());
/// # Ok::<(), bahn_dynamics::DynamicsError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidInertia {
    mass: f64,
    com: Vector3<f64>,
    inertia: Matrix3<f64>,
}

impl RigidInertia {
    /// Validated mass properties; errors name the body as "payload" (see
    /// [`RigidInertia::named`] for links).
    ///
    /// ```
    /// # use bahn_dynamics::RigidInertia;
    /// # use nalgebra::{Matrix3, Vector3};
    /// // Principal moments 1, 1, 3 violate the triangle inequality 1 + 1 ≥ 3.
    /// let i = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 3.0));
    /// assert!(RigidInertia::new(1.0, Vector3::zeros(), i).is_err());
    /// ```
    pub fn new(mass: f64, com: Vector3<f64>, inertia: Matrix3<f64>) -> Result<Self> {
        Self::named("payload", mass, com, inertia)
    }

    /// [`RigidInertia::named`] with a choice of check (see [`InertiaCheck`]).
    ///
    /// ```
    /// # use bahn_dynamics::{InertiaCheck, RigidInertia};
    /// # use nalgebra::{Matrix3, Vector3};
    /// let i = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 3.0));
    /// assert!(RigidInertia::checked("l", 1.0, Vector3::zeros(), i, InertiaCheck::Physical).is_err());
    /// assert!(RigidInertia::checked("l", 1.0, Vector3::zeros(), i, InertiaCheck::SemiDefinite).is_ok());
    /// ```
    pub fn checked(
        name: &str,
        mass: f64,
        com: Vector3<f64>,
        inertia: Matrix3<f64>,
        check: InertiaCheck,
    ) -> Result<Self> {
        Self::validate(name, mass, com, inertia, check)
    }

    /// Validated mass properties of the body `name`: finite values, mass > 0, a symmetric
    /// inertia tensor whose principal moments are non-negative and satisfy the triangle
    /// inequality (`I1 + I2 ≥ I3` for every permutation, relative tolerance 1e-9). A zero
    /// principal moment is accepted (the thin-rod idealization, e.g. the SCARA4 links of the
    /// thesis); a negative one is not.
    ///
    /// ```
    /// # use bahn_dynamics::RigidInertia;
    /// # use nalgebra::{Matrix3, Vector3};
    /// let err = RigidInertia::named("link3", 0.0, Vector3::zeros(), Matrix3::identity()).unwrap_err();
    /// assert!(err.to_string().contains("link3"));
    /// ```
    pub fn named(name: &str, mass: f64, com: Vector3<f64>, inertia: Matrix3<f64>) -> Result<Self> {
        Self::validate(name, mass, com, inertia, InertiaCheck::Physical)
    }

    fn validate(
        name: &str,
        mass: f64,
        com: Vector3<f64>,
        inertia: Matrix3<f64>,
        check: InertiaCheck,
    ) -> Result<Self> {
        let bad = |reason: String| DynamicsError::InvalidInertia {
            link: name.to_string(),
            reason,
        };
        if !mass.is_finite()
            || com.iter().any(|v| !v.is_finite())
            || inertia.iter().any(|v| !v.is_finite())
        {
            return Err(bad(format!(
                "non-finite mass properties (mass {mass}, com {com:?})"
            )));
        }
        if !(mass > 0.0) {
            return Err(bad(format!("mass must be positive, got {mass} kg")));
        }
        let asym = (inertia - inertia.transpose()).abs().max();
        let scale = inertia.abs().max();
        if asym > 1e-12 * scale.max(f64::MIN_POSITIVE) {
            return Err(bad(format!(
                "inertia tensor is not symmetric (asymmetry {asym:e})"
            )));
        }
        let eig = inertia.symmetric_eigenvalues();
        let mut l = [eig[0], eig[1], eig[2]];
        l.sort_by(|a, b| a.total_cmp(b));
        if !(l[0] >= -1e-12 * scale) {
            return Err(bad(format!(
                "inertia tensor is not positive semi-definite (principal moments {:e}, {:e}, {:e} kg m²)",
                l[0], l[1], l[2]
            )));
        }
        if check == InertiaCheck::Physical && l[0] + l[1] < l[2] * (1.0 - 1e-9) {
            return Err(bad(format!(
                "principal moments {:e}, {:e}, {:e} kg m² violate the triangle inequality",
                l[0], l[1], l[2]
            )));
        }
        Ok(Self { mass, com, inertia })
    }

    /// Mass (kg).
    ///
    /// ```
    /// # use bahn_dynamics::RigidInertia;
    /// # use nalgebra::{Matrix3, Vector3};
    /// assert_eq!(RigidInertia::new(3.0, Vector3::zeros(), Matrix3::identity()).unwrap().mass(), 3.0);
    /// ```
    pub fn mass(&self) -> f64 {
        self.mass
    }

    /// Centre of mass (m).
    ///
    /// ```
    /// # use bahn_dynamics::RigidInertia;
    /// # use nalgebra::{Matrix3, Vector3};
    /// let b = RigidInertia::new(1.0, Vector3::x(), Matrix3::identity()).unwrap();
    /// assert_eq!(b.com(), Vector3::x());
    /// ```
    pub fn com(&self) -> Vector3<f64> {
        self.com
    }

    /// Inertia tensor about the centre of mass (kg m²).
    ///
    /// ```
    /// # use bahn_dynamics::RigidInertia;
    /// # use nalgebra::{Matrix3, Vector3};
    /// let b = RigidInertia::new(1.0, Vector3::x(), Matrix3::identity()).unwrap();
    /// assert_eq!(b.inertia(), Matrix3::identity());
    /// ```
    pub fn inertia(&self) -> Matrix3<f64> {
        self.inertia
    }
}

/// How strictly link inertials are checked when a model is built.
///
/// ```
/// assert_eq!(bahn_dynamics::InertiaCheck::default(), bahn_dynamics::InertiaCheck::Physical);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum InertiaCheck {
    /// Mass > 0, inertia tensor symmetric positive semi-definite and its principal moments
    /// satisfying the triangle inequality: every physical rigid body passes.
    #[default]
    Physical,
    /// Mass > 0 and a symmetric positive semi-definite inertia tensor only. For vendor data
    /// that violates the triangle inequality (the Franka Panda URDF's `link4`, for example,
    /// has principal moments 3.7e-3, 8.0e-3, 12.7e-3 kg m²); the algorithms stay well defined.
    SemiDefinite,
}

/// Mass properties in the form the recursive algorithms use: mass `m`, first moment
/// `h = m c` and the inertia tensor `I_o` about the body-frame origin, in body axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct BodyInertia {
    pub(crate) mass: f64,
    pub(crate) first_moment: Vector3<f64>,
    pub(crate) inertia: Matrix3<f64>,
}

impl BodyInertia {
    pub(crate) fn zero() -> Self {
        Self {
            mass: 0.0,
            first_moment: Vector3::zeros(),
            inertia: Matrix3::zeros(),
        }
    }

    /// Adds a body given at `pose` (its frame in this body's frame).
    pub(crate) fn add(&mut self, body: &RigidInertia, pose: &Isometry3<f64>) {
        let r = pose.rotation.to_rotation_matrix().into_inner();
        let c = pose * nalgebra::Point3::from(body.com);
        let c = c.coords;
        let cx = c.cross_matrix();
        self.mass += body.mass;
        self.first_moment += body.mass * c;
        self.inertia += r * body.inertia * r.transpose() - body.mass * cx * cx;
    }
}

/// Per-joint constants of the recursion, in internal body frames.
///
/// The recursions work in "aligned" body frames: body `i`'s URDF frame rotated by `align_i`
/// (with `align_i e_z = s_i`, the joint axis), so that every joint moves about or along its
/// local z axis. A joint step is then `R = A Rz(q)` (12 multiplications instead of a
/// Rodrigues rotation) and every projection on the axis is a z component.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct JointData {
    /// `A_i = align_{i−1}ᵀ R0_i align_i`: the aligned joint frame at q = 0 in the aligned
    /// previous body frame.
    pub(crate) rotation: Matrix3<f64>,
    /// Origin of the joint frame in the aligned previous body frame.
    pub(crate) position: Vector3<f64>,
    /// `align_i`: the rotation from the aligned to the URDF body frame.
    pub(crate) align: Matrix3<f64>,
    pub(crate) prismatic: bool,
}

/// A rotation that maps e_z onto the unit vector `axis`.
fn align_z_to(axis: &Vector3<f64>) -> Matrix3<f64> {
    match nalgebra::Rotation3::rotation_between(&Vector3::z(), axis) {
        Some(r) => r.into_inner(),
        // Antiparallel: half a turn about x.
        None => Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0),
    }
}

/// An immutable dynamic model of a serial chain: the kinematic model, the mass properties
/// of every body (links rigidly attached through fixed joints are merged), the gravity vector
/// (m/s², base frame, default (0, 0, −9.81)) and an optional payload at the tip frame that
/// can be changed without rebuilding the model.
///
/// Algorithms take the model plus a reusable [`Workspace`](crate::Workspace) and are generic
/// over the scalar type (`f64`, or num-dual numbers for exact derivatives).
///
/// ```
/// use bahn_dynamics::{DynamicModel, RigidInertia};
/// use bahn_kinematics::ChainBuilder;
/// use nalgebra::{Isometry3, Matrix3, Vector3};
/// // A point-like pendulum: one revolute joint about y, a 1 kg body 0.5 m down the x axis.
/// let kin = ChainBuilder::new("pendulum")
///     .revolute("j1", Isometry3::identity(), Vector3::y())
///     .build()?;
/// let link = RigidInertia::new(1.0, Vector3::new(0.5, 0.0, 0.0), Matrix3::from_diagonal_element(1e-4))?;
/// let model = DynamicModel::with_inertias(kin, &[link])?;
/// assert_eq!(model.dof(), 1);
/// # Ok::<(), bahn_dynamics::DynamicsError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct DynamicModel {
    kinematics: KinematicModel,
    pub(crate) joints: Vec<JointData>,
    /// Mass properties of body `j + 1` (moved by joint `j`) without the payload.
    links: Vec<BodyInertia>,
    /// `links` with the payload folded into the last body: what the algorithms use.
    pub(crate) bodies: Vec<BodyInertia>,
    payload: Option<RigidInertia>,
    pub(crate) gravity: Vector3<f64>,
    pub(crate) drives: Vec<Drive>,
    pub(crate) friction: Vec<Friction>,
    /// Identifies this model's numbers: a fresh value at construction and after every change,
    /// so that workspaces holding converted constants notice a changed model.
    pub(crate) stamp: u64,
}

impl DynamicModel {
    /// Marks the model's numbers as changed (workspaces re-convert their constants).
    pub(crate) fn refresh_stamp(&mut self) {
        self.stamp = next_stamp();
    }
}

fn next_stamp() -> u64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static NEXT: AtomicU64 = AtomicU64::new(1);
    NEXT.fetch_add(1, Ordering::Relaxed)
}

impl DynamicModel {
    /// The dynamic model of a kinematic chain read from URDF, with the link inertials of the
    /// URDF. Links without `<inertial>` are massless; an inertial that is not physical is an
    /// error naming the link.
    ///
    /// ```
    /// # use bahn_dynamics::DynamicModel;
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Vector3};
    /// let kin = ChainBuilder::new("massless").revolute("j1", Isometry3::identity(), Vector3::z()).build()?;
    /// let model = DynamicModel::new(kin)?;
    /// assert_eq!(model.total_mass(), 0.0);
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn new(kinematics: KinematicModel) -> Result<Self> {
        Self::with_check(kinematics, InertiaCheck::Physical)
    }

    /// [`DynamicModel::new`] with a choice of inertia check.
    ///
    /// ```
    /// # use bahn_dynamics::{DynamicModel, InertiaCheck};
    /// let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/panda.urdf");
    /// let kin = bahn_kinematics::KinematicModel::from_urdf_file(path, "base", "fer_link8")?;
    /// assert!(DynamicModel::new(kin.clone()).is_err()); // fer_link4 breaks the triangle inequality
    /// assert_eq!(DynamicModel::with_check(kin, InertiaCheck::SemiDefinite)?.dof(), 7);
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn with_check(kinematics: KinematicModel, check: InertiaCheck) -> Result<Self> {
        let n = kinematics.dof();
        let mut links = vec![BodyInertia::zero(); n];
        for frame in kinematics.frames() {
            let Some(Inertial { mass, com, inertia }) = frame.inertial else {
                continue;
            };
            let body = RigidInertia::validate(&frame.name, mass, com, inertia, check)?;
            if frame.body >= 1 {
                links[frame.body - 1].add(&body, &frame.offset);
            }
        }
        Self::assemble(kinematics, links)
    }

    /// The model with explicitly given mass properties, one per movable joint (body `j + 1`,
    /// in its body frame), ignoring any inertials of the kinematic model.
    ///
    /// ```
    /// # use bahn_dynamics::{DynamicModel, RigidInertia};
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Matrix3, Vector3};
    /// let kin = ChainBuilder::new("r").revolute("j1", Isometry3::identity(), Vector3::z()).build()?;
    /// assert!(DynamicModel::with_inertias(kin, &[]).is_err()); // one inertia per joint needed
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn with_inertias(kinematics: KinematicModel, bodies: &[RigidInertia]) -> Result<Self> {
        if bodies.len() != kinematics.dof() {
            return Err(DynamicsError::DimensionMismatch {
                what: "body inertias",
                expected: kinematics.dof(),
                got: bodies.len(),
            });
        }
        let links = bodies
            .iter()
            .map(|b| {
                let mut acc = BodyInertia::zero();
                acc.add(b, &Isometry3::identity());
                acc
            })
            .collect();
        Self::assemble(kinematics, links)
    }

    /// Reads a URDF file and builds the chain from `base` to `tip` (link names) with its
    /// inertials.
    ///
    /// ```
    /// # use bahn_dynamics::DynamicModel;
    /// assert!(DynamicModel::from_urdf_file("no/such/file.urdf", "base", "tip").is_err());
    /// ```
    pub fn from_urdf_file(
        path: impl AsRef<std::path::Path>,
        base: &str,
        tip: &str,
    ) -> Result<Self> {
        Self::new(KinematicModel::from_urdf_file(path, base, tip)?)
    }

    fn assemble(kinematics: KinematicModel, links: Vec<BodyInertia>) -> Result<Self> {
        // the kinematic model's limits: ∞ where the URDF gives none, and a zero effort
        // (velocity) a zero limit — an unactuated (immovable) joint, not an unlimited one
        let limit = |v: f64| {
            if v.is_finite() && v >= 0.0 {
                v
            } else {
                f64::INFINITY
            }
        };
        let drives = kinematics
            .joints()
            .iter()
            .map(|j| Drive {
                max_motor_torque: limit(j.limits.effort),
                max_motor_speed: limit(j.limits.velocity),
                ..Drive::default()
            })
            .collect();
        let friction: Vec<Friction> = kinematics
            .joints()
            .iter()
            .map(|j| Friction {
                viscous: j.dynamics.damping,
                coulomb: j.dynamics.friction,
                static_friction: j.dynamics.friction,
                ..Friction::default()
            })
            .collect();
        for (f, j) in friction.iter().zip(kinematics.joints()) {
            f.validate(&j.name)?;
        }
        let mut joints: Vec<JointData> = Vec::with_capacity(kinematics.dof());
        let mut previous = Matrix3::identity();
        for j in kinematics.joints() {
            let align = align_z_to(&j.axis.normalize());
            let r0 = j.origin.rotation.to_rotation_matrix().into_inner();
            joints.push(JointData {
                rotation: previous.transpose() * r0 * align,
                position: previous.transpose() * j.origin.translation.vector,
                align,
                prismatic: j.kind == JointKind::Prismatic,
            });
            previous = align;
        }
        let mut model = Self {
            kinematics,
            joints,
            bodies: links.clone(),
            links,
            payload: None,
            gravity: Vector3::new(0.0, 0.0, -9.81),
            drives,
            friction,
            stamp: next_stamp(),
        };
        model.refresh_bodies();
        Ok(model)
    }

    /// Number of joints.
    ///
    /// ```
    /// # use bahn_dynamics::DynamicModel;
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Vector3};
    /// let kin = ChainBuilder::new("r").revolute("j1", Isometry3::identity(), Vector3::z()).build()?;
    /// assert_eq!(DynamicModel::new(kin)?.dof(), 1);
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Identifies the model's numbers: a fresh value when a model is built and after every
    /// change of its gravity, payload, drives or friction; a clone keeps it. Caches of
    /// results derived from a model (as the lower crates' workspaces hold) compare it to
    /// notice a different or changed model.
    ///
    /// ```
    /// # use bahn_dynamics::DynamicModel;
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Vector3};
    /// let kin = ChainBuilder::new("r").revolute("j1", Isometry3::identity(), Vector3::y()).build()?;
    /// let mut model = DynamicModel::new(kin)?;
    /// let copy = model.clone();
    /// assert_eq!(copy.stamp(), model.stamp());
    /// model.set_gravity(Vector3::zeros())?;
    /// assert_ne!(copy.stamp(), model.stamp());
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn stamp(&self) -> u64 {
        self.stamp
    }

    /// The kinematic model.
    ///
    /// ```
    /// # use bahn_dynamics::DynamicModel;
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Vector3};
    /// let kin = ChainBuilder::new("r").revolute("j1", Isometry3::identity(), Vector3::z()).build()?;
    /// assert_eq!(DynamicModel::new(kin)?.kinematics().dof(), 1);
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn kinematics(&self) -> &KinematicModel {
        &self.kinematics
    }

    /// Gravity in the base frame (m/s²).
    ///
    /// ```
    /// # use bahn_dynamics::DynamicModel;
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Vector3};
    /// let kin = ChainBuilder::new("r").revolute("j1", Isometry3::identity(), Vector3::z()).build()?;
    /// assert_eq!(DynamicModel::new(kin)?.gravity(), Vector3::new(0.0, 0.0, -9.81));
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn gravity(&self) -> Vector3<f64> {
        self.gravity
    }

    /// Sets the gravity vector (m/s², base frame), e.g. zero for a horizontal SCARA.
    ///
    /// ```
    /// # use bahn_dynamics::DynamicModel;
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Vector3};
    /// let kin = ChainBuilder::new("r").revolute("j1", Isometry3::identity(), Vector3::z()).build()?;
    /// let mut model = DynamicModel::new(kin)?;
    /// model.set_gravity(Vector3::zeros())?;
    /// assert!(model.set_gravity(Vector3::new(f64::NAN, 0.0, 0.0)).is_err());
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn set_gravity(&mut self, gravity: Vector3<f64>) -> Result<()> {
        if let Some(index) = gravity.iter().position(|v| !v.is_finite()) {
            return Err(DynamicsError::NonFinite {
                what: "gravity",
                index,
                value: gravity[index],
            });
        }
        self.gravity = gravity;
        self.stamp = next_stamp();
        Ok(())
    }

    /// The payload at the tip frame, if any.
    ///
    /// ```
    /// # use bahn_dynamics::DynamicModel;
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Vector3};
    /// let kin = ChainBuilder::new("r").revolute("j1", Isometry3::identity(), Vector3::z()).build()?;
    /// assert!(DynamicModel::new(kin)?.payload().is_none());
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn payload(&self) -> Option<&RigidInertia> {
        self.payload.as_ref()
    }

    /// Sets (or removes) the payload, given in the tip frame. Only the last body's mass
    /// properties are recomputed; everything else is kept.
    ///
    /// ```
    /// # use bahn_dynamics::{DynamicModel, RigidInertia};
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Matrix3, Vector3};
    /// let kin = ChainBuilder::new("r").revolute("j1", Isometry3::identity(), Vector3::z()).build()?;
    /// let mut model = DynamicModel::new(kin)?;
    /// model.set_payload(Some(RigidInertia::new(2.5, Vector3::zeros(), Matrix3::from_diagonal_element(1e-3))?));
    /// assert_eq!(model.total_mass(), 2.5);
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn set_payload(&mut self, payload: Option<RigidInertia>) {
        self.payload = payload;
        self.refresh_bodies();
        self.stamp = next_stamp();
    }

    /// The mass properties the recursions use: the links, the payload folded into the last
    /// one, all expressed in the aligned body frames.
    fn refresh_bodies(&mut self) {
        let last = self.links.len() - 1;
        for (i, (link, joint)) in self.links.iter().zip(&self.joints).enumerate() {
            let mut body = *link;
            if let (true, Some(p)) = (i == last, &self.payload) {
                body.add(p, self.kinematics.tip_offset());
            }
            let q = joint.align;
            self.bodies[i] = BodyInertia {
                mass: body.mass,
                first_moment: q.transpose() * body.first_moment,
                inertia: q.transpose() * body.inertia * q,
            };
        }
    }

    /// Total mass of the moving bodies and the payload (kg).
    ///
    /// ```
    /// # use bahn_dynamics::DynamicModel;
    /// # use bahn_kinematics::ChainBuilder;
    /// # use nalgebra::{Isometry3, Vector3};
    /// let kin = ChainBuilder::new("r").revolute("j1", Isometry3::identity(), Vector3::z()).build()?;
    /// assert_eq!(DynamicModel::new(kin)?.total_mass(), 0.0);
    /// # Ok::<(), bahn_dynamics::DynamicsError>(())
    /// ```
    pub fn total_mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.mass).sum()
    }
}
