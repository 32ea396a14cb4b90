//! Reading a serial chain from URDF (via urdf-rs).

use std::collections::{HashMap, HashSet};

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use urdf_rs::{JointType, Pose};

use crate::error::{KinematicsError, Result};
use crate::model::{
    Frame, Inertial, Joint, JointDynamics, JointKind, JointLimits, KinematicModel, check_finite,
};

fn pose_to_iso(element: &str, p: &Pose) -> Result<Isometry3<f64>> {
    check_finite(element, "xyz", &p.xyz.0)?;
    check_finite(element, "rpy", &p.rpy.0)?;
    let [x, y, z] = p.xyz.0;
    let [r, pi, ya] = p.rpy.0;
    Ok(Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, pi, ya),
    ))
}

fn kind_name(t: &JointType) -> &'static str {
    match t {
        JointType::Revolute => "revolute",
        JointType::Continuous => "continuous",
        JointType::Prismatic => "prismatic",
        JointType::Fixed => "fixed",
        JointType::Floating => "floating",
        JointType::Planar => "planar",
        JointType::Spherical => "spherical",
    }
}

fn inertial_of(link: &urdf_rs::Link) -> Result<Option<Inertial>> {
    let i = &link.inertial;
    let el = format!("link '{}' inertial", link.name);
    check_finite(&el, "mass", &[i.mass.value])?;
    let t = &i.inertia;
    check_finite(&el, "inertia", &[t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz])?;
    let o = pose_to_iso(&format!("link '{}' inertial origin", link.name), &i.origin)?;
    if i.mass.value == 0.0
        && [t.ixx, t.iyy, t.izz, t.ixy, t.ixz, t.iyz]
            .iter()
            .all(|v| *v == 0.0)
    {
        return Ok(None);
    }
    if i.mass.value < 0.0 {
        return Err(KinematicsError::InvalidArgument {
            what: "mass",
            reason: format!("link '{}' has negative mass {}", link.name, i.mass.value),
        });
    }
    let ic = Matrix3::new(
        t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz,
    );
    let r = o.rotation.to_rotation_matrix().into_inner();
    Ok(Some(Inertial {
        mass: i.mass.value,
        com: o.translation.vector,
        inertia: r * ic * r.transpose(),
    }))
}

impl KinematicModel {
    /// Reads the chain from `base` link to `tip` link out of a URDF text.
    ///
    /// Fixed joints are folded into the link transforms; revolute, continuous and prismatic
    /// joints with arbitrary axes become the degrees of freedom. Limits and
    /// `<dynamics damping friction>` are kept.
    ///
    /// # Joint limits
    /// The `<limit>` attributes are taken literally, as the URDF specification defines them,
    /// with two exceptions:
    /// * a revolute or prismatic joint whose `lower`, `upper`, `velocity` and `effort` all read
    ///   0 gets no limits (all ±∞): that is how a missing `<limit>` element reads (URDF before
    ///   1.2), an explicit all-zero `<limit>` cannot be told from it, and a zero velocity limit
    ///   would make the joint immovable;
    /// * a continuous joint gets no position limits, whatever `<limit>` says.
    ///
    /// Otherwise omitted `lower`/`upper` default to 0 as in the specification, so
    /// `<limit effort="30" velocity="1"/>` (or an explicit `lower="0" upper="0"`) on a revolute
    /// joint gives the position range [0, 0]: the joint stays a degree of freedom, but the
    /// iterative IK and work-space sampling keep it at 0. A zero `velocity` or `effort` next to
    /// a non-zero other attribute is a zero limit (e.g. effort 0 for an unactuated joint), not
    /// "no limit". With `<robot version="1.2">` (or later) omitted attributes mean no limit.
    ///
    /// # Errors
    /// Mimic, floating, planar and spherical joints in the chain, unknown links, cycles,
    /// malformed XML and non-finite numbers give an error naming the element.
    /// Elements off the base–tip path are not checked.
    ///
    /// ```
    /// use bahn_kinematics::KinematicModel;
    /// let urdf = r#"<robot name="r">
    ///   <link name="a"/><link name="b"/>
    ///   <joint name="j" type="revolute"><parent link="a"/><child link="b"/>
    ///     <origin xyz="0 0 1"/><axis xyz="0 1 0"/>
    ///     <limit lower="-1" upper="1" velocity="2" effort="3"/></joint>
    /// </robot>"#;
    /// let m = KinematicModel::from_urdf_str(urdf, "a", "b").unwrap();
    /// assert_eq!(m.dof(), 1);
    /// assert_eq!(m.joints()[0].limits.upper, 1.0);
    /// ```
    pub fn from_urdf_str(urdf: &str, base: &str, tip: &str) -> Result<Self> {
        Self::from_urdf_text(urdf, "string".to_string(), base, tip)
    }

    fn from_urdf_text(urdf: &str, origin: String, base: &str, tip: &str) -> Result<Self> {
        let robot = urdf_rs::read_from_string(urdf).map_err(|e| KinematicsError::UrdfParse {
            origin,
            message: e.to_string(),
        })?;
        Self::from_urdf_robot(&robot, base, tip)
    }

    /// Reads the chain from a URDF file; see [`KinematicModel::from_urdf_str`]. A file that
    /// cannot be read gives [`KinematicsError::Io`], one that is not valid URDF
    /// [`KinematicsError::UrdfParse`]; both name the path.
    ///
    /// ```
    /// use bahn_kinematics::{KinematicModel, KinematicsError};
    /// let err = KinematicModel::from_urdf_file("does/not/exist.urdf", "a", "b").unwrap_err();
    /// assert!(matches!(err, KinematicsError::Io { .. }));
    /// let cargo_toml = concat!(env!("CARGO_MANIFEST_DIR"), "/Cargo.toml");
    /// let err = KinematicModel::from_urdf_file(cargo_toml, "a", "b").unwrap_err();
    /// assert!(matches!(err, KinematicsError::UrdfParse { .. }));
    /// assert!(err.to_string().contains(cargo_toml), "{err}");
    /// ```
    pub fn from_urdf_file(
        path: impl AsRef<std::path::Path>,
        base: &str,
        tip: &str,
    ) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| KinematicsError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::from_urdf_text(&text, format!("file '{}'", path.display()), base, tip)
    }

    /// Builds the chain from an already parsed `urdf_rs::Robot`; see
    /// [`KinematicModel::from_urdf_str`].
    ///
    /// ```
    /// let robot = urdf_rs::read_from_string(r#"<robot name="r"><link name="a"/><link name="b"/>
    ///   <joint name="j" type="prismatic"><parent link="a"/><child link="b"/>
    ///   <limit lower="0" upper="1" velocity="1" effort="1"/></joint></robot>"#).unwrap();
    /// let m = bahn_kinematics::KinematicModel::from_urdf_robot(&robot, "a", "b").unwrap();
    /// assert!(m.joints()[0].kind.is_prismatic());
    /// ```
    pub fn from_urdf_robot(robot: &urdf_rs::Robot, base: &str, tip: &str) -> Result<Self> {
        let mut links: HashMap<&str, &urdf_rs::Link> = HashMap::new();
        for l in &robot.links {
            if links.insert(l.name.as_str(), l).is_some() {
                return Err(KinematicsError::DuplicateName {
                    kind: "link",
                    name: l.name.clone(),
                });
            }
        }
        let mut joint_names = HashSet::new();
        let mut parent_joint: HashMap<&str, &urdf_rs::Joint> = HashMap::new();
        for j in &robot.joints {
            if !joint_names.insert(j.name.as_str()) {
                return Err(KinematicsError::DuplicateName {
                    kind: "joint",
                    name: j.name.clone(),
                });
            }
            for (role, l) in [("parent", &j.parent.link), ("child", &j.child.link)] {
                if !links.contains_key(l.as_str()) {
                    return Err(KinematicsError::UnknownLink {
                        link: l.clone(),
                        context: format!("{role} of joint '{}'", j.name),
                    });
                }
            }
            if j.parent.link == j.child.link {
                return Err(KinematicsError::NotATree {
                    link: j.child.link.clone(),
                    reason: format!("joint '{}' connects the link to itself", j.name),
                });
            }
            if let Some(other) = parent_joint.insert(j.child.link.as_str(), j) {
                return Err(KinematicsError::NotATree {
                    link: j.child.link.clone(),
                    reason: format!(
                        "it is the child of both joint '{}' and joint '{}'",
                        other.name, j.name
                    ),
                });
            }
        }
        // Cycle check over the whole graph: walking up from any link must end at a root.
        for l in &robot.links {
            let mut cur = l.name.as_str();
            let mut steps = 0usize;
            while let Some(j) = parent_joint.get(cur) {
                cur = j.parent.link.as_str();
                steps += 1;
                if steps > robot.joints.len() {
                    return Err(KinematicsError::NotATree {
                        link: l.name.clone(),
                        reason: "the joints form a cycle".into(),
                    });
                }
            }
        }
        for (name, role) in [(base, "base link"), (tip, "tip link")] {
            if !links.contains_key(name) {
                return Err(KinematicsError::UnknownLink {
                    link: name.to_string(),
                    context: role.to_string(),
                });
            }
        }
        // Path from tip up to base.
        let mut path: Vec<&urdf_rs::Joint> = Vec::new();
        let mut cur = tip;
        while cur != base {
            match parent_joint.get(cur) {
                Some(j) => {
                    path.push(j);
                    cur = j.parent.link.as_str();
                }
                None => {
                    return Err(KinematicsError::NoChain {
                        base: base.to_string(),
                        tip: tip.to_string(),
                    });
                }
            }
        }
        path.reverse();

        let mut joints = Vec::new();
        let mut frames = vec![Frame {
            name: base.to_string(),
            body: 0,
            offset: Isometry3::identity(),
            inertial: inertial_of(links[base])?,
        }];
        let mut acc = Isometry3::identity();
        for j in path {
            let origin = pose_to_iso(&format!("joint '{}' origin", j.name), &j.origin)?;
            let child = links[j.child.link.as_str()];
            match j.joint_type {
                JointType::Fixed => {
                    acc *= origin;
                    frames.push(Frame {
                        name: child.name.clone(),
                        body: joints.len(),
                        offset: acc,
                        inertial: inertial_of(child)?,
                    });
                }
                JointType::Revolute | JointType::Continuous | JointType::Prismatic => {
                    if let Some(m) = &j.mimic {
                        return Err(KinematicsError::MimicJoint {
                            joint: j.name.clone(),
                            mimicked: m.joint.clone(),
                        });
                    }
                    check_finite(&format!("joint '{}' axis", j.name), "xyz", &j.axis.xyz.0)?;
                    let axis = Vector3::from(j.axis.xyz.0);
                    let kind = match j.joint_type {
                        JointType::Revolute => JointKind::Revolute,
                        JointType::Continuous => JointKind::Continuous,
                        _ => JointKind::Prismatic,
                    };
                    let l = &j.limit;
                    let absent =
                        l.lower == 0.0 && l.upper == 0.0 && l.velocity == 0.0 && l.effort == 0.0;
                    let mut limits = if absent {
                        JointLimits::unlimited()
                    } else {
                        JointLimits {
                            lower: l.lower,
                            upper: l.upper,
                            velocity: l.velocity,
                            effort: l.effort,
                        }
                    };
                    if kind == JointKind::Continuous {
                        limits.lower = f64::NEG_INFINITY;
                        limits.upper = f64::INFINITY;
                    }
                    let dynamics = j
                        .dynamics
                        .as_ref()
                        .map(|d| JointDynamics {
                            damping: d.damping,
                            friction: d.friction,
                        })
                        .unwrap_or_default();
                    joints.push(Joint {
                        name: j.name.clone(),
                        kind,
                        axis,
                        origin: acc * origin,
                        limits,
                        dynamics,
                        parent_link: j.parent.link.clone(),
                        child_link: child.name.clone(),
                    });
                    acc = Isometry3::identity();
                    frames.push(Frame {
                        name: child.name.clone(),
                        body: joints.len(),
                        offset: Isometry3::identity(),
                        inertial: inertial_of(child)?,
                    });
                }
                ref other => {
                    return Err(KinematicsError::UnsupportedJoint {
                        joint: j.name.clone(),
                        kind: kind_name(other).to_string(),
                    });
                }
            }
        }
        if joints.is_empty() {
            return Err(KinematicsError::InvalidArgument {
                what: "chain",
                reason: format!("no movable joints between '{base}' and '{tip}'"),
            });
        }
        let tip_frame = frames.len() - 1;
        KinematicModel::assemble(robot.name.clone(), joints, frames, tip_frame)
    }
}
