//! Each arm's program for a PC-side executor (`ldcore.cell`), from the verified timeline: an
//! ordered list of [`Step`]s that a controller runs one after the other, each motion ending at
//! rest.
//!
//! - Pen-up motions (travel, rack visits, retreats, home) become [`Step::Movej`] through the
//!   timed path's joint waypoints (collinear ones in joint space left out) at the highest
//!   joint speed the path uses.
//! - Pen-down parts of a stroke (descend, approach, draw, lift: one step per phase, since each
//!   has its own speed) become [`Step::Movel`] through pen-tip poses in the controller's base
//!   frame (DH frame 0, the pen tip as TCP), the polyline simplified to
//!   [`ProgramParams::tolerance_mm`] (Douglas–Peucker), so a straight descent or lift is one
//!   move. Each waypoint has its own blend radius, never more than 0.45 of its shorter
//!   neighbouring segment ([`crate::motion::blend_radius`], the rule of the URScript export
//!   too), and none at the step's end; each pose carries the planned joints there (`q`), and
//!   its rotation vector is the one nearest the pose before's
//!   ([`crate::motion::rotation_vector_near`]).
//! - A pick closes the gripper and a place opens it, each followed by a wait
//!   ([`Step::Grip`]), and the payload is set to match ([`Step::Payload`]: mass and centre of
//!   gravity, the rule the URScript export uses too).
//! - The handshake's sync points ([`crate::handshake`]) become [`Step::Done`] ("this arm has
//!   finished `windows` windows": only where the other arm waits for that count) and
//!   [`Step::Wait`] ("go on once the other arm has finished `need`"). Motions are cut at
//!   them, so the arm is at rest (no blend) at every boundary the other arm waits on.
//!
//! The executor releases the windows centrally: it runs an arm's steps in order, publishes a
//! `Done` once the step before it has finished, and holds an arm at a `Wait` until the other
//! arm has published that count. `ld-cli run` writes both arms' programs into the run folder
//! ([`crate::program_files`]); the executor runs those, never programs of its own making. The
//! Python side reads the JSON of [`ArmProgram`] into typed steps (`ldcore.cell.program`), one
//! class per [`Step`] kind with exactly its fields: a field added here must be added there.

use ld_kin::{JOINTS, Joints, Phase, Placement, Pose, Side, TimedPath};
use serde::Serialize;

use crate::handshake::{SyncPoint, sync_points};
use crate::motion::blend_radius;
use crate::motion::rotation_vector_near;
use crate::timeline::{Activity, ArmTimeline, RackStep, Segment, Timeline};

/// Parameters of the programs.
#[derive(Debug, Clone, PartialEq)]
pub struct ProgramParams {
    /// Largest distance of the pen-tip path from the simplified polyline (mm).
    pub tolerance_mm: f64,
    /// Largest joint-space distance of a travel path from its kept waypoints (rad).
    pub joint_tolerance_rad: f64,
    /// Payload without a pen: gripper and holder (kg).
    pub tool_mass_kg: f64,
    /// Mass of a pen (kg).
    pub pen_mass_kg: f64,
    /// Largest blend radius between pen-down waypoints (m).
    pub blend_m: f64,
    /// Linear acceleration of pen-down moves (m/s²).
    pub linear_accel_m_s2: f64,
}

impl Default for ProgramParams {
    fn default() -> Self {
        Self {
            tolerance_mm: 0.1,
            joint_tolerance_rad: 1e-3,
            tool_mass_kg: 0.8,
            pen_mass_kg: 0.02,
            blend_m: 0.0005,
            linear_accel_m_s2: 0.5,
        }
    }
}

impl ProgramParams {
    /// Checks the parameters a caller may set: both tolerances positive.
    pub fn validate(&self) -> crate::error::Result<()> {
        ld_kin::check::positive("tolerance_mm", self.tolerance_mm)?;
        ld_kin::check::positive("joint_tolerance_rad", self.joint_tolerance_rad)?;
        Ok(())
    }

    /// The payload the controller must be told (kg): the tool, and the pen when the gripper
    /// holds one. The one rule for both the executor's programs and the URScript export.
    pub fn payload_kg(&self, holding_pen: bool) -> f64 {
        self.tool_mass_kg + if holding_pen { self.pen_mass_kg } else { 0.0 }
    }
}

/// The payload's centre of gravity in the tool flange frame (m), an estimate: halfway along
/// the TCP's offset from the flange (the gripper and holder lie between the flange and the
/// pen tip; nothing in the cell file gives their mass distribution).
pub fn payload_cog_m(tcp: &Pose) -> [f64; 3] {
    let t = tcp.translation.vector * 0.5;
    [t.x, t.y, t.z]
}

/// A pose as the controller takes it: position (m) and rotation vector (rad).
pub type UrPose = [f64; 6];

/// One step of an arm's program.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Step {
    /// Joint move through `q` (the last one reached at rest).
    Movej {
        /// Joint waypoints (rad), the start state left out.
        q: Vec<Joints>,
        /// Joint speed (rad/s).
        speed_rad_s: f64,
        /// Joint acceleration (rad/s²).
        accel_rad_s2: f64,
        /// Planned start and end (s from the start of the run).
        t0_s: f64,
        /// Planned end (s).
        t1_s: f64,
        /// The timeline segment.
        segment: usize,
        /// Its activity (`travel`, `rack_to_slot`, …).
        activity: &'static str,
        /// The stroke a travel leads to.
        stroke: Option<usize>,
    },
    /// Linear pen-tip move through `poses` (base frame, pen tip as TCP).
    Movel {
        /// Pen-tip poses, the start left out.
        poses: Vec<UrPose>,
        /// The planned joints (rad) at each pose: where the arm is when it stands there (the
        /// verified trajectory's state; what a recovery retraces and a position check
        /// compares with).
        q: Vec<Joints>,
        /// Blend radius at each pose (m; 0 at the last).
        blend_m: Vec<f64>,
        /// Pen-tip speed (m/s).
        speed_m_s: f64,
        /// Linear acceleration (m/s²).
        accel_m_s2: f64,
        /// `descend`, `approach`, `draw` or `lift`.
        phase: &'static str,
        /// Planned start (s).
        t0_s: f64,
        /// Planned end (s).
        t1_s: f64,
        /// The timeline segment.
        segment: usize,
        /// Its activity.
        activity: &'static str,
        /// The stroke drawn (or the rack step's none).
        stroke: Option<usize>,
    },
    /// Close (pick) or open (place) the gripper, then wait.
    Grip {
        /// `true`: close.
        close: bool,
        /// Wait after the command (s).
        wait_s: f64,
        /// The pen (colour index).
        color: usize,
    },
    /// Set the payload.
    Payload {
        /// Mass (kg).
        mass_kg: f64,
        /// Centre of gravity in the tool flange frame (m): [`payload_cog_m`], the one rule of
        /// the executor's programs and the URScript export.
        cog_m: [f64; 3],
    },
    /// The arm has finished `windows` windows (the other arm waits for this count).
    Done {
        /// Count of finished windows.
        windows: usize,
        /// Planned time (s).
        t_s: f64,
    },
    /// Hold until the other arm has finished `need` windows.
    Wait {
        /// Count of the other arm's windows.
        need: usize,
        /// Planned time (s).
        t_s: f64,
    },
}

/// One arm's program.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ArmProgram {
    /// `left` or `right`.
    pub side: &'static str,
    /// TCP (the pen tip) in the flange frame, to set on the controller.
    pub tcp: UrPose,
    /// Joint state at the start (rad).
    pub start_q: Joints,
    /// Pen-tip pose at the start in the base frame (our forward kinematics).
    pub start_pose: UrPose,
    /// The arm's number of windows.
    pub windows: usize,
    /// Planned end (s).
    pub end_s: f64,
    /// The steps.
    pub steps: Vec<Step>,
}

/// Name of a timeline activity, as the bindings give it.
pub fn activity_name(a: &Activity) -> &'static str {
    match a {
        Activity::Wait => "wait",
        Activity::Rack { step, .. } => match step {
            RackStep::ToSlot => "rack_to_slot",
            RackStep::Place => "rack_place",
            RackStep::Pick => "rack_pick",
            RackStep::Lift => "rack_lift",
        },
        Activity::Travel { .. } => "travel",
        Activity::Stroke { .. } => "stroke",
        Activity::Retreat => "retreat",
        Activity::Home => "home",
    }
}

fn phase_name(p: Phase) -> &'static str {
    match p {
        Phase::Travel => "travel",
        Phase::Descend => "descend",
        Phase::Approach => "approach",
        Phase::Draw => "draw",
        Phase::Lift => "lift",
    }
}

fn ur_pose(p: &Pose) -> UrPose {
    ur_pose_near(p, None)
}

/// [`ur_pose`] with the rotation vector nearest `prev` of those naming the rotation
/// ([`rotation_vector_near`]).
fn ur_pose_near(p: &Pose, prev: Option<[f64; 3]>) -> UrPose {
    let t = p.translation.vector;
    let r = rotation_vector_near(&p.rotation, prev);
    [t.x, t.y, t.z, r[0], r[1], r[2]]
}

/// Distance of `p` from the segment `a`–`b` (any dimension).
pub fn segment_distance(p: &[f64], a: &[f64], b: &[f64]) -> f64 {
    let ab: Vec<f64> = a.iter().zip(b).map(|(x, y)| y - x).collect();
    let ap: Vec<f64> = a.iter().zip(p).map(|(x, y)| y - x).collect();
    let len2: f64 = ab.iter().map(|x| x * x).sum();
    let s = if len2 > 0.0 {
        (ab.iter().zip(&ap).map(|(x, y)| x * y).sum::<f64>() / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ab.iter()
        .zip(&ap)
        .map(|(d, q)| (q - s * d).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// Indices of the points kept by Douglas–Peucker at `tol` (the first and last always).
pub fn simplify(points: &[Vec<f64>], tol: f64) -> Vec<usize> {
    if points.len() <= 2 {
        return (0..points.len()).collect();
    }
    let mut keep = vec![false; points.len()];
    keep[0] = true;
    keep[points.len() - 1] = true;
    let mut stack = vec![(0, points.len() - 1)];
    while let Some((a, b)) = stack.pop() {
        let mut worst = (0.0, a);
        for k in a + 1..b {
            let d = segment_distance(&points[k], &points[a], &points[b]);
            if d > worst.0 {
                worst = (d, k);
            }
        }
        if worst.0 > tol {
            keep[worst.1] = true;
            stack.push((a, worst.1));
            stack.push((worst.1, b));
        }
    }
    (0..points.len()).filter(|&k| keep[k]).collect()
}

/// Orientation weight in the pen-down simplification (m per rad): 1 mrad counts as 0.1 mm.
const ROTATION_WEIGHT_M_RAD: f64 = 0.1;

/// Tolerance on planned times (s).
const EPS_S: f64 = 1e-12;

struct Builder<'a> {
    params: &'a ProgramParams,
    placement: &'a Placement,
    side: Side,
    dh0_from_root: Pose,
    steps: Vec<Step>,
    last_need: usize,
    /// The payload's centre of gravity ([`payload_cog_m`] of the TCP).
    cog_m: [f64; 3],
    /// The rotation vector of the last pose written.
    rvec: Option<[f64; 3]>,
}

impl Builder<'_> {
    fn tip_pose(&self, q: &Joints) -> Pose {
        let pa = self.placement.arm(self.side);
        self.dh0_from_root * pa.model.tool0_pose_chain(q) * pa.tool0_from_tip
    }

    fn sync(&mut self, p: &SyncPoint, t_s: f64) {
        if p.report {
            self.steps.push(Step::Done {
                windows: p.window,
                t_s,
            });
        }
        if p.need > self.last_need {
            self.steps.push(Step::Wait { need: p.need, t_s });
            self.last_need = p.need;
        }
    }

    /// Samples `a..=b` of `tp` (all of one phase after `a`) as one step.
    fn piece(&mut self, si: usize, seg: &Segment, tp: &TimedPath, a: usize, b: usize) {
        let samples = &tp.path.samples[a..=b];
        let phase = samples[samples.len() - 1].phase;
        let (t0_s, t1_s) = (seg.t0_s + tp.times_s[a], seg.t0_s + tp.times_s[b]);
        let activity = activity_name(&seg.activity);
        let stroke = seg.activity.stroke();
        let limits = self.placement.timing_limits(self.side);
        if phase == Phase::Travel {
            let pts: Vec<Vec<f64>> = samples.iter().map(|s| s.q.to_vec()).collect();
            let keep = simplify(&pts, self.params.joint_tolerance_rad);
            let mut vmax: f64 = 0.0;
            for k in a + 1..=b {
                let dt = tp.times_s[k] - tp.times_s[k - 1];
                if dt > 0.0 {
                    for j in 0..JOINTS {
                        let dq = tp.path.samples[k].q[j] - tp.path.samples[k - 1].q[j];
                        vmax = vmax.max(dq.abs() / dt);
                    }
                }
            }
            let accel = limits
                .accel_rad_s2
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min);
            self.steps.push(Step::Movej {
                q: keep[1..].iter().map(|&k| samples[k].q).collect(),
                speed_rad_s: vmax.max(0.01),
                accel_rad_s2: accel,
                t0_s,
                t1_s,
                segment: si,
                activity,
                stroke,
            });
            return;
        }
        // rotation vectors kept continuous from one pose to the next (and from step to step)
        let poses: Vec<UrPose> = samples
            .iter()
            .map(|s| {
                let p = ur_pose_near(&self.tip_pose(&s.q), self.rvec);
                self.rvec = Some([p[3], p[4], p[5]]);
                p
            })
            .collect();
        let pts: Vec<Vec<f64>> = poses
            .iter()
            .map(|p| {
                let mut v = p[..3].to_vec();
                v.extend(p[3..].iter().map(|r| r * ROTATION_WEIGHT_M_RAD));
                v
            })
            .collect();
        let keep = simplify(&pts, self.params.tolerance_mm * 1e-3);
        let kept: Vec<UrPose> = keep.iter().map(|&k| poses[k]).collect();
        let kept_q: Vec<Joints> = keep[1..].iter().map(|&k| samples[k].q).collect();
        let len = |i: usize| -> f64 {
            (0..3)
                .map(|c| (kept[i + 1][c] - kept[i][c]).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        let blend_m = (1..kept.len())
            .map(|i| {
                if i + 1 == kept.len() {
                    0.0
                } else {
                    blend_radius(self.params.blend_m, len(i - 1), len(i))
                }
            })
            .collect();
        self.steps.push(Step::Movel {
            poses: kept[1..].to_vec(),
            q: kept_q,
            blend_m,
            speed_m_s: limits.tip_speed_m_s(phase),
            accel_m_s2: self.params.linear_accel_m_s2,
            phase: phase_name(phase),
            t0_s,
            t1_s,
            segment: si,
            activity,
            stroke,
        });
    }

    /// A motion, cut at phase changes and at the sync points inside it.
    fn motion(&mut self, si: usize, seg: &Segment, tp: &TimedPath, inner: &[(f64, SyncPoint)]) {
        let samples = &tp.path.samples;
        let n = samples.len();
        let mut inner = inner.iter().peekable();
        let mut start = 0;
        for k in 1..n {
            let end = k + 1 == n;
            let phase_change = samples
                .get(k + 1)
                .is_some_and(|s| s.phase != samples[k].phase);
            let t_k = tp.times_s[k];
            let sync_here = inner.peek().is_some_and(|(t, _)| *t <= t_k + EPS_S);
            if !(end || phase_change || sync_here) {
                continue;
            }
            self.piece(si, seg, tp, start, k);
            start = k;
            while let Some((_, p)) = inner.next_if(|(t, _)| *t <= t_k + EPS_S) {
                self.sync(p, seg.t0_s + t_k);
            }
        }
        for (_, p) in inner {
            self.sync(p, seg.t1_s());
        }
    }

    fn gripper(&mut self, activity: &Activity) {
        let (close, color) = match *activity {
            Activity::Rack {
                step: RackStep::Place,
                color,
            } => (false, color),
            Activity::Rack {
                step: RackStep::Pick,
                color,
            } => (true, color),
            _ => return,
        };
        self.steps.push(Step::Grip {
            close,
            wait_s: crate::moves::GRIP_S,
            color,
        });
        self.steps.push(Step::Payload {
            mass_kg: self.params.payload_kg(close),
            cog_m: self.cog_m,
        });
    }
}

/// The program of `side`'s arm in `timeline`.
pub fn arm_program(
    placement: &Placement,
    timeline: &Timeline,
    side: Side,
    params: &ProgramParams,
) -> ArmProgram {
    let points = sync_points(timeline);
    let points = &points[side];
    let arm: &ArmTimeline = timeline.arm(side);
    let pa = placement.arm(side);
    let geometry = pa.model.geometry();
    let tcp = geometry.dh6_from_tool0 * pa.tool0_from_tip;
    let cog_m = payload_cog_m(&tcp);
    let mut b = Builder {
        params,
        placement,
        side,
        dh0_from_root: geometry.root_from_dh0.inverse(),
        steps: vec![Step::Payload {
            mass_kg: params.payload_kg(false),
            cog_m,
        }],
        last_need: 0,
        cog_m,
        rvec: None,
    };
    let mut next = 0;
    for (si, seg) in arm.segments.iter().enumerate() {
        let mine: Vec<&SyncPoint> = points[next..]
            .iter()
            .take_while(|p| p.segment == si)
            .collect();
        next += mine.len();
        let mut inner = Vec::new();
        for p in mine {
            let t = seg.zones.get(p.zone).map_or(0.0, |z| z.t0_s);
            if t <= EPS_S || seg.path.is_none() {
                b.sync(p, seg.t0_s + t);
            } else {
                inner.push((t, *p));
            }
        }
        if let Some(tp) = &seg.path {
            b.motion(si, seg, tp, &inner);
            b.gripper(&seg.activity);
        }
    }
    for p in &points[next..] {
        b.sync(p, arm.end_s());
    }
    let start_pose = ur_pose(&b.tip_pose(&arm.q0));
    ArmProgram {
        side: side.name(),
        tcp: ur_pose(&tcp),
        start_q: arm.q0,
        start_pose,
        windows: crate::handshake::windows(arm).len(),
        end_s: arm.end_s(),
        steps: b.steps,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::handshake::windows;
    use crate::testing;

    #[test]
    fn simplification_keeps_every_point_within_the_tolerance() {
        // a wiggly curve sampled every 0.2 mm
        let pts: Vec<Vec<f64>> = (0..500)
            .map(|i| {
                let x = i as f64 * 2e-4;
                vec![x, 0.003 * (x * 200.0).sin(), 0.0]
            })
            .collect();
        let tol = 1e-4;
        let keep = simplify(&pts, tol);
        assert!(keep.len() < pts.len() / 4, "{} kept", keep.len());
        assert_eq!(keep[0], 0);
        assert_eq!(keep.last().copied(), Some(pts.len() - 1));
        for (w, pair) in keep.windows(2).enumerate() {
            for p in &pts[pair[0]..=pair[1]] {
                let d = segment_distance(p, &pts[pair[0]], &pts[pair[1]]);
                assert!(d <= tol, "point {w}: {d} m off");
            }
        }
        // a straight line is one segment
        let line: Vec<Vec<f64>> = (0..50).map(|i| vec![0.0, 0.0, i as f64 * 1e-3]).collect();
        assert_eq!(simplify(&line, tol), vec![0, 49]);
    }

    /// Largest distance (m) of the planned pen-tip samples of a `Movel` step from the
    /// polyline it moves along (from where the step starts).
    fn largest_deviation_m(
        placement: &Placement,
        arm: &ArmTimeline,
        side: Side,
        step: &Step,
    ) -> f64 {
        let Step::Movel {
            poses,
            segment,
            t0_s,
            t1_s,
            ..
        } = step
        else {
            return 0.0;
        };
        let seg = &arm.segments[*segment];
        let Some(tp) = &seg.path else {
            return f64::INFINITY;
        };
        let dh0_from_root = placement.arm(side).model.geometry().root_from_dh0.inverse();
        let pa = placement.arm(side);
        let tip = |q: &Joints| {
            ur_pose(&(dh0_from_root * pa.model.tool0_pose_chain(q) * pa.tool0_from_tip))
        };
        let inside: Vec<UrPose> = tp
            .path
            .samples
            .iter()
            .zip(&tp.times_s)
            .filter(|(_, t)| seg.t0_s + **t >= t0_s - 1e-9 && seg.t0_s + **t <= t1_s + 1e-9)
            .map(|(s, _)| tip(&s.q))
            .collect();
        let Some(first) = inside.first() else {
            return f64::INFINITY;
        };
        let mut line = vec![*first];
        line.extend(poses.iter().copied());
        inside
            .iter()
            .map(|p| {
                line.windows(2)
                    .map(|w| segment_distance(&p[..3], &w[0][..3], &w[1][..3]))
                    .fold(f64::INFINITY, f64::min)
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn every_stroke_is_drawn_once_within_tolerance_and_every_awaited_count_is_reported() {
        let (plan, placement) = (testing::plan(), testing::placement());
        let schedule = crate::schedule(
            plan,
            placement,
            &crate::SchedParams::for_placement(placement),
            &crate::scheduler::Overrides::default(),
        )
        .expect("schedule");
        let params = ProgramParams::default();
        // runs of draw steps per stroke (a stroke is cut where a window starts)
        let mut drawn = vec![0usize; plan.strokes.len()];
        let points = sync_points(&schedule.timeline);
        let mut worst_m: f64 = 0.0;
        for side in Side::BOTH {
            let prog = arm_program(placement, &schedule.timeline, side, &params);
            let arm = schedule.timeline.arm(side);
            assert_eq!(prog.windows, windows(arm).len());
            let mut dones = Vec::new();
            let mut last_wait = 0;
            let mut last_t = 0.0;
            let mut last_drawn = None;
            for step in &prog.steps {
                match step {
                    Step::Movel {
                        poses,
                        phase,
                        stroke,
                        t0_s,
                        t1_s,
                        blend_m,
                        ..
                    } => {
                        assert_eq!(poses.len(), blend_m.len());
                        assert_eq!(blend_m.last().copied(), Some(0.0), "stops at its end");
                        assert!(*t0_s >= last_t - 1e-9 && t1_s >= t0_s);
                        last_t = *t1_s;
                        if *phase == "draw" && last_drawn != *stroke {
                            drawn[stroke.expect("a stroke")] += 1;
                            last_drawn = *stroke;
                        }
                        worst_m = worst_m.max(largest_deviation_m(placement, arm, side, step));
                    }
                    Step::Movej { t0_s, t1_s, q, .. } => {
                        assert!(!q.is_empty());
                        assert!(*t0_s >= last_t - 1e-9 && t1_s >= t0_s);
                        last_t = *t1_s;
                    }
                    Step::Done { windows, .. } => dones.push(*windows),
                    Step::Wait { need, .. } => {
                        assert!(*need > last_wait, "waits only grow");
                        last_wait = *need;
                    }
                    Step::Grip { .. } | Step::Payload { .. } => {}
                }
            }
            // every count the other arm waits for is reported, in order
            let awaited: Vec<usize> = points[side]
                .iter()
                .filter(|p| p.report)
                .map(|p| p.window)
                .collect();
            assert_eq!(dones, awaited, "{side}");
            for p in &points[side.other()] {
                if p.need > 0 {
                    assert!(dones.contains(&p.need), "{side} never reports {}", p.need);
                }
            }
        }
        assert!(drawn.iter().all(|&n| n == 1), "{drawn:?}");
        assert!(
            worst_m <= params.tolerance_mm * 1e-3 + 1e-9,
            "{} mm off the planned path",
            worst_m * 1e3
        );
    }

    #[test]
    fn every_pose_carries_its_joints_and_every_payload_the_one_centre_of_gravity() {
        let (plan, placement) = (testing::plan(), testing::placement());
        let mut params = crate::RunParams::for_placement(placement);
        params.single_arm = false;
        let run = crate::run(plan, placement, &params).expect("run");
        for side in Side::BOTH {
            let prog = arm_program(placement, &run.schedule.timeline, side, &Default::default());
            let pa = placement.arm(side);
            let geometry = pa.model.geometry();
            let dh0_from_root = geometry.root_from_dh0.inverse();
            let cog = payload_cog_m(&(geometry.dh6_from_tool0 * pa.tool0_from_tip));
            let (mut poses_seen, mut payloads) = (0, 0);
            for step in &prog.steps {
                match step {
                    Step::Movel { poses, q, .. } => {
                        assert_eq!(poses.len(), q.len(), "{side}");
                        for (p, q) in poses.iter().zip(q) {
                            let tip = ur_pose(
                                &(dh0_from_root * pa.model.tool0_pose_chain(q) * pa.tool0_from_tip),
                            );
                            let d = (0..3).map(|k| (tip[k] - p[k]).powi(2)).sum::<f64>().sqrt();
                            assert!(d < 1e-9, "{side}: {d} m between a pose and its joints");
                            poses_seen += 1;
                        }
                    }
                    Step::Payload { cog_m, .. } => {
                        assert_eq!(*cog_m, cog, "{side}");
                        payloads += 1;
                    }
                    _ => {}
                }
            }
            assert!(poses_seen > 10 && payloads > 1, "{side}");
            assert!(
                cog[2] > 0.0,
                "{side}: the centre of gravity past the flange"
            );
        }
    }
}
