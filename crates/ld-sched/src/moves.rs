//! The motions of one arm, planned with ld-kin and timed: pen changes at its own rack (never
//! into the other half), travel, strokes, retreats and the way home. Each motion carries the
//! zones its body sweeps ([`crate::zones`]), measured with the capsule model
//! ([`crate::body`]) in windows of at most [`ZONE_WINDOW_S`].

use ld_kin::{JOINTS, Joints, Motion, PathSample, Phase, Placement, Pose, Side, TimedPath};
use nalgebra::{Point3, Vector3};

use crate::body::ArmBody;
use crate::capsules::{Capsule, Cuboid};
use crate::error::{Result, SchedError};
use crate::timeline::{Activity, RackStep};
use crate::verify::TABLE_MARGIN_MM;
use crate::zones::{Cuts, Zone};

/// Longest time window of one zone of a motion (s): a long move is reserved piece by piece.
pub const ZONE_WINDOW_S: f64 = 0.25;

/// Largest joint change within one zone of a motion (rad): 0.05 rad moves a point 0.9 m from
/// the axis by 45 mm, so a fast move's zones stay about as tight as a slow one's.
pub const ZONE_WINDOW_RAD: f64 = 0.03;

/// Where an arm starts and ends the run, out of the other arm's way: the pen tip above slot 0
/// of its rack, at the pen-change height (the joint state nearest to its home).
pub fn park_state(placement: &Placement, side: Side) -> Result<Joints> {
    let c = placement.cell();
    let h = placement.arm(side).config.rack.lift_mm + c.pen.hover_mm;
    let above = placement
        .world_from_tip_at_rack(side, 0, h)
        .map_err(|e| SchedError::kin(format!("{side} arm, parking place"), e))?;
    placement
        .ik_tip(side, &above, &placement.arm(side).home)
        .map_err(|e| SchedError::kin(format!("{side} arm, parking place above its rack"), e))
}

/// Joint change between the samples at which a motion's zones are measured (rad). A zone's
/// boxes hold every measured state of its window, and so (boxes are convex) the chords
/// between consecutive states; a link point strays from its chord by at most r·θ²/8 — under
/// 1 mm for θ = 0.05 rad (this step plus the path's own sample spacing) at r = 1 m, and
/// under 2 mm with all six joints each moving that much: inside the
/// [`crate::scheduler::SAMPLE_TOLERANCE_MM`] the scheduler's clearance adds to the arm
/// margin.
pub const ZONE_STEP_RAD: f64 = 0.03;

/// How far a joint may turn back between the samples at which a motion's zones are measured
/// (rad): the chord argument of [`ZONE_STEP_RAD`] holds for joints that turn one way, and a
/// path that goes out and comes back (a pen going down to the paper and up again, a curved
/// stroke) is measured where a joint has come back this much from its furthest since the last
/// measured sample, so that the states in between stay within 2 mm of the chords at 1 m.
pub const ZONE_TURN_RAD: f64 = 0.002;

/// How much nearer than it stands a retreat's path may measure (m): the path's first window
/// holds the pose the arm stands in, measured again from the path's first sample, and may
/// come out nearer by a rounding error (1e-16 m).
pub const ROUNDING_M: f64 = 1e-9;

/// Room a pen-up move leaves to each joint's limits at its end when it can (rad).
pub const LIMIT_ROOM_RAD: f64 = 1.0;

/// The samples of a path at which the arm's body is measured, with their indices: the first,
/// the last, and every one where some joint has moved at least [`ZONE_STEP_RAD`] since the
/// last one measured, or has come back [`ZONE_TURN_RAD`] from the furthest it went since.
fn measured(samples: &[PathSample]) -> impl Iterator<Item = (usize, &PathSample)> {
    let n = samples.len();
    let mut last: Option<Joints> = None;
    // per joint, the furthest it has moved from the last measured state
    let mut furthest = [0.0f64; JOINTS];
    samples.iter().enumerate().filter(move |(k, s)| {
        let due = match &last {
            None => true,
            Some(l) => {
                let mut due = k + 1 == n;
                for j in 0..JOINTS {
                    let d = (s.q[j] - l[j]).abs();
                    due |= d >= ZONE_STEP_RAD || furthest[j] - d >= ZONE_TURN_RAD;
                    furthest[j] = furthest[j].max(d);
                }
                due
            }
        };
        if due {
            last = Some(s.q);
            furthest = [0.0; JOINTS];
        }
        due
    })
}

/// A planned, timed motion with the zones it sweeps.
#[derive(Debug, Clone)]
pub struct PlannedMove {
    /// What it is.
    pub activity: Activity,
    /// The timed path.
    pub timed: TimedPath,
    /// The volumes the body sweeps, window by window (times from the start of the motion).
    pub zones: Vec<Zone>,
    /// Time the arm stands still at the end (s): [`GRIP_S`] after a pick or a place, while
    /// the gripper closes or opens; 0 otherwise.
    pub hold_s: f64,
}

/// Time the gripper takes to close on a pen or open (s): the arm stands in the slot this long
/// after a pick or a place. The schedule holds it, the executor's programs wait it
/// ([`crate::program::Step::Grip`]) and the URScript programs `sleep` it, so plan time and
/// real time agree.
pub const GRIP_S: f64 = 0.5;

impl PlannedMove {
    /// The motion's duration and the hold after it (s).
    pub fn duration_s(&self) -> f64 {
        self.timed.duration_s() + self.hold_s
    }
}

/// Plans the motions of one arm, keeping its state (joints, pen held).
#[derive(Debug)]
pub struct ArmPlanner<'a> {
    placement: &'a Placement,
    /// Which arm.
    pub side: Side,
    body: ArmBody,
    canvas_from_world: Pose,
    canvas_px: [f64; 2],
    /// Current joint state.
    pub q: Joints,
    /// The colour of the pen held, if any.
    pub holding: Option<usize>,
    caps: Vec<Capsule>,
    boxes: Vec<Cuboid>,
    cuts: Cuts,
}

impl<'a> ArmPlanner<'a> {
    /// Starts parked ([`park_state`]) with no pen.
    pub fn new(placement: &'a Placement, side: Side, canvas_px: [f64; 2]) -> Result<Self> {
        let q = park_state(placement, side)?;
        let mut body = ArmBody::new(placement, side);
        let caps = body.capsules(placement, &q);
        let n_boxes = body.boxes.len();
        Ok(Self {
            placement,
            side,
            body,
            canvas_from_world: placement.world_from_canvas().inverse(),
            canvas_px,
            q,
            holding: None,
            cuts: Cuts::for_capsules(&caps).with_boxes(n_boxes),
            boxes: Vec::with_capacity(n_boxes),
            caps,
        })
    }

    fn ctx(&self, what: &str) -> String {
        format!("{} arm, {what}", self.side)
    }

    /// The zone of the body standing still at `q` over `t0_s..t1_s`.
    pub fn zone_at(&mut self, q: &Joints, t0_s: f64, t1_s: f64) -> Zone {
        self.measure(q);
        Zone::of_shapes(&self.cuts, &self.caps, &self.boxes, t0_s, t1_s)
    }

    /// The body's shapes at `q` into `caps` and `boxes`.
    fn measure(&mut self, q: &Joints) {
        self.body
            .shapes_into(self.placement, q, &mut self.caps, &mut self.boxes);
    }

    /// The pen tip at `q` in canvas mm (x right, y up the image).
    pub fn tip_canvas_mm(&self, q: &Joints) -> [f64; 2] {
        let tip = self.placement.arm(self.side).world_from_tip(q);
        let p = self.canvas_from_world * Point3::from(tip.translation.vector);
        [p.x * 1e3, p.y * 1e3]
    }

    /// How far (mm) the world point `p_m` is past the middle line into the other half.
    fn past_middle_at_mm(&self, p_m: Vector3<f64>) -> f64 {
        let x = (self.canvas_from_world * Point3::from(p_m)).x * 1e3;
        let mid = 0.5 * self.placement.cell().canvas.width_mm;
        match self.side {
            Side::Left => x - mid,
            Side::Right => mid - x,
        }
    }

    /// How far (mm) the pen tip at `q` is past the middle line into the other half.
    fn past_middle_mm(&self, q: &Joints) -> f64 {
        let tip = self.placement.arm(self.side).world_from_tip(q);
        self.past_middle_at_mm(tip.translation.vector)
    }

    /// Times `path` and measures its zones; the planner's state becomes the path's end.
    fn finish(&mut self, activity: Activity, path: &ld_kin::JointPath) -> Result<PlannedMove> {
        // joined paths can repeat a sample where they meet: timing needs distinct samples
        let mut path = path.clone();
        path.samples.dedup_by(|b, a| a.q == b.q);
        let path = &path;
        let timed = self
            .placement
            .time_path(path)
            .map_err(|e| SchedError::kin(self.ctx("timing"), e))?;
        // every sample where some joint has moved ≥ ZONE_STEP_RAD since the last one measured
        // (the scheduler's clearance has a tolerance for the motion in between), and the ends;
        // a window ends at the first measured sample ZONE_WINDOW_S after its start or
        // ZONE_WINDOW_RAD away from it, and that sample starts the next window too
        let samples = &timed.path.samples;
        let n = samples.len();
        let mut zones = Vec::new();
        let mut cur: Option<Zone> = None;
        let mut q_win = samples.first().map(|s| s.q).unwrap_or(self.q);
        for (k, s) in measured(samples) {
            let t = timed.times_s.get(k).copied().unwrap_or(0.0);
            self.measure(&s.q);
            match cur.as_mut() {
                None => cur = Some(Zone::of_shapes(&self.cuts, &self.caps, &self.boxes, t, t)),
                Some(z) => {
                    z.add_pose(&self.cuts, &self.caps);
                    z.add_boxes(&self.cuts, &self.boxes);
                    z.t1_s = t;
                    let moved = (0..JOINTS).any(|j| (s.q[j] - q_win[j]).abs() >= ZONE_WINDOW_RAD);
                    if (t - z.t0_s >= ZONE_WINDOW_S || moved) && k + 1 < n {
                        zones.extend(cur.take());
                        cur = Some(Zone::of_shapes(&self.cuts, &self.caps, &self.boxes, t, t));
                        q_win = s.q;
                    }
                }
            }
        }
        zones.extend(cur);
        if let Some(q) = path.last_q() {
            self.q = *q;
        }
        Ok(PlannedMove {
            activity,
            timed,
            zones,
            hold_s: 0.0,
        })
    }

    fn rack_height_mm(&self) -> f64 {
        let c = self.placement.cell();
        self.placement.arm(self.side).config.rack.lift_mm + c.pen.hover_mm
    }

    /// One visit to slot `color`: above it (joint move), down (place or pick), up.
    fn rack_visit(&mut self, color: usize, pick: bool, out: &mut Vec<PlannedMove>) -> Result<()> {
        let side = self.side;
        let p = self.placement;
        let ctx = |w: &str| format!("{side} arm, pen change at slot {color}: {w}");
        let above = p
            .world_from_tip_at_rack(side, color, self.rack_height_mm())
            .map_err(|e| SchedError::kin(ctx("slot"), e))?;
        let docked = p
            .world_from_tip_at_rack(side, color, 0.0)
            .map_err(|e| SchedError::kin(ctx("slot"), e))?;
        let start_past = self.past_middle_mm(&self.q).max(0.0);
        let to = self.pen_up_move(&above, &ctx("to the rack"), start_past, color)?;
        out.push(self.finish(
            Activity::Rack {
                color,
                step: RackStep::ToSlot,
            },
            &to,
        )?);
        let approach_mm = p.cell().pen.approach_mm;
        let near = p
            .world_from_tip_at_rack(side, color, approach_mm)
            .map_err(|e| SchedError::kin(ctx("slot"), e))?;
        let line = |q: &Joints, to: &Pose, phase: Phase, w: &str| {
            p.plan_line(side, Motion::Named(ctx(w)), q, to, phase)
                .map_err(|e| SchedError::kin(ctx(w), e))
        };
        // down: quickly to the approach height, slowly the rest
        let mut down = line(&self.q, &near, Phase::Descend, "down into the slot")?;
        let q_near = down.last_q().copied().unwrap_or(self.q);
        let rest = line(&q_near, &docked, Phase::Approach, "down into the slot")?;
        down.samples.extend(rest.samples.into_iter().skip(1));
        let step = if pick {
            RackStep::Pick
        } else {
            RackStep::Place
        };
        let mut down = self.finish(Activity::Rack { color, step }, &down)?;
        down.hold_s = GRIP_S;
        out.push(down);
        // up: slowly out of the slot, then quickly
        let mut up = line(&self.q, &near, Phase::Approach, "up out of the slot")?;
        let q_near = up.last_q().copied().unwrap_or(self.q);
        let rest = line(&q_near, &above, Phase::Lift, "up out of the slot")?;
        up.samples.extend(rest.samples.into_iter().skip(1));
        out.push(self.finish(
            Activity::Rack {
                color,
                step: RackStep::Lift,
            },
            &up,
        )?);
        Ok(())
    }

    /// `true` if every shape of the arm (the mounted base and shoulder left out) stays at
    /// least [`TABLE_MARGIN_MM`] above the table along `path`.
    fn clear_of_table(&mut self, path: &ld_kin::JointPath) -> bool {
        let z = self.placement.cell().canvas.origin_m[2] + TABLE_MARGIN_MM * 1e-3;
        for (_, s) in measured(&path.samples) {
            self.measure(&s.q);
            for (c, part) in self.caps.iter().zip(&self.body.parts) {
                if !part.mounted && c.height_above(z) < 0.0 {
                    return false;
                }
            }
            if self.boxes.iter().any(|b| b.height_above(z) < 0.0) {
                return false;
            }
        }
        true
    }

    /// `true` if some joint of `q` that can turn more than once round is within
    /// [`LIMIT_ROOM_RAD`] of its limits.
    fn near_limits(&self, q: Option<&Joints>) -> bool {
        let Some(q) = q else { return false };
        let l = self.placement.arm(self.side).model.limits();
        // joints that turn more than once round (±2π): a line can wind them up
        (0..JOINTS).any(|j| {
            l.upper_rad[j] - l.lower_rad[j] > std::f64::consts::TAU + 1e-9
                && (q[j] < l.lower_rad[j] + LIMIT_ROOM_RAD
                    || q[j] > l.upper_rad[j] - LIMIT_ROOM_RAD)
        })
    }

    /// How far (mm) the pen tip goes into the other half along `path`, at most.
    fn intrusion_mm(&self, path: &ld_kin::JointPath) -> f64 {
        path.samples
            .iter()
            .map(|s| self.past_middle_at_mm(Vector3::from(s.tip_world_m)))
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// A pen-up move to `target` that keeps the pen tip out of the other half (no further in
    /// than `allowed_mm`, or than the target itself) and the arm clear of the table. Tried in
    /// turn: a straight line; a line 80 mm outwards and 40 mm up, then a joint move; a joint
    /// move to 80 mm outwards and 40 mm above the target, then a line down to it; both; a
    /// joint move.
    fn pen_up_move(
        &mut self,
        target: &Pose,
        what: &str,
        allowed_mm: f64,
        color: usize,
    ) -> Result<ld_kin::JointPath> {
        let p = self.placement;
        let side = self.side;
        let name = || Motion::Named(what.to_owned());
        let out = match side {
            Side::Left => -0.08,
            Side::Right => 0.08,
        };
        let shift = p.world_from_canvas().rotation * Vector3::new(out, 0.0, 0.04);
        let here = p.arm(side).world_from_tip(&self.q);
        let mut escape = here;
        escape.translation.vector += shift;
        let mut via = *target;
        via.translation.vector += shift;
        let target_past = self.past_middle_at_mm(target.translation.vector);
        let allowed = allowed_mm.max(target_past).max(0.0) + 1e-6;
        let line = |q: &Joints, to: &Pose| p.plan_line(side, name(), q, to, Phase::Travel).ok();
        let joint = |q: &Joints, to: &Pose| {
            let q_to = p.ik_tip(side, to, q).ok()?;
            p.plan_joint_move(side, name(), q, &q_to).ok()
        };
        let join = |a: Option<ld_kin::JointPath>,
                    f: &dyn Fn(&Joints) -> Option<ld_kin::JointPath>| {
            let mut a = a?;
            let q = *a.last_q()?;
            let b = f(&q)?;
            a.samples.extend(b.samples.into_iter().skip(1));
            Some(a)
        };
        let q = self.q;
        let candidates: [&dyn Fn() -> Option<ld_kin::JointPath>; 5] = [
            &|| line(&q, target),
            &|| join(line(&q, &escape), &|qe| joint(qe, target)),
            &|| join(joint(&q, &via), &|qv| line(qv, target)),
            &|| {
                join(join(line(&q, &escape), &|qe| joint(qe, &via)), &|qv| {
                    line(qv, target)
                })
            },
            &|| joint(&q, target),
        ];
        let mut fallback: Option<ld_kin::JointPath> = None;
        let mut worst = f64::INFINITY;
        for c in candidates {
            let Some(path) = c() else { continue };
            let intr = self.intrusion_mm(&path);
            if intr > allowed {
                worst = worst.min(intr);
                continue;
            }
            // a move that ends a joint near its limit (a Cartesian line that turned the wrist
            // the long way round) leaves later lines no room: only as a fallback
            if self.clear_of_table(&path) && !self.near_limits(path.last_q()) {
                return Ok(path);
            }
            if fallback.is_none() {
                fallback = Some(path);
            }
        }
        if let Some(path) = fallback {
            // verification reports the table contact with time and place
            return Ok(path);
        }
        if worst.is_finite() {
            return Err(SchedError::PenChangeIntrudes {
                arm: side.name().into(),
                color,
                by_mm: worst,
            });
        }
        let q_to = p
            .ik_tip(side, target, &self.q)
            .map_err(|e| SchedError::kin(self.ctx(what), e))?;
        p.plan_joint_move(side, name(), &self.q, &q_to)
            .map_err(|e| SchedError::kin(self.ctx(what), e))
    }

    /// Puts back the pen held (if any) and picks pen `color`.
    pub fn pen_change(&mut self, color: usize, out: &mut Vec<PlannedMove>) -> Result<()> {
        if let Some(old) = self.holding {
            self.rack_visit(old, false, out)?;
            self.holding = None;
        }
        self.rack_visit(color, true, out)?;
        self.holding = Some(color);
        Ok(())
    }

    /// Travel to above the stroke's first point (a joint move when coming from the rack, a
    /// straight pen-up line otherwise, or the rack's ways where the joints cannot follow the
    /// line), then the stroke.
    pub fn stroke(
        &mut self,
        index: usize,
        points_px: &[[f64; 2]],
        from_rack: bool,
        out: &mut Vec<PlannedMove>,
    ) -> Result<()> {
        let p = self.placement;
        let side = self.side;
        let ctx = |w: &str| format!("{side} arm, stroke {index}: {w}");
        let map = p
            .px_to_mm(self.canvas_px)
            .map_err(|e| SchedError::kin(ctx("canvas"), e))?;
        let first_px = points_px.first().ok_or_else(|| SchedError::Plan {
            reason: format!("stroke {index} has no points"),
        })?;
        let first = p
            .stroke_points_mm(index, &[*first_px], &map)
            .map_err(|e| SchedError::kin(ctx("points"), e))?[0];
        let hover = p.world_from_tip_on_canvas(side, first, p.cell().pen.hover_mm);
        let travel = if from_rack {
            let start_past = self.past_middle_mm(&self.q).max(0.0);
            let color = self.holding.unwrap_or(0);
            self.pen_up_move(&hover, &ctx("travel from the rack"), start_past, color)?
        } else {
            match p.plan_travel(side, &self.q, &hover) {
                Ok(travel) => travel,
                // a straight line the joints cannot follow (a wrist turning too fast near a
                // singular pose): the other ways of the move from the rack
                Err(e) => {
                    let start_past = self.past_middle_mm(&self.q).max(0.0);
                    let color = self.holding.unwrap_or(0);
                    self.pen_up_move(&hover, &ctx("travel"), start_past, color)
                        .map_err(|_| SchedError::kin(ctx("travel"), e))?
                }
            }
        };
        if travel.samples.len() > 1 {
            out.push(self.finish(Activity::Travel { stroke: index }, &travel)?);
        }
        let path = p
            .plan_stroke(side, index, points_px, self.canvas_px, &self.q)
            .map_err(|e| SchedError::kin(format!("{side} arm"), e))?;
        out.push(self.finish(Activity::Stroke { stroke: index }, &path)?);
        Ok(())
    }

    /// A pen-up move to a place where the body stands at least `need_m` clear of every zone
    /// in `clear_of`, sweeping nothing nearer than `need_m` to `avoid` (where the other arm
    /// stands) on the way: a straight line at hover height outwards along the canvas x axis
    /// (40 mm at a time, up to 200 mm) or a pen-up move to above the rack slot of the pen
    /// held. If the arm already stands nearer than `need_m` to `avoid`, the move may not come
    /// nearer than it stands. `None` if none of them will do.
    pub fn retreat(
        &mut self,
        clear_of: &[Zone],
        avoid: &Zone,
        need_m: f64,
    ) -> Result<Option<PlannedMove>> {
        let p = self.placement;
        let side = self.side;
        let sign = match side {
            Side::Left => -1.0,
            Side::Right => 1.0,
        };
        let start_q = self.q;
        let start_past = self.past_middle_mm(&start_q).max(0.0);
        let tip = p.arm(side).world_from_tip(&start_q);
        let tip_c = self.canvas_from_world * Point3::from(tip.translation.vector);
        let slot = self.holding.unwrap_or(0);
        // Where the arm stands may already be nearer the other than `need_m` (a job with
        // extra clearance asks for more than the two standing arms were granted): the way
        // out then must not come any nearer than that (up to the rounding of measuring the
        // same pose again).
        let here = self.zone_at(&start_q, 0.0, 0.0);
        let floor_m = need_m.min(here.gap(avoid) - ROUNDING_M);
        // candidates in turn, the cheap test first: where it ends, clear of the job?
        for k in 1..=6 {
            let target = match k {
                1..=5 => {
                    let target_mm = [tip_c.x * 1e3 + sign * 40.0 * f64::from(k), tip_c.y * 1e3];
                    p.world_from_tip_on_canvas(side, target_mm, p.cell().pen.hover_mm)
                }
                _ => match p.world_from_tip_at_rack(side, slot, self.rack_height_mm()) {
                    Ok(t) => t,
                    Err(_) => continue,
                },
            };
            let Ok(q_end) = p.ik_tip(side, &target, &start_q) else {
                continue;
            };
            if !self.stands_clear(&q_end, clear_of, need_m) {
                continue;
            }
            let path = if k <= 5 {
                match p.plan_travel(side, &start_q, &target) {
                    Ok(path) if self.intrusion_mm(&path) <= start_past + 1e-6 => path,
                    _ => continue,
                }
            } else {
                let what = self.ctx("retreat to the rack");
                match self.pen_up_move(&target, &what, start_past, slot) {
                    Ok(path) => path,
                    Err(_) => continue,
                }
            };
            let Some(q_path_end) = path.last_q().copied() else {
                continue;
            };
            // the path may end on another equivalent state: measure that one
            if q_path_end != q_end && !self.stands_clear(&q_path_end, clear_of, need_m) {
                continue;
            }
            let mv = self.finish(Activity::Retreat, &path)?;
            if mv.zones.iter().all(|z| z.clear_of(avoid, floor_m)) {
                return Ok(Some(mv));
            }
            self.q = start_q;
        }
        self.q = start_q;
        Ok(None)
    }

    /// A pen-up move back to the parking place ([`park_state`]), the last way out of the other
    /// arm's way: the body ends at least `need_m` clear of every zone in `clear_of` and sweeps
    /// nothing nearer than `floor_m` to `avoid` (where the other arm stands). `None` if it
    /// cannot.
    pub fn park(
        &mut self,
        clear_of: &[Zone],
        avoid: &Zone,
        need_m: f64,
        floor_m: f64,
    ) -> Result<Option<PlannedMove>> {
        let start_q = self.q;
        let Ok(q_end) = park_state(self.placement, self.side) else {
            return Ok(None);
        };
        if !self.stands_clear(&q_end, clear_of, need_m) {
            return Ok(None);
        }
        let target = self.placement.arm(self.side).world_from_tip(&q_end);
        let start_past = self.past_middle_mm(&start_q).max(0.0);
        let what = self.ctx("back to its parking place");
        let slot = self.holding.unwrap_or(0);
        let Ok(path) = self.pen_up_move(&target, &what, start_past, slot) else {
            return Ok(None);
        };
        // the path may end on another equivalent state: measure that one
        if let Some(q) = path.last_q().copied()
            && q != q_end
            && !self.stands_clear(&q, clear_of, need_m)
        {
            return Ok(None);
        }
        let mv = self.finish(Activity::Retreat, &path)?;
        let here = self.zone_at(&start_q, 0.0, 0.0);
        let floor_m = floor_m.min(here.gap(avoid) - ROUNDING_M);
        if mv.zones.iter().all(|z| z.clear_of(avoid, floor_m)) {
            return Ok(Some(mv));
        }
        self.q = start_q;
        Ok(None)
    }

    /// `true` if the body standing at `q` is at least `need_m` from every zone in `zones`.
    fn stands_clear(&mut self, q: &Joints, zones: &[Zone], need_m: f64) -> bool {
        let here = self.zone_at(q, 0.0, 0.0);
        zones.iter().all(|z| here.clear_of(z, need_m))
    }

    /// Puts the pen back and parks.
    pub fn finish_run(&mut self, out: &mut Vec<PlannedMove>) -> Result<()> {
        if let Some(old) = self.holding {
            self.rack_visit(old, false, out)?;
            self.holding = None;
        }
        let home = park_state(self.placement, self.side)?;
        let path = self
            .placement
            .plan_joint_move(self.side, Motion::Named(self.ctx("home")), &self.q, &home)
            .map_err(|e| SchedError::kin(self.ctx("home"), e))?;
        if path.samples.len() > 1 {
            out.push(self.finish(Activity::Home, &path)?);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use ld_kin::PerArm;

    use super::*;
    use crate::scheduler::points_f64;
    use crate::testing::{placement, plan};

    fn close(a: &Joints, b: &Joints) -> bool {
        (0..JOINTS).all(|j| (a[j] - b[j]).abs() < 1e-9)
    }

    /// Plans two strokes of different colours and the way home, as the scheduler does.
    fn planned(side: Side) -> (ArmPlanner<'static>, Vec<PlannedMove>) {
        let plan = plan();
        let canvas = [
            plan.meta.canvas.width_px as f64,
            plan.meta.canvas.height_px as f64,
        ];
        let mut planner = ArmPlanner::new(placement(), side, canvas).unwrap();
        let mut moves = Vec::new();
        let mut colours = Vec::new();
        let assignments = crate::assignment::assign(plan, placement(), 0.0).unwrap();
        // the first strokes of two colours on this arm's half
        for (s, a) in plan.strokes.iter().zip(&assignments) {
            if a.side != side || colours.contains(&s.color) {
                continue;
            }
            colours.push(s.color);
            planner.pen_change(s.color, &mut moves).unwrap();
            assert_eq!(planner.holding, Some(s.color));
            planner
                .stroke(s.index, &points_f64(&s.points), true, &mut moves)
                .unwrap();
            if colours.len() == 2 {
                break;
            }
        }
        assert_eq!(colours.len(), 2, "{side} arm: two colours on its half");
        planner.finish_run(&mut moves).unwrap();
        assert_eq!(planner.holding, None);
        (planner, moves)
    }

    /// Two arms standing pen-up near the middle line, `gap_mm` apart between their zones
    /// (left at canvas x = 80 - `dx_mm`, right at 80 + `dx_mm`, both at y = 100).
    fn standing_near_the_middle(dx_mm: f64) -> (ArmPlanner<'static>, Zone, f64) {
        standing_near_the_middle_at(dx_mm, 100.0)
    }

    /// The same at canvas y = `y_mm`.
    fn standing_near_the_middle_at(dx_mm: f64, y_mm: f64) -> (ArmPlanner<'static>, Zone, f64) {
        let p = placement();
        let canvas = [64.0, 64.0];
        let mut arms = Side::BOTH.map(|side| ArmPlanner::new(p, side, canvas).unwrap());
        for (planner, sign) in arms.iter_mut().zip([-1.0, 1.0]) {
            let side = planner.side;
            let target = p.world_from_tip_on_canvas(side, [80.0 + sign * dx_mm, y_mm], 10.0);
            planner.q = p.ik_tip(side, &target, &planner.q).unwrap();
        }
        let [mut left, mut right] = arms;
        let q_right = right.q;
        let avoid = right.zone_at(&q_right, 0.0, f64::INFINITY);
        let q_left = left.q;
        let gap_m = left.zone_at(&q_left, 0.0, 0.0).gap(&avoid);
        (left, avoid, gap_m)
    }

    #[test]
    fn an_arm_standing_too_near_may_still_retreat_but_never_nearer() {
        let (mut left, avoid, gap_m) = standing_near_the_middle(35.0);
        assert!(
            gap_m > 0.0 && gap_m < 0.2,
            "zones {:.1} mm apart",
            1e3 * gap_m
        );
        // the job asks for more room than the two standing arms have now
        let need_m = gap_m + 0.015;
        let start = left.q;
        let mv = left
            .retreat(&[], &avoid, need_m)
            .unwrap()
            .expect("a retreat outwards from nearer than needed");
        assert!(mv.activity == Activity::Retreat);
        let worst = mv
            .zones
            .iter()
            .map(|z| z.gap(&avoid))
            .fold(f64::INFINITY, f64::min);
        assert!(
            worst >= gap_m - 1e-9,
            "the retreat came nearer: {:.2} mm < {:.2} mm",
            1e3 * worst,
            1e3 * gap_m
        );
        let end = mv.timed.q_at(mv.timed.duration_s());
        let end_gap = left.zone_at(&end, 0.0, 0.0).gap(&avoid);
        assert!(end_gap > gap_m, "it moved away: {end_gap} > {gap_m}");
        assert!(!close(&start, &end));
    }

    #[test]
    fn arms_standing_nearer_than_a_serialised_stroke_asks_still_make_room() {
        // where both arms stood when a plan of the camera photo (2000 strokes, k = 4) was once
        // refused: 49.4 mm apart after their strokes near the middle line, each next stroke
        // serialised by verification with 19 mm more clearance (57 mm); every way out started
        // where the arm stood, and measuring that pose again came out 2.5e-16 m nearer
        let p = placement();
        let q_left = [
            2.8491112502613274,
            -1.1284529345857006,
            2.386853621965494,
            -3.249140036646869,
            -1.4486395875925404,
            -1.8372136367460774,
        ];
        let q_right = [
            2.7321767513455613,
            -1.1785151057063388,
            2.5034224458839214,
            -3.2999173079807056,
            -1.4017593183498729,
            1.1960960690817926,
        ];
        let canvas = [512.0, 512.0];
        let mut arms = PerArm::from_fn(|side| ArmPlanner::new(p, side, canvas).unwrap());
        arms.left.q = q_left;
        arms.right.q = q_right;
        let need_m = 0.057;
        for side in Side::BOTH {
            let q_other = arms[side.other()].q;
            let avoid = arms[side.other()].zone_at(&q_other, 0.0, f64::INFINITY);
            let planner = &mut arms[side];
            let q = planner.q;
            let gap_m = planner.zone_at(&q, 0.0, 0.0).gap(&avoid);
            assert!(
                gap_m > 0.038 && gap_m < need_m,
                "{side}: {:.1} mm",
                1e3 * gap_m
            );
            let mv = planner.retreat(&[], &avoid, need_m).unwrap();
            assert!(mv.is_some(), "{side} arm cannot make room");
            planner.q = q;
        }
    }

    #[test]
    fn an_arm_standing_nearer_than_asked_can_always_retreat_outwards() {
        // wherever the arms stand near the middle line, nearer each other than a job asks:
        // the way outwards starts where the arm stands — as near as it is, not nearer — and is
        // never refused for measuring that standing pose again (the rounding of the same
        // numbers computed twice)
        let mut tried = 0;
        for dx in [24.0, 27.0, 30.0, 33.0, 36.0, 40.0] {
            for y in [40.0, 70.0, 100.0, 130.0, 160.0] {
                let (mut left, avoid, gap_m) = standing_near_the_middle_at(dx, y);
                let mv = left.retreat(&[], &avoid, gap_m + 0.015).unwrap();
                assert!(
                    mv.is_some(),
                    "no retreat from {dx} mm off the middle at y = {y} mm"
                );
                tried += 1;
            }
        }
        assert_eq!(tried, 30);
    }

    #[test]
    fn moves_start_where_the_last_ended_and_the_run_ends_parked() {
        for side in Side::BOTH {
            let park = park_state(placement(), side).unwrap();
            let (planner, moves) = planned(side);
            let mut q = park;
            for (i, m) in moves.iter().enumerate() {
                assert!(
                    close(&m.timed.q_at(0.0), &q),
                    "{side} move {i} ({:?}) starts at {:?}, the arm was at {q:?}",
                    m.activity,
                    m.timed.q_at(0.0)
                );
                q = m.timed.q_at(m.timed.duration_s());
                assert!(m.timed.duration_s() > 0.0);
            }
            assert!(
                close(&q, &planner.q),
                "the planner's state is the last move's end"
            );
            assert!(close(&q, &park), "{side} arm ends parked");
        }
    }

    #[test]
    fn a_move_s_zones_cover_its_duration_window_after_window() {
        let (_, moves) = planned(Side::Left);
        for m in &moves {
            let d = m.timed.duration_s();
            let z = &m.zones;
            assert!(!z.is_empty());
            assert_eq!(z[0].t0_s, 0.0, "{:?}", m.activity);
            assert!((z[z.len() - 1].t1_s - d).abs() < 1e-9, "{:?}", m.activity);
            for w in z.windows(2) {
                assert_eq!(w[0].t1_s, w[1].t0_s, "{:?}", m.activity);
            }
        }
    }

    #[test]
    fn a_pen_change_puts_the_old_pen_back_and_picks_the_new_one() {
        let (_, moves) = planned(Side::Right);
        let rack: Vec<(usize, RackStep)> = moves
            .iter()
            .filter_map(|m| match m.activity {
                Activity::Rack { color, step } => Some((color, step)),
                _ => None,
            })
            .collect();
        let steps: Vec<RackStep> = rack.iter().map(|r| r.1).collect();
        use RackStep::{Lift, Pick, Place, ToSlot};
        // pick a; put a back, pick b; put b back
        assert_eq!(
            steps,
            [
                ToSlot, Pick, Lift, ToSlot, Place, Lift, ToSlot, Pick, Lift, ToSlot, Place, Lift
            ]
        );
        let (a, b) = (rack[0].0, rack[6].0);
        assert_ne!(a, b);
        assert!(rack[..6].iter().all(|r| r.0 == a));
        assert!(rack[6..].iter().all(|r| r.0 == b));
        // then home, unless the last lift already ended there (slot 0 is above the park)
        let last = moves.last().map(|m| &m.activity);
        assert!(matches!(
            last,
            Some(Activity::Home | Activity::Rack { step: Lift, .. })
        ));
    }
}
