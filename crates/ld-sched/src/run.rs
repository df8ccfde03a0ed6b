//! The whole step from a plan to a verified two-arm run: schedule, verify, and — if the arms
//! come too close — serialise the strokes involved and schedule again (a bounded number of
//! rounds); then the summary. With [`Arms::Auto`] a cell where the two arms get in each
//! other's way so much that one arm alone would finish sooner is drawn by that arm alone, the
//! other parked at its rack. A plan the two arms cannot draw safely together (they block each
//! other, or verification still finds them too close after the last round) is drawn by one
//! arm alone if one reaches every stroke: slower, never an error
//! ([`Summary::one_arm_fallback`]).

use std::fmt;

use ld_core::Plan;
use ld_core::plan_io::STROKE_TOPIC;
use ld_kin::{Placement, Side, check};
use serde::{Deserialize, Deserializer, Serialize};

use crate::arms::{Arms, SingleArm};
use crate::error::{Result, SchedError};
use crate::scheduler::{Overrides, SchedParams, Schedule, schedule, single_arm_makespan};
use crate::summary::Summary;
use crate::timeline::Activity;
use crate::verify::{VerifyParams, VerifyReport, verify};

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

    /// Every range rule of a run's parameters: `SchedError::Param` naming the first one out
    /// of range (the scheduler's, then verification's, then `max_rounds` ≥ 1).
    pub fn validate(&self) -> Result<()> {
        self.sched.validate()?;
        self.verify.validate()?;
        check::at_least("max_rounds", self.max_rounds, 1)?;
        Ok(())
    }
}

/// Run parameters by name, each optional (what a caller changes from the cell's defaults);
/// unknown names are refused. The names are the bindings' keywords: `centre_band_mm`,
/// `clearance_mm`, `arm_margin_mm`, `table_margin_mm`, `sample_interval_s`, `table_z_m`,
/// `max_rounds`, `single_arm`, `arms`, `keep_paint_order`. From a [`RunParams`] every one is
/// set.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunOverrides {
    /// [`SchedParams::centre_band_mm`].
    pub centre_band_mm: Option<f64>,
    /// [`SchedParams::clearance_mm`].
    pub clearance_mm: Option<f64>,
    /// [`VerifyParams::arm_margin_mm`].
    pub arm_margin_mm: Option<f64>,
    /// [`VerifyParams::table_margin_mm`].
    pub table_margin_mm: Option<f64>,
    /// [`VerifyParams::sample_interval_s`].
    pub sample_interval_s: Option<f64>,
    /// [`VerifyParams::table_z_m`].
    pub table_z_m: Option<f64>,
    /// [`RunParams::max_rounds`] (signed, so that a negative count is named as out of range).
    pub max_rounds: Option<i64>,
    /// [`RunParams::single_arm`] (a boolean, not anything with a truth value).
    #[serde(default, deserialize_with = "strict_bool")]
    pub single_arm: Option<bool>,
    /// [`RunParams::arms`], by name (`auto`, `both`, `left`, `right`).
    pub arms: Option<String>,
    /// [`SchedParams::keep_paint_order`] (a boolean, as `single_arm`).
    #[serde(default, deserialize_with = "strict_bool")]
    pub keep_paint_order: Option<bool>,
}

impl RunOverrides {
    /// `params` with the values given here put in, validated ([`RunParams::validate`]).
    pub fn apply(&self, mut params: RunParams) -> Result<RunParams> {
        let set = |slot: &mut f64, v: Option<f64>| {
            if let Some(v) = v {
                *slot = v;
            }
        };
        set(&mut params.sched.centre_band_mm, self.centre_band_mm);
        set(&mut params.verify.arm_margin_mm, self.arm_margin_mm);
        // the scheduler plans with the margin asked for, unless told its own clearance (an
        // invalid margin is left for validation to name)
        if let (Some(m), None) = (self.arm_margin_mm, self.clearance_mm)
            && m.is_finite()
            && m >= 0.0
        {
            params.sched.clearance_mm = m + crate::scheduler::SAMPLE_TOLERANCE_MM;
        }
        set(&mut params.sched.clearance_mm, self.clearance_mm);
        set(&mut params.verify.table_margin_mm, self.table_margin_mm);
        set(&mut params.verify.sample_interval_s, self.sample_interval_s);
        set(&mut params.verify.table_z_m, self.table_z_m);
        if let Some(r) = self.max_rounds {
            check::at_least("max_rounds", r, 1)?;
            params.max_rounds = usize::try_from(r).unwrap_or(usize::MAX);
        }
        if let Some(s) = self.single_arm {
            params.single_arm = s;
        }
        if let Some(k) = self.keep_paint_order {
            params.sched.keep_paint_order = k;
        }
        if let Some(a) = &self.arms {
            params.arms = a.parse().map_err(|reason| SchedError::Param {
                name: "arms",
                reason,
            })?;
        }
        params.validate()?;
        Ok(params)
    }
}

impl From<&RunParams> for RunOverrides {
    fn from(p: &RunParams) -> Self {
        Self {
            centre_band_mm: Some(p.sched.centre_band_mm),
            clearance_mm: Some(p.sched.clearance_mm),
            arm_margin_mm: Some(p.verify.arm_margin_mm),
            table_margin_mm: Some(p.verify.table_margin_mm),
            sample_interval_s: Some(p.verify.sample_interval_s),
            table_z_m: Some(p.verify.table_z_m),
            max_rounds: Some(i64::try_from(p.max_rounds).unwrap_or(i64::MAX)),
            single_arm: Some(p.single_arm),
            arms: Some(p.arms.to_string()),
            keep_paint_order: Some(p.sched.keep_paint_order),
        }
    }
}

/// An optional boolean that only a boolean fills (some deserializers give any value's truth
/// value when asked for a `bool`).
fn strict_bool<'de, D: Deserializer<'de>>(deserializer: D) -> Result<Option<bool>, D::Error> {
    struct Visitor;
    impl<'de> serde::de::Visitor<'de> for Visitor {
        type Value = Option<bool>;
        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str("a boolean or nothing")
        }
        fn visit_bool<E: serde::de::Error>(self, v: bool) -> Result<Self::Value, E> {
            Ok(Some(v))
        }
        fn visit_none<E: serde::de::Error>(self) -> Result<Self::Value, E> {
            Ok(None)
        }
        fn visit_unit<E: serde::de::Error>(self) -> Result<Self::Value, E> {
            Ok(None)
        }
        fn visit_some<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
            d.deserialize_any(self)
        }
    }
    deserializer.deserialize_option(Visitor)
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

/// A schedule that verification passed, after the rounds it took.
#[derive(Debug, Clone)]
struct Verified {
    schedule: Schedule,
    report: VerifyReport,
    rounds: usize,
    serialised: usize,
}

/// Schedules and verifies `plan`; an unsafe result after `max_rounds` is an error, and so
/// is a parameter out of range ([`RunParams::validate`]).
pub fn run(plan: &Plan, placement: &Placement, params: &RunParams) -> Result<Run> {
    params.validate()?;
    let only = params.arms.alone();
    let (verified, fallback) = match rounds(plan, placement, params, only) {
        Ok(v) => (v, None),
        Err(e) if only.is_none() && two_arm_conflict(&e, params) => {
            // the two arms could not be kept apart: one arm alone draws it (slower, not an
            // error), unless neither reaches every stroke
            let Some(side) = fastest_single_arm(plan, placement).map(|(_, side)| side) else {
                return Err(e);
            };
            let alone = rounds(plan, placement, params, Some(side)).map_err(|_| e)?;
            (alone, Some(side))
        }
        Err(e) => return Err(e),
    };
    let single = if params.single_arm {
        single_arm(plan, placement, &verified.schedule)
    } else {
        SingleArm::not_computed()
    };
    let two_arm_makespan_s =
        (only.is_none() && fallback.is_none()).then(|| verified.schedule.timeline.makespan_s());
    let mut chosen = verified;
    let mut drawn_by = only.or(fallback);
    if params.arms == Arms::Auto
        && let Some(side) = single.side
        && single.makespan_s < chosen.schedule.timeline.makespan_s()
    {
        // one arm alone is faster: schedule that (if it cannot be made safe, both arms draw)
        if let Ok(alone) = rounds(plan, placement, params, Some(side))
            && alone.schedule.timeline.makespan_s() < chosen.schedule.timeline.makespan_s()
        {
            chosen = alone;
            drawn_by = Some(side);
        }
    }
    let Verified {
        schedule,
        report,
        rounds,
        serialised,
    } = chosen;
    let summary = Summary::new(placement, &schedule, &report, &single, rounds, serialised)
        .with_arms(Arms::drawn_by(drawn_by), two_arm_makespan_s)
        .with_one_arm_fallback(fallback.is_some());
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
) -> Result<Verified> {
    let mut overrides = Overrides {
        shared: vec![false; plan.strokes.len()],
        extra_mm: vec![0.0; plan.strokes.len()],
        only,
    };
    let mut rounds = 0;
    loop {
        rounds += 1;
        let schedule = schedule(plan, placement, &params.sched, &overrides)?;
        let report = verify(&schedule.timeline, placement, &params.verify)?;
        let serialised = overrides.shared.iter().filter(|s| **s).count();
        if report.worst.is_none() {
            return Ok(Verified {
                schedule,
                report,
                rounds,
                serialised,
            });
        }
        if rounds >= params.max_rounds.max(1) || report.offending_strokes.is_empty() {
            report.check(rounds)?;
        }
        serialise(&mut overrides, &report, params);
    }
}

/// The strokes verification flagged become shared (drawn while the other arm stands still)
/// and get half the margin more clearance.
fn serialise(overrides: &mut Overrides, report: &VerifyReport, params: &RunParams) {
    for &s in &report.offending_strokes {
        if let (Some(sh), Some(ex)) = (overrides.shared.get_mut(s), overrides.extra_mm.get_mut(s)) {
            *sh = true;
            *ex += 0.5 * params.verify.arm_margin_mm.max(params.sched.clearance_mm);
        }
    }
}

/// `plan` with its strokes in the order the MCAP file `mcap_bytes` logs them: its
/// `/plan/stroke` messages by log time (a plan.mcap logs the plan's order, a run.mcap each
/// stroke at its planned start, both arms together), renumbered in that order; bytes that are
/// not MCAP leave the plan as it is.
pub fn in_logged_order(mut plan: Plan, mcap_bytes: &[u8]) -> Result<Plan> {
    #[derive(Deserialize)]
    struct Logged {
        index: usize,
    }
    if !mcap_bytes.starts_with(b"\x89MCAP") {
        return Ok(plan);
    }
    let bad = |e: &dyn fmt::Display| SchedError::Plan {
        reason: format!("{STROKE_TOPIC}: {e}"),
    };
    let mut logged: Vec<(u64, usize)> = Vec::with_capacity(plan.strokes.len());
    for msg in mcap::MessageStream::new(mcap_bytes).map_err(|e| bad(&e))? {
        let msg = msg.map_err(|e| bad(&e))?;
        if msg.channel.topic == STROKE_TOPIC {
            let stroke: Logged = serde_json::from_slice(&msg.data).map_err(|e| bad(&e))?;
            logged.push((msg.log_time, stroke.index));
        }
    }
    logged.sort_unstable();
    let mut strokes: Vec<Option<ld_core::Stroke>> = plan.strokes.into_iter().map(Some).collect();
    plan.strokes = logged
        .iter()
        .filter_map(|&(_, i)| strokes.get_mut(i).and_then(Option::take))
        .enumerate()
        .map(|(k, mut s)| {
            s.index = k;
            s
        })
        .collect();
    Ok(plan)
}

/// `true` if `e` says the two arms could not be kept apart although the scheduler kept the
/// margin verification asks for: they block each other, or verification still finds them too
/// close after the last round. (A scheduler told to keep less than the margin is a setting to
/// correct, and its unsafe run stays an error.)
fn two_arm_conflict(e: &SchedError, params: &RunParams) -> bool {
    match e {
        SchedError::Blocked { .. } => true,
        SchedError::Unsafe { .. } => params.sched.clearance_mm >= params.verify.arm_margin_mm,
        _ => false,
    }
}

/// The faster of the two arms drawing everything alone (its makespan), `None` if neither
/// reaches every stroke.
fn fastest_single_arm(plan: &Plan, placement: &Placement) -> Option<(f64, Side)> {
    let mut best: Option<(f64, Side)> = None;
    for side in Side::BOTH {
        if let Some(t) = single_arm_makespan(plan, placement, side)
            && best.is_none_or(|(b, _)| t < b)
        {
            best = Some((t, side));
        }
    }
    best
}

/// The single-arm comparison: the faster of the two arms alone, else (no arm reaches the
/// whole canvas) the two arms' motions run one at a time.
fn single_arm(plan: &Plan, placement: &Placement, sched: &Schedule) -> SingleArm {
    if let Some((t, side)) = fastest_single_arm(plan, placement) {
        return SingleArm {
            makespan_s: t,
            method: format!("{side} arm alone"),
            side: Some(side),
        };
    }
    let busy: f64 = sched
        .timeline
        .arms
        .iter()
        .flat_map(|(_, a)| a.segments.iter())
        .filter(|s| s.moving() && !matches!(s.activity, Activity::Retreat))
        .map(|s| s.duration_s)
        .sum();
    SingleArm {
        makespan_s: busy,
        method:
            "serial: each arm's own motions, one arm at a time (no arm reaches the whole canvas)"
                .into(),
        side: None,
    }
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeSet;

    use super::*;
    use crate::testing::{placement, plan};

    #[test]
    fn serialising_makes_the_flagged_strokes_shared_with_more_clearance() {
        let p = placement();
        let params = RunParams::for_placement(p);
        let n = plan().strokes.len();
        let mut overrides = Overrides {
            shared: vec![false; n],
            extra_mm: vec![0.0; n],
            only: None,
        };
        let mut report = verify(
            &crate::timeline::Timeline {
                arms: ld_kin::PerArm::from_fn(|side| {
                    crate::timeline::ArmTimeline::new(side, [0.0; ld_kin::JOINTS])
                }),
            },
            p,
            &params.verify,
        )
        .unwrap();
        // a stroke index past the plan is left alone
        report.offending_strokes = BTreeSet::from([1, 3, n + 5]);
        serialise(&mut overrides, &report, &params);
        serialise(&mut overrides, &report, &params);
        let step = 0.5 * params.verify.arm_margin_mm.max(params.sched.clearance_mm);
        assert!(step > 0.0);
        for i in 0..n {
            let flagged = i == 1 || i == 3;
            assert_eq!(overrides.shared[i], flagged, "stroke {i}");
            let extra = if flagged { 2.0 * step } else { 0.0 };
            assert_eq!(overrides.extra_mm[i], extra, "stroke {i}");
        }
    }

    #[test]
    fn rounds_serialise_what_verification_flagged_until_the_run_is_safe() {
        // a scheduler that ignores the arms' sizes (no clearance) against the real margin
        let p = placement();
        let mut params = RunParams::for_placement(p);
        params.sched.clearance_mm = 0.0;
        params.max_rounds = 8;
        let first = schedule(plan(), p, &params.sched, &Overrides::default()).unwrap();
        let flagged = verify(&first.timeline, p, &params.verify)
            .unwrap()
            .offending_strokes;
        assert!(!flagged.is_empty(), "no clearance: the arms come too close");
        let v = rounds(plan(), p, &params, None).unwrap();
        assert!(v.rounds > 1);
        assert_eq!(v.report.worst, None);
        // every stroke flagged in the first round is drawn shared in the end, and the count
        // of serialised strokes is the count of shared ones (no centre band here)
        let shared: BTreeSet<usize> = (0..plan().strokes.len())
            .filter(|&i| v.schedule.assignments[i].shared)
            .collect();
        assert!(flagged.is_subset(&shared), "{flagged:?} ⊄ {shared:?}");
        assert_eq!(v.serialised, shared.len());
    }

    #[test]
    fn run_refuses_parameters_out_of_range() {
        let p = placement();
        let mut params = RunParams::for_placement(p);
        params.max_rounds = 0;
        let e = run(plan(), p, &params).unwrap_err();
        assert!(
            matches!(
                e,
                SchedError::Param {
                    name: "max_rounds",
                    ..
                }
            ),
            "{e}"
        );
        let o = RunOverrides {
            sample_interval_s: Some(0.0),
            ..RunOverrides::default()
        };
        let e = o.apply(RunParams::for_placement(p)).unwrap_err();
        assert!(
            matches!(
                e,
                SchedError::Param {
                    name: "sample_interval_s",
                    ..
                }
            ),
            "{e}"
        );
        // a margin given alone is what the scheduler plans with; a clearance given wins; an
        // invalid margin is named as such
        let margin = |m: f64, c: Option<f64>| {
            RunOverrides {
                arm_margin_mm: Some(m),
                clearance_mm: c,
                ..RunOverrides::default()
            }
            .apply(RunParams::for_placement(p))
        };
        let r = margin(80.0, None).unwrap();
        assert_eq!(
            r.sched.clearance_mm,
            80.0 + crate::scheduler::SAMPLE_TOLERANCE_MM
        );
        assert_eq!(margin(80.0, Some(40.0)).unwrap().sched.clearance_mm, 40.0);
        let e = margin(f64::INFINITY, None).unwrap_err();
        assert!(
            matches!(
                e,
                SchedError::Param {
                    name: "arm_margin_mm",
                    ..
                }
            ),
            "{e}"
        );
        for a in Arms::ALL {
            assert_eq!(a.to_string().parse::<Arms>(), Ok(a));
        }
        assert!("both arms".parse::<Arms>().is_err());
        // every parameter goes through by name: the overrides of a run's parameters give
        // those parameters back, the paint-order switch included
        let mut changed = RunParams::for_placement(p);
        changed.sched.keep_paint_order = true;
        changed.single_arm = false;
        let back = RunOverrides::from(&changed)
            .apply(RunParams::for_placement(p))
            .unwrap();
        assert_eq!(back, changed);
    }

    #[test]
    fn a_run_mcap_gives_the_strokes_in_the_order_they_are_drawn() {
        let (plan, p) = (plan(), placement());
        let mut params = RunParams::for_placement(p);
        params.single_arm = false;
        let r = run(plan, p, &params).unwrap();
        let trace = crate::trace::TraceParams {
            rate_hz: 10.0,
            ..crate::trace::TraceParams::default()
        };
        let bytes = crate::trace::run_mcap_bytes(plan, p, &r, &trace).unwrap();
        let drawn = in_logged_order(plan.clone(), &bytes).unwrap();
        // every stroke once, by its planned start, renumbered in that order
        let starts = &r.schedule.stroke_times_s;
        let mut expected: Vec<usize> = (0..plan.strokes.len()).collect();
        expected.sort_by(|&a, &b| starts[a].start_s.total_cmp(&starts[b].start_s));
        assert_ne!(
            expected,
            (0..plan.strokes.len()).collect::<Vec<_>>(),
            "plan order"
        );
        assert_eq!(drawn.strokes.len(), plan.strokes.len());
        for (k, (s, &j)) in drawn.strokes.iter().zip(&expected).enumerate() {
            assert_eq!(s.index, k);
            assert_eq!(s.points, plan.strokes[j].points, "stroke {k}: plan's {j}");
        }
        // a JSON plan keeps its order
        let same = in_logged_order(plan.clone(), b"{}").unwrap();
        assert_eq!(same.strokes, plan.strokes);
    }
}
