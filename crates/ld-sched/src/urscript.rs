//! URScript programs, one per arm, from the verified timeline; [`program_parts`] cuts each into
//! parts of at most [`MAX_MOVES_PER_PART`] moves (`left.001.script`, ...) with a manifest.
//!
//! Poses are in the UR controller's base frame (DH frame 0 of the URDF) with the pen tip as
//! the TCP (`set_tcp`). Pen-down parts of a stroke (descend, approach, draw, lift) become
//! `movel` through the path's waypoints at the phase's pen-tip speed (draw, approach or travel
//! speed, m/s) with a small blend: a stroke's drawing through a waypoint every 2 mm of the
//! path (no tolerance), each straight descent, approach and lift as one `movel` (its pieces
//! collinear within 0.01 mm); pen-up moves become `movej` through joint waypoints at the
//! highest joint speed the timed path uses (rad/s) and the cell's joint acceleration, the last
//! one of a move to above a rack slot or a stroke's start (and the first move of every part
//! after the first) as `movej(get_inverse_kin(pose, qnear=joints))`: the controller reads
//! `movel` poses with its own calibration, so the poses that matter are reached the same way,
//! on the IK branch nearest our nominal joints; the pen
//! is gripped and released with tool digital output 0, and the payload set to match
//! (`set_payload`, [`ProgramParams::payload_kg`], the rule of the executor's programs too).
//! The move before a sync point
//! (`ld_sync`) stops there (no blend): the controller runs the next statement as soon as the
//! robot enters a blend radius, so a blended move would report its window done early.
//!
//! The two programs keep the verified order with the handshake of [`crate::handshake`]: at
//! its sync points a program calls `ld_sync(done, need)`, which reports to the coordinator
//! (`python -m ldcore.sync` on a PC both controllers reach, [`SyncTarget`]) how many of its
//! windows are done and, if it needs more of the other arm's than it knows of, waits until
//! the coordinator says the other arm has done them. The scheduled waits need no `sleep`.
//!
//! Each program first says `hello <arm> <run id> <plan hash>` and stops with a popup unless
//! the coordinator answers `(0)`: both programs of one run carry the same [`RunId`] (random,
//! chosen when the scripts are written) and the same plan hash (FNV-1a 64 of both arms'
//! motion text, [`programs`]), so a stale or swapped script is refused. A thread of each
//! program (`ld_link`) then sends a heartbeat (`beat`) at least every 0.5 s and reads the
//! coordinator's answers; an answer `(-1)` is the coordinator's latched fault, and the program
//! stops with a popup at its next sync point. The program ends with `bye`.

use std::fmt::Write as _;
use std::hash::{BuildHasher as _, Hasher as _};

use ld_kin::{
    ArmPlacement, JOINTS, Joints, PerArm, Phase, Placement, Pose, Side, TimedPath, TimingLimits,
};
use nalgebra::Point3;

use crate::error::{Result, SchedError};
use crate::handshake::{SyncPoint, sync_points};
use crate::moves::GRIP_S;
use crate::program::{ProgramParams, payload_cog_m};

#[cfg(test)]
mod check;
use crate::timeline::{Activity, ArmTimeline, RackStep, Segment, Timeline};

/// Where the programs reach the handshake coordinator.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SyncTarget {
    /// Host name or IP address of the PC running `python -m ldcore.sync`.
    pub host: String,
    /// Its TCP port.
    pub port: u16,
}

impl Default for SyncTarget {
    fn default() -> Self {
        Self {
            host: "192.168.1.100".into(),
            port: 30100,
        }
    }
}

impl std::fmt::Display for SyncTarget {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}", self.host, self.port)
    }
}

impl std::str::FromStr for SyncTarget {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::parse(s).ok_or_else(|| format!("expected HOST or HOST:PORT, got {s:?}"))
    }
}

impl SyncTarget {
    /// Parses `HOST:PORT` (or `HOST`, port 30100).
    pub fn parse(s: &str) -> Option<Self> {
        let (host, port) = match s.rsplit_once(':') {
            Some((h, p)) => (h, p.parse().ok()?),
            None => (s, Self::default().port),
        };
        let ok = !host.is_empty()
            && host
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '.' || c == '-');
        ok.then(|| Self {
            host: host.to_owned(),
            port,
        })
    }
}

/// The id of one run's pair of scripts: 128 bits, written as 32 hex digits (`LD_RUN_ID`).
///
/// Not a secret (the coordinator's address allow-list keeps others out): it tells the scripts
/// of one run from those of another, even of the same plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct RunId(u128);

impl RunId {
    /// A fresh random id, from the standard library's per-process random hash keys (seeded
    /// by the operating system) mixed with the clock and the process id.
    pub fn random() -> Self {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos());
        let half = |k: u8| {
            let mut h = std::collections::hash_map::RandomState::new().build_hasher();
            h.write_u8(k);
            h.write_u128(nanos);
            h.write_u32(std::process::id());
            u128::from(h.finish())
        };
        Self((half(0) << 64) | half(1))
    }

    /// The id with these 128 bits.
    pub const fn from_u128(bits: u128) -> Self {
        Self(bits)
    }
}

impl std::fmt::Display for RunId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:032x}", self.0)
    }
}

impl std::str::FromStr for RunId {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let ok = s.len() == 32 && s.bytes().all(|b| b.is_ascii_hexdigit());
        ok.then(|| u128::from_str_radix(s, 16).ok())
            .flatten()
            .map(Self)
            .ok_or_else(|| format!("expected 32 hex digits, got {s:?}"))
    }
}

fn pose_str(p: &Pose) -> String {
    let t = p.translation.vector;
    let r = p.rotation.scaled_axis();
    format!(
        "p[{:.6}, {:.6}, {:.6}, {:.6}, {:.6}, {:.6}]",
        t.x, t.y, t.z, r.x, r.y, r.z
    )
}

fn joints_str(q: &Joints) -> String {
    format!(
        "[{:.6}, {:.6}, {:.6}, {:.6}, {:.6}, {:.6}]",
        q[0], q[1], q[2], q[3], q[4], q[5]
    )
}

/// Gentle linear acceleration for a pen (m/s²).
const LIN_ACCEL_M_S2: f64 = 0.5;

/// `set_payload(mass, cog)` for the tool with or without a pen ([`ProgramParams::payload_kg`],
/// [`payload_cog_m`]: the same rule as the executor's programs).
fn payload_line(tcp: &Pose, holding_pen: bool) -> String {
    let m = ProgramParams::default().payload_kg(holding_pen);
    let c = payload_cog_m(tcp);
    let what = if holding_pen {
        "tool and pen"
    } else {
        "tool, no pen"
    };
    format!(
        "  set_payload({m:.3}, [{:.4}, {:.4}, {:.4}])  # {what}",
        c[0], c[1], c[2]
    )
}

/// One arm's program being written: the text so far, and the sync points not yet called.
struct Program<'a> {
    s: String,
    arm: &'a ArmTimeline,
    pa: &'a ArmPlacement,
    points: &'a [SyncPoint],
    next_point: usize,
    dh0_from_root: Pose,
    limits: TimingLimits,
    /// Joint acceleration of every `movej` (rad/s²): the lowest joint limit.
    accel: f64,
    /// Straight runs of descent, approach and lift pieces become one `movel` (always, but
    /// for the tests' before/after figures).
    straight: bool,
    /// Where the arm is after the statements so far (the last move's target).
    q: Joints,
    /// The gripper holds a pen.
    gripper: bool,
    /// Motion statements so far.
    moves: usize,
    /// The arm's count of finished windows reported so far (the last `ld_sync`'s).
    done: usize,
    /// The places the program may be cut into parts.
    cuts: Vec<Cut>,
}

/// A place in a program's body where the arm is at rest and a part may end.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Cut {
    /// Byte offset in the body.
    at: usize,
    /// Motion statements before it.
    moves: usize,
    /// Where the arm is.
    q: Joints,
    /// The pen tip's pose there (the controller stopped at it after a `movel` or a
    /// `movej` through `get_inverse_kin`, or near it after a nominal `movej`).
    pose: Pose,
    /// The gripper holds a pen there.
    gripper: bool,
    /// The arm's count of finished windows there.
    done: usize,
    /// A segment boundary (pen up, between strokes or rack steps), not a sync point inside a
    /// segment's motion.
    between_segments: bool,
}

impl<'a> Program<'a> {
    fn new(
        placement: &'a Placement,
        arm: &'a ArmTimeline,
        side: Side,
        points: &'a [SyncPoint],
    ) -> Self {
        let pa = placement.arm(side);
        let limits = placement.timing_limits(side);
        let accel = limits
            .accel_rad_s2
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        Self {
            s: String::new(),
            arm,
            pa,
            points,
            next_point: 0,
            dh0_from_root: pa.model.geometry().root_from_dh0.inverse(),
            limits,
            accel,
            straight: true,
            q: arm.q0,
            gripper: false,
            moves: 0,
            done: 0,
            cuts: Vec::new(),
        }
    }

    /// A motion statement to `q` was written.
    fn moved(&mut self, q: Joints) {
        self.q = q;
        self.moves += 1;
    }

    /// A motion statement to `q` with blend radius `r_m` was written; a move that stops at its
    /// target (`r_m` = 0) is a place the program may be cut.
    fn moved_blending(&mut self, q: Joints, r_m: f64) {
        self.moved(q);
        if r_m == 0.0 {
            self.cut_here(false);
        }
    }

    /// Records that the program may be cut here.
    fn cut_here(&mut self, between_segments: bool) {
        self.cuts.push(Cut {
            at: self.s.len(),
            moves: self.moves,
            q: self.q,
            pose: self.tip_pose(&self.q),
            gripper: self.gripper,
            done: self.done,
            between_segments,
        });
    }

    fn line(&mut self, text: std::fmt::Arguments<'_>) {
        let _ = self.s.write_fmt(text);
        self.s.push('\n');
    }

    /// The TCP, the gripper open and the move to the start (the first lines of the body).
    fn start(&mut self) {
        let tcp = self.pa.model.geometry().dh6_from_tool0 * self.pa.tool0_from_tip;
        self.line(format_args!("  set_tcp({})", pose_str(&tcp)));
        self.line(format_args!(
            "  set_tool_digital_out(0, False)  # gripper open: no pen"
        ));
        self.line(format_args!("{}", payload_line(&tcp, false)));
        let (q0, accel, v) = (self.arm.q0, self.accel, self.limits.velocity_rad_s[0] * 0.5);
        self.line(format_args!(
            "  movej({}, a={accel:.3}, v={v:.3})  # start: parked above the rack",
            joints_str(&q0)
        ));
        self.moved(q0);
    }

    fn sync_call(&mut self, p: &SyncPoint) {
        self.line(format_args!("  ld_sync({}, {})", p.window, p.need));
        self.done = self.done.max(p.window);
    }

    /// Calls the sync points not yet called while `when` holds for the next one.
    fn sync_while(&mut self, when: impl Fn(&SyncPoint) -> bool) {
        while let Some(p) = self
            .points
            .get(self.next_point)
            .copied()
            .filter(|p| when(p))
        {
            self.sync_call(&p);
            self.next_point += 1;
        }
    }

    /// Segment `si`: its comment, the sync point of its first window, the wait or the motion
    /// (with its inner sync points), and the gripper after a place or a pick.
    fn segment(&mut self, si: usize, seg: &Segment) {
        if si > 0 {
            // the previous segment's last move stopped (r=0): pen up, at rest
            self.cut_here(true);
        }
        self.line(format_args!(
            "  # t = {:.3} s: {:?}",
            seg.t0_s, seg.activity
        ));
        self.sync_while(|p| p.segment == si && p.zone == 0);
        let Some(tp) = &seg.path else {
            if matches!(seg.activity, Activity::Rack { .. }) {
                self.line(format_args!(
                    "  # (standing in the slot {:.3} s while the gripper works: the sleep above)",
                    seg.duration_s
                ));
            } else {
                self.line(format_args!(
                    "  # (planned wait {:.3} s for the other arm: the handshake holds this arm)",
                    seg.duration_s
                ));
            }
            // a wait has one window; nothing more to sync inside it
            self.sync_while(|p| p.segment == si);
            return;
        };
        self.motion(si, seg, tp);
        self.gripper(&seg.activity);
    }

    /// The motion of segment `si`: `movel` through the pen-down waypoints, `movej` through
    /// the pen-up ones, the sync points inside it at the samples where their windows start.
    ///
    /// A straight run of descent, approach or lift pieces at one speed is one `movel`
    /// ([`merge_straight`]), and the move before a sync point stops there (`r=0`,
    /// [`stop_at_syncs`]): the controller runs the statement after a blended move as soon as
    /// the robot enters the blend radius, which would report the window done early.
    fn motion(&mut self, si: usize, seg: &Segment, tp: &TimedPath) {
        let inner: Vec<(f64, SyncPoint)> = self.points[self.next_point..]
            .iter()
            .take_while(|p| p.segment == si)
            .filter_map(|p| seg.zones.get(p.zone).map(|z| (z.t0_s, *p)))
            .collect();
        self.next_point += inner.len();
        let mut inner = inner.into_iter().peekable();
        let samples = &tp.path.samples;
        let n = samples.len();
        let vmax = highest_joint_speed(tp).max(0.01);
        let mut last_q = samples.first().map(|x| x.q).unwrap_or(self.arm.q0);
        let mut last_tip: Option<Point3<f64>> = None;
        let mut stmts = Vec::new();
        for (k, smp) in samples.iter().enumerate().skip(1) {
            let end = k + 1 == n;
            let cartesian = !matches!(smp.phase, Phase::Travel);
            let tip = Point3::from(smp.tip_world_m);
            let moved_mm = last_tip.map_or(f64::INFINITY, |l| (tip - l).norm() * 1e3);
            let dq = (0..JOINTS)
                .map(|j| (smp.q[j] - last_q[j]).abs())
                .fold(0.0, f64::max);
            let phase_change = samples.get(k + 1).is_some_and(|nx| nx.phase != smp.phase);
            let t_k = tp.times_s.get(k).copied().unwrap_or(f64::INFINITY);
            let sync_here = inner.peek().is_some_and(|(t, _)| *t <= t_k + 1e-12);
            let due = end
                || phase_change
                || sync_here
                || if cartesian {
                    moved_mm >= 2.0
                } else {
                    dq >= 0.05 || moved_mm >= 20.0
                };
            if !due {
                continue;
            }
            if cartesian {
                let r = if end || phase_change { 0.0 } else { 0.0005 };
                stmts.push(Stmt::Linear {
                    pose: self.tip_pose(&smp.q),
                    q: smp.q,
                    phase: smp.phase,
                    v: self.limits.tip_speed_m_s(smp.phase),
                    r,
                });
            } else {
                let r = if end { 0.0 } else { 0.002 };
                stmts.push(Stmt::Joint {
                    q: smp.q,
                    pose: self.tip_pose(&smp.q),
                    v: vmax,
                    r,
                });
            }
            last_q = smp.q;
            last_tip = Some(tip);
            while let Some((_, p)) = inner.next_if(|(t, _)| *t <= t_k + 1e-12) {
                stmts.push(Stmt::Sync(p));
            }
        }
        // any left (a window starting at the motion's very end)
        stmts.extend(inner.map(|(_, p)| Stmt::Sync(p)));
        let from = self.tip_pose(&samples.first().map_or(self.arm.q0, |x| x.q));
        if self.straight {
            stmts = merge_straight(from, stmts);
        }
        stop_at_syncs(&mut stmts);
        // where a pen-up move ends above a rack slot or a stroke's start, the target is the
        // pose, through the controller's own (calibrated) inverse kinematics
        let calibrated = matches!(
            seg.activity,
            Activity::Travel { .. }
                | Activity::Rack {
                    step: RackStep::ToSlot,
                    ..
                }
        )
        .then(|| stmts.iter().rposition(|s| matches!(s, Stmt::Joint { .. })))
        .flatten();
        for (k, st) in stmts.iter().enumerate() {
            match st {
                Stmt::Linear { pose, q, v, r, .. } => {
                    self.line(format_args!(
                        "  movel({}, a={LIN_ACCEL_M_S2:.3}, v={v:.4}, r={r:.4})",
                        pose_str(pose)
                    ));
                    self.moved_blending(*q, *r);
                }
                Stmt::Joint { q, pose, v, r } => {
                    let accel = self.accel;
                    if calibrated == Some(k) {
                        self.line(format_args!(
                            "  movej(get_inverse_kin({}, qnear={}), a={accel:.3}, v={v:.4}, r={r:.4})",
                            pose_str(pose),
                            joints_str(q)
                        ));
                    } else {
                        self.line(format_args!(
                            "  movej({}, a={accel:.3}, v={v:.4}, r={r:.4})",
                            joints_str(q)
                        ));
                    }
                    self.moved_blending(*q, *r);
                }
                Stmt::Sync(p) => {
                    self.sync_call(p);
                    // the move before it stopped there (as every move with r=0): a place
                    // to cut if a segment alone is too long for a part
                    self.cut_here(false);
                }
            }
        }
    }

    /// The pen tip's pose at `q` in the controller's base frame (a `movel` target).
    fn tip_pose(&self, q: &Joints) -> Pose {
        self.dh0_from_root * self.pa.model.tool0_pose_chain(q) * self.pa.tool0_from_tip
    }

    /// The TCP in the tool flange frame.
    fn tcp(&self) -> Pose {
        self.pa.model.geometry().dh6_from_tool0 * self.pa.tool0_from_tip
    }

    /// The gripper after a pen is put back or picked.
    fn gripper(&mut self, activity: &Activity) {
        match *activity {
            Activity::Rack {
                step: RackStep::Place,
                color,
            } => {
                self.line(format_args!(
                    "  set_tool_digital_out(0, False)  # gripper open: pen {color} back in its slot"
                ));
                self.line(format_args!("{}", payload_line(&self.tcp(), false)));
                self.line(format_args!("  sleep({GRIP_S})  # the gripper opens"));
                self.gripper = false;
            }
            Activity::Rack {
                step: RackStep::Pick,
                color,
            } => {
                self.line(format_args!(
                    "  set_tool_digital_out(0, True)  # gripper closed: pen {color} held"
                ));
                self.line(format_args!("{}", payload_line(&self.tcp(), true)));
                self.line(format_args!("  sleep({GRIP_S})  # the gripper closes"));
                self.gripper = true;
            }
            _ => {}
        }
    }

    /// The body's last sync points (the report that this arm is done, if the other arm waits
    /// for it).
    fn body(mut self) -> Body {
        self.sync_while(|_| true);
        let tcp = self.pa.model.geometry().dh6_from_tool0 * self.pa.tool0_from_tip;
        Body {
            text: self.s,
            cuts: self.cuts,
            moves: self.moves,
            done: self.done,
            tcp,
            accel: self.accel,
            v_start: self.limits.velocity_rad_s[0] * 0.5,
        }
    }
}

/// One arm's program body, with the places it may be cut into parts.
struct Body {
    text: String,
    cuts: Vec<Cut>,
    /// Motion statements in it.
    moves: usize,
    /// The arm's count of finished windows at its end.
    done: usize,
    /// The TCP (`set_tcp`).
    tcp: Pose,
    /// Joint acceleration (rad/s²) and speed (rad/s) of the start's `movej`.
    accel: f64,
    v_start: f64,
}

/// One statement of a motion, before it is written.
#[derive(Debug, Clone, PartialEq)]
enum Stmt {
    /// `movel` to the pen tip's `pose` (the arm then at `q`) at tip speed `v` (m/s), blend
    /// radius `r` (m).
    Linear {
        pose: Pose,
        q: Joints,
        phase: Phase,
        v: f64,
        r: f64,
    },
    /// `movej` to `q` (the pen tip then at `pose`) at joint speed `v` (rad/s), blend
    /// radius `r` (m).
    Joint {
        q: Joints,
        pose: Pose,
        v: f64,
        r: f64,
    },
    /// `ld_sync(window, need)`.
    Sync(SyncPoint),
}

impl Stmt {
    fn blend_mut(&mut self) -> Option<&mut f64> {
        match self {
            Self::Linear { r, .. } | Self::Joint { r, .. } => Some(r),
            Self::Sync(_) => None,
        }
    }

    /// Where the pen tip is after the statement (`None` for a sync point).
    fn target(&self) -> Option<Pose> {
        match self {
            Self::Linear { pose, .. } | Self::Joint { pose, .. } => Some(*pose),
            Self::Sync(_) => None,
        }
    }
}

/// How far (m) a dropped piece's end may lie off the straight move that replaces it.
const STRAIGHT_TOL_M: f64 = 1e-5;
/// How far (rad) a dropped piece's orientation may be from the replacing move's (which the
/// controller interpolates from its start to its end).
const STRAIGHT_TOL_RAD: f64 = 1e-4;

/// `true` if every pose of `mid` lies on the straight move `from` → `to` within
/// [`STRAIGHT_TOL_M`] and [`STRAIGHT_TOL_RAD`], in order along it.
fn on_straight_move(from: &Pose, mid: &[Pose], to: &Pose) -> bool {
    let (a, b) = (from.translation.vector, to.translation.vector);
    let len = (b - a).norm();
    if len < STRAIGHT_TOL_M {
        return false;
    }
    let dir = (b - a) / len;
    let mut last_s = 0.0;
    mid.iter().all(|p| {
        let d = p.translation.vector - a;
        let s = d.dot(&dir);
        let off = (d - dir * s).norm();
        let t = s / len;
        let rot_ok = from
            .rotation
            .try_slerp(&to.rotation, t.clamp(0.0, 1.0), 1e-9)
            .or_else(|| {
                // no rotation at all: every orientation must be the start's
                (ld_kin::pose::rotation_angle_between(&from.rotation, &to.rotation) < 1e-12)
                    .then_some(from.rotation)
            })
            .is_some_and(|q| {
                ld_kin::pose::rotation_angle_between(&q, &p.rotation) <= STRAIGHT_TOL_RAD
            });
        let ok = off <= STRAIGHT_TOL_M
            && s >= last_s - STRAIGHT_TOL_M
            && s <= len + STRAIGHT_TOL_M
            && rot_ok;
        last_s = s;
        ok
    })
}

/// Straight runs of descent, approach or lift `movel`s at one speed as one `movel` each
/// (the run's speed and the blend of its last piece); `from` is the pose the motion starts
/// at. Drawing pieces, `movej`s and sync points are kept as they are and end a run.
fn merge_straight(from: Pose, stmts: Vec<Stmt>) -> Vec<Stmt> {
    let mergeable = |ph: Phase| matches!(ph, Phase::Descend | Phase::Approach | Phase::Lift);
    let mut out: Vec<Stmt> = Vec::with_capacity(stmts.len());
    // where the robot is after the moves of `out`, where the last of them started, and the
    // ends of the pieces folded into it
    let (mut at, mut run_from) = (from, from);
    let mut folded: Vec<Pose> = Vec::new();
    for st in stmts {
        if let (
            Stmt::Linear {
                pose,
                q,
                phase,
                v,
                r,
            },
            Some(Stmt::Linear {
                pose: last_pose,
                q: last_q,
                phase: last_phase,
                v: last_v,
                r: last_r,
            }),
        ) = (&st, out.last_mut())
            && phase == last_phase
            && mergeable(*phase)
            && v == last_v
        {
            folded.push(*last_pose);
            if on_straight_move(&run_from, &folded, pose) {
                *last_pose = *pose;
                *last_q = *q;
                *last_r = *r;
                at = *pose;
                continue;
            }
            folded.pop();
        }
        folded.clear();
        run_from = at;
        if let Some(p) = st.target() {
            at = p;
        }
        out.push(st);
    }
    out
}

/// Every move right before a sync point stops at its target (`r=0`): the controller runs
/// the statement after a blended move when the robot enters the blend radius.
fn stop_at_syncs(stmts: &mut [Stmt]) {
    for k in 1..stmts.len() {
        if matches!(stmts[k], Stmt::Sync(_))
            && let Some(r) = stmts[k - 1].blend_mut()
        {
            *r = 0.0;
        }
    }
}

/// The highest joint speed of a timed motion (rad/s).
fn highest_joint_speed(tp: &TimedPath) -> f64 {
    let samples = &tp.path.samples;
    let mut vmax: f64 = 0.0;
    for k in 1..samples.len() {
        let dt = tp.times_s[k] - tp.times_s[k - 1];
        if dt > 0.0 {
            for j in 0..JOINTS {
                vmax = vmax.max((samples[k].q[j] - samples[k - 1].q[j]).abs() / dt);
            }
        }
    }
    vmax
}

/// The plan hash both programs carry (`LD_PLAN_HASH`): FNV-1a 64 of both arms' bodies (every
/// motion, gripper and sync line), 16 hex digits.
fn plan_hash(bodies: &PerArm<Body>) -> String {
    let mut h = fnv::FnvHasher::default();
    for side in Side::BOTH {
        h.write(side.name().as_bytes());
        h.write(b"\n");
        h.write(bodies[side].text.as_bytes());
    }
    format!("{:016x}", h.finish())
}

/// One line of a program.
macro_rules! line {
    ($s:expr, $($arg:tt)*) => {{
        let _ = writeln!($s, $($arg)*);
    }};
}

/// The program around `body`: comments, the handshake (variables, `ld_sync`, the `ld_link`
/// thread, the coordinator's socket and the hello), the body, `bye` and the end.
fn wrap(
    arm: &ArmTimeline,
    side: Side,
    body: &str,
    sync: &SyncTarget,
    run_id: RunId,
    plan_hash: &str,
    part: Option<PartOf>,
) -> String {
    let name = match part {
        Some(p) => format!("{}_drawing_{:03}", side.name(), p.n),
        None => format!("{}_drawing", side.name()),
    };
    let (segments, end) = (arm.segments.len(), arm.end_s());
    let mut s = String::with_capacity(body.len() + 4096);
    // `def` in column 1 first and `end` last, nothing outside: sent to port 30001/30002 the
    // controller runs the one program it holds; the notes go inside it.
    line!(s, "def {name}():");
    line!(
        s,
        "  # layered-depth: the {side} arm's program ({segments} segments, ends at t = {end:.3} s)."
    );
    line!(s, "  # Poses: UR base frame, pen tip as TCP.");
    line!(
        s,
        "  # Handshake: on the PC at LD_SYNC_HOST (both controllers must reach it) start"
    );
    line!(
        s,
        "  #   python3 sync.py --run <this run folder> --left <left IP> --right <right IP>"
    );
    line!(
        s,
        "  # then both programs; ld_sync(done, need) reports this arm's finished windows and waits"
    );
    line!(
        s,
        "  # until the other arm has finished `need` of its own. Any fault stops both programs."
    );
    line!(s, "  LD_ARM = \"{}\"", side.name());
    line!(s, "  LD_SYNC_HOST = \"{}\"", sync.host);
    line!(s, "  LD_SYNC_PORT = {}", sync.port);
    line!(s, "  LD_RUN_ID = \"{run_id}\"");
    line!(s, "  LD_PLAN_HASH = \"{plan_hash}\"");
    if let Some(p) = part {
        line!(
            s,
            "  # Part {} of {} of this arm's program: the coordinator accepts the parts in turn.",
            p.n,
            p.of
        );
        line!(s, "  LD_PART = {}", p.n);
        line!(s, "  LD_PARTS = {}", p.of);
    }
    line!(s, "  global ld_other = 0");
    line!(s, "  global ld_fault = False");
    line!(s, "  def ld_halt(why):");
    line!(
        s,
        "    popup(str_cat(\"layered-depth: \", why), title=\"layered-depth\", error=True)"
    );
    line!(s, "    halt");
    line!(s, "  end");
    line!(s, "  def ld_sync(done, need):");
    line!(
        s,
        "    socket_send_line(str_cat(LD_ARM, str_cat(\" \", str_cat(to_str(done), str_cat(\" \", to_str(need))))), \"ld\")"
    );
    line!(s, "    while ld_fault or ld_other < need:");
    line!(s, "      if ld_fault:");
    line!(
        s,
        "        ld_halt(\"the handshake coordinator holds both arms (a fault): see its log\")"
    );
    line!(s, "      end");
    line!(s, "      sync()");
    line!(s, "    end");
    line!(s, "  end");
    // the globals are assigned without a declaration in the thread, as Universal Robots' own
    // external_control.urscript does
    line!(s, "  thread ld_link():");
    line!(s, "    while True:");
    line!(s, "      socket_send_line(\"beat\", \"ld\")");
    line!(s, "      local r = socket_read_ascii_float(1, \"ld\", 0.5)");
    line!(s, "      if r[0] == 1:");
    line!(s, "        if r[1] < 0:");
    line!(s, "          ld_fault = True");
    line!(s, "        elif r[1] > ld_other:");
    line!(s, "          ld_other = r[1]");
    line!(s, "        end");
    line!(s, "      end");
    line!(
        s,
        "      sync()  # a read that fails at once (a closed socket) must not spin the thread"
    );
    line!(s, "    end");
    line!(s, "  end");
    line!(
        s,
        "  if not socket_open(LD_SYNC_HOST, LD_SYNC_PORT, \"ld\"):"
    );
    line!(
        s,
        "    ld_halt(str_cat(\"no handshake coordinator at \", LD_SYNC_HOST))"
    );
    line!(s, "  end");
    line!(
        s,
        "  socket_send_line(str_cat(\"hello \", str_cat(LD_ARM, str_cat(\" \", str_cat(LD_RUN_ID, str_cat(\" \", {}))))), \"ld\")",
        if part.is_some() {
            "str_cat(LD_PLAN_HASH, str_cat(\" \", to_str(LD_PART)))"
        } else {
            "LD_PLAN_HASH"
        }
    );
    line!(s, "  ld_hello = socket_read_ascii_float(1, \"ld\", 10.0)");
    line!(s, "  if ld_hello[0] != 1 or ld_hello[1] != 0:");
    line!(
        s,
        "    ld_halt(\"the handshake coordinator refused this program (another run or plan, or a fault): see its log\")"
    );
    line!(s, "  end");
    line!(s, "  ld_link_thread = run ld_link()");
    s.push_str(body);
    line!(s, "  kill ld_link_thread");
    match part {
        Some(p) if p.n < p.of => line!(
            s,
            "  socket_send_line(\"part {} {} {}\", \"ld\")  # part {} next",
            side.name(),
            p.n,
            p.done,
            p.n + 1
        ),
        _ => line!(s, "  socket_send_line(\"bye\", \"ld\")"),
    }
    line!(s, "  socket_close(\"ld\")");
    line!(s, "end");
    s
}

/// Both arms' program bodies (their motion and sync calls, with the places they may be cut),
/// straight runs merged or not (`straight`).
fn program_bodies(placement: &Placement, timeline: &Timeline, straight: bool) -> PerArm<Body> {
    let points = sync_points(timeline);
    PerArm::from_fn(|side| {
        let arm = timeline.arm(side);
        let mut prog = Program::new(placement, arm, side, &points[side]);
        prog.straight = straight;
        prog.start();
        for (si, seg) in arm.segments.iter().enumerate() {
            prog.segment(si, seg);
        }
        prog.body()
    })
}

/// Both arms' URScript programs of `timeline`, reaching the coordinator at `sync`, carrying
/// `run_id` and the plan hash of both.
pub fn programs(
    placement: &Placement,
    timeline: &Timeline,
    sync: &SyncTarget,
    run_id: RunId,
) -> PerArm<String> {
    programs_with(placement, timeline, sync, run_id, true)
}

/// [`programs`], with straight runs merged (`straight`) or not.
fn programs_with(
    placement: &Placement,
    timeline: &Timeline,
    sync: &SyncTarget,
    run_id: RunId,
    straight: bool,
) -> PerArm<String> {
    let bodies = program_bodies(placement, timeline, straight);
    let hash = plan_hash(&bodies);
    PerArm::from_fn(|side| {
        wrap(
            timeline.arm(side),
            side,
            &bodies[side].text,
            sync,
            run_id,
            &hash,
            None,
        )
    })
}

/// The URScript program of `side`'s arm in `timeline` (one of [`programs`]).
pub fn program(
    placement: &Placement,
    timeline: &Timeline,
    side: Side,
    sync: &SyncTarget,
    run_id: RunId,
) -> String {
    let mut both = programs(placement, timeline, sync, run_id);
    std::mem::take(&mut both[side])
}

/// The most motion statements (`movel`, `movej`, `movep`) one program part may hold: UR users
/// report programs failing to load or stream well above a few thousand targets.
pub const MAX_MOVES_PER_PART: usize = 2000;

/// The fewest motion statements a part may be asked to hold: a part also carries its
/// preamble and the `movej` it resumes with, so smaller parts would be mostly overhead.
pub const MIN_MOVES_PER_PART: usize = 20;

/// A requested part size, checked: [`MIN_MOVES_PER_PART`] to [`MAX_MOVES_PER_PART`].
pub fn check_max_moves(max_moves: usize) -> Result<usize> {
    if (MIN_MOVES_PER_PART..=MAX_MOVES_PER_PART).contains(&max_moves) {
        Ok(max_moves)
    } else {
        Err(SchedError::Param {
            name: "max_moves_per_part",
            reason: format!(
                "expected a whole number from {MIN_MOVES_PER_PART} to {MAX_MOVES_PER_PART}, got {max_moves}"
            ),
        })
    }
}

/// Which part of an arm's program one file is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct PartOf {
    /// 1-based.
    n: usize,
    /// How many parts the arm's program has.
    of: usize,
    /// The arm's count of finished windows when the part ends (its `part` line).
    done: usize,
}

/// One part of an arm's program, a complete URScript program of its own.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Part {
    /// 1-based part number.
    pub number: usize,
    /// Its file name, `left.001.script`.
    pub file: String,
    /// The program's text.
    pub text: String,
    /// Its motion statements.
    pub moves: usize,
    /// The first and last sync point (`ld_sync(window, ..)`) it reaches, if any.
    pub syncs: Option<(usize, usize)>,
    /// The arm's count of finished windows when it ends.
    pub done_at_end: usize,
    /// FNV-1a 64 of the text's bytes, 16 hex digits.
    pub fnv1a64: String,
}

/// One arm's program parts.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmParts {
    /// In the order they run.
    pub parts: Vec<Part>,
    /// The TCP every part sets (`set_tcp`), in the tool flange frame.
    pub tcp: Pose,
    /// The arm's windows (the last sync point's count, 0 without any).
    pub windows: usize,
}

/// Both arms' programs in parts of at most [`MAX_MOVES_PER_PART`] moves, and what the
/// manifest (`scripts.json`) says of them.
#[derive(Debug, Clone, PartialEq)]
pub struct ScriptParts {
    pub run_id: RunId,
    /// `LD_PLAN_HASH`, the same as [`programs`]' (of the whole programs).
    pub plan_hash: String,
    pub sync: SyncTarget,
    /// The most moves a part may hold ([`MAX_MOVES_PER_PART`] unless lowered).
    pub max_moves: usize,
    pub arms: PerArm<ArmParts>,
}

/// FNV-1a 64 of `bytes`, 16 hex digits (the manifest's file hash).
pub fn fnv1a64(bytes: &[u8]) -> String {
    let mut h = fnv::FnvHasher::default();
    h.write(bytes);
    format!("{:016x}", h.finish())
}

impl ScriptParts {
    /// The manifest, `scripts.json`: run id, plan hash, the coordinator's address, and per
    /// arm the TCP, the payload (mass without and with a pen, centre of gravity in the flange
    /// frame, as the scripts set it) and the ordered parts with their file name, moves,
    /// sync range, byte size and FNV-1a 64.
    pub fn manifest(&self) -> serde_json::Value {
        let arm = |a: &ArmParts| {
            let parts: Vec<serde_json::Value> = a
                .parts
                .iter()
                .map(|p| {
                    serde_json::json!({
                        "part": p.number,
                        "file": p.file,
                        "moves": p.moves,
                        "first_sync": p.syncs.map(|s| s.0),
                        "last_sync": p.syncs.map(|s| s.1),
                        "done_at_end": p.done_at_end,
                        "bytes": p.text.len(),
                        "fnv1a64": p.fnv1a64,
                    })
                })
                .collect();
            let t = a.tcp.translation.vector;
            let r = a.tcp.rotation.scaled_axis();
            let params = ProgramParams::default();
            serde_json::json!({
                "tcp": [t.x, t.y, t.z, r.x, r.y, r.z],
                "payload": {
                    "without_pen_kg": params.payload_kg(false),
                    "with_pen_kg": params.payload_kg(true),
                    "cog_m": payload_cog_m(&a.tcp),
                },
                "windows": a.windows,
                "parts": parts,
            })
        };
        serde_json::json!({
            "format": "layered-depth scripts 1",
            "run_id": self.run_id.to_string(),
            "plan_hash": self.plan_hash,
            "sync": self.sync.to_string(),
            "max_moves_per_part": self.max_moves,
            "hash": "fnv1a64",
            "left": arm(&self.arms.left),
            "right": arm(&self.arms.right),
        })
    }
}

/// Both arms' programs of `timeline` (as [`programs`]) in parts of at most
/// [`MAX_MOVES_PER_PART`] moves each, `left.001.script`, `left.002.script`, ...
///
/// An arm whose program fits in one part gets exactly its [`programs`] text. Otherwise every
/// part is a complete program carrying the run id, the plan hash and its part number; it
/// sets the TCP and the gripper itself, starts (after the first) with a `movej` to where the
/// part before ended, and ends with `part <arm> <n> <done>` instead of `bye` (the last sends
/// `bye`). Parts end where the arm is at rest: between segments (pen up) where they can, at
/// a sync point inside a segment (its move stopped) only if one segment alone has too many
/// moves. Each arm has as many parts as it needs.
pub fn program_parts(
    placement: &Placement,
    timeline: &Timeline,
    sync: &SyncTarget,
    run_id: RunId,
) -> ScriptParts {
    program_parts_with(placement, timeline, sync, run_id, MAX_MOVES_PER_PART)
}

/// [`program_parts`] with parts of at most `max_moves` moves ([`check_max_moves`]).
///
/// Fails if `max_moves` is out of range, or if an arm moves more than `max_moves` times
/// without stopping anywhere a part could end ([`SchedError::PartTooLong`]).
pub fn program_parts_max(
    placement: &Placement,
    timeline: &Timeline,
    sync: &SyncTarget,
    run_id: RunId,
    max_moves: usize,
) -> Result<ScriptParts> {
    let max_moves = check_max_moves(max_moves)?;
    let parts = program_parts_with(placement, timeline, sync, run_id, max_moves);
    let too_long = Side::BOTH
        .into_iter()
        .flat_map(|side| parts.arms[side].parts.iter().map(move |p| (side, p)))
        .find(|(_, p)| p.moves > max_moves);
    match too_long {
        Some((side, p)) => Err(SchedError::PartTooLong {
            arm: side.name().to_string(),
            file: p.file.clone(),
            moves: p.moves,
            max_moves,
        }),
        None => Ok(parts),
    }
}

fn program_parts_with(
    placement: &Placement,
    timeline: &Timeline,
    sync: &SyncTarget,
    run_id: RunId,
    max_moves: usize,
) -> ScriptParts {
    let bodies = program_bodies(placement, timeline, true);
    let hash = plan_hash(&bodies);
    let arms = PerArm::from_fn(|side| {
        let body = &bodies[side];
        let arm = timeline.arm(side);
        let cuts = choose_cuts(body, max_moves);
        let of = cuts.len() + 1;
        let mut parts = Vec::with_capacity(of);
        let mut from: Option<&Cut> = None;
        for n in 1..=of {
            let to = cuts.get(n - 1);
            let start = from.map_or(0, |c| c.at);
            let end = to.map_or(body.text.len(), |c| c.at);
            let slice = body.text.get(start..end).unwrap_or_default();
            let mut text_body = String::new();
            let mut moves = to.map_or(body.moves, |c| c.moves) - from.map_or(0, |c| c.moves);
            if let Some(c) = from {
                resume(&mut text_body, body, c, n);
                moves += 1;
            }
            text_body.push_str(slice);
            let done = to.map_or(body.done, |c| c.done);
            let part = (of > 1).then_some(PartOf { n, of, done });
            let text = wrap(arm, side, &text_body, sync, run_id, &hash, part);
            let syncs = sync_range(slice);
            let file = format!("{}.{n:03}.script", side.name());
            parts.push(Part {
                number: n,
                fnv1a64: fnv1a64(text.as_bytes()),
                file,
                text,
                moves,
                syncs,
                done_at_end: done,
            });
            from = to;
        }
        ArmParts {
            parts,
            tcp: body.tcp,
            windows: body.done,
        }
    });
    ScriptParts {
        run_id,
        plan_hash: hash,
        sync: sync.clone(),
        max_moves,
        arms,
    }
}

/// Where to cut `body` so that every part holds at most `max_moves` motions (counting the
/// `movej` each part after the first starts with): greedily the furthest cut that still
/// fits, a segment boundary if one fits, else a sync point inside a segment. A part with
/// no cut that fits (a single stretch of more than `max_moves` moves without a stop) is
/// left too long; the tests check that none is.
fn choose_cuts(body: &Body, max_moves: usize) -> Vec<Cut> {
    let mut out: Vec<Cut> = Vec::new();
    let (mut at, mut moves_at) = (0, 0);
    loop {
        let resume = usize::from(!out.is_empty());
        if body.moves - moves_at + resume <= max_moves {
            return out;
        }
        let fits = |c: &&Cut| c.at > at && c.moves - moves_at + resume <= max_moves;
        let best = body
            .cuts
            .iter()
            .rfind(|c| c.between_segments && fits(c))
            .or_else(|| body.cuts.iter().rfind(fits))
            .or_else(|| body.cuts.iter().find(|c| c.at > at));
        match best {
            Some(c) => {
                at = c.at;
                moves_at = c.moves;
                out.push(*c);
            }
            None => return out,
        }
    }
}

/// The first lines of part `n` (> 1): the TCP and the gripper as the part before left them,
/// and a `movej` to where it ended (no motion unless the arm was moved in between).
fn resume(s: &mut String, body: &Body, c: &Cut, n: usize) {
    line!(
        s,
        "  # continues where part {} ended (the arm at rest there)",
        n - 1
    );
    line!(s, "  set_tcp({})", pose_str(&body.tcp));
    if c.gripper {
        line!(
            s,
            "  set_tool_digital_out(0, True)  # gripper closed: the pen part {} held",
            n - 1
        );
    } else {
        line!(
            s,
            "  set_tool_digital_out(0, False)  # gripper open: no pen"
        );
    }
    line!(s, "{}", payload_line(&body.tcp, c.gripper));
    line!(
        s,
        "  movej(get_inverse_kin({}, qnear={}), a={:.3}, v={:.3})  # where part {} ended",
        pose_str(&c.pose),
        joints_str(&c.q),
        body.accel,
        body.v_start,
        n - 1
    );
}

/// The first and last window of the `ld_sync(window, need)` lines in `text`.
fn sync_range(text: &str) -> Option<(usize, usize)> {
    let mut windows = text.lines().filter_map(|l| {
        l.strip_prefix("  ld_sync(")?
            .split(',')
            .next()?
            .trim()
            .parse::<usize>()
            .ok()
    });
    let first = windows.next()?;
    Some((first, windows.next_back().unwrap_or(first)))
}

#[cfg(test)]
mod tests {
    use std::sync::OnceLock;

    use super::*;
    use crate::run::{Run, RunParams};
    use crate::testing::{placement, plan};

    fn scheduled() -> &'static Run {
        static RUN: OnceLock<Run> = OnceLock::new();
        RUN.get_or_init(|| {
            let p = placement();
            match crate::run::run(plan(), p, &RunParams::for_placement(p)) {
                Ok(r) => r,
                Err(e) => panic!("schedule: {e}"),
            }
        })
    }

    const ID: RunId = RunId::from_u128(0x0123_4567_89ab_cdef_0011_2233_4455_6677);

    fn both(sync: &SyncTarget, id: RunId) -> PerArm<String> {
        programs(placement(), &scheduled().schedule.timeline, sync, id)
    }

    /// The value of `NAME = ...` in a program.
    fn var<'a>(text: &'a str, name: &str) -> Option<&'a str> {
        let prefix = format!("  {name} = ");
        text.lines()
            .find_map(|l| l.strip_prefix(prefix.as_str()))
            .map(|v| v.trim_matches('"'))
    }

    #[test]
    fn both_programs_carry_one_run_id_and_plan_hash() {
        let sync = SyncTarget::default();
        let p = both(&sync, ID);
        let hash = var(&p[Side::Left], "LD_PLAN_HASH").unwrap_or_default();
        assert_eq!(hash.len(), 16, "{hash}");
        assert!(hash.bytes().all(|b| b.is_ascii_hexdigit()));
        for side in Side::BOTH {
            let text = &p[side];
            assert_eq!(var(text, "LD_ARM"), Some(side.name()));
            assert_eq!(
                var(text, "LD_RUN_ID"),
                Some("0123456789abcdef0011223344556677")
            );
            assert_eq!(var(text, "LD_PLAN_HASH"), Some(hash));
            assert_eq!(var(text, "LD_SYNC_HOST"), Some("192.168.1.100"));
            assert_eq!(var(text, "LD_SYNC_PORT"), Some("30100"));
            // the hello comes before any motion, the thread is started after it
            let hello = text.find("str_cat(\"hello \"").unwrap_or(usize::MAX);
            let link = text.find("ld_link_thread = run ld_link()").unwrap_or(0);
            let first_move = text.find("  movej(").unwrap_or(0);
            assert!(hello < link && link < first_move, "{side}");
            // the end: the heartbeat stopped, bye, the socket closed
            let tail: Vec<&str> = text.lines().rev().take(4).collect();
            assert_eq!(
                tail,
                [
                    "end",
                    "  socket_close(\"ld\")",
                    "  socket_send_line(\"bye\", \"ld\")",
                    "  kill ld_link_thread",
                ]
            );
            // a fault answer (-1) latches, and every sync point halts on it
            assert!(text.contains("        if r[1] < 0:\n          ld_fault = True"));
            // the link thread gives up its time slice on every pass
            let link = text.split("  thread ld_link():").nth(1).unwrap_or_default();
            let link = link.split("\n  end\n").next().unwrap_or_default();
            assert!(link.contains("\n      sync()"), "{link}");
            assert!(text.contains("    while ld_fault or ld_other < need:\n      if ld_fault:"));
            // the only open-loop waits are the gripper's, each right after it is switched
            // (and the payload set), as long as the schedule holds the arm in the slot
            let lines: Vec<&str> = text.lines().collect();
            let mut sleeps = 0;
            for (k, l) in lines
                .iter()
                .enumerate()
                .filter(|(_, l)| l.contains("sleep("))
            {
                assert!(
                    l.starts_with(&format!("  sleep({GRIP_S})  # the gripper")),
                    "{l}"
                );
                assert!(k >= 2 && lines[k - 2].starts_with("  set_tool_digital_out(0, "));
                sleeps += 1;
            }
            let switched = lines
                .iter()
                .filter(|l| l.starts_with("  set_tool_digital_out(0, "))
                .count();
            assert_eq!(sleeps + 1, switched, "{side}: one at the start has no wait");
        }
        assert_eq!(
            program(
                placement(),
                &scheduled().schedule.timeline,
                Side::Right,
                &sync,
                ID
            ),
            p[Side::Right]
        );
    }

    #[test]
    fn the_plan_hash_follows_the_motion_only() {
        let sync = SyncTarget::default();
        let hash = |p: &PerArm<String>| var(&p[Side::Left], "LD_PLAN_HASH").map(str::to_owned);
        let a = both(&sync, ID);
        assert_eq!(hash(&a), hash(&both(&sync, ID)), "deterministic");
        let other = SyncTarget::parse("10.0.0.9:4000").unwrap_or_default();
        let b = both(&other, RunId::from_u128(7));
        assert_eq!(
            hash(&a),
            hash(&b),
            "the address and the run id are not the plan"
        );
        assert_ne!(a[Side::Left], b[Side::Left]);
        // one joint of one waypoint moved by 1 mrad: another plan
        let mut timeline = scheduled().schedule.timeline.clone();
        let moved = timeline
            .arms
            .right
            .segments
            .iter_mut()
            .filter_map(|s| s.path.as_mut())
            .find_map(|tp| tp.path.samples.get_mut(1));
        match moved {
            Some(smp) => smp.q[0] += 1e-3,
            None => panic!("no motion in the right arm's timeline"),
        }
        let c = programs(placement(), &timeline, &sync, ID);
        assert_ne!(hash(&a), hash(&c));
        assert_eq!(
            hash(&c),
            var(&c[Side::Right], "LD_PLAN_HASH").map(str::to_owned)
        );
    }

    #[test]
    fn run_ids_are_random_and_read_back() {
        let (a, b) = (RunId::random(), RunId::random());
        assert_ne!(a, b);
        for id in [a, b, ID, RunId::from_u128(0)] {
            let text = id.to_string();
            assert_eq!(text.len(), 32, "{text}");
            assert_eq!(text.parse::<RunId>(), Ok(id));
        }
        assert_eq!("0123456789ABCDEF0011223344556677".parse::<RunId>(), Ok(ID));
        for bad in [
            "",
            "0123",
            "0123456789abcdef00112233445566778",
            "+123456789abcdef0011223344556677",
            "0123456789abcdeg0011223344556677",
        ] {
            assert!(bad.parse::<RunId>().is_err(), "{bad:?}");
        }
    }

    #[test]
    fn blocks_balance() {
        let p = both(&SyncTarget::default(), ID);
        for side in Side::BOTH {
            let text = &p[side];
            let mut depth = 0_i64;
            let mut defs = 0;
            for line in text.lines().map(str::trim) {
                let opens = ["def ", "thread ", "if ", "while "]
                    .iter()
                    .any(|k| line.starts_with(k))
                    && line.ends_with(':');
                if opens {
                    depth += 1;
                    defs += usize::from(line.starts_with("def "));
                } else if line == "end" {
                    depth -= 1;
                }
                assert!(depth >= 0, "{side}: unbalanced at {line:?}");
            }
            assert_eq!(depth, 0, "{side}");
            assert_eq!(defs, 3, "the program, ld_halt and ld_sync");
        }
    }

    /// The statements of a program's body, comments and blank lines left out.
    fn statements(text: &str) -> impl Iterator<Item = &str> {
        text.lines()
            .map(str::trim)
            .filter(|l| !l.is_empty() && !l.starts_with('#'))
    }

    /// The blend radius of a motion statement (0 without one).
    fn blend(stmt: &str) -> Option<f64> {
        if !(stmt.starts_with("movel(") || stmt.starts_with("movej(")) {
            return None;
        }
        let code = stmt.split('#').next().unwrap_or_default();
        Some(
            code.split("r=")
                .nth(1)
                .and_then(|r| r.trim_end().trim_end_matches(')').parse().ok())
                .unwrap_or(0.0),
        )
    }

    #[test]
    fn the_scripts_pass_the_grammar_check() {
        let p = both(&SyncTarget::default(), ID);
        let own = ["ld_halt", "ld_sync", "ld_link"];
        for side in Side::BOTH {
            let stats = check::check(&p[side]).unwrap_or_else(|e| panic!("{side}: {e}"));
            assert!(stats.movel > 0 && stats.movej > 0, "{side}: {stats:?}");
            assert_eq!(stats.motions, stats.movel + stats.movej);
            assert!(stats.syncs > 0, "{side}: the 2-arm run has sync points");
            for f in &stats.called {
                assert!(
                    check::BUILTINS.contains(&f.as_str()) || own.contains(&f.as_str()),
                    "{side}: {f}"
                );
            }
            // the same program cut short, or calling a function of nobody's, is refused
            let unbalanced = p[side].replacen("    end\n  end\n", "    end\n", 1);
            assert!(check::check(&unbalanced).is_err(), "{side}");
            let unknown = p[side].replacen("  set_tcp(", "  set_tcp_pose(", 1);
            assert!(check::check(&unknown).is_err(), "{side}");
        }
    }

    /// The masses (kg) of the `set_payload` calls in `text`, with the gripper state (`true`:
    /// closed) set by the `set_tool_digital_out` before each.
    fn payloads(text: &str) -> Vec<(Option<bool>, f64)> {
        let mut gripper = None;
        let mut out = Vec::new();
        for l in text.lines().map(str::trim_start) {
            if l.starts_with("set_tool_digital_out(0, True)") {
                gripper = Some(true);
            } else if l.starts_with("set_tool_digital_out(0, False)") {
                gripper = Some(false);
            } else if let Some(rest) = l.strip_prefix("set_payload(") {
                let m = rest.split(',').next().and_then(|m| m.parse::<f64>().ok());
                out.push((gripper, m.unwrap_or(f64::NAN)));
            }
        }
        out
    }

    #[test]
    fn the_payload_follows_the_pen_as_in_the_executor_programs() {
        let (pl, tl) = (placement(), &scheduled().schedule.timeline);
        let params = ProgramParams::default();
        let (without, with) = (params.payload_kg(false), params.payload_kg(true));
        assert!(with > without);
        let whole = programs(pl, tl, &SyncTarget::default(), ID);
        let split = program_parts_with(pl, tl, &SyncTarget::default(), ID, 150);
        for side in Side::BOTH {
            // set once at the start, then after every pick and place, with the pen's mass
            // exactly while the gripper holds one
            let got = payloads(&whole[side]);
            let grips = whole[side]
                .lines()
                .filter(|l| l.trim_start().starts_with("set_tool_digital_out(0, "))
                .count();
            assert_eq!(got.len(), grips, "{side}");
            assert!(got.len() > 2, "{side}: no pen change");
            for (g, m) in &got {
                let want = if *g == Some(true) { with } else { without };
                assert!(
                    (m - want).abs() < 5e-4,
                    "{side}: {m} kg with the gripper {g:?}"
                );
            }
            // the executor's program sets the same masses in the same order
            let prog = crate::program::arm_program(pl, tl, side, &params);
            let steps: Vec<f64> = prog
                .steps
                .iter()
                .filter_map(|s| match s {
                    crate::program::Step::Payload { mass_kg } => Some(*mass_kg),
                    _ => None,
                })
                .collect();
            let masses: Vec<f64> = got.iter().map(|g| g.1).collect();
            assert_eq!(steps.len(), masses.len(), "{side}");
            assert!(steps.iter().zip(&masses).all(|(a, b)| (a - b).abs() < 5e-4));
            // every part starts with the payload of the gripper state it starts in
            for part in &split.arms[side].parts {
                let first = payloads(&part.text);
                let (g, m) = first.first().copied().unwrap_or((None, f64::NAN));
                let want = if g == Some(true) { with } else { without };
                assert!((m - want).abs() < 5e-4, "{side} part {}", part.number);
            }
        }
        let m = split.manifest();
        assert_eq!(m["left"]["payload"]["with_pen_kg"].as_f64(), Some(with));
        assert_eq!(
            m["right"]["payload"]["without_pen_kg"].as_f64(),
            Some(without)
        );
        assert_eq!(
            m["left"]["payload"]["cog_m"].as_array().map(Vec::len),
            Some(3)
        );
    }

    #[test]
    fn moves_to_a_slot_or_a_stroke_start_go_through_the_controllers_inverse_kinematics() {
        let (pl, tl) = (placement(), &scheduled().schedule.timeline);
        let p = programs(pl, tl, &SyncTarget::default(), ID);
        for side in Side::BOTH {
            let arm = tl.arm(side);
            let want = arm
                .segments
                .iter()
                .filter(|s| {
                    s.moving()
                        && matches!(
                            s.activity,
                            Activity::Travel { .. }
                                | Activity::Rack {
                                    step: RackStep::ToSlot,
                                    ..
                                }
                        )
                })
                .count();
            let calls: Vec<&str> = p[side]
                .lines()
                .filter(|l| l.contains("get_inverse_kin("))
                .collect();
            assert_eq!(calls.len(), want, "{side}");
            assert!(want > 2, "{side}");
            // the pose is our forward kinematics of the joints given as qnear, and the move
            // stops there (the next move starts from the controller's pose)
            let pa = pl.arm(side);
            let dh0_from_root = pa.model.geometry().root_from_dh0.inverse();
            for l in &calls {
                assert!(
                    l.starts_with("  movej(get_inverse_kin(p[") && l.ends_with("r=0.0000)"),
                    "{l}"
                );
                let nums = |s: &str| -> Vec<f64> {
                    s.split(',').filter_map(|x| x.trim().parse().ok()).collect()
                };
                let pose = l.split("p[").nth(1).and_then(|x| x.split(']').next());
                let q = l.split("qnear=[").nth(1).and_then(|x| x.split(']').next());
                let (pose, q) = (nums(pose.unwrap_or("")), nums(q.unwrap_or("")));
                assert_eq!((pose.len(), q.len()), (6, 6), "{l}");
                let mut qj = [0.0; JOINTS];
                qj.copy_from_slice(&q);
                let tip = dh0_from_root * pa.model.tool0_pose_chain(&qj) * pa.tool0_from_tip;
                let t = tip.translation.vector;
                let d =
                    ((t.x - pose[0]).powi(2) + (t.y - pose[1]).powi(2) + (t.z - pose[2]).powi(2))
                        .sqrt();
                assert!(d < 1e-5, "{side}: {d} m off: {l}");
            }
            let stats = check::check(&p[side]).unwrap_or_else(|e| panic!("{side}: {e}"));
            assert!(stats.called.contains("get_inverse_kin"));
        }
    }

    #[test]
    fn moves_before_sync_points_stop_and_others_blend() {
        let p = both(&SyncTarget::default(), ID);
        for side in Side::BOTH {
            let (mut syncs, mut blended) = (0, 0);
            let mut last_blend = None;
            for stmt in statements(&p[side]) {
                if let Some(r) = blend(stmt) {
                    blended += usize::from(r > 0.0);
                    last_blend = Some(r);
                } else if stmt.starts_with("ld_sync(") && last_blend.is_some() {
                    syncs += 1;
                    assert_eq!(
                        last_blend,
                        Some(0.0),
                        "{side}: a blended move before {stmt}"
                    );
                }
            }
            assert!(
                syncs > 0 && blended > 0,
                "{side}: {syncs} sync points, {blended} blends"
            );
        }
    }

    #[test]
    fn straight_descents_and_lifts_are_one_move_each() {
        let (p, tl) = (placement(), &scheduled().schedule.timeline);
        let sync = SyncTarget::default();
        let after = programs(p, tl, &sync, ID);
        let before = programs_with(p, tl, &sync, ID, false);
        for side in Side::BOTH {
            let count = |text: &str| check::check(text).map(|s| s.motions).unwrap_or(0);
            let (b, a) = (count(&before[side]), count(&after[side]));
            println!(
                "{side}: {b} moves before, {a} after ({:.2}×)",
                b as f64 / a.max(1) as f64
            );
            assert!(a > 0 && a < b, "{side}: {b} → {a}");
            // per stroke: one descent, one approach and one lift (travel and approach speed
            // movels), each cut once more at most by every sync point inside the stroke
            let limits = p.timing_limits(side);
            let travel = format!("v={:.4}", limits.tip_speed_m_s(Phase::Lift));
            let approach = format!("v={:.4}", limits.tip_speed_m_s(Phase::Approach));
            let over = |text: &str| {
                let mut strokes = 0;
                let mut over = 0;
                for seg in text.split("  # t = ").skip(1) {
                    if !seg.contains("Stroke {") {
                        continue;
                    }
                    strokes += 1;
                    let n = |v: &str| {
                        seg.lines()
                            .filter(|l| l.starts_with("  movel(") && l.contains(v))
                            .count()
                    };
                    let syncs = seg.matches("ld_sync(").count();
                    over += usize::from(n(&travel) + n(&approach) > 3 + syncs);
                }
                (strokes, over)
            };
            let (strokes, over_after) = over(&after[side]);
            assert!(strokes > 0, "{side}");
            assert_eq!(
                over_after, 0,
                "{side}: strokes with descents or lifts in pieces"
            );
            assert!(over(&before[side]).1 > 0, "{side}: the check sees pieces");
        }
    }

    /// The motion statements of a program (trimmed), comments dropped.
    fn motions(text: &str) -> Vec<&str> {
        statements(text)
            .filter(|l| l.starts_with("movel(") || l.starts_with("movej("))
            .map(|l| l.split('#').next().unwrap_or_default().trim())
            .collect()
    }

    fn sync_lines(text: &str) -> Vec<&str> {
        statements(text)
            .filter(|l| l.starts_with("ld_sync("))
            .collect()
    }

    /// The six numbers of `movej([..], ..)` or `movel(p[..], ..)`.
    fn target(stmt: &str) -> [f64; 6] {
        let inner = stmt
            .split('[')
            .nth(1)
            .and_then(|t| t.split(']').next())
            .unwrap_or_default();
        let v: Vec<f64> = inner
            .split(',')
            .filter_map(|x| x.trim().parse().ok())
            .collect();
        std::array::from_fn(|k| v.get(k).copied().unwrap_or(f64::NAN))
    }

    #[test]
    fn a_part_size_out_of_range_is_refused() {
        for ok in [MIN_MOVES_PER_PART, 150, MAX_MOVES_PER_PART] {
            assert!(matches!(check_max_moves(ok), Ok(n) if n == ok), "{ok}");
        }
        let (pl, tl) = (placement(), &scheduled().schedule.timeline);
        for bad in [0, MIN_MOVES_PER_PART - 1, MAX_MOVES_PER_PART + 1] {
            let e = program_parts_max(pl, tl, &SyncTarget::default(), ID, bad);
            assert!(
                matches!(
                    e,
                    Err(SchedError::Param {
                        name: "max_moves_per_part",
                        ..
                    })
                ),
                "{bad}: {e:?}"
            );
        }
    }

    #[test]
    fn a_program_that_cannot_be_cut_small_enough_is_refused() {
        // The fixture's strokes are polylines of up to ~55 moves without a stop in between:
        // parts of 20 cannot hold them, parts of 150 can.
        let (pl, tl) = (placement(), &scheduled().schedule.timeline);
        let sync = SyncTarget::default();
        match program_parts_max(pl, tl, &sync, ID, 20) {
            Err(SchedError::PartTooLong {
                file,
                moves,
                max_moves,
                ..
            }) => {
                assert_eq!(max_moves, 20);
                assert!(moves > 20, "{file}: {moves}");
                let cut = program_parts_with(pl, tl, &sync, ID, 20);
                let named = Side::BOTH
                    .into_iter()
                    .flat_map(|s| cut.arms[s].parts.iter())
                    .find(|p| p.file == file);
                assert_eq!(named.map(|p| p.moves), Some(moves), "{file}");
            }
            other => panic!("expected PartTooLong, got {other:?}"),
        }
        let fits = program_parts_max(pl, tl, &sync, ID, 150);
        assert!(fits.is_ok(), "{fits:?}");
    }

    #[test]
    fn parts_hold_at_most_the_limit_and_continue_where_the_last_ended() {
        let (pl, tl) = (placement(), &scheduled().schedule.timeline);
        let sync = SyncTarget::default();
        let whole = programs(pl, tl, &sync, ID);
        let max = 150;
        let split = program_parts_with(pl, tl, &sync, ID, max);
        let hash = var(&whole[Side::Left], "LD_PLAN_HASH").unwrap_or_default();
        assert_eq!(split.plan_hash, hash);
        for side in Side::BOTH {
            let parts = &split.arms[side].parts;
            assert!(parts.len() > 2, "{side}: {} parts", parts.len());
            let (mut all_moves, mut all_syncs) = (Vec::new(), Vec::new());
            let mut before: Option<&Part> = None;
            for (k, part) in parts.iter().enumerate() {
                let n = k + 1;
                let text = &part.text;
                let stats = check::check(text).unwrap_or_else(|e| panic!("{side} {n}: {e}"));
                assert!(
                    stats.motions <= max,
                    "{side} part {n}: {} moves",
                    stats.motions
                );
                assert_eq!(stats.motions, part.moves, "{side} {n}");
                assert_eq!(part.file, format!("{side}.{n:03}.script"));
                assert!(text.starts_with(&format!("def {side}_drawing_{n:03}():\n")));
                assert_eq!(var(text, "LD_RUN_ID"), Some(ID.to_string().as_str()));
                assert_eq!(var(text, "LD_PLAN_HASH"), Some(hash));
                assert_eq!(var(text, "LD_PART"), Some(n.to_string().as_str()));
                assert_eq!(
                    var(text, "LD_PARTS"),
                    Some(parts.len().to_string().as_str())
                );
                assert!(text.contains("to_str(LD_PART)"), "the hello names the part");
                assert_eq!(part.fnv1a64, fnv1a64(text.as_bytes()));
                let last = n == parts.len();
                let end_line = format!(
                    "  socket_send_line(\"part {side} {n} {}\", \"ld\")",
                    part.done_at_end
                );
                assert_eq!(text.contains(&end_line), !last, "{side} {n}");
                assert_eq!(
                    text.contains("socket_send_line(\"bye\""),
                    last,
                    "{side} {n}"
                );
                let mut m = motions(text);
                if let Some(prev) = before {
                    // a part after the first goes first to where the one before stopped
                    let resume = m.remove(0);
                    assert!(resume.starts_with("movej("), "{resume}");
                    let prev_moves = motions(&prev.text);
                    let stop = prev_moves.last().copied().unwrap_or_default();
                    assert_eq!(blend(stop), Some(0.0), "{side} {n}: {stop} does not stop");
                    // the pose it goes to through the controller's inverse kinematics, and
                    // where the last part stopped: a pose, or nominal joints
                    assert!(resume.starts_with("movej(get_inverse_kin(p["), "{resume}");
                    let at = target(resume);
                    let there = if stop.starts_with("movej([") {
                        let arm = tl.arm(side);
                        let prog = Program::new(pl, arm, side, &[]);
                        let mut q = [0.0; JOINTS];
                        q.copy_from_slice(&target(stop));
                        target(&pose_str(&prog.tip_pose(&q)))
                    } else {
                        target(stop)
                    };
                    // the position, and the rotation angle (its axis may flip sign near pi)
                    let angle = |v: &[f64; 6]| v[3..].iter().map(|x| x * x).sum::<f64>().sqrt();
                    for j in 0..3 {
                        assert!(
                            (at[j] - there[j]).abs() < 2e-6,
                            "{side} {n}: {resume} after {stop}: {at:?} vs {there:?}"
                        );
                    }
                    assert!((angle(&at) - angle(&there)).abs() < 1e-5, "{side} {n}");
                    // never mid-stroke here: every part starts at a segment
                    let after_resume = text.split("# where part").nth(1).unwrap_or_default();
                    let next = after_resume.lines().nth(1).unwrap_or_default();
                    assert!(
                        next.starts_with("  # t = "),
                        "{side} {n}: starts at {next:?}"
                    );
                    assert_eq!(
                        prev.done_at_end,
                        part.syncs
                            .map_or(prev.done_at_end, |s| s.0.min(prev.done_at_end))
                    );
                }
                all_moves.extend(m);
                all_syncs.extend(sync_lines(text));
                before = Some(part);
            }
            // nothing lost, nothing doubled, the order kept
            assert_eq!(all_moves, motions(&whole[side]), "{side}");
            assert_eq!(all_syncs, sync_lines(&whole[side]), "{side}");
            assert_eq!(
                split.arms[side].windows,
                parts.last().map_or(0, |p| p.done_at_end)
            );
        }
    }

    #[test]
    fn a_program_that_fits_is_one_part_with_the_whole_text() {
        let (pl, tl) = (placement(), &scheduled().schedule.timeline);
        let sync = SyncTarget::default();
        let whole = programs(pl, tl, &sync, ID);
        let split = program_parts(pl, tl, &sync, ID);
        for side in Side::BOTH {
            let parts = &split.arms[side].parts;
            assert_eq!(parts.len(), 1, "{side}");
            assert_eq!(parts[0].text, whole[side]);
            assert_eq!(parts[0].file, format!("{side}.001.script"));
            assert!(parts[0].moves <= MAX_MOVES_PER_PART);
        }
        let m = split.manifest();
        assert_eq!(
            m,
            program_parts(pl, tl, &sync, ID).manifest(),
            "deterministic"
        );
        assert_eq!(m["run_id"], ID.to_string());
        assert_eq!(m["max_moves_per_part"], MAX_MOVES_PER_PART);
        let first = &m["left"]["parts"][0];
        assert_eq!(first["file"], "left.001.script");
        assert_eq!(first["bytes"], whole[Side::Left].len());
        assert_eq!(first["fnv1a64"], fnv1a64(whole[Side::Left].as_bytes()));
        assert!(first["last_sync"].as_u64().is_some_and(|w| w > 0));
        assert_eq!(m["left"]["tcp"].as_array().map(Vec::len), Some(6));
    }

    #[test]
    fn a_long_segment_is_cut_at_its_sync_points() {
        let (pl, tl) = (placement(), &scheduled().schedule.timeline);
        let sync = SyncTarget::default();
        let whole = programs(pl, tl, &sync, ID);
        let max = 60; // below a stroke's moves: the cuts fall inside segments
        let split = program_parts_with(pl, tl, &sync, ID, max);
        for side in Side::BOTH {
            let parts = &split.arms[side].parts;
            let mut syncs = Vec::new();
            let mut inside = 0;
            for part in parts {
                let stats = check::check(&part.text).unwrap_or_else(|e| panic!("{side}: {e}"));
                assert!(
                    stats.motions <= max,
                    "{side} part {}: {}",
                    part.number,
                    stats.motions
                );
                syncs.extend(sync_lines(&part.text));
                let body = part.text.split("# where part").nth(1).unwrap_or_default();
                inside += usize::from(
                    !body
                        .lines()
                        .nth(1)
                        .unwrap_or_default()
                        .starts_with("  # t = "),
                );
            }
            assert!(inside > 0, "{side}: no cut inside a segment");
            assert_eq!(syncs, sync_lines(&whole[side]), "{side}");
        }
    }

    fn piece(z_mm: f64, x_mm: f64, phase: Phase, v: f64) -> Stmt {
        Stmt::Linear {
            pose: Pose::translation(x_mm * 1e-3, 0.0, z_mm * 1e-3),
            q: [0.0; JOINTS],
            phase,
            v,
            r: 0.0005,
        }
    }

    #[test]
    fn merging_keeps_bends_speeds_sync_points_and_strokes() {
        let from = Pose::translation(0.0, 0.0, 0.02);
        let down = |z: f64| piece(z, 0.0, Phase::Descend, 0.15);
        // a straight descent in 2 mm pieces: one move to its end, with the last blend
        let mut pieces: Vec<Stmt> = (1..=9).map(|k| down(20.0 - 2.0 * f64::from(k))).collect();
        if let Some(r) = pieces.last_mut().and_then(Stmt::blend_mut) {
            *r = 0.0;
        }
        let merged = merge_straight(from, pieces.clone());
        assert_eq!(
            merged,
            [down(2.0)].map(|mut s| {
                if let Some(r) = s.blend_mut() {
                    *r = 0.0;
                }
                s
            })
        );
        // 0.02 mm off the line at the middle: kept apart there
        pieces[4] = piece(10.0, 0.02, Phase::Descend, 0.15);
        let bent = merge_straight(from, pieces.clone());
        assert!(bent.len() >= 3, "{bent:?}");
        assert!(bent.contains(&pieces[4]) && bent.last() == pieces.last());
        // 0.005 mm off: still straight
        pieces[4] = piece(10.0, 0.005, Phase::Descend, 0.15);
        assert_eq!(merge_straight(from, pieces.clone()).len(), 1);
        // going back along the line is not straight on
        let back = vec![down(16.0), down(18.0), down(14.0)];
        assert_eq!(merge_straight(from, back).len(), 3);
        // another speed, a sync point, a stroke: runs end there, strokes keep their points
        let sp = SyncPoint {
            window: 1,
            segment: 0,
            zone: 1,
            need: 0,
            report: true,
        };
        let mixed = vec![
            down(18.0),
            down(16.0),
            piece(14.0, 0.0, Phase::Descend, 0.01),
            Stmt::Sync(sp),
            down(12.0),
            down(10.0),
            piece(0.0, 1.0, Phase::Draw, 0.04),
            piece(0.0, 2.0, Phase::Draw, 0.04),
            piece(0.0, 3.0, Phase::Draw, 0.04),
        ];
        let merged = merge_straight(from, mixed);
        assert_eq!(merged.len(), 7, "{merged:?}");
        let mut stmts = merged;
        stop_at_syncs(&mut stmts);
        let blends: Vec<Option<f64>> = stmts
            .iter_mut()
            .map(|s| s.blend_mut().map(|r| *r))
            .collect();
        assert_eq!(
            blends,
            [
                Some(0.0005),
                Some(0.0),
                None,
                Some(0.0005),
                Some(0.0005),
                Some(0.0005),
                Some(0.0005)
            ]
        );
    }

    /// Moves per arm before and after merging on a 120-stroke synthetic plan (a figure for
    /// the notes): `cargo test --workspace --lib -- --ignored moves_on_a_bigger_plan
    /// --nocapture`.
    #[test]
    #[ignore = "a measurement (a few seconds in a debug build)"]
    fn moves_on_a_bigger_plan() {
        let scene = ld_core::synthetic::scene(128, 128);
        let params = ld_core::PlanParams {
            n: 120,
            k: Some(3),
            ..ld_core::PlanParams::default()
        };
        let plan = match ld_core::plan_scene(&scene, &params, &mut |_, _, _| {}) {
            Ok(out) => out.plan,
            Err(e) => panic!("plan: {e}"),
        };
        let p = placement();
        let mut rp = RunParams::for_placement(p);
        rp.single_arm = false;
        let run = match crate::run::run(&plan, p, &rp) {
            Ok(r) => r,
            Err(e) => panic!("schedule: {e}"),
        };
        let tl = &run.schedule.timeline;
        let sync = SyncTarget::default();
        let after = programs(p, tl, &sync, ID);
        let before = programs_with(p, tl, &sync, ID, false);
        println!(
            "makespan {:.2} s, pen changes {:?}",
            tl.makespan_s(),
            run.schedule.pen_changes
        );
        let t0 = std::time::Instant::now();
        let points = sync_points(tl);
        println!(
            "sync points of both arms in {:.3} s ({} + {} windows)",
            t0.elapsed().as_secs_f64(),
            crate::handshake::windows(tl.arm(Side::Left)).len(),
            crate::handshake::windows(tl.arm(Side::Right)).len()
        );
        // the same run eight times over, about the demo's windows per arm
        let mut tiled = tl.clone();
        let span = tl.makespan_s();
        for side in Side::BOTH {
            let arm = &mut tiled.arms[side];
            let one = std::mem::take(&mut arm.segments);
            for k in 0..8 {
                arm.segments.extend(one.iter().map(|s| Segment {
                    t0_s: s.t0_s + k as f64 * span,
                    ..s.clone()
                }));
            }
        }
        let t0 = std::time::Instant::now();
        let tiled_points = sync_points(&tiled);
        println!(
            "sync points of the run tiled 8 times in {:.3} s ({} + {} windows, {} + {} points)",
            t0.elapsed().as_secs_f64(),
            crate::handshake::windows(tiled.arm(Side::Left)).len(),
            crate::handshake::windows(tiled.arm(Side::Right)).len(),
            tiled_points.left.len(),
            tiled_points.right.len()
        );
        for side in Side::BOTH {
            let awaited = points[side].iter().filter(|q| q.report).count();
            let stops = after[side]
                .lines()
                .filter(|l| l.trim_start().starts_with("move") && l.ends_with("r=0.0000)"))
                .count();
            println!(
                "{side}: {} sync points, {awaited} of them awaited by the other arm; {stops} moves with r=0",
                points[side].len()
            );
            let stats = |t: &str| check::check(t).unwrap_or_else(|e| panic!("{side}: {e}"));
            let (b, a) = (stats(&before[side]), stats(&after[side]));
            println!(
                "{side}: {} strokes; movel {} -> {}, movej {} -> {}, moves {} -> {} ({:.2}x), ld_sync {}",
                run.summary.strokes[side],
                b.movel,
                a.movel,
                b.movej,
                a.movej,
                b.motions,
                a.motions,
                b.motions as f64 / a.motions.max(1) as f64,
                a.syncs
            );
            assert!(a.motions < b.motions);
        }
        let split = program_parts(p, tl, &sync, ID);
        for side in Side::BOTH {
            let moves: Vec<usize> = split.arms[side].parts.iter().map(|q| q.moves).collect();
            println!(
                "{side}: {} parts of at most {MAX_MOVES_PER_PART} moves: {moves:?}",
                moves.len()
            );
            assert!(moves.iter().all(|&m| m <= MAX_MOVES_PER_PART));
        }
    }
}
