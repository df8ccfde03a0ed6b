//! The robot model: the UR5e URDF (embedded, or any UR-type URDF given as text), parsed with
//! urdf-rs into a kinematic chain, link collision cylinders and joint limits, and the DH
//! geometry that the closed-form IK needs, *derived from* the parsed chain (not typed in a
//! second time) and checked against it.
//!
//! The model is the bottom of the crate: [`crate::fk`] and [`crate::ik`] are built on it and
//! it uses neither of them. What its two descriptions of the arm mean — a URDF joint's
//! transform, the DH table's map from DH frame 0 to DH frame 6 — is defined here.

use std::f64::consts::PI;

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::error::{KinError, Result};
use crate::pose::{Pose, pose_from_xyz_rpy};

/// The project's UR5e URDF (written from UR's published DH parameters).
pub const UR5E_URDF: &str = include_str!("../urdf/ur5e.urdf");

/// Number of actuated joints.
pub const JOINTS: usize = 6;

/// A joint vector (rad), in chain order: shoulder pan, shoulder lift, elbow, wrist 1, 2, 3.
pub type Joints = [f64; JOINTS];

/// Name of the tip link (before the prefix).
pub const TOOL0: &str = "tool0";

/// One joint of the chain from the root link to `tool0` (revolute or fixed).
#[derive(Debug, Clone, PartialEq)]
pub struct ChainJoint {
    /// Joint name (with the prefix).
    pub name: String,
    /// Index of the parent link in [`RobotModel::links`].
    pub parent_link: usize,
    /// Index of the child link in [`RobotModel::links`].
    pub child_link: usize,
    /// `parent_from_joint` at zero angle (the URDF `<origin>`).
    pub parent_from_joint: Pose,
    /// Rotation axis in the joint frame and the index into the joint vector; `None` if fixed.
    pub actuated: Option<(Unit<Vector3<f64>>, usize)>,
}

/// Shape of one collision element.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShapeKind {
    /// URDF `<cylinder>`: flat ends.
    Cylinder,
    /// URDF `<capsule>`: `length` is the cylindrical part, hemispheres on top.
    Capsule,
    /// URDF `<sphere>`: `length` is 0.
    Sphere,
}

/// A collision cylinder (or capsule / sphere) of a link: axis along the local z of
/// `link_from_shape`, centred on its origin.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkShape {
    /// `<collision name=…>`, if given.
    pub name: Option<String>,
    /// Radius (m).
    pub radius_m: f64,
    /// Length of the cylindrical part along local z (m).
    pub length_m: f64,
    /// Pose of the shape in its link's frame.
    pub link_from_shape: Pose,
    /// Cylinder, capsule or sphere.
    pub kind: ShapeKind,
}

impl LinkShape {
    /// End points (in the link frame) of the shape's axis segment — the core of a capsule
    /// enclosing it (a capsule of radius `radius_m` around this segment encloses the cylinder).
    pub fn axis_segment_in_link(&self) -> [Vector3<f64>; 2] {
        let h = 0.5 * self.length_m;
        let a = self.link_from_shape * nalgebra::Point3::new(0.0, 0.0, -h);
        let b = self.link_from_shape * nalgebra::Point3::new(0.0, 0.0, h);
        [a.coords, b.coords]
    }
}

/// A link of the chain.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkInfo {
    /// Link name (with the prefix).
    pub name: String,
    /// Its collision shapes.
    pub collision: Vec<LinkShape>,
    /// Its mass (kg), from `<inertial>`.
    pub mass_kg: f64,
}

/// Joint limits of the six actuated joints.
#[derive(Debug, Clone, PartialEq)]
pub struct JointLimits {
    /// Joint names (with the prefix).
    pub names: [String; JOINTS],
    /// Lower position limits (rad).
    pub lower_rad: Joints,
    /// Upper position limits (rad).
    pub upper_rad: Joints,
    /// Velocity limits (rad/s).
    pub velocity_rad_s: Joints,
    /// Effort limits (N·m).
    pub effort_nm: Joints,
}

impl JointLimits {
    /// `true` if every joint is within its limits (inclusive, with `tol` rad of slack).
    pub fn contains(&self, q: &Joints, tol: f64) -> bool {
        (0..JOINTS).all(|j| q[j] >= self.lower_rad[j] - tol && q[j] <= self.upper_rad[j] + tol)
    }
}

/// UR-type DH parameters (m). α is fixed to UR's (π/2, 0, 0, π/2, −π/2, 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DhParams {
    /// Base to shoulder height.
    pub d1: f64,
    /// Upper arm length (UR convention: negative).
    pub a2: f64,
    /// Forearm length (UR convention: negative).
    pub a3: f64,
    /// Shoulder-to-wrist lateral offset; also the radius of the shoulder-singularity cylinder.
    pub d4: f64,
    /// Wrist 1 to wrist 2 offset.
    pub d5: f64,
    /// Wrist 2 to flange offset.
    pub d6: f64,
}

impl DhParams {
    /// UR's link twists α1..α6.
    pub const ALPHA: [f64; JOINTS] = [PI / 2.0, 0.0, 0.0, PI / 2.0, -PI / 2.0, 0.0];

    /// Finite, with non-zero upper arm and forearm.
    pub fn is_valid(&self) -> bool {
        let all = [self.d1, self.a2, self.a3, self.d4, self.d5, self.d6];
        all.iter().all(|v| v.is_finite()) && self.a2.abs() > 1e-6 && self.a3.abs() > 1e-6
    }

    /// Longest distance from the shoulder to wrist-1 centre (stretched arm).
    pub fn max_reach(&self) -> f64 {
        self.a2.abs() + self.a3.abs()
    }

    /// Shortest distance from the shoulder to wrist-1 centre (folded arm).
    pub fn min_reach(&self) -> f64 {
        (self.a2.abs() - self.a3.abs()).abs()
    }
}

/// The standard-DH link transform Rz(θ)·Tz(d)·Tx(a)·Rx(α) as (rotation, translation).
#[inline]
pub(crate) fn dh_link(theta: f64, d: f64, a: f64, alpha: f64) -> (Matrix3<f64>, Vector3<f64>) {
    let (st, ct) = theta.sin_cos();
    let (sa, ca) = alpha.sin_cos();
    let r = Matrix3::new(ct, -st * ca, st * sa, st, ct * ca, -ct * sa, 0.0, sa, ca);
    (r, Vector3::new(a * ct, a * st, d))
}

/// What the DH table means: the forward map of DH frame 0 to DH frame 6.
impl DhParams {
    /// `dh0_from_dh6` for joint angles `q` (standard DH, UR's α).
    pub fn fk(&self, q: &Joints) -> Pose {
        let (r, t) = self.fk_matrix(q);
        Isometry3::from_parts(
            Translation3::from(t),
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r)),
        )
    }

    /// `dh0_from_dh6` as a rotation matrix and translation.
    pub fn fk_matrix(&self, q: &Joints) -> (Matrix3<f64>, Vector3<f64>) {
        let d = [self.d1, 0.0, 0.0, self.d4, self.d5, self.d6];
        let a = [0.0, self.a2, self.a3, 0.0, 0.0, 0.0];
        let alpha = DhParams::ALPHA;
        let mut r = Matrix3::identity();
        let mut t = Vector3::zeros();
        for i in 0..JOINTS {
            let (ri, ti) = dh_link(q[i], d[i], a[i], alpha[i]);
            t += r * ti;
            r *= ri;
        }
        (r, t)
    }

    /// DH frames 0..=6 in DH frame 0 (`dh0_from_dhk`: row-major rotation, translation; frame
    /// 0 the identity): frame k moves with link k. The chain of [`dh_link`] in plain
    /// arithmetic, for loops that place many points per state.
    pub fn frames(&self, q: &Joints) -> [([f64; 9], [f64; 3]); JOINTS + 1] {
        let d = [self.d1, 0.0, 0.0, self.d4, self.d5, self.d6];
        let a = [0.0, self.a2, self.a3, 0.0, 0.0, 0.0];
        let mut out = [([1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0], [0.0; 3]); JOINTS + 1];
        for i in 0..JOINTS {
            let (st, ct) = q[i].sin_cos();
            let (sa, ca) = DhParams::ALPHA[i].sin_cos();
            // Rz(θ)·Tz(d)·Tx(a)·Rx(α), as dh_link
            let ri = [ct, -st * ca, st * sa, st, ct * ca, -ct * sa, 0.0, sa, ca];
            let ti = [a[i] * ct, a[i] * st, d[i]];
            let (r, t) = out[i];
            let mut rn = [0.0; 9];
            let mut tn = t;
            for row in 0..3 {
                for col in 0..3 {
                    rn[3 * row + col] = (0..3).map(|k| r[3 * row + k] * ri[3 * k + col]).sum();
                }
                tn[row] += (0..3).map(|k| r[3 * row + k] * ti[k]).sum::<f64>();
            }
            out[i + 1] = (rn, tn);
        }
        out
    }

    /// Origins of DH frames 0..=6 in DH frame 0 (for plots and checks).
    pub fn frame_origins(&self, q: &Joints) -> [Vector3<f64>; JOINTS + 1] {
        let d = [self.d1, 0.0, 0.0, self.d4, self.d5, self.d6];
        let a = [0.0, self.a2, self.a3, 0.0, 0.0, 0.0];
        let mut r = Matrix3::identity();
        let mut t = Vector3::zeros();
        let mut out = [Vector3::zeros(); JOINTS + 1];
        for i in 0..JOINTS {
            let (ri, ti) = dh_link(q[i], d[i], a[i], DhParams::ALPHA[i]);
            t += r * ti;
            r *= ri;
            out[i + 1] = t;
        }
        out
    }
}

/// The DH geometry of a UR-type arm, as found in a URDF: the DH table and the fixed frames
/// that tie it to the URDF's root link and tip link.
#[derive(Debug, Clone, PartialEq)]
pub struct UrGeometry {
    /// The DH parameters (standard DH, UR's α = π/2, 0, 0, π/2, −π/2, 0, zero θ offsets).
    pub dh: DhParams,
    /// Pose of DH frame 0 in the URDF root link.
    pub root_from_dh0: Pose,
    /// Pose of the URDF tip link (`tool0`) in DH frame 6.
    pub dh6_from_tool0: Pose,
}

impl UrGeometry {
    /// `root_from_tool0` for joint angles `q`, through the DH table.
    #[inline]
    pub fn root_from_tool0(&self, q: &Joints) -> Pose {
        self.root_from_dh0 * self.dh.fk(q) * self.dh6_from_tool0
    }
}

/// `root_from_tool0` for joint angles `q`, through the URDF joints of `chain` (root first).
pub(crate) fn root_from_tool0_through(chain: &[ChainJoint], q: &Joints) -> Pose {
    let mut pose = Isometry3::identity();
    for cj in chain {
        pose *= cj.parent_from_joint;
        if let Some((axis, j)) = cj.actuated {
            pose *= UnitQuaternion::from_axis_angle(&axis, q[j]);
        }
    }
    pose
}

/// A parsed UR-type arm: its chain, links, limits and DH geometry.
#[derive(Clone)]
pub struct RobotModel {
    prefix: String,
    robot: urdf_rs::Robot,
    links: Vec<LinkInfo>,
    chain: Vec<ChainJoint>,
    limits: JointLimits,
    geometry: UrGeometry,
    dh0_from_root: Pose,
    tool0_from_dh6: Pose,
}

impl std::fmt::Debug for RobotModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RobotModel")
            .field("name", &self.robot.name)
            .field("prefix", &self.prefix)
            .field("links", &self.links.len())
            .field("dh", &self.geometry.dh)
            .finish_non_exhaustive()
    }
}

impl RobotModel {
    /// The embedded UR5e, link and joint names prefixed with `prefix` (e.g. `"left_"`; `""`
    /// for none).
    pub fn ur5e(prefix: &str) -> Result<Self> {
        Self::from_urdf_str(UR5E_URDF, prefix)
    }

    /// Parses a URDF (text), prefixes its names, and builds the chain from its root link to
    /// `tool0`.
    pub fn from_urdf_str(urdf: &str, prefix: &str) -> Result<Self> {
        Self::from_urdf(urdf, prefix, TOOL0)
    }

    /// Like [`RobotModel::from_urdf_str`] with another tip link (`tip` before the prefix).
    pub fn from_urdf(urdf: &str, prefix: &str, tip: &str) -> Result<Self> {
        let mut robot = urdf_rs::read_from_string(urdf).map_err(|e| KinError::Urdf {
            message: e.to_string(),
        })?;
        apply_prefix(&mut robot, prefix);
        let (links, chain) = build_chain(&robot, &format!("{prefix}{tip}"))?;
        let limits = joint_limits(&robot, &chain)?;
        let geometry = extract_ur_geometry(&chain, &links)?;
        let model = Self {
            prefix: prefix.to_owned(),
            robot,
            links,
            chain,
            limits,
            dh0_from_root: geometry.root_from_dh0.inverse(),
            tool0_from_dh6: geometry.dh6_from_tool0.inverse(),
            geometry,
        };
        model.verify_dh_against_chain()?;
        Ok(model)
    }

    /// The frame prefix (`left_`, `right_`, or empty).
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// The parsed (prefixed) URDF.
    pub fn urdf(&self) -> &urdf_rs::Robot {
        &self.robot
    }

    /// The prefixed URDF as XML text (for attaching to a recording).
    pub fn urdf_string(&self) -> Result<String> {
        urdf_rs::write_to_string(&self.robot).map_err(|e| KinError::Urdf {
            message: e.to_string(),
        })
    }

    /// Links of the chain, root first; [`crate::fk`]'s link poses use the same indices.
    pub fn links(&self) -> &[LinkInfo] {
        &self.links
    }

    /// Joints of the chain (revolute and fixed), root first.
    pub fn chain(&self) -> &[ChainJoint] {
        &self.chain
    }

    /// Limits of the six actuated joints.
    pub fn limits(&self) -> &JointLimits {
        &self.limits
    }

    /// The DH geometry derived from the URDF.
    pub fn geometry(&self) -> &UrGeometry {
        &self.geometry
    }

    /// Names of the six actuated joints.
    pub fn joint_names(&self) -> &[String; JOINTS] {
        &self.limits.names
    }

    /// Index of the link called `name` (with the prefix).
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    pub(crate) fn dh0_from_root(&self) -> &Pose {
        &self.dh0_from_root
    }

    pub(crate) fn tool0_from_dh6(&self) -> &Pose {
        &self.tool0_from_dh6
    }

    /// Checks that the closed-form model (DH) and the URDF chain agree on a set of joint
    /// vectors, to 1e-9 m / rad.
    fn verify_dh_against_chain(&self) -> Result<()> {
        let probes: [Joints; 5] = [
            [0.0; JOINTS],
            [0.3, -1.1, 1.4, -0.7, 1.2, 0.4],
            [-2.0, 0.5, -2.2, 2.5, -0.3, -3.0],
            [1.0, 1.0, 1.0, 1.0, 1.0, 1.0],
            [3.0, -2.5, 0.7, -1.9, 2.8, 5.5],
        ];
        for q in &probes {
            let chain = root_from_tool0_through(&self.chain, q);
            let dh = self.geometry.root_from_tool0(q);
            let dp = (chain.translation.vector - dh.translation.vector).norm();
            let dr = crate::pose::rotation_angle_between(&chain.rotation, &dh.rotation);
            if !(dp < 1e-9 && dr < 1e-9) {
                return Err(KinError::Model {
                    element: self.robot.name.clone(),
                    reason: format!(
                        "the chain is not UR-type kinematics (DH model off by {dp:.3e} m, {dr:.3e} rad)"
                    ),
                });
            }
        }
        Ok(())
    }
}

fn apply_prefix(robot: &mut urdf_rs::Robot, prefix: &str) {
    if prefix.is_empty() {
        return;
    }
    for link in &mut robot.links {
        link.name = format!("{prefix}{}", link.name);
    }
    for joint in &mut robot.joints {
        joint.name = format!("{prefix}{}", joint.name);
        joint.parent.link = format!("{prefix}{}", joint.parent.link);
        joint.child.link = format!("{prefix}{}", joint.child.link);
        if let Some(m) = &mut joint.mimic {
            m.joint = format!("{prefix}{}", m.joint);
        }
    }
}

fn urdf_pose(p: &urdf_rs::Pose, element: &str) -> Result<Pose> {
    let v: Vec<f64> = p.xyz.0.iter().chain(p.rpy.0.iter()).copied().collect();
    if v.iter().any(|x| !x.is_finite()) {
        return Err(KinError::Model {
            element: element.to_owned(),
            reason: "non-finite <origin>".into(),
        });
    }
    Ok(pose_from_xyz_rpy(p.xyz.0, p.rpy.0))
}

fn link_shapes(link: &urdf_rs::Link) -> Result<Vec<LinkShape>> {
    let mut out = Vec::with_capacity(link.collision.len());
    for (i, c) in link.collision.iter().enumerate() {
        let element = format!(
            "link `{}` collision {}",
            link.name,
            c.name.clone().unwrap_or_else(|| i.to_string())
        );
        let link_from_shape = urdf_pose(&c.origin, &element)?;
        let (kind, radius_m, length_m) = match c.geometry {
            urdf_rs::Geometry::Cylinder { radius, length } => (ShapeKind::Cylinder, radius, length),
            urdf_rs::Geometry::Capsule { radius, length } => (ShapeKind::Capsule, radius, length),
            urdf_rs::Geometry::Sphere { radius } => (ShapeKind::Sphere, radius, 0.0),
            _ => {
                return Err(KinError::Model {
                    element,
                    reason: "only cylinder, capsule and sphere collision geometry is supported"
                        .into(),
                });
            }
        };
        if !(radius_m.is_finite() && radius_m > 0.0 && length_m.is_finite() && length_m >= 0.0) {
            return Err(KinError::Model {
                element,
                reason: format!("bad size: radius {radius_m}, length {length_m}"),
            });
        }
        out.push(LinkShape {
            name: c.name.clone(),
            radius_m,
            length_m,
            link_from_shape,
            kind,
        });
    }
    Ok(out)
}

/// Walks from the tip link up to the root and returns the links and joints of that path.
fn build_chain(robot: &urdf_rs::Robot, tip: &str) -> Result<(Vec<LinkInfo>, Vec<ChainJoint>)> {
    let model_err = |element: &str, reason: String| KinError::Model {
        element: element.to_owned(),
        reason,
    };
    if !robot.links.iter().any(|l| l.name == tip) {
        return Err(model_err("robot", format!("no link named `{tip}`")));
    }
    // Path of joints from the tip up to the root.
    let mut path: Vec<&urdf_rs::Joint> = Vec::new();
    let mut current = tip.to_owned();
    loop {
        let mut parents = robot.joints.iter().filter(|j| j.child.link == current);
        let Some(joint) = parents.next() else { break };
        if parents.next().is_some() {
            return Err(model_err(
                &current,
                "link is the child of more than one joint".into(),
            ));
        }
        if path.len() > robot.joints.len() {
            return Err(model_err("robot", "the joints form a loop".into()));
        }
        path.push(joint);
        current = joint.parent.link.clone();
    }
    path.reverse();
    let root = current;

    let find_link = |name: &str| {
        robot
            .links
            .iter()
            .find(|l| l.name == name)
            .ok_or_else(|| model_err(name, "link referenced by a joint is not defined".into()))
    };
    let mut links = Vec::with_capacity(path.len() + 1);
    let root_link = find_link(&root)?;
    links.push(LinkInfo {
        name: root.clone(),
        collision: link_shapes(root_link)?,
        mass_kg: root_link.inertial.mass.value,
    });
    let mut chain = Vec::with_capacity(path.len());
    let mut q_index = 0;
    for joint in path {
        let child = find_link(&joint.child.link)?;
        let parent_from_joint = urdf_pose(&joint.origin, &format!("joint `{}`", joint.name))?;
        let actuated = match joint.joint_type {
            urdf_rs::JointType::Fixed => None,
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                let a = Vector3::from(joint.axis.xyz.0);
                if !(a.iter().all(|v| v.is_finite()) && a.norm() > 1e-12) {
                    return Err(model_err(
                        &format!("joint `{}`", joint.name),
                        "bad <axis>".into(),
                    ));
                }
                let idx = q_index;
                q_index += 1;
                Some((Unit::new_normalize(a), idx))
            }
            ref other => {
                return Err(model_err(
                    &format!("joint `{}`", joint.name),
                    format!(
                        "joint type {other:?} is not supported (revolute, continuous or fixed)"
                    ),
                ));
            }
        };
        chain.push(ChainJoint {
            name: joint.name.clone(),
            parent_link: links.len() - 1,
            child_link: links.len(),
            parent_from_joint,
            actuated,
        });
        links.push(LinkInfo {
            name: child.name.clone(),
            collision: link_shapes(child)?,
            mass_kg: child.inertial.mass.value,
        });
    }
    if q_index != JOINTS {
        return Err(model_err(
            "robot",
            format!(
                "the chain from `{root}` to `{tip}` has {q_index} actuated joints, not {JOINTS}"
            ),
        ));
    }
    Ok((links, chain))
}

fn joint_limits(robot: &urdf_rs::Robot, chain: &[ChainJoint]) -> Result<JointLimits> {
    let mut names: [String; JOINTS] = Default::default();
    let mut lower = [0.0; JOINTS];
    let mut upper = [0.0; JOINTS];
    let mut velocity = [0.0; JOINTS];
    let mut effort = [0.0; JOINTS];
    for cj in chain {
        let Some((_, j)) = cj.actuated else { continue };
        let Some(joint) = robot.joints.iter().find(|x| x.name == cj.name) else {
            continue;
        };
        let element = format!("joint `{}`", joint.name);
        let (lo, hi) = if joint.joint_type == urdf_rs::JointType::Continuous {
            (-std::f64::consts::TAU, std::f64::consts::TAU)
        } else {
            (joint.limit.lower, joint.limit.upper)
        };
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(KinError::Model {
                element,
                reason: format!("bad position limits [{lo}, {hi}]"),
            });
        }
        let v = joint.limit.velocity;
        if !(v.is_finite() && v > 0.0) {
            return Err(KinError::Model {
                element,
                reason: format!("bad velocity limit {v}"),
            });
        }
        names[j] = joint.name.clone();
        lower[j] = lo;
        upper[j] = hi;
        velocity[j] = v;
        effort[j] = joint.limit.effort;
    }
    Ok(JointLimits {
        names,
        lower_rad: lower,
        upper_rad: upper,
        velocity_rad_s: velocity,
        effort_nm: effort,
    })
}

/// Finds UR-type DH parameters from the joint axes of the chain at q = 0.
///
/// The UR structure: axis 2 ⊥ axis 1 and meeting it; axes 2, 3, 4 parallel (same sense);
/// axis 5 = axis 4 turned +π/2 about the common x; axis 6 = axis 5 turned −π/2. At θ = 0 all
/// DH x axes coincide (x = z0 × z1), so every offset is a projection on x or on an axis.
fn extract_ur_geometry(chain: &[ChainJoint], links: &[LinkInfo]) -> Result<UrGeometry> {
    let err = |element: String, reason: String| KinError::Model { element, reason };
    let mut root_from_link = vec![Isometry3::identity(); links.len()];
    let mut axes = Vec::with_capacity(JOINTS); // (point, direction, joint name) in the root
    for cj in chain {
        let root_from_joint = root_from_link[cj.parent_link] * cj.parent_from_joint;
        root_from_link[cj.child_link] = root_from_joint;
        if let Some((axis, _)) = cj.actuated {
            axes.push((
                root_from_joint.translation.vector,
                root_from_joint.rotation * axis.into_inner(),
                cj.name.clone(),
            ));
        }
    }
    let tip = root_from_link[links.len() - 1];
    let tol = 1e-9;
    let z: Vec<Vector3<f64>> = axes.iter().map(|a| a.1).collect();
    let p: Vec<Vector3<f64>> = axes.iter().map(|a| a.0).collect();
    let name = |i: usize| format!("joint `{}`", axes[i].2);

    let x = z[0].cross(&z[1]);
    if (x.norm() - 1.0).abs() > tol {
        return Err(err(
            name(1),
            "axis is not perpendicular to the first axis".into(),
        ));
    }
    for i in [2, 3] {
        if (z[i] - z[1]).norm() > tol {
            return Err(err(
                name(i),
                "axis is not parallel (same sense) to the shoulder-lift axis".into(),
            ));
        }
    }
    if (z[4] - x.cross(&z[3])).norm() > tol {
        return Err(err(
            name(4),
            "axis is not the wrist-1 axis turned +π/2 about x".into(),
        ));
    }
    if (z[5] - z[4].cross(&x)).norm() > tol {
        return Err(err(
            name(5),
            "axis is not the wrist-2 axis turned −π/2 about x".into(),
        ));
    }
    let y1 = z[1].cross(&x); // = −z0: the direction normal to x within the arm plane

    // DH frame 0 origin: the root origin projected on axis 1.
    let o0 = p[0] - z[0] * p[0].dot(&z[0]);
    // Axis 1 meets axis 2 at o1 = o0 + d1 z0 (a1 = 0).
    let r = p[1] - o0;
    if r.dot(&x).abs() > tol {
        return Err(err(
            name(1),
            "axis does not meet the first axis (a1 ≠ 0)".into(),
        ));
    }
    let d1 = r.dot(&z[0]);
    let o1 = o0 + z[0] * d1;
    // o2 = o1 + a2 x on axis 3; o3 = o2 + a3 x on axis 4 (d2 = d3 = 0).
    let r = p[2] - o1;
    let a2 = r.dot(&x);
    if r.dot(&y1).abs() > tol {
        return Err(err(name(2), "offset out of the arm plane".into()));
    }
    let o2 = o1 + x * a2;
    let r = p[3] - o2;
    let a3 = r.dot(&x);
    if r.dot(&y1).abs() > tol {
        return Err(err(name(3), "offset out of the arm plane".into()));
    }
    let o3 = o2 + x * a3;
    // o4 = o3 + d4 z3 on axis 5 (a4 = 0).
    let r = p[4] - o3;
    if r.dot(&x).abs() > tol {
        return Err(err(name(4), "axis offset along x (a4 ≠ 0)".into()));
    }
    let d4 = r.dot(&z[3]);
    let o4 = o3 + z[3] * d4;
    // o5 = o4 + d5 z4 on axis 6 (a5 = 0).
    let r = p[5] - o4;
    if r.dot(&x).abs() > tol {
        return Err(err(name(5), "axis offset along x (a5 ≠ 0)".into()));
    }
    let d5 = r.dot(&z[4]);
    let o5 = o4 + z[4] * d5;
    // Flange: o6 = o5 + d6 z5; whatever is left goes into dh6_from_tool0.
    let d6 = (tip.translation.vector - o5).dot(&z[5]);
    let o6 = o5 + z[5] * d6;

    let frame = |origin: Vector3<f64>, zz: Vector3<f64>| {
        let y = zz.cross(&x);
        let m = Matrix3::from_columns(&[x, y, zz]);
        Isometry3::from_parts(
            origin.into(),
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m)),
        )
    };
    let root_from_dh0 = frame(o0, z[0]);
    let root_from_dh6 = frame(o6, z[5]);
    let dh6_from_tool0 = root_from_dh6.inverse() * tip;
    let dh = DhParams {
        d1,
        a2,
        a3,
        d4,
        d5,
        d6,
    };
    if !dh.is_valid() {
        return Err(err(
            "robot".into(),
            format!("degenerate DH parameters {dh:?}"),
        ));
    }
    Ok(UrGeometry {
        dh,
        root_from_dh0,
        dh6_from_tool0,
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn embedded_urdf_parses_with_ur5e_dh() {
        let m = RobotModel::ur5e("").unwrap();
        let dh = &m.geometry().dh;
        let expect = [0.1625, -0.425, -0.3922, 0.1333, 0.0997, 0.0996];
        let got = [dh.d1, dh.a2, dh.a3, dh.d4, dh.d5, dh.d6];
        for (g, e) in got.iter().zip(expect) {
            assert!((g - e).abs() < 1e-12, "{got:?}");
        }
        assert!(m.geometry().root_from_dh0.translation.vector.norm() < 1e-12);
        assert!(m.geometry().dh6_from_tool0.rotation.angle() < 1e-12);
        assert_eq!(m.links().len(), 8);
        assert_eq!(m.links()[0].name, "base_link");
        assert_eq!(m.links()[7].name, "tool0");
        let l = m.limits();
        assert!((l.upper_rad[2] - PI).abs() < 1e-12);
        assert!((l.upper_rad[0] - std::f64::consts::TAU).abs() < 1e-12);
        assert!(l.velocity_rad_s.iter().all(|v| (v - PI).abs() < 1e-12));
        // every moving link has collision geometry
        assert!(m.links()[..7].iter().all(|l| !l.collision.is_empty()));
    }

    #[test]
    fn prefix_applies_to_links_and_joints() {
        let m = RobotModel::ur5e("left_").unwrap();
        assert!(m.links().iter().all(|l| l.name.starts_with("left_")));
        assert_eq!(m.joint_names()[0], "left_shoulder_pan_joint");
        let xml = m.urdf_string().unwrap();
        assert!(xml.contains("left_wrist_3_link"));
        // the written URDF parses back to the same model
        let again = RobotModel::from_urdf(&xml, "", "left_tool0").unwrap();
        assert_eq!(again.geometry(), m.geometry());
    }

    #[test]
    fn malformed_urdf_is_an_error() {
        let e = RobotModel::from_urdf_str("<robot name='x'><link name=", "").unwrap_err();
        assert!(matches!(e, KinError::Urdf { .. }), "{e}");
        let bad = UR5E_URDF.replace("<link name=\"tool0\"/>", "");
        let e = RobotModel::from_urdf_str(&bad, "").unwrap_err();
        assert!(e.to_string().contains("tool0"), "{e}");
    }

    #[test]
    fn non_ur_axes_rejected_naming_the_joint() {
        // Tilt the elbow axis: not parallel to the shoulder-lift axis any more.
        let bad = UR5E_URDF.replacen(
            "<origin xyz=\"-0.425 0 0\" rpy=\"0 0 0\"/>",
            "<origin xyz=\"-0.425 0 0\" rpy=\"0.2 0 0\"/>",
            1,
        );
        assert_ne!(bad, UR5E_URDF);
        let e = RobotModel::from_urdf_str(&bad, "").unwrap_err();
        assert!(e.to_string().contains("elbow_joint"), "{e}");
    }

    #[test]
    fn unsupported_geometry_rejected() {
        let bad = UR5E_URDF.replacen(
            "<geometry><cylinder radius=\"0.076\" length=\"0.12\"/></geometry>\n    </collision>",
            "<geometry><box size=\"0.1 0.1 0.1\"/></geometry>\n    </collision>",
            1,
        );
        assert_ne!(bad, UR5E_URDF);
        let e = RobotModel::from_urdf_str(&bad, "").unwrap_err();
        assert!(e.to_string().contains("base_link"), "{e}");
    }
}
