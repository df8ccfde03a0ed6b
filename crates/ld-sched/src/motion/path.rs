//! The controller's path: what a UR controller makes of a sequence of moves
//! ([`reconstruct`]), as dense joint states piece by piece ([`ControllerPath`]).
//!
//! - A `movej` is linear in joint space (ur_rtde's `moveJ`: "linear in joint-space").
//! - A `movel` is linear in Cartesian space: the TCP's position along the line, its
//!   orientation turning about one axis (the shortest rotation, whatever rotation vector
//!   names it); the joints along it are the inverse kinematics nearest the state before.
//! - `get_inverse_kin(pose, qnear)` is the controller's inverse kinematics of the pose on
//!   the solution nearest `qnear`.
//! - A blend of radius `r` at a waypoint leaves the move where the TCP comes within `r` of
//!   the waypoint and joins the next where it is `r` past it ("when the robot is within the
//!   blend radius of the waypoint it can start blending", PolyScope manual). Its shape is not
//!   documented; the model takes the parabolic blend of the two moves: a quadratic Bézier
//!   through the entry and the exit with the waypoint as its control point, in joint space
//!   between two `movej`s, in Cartesian space between two `movel`s (the orientation turning
//!   from the entry's to the exit's). Blends that overlap (a radius reaching past the move
//!   or into the next waypoint's blend) are refused by the controller: it skips the move
//!   ("Overlapping Blends", URScript manual, `movej`); the model records them
//!   ([`ControllerPath::overlaps`]) and runs the move without a blend.

use ld_kin::{JOINTS, Joints, Placement, Pose, Side};
use nalgebra::{Translation3, UnitQuaternion, Vector3};

/// Largest joint step between two states of a piece (rad): the deviation from the planned
/// path changes over the planned samples' spacing (up to 0.025 rad), so a few states per
/// spacing find its largest value.
pub const JOINT_STEP_RAD: f64 = 0.008;
/// Largest TCP step between two states of a `movel` (m; the planned Cartesian samples lie
/// 1 mm apart).
pub const LINEAR_STEP_M: f64 = 0.0005;

/// A pose in the controller's terms (`p[x, y, z, rx, ry, rz]`) as a [`Pose`].
pub fn pose_of(p: &[f64; 6]) -> Pose {
    Pose::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        UnitQuaternion::from_scaled_axis(Vector3::new(p[3], p[4], p[5])),
    )
}

/// The rotation vector of `r` (rad) nearest `prev` among those naming it (`θ·a` for
/// `θ + 2πk`, k = −1, 0, 1): where the angle is near π the axis would otherwise flip from one
/// pose to the next ([−3.067, 0, −0.680] then [3.067, 0, 0.680]: the same orientation) and a
/// controller that interpolates the vectors would turn the tool the long way round. Without
/// `prev` (or for no rotation) the vector of angle at most π.
pub fn rotation_vector_near(r: &UnitQuaternion<f64>, prev: Option<[f64; 3]>) -> [f64; 3] {
    let v = r.scaled_axis();
    let theta = v.norm();
    let (Some(p), true) = (prev, theta > 1e-12) else {
        return [v.x, v.y, v.z];
    };
    let p = Vector3::from(p);
    let axis = v / theta;
    let tau = std::f64::consts::TAU;
    let best = [theta - tau, theta, theta + tau]
        .into_iter()
        .map(|a| axis * a)
        .min_by(|a, b| (a - p).norm_squared().total_cmp(&(b - p).norm_squared()))
        .unwrap_or(v);
    [best.x, best.y, best.z]
}

/// An arm as its controller sees it: poses of the TCP it was given (`set_tcp`, in the tool
/// flange frame) in its base frame (DH frame 0).
#[derive(Debug, Clone)]
pub struct ControllerKin<'a> {
    placement: &'a Placement,
    side: Side,
    tcp: Pose,
    tcp_inv: Pose,
}

impl<'a> ControllerKin<'a> {
    /// `side`'s arm of `placement` with the TCP `tcp` (flange frame).
    pub fn new(placement: &'a Placement, side: Side, tcp: Pose) -> Self {
        Self {
            placement,
            side,
            tcp,
            tcp_inv: tcp.inverse(),
        }
    }

    /// `side`'s arm with the pen tip as TCP (what the exported programs set).
    pub fn with_pen(placement: &'a Placement, side: Side) -> Self {
        let arm = placement.arm(side);
        Self::new(
            placement,
            side,
            arm.model.geometry().dh6_from_tool0 * arm.tool0_from_tip,
        )
    }

    /// The placement.
    pub fn placement(&self) -> &'a Placement {
        self.placement
    }

    /// The arm.
    pub fn side(&self) -> Side {
        self.side
    }

    /// The TCP's pose at `q` in the base frame.
    pub fn tcp_pose(&self, q: &Joints) -> Pose {
        self.placement.arm(self.side).model.geometry().dh.fk(q) * self.tcp
    }

    /// The TCP's position at `q` in the base frame (m), without its orientation.
    pub fn tcp_position(&self, q: &Joints) -> Vector3<f64> {
        let (r, t) = self.placement.arm(self.side).model.geometry().dh.frames(q)[JOINTS];
        let p = self.tcp.translation.vector;
        Vector3::new(
            r[0] * p.x + r[1] * p.y + r[2] * p.z + t[0],
            r[3] * p.x + r[4] * p.y + r[5] * p.z + t[1],
            r[6] * p.x + r[7] * p.y + r[8] * p.z + t[2],
        )
    }

    /// The joint state putting the TCP at `tcp_pose` nearest to `near` (all branches, ±2π
    /// equivalents inside the limits), `None` if there is none.
    pub fn ik_near(&self, tcp_pose: &Pose, near: &Joints) -> Option<Joints> {
        let model = &self.placement.arm(self.side).model;
        let g = model.geometry();
        let root_from_tool0 = g.root_from_dh0 * tcp_pose * self.tcp_inv * g.dh6_from_tool0;
        model
            .ik_nearest(&root_from_tool0, near, &[1.0; JOINTS])
            .ok()
            .map(|s| s.q)
    }
}

/// How a move interpolates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MoveKind {
    /// `movej`: linear in joint space.
    Joint,
    /// `movel`: linear in Cartesian space.
    Linear,
}

/// One move with its target resolved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Move {
    /// The statement's line (a script) or step (an executor program), 1-based.
    pub line: usize,
    /// How it interpolates.
    pub kind: MoveKind,
    /// The joints it ends at.
    pub q: Joints,
    /// The TCP's pose there (base frame).
    pub tcp: Pose,
    /// Its blend radius (m).
    pub blend_m: f64,
}

/// What a piece of the path is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PieceKind {
    /// The straight part of a `movej` (in joint space).
    MovejChord,
    /// A blend at a `movej` waypoint.
    MovejBlend,
    /// The straight part of a `movel` (in Cartesian space).
    MovelChord,
    /// A blend at a `movel` waypoint.
    MovelBlend,
}

impl PieceKind {
    /// `movej chord`, `movej blend`, `movel`, `movel blend`.
    pub fn name(self) -> &'static str {
        match self {
            Self::MovejChord => "movej chord",
            Self::MovejBlend => "movej blend",
            Self::MovelChord => "movel",
            Self::MovelBlend => "movel blend",
        }
    }
}

/// A piece of the controller's path: dense joint states from its start to its end.
#[derive(Debug, Clone, PartialEq)]
pub struct Piece {
    /// The move it belongs to (a blend: the move whose waypoint it rounds).
    pub index: usize,
    /// What it is.
    pub kind: PieceKind,
    /// The joint states, at most [`JOINT_STEP_RAD`] (and for a `movel` [`LINEAR_STEP_M`] of
    /// the TCP) apart.
    pub q: Vec<Joints>,
}

/// The controller's path through a sequence of moves.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerPath {
    /// Where it starts.
    pub start: Joints,
    /// The moves.
    pub moves: Vec<Move>,
    /// The pieces, in order.
    pub pieces: Vec<Piece>,
    /// Moves whose blend overlaps its neighbours' (the controller would skip them).
    pub overlaps: Vec<usize>,
}

/// A move the controller cannot make (no inverse kinematics along a `movel`).
#[derive(Debug, Clone, PartialEq)]
pub struct PathError {
    /// The move.
    pub index: usize,
    /// What is wrong.
    pub reason: String,
}

/// One move's segment: from the state before it to its target.
struct Seg {
    kind: MoveKind,
    q0: Joints,
    q1: Joints,
    p0: Pose,
    p1: Pose,
}

impl Seg {
    /// The TCP distance the segment covers in a straight line (m).
    fn length(&self) -> f64 {
        (self.p1.translation.vector - self.p0.translation.vector).norm()
    }

    /// The pose at parameter `s` of a linear segment.
    fn pose_at(&self, s: f64) -> Pose {
        let p = self
            .p0
            .translation
            .vector
            .lerp(&self.p1.translation.vector, s);
        let r = self
            .p0
            .rotation
            .try_slerp(&self.p1.rotation, s, 1e-12)
            .unwrap_or(self.p1.rotation);
        Pose::from_parts(Translation3::from(p), r)
    }
}

fn lerp(a: &Joints, b: &Joints, s: f64) -> Joints {
    std::array::from_fn(|j| a[j] + (b[j] - a[j]) * s)
}

fn max_abs(a: &Joints, b: &Joints) -> f64 {
    (0..JOINTS).map(|j| (a[j] - b[j]).abs()).fold(0.0, f64::max)
}

/// Where on a joint segment (parameter) the TCP is `r` from `centre`, searched from the
/// segment's end backwards (`from_end`) or from its start.
fn joint_crossing(
    kin: &ControllerKin<'_>,
    seg: &Seg,
    centre: &Vector3<f64>,
    r: f64,
    from_end: bool,
) -> f64 {
    let dist = |s: f64| (kin.tcp_position(&lerp(&seg.q0, &seg.q1, s)) - centre).norm();
    // inside at the near end (s = 1 or 0), outside at the far one: bisect
    let (mut inside, mut outside) = if from_end { (1.0, 0.0) } else { (0.0, 1.0) };
    if dist(outside) <= r {
        return outside;
    }
    for _ in 0..24 {
        let mid = 0.5 * (inside + outside);
        if dist(mid) <= r {
            inside = mid;
        } else {
            outside = mid;
        }
    }
    inside
}

/// The state at parameter `s` of a segment (a linear one through the inverse kinematics
/// nearest `near`).
fn state_at(kin: &ControllerKin<'_>, seg: &Seg, s: f64, near: &Joints) -> Option<Joints> {
    match seg.kind {
        MoveKind::Joint => Some(lerp(&seg.q0, &seg.q1, s)),
        MoveKind::Linear => kin.ik_near(&seg.pose_at(s), near),
    }
}

/// The controller's path from `start` through `moves`: chords and blends, densely sampled.
pub fn reconstruct(
    kin: &ControllerKin<'_>,
    start: Joints,
    moves: Vec<Move>,
) -> Result<ControllerPath, PathError> {
    let mut segs = Vec::with_capacity(moves.len());
    let (mut q, mut p) = (start, kin.tcp_pose(&start));
    for m in &moves {
        segs.push(Seg {
            kind: m.kind,
            q0: q,
            q1: m.q,
            p0: p,
            p1: m.tcp,
        });
        q = m.q;
        p = m.tcp;
    }
    // the blend radius each waypoint gets: none at the last move, none where it overlaps
    let n = moves.len();
    let mut radius: Vec<f64> = moves.iter().map(|m| m.blend_m.max(0.0)).collect();
    if let Some(r) = radius.last_mut() {
        *r = 0.0;
    }
    let mut overlaps = Vec::new();
    for k in 0..n.saturating_sub(1) {
        let (r, len_in, len_out) = (radius[k], segs[k].length(), segs[k + 1].length());
        let next = radius.get(k + 1).copied().unwrap_or(0.0);
        let prev = if k > 0 { radius[k - 1] } else { 0.0 };
        if r > 0.0 && (r + prev > len_in || r + next > len_out) {
            overlaps.push(k);
            radius[k] = 0.0;
        }
    }
    // entry (on the move's own segment) and exit (on the next) of each blend
    let mut entry = vec![1.0; n];
    let mut exit_next = vec![0.0; n];
    for k in 0..n {
        let r = radius[k];
        if r <= 0.0 || k + 1 >= n {
            continue;
        }
        let centre = moves[k].tcp.translation.vector;
        entry[k] = match segs[k].kind {
            MoveKind::Linear => 1.0 - r / segs[k].length(),
            MoveKind::Joint => joint_crossing(kin, &segs[k], &centre, r, true),
        };
        exit_next[k] = match segs[k + 1].kind {
            MoveKind::Linear => r / segs[k + 1].length(),
            MoveKind::Joint => joint_crossing(kin, &segs[k + 1], &centre, r, false),
        };
    }
    let mut pieces = Vec::with_capacity(2 * n);
    let mut q_prev = start;
    for k in 0..n {
        let seg = &segs[k];
        let s0 = if k > 0 { exit_next[k - 1] } else { 0.0 };
        let s1 = entry[k];
        let fail = |reason: &str| PathError {
            index: k,
            reason: reason.to_owned(),
        };
        // the chord
        let (kind, steps) = match seg.kind {
            MoveKind::Joint => (
                PieceKind::MovejChord,
                (max_abs(&seg.q0, &seg.q1) * (s1 - s0) / JOINT_STEP_RAD).ceil(),
            ),
            MoveKind::Linear => {
                let angle =
                    ld_kin::pose::rotation_angle_between(&seg.p0.rotation, &seg.p1.rotation);
                let by_len = seg.length() * (s1 - s0) / LINEAR_STEP_M;
                let by_angle = angle * (s1 - s0) / JOINT_STEP_RAD;
                (PieceKind::MovelChord, by_len.max(by_angle).ceil())
            }
        };
        let steps = (steps as usize).clamp(4, 1_000_000);
        let mut states = Vec::with_capacity(steps + 1);
        for i in 0..=steps {
            let s = s0 + (s1 - s0) * i as f64 / steps as f64;
            let q = state_at(kin, seg, s, &q_prev)
                .ok_or_else(|| fail("the controller finds no joint state along this movel"))?;
            q_prev = q;
            states.push(q);
        }
        pieces.push(Piece {
            index: k,
            kind,
            q: states,
        });
        // the blend at its waypoint
        if radius[k] > 0.0 && k + 1 < n {
            let next = &segs[k + 1];
            let q_in = q_prev;
            let q_out = state_at(kin, next, exit_next[k], &moves[k].q)
                .ok_or_else(|| fail("the controller finds no joint state where this blend ends"))?;
            let joint_blend = !(seg.kind == MoveKind::Linear && next.kind == MoveKind::Linear);
            let span = max_abs(&q_in, &moves[k].q) + max_abs(&moves[k].q, &q_out);
            let steps = ((span / JOINT_STEP_RAD).ceil() as usize).clamp(4, 100_000);
            let (p_in, p_out) = (seg.pose_at(s1), next.pose_at(exit_next[k]));
            let c = moves[k].tcp.translation.vector;
            let mut states = Vec::with_capacity(steps + 1);
            for i in 0..=steps {
                let u = i as f64 / steps as f64;
                let (w0, w1, w2) = ((1.0 - u) * (1.0 - u), 2.0 * u * (1.0 - u), u * u);
                let q = if joint_blend {
                    std::array::from_fn(|j| w0 * q_in[j] + w1 * moves[k].q[j] + w2 * q_out[j])
                } else {
                    let pos = p_in.translation.vector * w0 + c * w1 + p_out.translation.vector * w2;
                    let rot = p_in
                        .rotation
                        .try_slerp(&p_out.rotation, u, 1e-12)
                        .unwrap_or(p_out.rotation);
                    let pose = Pose::from_parts(Translation3::from(pos), rot);
                    kin.ik_near(&pose, &q_prev).ok_or_else(|| {
                        fail("the controller finds no joint state along this blend")
                    })?
                };
                q_prev = q;
                states.push(q);
            }
            pieces.push(Piece {
                index: k,
                kind: if joint_blend {
                    PieceKind::MovejBlend
                } else {
                    PieceKind::MovelBlend
                },
                q: states,
            });
        }
    }
    Ok(ControllerPath {
        start,
        moves,
        pieces,
        overlaps,
    })
}

/// The body deviation's blend bound: the blend radius `want_m` at waypoint `q` (reached from
/// `q_prev`, left towards `q_next` along `movej`s), lowered to 0.45 of the shorter
/// neighbouring move (so that blends never overlap, [`crate::motion::blend::blend_radius`])
/// and halved until the blend's middle lies within `bound_m` of the waypoint for every
/// measured point of the body (`deviation`: body deviation between two states, m); 0 if no
/// radius above a tenth of `want_m` does.
pub fn joint_blend_radius(
    kin: &ControllerKin<'_>,
    q_prev: &Joints,
    q: &Joints,
    q_next: &Joints,
    want_m: f64,
    bound_m: f64,
    deviation: &mut dyn FnMut(&Joints, &Joints) -> f64,
) -> f64 {
    let (a, b, c) = (kin.tcp_pose(q_prev), kin.tcp_pose(q), kin.tcp_pose(q_next));
    let centre = b.translation.vector;
    let len_in = (centre - a.translation.vector).norm();
    let len_out = (c.translation.vector - centre).norm();
    let mut r = super::blend::blend_radius(want_m, len_in, len_out);
    let seg_in = Seg {
        kind: MoveKind::Joint,
        q0: *q_prev,
        q1: *q,
        p0: a,
        p1: b,
    };
    let seg_out = Seg {
        kind: MoveKind::Joint,
        q0: *q,
        q1: *q_next,
        p0: b,
        p1: c,
    };
    while r > 0.1 * want_m {
        let s_in = joint_crossing(kin, &seg_in, &centre, r, true);
        let s_out = joint_crossing(kin, &seg_out, &centre, r, false);
        let (q_in, q_out) = (lerp(q_prev, q, s_in), lerp(q, q_next, s_out));
        let mid: Joints = std::array::from_fn(|j| 0.25 * q_in[j] + 0.5 * q[j] + 0.25 * q_out[j]);
        if deviation(&mid, q) <= bound_m {
            return r;
        }
        r *= 0.5;
    }
    0.0
}
