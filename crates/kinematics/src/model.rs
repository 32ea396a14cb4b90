//! The immutable serial-chain model and its builder.

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};

use crate::error::{KinematicsError, Result};

/// The kind of a movable joint.
///
/// ```
/// use bahn_kinematics::JointKind;
/// assert!(JointKind::Prismatic.is_prismatic());
/// assert!(!JointKind::Continuous.is_prismatic());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis within position limits.
    Revolute,
    /// Rotation about the axis without position limits.
    Continuous,
    /// Translation along the axis.
    Prismatic,
}

impl JointKind {
    /// True for [`JointKind::Prismatic`].
    ///
    /// ```
    /// assert!(bahn_kinematics::JointKind::Prismatic.is_prismatic());
    /// ```
    pub fn is_prismatic(self) -> bool {
        matches!(self, JointKind::Prismatic)
    }
}

/// Position, velocity and effort limits of a joint; `±∞` means "no limit".
///
/// ```
/// use bahn_kinematics::JointLimits;
/// let l = JointLimits::unlimited();
/// assert!(l.contains(1e9));
/// assert!(JointLimits { lower: -1.0, upper: 1.0, ..l }.contains(0.5));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Lower position limit (rad or m).
    pub lower: f64,
    /// Upper position limit (rad or m).
    pub upper: f64,
    /// Velocity limit (magnitude).
    pub velocity: f64,
    /// Effort limit (magnitude, N m or N).
    pub effort: f64,
}

impl JointLimits {
    /// No limits at all.
    ///
    /// ```
    /// assert!(bahn_kinematics::JointLimits::unlimited().lower.is_infinite());
    /// ```
    pub fn unlimited() -> Self {
        Self {
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            velocity: f64::INFINITY,
            effort: f64::INFINITY,
        }
    }

    /// True if `q` lies in `[lower, upper]`.
    ///
    /// ```
    /// let l = bahn_kinematics::JointLimits { lower: 0.0, upper: 1.0, velocity: 1.0, effort: 1.0 };
    /// assert!(!l.contains(1.5));
    /// ```
    pub fn contains(&self, q: f64) -> bool {
        q >= self.lower && q <= self.upper
    }

    /// True if both position limits are finite.
    ///
    /// ```
    /// assert!(!bahn_kinematics::JointLimits::unlimited().is_bounded());
    /// ```
    pub fn is_bounded(&self) -> bool {
        self.lower.is_finite() && self.upper.is_finite()
    }
}

/// Joint friction data from URDF `<dynamics damping friction>`, kept for the dynamics layer.
///
/// ```
/// let d = bahn_kinematics::JointDynamics::default();
/// assert_eq!(d.damping, 0.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointDynamics {
    /// Viscous damping coefficient (N m s/rad or N s/m).
    pub damping: f64,
    /// Coulomb (static) friction (N m or N).
    pub friction: f64,
}

/// A movable joint of the chain.
///
/// `origin` is the pose of the joint frame relative to the frame of the previous body
/// (the child link of the previous movable joint, or the base link), with all fixed joints
/// in between folded in. At `q = 0` the child link frame coincides with the joint frame.
///
/// ```
/// use bahn_kinematics::{ChainBuilder, JointKind};
/// let m = ChainBuilder::new("r").revolute_dh("j1", 0.5, 0.0, 0.0, 0.0).build().unwrap();
/// assert_eq!(m.joints()[0].kind, JointKind::Revolute);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// Joint name.
    pub name: String,
    /// Joint kind.
    pub kind: JointKind,
    /// Unit axis in the joint frame.
    pub axis: Vector3<f64>,
    /// Pose of the joint frame in the previous body frame.
    pub origin: Isometry3<f64>,
    /// Limits.
    pub limits: JointLimits,
    /// Friction data.
    pub dynamics: JointDynamics,
    /// Name of the link the joint is attached to (URDF parent).
    pub parent_link: String,
    /// Name of the link the joint moves (URDF child).
    pub child_link: String,
}

/// Mass properties of a link (from URDF `<inertial>`), expressed in the link frame.
///
/// ```
/// use bahn_kinematics::Inertial;
/// let i = Inertial { mass: 1.0, com: nalgebra::Vector3::zeros(), inertia: nalgebra::Matrix3::identity() };
/// assert_eq!(i.mass, 1.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertial {
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in the link frame (m).
    pub com: Vector3<f64>,
    /// Inertia tensor about the centre of mass, in link-frame axes (kg m²).
    pub inertia: Matrix3<f64>,
}

/// A named frame rigidly attached to one body of the chain.
///
/// Body 0 is the base; body `i ≥ 1` is moved by joint `i - 1` (0-based joint index).
///
/// ```
/// use bahn_kinematics::ChainBuilder;
/// let m = ChainBuilder::new("r").revolute_dh("j1", 0.5, 0.0, 0.0, 0.0).build().unwrap();
/// assert_eq!(m.frames()[0].name, "base");
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Frame (link) name.
    pub name: String,
    /// Index of the body it is attached to.
    pub body: usize,
    /// Pose of the frame in the body frame.
    pub offset: Isometry3<f64>,
    /// Mass properties, if the link has any.
    pub inertial: Option<Inertial>,
}

/// One precomputed chain step in internal frames whose z axis is the joint axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Step {
    pub(crate) rot: Matrix3<f64>,
    pub(crate) trans: Vector3<f64>,
    pub(crate) prismatic: bool,
}

/// Immutable kinematic model of a serial chain (base → tip).
///
/// Built from URDF ([`KinematicModel::from_urdf_str`], [`KinematicModel::from_urdf_file`]) or
/// with a [`ChainBuilder`]. All algorithms take the model plus a reusable
/// [`Workspace`](crate::Workspace).
///
/// ```
/// use bahn_kinematics::ChainBuilder;
/// let m = ChainBuilder::new("planar2")
///     .revolute_dh("j1", 1.0, 0.0, 0.0, 0.0)
///     .revolute_dh("j2", 1.0, 0.0, 0.0, 0.0)
///     .build()
///     .unwrap();
/// assert_eq!(m.dof(), 2);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct KinematicModel {
    pub(crate) name: String,
    pub(crate) joints: Vec<Joint>,
    pub(crate) frames: Vec<Frame>,
    pub(crate) tip_frame: usize,
    pub(crate) tip: Isometry3<f64>,
    pub(crate) steps: Vec<Step>,
    /// Internal-to-URDF rotation of each body frame: R_urdf = R_internal · Pᵀ.
    pub(crate) body_p: Vec<Matrix3<f64>>,
    pub(crate) tip_step: Step,
}

/// A rotation whose third column is the unit vector `a` (exactly, up to rounding: built by
/// Gram–Schmidt from the coordinate axis least aligned with `a`, not from an angle, whose
/// `acos` loses up to √ε for axes close to −z).
fn frame_with_z(a: &Vector3<f64>) -> Matrix3<f64> {
    if (a - Vector3::z()).norm() < 1e-15 {
        return Matrix3::identity();
    }
    let (ax, ay, az) = (a.x.abs(), a.y.abs(), a.z.abs());
    let t = if ax <= ay && ax <= az {
        Vector3::x()
    } else if ay <= az {
        Vector3::y()
    } else {
        Vector3::z()
    };
    let x = (t - a * a.dot(&t)).normalize();
    let y = a.cross(&x);
    Matrix3::from_columns(&[x, y, *a])
}

pub(crate) fn check_finite(element: &str, field: &str, values: &[f64]) -> Result<()> {
    for &v in values {
        if !v.is_finite() {
            return Err(KinematicsError::NonFinite {
                element: element.to_string(),
                field: field.to_string(),
                value: v,
            });
        }
    }
    Ok(())
}

pub(crate) fn check_limits(joint: &str, l: &JointLimits) -> Result<()> {
    for (field, v) in [
        ("lower", l.lower),
        ("upper", l.upper),
        ("velocity", l.velocity),
        ("effort", l.effort),
    ] {
        if v.is_nan() {
            return Err(KinematicsError::NonFinite {
                element: format!("joint '{joint}' limit"),
                field: field.to_string(),
                value: v,
            });
        }
    }
    let bad = |reason: String| {
        Err(KinematicsError::InvalidLimits {
            joint: joint.to_string(),
            reason,
        })
    };
    if l.lower > l.upper {
        return bad(format!("lower {} > upper {}", l.lower, l.upper));
    }
    if l.lower == f64::INFINITY || l.upper == f64::NEG_INFINITY {
        return bad(format!("empty range [{}, {}]", l.lower, l.upper));
    }
    if l.velocity < 0.0 {
        return bad(format!("negative velocity limit {}", l.velocity));
    }
    if l.effort < 0.0 {
        return bad(format!("negative effort limit {}", l.effort));
    }
    Ok(())
}

impl KinematicModel {
    /// Assembles and validates a model from joints (in chain order), frames and the tip offset.
    pub(crate) fn assemble(
        name: String,
        joints: Vec<Joint>,
        frames: Vec<Frame>,
        tip_frame: usize,
    ) -> Result<Self> {
        let mut seen = std::collections::HashSet::new();
        for j in &joints {
            if !seen.insert(j.name.as_str()) {
                return Err(KinematicsError::DuplicateName {
                    kind: "joint",
                    name: j.name.clone(),
                });
            }
            let o = &j.origin;
            check_finite(
                &format!("joint '{}' origin", j.name),
                "xyz",
                o.translation.vector.as_slice(),
            )?;
            check_finite(
                &format!("joint '{}' origin", j.name),
                "rotation",
                o.rotation.coords.as_slice(),
            )?;
            check_finite(
                &format!("joint '{}' axis", j.name),
                "xyz",
                j.axis.as_slice(),
            )?;
            if j.axis.norm() < 1e-12 {
                return Err(KinematicsError::ZeroAxis {
                    joint: j.name.clone(),
                });
            }
            check_limits(&j.name, &j.limits)?;
            check_finite(
                &format!("joint '{}' dynamics", j.name),
                "damping/friction",
                &[j.dynamics.damping, j.dynamics.friction],
            )?;
        }
        let mut seen = std::collections::HashSet::new();
        for f in &frames {
            if !seen.insert(f.name.as_str()) {
                return Err(KinematicsError::DuplicateName {
                    kind: "link",
                    name: f.name.clone(),
                });
            }
            check_finite(
                &format!("frame '{}' offset", f.name),
                "xyz",
                f.offset.translation.vector.as_slice(),
            )?;
            check_finite(
                &format!("frame '{}' offset", f.name),
                "rotation",
                f.offset.rotation.coords.as_slice(),
            )?;
            if let Some(i) = &f.inertial {
                check_finite(&format!("link '{}' inertial", f.name), "mass", &[i.mass])?;
                check_finite(
                    &format!("link '{}' inertial", f.name),
                    "com",
                    i.com.as_slice(),
                )?;
                check_finite(
                    &format!("link '{}' inertial", f.name),
                    "inertia",
                    i.inertia.as_slice(),
                )?;
            }
        }
        let mut joints = joints;
        for j in &mut joints {
            j.axis = j.axis.normalize();
        }
        let n = joints.len();
        let mut body_p = Vec::with_capacity(n + 1);
        body_p.push(Matrix3::identity());
        for j in &joints {
            body_p.push(frame_with_z(&j.axis));
        }
        let mut steps = Vec::with_capacity(n);
        for (i, j) in joints.iter().enumerate() {
            let pp = &body_p[i];
            let r = j.origin.rotation.to_rotation_matrix().into_inner();
            steps.push(Step {
                rot: pp.transpose() * r * body_p[i + 1],
                trans: pp.transpose() * j.origin.translation.vector,
                prismatic: j.kind.is_prismatic(),
            });
        }
        let tip = frames[tip_frame].offset;
        let pn = &body_p[frames[tip_frame].body];
        let tip_step = Step {
            rot: pn.transpose() * tip.rotation.to_rotation_matrix().into_inner(),
            trans: pn.transpose() * tip.translation.vector,
            prismatic: false,
        };
        Ok(Self {
            name,
            joints,
            frames,
            tip_frame,
            tip,
            steps,
            body_p,
            tip_step,
        })
    }

    /// Robot name.
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r").revolute_dh("j", 1.0, 0.0, 0.0, 0.0).build().unwrap();
    /// assert_eq!(m.name(), "r");
    /// ```
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Number of movable joints (degrees of freedom).
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r").revolute_dh("j", 1.0, 0.0, 0.0, 0.0).build().unwrap();
    /// assert_eq!(m.dof(), 1);
    /// ```
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// The movable joints in `q` order.
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r").revolute_dh("j", 1.0, 0.0, 0.0, 0.0).build().unwrap();
    /// assert_eq!(m.joints()[0].name, "j");
    /// ```
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// All named frames along the chain (links of the URDF path from base to tip).
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r").revolute_dh("j", 1.0, 0.0, 0.0, 0.0).build().unwrap();
    /// assert_eq!(m.frames().len(), 3); // base, link1, tip
    /// ```
    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }

    /// Index of a frame by name.
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r").revolute_dh("j", 1.0, 0.0, 0.0, 0.0).build().unwrap();
    /// assert_eq!(m.frame_index("tip").unwrap(), 2);
    /// assert!(m.frame_index("nope").is_err());
    /// ```
    pub fn frame_index(&self, name: &str) -> Result<usize> {
        self.frames
            .iter()
            .position(|f| f.name == name)
            .ok_or_else(|| KinematicsError::UnknownFrame {
                frame: name.to_string(),
            })
    }

    /// Name of the base frame.
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r").revolute_dh("j", 1.0, 0.0, 0.0, 0.0).build().unwrap();
    /// assert_eq!(m.base_name(), "base");
    /// ```
    pub fn base_name(&self) -> &str {
        &self.frames[0].name
    }

    /// Name of the tip (end-effector) frame.
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r").revolute_dh("j", 1.0, 0.0, 0.0, 0.0).build().unwrap();
    /// assert_eq!(m.tip_name(), "tip");
    /// ```
    pub fn tip_name(&self) -> &str {
        &self.frames[self.tip_frame].name
    }

    /// Pose of the tip frame in the last body frame.
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r").revolute_dh("j", 1.0, 0.0, 0.0, 0.0).build().unwrap();
    /// assert!((m.tip_offset().translation.x - 1.0).abs() < 1e-15);
    /// ```
    pub fn tip_offset(&self) -> &Isometry3<f64> {
        &self.tip
    }

    /// Lower position limits of all joints.
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r").revolute_dh("j", 1.0, 0.0, 0.0, 0.0)
    ///     .limits(-1.0, 2.0, 3.0, 4.0).build().unwrap();
    /// assert_eq!(m.lower_limits(), vec![-1.0]);
    /// ```
    pub fn lower_limits(&self) -> Vec<f64> {
        self.joints.iter().map(|j| j.limits.lower).collect()
    }

    /// Upper position limits of all joints.
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r").revolute_dh("j", 1.0, 0.0, 0.0, 0.0)
    ///     .limits(-1.0, 2.0, 3.0, 4.0).build().unwrap();
    /// assert_eq!(m.upper_limits(), vec![2.0]);
    /// ```
    pub fn upper_limits(&self) -> Vec<f64> {
        self.joints.iter().map(|j| j.limits.upper).collect()
    }

    /// Velocity limits of all joints (rad/s or m/s; `+∞` for a joint without a URDF
    /// `<limit>`).
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r").revolute_dh("j", 1.0, 0.0, 0.0, 0.0)
    ///     .limits(-1.0, 2.0, 3.0, 4.0).build().unwrap();
    /// assert_eq!(m.velocity_limits(), vec![3.0]);
    /// ```
    pub fn velocity_limits(&self) -> Vec<f64> {
        self.joints.iter().map(|j| j.limits.velocity).collect()
    }

    /// Effort limits of all joints (N m or N; `+∞` for a joint without a URDF `<limit>`).
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r").revolute_dh("j", 1.0, 0.0, 0.0, 0.0)
    ///     .limits(-1.0, 2.0, 3.0, 4.0).build().unwrap();
    /// assert_eq!(m.effort_limits(), vec![4.0]);
    /// ```
    pub fn effort_limits(&self) -> Vec<f64> {
        self.joints.iter().map(|j| j.limits.effort).collect()
    }

    pub(crate) fn check_len(&self, what: &'static str, got: usize) -> Result<()> {
        if got != self.dof() {
            return Err(KinematicsError::DimensionMismatch {
                what,
                expected: self.dof(),
                got,
            });
        }
        Ok(())
    }
}

/// Builds a [`KinematicModel`] without URDF: Denavit–Hartenberg, modified DH, or generic
/// joint transforms.
///
/// Body frames are named `base`, `link1`, …, `linkN` (the joint frames) and the tip `tip`.
/// Errors (non-finite numbers, zero axes, bad limits, duplicate names) are reported by
/// [`ChainBuilder::build`].
///
/// ```
/// use bahn_kinematics::ChainBuilder;
/// use nalgebra::{Isometry3, Vector3};
/// let m = ChainBuilder::new("mixed")
///     .revolute("j1", Isometry3::identity(), Vector3::z())
///     .prismatic("j2", Isometry3::translation(0.0, 0.0, 0.5), Vector3::x())
///     .limits(0.0, 1.0, 0.5, 100.0)
///     .tip(Isometry3::translation(0.1, 0.0, 0.0))
///     .build()
///     .unwrap();
/// assert_eq!(m.dof(), 2);
/// ```
#[derive(Debug, Clone)]
pub struct ChainBuilder {
    name: String,
    joints: Vec<Joint>,
    pending: Isometry3<f64>,
    error: Option<KinematicsError>,
}

fn rot_x(a: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), a),
    )
}
fn rot_z(a: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a),
    )
}

impl ChainBuilder {
    /// Starts an empty chain.
    ///
    /// ```
    /// assert!(bahn_kinematics::ChainBuilder::new("r").build().is_err()); // no joints
    /// ```
    pub fn new(name: &str) -> Self {
        Self {
            name: name.to_string(),
            joints: Vec::new(),
            pending: Isometry3::identity(),
            error: None,
        }
    }

    fn push(
        mut self,
        name: &str,
        kind: JointKind,
        origin: Isometry3<f64>,
        axis: Vector3<f64>,
    ) -> Self {
        let origin = self.pending * origin;
        self.pending = Isometry3::identity();
        let i = self.joints.len();
        let parent = if i == 0 {
            "base".to_string()
        } else {
            format!("link{i}")
        };
        self.joints.push(Joint {
            name: name.to_string(),
            kind,
            axis,
            origin,
            limits: JointLimits::unlimited(),
            dynamics: JointDynamics::default(),
            parent_link: parent,
            child_link: format!("link{}", i + 1),
        });
        self
    }

    /// Appends a revolute joint: `origin` is the joint frame in the previous body frame,
    /// `axis` the rotation axis in the joint frame.
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r")
    ///     .revolute("j1", nalgebra::Isometry3::identity(), nalgebra::Vector3::y())
    ///     .build().unwrap();
    /// assert_eq!(m.joints()[0].axis, nalgebra::Vector3::y());
    /// ```
    pub fn revolute(self, name: &str, origin: Isometry3<f64>, axis: Vector3<f64>) -> Self {
        self.push(name, JointKind::Revolute, origin, axis)
    }

    /// Appends a continuous (unlimited revolute) joint.
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r")
    ///     .continuous("j1", nalgebra::Isometry3::identity(), nalgebra::Vector3::z())
    ///     .build().unwrap();
    /// assert_eq!(m.joints()[0].kind, bahn_kinematics::JointKind::Continuous);
    /// ```
    pub fn continuous(self, name: &str, origin: Isometry3<f64>, axis: Vector3<f64>) -> Self {
        self.push(name, JointKind::Continuous, origin, axis)
    }

    /// Appends a prismatic joint translating along `axis`.
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r")
    ///     .prismatic("j1", nalgebra::Isometry3::identity(), nalgebra::Vector3::x())
    ///     .build().unwrap();
    /// assert!(m.joints()[0].kind.is_prismatic());
    /// ```
    pub fn prismatic(self, name: &str, origin: Isometry3<f64>, axis: Vector3<f64>) -> Self {
        self.push(name, JointKind::Prismatic, origin, axis)
    }

    /// Appends a fixed transform (folded into the next joint's origin, or the tip).
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r")
    ///     .fixed(nalgebra::Isometry3::translation(0.0, 0.0, 1.0))
    ///     .revolute("j1", nalgebra::Isometry3::identity(), nalgebra::Vector3::z())
    ///     .build().unwrap();
    /// assert_eq!(m.joints()[0].origin.translation.z, 1.0);
    /// ```
    pub fn fixed(mut self, transform: Isometry3<f64>) -> Self {
        self.pending *= transform;
        self
    }

    /// Appends a fixed tool transform after the last joint (same as [`ChainBuilder::fixed`]).
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r")
    ///     .revolute("j1", nalgebra::Isometry3::identity(), nalgebra::Vector3::z())
    ///     .tip(nalgebra::Isometry3::translation(0.2, 0.0, 0.0))
    ///     .build().unwrap();
    /// assert_eq!(m.tip_offset().translation.x, 0.2);
    /// ```
    pub fn tip(self, transform: Isometry3<f64>) -> Self {
        self.fixed(transform)
    }

    /// Revolute joint from standard DH parameters: `T = Rz(q + θ₀) Tz(d) Tx(a) Rx(α)`.
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r")
    ///     .revolute_dh("j1", 0.3, 0.0, 0.0, 0.0).build().unwrap();
    /// assert!((m.tip_offset().translation.x - 0.3).abs() < 1e-15);
    /// ```
    pub fn revolute_dh(self, name: &str, a: f64, alpha: f64, d: f64, theta_offset: f64) -> Self {
        let mut s = self.push(name, JointKind::Revolute, rot_z(theta_offset), Vector3::z());
        s.pending = Isometry3::translation(a, 0.0, d) * rot_x(alpha);
        s
    }

    /// Prismatic joint from standard DH parameters: `T = Rz(θ) Tz(q + d₀) Tx(a) Rx(α)`.
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r")
    ///     .prismatic_dh("j1", 0.0, 0.0, 0.0, 0.1).build().unwrap();
    /// assert!(m.joints()[0].kind.is_prismatic());
    /// ```
    pub fn prismatic_dh(self, name: &str, a: f64, alpha: f64, theta: f64, d_offset: f64) -> Self {
        let origin = rot_z(theta) * Isometry3::translation(0.0, 0.0, d_offset);
        let mut s = self.push(name, JointKind::Prismatic, origin, Vector3::z());
        s.pending = Isometry3::translation(a, 0.0, 0.0) * rot_x(alpha);
        s
    }

    /// Revolute joint from modified (Craig) DH parameters:
    /// `T = Rx(α_{i-1}) Tx(a_{i-1}) Rz(q + θ₀) Tz(d)`.
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r")
    ///     .revolute_mdh("j1", 0.0, 0.0, 0.2, 0.0).build().unwrap();
    /// assert!((m.joints()[0].origin.translation.z - 0.2).abs() < 1e-15);
    /// ```
    pub fn revolute_mdh(
        self,
        name: &str,
        a_prev: f64,
        alpha_prev: f64,
        d: f64,
        theta_offset: f64,
    ) -> Self {
        let origin = rot_x(alpha_prev)
            * Isometry3::translation(a_prev, 0.0, 0.0)
            * Isometry3::translation(0.0, 0.0, d)
            * rot_z(theta_offset);
        self.push(name, JointKind::Revolute, origin, Vector3::z())
    }

    /// Prismatic joint from modified DH parameters: `T = Rx(α_{i-1}) Tx(a_{i-1}) Rz(θ) Tz(q + d₀)`.
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r")
    ///     .prismatic_mdh("j1", 0.0, 0.0, 0.0, 0.0).build().unwrap();
    /// assert_eq!(m.dof(), 1);
    /// ```
    pub fn prismatic_mdh(
        self,
        name: &str,
        a_prev: f64,
        alpha_prev: f64,
        theta: f64,
        d_offset: f64,
    ) -> Self {
        let origin = rot_x(alpha_prev)
            * Isometry3::translation(a_prev, 0.0, 0.0)
            * rot_z(theta)
            * Isometry3::translation(0.0, 0.0, d_offset);
        self.push(name, JointKind::Prismatic, origin, Vector3::z())
    }

    /// Sets the limits of the joint added last.
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r")
    ///     .revolute_dh("j1", 1.0, 0.0, 0.0, 0.0).limits(-1.0, 1.0, 2.0, 10.0).build().unwrap();
    /// assert_eq!(m.joints()[0].limits.velocity, 2.0);
    /// ```
    pub fn limits(mut self, lower: f64, upper: f64, velocity: f64, effort: f64) -> Self {
        match self.joints.last_mut() {
            Some(j) => {
                j.limits = JointLimits {
                    lower,
                    upper,
                    velocity,
                    effort,
                }
            }
            None => {
                self.error.get_or_insert(KinematicsError::InvalidArgument {
                    what: "limits",
                    reason: "called before any joint was added".into(),
                });
            }
        }
        self
    }

    /// Sets the damping and Coulomb friction of the joint added last.
    ///
    /// ```
    /// let m = bahn_kinematics::ChainBuilder::new("r")
    ///     .revolute_dh("j1", 1.0, 0.0, 0.0, 0.0).dynamics(0.5, 0.3).build().unwrap();
    /// assert_eq!(m.joints()[0].dynamics.friction, 0.3);
    /// ```
    pub fn dynamics(mut self, damping: f64, friction: f64) -> Self {
        match self.joints.last_mut() {
            Some(j) => j.dynamics = JointDynamics { damping, friction },
            None => {
                self.error.get_or_insert(KinematicsError::InvalidArgument {
                    what: "dynamics",
                    reason: "called before any joint was added".into(),
                });
            }
        }
        self
    }

    /// Validates and builds the model.
    ///
    /// ```
    /// let err = bahn_kinematics::ChainBuilder::new("r")
    ///     .revolute("j1", nalgebra::Isometry3::identity(), nalgebra::Vector3::zeros())
    ///     .build().unwrap_err();
    /// assert!(err.to_string().contains("j1"));
    /// ```
    pub fn build(self) -> Result<KinematicModel> {
        if let Some(e) = self.error {
            return Err(e);
        }
        if self.joints.is_empty() {
            return Err(KinematicsError::InvalidArgument {
                what: "chain",
                reason: "no movable joints".into(),
            });
        }
        check_finite(
            "tip transform",
            "xyz",
            self.pending.translation.vector.as_slice(),
        )?;
        check_finite(
            "tip transform",
            "rotation",
            self.pending.rotation.coords.as_slice(),
        )?;
        let n = self.joints.len();
        let mut frames = vec![Frame {
            name: "base".into(),
            body: 0,
            offset: Isometry3::identity(),
            inertial: None,
        }];
        for i in 1..=n {
            frames.push(Frame {
                name: format!("link{i}"),
                body: i,
                offset: Isometry3::identity(),
                inertial: None,
            });
        }
        frames.push(Frame {
            name: "tip".into(),
            body: n,
            offset: self.pending,
            inertial: None,
        });
        KinematicModel::assemble(self.name, self.joints, frames, n + 1)
    }
}
