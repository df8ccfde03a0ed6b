//! URScript programs, one per arm (`left.script`, `right.script`), from the verified timeline.
//!
//! Poses are in the UR controller's base frame (DH frame 0 of the URDF) with the pen tip as
//! the TCP (`set_tcp`). Pen-down parts of a stroke (descend, approach, draw, lift) become
//! `movel` through the path's waypoints at the phase's pen-tip speed (draw, approach or travel
//! speed, m/s) with a small blend; pen-up moves become `movej` through joint waypoints at the
//! highest joint speed the timed path uses (rad/s) and the cell's joint acceleration; the pen
//! is gripped and released with tool digital output 0.
//!
//! The two programs keep the verified order with the handshake of [`crate::handshake`]: at
//! its sync points a program calls `ld_sync(done, need)`, which reports to the coordinator
//! (`python -m ldcore.sync` on a PC both controllers reach, [`SyncTarget`]) how many of its
//! windows are done and, if it needs more of the other arm's than it knows of, waits until
//! the coordinator says the other arm has done them. The scheduled waits need no `sleep`.

use std::fmt::Write as _;

use ld_kin::{ArmPlacement, JOINTS, Joints, Phase, Placement, Pose, Side, TimedPath, TimingLimits};
use nalgebra::Point3;

use crate::handshake::{SyncPoint, sync_points};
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

/// One arm's program being written: the text so far, and the sync points not yet called.
struct Program<'a> {
    s: String,
    side: Side,
    arm: &'a ArmTimeline,
    pa: &'a ArmPlacement,
    points: &'a [SyncPoint],
    next_point: usize,
    dh0_from_root: Pose,
    limits: TimingLimits,
    /// Joint acceleration of every `movej` (rad/s²): the lowest joint limit.
    accel: f64,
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
            side,
            arm,
            pa,
            points,
            next_point: 0,
            dh0_from_root: pa.model.geometry().root_from_dh0.inverse(),
            limits,
            accel,
        }
    }

    fn line(&mut self, text: std::fmt::Arguments<'_>) {
        let _ = self.s.write_fmt(text);
        self.s.push('\n');
    }

    fn name(&self) -> String {
        format!("{}_drawing", self.side.name())
    }

    /// Comments, the `ld_sync` function, the coordinator's socket, the TCP, the gripper open
    /// and the move to the start.
    fn header(&mut self, sync: &SyncTarget) {
        let (side, name) = (self.side, self.name());
        let (segments, end) = (self.arm.segments.len(), self.arm.end_s());
        self.line(format_args!(
            "# layered-depth: the {side} arm's program ({segments} segments, ends at t = {end:.3} s)."
        ));
        self.line(format_args!("# Poses: UR base frame, pen tip as TCP."));
        self.line(format_args!(
            "# Handshake: start `python -m ldcore.sync --port {}` on the PC at LD_SYNC_HOST (both",
            sync.port
        ));
        self.line(format_args!(
            "# controllers must reach it), then both programs; ld_sync(done, need) reports this arm's"
        ));
        self.line(format_args!(
            "# finished windows and waits until the other arm has finished `need` of its own."
        ));
        self.line(format_args!("def {name}():"));
        self.line(format_args!("  LD_SYNC_HOST = \"{}\"", sync.host));
        self.line(format_args!("  LD_SYNC_PORT = {}", sync.port));
        self.sync_function();
        self.line(format_args!(
            "  if not socket_open(LD_SYNC_HOST, LD_SYNC_PORT, \"ld\"):"
        ));
        self.line(format_args!(
            "    popup(str_cat(\"layered-depth: no handshake coordinator at \", LD_SYNC_HOST), error=True)"
        ));
        self.line(format_args!("    halt"));
        self.line(format_args!("  end"));
        let tcp = self.pa.model.geometry().dh6_from_tool0 * self.pa.tool0_from_tip;
        self.line(format_args!("  set_tcp({})", pose_str(&tcp)));
        self.line(format_args!(
            "  set_tool_digital_out(0, False)  # gripper open: no pen"
        ));
        let (q0, accel, v) = (self.arm.q0, self.accel, self.limits.velocity_rad_s[0] * 0.5);
        self.line(format_args!(
            "  movej({}, a={accel:.3}, v={v:.3})  # start: parked above the rack",
            joints_str(&q0)
        ));
    }

    /// `ld_sync(done, need)`: report this arm's count and wait for the other's.
    fn sync_function(&mut self) {
        let side = self.side.name();
        self.line(format_args!("  global ld_other = 0"));
        self.line(format_args!("  def ld_sync(done, need):"));
        self.line(format_args!(
            "    if need > ld_other:\n      socket_send_line(str_cat(\"{side} \", str_cat(to_str(done), str_cat(\" \", to_str(need)))), \"ld\")"
        ));
        self.line(format_args!("      while ld_other < need:"));
        self.line(format_args!(
            "        r = socket_read_ascii_float(1, \"ld\", 1.0)"
        ));
        self.line(format_args!("        if r[0] == 1 and r[1] > ld_other:"));
        self.line(format_args!("          ld_other = r[1]"));
        self.line(format_args!("        end"));
        self.line(format_args!("      end"));
        self.line(format_args!("    else:"));
        self.line(format_args!(
            "      socket_send_line(str_cat(\"{side} \", str_cat(to_str(done), \" 0\")), \"ld\")"
        ));
        self.line(format_args!("    end"));
        self.line(format_args!("  end"));
    }

    fn sync_call(&mut self, p: &SyncPoint) {
        self.line(format_args!("  ld_sync({}, {})", p.window, p.need));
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
        self.line(format_args!(
            "  # t = {:.3} s: {:?}",
            seg.t0_s, seg.activity
        ));
        self.sync_while(|p| p.segment == si && p.zone == 0);
        let Some(tp) = &seg.path else {
            self.line(format_args!(
                "  # (planned wait {:.3} s for the other arm: the handshake holds this arm)",
                seg.duration_s
            ));
            // a wait has one window; nothing more to sync inside it
            self.sync_while(|p| p.segment == si);
            return;
        };
        self.motion(si, seg, tp);
        self.gripper(&seg.activity);
    }

    /// The motion of segment `si`: `movel` through the pen-down waypoints, `movej` through
    /// the pen-up ones, the sync points inside it at the samples where their windows start.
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
                self.movel(&smp.q, smp.phase, r);
            } else {
                let r = if end { 0.0 } else { 0.002 };
                let accel = self.accel;
                self.line(format_args!(
                    "  movej({}, a={accel:.3}, v={vmax:.4}, r={r:.4})",
                    joints_str(&smp.q)
                ));
            }
            last_q = smp.q;
            last_tip = Some(tip);
            while let Some((_, p)) = inner.next_if(|(t, _)| *t <= t_k + 1e-12) {
                self.sync_call(&p);
            }
        }
        // any left (a window starting at the motion's very end)
        for (_, p) in inner {
            self.sync_call(&p);
        }
    }

    /// A `movel` to the pen tip at `q` at the phase's tip speed, blend radius `r` (m).
    fn movel(&mut self, q: &Joints, phase: Phase, r: f64) {
        let v = self.limits.tip_speed_m_s(phase);
        let tip = self.dh0_from_root * self.pa.model.tool0_pose_chain(q) * self.pa.tool0_from_tip;
        self.line(format_args!(
            "  movel({}, a={LIN_ACCEL_M_S2:.3}, v={v:.4}, r={r:.4})",
            pose_str(&tip)
        ));
    }

    /// The gripper after a pen is put back or picked.
    fn gripper(&mut self, activity: &Activity) {
        match *activity {
            Activity::Rack {
                step: RackStep::Place,
                color,
            } => self.line(format_args!(
                "  set_tool_digital_out(0, False)  # gripper open: pen {color} back in its slot"
            )),
            Activity::Rack {
                step: RackStep::Pick,
                color,
            } => self.line(format_args!(
                "  set_tool_digital_out(0, True)  # gripper closed: pen {color} held"
            )),
            _ => {}
        }
    }

    /// The report that this arm is done (if the other arm waits for it), the end.
    fn finish(mut self) -> String {
        self.sync_while(|_| true);
        let name = self.name();
        self.line(format_args!("  socket_close(\"ld\")"));
        self.line(format_args!("end"));
        self.line(format_args!("{name}()"));
        self.s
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

/// The URScript program of `side`'s arm in `timeline`, reaching the coordinator at `sync`.
pub fn program(
    placement: &Placement,
    timeline: &Timeline,
    side: Side,
    sync: &SyncTarget,
) -> String {
    let points = sync_points(timeline);
    let arm = timeline.arm(side);
    let mut prog = Program::new(placement, arm, side, &points[side]);
    prog.header(sync);
    for (si, seg) in arm.segments.iter().enumerate() {
        prog.segment(si, seg);
    }
    prog.finish()
}
