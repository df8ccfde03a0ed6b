//! Closed-form inverse kinematics of UR-type arms: every solution (up to 8 branches, each
//! expanded by its ±2π equivalents inside the joint limits), singularities reported as typed
//! failures, and selection of the solution nearest to a previous joint state.
//!
//! Standard DH: T = Π Rz(θi)·Tz(di)·Tx(ai)·Rx(αi) with α = (π/2, 0, 0, π/2, −π/2, 0),
//! a1 = a4 = a5 = a6 = 0, d2 = d3 = 0.
//! * θ1 from the wrist centre p5 = p − d6·z6, which must lie on the plane at distance d4 from
//!   the base axis along z1 = (sin θ1, −cos θ1, 0): two shoulder branches.
//! * θ5 from cos θ5 = z6·z1 (sin θ5 from the rest of z6, so no `acos` precision loss): two
//!   wrist branches; θ6 from the x6, y6 components along z1.
//! * θ2, θ3, θ4: the planar 3R problem in frame 1: two elbow branches.

use std::f64::consts::{PI, TAU};

use nalgebra::{Matrix3, Vector3};

use crate::error::{IkFailure, KinError, Result, Singularity};
use crate::model::{DhParams, JOINTS, JointLimits, Joints, RobotModel};
use crate::pose::{Pose, check_pose, wrap_angle};

/// One of the eight IK branches: the shoulder, wrist and elbow choices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Branch(u8);

impl Branch {
    /// All eight, in index order.
    pub const ALL: [Branch; 8] = [
        Branch(0),
        Branch(1),
        Branch(2),
        Branch(3),
        Branch(4),
        Branch(5),
        Branch(6),
        Branch(7),
    ];

    /// `shoulder`: θ1 = φ + asin(d4/r) (false) or φ + π − asin(d4/r) (true); `wrist`:
    /// sin θ5 > 0 (false) or < 0 (true); `elbow`: sin θ3 > 0 (false) or < 0 (true).
    pub fn new(shoulder: bool, wrist: bool, elbow: bool) -> Self {
        Self(u8::from(shoulder) | (u8::from(wrist) << 1) | (u8::from(elbow) << 2))
    }

    /// Index 0..8.
    pub fn index(self) -> usize {
        usize::from(self.0)
    }

    /// The shoulder choice (see [`Branch::new`]).
    pub fn shoulder(self) -> bool {
        self.0 & 1 != 0
    }

    /// The wrist choice: `true` for sin θ5 < 0.
    pub fn wrist(self) -> bool {
        self.0 & 2 != 0
    }

    /// The elbow choice: `true` for sin θ3 < 0.
    pub fn elbow(self) -> bool {
        self.0 & 4 != 0
    }
}

impl std::fmt::Display for Branch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "shoulder {}, wrist {}, elbow {}",
            if self.shoulder() { "B" } else { "A" },
            if self.wrist() { "−" } else { "+" },
            if self.elbow() { "−" } else { "+" }
        )
    }
}

/// How near a singularity a pose may come before it is reported as singular.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkTolerance {
    /// Minimum distance (m) of the wrist centre outside the shoulder cylinder (radius d4).
    pub shoulder_m: f64,
    /// Minimum |sin θ3|.
    pub elbow_sin: f64,
    /// Minimum |sin θ5|.
    pub wrist_sin: f64,
}

impl Default for IkTolerance {
    fn default() -> Self {
        Self {
            shoulder_m: 1e-6,
            elbow_sin: 1e-6,
            wrist_sin: 1e-6,
        }
    }
}

/// A solution and the branch it came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkSolution {
    /// Joint angles (rad).
    pub q: Joints,
    /// Its branch.
    pub branch: Branch,
}

/// The distinct IK branches of a pose: one representative per branch (angles wrapped to
/// (−π, π] where the limits allow), plus why the other branches failed.
#[derive(Debug, Clone)]
pub struct IkSolutions {
    sols: [IkSolution; 8],
    len: usize,
    failures: [Option<IkFailure>; 8],
}

impl IkSolutions {
    /// The representatives (≤ 8, pairwise distinct modulo 2π).
    pub fn as_slice(&self) -> &[IkSolution] {
        &self.sols[..self.len]
    }

    /// Number of branches with a solution.
    pub fn len(&self) -> usize {
        self.len
    }

    /// `true` if no branch has a solution.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Why `branch` has no solution (`None` if it has one).
    pub fn failure(&self, branch: Branch) -> Option<IkFailure> {
        self.failures[branch.index()]
    }

    /// Every solution: each representative with all its ±2π equivalents inside `limits`.
    pub fn expanded(&self, limits: &JointLimits) -> Vec<IkSolution> {
        let mut out = Vec::new();
        self.expanded_into(limits, &mut out);
        out
    }

    /// Like [`IkSolutions::expanded`], into a reused buffer (cleared first).
    pub fn expanded_into(&self, limits: &JointLimits, out: &mut Vec<IkSolution>) {
        out.clear();
        out.reserve(self.len * 32);
        for s in self.as_slice() {
            let branch = s.branch;
            for_each_equivalent(&s.q, limits, |q| out.push(IkSolution { q, branch }));
        }
    }

    /// The solution (among all ±2π equivalents inside `limits`) nearest to `prev` in the
    /// weighted distance Σ wⱼ (qⱼ − prevⱼ)².
    pub fn nearest(
        &self,
        prev: &Joints,
        weights: &Joints,
        limits: &JointLimits,
    ) -> Option<IkSolution> {
        let mut best: Option<(f64, IkSolution)> = None;
        for s in self.as_slice() {
            let Some(q) = nearest_equivalent(&s.q, prev, limits) else {
                continue;
            };
            let cost: f64 = (0..JOINTS)
                .map(|j| weights[j] * (q[j] - prev[j]).powi(2))
                .sum();
            if best.as_ref().is_none_or(|(c, _)| cost < *c) {
                best = Some((
                    cost,
                    IkSolution {
                        q,
                        branch: s.branch,
                    },
                ));
            }
        }
        best.map(|(_, s)| s)
    }

    /// The most telling failure when no branch has a solution.
    fn summary_failure(&self) -> IkFailure {
        let rank = |f: &IkFailure| match f {
            IkFailure::BeyondReach { .. } | IkFailure::TooClose { .. } => 0,
            IkFailure::Singular(Singularity::Shoulder) => 1,
            IkFailure::Singular(_) => 2,
            IkFailure::OutsideLimits => 3,
        };
        self.failures
            .iter()
            .flatten()
            .min_by_key(|f| rank(f))
            .copied()
            .unwrap_or(IkFailure::OutsideLimits)
    }
}

/// `q[j] + 2πk` within `[lo, hi]`, nearest to `target`.
#[inline]
fn nearest_in_limits(value: f64, target: f64, lo: f64, hi: f64) -> Option<f64> {
    let k_min = ((lo - value) / TAU).ceil();
    let k_max = ((hi - value) / TAU).floor();
    if k_min > k_max {
        return None;
    }
    let k = ((target - value) / TAU).round().clamp(k_min, k_max);
    Some(value + TAU * k)
}

/// Per joint, the ±2π equivalent of `q` inside the limits nearest to `prev`.
pub fn nearest_equivalent(q: &Joints, prev: &Joints, limits: &JointLimits) -> Option<Joints> {
    let mut out = [0.0; JOINTS];
    for j in 0..JOINTS {
        out[j] = nearest_in_limits(q[j], prev[j], limits.lower_rad[j], limits.upper_rad[j])?;
    }
    Some(out)
}

/// Calls `f` with every joint vector equal to `q` modulo 2π per joint and inside `limits`.
pub fn for_each_equivalent(q: &Joints, limits: &JointLimits, mut f: impl FnMut(Joints)) {
    let mut vals = [[0.0; 4]; JOINTS];
    let mut counts = [0usize; JOINTS];
    for j in 0..JOINTS {
        let (lo, hi) = (limits.lower_rad[j], limits.upper_rad[j]);
        let mut v = q[j];
        if !(v.is_finite() && (hi - lo) < 1e3) {
            return;
        }
        // lowest equivalent ≥ lo (loops run once or twice for wrapped inputs)
        while v - TAU >= lo {
            v -= TAU;
        }
        while v < lo {
            v += TAU;
        }
        while v <= hi && counts[j] < 4 {
            vals[j][counts[j]] = v;
            counts[j] += 1;
            v += TAU;
        }
        if counts[j] == 0 {
            return;
        }
    }
    let mut idx = [0usize; JOINTS];
    let mut out = [0.0; JOINTS];
    for j in 0..JOINTS {
        out[j] = vals[j][0];
    }
    loop {
        f(out);
        // odometer: bump the lowest joint that has another value, reset those below it
        let mut j = 0;
        loop {
            idx[j] += 1;
            if idx[j] < counts[j] {
                out[j] = vals[j][idx[j]];
                break;
            }
            idx[j] = 0;
            out[j] = vals[j][0];
            j += 1;
            if j == JOINTS {
                return;
            }
        }
    }
}

/// Result of the shoulder step for one θ1 choice.
#[derive(Clone, Copy)]
struct ShoulderStep {
    s1: f64,
    c1: f64,
    theta1: f64,
}

/// The wrist step for one θ1 and one sign of sin θ5.
#[derive(Clone, Copy)]
struct WristStep {
    theta5: f64,
    s5: f64,
    c5: f64,
    s6: f64,
    c6: f64,
    theta6: f64,
}

/// Wraps an angle known to lie within a few turns of (−π, π] (cheaper than `%`).
#[inline(always)]
fn wrap_near(mut a: f64) -> f64 {
    if a.is_nan() || a.abs() > 4.0 * PI {
        return wrap_angle(a);
    }
    while a > PI {
        a -= TAU;
    }
    while a <= -PI {
        a += TAU;
    }
    a
}

/// Solves the DH-frame problem: `r` = rotation of dh0_from_dh6, `p` its translation.
/// Returns one result per branch, indexed by [`Branch::index`]; angles wrapped to (−π, π].
pub fn solve_all(
    dh: &DhParams,
    r: &Matrix3<f64>,
    p: &Vector3<f64>,
    tol: &IkTolerance,
) -> [Result<Joints, IkFailure>; 8] {
    let mut out = [Err(IkFailure::OutsideLimits); 8];
    let shoulders = match shoulder(dh, r, p, tol) {
        Ok(s) => s,
        Err(e) => return [Err(e); 8],
    };
    for (si, sh) in shoulders.iter().enumerate() {
        match wrists(r, sh, tol) {
            Err(e) => {
                for wi in 0..2 {
                    for ei in 0..2 {
                        out[Branch::new(si == 1, wi == 1, ei == 1).index()] = Err(e);
                    }
                }
            }
            Ok(ws) => {
                for (wi, w) in ws.iter().enumerate() {
                    let pair = arm_pair(dh, r, p, sh, w, tol);
                    for (ei, res) in pair.into_iter().enumerate() {
                        out[Branch::new(si == 1, wi == 1, ei == 1).index()] = res;
                    }
                }
            }
        }
    }
    out
}

/// Solves one branch only.
pub fn solve_branch(
    dh: &DhParams,
    r: &Matrix3<f64>,
    p: &Vector3<f64>,
    branch: Branch,
    tol: &IkTolerance,
) -> Result<Joints, IkFailure> {
    let shoulders = shoulder(dh, r, p, tol)?;
    let sh = &shoulders[usize::from(branch.shoulder())];
    let ws = wrists(r, sh, tol)?;
    let w = &ws[usize::from(branch.wrist())];
    let [pos, neg] = arm_pair(dh, r, p, sh, w, tol);
    if branch.elbow() { neg } else { pos }
}

/// Both θ1 choices: θ1 = φ + δ and φ + π − δ, δ = asin(d4/r), from sines and cosines (no
/// trigonometric calls but the final atan2).
#[inline]
fn shoulder(
    dh: &DhParams,
    r: &Matrix3<f64>,
    p: &Vector3<f64>,
    tol: &IkTolerance,
) -> Result<[ShoulderStep; 2], IkFailure> {
    // wrist centre (origin of DH frame 5)
    let p5x = p.x - dh.d6 * r[(0, 2)];
    let p5y = p.y - dh.d6 * r[(1, 2)];
    let rr = (p5x * p5x + p5y * p5y).sqrt();
    let d4 = dh.d4;
    let clearance = rr - d4.abs();
    if clearance.is_nan() || clearance < tol.shoulder_m {
        return Err(IkFailure::Singular(Singularity::Shoulder));
    }
    let (cphi, sphi) = (p5x / rr, p5y / rr);
    let sd = d4 / rr;
    let cd = ((rr - d4) * (rr + d4)).sqrt() / rr;
    // φ + δ
    let c1a = cphi * cd - sphi * sd;
    let s1a = sphi * cd + cphi * sd;
    // φ + π − δ
    let c1b = -(cphi * cd + sphi * sd);
    let s1b = -(sphi * cd - cphi * sd);
    Ok([
        ShoulderStep {
            s1: s1a,
            c1: c1a,
            theta1: s1a.atan2(c1a),
        },
        ShoulderStep {
            s1: s1b,
            c1: c1b,
            theta1: s1b.atan2(c1b),
        },
    ])
}

/// Both wrist choices (sin θ5 > 0, < 0) for one θ1.
#[inline]
fn wrists(
    r: &Matrix3<f64>,
    sh: &ShoulderStep,
    tol: &IkTolerance,
) -> Result<[WristStep; 2], IkFailure> {
    let (s1, c1) = (sh.s1, sh.c1);
    // z1 = (s1, −c1, 0); cos θ5 = z6·z1; |sin θ5| = |z6 projected off z1|.
    let c5 = r[(0, 2)] * s1 - r[(1, 2)] * c1;
    let u = r[(0, 2)] * c1 + r[(1, 2)] * s1;
    let s5 = (u * u + r[(2, 2)] * r[(2, 2)]).sqrt();
    if s5.is_nan() || s5 < tol.wrist_sin {
        return Err(IkFailure::Singular(Singularity::Wrist));
    }
    let theta5 = s5.atan2(c5);
    // z1·x6 = cos θ6 sin θ5, z1·y6 = −sin θ6 sin θ5
    let zx = r[(0, 0)] * s1 - r[(1, 0)] * c1;
    let zy = r[(0, 1)] * s1 - r[(1, 1)] * c1;
    let n = (zx * zx + zy * zy).sqrt();
    let (c6, s6) = if n > 0.0 {
        (zx / n, -zy / n)
    } else {
        (1.0, 0.0)
    };
    let theta6 = s6.atan2(c6);
    Ok([
        WristStep {
            theta5,
            s5,
            c5,
            s6,
            c6,
            theta6,
        },
        // sin θ5 < 0: θ5 → −θ5, θ6 → θ6 + π
        WristStep {
            theta5: -theta5,
            s5: -s5,
            c5,
            s6: -s6,
            c6: -c6,
            theta6: wrap_near(theta6 + PI),
        },
    ])
}

/// Wrist-1 centre (origin of DH frame 4) in frame 1's arm plane, and θ2+θ3+θ4.
#[inline]
fn wrist1_in_frame1(
    dh: &DhParams,
    r: &Matrix3<f64>,
    p: &Vector3<f64>,
    sh: &ShoulderStep,
    w: &WristStep,
) -> (f64, f64, f64) {
    let (s1, c1) = (sh.s1, sh.c1);
    let (s6, c6) = (w.s6, w.c6);
    let (s5, c5) = (w.s5, w.c5);
    // R05 = R06 · Rz(θ6)ᵀ: columns x5, y5, z5.
    let x6 = r.column(0);
    let y6 = r.column(1);
    let x5 = x6 * c6 - y6 * s6;
    let y5 = x6 * s6 + y6 * c6;
    // R45 = Rz(θ5)·Rx(−π/2) = [[c5, 0, −s5], [s5, 0, c5], [0, −1, 0]] and R04 = R05·R45ᵀ:
    // x4 = c5·x5 − s5·z5, z4 = −y5.
    let z5 = r.column(2);
    let x4 = x5 * c5 - z5 * s5;
    let z4 = -y5;
    // O4 = p5 − d5·z4, p5 = p − d6·z6
    let o4 = p - z5 * dh.d6 - z4 * dh.d5;
    // Into frame 1: R01 columns (c1, s1, 0), (0, 0, 1), (s1, −c1, 0); o1 = (0, 0, d1).
    let px = o4.x * c1 + o4.y * s1;
    let py = o4.z - dh.d1;
    // x4 in frame 1 gives θ2+θ3+θ4: first column of Rz(θ234)·Rx(π/2) is (cos, sin, 0).
    let theta234 = x4.z.atan2(x4.x * c1 + x4.y * s1);
    (px, py, theta234)
}

/// Clearances of a pose from the reach limits, on one branch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReachClearance {
    /// Distance of the wrist centre outside the shoulder cylinder (radius d4), m; negative
    /// inside.
    pub shoulder_m: f64,
    /// (distance inside the stretched-arm limit, distance outside the folded-arm limit), m;
    /// negative when beyond. `None` when the shoulder or wrist step already fails.
    pub arm_m: Option<(f64, f64)>,
}

/// How far a DH-frame target is from the reach limits on `branch`.
pub fn reach_clearance(
    dh: &DhParams,
    r: &Matrix3<f64>,
    p: &Vector3<f64>,
    branch: Branch,
    tol: &IkTolerance,
) -> ReachClearance {
    let p5x = p.x - dh.d6 * r[(0, 2)];
    let p5y = p.y - dh.d6 * r[(1, 2)];
    let shoulder_m = p5x.hypot(p5y) - dh.d4.abs();
    let arm_m = shoulder(dh, r, p, tol).ok().and_then(|sh| {
        let sh = sh[usize::from(branch.shoulder())];
        let ws = wrists(r, &sh, tol).ok()?;
        let (px, py, _) = wrist1_in_frame1(dh, r, p, &sh, &ws[usize::from(branch.wrist())]);
        let l = px.hypot(py);
        Some((dh.max_reach() - l, l - dh.min_reach()))
    });
    ReachClearance { shoulder_m, arm_m }
}

/// Both elbow choices (sin θ3 > 0, < 0) for one shoulder and wrist choice.
#[inline]
fn arm_pair(
    dh: &DhParams,
    r: &Matrix3<f64>,
    p: &Vector3<f64>,
    sh: &ShoulderStep,
    w: &WristStep,
    tol: &IkTolerance,
) -> [Result<Joints, IkFailure>; 2] {
    let (px, py, theta234) = wrist1_in_frame1(dh, r, p, sh, w);
    let l2 = px * px + py * py;
    let (a2, a3) = (dh.a2, dh.a3);
    let c3 = (l2 - a2 * a2 - a3 * a3) / (2.0 * a2 * a3);
    if c3.is_nan() || c3.abs() > 1.0 {
        let l = l2.sqrt();
        let over = l - dh.max_reach();
        let under = dh.min_reach() - l;
        let e = if over > 1e-12 {
            IkFailure::BeyondReach { excess_m: over }
        } else if under > 1e-12 {
            IkFailure::TooClose { excess_m: under }
        } else {
            IkFailure::Singular(Singularity::Elbow)
        };
        return [Err(e); 2];
    }
    let s3 = ((1.0 - c3) * (1.0 + c3)).max(0.0).sqrt();
    if s3.is_nan() || s3 < tol.elbow_sin {
        return [Err(IkFailure::Singular(Singularity::Elbow)); 2];
    }
    let theta3 = s3.atan2(c3);
    let phi = py.atan2(px);
    let beta = (a3 * s3).atan2(a2 + a3 * c3); // for −θ3 it is −beta
    let t1 = sh.theta1;
    let (t5, t6) = (w.theta5, w.theta6);
    let mk = |t2: f64, t3: f64| -> Result<Joints, IkFailure> {
        let t2 = wrap_near(t2);
        Ok([t1, t2, t3, wrap_near(theta234 - t2 - t3), t5, t6])
    };
    [mk(phi - beta, theta3), mk(phi + beta, -theta3)]
}

/// Largest |wrap(aⱼ − bⱼ)|: distance between joint vectors modulo 2π.
pub fn angular_distance(a: &Joints, b: &Joints) -> f64 {
    (0..JOINTS)
        .map(|j| wrap_near(a[j] - b[j]).abs())
        .fold(0.0, f64::max)
}

impl RobotModel {
    /// The DH-frame target (rotation matrix, translation) of a `root_from_tool0` pose.
    #[inline]
    fn dh_target(&self, root_from_tool0: &Pose) -> (Matrix3<f64>, Vector3<f64>) {
        let t = self.dh0_from_root() * root_from_tool0 * self.tool0_from_dh6();
        (
            *t.rotation.to_rotation_matrix().matrix(),
            t.translation.vector,
        )
    }

    /// All IK branches of `root_from_tool0` (the flange pose in the URDF root link) with the
    /// default tolerances.
    pub fn ik(&self, root_from_tool0: &Pose) -> Result<IkSolutions> {
        self.ik_with(root_from_tool0, &IkTolerance::default())
    }

    /// All IK branches; `Err(KinError::Ik)` if none has a solution inside the limits.
    pub fn ik_with(&self, root_from_tool0: &Pose, tol: &IkTolerance) -> Result<IkSolutions> {
        check_pose(root_from_tool0, "IK target pose")?;
        let (r, p) = self.dh_target(root_from_tool0);
        let all = solve_all(&self.geometry().dh, &r, &p, tol);
        let limits = self.limits();
        let mut out = IkSolutions {
            sols: [IkSolution {
                q: [0.0; JOINTS],
                branch: Branch(0),
            }; 8],
            len: 0,
            failures: [None; 8],
        };
        let zero = [0.0; JOINTS];
        for (i, res) in all.iter().enumerate() {
            match res {
                Err(e) => out.failures[i] = Some(*e),
                Ok(q) => {
                    // Representative: the wrapped one if inside the limits (always for UR),
                    // else the equivalent nearest to zero inside them.
                    let inside = limits.contains(q, 0.0);
                    let Some(q) = (if inside {
                        Some(*q)
                    } else {
                        nearest_equivalent(q, &zero, limits)
                    }) else {
                        out.failures[i] = Some(IkFailure::OutsideLimits);
                        continue;
                    };
                    let dup = out.sols[..out.len]
                        .iter()
                        .any(|s| angular_distance(&s.q, &q) < 1e-9);
                    if dup {
                        continue;
                    }
                    out.sols[out.len] = IkSolution {
                        q,
                        branch: Branch::ALL[i],
                    };
                    out.len += 1;
                }
            }
        }
        if out.is_empty() {
            return Err(KinError::Ik {
                reason: out.summary_failure(),
            });
        }
        Ok(out)
    }

    /// Every solution of `root_from_tool0`: all branches, each with all its ±2π equivalents
    /// inside the joint limits.
    pub fn ik_all(&self, root_from_tool0: &Pose) -> Result<Vec<IkSolution>> {
        Ok(self.ik(root_from_tool0)?.expanded(self.limits()))
    }

    /// The solution nearest to `prev` (weighted), over all branches and equivalents.
    pub fn ik_nearest(
        &self,
        root_from_tool0: &Pose,
        prev: &Joints,
        weights: &Joints,
    ) -> Result<IkSolution> {
        check_finite(prev)?;
        self.ik(root_from_tool0)?
            .nearest(prev, weights, self.limits())
            .ok_or(KinError::Ik {
                reason: IkFailure::OutsideLimits,
            })
    }

    /// Clearances of `root_from_tool0` from the reach limits on `branch`.
    pub fn reach_clearance(
        &self,
        root_from_tool0: &Pose,
        branch: Branch,
        tol: &IkTolerance,
    ) -> ReachClearance {
        let (r, p) = self.dh_target(root_from_tool0);
        reach_clearance(&self.geometry().dh, &r, &p, branch, tol)
    }

    /// The solution of one branch, angles wrapped to (−π, π] (not yet fitted to the limits).
    pub fn ik_branch(
        &self,
        root_from_tool0: &Pose,
        branch: Branch,
        tol: &IkTolerance,
    ) -> Result<Joints, IkFailure> {
        let (r, p) = self.dh_target(root_from_tool0);
        solve_branch(&self.geometry().dh, &r, &p, branch, tol)
    }
}

fn check_finite(q: &Joints) -> Result<()> {
    crate::pose::check_finite(q, "joint state")
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::pose::{pose_from_xyz_rpy, rotation_angle_between};
    use proptest::prelude::*;

    fn model() -> RobotModel {
        RobotModel::ur5e("").unwrap()
    }

    fn pose_err(a: &Pose, b: &Pose) -> (f64, f64) {
        (
            (a.translation.vector - b.translation.vector).norm(),
            rotation_angle_between(&a.rotation, &b.rotation),
        )
    }

    /// Joint vectors away from the three singularities (so that a check at 1e-9 is fair).
    fn well_conditioned(m: &RobotModel, q: &Joints) -> bool {
        let dh = &m.geometry().dh;
        let o = dh.frame_origins(q);
        let p5 = o[5];
        q[4].sin().abs() > 0.05 && q[2].sin().abs() > 0.05 && p5.xy().norm() - dh.d4 > 0.01
    }

    #[test]
    fn known_pose_has_eight_branches_and_contains_the_source() {
        let m = model();
        let q0 = [0.4, -1.2, 1.5, -0.9, 1.1, 0.3];
        let sols = m.ik(&m.tool0_pose(&q0)).unwrap();
        assert_eq!(sols.len(), 8);
        assert!(
            sols.as_slice()
                .iter()
                .any(|s| angular_distance(&s.q, &q0) < 1e-9)
        );
        let all = m.ik_all(&m.tool0_pose(&q0)).unwrap();
        // 5 joints with ±2π limits: two equivalents each; elbow ±π: one.
        assert_eq!(all.len(), 8 * 32);
    }

    #[test]
    fn shoulder_singularity_reported() {
        let m = model();
        // flange straight above the base axis, tool pointing down: wrist centre on the axis
        let pose = pose_from_xyz_rpy([0.0, 0.0, 0.5], [PI, 0.0, 0.0]);
        let e = m.ik(&pose).unwrap_err();
        assert_eq!(
            e,
            KinError::Ik {
                reason: IkFailure::Singular(Singularity::Shoulder)
            }
        );
    }

    #[test]
    fn wrist_singularity_reported_per_branch() {
        let m = model();
        // q5 = 0: axes 4 and 6 aligned
        let q = [0.3, -1.0, 1.2, -0.5, 0.0, 0.7];
        let pose = m.tool0_pose(&q);
        let tol = IkTolerance::default();
        // the branch of q (same shoulder) is wrist-singular
        let sols = m.ik(&pose);
        let singular_somewhere = match &sols {
            Ok(s) => Branch::ALL
                .iter()
                .any(|b| s.failure(*b) == Some(IkFailure::Singular(Singularity::Wrist))),
            Err(KinError::Ik { reason }) => *reason == IkFailure::Singular(Singularity::Wrist),
            Err(_) => false,
        };
        assert!(singular_somewhere);
        // no returned solution is the singular one
        if let Ok(s) = sols {
            for sol in s.as_slice() {
                assert!(sol.q[4].sin().abs() >= tol.wrist_sin, "{sol:?}");
            }
        }
    }

    #[test]
    fn elbow_singularity_and_reach_reported() {
        let m = model();
        // stretched arm: q3 = 0
        let q = [0.3, -0.6, 0.0, 0.5, 1.0, 0.2];
        let pose = m.tool0_pose(&q);
        let s = m.ik(&pose).unwrap();
        assert!(
            Branch::ALL
                .iter()
                .any(|b| s.failure(*b) == Some(IkFailure::Singular(Singularity::Elbow)))
        );
        // far away: beyond reach, and says by how much
        let far = pose_from_xyz_rpy([2.0, 0.0, 0.2], [PI, 0.0, 0.0]);
        match m.ik(&far).unwrap_err() {
            KinError::Ik {
                reason: IkFailure::BeyondReach { excess_m },
            } => assert!(excess_m > 1.0 && excess_m < 1.3, "{excess_m}"),
            e => panic!("{e}"),
        }
    }

    #[test]
    fn non_finite_target_rejected() {
        let m = model();
        let pose = pose_from_xyz_rpy([f64::NAN, 0.0, 0.3], [PI, 0.0, 0.0]);
        assert!(matches!(m.ik(&pose), Err(KinError::NonFinite { .. })));
        let ok = pose_from_xyz_rpy([0.4, 0.2, 0.3], [PI, 0.0, 0.0]);
        assert!(matches!(
            m.ik_nearest(&ok, &[f64::INFINITY; JOINTS], &[1.0; JOINTS]),
            Err(KinError::NonFinite { .. })
        ));
    }

    #[test]
    fn nearest_prefers_the_previous_branch_and_equivalent() {
        let m = model();
        let q0 = [0.4, -1.2, 1.5, -0.9, 1.1, 0.3 - TAU];
        let pose = m.tool0_pose(&q0);
        let near = m.ik_nearest(&pose, &q0, &[1.0; JOINTS]).unwrap();
        for j in 0..JOINTS {
            assert!((near.q[j] - q0[j]).abs() < 1e-9, "{near:?}");
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(512))]

        #[test]
        fn fk_of_every_ik_solution_is_the_pose(q in proptest::array::uniform6(-PI..PI)) {
            let m = model();
            prop_assume!(well_conditioned(&m, &q));
            let pose = m.tool0_pose(&q);
            let sols = m.ik(&pose).unwrap();
            prop_assert!(sols.as_slice().iter().any(|s| angular_distance(&s.q, &q) < 1e-9));
            let all = sols.expanded(m.limits());
            prop_assert!(all.len() >= sols.len());
            for s in &all {
                let (dp, dr) = pose_err(&m.tool0_pose_chain(&s.q), &pose);
                prop_assert!(dp < 1e-9 && dr < 1e-9, "{s:?}: {dp:e} m {dr:e} rad");
                prop_assert!(m.limits().contains(&s.q, 0.0));
            }
            // distinct: no two returned solutions are the same joint vector
            for (i, a) in all.iter().enumerate() {
                for b in &all[i + 1..] {
                    let d = (0..JOINTS).map(|j| (a.q[j] - b.q[j]).abs()).fold(0.0, f64::max);
                    prop_assert!(d > 1e-6, "{a:?} {b:?}");
                }
            }
            // representatives are distinct modulo 2π
            let reps = sols.as_slice();
            for (i, a) in reps.iter().enumerate() {
                for b in &reps[i + 1..] {
                    prop_assert!(angular_distance(&a.q, &b.q) > 1e-6);
                }
            }
        }

        #[test]
        fn branch_solver_agrees_with_all(q in proptest::array::uniform6(-PI..PI)) {
            let m = model();
            prop_assume!(well_conditioned(&m, &q));
            let pose = m.tool0_pose(&q);
            let sols = m.ik(&pose).unwrap();
            for s in sols.as_slice() {
                let b = m.ik_branch(&pose, s.branch, &IkTolerance::default()).unwrap();
                prop_assert!(angular_distance(&b, &s.q) < 1e-12);
            }
        }

        #[test]
        fn nearest_selection_is_continuous_along_smooth_paths(
            q0 in proptest::array::uniform6(-PI..PI),
            dir in proptest::array::uniform6(-1.0f64..1.0),
            bend in proptest::array::uniform6(-1.0f64..1.0),
        ) {
            let m = model();
            let weights = [1.0, 1.0, 1.0, 0.5, 0.5, 0.5];
            // a smooth joint-space curve; its poses form a smooth Cartesian path
            let curve = |t: f64| -> Joints {
                let mut q = q0;
                for j in 0..JOINTS { q[j] += 0.4 * dir[j] * t + 0.3 * bend[j] * t * t; }
                q
            };
            let n = 200;
            for i in 0..=n {
                prop_assume!(well_conditioned(&m, &curve(i as f64 / n as f64)));
            }
            let mut prev = curve(0.0);
            for i in 1..=n {
                let q_true = curve(i as f64 / n as f64);
                let sol = m.ik_nearest(&m.tool0_pose(&q_true), &prev, &weights).unwrap();
                let step = (0..JOINTS).map(|j| (sol.q[j] - prev[j]).abs()).fold(0.0, f64::max);
                // the true curve moves ≤ ~0.006 rad per step; a branch switch would jump ≫ 0.1
                prop_assert!(step < 0.05, "step {step} at {i}");
                prop_assert!(angular_distance(&sol.q, &q_true) < 1e-8);
                prev = sol.q;
            }
        }
    }
}
