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

use ld_kin::{Joints, Phase, Placement, Pose, Side};
use nalgebra::Point3;

use crate::handshake::{SyncPoint, sync_points};
use crate::timeline::{Activity, RackStep, Timeline};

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

fn sync_call(s: &mut String, p: &SyncPoint) {
    let _ = writeln!(s, "  ld_sync({}, {})", p.window, p.need);
}

/// The URScript program of `side`'s arm in `timeline`, reaching the coordinator at `sync`.
pub fn program(
    placement: &Placement,
    timeline: &Timeline,
    side: Side,
    sync: &SyncTarget,
) -> String {
    let arm = timeline.arm(side);
    let points = sync_points(timeline);
    let points = &points[side.index()];
    let mut next_point = 0;
    let pa = placement.arm(side);
    let model = &pa.model;
    let g = model.geometry();
    let dh0_from_root = g.root_from_dh0.inverse();
    let tcp = g.dh6_from_tool0 * pa.tool0_from_tip;
    let limits = placement.timing_limits(side);
    let accel = limits
        .accel_rad_s2
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    let lin_accel = 0.5; // m/s², gentle for a pen
    let name = format!("{}_drawing", side.name());
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# layered-depth: the {side} arm's program ({} segments, ends at t = {:.3} s).",
        arm.segments.len(),
        arm.end_s()
    );
    let _ = writeln!(s, "# Poses: UR base frame, pen tip as TCP.");
    let _ = writeln!(
        s,
        "# Handshake: start `python -m ldcore.sync --port {}` on the PC at LD_SYNC_HOST (both",
        sync.port
    );
    let _ = writeln!(
        s,
        "# controllers must reach it), then both programs; ld_sync(done, need) reports this arm's"
    );
    let _ = writeln!(
        s,
        "# finished windows and waits until the other arm has finished `need` of its own."
    );
    let _ = writeln!(s, "def {name}():");
    let _ = writeln!(s, "  LD_SYNC_HOST = \"{}\"", sync.host);
    let _ = writeln!(s, "  LD_SYNC_PORT = {}", sync.port);
    let _ = writeln!(s, "  global ld_other = 0");
    let _ = writeln!(s, "  def ld_sync(done, need):");
    let _ = writeln!(
        s,
        "    if need > ld_other:\n      socket_send_line(str_cat(\"{} \", str_cat(to_str(done), str_cat(\" \", to_str(need)))), \"ld\")",
        side.name()
    );
    let _ = writeln!(s, "      while ld_other < need:");
    let _ = writeln!(s, "        r = socket_read_ascii_float(1, \"ld\", 1.0)");
    let _ = writeln!(s, "        if r[0] == 1 and r[1] > ld_other:");
    let _ = writeln!(s, "          ld_other = r[1]");
    let _ = writeln!(s, "        end");
    let _ = writeln!(s, "      end");
    let _ = writeln!(s, "    else:");
    let _ = writeln!(
        s,
        "      socket_send_line(str_cat(\"{} \", str_cat(to_str(done), \" 0\")), \"ld\")",
        side.name()
    );
    let _ = writeln!(s, "    end");
    let _ = writeln!(s, "  end");
    let _ = writeln!(
        s,
        "  if not socket_open(LD_SYNC_HOST, LD_SYNC_PORT, \"ld\"):"
    );
    let _ = writeln!(
        s,
        "    popup(str_cat(\"layered-depth: no handshake coordinator at \", LD_SYNC_HOST), error=True)"
    );
    let _ = writeln!(s, "    halt");
    let _ = writeln!(s, "  end");
    let _ = writeln!(s, "  set_tcp({})", pose_str(&tcp));
    let _ = writeln!(
        s,
        "  set_tool_digital_out(0, False)  # gripper open: no pen"
    );
    let _ = writeln!(
        s,
        "  movej({}, a={accel:.3}, v={:.3})  # start: parked above the rack",
        joints_str(&arm.q0),
        limits.velocity_rad_s[0] * 0.5
    );
    let tip_pose =
        |q: &Joints| -> Pose { dh0_from_root * model.tool0_pose_chain(q) * pa.tool0_from_tip };
    for (si, seg) in arm.segments.iter().enumerate() {
        let _ = writeln!(s, "  # t = {:.3} s: {:?}", seg.t0_s, seg.activity);
        // the sync point of the segment's first window
        while let Some(p) = points
            .get(next_point)
            .filter(|p| p.segment == si && p.zone == 0)
        {
            sync_call(&mut s, p);
            next_point += 1;
        }
        let Some(tp) = &seg.path else {
            let _ = writeln!(
                s,
                "  # (planned wait {:.3} s for the other arm: the handshake holds this arm)",
                seg.duration_s
            );
            // a wait has one window; nothing more to sync inside it
            while let Some(p) = points.get(next_point).filter(|p| p.segment == si) {
                sync_call(&mut s, p);
                next_point += 1;
            }
            continue;
        };
        // sync points inside the motion: at the samples where their windows start
        let inner: Vec<(f64, SyncPoint)> = points[next_point..]
            .iter()
            .take_while(|p| p.segment == si)
            .filter_map(|p| seg.zones.get(p.zone).map(|z| (z.t0_s, *p)))
            .collect();
        next_point += inner.len();
        let mut inner = inner.into_iter().peekable();
        let samples = &tp.path.samples;
        let n = samples.len();
        // highest joint speed of this motion
        let mut vmax: f64 = 0.0;
        for k in 1..n {
            let dt = tp.times_s[k] - tp.times_s[k - 1];
            if dt > 0.0 {
                for j in 0..6 {
                    vmax = vmax.max((samples[k].q[j] - samples[k - 1].q[j]).abs() / dt);
                }
            }
        }
        let vmax = vmax.max(0.01);
        let mut last_q = samples.first().map(|x| x.q).unwrap_or(arm.q0);
        let mut last_tip: Option<Point3<f64>> = None;
        for (k, smp) in samples.iter().enumerate().skip(1) {
            let end = k + 1 == n;
            let cartesian = !matches!(smp.phase, Phase::Travel);
            let tip = Point3::from(smp.tip_world_m);
            let moved_mm = last_tip.map_or(f64::INFINITY, |l| (tip - l).norm() * 1e3);
            let dq = (0..6)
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
            let r = if end || phase_change { 0.0 } else { 0.0005 };
            if cartesian {
                let v = limits.tip_speed_m_s(smp.phase);
                let _ = writeln!(
                    s,
                    "  movel({}, a={lin_accel:.3}, v={v:.4}, r={r:.4})",
                    pose_str(&tip_pose(&smp.q))
                );
            } else {
                let r = if end { 0.0 } else { 0.002 };
                let _ = writeln!(
                    s,
                    "  movej({}, a={accel:.3}, v={vmax:.4}, r={r:.4})",
                    joints_str(&smp.q)
                );
            }
            last_q = smp.q;
            last_tip = Some(tip);
            while let Some((_, p)) = inner.next_if(|(t, _)| *t <= t_k + 1e-12) {
                sync_call(&mut s, &p);
            }
        }
        // any left (a window starting at the motion's very end)
        for (_, p) in inner {
            sync_call(&mut s, &p);
        }
        match seg.activity {
            Activity::Rack {
                step: RackStep::Place,
                color,
            } => {
                let _ = writeln!(
                    s,
                    "  set_tool_digital_out(0, False)  # gripper open: pen {color} back in its slot"
                );
            }
            Activity::Rack {
                step: RackStep::Pick,
                color,
            } => {
                let _ = writeln!(
                    s,
                    "  set_tool_digital_out(0, True)  # gripper closed: pen {color} held"
                );
            }
            _ => {}
        }
    }
    // the report that this arm is done, if the other arm waits for it
    for p in &points[next_point..] {
        sync_call(&mut s, p);
    }
    let _ = writeln!(s, "  socket_close(\"ld\")");
    let _ = writeln!(s, "end");
    let _ = writeln!(s, "{name}()");
    s
}
