//! The shared space of the two arms as the scheduler grants it ([`crate::scheduler`]): each
//! granted segment holds reservations, window by window, of the volume its arm's body sweeps
//! ([`crate::zones`]), and the place where each arm stands after its last granted segment is
//! held open-ended. A [`Job`] asks for the zones of its motions; [`Reservations`] finds the
//! earliest start at which they keep the clearance from everything the other arm holds,
//! commits granted jobs to the arms' timelines and plans retreats.

use ld_kin::{PerArm, Placement, Side};

use crate::error::Result;
use crate::moves::{ArmPlanner, PlannedMove};
use crate::timeline::{Activity, ArmTimeline, Segment};
use crate::zones::Zone;

/// A motion of a job: its start (s from the job's start) and duration (s).
#[derive(Debug, Clone, Copy)]
pub(crate) struct MotionWindow {
    pub(crate) start_s: f64,
    pub(crate) duration_s: f64,
}

/// One job (pen change, travel, stroke — or a retreat) as it asks for the shared space: the
/// zones its motions sweep and the one where it stands afterwards, with times from its start.
#[derive(Clone)]
pub(crate) struct Job {
    /// Zones of the motions, then the parking place after them (open-ended).
    pub(crate) zones: Vec<Zone>,
    /// When its motions run.
    pub(crate) motions: Vec<MotionWindow>,
    /// Drawn while the other arm stands still.
    pub(crate) shared: bool,
    /// Clearance beyond the scheduler's (mm).
    pub(crate) extra_mm: f64,
    /// Earliest time the job may start (s from the start of the run): its stroke goes down
    /// only after the strokes it covers have ended ([`crate::precedence`]).
    pub(crate) not_before_s: f64,
}

impl Job {
    /// The job of `moves`, standing in `parked_after` when they are done.
    pub(crate) fn new(
        moves: &[PlannedMove],
        parked_after: Zone,
        shared: bool,
        extra_mm: f64,
    ) -> Self {
        let mut zones = Vec::new();
        let mut motions = Vec::with_capacity(moves.len());
        let mut off = 0.0;
        for m in moves {
            let d = m.timed.duration_s();
            motions.push(MotionWindow {
                start_s: off,
                duration_s: d,
            });
            zones.extend(m.zones.iter().map(|z| z.at(off + z.t0_s, off + z.t1_s)));
            off += d;
            if m.hold_s > 0.0 {
                // standing where the motion ended (its last window holds that pose)
                if let Some(z) = m.zones.last() {
                    zones.push(z.at(off, off + m.hold_s));
                }
                off += m.hold_s;
            }
        }
        zones.push(parked_after.at(off, f64::INFINITY));
        Self {
            zones,
            motions,
            shared,
            extra_mm,
            not_before_s: 0.0,
        }
    }
}

const EPS_S: f64 = 1e-12;

/// What has been granted so far: both arms' timelines, the reservations their segments
/// hold, and where each arm stands after its last granted segment.
pub(crate) struct Reservations<'a> {
    /// Each arm's motion planner, at the end of its timeline.
    pub(crate) planners: PerArm<ArmPlanner<'a>>,
    /// Both arms' timelines so far.
    pub(crate) timelines: PerArm<ArmTimeline>,
    /// extra clearance of each segment (parallel to `timelines[side].segments`)
    extras: PerArm<Vec<f64>>,
    /// where each arm stands after its last granted segment
    pub(crate) parked: PerArm<Zone>,
    /// The clearance every two reservations that overlap in time keep (mm).
    pub(crate) clearance_mm: f64,
    /// Retreats granted per arm.
    pub(crate) retreats: PerArm<usize>,
}

impl<'a> Reservations<'a> {
    /// Both arms parked, nothing granted.
    pub(crate) fn new(
        placement: &'a Placement,
        canvas_px: [f64; 2],
        clearance_mm: f64,
    ) -> Result<Self> {
        let mut planners = PerArm::try_from_fn(|side| ArmPlanner::new(placement, side, canvas_px))?;
        let q0 = PerArm::from_fn(|side| planners[side].q);
        let parked = PerArm::from_fn(|side| planners[side].zone_at(&q0[side], 0.0, 0.0));
        Ok(Self {
            timelines: PerArm::from_fn(|side| ArmTimeline::new(side, q0[side])),
            planners,
            extras: PerArm::default(),
            parked,
            clearance_mm,
            retreats: PerArm::default(),
        })
    }

    /// The earliest start ≥ the arm's end (and ≥ the job's `not_before_s`) such that none of the job's zones meets a zone of
    /// the other arm that overlaps it in time with less than the clearance between them (and
    /// a shared job overlaps no motion of the other arm, nor a job any shared motion). Only
    /// moves later: a job never slips into a gap before a conflicting reservation, so the
    /// arm's parking place after it (the last, open-ended zone) is checked against
    /// everything granted later in time too. `None` if the job meets the other arm's parking
    /// place after its last granted segment: that arm must make room first.
    pub(crate) fn earliest_start(&self, side: Side, job: &Job) -> Option<f64> {
        let other = side.other();
        let t_a = self.timelines[side].end_s();
        let t_b = self.timelines[other].end_s();
        let segs = &self.timelines[other].segments;
        let first = segs.partition_point(|x| x.t1_s() <= t_a);
        let mut s = t_a.max(job.not_before_s);
        loop {
            let before = s;
            for w in &job.zones {
                let (w0, w1) = (s + w.t0_s, s + w.t1_s);
                for (seg, extra) in segs[first..].iter().zip(&self.extras[other][first..]) {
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
                    if !w.clear_of(&self.parked[other], need_m) {
                        return None;
                    }
                }
            }
            for m in &job.motions {
                let (w0, w1) = (s + m.start_s, s + m.start_s + m.duration_s);
                for seg in &segs[first..] {
                    if seg.t1_s() <= w0 + EPS_S {
                        continue;
                    }
                    if seg.t0_s >= w1 - EPS_S {
                        break;
                    }
                    if seg.moving() && (job.shared || seg.shared) {
                        s = s.max(seg.t1_s() - m.start_s);
                    }
                }
            }
            if s <= before {
                return Some(s);
            }
        }
    }

    /// Moves `side` out of the way of `job` (a job of the other arm that meets where `side`
    /// stands), if it can.
    pub(crate) fn retreat_for(&mut self, side: Side, job: &Job) -> Result<bool> {
        let need_m = 1e-3 * (self.clearance_mm + job.extra_mm);
        let avoid = self.parked[side.other()].clone();
        let mv = self.planners[side].retreat(&job.zones, &avoid, need_m)?;
        self.commit_retreat(side, mv)
    }

    /// Sends `side` back to its parking place above its rack, for the other arm to draw `job`
    /// alone: the way keeps the scheduler's clearance from where the other arm stands (not
    /// the job's extra one), and the parking place the job's.
    pub(crate) fn park_for(&mut self, side: Side, job: &Job) -> Result<bool> {
        let need_m = 1e-3 * (self.clearance_mm + job.extra_mm);
        let avoid = self.parked[side.other()].clone();
        let mv = self.planners[side].park(&job.zones, &avoid, need_m, 1e-3 * self.clearance_mm)?;
        self.commit_retreat(side, mv)
    }

    /// Places the retreat `mv` of `side` at its earliest safe time, if it has one.
    fn commit_retreat(&mut self, side: Side, mv: Option<PlannedMove>) -> Result<bool> {
        let Some(mv) = mv else {
            return Ok(false);
        };
        let q_end = mv.timed.q_at(mv.timed.duration_s());
        let parked = self.planners[side].zone_at(&q_end, 0.0, 0.0);
        let moves = vec![mv];
        let retreat = Job::new(&moves, parked.clone(), false, 0.0);
        let Some(s) = self.earliest_start(side, &retreat) else {
            // not placed: the arm stays where it was
            self.planners[side].q = self.timelines[side].q_end();
            return Ok(false);
        };
        self.commit(side, moves, s, false, 0.0, parked);
        self.retreats[side] += 1;
        Ok(true)
    }

    /// Appends `moves` to `side`'s timeline from `s` (after a wait if `s` is later than the
    /// arm's end), holding their reservations.
    pub(crate) fn commit(
        &mut self,
        side: Side,
        moves: Vec<PlannedMove>,
        s: f64,
        shared: bool,
        extra_mm: f64,
        parked_after: Zone,
    ) {
        let t_a = self.timelines[side].end_s();
        let q_now = self.timelines[side].q_end();
        if s > t_a + 1e-9 {
            let zone = self.parked[side].at(0.0, s - t_a);
            self.timelines[side].segments.push(Segment {
                t0_s: t_a,
                duration_s: s - t_a,
                activity: Activity::Wait,
                path: None,
                q_start: q_now,
                shared: false,
                clearance_mm: self.clearance_mm,
                zones: vec![zone],
            });
            self.extras[side].push(0.0);
        }
        let mut t = s;
        for m in moves {
            let d = m.timed.duration_s();
            let q_start = m.timed.q_at(0.0);
            let q_end = m.timed.q_at(d);
            let hold = (m.hold_s > 0.0).then(|| m.zones.last().map(|z| z.at(0.0, m.hold_s)));
            self.timelines[side].segments.push(Segment {
                t0_s: t,
                duration_s: d,
                activity: m.activity.clone(),
                path: Some(m.timed),
                q_start,
                shared,
                clearance_mm: self.clearance_mm + extra_mm,
                zones: m.zones,
            });
            self.extras[side].push(extra_mm);
            t += d;
            if let Some(zone) = hold {
                // the gripper closing or opening: standing in the slot, the same activity
                self.timelines[side].segments.push(Segment {
                    t0_s: t,
                    duration_s: m.hold_s,
                    activity: m.activity,
                    path: None,
                    q_start: q_end,
                    shared,
                    clearance_mm: self.clearance_mm + extra_mm,
                    zones: zone.into_iter().collect(),
                });
                self.extras[side].push(extra_mm);
                t += m.hold_s;
            }
        }
        self.parked[side] = parked_after;
    }
}
