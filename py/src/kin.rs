//! Kinematics (ld-kin): `ldcore.ur5e` (a [`Robot`]: FK, closed-form IK, link poses, limits),
//! [`JointLimits`], and the cell of contract 3 ([`Cell`], `cell.toml`).
//!
//! Poses are (4, 4) homogeneous float64 matrices `root_from_tool0` (UR base frame to the
//! flange), or `root_from_tip` when a `tip` is given; joint vectors are (6,) float64 (rad).
//! Inputs may be any array-like of numbers in any memory layout; outputs are new C-ordered
//! float64 arrays owned by the caller.

use std::borrow::Cow;
use std::path::PathBuf;

use ld_kin::nalgebra::{Matrix3, Rotation3, Translation3, UnitQuaternion};
use ld_kin::{JOINTS, Joints, Pose, RobotModel};
use numpy::{AllowTypeChange, PyArray1, PyArray2, PyArray3, PyArrayLikeDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use crate::convert::{array_from_vec, row_major, to_py};
use crate::errors::{kin_err, kin_input};

/// A float64 array made from any array-like (other dtypes are cast, lists are converted).
pub(crate) type Floats<'py> = PyArrayLikeDyn<'py, f64, AllowTypeChange>;

/// Batches of at least this many poses are computed with the GIL released.
const DETACH_FROM: usize = 256;

fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// The values of `a` (row-major) if its shape is `want`; a `KinematicsInputError` naming
/// `what` otherwise, or when a value is not finite.
fn values<'a>(a: &'a Floats<'_>, want: &[usize], what: &str) -> PyResult<Cow<'a, [f64]>> {
    if a.shape() != want {
        return Err(kin_input(format!(
            "{what} must have shape {}, got {}",
            shape_text(want),
            shape_text(a.shape())
        )));
    }
    let v = row_major(a);
    if !v.iter().all(|x| x.is_finite()) {
        return Err(kin_input(format!("non-finite {what}")));
    }
    Ok(v)
}

fn joints(a: &Floats<'_>, what: &str) -> PyResult<Joints> {
    let v = values(a, &[JOINTS], what)?;
    let mut q = [0.0; JOINTS];
    q.copy_from_slice(&v);
    Ok(q)
}

/// Joint vectors from `a`: one (6,) (`None`: a single vector) or N rows (N, 6) (`Some(N)`);
/// a `KinematicsInputError` naming `what` (and the row) for another shape or a value that is
/// not finite.
pub(crate) fn joint_rows_of(a: &Floats<'_>, what: &str) -> PyResult<(Vec<Joints>, Option<usize>)> {
    let rows = match a.shape() {
        [JOINTS] => None,
        &[n, JOINTS] => Some(n),
        other => {
            return Err(kin_input(format!(
                "{what} must have shape (6,) or (N, 6), got {}",
                shape_text(other)
            )));
        }
    };
    let data = row_major(a);
    let mut out = Vec::with_capacity(data.len() / JOINTS);
    for (i, row) in data.chunks_exact(JOINTS).enumerate() {
        if !row.iter().all(|x| x.is_finite()) {
            return Err(kin_input(match rows {
                Some(_) => format!("non-finite {what}[{i}]"),
                None => format!("non-finite {what}"),
            }));
        }
        let mut q = [0.0; JOINTS];
        q.copy_from_slice(row);
        out.push(q);
    }
    Ok((out, rows))
}

/// A (4, 4) homogeneous rigid transform as a pose: finite, bottom row (0, 0, 0, 1), rotation
/// orthonormal with determinant +1 (to 1e-6).
fn pose(a: &Floats<'_>, what: &str) -> PyResult<Pose> {
    let m = values(a, &[4, 4], what)?;
    let bottom = [m[12], m[13], m[14], m[15]];
    if bottom
        .iter()
        .zip([0.0, 0.0, 0.0, 1.0])
        .any(|(x, want)| (x - want).abs() > 1e-9)
    {
        return Err(kin_input(format!(
            "{what}: bottom row must be (0, 0, 0, 1), got {bottom:?}"
        )));
    }
    let r = Matrix3::new(m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]);
    let off = (r.transpose() * r - Matrix3::identity()).abs().max();
    if off > 1e-6 || r.determinant() <= 0.0 {
        return Err(kin_input(format!(
            "{what}: the upper-left 3x3 block is not a rotation (|RᵀR − I| = {off:.1e}, det = {:.6})",
            r.determinant()
        )));
    }
    Ok(Pose::from_parts(
        Translation3::new(m[3], m[7], m[11]),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r)),
    ))
}

/// `tool0_from_tip`: `None` (the flange), a number (a tool along tool0's z axis, m) or a
/// (4, 4) transform.
fn tip_pose(tip: Option<&Bound<'_, PyAny>>) -> PyResult<Option<Pose>> {
    let Some(tip) = tip else { return Ok(None) };
    if let Ok(length_m) = tip.extract::<f64>() {
        if !length_m.is_finite() {
            return Err(kin_input("non-finite tip length"));
        }
        return Ok(Some(Pose::from_parts(
            Translation3::new(0.0, 0.0, length_m),
            UnitQuaternion::identity(),
        )));
    }
    let a: Floats<'_> = tip.extract()?;
    pose(&a, "tip").map(Some)
}

/// Appends a pose as a row-major (4, 4) matrix.
fn push_matrix(p: &Pose, out: &mut Vec<f64>) {
    let m = p.to_homogeneous();
    for i in 0..4 {
        for j in 0..4 {
            out.push(m[(i, j)]);
        }
    }
}

fn joint_rows<'py>(py: Python<'py>, rows: &[Joints]) -> PyResult<Bound<'py, PyArray2<f64>>> {
    array_from_vec(py, (rows.len(), JOINTS), rows.concat())
}

/// A UR-type 6R arm: forward kinematics, closed-form inverse kinematics (all 8 branches and
/// their ±2π equivalents inside the joint limits), link poses and limits. Immutable;
/// `ldcore.ur5e` is the UR5e. Poses are `root_from_tool0` (4, 4) matrices in metres: the
/// flange (`tool0`) in the UR base frame (`base_link`).
#[pyclass(frozen, module = "ldcore._ldcore", name = "Robot")]
pub(crate) struct Robot {
    model: RobotModel,
}

impl Robot {
    fn tool0_target(&self, pose_m: &Floats<'_>, tip: Option<&Bound<'_, PyAny>>) -> PyResult<Pose> {
        let target = pose(pose_m, "pose")?;
        Ok(match tip_pose(tip)? {
            Some(tool0_from_tip) => target * tool0_from_tip.inverse(),
            None => target,
        })
    }
}

#[pymethods]
impl Robot {
    /// A robot from URDF text: the chain from its root link to `tip` (before the prefix),
    /// link and joint names prefixed with `prefix`. It must be UR-type (the closed-form IK
    /// needs that geometry); `KinematicsError` (`reason = "model"`) otherwise.
    #[staticmethod]
    #[pyo3(signature = (urdf, prefix="", tip="tool0"))]
    fn from_urdf(urdf: &str, prefix: &str, tip: &str) -> PyResult<Self> {
        let model = RobotModel::from_urdf(urdf, prefix, tip).map_err(|e| kin_err(e, None))?;
        Ok(Self { model })
    }

    /// The URDF's robot name.
    #[getter]
    fn name(&self) -> &str {
        &self.model.urdf().name
    }

    /// The prefix of the link and joint names (empty for `ldcore.ur5e`).
    #[getter]
    fn prefix(&self) -> &str {
        self.model.prefix()
    }

    /// Names of the six actuated joints, in joint-vector order.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.model.joint_names().to_vec()
    }

    /// Names of the links of the chain, root first (the rows of `link_poses`).
    #[getter]
    fn link_names(&self) -> Vec<String> {
        self.model.links().iter().map(|l| l.name.clone()).collect()
    }

    /// The joint limits (position, velocity, effort).
    #[getter]
    fn limits(&self) -> JointLimits {
        JointLimits {
            inner: self.model.limits().clone(),
        }
    }

    /// The DH parameters derived from the URDF (m): `d1`, `a2`, `a3`, `d4`, `d5`, `d6`.
    #[getter]
    fn dh<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let dh = &self.model.geometry().dh;
        let d = PyDict::new(py);
        for (k, v) in [
            ("d1", dh.d1),
            ("a2", dh.a2),
            ("a3", dh.a3),
            ("d4", dh.d4),
            ("d5", dh.d5),
            ("d6", dh.d6),
        ] {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// Forward kinematics: the (4, 4) pose `root_from_tool0` of joint vector `q` (6,), or
    /// `root_from_tip` with `tip` (a tool length along tool0's z axis in m, e.g. the pen, or
    /// a (4, 4) `tool0_from_tip`).
    #[pyo3(signature = (q, *, tip=None))]
    fn fk<'py>(
        &self,
        py: Python<'py>,
        q: Floats<'py>,
        tip: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = joints(&q, "q")?;
        let tip = tip_pose(tip)?;
        let mut p = self.model.tool0_pose(&q);
        if let Some(t) = tip {
            p *= t;
        }
        let mut out = Vec::with_capacity(16);
        push_matrix(&p, &mut out);
        array_from_vec(py, (4, 4), out)
    }

    /// Forward kinematics of N joint vectors `q` (N, 6) at once: (N, 4, 4). The GIL is
    /// released for large batches.
    #[pyo3(signature = (q, *, tip=None))]
    fn fk_many<'py>(
        &self,
        py: Python<'py>,
        q: Floats<'py>,
        tip: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let shape = q.shape();
        let &[n, JOINTS] = shape else {
            return Err(kin_input(format!(
                "q must have shape (N, 6), got {}",
                shape_text(shape)
            )));
        };
        let tip = tip_pose(tip)?;
        let data = row_major(&q);
        if let Some(i) = data
            .chunks_exact(JOINTS)
            .position(|row| !row.iter().all(|x| x.is_finite()))
        {
            return Err(kin_input(format!("non-finite q[{i}]")));
        }
        let run = |data: &[f64]| {
            let mut out = Vec::with_capacity(n * 16);
            for row in data.chunks_exact(JOINTS) {
                let mut q = [0.0; JOINTS];
                q.copy_from_slice(row);
                let mut p = self.model.tool0_pose(&q);
                if let Some(t) = &tip {
                    p *= t;
                }
                push_matrix(&p, &mut out);
            }
            out
        };
        let out = if n >= DETACH_FROM {
            // An owned copy, so that no Python thread can write into it meanwhile.
            let data = data.into_owned();
            py.detach(|| run(&data))
        } else {
            run(&data)
        };
        array_from_vec(py, (n, 4, 4), out)
    }

    /// The pose `root_from_link` of every link of the chain (`link_names`, root first, the
    /// last is tool0) for joint vector `q`: (L, 4, 4), computed through the URDF joints.
    fn link_poses<'py>(
        &self,
        py: Python<'py>,
        q: Floats<'py>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let q = joints(&q, "q")?;
        let poses = self.model.link_poses(&q);
        let mut out = Vec::with_capacity(poses.len() * 16);
        for p in &poses {
            push_matrix(p, &mut out);
        }
        array_from_vec(py, (poses.len(), 4, 4), out)
    }

    /// Inverse kinematics: every solution (M, 6) of `pose` (4, 4) inside the joint limits.
    ///
    /// By default one row per closed-form branch (≤ 8; angles in (−π, π] where the limits
    /// allow); with `expand=True` every ±2π equivalent inside the limits as well. With
    /// `q_near` (6,), each branch's row is its equivalent nearest to `q_near` and the rows
    /// are sorted by distance to it. `tip` as in `fk` (then `pose` is `root_from_tip`).
    /// `UnreachableError` or `SingularError` when no branch has a solution.
    #[pyo3(signature = (pose, q_near=None, *, expand=false, tip=None))]
    fn ik<'py>(
        &self,
        py: Python<'py>,
        pose: Floats<'py>,
        q_near: Option<Floats<'py>>,
        expand: bool,
        tip: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let target = self.tool0_target(&pose, tip)?;
        let near = q_near.map(|q| joints(&q, "q_near")).transpose()?;
        let limits = self.model.limits();
        let sols = self.model.ik(&target).map_err(|e| kin_err(e, None))?;
        let mut rows: Vec<Joints> = if expand {
            sols.expanded(limits).iter().map(|s| s.q).collect()
        } else {
            sols.as_slice()
                .iter()
                .map(|s| match &near {
                    Some(n) => ld_kin::ik::nearest_equivalent(&s.q, n, limits).unwrap_or(s.q),
                    None => s.q,
                })
                .collect()
        };
        if let Some(n) = &near {
            let dist = |q: &Joints| -> f64 { (0..JOINTS).map(|j| (q[j] - n[j]).powi(2)).sum() };
            rows.sort_by(|a, b| dist(a).total_cmp(&dist(b)));
        }
        joint_rows(py, &rows)
    }

    /// The IK solution of `pose` nearest to `q_prev` (6,) over all branches and ±2π
    /// equivalents inside the limits, in the distance Σ wⱼ (qⱼ − prevⱼ)² (`weights` (6,),
    /// ≥ 0; all 1 by default): (6,). `tip` as in `fk`.
    #[pyo3(signature = (pose, q_prev, weights=None, *, tip=None))]
    fn ik_nearest<'py>(
        &self,
        py: Python<'py>,
        pose: Floats<'py>,
        q_prev: Floats<'py>,
        weights: Option<Floats<'py>>,
        tip: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let target = self.tool0_target(&pose, tip)?;
        let prev = joints(&q_prev, "q_prev")?;
        let weights = match weights {
            Some(w) => {
                let w = joints(&w, "weights")?;
                if w.iter().any(|x| *x < 0.0) {
                    return Err(kin_input(format!("weights must be >= 0, got {w:?}")));
                }
                w
            }
            None => [1.0; JOINTS],
        };
        let sol = self
            .model
            .ik_nearest(&target, &prev, &weights)
            .map_err(|e| kin_err(e, None))?;
        array_from_vec(py, JOINTS, sol.q.to_vec())
    }

    fn __repr__(&self) -> String {
        format!(
            "Robot({:?}, prefix={:?}, joints={:?})",
            self.model.urdf().name,
            self.model.prefix(),
            self.model.joint_names()
        )
    }
}

/// The limits of a robot's six joints, in joint-vector order.
#[pyclass(frozen, module = "ldcore._ldcore", name = "JointLimits")]
pub(crate) struct JointLimits {
    inner: ld_kin::JointLimits,
}

#[pymethods]
impl JointLimits {
    /// Joint names.
    #[getter]
    fn names(&self) -> Vec<String> {
        self.inner.names.to_vec()
    }

    /// Lower position limits (6,), rad.
    #[getter]
    fn lower<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        array_from_vec(py, JOINTS, self.inner.lower_rad.to_vec())
    }

    /// Upper position limits (6,), rad.
    #[getter]
    fn upper<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        array_from_vec(py, JOINTS, self.inner.upper_rad.to_vec())
    }

    /// Velocity limits (6,), rad/s.
    #[getter]
    fn velocity<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        array_from_vec(py, JOINTS, self.inner.velocity_rad_s.to_vec())
    }

    /// Effort limits (6,), N·m.
    #[getter]
    fn effort<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        array_from_vec(py, JOINTS, self.inner.effort_nm.to_vec())
    }

    /// `True` if every joint of `q` (6,) is within its limits (inclusive, `tol` rad of slack).
    #[pyo3(signature = (q, tol=0.0))]
    fn contains(&self, q: Floats<'_>, tol: f64) -> PyResult<bool> {
        Ok(self.inner.contains(&joints(&q, "q")?, tol))
    }

    fn __repr__(&self) -> String {
        format!(
            "JointLimits(lower={:?}, upper={:?})",
            self.inner.lower_rad, self.inner.upper_rad
        )
    }
}

/// The cell (contract 3, `cell.toml`): canvas, pen, motion, safety, the two arms and their
/// pen racks. Immutable; every key is optional (a missing key takes the built-in default).
#[pyclass(frozen, module = "ldcore._ldcore", name = "Cell")]
pub(crate) struct Cell {
    pub(crate) inner: ld_kin::Cell,
}

/// A `str` given to `Cell.from_toml` names a file when it is one line without `=` or `[`
/// (no such non-empty text is a valid `cell.toml`).
fn looks_like_path(s: &str) -> bool {
    !s.trim().is_empty() && !s.contains(['\n', '=', '['])
}

#[pymethods]
impl Cell {
    /// The built-in default cell (`crates/ld-kin/cell.default.toml`).
    #[staticmethod]
    fn default() -> Self {
        Self {
            inner: ld_kin::Cell::default(),
        }
    }

    /// A cell from `cell.toml` text, or from a file: an `os.PathLike`, or a one-line `str`
    /// without `=` or `[` (a path). `CellError` naming the key (and line) when it breaks
    /// contract 3.
    #[staticmethod]
    fn from_toml(source: &Bound<'_, PyAny>) -> PyResult<Self> {
        if let Ok(s) = source.cast::<PyString>() {
            let text = s.to_cow()?;
            if !looks_like_path(&text) {
                let inner = ld_kin::Cell::from_toml_str(&text).map_err(|e| kin_err(e, None))?;
                return Ok(Self { inner });
            }
        }
        Self::from_file(source.extract()?)
    }

    /// A cell from a `cell.toml` file.
    #[staticmethod]
    fn from_file(path: PathBuf) -> PyResult<Self> {
        let inner = ld_kin::Cell::from_file(&path).map_err(|e| kin_err(e, Some(&path)))?;
        Ok(Self { inner })
    }

    /// The cell as `cell.toml` text (every key; parses back to the same cell).
    fn to_toml(&self) -> PyResult<String> {
        self.inner.to_toml_string().map_err(|e| kin_err(e, None))
    }

    /// The cell as a dict of its TOML tables.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner)
    }

    /// Places the cell and checks that each arm reaches its half of the canvas (plus the
    /// overlap) and its pen rack with the reach margin; `UnreachableError` (`excess_m`)
    /// naming the arm and the place otherwise. The GIL is released meanwhile.
    fn check_reach(&self, py: Python<'_>) -> PyResult<()> {
        py.detach(|| ld_kin::Placement::new(&self.inner).map(|_| ()))
            .map_err(|e| kin_err(e, None))
    }

    fn __repr__(&self) -> String {
        let c = &self.inner.canvas;
        format!(
            "Cell(canvas {} x {} mm, pen {} mm)",
            c.width_mm, c.height_mm, self.inner.pen.length_mm
        )
    }
}

/// Adds the kinematics classes and `ur5e` to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Robot>()?;
    m.add_class::<JointLimits>()?;
    m.add_class::<Cell>()?;
    let model = RobotModel::ur5e("").map_err(|e| kin_err(e, None))?;
    m.add("ur5e", Robot { model })?;
    Ok(())
}
