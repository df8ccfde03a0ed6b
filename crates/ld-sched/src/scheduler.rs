//! Coordinated parallel drawing (paper §IV-A), made safe.
//!
//! The plan's order is the priority. Each arm takes the next not-yet-drawn stroke of the
//! order on its half; the two arms work concurrently. Before a stroke an arm changes pen when
//! the stroke's colour differs from the pen it holds, by pre-planned moves to its own rack
//! that never take the pen into the other half.
//!
//! **Shared zones and reservations.** Every piece of an arm's timeline (a motion or a wait)
//! reserves, window by window, the volume its body sweeps ([`crate::zones`]: boxes around
//! the pieces of the capsule model, measured on the path samples). Two reservations of
//! different arms that overlap in time must leave `clearance_mm` between them, so the arms
//! may draw at the same canvas x as long as their bodies are apart; a *shared* stroke (one
//! that touches the centre band, or one that verification found too close) also may not
//! overlap in time with any motion of the other arm: it is drawn while the other arm stands
//! still.
//!
//! **Granting.** Each arm's next job (pen change + travel + stroke, or the way home) is
//! planned from the end of its timeline. The arm that is free first asks first; a job is
//! placed at the earliest time after its arm is free and after every conflicting reservation
//! already granted to the other arm has ended — it never slips in before one, so a grant is
//! never invalidated by a later one and the order of grants is the only order there is: no
//! circular wait, no deadlock. The one reservation that has no end is where the other arm
//! stands after its last granted job. A job that meets it is held back and the other arm's
//! own next job is granted first (it takes that arm elsewhere), unless that arm is further
//! through its strokes than this one: then it retreats (a short pen-up move outwards, or to
//! above its rack) to a place clear of the job, and plans its next job again from there. If
//! neither arm can make room for the other the run is refused with an error. Every step
//! grants a job or a retreat, and retreats are bounded, so scheduling always ends.

use std::collections::VecDeque;

use ld_core::Plan;
use ld_kin::{Placement, Side};
use nalgebra::Point3;

use crate::assignment::{Assignment, assign};
use crate::error::{Result, SchedError};
use crate::moves::{ArmPlanner, PlannedMove};
use crate::timeline::{Activity, ArmTimeline, Segment, Timeline};
use crate::zones::Zone;

/// Parameters of the scheduler.
#[derive(Debug, Clone, PartialEq)]
pub struct SchedParams {
    /// Full width of the centre band (mm): strokes touching it are shared.
    pub centre_band_mm: f64,
    /// Required distance between the two arms' body boundaries in reservations that overlap
    /// in time (mm): the cell's arm margin plus a tolerance for motion between path samples.
    pub clearance_mm: f64,
}

impl SchedParams {
    /// Defaults for a placement: no centre band (the reservations keep the arms apart
    /// wherever they draw); the arm margin plus 10 mm.
    pub fn for_placement(placement: &Placement) -> Self {
        Self {
            centre_band_mm: 0.0,
            clearance_mm: placement.cell().safety.arm_margin_mm + 10.0,
        }
    }
}

/// The scheduled run.
#[derive(Debug, Clone)]
pub struct Schedule {
    /// Both arms' timelines.
    pub timeline: Timeline,
    /// Per stroke: which arm, shared or not (after any serialising by verification).
    pub assignments: Vec<Assignment>,
    /// Per stroke: start and end of its drawing motion (s).
    pub stroke_times_s: Vec<(f64, f64)>,
    /// Pen changes (pens picked) per arm (left, right).
    pub pen_changes: [usize; 2],
    /// Retreats per arm.
    pub retreats: [usize; 2],
}

/// One job (pen change, travel, stroke — or a retreat) as it asks for the shared space: the
/// zones its motions sweep and the one where it stands afterwards, with times from its start.
#[derive(Clone)]
struct Job {
    /// Zones of the motions, then the parking place after them (open-ended).
    zones: Vec<Zone>,
    /// Time windows of the motions (start, duration).
    motions: Vec<(f64, f64)>,
    shared: bool,
    extra_mm: f64,
}

impl Job {
    fn new(moves: &[PlannedMove], parked_after: Zone, shared: bool, extra_mm: f64) -> Self {
        let mut zones = Vec::new();
        let mut motions = Vec::with_capacity(moves.len());
        let mut off = 0.0;
        for m in moves {
            let d = m.timed.duration_s();
            motions.push((off, d));
            zones.extend(m.zones.iter().map(|z| z.at(off + z.t0_s, off + z.t1_s)));
            off += d;
        }
        zones.push(parked_after.at(off, f64::INFINITY));
        Self {
            zones,
            motions,
            shared,
            extra_mm,
        }
    }
}

/// An arm's next job, planned from the end of its timeline but not yet placed.
struct Pending {
    moves: Vec<PlannedMove>,
    job: Job,
    parked_after: Zone,
    /// The stroke it draws (`None`: putting the pen back and going home).
    stroke: Option<usize>,
    /// The planner's state before it was planned (to plan it again after a retreat).
    q_before: ld_kin::Joints,
    holding_before: Option<usize>,
    pen_change: bool,
}

fn other(side: Side) -> Side {
    match side {
        Side::Left => Side::Right,
        Side::Right => Side::Left,
    }
}

const EPS_S: f64 = 1e-12;

struct State<'a> {
    planners: [ArmPlanner<'a>; 2],
    timelines: [ArmTimeline; 2],
    /// extra clearance of each segment (parallel to `timelines[i].segments`)
    extras: [Vec<f64>; 2],
    /// where each arm stands after its last granted segment
    parked: [Zone; 2],
    clearance_mm: f64,
    retreats: [usize; 2],
}

impl State<'_> {
    /// The earliest start ≥ the arm's end such that none of the job's zones meets a zone of
    /// the other arm that overlaps it in time with less than the clearance between them (and
    /// a shared job overlaps no motion of the other arm, nor a job any shared motion). Only
    /// moves later: a job never slips into a gap before a conflicting reservation, so the
    /// arm's parking place after it (the last, open-ended zone) is checked against
    /// everything granted later in time too. `None` if the job meets the other arm's parking
    /// place after its last granted segment: that arm must make room first.
    fn earliest_start(&self, side: Side, job: &Job) -> Option<f64> {
        let a = side.index();
        let b = other(side).index();
        let t_a = self.timelines[a].end_s();
        let t_b = self.timelines[b].end_s();
        let segs = &self.timelines[b].segments;
        let first = segs.partition_point(|x| x.t1_s() <= t_a);
        let mut s = t_a;
        loop {
            let before = s;
            for w in &job.zones {
                let (w0, w1) = (s + w.t0_s, s + w.t1_s);
                for (seg, extra) in segs[first..].iter().zip(&self.extras[b][first..]) {
                    if seg.t1_s() <= w0 + EPS_S {
                        continue;
                    }
                    if seg.t0_s >= w1 - EPS_S {
                        break;
                    }
                    let need_m = 1e-3 * (self.clearance_mm + job.extra_mm.max(*extra));
                    for zb in &seg.zones {
                        let (z0, z1) = (seg.t0_s + zb.t0_s, seg.t0_s + zb.t1_s);
                        if z1 <= w0 + EPS_S || z0 >= w1 - EPS_S {
                            continue;
                        }
                        if !w.clear_of(zb, need_m) {
                            s = s.max(z1 - w.t0_s);
                        }
                    }
                }
                if w1 > t_b + EPS_S {
                    let need_m = 1e-3 * (self.clearance_mm + job.extra_mm);
                    if !w.clear_of(&self.parked[b], need_m) {
                        return None;
                    }
                }
            }
            for &(off, d) in &job.motions {
                let (w0, w1) = (s + off, s + off + d);
                for seg in &segs[first..] {
                    if seg.t1_s() <= w0 + EPS_S {
                        continue;
                    }
                    if seg.t0_s >= w1 - EPS_S {
                        break;
                    }
                    if seg.moving() && (job.shared || seg.shared) {
                        s = s.max(seg.t1_s() - off);
                    }
                }
            }
            if s <= before {
                return Some(s);
            }
        }
    }

    /// Places `job` on `side`'s timeline at its earliest safe time, if it has one now.
    fn try_place(&mut self, side: Side, job: &mut Option<Pending>) -> bool {
        let Some(p) = job.as_ref() else {
            return false;
        };
        let Some(s) = self.earliest_start(side, &p.job) else {
            return false;
        };
        if let Some(p) = job.take() {
            self.commit(
                side,
                p.moves,
                s,
                p.job.shared,
                p.job.extra_mm,
                p.parked_after,
            );
        }
        true
    }

    /// Moves `side` out of the way of `job` (a job of the other arm that meets where `side`
    /// stands), if it can.
    fn retreat_for(&mut self, side: Side, job: &Job) -> Result<bool> {
        let a = side.index();
        let b = other(side).index();
        let need_m = 1e-3 * (self.clearance_mm + job.extra_mm);
        let avoid = self.parked[b].clone();
        let Some(mv) = self.planners[a].retreat(&job.zones, &avoid, need_m)? else {
            return Ok(false);
        };
        let q_end = mv.timed.q_at(mv.timed.duration_s());
        let parked = self.planners[a].zone_at(&q_end, 0.0, 0.0);
        let moves = vec![mv];
        let retreat = Job::new(&moves, parked.clone(), false, 0.0);
        let Some(s) = self.earliest_start(side, &retreat) else {
            // not placed: the arm stays where it was
            self.planners[a].q = self.timelines[a].q_end();
            return Ok(false);
        };
        self.commit(side, moves, s, false, 0.0, parked);
        self.retreats[a] += 1;
        Ok(true)
    }

    fn commit(
        &mut self,
        side: Side,
        moves: Vec<PlannedMove>,
        s: f64,
        shared: bool,
        extra_mm: f64,
        parked_after: Zone,
    ) {
        let a = side.index();
        let t_a = self.timelines[a].end_s();
        let q_now = self.timelines[a].q_end();
        if s > t_a + 1e-9 {
            let zone = self.parked[a].at(0.0, s - t_a);
            self.timelines[a].segments.push(Segment {
                t0_s: t_a,
                duration_s: s - t_a,
                activity: Activity::Wait,
                path: None,
                q_start: q_now,
                shared: false,
                zones: vec![zone],
            });
            self.extras[a].push(0.0);
        }
        let mut t = s;
        for m in moves {
            let d = m.timed.duration_s();
            let q_start = m.timed.q_at(0.0);
            self.timelines[a].segments.push(Segment {
                t0_s: t,
                duration_s: d,
                activity: m.activity,
                path: Some(m.timed),
                q_start,
                shared,
                zones: m.zones,
            });
            self.extras[a].push(extra_mm);
            t += d;
        }
        self.parked[a] = parked_after;
    }
}

/// Points of a stroke in px as f64.
pub fn points_f64(points: &[[f32; 2]]) -> Vec<[f64; 2]> {
    points
        .iter()
        .map(|p| [f64::from(p[0]), f64::from(p[1])])
        .collect()
}

/// Checks that every colour an arm needs has a slot in its rack and that no rack slot lies in
/// the other arm's half.
pub fn check_racks(plan: &Plan, placement: &Placement, assignments: &[Assignment]) -> Result<()> {
    let mid = 0.5 * placement.cell().canvas.width_mm;
    let canvas_from_world = placement.world_from_canvas().inverse();
    for side in Side::BOTH {
        let rack = &placement.arm(side).config.rack;
        for slot in 0..rack.slots {
            let pose = placement
                .world_from_rack_slot(side, slot)
                .map_err(|e| SchedError::kin(format!("{side} arm rack"), e))?;
            let x = (canvas_from_world * Point3::from(pose.translation.vector)).x * 1e3;
            let past = match side {
                Side::Left => x - mid,
                Side::Right => mid - x,
            };
            if past >= 0.0 {
                return Err(SchedError::RackInOtherHalf {
                    arm: side.name().into(),
                    slot,
                    by_mm: past,
                    mid_mm: mid,
                });
            }
        }
        let mut first: std::collections::BTreeMap<usize, (usize, usize)> = Default::default();
        for (s, a) in plan.strokes.iter().zip(assignments) {
            if a.side == side && s.color >= rack.slots {
                let e = first.entry(s.color).or_insert((s.index, 0));
                e.1 += 1;
            }
        }
        if let Some((&color, &(first_stroke, strokes))) = first.iter().next() {
            return Err(SchedError::NoRackSlot {
                arm: side.name().into(),
                color,
                slots: rack.slots,
                strokes,
                first_stroke,
            });
        }
    }
    Ok(())
}

/// Options for one scheduling round: strokes forced shared and extra clearances (from
/// earlier verification rounds).
#[derive(Debug, Clone, Default)]
pub struct Overrides {
    /// Strokes serialised by verification.
    pub shared: Vec<bool>,
    /// Extra clearance per stroke (mm).
    pub extra_mm: Vec<f64>,
    /// One arm draws every stroke (the other stays parked), instead of each its half.
    pub only: Option<Side>,
}

/// Schedules `plan` on the two arms.
pub fn schedule(
    plan: &Plan,
    placement: &Placement,
    params: &SchedParams,
    overrides: &Overrides,
) -> Result<Schedule> {
    if plan.strokes.is_empty() {
        return Err(SchedError::Plan {
            reason: "no strokes".into(),
        });
    }
    if !(params.clearance_mm.is_finite() && params.clearance_mm >= 0.0) {
        return Err(SchedError::Param {
            name: "clearance_mm",
            reason: format!("must be a finite number ≥ 0 (got {})", params.clearance_mm),
        });
    }
    let mut assignments = assign(plan, placement, params.centre_band_mm)?;
    for (i, a) in assignments.iter_mut().enumerate() {
        if overrides.shared.get(i).copied().unwrap_or(false) {
            a.shared = true;
        }
        if let Some(side) = overrides.only {
            a.side = side;
            a.shared = false;
        }
    }
    check_racks(plan, placement, &assignments)?;
    let canvas_px = [
        plan.meta.canvas.width_px as f64,
        plan.meta.canvas.height_px as f64,
    ];
    let mut queues: [VecDeque<usize>; 2] = [VecDeque::new(), VecDeque::new()];
    for (i, a) in assignments.iter().enumerate() {
        queues[a.side.index()].push_back(i);
    }
    let mut planners = [
        ArmPlanner::new(placement, Side::Left, canvas_px)?,
        ArmPlanner::new(placement, Side::Right, canvas_px)?,
    ];
    let q0 = [planners[0].q, planners[1].q];
    let parked = [
        planners[0].zone_at(&q0[0], 0.0, 0.0),
        planners[1].zone_at(&q0[1], 0.0, 0.0),
    ];
    let mut st = State {
        timelines: [
            ArmTimeline::new(Side::Left, q0[0]),
            ArmTimeline::new(Side::Right, q0[1]),
        ],
        planners,
        extras: [Vec::new(), Vec::new()],
        parked,
        clearance_mm: params.clearance_mm,
        retreats: [0, 0],
    };
    // the two parking places must be apart
    let gap_mm = 1e3 * st.parked[0].gap(&st.parked[1]);
    if gap_mm < params.clearance_mm {
        return Err(SchedError::Param {
            name: "clearance_mm",
            reason: format!(
                "the arms' parking places above their racks are only {gap_mm:.0} mm apart (need {:.0} mm)",
                params.clearance_mm
            ),
        });
    }
    let mut pen_changes = [0usize; 2];
    let mut stroke_times = vec![(0.0, 0.0); plan.strokes.len()];
    let mut pending: [Option<Pending>; 2] = [None, None];
    let totals = [queues[0].len(), queues[1].len()];
    let mut home_planned = [false, false];
    let mut stalls = 0usize;
    let mut let_other_go = false;
    loop {
        // both arms' next jobs, planned from the ends of their timelines
        for side in Side::BOTH {
            let i = side.index();
            if pending[i].is_some() || home_planned[i] {
                continue;
            }
            let planner = &mut st.planners[i];
            let (q_before, holding_before) = (planner.q, planner.holding);
            let mut moves = Vec::new();
            let (stroke, pen_change, shared, extra) = match queues[i].pop_front() {
                Some(j) => {
                    let stroke = &plan.strokes[j];
                    let from_rack = planner.holding != Some(stroke.color);
                    if from_rack {
                        planner.pen_change(stroke.color, &mut moves)?;
                    }
                    planner.stroke(j, &points_f64(&stroke.points), from_rack, &mut moves)?;
                    let extra = overrides.extra_mm.get(j).copied().unwrap_or(0.0);
                    (Some(j), from_rack, assignments[j].shared, extra)
                }
                None => {
                    planner.finish_run(&mut moves)?;
                    home_planned[i] = true;
                    (None, false, false, 0.0)
                }
            };
            if moves.is_empty() {
                continue;
            }
            let q_end = planner.q;
            let parked_after = planner.zone_at(&q_end, 0.0, 0.0);
            let job = Job::new(&moves, parked_after.clone(), shared, extra);
            pending[i] = Some(Pending {
                moves,
                job,
                parked_after,
                stroke,
                q_before,
                holding_before,
                pen_change,
            });
        }
        let ends = [st.timelines[0].end_s(), st.timelines[1].end_s()];
        let first = match (&pending[0], &pending[1]) {
            (None, None) => break,
            (Some(_), None) => Side::Left,
            (None, Some(_)) => Side::Right,
            (Some(l), Some(r)) => {
                // the arm that is free first goes first; at the same time, the plan order
                let order = |p: &Pending| p.stroke.unwrap_or(usize::MAX);
                if ends[0] < ends[1] - 1e-9
                    || ((ends[0] - ends[1]).abs() <= 1e-9 && order(l) <= order(r))
                {
                    Side::Left
                } else {
                    Side::Right
                }
            }
        };
        // the first arm's job; if it meets where the other arm stands, the other arm's job
        // (which takes it elsewhere); if both meet each other's place, the other arm retreats
        // (unless the other arm is further through its strokes: then it makes room instead,
        // so that neither arm runs ahead while the other waits)
        let progress = |i: usize| {
            let total = totals[i].max(1) as f64;
            (totals[i] - queues[i].len()) as f64 / total
        };
        let b = other(first);
        let b_ahead = progress(b.index()) > progress(first.index()) && !let_other_go;
        let order = if b_ahead {
            vec![first]
        } else {
            vec![first, other(first)]
        };
        let mut placed = None;
        for side in order {
            let i = side.index();
            let info = pending[i].as_ref().map(|p| (p.stroke, p.pen_change));
            if st.try_place(side, &mut pending[i]) {
                placed = Some((side, info));
                break;
            }
        }
        match placed {
            Some((side, Some((stroke, pen_change)))) => {
                stalls = 0;
                let_other_go = false;
                let i = side.index();
                if pen_change {
                    pen_changes[i] += 1;
                }
                if let Some(j) = stroke
                    && let Some(seg) = st.timelines[i]
                        .segments
                        .iter()
                        .rev()
                        .find(|s| s.activity == Activity::Stroke { stroke: j })
                {
                    stroke_times[j] = (seg.t0_s, seg.t1_s());
                }
            }
            Some((_, None)) => {}
            None => {
                // each stall grants a retreat or lets the other arm go first; a job that stays
                // blocked after a few of them will stay blocked
                stalls += 1;
                if stalls > MAX_STALLS {
                    return Err(blocked(st.clearance_mm));
                }
                let (a, b) = (first, other(first));
                let job_a = pending[a.index()].as_ref().map(|p| p.job.clone());
                let job_b = pending[b.index()].as_ref().map(|p| p.job.clone());
                // b makes room for a's job (b's own next job, planned from where it stands
                // now, is planned again afterwards) — or else a makes room for b's
                let mut moved = false;
                let mut made_room_for_b = false;
                for (side, job) in [(b, &job_a), (a, &job_b)] {
                    let Some(job) = job else { continue };
                    let i = side.index();
                    if let Some(p) = pending[i].take() {
                        let planner = &mut st.planners[i];
                        planner.q = p.q_before;
                        planner.holding = p.holding_before;
                        match p.stroke {
                            Some(j) => queues[i].push_front(j),
                            None => home_planned[i] = false,
                        }
                    }
                    if st.retreat_for(side, job)? {
                        made_room_for_b = side == a;
                        moved = true;
                        break;
                    }
                }
                if moved {
                    // when a made room, b's job is the one to grant next
                    let_other_go = made_room_for_b;
                    continue;
                }
                // no way out: the other arm's own job goes first after all
                if !let_other_go {
                    let_other_go = true;
                    continue;
                }
                return Err(blocked(st.clearance_mm));
            }
        }
    }
    let [l, r] = st.timelines;
    Ok(Schedule {
        timeline: Timeline { arms: [l, r] },
        assignments,
        stroke_times_s: stroke_times,
        pen_changes,
        retreats: st.retreats,
    })
}

/// Consecutive stalls (no job granted) before the run is refused.
const MAX_STALLS: usize = 6;

fn blocked(clearance_mm: f64) -> SchedError {
    SchedError::Param {
        name: "clearance_mm",
        reason: format!(
            "the arms block each other: neither can make room for the other ({clearance_mm:.0} mm apart needed)"
        ),
    }
}

/// Makespan (s) of one arm drawing every stroke in plan order (pen changes at its own rack),
/// or `None` if that arm cannot reach every stroke.
pub fn single_arm_makespan(plan: &Plan, placement: &Placement, side: Side) -> Option<f64> {
    let canvas_px = [
        plan.meta.canvas.width_px as f64,
        plan.meta.canvas.height_px as f64,
    ];
    let mut planner = ArmPlanner::new(placement, side, canvas_px).ok()?;
    let mut total = 0.0;
    let mut moves = Vec::new();
    for s in &plan.strokes {
        let from_rack = planner.holding != Some(s.color);
        if from_rack {
            planner.pen_change(s.color, &mut moves).ok()?;
        }
        planner
            .stroke(s.index, &points_f64(&s.points), from_rack, &mut moves)
            .ok()?;
        total += moves.iter().map(|m| m.timed.duration_s()).sum::<f64>();
        moves.clear();
    }
    planner.finish_run(&mut moves).ok()?;
    total += moves.iter().map(|m| m.timed.duration_s()).sum::<f64>();
    Some(total)
}
