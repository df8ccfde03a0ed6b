//! The whole step from a plan to a verified two-arm run: schedule, verify, and — if the arms
//! come too close — serialise the strokes involved and schedule again (a bounded number of
//! rounds); then the summary. With [`Arms::Auto`] a cell where the two arms get in each
//! other's way so much that one arm alone would finish sooner is drawn by that arm alone, the
//! other parked at its rack.

use ld_core::Plan;
use ld_kin::{Placement, Side};

use crate::error::Result;
use crate::scheduler::{Overrides, SchedParams, Schedule, schedule, single_arm_makespan};
use crate::summary::Summary;
use crate::verify::{VerifyParams, VerifyReport, verify};

/// Which arms draw.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Arms {
    /// Both, each its half — unless one arm alone is faster (found by the single-arm
    /// comparison, [`RunParams::single_arm`]): then that arm.
    Auto,
    /// Both, each its half (the default).
    #[default]
    Both,
    /// The left arm draws everything; the right arm stays parked.
    Left,
    /// The right arm draws everything; the left arm stays parked.
    Right,
}

impl Arms {
    /// Parses `auto`, `both`, `left` or `right`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "auto" => Some(Self::Auto),
            "both" => Some(Self::Both),
            "left" => Some(Self::Left),
            "right" => Some(Self::Right),
            _ => None,
        }
    }

    /// The name [`Arms::parse`] reads.
    pub fn name(self) -> &'static str {
        match self {
            Self::Auto => "auto",
            Self::Both => "both",
            Self::Left => "left",
            Self::Right => "right",
        }
    }
}

/// Parameters of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunParams {
    /// Which arms draw.
    pub arms: Arms,
    /// Scheduler parameters.
    pub sched: SchedParams,
    /// Verification parameters.
    pub verify: VerifyParams,
    /// Scheduling rounds at most (each after serialising the strokes verification flagged).
    pub max_rounds: usize,
    /// Also plan one arm drawing everything, for the single-arm makespan.
    pub single_arm: bool,
}

impl RunParams {
    /// Defaults from the cell.
    pub fn for_placement(placement: &Placement) -> Self {
        Self {
            arms: Arms::Both,
            sched: SchedParams::for_placement(placement),
            verify: VerifyParams::for_placement(placement),
            max_rounds: 4,
            single_arm: true,
        }
    }
}

/// A verified run.
#[derive(Debug, Clone)]
pub struct Run {
    /// The schedule.
    pub schedule: Schedule,
    /// Its verification.
    pub report: VerifyReport,
    /// Scheduling rounds used.
    pub rounds: usize,
    /// Strokes serialised by verification.
    pub serialised: usize,
    /// The summary.
    pub summary: Summary,
}

/// Schedules and verifies `plan`; an unsafe result after `max_rounds` is an error.
pub fn run(plan: &Plan, placement: &Placement, params: &RunParams) -> Result<Run> {
    let only = match params.arms {
        Arms::Left => Some(Side::Left),
        Arms::Right => Some(Side::Right),
        Arms::Auto | Arms::Both => None,
    };
    let verified = rounds(plan, placement, params, only)?;
    let single = if params.single_arm {
        single_arm(plan, placement, &verified.0)
    } else {
        (f64::NAN, "not computed".into(), None)
    };
    let two_arm_makespan_s = (only.is_none()).then(|| verified.0.timeline.makespan_s());
    let mut chosen = verified;
    let mut drawn_by = only;
    if params.arms == Arms::Auto
        && let Some(side) = single.2
        && single.0 < chosen.0.timeline.makespan_s()
    {
        // one arm alone is faster: schedule that (if it cannot be made safe, both arms draw)
        if let Ok(alone) = rounds(plan, placement, params, Some(side))
            && alone.0.timeline.makespan_s() < chosen.0.timeline.makespan_s()
        {
            chosen = alone;
            drawn_by = Some(side);
        }
    }
    let (schedule, report, rounds, serialised) = chosen;
    let summary = Summary::new(
        plan,
        placement,
        &schedule,
        &report,
        (single.0, &single.1),
        rounds,
        serialised,
    )
    .with_arms(drawn_by, two_arm_makespan_s);
    Ok(Run {
        schedule,
        report,
        rounds,
        serialised,
        summary,
    })
}

/// Scheduling rounds: schedule, verify, serialise what verification flagged, again.
fn rounds(
    plan: &Plan,
    placement: &Placement,
    params: &RunParams,
    only: Option<Side>,
) -> Result<(Schedule, VerifyReport, usize, usize)> {
    let mut overrides = Overrides {
        shared: vec![false; plan.strokes.len()],
        extra_mm: vec![0.0; plan.strokes.len()],
        only,
    };
    let mut rounds = 0;
    loop {
        rounds += 1;
        let sched = schedule(plan, placement, &params.sched, &overrides)?;
        let report = verify(&sched.timeline, placement, &params.verify)?;
        let serialised = overrides.shared.iter().filter(|s| **s).count();
        if report.worst.is_none() {
            return Ok((sched, report, rounds, serialised));
        }
        if rounds >= params.max_rounds.max(1) || report.offending_strokes.is_empty() {
            report.check(rounds)?;
        }
        for &s in &report.offending_strokes {
            if let (Some(sh), Some(ex)) =
                (overrides.shared.get_mut(s), overrides.extra_mm.get_mut(s))
            {
                *sh = true;
                *ex += 0.5 * params.verify.arm_margin_mm.max(params.sched.clearance_mm);
            }
        }
    }
}

/// Single-arm makespan, how it was found, and the arm (if one arm alone can draw it all):
/// the faster of the two arms alone, else (no arm reaches the whole canvas) the two arms'
/// motions run one at a time.
fn single_arm(plan: &Plan, placement: &Placement, sched: &Schedule) -> (f64, String, Option<Side>) {
    let mut best: Option<(f64, Side)> = None;
    for side in Side::BOTH {
        if let Some(t) = single_arm_makespan(plan, placement, side)
            && best.is_none_or(|(b, _)| t < b)
        {
            best = Some((t, side));
        }
    }
    if let Some((t, side)) = best {
        return (t, format!("{side} arm alone"), Some(side));
    }
    let busy: f64 = sched
        .timeline
        .arms
        .iter()
        .flat_map(|a| a.segments.iter())
        .filter(|s| s.moving() && !matches!(s.activity, crate::timeline::Activity::Retreat))
        .map(|s| s.duration_s)
        .sum();
    (
        busy,
        "serial: each arm's own motions, one arm at a time (no arm reaches the whole canvas)"
            .into(),
        None,
    )
}
