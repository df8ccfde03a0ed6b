//! Which stroke each arm draws next ([`crate::scheduler`] asks): the plan's order is the
//! priority, and each arm draws its strokes in that order.
//!
//! **Whose stroke.** A stroke that only one arm reaches (it lies further than
//! `canvas.half_overlap_mm` into one half, or only one rack holds its pen) is that arm's. The
//! strokes of the overlap band, which both arms reach, go to the arm of the side that holds
//! most of their length, the sides split at the line of the band that evens the arms'
//! estimated work ([`crate::balance`]; the middle line for an even plan) — unless that saves
//! nothing but costs a pen
//! change: they are decided a pen run at a time (the consecutive strokes of one pen), when
//! the first arm comes to the run, and an arm's share of a run that it would draw without
//! holding that pen then or drawing other strokes of the run anyway goes to the other arm, if
//! that arm reaches all of it and the share takes less than [`PEN_CHANGE_FACTOR`] pen
//! changes. So a stroke is drawn by whichever arm holds its pen at the time, where it can.
//!
//! **Look-ahead.** In a plan grouped by colour (`group_colors`), while an arm's next stroke
//! must wait for the other arm, it may draw a later stroke of its own instead
//! ([`Dispatch::look_ahead`]): one of the next [`LOOK_AHEAD_GROUPED_STROKES`] of its strokes,
//! in the same block of the plan as the waiting one — the colour run of a depth frame — with
//! the pen it holds, the one starting nearest to where the arm's last one ended first; and
//! never while it has drawn that many strokes ahead of its earliest one not yet drawn. So each
//! arm's order stays the plan's at the scale a viewer sees: a stroke is drawn at most that many
//! of the arm's strokes early, and within its colour run. In a plan not grouped by colour each
//! arm keeps the plan's order exactly ([`look_ahead_window`]).

use std::collections::VecDeque;

use ld_core::Plan;
use ld_kin::{PerArm, Placement, Side};

use crate::assignment::{Assignment, stroke_points_mm};
use crate::balance::{SplitStroke, balanced_split, side_at};
use crate::error::Result;

/// Most strokes an arm draws ahead of its earliest stroke not yet drawn, and how far down its
/// order it looks for one, in a plan grouped by colour (`group_colors`), where the block is
/// the colour run of a depth frame: measured on the hold-out photos (2000 strokes, k = 4), 24
/// strokes nearest first cut the arms' waiting by a quarter and the two-arm makespan by up to
/// 7 %; 10–12 strokes, or 24 within one grid cell, by 1 % or less.
pub const LOOK_AHEAD_GROUPED_STROKES: usize = 24;

/// The look-ahead window of a plan: [`LOOK_AHEAD_GROUPED_STROKES`] if it is grouped by colour,
/// else none. Without `group_colors` a plan changes colour every few strokes, so a later
/// stroke of the same cell and pen is seldom there to draw instead: on eleven photos (2000
/// strokes, k = 4) a look-ahead of one to three strokes within a grid cell changed the
/// makespan ratio by at most 0.003 and moved each arm's order figures (`ld-cli eval` of the
/// run) up to 3 % off its plan order's, where none keeps them exactly.
pub fn look_ahead_window(group_colors: bool) -> usize {
    if group_colors {
        LOOK_AHEAD_GROUPED_STROKES
    } else {
        0
    }
}

/// An arm's share of a pen run goes to the other arm (which holds the pen) when it takes less
/// than this many of its pen changes: the pen change saved outweighs the other arm's extra
/// strokes, measured on the hold-out photos (1: fewer strokes move; 3 or more: plans of many
/// colour changes lose more to the arms' meeting in the band than the pen changes save).
pub const PEN_CHANGE_FACTOR: f64 = 2.0;

/// What the dispatcher knows of a stroke.
#[derive(Debug, Clone)]
struct StrokeInfo {
    /// Which arms can draw it.
    reach: PerArm<bool>,
    /// The arm of the half that holds most of its length.
    half: Side,
    /// Its pen (rack slot).
    pen: usize,
    /// Its run of consecutive strokes with one pen, in plan order.
    pen_run: usize,
    /// Its block: the run of consecutive strokes of one frame and one pen (in a plan grouped
    /// by colour, the colour run of a depth frame: where the look-ahead looks).
    block: usize,
    /// Estimated time to travel to it and draw it (s).
    est_s: f64,
    /// Its first and last points (px).
    ends_px: [[f32; 2]; 2],
}

/// The dispatcher's state: whose each stroke is, which are drawn, each arm's order.
#[derive(Debug, Clone)]
pub(crate) struct Dispatch {
    info: Vec<StrokeInfo>,
    /// The first stroke of each pen run, and the number of strokes at the end.
    run_start: Vec<usize>,
    /// The arm that draws each stroke, once decided.
    owner: Vec<Option<Side>>,
    drawn: Vec<bool>,
    /// Each arm's strokes it can reach and has not drawn, in plan order (entries that became
    /// the other arm's or were drawn are dropped when they reach the front).
    queues: PerArm<VecDeque<usize>>,
    /// Per pen run, the strokes each arm owns and has not drawn.
    run_owned: Vec<PerArm<usize>>,
    /// Strokes each arm drew ahead of its earliest one not yet drawn.
    ahead: PerArm<Vec<usize>>,
    /// Estimated time of a pen change with the travel back from the rack (s), per arm.
    pen_change_s: PerArm<f64>,
    /// Estimated time of the strokes each arm owns and has not drawn (s).
    owned_s: PerArm<f64>,
    /// Estimated time of the strokes not yet decided (s).
    undecided_s: f64,
    /// Strokes of the overlap band each arm draws although the other arm's half holds most
    /// of them.
    pub(crate) band_to_other: PerArm<usize>,
    /// Strokes each arm drew ahead of one that had to wait.
    pub(crate) drawn_ahead: PerArm<usize>,
    /// How many strokes an arm may draw ahead, and how far down its order it looks
    /// ([`look_ahead_window`]).
    window: usize,
    /// The stroke each arm drew last.
    last: PerArm<Option<usize>>,
}

impl Dispatch {
    /// Every stroke's reach, pen, runs and estimate; the strokes only one arm reaches are
    /// that arm's. `only`: one arm draws everything. `by_half`: every stroke to the arm of its
    /// half.
    pub(crate) fn new(
        plan: &Plan,
        placement: &Placement,
        assignments: &[Assignment],
        only: Option<Side>,
        by_half: bool,
    ) -> Result<Self> {
        let cell = placement.cell();
        let canvas_px = [
            plan.meta.canvas.width_px as f64,
            plan.meta.canvas.height_px as f64,
        ];
        let mid = 0.5 * cell.canvas.width_mm;
        let overlap = cell.canvas.half_overlap_mm;
        let pens = plan.pen_indices();
        let grouped = plan.meta.parameters.group_colors;
        let slots = PerArm::from_fn(|side| placement.arm(side).config.rack.slots);
        let m = &cell.motion;
        // descent, approach, lift and a short travel: what every stroke takes besides its
        // length
        let fixed_s = 2.0 * cell.pen.hover_mm / m.travel_speed_mm_s
            + 2.0 * cell.pen.approach_mm / m.approach_speed_mm_s
            + 0.3;
        let mut info: Vec<StrokeInfo> = Vec::with_capacity(plan.strokes.len());
        let mut split_strokes: Vec<SplitStroke> = Vec::with_capacity(plan.strokes.len());
        let mut prev: Option<(usize, usize)> = None;
        let (mut pen_run, mut block) = (0usize, 0usize);
        for ((s, a), &pen) in plan.strokes.iter().zip(assignments).zip(&pens) {
            let pts = stroke_points_mm(placement, canvas_px, &s.points)?;
            let (lo, hi) = pts
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| {
                    (l.min(p[0]), h.max(p[0]))
                });
            let length_mm: f64 = pts
                .windows(2)
                .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
                .sum();
            let mut reach = PerArm::new(
                hi <= mid + overlap && pen < slots.left,
                lo >= mid - overlap && pen < slots.right,
            );
            reach[a.side] = true;
            if a.shared || by_half {
                // drawn by the arm of its half (a shared stroke: while the other stands still)
                reach[a.side.other()] = false;
            }
            if let Some(side) = only {
                reach = PerArm::from_fn(|s| s == side);
            }
            if let Some((frame, prev_pen)) = prev
                && (prev_pen != pen || frame != s.frame)
            {
                block += 1;
                if prev_pen != pen {
                    pen_run += 1;
                }
            }
            prev = Some((s.frame, pen));
            let est_s = fixed_s + length_mm / m.draw_speed_mm_s;
            info.push(StrokeInfo {
                reach,
                half: a.side,
                pen,
                pen_run,
                block,
                est_s,
                ends_px: [
                    s.points.first().copied().unwrap_or([0.0; 2]),
                    s.points.last().copied().unwrap_or([0.0; 2]),
                ],
            });
            split_strokes.push(SplitStroke {
                points_mm: pts,
                reach,
                est_s,
                pen_run,
            });
        }
        // a first guess until the arm's first pen change is timed: two trips of half a metre
        // at travel speed and the visit to the slots
        let pen_guess_s = 2.0 * 500.0 / m.travel_speed_mm_s + 8.0;
        // the strokes both arms reach go to the side of the line that evens the arms' work
        // (with `by_half`, to the arm of their half)
        if !by_half && only.is_none() {
            let split = balanced_split(&split_strokes, mid, overlap, pen_guess_s);
            for (i, st) in info.iter_mut().zip(&split_strokes) {
                i.half = side_at(st, split.x_mm);
            }
        }
        let n = info.len();
        let mut run_start = Vec::new();
        for (j, i) in info.iter().enumerate() {
            if run_start.len() == i.pen_run {
                run_start.push(j);
            }
        }
        run_start.push(n);
        let mut d = Self {
            owner: vec![None; n],
            drawn: vec![false; n],
            queues: PerArm::default(),
            run_owned: vec![PerArm::default(); run_start.len().saturating_sub(1)],
            ahead: PerArm::default(),
            pen_change_s: PerArm::from_fn(|_| pen_guess_s),
            owned_s: PerArm::default(),
            undecided_s: info.iter().map(|i| i.est_s).sum(),
            band_to_other: PerArm::default(),
            drawn_ahead: PerArm::default(),
            window: look_ahead_window(grouped),
            last: PerArm::default(),
            run_start,
            info,
        };
        for j in 0..n {
            let r = d.info[j].reach;
            for side in Side::BOTH {
                if r[side] {
                    d.queues[side].push_back(j);
                }
            }
            if !(r.left && r.right) {
                let side = if r.left { Side::Left } else { Side::Right };
                d.set_owner(j, side);
            }
        }
        Ok(d)
    }

    fn set_owner(&mut self, j: usize, side: Side) {
        let i = &self.info[j];
        debug_assert!(self.owner[j].is_none(), "stroke {j} decided twice");
        self.undecided_s -= i.est_s;
        self.owned_s[side] += i.est_s;
        self.run_owned[i.pen_run][side] += 1;
        if side != i.half {
            self.band_to_other[side] += 1;
        }
        self.owner[j] = Some(side);
    }

    /// The arm that draws stroke `j`, once decided.
    #[cfg(test)]
    pub(crate) fn owner(&self, j: usize) -> Option<Side> {
        self.owner[j]
    }

    /// The block of stroke `j` (its run of one frame and one pen).
    #[cfg(test)]
    pub(crate) fn block(&self, j: usize) -> usize {
        self.info[j].block
    }

    /// Learns how long a pen change takes `side`: its moves, and as long as the first of
    /// them again for the travel from the rack back to the canvas.
    pub(crate) fn pen_change_took(&mut self, side: Side, to_rack_s: f64, job_s: f64) {
        let t = job_s + to_rack_s;
        if t.is_finite() && t > 0.0 {
            self.pen_change_s[side] = 0.5 * (self.pen_change_s[side] + t);
        }
    }

    /// `side`'s next stroke: the first of its order not drawn and not the other arm's,
    /// deciding the pen runs of the overlap band on the way (`holding`: the pen each arm
    /// holds once its planned job is done). `None`: it has none left.
    pub(crate) fn front(&mut self, side: Side, holding: &PerArm<Option<usize>>) -> Option<usize> {
        loop {
            let &j = self.queues[side].front()?;
            if !self.drawn[j] {
                if self.owner[j].is_none() {
                    self.decide_run(j, side, holding);
                }
                if self.owner[j] == Some(side) {
                    return Some(j);
                }
            }
            self.queues[side].pop_front();
        }
    }

    /// Decides the strokes of the overlap band in the pen run of `j`, which `side` has come
    /// to first: each to the arm of its half, except an arm's share that saves the other arm
    /// a pen change (see the module docs).
    fn decide_run(&mut self, j: usize, side: Side, holding: &PerArm<Option<usize>>) {
        let run = self.info[j].pen_run;
        let pen = self.info[j].pen;
        let (lo, hi) = (self.run_start[run], self.run_start[run + 1]);
        let pen_then = PerArm::from_fn(|s| {
            if s == side {
                holding[s]
            } else {
                self.pen_before(s, lo, holding[s])
            }
        });
        let mut band: PerArm<Vec<usize>> = PerArm::default();
        let mut band_s: PerArm<f64> = PerArm::default();
        let mut others_reach = PerArm::from_fn(|_| true);
        for k in lo..hi {
            if self.drawn[k] || self.owner[k].is_some() {
                continue;
            }
            let i = &self.info[k];
            band[i.half].push(k);
            band_s[i.half] += i.est_s;
            others_reach[i.half] &= i.reach[i.half.other()];
        }
        // an arm that holds the pen then, or draws strokes of the run that only it reaches,
        // changes to this pen anyway
        let needs = PerArm::from_fn(|s| pen_then[s] == Some(pen) || self.run_owned[run][s] > 0);
        let mut give: Option<Side> = None;
        for s in Side::BOTH {
            let saves = !needs[s]
                && !band[s].is_empty()
                && others_reach[s]
                && band_s[s] <= PEN_CHANGE_FACTOR * self.pen_change_s[s];
            // a run of the band alone goes to one arm, the one with the smaller share giving
            let other_idle = !needs[s.other()] && band[s.other()].is_empty();
            if saves && !other_idle && give.is_none_or(|g| band_s[s] < band_s[g]) {
                give = Some(s);
            }
        }
        for s in Side::BOTH {
            let to = if give == Some(s) { s.other() } else { s };
            for k in std::mem::take(&mut band[s]) {
                self.set_owner(k, to);
            }
        }
    }

    /// The pen `side` holds when it comes to stroke `j`: that of its last stroke before `j`
    /// not yet drawn, else `holding`.
    fn pen_before(&self, side: Side, j: usize, holding: Option<usize>) -> Option<usize> {
        self.queues[side]
            .iter()
            .take_while(|&&k| k < j)
            .filter(|&&k| !self.drawn[k] && self.owner[k] == Some(side))
            .last()
            .map_or(holding, |&k| Some(self.info[k].pen))
    }

    /// Strokes `side` may draw now instead of its next one, `front` (which waits), best
    /// first: the next of its strokes in the same block with the same pen, within the bound
    /// (see the module docs), the one starting nearest to where its last stroke ended first.
    /// None in a plan not grouped by colour.
    pub(crate) fn look_ahead(&self, side: Side, front: usize) -> Vec<usize> {
        let mut out = Vec::new();
        if self.ahead[side].len() >= self.window {
            return out;
        }
        let f = &self.info[front];
        // the next strokes of its order after the front, those drawn ahead already included
        let later = self.queues[side]
            .iter()
            .copied()
            .filter(|&k| k > front && self.owner[k] != Some(side.other()));
        for k in later.take(self.window) {
            let i = &self.info[k];
            if i.block != f.block {
                break;
            }
            if !self.drawn[k] && self.owner[k] == Some(side) && i.pen == f.pen {
                out.push(k);
            }
        }
        if let Some(l) = self.last[side] {
            let from = self.info[l].ends_px[1];
            let d = |k: &usize| {
                let p = self.info[*k].ends_px[0];
                (p[0] - from[0]).hypot(p[1] - from[1])
            };
            out.sort_by(|a, b| d(a).total_cmp(&d(b)));
        }
        out
    }

    /// Stroke `j` was drawn by `side`, its owner; `ahead_of`: the stroke of its own it drew
    /// it ahead of, if any.
    pub(crate) fn drawn(&mut self, side: Side, j: usize, ahead_of: Option<usize>) {
        debug_assert_eq!(self.owner[j], Some(side));
        self.drawn[j] = true;
        self.last[side] = Some(j);
        let i = &self.info[j];
        self.owned_s[side] -= i.est_s;
        self.run_owned[i.pen_run][side] -= 1;
        if ahead_of.is_some_and(|f| f < j) {
            self.ahead[side].push(j);
            self.drawn_ahead[side] += 1;
        } else {
            // its earliest stroke not drawn moved on: what it drew before that is no longer
            // ahead of it
            let next = self.next_of(side);
            self.ahead[side].retain(|&k| next.is_some_and(|n| k > n));
        }
    }

    /// `side`'s earliest stroke not drawn that is not the other arm's (decided or not).
    fn next_of(&self, side: Side) -> Option<usize> {
        self.queues[side]
            .iter()
            .copied()
            .find(|&k| !self.drawn[k] && self.owner[k] != Some(side.other()))
    }

    /// Stroke `j` has been drawn (granted).
    pub(crate) fn is_drawn(&self, j: usize) -> bool {
        self.drawn.get(j).copied().unwrap_or(false)
    }

    /// How many strokes `side` has drawn ahead of its earliest one not yet drawn.
    #[cfg(test)]
    pub(crate) fn ahead_now(&self, side: Side) -> usize {
        self.ahead[side].len()
    }

    /// The estimated time (s) of the strokes left for `side`: its own, and half of those not
    /// yet decided.
    pub(crate) fn remaining_s(&self, side: Side) -> f64 {
        self.owned_s[side] + 0.5 * self.undecided_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assignment::assign;
    use crate::testing::{grouped_plan, lines_plan, placement};

    fn dispatch(plan: &Plan) -> Dispatch {
        let p = placement();
        let a = assign(plan, p, 0.0).unwrap();
        Dispatch::new(plan, p, &a, None, false).unwrap()
    }

    #[test]
    fn a_stroke_only_one_arm_reaches_is_that_arms_and_every_stroke_is_someones_once() {
        let plan = grouped_plan();
        let mut d = dispatch(plan);
        let mid = 0.5 * placement().cell().canvas.width_mm;
        let overlap = placement().cell().canvas.half_overlap_mm;
        let canvas = [
            plan.meta.canvas.width_px as f64,
            plan.meta.canvas.height_px as f64,
        ];
        for (j, s) in plan.strokes.iter().enumerate() {
            let pts = stroke_points_mm(placement(), canvas, &s.points).unwrap();
            let lo = pts.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
            let hi = pts.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max);
            match (lo < mid - overlap, hi > mid + overlap) {
                (true, false) => assert_eq!(d.owner(j), Some(Side::Left), "stroke {j}"),
                (false, true) => assert_eq!(d.owner(j), Some(Side::Right), "stroke {j}"),
                _ => {}
            }
        }
        // both arms take their strokes in turn, each in plan order: every stroke once
        let holding = PerArm::default();
        let mut drawn = vec![0; plan.strokes.len()];
        for side in Side::BOTH {
            let mut last = None;
            while let Some(j) = d.front(side, &holding) {
                assert!(last < Some(j), "{side}: {last:?} then {j}");
                assert_eq!(d.owner(j), Some(side));
                d.drawn(side, j, None);
                drawn[j] += 1;
                last = Some(j);
            }
        }
        assert!(drawn.iter().all(|&n| n == 1), "{drawn:?}");
    }

    #[test]
    fn look_ahead_offers_later_strokes_of_the_block_and_pen_within_the_bound() {
        let plan = grouped_plan();
        let mut d = dispatch(plan);
        let holding = PerArm::default();
        let mut offered = 0;
        for side in Side::BOTH {
            while let Some(front) = d.front(side, &holding) {
                // the arm's next strokes after the front, as the look-ahead may see them
                let later: Vec<usize> = d.queues[side]
                    .iter()
                    .copied()
                    .filter(|&k| k > front && d.owner[k] != Some(side.other()))
                    .take(d.window)
                    .collect();
                // draw ahead as long as it is offered something: never past the bound
                loop {
                    let c = d.look_ahead(side, front);
                    for &k in &c {
                        assert!(later.contains(&k), "{side}: {k} is not among {later:?}");
                        assert_eq!(d.block(k), d.block(front), "{side}: {k} vs {front}");
                        assert_eq!(d.info[k].pen, d.info[front].pen);
                        assert_eq!(d.owner(k), Some(side));
                    }
                    let Some(&k) = c.first() else { break };
                    offered += 1;
                    d.drawn(side, k, Some(front));
                    assert!(d.ahead_now(side) <= d.window);
                }
                d.drawn(side, front, None);
                assert!(d.ahead_now(side) <= d.window);
            }
        }
        assert!(offered > 10, "{offered} strokes offered ahead");
        assert!(d.drawn.iter().all(|&x| x), "every stroke drawn once");
    }

    /// A plan of straight strokes of 1 px from (x, y) px of a 64 px canvas (the built-in
    /// cell's 160 mm square: 2.5 mm per px) with these pens.
    fn plan_of(strokes: &[(f32, f32, usize)]) -> Plan {
        let lines: Vec<_> = strokes
            .iter()
            .map(|&(x, y, color)| ([x, y], [x + 1.0, y], color))
            .collect();
        lines_plan(&lines)
    }

    #[test]
    fn band_strokes_go_to_the_arm_with_less_work_split_by_half_only_when_asked() {
        // one pen: 10 strokes only the left arm reaches (x = 4 px = 10 mm), 10 only the right
        // (55 px), and 40 in the overlap band right of the middle line (34–37 px)
        let mut strokes: Vec<(f32, f32, usize)> =
            (0..10).map(|k| (4.0, 2.0 + k as f32, 0)).collect();
        strokes.extend((0..40).map(|k| (34.0 + (k % 4) as f32, 2.0 + k as f32 * 1.5, 0)));
        strokes.extend((0..10).map(|k| (55.0, 2.0 + k as f32, 0)));
        let plan = plan_of(&strokes);
        let p = placement();
        let a = assign(&plan, p, 0.0).unwrap();
        let holding = PerArm::new(Some(0), Some(0));
        let lefts = |by_half: bool| {
            let mut d = Dispatch::new(&plan, p, &a, None, by_half).unwrap();
            while let Some(j) = d.front(Side::Left, &holding) {
                d.drawn(Side::Left, j, None);
            }
            (0..plan.strokes.len())
                .filter(|&j| d.owner(j) == Some(Side::Left))
                .count()
        };
        assert_eq!(lefts(true), 10, "by half: the left arm draws its half only");
        let n = lefts(false);
        assert!(
            (25..=35).contains(&n),
            "balanced: the left arm draws {n} of 60"
        );
    }

    #[test]
    fn a_small_share_of_a_pen_run_goes_to_the_arm_that_holds_its_pen() {
        // pen 1: a run of strokes in the right half and two just left of the middle line
        // (x = 28 px = 70 mm); the left arm holds pen 0 and has nothing else of pen 1
        let mut strokes: Vec<(f32, f32, usize)> =
            (0..8).map(|k| (50.0, 4.0 + k as f32, 1)).collect();
        strokes.insert(3, (28.0, 20.0, 1));
        strokes.insert(5, (28.0, 24.0, 1));
        strokes.push((10.0, 40.0, 0));
        let plan = plan_of(&strokes);
        for (left_pen, to) in [(Some(0), Side::Right), (Some(1), Side::Left)] {
            let mut d = dispatch(&plan);
            let holding = PerArm::new(left_pen, Some(1));
            // the right arm comes to the run first, and to its strokes in the band
            for j in 0..3 {
                assert_eq!(d.front(Side::Right, &holding), Some(j));
                d.drawn(Side::Right, j, None);
            }
            let next = d.front(Side::Right, &holding);
            assert_eq!(next, Some(if to == Side::Right { 3 } else { 4 }));
            assert_eq!(d.owner(3), Some(to), "left arm holding {left_pen:?}");
            assert_eq!(d.owner(5), Some(to));
            assert_eq!(
                d.band_to_other[Side::Right],
                usize::from(to == Side::Right) * 2
            );
        }
        // a share as long as many pen changes stays with its half
        let mut strokes: Vec<(f32, f32, usize)> =
            (0..4).map(|k| (50.0, 4.0 + k as f32, 1)).collect();
        strokes.extend((0..40).map(|k| (28.0, 10.0 + k as f32, 1)));
        let plan = plan_of(&strokes);
        let mut d = dispatch(&plan);
        let holding = PerArm::new(Some(0), Some(1));
        for j in 0..4 {
            assert_eq!(d.front(Side::Right, &holding), Some(j));
            d.drawn(Side::Right, j, None);
        }
        assert_eq!(d.front(Side::Right, &holding), None);
        assert!((4..44).all(|j| d.owner(j) == Some(Side::Left)));
    }
}
