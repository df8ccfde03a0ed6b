//! The motion check: every point of the controller's path ([`super::path`]) against the
//! verified trajectory of its arm — the planned joint states of the timeline, joint-linear
//! between samples, as verification samples them — and against its window's reserved zone
//! ([`crate::zones`], [`crate::handshake::windows`]).
//!
//! Each move's target is found on the trajectory (the first planned state at or after the
//! previous move's, every joint within [`ANCHOR_RAD`]); a target found nowhere is off the
//! trajectory. Each point of a piece is then measured against the planned states between
//! the neighbouring moves' targets: its distance to the trajectory is the largest distance of
//! the measured body points ([`super::body_points`]) to their places at the nearest planned
//! state, or on the way to a neighbouring one (joint-linear, at the point's projection in joint
//! space): an upper bound of its distance to the trajectory. A point must lie within
//! [`PEN_DOWN_LIMIT_MM`] of the trajectory on a pen-down move, within [`DEVIATION_LIMIT_MM`]
//! on a pen-up one, and each of its body's pieces
//! ([`crate::zones::Zone`]) inside the box of its window's zone (the window whose planned
//! time span holds the nearest planned state) grown by the tolerance the scheduler's
//! clearance carries for the motion between measured states
//! ([`crate::scheduler::SAMPLE_TOLERANCE_MM`]) — or, where the planned states themselves come
//! out of their zone further (a zone holds the states measured every
//! [`crate::moves::ZONE_STEP_RAD`]; where the path turns back between two of them the states
//! between can lie outside), no further out than they plus [`DEVIATION_LIMIT_MM`]. The
//! report gives both figures. A move the controller would skip (overlapping blends) is
//! refused too.

use ld_kin::{JOINTS, Joints, Placement, Side};
use nalgebra::Vector3;

use crate::body::ArmBody;
use crate::capsules::{Capsule, Cuboid};
use crate::error::SchedError;
use crate::handshake::{Window, windows};
use crate::scheduler::SAMPLE_TOLERANCE_MM;
use crate::timeline::ArmTimeline;
use crate::zones::{Cuts, Zone};

use super::body_points::{BodyPoints, deviation_m};
use super::path::{ControllerPath, PieceKind};

/// How far (mm) a point of a pen-up move (a `movej` or its blend) may lie from the verified
/// trajectory, and a program's start or a move's target from a planned state: the
/// tolerance the scheduler's clearance carries for the motion between the states it measures
/// ([`crate::scheduler::SAMPLE_TOLERANCE_MM`]), so a path within it keeps the clearance the
/// verification counted on. (The pen-up waypoints keep a far tighter bound of their own,
/// `urscript::pen_up`.)
pub const DEVIATION_LIMIT_MM: f64 = SAMPLE_TOLERANCE_MM;

/// How far (mm) a point of a pen-down move (a `movel` or its blend) may lie from the verified
/// trajectory: the pen draws there, and its waypoints (`urscript::pen_down`) keep half of it.
pub const PEN_DOWN_LIMIT_MM: f64 = 1.0;

/// How far (mm) a point of a piece of `kind` may lie from the verified trajectory.
fn limit_mm(kind: PieceKind) -> f64 {
    match kind {
        PieceKind::MovelChord | PieceKind::MovelBlend => PEN_DOWN_LIMIT_MM,
        PieceKind::MovejChord | PieceKind::MovejBlend => DEVIATION_LIMIT_MM,
    }
}

/// How close (rad, every joint) a move's target must be to a planned state to be that state.
pub const ANCHOR_RAD: f64 = 1e-4;

/// Joint steps (rad) below which the body points are interpolated linearly between two
/// planned states (a point strays from that line by under 10 µm at 1 m) rather than placed
/// by forward kinematics.
const LINEAR_BETWEEN_RAD: f64 = 0.003;

/// One program's controller path, and how to name its statements.
#[derive(Debug, Clone)]
pub struct ProgramPath {
    /// The program (`left.002.script`, `executor/left.json`).
    pub file: String,
    /// `line` (a script) or `step` (an executor program).
    pub unit: &'static str,
    /// The path.
    pub path: ControllerPath,
}

/// Where a figure was found: the program and its line (or step).
#[derive(Debug, Clone, PartialEq)]
pub struct Place {
    /// The program.
    pub file: String,
    /// `line` or `step`.
    pub unit: &'static str,
    /// Its number, 1-based.
    pub line: usize,
}

/// The worst deviation of each piece of one kind: how many, their median, 99th percentile
/// and largest (mm), and where the largest is.
#[derive(Debug, Clone, PartialEq)]
pub struct Figures {
    /// Pieces measured.
    pub count: usize,
    /// Median of their worst deviations (mm).
    pub median_mm: f64,
    /// 99th percentile (mm).
    pub p99_mm: f64,
    /// The largest (mm).
    pub max_mm: f64,
    /// Where the largest is.
    pub worst: Option<Place>,
}

impl Figures {
    fn of(mut values: Vec<(f64, Place)>) -> Self {
        if values.is_empty() {
            return Self {
                count: 0,
                median_mm: 0.0,
                p99_mm: 0.0,
                max_mm: 0.0,
                worst: None,
            };
        }
        values.sort_by(|a, b| a.0.total_cmp(&b.0));
        let n = values.len();
        let at = |q: f64| values[((q * (n - 1) as f64).round() as usize).min(n - 1)].0;
        let (max_mm, worst) = values
            .last()
            .map_or((0.0, None), |(v, p)| (*v, Some(p.clone())));
        Self {
            count: n,
            median_mm: at(0.5),
            p99_mm: at(0.99),
            max_mm,
            worst,
        }
    }
}

/// What the check found on one arm.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmMotion {
    /// `movej` chords.
    pub movej_chords: Figures,
    /// `movej` blends.
    pub movej_blends: Figures,
    /// `movel` chords.
    pub movel: Figures,
    /// `movel` blends.
    pub movel_blends: Figures,
    /// How far (mm) the body's pieces come out of their window's zone boxes at most (0 when
    /// inside).
    pub zone_excess_mm: f64,
    /// How far (mm) the verified trajectory's own planned states come out of their windows'
    /// zone boxes at most, at the states the path passes (the zones hold the states measured
    /// every [`crate::moves::ZONE_STEP_RAD`], not always the ones in between).
    pub planned_zone_excess_mm: f64,
    /// How far (mm) the path comes out of a zone box beyond its nearest planned state (the
    /// export's own share of [`ArmMotion::zone_excess_mm`]).
    pub zone_excess_beyond_plan_mm: f64,
    /// Where.
    pub zone_worst: Option<Place>,
    /// Moves the controller would skip (overlapping blends).
    pub overlaps: usize,
    /// The first thing refused, if any.
    pub refused: Option<Refusal>,
}

/// Something the check refuses.
#[derive(Debug, Clone, PartialEq)]
pub struct Refusal {
    /// Where.
    pub place: Place,
    /// What strays.
    pub what: String,
    /// How far (mm).
    pub distance_mm: f64,
    /// How far it may (mm).
    pub limit_mm: f64,
}

impl Refusal {
    /// As the error `ld-cli run` and the bindings report.
    pub fn error(&self, side: Side) -> SchedError {
        SchedError::MotionStrays {
            arm: side.name().to_owned(),
            file: self.place.file.clone(),
            unit: self.place.unit,
            line: self.place.line,
            what: self.what.clone(),
            distance_mm: self.distance_mm,
            limit_mm: self.limit_mm,
        }
    }
}

/// A planned state of the trajectory.
struct Planned {
    q: Joints,
    t_s: f64,
}

/// The planned states' body points, computed as the check walks forward and dropped behind
/// it.
struct Cache {
    base: usize,
    pts: std::collections::VecDeque<Option<Vec<Vector3<f64>>>>,
    /// The planned states' own zone excess (m; `None` inside: not yet measured).
    excess: std::collections::HashMap<usize, Option<f64>>,
}

/// One arm's verified trajectory and what measuring against it needs.
struct Verified<'a> {
    placement: &'a Placement,
    planned: Vec<Planned>,
    windows: Vec<Window>,
    arm: &'a ArmTimeline,
    points: BodyPoints,
    body: ArmBody,
    cuts: Option<Cuts>,
    cache: Cache,
    caps: Vec<Capsule>,
    boxes: Vec<Cuboid>,
    /// Body points of a state not cached.
    scratch: Vec<Vector3<f64>>,
}

fn max_abs(a: &Joints, b: &Joints) -> f64 {
    (0..JOINTS).map(|j| (a[j] - b[j]).abs()).fold(0.0, f64::max)
}

impl<'a> Verified<'a> {
    fn new(placement: &'a Placement, arm: &'a ArmTimeline) -> Self {
        let mut planned = Vec::new();
        for seg in &arm.segments {
            match &seg.path {
                Some(tp) => planned.extend(tp.path.samples.iter().zip(&tp.times_s).map(
                    |(s, t)| Planned {
                        q: s.q,
                        t_s: seg.t0_s + t,
                    },
                )),
                None => planned.push(Planned {
                    q: seg.q_start,
                    t_s: seg.t0_s,
                }),
            }
        }
        if planned.is_empty() {
            planned.push(Planned {
                q: arm.q0,
                t_s: 0.0,
            });
        }
        // where one motion ends and the next starts the state repeats: one of them
        planned.dedup_by(|b, a| b.q == a.q);
        Self {
            placement,
            planned,
            windows: windows(arm),
            arm,
            points: BodyPoints::new(placement, arm.side),
            body: ArmBody::new(placement, arm.side),
            cuts: None,
            cache: Cache {
                base: 0,
                pts: std::collections::VecDeque::new(),
                excess: std::collections::HashMap::new(),
            },
            caps: Vec::new(),
            boxes: Vec::new(),
            scratch: Vec::new(),
        }
    }

    /// Makes sure the body points of planned state `j` are at hand ([`Self::pts`]).
    fn ensure(&mut self, j: usize) {
        if j < self.cache.base {
            self.points
                .at_into(self.placement, &self.planned[j].q, &mut self.scratch);
            return;
        }
        let k = j - self.cache.base;
        while self.cache.pts.len() <= k {
            self.cache.pts.push_back(None);
        }
        if self.cache.pts[k].is_none() {
            self.cache.pts[k] = Some(self.points.at(self.placement, &self.planned[j].q));
        }
    }

    /// The body points of planned state `j` (after [`Self::ensure`]).
    fn pts(&self, j: usize) -> &[Vector3<f64>] {
        match j
            .checked_sub(self.cache.base)
            .and_then(|k| self.cache.pts.get(k))
        {
            Some(Some(p)) => p,
            _ => &self.scratch,
        }
    }

    /// Drops the cached points before `lo`.
    fn forget_before(&mut self, lo: usize) {
        while self.cache.base < lo && !self.cache.pts.is_empty() {
            self.cache.pts.pop_front();
            self.cache.base += 1;
        }
        if self.cache.pts.is_empty() {
            self.cache.base = self.cache.base.max(lo);
        }
        if self.cache.excess.len() > 4096 {
            self.cache.excess.retain(|&j, _| j >= lo);
        }
    }

    /// How far (m) planned state `j` itself comes out of its window's zone ([`Self::zone_excess`]).
    fn planned_excess(&mut self, j: usize) -> Option<f64> {
        if let Some(e) = self.cache.excess.get(&j) {
            return *e;
        }
        let q = self.planned.get(j)?.q;
        let e = self.zone_excess(&q, j);
        self.cache.excess.insert(j, e);
        e
    }

    /// The first planned state at or after `from` within [`ANCHOR_RAD`] of `q`.
    fn anchor(&self, q: &Joints, from: usize) -> Option<usize> {
        (from..self.planned.len()).find(|&j| max_abs(&self.planned[j].q, q) <= ANCHOR_RAD)
    }

    /// The smallest body deviation (m) of `q` from the planned states at or after `from`.
    fn nearest_anywhere(&mut self, q: &Joints, from: usize) -> f64 {
        let p = self.points.at(self.placement, q);
        let mut best = f64::INFINITY;
        for j in from..self.planned.len() {
            let s = self.points.at(self.placement, &self.planned[j].q);
            best = best.min(deviation_m(&p, &s));
        }
        best
    }

    /// The deviation (m) of the state `q` (body points `p`) from the way between planned
    /// states `a` and `b = a + 1`, at `q`'s projection in joint space.
    fn between(&mut self, q: &Joints, p: &[Vector3<f64>], a: usize) -> f64 {
        let b = a + 1;
        if b >= self.planned.len() {
            return f64::INFINITY;
        }
        let (qa, qb) = (self.planned[a].q, self.planned[b].q);
        let d: Joints = std::array::from_fn(|j| qb[j] - qa[j]);
        let len2: f64 = d.iter().map(|x| x * x).sum();
        if len2 <= 0.0 {
            return f64::INFINITY;
        }
        let s = ((0..JOINTS).map(|j| (q[j] - qa[j]) * d[j]).sum::<f64>() / len2).clamp(0.0, 1.0);
        if max_abs(&qa, &qb) < LINEAR_BETWEEN_RAD {
            self.ensure(a);
            self.ensure(b);
            let (pa, pb) = (self.pts(a), self.pts(b));
            p.iter()
                .zip(pa.iter().zip(pb))
                .map(|(x, (u, v))| (x - (u + (v - u) * s)).norm_squared())
                .fold(0.0, f64::max)
                .sqrt()
        } else {
            let qs: Joints = std::array::from_fn(|j| qa[j] + d[j] * s);
            let ps = self.points.at(self.placement, &qs);
            deviation_m(p, &ps)
        }
    }

    /// The deviation (m) of `q` from the trajectory between planned states `lo..=hi`, the
    /// search started near `hint` (everywhere in the range without one), the planned state
    /// it is nearest and its deviation (m) from that state.
    fn deviation(
        &mut self,
        q: &Joints,
        lo: usize,
        hi: usize,
        hint: Option<usize>,
    ) -> (f64, usize, f64) {
        let p = self.points.at(self.placement, q);
        // a hill-climb from the hint: a window past it, moved on while its far end is the
        // nearest (everywhere in the range without a hint)
        let (mut from, mut to) = match hint {
            Some(h) => (h.saturating_sub(3).max(lo), (h + 12).min(hi)),
            None => (lo, hi),
        };
        let mut near: Vec<(f64, usize)> = Vec::with_capacity(to + 1 - from);
        loop {
            for j in from..=to {
                self.ensure(j);
                near.push((deviation_m(&p, self.pts(j)), j));
            }
            let last = near
                .iter()
                .copied()
                .fold((f64::INFINITY, from), |a, b| if b.0 < a.0 { b } else { a })
                .1;
            if last < to || to >= hi {
                break;
            }
            from = to + 1;
            to = (to + 12).min(hi);
        }
        let (best, j) = near
            .iter()
            .copied()
            .fold((f64::INFINITY, lo), |a, b| if b.0 < a.0 { b } else { a });
        // the way between two planned states holds the nearest point when one of them is
        // about as near as the nearest state (a point half-way between two is nearly as far
        // from each): the segments next to every such state
        let mut d = best;
        let mut done = usize::MAX;
        for &(dj, i) in &near {
            if dj > 2.0 * best + 1e-9 {
                continue;
            }
            for a in [i.wrapping_sub(1), i] {
                if a >= lo && a < hi && a != done {
                    d = d.min(self.between(q, &p, a));
                    done = a;
                }
            }
        }
        (d, j, best)
    }

    /// How far (m) the body's pieces at `q` come out of the zone of the window holding planned
    /// state `j` (the least over the windows holding it), `None` when no window with a zone
    /// holds it.
    fn zone_excess(&mut self, q: &Joints, j: usize) -> Option<f64> {
        let t = self.planned.get(j)?.t_s;
        self.body
            .shapes_into(self.placement, q, &mut self.caps, &mut self.boxes);
        let cuts = self
            .cuts
            .get_or_insert_with(|| Cuts::for_capsules(&self.caps).with_boxes(self.boxes.len()));
        let mine = Zone::of_shapes(cuts, &self.caps, &self.boxes, 0.0, 0.0);
        let first = self.windows.partition_point(|w| w.t1_s < t - 1e-9);
        let mut best: Option<f64> = None;
        for w in self.windows[first..]
            .iter()
            .take_while(|w| w.t0_s <= t + 1e-9)
        {
            let Some(zone) = self
                .arm
                .segments
                .get(w.segment)
                .and_then(|s| s.zones.get(w.zone))
            else {
                continue;
            };
            let mut excess: f64 = 0.0;
            for (a, z) in mine.pieces.iter().zip(&zone.pieces) {
                if a.is_empty() {
                    continue;
                }
                for k in 0..3 {
                    excess = excess.max(z.lo[k] - a.lo[k]).max(a.hi[k] - z.hi[k]);
                }
            }
            best = Some(best.map_or(excess, |b| b.min(excess)));
        }
        best
    }
}

/// Checks the programs of `side`'s arm (in the order they run) against its verified
/// trajectory in `arm` (see the module).
pub fn check_arm(placement: &Placement, arm: &ArmTimeline, programs: &[ProgramPath]) -> ArmMotion {
    let mut v = Verified::new(placement, arm);
    let mut values: [Vec<(f64, Place)>; 4] = Default::default();
    let (mut zone_excess, mut zone_worst) = (0.0f64, None);
    let (mut planned_excess, mut zone_beyond) = (0.0f64, 0.0f64);
    let mut zone_refusal: Option<Refusal> = None;
    let mut overlaps = 0;
    let mut refused: Option<Refusal> = None;
    let mut worst_stray: Option<Refusal> = None;
    let mut cursor = 0usize;
    let zone_limit_m = SAMPLE_TOLERANCE_MM * 1e-3;
    let limit_m = DEVIATION_LIMIT_MM * 1e-3;
    'programs: for prog in programs {
        let place = |line: usize| Place {
            file: prog.file.clone(),
            unit: prog.unit,
            line,
        };
        let path = &prog.path;
        for &k in &path.overlaps {
            overlaps += 1;
            if refused.is_none() {
                let m = &path.moves[k];
                refused = Some(Refusal {
                    place: place(m.line),
                    what: "the controller would skip this move: its blend overlaps a neighbouring one (Overlapping Blends); its radius".into(),
                    distance_mm: m.blend_m * 1e3,
                    limit_mm: 0.0,
                });
            }
        }
        // the targets on the trajectory
        let Some(start) = v.anchor(&path.start, cursor) else {
            let d = v.nearest_anywhere(&path.start, cursor);
            refused.get_or_insert(Refusal {
                place: place(path.moves.first().map_or(1, |m| m.line)),
                what: "the program starts off the verified trajectory".into(),
                distance_mm: d * 1e3,
                limit_mm: DEVIATION_LIMIT_MM,
            });
            break 'programs;
        };
        let mut anchors = Vec::with_capacity(path.moves.len());
        let mut at = start;
        for m in &path.moves {
            match v.anchor(&m.q, at) {
                Some(j) => {
                    anchors.push(j);
                    at = j;
                }
                None => {
                    let d = v.nearest_anywhere(&m.q, at);
                    refused.get_or_insert(Refusal {
                        place: place(m.line),
                        what: "the move's target is off the verified trajectory".into(),
                        distance_mm: d * 1e3,
                        limit_mm: DEVIATION_LIMIT_MM,
                    });
                    break 'programs;
                }
            }
        }
        let anchor_of = |k: isize| -> usize {
            if k < 0 {
                start
            } else {
                anchors.get(k as usize).copied().unwrap_or(at)
            }
        };
        for piece in &path.pieces {
            let k = piece.index as isize;
            let (lo, hi) = match piece.kind {
                PieceKind::MovejChord | PieceKind::MovelChord => (anchor_of(k - 1), anchor_of(k)),
                PieceKind::MovejBlend | PieceKind::MovelBlend => {
                    (anchor_of(k - 1), anchor_of(k + 1))
                }
            };
            let (lo, hi) = (lo.saturating_sub(1), (hi + 1).min(v.planned.len() - 1));
            v.forget_before(lo);
            let mut hint = None;
            let mut worst: f64 = 0.0;
            for q in &piece.q {
                let (d, j, dj) = v.deviation(q, lo, hi, hint);
                hint = Some(j);
                worst = worst.max(d);
                // no window with a zone holds the nearest planned state: nothing to measure
                let Some(ej) = v.planned_excess(j) else {
                    continue;
                };
                // the planned states about it: the nearest and its neighbours
                let planned = (j.saturating_sub(1)..=(j + 1).min(v.planned.len() - 1))
                    .filter_map(|i| v.planned_excess(i))
                    .fold(f64::NEG_INFINITY, f64::max);
                let planned = planned.max(0.0);
                planned_excess = planned_excess.max(planned);
                let refuse_above = zone_limit_m.max(planned + limit_m);
                // every point of the body's shapes lies within dj of its place at planned
                // state j (`body_points`), so the pieces' boxes do, and the point's excess
                // over the zones of j's windows is at most j's own plus dj: measured only
                // where that could raise a figure or be refused
                let upper = ej + dj;
                if upper <= zone_excess
                    && upper - planned <= zone_beyond
                    && (upper <= refuse_above || zone_refusal.is_some())
                {
                    continue;
                }
                let Some(e) = v.zone_excess(q, j) else {
                    continue;
                };
                let beyond = e - planned;
                if e > zone_excess {
                    zone_excess = e;
                }
                if beyond > zone_beyond {
                    zone_beyond = beyond;
                    zone_worst = Some(place(path.moves[piece.index].line));
                }
                if e > refuse_above && zone_refusal.is_none() {
                    zone_refusal = Some(Refusal {
                        place: place(path.moves[piece.index].line),
                        what: format!(
                            "the controller's {} leaves its window's reserved zone (the planned states there by {:.2} mm) by",
                            piece.kind.name(),
                            planned * 1e3
                        ),
                        distance_mm: e * 1e3,
                        limit_mm: refuse_above * 1e3,
                    });
                }
            }
            let line = path.moves[piece.index].line;
            let slot = match piece.kind {
                PieceKind::MovejChord => 0,
                PieceKind::MovejBlend => 1,
                PieceKind::MovelChord => 2,
                PieceKind::MovelBlend => 3,
            };
            values[slot].push((worst * 1e3, place(line)));
            if worst * 1e3 > limit_mm(piece.kind)
                && worst_stray
                    .as_ref()
                    .is_none_or(|w| worst * 1e3 > w.distance_mm)
            {
                worst_stray = Some(Refusal {
                    place: place(line),
                    what: format!(
                        "the controller's {} strays from the verified trajectory",
                        piece.kind.name()
                    ),
                    distance_mm: worst * 1e3,
                    limit_mm: limit_mm(piece.kind),
                });
            }
        }
        cursor = at;
    }
    let refused = refused.or(worst_stray).or(zone_refusal);
    let [movej_chords, movej_blends, movel, movel_blends] = values.map(Figures::of);
    ArmMotion {
        movej_chords,
        movej_blends,
        movel,
        movel_blends,
        zone_excess_mm: zone_excess * 1e3,
        planned_zone_excess_mm: planned_excess * 1e3,
        zone_excess_beyond_plan_mm: zone_beyond * 1e3,
        zone_worst,
        overlaps,
        refused,
    }
}

/// The largest body deviation (m) of the states of `path`'s pieces from the path through
/// `along` (joint-linear between its states, as [`Verified`] measures against the planned
/// states): how far a path that retraces another strays from it.
#[cfg(test)]
pub(crate) fn retrace_deviation_m(
    placement: &Placement,
    side: Side,
    along: &[Joints],
    path: &ControllerPath,
) -> f64 {
    let points = BodyPoints::new(placement, side);
    let pts: Vec<Vec<Vector3<f64>>> = along.iter().map(|q| points.at(placement, q)).collect();
    let between = |q: &Joints, p: &[Vector3<f64>], a: usize| -> f64 {
        let (qa, qb) = (along[a], along[a + 1]);
        let d: Joints = std::array::from_fn(|j| qb[j] - qa[j]);
        let len2: f64 = d.iter().map(|x| x * x).sum();
        if len2 <= 0.0 {
            return deviation_m(p, &pts[a]);
        }
        let s = ((0..JOINTS).map(|j| (q[j] - qa[j]) * d[j]).sum::<f64>() / len2).clamp(0.0, 1.0);
        let qs: Joints = std::array::from_fn(|j| qa[j] + d[j] * s);
        deviation_m(p, &points.at(placement, &qs))
    };
    let mut worst: f64 = 0.0;
    for q in path.pieces.iter().flat_map(|p| p.q.iter()) {
        let p = points.at(placement, q);
        let near: Vec<f64> = pts.iter().map(|s| deviation_m(&p, s)).collect();
        let best = near.iter().copied().fold(f64::INFINITY, f64::min);
        let mut d = best;
        for (i, &di) in near.iter().enumerate() {
            if di > 2.0 * best + 1e-9 {
                continue;
            }
            for a in [i.wrapping_sub(1), i] {
                if a != usize::MAX && a + 1 < along.len() {
                    d = d.min(between(q, &p, a));
                }
            }
        }
        worst = worst.max(d);
    }
    worst
}
