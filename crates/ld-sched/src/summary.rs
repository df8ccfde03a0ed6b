//! The run summary: makespans (two arms, one arm), pen changes, pen-up travel, the minimum
//! separation with where and when, and the highest joint speed used.

use serde::Serialize;

pub use ld_kin::PerArm;
use ld_kin::{JOINTS, Phase, Placement, Side};

use crate::arms::{Arms, SingleArm};
use crate::precedence::PaintOrder;
use crate::scheduler::Schedule;
use crate::timeline::Activity;
use crate::verify::{Closest, VerifyReport};

/// A closest approach, for the summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Approach {
    /// Surface distance (mm).
    pub distance_mm: f64,
    /// When (s).
    pub time_s: f64,
    /// Which shapes.
    pub between: String,
    /// Where (world, m).
    pub point_m: [f64; 3],
}

impl From<&Closest> for Approach {
    fn from(c: &Closest) -> Self {
        Self {
            distance_mm: c.distance_mm,
            time_s: c.time_s,
            between: c.what.clone(),
            point_m: c.point_m,
        }
    }
}

/// The highest joint speed used.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointSpeed {
    /// Speed (rad/s).
    pub rad_s: f64,
    /// Its share of the joint's URDF velocity limit.
    pub fraction_of_limit: f64,
    /// Which arm.
    pub arm: String,
    /// Joint name.
    pub joint: String,
}

/// The run summary (also the `--json` output of `ld-cli run`, under `run`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Which arms drew: `both`, or `left` / `right` when one arm drew everything (asked for,
    /// or chosen because one arm alone was faster than the two getting in each other's way).
    pub arms: Arms,
    /// When the later arm is done (s).
    pub makespan_s: f64,
    /// The two arms' makespan when both were scheduled (s; `None` if only one arm was).
    pub two_arm_makespan_s: Option<f64>,
    /// One arm drew everything because the two arms could not be kept apart (they blocked
    /// each other, or stayed too close after the last verification round).
    pub one_arm_fallback: bool,
    /// One arm drawing everything (s).
    pub single_arm_makespan_s: f64,
    /// How the single-arm figure was found.
    pub single_arm_method: String,
    /// makespan_s / single_arm_makespan_s.
    pub makespan_ratio: f64,
    /// Strokes per arm.
    pub strokes: PerArm<usize>,
    /// Strokes drawn while the other arm stood still (centre band or serialised).
    pub shared_strokes: usize,
    /// Of those, strokes serialised by verification.
    pub serialised_strokes: usize,
    /// Scheduling rounds.
    pub rounds: usize,
    /// Pens picked per arm.
    pub pen_changes: PerArm<usize>,
    /// Retreats per arm (moves out of the other arm's way).
    pub retreats: PerArm<usize>,
    /// What the look-ahead did per arm: strokes drawn ahead of one that had to wait for the
    /// other arm.
    pub drawn_ahead: PerArm<usize>,
    /// Strokes of the overlap band each arm drew although the other arm's half holds most of
    /// them (given to the arm that held their pen, saving the other a pen change).
    pub band_to_other: PerArm<usize>,
    /// Times each arm went back to its parking place so that the other could draw alone
    /// (neither arm could make room for the other otherwise): the one-arm-at-a-time fallback.
    pub parked_for_other: PerArm<usize>,
    /// How far the drawing keeps the plan's paint order: strokes laid over another colour
    /// before the strokes they cover had ended, and the share of painted pixels that end up
    /// another colour than in the plan's painting ([`crate::precedence`]).
    pub paint_order: PaintOrder,
    /// Pen-tip path length with the pen up, per arm (mm).
    pub pen_up_travel_mm: PerArm<f64>,
    /// Pen-tip path length with the pen down, per arm (mm).
    pub pen_down_mm: PerArm<f64>,
    /// Time spent waiting for the other arm (s).
    pub wait_s: PerArm<f64>,
    /// Where each arm's time goes (s).
    pub time_s: PerArm<TimeUse>,
    /// Closest approach of the two arms.
    pub min_separation: Approach,
    /// Required separation (the cell's arm margin, mm).
    pub arm_margin_mm: f64,
    /// Closest approach of an arm to the table.
    pub min_table_clearance: Approach,
    /// Closest approach of an arm to the canvas (pen excluded while drawing).
    pub min_canvas_clearance: Approach,
    /// Verification samples and interval.
    pub verified_samples: usize,
    /// Sampling interval (s).
    pub sample_interval_s: f64,
    /// Highest joint speed used.
    pub max_joint_speed: JointSpeed,
}

/// One arm's time by activity (s); the parts add up to the arm's end time.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct TimeUse {
    /// Drawing strokes (descent, drawing, lift).
    pub drawing: f64,
    /// Pen-up moves between strokes (and from the rack to a stroke).
    pub travel: f64,
    /// Pen changes at the rack.
    pub pen_changes: f64,
    /// Moves out of the other arm's way.
    pub retreats: f64,
    /// Standing still, waiting for the other arm.
    pub waiting: f64,
    /// The way home at the end.
    pub home: f64,
}

impl TimeUse {
    fn add(&mut self, activity: &Activity, d: f64) {
        match activity {
            Activity::Wait => self.waiting += d,
            Activity::Rack { .. } => self.pen_changes += d,
            Activity::Travel { .. } => self.travel += d,
            Activity::Stroke { .. } => self.drawing += d,
            Activity::Retreat => self.retreats += d,
            Activity::Home => self.home += d,
        }
    }
}

impl Summary {
    /// Records which arms drew ([`Arms::Both`], or the arm that drew alone) and the two arms'
    /// makespan if both were scheduled.
    pub fn with_arms(mut self, drawn_by: Arms, two_arm_makespan_s: Option<f64>) -> Self {
        self.arms = drawn_by;
        self.two_arm_makespan_s = two_arm_makespan_s;
        self
    }
}

impl Summary {
    /// Records that one arm drew everything because the two could not be kept apart.
    pub fn with_one_arm_fallback(mut self, fallback: bool) -> Self {
        self.one_arm_fallback = fallback;
        self
    }
}

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// The fastest joint motion found so far (by its share of the joint's limit).
#[derive(Debug, Clone, Copy)]
struct Fastest {
    rad_s: f64,
    fraction_of_limit: f64,
    side: Side,
    joint: usize,
}

/// One arm's figures from its timeline.
#[derive(Debug, Clone, Copy, Default)]
struct ArmFigures {
    pen_up_mm: f64,
    pen_down_mm: f64,
    wait_s: f64,
    time: TimeUse,
}

/// Adds up `side`'s timeline; raises `fastest` to its fastest joint motion.
fn arm_figures(
    placement: &Placement,
    sched: &Schedule,
    side: Side,
    fastest: &mut Fastest,
) -> ArmFigures {
    let mut f = ArmFigures::default();
    let limits = placement.arm(side).model.limits();
    for seg in &sched.timeline.arm(side).segments {
        f.time.add(&seg.activity, seg.duration_s);
        if seg.activity == Activity::Wait {
            f.wait_s += seg.duration_s;
        }
        let Some(tp) = &seg.path else { continue };
        let s = &tp.path.samples;
        for k in 1..s.len() {
            let d = dist(&s[k].tip_world_m, &s[k - 1].tip_world_m) * 1e3;
            if s[k].phase == Phase::Draw {
                f.pen_down_mm += d;
            } else {
                f.pen_up_mm += d;
            }
            let dt = tp.times_s[k] - tp.times_s[k - 1];
            if dt > 0.0 {
                for j in 0..JOINTS {
                    let v = (s[k].q[j] - s[k - 1].q[j]).abs() / dt;
                    let frac = v / limits.velocity_rad_s[j];
                    if frac > fastest.fraction_of_limit {
                        *fastest = Fastest {
                            rad_s: v,
                            fraction_of_limit: frac,
                            side,
                            joint: j,
                        };
                    }
                }
            }
        }
    }
    f
}

impl Summary {
    /// Figures of a verified schedule (both arms drawing; see [`Summary::with_arms`]).
    pub fn new(
        placement: &Placement,
        sched: &Schedule,
        report: &VerifyReport,
        single: &SingleArm,
        rounds: usize,
        serialised: usize,
    ) -> Self {
        let makespan = sched.timeline.makespan_s();
        let mut fastest = Fastest {
            rad_s: 0.0,
            fraction_of_limit: 0.0,
            side: Side::Left,
            joint: 0,
        };
        let figures = PerArm::from_fn(|side| arm_figures(placement, sched, side, &mut fastest));
        let count = |side: Side| sched.assignments.iter().filter(|a| a.side == side).count();
        Self {
            arms: Arms::Both,
            makespan_s: makespan,
            two_arm_makespan_s: Some(makespan),
            one_arm_fallback: false,
            single_arm_makespan_s: single.makespan_s,
            single_arm_method: single.method.clone(),
            makespan_ratio: makespan / single.makespan_s,
            strokes: PerArm::from_fn(count),
            shared_strokes: sched.assignments.iter().filter(|a| a.shared).count(),
            serialised_strokes: serialised,
            rounds,
            pen_changes: sched.pen_changes,
            retreats: sched.retreats,
            drawn_ahead: sched.drawn_ahead,
            band_to_other: sched.band_to_other,
            parked_for_other: sched.parked_for_other,
            paint_order: sched.paint_order,
            pen_up_travel_mm: figures.map(|f| f.pen_up_mm),
            pen_down_mm: figures.map(|f| f.pen_down_mm),
            wait_s: figures.map(|f| f.wait_s),
            time_s: figures.map(|f| f.time),
            min_separation: (&report.arm_arm).into(),
            arm_margin_mm: placement.cell().safety.arm_margin_mm,
            min_table_clearance: (&report.arm_table).into(),
            min_canvas_clearance: (&report.arm_canvas).into(),
            verified_samples: report.samples,
            sample_interval_s: report.sample_interval_s,
            max_joint_speed: JointSpeed {
                rad_s: fastest.rad_s,
                fraction_of_limit: fastest.fraction_of_limit,
                arm: fastest.side.name().into(),
                joint: placement.arm(fastest.side).model.limits().names[fastest.joint].clone(),
            },
        }
    }
}
