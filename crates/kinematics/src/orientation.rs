//! Orientation representations (thesis 3.1.2): rotation matrices, unit quaternions, the 12
//! successive-rotation orders (Euler and Kardan/roll-pitch-yaw) in moving or fixed axes, their
//! singularities and the maps between angle rates and angular velocity; and the orientation
//! error (3.5.6).

use nalgebra::{Matrix3, RealField, Rotation3, UnitQuaternion, Vector3};

use crate::error::{KinematicsError, Result};
use crate::linalg::check_finite_slice;

/// A coordinate axis.
///
/// ```
/// assert_eq!(bahn_kinematics::Axis::Y.index(), 1);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    /// x axis.
    X,
    /// y axis.
    Y,
    /// z axis.
    Z,
}

impl Axis {
    /// 0, 1 or 2.
    ///
    /// ```
    /// assert_eq!(bahn_kinematics::Axis::Z.index(), 2);
    /// ```
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }
}

/// Whether the successive rotations are about the moving (body) axes or the fixed axes.
///
/// ```
/// use bahn_kinematics::AxesFrame;
/// assert_ne!(AxesFrame::Moving, AxesFrame::Fixed);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AxesFrame {
    /// Intrinsic: `R = R_a(φ1) R_b(φ2) R_c(φ3)` (Euler, Kardan angles).
    Moving,
    /// Extrinsic: `R = R_c(φ3) R_b(φ2) R_a(φ1)` (roll-pitch-yaw about fixed axes).
    Fixed,
}

/// One of the 12 rotation orders `(a, b, c)` (`a ≠ b`, `b ≠ c`) with its axes frame.
///
/// ```
/// use bahn_kinematics::{Axis, AxesFrame, RotationSequence};
/// let rpy = RotationSequence::new([Axis::X, Axis::Y, Axis::Z], AxesFrame::Fixed).unwrap();
/// let r = rpy.to_matrix(&[0.1f64, 0.2, 0.3]);
/// let back = rpy.from_matrix(&r, 1e-9);
/// assert!((back.angles[1] - 0.2).abs() < 1e-14 && !back.singular);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RotationSequence {
    axes: [Axis; 3],
    frame: AxesFrame,
}

/// Result of converting a rotation matrix to three angles.
///
/// ```
/// use bahn_kinematics::{Axis, AxesFrame, RotationSequence};
/// let zyz = RotationSequence::new([Axis::Z, Axis::Y, Axis::Z], AxesFrame::Moving).unwrap();
/// let a = zyz.from_matrix(&nalgebra::Matrix3::<f64>::identity(), 1e-9);
/// assert!(a.singular); // first and last axes coincide
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SequenceAngles<T> {
    /// The angles (φ1, φ2, φ3).
    pub angles: [T; 3],
    /// True if the middle angle is within the tolerance of the singularity (first and last
    /// rotation indistinguishable); then φ3 is set to 0 and φ1 carries their combination.
    pub singular: bool,
    /// Distance from the singularity: |cos φ2| (Kardan) or |sin φ2| (Euler).
    pub margin: T,
}

fn elementary<T: RealField + Copy>(axis: usize, a: T) -> Matrix3<T> {
    let (s, c) = a.sin_cos();
    let (o, z) = (T::one(), T::zero());
    match axis {
        0 => Matrix3::new(o, z, z, z, c, -s, z, s, c),
        1 => Matrix3::new(c, z, s, z, o, z, -s, z, c),
        _ => Matrix3::new(c, -s, z, s, c, z, z, z, o),
    }
}

fn unit<T: RealField + Copy>(axis: usize) -> Vector3<T> {
    let mut v = Vector3::zeros();
    v[axis] = T::one();
    v
}

impl RotationSequence {
    /// Validates an order: consecutive axes must differ.
    ///
    /// ```
    /// use bahn_kinematics::{Axis, AxesFrame, RotationSequence};
    /// assert!(RotationSequence::new([Axis::X, Axis::X, Axis::Y], AxesFrame::Moving).is_err());
    /// ```
    pub fn new(axes: [Axis; 3], frame: AxesFrame) -> Result<Self> {
        if axes[0] == axes[1] || axes[1] == axes[2] {
            return Err(KinematicsError::InvalidArgument {
                what: "axes",
                reason: format!("consecutive rotation axes must differ, got {axes:?}"),
            });
        }
        Ok(Self { axes, frame })
    }

    /// All 12 orders in the given axes frame.
    ///
    /// ```
    /// use bahn_kinematics::{AxesFrame, RotationSequence};
    /// assert_eq!(RotationSequence::all(AxesFrame::Moving).len(), 12);
    /// ```
    pub fn all(frame: AxesFrame) -> Vec<Self> {
        let ax = [Axis::X, Axis::Y, Axis::Z];
        let mut v = Vec::new();
        for a in ax {
            for b in ax {
                for c in ax {
                    if let Ok(s) = Self::new([a, b, c], frame) {
                        v.push(s);
                    }
                }
            }
        }
        v
    }

    /// True for proper Euler orders (first axis = last axis).
    ///
    /// ```
    /// use bahn_kinematics::{Axis, AxesFrame, RotationSequence};
    /// assert!(RotationSequence::new([Axis::Z, Axis::X, Axis::Z], AxesFrame::Moving).unwrap().is_proper_euler());
    /// ```
    pub fn is_proper_euler(&self) -> bool {
        self.axes[0] == self.axes[2]
    }

    /// Equivalent moving-axes order and angle permutation: fixed (a,b,c) = moving (c,b,a) with
    /// reversed angles.
    fn intrinsic(&self) -> ([usize; 3], bool) {
        let i = [
            self.axes[0].index(),
            self.axes[1].index(),
            self.axes[2].index(),
        ];
        match self.frame {
            AxesFrame::Moving => (i, false),
            AxesFrame::Fixed => ([i[2], i[1], i[0]], true),
        }
    }

    /// Rotation matrix of the angles.
    ///
    /// ```
    /// use bahn_kinematics::{Axis, AxesFrame, RotationSequence};
    /// let s = RotationSequence::new([Axis::Z, Axis::Y, Axis::X], AxesFrame::Moving).unwrap();
    /// let r = s.to_matrix(&[0.3f64, 0.0, 0.0]);
    /// assert!((r[(1, 0)] - 0.3f64.sin()).abs() < 1e-15);
    /// ```
    pub fn to_matrix<T: RealField + Copy>(&self, angles: &[T; 3]) -> Matrix3<T> {
        let (ax, rev) = self.intrinsic();
        let a = if rev {
            [angles[2], angles[1], angles[0]]
        } else {
            *angles
        };
        elementary(ax[0], a[0]) * elementary(ax[1], a[1]) * elementary(ax[2], a[2])
    }

    /// Angles of a rotation matrix; `tol` is the singularity threshold on the margin.
    /// φ2 ∈ [−π/2, π/2] (Kardan) or [0, π] (Euler); φ1, φ3 ∈ (−π, π].
    ///
    /// ```
    /// use bahn_kinematics::{Axis, AxesFrame, RotationSequence};
    /// let s = RotationSequence::new([Axis::X, Axis::Y, Axis::Z], AxesFrame::Moving).unwrap();
    /// let r = s.to_matrix(&[0.0f64, std::f64::consts::FRAC_PI_2, 0.0]);
    /// assert!(s.from_matrix(&r, 1e-6).singular); // gimbal lock
    /// ```
    pub fn from_matrix<T: RealField + Copy>(&self, r: &Matrix3<T>, tol: T) -> SequenceAngles<T> {
        let (ax, rev) = self.intrinsic();
        let (i, j) = (ax[0], ax[1]);
        let proper = ax[0] == ax[2];
        let k = 3 - i - j; // the third axis
        // Parity of (i, j, k): +1 if cyclic.
        let s: T = if (j + 3 - i) % 3 == 1 {
            T::one()
        } else {
            -T::one()
        };
        let (a, b, cc, margin, singular);
        if proper {
            // R = R_i(a) R_j(b) R_i(c)
            let cb = r[(i, i)].clamp(-T::one(), T::one());
            b = cb.acos();
            let sb = (r[(j, i)].powi(2) + r[(k, i)].powi(2)).sqrt();
            margin = sb;
            if sb < tol {
                singular = true;
                cc = T::zero();
                // R ≈ R_i(a ± c): read the angle from the (j, k) block.
                a = (s * r[(k, j)]).atan2(r[(j, j)]);
            } else {
                singular = false;
                a = r[(j, i)].atan2(-s * r[(k, i)]);
                cc = r[(i, j)].atan2(s * r[(i, k)]);
            }
        } else {
            // R = R_i(a) R_j(b) R_k(c)
            let sb = (s * r[(i, k)]).clamp(-T::one(), T::one());
            b = sb.asin();
            let cb = (r[(i, i)].powi(2) + r[(i, j)].powi(2)).sqrt();
            margin = cb;
            if cb < tol {
                singular = true;
                cc = T::zero();
                a = (s * r[(k, j)]).atan2(r[(j, j)]);
            } else {
                singular = false;
                a = (-s * r[(j, k)]).atan2(r[(k, k)]);
                cc = (-s * r[(i, j)]).atan2(r[(i, i)]);
            }
        }
        let angles = if rev {
            if singular {
                // Fixed axes: φ1 is the intrinsic third angle. Zero φ3 (the intrinsic first)
                // instead and read φ1 from R_j(φ2)ᵀ R = R_c(φ1), a rotation about the third axis.
                let rc = elementary(j, b).transpose() * r;
                let (c1, c2) = ((ax[2] + 1) % 3, (ax[2] + 2) % 3);
                [rc[(c2, c1)].atan2(rc[(c1, c1)]), b, T::zero()]
            } else {
                [cc, b, a]
            }
        } else {
            [a, b, cc]
        };
        SequenceAngles {
            angles,
            singular,
            margin,
        }
    }

    /// The matrix `E(φ)` with `ω = E(φ) φ̇` (angular velocity in the base frame).
    ///
    /// ```
    /// use bahn_kinematics::{Axis, AxesFrame, RotationSequence};
    /// let s = RotationSequence::new([Axis::Z, Axis::Y, Axis::X], AxesFrame::Moving).unwrap();
    /// let e = s.rate_matrix(&[0.0f64, 0.0, 0.0]);
    /// assert_eq!(e.column(0).into_owned(), nalgebra::Vector3::z()); // first rate about base z
    /// ```
    pub fn rate_matrix<T: RealField + Copy>(&self, angles: &[T; 3]) -> Matrix3<T> {
        let (ax, rev) = self.intrinsic();
        let a = if rev {
            [angles[2], angles[1], angles[0]]
        } else {
            *angles
        };
        let r1 = elementary(ax[0], a[0]);
        let r12 = r1 * elementary(ax[1], a[1]);
        let cols = [
            unit::<T>(ax[0]),
            r1 * unit::<T>(ax[1]),
            r12 * unit::<T>(ax[2]),
        ];
        if rev {
            Matrix3::from_columns(&[cols[2], cols[1], cols[0]])
        } else {
            Matrix3::from_columns(&cols)
        }
    }

    /// Angular velocity from angle rates.
    ///
    /// ```
    /// use bahn_kinematics::{Axis, AxesFrame, RotationSequence};
    /// let s = RotationSequence::new([Axis::X, Axis::Y, Axis::Z], AxesFrame::Fixed).unwrap();
    /// let w = s.angular_velocity(&[0.0f64, 0.0, 0.0], &[1.0, 0.0, 0.0]);
    /// assert_eq!(w, nalgebra::Vector3::x());
    /// ```
    pub fn angular_velocity<T: RealField + Copy>(
        &self,
        angles: &[T; 3],
        rates: &[T; 3],
    ) -> Vector3<T> {
        self.rate_matrix(angles) * Vector3::new(rates[0], rates[1], rates[2])
    }

    /// Angle rates from angular velocity (a 3 × 3 linear solve); fails at the singularity
    /// (`|det E(φ)| < tol`).
    ///
    /// # Errors
    /// [`KinematicsError::Singular`] at the singularity; [`KinematicsError::NonFiniteInput`]
    /// for a NaN or infinite angle or `omega` entry; [`KinematicsError::InvalidArgument`]
    /// for a NaN or negative `tol`.
    ///
    /// ```
    /// use bahn_kinematics::{Axis, AxesFrame, RotationSequence};
    /// let s = RotationSequence::new([Axis::Z, Axis::Y, Axis::Z], AxesFrame::Moving).unwrap();
    /// assert!(s.angle_rates(&[0.1f64, 0.0, 0.2], &nalgebra::Vector3::x(), 1e-9).is_err());
    /// let r = s.angle_rates(&[0.1f64, 0.5, 0.2], &nalgebra::Vector3::x(), 1e-9).unwrap();
    /// assert!((s.angular_velocity(&[0.1, 0.5, 0.2], &r) - nalgebra::Vector3::x()).norm() < 1e-14);
    /// ```
    pub fn angle_rates<T: RealField + Copy>(
        &self,
        angles: &[T; 3],
        omega: &Vector3<T>,
        tol: f64,
    ) -> Result<[T; 3]> {
        check_finite_slice("angles", angles)?;
        check_finite_slice("omega", omega.as_slice())?;
        if !(tol >= 0.0) {
            return Err(KinematicsError::InvalidArgument {
                what: "tol",
                reason: format!("must be ≥ 0, got {tol}"),
            });
        }
        let e = self.rate_matrix(angles);
        let det = e.determinant().abs();
        let t: T = nalgebra::convert(tol);
        if det < t {
            return Err(KinematicsError::Singular {
                what: "angle-rate matrix E(φ)",
                sigma_min: crate::linalg::to_f64(det),
                threshold: tol,
            });
        }
        let x = e.lu().solve(omega).ok_or(KinematicsError::Singular {
            what: "angle-rate matrix E(φ)",
            sigma_min: 0.0,
            threshold: tol,
        })?;
        Ok([x[0], x[1], x[2]])
    }
}

/// Orientation error (3.5.6): `e_R = ½ Σ_i e_i × e_i,d = u sin ϑ`, the axis–angle error from the
/// actual orientation `r` to the desired `rd`, in base coordinates (unique for |ϑ| < π/2).
///
/// ```
/// use nalgebra::{Rotation3, Vector3};
/// let r = Rotation3::identity().into_inner();
/// let rd = Rotation3::from_axis_angle(&Vector3::z_axis(), 0.1).into_inner();
/// let e = bahn_kinematics::orientation_error(&r, &rd);
/// assert!((e.z - 0.1f64.sin()).abs() < 1e-15);
/// ```
pub fn orientation_error<T: RealField + Copy>(r: &Matrix3<T>, rd: &Matrix3<T>) -> Vector3<T> {
    let mut e = Vector3::zeros();
    for i in 0..3 {
        e += r.column(i).cross(&rd.column(i));
    }
    e * nalgebra::convert::<f64, T>(0.5)
}

/// Unit quaternion of a rotation matrix (nalgebra's representation).
///
/// ```
/// let q = bahn_kinematics::quaternion_from_matrix(&nalgebra::Matrix3::<f64>::identity());
/// assert!((q.w - 1.0).abs() < 1e-15);
/// ```
pub fn quaternion_from_matrix<T: RealField + Copy>(r: &Matrix3<T>) -> UnitQuaternion<T> {
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*r))
}

/// Rotation matrix of a unit quaternion.
///
/// ```
/// let r = bahn_kinematics::matrix_from_quaternion(&nalgebra::UnitQuaternion::<f64>::identity());
/// assert_eq!(r, nalgebra::Matrix3::identity());
/// ```
pub fn matrix_from_quaternion<T: RealField + Copy>(q: &UnitQuaternion<T>) -> Matrix3<T> {
    q.to_rotation_matrix().into_inner()
}
