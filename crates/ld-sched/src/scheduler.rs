//! Coordinated parallel drawing (paper §IV-A), made safe.
//!
//! The plan's order is the priority. Each arm takes the next not-yet-drawn stroke of the
//! order that is its own ([`crate::dispatch`]: the strokes of its half, and those of the
//! overlap band it holds the pen for); in a plan grouped by colour it may draw one of its
//! next strokes of the colour run ahead while that one must wait for the other arm (the
//! look-ahead). The two arms work concurrently.
//! Before a stroke an arm changes pen when the stroke's colour differs from the pen it holds,
//! by pre-planned moves to its own rack that never take the pen into the other half.
//!
//! **Shared zones and reservations** (the private module `reservations`). Every piece of an arm's
//! timeline (a motion or a wait) reserves, window by window, the volume its body sweeps
//! ([`crate::zones`]: boxes around the pieces of the capsule model, measured on the path
//! samples). Two reservations of different arms that overlap in time must leave
//! `clearance_mm` between them, so the arms may draw at the same canvas x as long as their
//! bodies are apart; a *shared* stroke (one that touches the centre band, or one that
//! verification found too close) also may not overlap in time with any motion of the other
//! arm: it is drawn while the other arm stands still.
//!
//! **Granting.** Each arm's next job (pen change + travel + stroke, or the way home) is
//! planned from the end of its timeline. The arm that is free first asks first; a job is
//! placed at the earliest time after its arm is free and after every conflicting reservation
//! already granted to the other arm has ended — it never slips in before one, so a grant is
//! never invalidated by a later one and the order of grants is the only order there is: no
//! circular wait, no deadlock. A stroke that would wait gives way to a later stroke of the
//! same arm that can start at once, if the look-ahead offers one. The one reservation that
//! has no end is where the other arm stands after its last granted job. A job that meets it
//! is held back and the other arm's own next job is granted first (it takes that arm
//! elsewhere), unless that arm has less left to draw than this one: then it retreats (a
//! short pen-up move outwards, or to above its rack) to a place clear of the job, and plans
//! its next job again from there.
//!
//! **One arm at a time.** When neither arm can retreat for the other, one goes back to its
//! parking place above its rack (keeping the scheduler's clearance from where the other
//! stands) so that the other draws alone; only when that fails too is the run refused with
//! [`SchedError::Blocked`], which names both arms' states and the cell keys to change (and
//! [`crate::run`](mod@crate::run) then lets one arm draw everything, if one reaches every
//! stroke). Every step grants a job, a retreat or a way home, and those are bounded, so
//! scheduling always ends.

use ld_core::Plan;
use ld_kin::{Joints, PerArm, Placement, Side, check};

use crate::assignment::{Assignment, assign, check_racks};
use crate::dispatch::Dispatch;
pub use crate::dispatch::{LOOK_AHEAD_GROUPED_STROKES, PEN_CHANGE_FACTOR, look_ahead_window};
use crate::error::{Result, SchedError};
use crate::moves::{ArmPlanner, PlannedMove};
use crate::precedence::{PaintOrder, paint_order, predecessors};
use crate::reservations::{Job, Reservations};
use crate::timeline::{Activity, Segment, Timeline};
use crate::zones::Zone;

/// What the scheduler's clearance adds to the arm margin (mm) for the motion between the
/// joint states at which a zone is measured: a point of the body strays from the chord
/// between two measured states by at most r·θ²/8, and with every joint moving at most
/// 0.05 rad (θ ≤ 0.05·√6 rad) that is under 2 mm at r = 1 m
/// ([`crate::moves::ZONE_STEP_RAD`]). Verification checks the exact margin every sample
/// interval and serialises what comes nearer, so this only sets how often it has to.
pub const SAMPLE_TOLERANCE_MM: f64 = 3.0;

/// Parameters of the scheduler.
#[derive(Debug, Clone, PartialEq)]
pub struct SchedParams {
    /// Full width of the centre band (mm): strokes touching it are shared.
    pub centre_band_mm: f64,
    /// Required distance between the two arms' body boundaries in reservations that overlap
    /// in time (mm): the cell's arm margin plus a tolerance for motion between path samples.
    pub clearance_mm: f64,
    /// Strokes of the overlap band go to the arm that holds their pen where that saves a pen
    /// change ([`crate::dispatch`]); `false`: each to the arm of its half.
    pub band_by_pen: bool,
    /// In a plan grouped by colour, an arm whose next stroke must wait may draw a later one
    /// of its own colour run meanwhile ([`crate::dispatch`]).
    pub look_ahead: bool,
    /// A stroke laid over another colour goes down only after the strokes it covers have
    /// ended, whichever arm draws them ([`crate::precedence`]), so the paper shows exactly
    /// the plan's painting. Off by default: on eleven photos (2000 strokes, k = 4) it raises
    /// the makespan ratio by up to 0.33 (to 0.57–0.71 plain, 0.62–0.90 grouped by colour),
    /// where without it the drawing changes at most 5.4 % of the painted pixels (grouped at
    /// most 0.8 %; the run summary's `paint_order`).
    pub keep_paint_order: bool,
}

impl SchedParams {
    /// Defaults for a placement: no centre band (the reservations keep the arms apart
    /// wherever they draw); the arm margin plus [`SAMPLE_TOLERANCE_MM`].
    pub fn for_placement(placement: &Placement) -> Self {
        Self {
            centre_band_mm: 0.0,
            clearance_mm: placement.cell().safety.arm_margin_mm + SAMPLE_TOLERANCE_MM,
            band_by_pen: true,
            look_ahead: true,
            keep_paint_order: false,
        }
    }

    /// `SchedError::Param` naming the first parameter out of range: both are finite numbers
    /// ≥ 0.
    pub fn validate(&self) -> Result<()> {
        check::non_negative("centre_band_mm", self.centre_band_mm)?;
        Ok(check::non_negative("clearance_mm", self.clearance_mm)?)
    }
}

/// When a stroke's drawing motion (descend, approach, draw, lift) runs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StrokeTime {
    /// Start (s from the start of the run).
    pub start_s: f64,
    /// End (s).
    pub end_s: f64,
}

/// The scheduled run.
#[derive(Debug, Clone)]
pub struct Schedule {
    /// Both arms' timelines.
    pub timeline: Timeline,
    /// Per stroke: which arm, shared or not (after any serialising by verification).
    pub assignments: Vec<Assignment>,
    /// Per stroke: when its drawing motion runs.
    pub stroke_times_s: Vec<StrokeTime>,
    /// Pen changes (pens picked) per arm.
    pub pen_changes: PerArm<usize>,
    /// Retreats per arm.
    pub retreats: PerArm<usize>,
    /// Strokes each arm drew ahead of one that had to wait for the other arm.
    pub drawn_ahead: PerArm<usize>,
    /// Strokes of the overlap band each arm drew although the other arm's half holds most of
    /// them.
    pub band_to_other: PerArm<usize>,
    /// Times each arm went back to its parking place so that the other could draw alone
    /// (neither could make room for the other otherwise).
    pub parked_for_other: PerArm<usize>,
    /// How far the drawing keeps the plan's paint order.
    pub paint_order: PaintOrder,
}

/// An arm's next job, planned from the end of its timeline but not yet placed.
struct Pending {
    moves: Vec<PlannedMove>,
    job: Job,
    parked_after: Zone,
    /// The stroke it draws or fetches the pen for (`None`: putting the pen back and going
    /// home).
    stroke: Option<usize>,
    /// The planner's state before it was planned (to plan it again after a retreat).
    q_before: Joints,
    holding_before: Option<usize>,
    at_rack_before: bool,
    /// A pen change only: the stroke it fetches the pen for is the arm's next job.
    pen_change: bool,
}

/// Points of a stroke in px as f64.
pub fn points_f64(points: &[[f32; 2]]) -> Vec<[f64; 2]> {
    points
        .iter()
        .map(|p| [f64::from(p[0]), f64::from(p[1])])
        .collect()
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

/// A job granted: whose, and what it did.
#[derive(Debug, Clone, Copy)]
struct Grant {
    side: Side,
    stroke: Option<usize>,
    pen_change: bool,
    /// The stroke of its own it was drawn ahead of (which waits), if any.
    ahead_of: Option<usize>,
}

/// The scheduling loop's state: the reservations, whose each stroke is and which each arm
/// draws next, its next job, and how the last steps went.
struct Scheduler<'p, 'a> {
    plan: &'p Plan,
    /// Each stroke's pen (`Plan::pen_indices`): the rack slot it is picked from.
    pens: Vec<usize>,
    overrides: &'p Overrides,
    assignments: Vec<Assignment>,
    res: Reservations<'a>,
    /// Whose each stroke is and which each arm draws next.
    dispatch: Dispatch,
    /// Each arm's next job, planned but not granted.
    pending: PerArm<Option<Pending>>,
    /// The arm's way home has been planned (it has no job after it).
    home_planned: PerArm<bool>,
    /// The arm's last planned job was a pen change: its next travel starts at the rack.
    at_rack: PerArm<bool>,
    pen_changes: PerArm<usize>,
    /// Times each arm went back to its parking place for the other to draw alone.
    parked_for_other: PerArm<usize>,
    stroke_times: Vec<StrokeTime>,
    /// Per stroke, the earlier strokes of another colour it covers ([`crate::precedence`]):
    /// with `keep_paint_order` it goes down only after they have ended.
    covers: Vec<Vec<usize>>,
    /// [`SchedParams::keep_paint_order`].
    keep_paint_order: bool,
    /// A stroke whose cover rule is waived: the other arm, which had its strokes, has no job
    /// left to draw them with.
    cover_waived: Option<usize>,
    /// Steps in a row that granted no job.
    stalls: usize,
    /// The arm that was not first to ask may go first, even if it is further through its
    /// strokes (set after the first arm made room for it, or when no arm can make room).
    let_other_go: bool,
    /// Look-ahead on ([`SchedParams::look_ahead`]).
    look_ahead: bool,
}

impl<'p, 'a> Scheduler<'p, 'a> {
    /// Assigns the strokes, checks the racks and parks both arms.
    fn new(
        plan: &'p Plan,
        placement: &'a Placement,
        params: &SchedParams,
        overrides: &'p Overrides,
    ) -> Result<Self> {
        if plan.strokes.is_empty() {
            return Err(SchedError::Plan {
                reason: "no strokes".into(),
            });
        }
        params.validate()?;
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
        let dispatch = Dispatch::new(
            plan,
            placement,
            &assignments,
            overrides.only,
            !params.band_by_pen,
        )?;
        let res = Reservations::new(placement, canvas_px, params.clearance_mm)?;
        // the two parking places must be apart
        let gap_mm = 1e3 * res.parked.left.gap(&res.parked.right);
        if gap_mm < params.clearance_mm {
            return Err(check::invalid(
                "clearance_mm",
                format_args!(
                    "≤ the gap between the arms' parking places above their racks, {gap_mm:.0} mm (the cell's safety.arm_margin_mm + {SAMPLE_TOLERANCE_MM:.0} mm unless given)"
                ),
                format_args!("{:.0}", params.clearance_mm),
            )
            .into());
        }
        Ok(Self {
            plan,
            pens: plan.pen_indices(),
            overrides,
            dispatch,
            res,
            pending: PerArm::default(),
            home_planned: PerArm::default(),
            at_rack: PerArm::default(),
            pen_changes: PerArm::default(),
            parked_for_other: PerArm::default(),
            stroke_times: vec![StrokeTime::default(); plan.strokes.len()],
            covers: predecessors(plan),
            keep_paint_order: params.keep_paint_order,
            cover_waived: None,
            stalls: 0,
            let_other_go: false,
            look_ahead: params.look_ahead,
            assignments,
        })
    }

    /// Grants jobs until both arms are home.
    fn run(mut self) -> Result<Schedule> {
        loop {
            self.plan_next_jobs()?;
            let Some(first) = self.first_to_ask() else {
                break;
            };
            match self.grant(first)? {
                Some(g) => self.granted(g),
                None => self.stalled(first)?,
            }
        }
        let retreats = self.res.retreats;
        let times: Vec<(f64, f64)> = self
            .stroke_times
            .iter()
            .map(|t| (t.start_s, t.end_s))
            .collect();
        let paint_order = paint_order(self.plan, &self.covers, &times);
        Ok(Schedule {
            timeline: Timeline {
                arms: self.res.timelines,
            },
            assignments: self.assignments,
            stroke_times_s: self.stroke_times,
            pen_changes: self.pen_changes,
            retreats,
            drawn_ahead: self.dispatch.drawn_ahead,
            band_to_other: self.dispatch.band_to_other,
            parked_for_other: self.parked_for_other,
            paint_order,
        })
    }

    /// Both arms' next jobs, planned from the ends of their timelines (an arm that has one
    /// pending, or is on its way home, keeps it).
    fn plan_next_jobs(&mut self) -> Result<()> {
        for side in Side::BOTH {
            if self.pending[side].is_none() && !self.home_planned[side] {
                self.pending[side] = self.next_job(side)?;
            }
        }
        Ok(())
    }

    /// `side`'s next job: a pen change if its next stroke's pen differs from the one it holds,
    /// else travel and that stroke, or putting the pen back and going home. `None` if that
    /// needs no motion.
    ///
    /// The pen change is a job of its own, granted before the stroke's: an arm whose stroke
    /// must wait for the other arm fetches its pen meanwhile (at its own rack, away from the
    /// other arm) and waits above the rack instead of waiting first and changing pens after.
    fn next_job(&mut self, side: Side) -> Result<Option<Pending>> {
        let holding = PerArm::from_fn(|s| self.res.planners[s].holding);
        let front = self.dispatch.front(side, &holding);
        let planner = &mut self.res.planners[side];
        let (q_before, holding_before) = (planner.q, planner.holding);
        let at_rack_before = self.at_rack[side];
        let mut moves = Vec::new();
        let (stroke, pen_change, shared, extra) = match front {
            Some(j) if planner.holding != Some(self.pens[j]) => {
                planner.pen_change(self.pens[j], &mut moves)?;
                self.at_rack[side] = true;
                (Some(j), true, false, 0.0)
            }
            Some(j) => {
                let stroke = &self.plan.strokes[j];
                planner.stroke(j, &points_f64(&stroke.points), at_rack_before, &mut moves)?;
                self.at_rack[side] = false;
                let extra = self.overrides.extra_mm.get(j).copied().unwrap_or(0.0);
                (Some(j), false, self.assignments[j].shared, extra)
            }
            None => {
                planner.finish_run(&mut moves)?;
                self.home_planned[side] = true;
                (None, false, false, 0.0)
            }
        };
        if moves.is_empty() {
            return Ok(None);
        }
        let q_end = planner.q;
        let parked_after = planner.zone_at(&q_end, 0.0, 0.0);
        let job = Job::new(&moves, parked_after.clone(), shared, extra);
        Ok(Some(Pending {
            moves,
            job,
            parked_after,
            stroke,
            q_before,
            holding_before,
            at_rack_before,
            pen_change,
        }))
    }

    /// The arm that asks first: the one that is free first; at the same time, the one whose
    /// job comes first in the plan order. `None` when neither has a job left.
    fn first_to_ask(&self) -> Option<Side> {
        let ends = PerArm::from_fn(|side| self.res.timelines[side].end_s());
        match (&self.pending.left, &self.pending.right) {
            (None, None) => None,
            (Some(_), None) => Some(Side::Left),
            (None, Some(_)) => Some(Side::Right),
            (Some(l), Some(r)) => {
                let order = |p: &Pending| p.stroke.unwrap_or(usize::MAX);
                let left = ends.left < ends.right - 1e-9
                    || ((ends.left - ends.right).abs() <= 1e-9 && order(l) <= order(r));
                Some(if left { Side::Left } else { Side::Right })
            }
        }
    }

    /// Grants the first arm's job — or, if that job would wait for the other arm, a stroke it
    /// may draw ahead meanwhile; if the job meets where the other arm stands, the other arm's
    /// job (which takes it elsewhere) — unless the other arm has less left to draw (then it
    /// makes room instead, so that neither arm runs ahead while the other waits).
    fn grant(&mut self, first: Side) -> Result<Option<Grant>> {
        let other = first.other();
        // an arm waiting for a stroke of the other's to go down first lets the other go
        let other_ahead = self.dispatch.remaining_s(other) < self.dispatch.remaining_s(first)
            && !self.let_other_go
            && !self.waits_for_cover(first);
        let order: &[Side] = if other_ahead {
            &[first]
        } else {
            &[first, other]
        };
        for &side in order {
            let Some(p) = self.pending[side].as_ref() else {
                continue;
            };
            let grant = Grant {
                side,
                stroke: p.stroke,
                pen_change: p.pen_change,
                ahead_of: None,
            };
            let free_s = self.res.timelines[side].end_s();
            let not_before = match (p.stroke, p.pen_change) {
                (Some(j), false) => self.not_before(side, j, &p.moves),
                _ => Some(0.0),
            };
            let Some(not_before_s) = not_before else {
                // a stroke it covers is not drawn yet: another of its own meanwhile, or the
                // other arm goes
                if let Some(g) = self.draw_ahead(side)? {
                    return Ok(Some(g));
                }
                continue;
            };
            let Some(p) = self.pending[side].as_mut() else {
                continue;
            };
            p.job.not_before_s = not_before_s;
            // placed at its earliest safe time, if it has one now
            let start = self.res.earliest_start(side, &p.job);
            if start.is_none_or(|s| s > free_s + NO_WAIT_S)
                && let Some(g) = self.draw_ahead(side)?
            {
                return Ok(Some(g));
            }
            let Some(start) = start else {
                continue;
            };
            if let Some(p) = self.pending[side].take() {
                self.res.commit(
                    side,
                    p.moves,
                    start,
                    p.job.shared,
                    p.job.extra_mm,
                    p.parked_after,
                );
            }
            return Ok(Some(grant));
        }
        Ok(None)
    }

    /// While `side`'s next stroke must wait: a later stroke of its own that it can start at
    /// once ([`Dispatch::look_ahead`]), granted in its place; the waiting stroke stays its
    /// next and is planned again from where this one ends.
    fn draw_ahead(&mut self, side: Side) -> Result<Option<Grant>> {
        if !self.look_ahead {
            return Ok(None);
        }
        let Some(p) = self.pending[side].as_ref() else {
            return Ok(None);
        };
        let (Some(front), false) = (p.stroke, p.pen_change) else {
            return Ok(None);
        };
        let candidates = self.dispatch.look_ahead(side, front);
        if candidates.is_empty() {
            return Ok(None);
        }
        let before = (p.q_before, p.holding_before, p.at_rack_before);
        let after = (
            self.res.planners[side].q,
            self.res.planners[side].holding,
            self.at_rack[side],
        );
        let free_s = self.res.timelines[side].end_s();
        for c in candidates {
            let planner = &mut self.res.planners[side];
            (planner.q, planner.holding) = (before.0, before.1);
            let mut moves = Vec::new();
            let points = points_f64(&self.plan.strokes[c].points);
            if planner.stroke(c, &points, before.2, &mut moves).is_err() {
                // out of reach from here: not a stroke to draw ahead
                continue;
            }
            let q_end = planner.q;
            let parked_after = planner.zone_at(&q_end, 0.0, 0.0);
            let Some(not_before_s) = self.not_before(side, c, &moves) else {
                // it covers a stroke not drawn yet
                continue;
            };
            let extra = self.overrides.extra_mm.get(c).copied().unwrap_or(0.0);
            let shared = self.assignments[c].shared;
            let mut job = Job::new(&moves, parked_after.clone(), shared, extra);
            job.not_before_s = not_before_s;
            if let Some(s) = self.res.earliest_start(side, &job)
                && s <= free_s + NO_WAIT_S
            {
                self.res.commit(side, moves, s, shared, extra, parked_after);
                self.at_rack[side] = false;
                self.pending[side] = None;
                return Ok(Some(Grant {
                    side,
                    stroke: Some(c),
                    pen_change: false,
                    ahead_of: Some(front),
                }));
            }
        }
        let planner = &mut self.res.planners[side];
        (planner.q, planner.holding, self.at_rack[side]) = after;
        Ok(None)
    }

    /// When `side`'s job drawing stroke `j` (its `moves`: the travel, then the stroke) may
    /// start: the stroke goes down once every stroke it covers has ended
    /// ([`crate::precedence`]), the travel before it may run meanwhile. `None` while one of
    /// those is not yet granted.
    fn not_before(&self, side: Side, j: usize, moves: &[PlannedMove]) -> Option<f64> {
        let mut end_s: f64 = 0.0;
        if self.keep_paint_order && self.cover_waived != Some(j) {
            for &i in &self.covers[j] {
                if !self.dispatch.is_drawn(i) {
                    return None;
                }
                // the arm's own strokes end before its next one anyway
                if self.assignments[i].side != side {
                    end_s = end_s.max(self.stroke_times[i].end_s);
                }
            }
        }
        let lead_s: f64 = moves
            .iter()
            .take_while(|m| m.activity != Activity::Stroke { stroke: j })
            .map(|m| m.timed.duration_s() + m.hold_s)
            .sum();
        Some(end_s - lead_s)
    }

    /// `side`'s next job draws a stroke that covers one not yet drawn.
    fn waits_for_cover(&self, side: Side) -> bool {
        self.pending[side]
            .as_ref()
            .is_some_and(|p| match (p.stroke, p.pen_change) {
                (Some(j), false) => self.not_before(side, j, &p.moves).is_none(),
                _ => false,
            })
    }

    /// Counts a granted job (its pen change, its stroke's times and arm).
    fn granted(&mut self, g: Grant) {
        self.stalls = 0;
        self.let_other_go = false;
        let segs = &self.res.timelines[g.side].segments;
        if g.pen_change {
            self.pen_changes[g.side] += 1;
            // the moves of the visit: the last rack segments
            let visit: Vec<&Segment> = segs
                .iter()
                .rev()
                .take_while(|s| matches!(s.activity, Activity::Rack { .. }))
                .collect();
            let job_s: f64 = visit.iter().map(|s| s.duration_s).sum();
            let to_rack_s = visit.last().map_or(0.0, |s| s.duration_s);
            self.dispatch.pen_change_took(g.side, to_rack_s, job_s);
        } else if let Some(j) = g.stroke {
            if let Some(seg) = segs
                .iter()
                .rev()
                .find(|s| s.activity == Activity::Stroke { stroke: j })
            {
                self.stroke_times[j] = StrokeTime {
                    start_s: seg.t0_s,
                    end_s: seg.t1_s(),
                };
            }
            self.dispatch.drawn(g.side, j, g.ahead_of);
            self.assignments[j].side = g.side;
        }
    }

    /// No job could be granted: an arm makes room for the other's job, or else the other
    /// arm's own job goes first; when neither helps, one arm goes back to its parking place
    /// for the other to draw alone. Each stall grants a retreat or lets the other arm go
    /// first; a job that stays blocked after all of them is refused, naming both arms.
    fn stalled(&mut self, first: Side) -> Result<()> {
        self.stalls += 1;
        if self.waits_for_cover(first) {
            // the other arm has the strokes it waits for: that arm's job goes first, the
            // waiting arm making room for it; an arm with no job left draws nothing more, so
            // the waiting stroke goes down without waiting for it
            let other = first.other();
            let Some(job) = self.pending[other].as_ref().map(|p| p.job.clone()) else {
                self.cover_waived = self.pending[first].as_ref().and_then(|p| p.stroke);
                return Ok(());
            };
            self.take_back(first);
            if self.res.retreat_for(first, &job)? {
                self.let_other_go = true;
                return Ok(());
            }
            if self.res.park_for(first, &job)? {
                self.parked_for_other[first] += 1;
                self.let_other_go = true;
                return Ok(());
            }
        }
        if self.stalls <= MAX_STALLS {
            if let Some(made_room_for) = self.make_room(first, false)? {
                // when the first arm made room, the other's job is the one to grant next
                self.let_other_go = made_room_for != first;
                return Ok(());
            }
            // no way out: the other arm's own job goes first after all
            if !self.let_other_go {
                self.let_other_go = true;
                return Ok(());
            }
        }
        if self.stalls <= MAX_STALLS + 2
            && let Some(made_room_for) = self.make_room(first, true)?
        {
            self.parked_for_other[made_room_for.other()] += 1;
            self.let_other_go = made_room_for != first;
            return Ok(());
        }
        Err(self.blocked())
    }

    /// The other arm retreats out of the way of `first`'s job (its own next job is planned
    /// again afterwards from where it then stands), or else `first` out of the way of the
    /// other's; `home`: back to its parking place, for the other to draw alone. Returns whose
    /// job the retreat made room for, `None` if neither could.
    fn make_room(&mut self, first: Side, home: bool) -> Result<Option<Side>> {
        let other = first.other();
        let jobs = PerArm::from_fn(|side| self.pending[side].as_ref().map(|p| p.job.clone()));
        for (mover, for_side) in [(other, first), (first, other)] {
            let Some(job) = &jobs[for_side] else { continue };
            self.take_back(mover);
            let made = if home {
                self.res.park_for(mover, job)?
            } else {
                self.res.retreat_for(mover, job)?
            };
            if made {
                return Ok(Some(for_side));
            }
        }
        Ok(None)
    }

    /// Un-plans `side`'s pending job: its planner back where it was (its stroke stays its
    /// next, or its way home is planned again).
    fn take_back(&mut self, side: Side) {
        let Some(p) = self.pending[side].take() else {
            return;
        };
        let planner = &mut self.res.planners[side];
        planner.q = p.q_before;
        planner.holding = p.holding_before;
        self.at_rack[side] = p.at_rack_before;
        if p.stroke.is_none() {
            self.home_planned[side] = false;
        }
    }

    /// The refusal when neither arm can make room for the other: both arms' states.
    fn blocked(&self) -> SchedError {
        let state =
            |side: Side| {
                let arm = &self.res.timelines[side];
                let tip = self.res.planners[side].tip_canvas_mm(&arm.q_end());
                let last = arm.segments.iter().rev().find(|s| s.moving()).map_or(
                    "parked".to_string(),
                    |s| match &s.activity {
                        Activity::Stroke { stroke } => format!("after stroke {stroke}"),
                        Activity::Rack { .. } => "after a pen change".into(),
                        Activity::Retreat => "after a retreat".into(),
                        Activity::Home => "home".into(),
                        Activity::Travel { .. } | Activity::Wait => "pen up".into(),
                    },
                );
                let next = match self.pending[side].as_ref().and_then(|p| p.stroke) {
                    Some(j) => format!("next stroke {j}"),
                    None => "done".into(),
                };
                format!(
                    "{side} arm {last} at {:.0} s, pen tip at ({:.0}, {:.0}) mm, {next}",
                    arm.end_s(),
                    tip[0],
                    tip[1]
                )
            };
        SchedError::Blocked {
            left: state(Side::Left),
            right: state(Side::Right),
            gap_mm: 1e3 * self.res.parked.left.gap(&self.res.parked.right),
            need_mm: self.res.clearance_mm,
        }
    }
}

/// Schedules `plan` on the two arms.
pub fn schedule(
    plan: &Plan,
    placement: &Placement,
    params: &SchedParams,
    overrides: &Overrides,
) -> Result<Schedule> {
    Scheduler::new(plan, placement, params, overrides)?.run()
}

/// A small time (s): a job that starts within it of its arm being free does not wait.
const NO_WAIT_S: f64 = 1e-9;

/// Consecutive stalls (no job granted) before an arm goes back to its parking place for the
/// other to draw alone.
const MAX_STALLS: usize = 6;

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
    for (s, pen) in plan.strokes.iter().zip(plan.pen_indices()) {
        let from_rack = planner.holding != Some(pen);
        if from_rack {
            planner.pen_change(pen, &mut moves).ok()?;
        }
        planner
            .stroke(s.index, &points_f64(&s.points), from_rack, &mut moves)
            .ok()?;
        total += moves.iter().map(PlannedMove::duration_s).sum::<f64>();
        moves.clear();
    }
    planner.finish_run(&mut moves).ok()?;
    total += moves.iter().map(PlannedMove::duration_s).sum::<f64>();
    Some(total)
}

#[cfg(test)]
mod tests;
