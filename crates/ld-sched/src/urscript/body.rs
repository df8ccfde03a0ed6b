//! The statement builder: one arm's program body ([`Body`]) from its timeline, the motion
//! statements, sync calls and gripper lines, with the places the program may be cut into
//! parts ([`Cut`]), and the URScript forms of poses, joints and payloads.

use std::fmt::Write as _;

use ld_kin::{
    ArmPlacement, JOINTS, Joints, PerArm, Phase, Placement, Pose, Side, TimedPath, TimingLimits,
};
use nalgebra::Point3;

use crate::handshake::{SyncPoint, sync_points};
use crate::motion::BodyPoints;
use crate::motion::ControllerKin;
use crate::motion::rotation_vector_near;
use crate::moves::GRIP_S;
use crate::program::{ProgramParams, payload_cog_m};
use crate::timeline::{Activity, ArmTimeline, RackStep, Segment, Timeline};

use super::pen_down::pen_down_waypoints;
use super::pen_up::{JOINT_BLEND_M, fit_blends, pen_up_waypoints, piece_corners};
use super::straight::{Stmt, stop_at_syncs};

/// A pose as URScript: `p[x, y, z, rx, ry, rz]` (m, rotation vector in rad).
pub(super) fn pose_str(p: &Pose) -> String {
    pose_str_near(p, None)
}

/// A blend radius (m) as URScript: to the micrometre. Rounded to 0.1 mm, a radius capped at
/// 0.45 of a 0.8 mm move (0.36 mm) would read 0.4 mm, and two such neighbours would overlap
/// (the controller skips a move whose blend overlaps: "Overlapping Blends", URScript manual,
/// `movel`).
pub(super) fn blend_str(r_m: f64) -> String {
    format!("{r_m:.6}")
}

/// [`pose_str`] with the rotation vector nearest `prev` of those naming the rotation
/// ([`rotation_vector_near`]).
pub(super) fn pose_str_near(p: &Pose, prev: Option<[f64; 3]>) -> String {
    let t = p.translation.vector;
    let r = rotation_vector_near(&p.rotation, prev);
    format!(
        "p[{:.6}, {:.6}, {:.6}, {:.6}, {:.6}, {:.6}]",
        t.x, t.y, t.z, r[0], r[1], r[2]
    )
}

/// Joint positions as URScript: `[q1, …, q6]` (rad).
pub(super) fn joints_str(q: &Joints) -> String {
    format!(
        "[{:.6}, {:.6}, {:.6}, {:.6}, {:.6}, {:.6}]",
        q[0], q[1], q[2], q[3], q[4], q[5]
    )
}

/// Gentle linear acceleration for a pen (m/s²).
const LIN_ACCEL_M_S2: f64 = 0.5;

/// `set_payload(mass, cog)` for the tool with or without a pen ([`ProgramParams::payload_kg`],
/// [`payload_cog_m`]: the same rule as the executor's programs).
pub(super) fn payload_line(tcp: &Pose, holding_pen: bool) -> String {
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

/// The tool as a program sets it before it moves: the TCP (`set_tcp`), the gripper
/// (`set_tool_digital_out`, closed: holding a pen, `closed_note` its comment) and the payload
/// to match ([`payload_line`]).
pub(super) fn tool_lines(s: &mut String, tcp: &Pose, closed: bool, closed_note: &str) {
    let _ = writeln!(s, "  set_tcp({})", pose_str(tcp));
    if closed {
        let _ = writeln!(
            s,
            "  set_tool_digital_out(0, True)  # gripper closed: {closed_note}"
        );
    } else {
        let _ = writeln!(
            s,
            "  set_tool_digital_out(0, False)  # gripper open: no pen"
        );
    }
    let _ = writeln!(s, "{}", payload_line(tcp, closed));
}

/// One arm's program being written: the text so far, and the sync points not yet called.
pub(super) struct Program<'a> {
    s: String,
    arm: &'a ArmTimeline,
    pa: &'a ArmPlacement,
    points: &'a [SyncPoint],
    next_point: usize,
    dh0_from_root: Pose,
    limits: TimingLimits,
    /// Joint acceleration of every `movej` (rad/s²): the lowest joint limit.
    accel: f64,
    /// The fixed-step rule (a pen-down waypoint every 2 mm, a pen-up one every 0.05 rad
    /// or 20 mm, fixed blends, rotation vectors as they come): for the tests' break-check.
    #[cfg(test)]
    fixed_step: bool,
    /// The arm as its controller sees it (the pen tip as TCP).
    kin: ControllerKin<'a>,
    /// The body points the pen-up waypoints are bounded at.
    body_points: BodyPoints,
    /// The rotation vector of the last pose written (the next one is chosen near it).
    rvec: Option<[f64; 3]>,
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
pub(super) struct Cut {
    /// Byte offset in the body.
    pub(super) at: usize,
    /// Motion statements before it.
    pub(super) moves: usize,
    /// Where the arm is.
    pub(super) q: Joints,
    /// The pen tip's pose there (the controller stopped at it after a `movel` or a
    /// `movej` through `get_inverse_kin`, or near it after a nominal `movej`).
    pub(super) pose: Pose,
    /// The gripper holds a pen there.
    pub(super) gripper: bool,
    /// The arm's count of finished windows there.
    pub(super) done: usize,
    /// A segment boundary (pen up, between strokes or rack steps), not a sync point inside a
    /// segment's motion.
    pub(super) between_segments: bool,
    /// The rotation vector of the last pose written before it (the next part's first pose
    /// is written near it).
    pub(super) rvec: Option<[f64; 3]>,
}

impl<'a> Program<'a> {
    pub(super) fn new(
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
            #[cfg(test)]
            fixed_step: false,
            kin: ControllerKin::with_pen(placement, side),
            body_points: BodyPoints::new(placement, side),
            rvec: None,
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
            rvec: self.rvec,
        });
    }

    fn line(&mut self, text: std::fmt::Arguments<'_>) {
        let _ = self.s.write_fmt(text);
        self.s.push('\n');
    }

    /// The TCP, the gripper open and the move to the start (the first lines of the body).
    fn start(&mut self) {
        let tcp = self.pa.model.geometry().dh6_from_tool0 * self.pa.tool0_from_tip;
        tool_lines(&mut self.s, &tcp, false, "");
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
    /// The move before a sync point stops there (`r=0`, [`stop_at_syncs`]): the controller
    /// runs the statement after a blended move as soon as the robot enters the blend radius,
    /// which would report the window done early.
    fn motion(&mut self, si: usize, seg: &Segment, tp: &TimedPath) {
        let inner: Vec<(f64, SyncPoint)> = self.points[self.next_point..]
            .iter()
            .take_while(|p| p.segment == si)
            .filter_map(|p| seg.zones.get(p.zone).map(|z| (z.t0_s, *p)))
            .collect();
        self.next_point += inner.len();
        let mut stmts = self.waypoints(tp, inner);
        let samples = &tp.path.samples;
        let q_from = samples.first().map_or(self.arm.q0, |x| x.q);
        stop_at_syncs(&mut stmts);
        if !self.fixed_step() {
            fit_blends(&self.kin, &self.body_points, q_from, &mut stmts);
        }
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
        self.write_statements(&stmts, calibrated);
    }

    /// `true` when writing by the fixed-step rule (the tests' break-check).
    fn fixed_step(&self) -> bool {
        #[cfg(test)]
        {
            self.fixed_step
        }
        #[cfg(not(test))]
        {
            false
        }
    }

    /// The statements of a timed motion, before merging: the pen-down path's `movel`
    /// waypoints by [`pen_down_waypoints`] and the pen-up path's `movej` waypoints by
    /// [`pen_up_waypoints`] (each a bound on the whole body; the corners where the pen-up
    /// pieces meet kept, no blend there); one at every phase change and at the end, and the
    /// sync points `inner` (their windows' start times) after the waypoint at or past their
    /// time.
    fn waypoints(&mut self, tp: &TimedPath, inner: Vec<(f64, SyncPoint)>) -> Vec<Stmt> {
        let samples = &tp.path.samples;
        let n = samples.len();
        let vmax = highest_joint_speed(tp).max(0.01);
        let time = |k: usize| tp.times_s.get(k).copied().unwrap_or(f64::INFINITY);
        // the sample each inner sync point comes after: the first at or past its time
        let sync_at: Vec<usize> = inner
            .iter()
            .filter_map(|(t, _)| (1..n).find(|&k| *t <= time(k) + 1e-12))
            .collect();
        // the waypoints of each run of one phase, the pen-up runs' corners
        let (mut keep, mut corner) = (vec![false; n], vec![false; n]);
        let mut k = 1;
        while k < n {
            let (a, phase) = (k, samples[k].phase);
            let mut b = k;
            while b + 1 < n && samples[b + 1].phase == phase {
                b += 1;
            }
            // the run's path: from the sample before its first to its last
            let q: Vec<Joints> = samples[a - 1..=b].iter().map(|s| s.q).collect();
            let forced: Vec<usize> = sync_at
                .iter()
                .filter(|&&s| s >= a && s <= b)
                .map(|&s| s + 1 - a)
                .collect();
            if !self.fixed_step() {
                let kept = if phase == Phase::Travel {
                    for c in piece_corners(&q) {
                        corner[a - 1 + c] = true;
                    }
                    pen_up_waypoints(&self.kin, &self.body_points, &q, &forced)
                } else {
                    pen_down_waypoints(&self.kin, &self.body_points, &q, &forced)
                };
                for (i, x) in kept.iter().enumerate().skip(1) {
                    keep[a - 1 + i] = *x;
                }
            }
            k = b + 1;
        }
        let mut inner = inner.into_iter().peekable();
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
            let t_k = time(k);
            let sync_here = inner.peek().is_some_and(|(t, _)| *t <= t_k + 1e-12);
            let fixed_step_due = if cartesian {
                moved_mm >= 2.0
            } else {
                dq >= 0.05 || moved_mm >= 20.0
            };
            let due = end
                || phase_change
                || sync_here
                || if self.fixed_step() {
                    fixed_step_due
                } else {
                    keep[k]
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
                let stop = end || (!self.fixed_step() && (phase_change || corner[k]));
                let r = if stop { 0.0 } else { JOINT_BLEND_M };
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
        stmts
    }

    /// A pose as URScript, its rotation vector the one nearest the last pose's (as they
    /// come under the fixed-step rule).
    fn pose_text(&mut self, p: &Pose) -> String {
        if self.fixed_step() {
            return pose_str(p);
        }
        let text = pose_str_near(p, self.rvec);
        self.rvec = Some(rotation_vector_near(&p.rotation, self.rvec));
        text
    }

    /// Writes `stmts`; the `movej` at index `calibrated` (if any) goes to its pose through
    /// the controller's inverse kinematics (`get_inverse_kin`, our joints as `qnear`).
    fn write_statements(&mut self, stmts: &[Stmt], calibrated: Option<usize>) {
        for (k, st) in stmts.iter().enumerate() {
            match st {
                Stmt::Linear { pose, q, v, r, .. } => {
                    let pose = self.pose_text(pose);
                    let radius = blend_str(*r);
                    self.line(format_args!(
                        "  movel({pose}, a={LIN_ACCEL_M_S2:.3}, v={v:.4}, r={radius})"
                    ));
                    self.moved_blending(*q, *r);
                }
                Stmt::Joint { q, pose, v, r } => {
                    let accel = self.accel;
                    let radius = blend_str(*r);
                    if calibrated == Some(k) {
                        let pose = self.pose_text(pose);
                        self.line(format_args!(
                            "  movej(get_inverse_kin({pose}, qnear={}), a={accel:.3}, v={v:.4}, r={radius})",
                            joints_str(q)
                        ));
                    } else {
                        self.line(format_args!(
                            "  movej({}, a={accel:.3}, v={v:.4}, r={radius})",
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
    pub(super) fn tip_pose(&self, q: &Joints) -> Pose {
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
pub(super) struct Body {
    pub(super) text: String,
    pub(super) cuts: Vec<Cut>,
    /// Motion statements in it.
    pub(super) moves: usize,
    /// The arm's count of finished windows at its end.
    pub(super) done: usize,
    /// The TCP (`set_tcp`).
    pub(super) tcp: Pose,
    /// Joint acceleration (rad/s²) and speed (rad/s) of the start's `movej`.
    pub(super) accel: f64,
    pub(super) v_start: f64,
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

/// Both arms' program bodies (their motion and sync calls, with the places they may be cut).
pub(super) fn program_bodies(placement: &Placement, timeline: &Timeline) -> PerArm<Body> {
    bodies_by(placement, timeline, &|_| {})
}

/// Both arms' program bodies by the fixed-step rule (a pen-down waypoint every 2 mm, a pen-up
/// one every 0.05 rad or 20 mm, fixed blends, rotation vectors as they come): for the
/// break-check.
#[cfg(test)]
pub(super) fn fixed_step_bodies(placement: &Placement, timeline: &Timeline) -> PerArm<Body> {
    bodies_by(placement, timeline, &|prog| prog.fixed_step = true)
}

/// Both arms' program bodies, each [`Program`] set up by `setup` before it is written.
fn bodies_by(
    placement: &Placement,
    timeline: &Timeline,
    setup: &dyn Fn(&mut Program<'_>),
) -> PerArm<Body> {
    let points = sync_points(timeline);
    PerArm::from_fn(|side| {
        let arm = timeline.arm(side);
        let mut prog = Program::new(placement, arm, side, &points[side]);
        setup(&mut prog);
        prog.start();
        for (si, seg) in arm.segments.iter().enumerate() {
            prog.segment(si, seg);
        }
        prog.body()
    })
}
